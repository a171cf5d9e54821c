//! Behavioural-cloning data: the expert flies a map from seeded random starts while small
//! seeded yaw-rate bursts are added to what is flown (the pilot's label is not changed), so
//! the images cover drifting off the line and the expert's recovery from it. Each control
//! step becomes a sample (`SampleKeeper`: the 64×64 network input, the expert's command and,
//! when asked, the frame's hand-made features). Full 320×240 frames are not kept.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::dataset::DataSample;
use super::samples::{Keep, SampleKeeper};
use crate::camera::Camera;
use crate::episode::{EpisodeConfig, Start, random_start_m};
use crate::flight::FlightParams;
use crate::pilot::{Pilot, PilotProfile};
use crate::runner::{EachStep, FlightRun, HookError, RunError, StepHook, StepView};
use crate::seed::name_hash;
use crate::world::World;

/// How demonstrations are flown.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoParams {
    /// Flights per map, each from its own seeded random start in the first 70 % of the river.
    pub episodes: usize,
    /// Control steps kept per flight at most (10 per second).
    pub max_steps: usize,
    /// Chance per control step that a perturbation burst starts (default: 0.03).
    pub burst_rate: f32,
    /// Largest burst, deg/s added to the flown command (default: 25).
    pub burst_dps: f32,
    /// Burst length, control steps (default: 3–10, i.e. 0.3–1 s).
    pub burst_steps: std::ops::Range<usize>,
    /// Whether to extract the hand-made features of each frame (for ridge).
    pub features: bool,
    /// Seed of the starts, the bursts, the pilot's noise and the altitude noise.
    pub seed: u64,
}

impl Default for DemoParams {
    fn default() -> Self {
        Self {
            episodes: 4,
            max_steps: 200,
            burst_rate: 0.03,
            burst_dps: 25.0,
            burst_steps: 3..11,
            features: false,
            seed: 0,
        }
    }
}

/// Seeded yaw-rate bursts added to the command flown.
struct Bursts<'p> {
    params: &'p DemoParams,
    rng: ChaCha8Rng,
    burst_dps: f32,
    left: usize,
}

impl StepHook for Bursts<'_> {
    fn perturbation_dps(&mut self, _step: u64) -> f32 {
        let p = self.params;
        if self.left == 0 && self.rng.random::<f32>() < p.burst_rate {
            let most = p.burst_dps.abs();
            self.burst_dps = self.rng.random_range(-most..=most);
            self.left = if p.burst_steps.is_empty() {
                1
            } else {
                self.rng.random_range(p.burst_steps.clone()).max(1)
            };
        }
        if self.left == 0 {
            return 0.0;
        }
        self.left -= 1;
        self.burst_dps
    }

    fn after_step(&mut self, _step: &StepView<'_>) -> Result<(), HookError> {
        Ok(())
    }
}

/// Flies `params.episodes` expert demonstrations over `world` (named `map`), calling
/// `on_step` after each control step; every step is a sample labelled by the expert
/// (iteration 0).
pub fn collect_demos(
    camera: &mut Camera,
    world: &World,
    map: &str,
    flight: &FlightParams,
    params: &DemoParams,
    on_step: &mut dyn FnMut(),
) -> Result<Vec<DataSample>, RunError> {
    let expert = PilotProfile::expert();
    let mut out = Vec::new();
    for episode in 0..params.episodes {
        let seed = params
            .seed
            .wrapping_mul(0x9e37_79b9_7f4a_7c15)
            .wrapping_add(episode as u64);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ name_hash(map));
        let start_m = random_start_m(world.river.length_m, rng.random_range(0.0..1.0));
        let dt = flight.control_dt_s;
        let config = EpisodeConfig {
            flight: *flight,
            start: Start::At(start_m),
            seed,
            max_time_s: Some(params.max_steps as f32 * dt - dt / 2.0),
            measure_clearance: false,
            ..EpisodeConfig::default()
        };
        let mut bursts = Bursts {
            params,
            rng,
            burst_dps: 0.0,
            left: 0,
        };
        let mut keeper =
            SampleKeeper::new(&expert.name, map, 0, Keep::Labelled, params.features, false);
        let mut progress = EachStep(|_: &StepView<'_>| -> Result<(), HookError> {
            on_step();
            Ok(())
        });
        FlightRun::new(world, map, config)
            .pilot(Pilot::new(expert.clone(), seed))
            .sensor(&mut *camera)
            .hook(&mut bursts)
            .hook(&mut keeper)
            .hook(&mut progress)
            .run()?;
        out.append(&mut keeper.samples);
    }
    Ok(out)
}
