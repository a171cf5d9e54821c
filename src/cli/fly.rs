//! `rivernav fly` and `rivernav demo`: headless flights with a progress bar, a summary, and
//! optionally a Rerun recording and a JSONL step log.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rerun::RecordingStream;
use rivernav::camera::{Camera, CameraParams};
use rivernav::episode::{Episode, EpisodeConfig, FlightMeta, OnFailure, Start, Summary};
use rivernav::failure::FailureRules;
use rivernav::flight::FlightParams;
use rivernav::pilot::{Pilot, PilotProfile};
use rivernav::policy::load_controller;
use rivernav::record::{FlightRecorder, PendingFile, RrdFile, Views, flight_blueprint, log_map};
use rivernav::world::{World, resolve};
use serde_json::json;

/// Where, how high and how fast, who watches, and what counts as failure.
#[derive(Debug, Clone, Args)]
pub struct FlightOpts {
    /// Catalogue map (map1…map6, novel1, novel2) or spec DIFFICULTY[:THEME][:LIGHT][:seed=N].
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
    /// weights unless --weights). With --pilot, the pilot watches it and takes over.
    #[arg(long)]
    controller: Option<String>,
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

/// Flags of `demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Where to write the recording.
    #[arg(long, default_value = "recordings/demo.rrd")]
    out: PathBuf,
}

/// A validated world and configuration, ready to fly any number of flights.
pub struct Setup {
    /// The forward camera, created on first use.
    pub camera: std::cell::RefCell<Option<Camera>>,
    /// The map as given.
    pub map: String,
    /// The world.
    pub world: World,
    /// Episode configuration.
    pub config: EpisodeConfig,
    /// The pilot, if any.
    pub pilot: Option<PilotProfile>,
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
    pub fn setup(&self) -> anyhow::Result<Setup> {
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
        Ok(Setup {
            camera: Default::default(),
            map: self.map.clone(),
            world: World::generate(&spec),
            config,
            pilot,
        })
    }
}

/// One flight's outcome.
pub struct Flown {
    /// The flight's id in recordings (the controller's name, else the pilot's).
    pub id: String,
    /// What happened.
    pub summary: Summary,
    /// Wall time, s.
    pub wall_s: f64,
    /// Of it, computing the explanations (Grad-CAM, reconstruction) for the recording, s.
    pub explain_s: f64,
}

impl Setup {
    /// The camera (created on first use; a clear error names the missing driver).
    pub fn camera(&self) -> anyhow::Result<std::cell::RefMut<'_, Camera>> {
        let mut slot = self.camera.borrow_mut();
        if slot.is_none() {
            *slot = Some(Camera::new(CameraParams::default())?);
        }
        Ok(std::cell::RefMut::map(slot, |c| {
            c.as_mut().expect("created above")
        }))
    }

    /// Logs the map, with its rendered top-down view, into a recording.
    pub fn log_map(&self, rec: &RecordingStream) -> anyhow::Result<()> {
        let topdown = self.camera()?.topdown(&self.world, 2048)?;
        log_map(rec, &self.world, Some(&topdown))?;
        Ok(())
    }
    /// The flight id for a controller (or the pilot flying alone).
    pub fn flight_id(&self, controller: Option<&str>) -> String {
        controller
            .map(str::to_string)
            .or_else(|| self.pilot.as_ref().map(|p| p.name.clone()))
            .unwrap_or_else(|| "expert".into())
    }

    /// Flies once: `controller` (watched by the pilot, if any) or the pilot alone (the
    /// expert if none was named). Records into `rec` and `jsonl` when given.
    pub fn fly(
        &self,
        controller_name: Option<&str>,
        weights: Option<&Path>,
        rec: Option<&RecordingStream>,
        jsonl: Option<&mut dyn Write>,
        quiet: bool,
    ) -> anyhow::Result<Flown> {
        let id = self.flight_id(controller_name);
        let pilot = match (&self.pilot, controller_name) {
            (None, None) => Some(PilotProfile::expert()),
            (p, _) => p.clone(),
        };
        let loaded = controller_name
            .map(|n| load_controller(n, weights))
            .transpose()?;
        let meta = FlightMeta {
            rivernav_version: rivernav::VERSION.into(),
            map: self.map.clone(),
            map_spec: self.world.spec.clone(),
            config: self.config.clone(),
            controller: controller_name.map(str::to_string),
            weights_sha256: loaded.as_ref().and_then(|l| l.weights_sha256.clone()),
            pilot: pilot.clone(),
        };
        // The camera renders whenever a controller needs to see or a recording shows frames.
        let needs_camera = rec.is_some() || controller_name.is_some_and(|n| n != "straight");
        let mut camera = needs_camera.then(|| self.camera()).transpose()?;
        let mut episode = Episode::new(&self.world, self.config.clone());
        if let Some(cam) = camera.as_mut() {
            episode = episode.with_sensor(&mut **cam);
        }
        if let Some(p) = pilot {
            episode = episode.with_pilot(Pilot::new(p, self.config.seed));
        }
        if let Some(l) = loaded {
            episode = episode.with_agent(l.controller);
        }
        let hfov = CameraParams::default().hfov_deg;
        let mut recorder = rec
            .map(|r| FlightRecorder::new(r, &id, &meta, hfov))
            .transpose()?;
        let mut jsonl = jsonl;

        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(self.world.river.length_m as u64)
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{msg} [{bar:40}] {pos}/{len} m along the river ({elapsed})",
            )?
            .progress_chars("=> "),
        );
        bar.set_message(format!("{id} on {}", self.map));
        let started = Instant::now();
        let mut explain_s = 0.0;
        while let Some(step) = episode.step() {
            if let Some(r) = recorder.as_mut() {
                let t = Instant::now();
                let explanation = episode.explanation();
                explain_s += t.elapsed().as_secs_f64();
                r.record(&step, episode.frame(), explanation.as_ref())?;
            }
            if let Some(w) = jsonl.as_mut() {
                serde_json::to_writer(&mut **w, &step)?;
                w.write_all(b"\n")?;
            }
            bar.set_position(step.progress_m.max(0.0) as u64);
        }
        let wall_s = started.elapsed().as_secs_f64();
        bar.finish_and_clear();
        let summary = episode.summary().clone();
        drop(episode);
        if let Some(e) = camera.as_mut().and_then(|c| c.take_error()) {
            return Err(e).context("the camera failed during the flight");
        }
        if let Some(r) = recorder {
            r.finish(&summary)?;
        }
        Ok(Flown {
            id,
            summary,
            wall_s,
            explain_s,
        })
    }
}

/// The views a flight's recording shows: the camera always; network views for networks.
pub fn views(controller: Option<&str>) -> Views {
    Views {
        camera: true,
        network: matches!(controller, Some("e2e" | "vae")),
    }
}

/// Fails when a flight failed before `min` metres (the CI gate).
pub fn check_min_distance(flights: &[Flown], min: Option<f32>) -> anyhow::Result<()> {
    let Some(min) = min else { return Ok(()) };
    for f in flights {
        let d = f.summary.distance_before_first_failure_m;
        if d < min {
            let why = match f.summary.failures.first() {
                Some(fail) => format!("failed ({}) after {d:.1} m", fail.cause.name()),
                None => format!("stopped after {d:.1} m"),
            };
            bail!("flight '{}' {why}, before --min-distance {min} m", f.id);
        }
    }
    Ok(())
}

/// The summary as the JSON object scripts read.
pub fn summary_json(f: &Flown, map: &str) -> serde_json::Value {
    let s = &f.summary;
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
        "wall_s": f.wall_s,
        "steps_per_s": s.steps as f64 / f.wall_s.max(1e-9),
    })
}

/// Prints a human-readable summary.
pub fn print_summary(f: &Flown, map: &str) {
    let s = &f.summary;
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
        f.wall_s,
        s.steps as f64 / f.wall_s.max(1e-9)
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
    let setup = args.flight.setup()?;
    if let Some(name) = &args.controller {
        load_controller(name, args.weights.as_deref())?;
    }
    let id = setup.flight_id(args.controller.as_deref());
    let rrd = args
        .record
        .as_deref()
        .map(|p| RrdFile::create(p, flight_blueprint(&id, views(args.controller.as_deref()))))
        .transpose()?;
    let mut log = args.log.as_deref().map(StepLog::create).transpose()?;
    if let Some(f) = &rrd {
        setup.log_map(&f.stream)?;
    }
    let flown = setup.fly(
        args.controller.as_deref(),
        args.weights.as_deref(),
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
        println!("{}", summary_json(&flown, &setup.map));
    } else {
        print_summary(&flown, &setup.map);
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

/// `rivernav demo`: the controllers fly novel1 from one start under the expert's
/// supervision into `recordings/demo.rrd`, which then opens in the embedded viewer.
pub fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let setup = FlightOpts {
        pilot: Some("expert".into()),
        seed: 7,
        ..FlightOpts::on("novel1")
    }
    .setup()?;
    let names: Vec<&str> = DEMO_CONTROLLERS.to_vec();
    let flown = super::compare::fly_comparison(&setup, &names, &args.out, false)?;
    for f in &flown {
        print_summary(f, &setup.map);
    }
    let shown = args.out.display();
    open_in_viewer(&args.out, &format!("demo recording: {shown}"))
}

/// The controllers the demo compares.
const DEMO_CONTROLLERS: [&str; 3] = ["ridge", "e2e", "vae"];

/// Opens a recording in the embedded viewer, or says how to when there is no display.
#[cfg(feature = "viewer")]
fn open_in_viewer(path: &Path, what: &str) -> anyhow::Result<()> {
    if !rivernav::inspect::has_display() {
        println!(
            "{what}
no display here: open it with `rivernav view {}` on a machine with one",
            path.display()
        );
        return Ok(());
    }
    println!("{what} (opening the viewer)");
    rivernav::inspect::view(&[path.to_path_buf()], &Default::default())?;
    Ok(())
}

/// Says how to open a recording (this build has no viewer).
#[cfg(not(feature = "viewer"))]
fn open_in_viewer(path: &Path, what: &str) -> anyhow::Result<()> {
    println!(
        "{what}
this build has no viewer: open it with `rerun {}` (pip install rerun-sdk==0.36.3)",
        path.display()
    );
    Ok(())
}
