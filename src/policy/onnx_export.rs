//! rivernav's networks as ONNX models with their contract (`rivernav export-onnx`): the
//! round trip that checks the ONNX path against the built-in controllers, and a model to
//! start from for users' own training.

use std::path::Path;

use tract_onnx::pb::ModelProto;

use super::registry::encoder_for;
use super::{ControllerError, ControllerKind, E2eController, VaeController};
use crate::nets::{resnet8_onnx, vae_onnx};

/// The network of `kind` (`e2e` or `vae`) with `weights` (else the shipped ones; for `vae`
/// the head, its encoder beside it or shipped) as an ONNX model.
pub fn network_as_onnx(
    kind: ControllerKind,
    weights: Option<&Path>,
) -> Result<ModelProto, ControllerError> {
    let export = |source| ControllerError::Export {
        name: kind.name().to_string(),
        source,
    };
    match kind {
        ControllerKind::E2e => {
            let c = E2eController::load(kind.weights_path(weights)?)?;
            resnet8_onnx(c.model(), kind.name()).map_err(export)
        }
        ControllerKind::Vae => {
            let head = kind.weights_path(weights)?;
            let c = VaeController::load(&encoder_for(&head)?, &head)?;
            vae_onnx(c.vae(), c.head(), kind.name()).map_err(export)
        }
        _ => Err(ControllerError::NotExportable {
            name: kind.name().to_string(),
        }),
    }
}
