//! The step loop (the paper's Fig. 9): observe (render) → decide (agent, pilot, takeover
//! rule) → act (flight dynamics) → check (failures) → emit a `StepRecord`. No I/O.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::camera::{Frame, Sensor};
use crate::failure::{Failure, FailureRules, Verdict, check};
use crate::flight::{FlightParams, FlightState, integrate};
use crate::pilot::{Control, Pilot, Supervision, Transition, unsafe_command};
use crate::policy::{Controller, Explanation, Observation};
use crate::world::{RiverCoord, World};

/// Where a flight starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// At the river's start (2 m downstream of it), in the corridor's middle.
    RiverStart,
    /// At a seeded random point in the first 70 % of the river.
    Random,
    /// At a given progress along the river, m.
    At(f32),
}

/// What happens after a failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnFailure {
    /// The flight ends.
    Stop,
    /// The UAV is put back in the corridor 1 m further on, and the flight goes on.
    Respawn,
}

/// Everything an episode needs besides the world and who flies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeConfig {
    /// Flight parameters.
    pub flight: FlightParams,
    /// Failure rules.
    pub rules: FailureRules,
    /// Start position.
    pub start: Start,
    /// Seed of altitude noise, random starts and pilot noise.
    pub seed: u64,
    /// Time limit, s (default: three times the river's length at the set speed).
    pub max_time_s: Option<f32>,
    /// After a failure (default: stop).
    pub on_failure: OnFailure,
    /// Whether each step measures the clearance to the nearest obstacle for its record
    /// (default: true; the simulation itself does not need it).
    pub measure_clearance: bool,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            flight: FlightParams::default(),
            rules: FailureRules::default(),
            start: Start::RiverStart,
            seed: 0,
            max_time_s: None,
            on_failure: OnFailure::Stop,
            measure_clearance: true,
        }
    }
}

/// Something that happened during a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The pilot took control from the agent.
    Takeover,
    /// The pilot gave control back.
    Handback,
    /// The UAV failed.
    Failure(Failure),
    /// The UAV was put back after a failure.
    Respawn,
    /// The UAV reached the river's end.
    Finished,
    /// The time limit ran out.
    TimeLimit,
}

/// One control step, as observed: the pose the decision was made from, the commands, and
/// what happened until the next step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Step index from 0.
    pub step: u64,
    /// Sim time at the observation, s.
    pub t_s: f32,
    /// Position at the observation, world frame, m.
    pub position: [f32; 3],
    /// Heading, degrees (0 = +x, counter-clockwise).
    pub heading_deg: f32,
    /// Actual yaw rate, deg/s.
    pub yaw_rate_dps: f32,
    /// The agent's command, deg/s (none without an agent).
    pub agent_dps: Option<f32>,
    /// The pilot's command, deg/s (none without a pilot).
    pub pilot_dps: Option<f32>,
    /// The command flown, deg/s.
    pub executed_dps: f32,
    /// Who flew this step.
    pub control: Control,
    /// Path length flown, m.
    pub distance_m: f32,
    /// Progress along the river, m.
    pub progress_m: f32,
    /// Lateral offset from the centerline, m (left positive).
    pub lateral_m: f32,
    /// Distance to the nearest obstacle surface (capped at 5 m; NaN when not measured), m.
    pub clearance_m: f32,
    /// Events during this step.
    pub events: Vec<Event>,
}

/// A flight's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Control steps flown.
    pub steps: u64,
    /// Sim time, s.
    pub sim_time_s: f32,
    /// Path length flown, m.
    pub distance_m: f32,
    /// Progress along the river at the end, m.
    pub progress_m: f32,
    /// Whether the river's end was reached.
    pub finished: bool,
    /// Failures, in order.
    pub failures: Vec<Failure>,
    /// Number of takeovers.
    pub interventions: u32,
    /// Time under pilot control, s.
    pub pilot_time_s: f32,
    /// Path length flown before the first failure (all of it if none), m.
    pub distance_before_first_failure_m: f32,
}

/// Clearance queries look this far, m.
pub const CLEARANCE_REACH_M: f32 = 5.0;

/// One flight over a world. Who flies is set by what it is given: an agent alone, a pilot
/// alone, or an agent watched by a pilot (intervention-based DAgger).
pub struct Episode<'a> {
    world: &'a World,
    config: EpisodeConfig,
    state: FlightState,
    coord: RiverCoord,
    agent: Option<Box<dyn Controller + 'a>>,
    pilot: Option<Pilot>,
    sensor: Option<&'a mut dyn Sensor>,
    supervision: Supervision,
    pilot_takes_over: bool,
    rng: ChaCha8Rng,
    frame: Option<Frame>,
    /// A respawn happened: the agent forgets its earlier frames before the next one (not at
    /// once, so that its features and explanation of the step stay readable after it).
    reset_agent: bool,
    summary: Summary,
    done: bool,
}

impl<'a> Episode<'a> {
    /// A flight over `world` that nobody flies yet (add an agent, a pilot, or both).
    pub fn new(world: &'a World, config: EpisodeConfig) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let s = match config.start {
            Start::RiverStart => 2.0,
            Start::Random => rng.random_range(5.0..world.river.length_m * 0.7),
            Start::At(s) => s.clamp(0.0, world.river.length_m),
        };
        let state = spawn_state(world, s, &config.flight);
        let coord = world.river.project_near(state.position.xy(), s);
        Self {
            world,
            state,
            coord,
            agent: None,
            pilot: None,
            sensor: None,
            supervision: Supervision::default(),
            pilot_takes_over: true,
            rng,
            frame: None,
            reset_agent: false,
            summary: Summary {
                steps: 0,
                sim_time_s: 0.0,
                distance_m: 0.0,
                progress_m: s,
                finished: false,
                failures: Vec::new(),
                interventions: 0,
                pilot_time_s: 0.0,
                distance_before_first_failure_m: 0.0,
            },
            done: false,
            config,
        }
    }

    /// Lets `agent` fly (watched by the pilot, if there is one).
    pub fn with_agent(mut self, agent: Box<dyn Controller + 'a>) -> Self {
        self.agent = Some(agent);
        self
    }

    /// Adds a pilot: it flies alone, or watches the agent and takes over.
    pub fn with_pilot(mut self, pilot: Pilot) -> Self {
        self.pilot = Some(pilot);
        self
    }

    /// Adds a pilot that only labels: it says what it would fly at every step (classic
    /// DAgger) but never takes control from the agent.
    pub fn with_labelling_pilot(mut self, pilot: Pilot) -> Self {
        self.pilot = Some(pilot);
        self.pilot_takes_over = false;
        self
    }

    /// Gives the episode a camera; its frame is what the agent sees.
    pub fn with_sensor(mut self, sensor: &'a mut dyn Sensor) -> Self {
        self.sensor = Some(sensor);
        self
    }

    /// The current state.
    pub fn state(&self) -> &FlightState {
        &self.state
    }

    /// The frame rendered in the last step.
    pub fn frame(&self) -> Option<&Frame> {
        self.frame.as_ref()
    }

    /// The agent, if one flies.
    pub fn agent(&self) -> Option<&(dyn Controller + 'a)> {
        self.agent.as_deref()
    }

    /// The agent's account of its last command, if it gives one.
    pub fn explanation(&self) -> Option<Explanation> {
        self.agent.as_ref()?.explain()
    }

    /// Whether the flight has ended.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The outcome so far.
    pub fn summary(&self) -> &Summary {
        &self.summary
    }

    /// Runs one control step; `None` once the flight has ended.
    pub fn step(&mut self) -> Option<StepRecord> {
        if self.done {
            return None;
        }
        let world = self.world;
        let flight = &self.config.flight.clone();
        let dt = flight.control_dt_s;
        let observed = self.state;
        let observed_coord = self.coord;

        if std::mem::take(&mut self.reset_agent)
            && let Some(a) = self.agent.as_mut()
        {
            a.reset();
        }
        // Observe.
        self.frame = self.sensor.as_mut().map(|s| s.observe(world, &observed));
        // Decide.
        let obs = Observation {
            t_s: observed.t_s,
            frame: self.frame.as_ref(),
        };
        let agent_dps = self
            .agent
            .as_mut()
            .map(|a| flight.clamp_command(a.command(&obs)));
        let pilot_dps = self
            .pilot
            .as_mut()
            .map(|p| p.command(world, &observed, flight));
        let mut events = Vec::new();
        let control = match (agent_dps, &self.pilot) {
            (Some(_), Some(_)) if !self.pilot_takes_over => Control::Agent,
            (Some(agent), Some(pilot)) => {
                let p = &pilot.profile;
                let (lookahead, margin) = match self.supervision.control {
                    Control::Agent => (p.takeover.lookahead_s, p.takeover.margin_m),
                    Control::Pilot => (p.handback.lookahead_s, p.handback.margin_m),
                };
                let agent_unsafe =
                    unsafe_command(world, &observed, agent, lookahead, margin, flight);
                match self
                    .supervision
                    .update(agent_unsafe, dt, p.reaction_delay_s, &p.handback)
                {
                    Some(Transition::Takeover) => {
                        self.summary.interventions += 1;
                        events.push(Event::Takeover);
                    }
                    Some(Transition::Handback) => events.push(Event::Handback),
                    None => {}
                }
                self.supervision.control
            }
            (Some(_), None) => Control::Agent,
            (None, _) => Control::Pilot,
        };
        let executed_dps = match control {
            Control::Agent => agent_dps,
            Control::Pilot => pilot_dps,
        }
        .unwrap_or(0.0);

        // Act and check, at every integration substep.
        let sub_dt = dt / flight.substeps as f32;
        let mut verdict = Verdict::Clear;
        for _ in 0..flight.substeps {
            integrate(
                &mut self.state,
                executed_dps,
                flight,
                sub_dt,
                Some(&mut self.rng),
            );
            self.coord = world
                .river
                .project_near(self.state.position.xy(), self.coord.s_m);
            self.state.progress_m = self.coord.s_m;
            verdict = check(world, &self.state, &self.coord, flight, &self.config.rules);
            if verdict != Verdict::Clear {
                break;
            }
        }
        if control == Control::Pilot {
            self.summary.pilot_time_s += dt;
        }

        // Emit.
        match verdict {
            Verdict::Clear => {}
            Verdict::Finished => {
                self.summary.finished = true;
                self.done = true;
                events.push(Event::Finished);
            }
            Verdict::Failed(mut failure) => {
                failure.water_in_view = self.sensor.as_ref().and_then(|s| s.water_in_view());
                if self.summary.failures.is_empty() {
                    self.summary.distance_before_first_failure_m = self.state.distance_m;
                }
                self.summary.failures.push(failure);
                events.push(Event::Failure(failure));
                match self.config.on_failure {
                    OnFailure::Stop => self.done = true,
                    OnFailure::Respawn => {
                        self.respawn(failure.progress_m + 1.0);
                        events.push(Event::Respawn);
                    }
                }
            }
        }
        let limit = self
            .config
            .max_time_s
            .unwrap_or(3.0 * world.river.length_m / flight.speed_mps);
        if !self.done && self.state.t_s >= limit {
            self.done = true;
            events.push(Event::TimeLimit);
        }
        self.summary.steps += 1;
        self.summary.sim_time_s = self.state.t_s;
        self.summary.distance_m = self.state.distance_m;
        self.summary.progress_m = self.state.progress_m;
        if self.summary.failures.is_empty() {
            self.summary.distance_before_first_failure_m = self.state.distance_m;
        }
        let clearance_m = if self.config.measure_clearance {
            world
                .clearance(&observed.position, CLEARANCE_REACH_M)
                .distance_m
        } else {
            f32::NAN
        };
        Some(StepRecord {
            step: self.summary.steps - 1,
            t_s: observed.t_s,
            position: observed.position.into(),
            heading_deg: observed.heading_rad.to_degrees(),
            yaw_rate_dps: observed.yaw_rate_dps,
            agent_dps,
            pilot_dps,
            executed_dps,
            control,
            distance_m: observed.distance_m,
            progress_m: observed.progress_m,
            lateral_m: observed_coord.lateral_m,
            clearance_m,
            events,
        })
    }

    /// Runs to the end, handing each record to `on_step`; returns the outcome.
    pub fn run(mut self, mut on_step: impl FnMut(&StepRecord, Option<&Frame>)) -> Summary {
        while let Some(record) = self.step() {
            on_step(&record, self.frame.as_ref());
        }
        self.summary
    }

    /// Puts the UAV back in the corridor at the first clear spot from `s_m` on.
    fn respawn(&mut self, s_m: f32) {
        let (world, flight) = (self.world, &self.config.flight);
        let mut s = s_m.min(world.river.length_m);
        while s < world.river.length_m {
            let probe = spawn_state(world, s, flight);
            let coord = world.river.project_near(probe.position.xy(), s);
            if world
                .contact(&probe.position, flight.radius_m + 0.5, &coord)
                .is_none()
            {
                break;
            }
            s += 0.5;
        }
        let keep = self.state;
        self.state = FlightState {
            t_s: keep.t_s,
            distance_m: keep.distance_m,
            ..spawn_state(self.world, s, &self.config.flight)
        };
        self.coord = self.world.river.project_near(self.state.position.xy(), s);
        self.supervision = Supervision::default();
        if let Some(p) = self.pilot.as_mut() {
            p.reset();
        }
        self.reset_agent = true;
    }
}

/// A UAV in the corridor's middle at progress `s_m`, facing downstream.
pub fn spawn_state(world: &World, s_m: f32, flight: &FlightParams) -> FlightState {
    let r = &world.river;
    let xy = r.point_in_world(s_m, r.corridor_offset_at(s_m));
    FlightState::at(
        Vector3::new(xy.x, xy.y, flight.height_m),
        r.heading_at(s_m),
        s_m,
    )
}

/// Everything needed to re-simulate a flight exactly (written into recordings).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FlightMeta {
    /// rivernav version that flew it.
    pub rivernav_version: String,
    /// Map as given (catalogue name or spec).
    pub map: String,
    /// Full map spec (difficulty, theme, light, length, seed).
    pub map_spec: crate::world::MapSpec,
    /// Episode configuration (flight parameters, rules, start, seed).
    pub config: EpisodeConfig,
    /// Controller name, if an agent flew.
    pub controller: Option<String>,
    /// SHA-256 of the controller's weights file, if it has one.
    pub weights_sha256: Option<String>,
    /// Pilot profile, if a pilot flew or watched.
    pub pilot: Option<crate::pilot::PilotProfile>,
}
