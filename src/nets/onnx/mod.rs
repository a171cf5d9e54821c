//! ONNX: users' own controller networks flown through tract (a pure-Rust runtime), checked
//! against a stated contract; rivernav's networks written as ONNX; and occlusion sensitivity,
//! the attention map for a model whose gradients the runtime does not give.

mod contract;
mod export;
mod model;
mod occlusion;
mod packed_graph;

pub use contract::{
    CONTRACT_KEY, Colour, Contract, InputContract, Layout, OutputContract, Scale, Units,
};
pub use export::{exported_contract, resnet8_onnx, vae_onnx};
pub use model::{MAX_MODEL_BYTES, OnnxModel, OnnxRuntime};
pub use occlusion::{OCCLUSION_GRID, OCCLUSION_LABEL, occlusion_map};

use std::path::{Path, PathBuf};

use prost::Message as _;
use tract_onnx::pb::ModelProto;

use crate::files::{FileError, write_atomically};

/// An ONNX model that cannot be read, does not keep its contract, or fails to run.
#[derive(Debug, thiserror::Error)]
pub enum OnnxError {
    /// The file cannot be read.
    #[error("cannot read the ONNX model '{}'", path.display())]
    Read {
        /// The model.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The model is unreadable, or its graph does not fit the contract.
    #[error("the ONNX model '{}' {what}: {reason}", path.display())]
    Model {
        /// The model.
        path: PathBuf,
        /// What is wrong, as a predicate ("has the wrong input").
        what: String,
        /// The details: the tensor, what was expected and what was found.
        reason: String,
    },
    /// The contract (sidecar or metadata) is unreadable or has bad values.
    #[error("the contract of the ONNX model '{}' (from {origin}) is wrong: {reason}; see docs/onnx.md", path.display())]
    Contract {
        /// The model.
        path: PathBuf,
        /// Where the contract was read.
        origin: String,
        /// What is wrong.
        reason: String,
    },
    /// A run failed, or gave what a controller cannot fly.
    #[error("the ONNX model '{}' failed to run: {reason}", path.display())]
    Run {
        /// The model.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The model could not be written.
    #[error(transparent)]
    Write(#[from] FileError),
}

/// Writes `model` to `path` atomically.
pub fn write_onnx(model: &ModelProto, path: &Path) -> Result<(), OnnxError> {
    write_atomically(path, &model.encode_to_vec())?;
    Ok(())
}
