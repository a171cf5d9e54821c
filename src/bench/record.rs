//! What recording costs: one flight headless, then the same flight recorded with camera,
//! Grad-CAM and reconstruction, alternately; medians, since these machines are noisy.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use super::median;
use crate::episode::{EpisodeConfig, spawn_state};
use crate::pilot::PilotProfile;
use crate::policy::ControllerSpec;
use crate::record::{RecordError, RrdFile, flight_blueprint};
use crate::runner::{Flown, RunError, Scenario};
use crate::world::{SpecError, World, resolve};

/// One headless and one recorded run: both flights, the recorded run's wall time
/// (the file included) and the file's size.
type Pair = (Flown, Flown, f64, u64);

/// What `bench record` measured (medians over the repeats).
#[derive(Debug, Clone, Serialize)]
pub struct RecordBench {
    /// Control steps of the flight.
    pub steps: u64,
    /// Headless and recorded runs, each.
    pub repeats: usize,
    /// The flight headless, s.
    pub headless_s: f64,
    /// The flight recorded, the file finished, s.
    pub recorded_s: f64,
    /// Recorded over headless, less one.
    pub overhead: f64,
    /// Each repeat's overhead.
    pub overheads: Vec<f64>,
    /// Of the recorded flight, the explanations (Grad-CAM, reconstruction), s.
    pub explain_s: f64,
    /// Of it, the rest: the map, encoding and writing, s.
    pub logging_s: f64,
    /// The recording's size, bytes.
    pub rrd_bytes: u64,
    /// Whether headless and recorded runs flew the same number of steps every time.
    pub same_flight: bool,
}

/// Why `bench record` failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordBenchError {
    /// The map could not be resolved.
    #[error(transparent)]
    Map(#[from] SpecError),
    /// A flight failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// No repeats asked for.
    #[error("--repeats must be at least 1")]
    NoRepeats,
    /// The recording's size could not be read.
    #[error("reading the size of '{}'", path.display())]
    Size {
        /// The recording.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// Flies `controller` on `map` (the expert watching, so the flight is whole) headless and
/// recorded into `path`, alternately `repeats` times.
pub fn bench_record(
    map: &str,
    controller: &ControllerSpec,
    path: &Path,
    repeats: usize,
) -> Result<RecordBench, RecordBenchError> {
    if repeats == 0 {
        return Err(RecordBenchError::NoRepeats);
    }
    let config = EpisodeConfig {
        seed: 1,
        ..EpisodeConfig::default()
    };
    let world = World::generate(&resolve(map)?);
    let scenario = Scenario::new(map, world, config, Some(PilotProfile::expert()));
    // Warm up: the scene, its shadow map and the controller's first run are not timed.
    {
        let state = spawn_state(&scenario.world, 0.0, &scenario.config.flight);
        let mut camera = scenario.camera().map_err(RunError::from)?;
        camera
            .render(&scenario.world, &state)
            .map_err(RunError::from)?;
    }
    let kind = Some(controller);
    let views = controller
        .load()
        .map_err(|e| RunError::from(Box::new(e)))?
        .controller
        .views();
    let mut pairs = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let headless = scenario.fly(kind, None, Vec::new())?;
        let started = Instant::now();
        let rrd = RrdFile::create(path, flight_blueprint(&controller.id(), views))?;
        scenario.log_map(&rrd.stream)?;
        let recorded = scenario.fly(kind, Some(&rrd.stream), Vec::new())?;
        rrd.finish()?;
        let recorded_s = started.elapsed().as_secs_f64();
        let bytes = std::fs::metadata(path)
            .map_err(|source| RecordBenchError::Size {
                path: path.to_path_buf(),
                source,
            })?
            .len();
        pairs.push((headless, recorded, recorded_s, bytes));
    }
    let med = |f: &dyn Fn(&Pair) -> f64| median(pairs.iter().map(f).collect());
    let overheads: Vec<f64> = pairs.iter().map(|p| p.2 / p.0.wall_s - 1.0).collect();
    Ok(RecordBench {
        steps: pairs[0].1.summary.steps,
        repeats,
        headless_s: med(&|p| p.0.wall_s),
        recorded_s: med(&|p| p.2),
        overhead: median(overheads.clone()),
        overheads,
        explain_s: med(&|p| p.1.explain_s),
        logging_s: med(&|p| p.2 - p.0.wall_s - p.1.explain_s),
        rrd_bytes: pairs[0].3,
        same_flight: pairs.iter().all(|p| p.0.summary.steps == p.1.summary.steps),
    })
}
