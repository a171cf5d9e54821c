//! ResNet-8, the end-to-end controller (paper, section 3.2.2, Fig. 4): DroNet's network
//! (Loquercio et al. 2018, the paper's [31]) on 64×64 RGB instead of grey, with its
//! collision output removed: a 5×5 stride-2 convolution, 2×2 max pooling, three residual
//! blocks, then ReLU, dropout and a fully connected layer to the yaw rate.
//!
//! Each block is DroNet's: batch norm, ReLU, 3×3 stride-2 convolution, batch norm, ReLU,
//! 3×3 convolution, plus a 1×1 stride-2 convolution of the block's input. DroNet pools
//! 3×3 with stride 2; here the pool is 2×2 with stride 2, because candle's pooling backward
//! is wrong when kernel and stride differ. On 64×64 the maps are 32×32 (stem), 16×16 (pool),
//! 8×8, 4×4 and 2×2 (blocks); Grad-CAM uses the second block's 4×4 output, the last
//! convolutional map of at least 4×4 (`ResNet8::gradcam_features`).
//!
//! The output is the yaw rate in deg/s; internally the last layer predicts it divided by
//! `output_scale_dps` (45, the command limit), so its targets lie in [-1, 1]. That layer
//! starts near zero (weights a tenth of candle's usual scale, zero bias).

use candle_core::{Device, Module, ModuleT, Result, Tensor};
use candle_nn::{BatchNorm, BatchNormConfig, Conv2d, Conv2dConfig, Linear, VarBuilder};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::Heatmap;
use super::cam::{cam_from_gradient, explained_sign};
use super::conv_ops;
use super::net_input::{self, INPUT_NORMALISATION, INPUT_PX};
use super::packed::{self, ChannelAffine, PackedConv, PackedLinear, Scratch};
use super::weights::{Network, regression_output};
use crate::observation::Frame;

/// The architecture's sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResNet8Config {
    /// Channels of the 5×5 stride-2 stem convolution (default: 32, DroNet's).
    pub stem_channels: usize,
    /// Output channels of the three residual blocks (default: 32, 64, 128, DroNet's).
    pub block_channels: [usize; 3],
    /// Dropout probability before the output layer in training (default: 0.5, DroNet's).
    pub dropout: f32,
    /// Weight of each training batch in the batch norms' running statistics (default: 0.1,
    /// candle's and PyTorch's).
    pub bn_momentum: f64,
    /// The yaw rate a unit output stands for, deg/s (default: 45, the command limit).
    pub output_scale_dps: f32,
}

impl ResNet8Config {
    /// DroNet's sizes (Loquercio et al. 2018, Fig. 2): 32 stem channels, blocks of 32, 64
    /// and 128 channels, dropout 0.5.
    pub fn dronet() -> Self {
        Self {
            stem_channels: 32,
            block_channels: [32, 64, 128],
            dropout: 0.5,
            bn_momentum: 0.1,
            output_scale_dps: 45.0,
        }
    }

    /// Side of the last block's map on the 64×64 input, cells: 64 / 2⁵.
    fn final_px(&self) -> usize {
        INPUT_PX / 32
    }
}

impl Default for ResNet8Config {
    fn default() -> Self {
        Self::dronet()
    }
}

/// One DroNet residual block (stride 2).
struct ResBlock {
    bn1: BatchNorm,
    conv1: Conv2d,
    bn2: BatchNorm,
    conv2: Conv2d,
    shortcut: Conv2d,
}

impl ResBlock {
    fn new(c_in: usize, c_out: usize, bn: BatchNormConfig, vb: VarBuilder) -> Result<Self> {
        let stride2 = |padding| Conv2dConfig {
            padding,
            stride: 2,
            ..Default::default()
        };
        let same = Conv2dConfig {
            padding: 1,
            ..Default::default()
        };
        Ok(Self {
            bn1: candle_nn::batch_norm(c_in, bn, vb.pp("bn1"))?,
            conv1: candle_nn::conv2d(c_in, c_out, 3, stride2(1), vb.pp("conv1"))?,
            bn2: candle_nn::batch_norm(c_out, bn, vb.pp("bn2"))?,
            conv2: candle_nn::conv2d(c_out, c_out, 3, same, vb.pp("conv2"))?,
            shortcut: candle_nn::conv2d(c_in, c_out, 1, stride2(0), vb.pp("shortcut"))?,
        })
    }

    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        let h = self.bn1.forward_t(x, train)?.relu()?;
        let h = conv_ops::conv2d(&h, &self.conv1, false)?;
        let h = self.bn2.forward_t(&h, train)?.relu()?;
        conv_ops::conv2d(&h, &self.conv2, false)? + conv_ops::conv2d(x, &self.shortcut, false)?
    }

    fn pack(&self) -> Result<FastBlock> {
        Ok(FastBlock {
            pre: ChannelAffine::from_batch_norm(&self.bn1)?,
            conv1: PackedConv::new(
                &self.conv1,
                Some(&ChannelAffine::from_batch_norm(&self.bn2)?),
                true,
            )?,
            conv2: PackedConv::new(&self.conv2, None, false)?,
            shortcut: PackedConv::new(&self.shortcut, None, false)?,
        })
    }
}

/// The ResNet-8 network (candle modules; training, Grad-CAM and batched inference).
///
/// Tensor names: `stem.{weight,bias}`; `block{1,2,3}.{bn1,bn2}.{weight,bias,running_mean,
/// running_var}`, `block{1,2,3}.{conv1,conv2,shortcut}.{weight,bias}`; `fc.{weight,bias}`.
pub struct ResNet8 {
    stem: Conv2d,
    blocks: [ResBlock; 3],
    fc: Linear,
    /// Channels, height and width of the last block's map.
    final_map: (usize, usize, usize),
    dropout: f32,
    output_scale_dps: f32,
}

impl ResNet8 {
    /// Builds the network, its variables under `vb`.
    pub fn new(cfg: &ResNet8Config, vb: VarBuilder) -> Result<Self> {
        let stem_cfg = Conv2dConfig {
            padding: 2,
            stride: 2,
            ..Default::default()
        };
        let stem = candle_nn::conv2d(3, cfg.stem_channels, 5, stem_cfg, vb.pp("stem"))?;
        let [c1, c2, c3] = cfg.block_channels;
        let bn = BatchNormConfig {
            momentum: cfg.bn_momentum,
            ..BatchNormConfig::default()
        };
        let blocks = [
            ResBlock::new(cfg.stem_channels, c1, bn, vb.pp("block1"))?,
            ResBlock::new(c1, c2, bn, vb.pp("block2"))?,
            ResBlock::new(c2, c3, bn, vb.pp("block3"))?,
        ];
        let final_map = (c3, cfg.final_px(), cfg.final_px());
        let fc = regression_output(final_map.0 * final_map.1 * final_map.2, vb.pp("fc"))?;
        Ok(Self {
            stem,
            blocks,
            fc,
            final_map,
            dropout: cfg.dropout,
            output_scale_dps: cfg.output_scale_dps,
        })
    }

    /// The second block's output (`N × 64 × 4 × 4` by default): the map Grad-CAM weighs.
    pub fn gradcam_features(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        let h = conv_ops::conv2d(x, &self.stem, false)?.max_pool2d(2)?;
        let h = self.blocks[0].forward_t(&h, train)?;
        self.blocks[1].forward_t(&h, train)
    }

    /// From `gradcam_features` to the yaw rate (`N × 1`, deg/s); `dropout_mask` (same shape
    /// as the flattened last map) is multiplied in before the output layer.
    pub fn from_features(
        &self,
        features: &Tensor,
        dropout_mask: Option<&Tensor>,
        train: bool,
    ) -> Result<Tensor> {
        let h = self.blocks[2].forward_t(features, train)?;
        let h = h.flatten_from(1)?.relu()?;
        let h = match dropout_mask {
            Some(mask) => (h * mask)?,
            None => h,
        };
        self.fc.forward(&h)? * f64::from(self.output_scale_dps)
    }

    /// Evaluation-mode yaw rate for a `N × 3 × 64 × 64` batch in [0, 1]: `N × 1`, deg/s.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.from_features(&self.gradcam_features(x, false)?, None, false)
    }

    /// Training-mode yaw rate (batch statistics, dropout from `rng`): `N × 1`, deg/s.
    pub fn forward_train(&self, x: &Tensor, rng: &mut impl Rng) -> Result<Tensor> {
        let features = self.gradcam_features(x, true)?;
        let (n, c) = (x.dim(0)?, self.fc.weight().dim(1)?);
        let keep = 1.0 - self.dropout;
        let mask: Vec<f32> = (0..n * c)
            .map(|_| {
                if rng.random::<f32>() < keep {
                    1.0 / keep
                } else {
                    0.0
                }
            })
            .collect();
        let mask = Tensor::from_vec(mask, (n, c), &Device::Cpu)?;
        self.from_features(&features, Some(&mask), true)
    }

    /// The yaw rate the network's unit output stands for, deg/s.
    pub fn output_scale_dps(&self) -> f32 {
        self.output_scale_dps
    }

    /// The batch-1 inference path with the current weights (repack after training).
    pub fn pack(&self) -> Result<ResNet8Fast> {
        Ok(ResNet8Fast {
            stem: PackedConv::new(&self.stem, None, false)?,
            blocks: self
                .blocks
                .iter()
                .map(ResBlock::pack)
                .collect::<Result<_>>()?,
            fc: PackedLinear::new(&self.fc, Some(self.final_map), false)?,
            output_scale_dps: self.output_scale_dps,
            scratch: Scratch::default(),
            trace: LastBlockTrace::default(),
            threads: 1,
        })
    }
}

impl Network for ResNet8 {
    type Config = ResNet8Config;
    const ARCHITECTURE: &'static str = "resnet8";

    fn build(config: &ResNet8Config, vb: VarBuilder) -> Result<Self> {
        Self::new(config, vb)
    }

    fn input_normalisation(_: &ResNet8Config) -> String {
        INPUT_NORMALISATION.to_string()
    }
}

/// A packed residual block: the first batch norm as an affine map + ReLU, the second
/// folded into the first convolution.
struct FastBlock {
    pre: ChannelAffine,
    conv1: PackedConv,
    conv2: PackedConv,
    shortcut: PackedConv,
}

/// What the last block computed in the last `forward` (HWC maps), for Grad-CAM.
#[derive(Default)]
struct LastBlockTrace {
    /// The block's input: the second block's output, the map Grad-CAM weighs.
    input: Vec<f32>,
    /// Its height and width.
    hw: (usize, usize),
    /// ReLU of the first batch norm.
    pre: Vec<f32>,
    /// The first convolution after the second batch norm and its ReLU.
    mid: Vec<f32>,
    /// The block's output after the ReLU, what the output layer reads.
    out: Vec<f32>,
    /// The output layer's value (the yaw rate over `output_scale_dps`).
    y: Vec<f32>,
}

/// ResNet-8 packed for batch-1 inference (see `fast`): evaluation mode, same output as
/// `ResNet8::forward` to float rounding. It keeps the last block's activations, so that
/// `grad_cam` needs no second pass.
pub struct ResNet8Fast {
    stem: PackedConv,
    blocks: Vec<FastBlock>,
    fc: PackedLinear,
    output_scale_dps: f32,
    scratch: Scratch,
    trace: LastBlockTrace,
    threads: usize,
}

impl ResNet8Fast {
    /// Threads for the matrix products: 1 (default) the calling thread, 0 all of rayon's.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads;
    }

    /// The yaw rate for one 64×64 image (`net_input::input_frame`), deg/s.
    pub fn forward(&mut self, image: &Frame) -> f32 {
        let par = packed::parallelism(self.threads);
        let s = &mut self.scratch;
        s.input.resize(INPUT_PX * INPUT_PX * 3, 0.0);
        net_input::write_hwc(image, &mut s.input);
        let mut hw = (INPUT_PX, INPUT_PX);
        self.stem
            .run(&s.input, hw, &mut s.col, &mut s.a, false, par);
        hw = self.stem.out_size(hw.0, hw.1);
        packed::max_pool2(&s.a, (hw.0, hw.1, self.stem.c_out()), &mut s.b);
        hw = (hw.0 / 2, hw.1 / 2);
        let t = &mut self.trace;
        for (i, block) in self.blocks.iter().enumerate() {
            let last = i + 1 == self.blocks.len();
            block.pre.relu_into(&s.b, &mut s.c);
            block.conv1.run(&s.c, hw, &mut s.col, &mut s.a, false, par);
            if last {
                t.input.clone_from(&s.b);
                t.hw = hw;
                t.pre.clone_from(&s.c);
                t.mid.clone_from(&s.a);
            }
            let out_hw = block.conv1.out_size(hw.0, hw.1);
            block
                .conv2
                .run(&s.a, out_hw, &mut s.col, &mut s.c, false, par);
            block
                .shortcut
                .run(&s.b, hw, &mut s.col, &mut s.c, true, par);
            std::mem::swap(&mut s.b, &mut s.c);
            hw = out_hw;
        }
        s.b.iter_mut().for_each(|v| *v = v.max(0.0));
        self.fc.run(&s.b, &mut s.a, par);
        t.out.clone_from(&s.b);
        t.y.clone_from(&s.a);
        s.a.first().map_or(0.0, |y| y * self.output_scale_dps)
    }

    /// The coarse Grad-CAM map (4×4; empty before the first `forward`) of the last
    /// `forward`: the gradient of the yaw rate (of its negation for a left turn) at the
    /// second block's output, backpropagated by hand through the last block and the output
    /// layer (`gradcam::resnet8_grad_cam` is the same on candle's autograd).
    pub fn grad_cam(&self) -> Heatmap {
        let t = &self.trace;
        let Some(block) = self.blocks.last().filter(|_| !t.input.is_empty()) else {
            return cam_from_gradient(&[], &[], (0, 0, 0));
        };
        let y = t.y.first().copied().unwrap_or(0.0);
        let sign = explained_sign(y);
        let g_out = self
            .fc
            .input_gradient(&t.y, &[sign * self.output_scale_dps]);
        // Through the ReLU before the output layer, onto the sum of the two branches.
        let g_sum: Vec<f32> = g_out
            .iter()
            .zip(&t.out)
            .map(|(&g, &o)| if o > 0.0 { g } else { 0.0 })
            .collect();
        let mid_hw = block.conv1.out_size(t.hw.0, t.hw.1);
        let g_mid = block.conv2.input_gradient(mid_hw, &t.out, &g_sum);
        let g_pre = block.conv1.input_gradient(t.hw, &t.mid, &g_mid);
        let g_input = block.pre.relu_input_gradient(&t.pre, &g_pre);
        let g_short = block.shortcut.input_gradient(t.hw, &t.out, &g_sum);
        let grad: Vec<f32> = g_input.iter().zip(&g_short).map(|(a, b)| a + b).collect();
        let (h, w) = t.hw;
        let c = t.input.len() / (h * w).max(1);
        cam_from_gradient(&t.input, &grad, (h, w, c))
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::nets::weights::Model;

    #[test]
    fn shapes_and_fast_path_agree() -> Result<()> {
        let model = Model::<ResNet8>::new(&ResNet8Config::dronet(), 3)?;
        let x = Tensor::rand(0f32, 1.0, (2, 3, 64, 64), &Device::Cpu)?;
        assert_eq!(
            model.net.gradcam_features(&x, false)?.dims(),
            &[2, 64, 4, 4]
        );
        let y = model.net.forward(&x)?;
        assert_eq!(y.dims(), &[2, 1]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(model.net.forward_train(&x, &mut rng)?.dims(), &[2, 1]);
        let frames = net_input::to_frames(&x)?;
        let want = model.net.forward(&net_input::to_batch(&frames, &[0, 1])?)?;
        let want = want.flatten_all()?.to_vec1::<f32>()?;
        let mut fast = model.net.pack()?;
        for (frame, want) in frames.iter().zip(want) {
            let got = fast.forward(frame);
            assert!(
                (got - want).abs() < 1e-3 * want.abs().max(1.0),
                "{got} vs {want}"
            );
            // The packed Grad-CAM is the autograd one (and empty before any frame).
            assert!(model.net.pack()?.grad_cam().values.is_empty());
            let want = crate::nets::gradcam::resnet8_grad_cam(&model.net, frame, (320, 240))?;
            for (a, b) in fast.grad_cam().values.iter().zip(&want.coarse.values) {
                assert!((a - b).abs() < 1e-3, "Grad-CAM {a} vs {b}");
            }
        }
        Ok(())
    }
}
