//! Training the networks of the paper's sections 3.2.2 and 3.2.3, in the manner of candle's
//! `mnist-training`: AdamW over the model's `VarMap` (candle-nn's update, fused: `adamw`),
//! `backward_step` per minibatch. A seeded split holds some images out, a seeded shuffle
//! orders each epoch, and dropout masks and the β-VAE's noise come from the same seeded
//! RNG, so a run repeats exactly. Training starts
//! from whatever the model holds, so a loaded model is fine-tuned (DAgger retrains each
//! iteration); losses are appended to `model.meta.losses`.

use std::time::Instant;

use candle_core::{DType, Device, Tensor};
use candle_nn::{Optimizer, ParamsAdamW};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::adamw::AdamW;
use super::mlp_head::MlpHead;
use super::net_input;
use super::resnet8::ResNet8;
use super::vae::BetaVae;
use super::weights::{EpochLoss, Model, ModelMeta, Network};
use crate::flight::gaussian;
use crate::observation::Frame;

/// Settings of one training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Passes over the training images (default: 10).
    pub epochs: usize,
    /// Images per minibatch (default: 64).
    pub batch_size: usize,
    /// AdamW learning rate (default: 1e-3).
    pub learning_rate: f64,
    /// AdamW decoupled weight decay (default: 1e-4).
    pub weight_decay: f64,
    /// Fraction of the images held out to report a loss on after each epoch (default: 0.1).
    pub holdout_fraction: f64,
    /// Seed of the split, the shuffles, dropout and the VAE's noise (default: 0).
    pub seed: u64,
    /// Stop before `epochs` once the held-out curves have levelled off (default: never).
    pub plateau: Option<Plateau>,
}

/// When training stops early: the held-out curves (for the β-VAE its reconstruction and
/// KL terms, otherwise the held-out loss) have each moved, between the means of the last
/// `window` epochs and of the `window` before, by at most `tolerance` times the range
/// the curve has spanned since its first epoch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plateau {
    /// Epochs per window (at least 1); the test needs `2 × window` epochs.
    pub window: usize,
    /// Largest change of a window mean, as a share of the curve's range, that counts as
    /// levelled off.
    pub tolerance: f64,
}

impl Plateau {
    /// Whether the held-out curves of `losses` have levelled off.
    pub fn reached(&self, losses: &[EpochLoss]) -> bool {
        self.levelled(&holdout_curves(losses))
    }

    /// Whether every curve in `curves` (one value per epoch each) has levelled off.
    fn levelled(&self, curves: &[Vec<f64>]) -> bool {
        let w = self.window.max(1);
        !curves.is_empty()
            && curves.iter().all(|c| {
                if c.len() < w.saturating_mul(2) {
                    return false;
                }
                let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
                let last = mean(&c[c.len() - w..]);
                let before = mean(&c[c.len() - 2 * w..c.len() - w]);
                let (lo, hi) = c
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                        (lo.min(v), hi.max(v))
                    });
                (last - before).abs() <= self.tolerance * (hi - lo)
            })
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            epochs: 10,
            batch_size: 64,
            learning_rate: 1e-3,
            weight_decay: 1e-4,
            holdout_fraction: 0.1,
            seed: 0,
            plateau: None,
        }
    }
}

/// Where a training run is, reported after each minibatch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Current epoch, from 1.
    pub epoch: usize,
    /// Epochs in this run.
    pub epochs: usize,
    /// Minibatches done in this epoch.
    pub batch: usize,
    /// Minibatches per epoch.
    pub batches: usize,
    /// Images trained on so far in this run.
    pub images: usize,
    /// This minibatch's loss.
    pub loss: f64,
}

/// Why training could not run.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// No images to train on once the holdout is taken.
    #[error("no training images")]
    NoData,
    /// Images and labels differ in number.
    #[error("{images} images but {labels} labels")]
    LabelCount {
        /// Images given.
        images: usize,
        /// Labels given.
        labels: usize,
    },
    /// A setting is out of range.
    #[error("bad training setting: {0}")]
    BadConfig(String),
    /// The loss stopped being a number: the weights are not worth keeping.
    #[error(
        "training diverged in epoch {epoch}: the loss is {loss}; try a lower learning rate \
         or check the images"
    )]
    Diverged {
        /// The epoch, from 1.
        epoch: usize,
        /// The loss that is not finite.
        loss: f64,
    },
    /// candle failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// A checkpoint could not be written.
    #[error(transparent)]
    Checkpoint(Box<crate::nets::WeightsError>),
}

impl From<crate::nets::WeightsError> for TrainError {
    fn from(e: crate::nets::WeightsError) -> Self {
        Self::Checkpoint(Box::new(e))
    }
}

/// Called after each epoch with the model, its metadata as it would be saved now (the
/// losses so far recorded) and this run's losses so far; an error stops the training.
pub type OnEpoch<'a, N> =
    dyn FnMut(&Model<N>, &ModelMeta, &[EpochLoss]) -> Result<(), TrainError> + 'a;

/// One minibatch's losses: the total to minimise and, for the β-VAE, its two terms.
struct BatchLoss {
    total: Tensor,
    terms: Option<(Tensor, Tensor)>,
}

/// A held-out minibatch's mean loss and, for the β-VAE, its reconstruction and KL terms.
type EvalLoss = (f32, Option<(f32, f32)>);

/// Trains the β-VAE on `images` (any size; area-averaged to 64×64) with its β-VAE_h loss;
/// `on_epoch` after each epoch (to keep a checkpoint, say: a run of hours).
pub fn train_vae(
    model: &mut Model<BetaVae>,
    images: &[Frame],
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(&Progress),
    on_epoch: &mut OnEpoch<'_, BetaVae>,
) -> Result<Vec<EpochLoss>, TrainError> {
    let latent = model.net.latent_dim();
    let trained: &Model<BetaVae> = model;
    let vae = &trained.net;
    let noise = |n: usize, rng: &mut ChaCha8Rng| {
        let v: Vec<f32> = (0..n * latent).map(|_| gaussian(rng)).collect();
        Tensor::from_vec(v, (n, latent), &Device::Cpu)
    };
    let losses = fit(
        trained,
        images.len(),
        cfg,
        progress,
        &mut |so_far| {
            on_epoch(
                trained,
                &recorded(trained, images.len(), cfg, so_far),
                so_far,
            )
        },
        &mut |idx, rng| {
            let x = net_input::to_batch(images, idx)?;
            let loss = vae.loss(&x, &noise(idx.len(), rng)?)?;
            Ok(BatchLoss {
                total: loss.total,
                terms: Some((loss.recon, loss.kl)),
            })
        },
        &mut |idx| {
            let x = net_input::to_batch(images, idx)?;
            let zeros = Tensor::zeros((idx.len(), latent), DType::F32, &Device::Cpu)?;
            let loss = vae.loss(&x, &zeros)?;
            Ok((
                loss.total.to_scalar::<f32>()?,
                Some((loss.recon.to_scalar::<f32>()?, loss.kl.to_scalar::<f32>()?)),
            ))
        },
    )?;
    record(model, images.len(), cfg, &losses);
    Ok(losses)
}

/// Trains the ResNet-8 on `images` (any size) and the expert's yaw rates `yaw_rate_dps`:
/// mean squared error of the output divided by `output_scale_dps`.
pub fn train_e2e(
    model: &mut Model<ResNet8>,
    images: &[Frame],
    yaw_rate_dps: &[f32],
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Vec<EpochLoss>, TrainError> {
    check_labels(images.len(), yaw_rate_dps.len())?;
    let net = &model.net;
    let scale = f64::from(net.output_scale_dps());
    let targets = Tensor::from_slice(yaw_rate_dps, (yaw_rate_dps.len(), 1), &Device::Cpu)?;
    let mse = move |pred: &Tensor, idx: &[usize]| -> candle_core::Result<Tensor> {
        let y = targets.index_select(&index_tensor(idx)?, 0)?;
        ((pred - y)? / scale)?.sqr()?.mean_all()
    };
    let losses = fit(
        model,
        images.len(),
        cfg,
        progress,
        &mut |_| Ok(()),
        &mut |idx, rng| {
            let pred = net.forward_train(&net_input::to_batch(images, idx)?, rng)?;
            Ok(BatchLoss {
                total: mse(&pred, idx)?,
                terms: None,
            })
        },
        &mut |idx| {
            let pred = net.forward(&net_input::to_batch(images, idx)?)?;
            Ok((mse(&pred, idx)?.to_scalar::<f32>()?, None))
        },
    )?;
    record(model, images.len(), cfg, &losses);
    Ok(losses)
}

/// Trains the MLP head on the latent means of `images` under the frozen `vae`'s encoder
/// (computed once) and the expert's yaw rates; mean squared error as for `train_e2e`.
/// Records the encoder file's SHA-256 (when `vae` came from a file) in the head's
/// training metadata.
pub fn train_head(
    model: &mut Model<MlpHead>,
    vae: &Model<BetaVae>,
    images: &[Frame],
    yaw_rate_dps: &[f32],
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Vec<EpochLoss>, TrainError> {
    check_labels(images.len(), yaw_rate_dps.len())?;
    let latents = encode_latents(vae, images)?;
    train_head_on_latents(model, vae, &latents, yaw_rate_dps, cfg, progress)
}

/// `train_head` on latent means already computed with `encode_latents` (DAgger caches
/// them per sample, since the encoder stays frozen).
pub fn train_head_on_latents(
    model: &mut Model<MlpHead>,
    vae: &Model<BetaVae>,
    latents: &Tensor,
    yaw_rate_dps: &[f32],
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Vec<EpochLoss>, TrainError> {
    let n = latents.dim(0)?;
    check_labels(n, yaw_rate_dps.len())?;
    let head = &model.net;
    let scale = f64::from(head.output_scale_dps());
    let targets = Tensor::from_slice(yaw_rate_dps, (yaw_rate_dps.len(), 1), &Device::Cpu)?;
    let mse = |idx: &[usize]| -> candle_core::Result<Tensor> {
        let i = index_tensor(idx)?;
        let pred = head.forward(&latents.index_select(&i, 0)?)?;
        ((pred - targets.index_select(&i, 0)?)? / scale)?
            .sqr()?
            .mean_all()
    };
    let losses = fit(
        model,
        n,
        cfg,
        progress,
        &mut |_| Ok(()),
        &mut |idx, _| {
            Ok(BatchLoss {
                total: mse(idx)?,
                terms: None,
            })
        },
        &mut |idx| Ok((mse(idx)?.to_scalar::<f32>()?, None)),
    )?;
    record(model, n, cfg, &losses);
    model.meta.training.encoder_sha256 = vae.sha256.clone();
    Ok(losses)
}

/// The latent means of all `images` (`N × 64`) under `vae`'s encoder, in batches,
/// evaluation mode, detached.
pub fn encode_latents(vae: &Model<BetaVae>, images: &[Frame]) -> candle_core::Result<Tensor> {
    let all: Vec<usize> = (0..images.len()).collect();
    let parts = all
        .chunks(128)
        .map(|idx| {
            Ok(vae
                .net
                .encoder()
                .forward(&net_input::to_batch(images, idx)?)?
                .0
                .detach())
        })
        .collect::<candle_core::Result<Vec<_>>>()?;
    if parts.is_empty() {
        return Tensor::zeros((0, vae.net.latent_dim()), DType::F32, &Device::Cpu);
    }
    Tensor::cat(&parts, 0)
}

/// The shared loop: split, then per epoch shuffle, step each minibatch, evaluate the
/// holdout, tell `on_epoch` the losses so far, and stop early at `cfg.plateau`.
/// `batch_loss` runs in training mode; `eval_loss` gives a minibatch's mean losses in
/// evaluation mode.
fn fit<N: Network>(
    model: &Model<N>,
    n: usize,
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(&Progress),
    on_epoch: &mut dyn FnMut(&[EpochLoss]) -> Result<(), TrainError>,
    batch_loss: &mut dyn FnMut(&[usize], &mut ChaCha8Rng) -> candle_core::Result<BatchLoss>,
    eval_loss: &mut dyn FnMut(&[usize]) -> candle_core::Result<EvalLoss>,
) -> Result<Vec<EpochLoss>, TrainError> {
    if cfg.batch_size == 0 {
        return Err(TrainError::BadConfig("batch size 0".to_string()));
    }
    if !(0.0..1.0).contains(&cfg.holdout_fraction) {
        return Err(TrainError::BadConfig(format!(
            "holdout fraction {} not in [0, 1)",
            cfg.holdout_fraction
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rng);
    let n_holdout = (n as f64 * cfg.holdout_fraction).round() as usize;
    let (holdout, train) = order.split_at(n_holdout.min(n));
    if train.is_empty() {
        return Err(TrainError::NoData);
    }
    let mut train = train.to_vec();
    let params = ParamsAdamW {
        lr: cfg.learning_rate,
        weight_decay: cfg.weight_decay,
        ..ParamsAdamW::default()
    };
    let first_epoch = next_epoch(&model.meta.losses);
    let mut opt = AdamW::new(model.varmap.all_vars(), params)?;
    let batches = train.len().div_ceil(cfg.batch_size);
    let mut images = 0;
    let mut losses = Vec::with_capacity(cfg.epochs);
    for epoch in 0..cfg.epochs {
        let start = Instant::now();
        train.shuffle(&mut rng);
        let (mut sum, mut recon, mut kl, mut has_terms) = (0.0, 0.0, 0.0, false);
        for (b, idx) in train.chunks(cfg.batch_size).enumerate() {
            let loss = batch_loss(idx, &mut rng)?;
            opt.backward_step(&loss.total)?;
            let value = f64::from(loss.total.to_scalar::<f32>()?);
            sum += value;
            if let Some((r, k)) = &loss.terms {
                recon += f64::from(r.to_scalar::<f32>()?);
                kl += f64::from(k.to_scalar::<f32>()?);
                has_terms = true;
            }
            images += idx.len();
            progress(&Progress {
                epoch: epoch + 1,
                epochs: cfg.epochs,
                batch: b + 1,
                batches,
                images,
                loss: value,
            });
        }
        let (mut holdout_loss, mut holdout_terms) = (None, None);
        if !holdout.is_empty() {
            let (mut total, mut r, mut k, mut terms) = (0.0, 0.0, 0.0, false);
            for idx in holdout.chunks(cfg.batch_size) {
                let (loss, parts) = eval_loss(idx)?;
                let weight = idx.len() as f64 / holdout.len() as f64;
                total += f64::from(loss) * weight;
                if let Some((a, b)) = parts {
                    r += f64::from(a) * weight;
                    k += f64::from(b) * weight;
                    terms = true;
                }
            }
            holdout_loss = Some(total);
            holdout_terms = terms.then_some((r, k));
        }
        let epoch_loss = [Some(sum / batches as f64), holdout_loss]
            .into_iter()
            .flatten()
            .find(|l| !l.is_finite());
        if let Some(loss) = epoch_loss {
            return Err(TrainError::Diverged {
                epoch: first_epoch + epoch,
                loss,
            });
        }
        losses.push(EpochLoss {
            epoch: first_epoch + epoch,
            train: sum / batches as f64,
            holdout: holdout_loss,
            recon: has_terms.then_some(recon / batches as f64),
            kl: has_terms.then_some(kl / batches as f64),
            holdout_recon: holdout_terms.map(|t| t.0),
            holdout_kl: holdout_terms.map(|t| t.1),
            seconds: start.elapsed().as_secs_f64(),
        });
        on_epoch(&losses)?;
        if cfg.plateau.is_some_and(|p| p.reached(&losses)) {
            break;
        }
    }
    Ok(losses)
}

/// The held-out curves a plateau is judged on: the β-VAE's reconstruction and KL terms,
/// or else the held-out loss; none without a holdout.
fn holdout_curves(losses: &[EpochLoss]) -> Vec<Vec<f64>> {
    let curve =
        |f: fn(&EpochLoss) -> Option<f64>| -> Option<Vec<f64>> { losses.iter().map(f).collect() };
    match curve(|l| l.holdout_recon).zip(curve(|l| l.holdout_kl)) {
        Some((recon, kl)) => vec![recon, kl],
        None => curve(|l| l.holdout).into_iter().collect(),
    }
}

/// The number of the next epoch after `history`.
fn next_epoch(history: &[EpochLoss]) -> usize {
    history.last().map_or(1, |l| l.epoch + 1)
}

/// Appends a run's losses and sample count to the model's metadata.
fn record<N: Network>(
    model: &mut Model<N>,
    samples: usize,
    cfg: &TrainConfig,
    losses: &[EpochLoss],
) {
    model.meta = recorded(model, samples, cfg, losses);
}

/// The model's metadata with a run's losses and sample count recorded.
fn recorded<N: Network>(
    model: &Model<N>,
    samples: usize,
    cfg: &TrainConfig,
    losses: &[EpochLoss],
) -> ModelMeta {
    let mut meta = model.meta.clone();
    meta.losses.extend_from_slice(losses);
    meta.training.samples = samples;
    meta.training.seed = cfg.seed;
    meta
}

fn check_labels(images: usize, labels: usize) -> Result<(), TrainError> {
    if images == labels {
        Ok(())
    } else {
        Err(TrainError::LabelCount { images, labels })
    }
}

/// `idx` as a u32 index tensor.
fn index_tensor(idx: &[usize]) -> candle_core::Result<Tensor> {
    let len = idx.len();
    Tensor::from_vec(idx.iter().map(|&i| i as u32).collect(), len, &Device::Cpu)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::mlp_head::MlpHeadConfig;
    use crate::nets::net_input::testing::blob_dataset;
    use crate::nets::resnet8::ResNet8Config;
    use crate::nets::vae::VaeConfig;

    fn one_batch(epochs: usize) -> TrainConfig {
        TrainConfig {
            epochs,
            batch_size: 16,
            holdout_fraction: 0.0,
            ..TrainConfig::default()
        }
    }

    #[test]
    fn e2e_training_lowers_the_loss_and_fine_tunes() -> Result<(), TrainError> {
        let (images, yaw) = blob_dataset(16, 3);
        let mut model = Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?;
        let mut reports = Vec::new();
        let first = train_e2e(&mut model, &images, &yaw, &one_batch(5), &mut |p| {
            reports.push(*p)
        })?;
        assert_eq!(reports.len(), 5);
        assert_eq!(reports[4].images, 80);
        assert_eq!(
            first.iter().map(|l| l.epoch).collect::<Vec<_>>(),
            [1, 2, 3, 4, 5]
        );
        assert!(first[4].train < first[0].train, "{first:?}");
        // Fine-tuning starts from the trained weights and numbers its epochs on.
        let more = train_e2e(&mut model, &images, &yaw, &one_batch(2), &mut |_| {})?;
        assert_eq!(more[0].epoch, 6);
        assert!(more[0].train < first[0].train, "{more:?}");
        assert_eq!(model.meta.losses.len(), 7);
        assert_eq!(model.meta.training.samples, 16);
        Ok(())
    }

    #[test]
    fn vae_training_lowers_the_loss() -> Result<(), TrainError> {
        let (images, _) = blob_dataset(8, 4);
        let mut model = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
        let cfg = TrainConfig {
            batch_size: 8,
            ..one_batch(3)
        };
        let losses = train_vae(
            &mut model,
            &images,
            &cfg,
            &mut |_| {},
            &mut |_, _, _| Ok(()),
        )?;
        assert!(losses[2].train < losses[0].train, "{losses:?}");
        assert!(losses.iter().all(|l| l.recon.is_some() && l.kl.is_some()));
        // No holdout, no held-out terms.
        assert!(losses.iter().all(|l| l.holdout_recon.is_none()));
        Ok(())
    }

    #[test]
    fn vae_holdout_terms_are_per_image_means_that_add_up() -> Result<(), TrainError> {
        let (images, _) = blob_dataset(10, 4);
        // No learning: the held-out terms depend only on how they are averaged.
        let held_out = |batch_size| -> Result<EpochLoss, TrainError> {
            let mut model = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
            let cfg = TrainConfig {
                batch_size,
                holdout_fraction: 0.3,
                learning_rate: 0.0,
                ..one_batch(1)
            };
            Ok(train_vae(
                &mut model,
                &images,
                &cfg,
                &mut |_| {},
                &mut |_, _, _| Ok(()),
            )?
            .remove(0))
        };
        // Three held-out images: chunks of 2 + 1 against one chunk.
        let (chunked, whole) = (held_out(2)?, held_out(16)?);
        let terms = |l: &EpochLoss| {
            [
                l.holdout.unwrap(),
                l.holdout_recon.unwrap(),
                l.holdout_kl.unwrap(),
            ]
        };
        for (a, b) in terms(&chunked).iter().zip(terms(&whole)) {
            assert!(
                (a - b).abs() <= 1e-4 * b.abs().max(1.0),
                "{chunked:?} against {whole:?}"
            );
        }
        let [total, recon, kl] = terms(&whole);
        let beta = VaeConfig::paper().beta;
        assert!(
            (recon + beta * kl - total).abs() < 1e-3 * total,
            "{whole:?}"
        );
        assert!(kl >= 0.0 && recon > 0.0, "{whole:?}");
        Ok(())
    }

    #[test]
    fn a_plateau_needs_every_curve_level_over_two_windows() {
        let p = Plateau {
            window: 2,
            tolerance: 0.05,
        };
        let falling = vec![10.0, 9.0, 8.0, 7.0];
        let level = vec![20.0, 11.0, 10.02, 10.0, 10.01, 9.99];
        assert!(p.levelled(std::slice::from_ref(&level)));
        assert!(!p.levelled(std::slice::from_ref(&falling)));
        assert!(!p.levelled(&[level.clone(), falling]));
        // Rising counts as moving too (the KL term climbs while the latent opens up).
        assert!(!p.levelled(&[level.clone(), vec![1.0, 1.0, 1.0, 1.0, 2.0, 2.0]]));
        // Noise within a few per cent of what the curve came down counts as level.
        assert!(p.levelled(&[vec![5.0, 1.0, 1.1, 1.0, 1.05, 1.1]]));
        assert!(
            !p.levelled(&[level[..3].to_vec()]),
            "three epochs are too few"
        );
        assert!(!p.levelled(&[]));
    }

    #[test]
    fn training_stops_at_a_plateau() -> Result<(), TrainError> {
        let (images, yaw) = blob_dataset(16, 3);
        let mut model = Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?;
        let cfg = TrainConfig {
            holdout_fraction: 0.25,
            plateau: Some(Plateau {
                window: 1,
                tolerance: f64::INFINITY,
            }),
            ..one_batch(9)
        };
        let losses = train_e2e(&mut model, &images, &yaw, &cfg, &mut |_| {})?;
        assert_eq!(losses.len(), 2, "any change counts as level: two epochs");
        Ok(())
    }

    #[test]
    fn head_training_lowers_the_loss_repeatably() -> Result<(), TrainError> {
        let (images, yaw) = blob_dataset(32, 5);
        let mut vae = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
        vae.sha256 = Some("feed".to_string());
        let cfg = TrainConfig {
            holdout_fraction: 0.25,
            ..one_batch(10)
        };
        let run = || -> Result<(Model<MlpHead>, Vec<EpochLoss>), TrainError> {
            let mut head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 7)?;
            let losses = train_head(&mut head, &vae, &images, &yaw, &cfg, &mut |_| {})?;
            Ok((head, losses))
        };
        let (head, losses) = run()?;
        assert!(losses[9].train < losses[0].train, "{losses:?}");
        assert!(losses.iter().all(|l| l.holdout.is_some()));
        assert_eq!(head.meta.training.encoder_sha256.as_deref(), Some("feed"));
        // Same seed, same data: the same losses, bit for bit.
        let (_, again) = run()?;
        let bits = |l: &[EpochLoss]| l.iter().map(|l| l.train.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&losses), bits(&again));
        Ok(())
    }

    #[test]
    fn bad_inputs_are_refused() -> Result<(), TrainError> {
        let (images, yaw) = blob_dataset(4, 6);
        let mut model = Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?;
        let err = train_e2e(&mut model, &images, &yaw[..3], &one_batch(1), &mut |_| {});
        assert!(matches!(
            err,
            Err(TrainError::LabelCount {
                images: 4,
                labels: 3
            })
        ));
        let err = train_e2e(&mut model, &[], &[], &one_batch(1), &mut |_| {});
        assert!(matches!(err, Err(TrainError::NoData)));
        // Labels that are not numbers make a loss that is not one: refused, not saved.
        let nan = vec![f32::NAN; 4];
        let err = train_e2e(&mut model, &images, &nan, &one_batch(3), &mut |_| {});
        assert!(
            matches!(err, Err(TrainError::Diverged { epoch: 1, .. })),
            "{err:?}"
        );
        Ok(())
    }
}
