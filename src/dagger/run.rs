//! The DAgger loop (the paper's section 3.3). Iteration 0: the pilot flies every training
//! map from a seeded random start and its demonstrations train the first policy. Each
//! later iteration: the agent flies the maps while the pilot watches; the pilot's takeover
//! segments (classic mode: every frame, labelled by the pilot) join the aggregate and the
//! policy is retrained on all of it.
//!
//! Work is split into units, one flight per (iteration, map), then one training per
//! iteration. Each unit's result is committed atomically (a data set chunk, a weights
//! file); every unit is seeded from the run's seed, the iteration and the map, and reads
//! only committed results, so a killed run resumes with the units it had not committed and
//! ends with the same data set as an uninterrupted one.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::dataset::{self, ChunkHeader, DataSample, DatasetError, chunk_path};
use super::learner::{LearnError, Learner, TrainReport, TrainingBudget};
use super::person::Person;
use super::samples::{Keep, SampleKeeper, label_roughness};
use super::timing::{TimedCamera, Timings};
use super::trainer::TrainerCommand;
use crate::camera::{Camera, CameraError};
use crate::episode::{EpisodeConfig, FlightMetrics, OnFailure, Start, combine, random_start_m};
use crate::files::{FileError, partial_path, write_atomically};
use crate::pilot::{Pilot, PilotProfile};
use crate::policy::{ControllerKind, Loaded};
use crate::runner::{EachStep, FlightRun, HookError, RecordInto, StepView};
use crate::seed::unit_seed;
use crate::world::{World, resolve};

/// How the pilot's labels are gathered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// The paper's: the pilot takes over when the agent is about to fail; the takeover
    /// segments are the new data.
    Intervention,
    /// Classic DAgger: the agent flies throughout, the pilot labels every frame it sees.
    Classic,
}

/// A DAgger run's settings; stored as `run.json`, and a resumed run must match it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DaggerConfig {
    /// The controller type trained.
    pub controller: ControllerKind,
    /// The pilot.
    pub pilot: PilotProfile,
    /// DAgger iterations after iteration 0 (the paper: 3).
    pub iterations: u32,
    /// How labels are gathered.
    pub mode: Mode,
    /// The maps flown each iteration (default: the six training maps).
    pub maps: Vec<String>,
    /// Control steps per flight (10 per second).
    pub steps_per_flight: usize,
    /// Seed of every start, the pilot's noise and the training.
    pub seed: u64,
    /// Camera image size, pixels.
    pub camera_size: [u32; 2],
    /// How much each retraining does.
    pub budget: TrainingBudget,
    /// SHA-256 of the VAE's frozen encoder (vae only).
    pub encoder_sha256: Option<String>,
    /// The user's trainer (onnx only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trainer: Option<TrainerCommand>,
    /// A person flies live (`RunOptions::person`) instead of the simulated `pilot`, whose
    /// name then only labels the data.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub person: bool,
    /// Where each iteration's flights start.
    #[serde(default, skip_serializing_if = "Starts::is_same_stretch")]
    pub starts: Starts,
}

/// Where the flights of each iteration start on each map.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Starts {
    /// The same stretch every iteration, from a start drawn from the run's seed (as the
    /// paper's pilots flew each map again).
    #[default]
    SameStretch,
    /// A fresh start each iteration, drawn from `seed`, the iteration and the map only:
    /// every run with the same `seed` (every pilot of a study) flies the same starts
    /// (common random numbers).
    Fresh {
        /// The start sets' seed.
        seed: u64,
    },
}

impl Starts {
    fn is_same_stretch(&self) -> bool {
        *self == Starts::SameStretch
    }
}

/// What a run needs besides its settings.
pub struct RunOptions<'a> {
    /// The run's folder.
    pub out: &'a Path,
    /// Continue the run in `out` (else `out` must hold no run).
    pub resume: bool,
    /// Keep each flight as a recording under `out/recordings`.
    pub record: bool,
    /// The VAE's frozen encoder (vae only).
    pub encoder: &'a Path,
    /// The person flying live, when `DaggerConfig::person` says one does.
    pub person: Option<&'a dyn Person>,
}

/// What the loop reports as it goes.
#[derive(Debug)]
pub enum Progress<'a> {
    /// A unit's flight starts (or was found committed: `resumed`).
    Flight {
        /// Iteration.
        iteration: u32,
        /// Map.
        map: &'a str,
        /// Steps it will fly at most.
        steps: usize,
        /// Whether it was already committed.
        resumed: bool,
    },
    /// One control step flown.
    Step,
    /// Retraining starts (or was found committed: `resumed`).
    Training {
        /// Iteration.
        iteration: u32,
        /// Samples in the aggregate.
        samples: usize,
        /// Whether it was already committed.
        resumed: bool,
    },
    /// A minibatch was trained.
    Batch(&'a crate::nets::Progress),
    /// An iteration finished.
    Iteration(&'a IterationReport),
}

/// One iteration's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationReport {
    /// The iteration (0: the pilot's demonstrations).
    pub iteration: u32,
    /// Metrics per map, in the order flown.
    pub maps: Vec<(String, FlightMetrics)>,
    /// All maps together.
    pub combined: FlightMetrics,
    /// Samples this iteration added.
    pub new_samples: usize,
    /// Samples in the aggregate after it.
    pub total_samples: usize,
    /// How unsteady the pilot's labels of this iteration were (`label_roughness`), deg/s
    /// per step.
    #[serde(default)]
    pub label_roughness_dps: Option<f32>,
    /// The retraining (none when resumed without its report).
    pub training: Option<TrainReport>,
    /// Where the time went (units done in this process only).
    pub timings: Timings,
}

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum DaggerError {
    /// A bad setting.
    #[error("{0}")]
    Config(String),
    /// The output folder holds another run, or no run to resume.
    #[error("{}: {reason}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A file could not be written.
    #[error(transparent)]
    File(#[from] FileError),
    /// The data set is unusable.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// Training failed.
    #[error(transparent)]
    Learn(#[from] LearnError),
    /// The camera failed.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// A recording failed.
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    /// A flight stopped.
    #[error(transparent)]
    Run(#[from] crate::runner::RunError),
    /// A map could not be resolved.
    #[error(transparent)]
    Map(#[from] crate::world::SpecError),
    /// The live flight could not start (the pilot app was closed, say).
    #[error("the pilot app: {0}")]
    Person(HookError),
}

/// The data set folder of a run.
pub fn dataset_dir(out: &Path) -> PathBuf {
    out.join("dataset")
}

/// The weights folder of iteration `k`.
pub fn weights_dir(out: &Path, k: u32) -> PathBuf {
    out.join("weights").join(format!("iter-{k}"))
}

/// Runs (or resumes) DAgger; returns one report per iteration, 0 to `config.iterations`.
pub fn run(
    config: &DaggerConfig,
    options: &RunOptions<'_>,
    camera: &mut Camera,
    progress: &mut (dyn FnMut(Progress<'_>) + Send),
) -> Result<Vec<IterationReport>, DaggerError> {
    crate::threads::on_one_rayon_thread(|| {
        if config.maps.is_empty() {
            return Err(DaggerError::Config(
                "no maps to fly: name at least one".into(),
            ));
        }
        if config.person != options.person.is_some() {
            return Err(DaggerError::Config(match config.person {
                true => "a person flies this run, but no pilot app is open for them".into(),
                false => "a pilot app is open, but this run's pilot is simulated".into(),
            }));
        }
        if config.person && config.mode == Mode::Classic {
            return Err(DaggerError::Config(
                "a person cannot label every frame the agent sees: fly classic DAgger with a simulated pilot, or intervention mode live".into(),
            ));
        }
        if config.steps_per_flight == 0 {
            return Err(DaggerError::Config(
                "steps per flight must be at least 1".into(),
            ));
        }
        prepare_folder(config, options)?;
        let worlds = config
            .maps
            .iter()
            .map(|m| Ok(World::generate(&resolve(m)?)))
            .collect::<Result<Vec<_>, DaggerError>>()?;
        let mut learner =
            Learner::new(config.controller, options.encoder, config.trainer.as_ref())?;
        let data = dataset_dir(options.out);
        let mut aggregate: Vec<Vec<DataSample>> = Vec::new();
        let mut reports = Vec::new();
        for k in 0..=config.iterations {
            let mut timings = Timings::default();
            let mut maps = Vec::new();
            let mut new_samples = 0;
            let mut roughness = Vec::new();
            for (map, world) in config.maps.iter().zip(&worlds) {
                let path = chunk_path(&data, k, map);
                let t = Instant::now();
                let chunk = if path.exists() {
                    progress(Progress::Flight {
                        iteration: k,
                        map,
                        steps: config.steps_per_flight,
                        resumed: true,
                    });
                    let chunk = dataset::read_chunk(&path)?;
                    timings.io_s += t.elapsed().as_secs_f64();
                    (chunk.header, chunk.samples)
                } else {
                    let _ = std::fs::remove_file(partial_path(&path));
                    progress(Progress::Flight {
                        iteration: k,
                        map,
                        steps: config.steps_per_flight,
                        resumed: false,
                    });
                    let agent = match k {
                        0 => None,
                        _ => Some(learner.controller(&weights_dir(options.out, k - 1))?),
                    };
                    let flown = fly_unit(config, options, camera, world, map, k, agent, progress)?;
                    let t = Instant::now();
                    dataset::write_chunk(&path, &flown.0, &flown.1)?;
                    let mut header = flown.0;
                    header.timings.io_s += t.elapsed().as_secs_f64();
                    timings.add(&header.timings);
                    (header, flown.1)
                };
                new_samples += chunk.1.len();
                roughness.extend(label_roughness(&chunk.1).map(|r| (r, chunk.1.len())));
                maps.push((map.clone(), combine(&chunk.0.flights)));
                aggregate.push(chunk.1);
            }
            let total: usize = aggregate.iter().map(Vec::len).sum();
            let dir = weights_dir(options.out, k);
            let report_path = dir.join("train.json");
            let training = if learner.weights_in(&dir).exists() {
                progress(Progress::Training {
                    iteration: k,
                    samples: total,
                    resumed: true,
                });
                std::fs::read(&report_path)
                    .ok()
                    .and_then(|b| serde_json::from_slice(&b).ok())
            } else {
                progress(Progress::Training {
                    iteration: k,
                    samples: total,
                    resumed: false,
                });
                let previous = (k > 0).then(|| weights_dir(options.out, k - 1));
                if let (Some(prev), 0) = (&previous, new_samples) {
                    // Nothing new to learn from: retraining would only drift the policy.
                    learner.keep(prev, &dir)?;
                    Some(TrainReport {
                        samples: total,
                        loss: None,
                        seconds: 0.0,
                    })
                } else {
                    let report = learner.train(
                        &aggregate,
                        previous.as_deref().map(|p| learner.weights_in(p)).as_deref(),
                        &learner.weights_in(&dir),
                        &config.budget,
                        config.seed ^ u64::from(k).wrapping_mul(0x9e37_79b9),
                        format!(
                            "intervention-based DAgger aggregate: {total} samples labelled by the pilot"
                        ),
                        &mut |p| progress(Progress::Batch(p)),
                    )?;
                    timings.training_s += report.seconds;
                    Some(report)
                }
            };
            if let Some(r) = &training {
                write_json(&report_path, r)?;
            }
            let weight: usize = roughness.iter().map(|(_, n)| n).sum();
            let report = IterationReport {
                iteration: k,
                label_roughness_dps: (weight > 0).then(|| {
                    roughness.iter().map(|(r, n)| r * *n as f32).sum::<f32>() / weight as f32
                }),
                combined: combine(&maps.iter().map(|(_, m)| m.clone()).collect::<Vec<_>>()),
                maps,
                new_samples,
                total_samples: total,
                training,
                timings,
            };
            progress(Progress::Iteration(&report));
            reports.push(report);
            write_metrics(options.out, &reports)?;
        }
        Ok(reports)
    })
}

/// Checks the output folder: a new run needs it free of runs, a resumed one needs the same
/// settings. Writes `run.json` for a new run.
fn prepare_folder(config: &DaggerConfig, options: &RunOptions<'_>) -> Result<(), DaggerError> {
    let out = options.out;
    let run_json = out.join("run.json");
    let folder = |reason: String| DaggerError::Folder {
        path: out.to_path_buf(),
        reason,
    };
    if run_json.exists() {
        if !options.resume {
            return Err(folder(
                "already holds a DAgger run: pass --resume to continue it, or choose another --out"
                    .into(),
            ));
        }
        let stored: serde_json::Value = std::fs::read(&run_json)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .ok_or_else(|| folder("run.json is unreadable or corrupt".into()))?;
        // Through text, as stored, so that f32 settings compare as written.
        let now: serde_json::Value =
            serde_json::from_slice(&serde_json::to_vec(config).expect("settings serialise"))
                .expect("settings parse");
        if stored != now {
            let differ: Vec<String> = now
                .as_object()
                .into_iter()
                .flatten()
                .filter(|(k, v)| stored.get(k.as_str()) != Some(v))
                .map(|(k, _)| k.clone())
                .collect();
            return Err(folder(format!(
                "was started with other settings ({}); resume with the same flags or choose another --out",
                differ.join(", ")
            )));
        }
        return Ok(());
    }
    if options.resume
        && out.exists()
        && std::fs::read_dir(out)
            .map(|mut d| d.next().is_some())
            .unwrap_or(false)
    {
        return Err(folder(
            "holds no run.json, so there is no run to resume".into(),
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| folder(e.to_string()))?;
    write_json(&run_json, config)
}

/// Flies one unit: returns its chunk header and samples.
#[allow(clippy::too_many_arguments)]
fn fly_unit(
    config: &DaggerConfig,
    options: &RunOptions<'_>,
    camera: &mut Camera,
    world: &World,
    map: &str,
    k: u32,
    agent: Option<Loaded>,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<(ChunkHeader, Vec<DataSample>), DaggerError> {
    // The noise differs per iteration; the start as `config.starts` says.
    let seed = unit_seed(config.seed, k, map);
    let start_seed = match config.starts {
        Starts::SameStretch => unit_seed(config.seed, u32::MAX, map),
        Starts::Fresh { seed } => unit_seed(seed, k, map),
    };
    let start_m = random_start_m(
        world.river.length_m,
        (start_seed % 10_000) as f32 / 10_000.0,
    );
    let mut episode_config = EpisodeConfig {
        start: Start::At(start_m),
        seed,
        on_failure: OnFailure::Respawn,
        measure_clearance: options.record,
        ..EpisodeConfig::default()
    };
    let dt = episode_config.flight.control_dt_s;
    episode_config.max_time_s = Some(config.steps_per_flight as f32 * dt - dt / 2.0);
    let recording = match options.record {
        true => Some(RecordInto::file(
            options
                .out
                .join("recordings")
                .join(format!("iter-{k}-{map}.rrd")),
            &format!("{}-iter{k}", config.controller.name()),
            camera,
            world,
        )?),
        false => None,
    };
    let pilot = Pilot::new(config.pilot.at_iteration(k), seed);
    let has_agent = agent.is_some();
    let keep = match (has_agent, config.mode) {
        (false, _) | (true, Mode::Classic) => Keep::Labelled,
        (true, Mode::Intervention) => Keep::PilotFlown,
    };
    let mut keeper = SampleKeeper::new(
        &config.pilot.name,
        map,
        k,
        keep,
        config.controller.needs_features(),
        has_agent,
    );
    let mut inference_s = 0.0;
    let mut steps = EachStep(|s: &StepView<'_>| -> Result<(), HookError> {
        let ms = s.agent.and_then(|a| a.processing_ms()).unwrap_or(0.0);
        inference_s += f64::from(ms) / 1e3;
        progress(Progress::Step);
        Ok(())
    });
    let mut sensor = TimedCamera {
        camera,
        seconds: 0.0,
    };
    let mut live = match options.person {
        Some(person) => {
            let what = match has_agent {
                true => format!("{} flies, you take over", config.controller.name()),
                false => "you demonstrate".to_string(),
            };
            let title = format!(
                "DAgger iteration {k} of {}, {map}: {what}",
                config.iterations
            );
            Some(
                person
                    .flight(
                        &title,
                        world,
                        sensor.camera,
                        has_agent.then(|| config.controller.name()),
                    )
                    .map_err(DaggerError::Person)?,
            )
        }
        None => None,
    };
    let mut run = FlightRun::new(world, map, episode_config).sensor(&mut sensor);
    run = match (agent, config.mode, options.person.is_some()) {
        (None, _, true) => run.person(),
        (Some(a), _, true) => run.loaded(a).person(),
        (None, _, false) => run.pilot(pilot),
        (Some(a), Mode::Intervention, false) => run.loaded(a).pilot(pilot),
        (Some(a), Mode::Classic, false) => run.loaded(a).labelling_pilot(pilot),
    };
    if let Some(hook) = live.as_mut() {
        run = run.hook(hook.as_mut());
    }
    if let Some(r) = recording {
        run = run.record(r);
    }
    let flown = run.hook(&mut keeper).hook(&mut steps).run();
    if let Some(person) = options.person {
        person.ended(&match &flown {
            Ok(f) => format!(
                "flight done: {} takeover(s), {:.1} s flown by you",
                f.summary.interventions, f.summary.pilot_time_s
            ),
            Err(e) => format!("stopped: {e}; nothing from this flight was kept"),
        });
    }
    let flown = flown?;
    let timings = Timings {
        render_s: sensor.seconds,
        features_s: keeper.features_s,
        inference_s,
        simulation_s: (flown.wall_s
            - sensor.seconds
            - keeper.features_s
            - inference_s
            - flown.record_s)
            .max(0.0),
        training_s: 0.0,
        io_s: flown.record_s + flown.finish_s,
    };
    let samples = keeper.samples;
    let feature_len = samples.first().map_or(0, |s| s.features.len());
    if samples.iter().any(|s| s.features.len() != feature_len) {
        return Err(DaggerError::Config(format!(
            "{map}, iteration {k}: samples with and without features (the controller gave none)"
        )));
    }
    let header = ChunkHeader {
        format: 1,
        iteration: k,
        map: map.to_string(),
        pilot: config.pilot.name.clone(),
        controller: config.controller.name().to_string(),
        flights: vec![flown.metrics],
        timings,
        feature_len,
        samples: samples.iter().map(|s| s.meta.clone()).collect(),
    };
    Ok((header, samples))
}

/// Writes `value` as pretty JSON to `path`, atomically.
fn write_json(path: &Path, value: &impl Serialize) -> Result<(), DaggerError> {
    let json = serde_json::to_vec_pretty(value).expect("reports serialise");
    write_atomic(path, &json)
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DaggerError> {
    write_atomically(path, bytes)?;
    Ok(())
}

/// Writes `metrics.json` (the reports) and `metrics.csv` (one row per iteration and map,
/// and an `all` row per iteration).
fn write_metrics(out: &Path, reports: &[IterationReport]) -> Result<(), DaggerError> {
    write_json(&out.join("metrics.json"), &reports)?;
    let mut csv = String::from(
        "iteration,map,steps,time_s,pilot_time_s,intervention_rate,takeovers,crashes,distance_m,\
         agent_distance_m,distance_before_first_failure_m,distance_per_failure_m,processing_ms,\
         new_samples,total_samples\n",
    );
    for r in reports {
        let rows = r.maps.iter().map(|(m, x)| (m.as_str(), x, None)).chain([(
            "all",
            &r.combined,
            Some((r.new_samples, r.total_samples)),
        )]);
        for (map, m, samples) in rows {
            let (new, total) = samples.map_or((String::new(), String::new()), |(a, b)| {
                (a.to_string(), b.to_string())
            });
            csv.push_str(&format!(
                "{},{map},{},{:.1},{:.1},{:.4},{},{},{:.2},{:.2},{:.2},{:.2},{},{new},{total}\n",
                r.iteration,
                m.steps,
                m.time_s,
                m.pilot_time_s,
                m.intervention_rate,
                m.takeovers,
                m.crashes,
                m.distance_m,
                m.agent_distance_m,
                m.distance_before_first_failure_m,
                m.distance_per_failure_m,
                m.processing_ms.map_or(String::new(), |p| format!("{p:.3}")),
            ));
        }
    }
    write_atomic(&out.join("metrics.csv"), csv.as_bytes())
}
