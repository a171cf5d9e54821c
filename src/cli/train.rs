//! `rivernav train vae|e2e|ridge|head`: behavioural cloning on simulated expert
//! demonstrations (`policy::collect_demos`), and the β-VAE on frames from random poses
//! (`policy::collect_views`), with progress bars; seeded, so a run repeats exactly.
//!
//! The shipped weights in `assets/` were made (head after vae) by the release build
//! (`cargo build --release --no-default-features`) with the defaults:
//!
//! ```text
//! rivernav train vae    # assets/vae.safetensors: map1-map6 x 300 random views, 3 epochs
//! rivernav train e2e    # assets/e2e.safetensors: map1-map6 x 2 flights x <=150 steps, 4 epochs
//! rivernav train head   # assets/vae_head.safetensors: the same flights on assets/vae's
//!                       #   latents, 30 epochs
//! rivernav train ridge  # assets/ridge.safetensors: the same flights' features
//! ```
//!
//! Each collected 1,800 samples (6 maps x 2 flights x 150 steps, or 6 x 300 views). On
//! the loaded 2-core machine (three runs at once) the whole took ~17 min wall: the β-VAE
//! 11 min rendering + 5.6 min training (~15 images/s), the ResNet-8 11 min flying + 5 min
//! training, ridge 7 min flying + 24 s fitting, the head (run alone) 27 s.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::camera::{Camera, CameraParams, Frame};
use rivernav::flight::FlightParams;
use rivernav::policy::{
    BetaVae, DemoParams, EpochLoss, MlpHead, MlpHeadConfig, Model, Progress, ResNet8,
    ResNet8Config, RidgeFile, RidgeFitParams, RidgeMeta, RidgeModel, Sample, TrainConfig,
    TrainingData, VaeConfig, collect_demos, collect_views, train_e2e, train_head, train_vae,
};
use rivernav::world::{TRAINING_MAPS, World, resolve};

/// What to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Kind {
    /// The β-VAE (encoder and decoder) on frames from random poses.
    Vae,
    /// The end-to-end ResNet-8 on expert demonstrations.
    E2e,
    /// The ridge regression on the demonstrations' hand-made features.
    Ridge,
    /// The MLP head on a trained β-VAE's latents of the demonstrations.
    Head,
}

/// Flags of `train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// What to train.
    #[arg(value_enum)]
    kind: Kind,
    /// Maps to take the data from, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = TRAINING_MAPS.map(String::from))]
    maps: Vec<String>,
    /// Expert flights per map (e2e, ridge, head).
    #[arg(long, default_value_t = 2)]
    episodes: usize,
    /// Control steps kept per flight at most (10 per second).
    #[arg(long, default_value_t = 150)]
    steps: usize,
    /// Random views per map (vae).
    #[arg(long, default_value_t = 300)]
    views: usize,
    /// Training epochs (default: vae 3, e2e 4, head 30; ridge has none).
    #[arg(long)]
    epochs: Option<usize>,
    /// Seed of the data, the initialisation and the training.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output weights file (default: assets/vae.safetensors, e2e, ridge, vae_head).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The β-VAE whose latents the head is trained on (head).
    #[arg(long, default_value = "assets/vae.safetensors")]
    vae: PathBuf,
}

/// Runs `train`.
pub fn run(a: &TrainArgs) -> anyhow::Result<()> {
    if a.maps.is_empty() {
        bail!("--maps is empty: name at least one map, e.g. map1");
    }
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from(match a.kind {
            Kind::Vae => "assets/vae.safetensors",
            Kind::E2e => "assets/e2e.safetensors",
            Kind::Ridge => "assets/ridge.safetensors",
            Kind::Head => "assets/vae_head.safetensors",
        })
    });
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    let worlds = a
        .maps
        .iter()
        .map(|m| Ok((m.clone(), World::generate(&resolve(m)?))))
        .collect::<anyhow::Result<Vec<_>>>()?;
    // Load the encoder before collecting, so a bad --vae fails at once.
    let vae = match a.kind {
        Kind::Head => Some(Model::<BetaVae>::load(&a.vae)?),
        _ => None,
    };
    let mut camera = Camera::new(CameraParams::default())?;
    let flight = FlightParams::default();
    let cfg = TrainConfig {
        epochs: a.epochs.unwrap_or(match a.kind {
            Kind::Vae => 3,
            Kind::E2e => 4,
            _ => 30,
        }),
        seed: a.seed,
        ..TrainConfig::default()
    };
    let started = Instant::now();
    if a.kind == Kind::Vae {
        let bar = bar(
            (a.views * worlds.len()) as u64,
            "{msg} [{bar:40}] {pos}/{len} views ({elapsed})",
        )?;
        let mut images = Vec::new();
        for (i, (name, world)) in worlds.iter().enumerate() {
            bar.set_message(format!("rendering {name}"));
            let seed = a.seed.wrapping_add(i as u64);
            images.extend(collect_views(
                &mut camera,
                world,
                name,
                &flight,
                a.views,
                40.0,
                seed,
            )?);
            bar.inc(a.views as u64);
        }
        bar.finish_and_clear();
        eprintln!(
            "{} views in {:.0} s",
            images.len(),
            started.elapsed().as_secs_f64()
        );
        let mut model = Model::<BetaVae>::new(&VaeConfig::paper(), a.seed)?;
        model.meta.training = training_data(
            format!(
                "frames from {} seeded random poses per map inside the corridor, heading \
                 within ±40° of the river's",
                a.views
            ),
            &a.maps,
        );
        let losses = train(&cfg, images.len(), |p| {
            train_vae(&mut model, &images, &cfg, p)
        })?;
        return save(&mut model, &out, &losses);
    }

    let params = DemoParams {
        episodes: a.episodes,
        max_steps: a.steps,
        features: a.kind == Kind::Ridge,
        seed: a.seed,
        ..DemoParams::default()
    };
    let bar = bar(
        (a.episodes * a.steps * worlds.len()) as u64,
        "{msg} [{bar:40}] {pos}/{len} steps ({elapsed})",
    )?;
    let mut samples: Vec<Sample> = Vec::new();
    for (name, world) in &worlds {
        bar.set_message(format!("expert on {name}"));
        let before = samples.len();
        samples.extend(collect_demos(
            &mut camera,
            world,
            name,
            &flight,
            &params,
            &mut || bar.inc(1),
        )?);
        // Flights that end early leave their unused steps: count them done.
        let flown = samples.len() - before;
        bar.inc((a.episodes * a.steps).saturating_sub(flown) as u64);
    }
    bar.finish_and_clear();
    eprintln!(
        "{} demonstration steps in {:.0} s",
        samples.len(),
        started.elapsed().as_secs_f64()
    );
    let description = format!(
        "expert demonstrations at 10 Hz: {} flights per map from seeded random starts, at \
         most {} steps each, with seeded yaw-rate bursts (up to ±{} deg/s, 0.3-1 s) added \
         to what was flown; labels are the expert's commands",
        a.episodes, a.steps, params.burst_dps
    );
    let labels: Vec<f32> = samples.iter().map(|s| s.yaw_rate_dps).collect();
    if a.kind == Kind::E2e {
        let images: Vec<Frame> = samples.into_iter().map(|s| s.image).collect();
        let mut model = Model::<ResNet8>::new(&ResNet8Config::dronet(), a.seed)?;
        model.meta.training = training_data(description, &a.maps);
        let losses = train(&cfg, images.len(), |p| {
            train_e2e(&mut model, &images, &labels, &cfg, p)
        })?;
        save(&mut model, &out, &losses)
    } else if let Some(vae) = vae {
        let images: Vec<Frame> = samples.into_iter().map(|s| s.image).collect();
        let mut model = Model::<MlpHead>::new(&MlpHeadConfig::paper(), a.seed)?;
        model.meta.training = training_data(
            format!("{description}; latent means of {}", a.vae.display()),
            &a.maps,
        );
        let losses = train(&cfg, images.len(), |p| {
            train_head(&mut model, &vae, &images, &labels, &cfg, p)
        })?;
        save(&mut model, &out, &losses)
    } else {
        // Ridge (the β-VAE returned above, and the head has its encoder).
        let features: Vec<f32> = samples.iter().flat_map(|s| s.features.clone()).collect();
        let spinner = ProgressBar::new_spinner();
        spinner.set_message(format!("fitting ridge on {} samples", labels.len()));
        spinner.enable_steady_tick(std::time::Duration::from_millis(200));
        let t = Instant::now();
        let fit = RidgeModel::fit(&features, &labels, &RidgeFitParams::default())?;
        spinner.finish_and_clear();
        let p = fit.model.n_features();
        let mse = labels
            .iter()
            .enumerate()
            .map(|(i, &y)| f64::from(fit.model.predict(&features[i * p..(i + 1) * p]) - y))
            .map(|e| e * e)
            .sum::<f64>()
            / labels.len() as f64;
        let mut training = training_data(description, &a.maps);
        training.samples = labels.len();
        training.seed = a.seed;
        let mut file = RidgeFile {
            model: fit.model,
            meta: RidgeMeta::new(training, &fit.scores, mse, t.elapsed().as_secs_f64()),
            sha256: None,
        };
        file.save(&out)?;
        println!(
            "{}: ridge, λ = {}, training MSE {mse:.2} (deg/s)², fitted in {:.1} s",
            out.display(),
            file.model.lambda,
            file.meta.seconds
        );
        Ok(())
    }
}

/// A progress bar of `len` steps in `template`.
fn bar(len: u64, template: &str) -> anyhow::Result<ProgressBar> {
    let bar = ProgressBar::new(len);
    bar.set_style(ProgressStyle::with_template(template)?.progress_chars("=> "));
    Ok(bar)
}

/// Training data described in `description`, from `maps` (samples and seed are filled
/// in by training).
fn training_data(description: String, maps: &[String]) -> TrainingData {
    TrainingData {
        description,
        maps: maps.to_vec(),
        ..TrainingData::default()
    }
}

/// Runs `f` with a training progress bar over `cfg.epochs` epochs of `n` images.
fn train<E: std::error::Error + Send + Sync + 'static>(
    cfg: &TrainConfig,
    n: usize,
    f: impl FnOnce(&mut dyn FnMut(&Progress)) -> Result<Vec<EpochLoss>, E>,
) -> anyhow::Result<Vec<EpochLoss>> {
    let batches = (n - (n as f64 * cfg.holdout_fraction).round() as usize).div_ceil(cfg.batch_size);
    let bar = bar(
        (cfg.epochs * batches) as u64,
        "epoch {msg} [{bar:40}] {pos}/{len} batches ({elapsed}, eta {eta})",
    )?;
    let started = Instant::now();
    let losses = f(&mut |p: &Progress| {
        bar.set_message(format!("{}/{} loss {:.4}", p.epoch, p.epochs, p.loss));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    let secs = started.elapsed().as_secs_f64();
    let images = losses.len() * batches * cfg.batch_size;
    eprintln!(
        "trained {} epochs in {secs:.0} s (~{:.0} images/s)",
        losses.len(),
        images as f64 / secs.max(1e-9)
    );
    Ok(losses)
}

/// Saves `model` to `out` and prints its losses.
fn save<N: rivernav::policy::Network>(
    model: &mut Model<N>,
    out: &Path,
    losses: &[EpochLoss],
) -> anyhow::Result<()> {
    let sha = model.save(out)?;
    for l in losses {
        let holdout = l
            .holdout
            .map_or(String::new(), |h| format!(", holdout {h:.4}"));
        eprintln!(
            "epoch {}: train {:.4}{holdout} ({:.0} s)",
            l.epoch, l.train, l.seconds
        );
    }
    println!("{}: sha256 {sha}", out.display());
    Ok(())
}
