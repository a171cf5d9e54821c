//! The measured figures (`rivernav bench …`, run in release mode): the camera, the
//! simulation core, the controllers and training, a DAgger iteration, and what recording
//! costs. Each returns its numbers; the command line prints them.

mod camera;
mod controllers;
mod dagger;
mod record;
mod sim;

pub use camera::{CameraBench, bench_camera};
pub use controllers::{
    BenchStats, ControllerBench, ControllersBench, TrainingThroughput, bench_controllers,
    bench_training,
};
pub use dagger::{DaggerBenchRow, bench_dagger};
pub use record::{RecordBench, bench_record};
pub use sim::{SimBench, bench_sim};

use serde::Serialize;

/// The CPU behind a figure: its model and the vector extensions the kernels can use.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cpu {
    /// The model name (`/proc/cpuinfo`), or the architecture where unknown.
    pub model: String,
    /// Vector extensions found, of `avx2`, `fma`, `avx512f`.
    pub extensions: Vec<String>,
    /// Logical cores.
    pub cores: usize,
}

impl Cpu {
    /// This machine's CPU.
    pub fn here() -> Self {
        let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let field = |name: &str| {
            info.lines()
                .find(|l| l.starts_with(name))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        };
        let flags = field("flags").unwrap_or_default();
        let flags: Vec<&str> = flags.split_whitespace().collect();
        Self {
            model: field("model name").unwrap_or_else(|| std::env::consts::ARCH.to_string()),
            extensions: ["avx2", "fma", "avx512f"]
                .into_iter()
                .filter(|x| flags.contains(x))
                .map(String::from)
                .collect(),
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }
}

impl std::fmt::Display for Cpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}, {} cores, {}",
            self.model,
            self.cores,
            if self.extensions.is_empty() {
                "no AVX".to_string()
            } else {
                self.extensions.join(" ")
            }
        )
    }
}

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
