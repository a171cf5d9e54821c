//! The step loop (the paper's Fig. 9): observe (render) → decide (agent, pilot, takeover
//! rule) → act (flight dynamics) → check (failures) → emit a `StepRecord`. No I/O.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::branch::{Branch, Successor};
use super::{EpisodeConfig, Event, OnFailure, StepRecord, Summary};
use crate::failure::{Verdict, check};
use crate::flight::{FlightParams, FlightState, integrate};
use crate::observation::{Frame, Observation, Sensor, SensorError};
use crate::pilot::{Control, Pilot, Supervision, Transition};
use crate::policy::{Controller, Explanation};
use crate::world::{RiverCoord, World};

/// Clearance queries look this far, m.
pub const CLEARANCE_REACH_M: f32 = 5.0;

/// One flight over a world. Who flies is set by what it is given: an agent alone, a pilot
/// alone, an agent watched by a pilot (intervention-based DAgger), or a person at the stick
/// (alone, or watching the agent and taking over while they steer).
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
    /// A person steers instead of a simulated pilot: each step's stick decides who flies.
    person: bool,
    /// Who takes the flight over at a later step (re-fly from here).
    branch: Option<Branch<'a>>,
    rng: ChaCha8Rng,
    frame: Option<Frame>,
    /// A respawn happened: the agent forgets its earlier frames before the next one (not at
    /// once, so that its features and explanation of the step stay readable after it).
    reset_agent: bool,
    summary: Summary,
    done: bool,
    /// Why the sensor gave a blank frame, which ended the flight.
    sensor_error: Option<SensorError>,
}

impl<'a> Episode<'a> {
    /// A flight over `world` that nobody flies yet (add an agent, a pilot, or both).
    pub fn new(world: &'a World, config: EpisodeConfig) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let s = config.start.progress_m(world.river.length_m, &mut rng);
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
            person: false,
            branch: None,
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
            sensor_error: None,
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

    /// Puts a person at the stick instead of a simulated pilot: while the stick is held
    /// (`step_with`'s `stick_dps`), the person flies with that command; released, the
    /// agent flies again (with no agent the UAV holds its heading).
    pub fn with_person(mut self) -> Self {
        self.person = true;
        self.pilot = None;
        self
    }

    /// Hands the flight to `branch`'s successor at its step; until then it watches.
    pub fn with_branch(mut self, branch: Branch<'a>) -> Self {
        self.branch = Some(branch);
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

    /// The sensor's error that ended the flight, once.
    pub fn take_sensor_error(&mut self) -> Option<SensorError> {
        self.sensor_error.take()
    }

    /// Runs one control step; `None` once the flight has ended.
    pub fn step(&mut self) -> Option<StepRecord> {
        self.step_with(0.0, None)
    }

    /// Runs one control step with `extra_dps` added to the command flown (a perturbation:
    /// the commands recorded for agent and pilot stay as they decided) and, with a person at
    /// the stick, `stick_dps` as what they steer (none: hands off); `None` once the flight
    /// has ended, also when the sensor failed to give a frame (`take_sensor_error`).
    pub fn step_with(&mut self, extra_dps: f32, stick_dps: Option<f32>) -> Option<StepRecord> {
        if self.done {
            return None;
        }
        if self
            .branch
            .as_ref()
            .is_some_and(|b| b.at_step == self.summary.steps)
            && let Some(b) = self.branch.take()
        {
            self.hand_over(b.successor);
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
            if let Some(Branch {
                successor: Successor::Agent(next),
                ..
            }) = self.branch.as_mut()
            {
                next.reset();
            }
        }
        // Observe.
        self.frame = self.sensor.as_mut().map(|s| s.observe(world, &observed));
        if let Some(e) = self.sensor.as_mut().and_then(|s| s.take_error()) {
            self.sensor_error = Some(e);
            self.done = true;
            return None;
        }
        // Decide.
        let obs = Observation {
            t_s: observed.t_s,
            frame: self.frame.as_ref(),
        };
        let agent_dps = self
            .agent
            .as_mut()
            .map(|a| flight.clamp_command(a.command(&obs)));
        let pilot_dps = match self.person {
            // Alone, a person hands off holds the heading: that is their command too.
            true if agent_dps.is_none() => Some(flight.clamp_command(stick_dps.unwrap_or(0.0))),
            true => stick_dps.map(|c| flight.clamp_command(c)),
            false => self
                .pilot
                .as_mut()
                .map(|p| p.command(world, &observed, flight)),
        };
        // A successor watches: it decides too, and nobody flies what it says.
        match self.branch.as_mut().map(|b| &mut b.successor) {
            Some(Successor::Agent(next)) => {
                next.command(&obs);
            }
            Some(Successor::Pilot(next)) => {
                next.command(world, &observed, flight);
            }
            Some(Successor::Person) | None => {}
        }
        let mut events = Vec::new();
        let control = match (agent_dps, &mut self.pilot) {
            (Some(_), _) if self.person => {
                let control = match pilot_dps {
                    Some(_) => Control::Pilot,
                    None => Control::Agent,
                };
                match (self.supervision.control, control) {
                    (Control::Agent, Control::Pilot) => {
                        self.summary.interventions += 1;
                        events.push(Event::Takeover);
                    }
                    (Control::Pilot, Control::Agent) => events.push(Event::Handback),
                    _ => {}
                }
                self.supervision.control = control;
                control
            }
            (Some(_), Some(_)) if !self.pilot_takes_over => Control::Agent,
            (Some(agent), Some(pilot)) => {
                let agent_unsafe =
                    pilot.judges_unsafe(world, &observed, agent, self.supervision.control, flight);
                let p = &pilot.profile;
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
        let decided_dps = match control {
            Control::Agent => agent_dps,
            Control::Pilot => pilot_dps,
        }
        .unwrap_or(0.0);
        let executed_dps = if extra_dps == 0.0 {
            decided_dps
        } else {
            flight.clamp_command(decided_dps + extra_dps)
        };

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
        if let Some(Branch {
            successor: Successor::Pilot(next),
            ..
        }) = self.branch.as_mut()
        {
            next.reset();
        }
        self.reset_agent = true;
    }

    /// The successor takes the flight: a controller replaces the agent, a pilot flies alone.
    fn hand_over(&mut self, successor: Successor<'a>) {
        match successor {
            Successor::Agent(next) => self.agent = Some(next),
            Successor::Pilot(next) => {
                self.agent = None;
                self.pilot = Some(*next);
                self.pilot_takes_over = true;
                self.person = false;
            }
            Successor::Person => {
                self.pilot = None;
                self.person = true;
            }
        }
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
