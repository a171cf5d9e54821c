//! The β-VAE of the VAE-based controller (paper, section 3.2.3, Fig. 6, Eq. 1): four 4×4
//! stride-2 convolutions (32, 32, 64, 64 channels) take the 64×64 RGB input to a 64 × 4 × 4
//! map; a 1024 → 256 layer then gives the mean and log-variance of a 64-d latent. The
//! decoder mirrors it: 64 → 256 → 1024, four 4×4 stride-2 transposed convolutions, and a
//! sigmoid to 64×64×3.
//!
//! Training minimises the β-VAE_h objective (Higgins et al. 2017, the paper's [17]) with
//! β = 10: per image, the binary cross-entropy between input and reconstruction summed over
//! pixels, plus β times the KL divergence of q(z|x) from N(0, I); both averaged over the
//! batch. The BCE is computed from logits in its stable form (`bce`).

use candle_core::{D, Module, Result, Tensor};
use candle_nn::{Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig, Linear, VarBuilder};
use serde::{Deserialize, Serialize};

use super::bce::bce_with_logits_per_image;
use super::conv_ops;
use super::net_input::{self, INPUT_NORMALISATION, INPUT_PX};
use super::packed::{self, PackedConv, PackedLinear, PackedTransposedConv, Scratch};
use super::weights::Network;
use crate::observation::Frame;

/// The architecture's sizes and the objective's β.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VaeConfig {
    /// Channels of the four encoder convolutions; the decoder uses them in reverse
    /// (default: 32, 32, 64, 64, the paper's Fig. 6).
    pub channels: [usize; 4],
    /// Width of the hidden layer between the 1024-value map and the latent (default: 256).
    pub hidden: usize,
    /// Latent dimension (default: 64, the paper's).
    pub latent: usize,
    /// Weight of the KL term (default: 10, the paper's β).
    pub beta: f64,
}

impl VaeConfig {
    /// The paper's β-VAE (section 3.2.3): channels 32-32-64-64, a 64-d latent, β = 10.
    pub fn paper() -> Self {
        Self {
            channels: [32, 32, 64, 64],
            hidden: 256,
            latent: 64,
            beta: 10.0,
        }
    }

    /// Side of the encoder's last map on the 64×64 input: 64 / 2⁴.
    fn final_px(&self) -> usize {
        INPUT_PX / 16
    }

    /// Values in the encoder's last map (1024 by default).
    fn flat(&self) -> usize {
        self.channels[3] * self.final_px() * self.final_px()
    }
}

impl Default for VaeConfig {
    fn default() -> Self {
        Self::paper()
    }
}

/// The encoder: image → map → (μ, log σ²).
///
/// Tensor names (under `encoder.`): `conv{1..4}`, `fc`, `mu`, `logvar`, each
/// `.{weight,bias}`.
pub struct VaeEncoder {
    convs: Vec<Conv2d>,
    fc: Linear,
    mu: Linear,
    logvar: Linear,
    map: (usize, usize, usize),
}

impl VaeEncoder {
    fn new(cfg: &VaeConfig, vb: VarBuilder) -> Result<Self> {
        let conv_cfg = Conv2dConfig {
            padding: 1,
            stride: 2,
            ..Default::default()
        };
        let mut convs = Vec::with_capacity(4);
        let mut c_in = 3;
        for (i, &c) in cfg.channels.iter().enumerate() {
            convs.push(candle_nn::conv2d(
                c_in,
                c,
                4,
                conv_cfg,
                vb.pp(format!("conv{}", i + 1)),
            )?);
            c_in = c;
        }
        Ok(Self {
            convs,
            fc: candle_nn::linear(cfg.flat(), cfg.hidden, vb.pp("fc"))?,
            mu: candle_nn::linear(cfg.hidden, cfg.latent, vb.pp("mu"))?,
            logvar: candle_nn::linear(cfg.hidden, cfg.latent, vb.pp("logvar"))?,
            map: (cfg.channels[3], cfg.final_px(), cfg.final_px()),
        })
    }

    /// The last convolution's output after its ReLU (`N × 64 × 4 × 4`): the map Grad-CAM
    /// weighs, for a `N × 3 × 64 × 64` batch in [0, 1].
    pub fn features(&self, x: &Tensor) -> Result<Tensor> {
        self.convs
            .iter()
            .try_fold(x.clone(), |h, conv| conv_ops::conv2d(&h, conv, true))
    }

    /// From `features` to the latent's mean and log-variance (each `N × 64`).
    pub fn latent(&self, features: &Tensor) -> Result<(Tensor, Tensor)> {
        let h = self.fc.forward(&features.flatten_from(1)?)?.relu()?;
        Ok((self.mu.forward(&h)?, self.logvar.forward(&h)?))
    }

    /// Mean and log-variance of q(z|x) for a `N × 3 × 64 × 64` batch in [0, 1].
    pub fn forward(&self, x: &Tensor) -> Result<(Tensor, Tensor)> {
        self.latent(&self.features(x)?)
    }

    /// The batch-1 path to the latent mean with the current weights (repack after training).
    pub fn pack(&self) -> Result<VaeEncoderFast> {
        Ok(VaeEncoderFast {
            convs: self
                .convs
                .iter()
                .map(|c| PackedConv::new(c, None, true))
                .collect::<Result<_>>()?,
            fc: PackedLinear::new(&self.fc, Some(self.map), true)?,
            mu: PackedLinear::new(&self.mu, None, false)?,
            map: self.map,
            scratch: Scratch::default(),
            threads: 1,
        })
    }
}

/// The decoder: latent → image logits.
///
/// Tensor names (under `decoder.`): `fc1`, `fc2`, `deconv{1..4}`, each `.{weight,bias}`.
struct VaeDecoder {
    fc1: Linear,
    fc2: Linear,
    deconvs: Vec<ConvTranspose2d>,
    map: (usize, usize, usize),
}

impl VaeDecoder {
    fn new(cfg: &VaeConfig, vb: VarBuilder) -> Result<Self> {
        let deconv_cfg = ConvTranspose2dConfig {
            padding: 1,
            output_padding: 0,
            stride: 2,
            dilation: 1,
        };
        let mut outs: Vec<usize> = cfg.channels.iter().rev().skip(1).copied().collect();
        outs.push(3);
        let mut deconvs = Vec::with_capacity(4);
        let mut c_in = cfg.channels[3];
        for (i, &c) in outs.iter().enumerate() {
            let vb = vb.pp(format!("deconv{}", i + 1));
            deconvs.push(candle_nn::conv_transpose2d(c_in, c, 4, deconv_cfg, vb)?);
            c_in = c;
        }
        Ok(Self {
            fc1: candle_nn::linear(cfg.latent, cfg.hidden, vb.pp("fc1"))?,
            fc2: candle_nn::linear(cfg.hidden, cfg.flat(), vb.pp("fc2"))?,
            deconvs,
            map: (cfg.channels[3], cfg.final_px(), cfg.final_px()),
        })
    }

    /// Logits of the reconstruction, `N × 3 × 64 × 64`.
    fn forward(&self, z: &Tensor) -> Result<Tensor> {
        let h = self.fc1.forward(z)?.relu()?;
        let h = self.fc2.forward(&h)?.relu()?;
        let (c, hh, ww) = self.map;
        let mut h = h.reshape((z.dim(0)?, c, hh, ww))?;
        let last = self.deconvs.len() - 1;
        for (i, deconv) in self.deconvs.iter().enumerate() {
            h = conv_ops::conv_transpose2d(&h, deconv, i < last)?;
        }
        Ok(h)
    }
}

/// The loss of one batch, each a scalar tensor averaged over the batch.
pub struct VaeLoss {
    /// Reconstruction + β · KL.
    pub total: Tensor,
    /// Summed binary cross-entropy per image.
    pub recon: Tensor,
    /// KL divergence per image.
    pub kl: Tensor,
}

/// The β-VAE: encoder (`encoder.*`) and decoder (`decoder.*`).
pub struct BetaVae {
    encoder: VaeEncoder,
    decoder: VaeDecoder,
    beta: f64,
    latent: usize,
}

impl BetaVae {
    /// Builds the network, its variables under `vb`.
    pub fn new(cfg: &VaeConfig, vb: VarBuilder) -> Result<Self> {
        Ok(Self {
            encoder: VaeEncoder::new(cfg, vb.pp("encoder"))?,
            decoder: VaeDecoder::new(cfg, vb.pp("decoder"))?,
            beta: cfg.beta,
            latent: cfg.latent,
        })
    }

    /// The encoder.
    pub fn encoder(&self) -> &VaeEncoder {
        &self.encoder
    }

    /// Latent dimension.
    pub fn latent_dim(&self) -> usize {
        self.latent
    }

    /// Reconstruction logits for latents `z` (`N × 64`): `N × 3 × 64 × 64`.
    pub fn decode_logits(&self, z: &Tensor) -> Result<Tensor> {
        self.decoder.forward(z)
    }

    /// The decoder packed for batch-1 reconstructions (repack after training).
    pub fn pack_decoder(&self) -> Result<VaeDecoderFast> {
        let d = &self.decoder;
        let last = d.deconvs.len() - 1;
        Ok(VaeDecoderFast {
            fc1: PackedLinear::new(&d.fc1, None, true)?,
            fc2: PackedLinear::new(&d.fc2, None, true)?,
            deconvs: d
                .deconvs
                .iter()
                .enumerate()
                .map(|(i, deconv)| PackedTransposedConv::new(deconv, i < last))
                .collect::<Result<_>>()?,
            map: d.map,
        })
    }

    /// The reconstruction of a batch in [0, 1] from its latent means: `N × 3 × 64 × 64`.
    pub fn reconstruct(&self, x: &Tensor) -> Result<Tensor> {
        let (mu, _) = self.encoder.forward(x)?;
        candle_nn::ops::sigmoid(&self.decode_logits(&mu)?)
    }

    /// The β-VAE_h loss of a batch `x` in [0, 1], with z = μ + σ·`noise` (`noise`:
    /// `N × 64` standard normal draws; zeros give the loss at the mean).
    pub fn loss(&self, x: &Tensor, noise: &Tensor) -> Result<VaeLoss> {
        let (mu, logvar) = self.encoder.forward(x)?;
        let z = (&mu + (logvar.affine(0.5, 0.0)?.exp()? * noise)?)?;
        let logits = self.decode_logits(&z)?;
        let recon = bce_with_logits_per_image(&logits, x)?.mean_all()?;
        // KL(q‖N(0, I)) = −½ Σ (1 + log σ² − μ² − σ²) per image.
        let kl = ((logvar.exp()? + mu.sqr()?)? - logvar)?
            .affine(1.0, -1.0)?
            .sum(D::Minus1)?
            .affine(0.5, 0.0)?
            .mean_all()?;
        let total = (&recon + kl.affine(self.beta, 0.0)?)?;
        Ok(VaeLoss { total, recon, kl })
    }
}

impl Network for BetaVae {
    type Config = VaeConfig;
    const ARCHITECTURE: &'static str = "beta_vae";

    fn build(config: &VaeConfig, vb: VarBuilder) -> Result<Self> {
        Self::new(config, vb)
    }

    fn input_normalisation(_: &VaeConfig) -> String {
        INPUT_NORMALISATION.to_string()
    }
}

/// The encoder packed for batch-1 inference (see `fast`): image → latent mean.
pub struct VaeEncoderFast {
    convs: Vec<PackedConv>,
    fc: PackedLinear,
    mu: PackedLinear,
    map: (usize, usize, usize),
    scratch: Scratch,
    threads: usize,
}

impl VaeEncoderFast {
    /// Threads for the matrix products: 1 (default) the calling thread, 0 all of rayon's.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads;
    }

    /// The latent mean μ for one 64×64 image (`net_input::input_frame`).
    pub fn mu(&mut self, image: &Frame) -> &[f32] {
        let par = packed::parallelism(self.threads);
        let s = &mut self.scratch;
        s.a.resize(INPUT_PX * INPUT_PX * 3, 0.0);
        net_input::write_hwc(image, &mut s.a);
        let mut hw = (INPUT_PX, INPUT_PX);
        for conv in &self.convs {
            conv.run(&s.a, hw, &mut s.col, &mut s.b, false, par);
            hw = conv.out_size(hw.0, hw.1);
            std::mem::swap(&mut s.a, &mut s.b);
        }
        self.fc.run(&s.a, &mut s.b, par);
        self.mu.run(&s.b, &mut s.c, par);
        &s.c
    }

    /// The last `mu` call's last convolutional map (after its ReLU), HWC `4 × 4 × 64`.
    pub fn features(&self) -> &[f32] {
        &self.scratch.a
    }

    /// The last convolutional map's height, width and channels.
    pub fn map_hwc(&self) -> (usize, usize, usize) {
        let (c, h, w) = self.map;
        (h, w, c)
    }

    /// The last `mu` call's μ.
    pub fn last_mu(&self) -> &[f32] {
        &self.scratch.c
    }

    /// The gradient at `features` of a function of μ whose gradient at the last `mu` call's
    /// μ is `grad_mu`; HWC like the map.
    pub fn feature_gradient(&self, grad_mu: &[f32]) -> Vec<f32> {
        let s = &self.scratch;
        let grad_hidden = self.mu.input_gradient(&s.c, grad_mu);
        self.fc.input_gradient(&s.b, &grad_hidden)
    }
}

/// The decoder packed for batch-1 inference (see `fast`): latent → 64×64 image.
pub struct VaeDecoderFast {
    fc1: PackedLinear,
    fc2: PackedLinear,
    deconvs: Vec<PackedTransposedConv>,
    map: (usize, usize, usize),
}

impl VaeDecoderFast {
    /// The image decoded from latent `z`, through the final sigmoid, as 8-bit RGB.
    pub fn reconstruct(&self, z: &[f32]) -> Frame {
        let par = packed::parallelism(1);
        let (mut a, mut b, mut col) = (Vec::new(), Vec::new(), Vec::new());
        self.fc1.run(z, &mut a, par);
        self.fc2.run(&a, &mut b, par);
        // fc2 gives the map channels first (candle's reshape); the packed layers read HWC.
        let (c, h, w) = self.map;
        a.clear();
        a.extend(
            (0..h * w)
                .flat_map(|p| (0..c).map(move |ch| ch * h * w + p))
                .map(|i| b[i]),
        );
        let mut hw = (h, w);
        for deconv in &self.deconvs {
            deconv.run(&a, hw, &mut col, &mut b, par);
            hw = deconv.out_size(hw.0, hw.1);
            std::mem::swap(&mut a, &mut b);
        }
        let rgb = a
            .iter()
            .map(|&l| (255.0 / (1.0 + (-l).exp())).round().clamp(0.0, 255.0) as u8)
            .collect();
        Frame {
            width: hw.1 as u32,
            height: hw.0 as u32,
            rgb,
        }
    }
}

#[cfg(test)]
mod tests {
    use candle_core::Device;

    use super::*;
    use crate::nets::weights::Model;

    #[test]
    fn shapes_and_fast_path_agree() -> Result<()> {
        let model = Model::<BetaVae>::new(&VaeConfig::paper(), 5)?;
        let x = Tensor::rand(0f32, 1.0, (2, 3, 64, 64), &Device::Cpu)?;
        let vae = &model.net;
        assert_eq!(vae.encoder().features(&x)?.dims(), &[2, 64, 4, 4]);
        let (mu, logvar) = vae.encoder().forward(&x)?;
        assert_eq!(mu.dims(), &[2, 64]);
        assert_eq!(logvar.dims(), &[2, 64]);
        assert_eq!(vae.reconstruct(&x)?.dims(), &[2, 3, 64, 64]);
        let loss = vae.loss(
            &x,
            &Tensor::zeros((2, 64), candle_core::DType::F32, &Device::Cpu)?,
        )?;
        assert!(loss.total.to_scalar::<f32>()?.is_finite());
        let frames = net_input::to_frames(&x)?;
        let (mu, _) = vae
            .encoder()
            .forward(&net_input::to_batch(&frames, &[0, 1])?)?;
        let want = mu.to_vec2::<f32>()?;
        let mut fast = vae.encoder().pack()?;
        let decoder = vae.pack_decoder()?;
        let recon =
            net_input::to_frames(&vae.reconstruct(&net_input::to_batch(&frames, &[0, 1])?)?)?;
        for ((frame, want), recon) in frames.iter().zip(want).zip(recon) {
            let mu = fast.mu(frame).to_vec();
            for (a, b) in mu.iter().zip(&want) {
                assert!((a - b).abs() < 1e-4, "{a} vs {b}");
            }
            let got = decoder.reconstruct(&mu);
            assert_eq!((got.width, got.height), (64, 64));
            for (a, b) in got.rgb.iter().zip(&recon.rgb) {
                assert!(a.abs_diff(*b) <= 1, "reconstruction {a} vs {b}");
            }
        }
        Ok(())
    }

    #[test]
    fn bce_is_stable_and_summed_per_image() -> Result<()> {
        let logits = Tensor::new(&[[[[-200f32, 0.0], [200.0, 3.0]]]], &Device::Cpu)?;
        let x = Tensor::new(&[[[[0f32, 0.5], [1.0, 1.0]]]], &Device::Cpu)?;
        let got = bce_with_logits_per_image(&logits, &x)?.to_vec1::<f32>()?;
        let want = 0.0 + std::f32::consts::LN_2 + 0.0 + (1.0 + (-3f32).exp()).ln();
        assert_eq!(got.len(), 1);
        assert!((got[0] - want).abs() < 1e-5, "{got:?} vs {want}");
        Ok(())
    }
}
