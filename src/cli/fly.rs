//! `rivernav fly` and `rivernav demo`: one headless flight with a progress bar, a summary,
//! and optionally a Rerun recording and a JSONL step log.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::episode::{
    Episode, EpisodeConfig, FlightMeta, OnFailure, Start, StepRecord, Summary,
};
use rivernav::flight::FlightParams;
use rivernav::pilot::{Pilot, PilotProfile};
use rivernav::policy::{Controller, Straight};
use rivernav::record::{FlightRecorder, PendingFile, RrdFile, flights_blueprint, log_map};
use rivernav::world::{World, resolve};
use serde_json::json;

/// Who flies, where, and how.
#[derive(Debug, Clone, Args)]
pub struct FlightOpts {
    /// Catalogue map (map1…map6, novel1, novel2) or spec DIFFICULTY[:THEME][:LIGHT][:seed=N].
    #[arg(long, default_value = "map1")]
    pub map: String,
    /// Pilot: expert, beginner, or a Table 2 number (1–15). Flies alone, or watches the controller.
    #[arg(long)]
    pub pilot: Option<String>,
    /// Controller flying the UAV: straight (holds 0 deg/s). With --pilot, the pilot watches it.
    #[arg(long)]
    pub controller: Option<String>,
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
}

/// Flags of `fly`.
#[derive(Debug, Args)]
pub struct FlyArgs {
    #[command(flatten)]
    flight: FlightOpts,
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

/// Flags of `demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Where to write the recording.
    #[arg(long, default_value = "recordings/demo.rrd")]
    out: PathBuf,
}

/// A flight ready to run.
pub struct Plan {
    /// The world.
    pub world: World,
    /// Episode configuration.
    pub config: EpisodeConfig,
    /// The pilot, if any.
    pub pilot: Option<PilotProfile>,
    /// The controller's name, if any.
    pub controller: Option<String>,
    /// Metadata for recordings.
    pub meta: FlightMeta,
}

impl FlightOpts {
    /// Validates the flags into a runnable plan.
    pub fn plan(&self) -> anyhow::Result<Plan> {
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
        let pilot = self.pilot.as_deref().map(PilotProfile::named).transpose()?;
        let controller = match self.controller.as_deref() {
            None => None,
            Some("straight") => Some("straight".to_string()),
            Some(other) => bail!("unknown controller '{other}': available: straight"),
        };
        // Nobody named: the expert flies.
        let pilot = if pilot.is_none() && controller.is_none() {
            Some(PilotProfile::expert())
        } else {
            pilot
        };
        let config = EpisodeConfig {
            flight,
            rules: rivernav::failure::FailureRules {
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
        };
        let world = World::generate(&spec);
        let meta = FlightMeta {
            rivernav_version: rivernav::VERSION.into(),
            map: self.map.clone(),
            map_spec: spec,
            config: config.clone(),
            controller: controller.clone(),
            weights_sha256: None,
            pilot: pilot.clone(),
        };
        Ok(Plan {
            world,
            config,
            pilot,
            controller,
            meta,
        })
    }
}

impl Plan {
    /// A label for the flight: the controller's name, else the pilot's.
    pub fn label(&self) -> String {
        self.controller
            .clone()
            .or_else(|| self.pilot.as_ref().map(|p| p.name.clone()))
            .unwrap_or_else(|| "flight".into())
    }

    /// Builds the episode.
    pub fn episode(&self) -> Episode<'_> {
        let mut e = Episode::new(&self.world, self.config.clone());
        if let Some(p) = &self.pilot {
            e = e.with_pilot(Pilot::new(p.clone(), self.config.seed));
        }
        if self.controller.is_some() {
            let agent: Box<dyn Controller> = Box::new(Straight { yaw_rate_dps: 0.0 });
            e = e.with_agent(agent);
        }
        e
    }
}

/// Runs a plan, writing the optional outputs; returns the summary and wall time.
pub fn fly(
    plan: &Plan,
    record: Option<&Path>,
    log: Option<&Path>,
    quiet: bool,
) -> anyhow::Result<(Summary, f64)> {
    let label = plan.label();
    let mut rrd = record
        .map(|p| RrdFile::create(p, flights_blueprint(std::slice::from_ref(&label))))
        .transpose()?;
    let mut recorder = match &rrd {
        Some(f) => {
            log_map(&f.stream, &plan.world)?;
            Some(FlightRecorder::new(&f.stream, &label, &plan.meta)?)
        }
        None => None,
    };
    let mut jsonl = log
        .map(|p| -> anyhow::Result<_> {
            let file = PendingFile::create(p)?;
            let writer = std::io::BufWriter::new(std::fs::File::create(file.partial_path())?);
            Ok((file, writer))
        })
        .transpose()?;

    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(plan.world.river.length_m as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} m along the river ({elapsed})")?
            .progress_chars("=> "),
    );
    bar.set_message(format!("{label} on {}", plan.meta.map));
    let started = Instant::now();
    let mut episode = plan.episode();
    let mut failure: Option<anyhow::Error> = None;
    while let Some(step) = episode.step() {
        if let Err(e) = write_step(
            &step,
            episode.frame(),
            recorder.as_mut(),
            jsonl.as_mut().map(|(_, w)| w),
        ) {
            failure = Some(e);
            break;
        }
        bar.set_position(step.progress_m.max(0.0) as u64);
    }
    let wall = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    if let Some(e) = failure {
        return Err(e);
    }
    let summary = episode.summary().clone();
    if let Some(r) = recorder.take() {
        r.finish(&summary)?;
    }
    if let Some(f) = rrd.take() {
        f.finish()?;
    }
    if let Some((file, mut w)) = jsonl.take() {
        w.flush()
            .with_context(|| format!("writing {}", file.partial_path().display()))?;
        drop(w);
        file.commit()?;
    }
    Ok((summary, wall))
}

fn write_step(
    step: &StepRecord,
    frame: Option<&rivernav::camera::Frame>,
    recorder: Option<&mut FlightRecorder<'_>>,
    jsonl: Option<&mut std::io::BufWriter<std::fs::File>>,
) -> anyhow::Result<()> {
    if let Some(r) = recorder {
        r.record(step, frame)?;
    }
    if let Some(w) = jsonl {
        serde_json::to_writer(&mut *w, step)?;
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// The summary as the JSON object scripts read.
pub fn summary_json(label: &str, map: &str, s: &Summary, wall_s: f64) -> serde_json::Value {
    json!({
        "flight": label,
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
        "wall_s": wall_s,
        "steps_per_s": s.steps as f64 / wall_s.max(1e-9),
    })
}

/// Prints a human-readable summary.
pub fn print_summary(label: &str, map: &str, s: &Summary, wall_s: f64) {
    let outcome = if s.finished {
        "reached the end"
    } else if s.failures.is_empty() {
        "stopped"
    } else {
        "failed"
    };
    println!("{label} on {map}: {outcome}");
    println!(
        "  distance      {:.1} m flown, {:.1} m along the river",
        s.distance_m, s.progress_m
    );
    println!("  failures      {}", s.failures.len());
    for f in &s.failures {
        println!(
            "    - {} at t = {:.1} s, ({:.1}, {:.1}) m, {:.1} m along the river",
            f.cause.name(),
            f.t_s,
            f.position.x,
            f.position.y,
            f.progress_m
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
        wall_s,
        s.steps as f64 / wall_s.max(1e-9)
    );
}

/// `rivernav fly`.
pub fn run(args: &FlyArgs) -> anyhow::Result<()> {
    let plan = args.flight.plan()?;
    let (summary, wall) = fly(
        &plan,
        args.record.as_deref(),
        args.log.as_deref(),
        args.json,
    )?;
    let label = plan.label();
    if args.json {
        println!("{}", summary_json(&label, &args.flight.map, &summary, wall));
    } else {
        print_summary(&label, &args.flight.map, &summary, wall);
        if let Some(p) = &args.record {
            println!(
                "  recording     {} (open with: rerun {})",
                p.display(),
                p.display()
            );
        }
    }
    Ok(())
}

/// `rivernav demo`: the expert flies map3; the recording goes to `recordings/demo.rrd`.
pub fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let opts = FlightOpts {
        map: "map3".into(),
        pilot: Some("expert".into()),
        controller: None,
        seed: 7,
        height: 5.0,
        speed: 2.0,
        start: "start".into(),
        leave_river_fails: false,
        respawn: false,
    };
    let plan = opts.plan()?;
    let (summary, wall) = fly(&plan, Some(&args.out), None, false)?;
    print_summary(&plan.label(), &opts.map, &summary, wall);
    println!(
        "  recording     {} (open with: rerun {})",
        args.out.display(),
        args.out.display()
    );
    Ok(())
}
