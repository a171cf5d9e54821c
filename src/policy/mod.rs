//! Controllers: from what the camera sees to a yaw-rate command.

mod bench;
mod demos;
mod e2e_controller;
mod explanation;
mod fast;
pub mod features;
mod gradcam;
mod mlp_head;
mod net_input;
mod registry;
mod resnet8;
mod ridge;
mod ridge_file;
mod train;
mod vae;
mod vae_controller;
mod weights;

pub use ridge::{
    LambdaScore, RidgeController, RidgeError, RidgeFit, RidgeFitParams, RidgeModel, log_spaced,
};
pub use ridge_file::{RidgeFile, RidgeMeta};

pub use bench::{
    BenchStats, TrainingThroughput, bench_candle_ms, bench_controller, bench_e2e_ms,
    bench_training, bench_vae_ms, synthetic_frames,
};
pub use demos::{DemoParams, Sample, collect_demos, collect_views};
pub use e2e_controller::E2eController;
pub use explanation::{Explanation, Heatmap, Reconstruction};
pub use gradcam::{
    GradCam, cam_from_gradient, grad_cam_at, resnet8_grad_cam, upsample_bilinear, vae_grad_cam,
};
pub use mlp_head::{MlpHead, MlpHeadConfig, MlpHeadFast};
pub use net_input::{INPUT_NORMALISATION, INPUT_PX, input_frame, to_input};
pub use registry::{CONTROLLER_NAMES, ControllerError, Loaded, assets_dir, load_controller};
pub use resnet8::{ResNet8, ResNet8Config, ResNet8Fast};
pub use train::{
    Progress, TrainConfig, TrainError, encode_latents, train_e2e, train_head,
    train_head_on_latents, train_vae,
};
pub use vae::{
    BetaVae, VaeConfig, VaeDecoderFast, VaeEncoder, VaeEncoderFast, VaeLoss,
    bce_with_logits_per_image,
};
pub use vae_controller::VaeController;
pub use weights::{
    EpochLoss, Model, ModelMeta, Network, TrainingData, WeightsError, sha256_file, sidecar_path,
};

use crate::camera::Frame;

/// What a controller is given each control step: the camera alone, never the map.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Time since the flight began, s.
    pub t_s: f32,
    /// The camera frame, when the episode has a camera.
    pub frame: Option<&'a Frame>,
}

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
}

/// Flies a constant yaw rate whatever it sees: the paper's "no input" UAV, and a baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Straight {
    /// The constant command, deg/s.
    pub yaw_rate_dps: f32,
}

impl Controller for Straight {
    fn name(&self) -> &str {
        "straight"
    }
    fn command(&mut self, _obs: &Observation<'_>) -> f32 {
        self.yaw_rate_dps
    }
}
