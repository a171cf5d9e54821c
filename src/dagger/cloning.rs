//! `rivernav train`: behavioural cloning on simulated expert demonstrations (`demos`),
//! trained by the same `Learner` as each DAgger iteration, and the β-VAE on frames from
//! random poses (`views`). Seeded, so a run repeats exactly.

use std::path::PathBuf;

use super::demos::{DemoParams, collect_demos};
use super::learner::{LearnError, Learner, TrainReport, TrainingBudget};
use super::views::collect_views;
use crate::camera::{Camera, CameraError, CameraParams};
use crate::flight::FlightParams;
use crate::nets::{
    BetaVae, EpochLoss, Model, Plateau, Progress, TrainConfig, TrainError, TrainingData, VaeConfig,
    WeightsError, train_vae,
};
use crate::policy::ControllerKind;
use crate::runner::RunError;
use crate::world::{SpecError, World, resolve};

/// The data and the training of one `rivernav train` run.
#[derive(Debug, Clone, PartialEq)]
pub struct CloneOptions {
    /// Maps the data come from.
    pub maps: Vec<String>,
    /// Expert flights per map (controllers).
    pub episodes: usize,
    /// Control steps kept per flight at most (10 per second).
    pub steps: usize,
    /// Random views per map (the β-VAE).
    pub views: usize,
    /// Training epochs; for the β-VAE at most this many when `plateau` is set (default:
    /// ResNet-8 4, the VAE's head 30, the β-VAE 40).
    pub epochs: Option<usize>,
    /// The β-VAE stops early once its held-out curves level off.
    pub plateau: Option<Plateau>,
    /// Seed of the data, the initialisation and the training.
    pub seed: u64,
    /// The weights file to write.
    pub out: PathBuf,
    /// The β-VAE whose frozen encoder the `vae` controller's head is trained on.
    pub encoder: PathBuf,
}

/// Why `rivernav train` failed.
#[derive(Debug, thiserror::Error)]
pub enum CloneError {
    /// No maps to take data from.
    #[error("no maps: name at least one, e.g. map1")]
    NoMaps,
    /// A map could not be resolved.
    #[error(transparent)]
    Map(#[from] SpecError),
    /// The camera failed.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// A demonstration flight failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// Retraining failed.
    #[error(transparent)]
    Learn(#[from] LearnError),
    /// The β-VAE could not be trained.
    #[error(transparent)]
    Train(#[from] TrainError),
    /// The β-VAE could not be written.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// candle failed building the β-VAE.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}

/// The β-VAE's epochs at most when none are given (it stops earlier at a plateau).
pub const VAE_MAX_EPOCHS: usize = 40;

/// Resolves and generates the maps.
fn worlds(maps: &[String]) -> Result<Vec<(String, World)>, CloneError> {
    if maps.is_empty() {
        return Err(CloneError::NoMaps);
    }
    maps.iter()
        .map(|m| Ok((m.clone(), World::generate(&resolve(m)?))))
        .collect()
}

/// Trains the β-VAE on `options.views` frames from seeded random poses per map (±40° off
/// the river's heading) and writes it to `options.out`, also after each epoch, so that a
/// stopped run keeps its last whole one; `on_views(n)` after each `n` views rendered,
/// `on_epoch` after each epoch with the losses so far. Returns the weights' SHA-256 and
/// the losses per epoch.
pub fn train_vae_on_views(
    options: &CloneOptions,
    on_views: &mut dyn FnMut(usize),
    progress: &mut (dyn FnMut(&Progress) + Send),
    on_epoch: &mut (dyn FnMut(&[EpochLoss]) + Send),
) -> Result<(String, Vec<EpochLoss>), CloneError> {
    let worlds = worlds(&options.maps)?;
    let mut camera = Camera::new(CameraParams::default())?;
    let flight = FlightParams::default();
    let mut images = Vec::new();
    for (i, (name, world)) in worlds.iter().enumerate() {
        let seed = options.seed.wrapping_add(i as u64);
        images.extend(collect_views(
            &mut camera,
            world,
            name,
            &flight,
            options.views,
            40.0,
            seed,
            on_views,
        )?);
    }
    let mut model = Model::<BetaVae>::new(&VaeConfig::paper(), options.seed)?;
    model.meta.training = TrainingData {
        description: format!(
            "frames from {} seeded random poses per map inside the corridor, heading within \
             ±40° of the river's",
            options.views
        ),
        maps: options.maps.clone(),
        ..TrainingData::default()
    };
    let cfg = TrainConfig {
        epochs: options.epochs.unwrap_or(VAE_MAX_EPOCHS),
        seed: options.seed,
        plateau: options.plateau,
        ..TrainConfig::default()
    };
    // The views are rendered; the training takes every core, as DAgger's retraining does.
    let losses = crate::threads::on_every_core(|| {
        train_vae(
            &mut model,
            &images,
            &cfg,
            progress,
            &mut |m, meta, so_far| {
                m.write(&options.out, meta)?;
                on_epoch(so_far);
                Ok(())
            },
        )
    })?;
    let sha = model.save(&options.out)?;
    Ok((sha, losses))
}

/// Trains `kind` on expert demonstrations (`options.episodes` flights per map from seeded
/// random starts, with perturbation bursts) with the learner DAgger uses, and writes its
/// weights to `options.out`; `on_step` after each demonstration step.
pub fn clone_expert(
    kind: ControllerKind,
    options: &CloneOptions,
    on_step: &mut dyn FnMut(),
    progress: &mut (dyn FnMut(&Progress) + Send),
) -> Result<TrainReport, CloneError> {
    let worlds = worlds(&options.maps)?;
    // Load the encoder before collecting, so a bad one fails at once.
    let mut learner = Learner::new(kind, &options.encoder, None)?;
    let mut camera = Camera::new(CameraParams::default())?;
    let flight = FlightParams::default();
    let params = DemoParams {
        episodes: options.episodes,
        max_steps: options.steps,
        features: kind.needs_features(),
        seed: options.seed,
        ..DemoParams::default()
    };
    let mut units = Vec::new();
    for (name, world) in &worlds {
        units.push(collect_demos(
            &mut camera,
            world,
            name,
            &flight,
            &params,
            on_step,
        )?);
    }
    // The shipped weights' epochs (README, "Shipped weights") unless told otherwise.
    let shipped = if kind == ControllerKind::E2e { 4 } else { 30 };
    let budget = TrainingBudget {
        first_epochs: options.epochs.unwrap_or(shipped),
        ..TrainingBudget::default()
    };
    let description = format!(
        "expert demonstrations at 10 Hz: {} flights per map from seeded random starts, at \
         most {} steps each, with seeded yaw-rate bursts (up to ±{} deg/s, 0.3-1 s) added \
         to what was flown; labels are the expert's commands",
        options.episodes, options.steps, params.burst_dps
    );
    Ok(learner.train(
        &units,
        None,
        &options.out,
        &budget,
        options.seed,
        description,
        progress,
    )?)
}
