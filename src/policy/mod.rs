//! Controllers: from what the camera sees to a yaw-rate command. The networks they fly
//! are in `nets`, the hand-made features in `features`.

mod assets;
mod e2e_controller;
mod explanation;
mod net_controller;
mod onnx_controller;
mod onnx_export;
mod registry;
mod ridge_controller;
mod vae_controller;

pub use assets::{AssetsError, assets_dir};
pub use e2e_controller::{E2eController, E2eNet};
pub use explanation::{Explanation, Reconstruction};
pub use net_controller::{NetController, PackedNetwork};
pub use onnx_controller::{OnnxController, onnx_name};
pub use onnx_export::network_as_onnx;
pub use registry::{
    ControllerError, ControllerKind, ControllerSpec, KindInfo, Loaded, Training, VAE_ENCODER_FILE,
    Views,
};
pub use ridge_controller::RidgeController;
pub use vae_controller::{VaeController, VaeNet};

use crate::observation::Observation;

/// A vision controller.
pub trait Controller {
    /// Short name for summaries and recordings (`ridge`, `e2e`, `vae`, `straight`).
    fn name(&self) -> &str;
    /// The yaw-rate command for this step, deg/s (the episode clamps it to the limit).
    fn command(&mut self, obs: &Observation<'_>) -> f32;
    /// Forgets state kept from earlier frames (after a respawn).
    fn reset(&mut self) {}
    /// How the last command came about (processing time, attention, reconstruction); may
    /// cost more than the command itself (Grad-CAM runs a backward pass).
    fn explain(&self) -> Option<Explanation> {
        None
    }
    /// The last command's processing time, ms: `explain`'s first field, without the cost
    /// of the rest.
    fn processing_ms(&self) -> Option<f32> {
        self.explain().map(|e| e.processing_ms)
    }
    /// The hand-made features of the last frame, for controllers that compute them (the
    /// DAgger data set keeps them instead of recomputing).
    fn features(&self) -> Option<&[f32]> {
        None
    }
    /// Threads for its work: 1 the calling thread (the default), 0 all cores.
    fn set_threads(&mut self, threads: usize) {
        let _ = threads;
    }
    /// The explanation views its recordings show (default: the camera alone).
    fn views(&self) -> Views {
        Views::default()
    }
    /// Why it stopped commanding, once it has failed (a model that errs or gives NaN): the
    /// flight ends at that step with this reason.
    fn failure(&self) -> Option<String> {
        None
    }
    /// Why it declared itself unable to go on (a teach and repeat that lost its route):
    /// the flight then ends normally at that step, recorded with this reason.
    fn gave_up(&self) -> Option<String> {
        None
    }
}

/// Flies a constant yaw rate whatever it sees: the paper's "no input" UAV, and a baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Straight {
    /// The constant command, deg/s.
    pub yaw_rate_dps: f32,
}

impl Controller for Straight {
    fn name(&self) -> &str {
        ControllerKind::Straight.name()
    }
    fn command(&mut self, _obs: &Observation<'_>) -> f32 {
        self.yaw_rate_dps
    }
}
