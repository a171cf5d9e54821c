//! The VAE-based controller (paper, section 3.2.3, Fig. 8): the camera frame resized to
//! 64×64, the frozen β-VAE encoder's latent mean, the MLP head's yaw rate, clamped to the
//! command limit. Commands and their explanations run on the packed batch-1 path
//! (`VaeEncoderFast`, `MlpHeadFast`, `VaeDecoderFast`): Grad-CAM from the last command's
//! activations, backpropagated by hand through the head and the encoder's dense layers
//! (`gradcam::vae_grad_cam` is the same on candle's autograd), and the decoder's
//! reconstruction of the latent mean, both on demand.

use std::path::Path;
use std::sync::Arc;

use super::net_controller::{NetController, PackedNetwork};
use super::{ControllerKind, Reconstruction};
use crate::nets::{
    BetaVae, Heatmap, MlpHead, MlpHeadFast, Model, VaeDecoderFast, VaeEncoderFast, WeightsError,
    cam_from_gradient, explained_sign,
};
use crate::observation::Frame;

/// The β-VAE's frozen encoder and the MLP head, as the `vae` controller flies them.
pub struct VaeNet {
    vae: Model<BetaVae>,
    head: Model<MlpHead>,
    encoder: VaeEncoderFast,
    head_fast: MlpHeadFast,
    decoder: Arc<VaeDecoderFast>,
}

/// The β-VAE + MLP controller (`vae`).
pub type VaeController = NetController<VaeNet>;

impl PackedNetwork for VaeNet {
    const KIND: ControllerKind = ControllerKind::Vae;

    /// The head's yaw rate for the input's latent mean.
    fn yaw_rate_dps(&mut self, input: &Frame) -> f32 {
        self.head_fast.forward(self.encoder.mu(input))
    }

    fn set_threads(&mut self, threads: usize) {
        self.encoder.set_threads(threads);
    }

    /// The 4×4 Grad-CAM map of the last command: the gradient of the head's output (of its
    /// negation for a left turn) at the encoder's last convolutional map.
    fn coarse_cam(&self, yaw_rate_dps: f32) -> Heatmap {
        let sign = explained_sign(yaw_rate_dps);
        let grad_mu: Vec<f32> = self
            .head_fast
            .input_gradient()
            .iter()
            .map(|g| sign * g)
            .collect();
        let grad = self.encoder.feature_gradient(&grad_mu);
        cam_from_gradient(self.encoder.features(), &grad, self.encoder.map_hwc())
    }

    fn reconstruction(&self) -> Option<Reconstruction> {
        Some(Reconstruction::new(
            self.encoder.last_mu().to_vec(),
            Arc::clone(&self.decoder),
        ))
    }
}

impl NetController<VaeNet> {
    /// A controller flying `head` on `vae`'s encoder (both packed once here), on one thread.
    pub fn new(vae: Model<BetaVae>, head: Model<MlpHead>) -> candle_core::Result<Self> {
        let encoder = vae.net.encoder().pack()?;
        let head_fast = head.net.pack()?;
        let decoder = Arc::new(vae.net.pack_decoder()?);
        Ok(Self::flying(VaeNet {
            vae,
            head,
            encoder,
            head_fast,
            decoder,
        }))
    }

    /// A controller flying the weights in `vae_path` and `head_path` (see `Model::load`);
    /// refuses a head whose metadata names another encoder file (by SHA-256).
    pub fn load(
        vae_path: impl AsRef<Path>,
        head_path: impl AsRef<Path>,
    ) -> Result<Self, WeightsError> {
        let head_path = head_path.as_ref();
        let vae = Model::<BetaVae>::load(vae_path)?;
        let head = Model::<MlpHead>::load(head_path)?;
        if let (Some(expected), Some(found)) = (&head.meta.training.encoder_sha256, &vae.sha256)
            && expected != found
        {
            return Err(WeightsError::EncoderMismatch {
                path: head_path.to_path_buf(),
                expected: expected.clone(),
                found: found.clone(),
            });
        }
        Self::new(vae, head).map_err(|source| WeightsError::Candle {
            path: head_path.to_path_buf(),
            source,
        })
    }

    /// The β-VAE flown.
    pub fn vae(&self) -> &Model<BetaVae> {
        &self.net.vae
    }

    /// The MLP head flown.
    pub fn head(&self) -> &Model<MlpHead> {
        &self.net.head
    }

    /// The β-VAE and the head back, e.g. to fine-tune the head (build a new controller
    /// afterwards).
    pub fn into_models(self) -> (Model<BetaVae>, Model<MlpHead>) {
        (self.net.vae, self.net.head)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::{MlpHeadConfig, VaeConfig, net_input, vae_grad_cam};
    use crate::observation::{Observation, synthetic_frames};
    use crate::policy::Controller;

    #[test]
    fn commands_clamp_and_explain_with_a_reconstruction() -> candle_core::Result<()> {
        let vae = Model::<BetaVae>::new(&VaeConfig::paper(), 5)?;
        let head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 6)?;
        let frames = synthetic_frames();
        let x = net_input::to_input(&frames[0])?;
        let want = head.net.forward(&vae.net.encoder().forward(&x)?.0)?;
        let want = want.flatten_all()?.to_vec1::<f32>()?[0];
        let mut c = VaeController::new(vae, head)?;
        assert_eq!(c.name(), "vae");
        let obs = Observation {
            t_s: 0.0,
            frame: Some(&frames[0]),
        };
        assert!((c.command(&obs) - want.clamp(-45.0, 45.0)).abs() < 1e-3);
        let e = c
            .explain()
            .ok_or_else(|| candle_core::Error::Msg("no explanation".into()))?;
        assert!(e.processing_ms.is_finite() && e.processing_ms >= 0.0);
        assert_eq!(e.attention.map(|m| (m.width, m.height)), Some((64, 64)));
        let recon = e
            .reconstruction
            .ok_or_else(|| candle_core::Error::Msg("no image".into()))?
            .image();
        assert_eq!(
            (recon.width, recon.height, recon.rgb.len()),
            (64, 64, 64 * 64 * 3)
        );
        // The packed explanation is the autograd one.
        let (vae, head) = (c.vae(), c.head());
        let want = vae_grad_cam(
            vae.net.encoder(),
            &head.net,
            &net_input::input_frame(&frames[0]),
            (320, 240),
        )?;
        let got = c
            .grad_cam()
            .ok_or_else(|| candle_core::Error::Msg("no Grad-CAM".into()))?;
        assert!((got.yaw_rate_dps - want.yaw_rate_dps).abs() < 1e-3);
        for (a, b) in got.coarse.values.iter().zip(&want.coarse.values) {
            assert!((a - b).abs() < 1e-3, "Grad-CAM {a} vs {b}");
        }
        let want = net_input::to_frames(&vae.net.reconstruct(&x)?)?;
        for (a, b) in recon.rgb.iter().zip(&want[0].rgb) {
            assert!(a.abs_diff(*b) <= 1, "reconstruction {a} vs {b}");
        }
        c.max_yaw_rate_dps = 1e-6;
        assert!(c.command(&obs).abs() <= 1e-6);
        c.reset();
        assert!(c.explain().is_none());
        Ok(())
    }

    #[test]
    fn a_head_refuses_another_encoder() -> Result<(), Box<dyn std::error::Error>> {
        let dir = tempfile::tempdir()?;
        let vae_path = dir.path().join("vae.safetensors");
        Model::<BetaVae>::new(&VaeConfig::paper(), 3)?.save(&vae_path)?;
        let head_path = dir.path().join("head.safetensors");
        let mut head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 4)?;
        head.meta.training.encoder_sha256 = Some("0123".to_string());
        head.save(&head_path)?;
        match VaeController::load(&vae_path, &head_path) {
            Err(e @ WeightsError::EncoderMismatch { .. }) => {
                assert!(e.to_string().contains("head.safetensors"), "{e}");
            }
            other => panic!("expected an encoder mismatch, got {:?}", other.err()),
        }
        head.meta.training.encoder_sha256 = Some(crate::files::sha256_file(&vae_path)?);
        head.save(&head_path)?;
        assert!(VaeController::load(&vae_path, &head_path).is_ok());
        Ok(())
    }
}
