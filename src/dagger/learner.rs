//! What DAgger retrains, per controller type, and how cheaply: ridge is refitted in closed
//! form on the cached features of every sample; the ResNet-8 is trained from scratch on
//! the pilot's demonstrations, then fine-tuned from the previous iteration's weights on
//! the aggregate; for the VAE only the MLP head is trained (the paper's frozen encoder), on
//! latents cached per sample.

use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::Tensor;
use serde::{Deserialize, Serialize};

use super::dataset::DataSample;
use super::trainer::{TrainerCommand, TrainerError, run_trainer, write_trainer_dataset};
use crate::nets::{
    BetaVae, MlpHead, MlpHeadConfig, Model, Progress, ResNet8, ResNet8Config, RidgeFile,
    RidgeFitParams, RidgeMeta, RidgeModel, TrainConfig, TrainingData, encode_latents, train_e2e,
    train_head_on_latents,
};
use crate::observation::Frame;
use crate::policy::{ControllerError, ControllerKind, Loaded, Training, VAE_ENCODER_FILE};

/// How much training each iteration does: the same for the ResNet-8 and the VAE's head,
/// so that the study's groups differ by their controller and not by how long it trained
/// (ridge is fitted in closed form).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingBudget {
    /// Epochs of the first training, on the pilot's demonstrations (default 10).
    pub first_epochs: usize,
    /// Epochs of each fine-tuning on the aggregate (default 5).
    pub finetune_epochs: usize,
    /// Minibatch size (default 64).
    pub batch_size: usize,
}

impl Default for TrainingBudget {
    fn default() -> Self {
        Self {
            first_epochs: 10,
            finetune_epochs: 5,
            batch_size: 64,
        }
    }
}

impl TrainingBudget {
    /// Epochs of a training that starts from `previous` weights (a fine-tuning) or not.
    fn epochs(&self, fine_tuning: bool) -> usize {
        if fine_tuning {
            self.finetune_epochs
        } else {
            self.first_epochs
        }
    }
}

/// What one retraining did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Samples trained on (the whole aggregate).
    pub samples: usize,
    /// Last training loss (networks: scaled MSE; ridge: MSE, (deg/s)²); none when the
    /// previous policy was kept.
    pub loss: Option<f64>,
    /// Wall time, s.
    pub seconds: f64,
}

/// Why a retraining failed.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// Weights could not be read or written.
    #[error(transparent)]
    Weights(#[from] crate::nets::WeightsError),
    /// The trained controller could not be built.
    #[error(transparent)]
    Controller(Box<ControllerError>),
    /// Training failed.
    #[error(transparent)]
    Train(#[from] crate::nets::TrainError),
    /// The ridge fit failed.
    #[error(transparent)]
    Ridge(#[from] crate::nets::RidgeError),
    /// candle failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// A file could not be written.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// The user's trainer failed.
    #[error(transparent)]
    Trainer(#[from] TrainerError),
    /// A `--controller onnx:` run without its trainer.
    #[error(
        "training an ONNX controller needs your trainer: pass --train-cmd 'COMMAND {{dataset}} {{out}}' (docs/onnx.md)"
    )]
    NoTrainer,
    /// The model the trainer wrote does not keep its contract.
    #[error("the model your trainer wrote is unusable")]
    Model(#[source] Box<ControllerError>),
    /// Writing the weights (their folder, the encoder's copy, the final rename) failed;
    /// the operating system's reason follows as the source.
    #[error("cannot write '{}'", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// Trains one controller type across iterations, caching what does not change.
pub struct Learner {
    kind: ControllerKind,
    trainer: Option<TrainerCommand>,
    encoder_path: PathBuf,
    encoder: Option<Model<BetaVae>>,
    /// Latent means per data set unit, in data set order.
    latents: Vec<Tensor>,
}

impl Learner {
    /// A learner for `kind` (one that learns); the VAE's frozen encoder is read from
    /// `encoder`; an ONNX controller is trained by `trainer`.
    pub fn new(
        kind: ControllerKind,
        encoder: &Path,
        trainer: Option<&TrainerCommand>,
    ) -> Result<Self, LearnError> {
        let model = match kind.info().training {
            Training::None => {
                return Err(LearnError::Controller(Box::new(
                    ControllerError::NotLearned {
                        name: kind.name().to_string(),
                    },
                )));
            }
            Training::HeadOnFrozenEncoder => Some(Model::<BetaVae>::load(encoder)?),
            Training::ExternalCommand if trainer.is_none() => return Err(LearnError::NoTrainer),
            Training::RidgeOnFeatures | Training::EndToEnd | Training::ExternalCommand => None,
        };
        Ok(Self {
            kind,
            trainer: trainer.cloned(),
            encoder_path: encoder.to_path_buf(),
            encoder: model,
            latents: Vec::new(),
        })
    }

    /// The kind trained.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// The weights file of this kind in folder `dir`.
    pub fn weights_in(&self, dir: &Path) -> PathBuf {
        dir.join(self.kind.weights_file().unwrap_or_default())
    }

    /// The controller of the weights a training wrote into `dir`.
    pub fn controller(&self, dir: &Path) -> Result<Loaded, LearnError> {
        self.kind
            .load_from_dir(dir)
            .map_err(|e| LearnError::Controller(Box::new(e)))
    }

    /// Trains on all of `units` (the aggregate so far: each unit's samples, in data set
    /// order), described as `description`, and writes the weights file `out`, starting
    /// from the weights file `previous` (none: from scratch).
    #[allow(clippy::too_many_arguments)]
    pub fn train(
        &mut self,
        units: &[Vec<DataSample>],
        previous: Option<&Path>,
        out: &Path,
        budget: &TrainingBudget,
        seed: u64,
        description: String,
        progress: &mut (dyn FnMut(&Progress) + Send),
    ) -> Result<TrainReport, LearnError> {
        // DAgger flies on one rayon thread beside the renderer; a training runs between
        // the flights, so it takes every core.
        crate::threads::on_every_core(|| {
            self.train_here(units, previous, out, budget, seed, description, progress)
        })
    }

    /// `train` on the current rayon pool.
    #[allow(clippy::too_many_arguments)]
    fn train_here(
        &mut self,
        units: &[Vec<DataSample>],
        previous: Option<&Path>,
        out: &Path,
        budget: &TrainingBudget,
        seed: u64,
        description: String,
        progress: &mut (dyn FnMut(&Progress) + Send),
    ) -> Result<TrainReport, LearnError> {
        let start = Instant::now();
        if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| LearnError::Io {
                path: dir.to_path_buf(),
                source,
            })?;
        }
        let samples: Vec<&DataSample> = units.iter().flatten().collect();
        let labels: Vec<f32> = samples.iter().map(|s| s.meta.label_dps).collect();
        let mut maps: Vec<String> = samples.iter().map(|s| s.meta.map.clone()).collect();
        maps.sort();
        maps.dedup();
        let training = TrainingData {
            description,
            maps,
            samples: samples.len(),
            seed,
            encoder_sha256: None,
        };
        let cfg = |epochs| TrainConfig {
            epochs,
            batch_size: budget.batch_size,
            seed,
            ..TrainConfig::default()
        };
        let loss = match self.kind.info().training {
            Training::None => None,
            Training::ExternalCommand => {
                let trainer = self.trainer.as_ref().ok_or(LearnError::NoTrainer)?;
                let dir = out.parent().unwrap_or(Path::new("."));
                let data = dir.join("trainer-data");
                write_trainer_dataset(&data, &samples)?;
                // The trainer writes a partial file; it is named a model once it keeps its
                // contract, so a kill never leaves an iteration looking trained.
                let partial = crate::files::partial_path(out);
                let _ = std::fs::remove_file(&partial);
                let start = previous
                    .map(Path::to_path_buf)
                    .or_else(|| trainer.start_model.clone());
                run_trainer(
                    trainer,
                    &data,
                    &partial,
                    start.as_deref(),
                    &dir.join("trainer.log"),
                )?;
                self.kind
                    .load(Some(&partial))
                    .map_err(|e| LearnError::Model(Box::new(e)))?;
                std::fs::rename(&partial, out).map_err(|source| LearnError::Io {
                    path: out.to_path_buf(),
                    source,
                })?;
                None
            }
            Training::RidgeOnFeatures => {
                let features: Vec<f32> = samples
                    .iter()
                    .flat_map(|s| s.features.iter().copied())
                    .collect();
                let fit = RidgeModel::fit(&features, &labels, &RidgeFitParams::default())?;
                let p = fit.model.n_features();
                let mse = labels
                    .iter()
                    .enumerate()
                    .map(|(i, &y)| {
                        f64::from(fit.model.predict(&features[i * p..(i + 1) * p]) - y).powi(2)
                    })
                    .sum::<f64>()
                    / labels.len().max(1) as f64;
                let mut file = RidgeFile {
                    meta: RidgeMeta::new(training, &fit.scores, mse, start.elapsed().as_secs_f64()),
                    model: fit.model,
                    sha256: None,
                };
                file.save(out)?;
                Some(mse)
            }
            Training::EndToEnd => {
                let images: Vec<Frame> = samples.iter().map(|s| s.image.clone()).collect();
                let epochs = budget.epochs(previous.is_some());
                let mut model = match previous {
                    Some(p) => Model::<ResNet8>::load(p)?,
                    None => Model::<ResNet8>::new(&ResNet8Config::dronet(), seed)?,
                };
                model.meta.training = training;
                let losses = train_e2e(&mut model, &images, &labels, &cfg(epochs), progress)?;
                model.save(out)?;
                losses.last().map(|l| l.train)
            }
            Training::HeadOnFrozenEncoder => {
                let encoder = self.encoder.as_ref().expect("loaded for the VAE");
                // Encoded per unit, so a resumed run batches exactly as an uninterrupted one.
                for unit in &units[self.latents.len()..] {
                    let images: Vec<Frame> = unit.iter().map(|s| s.image.clone()).collect();
                    self.latents.push(encode_latents(encoder, &images)?);
                }
                let latents = Tensor::cat(&self.latents, 0)?;
                let epochs = budget.epochs(previous.is_some());
                let mut head = match previous {
                    Some(p) => Model::<MlpHead>::load(p)?,
                    None => Model::<MlpHead>::new(&MlpHeadConfig::paper(), seed)?,
                };
                head.meta.training = training;
                let losses = train_head_on_latents(
                    &mut head,
                    encoder,
                    &latents,
                    &labels,
                    &cfg(epochs),
                    progress,
                )?;
                // The encoder first: the head's file marks the iteration as trained.
                self.place_encoder(out)?;
                head.save(out)?;
                losses.last().map(|l| l.train)
            }
        };
        Ok(TrainReport {
            samples: samples.len(),
            loss,
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// Keeps the previous iteration's policy when an iteration brought no new samples:
    /// copies `previous` into `dir`, the weights file last (it marks the iteration done).
    pub fn keep(&self, previous: &Path, dir: &Path) -> Result<(), LearnError> {
        let weights = self.kind.weights_file().unwrap_or_default();
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| LearnError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let mut names: Vec<std::ffi::OsString> = std::fs::read_dir(previous)
            .map_err(io(previous))?
            .filter_map(|e| e.ok())
            .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
            .map(|e| e.file_name())
            .filter(|n| {
                n != "train.json"
                    && n != "trainer.log"
                    && !n.to_string_lossy().ends_with(".partial")
            })
            .collect();
        names.sort_by_key(|n| n == weights);
        for name in names {
            let to = dir.join(&name);
            let bytes = std::fs::read(previous.join(&name)).map_err(io(&previous.join(&name)))?;
            crate::files::write_atomically(&to, &bytes)?;
        }
        Ok(())
    }

    /// Puts the frozen encoder beside the head `head`, so that `rivernav fly --controller
    /// vae --weights HEAD` finds it (a hard link where the file system allows, else a copy).
    fn place_encoder(&self, head: &Path) -> Result<(), LearnError> {
        let beside = head.with_file_name(VAE_ENCODER_FILE);
        for (from, to) in [
            (self.encoder_path.clone(), beside.clone()),
            (
                crate::nets::sidecar_path(&self.encoder_path),
                crate::nets::sidecar_path(&beside),
            ),
        ] {
            let io = |source| LearnError::Io {
                path: to.clone(),
                source,
            };
            if to.exists() {
                continue;
            }
            let partial = crate::files::partial_path(&to);
            let _ = std::fs::remove_file(&partial);
            if std::fs::hard_link(&from, &partial).is_err() {
                std::fs::copy(&from, &partial).map_err(io)?;
            }
            std::fs::rename(&partial, &to).map_err(io)?;
        }
        Ok(())
    }
}
