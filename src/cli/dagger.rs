//! `rivernav dagger`: intervention-based DAgger with a simulated pilot, with progress bars
//! per iteration and map and a summary table per iteration at the end.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::camera::{Camera, CameraParams};
use rivernav::dagger::{
    DaggerConfig, IterationReport, Mode, Progress, RunOptions, Starts, TrainerCommand,
    TrainingBudget, run,
};
use rivernav::nets::{BetaVae, Model};
use rivernav::pilot::PilotProfile;
use rivernav::policy::{ControllerKind, ControllerSpec, Training, VAE_ENCODER_FILE, assets_dir};
use rivernav::world::TRAINING_MAPS;

fn parse_mode(s: &str) -> Result<Mode, String> {
    match s {
        "intervention" => Ok(Mode::Intervention),
        "classic" => Ok(Mode::Classic),
        _ => Err(format!("unknown mode '{s}': use intervention or classic")),
    }
}

/// Flags of `dagger`.
#[derive(Debug, Args)]
pub struct DaggerArgs {
    /// The controller type to train: ridge, e2e or vae; or onnx:MODEL.onnx, trained by
    /// your --train-cmd (MODEL is where the first training starts from).
    #[arg(long, value_parser = super::controller_spec)]
    controller: ControllerSpec,
    /// Your trainer, for an onnx controller: a shell command run once per iteration, with
    /// {dataset} (a folder of images.npy, labels.npy, samples.jsonl), {out} (the ONNX model
    /// to write) and {previous} (the last model) replaced; its output goes to
    /// OUT/weights/iter-K/trainer.log.
    #[arg(long, value_name = "COMMAND")]
    train_cmd: Option<String>,
    /// Seconds your trainer may run per iteration before it is killed.
    #[arg(long, default_value_t = 3600, value_name = "S")]
    train_timeout: u64,
    /// The pilot: a Table 2 number 1–15, `pilotN`, `expert` or `beginner`; or `human`: you
    /// fly every flight yourself in the pilot app (as `rivernav pilot`), and your
    /// takeovers are the data.
    #[arg(long)]
    pilot: String,
    /// DAgger iterations after the pilot's demonstrations (iteration 0).
    #[arg(long, default_value_t = 3)]
    iterations: u32,
    /// How labels are gathered: intervention (the pilot takes over when the agent is about
    /// to fail; the paper's) or classic (the pilot labels every frame the agent sees).
    #[arg(long, value_parser = parse_mode, default_value = "intervention")]
    mode: Mode,
    /// Maps flown each iteration, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = TRAINING_MAPS.map(String::from))]
    maps: Vec<String>,
    /// Control steps per flight (10 per second), one flight per map and iteration.
    #[arg(long, default_value_t = 300)]
    steps: usize,
    /// Seed of the starts, the pilot's noise and the training.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Start each iteration's flights at fresh random places drawn from this seed, the
    /// iteration and the map only (so runs with the same value fly the same starts);
    /// without it every iteration flies the same stretch.
    #[arg(long, value_name = "SEED")]
    fresh_starts: Option<u64>,
    /// Camera width, pixels.
    #[arg(long, default_value_t = 320)]
    width: u32,
    /// Camera height, pixels.
    #[arg(long, default_value_t = 240)]
    height: u32,
    /// The frozen β-VAE encoder (vae; default: the shipped one).
    #[arg(long)]
    encoder: Option<PathBuf>,
    /// The run's folder: run.json, dataset/, weights/, metrics.json, metrics.csv.
    #[arg(long)]
    out: PathBuf,
    /// Continue the run in --out where it stopped.
    #[arg(long)]
    resume: bool,
    /// Keep each flight as a recording under OUT/recordings.
    #[arg(long)]
    record: bool,
    /// Print the per-iteration reports as JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs `dagger`.
pub fn run_dagger(a: &DaggerArgs) -> anyhow::Result<()> {
    let person = a.pilot == "human";
    let pilot = match person {
        // A person's data are labelled "human"; the profile's skills are not used.
        true => PilotProfile {
            name: "human".into(),
            ..PilotProfile::expert()
        },
        false => PilotProfile::named(&a.pilot)?,
    };
    if a.steps == 0 {
        bail!("--steps must be at least 1");
    }
    let controller = a.controller.kind;
    let trainer = match (controller, &a.train_cmd) {
        (ControllerKind::Onnx, Some(command)) => Some(TrainerCommand {
            command: command.clone(),
            timeout_s: a.train_timeout,
            start_model: a.controller.weights.clone(),
        }),
        (ControllerKind::Onnx, None) => bail!(
            "an onnx controller is trained by your own command: pass --train-cmd 'python train.py {{dataset}} {{out}}' (docs/onnx.md)"
        ),
        (_, Some(_)) => bail!(
            "--train-cmd trains onnx controllers only; {} is trained by rivernav",
            controller.name()
        ),
        (kind, None) if kind.info().training == Training::None => {
            bail!(
                "'{}' has nothing to learn: use ridge, e2e, vae or onnx:MODEL.onnx",
                kind.name()
            )
        }
        _ => None,
    };
    let encoder = match &a.encoder {
        Some(path) => path.clone(),
        None => assets_dir()?.join(VAE_ENCODER_FILE),
    };
    let encoder_sha256 = match controller.info().training {
        Training::HeadOnFrozenEncoder => Model::<BetaVae>::load(&encoder)?.sha256,
        _ => None,
    };
    let params = CameraParams {
        width: a.width,
        height: a.height,
        ..CameraParams::default()
    };
    let config = DaggerConfig {
        controller,
        pilot,
        iterations: a.iterations,
        mode: a.mode,
        maps: a.maps.clone(),
        steps_per_flight: a.steps,
        seed: a.seed,
        camera_size: [a.width, a.height],
        budget: TrainingBudget::default(),
        encoder_sha256,
        trainer,
        person,
        starts: a
            .fresh_starts
            .map_or(Starts::SameStretch, |seed| Starts::Fresh { seed }),
    };
    let mut camera = Camera::new(params)?;
    let window = match person {
        true => Some(open_app(&config)?),
        false => None,
    };
    let options = RunOptions {
        out: &a.out,
        resume: a.resume,
        record: a.record,
        encoder: &encoder,
        person: window.as_ref().map(|w| w.port()),
    };
    let style = |t: &str| ProgressStyle::with_template(t).map(|s| s.progress_chars("=> "));
    let flight_style =
        style("iteration {prefix} {msg:>8} [{bar:40}] {pos}/{len} steps ({elapsed})")?;
    let train_style =
        style("iteration {prefix} training [{bar:40}] {pos}/{len} batches {msg} ({elapsed})")?;
    let mut bar = ProgressBar::hidden();
    let reports = run(&config, &options, &mut camera, &mut |p| match p {
        Progress::Flight {
            iteration,
            map,
            steps,
            resumed,
        } => {
            bar.finish_and_clear();
            bar = ProgressBar::new(steps as u64).with_style(flight_style.clone());
            bar.set_prefix(iteration.to_string());
            bar.set_message(map.to_string());
            if resumed {
                bar.suspend(|| eprintln!("iteration {iteration} {map}: already committed"));
            }
        }
        Progress::Step => bar.inc(1),
        Progress::Training {
            iteration,
            samples,
            resumed,
        } => {
            bar.finish_and_clear();
            bar = ProgressBar::new(0).with_style(train_style.clone());
            bar.set_prefix(iteration.to_string());
            let what = if resumed {
                "already committed"
            } else {
                "retraining"
            };
            bar.suspend(|| eprintln!("iteration {iteration}: {what} on {samples} samples"));
        }
        Progress::Batch(b) => {
            bar.set_length((b.batches * b.epochs) as u64);
            bar.set_position(((b.epoch - 1) * b.batches + b.batch) as u64);
            bar.set_message(format!("epoch {}/{} loss {:.4}", b.epoch, b.epochs, b.loss));
        }
        Progress::Iteration(_) => bar.finish_and_clear(),
    })
    .with_context(|| {
        format!(
            "DAgger run in {} (what it committed stays; go on with the same command and --resume)",
            a.out.display()
        )
    });
    if let Some(w) = window {
        w.close()?;
    }
    let reports = reports?;
    bar.finish_and_clear();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&reports)?);
    } else {
        print_table(&config, &reports);
        println!(
            "\n{}: metrics.json, metrics.csv, dataset/, weights/iter-0..{}",
            a.out.display(),
            a.iterations
        );
    }
    Ok(())
}

/// The per-iteration summary table.
fn print_table(config: &DaggerConfig, reports: &[IterationReport]) {
    println!(
        "DAgger: {} trained with {} ({:?}), {} maps x {} steps",
        config.controller.name(),
        config.pilot.name,
        config.mode,
        config.maps.len(),
        config.steps_per_flight
    );
    println!(
        "{:>4} {:>12} {:>9} {:>7} {:>13} {:>13} {:>8} {:>8} {:>9} {:>8}",
        "iter",
        "intervention",
        "takeovers",
        "crashes",
        "max dist (m)",
        "m/failure",
        "new",
        "total",
        "ms/frame",
        "wall (s)"
    );
    for r in reports {
        let m = &r.combined;
        let rate = if r.iteration == 0 {
            "(pilot)".to_string()
        } else {
            format!("{:.1} %", 100.0 * m.intervention_rate)
        };
        println!(
            "{:>4} {:>12} {:>9} {:>7} {:>13.1} {:>13.1} {:>8} {:>8} {:>9} {:>8.1}",
            r.iteration,
            rate,
            m.takeovers,
            m.crashes,
            m.distance_before_first_failure_m,
            m.distance_per_failure_m,
            r.new_samples,
            r.total_samples,
            m.processing_ms.map_or("-".into(), |p| format!("{p:.2}")),
            r.timings.total_s()
        );
    }
}

/// The pilot app, open for a person's DAgger run.
#[cfg(feature = "viewer")]
struct App {
    port: rivernav::app::LivePort,
    thread: std::thread::JoinHandle<Result<rivernav::app::WindowReport, rivernav::app::AppError>>,
}

#[cfg(feature = "viewer")]
impl App {
    fn port(&self) -> &dyn rivernav::dagger::Person {
        &self.port
    }

    /// Closes the window once the run is over.
    fn close(self) -> anyhow::Result<()> {
        self.port.controls().update(|s| s.closed = true);
        self.thread
            .join()
            .map_err(|_| anyhow::anyhow!("the pilot app's thread panicked"))??;
        Ok(())
    }
}

#[cfg(feature = "viewer")]
fn open_app(config: &DaggerConfig) -> anyhow::Result<App> {
    use rivernav::app::{AppError, WindowOptions, open};
    let (port, thread) = open(WindowOptions {
        title: format!("rivernav DAgger: you train {}", config.controller.name()),
        size: [1280.0, 720.0],
        close_after: None,
        screenshot_to: None,
    })
    .map_err(|e| match e {
        AppError::NoDisplay => anyhow::Error::new(super::NoWindow(e.to_string())),
        e => e.into(),
    })?;
    Ok(App { port, thread })
}

/// No pilot app in this build: none can exist.
#[cfg(not(feature = "viewer"))]
enum App {}

#[cfg(not(feature = "viewer"))]
impl App {
    fn port(&self) -> &dyn rivernav::dagger::Person {
        match *self {}
    }

    fn close(self) -> anyhow::Result<()> {
        match self {}
    }
}

#[cfg(not(feature = "viewer"))]
fn open_app(_config: &DaggerConfig) -> anyhow::Result<App> {
    Err(super::NoWindow(
        "this rivernav was built without the `viewer` feature, which `--pilot human` needs: rebuild with default features, or train with a simulated pilot".into(),
    )
    .into())
}
