//! `rivernav bench …`: measured figures for the closing notes (run in release mode).

use std::time::Instant;

use clap::{Args, Subcommand};
use rivernav::camera::{Camera, CameraParams, MAX_VIEWS};
use rivernav::episode::{Episode, EpisodeConfig, OnFailure, spawn_state};
use rivernav::flight::FlightParams;
use rivernav::pilot::{Pilot, PilotProfile};
use rivernav::policy::Straight;
use rivernav::world::{TRAINING_MAPS, World, resolve};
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
}

/// Flags of `bench record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// The map (the default is 250 m long: about 1,250 control steps at 2 m/s).
    #[arg(long, default_value = "easy:summer:normal:seed=3:len=250")]
    map: String,
    /// The controller flying (the expert watches and takes over, so the flight is whole).
    #[arg(long, default_value = "vae")]
    controller: String,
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
    /// Images per training-throughput run (one epoch at batch 64, all threads; 0: skip).
    #[arg(long, default_value_t = 640)]
    train_images: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Flags of `bench dagger`.
#[derive(Debug, Args)]
pub struct DaggerBenchArgs {
    /// Controllers to time, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = ["ridge".to_string(), "e2e".to_string(), "vae".to_string()])]
    controllers: Vec<String>,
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
    }
}

/// One headless and one recorded run of the same flight.
struct RecordPair {
    headless_s: f64,
    recorded_s: f64,
    explain_s: f64,
    bytes: u64,
    steps: u64,
    same_flight: bool,
}

impl RecordPair {
    fn overhead(&self) -> f64 {
        self.recorded_s / self.headless_s - 1.0
    }
}

/// The median of `values` (the mean of the middle two for an even count).
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => values[n / 2],
        _ => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

/// Flies the same flight headless and recorded, alternately `--repeats` times, and
/// compares (medians: these machines are shared and noisy).
fn record(a: &RecordArgs) -> anyhow::Result<()> {
    use super::fly::{FlightOpts, views};
    use rivernav::record::{RrdFile, flight_blueprint};
    if a.repeats == 0 {
        anyhow::bail!("--repeats must be at least 1");
    }
    let setup = FlightOpts {
        pilot: Some("expert".into()),
        seed: 1,
        ..FlightOpts::on(&a.map)
    }
    .setup()?;
    // Warm up: the scene, its shadow map and the controller's first run are not timed.
    {
        let state = spawn_state(&setup.world, 0.0, &setup.config.flight);
        setup.camera()?.render(&setup.world, &state)?;
    }
    let name = Some(a.controller.as_str());
    let path = match &a.keep {
        Some(p) => p.clone(),
        None => std::env::temp_dir().join(format!("rivernav-bench-{}.rrd", std::process::id())),
    };
    let mut pairs = Vec::with_capacity(a.repeats);
    for _ in 0..a.repeats {
        let headless = setup.fly(name, None, None, None, true)?;
        let started = Instant::now();
        let rrd = RrdFile::create(&path, flight_blueprint(&a.controller, views(name)))?;
        setup.log_map(&rrd.stream)?;
        let recorded = setup.fly(name, None, Some(&rrd.stream), None, true)?;
        rrd.finish()?;
        pairs.push(RecordPair {
            headless_s: headless.wall_s,
            recorded_s: started.elapsed().as_secs_f64(),
            explain_s: recorded.explain_s,
            bytes: std::fs::metadata(&path)?.len(),
            steps: recorded.summary.steps,
            same_flight: headless.summary.steps == recorded.summary.steps,
        });
    }
    if a.keep.is_none() {
        let _ = std::fs::remove_file(&path);
    }
    let med = |f: fn(&RecordPair) -> f64| median(pairs.iter().map(f).collect());
    let (headless_s, recorded_s) = (med(|p| p.headless_s), med(|p| p.recorded_s));
    let overhead = med(RecordPair::overhead);
    let explain_s = med(|p| p.explain_s);
    let logging_s = med(|p| p.recorded_s - p.headless_s - p.explain_s);
    let (bytes, steps) = (pairs[0].bytes, pairs[0].steps);
    let mb = bytes as f64 / 1e6;
    let same_flight = pairs.iter().all(|p| p.same_flight);
    if a.json {
        println!(
            "{}",
            json!({
                "map": a.map, "controller": a.controller, "steps": steps, "repeats": a.repeats,
                "headless_s": headless_s, "recorded_s": recorded_s,
                "overhead": overhead, "explain_s": explain_s, "logging_s": logging_s,
                "overheads": pairs.iter().map(RecordPair::overhead).collect::<Vec<_>>(),
                "rrd_bytes": bytes, "rrd_mb": mb, "same_flight": same_flight,
            })
        );
    } else {
        println!(
            "bench record ({} on {}, {steps} steps, expert watching; medians of {} alternate runs)",
            a.controller, a.map, a.repeats
        );
        println!("  headless flight            {headless_s:>8.2} s");
        println!(
            "  recorded flight            {recorded_s:>8.2} s ({:+.0} %; runs: {})",
            overhead * 100.0,
            pairs
                .iter()
                .map(|p| format!("{:+.0} %", p.overhead() * 100.0))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!("    explanations (Grad-CAM)                  {explain_s:>6.2} s");
        println!("    logging (map, reconstruction, encoding, writing) {logging_s:>6.2} s");
        println!(
            "  recording size             {mb:>8.1} MB ({:.1} kB per step)",
            bytes as f64 / 1e3 / steps.max(1) as f64
        );
    }
    Ok(())
}

/// Times the shipped controllers on synthetic 320×240 frames.
fn controllers(a: &ControllersArgs) -> anyhow::Result<()> {
    use rivernav::policy::{
        E2eController, RidgeController, RidgeFile, VaeController, bench_controller,
        synthetic_frames,
    };
    let assets = rivernav::policy::assets_dir();
    let frames = synthetic_frames();
    let small: Vec<_> = frames.iter().map(rivernav::policy::input_frame).collect();
    let mut rows = Vec::new();
    for (threads, label) in [(1, "one"), (0, "all")] {
        let mut ridge =
            RidgeController::new(RidgeFile::load(assets.join("ridge.safetensors"))?.model);
        ridge.set_threads(threads);
        let mut e2e = E2eController::load(assets.join("e2e.safetensors"))?;
        e2e.set_threads(threads);
        let mut vae = VaeController::load(
            assets.join("vae.safetensors"),
            assets.join("vae_head.safetensors"),
        )?;
        vae.set_threads(threads);
        let all: [(&str, &mut dyn rivernav::policy::Controller); 3] =
            [("ridge", &mut ridge), ("e2e", &mut e2e), ("vae", &mut vae)];
        for (name, c) in all {
            let s = bench_controller(c, &frames, a.iterations);
            let mut row = json!({"controller": name, "threads": label, "mean_ms": s.mean_ms, "std_ms": s.std_ms, "frames": a.iterations});
            if name != "ridge" {
                // The network alone, as onnxruntime is timed: frames already 64×64.
                let n = bench_controller(c, &small, a.iterations);
                row["network_mean_ms"] = json!(n.mean_ms);
                row["network_std_ms"] = json!(n.std_ms);
            }
            rows.push(row);
        }
    }
    let training = training_throughput(a.train_images)?;
    if a.json {
        let mut out = serde_json::Map::new();
        for name in ["ridge", "e2e", "vae"] {
            let of = |label: &str| {
                rows.iter()
                    .find(|r| r["controller"] == name && r["threads"] == label)
                    .cloned()
            };
            let mut entry = of("one").unwrap_or_default();
            entry["all_threads"] = of("all").unwrap_or_default();
            out.insert(name.into(), entry);
        }
        out.insert("training_images_per_s".into(), json!(training));
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        for (net, ips) in &training {
            println!("training {net}: {ips:.0} images/s (batch 64, all threads)");
        }
        println!(
            "{:>6} {:>8} {:>10} {:>8} {:>14}",
            "ctrl", "threads", "mean ms", "std ms", "network ms"
        );
        for r in &rows {
            let network = r["network_mean_ms"]
                .as_f64()
                .map_or("-".to_string(), |v| format!("{v:.3}"));
            println!(
                "{:>6} {:>8} {:>10.3} {:>8.3} {:>14}",
                r["controller"].as_str().unwrap_or(""),
                r["threads"].as_str().unwrap_or(""),
                r["mean_ms"].as_f64().unwrap_or(f64::NAN),
                r["std_ms"].as_f64().unwrap_or(f64::NAN),
                network
            );
        }
    }
    Ok(())
}

/// Training throughput, images/s, of the β-VAE and the ResNet-8 over one epoch of `n`
/// synthetic images at batch 64 on all threads (no hold-out).
fn training_throughput(n: usize) -> anyhow::Result<Vec<(&'static str, f64)>> {
    use rivernav::policy::{
        BetaVae, Model, ResNet8, ResNet8Config, TrainConfig, VaeConfig, synthetic_frames,
        train_e2e, train_vae,
    };
    if n == 0 {
        return Ok(Vec::new());
    }
    let frames = synthetic_frames();
    let images: Vec<_> = (0..n)
        .map(|i| rivernav::camera::network_input(&frames[i % frames.len()]))
        .collect();
    let labels: Vec<f32> = (0..n).map(|i| (i % 90) as f32 - 45.0).collect();
    let cfg = TrainConfig {
        epochs: 1,
        holdout_fraction: 0.0,
        ..TrainConfig::default()
    };
    let mut vae = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
    let t = Instant::now();
    train_vae(&mut vae, &images, &cfg, &mut |_| {})?;
    let vae_ips = n as f64 / t.elapsed().as_secs_f64();
    let mut e2e = Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?;
    let t = Instant::now();
    train_e2e(&mut e2e, &images, &labels, &cfg, &mut |_| {})?;
    let e2e_ips = n as f64 / t.elapsed().as_secs_f64();
    Ok(vec![("vae", vae_ips), ("e2e", e2e_ips)])
}

/// Times iteration 0 and iteration 1 of a DAgger run per controller in a scratch folder.
fn dagger(a: &DaggerBenchArgs) -> anyhow::Result<()> {
    use rivernav::dagger::{ControllerKind, DaggerConfig, Mode, RunOptions, TrainingBudget};
    let pilot = PilotProfile::named(&a.pilot)?;
    let mut camera = Camera::new(CameraParams::default())?;
    let encoder = rivernav::policy::assets_dir().join("vae.safetensors");
    let mut rows = Vec::new();
    for name in &a.controllers {
        let controller = ControllerKind::parse(name)
            .ok_or_else(|| anyhow::anyhow!("unknown controller '{name}': use ridge, e2e or vae"))?;
        let dir = std::env::temp_dir().join(format!(
            "rivernav-bench-dagger-{}-{name}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        let config = DaggerConfig {
            controller,
            pilot: pilot.clone(),
            iterations: 1,
            mode: Mode::Intervention,
            maps: TRAINING_MAPS.map(String::from).to_vec(),
            steps_per_flight: a.steps,
            seed: 0,
            camera_size: [320, 240],
            budget: TrainingBudget::default(),
            encoder_sha256: None,
        };
        let options = RunOptions {
            out: &dir,
            resume: false,
            record: false,
            encoder: &encoder,
        };
        let started = Instant::now();
        let reports = rivernav::dagger::run(&config, &options, &mut camera, &mut |_| {})?;
        let wall = started.elapsed().as_secs_f64();
        let _ = std::fs::remove_dir_all(&dir);
        for r in &reports {
            let t = &r.timings;
            rows.push(json!({
                "controller": name, "iteration": r.iteration, "wall_s": t.total_s(),
                "render_s": t.render_s, "features_s": t.features_s, "inference_s": t.inference_s,
                "simulation_s": t.simulation_s, "training_s": t.training_s, "io_s": t.io_s,
                "new_samples": r.new_samples, "intervention_rate": r.combined.intervention_rate,
            }));
        }
        if !a.json {
            eprintln!("{name}: {wall:.1} s for iterations 0 and 1");
        }
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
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
            println!(
                "{:>6} {:>4} {:>8.1} {:>8.1} {:>9.1} {:>10.1} {:>11.1} {:>9.1} {:>6.1} {:>7}",
                r["controller"].as_str().unwrap_or(""),
                r["iteration"],
                r["wall_s"].as_f64().unwrap_or(0.0),
                r["render_s"].as_f64().unwrap_or(0.0),
                r["features_s"].as_f64().unwrap_or(0.0),
                r["inference_s"].as_f64().unwrap_or(0.0),
                r["simulation_s"].as_f64().unwrap_or(0.0),
                r["training_s"].as_f64().unwrap_or(0.0),
                r["io_s"].as_f64().unwrap_or(0.0),
                r["new_samples"],
            );
        }
    }
    Ok(())
}

/// Steps episodes over the training maps until `steps` steps have run; returns steps/s.
fn time_steps(worlds: &[World], steps: u64, expert: bool) -> f64 {
    let mut done = 0u64;
    let mut seed = 0;
    let started = Instant::now();
    while done < steps {
        for world in worlds {
            // The no-pilot case times flight and failure checks alone: no clearance record.
            let config = EpisodeConfig {
                seed,
                on_failure: OnFailure::Respawn,
                measure_clearance: expert,
                ..Default::default()
            };
            let mut e = Episode::new(world, config);
            e = if expert {
                e.with_pilot(Pilot::new(PilotProfile::expert(), seed))
            } else {
                e.with_agent(Box::new(Straight { yaw_rate_dps: 0.0 }))
            };
            while e.step().is_some() {
                done += 1;
                if done >= steps {
                    break;
                }
            }
            seed += 1;
        }
    }
    done as f64 / started.elapsed().as_secs_f64()
}

fn sim(args: &SimArgs) -> anyhow::Result<()> {
    let worlds: Vec<World> = TRAINING_MAPS
        .iter()
        .map(|m| resolve(m).map(|s| World::generate(&s)))
        .collect::<Result<_, _>>()?;
    let gen_start = Instant::now();
    let _ = World::generate(&resolve("map5")?);
    let gen_ms = gen_start.elapsed().as_secs_f64() * 1e3;
    let flight = time_steps(&worlds, args.steps, false);
    let expert = time_steps(&worlds, args.expert_steps, true);
    if args.json {
        println!(
            "{}",
            json!({
                "threads": 1,
                "cases": {
                    "flight_and_checks": {"steps_per_s": flight, "steps": args.steps},
                    "expert_pilot": {"steps_per_s": expert, "steps": args.expert_steps},
                },
                "world_generation_ms": gen_ms,
            })
        );
    } else {
        println!("bench sim (one thread, map1–map6, 10 Hz control, 50 Hz integration)");
        println!("  flight + failure checks  {flight:>12.0} steps/s");
        println!("  with the expert planner  {expert:>12.0} steps/s");
        println!("  world generation (map5)  {gen_ms:>12.1} ms");
    }
    Ok(())
}

/// Flies the camera down map5 (0.2 m per frame, as at 2 m/s and 10 Hz) and times the frames.
fn camera(args: &CameraArgs) -> anyhow::Result<()> {
    let world = World::generate(&resolve("map5")?);
    let mut cam = Camera::new(CameraParams::default())?;
    let flight = FlightParams::default();
    let states: Vec<_> = (0..args.frames.max(1))
        .map(|i| spawn_state(&world, (i as f32 * 0.2) % world.river.length_m, &flight))
        .collect();
    cam.render(&world, &states[0])?; // builds the scene and its shadow map
    let started = Instant::now();
    for s in &states {
        cam.render(&world, s)?;
    }
    let fps = states.len() as f64 / started.elapsed().as_secs_f64();
    let started = Instant::now();
    for batch in states.chunks(args.batch as usize) {
        cam.render_batch(&world, batch)?;
    }
    let batch_fps = states.len() as f64 / started.elapsed().as_secs_f64();
    let adapter = cam.gpu().adapter_name();
    let (w, h) = (cam.params().width, cam.params().height);
    // lavapipe's rasteriser threads (`main` sets them unless the caller did); others ignore it.
    let lp_threads = std::env::var("LP_NUM_THREADS").ok();
    if args.json {
        println!(
            "{}",
            json!({"fps": fps, "batch_fps": batch_fps, "batch_views": args.batch, "adapter": adapter, "lp_num_threads": lp_threads, "width": w, "height": h, "frames": states.len()})
        );
    } else {
        let threads = lp_threads
            .map(|t| format!(", LP_NUM_THREADS={t}"))
            .unwrap_or_default();
        println!("bench camera ({w}×{h}, map5, readback included) on {adapter}{threads}");
        println!("  one view per submission  {fps:>9.0} frames/s");
        let views = format!("{} views per submission", args.batch);
        println!("  {views:<24} {batch_fps:>9.0} frames/s");
    }
    Ok(())
}
