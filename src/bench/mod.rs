//! The measured figures (`rivernav bench …`, run in release mode): the camera, the
//! simulation core, the controllers and training, a DAgger iteration, what recording
//! costs, and what kills at random moments lose. Each returns its numbers; the command line prints them.

mod camera;
mod controllers;
mod dagger;
mod kills;
mod record;
mod sim;

pub use camera::{CameraBench, bench_camera};
pub use controllers::{
    BenchStats, ControllerBench, ControllersBench, TrainingThroughput, bench_controllers,
    bench_training,
};
pub use dagger::{DaggerBenchRow, bench_dagger};
pub use kills::{KILL_TARGETS, KillError, KillReport, bench_kills};
pub use record::{RecordBench, bench_record};
pub use sim::{SimBench, bench_sim};

/// The median of `values` (the mean of the middle two for an even count).
pub fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => values[n / 2],
        _ => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}
