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
use crate::camera::Frame;
use crate::policy::{
    BetaVae, Controller, E2eController, MlpHead, MlpHeadConfig, Model, Progress, ResNet8,
    ResNet8Config, RidgeController, RidgeFile, RidgeFitParams, RidgeMeta, RidgeModel, TrainConfig,
    TrainingData, VaeController, encode_latents, train_e2e, train_head_on_latents,
};

/// The controller types DAgger trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Ridge regression on hand-made features.
    Ridge,
    /// The end-to-end ResNet-8.
    E2e,
    /// The β-VAE's frozen encoder and an MLP head.
    Vae,
}

impl ControllerKind {
    /// Every type, in the paper's group order.
    pub const ALL: [ControllerKind; 3] = [
        ControllerKind::Ridge,
        ControllerKind::E2e,
        ControllerKind::Vae,
    ];

    /// The controller's name (as `rivernav fly --controller` takes it).
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Ridge => "ridge",
            ControllerKind::E2e => "e2e",
            ControllerKind::Vae => "vae",
        }
    }

    /// Parses `ridge`, `e2e` or `vae`.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether samples keep hand-made features.
    pub fn needs_features(self) -> bool {
        self == ControllerKind::Ridge
    }

    /// The weights file an iteration writes in its folder.
    pub fn weights_file(self) -> &'static str {
        match self {
            ControllerKind::Ridge => "ridge.safetensors",
            ControllerKind::E2e => "e2e.safetensors",
            ControllerKind::Vae => "vae_head.safetensors",
        }
    }
}

/// How much training each iteration does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingBudget {
    /// Epochs of the first training, on the pilot's demonstrations (ResNet-8; default 4).
    pub e2e_first_epochs: usize,
    /// Epochs of each fine-tuning on the aggregate (ResNet-8; default 1).
    pub e2e_finetune_epochs: usize,
    /// Epochs of the head's first training (default 30).
    pub head_first_epochs: usize,
    /// Epochs of each fine-tuning of the head (default 15).
    pub head_finetune_epochs: usize,
    /// Minibatch size (default 64).
    pub batch_size: usize,
}

impl Default for TrainingBudget {
    fn default() -> Self {
        Self {
            e2e_first_epochs: 4,
            e2e_finetune_epochs: 1,
            head_first_epochs: 30,
            head_finetune_epochs: 15,
            batch_size: 64,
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
    Weights(#[from] crate::policy::WeightsError),
    /// Training failed.
    #[error(transparent)]
    Train(#[from] crate::policy::TrainError),
    /// The ridge fit failed.
    #[error(transparent)]
    Ridge(#[from] crate::policy::RidgeError),
    /// candle failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    /// Copying the encoder failed.
    #[error("{}: {source}", path.display())]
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
    encoder_path: PathBuf,
    encoder: Option<Model<BetaVae>>,
    /// Latent means per data set unit, in data set order.
    latents: Vec<Tensor>,
}

impl Learner {
    /// A learner for `kind`; the VAE's frozen encoder is read from `encoder`.
    pub fn new(kind: ControllerKind, encoder: &Path) -> Result<Self, LearnError> {
        let model = match kind {
            ControllerKind::Vae => Some(Model::<BetaVae>::load(encoder)?),
            _ => None,
        };
        Ok(Self {
            kind,
            encoder_path: encoder.to_path_buf(),
            encoder: model,
            latents: Vec::new(),
        })
    }

    /// The type trained.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// The controller of the weights in `dir` (as `train` wrote them).
    pub fn controller(&self, dir: &Path) -> Result<Box<dyn Controller>, LearnError> {
        let path = dir.join(self.kind.weights_file());
        Ok(match self.kind {
            ControllerKind::Ridge => Box::new(RidgeController::new(RidgeFile::load(&path)?.model)),
            ControllerKind::E2e => Box::new(E2eController::load(&path)?),
            ControllerKind::Vae => {
                Box::new(VaeController::load(dir.join("vae.safetensors"), &path)?)
            }
        })
    }

    /// Trains on all of `units` (the aggregate so far: each unit's samples, in data set
    /// order) and writes the weights into `dir`, starting from those in `previous` (none:
    /// from scratch).
    pub fn train(
        &mut self,
        units: &[Vec<DataSample>],
        previous: Option<&Path>,
        dir: &Path,
        budget: &TrainingBudget,
        seed: u64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<TrainReport, LearnError> {
        let start = Instant::now();
        std::fs::create_dir_all(dir).map_err(|source| LearnError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let samples: Vec<&DataSample> = units.iter().flatten().collect();
        let labels: Vec<f32> = samples.iter().map(|s| s.meta.label_dps).collect();
        let out = dir.join(self.kind.weights_file());
        let description = format!(
            "intervention-based DAgger aggregate: {} samples labelled by the pilot",
            samples.len()
        );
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
        let loss = match self.kind {
            ControllerKind::Ridge => {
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
                file.save(&out)?;
                Some(mse)
            }
            ControllerKind::E2e => {
                let images: Vec<Frame> = samples.iter().map(|s| s.image.clone()).collect();
                let (mut model, epochs) = match previous {
                    Some(p) => (
                        Model::<ResNet8>::load(p.join(self.kind.weights_file()))?,
                        budget.e2e_finetune_epochs,
                    ),
                    None => (
                        Model::<ResNet8>::new(&ResNet8Config::dronet(), seed)?,
                        budget.e2e_first_epochs,
                    ),
                };
                model.meta.training = training;
                let losses = train_e2e(&mut model, &images, &labels, &cfg(epochs), progress)?;
                model.save(&out)?;
                losses.last().map(|l| l.train)
            }
            ControllerKind::Vae => {
                let encoder = self.encoder.as_ref().expect("loaded for the VAE");
                // Encoded per unit, so a resumed run batches exactly as an uninterrupted one.
                for unit in &units[self.latents.len()..] {
                    let images: Vec<Frame> = unit.iter().map(|s| s.image.clone()).collect();
                    self.latents.push(encode_latents(encoder, &images)?);
                }
                let latents = Tensor::cat(&self.latents, 0)?;
                let (mut head, epochs) = match previous {
                    Some(p) => (
                        Model::<MlpHead>::load(p.join(self.kind.weights_file()))?,
                        budget.head_finetune_epochs,
                    ),
                    None => (
                        Model::<MlpHead>::new(&MlpHeadConfig::paper(), seed)?,
                        budget.head_first_epochs,
                    ),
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
                self.place_encoder(dir)?;
                head.save(&out)?;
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
        let weights = self.kind.weights_file();
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| LearnError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let mut names: Vec<std::ffi::OsString> = std::fs::read_dir(previous)
            .map_err(io(previous))?
            .filter_map(|e| e.ok().map(|e| e.file_name()))
            .filter(|n| n != "train.json" && !n.to_string_lossy().ends_with(".partial"))
            .collect();
        names.sort_by_key(|n| n == weights);
        for name in names {
            let to = dir.join(&name);
            let bytes = std::fs::read(previous.join(&name)).map_err(io(&previous.join(&name)))?;
            crate::record::write_atomically(&to, &bytes).map_err(|e| LearnError::Io {
                path: e.path,
                source: std::io::Error::other(e.reason),
            })?;
        }
        Ok(())
    }

    /// Puts the frozen encoder beside the head, so that `rivernav fly --controller vae
    /// --weights DIR/vae_head.safetensors` finds it (a hard link where the file system
    /// allows, else a copy).
    fn place_encoder(&self, dir: &Path) -> Result<(), LearnError> {
        for (from, name) in [
            (self.encoder_path.clone(), "vae.safetensors"),
            (crate::policy::sidecar_path(&self.encoder_path), "vae.json"),
        ] {
            let to = dir.join(name);
            let io = |source| LearnError::Io {
                path: to.clone(),
                source,
            };
            if to.exists() {
                continue;
            }
            let partial = crate::record::partial_path(&to);
            let _ = std::fs::remove_file(&partial);
            if std::fs::hard_link(&from, &partial).is_err() {
                std::fs::copy(&from, &partial).map_err(io)?;
            }
            std::fs::rename(&partial, &to).map_err(io)?;
        }
        Ok(())
    }
}
