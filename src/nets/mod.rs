//! The learned models behind the controllers, apart from the controllers themselves: the
//! candle networks (one per file, `Config` + `new(vb)` + `forward`: `resnet8`, `vae`,
//! `mlp_head`), the ridge regression, the packed batch-1 inference path with its
//! hand-written input gradients (`packed`), class activation maps (`cam`) and the candle
//! Grad-CAM reference (`gradcam`), weight files (`weights`, `ridge_file`) and training.

mod adamw;
mod bce;
mod cam;
mod conv_ops;
mod gradcam;
mod matmul;
mod mlp_head;
pub(crate) mod net_input;
mod onnx;
mod packed;
mod resnet8;
mod ridge;
mod ridge_file;
mod train;
mod vae;
mod weights;

pub use bce::bce_with_logits_per_image;
pub use cam::{GradCam, Heatmap, cam_from_gradient, upsample_bilinear};
pub(crate) use cam::{at_input, explained_sign};
pub use gradcam::{grad_cam_at, resnet8_grad_cam, vae_grad_cam};
pub use mlp_head::{MlpHead, MlpHeadConfig, MlpHeadFast};
pub use net_input::{INPUT_NORMALISATION, INPUT_PX, input_frame, to_input};
pub use onnx::{
    CONTRACT_KEY, Colour, Contract, InputContract, Layout, MAX_MODEL_BYTES, OCCLUSION_GRID,
    OCCLUSION_LABEL, OnnxError, OnnxModel, OnnxRuntime, OutputContract, Scale, Units,
    exported_contract, occlusion_map, resnet8_onnx, vae_onnx, write_onnx,
};

pub use resnet8::{ResNet8, ResNet8Config, ResNet8Fast};
pub use ridge::{LambdaScore, RidgeError, RidgeFit, RidgeFitParams, RidgeModel, log_spaced};
pub use ridge_file::{RidgeFile, RidgeMeta};
pub use train::{
    OnEpoch, Plateau, Progress, TrainConfig, TrainError, encode_latents, train_e2e, train_head,
    train_head_on_latents, train_vae,
};
pub use vae::{BetaVae, VaeConfig, VaeDecoderFast, VaeEncoder, VaeEncoderFast, VaeLoss};
pub use weights::{EpochLoss, Model, ModelMeta, Network, TrainingData, WeightsError, sidecar_path};
