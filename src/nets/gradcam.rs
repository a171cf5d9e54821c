//! Grad-CAM (Selvaraju et al. 2017) for the two networks of the paper's sections 3.2.2 and
//! 3.2.3: the gradient of the yaw-rate output with respect to the last convolutional map of
//! at least 4×4 (ResNet-8: the second block's 64 × 4 × 4 output; β-VAE + head: the fourth
//! encoder convolution's 64 × 4 × 4 output), averaged over the map to one weight per
//! channel; the ReLU of the weighted sum of the channels, divided by its maximum so that it
//! lies in [0, 1]; then upsampled bilinearly to 64×64 and to the camera frame.
//!
//! The output is a signed regression, so the map shows the evidence *for the command as
//! given*: the gradient is taken of `y` when `y ≥ 0` (turning right) and of `−y` when
//! `y < 0`. The functions here run on candle's autograd, for any weights and batch; the
//! gradient at the map is obtained by cutting candle's graph there
//! (`Var::from_tensor(&features.detach())`), since `backward` keeps no intermediate
//! gradients. The controllers explain each command with the same computation done by hand
//! on their packed networks (`ResNet8Fast::grad_cam`, `VaeController::grad_cam`); tests
//! check the two agree.

use candle_core::{Result, Tensor, Var};

use super::cam::{GradCam, Heatmap, cam_from_gradient, explained_sign};
use super::mlp_head::MlpHead;
use super::net_input;
use super::resnet8::ResNet8;
use super::vae::VaeEncoder;
use crate::observation::Frame;

/// Grad-CAM of `head` at `features` (`1 × C × h × w`): the coarse map and `head`'s output.
pub fn grad_cam_at(
    features: &Tensor,
    head: impl FnOnce(&Tensor) -> Result<Tensor>,
) -> Result<(Heatmap, f32)> {
    let (_, c, h, w) = features.dims4()?;
    let cut = Var::from_tensor(&features.detach())?;
    let y = head(cut.as_tensor())?.sum_all()?;
    let yaw_rate_dps = y.to_scalar::<f32>()?;
    let target = (y * f64::from(explained_sign(yaw_rate_dps)))?;
    let grads = target.backward()?;
    let grad = grads
        .get(cut.as_tensor())
        .ok_or_else(|| candle_core::Error::Msg("no gradient at the Grad-CAM map".to_string()))?;
    let hwc = |t: &Tensor| t.permute((0, 2, 3, 1))?.flatten_all()?.to_vec1::<f32>();
    let coarse = cam_from_gradient(&hwc(features)?, &hwc(grad)?, (h, w, c));
    Ok((coarse, yaw_rate_dps))
}

/// Grad-CAM of the ResNet-8 for one 64×64 `image`, upsampled also to `frame_size`.
pub fn resnet8_grad_cam(net: &ResNet8, image: &Frame, frame_size: (u32, u32)) -> Result<GradCam> {
    let features = net.gradcam_features(&net_input::to_input(image)?, false)?;
    let (coarse, y) = grad_cam_at(&features, |f| net.from_features(f, None, false))?;
    Ok(GradCam::from_coarse(coarse, y, frame_size))
}

/// Grad-CAM of the β-VAE encoder + MLP head for one 64×64 `image`, upsampled also to
/// `frame_size`.
pub fn vae_grad_cam(
    encoder: &VaeEncoder,
    head: &MlpHead,
    image: &Frame,
    frame_size: (u32, u32),
) -> Result<GradCam> {
    let features = encoder.features(&net_input::to_input(image)?)?;
    let (coarse, y) = grad_cam_at(&features, |f| head.forward(&encoder.latent(f)?.0))?;
    Ok(GradCam::from_coarse(coarse, y, frame_size))
}

/// Grad-CAM on networks that have learnt to respond to a red blob.
#[cfg(test)]
mod blob_tests {
    use candle_nn::{Optimizer, ParamsAdamW};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::adamw::AdamW;
    use super::*;
    use crate::nets::mlp_head::MlpHeadConfig;
    use crate::nets::net_input::testing::blob_image;
    use crate::nets::resnet8::ResNet8Config;
    use crate::nets::train::{TrainConfig, train_e2e};
    use crate::nets::vae::{BetaVae, VaeConfig};
    use crate::nets::weights::Model;

    /// Blob centres: left, right, top, bottom.
    const PLACES: [(f32, f32); 4] = [(12.0, 32.0), (52.0, 32.0), (32.0, 12.0), (32.0, 52.0)];

    /// Half the images show a blob somewhere (command 30 deg/s), half none (0).
    fn presence(n: usize) -> (Vec<Frame>, Vec<f32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        (0..n)
            .map(|i| {
                if i % 2 == 0 {
                    let (x, y) = (rng.random_range(8.0..56.0), rng.random_range(8.0..56.0));
                    (blob_image(x, y), 30.0)
                } else {
                    (blob_image(-100.0, -100.0), 0.0)
                }
            })
            .unzip()
    }

    /// Column and row of the map's maximum.
    fn peak(map: &Heatmap) -> (usize, usize) {
        let i = map
            .values
            .iter()
            .enumerate()
            .fold(
                (0, f32::MIN),
                |best, (i, &v)| if v > best.1 { (i, v) } else { best },
            )
            .0;
        (i % map.width as usize, i / map.width as usize)
    }

    /// Checks sizes and range, and that the peak follows the blob left/right and up/down.
    fn check_follows(
        cam_of: impl Fn(&Frame) -> candle_core::Result<GradCam>,
    ) -> candle_core::Result<()> {
        let mut peaks = Vec::new();
        for (x, y) in PLACES {
            let cam = cam_of(&blob_image(x, y))?;
            for (map, w, h) in [
                (&cam.coarse, 4, 4),
                (&cam.input, 64, 64),
                (&cam.frame, 320, 240),
            ] {
                assert_eq!((map.width, map.height), (w, h));
                assert_eq!(map.values.len(), (w * h) as usize);
                assert!(map.values.iter().all(|v| (0.0..=1.0).contains(v)));
            }
            let p = peak(&cam.input);
            assert!(
                (p.0 as f32 - x).abs() <= 24.0 && (p.1 as f32 - y).abs() <= 24.0,
                "blob at ({x}, {y}), map peaks at {p:?}"
            );
            peaks.push(p);
        }
        assert!(
            peaks[0].0 < peaks[1].0,
            "left/right peaks {:?} {:?}",
            peaks[0],
            peaks[1]
        );
        assert!(
            peaks[2].1 < peaks[3].1,
            "top/bottom peaks {:?} {:?}",
            peaks[2],
            peaks[3]
        );
        Ok(())
    }

    #[test]
    fn resnet8_map_follows_the_blob() -> candle_core::Result<()> {
        let (images, yaw) = presence(48);
        let cfg = TrainConfig {
            epochs: 3,
            batch_size: 16,
            holdout_fraction: 0.0,
            ..TrainConfig::default()
        };
        // Running statistics that follow the fast-changing weights of so short a run.
        let net_cfg = ResNet8Config {
            bn_momentum: 0.5,
            ..ResNet8Config::dronet()
        };
        let mut model = Model::<ResNet8>::new(&net_cfg, 1)?;
        train_e2e(&mut model, &images, &yaw, &cfg, &mut |_| {})
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        check_follows(|image| resnet8_grad_cam(&model.net, image, (320, 240)))
    }

    #[test]
    fn vae_map_follows_the_blob() -> candle_core::Result<()> {
        // The controller trains only the head on a frozen encoder; here encoder and head are
        // trained together on the blob task, a quick way to a network that responds to it.
        let vae = Model::<BetaVae>::new(&VaeConfig::paper(), 1)?;
        let head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 1)?;
        let (images, yaw) = presence(48);
        let mut vars = vae.varmap.all_vars();
        vars.extend(head.varmap.all_vars());
        let mut opt = AdamW::new(vars, ParamsAdamW::default())?;
        let all: Vec<usize> = (0..images.len()).collect();
        for _ in 0..4 {
            for idx in all.chunks(16) {
                let x = net_input::to_batch(&images, idx)?;
                let y: Vec<f32> = idx.iter().map(|&i| yaw[i] / 45.0).collect();
                let y = Tensor::from_vec(y, (idx.len(), 1), x.device())?;
                let pred = (head.net.forward(&vae.net.encoder().forward(&x)?.0)? / 45.0)?;
                opt.backward_step(&(pred - y)?.sqr()?.mean_all()?)?;
            }
        }
        check_follows(|image| vae_grad_cam(vae.net.encoder(), &head.net, image, (320, 240)))
    }
}
