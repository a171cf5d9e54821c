//! Every controller kind rivernav flies, in one table: its name, what its recordings show,
//! its weights files, how it is trained, and how it is built with the shipped weights or
//! a file the user names. The command line, DAgger and the report read this table; nothing
//! else lists controllers.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{
    AssetsError, Controller, E2eController, OnnxController, RidgeController, Straight,
    VaeController, assets_dir, onnx_name,
};
use crate::nets::{OCCLUSION_LABEL, OnnxError, RidgeFile, WeightsError};

/// A controller kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Holds 0 deg/s whatever it sees: the paper's "no input" UAV.
    Straight,
    /// Ridge regression on hand-made features (paper, section 3.2.1).
    Ridge,
    /// The end-to-end ResNet-8 (section 3.2.2).
    E2e,
    /// The β-VAE's frozen encoder and an MLP head (section 3.2.3).
    Vae,
    /// A user's ONNX network (`onnx:MODEL.onnx`), flown under its contract (docs/onnx.md).
    Onnx,
}

/// The explanation views a controller's recordings show beside the camera (its attention
/// map, when it has one, is drawn over the camera frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Views {
    /// The network's input image (64×64).
    pub network_input: bool,
    /// The VAE's reconstruction of its input.
    pub reconstruction: bool,
    /// What its attention overlay is, as the camera view's title says (none: no overlay).
    pub attention: Option<&'static str>,
}

/// How a controller kind learns from a pilot's labelled frames (`rivernav train` and each
/// DAgger iteration).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Training {
    /// Nothing to learn.
    None,
    /// The ridge model refitted in closed form on every sample's hand-made features.
    RidgeOnFeatures,
    /// The whole network: from scratch on the first data, then fine-tuned on the aggregate.
    EndToEnd,
    /// Only the MLP head, on latents of the frozen β-VAE encoder (the paper freezes it).
    HeadOnFrozenEncoder,
    /// The user's own command (`dagger --train-cmd`), which writes the next ONNX model.
    ExternalCommand,
}

/// One row of the registry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KindInfo {
    /// Its name, as `--controller` takes it.
    pub name: &'static str,
    /// What its recordings show.
    pub views: Views,
    /// The weights file it flies (the shipped one in `assets/`, and the one each DAgger
    /// iteration writes); none for `straight`.
    pub weights_file: Option<&'static str>,
    /// How it is trained.
    pub training: Training,
    /// Its colour in figures, RGB.
    pub colour: [u8; 3],
}

/// The registry, in `ControllerKind`'s order.
const REGISTRY: [KindInfo; 5] = [
    // Straight
    KindInfo {
        name: "straight",
        views: Views {
            network_input: false,
            reconstruction: false,
            attention: None,
        },
        weights_file: None,
        training: Training::None,
        colour: [110, 110, 110],
    },
    // Ridge
    KindInfo {
        name: "ridge",
        views: Views {
            network_input: false,
            reconstruction: false,
            attention: Some("window contributions"),
        },
        weights_file: Some("ridge.safetensors"),
        training: Training::RidgeOnFeatures,
        colour: [230, 140, 30],
    },
    // E2e
    KindInfo {
        name: "e2e",
        views: Views {
            network_input: true,
            reconstruction: false,
            attention: Some("Grad-CAM"),
        },
        weights_file: Some("e2e.safetensors"),
        training: Training::EndToEnd,
        colour: [200, 50, 60],
    },
    // Vae
    KindInfo {
        name: "vae",
        views: Views {
            network_input: true,
            reconstruction: true,
            attention: Some("Grad-CAM"),
        },
        weights_file: Some("vae_head.safetensors"),
        training: Training::HeadOnFrozenEncoder,
        colour: [40, 110, 200],
    },
    // Onnx
    KindInfo {
        name: "onnx",
        views: Views {
            network_input: true,
            reconstruction: false,
            attention: Some(OCCLUSION_LABEL),
        },
        weights_file: Some("model.onnx"),
        training: Training::ExternalCommand,
        colour: [40, 150, 90],
    },
];

/// The β-VAE's frozen encoder, beside the head's weights or in `assets/`.
pub const VAE_ENCODER_FILE: &str = "vae.safetensors";

/// A controller could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// Not a controller rivernav knows.
    #[error("unknown controller '{name}': available: {}, onnx:MODEL.onnx (or a path ending in .onnx)", ControllerKind::BUILT_IN.map(ControllerKind::name).join(", "))]
    Unknown {
        /// What was asked for.
        name: String,
    },
    /// Not one that learns (where a trained one is needed).
    #[error("'{name}' has nothing to learn: use one of {}", ControllerKind::LEARNED.map(ControllerKind::name).join(", "))]
    NotLearned {
        /// The controller.
        name: String,
    },
    /// No weights given and none shipped.
    #[error("no weights for '{name}': {} does not exist; make the shipped set with `rivernav train assets` or pass --weights FILE", path.display())]
    NoWeights {
        /// The controller.
        name: String,
        /// Where the shipped weights were looked for.
        path: PathBuf,
    },
    /// The weights could not be loaded.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// A kind with no network to write as ONNX.
    #[error("'{name}' has no network to export as ONNX: use e2e or vae")]
    NotExportable {
        /// The controller.
        name: String,
    },
    /// rivernav's network could not be written as ONNX.
    #[error("writing {name}'s network as ONNX: {source}")]
    Export {
        /// The controller.
        name: String,
        /// Why.
        #[source]
        source: candle_core::Error,
    },
    /// `onnx` named without its model.
    #[error("'onnx' needs its model: --controller onnx:MODEL.onnx")]
    NoModel,
    /// The ONNX model could not be loaded, or does not keep its contract.
    #[error(transparent)]
    Onnx(#[from] OnnxError),
    /// The shipped weights could not be written out.
    #[error(transparent)]
    Assets(#[from] AssetsError),
}

/// A built controller, what it was built from, and the SHA-256 of its weights file (none
/// for `straight`).
pub struct Loaded {
    /// The controller.
    pub controller: Box<dyn Controller>,
    /// SHA-256 of the weights flown.
    pub weights_sha256: Option<String>,
    /// What it was built from (its weights file made absolute), for re-simulation.
    pub spec: ControllerSpec,
}

impl ControllerKind {
    /// Every kind.
    pub const ALL: [ControllerKind; 5] = [
        Self::Straight,
        Self::Ridge,
        Self::E2e,
        Self::Vae,
        Self::Onnx,
    ];
    /// rivernav's own kinds (all but `onnx`).
    pub const BUILT_IN: [ControllerKind; 4] = [Self::Straight, Self::Ridge, Self::E2e, Self::Vae];
    /// The kinds that learn, in the paper's group order (Table 2's groups 1–3).
    pub const LEARNED: [ControllerKind; 3] = [Self::Ridge, Self::E2e, Self::Vae];

    /// Its row of the registry.
    pub const fn info(self) -> &'static KindInfo {
        &REGISTRY[self as usize]
    }

    /// Its name, as `--controller` takes it.
    pub const fn name(self) -> &'static str {
        self.info().name
    }

    /// The kind called `name`.
    pub fn parse(name: &str) -> Result<Self, ControllerError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| ControllerError::Unknown {
                name: name.to_string(),
            })
    }

    /// The kind called `name`, which must learn.
    pub fn parse_learned(name: &str) -> Result<Self, ControllerError> {
        let kind = Self::parse(name)?;
        match kind.info().training {
            Training::None => Err(ControllerError::NotLearned {
                name: name.to_string(),
            }),
            _ => Ok(kind),
        }
    }

    /// Whether it sees the camera (a flight without a recording renders only for those).
    pub fn needs_camera(self) -> bool {
        self != Self::Straight
    }

    /// Whether its training data keep the hand-made features of each frame.
    pub fn needs_features(self) -> bool {
        self.info().training == Training::RidgeOnFeatures
    }

    /// The weights file this kind flies (`straight`: none).
    pub fn weights_file(self) -> Option<&'static str> {
        self.info().weights_file
    }

    /// Builds the controller; `weights` overrides the shipped file (for `vae`, the MLP
    /// head; its encoder is `vae.safetensors` beside it, else the shipped one).
    pub fn load(self, weights: Option<&Path>) -> Result<Loaded, ControllerError> {
        let (controller, weights_sha256): (Box<dyn Controller>, _) = match self {
            Self::Straight => (Box::new(Straight { yaw_rate_dps: 0.0 }), None),
            Self::Onnx => {
                let c = OnnxController::load(weights.ok_or(ControllerError::NoModel)?)?;
                let sha = Some(c.model().sha256.clone());
                (Box::new(c), sha)
            }
            Self::Ridge => {
                let file = RidgeFile::load(self.weights_path(weights)?)?;
                (Box::new(RidgeController::new(file.model)), file.sha256)
            }
            Self::E2e => {
                let c = E2eController::load(self.weights_path(weights)?)?;
                let sha = c.model().sha256.clone();
                (Box::new(c), sha)
            }
            Self::Vae => {
                let head = self.weights_path(weights)?;
                let c = VaeController::load(&encoder_for(&head)?, &head)?;
                let sha = c.head().sha256.clone();
                (Box::new(c), sha)
            }
        };
        Ok(Loaded {
            controller,
            weights_sha256,
            spec: ControllerSpec {
                kind: self,
                weights: weights.map(|w| std::path::absolute(w).unwrap_or_else(|_| w.into())),
            },
        })
    }

    /// `weights`, else the shipped weights file of this kind.
    pub(super) fn weights_path(self, weights: Option<&Path>) -> Result<PathBuf, ControllerError> {
        match weights {
            Some(p) => Ok(p.to_path_buf()),
            None => shipped(self.name(), self.weights_file().unwrap_or_default()),
        }
    }

    /// Builds the controller from the weights a training wrote into `dir`.
    pub fn load_from_dir(self, dir: &Path) -> Result<Loaded, ControllerError> {
        match self.weights_file() {
            Some(file) => self.load(Some(&dir.join(file))),
            None => self.load(None),
        }
    }
}

/// The VAE encoder flown with the head `head`: `vae.safetensors` beside it, else the
/// shipped one.
pub(super) fn encoder_for(head: &Path) -> Result<PathBuf, ControllerError> {
    let beside = head.with_file_name(VAE_ENCODER_FILE);
    if beside.exists() {
        Ok(beside)
    } else {
        shipped(ControllerKind::Vae.name(), VAE_ENCODER_FILE)
    }
}

fn shipped(name: &str, file: &str) -> Result<PathBuf, ControllerError> {
    let path = assets_dir()?.join(file);
    if path.exists() {
        Ok(path)
    } else {
        Err(ControllerError::NoWeights {
            name: name.to_string(),
            path,
        })
    }
}

/// A controller as the command line names it: a kind, with the weights (or, for `onnx`, the
/// model) it flies instead of the shipped ones.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ControllerSpec {
    /// The kind.
    pub kind: ControllerKind,
    /// Its weights or model file (none: the shipped weights).
    pub weights: Option<PathBuf>,
}

impl ControllerSpec {
    /// A kind with its shipped weights.
    pub fn shipped(kind: ControllerKind) -> Self {
        Self {
            kind,
            weights: None,
        }
    }

    /// `straight`, `ridge`, `e2e`, `vae`, `onnx:MODEL.onnx`, or a path ending in `.onnx`.
    pub fn parse(text: &str) -> Result<Self, ControllerError> {
        if let Some(model) = text.strip_prefix("onnx:") {
            if model.is_empty() {
                return Err(ControllerError::NoModel);
            }
            return Ok(Self {
                kind: ControllerKind::Onnx,
                weights: Some(PathBuf::from(model)),
            });
        }
        if text.ends_with(".onnx") {
            return Ok(Self {
                kind: ControllerKind::Onnx,
                weights: Some(PathBuf::from(text)),
            });
        }
        match ControllerKind::parse(text)? {
            ControllerKind::Onnx => Err(ControllerError::NoModel),
            kind => Ok(Self::shipped(kind)),
        }
    }

    /// The same kind flying `weights` instead, when given (`--weights FILE`).
    pub fn with_weights(&self, weights: Option<&Path>) -> Self {
        Self {
            kind: self.kind,
            weights: weights
                .map(Path::to_path_buf)
                .or_else(|| self.weights.clone()),
        }
    }

    /// Its flight id: the kind's name, or an ONNX model's file stem.
    pub fn id(&self) -> String {
        match (self.kind, &self.weights) {
            (ControllerKind::Onnx, Some(model)) => onnx_name(model),
            (kind, _) => kind.name().to_string(),
        }
    }

    /// Builds it (see `ControllerKind::load`).
    pub fn load(&self) -> Result<Loaded, ControllerError> {
        self.kind.load(self.weights.as_deref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_is_found_by_its_own_name_and_unknown_names_list_them_all() {
        for kind in ControllerKind::ALL {
            assert_eq!(ControllerKind::parse(kind.name()).ok(), Some(kind));
        }
        let err = ControllerKind::parse("nope").err().map(|e| e.to_string());
        assert_eq!(
            err.as_deref(),
            Some(
                "unknown controller 'nope': available: straight, ridge, e2e, vae, onnx:MODEL.onnx (or a path ending in .onnx)"
            )
        );
        assert!(ControllerKind::parse_learned("straight").is_err());
        let spec = ControllerSpec::parse("onnx:models/my policy.onnx").unwrap();
        assert_eq!(spec.kind, ControllerKind::Onnx);
        assert_eq!(spec.id(), "my_policy");
        assert_eq!(
            ControllerSpec::parse("out/e2e.onnx").unwrap().id(),
            "onnx-e2e"
        );
        assert_eq!(
            ControllerSpec::parse("vae").unwrap(),
            ControllerSpec::shipped(ControllerKind::Vae)
        );
        for needs_model in ["onnx", "onnx:"] {
            assert!(matches!(
                ControllerSpec::parse(needs_model),
                Err(ControllerError::NoModel)
            ));
        }
    }
}
