//! Simulated pilots: the planner, what each pilot sees, skill profiles (the paper's
//! Table 2), and the takeover and hand-back rules of intervention-based DAgger.

mod planner;
mod profile;
mod rollout;
mod sight;
mod takeover;

pub use planner::{PlannerParams, plan, wrap_angle};
pub use profile::{Level, PilotProfile, Strategy, TABLE2_LEVELS, UnknownPilot};
pub use rollout::{Prediction, ROLLOUT_DT_S, predict};
pub use sight::{Sight, View};
pub use takeover::{Control, HandbackRule, Supervision, TakeoverRule, Transition, unsafe_command};

use std::collections::VecDeque;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::flight::{FlightParams, FlightState, gaussian, integrate};
use crate::world::World;

/// A simulated pilot: the planner's choice from what it sees, delayed by the reaction time,
/// smoothed and noisy.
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
    /// Its misjudged distances, apart from the command noise so that watching does not
    /// change what it would fly.
    sight_rng: ChaCha8Rng,
}

impl Pilot {
    /// A pilot with `profile`; `seed` varies its noise between flights.
    pub fn new(profile: PilotProfile, seed: u64) -> Self {
        let mixed = profile.seed ^ seed.wrapping_mul(0x2545_f491_4f6c_dd1d);
        Self {
            planner: PlannerParams::with_strategy(&profile.strategy),
            profile,
            pending: VecDeque::new(),
            planned_dps: 0.0,
            command_dps: 0.0,
            rng: ChaCha8Rng::seed_from_u64(mixed),
            sight_rng: ChaCha8Rng::seed_from_u64(mixed ^ 0x5167_4854),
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
        let view = View::from(&self.profile.sight, state);
        let wanted = plan(
            world,
            &ahead,
            self.planned_dps,
            &self.planner,
            flight,
            &view,
        );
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

    /// Whether the pilot judges the agent's command unsafe from `state`: under its takeover
    /// rule while the agent flies (`control`), under its hand-back rule while it flies
    /// itself; from what it sees, with distances misjudged by its sight's noise.
    pub fn judges_unsafe(
        &mut self,
        world: &World,
        state: &FlightState,
        agent_dps: f32,
        control: Control,
        flight: &FlightParams,
    ) -> bool {
        let p = &self.profile;
        let (lookahead_s, margin_m) = match control {
            Control::Agent => (p.takeover.lookahead_s, p.takeover.margin_m),
            Control::Pilot => (p.handback.lookahead_s, p.handback.margin_m),
        };
        let misjudged = p.sight.distance_noise_m * gaussian(&mut self.sight_rng);
        let margin_m = (margin_m + misjudged).max(0.0);
        let view = View::from(&p.sight, state);
        unsafe_command(
            world,
            state,
            agent_dps,
            lookahead_s,
            margin_m,
            flight,
            &view,
        )
    }

    /// Forgets pending decisions (after a respawn).
    pub fn reset(&mut self) {
        self.pending.clear();
        self.planned_dps = 0.0;
        self.command_dps = 0.0;
    }
}
