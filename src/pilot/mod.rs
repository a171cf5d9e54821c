//! Simulated pilots: the expert planner, skill profiles (the paper's Table 2), and the
//! takeover and hand-back rules of intervention-based DAgger.

mod planner;
mod profile;
mod rollout;
mod takeover;

pub use planner::{PlannerParams, plan, wrap_angle};
pub use profile::{Level, PilotProfile, TABLE2_LEVELS, UnknownPilot};
pub use rollout::{Prediction, ROLLOUT_DT_S, predict};
pub use takeover::{Control, HandbackRule, Supervision, TakeoverRule, Transition, unsafe_command};

use std::collections::VecDeque;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::flight::{FlightParams, FlightState, gaussian, integrate};
use crate::world::World;

/// A simulated pilot: the planner's choice, delayed by the reaction time, smoothed and noisy.
#[derive(Debug, Clone)]
pub struct Pilot {
    /// Skills.
    pub profile: PilotProfile,
    /// Planner settings.
    pub planner: PlannerParams,
    pending: VecDeque<f32>,
    planned_dps: f32,
    command_dps: f32,
    rng: ChaCha8Rng,
}

impl Pilot {
    /// A pilot with `profile`; `seed` varies its noise between flights.
    pub fn new(profile: PilotProfile, seed: u64) -> Self {
        let rng =
            ChaCha8Rng::seed_from_u64(profile.seed ^ seed.wrapping_mul(0x2545_f491_4f6c_dd1d));
        Self {
            profile,
            planner: PlannerParams::default(),
            pending: VecDeque::new(),
            planned_dps: 0.0,
            command_dps: 0.0,
            rng,
        }
    }

    /// The pilot's yaw-rate command for this control step, deg/s.
    pub fn command(&mut self, world: &World, state: &FlightState, flight: &FlightParams) -> f32 {
        // A pilot anticipates its own delay: it plans from where the decisions it has
        // already taken will bring the UAV.
        let mut ahead = *state;
        let mut command = self.command_dps;
        for &decided in &self.pending {
            command += self.profile.responsiveness * (decided - command);
            integrate(&mut ahead, command, flight, flight.control_dt_s, None);
        }
        ahead.progress_m = world
            .river
            .project_near(ahead.position.xy(), state.progress_m)
            .s_m;
        let wanted = plan(world, &ahead, self.planned_dps, &self.planner, flight);
        self.planned_dps = wanted;
        // Reaction delay: act on what was decided `delay` ago.
        let delay_steps = (self.profile.reaction_delay_s / flight.control_dt_s).round() as usize;
        self.pending.push_back(wanted);
        let decided = if self.pending.len() > delay_steps {
            self.pending.pop_front().unwrap_or(wanted)
        } else {
            self.command_dps
        };
        let noise = self.profile.command_noise_dps * gaussian(&mut self.rng);
        self.command_dps += self.profile.responsiveness * (decided - self.command_dps);
        flight.clamp_command(self.command_dps + noise)
    }

    /// Forgets pending decisions (after a respawn).
    pub fn reset(&mut self) {
        self.pending.clear();
        self.planned_dps = 0.0;
        self.command_dps = 0.0;
    }
}
