//! Wall time of one DAgger iteration per controller (demonstrations, then one agent
//! iteration on the training maps), split into rendering, features, inference, simulation,
//! retraining and I/O.

use std::path::Path;

use serde::Serialize;

use crate::camera::Camera;
use crate::dagger::{DaggerConfig, DaggerError, Mode, RunOptions, Starts, Timings, TrainingBudget};
use crate::pilot::PilotProfile;
use crate::policy::ControllerKind;
use crate::world::TRAINING_MAPS;

/// One iteration of one controller's run.
#[derive(Debug, Clone, Serialize)]
pub struct DaggerBenchRow {
    /// The controller.
    pub controller: String,
    /// The iteration (0: demonstrations).
    pub iteration: u32,
    /// Where the time went.
    pub timings: Timings,
    /// Samples the iteration added.
    pub new_samples: usize,
    /// Its intervention rate.
    pub intervention_rate: f32,
}

/// Runs iterations 0 and 1 of a DAgger run of each controller with `pilot`, `steps` steps
/// per flight, in scratch folders under `scratch` (removed afterwards).
pub fn bench_dagger(
    controllers: &[ControllerKind],
    pilot: &PilotProfile,
    steps: usize,
    camera: &mut Camera,
    encoder: &Path,
    scratch: &Path,
) -> Result<Vec<DaggerBenchRow>, DaggerError> {
    let mut rows = Vec::new();
    for &controller in controllers {
        let dir = scratch.join(format!("rivernav-bench-dagger-{}", controller.name()));
        let _ = std::fs::remove_dir_all(&dir);
        let config = DaggerConfig {
            controller,
            pilot: pilot.clone(),
            iterations: 1,
            mode: Mode::Intervention,
            maps: TRAINING_MAPS.map(String::from).to_vec(),
            steps_per_flight: steps,
            seed: 0,
            camera_size: [320, 240],
            budget: TrainingBudget::default(),
            encoder_sha256: None,
            trainer: None,
            person: false,
            starts: Starts::SameStretch,
        };
        let options = RunOptions {
            out: &dir,
            resume: false,
            record: false,
            encoder,
            person: None,
        };
        let reports = crate::dagger::run(&config, &options, camera, &mut |_| {});
        let _ = std::fs::remove_dir_all(&dir);
        for r in reports? {
            rows.push(DaggerBenchRow {
                controller: controller.name().to_string(),
                iteration: r.iteration,
                timings: r.timings,
                new_samples: r.new_samples,
                intervention_rate: r.combined.intervention_rate,
            });
        }
    }
    Ok(rows)
}
