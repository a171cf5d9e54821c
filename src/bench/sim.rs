//! Control steps per second of the simulation core on one thread.

use std::time::Instant;

use serde::Serialize;

use crate::episode::{EpisodeConfig, OnFailure};
use crate::pilot::{Pilot, PilotProfile};
use crate::policy::Straight;
use crate::runner::{FlightRun, RunError};
use crate::world::{SpecError, TRAINING_MAPS, World, resolve};

/// What `bench sim` measured.
#[derive(Debug, Clone, Serialize)]
pub struct SimBench {
    /// Flight dynamics and failure checks alone (a constant command, no clearance), steps/s.
    pub flight_steps_per_s: f64,
    /// With the expert planner flying, steps/s.
    pub expert_steps_per_s: f64,
    /// Generating map5, ms.
    pub world_generation_ms: f64,
}

/// Why `bench sim` failed.
#[derive(Debug, thiserror::Error)]
pub enum SimBenchError {
    /// A map could not be resolved.
    #[error(transparent)]
    Map(#[from] SpecError),
    /// A flight failed.
    #[error(transparent)]
    Run(#[from] RunError),
}

/// Flies the training maps until `steps` steps without a pilot and `expert_steps` with the
/// expert have run, on one thread.
pub fn bench_sim(steps: u64, expert_steps: u64) -> Result<SimBench, SimBenchError> {
    let worlds: Vec<World> = TRAINING_MAPS
        .iter()
        .map(|m| resolve(m).map(|s| World::generate(&s)))
        .collect::<Result<_, _>>()?;
    let gen_start = Instant::now();
    let _ = World::generate(&resolve("map5")?);
    let world_generation_ms = gen_start.elapsed().as_secs_f64() * 1e3;
    Ok(SimBench {
        flight_steps_per_s: time_steps(&worlds, steps, false)?,
        expert_steps_per_s: time_steps(&worlds, expert_steps, true)?,
        world_generation_ms,
    })
}

/// Flies episodes over `worlds` until `steps` steps have run; returns steps/s.
fn time_steps(worlds: &[World], steps: u64, expert: bool) -> Result<f64, RunError> {
    let mut done = 0u64;
    let mut seed = 0;
    let started = Instant::now();
    while done < steps {
        for world in worlds {
            // The no-pilot case times flight and failure checks alone: no clearance record.
            let mut config = EpisodeConfig {
                seed,
                on_failure: OnFailure::Respawn,
                measure_clearance: expert,
                ..Default::default()
            };
            // The usual time limit, or the steps still to time.
            let (dt, speed) = (config.flight.control_dt_s, config.flight.speed_mps);
            let left = (steps - done) as f32 * dt - dt / 2.0;
            config.max_time_s = Some(left.min(3.0 * world.river.length_m / speed));
            let run = FlightRun::new(world, "bench", config);
            let run = if expert {
                run.pilot(Pilot::new(PilotProfile::expert(), seed))
            } else {
                run.agent(Box::new(Straight { yaw_rate_dps: 0.0 }))
            };
            done += run.run()?.summary.steps;
            seed += 1;
            if done >= steps {
                break;
            }
        }
    }
    Ok(done as f64 / started.elapsed().as_secs_f64())
}
