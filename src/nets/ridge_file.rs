//! A ridge model on disk, in the style of the networks' files (`weights`): `FILE.safetensors`
//! with the f32 tensors `weights`, `mean`, `std` (each `[2736]`) and `bias`, `lambda`
//! (each `[1]`), plus a JSON sidecar `FILE.json` with the architecture (`ridge`), the input
//! (the hand-made features), the training data, the λ search and the rivernav version.
//! Loading checks all of it and names the file (and the tensor) at fault.

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::ridge::{LambdaScore, RidgeModel};
use super::weights::{
    TrainingData, WeightsError, checked_tensor, read_sidecar_text, read_tensors, read_weights,
    sidecar_path,
};
use crate::features::FEATURES_PER_FRAME;
use crate::files::{sha256_file, write_atomically, write_atomically_with};

/// The architecture name in a ridge sidecar.
pub const RIDGE_ARCHITECTURE: &str = "ridge";

/// The input a ridge model takes, in words (checked on load).
pub const RIDGE_INPUT: &str = "FeatureExtractor features of the 320x240 camera frame: \
6x8 windows x (Hough, structure tensor, Laws, optical flow) = 2736 values, z-scored by the \
file's mean and std";

/// A ridge model's metadata sidecar.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RidgeMeta {
    /// Always `ridge`.
    pub architecture: String,
    /// The input the model expects, in words.
    pub input_normalisation: String,
    /// What it was fitted on.
    pub training: TrainingData,
    /// Held-out mean squared error, (deg/s)², of each candidate λ.
    pub lambda_scores: Vec<(f32, f32)>,
    /// Mean squared error on all the training samples, (deg/s)².
    pub train_mse: f64,
    /// Wall-clock time of the fit, s.
    pub seconds: f64,
    /// The rivernav version that wrote the file.
    pub rivernav_version: String,
}

impl RidgeMeta {
    /// Metadata for a fit: the λ search and training error, with this build's version.
    pub fn new(
        training: TrainingData,
        scores: &[LambdaScore],
        train_mse: f64,
        seconds: f64,
    ) -> Self {
        Self {
            architecture: RIDGE_ARCHITECTURE.to_string(),
            input_normalisation: RIDGE_INPUT.to_string(),
            training,
            lambda_scores: scores.iter().map(|s| (s.lambda, s.holdout_mse)).collect(),
            train_mse,
            seconds,
            rivernav_version: crate::VERSION.to_string(),
        }
    }
}

/// A ridge model with its metadata: what `rivernav train ridge` writes and `fly` loads.
#[derive(Debug, Clone, PartialEq)]
pub struct RidgeFile {
    /// The model.
    pub model: RidgeModel,
    /// Its metadata.
    pub meta: RidgeMeta,
    /// SHA-256 (hex) of the weights file it was last loaded from or saved to, if any.
    pub sha256: Option<String>,
}

impl RidgeFile {
    /// Writes `path` (`FILE.safetensors`) and its sidecar `FILE.json`; returns the weights
    /// file's SHA-256, also kept in `sha256`.
    pub fn save(&mut self, path: impl AsRef<Path>) -> Result<String, WeightsError> {
        let path = path.as_ref();
        let candle = |source| WeightsError::Candle {
            path: path.to_path_buf(),
            source,
        };
        let m = &self.model;
        let vector = |v: &[f32]| Tensor::from_slice(v, v.len(), &Device::Cpu);
        let tensors: HashMap<String, Tensor> = [
            ("weights", vector(&m.weights)),
            ("mean", vector(&m.mean)),
            ("std", vector(&m.std)),
            ("bias", vector(&[m.bias])),
            ("lambda", vector(&[m.lambda])),
        ]
        .into_iter()
        .map(|(k, t)| Ok((k.to_string(), t?)))
        .collect::<candle_core::Result<_>>()
        .map_err(candle)?;
        let meta_path = sidecar_path(path);
        let meta = RidgeMeta {
            architecture: RIDGE_ARCHITECTURE.to_string(),
            input_normalisation: RIDGE_INPUT.to_string(),
            rivernav_version: crate::VERSION.to_string(),
            ..self.meta.clone()
        };
        let json =
            serde_json::to_string_pretty(&meta).map_err(|e| WeightsError::MetadataCorrupt {
                path: meta_path.clone(),
                reason: e.to_string(),
            })?;
        // The sidecar first: a weights file under its name always has its metadata.
        write_atomically(&meta_path, json.as_bytes())?;
        write_atomically_with(path, |partial| {
            candle_core::safetensors::save(&tensors, partial).map_err(candle)
        })?;
        let sha = sha256_file(path)?;
        self.meta = meta;
        self.sha256 = Some(sha.clone());
        Ok(sha)
    }

    /// Loads `path` and its sidecar, checking the architecture, the input, and each
    /// tensor's presence, dtype and shape.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, WeightsError> {
        let path = path.as_ref();
        let meta_path = sidecar_path(path);
        let bytes = read_weights(path)?;
        let meta = read_meta(path, &meta_path)?;
        let tensors = read_tensors(path, &bytes)?;
        let get = |name: &str, len: usize| -> Result<Vec<f32>, WeightsError> {
            let t = checked_tensor(&tensors, path, name, &[len])?;
            t.to_vec1::<f32>().map_err(|source| WeightsError::Candle {
                path: path.to_path_buf(),
                source,
            })
        };
        let n = FEATURES_PER_FRAME;
        let model = RidgeModel {
            weights: get("weights", n)?,
            mean: get("mean", n)?,
            std: get("std", n)?,
            bias: get("bias", 1)?[0],
            lambda: get("lambda", 1)?[0],
        };
        let known = ["weights", "mean", "std", "bias", "lambda"];
        let mut extra: Vec<&String> = tensors
            .keys()
            .filter(|k| !known.contains(&k.as_str()))
            .collect();
        extra.sort();
        if let Some(name) = extra.first() {
            return Err(WeightsError::UnexpectedTensor {
                path: path.to_path_buf(),
                tensor: (*name).clone(),
                architecture: RIDGE_ARCHITECTURE.to_string(),
            });
        }
        Ok(Self {
            model,
            meta,
            sha256: Some(sha256_file(path)?),
        })
    }
}

/// Reads and checks a ridge sidecar: present, JSON, `ridge`, on the features this build gives.
fn read_meta(weights: &Path, meta_path: &Path) -> Result<RidgeMeta, WeightsError> {
    let text = read_sidecar_text(weights, meta_path)?;
    let meta: RidgeMeta =
        serde_json::from_str(&text).map_err(|e| WeightsError::MetadataCorrupt {
            path: meta_path.to_path_buf(),
            reason: e.to_string(),
        })?;
    if meta.architecture != RIDGE_ARCHITECTURE {
        return Err(WeightsError::WrongArchitecture {
            path: meta_path.to_path_buf(),
            expected: RIDGE_ARCHITECTURE.to_string(),
            found: meta.architecture,
        });
    }
    if meta.input_normalisation != RIDGE_INPUT {
        return Err(WeightsError::WrongInput {
            path: meta_path.to_path_buf(),
            expected: RIDGE_INPUT.to_string(),
            found: meta.input_normalisation,
        });
    }
    Ok(meta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ridge_files_round_trip_and_bad_ones_are_named() -> Result<(), WeightsError> {
        let dir = std::env::temp_dir().join(format!("rivernav-ridge-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|source| WeightsError::Io {
            path: dir.clone(),
            source,
        })?;
        let path = dir.join("r.safetensors");
        let mut model = RidgeModel::zeros();
        model.weights[3] = 0.5;
        model.bias = 1.5;
        let mut file = RidgeFile {
            model,
            meta: RidgeMeta::new(TrainingData::default(), &[], 0.0, 0.0),
            sha256: None,
        };
        let sha = file.save(&path)?;
        let back = RidgeFile::load(&path)?;
        assert_eq!(back.model, file.model);
        assert_eq!(back.sha256.as_deref(), Some(sha.as_str()));
        let missing = RidgeFile::load(dir.join("none.safetensors"));
        assert!(matches!(missing, Err(WeightsError::Missing { .. })));
        std::fs::write(&path, b"junk").map_err(|source| WeightsError::Io {
            path: path.clone(),
            source,
        })?;
        let corrupt = RidgeFile::load(&path);
        assert!(
            matches!(&corrupt, Err(WeightsError::Corrupt { path: p, .. }) if p == &path),
            "{corrupt:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
        Ok(())
    }
}
