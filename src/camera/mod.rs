//! The UAV's forward camera: a wgpu renderer (WGSL shaders in `shaders/`) that draws a world
//! headless from the UAV's pose, with per-pixel labels, a top-down map view and the
//! network's downsampled input. Knows nothing of controllers, recordings or the command line.

#[allow(clippy::module_inception)]
mod camera;
mod downsample;
mod error;
mod frustum;
mod gpu;
mod label;
mod lightmap;
mod noise;
mod params;
mod pipelines;
mod readback;
mod scene;
mod shadow;
mod uniforms;
mod unit_mesh;
mod valley;
mod vegetation;
mod view;

pub use camera::{Camera, Capture, MAX_VIEWS};
pub use downsample::{NETWORK_INPUT_PX, downsample, network_input};
pub use error::CameraError;
pub use gpu::{Gpu, prefer_more_lavapipe_threads};
pub use label::{Label, LabelImage};
pub use params::CameraParams;
