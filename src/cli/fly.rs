//! `rivernav fly`: a headless flight with a progress bar and a summary, and optionally a
//! Rerun recording and a JSONL step log.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rerun::RecordingStream;
use rivernav::episode::{EpisodeConfig, OnFailure, Start};
use rivernav::failure::FailureRules;
use rivernav::files::PendingFile;
use rivernav::flight::FlightParams;
use rivernav::pilot::PilotProfile;
use rivernav::policy::ControllerSpec;
use rivernav::record::{RrdFile, flight_blueprint};
use rivernav::runner::{EachStep, Flown, HookError, Scenario, StepHook, StepView};
use rivernav::world::{World, resolve};
use serde_json::json;
use sha2::{Digest, Sha256};

/// Where, how high and how fast, who watches, and what counts as failure.
#[derive(Debug, Clone, Args)]
pub struct FlightOpts {
    /// Catalogue map (map1…map6, novel1, novel2), one under another light (novel1:dark), or spec DIFFICULTY[:THEME][:LIGHT][:seed=N].
    #[arg(long, default_value = "map1")]
    pub map: String,
    /// Pilot: expert, beginner, or a Table 2 number (1–15). Flies alone, or watches the controller.
    #[arg(long)]
    pub pilot: Option<String>,
    /// Seed of altitude noise, random starts and pilot noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Flight height above the water, m (1–20; the paper tests 3, 5, 7, 9).
    #[arg(long, default_value_t = 5.0)]
    pub height: f32,
    /// Forward speed, m/s (0.5–5).
    #[arg(long, default_value_t = 2.0)]
    pub speed: f32,
    /// Start: `start` (the river's start), `random` (seeded), or a distance along the river in m.
    #[arg(long, default_value = "start")]
    pub start: String,
    /// Count leaving the water as a failure (the height experiment).
    #[arg(long)]
    pub leave_river_fails: bool,
    /// Keep flying after a failure (the UAV is put back in the corridor).
    #[arg(long)]
    pub respawn: bool,
    /// Exit non-zero when a flight fails before this many metres (the recording is written anyway).
    #[arg(long, value_name = "M")]
    pub min_distance: Option<f32>,
}

/// Flags of `fly`.
#[derive(Debug, Args)]
pub struct FlyArgs {
    #[command(flatten)]
    flight: FlightOpts,
    /// Controller flying the UAV: straight (holds 0 deg/s), ridge, e2e or vae (shipped
    /// weights unless --weights), or your ONNX model: onnx:MODEL.onnx (docs/onnx.md). With
    /// --pilot, the pilot watches it and takes over.
    #[arg(long, value_parser = super::controller_spec)]
    controller: Option<ControllerSpec>,
    /// Weights to fly instead of the shipped ones (for vae: the MLP head; its encoder
    /// `vae.safetensors` is taken from the same folder when there is one).
    #[arg(long, requires = "controller")]
    weights: Option<PathBuf>,
    /// Write a Rerun recording here (.rrd).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Write one JSON object per step here (.jsonl).
    #[arg(long)]
    log: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

impl FlightOpts {
    /// The defaults of the flags, on `map`: 5 m, 2 m/s, from the river's start, seed 0,
    /// no pilot, stop at the first failure.
    pub fn on(map: &str) -> Self {
        Self {
            map: map.into(),
            pilot: None,
            seed: 0,
            height: 5.0,
            speed: 2.0,
            start: "start".into(),
            leave_river_fails: false,
            respawn: false,
            min_distance: None,
        }
    }

    /// Validates the flags.
    pub fn scenario(&self) -> anyhow::Result<Scenario> {
        let spec = resolve(&self.map)?;
        let flight = FlightParams {
            height_m: self.height,
            speed_mps: self.speed,
            ..Default::default()
        };
        flight.validate().context("bad flight parameters")?;
        let start = match self.start.as_str() {
            "start" => Start::RiverStart,
            "random" => Start::Random,
            s => match s.parse::<f32>() {
                Ok(m) if m.is_finite() && (0.0..=spec.length_m).contains(&m) => Start::At(m),
                _ => bail!(
                    "bad --start '{s}': use start, random, or a distance along the river in 0–{} m",
                    spec.length_m
                ),
            },
        };
        if let Some(m) = self.min_distance
            && !(m.is_finite() && m >= 0.0)
        {
            bail!("bad --min-distance {m}: use a distance in metres ≥ 0");
        }
        let pilot = self.pilot.as_deref().map(PilotProfile::named).transpose()?;
        let config = EpisodeConfig {
            flight,
            rules: FailureRules {
                leave_river_fails: self.leave_river_fails,
                ..Default::default()
            },
            start,
            seed: self.seed,
            max_time_s: None,
            on_failure: if self.respawn {
                OnFailure::Respawn
            } else {
                OnFailure::Stop
            },
            measure_clearance: true,
        };
        Ok(Scenario::new(
            &self.map,
            World::generate(&spec),
            config,
            pilot,
        ))
    }
}

/// One flight's outcome, under its id in recordings.
pub struct Flight {
    /// The flight's id (the controller's name, else the pilot's).
    pub id: String,
    /// What happened.
    pub flown: Flown,
    /// SHA-256 of every step's position and executed command, bit for bit: equal hashes
    /// are the same flight.
    pub trajectory_sha256: String,
}

/// Flies `controller` (or the pilot alone) once, with a progress bar unless `quiet`,
/// recording into `stream` and logging each step to `jsonl` when given.
pub fn fly(
    scenario: &Scenario,
    controller: Option<&ControllerSpec>,
    stream: Option<&RecordingStream>,
    jsonl: Option<&mut dyn Write>,
    quiet: bool,
) -> anyhow::Result<Flight> {
    let id = scenario.flight_id(controller);
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(scenario.world.river.length_m as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} m along the river ({elapsed})")?
            .progress_chars("=> "),
    );
    bar.set_message(format!("{id} on {}", scenario.map));
    let mut trace = Sha256::new();
    let mut progress = EachStep(|s: &StepView<'_>| -> Result<(), HookError> {
        bar.set_position(s.record.progress_m.max(0.0) as u64);
        for v in s.record.position {
            trace.update(v.to_bits().to_le_bytes());
        }
        trace.update(s.record.executed_dps.to_bits().to_le_bytes());
        Ok(())
    });
    let mut log = jsonl.map(|w| {
        EachStep(move |s: &StepView<'_>| -> Result<(), HookError> {
            serde_json::to_writer(&mut *w, s.record)?;
            w.write_all(b"\n")?;
            Ok(())
        })
    });
    let mut hooks: Vec<&mut dyn StepHook> = vec![&mut progress];
    if let Some(l) = log.as_mut() {
        hooks.push(l);
    }
    let flown = scenario
        .fly(controller, stream, hooks)
        .with_context(|| format!("flying {id} on {}", scenario.map))?;
    bar.finish_and_clear();
    let trajectory_sha256 = format!("{:x}", trace.finalize());
    Ok(Flight {
        id,
        flown,
        trajectory_sha256,
    })
}

/// Fails when a flight failed before `min` metres (the CI gate).
pub fn check_min_distance(flights: &[Flight], min: Option<f32>) -> anyhow::Result<()> {
    let Some(min) = min else { return Ok(()) };
    for f in flights {
        let d = f.flown.summary.distance_before_first_failure_m;
        if d < min {
            let why = match f.flown.summary.failures.first() {
                Some(fail) => format!("failed ({}) after {d:.1} m", fail.cause.name()),
                None => format!("stopped after {d:.1} m"),
            };
            bail!("flight '{}' {why}, before --min-distance {min} m", f.id);
        }
    }
    Ok(())
}

/// The summary as the JSON object scripts read.
pub fn summary_json(f: &Flight, map: &str) -> serde_json::Value {
    let s = &f.flown.summary;
    json!({
        "flight": f.id,
        "map": map,
        "distance_m": s.distance_m,
        "progress_m": s.progress_m,
        "finished": s.finished,
        "failures": s.failures.iter().map(|f| json!({
            "cause": f.cause.name(), "t_s": f.t_s, "x_m": f.position.x, "y_m": f.position.y, "progress_m": f.progress_m,
        })).collect::<Vec<_>>(),
        "interventions": s.interventions,
        "pilot_time_s": s.pilot_time_s,
        "distance_before_first_failure_m": s.distance_before_first_failure_m,
        "steps": s.steps,
        "sim_time_s": s.sim_time_s,
        "wall_s": f.flown.wall_s,
        "steps_per_s": s.steps as f64 / f.flown.wall_s.max(1e-9),
        "trajectory_sha256": f.trajectory_sha256,
    })
}

/// Prints a human-readable summary.
pub fn print_summary(f: &Flight, map: &str) {
    let s = &f.flown.summary;
    let outcome = if s.finished {
        "reached the end"
    } else if s.failures.is_empty() {
        "stopped"
    } else {
        "failed"
    };
    println!("{} on {map}: {outcome}", f.id);
    println!(
        "  distance      {:.1} m flown, {:.1} m along the river",
        s.distance_m, s.progress_m
    );
    println!("  failures      {}", s.failures.len());
    for x in &s.failures {
        println!(
            "    - {} at t = {:.1} s, ({:.1}, {:.1}) m, {:.1} m along the river",
            x.cause.name(),
            x.t_s,
            x.position.x,
            x.position.y,
            x.progress_m
        );
    }
    println!(
        "  interventions {} ({:.1} s under pilot control)",
        s.interventions, s.pilot_time_s
    );
    println!(
        "  steps         {} ({:.1} s sim time)",
        s.steps, s.sim_time_s
    );
    println!(
        "  wall time     {:.3} s ({:.0} steps/s)",
        f.flown.wall_s,
        s.steps as f64 / f.flown.wall_s.max(1e-9)
    );
}

/// A JSONL step log being written (renamed into place when complete).
struct StepLog {
    file: PendingFile,
    writer: std::io::BufWriter<std::fs::File>,
}

impl StepLog {
    fn create(path: &Path) -> anyhow::Result<Self> {
        let file = PendingFile::create(path)?;
        let writer = std::io::BufWriter::new(std::fs::File::create(file.partial_path())?);
        Ok(Self { file, writer })
    }

    fn finish(mut self) -> anyhow::Result<()> {
        self.writer
            .flush()
            .with_context(|| format!("writing {}", self.file.partial_path().display()))?;
        drop(self.writer);
        self.file.commit()?;
        Ok(())
    }
}

/// `rivernav fly`.
pub fn run(args: &FlyArgs) -> anyhow::Result<()> {
    let scenario = args.flight.scenario()?;
    // Refuse bad weights before creating any output.
    let controller = args
        .controller
        .as_ref()
        .map(|c| c.with_weights(args.weights.as_deref()));
    let views = match &controller {
        Some(spec) => spec.load()?.controller.views(),
        None => Default::default(),
    };
    let id = scenario.flight_id(controller.as_ref());
    let rrd = args
        .record
        .as_deref()
        .map(|p| RrdFile::create(p, flight_blueprint(&id, views)))
        .transpose()?;
    let mut log = args.log.as_deref().map(StepLog::create).transpose()?;
    if let Some(f) = &rrd {
        scenario.log_map(&f.stream)?;
    }
    let flown = fly(
        &scenario,
        controller.as_ref(),
        rrd.as_ref().map(|f| &f.stream),
        log.as_mut().map(|l| &mut l.writer as &mut dyn Write),
        args.json,
    )?;
    if let Some(f) = rrd {
        f.finish()?;
    }
    if let Some(l) = log {
        l.finish()?;
    }
    if args.json {
        println!("{}", summary_json(&flown, &scenario.map));
    } else {
        print_summary(&flown, &scenario.map);
        if let Some(p) = &args.record {
            println!(
                "  recording     {} (open with: rivernav view {})",
                p.display(),
                p.display()
            );
        }
    }
    check_min_distance(std::slice::from_ref(&flown), args.flight.min_distance)
}
