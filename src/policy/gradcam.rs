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

use super::Heatmap;
use super::mlp_head::MlpHead;
use super::net_input;
use super::resnet8::ResNet8;
use super::vae::VaeEncoder;
use crate::camera::Frame;

/// A Grad-CAM map at three resolutions.
#[derive(Debug, Clone, PartialEq)]
pub struct GradCam {
    /// At the feature map's resolution (4×4).
    pub coarse: Heatmap,
    /// Upsampled to the network input, 64×64.
    pub input: Heatmap,
    /// Upsampled to the camera frame.
    pub frame: Heatmap,
    /// The network's output for the image, deg/s.
    pub yaw_rate_dps: f32,
}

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

/// The sign under which an output of `yaw_rate_dps` is explained: the map shows the
/// evidence for the command as given, so a left turn (negative) is explained as `−y`.
pub(crate) fn explained_sign(yaw_rate_dps: f32) -> f32 {
    if yaw_rate_dps < 0.0 { -1.0 } else { 1.0 }
}

/// A coarse map upsampled to the network input, 64×64.
pub(crate) fn at_input(coarse: &Heatmap) -> Heatmap {
    let px = net_input::INPUT_PX as u32;
    upsample_bilinear(coarse, px, px)
}

/// The Grad-CAM map from an HWC feature map `maps` (`h × w × c`) and the gradient of the
/// explained output at it, `grad` (same layout): the ReLU of the channels weighted by their
/// mean gradients, divided by its maximum (all zeros when nothing is positive, or when
/// `maps` or `grad` is smaller than `h × w × c`).
pub fn cam_from_gradient(maps: &[f32], grad: &[f32], (h, w, c): (usize, usize, usize)) -> Heatmap {
    let plane = h * w;
    if c == 0 || maps.len() < plane * c || grad.len() < plane * c {
        return Heatmap {
            width: w as u32,
            height: h as u32,
            values: vec![0.0; plane],
        };
    }
    let mut weights = vec![0.0f32; c];
    for px in grad.chunks_exact(c).take(plane) {
        weights
            .iter_mut()
            .zip(px)
            .for_each(|(w, g)| *w += g / plane as f32);
    }
    let mut cam: Vec<f32> = maps
        .chunks_exact(c)
        .take(plane)
        .map(|px| px.iter().zip(&weights).map(|(a, w)| a * w).sum::<f32>())
        .collect();
    let max = cam.iter().fold(0.0f32, |m, &v| m.max(v));
    for v in &mut cam {
        *v = if max > 0.0 { v.max(0.0) / max } else { 0.0 };
    }
    Heatmap {
        width: w as u32,
        height: h as u32,
        values: cam,
    }
}

/// `map` resized to `width × height` by bilinear interpolation (pixel centres aligned, edges
/// clamped, as OpenCV's `INTER_LINEAR`). Values stay within the input's range; a map with
/// fewer values than its size gives zeros.
pub fn upsample_bilinear(map: &Heatmap, width: u32, height: u32) -> Heatmap {
    let (sw, sh) = (map.width as usize, map.height as usize);
    if sw == 0 || sh == 0 || map.values.len() < sw * sh {
        return Heatmap {
            width,
            height,
            values: vec![0.0; (width * height) as usize],
        };
    }
    let taps = |dst: u32, src: usize| -> Vec<(usize, usize, f32)> {
        let scale = src as f32 / dst as f32;
        (0..dst)
            .map(|o| {
                let x = ((o as f32 + 0.5) * scale - 0.5).clamp(0.0, (src - 1) as f32);
                let i0 = x.floor() as usize;
                let i1 = (i0 + 1).min(src - 1);
                (i0, i1, x - i0 as f32)
            })
            .collect()
    };
    let (xs, ys) = (taps(width, sw), taps(height, sh));
    let mut values = Vec::with_capacity((width * height) as usize);
    for &(y0, y1, fy) in &ys {
        for &(x0, x1, fx) in &xs {
            let at = |y: usize, x: usize| map.values[y * sw + x];
            let top = at(y0, x0) * (1.0 - fx) + at(y0, x1) * fx;
            let bottom = at(y1, x0) * (1.0 - fx) + at(y1, x1) * fx;
            values.push(top * (1.0 - fy) + bottom * fy);
        }
    }
    Heatmap {
        width,
        height,
        values,
    }
}

impl GradCam {
    /// The coarse map, upsampled to the network input and to a camera frame of
    /// `frame_size`, with the output it explains.
    pub(crate) fn from_coarse(coarse: Heatmap, yaw_rate_dps: f32, (fw, fh): (u32, u32)) -> Self {
        Self {
            input: at_input(&coarse),
            frame: upsample_bilinear(&coarse, fw, fh),
            coarse,
            yaw_rate_dps,
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_map_without_activations_is_all_zeros() {
        let empty = cam_from_gradient(&[], &[], (4, 4, 64));
        assert_eq!((empty.width, empty.height), (4, 4));
        assert_eq!(empty.values, vec![0.0; 16]);
        assert_eq!(cam_from_gradient(&[], &[], (0, 0, 0)).values.len(), 0);
    }

    #[test]
    fn upsampling_keeps_range_and_size() {
        let map = Heatmap {
            width: 2,
            height: 2,
            values: vec![0.0, 1.0, 0.5, 0.25],
        };
        let up = upsample_bilinear(&map, 320, 240);
        assert_eq!(
            (up.width, up.height, up.values.len()),
            (320, 240, 320 * 240)
        );
        assert!(up.values.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(up.values[0], 0.0);
        assert_eq!(up.values[319], 1.0);
    }
}

/// Grad-CAM on networks that have learnt to respond to a red blob.
#[cfg(test)]
mod blob_tests {
    use candle_nn::{AdamW, Optimizer, ParamsAdamW};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::policy::mlp_head::MlpHeadConfig;
    use crate::policy::net_input::testing::blob_image;
    use crate::policy::resnet8::ResNet8Config;
    use crate::policy::train::{TrainConfig, train_e2e};
    use crate::policy::vae::{BetaVae, VaeConfig};
    use crate::policy::weights::Model;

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
