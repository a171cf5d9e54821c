//! Controllers by name, with their weights: the shipped defaults in `assets/` or a file the
//! user names.

use std::path::{Path, PathBuf};

use super::{
    Controller, E2eController, RidgeController, RidgeFile, Straight, VaeController, WeightsError,
};

/// Names of every controller rivernav can fly.
pub const CONTROLLER_NAMES: [&str; 4] = ["straight", "ridge", "e2e", "vae"];

/// A controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// Not a controller rivernav knows.
    #[error("unknown controller '{0}': available: straight, ridge, e2e, vae")]
    Unknown(String),
    /// No weights given and none shipped.
    #[error("no weights for '{name}': {} does not exist; train them with `rivernav train {name}` or pass --weights FILE", path.display())]
    NoWeights {
        /// The controller.
        name: String,
        /// Where the shipped weights were looked for.
        path: PathBuf,
    },
    /// The weights could not be loaded.
    #[error(transparent)]
    Weights(#[from] WeightsError),
}

/// A built controller and the SHA-256 of its weights file (none for `straight`).
pub struct Loaded {
    /// The controller.
    pub controller: Box<dyn Controller>,
    /// SHA-256 of the weights flown.
    pub weights_sha256: Option<String>,
}

/// The folder of shipped weights: `$RIVERNAV_ASSETS`, else `./assets` when it exists, else
/// the source tree's `assets/`.
pub fn assets_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("RIVERNAV_ASSETS") {
        return PathBuf::from(dir);
    }
    let local = PathBuf::from("assets");
    if local.join("vae.safetensors").exists() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")
}

fn shipped(name: &str, file: &str) -> Result<PathBuf, ControllerError> {
    let path = assets_dir().join(file);
    if path.exists() {
        Ok(path)
    } else {
        Err(ControllerError::NoWeights {
            name: name.to_string(),
            path,
        })
    }
}

/// Builds controller `name`; `weights` overrides the shipped file (for `vae`, the MLP head;
/// its encoder is `vae.safetensors` beside it, else the shipped one).
pub fn load_controller(name: &str, weights: Option<&Path>) -> Result<Loaded, ControllerError> {
    match name {
        "straight" => Ok(Loaded {
            controller: Box::new(Straight { yaw_rate_dps: 0.0 }),
            weights_sha256: None,
        }),
        "e2e" => {
            let path = weights
                .map(Path::to_path_buf)
                .map_or_else(|| shipped(name, "e2e.safetensors"), Ok)?;
            let c = E2eController::load(&path)?;
            let weights_sha256 = c.model().sha256.clone();
            Ok(Loaded {
                controller: Box::new(c),
                weights_sha256,
            })
        }
        "vae" => {
            let head = weights
                .map(Path::to_path_buf)
                .map_or_else(|| shipped(name, "vae_head.safetensors"), Ok)?;
            let beside = head.with_file_name("vae.safetensors");
            let encoder = if beside.exists() {
                beside
            } else {
                shipped(name, "vae.safetensors")?
            };
            let c = VaeController::load(&encoder, &head)?;
            let weights_sha256 = c.head().sha256.clone();
            Ok(Loaded {
                controller: Box::new(c),
                weights_sha256,
            })
        }
        "ridge" => {
            let path = weights
                .map(Path::to_path_buf)
                .map_or_else(|| shipped(name, "ridge.safetensors"), Ok)?;
            let file = RidgeFile::load(&path)?;
            Ok(Loaded {
                weights_sha256: file.sha256.clone(),
                controller: Box::new(RidgeController::new(file.model)),
            })
        }
        other => Err(ControllerError::Unknown(other.to_string())),
    }
}
