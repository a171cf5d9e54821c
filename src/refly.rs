//! Re-fly from here: a recorded flight is re-simulated from the metadata its recording
//! carries (map, configuration, controller and weights, pilot) up to a chosen time, where
//! another controller or a pilot takes over. The original and the branch go side by side
//! into one recording on the same time axis.
//!
//! The state at the branch is the re-simulated one, checked against the recorded UAV
//! positions step by step: a recording that its metadata cannot reproduce (made by another
//! rivernav, or with weights that changed since) is refused rather than branched from a
//! state it never had.

use std::path::{Path, PathBuf};

use crate::episode::{FlightMeta, Summary};
use crate::inspect::{ReadError, Recording};
use crate::pilot::{Pilot, PilotProfile, UnknownPilot};
use crate::policy::{ControllerError, ControllerKind, ControllerSpec, Loaded};
use crate::record::{RecordError, RrdFile, compare_blueprint, log_summary_table, map_xy, schema};
use crate::runner::{EachStep, FlightRun, Flown, HookError, RecordInto, RunError, Scenario};
use crate::world::World;

/// How far a re-simulated position may lie from the recorded one, m (recordings store
/// positions as 32-bit floats, so a faithful re-simulation matches them exactly).
const POSITION_TOLERANCE_M: f32 = 1e-3;

/// Who flies the branch.
#[derive(Debug, Clone, PartialEq)]
pub enum Successor {
    /// A controller, in the agent's place (the original's pilot, if any, keeps watching).
    Controller(ControllerSpec),
    /// A pilot, flying alone.
    Pilot(PilotProfile),
}

impl Successor {
    /// A controller name (`e2e`, `onnx:MODEL.onnx`, …) or `pilot:NAME` (expert, beginner,
    /// a Table 2 number).
    pub fn parse(text: &str) -> Result<Self, ReflyError> {
        match text.strip_prefix("pilot:") {
            Some(name) => Ok(Self::Pilot(PilotProfile::named(name)?)),
            None => Ok(Self::Controller(ControllerSpec::parse(text)?)),
        }
    }

    /// Its name in flight ids.
    pub fn id(&self) -> String {
        match self {
            Self::Controller(c) => c.id(),
            Self::Pilot(p) => p.name.clone(),
        }
    }
}

/// A flight cannot be re-flown.
#[derive(Debug, thiserror::Error)]
pub enum ReflyError {
    /// The recording could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// No flight of that name.
    #[error("'{}' has no flight '{flight}': its flights are {}", path.display(), if available.is_empty() { "none".to_string() } else { available.join(", ") })]
    NoFlight {
        /// The recording.
        path: PathBuf,
        /// What was asked for.
        flight: String,
        /// The flights it has.
        available: Vec<String>,
    },
    /// The recording holds several flights and none was named.
    #[error("'{}' holds several flights ({}): name one with --flight", path.display(), available.join(", "))]
    WhichFlight {
        /// The recording.
        path: PathBuf,
        /// The flights it has.
        available: Vec<String>,
    },
    /// The flight cannot be re-simulated.
    #[error("flight '{flight}' in '{}' cannot be re-simulated: {reason}", path.display())]
    NotResimulable {
        /// The recording.
        path: PathBuf,
        /// The flight.
        flight: String,
        /// Why.
        reason: String,
    },
    /// The time is outside the flight.
    #[error(
        "flight '{flight}' lasted {end_s:.1} s: re-fly from a time in 0–{last_s:.1} s (got {at_s} s)"
    )]
    OutOfRange {
        /// The flight.
        flight: String,
        /// What was asked for, s.
        at_s: f32,
        /// The flight's length, s.
        end_s: f32,
        /// The last time a step starts, s.
        last_s: f32,
    },
    /// The re-simulation does not reproduce the recording.
    #[error(
        "re-simulating flight '{flight}' does not reproduce its recording: at step {step} (t = {t_s:.1} s) the UAV is {off_m:.3} m from where it was recorded, so its metadata (rivernav {version}, weights, pilot) no longer describes how it was flown"
    )]
    Diverged {
        /// The flight.
        flight: String,
        /// The first step that differs.
        step: u64,
        /// Its time, s.
        t_s: f32,
        /// How far off, m.
        off_m: f32,
        /// The rivernav that recorded it.
        version: String,
    },
    /// A controller could not be built.
    #[error(transparent)]
    Controller(Box<ControllerError>),
    /// An unknown pilot.
    #[error(transparent)]
    Pilot(#[from] UnknownPilot),
    /// A flight failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The output could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
}

impl From<ControllerError> for ReflyError {
    fn from(e: ControllerError) -> Self {
        Self::Controller(Box::new(e))
    }
}

/// A recorded flight, ready to re-simulate.
pub struct Origin {
    /// The recording.
    pub path: PathBuf,
    /// The flight's id.
    pub id: String,
    /// How it was flown.
    pub meta: FlightMeta,
    /// Its recorded outcome.
    pub summary: Summary,
    /// The recorded UAV position (map coordinates) at each step.
    recorded: Vec<(u64, [f32; 2])>,
}

impl Origin {
    /// Flight `flight` of the recording at `path` (none: its only flight).
    pub fn read(path: &Path, flight: Option<&str>) -> Result<Self, ReflyError> {
        let recording = Recording::read(path)?;
        let available = recording.flight_ids();
        let id = match flight {
            Some(f) if available.iter().any(|a| a == f) => f.to_string(),
            Some(f) => {
                return Err(ReflyError::NoFlight {
                    path: path.into(),
                    flight: f.into(),
                    available,
                });
            }
            None if available.len() == 1 => available[0].clone(),
            None => {
                return Err(ReflyError::WhichFlight {
                    path: path.into(),
                    available,
                });
            }
        };
        let refuse = |reason: &str| ReflyError::NotResimulable {
            path: path.into(),
            flight: id.clone(),
            reason: reason.into(),
        };
        let meta = recording.flight_meta(&id).ok_or_else(|| {
            refuse("the recording carries no re-simulation metadata for it (flights/<id>/meta)")
        })?;
        if meta.person {
            return Err(refuse(
                "a person flew it in the live app, and a person's commands are not re-simulated",
            ));
        }
        if meta.branch.is_some() {
            return Err(refuse(
                "it is itself a branch; re-fly its original flight instead",
            ));
        }
        let summary = recording
            .summary(&id)
            .ok_or_else(|| refuse("its recording was cut before the flight's summary"))?;
        let recorded = recording
            .points2d(&schema::flight_entity(&id, schema::UAV))
            .into_iter()
            .map(|(s, xy)| (s.step as u64, xy))
            .collect();
        Ok(Self {
            path: path.into(),
            id,
            meta,
            summary,
            recorded,
        })
    }

    /// The recorded UAV position at each step, world x and y, m.
    pub fn path(&self) -> Vec<[f32; 2]> {
        // The map's y runs south: `record::map_xy` mirrors world y.
        self.recorded.iter().map(|(_, [x, y])| [*x, -*y]).collect()
    }

    /// The step that starts at `at_s` (rounded to the control period), inside the flight.
    pub fn step_at(&self, at_s: f32) -> Result<u64, ReflyError> {
        let dt = self.meta.config.flight.control_dt_s;
        let steps = self.summary.steps;
        let last_s = steps.saturating_sub(1) as f32 * dt;
        let step = (at_s / dt).round();
        if !(at_s.is_finite() && step >= 0.0 && (step as u64) < steps) {
            return Err(ReflyError::OutOfRange {
                flight: self.id.clone(),
                at_s,
                end_s: self.summary.sim_time_s,
                last_s,
            });
        }
        Ok(step as u64)
    }

    /// The world, configuration and pilot it was flown with.
    pub fn scenario(&self) -> Scenario {
        Scenario::new(
            &self.meta.map,
            World::generate(&self.meta.map_spec),
            self.meta.config.clone(),
            self.meta.pilot.clone(),
        )
    }

    /// Its controller, built as it was flown (its weights checked against the recorded
    /// SHA-256); none when a pilot flew alone.
    pub fn controller(&self) -> Result<Option<Loaded>, ReflyError> {
        let Some(name) = &self.meta.controller else {
            return Ok(None);
        };
        let refuse = |reason: String| ReflyError::NotResimulable {
            path: self.path.clone(),
            flight: self.id.clone(),
            reason,
        };
        let spec = match &self.meta.controller_spec {
            Some(s) => s.clone(),
            None => ControllerKind::parse(name)
                .ok()
                .filter(|k| *k != ControllerKind::Onnx)
                .map(ControllerSpec::shipped)
                .ok_or_else(|| {
                    refuse(format!(
                        "its controller '{name}' was not recorded with the file it was built from"
                    ))
                })?,
        };
        let loaded = spec.load()?;
        if loaded.weights_sha256 != self.meta.weights_sha256 {
            return Err(refuse(format!(
                "the weights of '{name}' have changed since it was flown (recorded SHA-256 {}, now {})",
                self.meta.weights_sha256.as_deref().unwrap_or("none"),
                loaded.weights_sha256.as_deref().unwrap_or("none"),
            )));
        }
        Ok(Some(loaded))
    }

    /// The pilot that flew or watched it, as it started.
    pub fn pilot(&self) -> Option<Pilot> {
        self.meta
            .pilot
            .clone()
            .map(|p| Pilot::new(p, self.meta.config.seed))
    }

    /// The first step up to `until` whose re-simulated position (`positions`, world x and
    /// y per step) is not where the recording has the UAV.
    fn check(&self, positions: &[[f32; 2]], until: u64) -> Result<(), ReflyError> {
        for &(step, xy) in self.recorded.iter().filter(|(s, _)| *s <= until) {
            let Some(p) = positions.get(step as usize) else {
                continue;
            };
            let [x, y] = map_xy(p[0], p[1]);
            let off_m = ((x - xy[0]).powi(2) + (y - xy[1]).powi(2)).sqrt();
            if off_m.is_nan() || off_m > POSITION_TOLERANCE_M {
                return Err(ReflyError::Diverged {
                    flight: self.id.clone(),
                    step,
                    t_s: step as f32 * self.meta.config.flight.control_dt_s,
                    off_m,
                    version: self.meta.rivernav_version.clone(),
                });
            }
        }
        Ok(())
    }
}

/// What a re-flight gives.
pub struct Reflown {
    /// The branch's flight id in the output recording.
    pub branch_id: String,
    /// The step the branch starts at.
    pub at_step: u64,
    /// The original, re-simulated.
    pub original: Flown,
    /// The branch.
    pub branch: Flown,
    /// The recording written.
    pub out: PathBuf,
}

/// Re-flies `origin` from step `at_step` with `successor`, writing the original and the
/// branch side by side into `out`; `on_step` is called after each simulated step (for a
/// progress bar).
pub fn refly(
    origin: &Origin,
    at_step: u64,
    successor: &Successor,
    out: &Path,
    on_step: &mut dyn FnMut(),
) -> Result<Reflown, ReflyError> {
    let scenario = origin.scenario();
    // Build everything first, so that a missing model is refused before any output.
    let first = origin.controller()?;
    let next = match successor {
        Successor::Controller(c) => Some(c.load()?),
        Successor::Pilot(_) => None,
    };
    let t_s = at_step as f32 * origin.meta.config.flight.control_dt_s;
    let branch_id = format!("{}-from-{t_s:.1}s", successor.id());
    let views = |l: &Option<Loaded>| l.as_ref().map(|l| l.controller.views()).unwrap_or_default();
    let rrd = RrdFile::create(
        out,
        compare_blueprint(&[
            (origin.id.clone(), views(&first)),
            (branch_id.clone(), views(&next)),
        ]),
    )?;
    scenario.log_map(&rrd.stream)?;

    let fly = |id: &str,
               agent: Option<Loaded>,
               branch: Option<(Option<Loaded>, &Successor)>,
               on_step: &mut dyn FnMut()|
     -> Result<(Flown, Vec<[f32; 2]>), ReflyError> {
        let mut camera = scenario.camera().map_err(RunError::from)?;
        let hfov_deg = camera.params().hfov_deg;
        let mut run = FlightRun::new(&scenario.world, &scenario.map, scenario.config.clone())
            .sensor(&mut *camera);
        if let Some(a) = agent {
            run = run.loaded(a);
        }
        if let Some(p) = origin.pilot() {
            run = run.pilot(p);
        }
        run = match branch {
            Some((Some(loaded), _)) => run
                .branch_to_controller(at_step, loaded)
                .record_from(at_step),
            Some((None, Successor::Pilot(p))) => run
                .branch_to_pilot(at_step, Pilot::new(p.clone(), scenario.config.seed))
                .record_from(at_step),
            _ => run,
        };
        let mut positions = Vec::new();
        let mut keep = EachStep(|s: &crate::runner::StepView<'_>| -> Result<(), HookError> {
            positions.push([s.record.position[0], s.record.position[1]]);
            on_step();
            Ok(())
        });
        let flown = run
            .record(RecordInto::Stream {
                stream: &rrd.stream,
                id: id.to_string(),
                hfov_deg,
            })
            .hook(&mut keep)
            .run()?;
        Ok((flown, positions))
    };
    let (original, positions) = fly(&origin.id, first, None, on_step)?;
    origin.check(&positions, origin.summary.steps)?;
    let (branch, positions) = fly(
        &branch_id,
        origin.controller()?,
        Some((next, successor)),
        on_step,
    )?;
    origin.check(&positions, at_step)?;
    log_summary_table(
        &rrd.stream,
        &format!(
            "{} on {}, and {} from {t_s:.1} s",
            origin.id,
            scenario.map,
            successor.id()
        ),
        &[
            (origin.id.clone(), original.summary.clone()),
            (branch_id.clone(), branch.summary.clone()),
        ],
    )?;
    let out = rrd.finish()?;
    Ok(Reflown {
        branch_id,
        at_step,
        original,
        branch,
        out,
    })
}
