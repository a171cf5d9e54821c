//! The controller network of the VAE-based controller (paper, section 3.2.3, Fig. 8): a
//! fully connected network with two hidden layers from the frozen encoder's 64-d latent
//! mean to the yaw rate. The paper gives no widths; 128 and 64 are ours.
//!
//! The output is the yaw rate in deg/s; internally the last layer predicts it divided by
//! `output_scale_dps` (45, the command limit); that layer starts near zero.

use candle_core::{Module, Result, Tensor};
use candle_nn::{Linear, VarBuilder};
use serde::{Deserialize, Serialize};

use super::packed::{self, PackedLinear};
use super::weights::{Network, regression_output};

/// The head's sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MlpHeadConfig {
    /// Input: the latent dimension (default: 64, the β-VAE's).
    pub latent: usize,
    /// Widths of the two hidden layers (default: 128, 64; ours, the paper gives none).
    pub hidden: [usize; 2],
    /// The yaw rate a unit output stands for, deg/s (default: 45, the command limit).
    pub output_scale_dps: f32,
}

impl MlpHeadConfig {
    /// 64 → 128 → 64 → 1 with ReLUs.
    pub fn paper() -> Self {
        Self {
            latent: 64,
            hidden: [128, 64],
            output_scale_dps: 45.0,
        }
    }
}

impl Default for MlpHeadConfig {
    fn default() -> Self {
        Self::paper()
    }
}

/// The MLP head. Tensor names: `fc1`, `fc2`, `out`, each `.{weight,bias}`.
pub struct MlpHead {
    fc1: Linear,
    fc2: Linear,
    out: Linear,
    output_scale_dps: f32,
}

impl MlpHead {
    /// Builds the head, its variables under `vb`.
    pub fn new(cfg: &MlpHeadConfig, vb: VarBuilder) -> Result<Self> {
        let [h1, h2] = cfg.hidden;
        Ok(Self {
            fc1: candle_nn::linear(cfg.latent, h1, vb.pp("fc1"))?,
            fc2: candle_nn::linear(h1, h2, vb.pp("fc2"))?,
            out: regression_output(h2, vb.pp("out"))?,
            output_scale_dps: cfg.output_scale_dps,
        })
    }

    /// The yaw rate for latent means `z` (`N × 64`): `N × 1`, deg/s.
    pub fn forward(&self, z: &Tensor) -> Result<Tensor> {
        let h = self.fc1.forward(z)?.relu()?;
        let h = self.fc2.forward(&h)?.relu()?;
        self.out.forward(&h)? * f64::from(self.output_scale_dps)
    }

    /// The yaw rate its unit output stands for, deg/s.
    pub fn output_scale_dps(&self) -> f32 {
        self.output_scale_dps
    }

    /// The batch-1 path with the current weights (repack after training).
    pub fn pack(&self) -> Result<MlpHeadFast> {
        Ok(MlpHeadFast {
            fc1: PackedLinear::new(&self.fc1, None, true)?,
            fc2: PackedLinear::new(&self.fc2, None, true)?,
            out: PackedLinear::new(&self.out, None, false)?,
            output_scale_dps: self.output_scale_dps,
            a1: Vec::new(),
            a2: Vec::new(),
            y: Vec::new(),
        })
    }
}

impl Network for MlpHead {
    type Config = MlpHeadConfig;
    const ARCHITECTURE: &'static str = "mlp_head";

    fn build(config: &MlpHeadConfig, vb: VarBuilder) -> Result<Self> {
        Self::new(config, vb)
    }

    fn input_normalisation(config: &MlpHeadConfig) -> String {
        format!(
            "latent mean (mu, {}-d) of the frozen beta-VAE encoder, unscaled",
            config.latent
        )
    }
}

/// The head packed for batch-1 inference (one thread: it is tiny). It keeps the last
/// pass's activations for `input_gradient`.
pub struct MlpHeadFast {
    fc1: PackedLinear,
    fc2: PackedLinear,
    out: PackedLinear,
    output_scale_dps: f32,
    a1: Vec<f32>,
    a2: Vec<f32>,
    y: Vec<f32>,
}

impl MlpHeadFast {
    /// The yaw rate for one latent mean, deg/s.
    pub fn forward(&mut self, z: &[f32]) -> f32 {
        let par = packed::parallelism(1);
        self.fc1.run(z, &mut self.a1, par);
        self.fc2.run(&self.a1, &mut self.a2, par);
        self.out.run(&self.a2, &mut self.y, par);
        self.y.first().map_or(0.0, |y| y * self.output_scale_dps)
    }

    /// The gradient of the last `forward`'s yaw rate (deg/s) with respect to its latent.
    pub fn input_gradient(&self) -> Vec<f32> {
        let g = self.out.input_gradient(&self.y, &[self.output_scale_dps]);
        let g = self.fc2.input_gradient(&self.a2, &g);
        self.fc1.input_gradient(&self.a1, &g)
    }
}

#[cfg(test)]
mod tests {
    use candle_core::Device;

    use super::*;
    use crate::nets::weights::Model;

    #[test]
    fn shapes_and_fast_path_agree() -> Result<()> {
        let model = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 2)?;
        let z = Tensor::randn(0f32, 1.0, (3, 64), &Device::Cpu)?;
        let y = model.net.forward(&z)?;
        assert_eq!(y.dims(), &[3, 1]);
        let mut fast = model.net.pack()?;
        for (row, want) in z
            .to_vec2::<f32>()?
            .iter()
            .zip(y.flatten_all()?.to_vec1::<f32>()?)
        {
            let got = fast.forward(row);
            assert!((got - want).abs() < 1e-3, "{got} vs {want}");
        }
        let z = candle_core::Var::from_tensor(&z.narrow(0, 2, 1)?)?;
        let grads = model.net.forward(z.as_tensor())?.sum_all()?.backward()?;
        let want = grads.get(z.as_tensor()).expect("a gradient at z");
        let got = fast.input_gradient();
        for (a, b) in got.iter().zip(want.flatten_all()?.to_vec1::<f32>()?) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
        Ok(())
    }
}
