//! Trained networks on disk: `FILE.safetensors` (candle's `VarMap::save`; the tensor names
//! are the networks' `vb.pp` paths) plus a JSON sidecar `FILE.json` with the architecture and
//! its configuration, the input normalisation, the training data, the losses per epoch and
//! the rivernav version. Loading checks all of it and names the file (and the tensor) at
//! fault. Files are written as `NAME.partial` and renamed once complete.

use std::collections::BTreeMap;
use std::fmt::Debug;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use candle_core::{DType, Device, Shape, Tensor, Var};
use candle_nn::init::{Init, NormalOrUniform};
use candle_nn::var_builder::SimpleBackend;
use candle_nn::{VarBuilder, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::files::{FileError, sha256_file, sha256_hex, write_atomically, write_atomically_with};
use crate::flight::gaussian;

/// A network that can be built from its configuration and stored in a weights file.
pub trait Network: Sized {
    /// Its configuration, stored in the metadata sidecar.
    type Config: Clone + Debug + PartialEq + Serialize + DeserializeOwned;
    /// Its architecture name in the metadata (`resnet8`, `beta_vae`, `mlp_head`).
    const ARCHITECTURE: &'static str;
    /// Builds the network, taking its variables from `vb`.
    fn build(config: &Self::Config, vb: VarBuilder) -> candle_core::Result<Self>;
    /// What its input is, in words (checked on load).
    fn input_normalisation(config: &Self::Config) -> String;
}

/// What a network was trained on; free-form, filled by the caller before saving.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainingData {
    /// The data in words, e.g. "expert demonstrations, 10 Hz, 20 flights".
    pub description: String,
    /// The maps the images came from.
    pub maps: Vec<String>,
    /// Number of images (or samples) trained on.
    pub samples: usize,
    /// Seed of the training run (shuffling, initialisation, noise).
    pub seed: u64,
    /// For an MLP head: SHA-256 of the β-VAE weights file whose encoder produced its latents
    /// (`VaeController` refuses another encoder).
    pub encoder_sha256: Option<String>,
}

/// The losses of one training epoch.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EpochLoss {
    /// Epoch number, from 1, counting on across fine-tuning runs.
    pub epoch: usize,
    /// Mean training loss over the epoch's minibatches.
    pub train: f64,
    /// Loss on the held-out images after the epoch, when some were held out.
    pub holdout: Option<f64>,
    /// β-VAE only: mean reconstruction term (summed BCE per image).
    pub recon: Option<f64>,
    /// β-VAE only: mean KL term per image (before the factor β).
    pub kl: Option<f64>,
    /// β-VAE only: the reconstruction term on the held-out images, at the latent mean.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holdout_recon: Option<f64>,
    /// β-VAE only: the KL term on the held-out images.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holdout_kl: Option<f64>,
    /// Wall-clock time of the epoch, s.
    pub seconds: f64,
}

/// A weights file's metadata, apart from the architecture and its configuration.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelMeta {
    /// The input the network expects, in words.
    pub input_normalisation: String,
    /// What it was trained on.
    pub training: TrainingData,
    /// Losses per epoch, across all training runs.
    pub losses: Vec<EpochLoss>,
    /// The rivernav version that wrote the file.
    pub rivernav_version: String,
}

/// The metadata sidecar as written.
#[derive(Serialize)]
struct SidecarOut<'a, C> {
    architecture: &'a str,
    config: &'a C,
    #[serde(flatten)]
    meta: &'a ModelMeta,
}

/// The metadata sidecar as read.
#[derive(Deserialize)]
struct SidecarIn<C> {
    config: C,
    #[serde(flatten)]
    meta: ModelMeta,
}

/// Why weights could not be loaded or saved. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// The weights file does not exist.
    #[error("{}: weights file not found", path.display())]
    Missing {
        /// The file.
        path: PathBuf,
    },
    /// A weights file could not be written (or checksummed).
    #[error(transparent)]
    File(#[from] FileError),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The weights file is not a readable safetensors file (truncated, say).
    #[error("{}: corrupt safetensors file", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        #[source]
        source: candle_core::Error,
    },
    /// A tensor the network needs is not in the file.
    #[error("{}: tensor `{tensor}` is missing", path.display())]
    MissingTensor {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
    },
    /// The file holds a tensor the network does not have.
    #[error("{}: unexpected tensor `{tensor}` (not part of {architecture})", path.display())]
    UnexpectedTensor {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// The architecture being loaded.
        architecture: String,
    },
    /// A tensor has the wrong shape.
    #[error("{}: tensor `{tensor}` has shape {found:?}, expected {expected:?}", path.display())]
    WrongShape {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// The shape the network needs.
        expected: Vec<usize>,
        /// The shape in the file.
        found: Vec<usize>,
    },
    /// A tensor is not f32.
    #[error("{}: tensor `{tensor}` is {found:?}, expected F32", path.display())]
    WrongDtype {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// Its element type.
        found: DType,
    },
    /// The file holds another architecture.
    #[error("{}: architecture is `{found}`, expected `{expected}`", path.display())]
    WrongArchitecture {
        /// The metadata file.
        path: PathBuf,
        /// The architecture asked for.
        expected: String,
        /// The architecture in the file.
        found: String,
    },
    /// The network was trained on another input than the one it would be given.
    #[error("{}: input normalisation is `{found}`, expected `{expected}`", path.display())]
    WrongInput {
        /// The metadata file.
        path: PathBuf,
        /// The input this build gives the network.
        expected: String,
        /// The input in the file.
        found: String,
    },
    /// The metadata sidecar does not exist.
    #[error("{}: its metadata file {} is missing (`save` writes it next to the weights; copy it along with them)", weights.display(), path.display())]
    MetadataMissing {
        /// The weights file.
        weights: PathBuf,
        /// The sidecar's path.
        path: PathBuf,
    },
    /// The metadata sidecar cannot be parsed.
    #[error("{}: corrupt metadata: {reason}", path.display())]
    MetadataCorrupt {
        /// The sidecar's path.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An MLP head trained on another encoder's latents.
    #[error("{}: trained on the latents of encoder {expected}, but the β-VAE file is {found}", path.display())]
    EncoderMismatch {
        /// The head's weights file.
        path: PathBuf,
        /// SHA-256 of the encoder the head was trained on.
        expected: String,
        /// SHA-256 of the β-VAE file given.
        found: String,
    },
    /// The tensors were read but the network could not be built or filled from them.
    #[error("{}: {source}", path.display())]
    Candle {
        /// The file.
        path: PathBuf,
        /// candle's error.
        source: candle_core::Error,
    },
}

/// A network with its variables and metadata: what is trained, saved and loaded.
pub struct Model<N: Network> {
    /// The network; its tensors share storage with `varmap`.
    pub net: N,
    /// Its configuration.
    pub config: N::Config,
    /// Its trainable variables (and batch-norm statistics), by safetensors name.
    pub varmap: VarMap,
    /// Metadata: filled on load, extended by training, written by `save`.
    pub meta: ModelMeta,
    /// SHA-256 (hex) of the weights file it was last loaded from or saved to, if any.
    pub sha256: Option<String>,
}

impl<N: Network> Model<N> {
    /// A fresh network, initialised reproducibly from `seed` with candle's usual
    /// initialisers (Kaiming-normal weights, uniform biases, unit batch norms).
    pub fn new(config: &N::Config, seed: u64) -> candle_core::Result<Self> {
        let varmap = VarMap::new();
        let backend = SeededInit {
            vars: varmap.clone(),
            rng: Mutex::new(ChaCha8Rng::seed_from_u64(seed)),
        };
        let vb = VarBuilder::from_backend(Box::new(backend), DType::F32, Device::Cpu);
        let net = N::build(config, vb)?;
        Ok(Self {
            net,
            config: config.clone(),
            varmap,
            meta: ModelMeta {
                input_normalisation: N::input_normalisation(config),
                rivernav_version: crate::VERSION.to_string(),
                ..ModelMeta::default()
            },
            sha256: None,
        })
    }

    /// Loads `path` (`FILE.safetensors`) and its sidecar (`FILE.json`), checking the
    /// architecture, input, every tensor's presence, dtype and shape, and that the file
    /// holds nothing else.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, WeightsError> {
        let path = path.as_ref();
        let bytes = read_weights(path)?;
        let meta_path = sidecar_path(path);
        let sidecar: SidecarIn<N::Config> = read_sidecar(path, &meta_path, N::ARCHITECTURE)?;
        let expected_input = N::input_normalisation(&sidecar.config);
        if sidecar.meta.input_normalisation != expected_input {
            return Err(WeightsError::WrongInput {
                path: meta_path,
                expected: expected_input,
                found: sidecar.meta.input_normalisation,
            });
        }
        let tensors = read_tensors(path, &bytes)?;
        let candle_err = |source| WeightsError::Candle {
            path: path.to_path_buf(),
            source,
        };
        let mut model = Self::new(&sidecar.config, 0).map_err(candle_err)?;
        let vars = sorted_vars(&model.varmap).map_err(candle_err)?;
        for (name, var) in &vars {
            let tensor = checked_tensor(&tensors, path, name, var.dims())?;
            var.set(tensor).map_err(candle_err)?;
        }
        let mut extra: Vec<&String> = tensors.keys().filter(|k| !vars.contains_key(*k)).collect();
        extra.sort();
        if let Some(name) = extra.first() {
            return Err(WeightsError::UnexpectedTensor {
                path: path.to_path_buf(),
                tensor: (*name).clone(),
                architecture: N::ARCHITECTURE.to_string(),
            });
        }
        model.meta = sidecar.meta;
        model.sha256 = Some(sha256_hex(&bytes));
        Ok(model)
    }

    /// Writes `path` (`FILE.safetensors`) and its sidecar `FILE.json` (the metadata, with
    /// this build's rivernav version); returns the SHA-256 of the weights file, also kept in
    /// `sha256`.
    pub fn save(&mut self, path: impl AsRef<Path>) -> Result<String, WeightsError> {
        let sha = self.write(path.as_ref(), &self.meta)?;
        self.sha256 = Some(sha.clone());
        Ok(sha)
    }

    /// Writes the weights with `meta` instead of the model's own (a checkpoint during
    /// training, whose losses so far are not yet recorded); returns the file's SHA-256.
    pub fn write(&self, path: &Path, meta: &ModelMeta) -> Result<String, WeightsError> {
        let meta = ModelMeta {
            input_normalisation: N::input_normalisation(&self.config),
            rivernav_version: crate::VERSION.to_string(),
            ..meta.clone()
        };
        let json = serde_json::to_string_pretty(&SidecarOut {
            architecture: N::ARCHITECTURE,
            config: &self.config,
            meta: &meta,
        })
        .map_err(|e| WeightsError::MetadataCorrupt {
            path: sidecar_path(path),
            reason: e.to_string(),
        })?;
        // The sidecar first: a weights file under its name always has its metadata.
        write_atomically(&sidecar_path(path), json.as_bytes())?;
        write_atomically_with(path, |partial| {
            self.varmap
                .save(partial)
                .map_err(|source| WeightsError::Candle {
                    path: path.to_path_buf(),
                    source,
                })
        })?;
        Ok(sha256_file(path)?)
    }
}

/// The bytes of the weights file `path`.
pub(crate) fn read_weights(path: &Path) -> Result<Vec<u8>, WeightsError> {
    std::fs::read(path).map_err(|source| match source.kind() {
        std::io::ErrorKind::NotFound => WeightsError::Missing {
            path: path.to_path_buf(),
        },
        _ => WeightsError::Io {
            path: path.to_path_buf(),
            source,
        },
    })
}

/// The tensors of the safetensors file `path`, read as `bytes`.
pub(crate) fn read_tensors(
    path: &Path,
    bytes: &[u8],
) -> Result<std::collections::HashMap<String, Tensor>, WeightsError> {
    candle_core::safetensors::load_buffer(bytes, &Device::Cpu).map_err(|source| {
        WeightsError::Corrupt {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Tensor `name` of the file `path`, which must be there, f32 and of shape `dims`.
pub(crate) fn checked_tensor<'t>(
    tensors: &'t std::collections::HashMap<String, Tensor>,
    path: &Path,
    name: &str,
    dims: &[usize],
) -> Result<&'t Tensor, WeightsError> {
    let tensor = tensors
        .get(name)
        .ok_or_else(|| WeightsError::MissingTensor {
            path: path.to_path_buf(),
            tensor: name.to_string(),
        })?;
    if tensor.dtype() != DType::F32 {
        return Err(WeightsError::WrongDtype {
            path: path.to_path_buf(),
            tensor: name.to_string(),
            found: tensor.dtype(),
        });
    }
    if tensor.dims() != dims {
        return Err(WeightsError::WrongShape {
            path: path.to_path_buf(),
            tensor: name.to_string(),
            expected: dims.to_vec(),
            found: tensor.dims().to_vec(),
        });
    }
    Ok(tensor)
}

/// The metadata sidecar of a weights file: `FILE.safetensors` → `FILE.json`.
pub fn sidecar_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

/// The text of the sidecar `meta_path` of the weights file `weights`.
pub(crate) fn read_sidecar_text(weights: &Path, meta_path: &Path) -> Result<String, WeightsError> {
    std::fs::read_to_string(meta_path).map_err(|source| match source.kind() {
        std::io::ErrorKind::NotFound => WeightsError::MetadataMissing {
            weights: weights.to_path_buf(),
            path: meta_path.to_path_buf(),
        },
        _ => WeightsError::Io {
            path: meta_path.to_path_buf(),
            source,
        },
    })
}

/// Reads and checks a metadata sidecar: present, JSON, of `architecture`, complete.
fn read_sidecar<C: DeserializeOwned>(
    weights: &Path,
    meta_path: &Path,
    architecture: &str,
) -> Result<SidecarIn<C>, WeightsError> {
    let corrupt = |reason: String| WeightsError::MetadataCorrupt {
        path: meta_path.to_path_buf(),
        reason,
    };
    let text = read_sidecar_text(weights, meta_path)?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| corrupt(e.to_string()))?;
    let found = value
        .get("architecture")
        .and_then(|a| a.as_str())
        .ok_or_else(|| corrupt("no `architecture` string".to_string()))?;
    if found != architecture {
        return Err(WeightsError::WrongArchitecture {
            path: meta_path.to_path_buf(),
            expected: architecture.to_string(),
            found: found.to_string(),
        });
    }
    serde_json::from_value(value).map_err(|e| corrupt(e.to_string()))
}

/// The variables of `varmap` by name, in name order.
pub(crate) fn sorted_vars(varmap: &VarMap) -> candle_core::Result<BTreeMap<String, Var>> {
    let data = varmap
        .data()
        .lock()
        .map_err(|_| candle_core::Error::Msg("variable map lock poisoned".to_string()))?;
    Ok(data.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
}

/// A `VarBuilder` backend that creates missing variables in a `VarMap` from a seeded RNG
/// (candle's CPU RNG cannot be seeded), following candle's initialiser hints.
struct SeededInit {
    vars: VarMap,
    rng: Mutex<ChaCha8Rng>,
}

impl SimpleBackend for SeededInit {
    fn get(
        &self,
        shape: Shape,
        name: &str,
        init: Init,
        dtype: DType,
        dev: &Device,
    ) -> candle_core::Result<Tensor> {
        let poisoned = || candle_core::Error::Msg("variable map lock poisoned".to_string());
        let mut data = self.vars.data().lock().map_err(|_| poisoned())?;
        if let Some(var) = data.get(name) {
            if var.shape() != &shape {
                candle_core::bail!("shape mismatch on {name}: {shape:?} <> {:?}", var.shape());
            }
            return Ok(var.as_tensor().clone());
        }
        let values = {
            let mut rng = self.rng.lock().map_err(|_| poisoned())?;
            sample(init, &shape, &mut rng)
        };
        let var = Var::from_tensor(&Tensor::from_vec(values, shape, dev)?.to_dtype(dtype)?)?;
        let tensor = var.as_tensor().clone();
        data.insert(name.to_string(), var);
        Ok(tensor)
    }

    fn get_unchecked(&self, name: &str, _: DType, _: &Device) -> candle_core::Result<Tensor> {
        candle_core::bail!("no shape given for `{name}`")
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.vars
            .data()
            .lock()
            .is_ok_and(|data| data.contains_key(name))
    }
}

/// Values drawn as candle's `Init::var` would, from `rng`.
fn sample(init: Init, shape: &Shape, rng: &mut ChaCha8Rng) -> Vec<f32> {
    let n = shape.elem_count();
    let uniform = |rng: &mut ChaCha8Rng, lo: f64, up: f64| -> f32 {
        if up > lo {
            rng.random_range(lo..up) as f32
        } else {
            lo as f32
        }
    };
    match init {
        Init::Const(c) => vec![c as f32; n],
        Init::Uniform { lo, up } => (0..n).map(|_| uniform(rng, lo, up)).collect(),
        Init::Randn { mean, stdev } => (0..n)
            .map(|_| mean as f32 + stdev as f32 * gaussian(rng))
            .collect(),
        Init::Kaiming {
            dist,
            fan,
            non_linearity,
        } => {
            let fan = fan.for_shape(shape).max(1);
            let std = non_linearity.gain() / (fan as f64).sqrt();
            match dist {
                NormalOrUniform::Normal => (0..n).map(|_| std as f32 * gaussian(rng)).collect(),
                NormalOrUniform::Uniform => {
                    let bound = 3f64.sqrt() * std;
                    (0..n).map(|_| uniform(rng, -bound, bound)).collect()
                }
            }
        }
    }
}

/// A regression output layer (`in_dim` → 1) that starts near zero: weights drawn with
/// standard deviation 0.1/√in_dim (a tenth of candle's Kaiming scale) and a zero bias, so an
/// untrained network commands about 0 deg/s rather than ±100.
pub(crate) fn regression_output(
    in_dim: usize,
    vb: VarBuilder,
) -> candle_core::Result<candle_nn::Linear> {
    let stdev = 0.1 / (in_dim.max(1) as f64).sqrt();
    let weight = vb.get_with_hints((1, in_dim), "weight", Init::Randn { mean: 0.0, stdev })?;
    let bias = vb.get_with_hints(1, "bias", Init::Const(0.0))?;
    Ok(candle_nn::Linear::new(weight, Some(bias)))
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use super::*;
    use crate::nets::mlp_head::{MlpHead, MlpHeadConfig};
    use crate::nets::net_input::testing::blob_dataset;
    use crate::nets::net_input::{self};
    use crate::nets::resnet8::{ResNet8, ResNet8Config};
    use crate::nets::train::{TrainConfig, train_e2e};
    use crate::nets::vae::{BetaVae, VaeConfig};

    type Test = Result<(), Box<dyn std::error::Error>>;

    fn head_file(dir: &Path) -> Result<PathBuf, Box<dyn std::error::Error>> {
        let path = dir.join("head.safetensors");
        let mut model = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 1)?;
        model.save(&path)?;
        Ok(path)
    }

    /// The error of loading `path` as an MLP head, checked to name `path`.
    fn load_err(path: &Path) -> WeightsError {
        match Model::<MlpHead>::load(path) {
            Ok(_) => panic!("{} loaded", path.display()),
            Err(e) => {
                let stem = path
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or_default();
                assert!(e.to_string().contains(stem), "`{e}` does not name {stem}");
                e
            }
        }
    }

    #[test]
    fn resnet8_round_trip_gives_identical_outputs() -> Test {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("e2e.safetensors");
        let (images, yaw) = blob_dataset(16, 8);
        let mut model = Model::<ResNet8>::new(&ResNet8Config::dronet(), 2)?;
        // Trained a little, so that the batch-norm statistics are not the defaults.
        let cfg = TrainConfig {
            epochs: 2,
            batch_size: 8,
            holdout_fraction: 0.0,
            ..TrainConfig::default()
        };
        train_e2e(&mut model, &images, &yaw, &cfg, &mut |_| {})?;
        model.meta.training.description = "blobs".to_string();
        let sha = model.save(&path)?;
        let loaded = Model::<ResNet8>::load(&path)?;
        assert_eq!(loaded.sha256.as_deref(), Some(sha.as_str()));
        assert_eq!(sha, sha256_file(&path)?);
        assert_eq!(loaded.config, model.config);
        assert_eq!(loaded.meta.training, model.meta.training);
        assert_eq!(loaded.meta.rivernav_version, crate::VERSION);
        // JSON keeps the losses to about the last bit.
        assert_eq!(loaded.meta.losses.len(), 2);
        for (a, b) in loaded.meta.losses.iter().zip(&model.meta.losses) {
            assert_eq!(a.epoch, b.epoch);
            assert!((a.train - b.train).abs() <= 1e-12 * b.train.abs());
        }
        let x = net_input::to_batch(&images, &[0, 1, 2, 3])?;
        let a = model.net.forward(&x)?.flatten_all()?.to_vec1::<f32>()?;
        let b = loaded.net.forward(&x)?.flatten_all()?.to_vec1::<f32>()?;
        assert_eq!(a, b);
        let (mut fa, mut fb) = (model.net.pack()?, loaded.net.pack()?);
        for (image, want) in images.iter().zip(&a) {
            let (ya, yb) = (fa.forward(image), fb.forward(image));
            assert_eq!(ya, yb);
            assert!(
                (ya - want).abs() < 1e-3 * want.abs().max(1.0),
                "{ya} vs {want}"
            );
        }
        Ok(())
    }

    #[test]
    fn vae_and_head_round_trip_give_identical_outputs() -> Test {
        let dir = tempfile::tempdir()?;
        let (vae_path, head_path) = (
            dir.path().join("vae.safetensors"),
            dir.path().join("head.safetensors"),
        );
        let mut vae = Model::<BetaVae>::new(&VaeConfig::paper(), 3)?;
        let mut head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 4)?;
        vae.save(&vae_path)?;
        head.save(&head_path)?;
        let (vae2, head2) = (
            Model::<BetaVae>::load(&vae_path)?,
            Model::<MlpHead>::load(&head_path)?,
        );
        let (images, _) = blob_dataset(2, 9);
        let x = net_input::to_batch(&images, &[0, 1])?;
        let recon = |v: &Model<BetaVae>| v.net.reconstruct(&x)?.flatten_all()?.to_vec1::<f32>();
        assert_eq!(recon(&vae)?, recon(&vae2)?);
        let yaw = |v: &Model<BetaVae>, h: &Model<MlpHead>| {
            h.net
                .forward(&v.net.encoder().forward(&x)?.0)?
                .flatten_all()?
                .to_vec1::<f32>()
        };
        assert_eq!(yaw(&vae, &head)?, yaw(&vae2, &head2)?);
        Ok(())
    }

    #[test]
    fn missing_and_corrupt_files_name_the_file() -> Test {
        let dir = tempfile::tempdir()?;
        let missing = load_err(&dir.path().join("nothing.safetensors"));
        assert!(matches!(missing, WeightsError::Missing { .. }), "{missing}");

        let path = head_file(dir.path())?;
        let bytes = std::fs::read(&path)?;
        std::fs::write(&path, &bytes[..bytes.len() / 2])?;
        let truncated = load_err(&path);
        assert!(
            matches!(truncated, WeightsError::Corrupt { .. }),
            "{truncated}"
        );
        std::fs::write(&path, b"not a safetensors file")?;
        assert!(matches!(load_err(&path), WeightsError::Corrupt { .. }));
        // A header claiming 10 GB in a file of a few bytes is refused, not allocated.
        let mut hostile = 10_000_000_000u64.to_le_bytes().to_vec();
        hostile.extend_from_slice(b"{}");
        std::fs::write(&path, &hostile)?;
        let e = load_err(&path);
        assert!(matches!(e, WeightsError::Corrupt { .. }), "{e}");
        assert!(e.to_string().contains("head.safetensors"), "{e}");

        let path = head_file(dir.path())?;
        std::fs::remove_file(sidecar_path(&path))?;
        assert!(matches!(
            load_err(&path),
            WeightsError::MetadataMissing { .. }
        ));
        std::fs::write(sidecar_path(&path), "{ \"architecture\": ")?;
        assert!(matches!(
            load_err(&path),
            WeightsError::MetadataCorrupt { .. }
        ));
        std::fs::write(sidecar_path(&path), "{ \"architecture\": \"mlp_head\" }")?;
        assert!(matches!(
            load_err(&path),
            WeightsError::MetadataCorrupt { .. }
        ));
        Ok(())
    }

    #[test]
    fn wrong_architecture_is_refused() -> Test {
        let dir = tempfile::tempdir()?;
        let path = head_file(dir.path())?;
        match Model::<ResNet8>::load(&path) {
            Err(e @ WeightsError::WrongArchitecture { .. }) => {
                assert!(e.to_string().contains("head.json"), "{e}");
                assert!(e.to_string().contains("mlp_head"), "{e}");
            }
            other => panic!("expected a wrong architecture, got {:?}", other.err()),
        }
        Ok(())
    }

    #[test]
    fn wrong_missing_extra_and_mistyped_tensors_are_named() -> Test {
        let dir = tempfile::tempdir()?;
        // Wrong shape: weights of a narrower head under the standard head's metadata.
        let path = dir.path().join("narrow.safetensors");
        let narrow = MlpHeadConfig {
            hidden: [128, 32],
            ..MlpHeadConfig::paper()
        };
        Model::<MlpHead>::new(&narrow, 1)?.save(&path)?;
        let meta = std::fs::read_to_string(sidecar_path(&path))?.replace("32", "64");
        std::fs::write(sidecar_path(&path), meta)?;
        match load_err(&path) {
            WeightsError::WrongShape {
                tensor,
                expected,
                found,
                ..
            } => {
                assert_eq!(tensor, "fc2.bias");
                assert_eq!((expected, found), (vec![64], vec![32]));
            }
            e => panic!("expected a wrong shape, got {e}"),
        }

        // Missing, extra and f64 tensors, written with the right metadata.
        let path = head_file(dir.path())?;
        let tensors = candle_core::safetensors::load(&path, &Device::Cpu)?;
        let rewrite = |edit: &dyn Fn(&mut HashMap<String, Tensor>)| -> candle_core::Result<()> {
            let mut t = tensors.clone();
            edit(&mut t);
            candle_core::safetensors::save(&t, &path)
        };
        rewrite(&|t| {
            t.remove("out.bias");
        })?;
        let e = load_err(&path);
        assert!(matches!(&e, WeightsError::MissingTensor { tensor, .. } if tensor == "out.bias"));
        assert!(e.to_string().contains("out.bias"), "{e}");
        rewrite(&|t| {
            t.insert("extra.weight".to_string(), t["out.bias"].clone());
        })?;
        let e = load_err(&path);
        assert!(
            matches!(&e, WeightsError::UnexpectedTensor { tensor, .. } if tensor == "extra.weight")
        );
        rewrite(&|t| {
            let f64_bias = t["out.bias"].to_dtype(DType::F64).expect("f64");
            t.insert("out.bias".to_string(), f64_bias);
        })?;
        let e = load_err(&path);
        assert!(matches!(&e, WeightsError::WrongDtype { tensor, .. } if tensor == "out.bias"));
        Ok(())
    }
}
