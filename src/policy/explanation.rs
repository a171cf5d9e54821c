//! How a controller explains one decision: its processing time, where it looked, and (for
//! the VAE) what it reconstructed.

use std::sync::Arc;

use crate::nets::{Heatmap, VaeDecoderFast};
use crate::observation::Frame;

/// A controller's account of its last command.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Explanation {
    /// Time to compute the command from the frame, features and resizing included, ms.
    pub processing_ms: f32,
    /// Where the controller looked: Grad-CAM for the networks, window contributions for the
    /// ridge controller (any resolution; shown stretched over the camera frame).
    pub attention: Option<Heatmap>,
    /// The network's input image (64×64).
    pub input: Option<Frame>,
    /// The VAE's reconstruction of its input.
    pub reconstruction: Option<Reconstruction>,
}

/// The VAE's reconstruction of its input, decoded when asked for: the recording decodes it
/// on its image worker, off the control loop.
#[derive(Clone)]
pub struct Reconstruction {
    latent: Vec<f32>,
    decoder: Arc<VaeDecoderFast>,
}

impl Reconstruction {
    /// The reconstruction that `decoder` gives for `latent`.
    pub fn new(latent: Vec<f32>, decoder: Arc<VaeDecoderFast>) -> Self {
        Self { latent, decoder }
    }

    /// The decoded 64×64 image.
    pub fn image(&self) -> Frame {
        self.decoder.reconstruct(&self.latent)
    }
}

impl std::fmt::Debug for Reconstruction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reconstruction")
            .field("latent", &self.latent)
            .finish_non_exhaustive()
    }
}

impl PartialEq for Reconstruction {
    /// The same image.
    fn eq(&self, other: &Self) -> bool {
        self.image() == other.image()
    }
}
