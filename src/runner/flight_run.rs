//! `FlightRun`: one flight from its setup to its summary and metrics. Every flight in
//! rivernav (the command line's, the study's, DAgger's, the demonstrations, teach and
//! repeat, the benchmarks) goes through it.

use std::path::PathBuf;
use std::time::Instant;

use super::hook::{HookError, StepHook, StepView};
use super::recording::RecordInto;
use crate::episode::{
    Branch, BranchMeta, Episode, EpisodeConfig, FlightMeta, FlightMetrics, MetricsBuilder,
    Successor, Summary,
};
use crate::errors::error_chain;
use crate::observation::{Sensor, SensorError};
use crate::pilot::Pilot;
use crate::policy::{Controller, ControllerSpec, Loaded};
use crate::record::RecordError;
use crate::world::World;

/// Why a flight stopped before its end.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The camera failed; the flight stopped at that step (what was recorded is kept, with
    /// the failure in its events).
    #[error("the camera failed at step {step} of the flight")]
    Sensor {
        /// The step whose frame could not be rendered.
        step: u64,
        /// What the camera said.
        #[source]
        source: SensorError,
    },
    /// The controller failed (a model that errs or gives NaN); the flight stopped at that
    /// step (what was recorded is kept, with the failure in its events).
    #[error("the controller failed at step {step}: {reason}")]
    Agent {
        /// The step.
        step: u64,
        /// What the controller said.
        reason: String,
    },
    /// A step hook failed (writing a step log, say).
    #[error("at step {step} of the flight")]
    Hook {
        /// The step.
        step: u64,
        /// What the hook said.
        #[source]
        source: HookError,
    },
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The controller could not be built.
    #[error(transparent)]
    Controller(#[from] Box<crate::policy::ControllerError>),
    /// The camera could not start, or render the map.
    #[error(transparent)]
    Camera(#[from] crate::camera::CameraError),
}

/// A flight's outcome.
#[derive(Debug, Clone)]
pub struct Flown {
    /// What happened.
    pub summary: Summary,
    /// The paper's metrics of it.
    pub metrics: FlightMetrics,
    /// Wall time of the steps, s.
    pub wall_s: f64,
    /// Of it, computing the explanations (Grad-CAM, reconstruction) for the recording, s.
    pub explain_s: f64,
    /// Of it, handing steps to the recording, s.
    pub record_s: f64,
    /// Finishing the recording after the last step, s.
    pub finish_s: f64,
    /// The recording's file, when the flight had one of its own.
    pub recording: Option<PathBuf>,
    /// Why the agent gave up, when it ended the flight so (`Controller::gave_up`).
    pub gave_up: Option<String>,
}

/// Who watches the agent.
enum Watch {
    /// Takes over when the agent is about to fail (or flies alone without an agent).
    Supervises,
    /// Only says what it would fly (classic DAgger).
    Labels,
}

/// The agent and what it was built from.
struct Agent<'a> {
    controller: Box<dyn Controller + 'a>,
    weights_sha256: Option<String>,
    spec: Option<ControllerSpec>,
}

/// One flight, built up and then run: a world and a configuration; an agent, a pilot, or
/// an agent watched by a pilot; a sensor for what the agent sees; a recording; hooks.
pub struct FlightRun<'a> {
    world: &'a World,
    map: String,
    config: EpisodeConfig,
    agent: Option<Agent<'a>>,
    pilot: Option<(Pilot, Watch)>,
    person: bool,
    branch: Option<(Branch<'a>, BranchMeta)>,
    sensor: Option<&'a mut dyn Sensor>,
    recording: Option<RecordInto<'a>>,
    record_from: u64,
    hooks: Vec<&'a mut dyn StepHook>,
}

impl<'a> FlightRun<'a> {
    /// A flight over `world` (called `map` in recordings, as the user named it) that nobody
    /// flies yet.
    pub fn new(world: &'a World, map: &str, config: EpisodeConfig) -> Self {
        Self {
            world,
            map: map.to_string(),
            config,
            agent: None,
            pilot: None,
            person: false,
            branch: None,
            sensor: None,
            recording: None,
            record_from: 0,
            hooks: Vec::new(),
        }
    }

    /// Lets `agent` fly (watched by the pilot, if there is one).
    pub fn agent(mut self, agent: Box<dyn Controller + 'a>) -> Self {
        self.agent = Some(Agent {
            controller: agent,
            weights_sha256: None,
            spec: None,
        });
        self
    }

    /// Lets a loaded controller fly; what it was built from and its weights' SHA-256 go
    /// into the recording.
    pub fn loaded(mut self, loaded: Loaded) -> Self {
        self.agent = Some(Agent {
            controller: loaded.controller,
            weights_sha256: loaded.weights_sha256,
            spec: Some(loaded.spec),
        });
        self
    }

    /// Puts a person at the stick (the live app): a hook's `stick_dps` is what they steer,
    /// and while they steer they fly (no simulated pilot).
    pub fn person(mut self) -> Self {
        self.person = true;
        self.pilot = None;
        self
    }

    /// Re-flies from step `at_step` with a loaded controller in the agent's place (the
    /// pilot, if any, keeps watching); until then it watches the flight.
    pub fn branch_to_controller(mut self, at_step: u64, loaded: Loaded) -> Self {
        let meta = BranchMeta {
            at_step,
            controller: Some(loaded.controller.name().to_string()),
            controller_spec: Some(loaded.spec),
            weights_sha256: loaded.weights_sha256,
            pilot: None,
            person: false,
        };
        let successor = Successor::Agent(loaded.controller);
        self.branch = Some((Branch { at_step, successor }, meta));
        self
    }

    /// Re-flies from step `at_step` with `pilot` flying alone; until then it watches.
    pub fn branch_to_pilot(mut self, at_step: u64, pilot: Pilot) -> Self {
        let meta = BranchMeta {
            at_step,
            controller: None,
            controller_spec: None,
            weights_sha256: None,
            pilot: Some(pilot.profile.clone()),
            person: false,
        };
        let successor = Successor::Pilot(Box::new(pilot));
        self.branch = Some((Branch { at_step, successor }, meta));
        self
    }

    /// Re-flies from step `at_step` with a person at the stick in the watching pilot's
    /// place (the live app); the agent flies on until they steer.
    pub fn branch_to_person(mut self, at_step: u64) -> Self {
        let meta = BranchMeta {
            at_step,
            controller: None,
            controller_spec: None,
            weights_sha256: None,
            pilot: None,
            person: true,
        };
        self.branch = Some((
            Branch {
                at_step,
                successor: Successor::Person,
            },
            meta,
        ));
        self
    }

    /// Records only the steps from `step` on (a branch beside its original).
    pub fn record_from(mut self, step: u64) -> Self {
        self.record_from = step;
        self
    }

    /// Adds a pilot: it flies alone, or watches the agent and takes over.
    pub fn pilot(mut self, pilot: Pilot) -> Self {
        self.pilot = Some((pilot, Watch::Supervises));
        self
    }

    /// Adds a pilot that only labels: it says what it would fly at every step but never
    /// takes control from the agent.
    pub fn labelling_pilot(mut self, pilot: Pilot) -> Self {
        self.pilot = Some((pilot, Watch::Labels));
        self
    }

    /// Gives the flight a camera: its frames are what the agent sees and what the
    /// recording shows.
    pub fn sensor(mut self, sensor: &'a mut dyn Sensor) -> Self {
        self.sensor = Some(sensor);
        self
    }

    /// Records the flight (with the agent's explanations, which only a recorded flight
    /// computes).
    pub fn record(mut self, recording: RecordInto<'a>) -> Self {
        self.recording = Some(recording);
        self
    }

    /// Adds a hook, called at every step in the order added.
    pub fn hook(mut self, hook: &'a mut dyn StepHook) -> Self {
        self.hooks.push(hook);
        self
    }

    /// The re-simulation metadata of this flight.
    pub fn meta(&self) -> FlightMeta {
        let mut meta = FlightMeta::new(&self.map, &self.world.spec, &self.config);
        if let Some(a) = &self.agent {
            meta.controller = Some(a.controller.name().to_string());
            meta.controller_spec = a.spec.clone();
            meta.weights_sha256 = a.weights_sha256.clone();
        }
        meta.pilot = self.pilot.as_ref().map(|(p, _)| p.profile.clone());
        meta.person = self.person;
        meta.branch = self.branch.as_ref().map(|(_, m)| m.clone());
        meta
    }

    /// Flies to the end. A camera failure or a failing hook stops the flight with an
    /// error; the recording is finished first, so what was flown stays readable.
    pub fn run(self) -> Result<Flown, RunError> {
        let meta = self.meta();
        // A branch's recording shows what its successor shows.
        let views = match &self.branch {
            Some((
                Branch {
                    successor: Successor::Agent(a),
                    ..
                },
                _,
            )) => a.views(),
            Some((
                Branch {
                    successor: Successor::Pilot(_),
                    ..
                },
                _,
            )) => Default::default(),
            _ => self
                .agent
                .as_ref()
                .map(|a| a.controller.views())
                .unwrap_or_default(),
        };
        let FlightRun {
            world,
            config,
            agent,
            pilot,
            person,
            branch,
            sensor,
            recording,
            record_from,
            mut hooks,
            ..
        } = self;
        let mut sink = recording
            .map(|r| r.start(world, &meta, views))
            .transpose()?;
        let dt = config.flight.control_dt_s;
        let mut episode = Episode::new(world, config);
        if let Some(s) = sensor {
            episode = episode.with_sensor(s);
        }
        if let Some(a) = agent {
            episode = episode.with_agent(a.controller);
        }
        episode = match pilot {
            Some((p, Watch::Supervises)) => episode.with_pilot(p),
            Some((p, Watch::Labels)) => episode.with_labelling_pilot(p),
            None => episode,
        };
        if person {
            episode = episode.with_person();
        }
        if let Some((b, _)) = branch {
            episode = episode.with_branch(b);
        }
        let mut metrics = MetricsBuilder::new(dt);
        let (mut explain_s, mut record_s) = (0.0, 0.0);
        let mut failed = None;
        let mut gave_up = None;
        let started = Instant::now();
        loop {
            let next = episode.summary().steps;
            let extra: f32 = hooks.iter_mut().map(|h| h.perturbation_dps(next)).sum();
            let stick = hooks.iter_mut().find_map(|h| h.stick_dps(next));
            let Some(record) = episode.step_with(extra, stick) else {
                if let Some(source) = episode.take_sensor_error() {
                    failed = Some(RunError::Sensor { step: next, source });
                }
                break;
            };
            let processing_ms = episode.agent().and_then(|a| a.processing_ms());
            metrics.push(&record, processing_ms);
            if let Some(sink) = sink.as_mut().filter(|_| record.step >= record_from) {
                let t = Instant::now();
                let explanation = episode.explanation();
                explain_s += t.elapsed().as_secs_f64();
                let t = Instant::now();
                sink.recorder()
                    .record(&record, episode.frame(), explanation.as_ref())?;
                record_s += t.elapsed().as_secs_f64();
            }
            let view = StepView {
                record: &record,
                frame: episode.frame(),
                agent: episode.agent(),
            };
            if let Some(source) = hooks.iter_mut().find_map(|h| h.after_step(&view).err()) {
                failed = Some(RunError::Hook {
                    step: record.step,
                    source,
                });
                break;
            }
            if let Some(reason) = episode.agent().and_then(|a| a.failure()) {
                failed = Some(RunError::Agent {
                    step: record.step,
                    reason,
                });
                break;
            }
            gave_up = episode.agent().and_then(|a| a.gave_up());
            if gave_up.is_some() {
                break;
            }
        }
        let wall_s = started.elapsed().as_secs_f64();
        let summary = episode.summary().clone();
        drop(episode);
        let t = Instant::now();
        let stopped = failed.as_ref().map(|e| error_chain(e)).or(gave_up.clone());
        if let (Some(sink), Some(why)) = (sink.as_mut(), stopped) {
            sink.recorder()
                .stopped(summary.sim_time_s, summary.steps, &why)?;
        }
        let recording = sink.map(|s| s.finish(&summary)).transpose()?.flatten();
        if let Some(err) = failed {
            return Err(err);
        }
        Ok(Flown {
            metrics: metrics.finish(summary.distance_m),
            summary,
            wall_s,
            explain_s,
            record_s,
            finish_s: t.elapsed().as_secs_f64(),
            recording,
            gave_up,
        })
    }
}
