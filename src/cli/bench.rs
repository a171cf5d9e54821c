//! `rivernav bench …`: measured figures for the closing notes (run in release mode).

use clap::{Args, Subcommand};
use rivernav::bench::{
    BenchStats, KILL_TARGETS, bench_camera, bench_controllers, bench_dagger, bench_kills,
    bench_record, bench_sim,
};
use rivernav::camera::{Camera, CameraParams, MAX_VIEWS};
use rivernav::pilot::PilotProfile;
use rivernav::policy::{ControllerKind, ControllerSpec, VAE_ENCODER_FILE, assets_dir};
use serde_json::json;

/// Benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Control steps per second of the simulation core on one thread.
    Sim(SimArgs),
    /// Camera frames per second at 320×240, including readback, and the adapter.
    Camera(CameraArgs),
    /// Processing time per frame of each shipped controller (resizing and, for ridge, the
    /// features included), on one thread and on all, mean ± std; for the two networks also
    /// the network alone on frames already 64×64 (as onnxruntime is timed).
    Controllers(ControllersArgs),
    /// Wall time of one DAgger iteration per controller (demonstrations, then one agent
    /// iteration on the maps), split into rendering, features, inference, simulation,
    /// retraining and I/O.
    Dagger(DaggerBenchArgs),
    /// What recording costs: one flight headless, then the same flight recorded with camera,
    /// Grad-CAM and reconstruction, alternately `--repeats` times; median wall times,
    /// overhead and the `.rrd` size.
    Record(RecordArgs),
    /// How a recording is laid out on disk and how fast it reads back: size, chunks
    /// (against the entity-per-chunk lower bound), rows, and the median time to decode it.
    Read(ReadArgs),
    /// The live pilot app (needs a display; under Xvfb on the software driver here): a
    /// controller flies for `--steps` steps at 10 Hz while the window draws; how late the
    /// steps start against the schedule, and the window's frame times, as percentiles.
    Pilot(PilotBenchArgs),
    /// Crash safety: kills `dagger`, `experiment paper` (smoke scale) and a recorded `fly`
    /// with SIGKILL at random moments, checks what each kill left, resumes, and compares the
    /// outcome with an uninterrupted run's: kills survived, samples or units lost.
    Kills(KillsArgs),
}

/// Flags of `bench kills`.
#[derive(Debug, Args)]
pub struct KillsArgs {
    /// What to kill: dagger, experiment, fly, or all.
    #[arg(long, default_value = "all")]
    target: String,
    /// Kills per target.
    #[arg(long, default_value_t = 50)]
    kills: usize,
    /// Seed of the kill moments.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Scratch folder (default: a new temporary one, removed afterwards).
    #[arg(long)]
    work: Option<std::path::PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Flags of `bench pilot`.
#[derive(Debug, Args)]
pub struct PilotBenchArgs {
    /// The map.
    #[arg(long, default_value = "map3")]
    map: String,
    /// The controller flying (its camera renders every step).
    #[arg(long, default_value = "vae", value_parser = super::controller_spec)]
    controller: ControllerSpec,
    /// Steps flown (10 per second).
    #[arg(long, default_value_t = 300)]
    steps: u64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Flags of `bench read`.
#[derive(Debug, Args)]
pub struct ReadArgs {
    /// The recording (.rrd).
    file: std::path::PathBuf,
    /// Times it is read; the figure is their median.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Flags of `bench record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// The map (the default is 250 m long: about 1,250 control steps at 2 m/s).
    #[arg(long, default_value = "easy:summer:normal:seed=3:len=250")]
    map: String,
    /// The controller flying (the expert watches and takes over, so the flight is whole).
    #[arg(long, default_value = "vae", value_parser = super::controller_spec)]
    controller: ControllerSpec,
    /// Where to keep the recording (default: a scratch file, removed afterwards).
    #[arg(long)]
    keep: Option<std::path::PathBuf>,
    /// Headless and recorded runs, alternately; the figures are their medians.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Flags of `bench controllers`.
#[derive(Debug, Args)]
pub struct ControllersArgs {
    /// Commands to time per controller and thread setting (after a warm-up).
    #[arg(long, default_value_t = 200)]
    iterations: usize,
    /// Images per training-throughput run (two epochs at batch 64 on all threads, the second
    /// timed; 0: skip).
    #[arg(long, default_value_t = 640)]
    train_images: usize,
    /// Also time the same β-VAE's training in PyTorch with this Python (it needs `torch`;
    /// `tools/vae_training_peer.py`), on as many images and threads.
    #[arg(long, value_name = "PYTHON")]
    peer_python: Option<String>,
    /// Rounds of rivernav's β-VAE training against the peer's, the order swapped every
    /// other round; the median of their ratios is reported.
    #[arg(long, default_value_t = 1)]
    peer_rounds: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Flags of `bench dagger`.
#[derive(Debug, Args)]
pub struct DaggerBenchArgs {
    /// Controllers to time, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "ridge,e2e,vae", value_parser = super::learned_kind)]
    controllers: Vec<ControllerKind>,
    /// The pilot.
    #[arg(long, default_value = "11")]
    pilot: String,
    /// Control steps per flight.
    #[arg(long, default_value_t = 300)]
    steps: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Flags of `bench camera`.
#[derive(Debug, Args)]
pub struct CameraArgs {
    /// Frames to time (one view per submission; as many again in batches).
    #[arg(long, default_value_t = 2000)]
    frames: u32,
    /// Views per submission in the batched run (1–32; several UAVs' views drawn into one
    /// texture array and read back at once, as `Camera::render_batch` does).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=MAX_VIEWS as i64))]
    batch: u32,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Flags of `bench sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// Control steps to time per case without a pilot.
    #[arg(long, default_value_t = 2_000_000)]
    steps: u64,
    /// Control steps to time with the expert planner.
    #[arg(long, default_value_t = 100_000)]
    expert_steps: u64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Runs a benchmark.
pub fn run(cmd: &BenchCommand) -> anyhow::Result<()> {
    match cmd {
        BenchCommand::Sim(a) => sim(a),
        BenchCommand::Camera(a) => camera(a),
        BenchCommand::Controllers(a) => controllers(a),
        BenchCommand::Dagger(a) => dagger(a),
        BenchCommand::Record(a) => record(a),
        BenchCommand::Read(a) => read(a),
        BenchCommand::Pilot(a) => pilot(a),
        BenchCommand::Kills(a) => kills(a),
    }
}

/// `bench pilot`.
#[cfg(feature = "viewer")]
fn pilot(a: &PilotBenchArgs) -> anyhow::Result<()> {
    let args = super::pilot::PilotArgs::scripted(&a.map, a.controller.clone(), a.steps);
    let r = super::pilot::session(&args)?;
    let cpu = rivernav::cpu::Cpu::here();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "map": a.map, "controller": a.controller.id(), "steps": a.steps,
                "step_lateness_ms": r.lateness, "frame_ms": r.window.frame_ms,
                "frames": r.window.frames, "cpu": cpu,
            })
        );
    } else {
        println!(
            "pilot app, {} on {}, {} steps ({cpu})",
            a.controller.id(),
            a.map,
            a.steps
        );
        if let Some(p) = r.lateness {
            println!("  control loop: steps started late by {p}");
        }
        if let Some(p) = r.window.frame_ms {
            println!(
                "  window: frame time {p}, {:.0} frames/s at the median",
                1e3 / p.p50.max(1e-3)
            );
        }
    }
    Ok(())
}

/// `bench pilot` (this build has no window).
#[cfg(not(feature = "viewer"))]
fn pilot(_a: &PilotBenchArgs) -> anyhow::Result<()> {
    Err(super::NoWindow(
        "this rivernav was built without the `viewer` feature, which the pilot app needs".into(),
    )
    .into())
}

/// `bench read`.
fn read(a: &ReadArgs) -> anyhow::Result<()> {
    if a.repeats == 0 {
        anyhow::bail!("--repeats must be at least 1");
    }
    let mut times = Vec::new();
    let mut rec = None;
    for _ in 0..a.repeats {
        let t = std::time::Instant::now();
        rec = Some(rivernav::inspect::Recording::read(&a.file)?);
        times.push(t.elapsed().as_secs_f64());
    }
    let rec = rec.expect("read at least once");
    times.sort_by(f64::total_cmp);
    let read_s = times[times.len() / 2];
    let entities = rec.rows_per_entity();
    let rows: usize = entities.values().sum();
    let bytes = std::fs::metadata(&a.file)?.len();
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "file": a.file, "bytes": bytes, "chunks": rec.chunks.len(),
                "entities": entities.len(), "rows": rows, "read_s": read_s,
            })
        );
    } else {
        println!(
            "{}: {:.1} MB, {} chunks for {} entities ({:.1}× the one-chunk-per-entity bound), {rows} rows; read in {read_s:.3} s (median of {})",
            a.file.display(),
            bytes as f64 / 1e6,
            rec.chunks.len(),
            entities.len(),
            rec.chunks.len() as f64 / entities.len().max(1) as f64,
            a.repeats
        );
    }
    Ok(())
}

/// `bench kills`.
fn kills(a: &KillsArgs) -> anyhow::Result<()> {
    let targets: Vec<&str> = match a.target.as_str() {
        "all" => KILL_TARGETS.to_vec(),
        t if KILL_TARGETS.contains(&t) => vec![t],
        t => anyhow::bail!("unknown --target '{t}': use dagger, experiment, fly or all"),
    };
    if a.kills == 0 {
        anyhow::bail!("--kills must be at least 1");
    }
    let binary = std::env::current_exe()?;
    let work = a.work.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("rivernav-kills-{}", std::process::id()))
    });
    std::fs::create_dir_all(&work)?;
    let mut reports = Vec::new();
    for t in targets {
        let bar = indicatif::ProgressBar::new(a.kills as u64).with_style(
            indicatif::ProgressStyle::with_template(&format!(
                "killing {t} [{{bar:40}}] {{pos}}/{{len}} kills ({{elapsed}})"
            ))?
            .progress_chars("=> "),
        );
        let r = bench_kills(&binary, t, a.kills, a.seed, &work, &mut |k| {
            bar.set_position(k as u64)
        })?;
        bar.finish_and_clear();
        if !a.json {
            println!(
                "{t}: {} kills ({} after something was committed), {} left everything committed readable, {} lost, {} duplicated, outcome {} the uninterrupted run's ({:.1} s)",
                r.kills,
                r.with_data,
                r.consistent,
                r.lost,
                r.duplicated,
                if r.same_outcome {
                    "equal to"
                } else {
                    "DIFFERENT from"
                },
                r.reference_s
            );
        }
        reports.push(r);
    }
    if a.work.is_none() {
        let _ = std::fs::remove_dir_all(&work);
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&reports)?);
    }
    let bad: Vec<&str> = reports
        .iter()
        .filter(|r| !r.same_outcome || r.lost > 0 || r.duplicated > 0 || r.consistent < r.kills)
        .map(|r| r.target.as_str())
        .collect();
    if !bad.is_empty() {
        anyhow::bail!("kills lost or damaged data in: {}", bad.join(", "));
    }
    Ok(())
}

/// `bench record`.
fn record(a: &RecordArgs) -> anyhow::Result<()> {
    let path = match &a.keep {
        Some(p) => p.clone(),
        None => std::env::temp_dir().join(format!("rivernav-bench-{}.rrd", std::process::id())),
    };
    let result = bench_record(&a.map, &a.controller, &path, a.repeats);
    if a.keep.is_none() {
        let _ = std::fs::remove_file(&path);
    }
    let b = result?;
    let mb = b.rrd_bytes as f64 / 1e6;
    let name = a.controller.id();
    if a.json {
        let mut v = serde_json::to_value(&b)?;
        v["map"] = json!(a.map);
        v["controller"] = json!(name);
        v["rrd_mb"] = json!(mb);
        println!("{v}");
        return Ok(());
    }
    println!(
        "bench record ({name} on {}, {} steps, expert watching; medians of {} alternate runs)",
        a.map, b.steps, b.repeats
    );
    println!("  headless flight            {:>8.2} s", b.headless_s);
    println!(
        "  recorded flight            {:>8.2} s ({:+.0} %; runs: {})",
        b.recorded_s,
        b.overhead * 100.0,
        b.overheads
            .iter()
            .map(|o| format!("{:+.0} %", o * 100.0))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "    explanations (attention maps)            {:>6.2} s",
        b.explain_s
    );
    println!(
        "    logging (map, reconstruction, encoding, writing) {:>6.2} s",
        b.logging_s
    );
    println!(
        "  recording size             {mb:>8.1} MB ({:.1} kB per step)",
        b.rrd_bytes as f64 / 1e3 / b.steps.max(1) as f64
    );
    Ok(())
}

/// `bench controllers`.
fn controllers(a: &ControllersArgs) -> anyhow::Result<()> {
    let b = bench_controllers(
        a.iterations,
        a.train_images,
        (a.peer_python.as_deref(), a.peer_rounds),
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&b)?);
        return Ok(());
    }
    println!("bench controllers on {}", b.cpu);
    if let Some(t) = &b.training {
        println!(
            "training (batch 64, all threads, the second of two epochs): vae {:.0}, e2e {:.0}, head {:.0} images/s",
            t.vae_images_per_s, t.e2e_images_per_s, t.head_images_per_s
        );
        if let Some(p) = &b.peer {
            for r in &p.rounds {
                println!(
                    "  {} the same β-VAE in {} ({} threads): rivernav {:.0}, peer {:.0} images/s, {:.2}×",
                    if r.peer_first {
                        "peer first: "
                    } else {
                        "peer second:"
                    },
                    p.framework,
                    p.threads,
                    r.rivernav_images_per_s,
                    r.peer_images_per_s,
                    r.rivernav_images_per_s / r.peer_images_per_s
                );
            }
            println!(
                "  rivernav is {:.2}× the peer (median of {} rounds)",
                p.median_ratio,
                p.rounds.len()
            );
        }
    }
    println!(
        "{:>8} {:>8} {:>10} {:>8} {:>14}",
        "ctrl", "threads", "mean ms", "std ms", "network ms"
    );
    for r in &b.controllers {
        let network = r
            .network
            .map_or("-".to_string(), |n| format!("{:.3}", n.mean_ms));
        println!(
            "{:>8} {:>8} {:>10.3} {:>8.3} {:>14}",
            r.controller, r.threads, r.frame.mean_ms, r.frame.std_ms, network
        );
    }
    println!(
        "onnx:e2e runs on {}; onnx:vae on {}",
        b.onnx_runtime[0], b.onnx_runtime[1]
    );
    let row = |what: &str, s: &BenchStats| {
        println!("{what:<40} {:>8.3} ± {:.3} ms", s.mean_ms, s.std_ms);
    };
    row("features alone, one thread", &b.features[0]);
    row("features alone, all threads", &b.features[1]);
    row("stock candle batch 1: ResNet-8", &b.candle[0]);
    row("stock candle batch 1: β-VAE encoder + MLP", &b.candle[1]);
    row(
        "occlusion map (onnx:e2e), per explained frame",
        &b.occlusion[0],
    );
    row(
        "occlusion map (onnx:vae), per explained frame",
        &b.occlusion[1],
    );
    Ok(())
}

/// `bench dagger`.
fn dagger(a: &DaggerBenchArgs) -> anyhow::Result<()> {
    let pilot = PilotProfile::named(&a.pilot)?;
    let mut camera = Camera::new(CameraParams::default())?;
    let encoder = assets_dir()?.join(VAE_ENCODER_FILE);
    let scratch = std::env::temp_dir().join(format!("rivernav-bench-{}", std::process::id()));
    let rows = bench_dagger(
        &a.controllers,
        &pilot,
        a.steps,
        &mut camera,
        &encoder,
        &scratch,
    )?;
    let _ = std::fs::remove_dir_all(&scratch);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!(
        "{:>6} {:>4} {:>8} {:>8} {:>9} {:>10} {:>11} {:>9} {:>6} {:>7}",
        "ctrl",
        "iter",
        "wall s",
        "render",
        "features",
        "inference",
        "simulation",
        "training",
        "io",
        "samples"
    );
    for r in &rows {
        let t = &r.timings;
        println!(
            "{:>6} {:>4} {:>8.1} {:>8.1} {:>9.1} {:>10.1} {:>11.1} {:>9.1} {:>6.1} {:>7}",
            r.controller,
            r.iteration,
            t.total_s(),
            t.render_s,
            t.features_s,
            t.inference_s,
            t.simulation_s,
            t.training_s,
            t.io_s,
            r.new_samples,
        );
    }
    Ok(())
}

/// `bench sim`.
fn sim(args: &SimArgs) -> anyhow::Result<()> {
    let b = bench_sim(args.steps, args.expert_steps)?;
    if args.json {
        println!(
            "{}",
            json!({
                "threads": 1,
                "cases": {
                    "flight_and_checks": {"steps_per_s": b.flight_steps_per_s, "steps": args.steps},
                    "expert_pilot": {"steps_per_s": b.expert_steps_per_s, "steps": args.expert_steps},
                },
                "world_generation_ms": b.world_generation_ms,
            })
        );
    } else {
        println!("bench sim (one thread, map1–map6, 10 Hz control, 50 Hz integration)");
        println!(
            "  flight + failure checks  {:>12.0} steps/s",
            b.flight_steps_per_s
        );
        println!(
            "  with the expert planner  {:>12.0} steps/s",
            b.expert_steps_per_s
        );
        println!(
            "  world generation (map5)  {:>12.1} ms",
            b.world_generation_ms
        );
    }
    Ok(())
}

/// `bench camera`.
fn camera(args: &CameraArgs) -> anyhow::Result<()> {
    let b = bench_camera(args.frames, args.batch)?;
    if args.json {
        println!("{}", serde_json::to_string(&b)?);
    } else {
        let threads = b
            .lp_num_threads
            .as_ref()
            .map(|t| format!(", LP_NUM_THREADS={t}"))
            .unwrap_or_default();
        println!(
            "bench camera ({}×{}, map5, readback included) on {}{threads}",
            b.width, b.height, b.adapter
        );
        println!("  CPU: {}", b.cpu);
        println!("  one view per submission  {:>9.0} frames/s", b.fps);
        let views = format!("{} views per submission", b.batch_views);
        println!("  {views:<24} {:>9.0} frames/s", b.batch_fps);
    }
    Ok(())
}
