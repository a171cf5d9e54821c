//! The networks' convolutions over a batch, as candle custom ops: im2col or col2im around
//! `gemm` products, images spread over rayon's threads, bias and ReLU fused, and backward
//! passes made of the same kernels. candle's own CPU `conv_transpose2d` is a direct loop,
//! and its convolution's backward pass runs through it, which kept β-VAE training at 64–66
//! images/s; training, Grad-CAM and the batch forward of every network use these instead.
//!
//! Layouts are candle's: images NCHW, a convolution's weight `out × in × k × k`, a
//! transposed convolution's `in × out × k × k`. Kernels are square, without dilation or
//! groups. A transposed convolution is the adjoint of the convolution with the same
//! weight, stride and padding, so each op's input gradient is the other op, and both
//! weight gradients are one product (`weight_grad`); a transposed convolution's two
//! gradients share the patch matrices of its output gradient. Layers with few positions
//! take several images into one product. Weight gradients are summed over fixed groups of
//! images and then in order, so they do not depend on the number of threads.

use candle_core::backend::BackendStorage;
use candle_core::{
    CpuStorage, CustomOp1, CustomOp2, CustomOp3, DType, Device, Layout, Result, Shape, Tensor, bail,
};
use candle_nn::{Conv2d, ConvTranspose2d, Module};
use rayon::prelude::*;

use plane::{Geometry, Plane};
use products::{Finish, conv_adjoint, conv_and_weight_grad, conv_forward, weight_grad};

mod plane;
mod products;

/// Images per group whose weight gradients are summed on one thread.
const GRAD_GROUP: usize = 8;

/// `conv` (stride, padding and bias from its config) applied to `x` (`N × C × H × W`),
/// then a ReLU when `relu`.
pub fn conv2d(x: &Tensor, conv: &Conv2d, relu: bool) -> Result<Tensor> {
    let cfg = conv.config();
    if cfg.dilation != 1 || cfg.groups != 1 {
        return candle_layer(x, conv, relu);
    }
    let layer = Layer::new(Kind::Conv, cfg.stride, cfg.padding, conv.weight(), relu)?;
    layer.apply(x, conv.weight(), conv.bias())
}

/// `deconv` (stride, padding and bias from its config) applied to `x` (`N × C × H × W`),
/// then a ReLU when `relu`.
pub fn conv_transpose2d(x: &Tensor, deconv: &ConvTranspose2d, relu: bool) -> Result<Tensor> {
    let cfg = deconv.config();
    if cfg.dilation != 1 || cfg.output_padding != 0 {
        return candle_layer(x, deconv, relu);
    }
    let layer = Layer::new(
        Kind::Transposed,
        cfg.stride,
        cfg.padding,
        deconv.weight(),
        relu,
    )?;
    layer.apply(x, deconv.weight(), deconv.bias())
}

/// candle's own layer, for what these ops do not cover (dilation, groups, output padding).
fn candle_layer(x: &Tensor, layer: &impl Module, relu: bool) -> Result<Tensor> {
    let y = x.apply(layer)?;
    if relu { y.relu() } else { Ok(y) }
}

/// The contiguous f32 data of a custom op's argument.
pub(super) fn data<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<&'a [f32]> {
    let CpuStorage::F32(v) = s else {
        bail!("the op's {what} must be f32, got {:?}", s.dtype());
    };
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&v[a..b]),
        None => bail!("the op's {what} must be contiguous"),
    }
}

/// A convolution or a transposed one.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// `weight: O × C × k × k`, input `C` channels, output `O`.
    Conv,
    /// `weight: C × O × k × k`, input `C` channels, output `O`: the adjoint of the
    /// convolution with the same weight.
    Transposed,
}

/// For an op of `kind` on input `x` with weight `w`: the batch, the plane over the
/// convolution's input side, the channels on its output side, and the op's output shape.
fn shapes(g: Geometry, kind: Kind, x: &Layout, w: &Layout) -> Result<(usize, Plane, usize, Shape)> {
    let (n, c, h, wd) = x.shape().dims4()?;
    let (w0, w1, _, _) = w.shape().dims4()?;
    match kind {
        Kind::Conv => {
            if w1 != c {
                bail!("conv_ops: input has {c} channels, weight expects {w1}");
            }
            let (oh, ow) = (g.conv_out(h)?, g.conv_out(wd)?);
            let plane = Plane {
                g,
                c,
                h,
                w: wd,
                oh,
                ow,
            };
            Ok((n, plane, w0, Shape::from((n, w0, oh, ow))))
        }
        Kind::Transposed => {
            if w0 != c {
                bail!("conv_ops: input has {c} channels, transposed weight expects {w0}");
            }
            let (oh, ow) = (g.transposed_out(h)?, g.transposed_out(wd)?);
            if g.conv_out(oh)? != h || g.conv_out(ow)? != wd {
                bail!("conv_ops: transposed convolution of {h}×{wd} does not invert");
            }
            let plane = Plane {
                g,
                c: w1,
                h: oh,
                w: ow,
                oh: h,
                ow: wd,
            };
            Ok((n, plane, c, Shape::from((n, w1, oh, ow))))
        }
    }
}

/// A layer: `(x, weight, bias) → [relu](op(x) + bias)`, with its backward pass.
struct Layer {
    g: Geometry,
    kind: Kind,
    relu: bool,
}

impl Layer {
    fn new(kind: Kind, stride: usize, pad: usize, weight: &Tensor, relu: bool) -> Result<Self> {
        let g = Geometry::new(stride, pad, weight)?;
        Ok(Self { g, kind, relu })
    }

    /// The layer on `x`, with `bias` or none (zeros).
    fn apply(self, x: &Tensor, weight: &Tensor, bias: Option<&Tensor>) -> Result<Tensor> {
        let channels = match self.kind {
            Kind::Conv => weight.dim(0)?,
            Kind::Transposed => weight.dim(1)?,
        };
        let bias = match bias {
            Some(b) => b.contiguous()?,
            None => Tensor::zeros(channels, DType::F32, &Device::Cpu)?,
        };
        x.contiguous()?.apply_op3(weight, &bias, self)
    }
}

impl CustomOp3 for Layer {
    fn name(&self) -> &'static str {
        match self.kind {
            Kind::Conv => "rivernav-conv2d",
            Kind::Transposed => "rivernav-conv-transpose2d",
        }
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (n, p, o, shape) = shapes(self.g, self.kind, l1, l2)?;
        let (x, w) = (data(s1, l1, "input")?, data(s2, l2, "weight")?);
        let bias = data(s3, l3, "bias")?;
        let channels = shape.dims()[1];
        if bias.len() != channels {
            bail!("conv_ops: {} biases for {channels} channels", bias.len());
        }
        let finish = Some(Finish {
            bias,
            relu: self.relu,
        });
        let y = match self.kind {
            Kind::Conv => conv_forward(n, p, o, (x, w), finish),
            Kind::Transposed => conv_adjoint(n, p, o, (x, w), finish),
        };
        Ok((CpuStorage::F32(y), shape))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _: &Tensor,
        res: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let grad = grad.contiguous()?;
        let grad = if self.relu {
            grad.apply_op2_no_bwd(res, &ReluGrad)?
        } else {
            grad
        };
        let (dx, dw) = match self.kind {
            Kind::Conv => {
                let input_grad = InputGrad {
                    g: self.g,
                    out: x.dims4()?,
                };
                // The network's input needs no gradient: skip the first layer's.
                let dx = if x.track_op() {
                    Some(grad.apply_op2_no_bwd(w, &input_grad)?)
                } else {
                    None
                };
                let weight_grad = WeightGrad(self.g, w.dims4()?);
                (dx, x.apply_op2_no_bwd(&grad, &weight_grad)?)
            }
            // The adjoint of the adjoint: the convolution with the same weight, its patch
            // matrices (of the output gradient) shared with the weight gradient.
            Kind::Transposed => {
                let both = grad.apply_op3_no_bwd(w, x, &TransposedGrads(self.g))?;
                let dx_len = x.elem_count();
                (
                    Some(both.narrow(0, 0, dx_len)?.reshape(x.shape())?),
                    both.narrow(0, dx_len, w.elem_count())?.reshape(w.shape())?,
                )
            }
        };
        let db = grad.apply_op1_no_bwd(&ChannelSum)?;
        Ok((dx, Some(dw), Some(db)))
    }
}

/// `(gradient, weight) → the transposed convolution of the gradient`, without bias or
/// backward pass: a convolution's input gradient. `out` is its input's shape (a strided
/// convolution's input side is not determined by its output's).
struct InputGrad {
    g: Geometry,
    out: (usize, usize, usize, usize),
}

impl CustomOp2 for InputGrad {
    fn name(&self) -> &'static str {
        "rivernav-conv-input-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (y, w) = (data(s1, l1, "gradient")?, data(s2, l2, "weight")?);
        let (n, c, h, wd) = self.out;
        let (o, _, _, _) = l2.shape().dims4()?;
        let (oh, ow) = (self.g.conv_out(h)?, self.g.conv_out(wd)?);
        let p = Plane {
            g: self.g,
            c,
            h,
            w: wd,
            oh,
            ow,
        };
        if l1.shape().dims4()? != (n, o, oh, ow) {
            bail!(
                "conv_ops: gradient of shape {:?} for an input {:?}",
                l1.shape(),
                self.out
            );
        }
        let dx = conv_adjoint(n, p, o, (y, w), None);
        Ok((CpuStorage::F32(dx), Shape::from((n, c, h, wd))))
    }
}

/// `(output gradient, weight, input) → [input gradient | weight gradient]`, flat: both
/// gradients of a transposed convolution, from one patch matrix of the output gradient
/// per image group.
struct TransposedGrads(Geometry);

impl CustomOp3 for TransposedGrads {
    fn name(&self) -> &'static str {
        "rivernav-conv-transpose2d-grads"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (n, p, o, dx_shape) = shapes(self.0, Kind::Conv, l1, l2)?;
        if dx_shape != *l3.shape() {
            bail!(
                "conv_ops: gradient of shape {:?} for a transposed convolution's input {:?}",
                l1.shape(),
                l3.shape()
            );
        }
        let (grad, w) = (data(s1, l1, "gradient")?, data(s2, l2, "weight")?);
        let both = conv_and_weight_grad(n, p, o, (grad, w), data(s3, l3, "input")?);
        let len = both.len();
        Ok((CpuStorage::F32(both), Shape::from(len)))
    }
}

/// `N × C × H × W → C`, each channel summed over the batch and the plane: a bias's
/// gradient (candle's sum over three dimensions walks them by strides, ten times slower).
struct ChannelSum;

impl CustomOp1 for ChannelSum {
    fn name(&self) -> &'static str {
        "rivernav-channel-sum"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let (_, c, h, w) = l.shape().dims4()?;
        let g = data(s, l, "gradient")?;
        // Each plane on its own (in parallel, eight lanes so that it vectorises), then the
        // planes of a channel in order: the same sums on any number of threads.
        let planes: Vec<f64> = g.par_chunks((h * w).max(1)).map(plane_sum).collect();
        let mut sums = vec![0.0f64; c];
        for (i, p) in planes.iter().enumerate() {
            sums[i % c.max(1)] += p;
        }
        let sums = sums.into_iter().map(|v| v as f32).collect();
        Ok((CpuStorage::F32(sums), Shape::from(c)))
    }
}

/// The sum of `plane` in f64, over eight interleaved lanes.
fn plane_sum(plane: &[f32]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let mut chunks = plane.chunks_exact(8);
    for chunk in &mut chunks {
        for (lane, &v) in lanes.iter_mut().zip(chunk) {
            *lane += f64::from(v);
        }
    }
    let rest: f64 = chunks.remainder().iter().map(|&v| f64::from(v)).sum();
    lanes.iter().sum::<f64>() + rest
}

/// `(grad, res) → grad · [res > 0]`: a ReLU's backward pass from its output.
struct ReluGrad;

impl CustomOp2 for ReluGrad {
    fn name(&self) -> &'static str {
        "rivernav-relu-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (g, r) = (data(s1, l1, "gradient")?, data(s2, l2, "output")?);
        if g.len() != r.len() {
            bail!(
                "conv_ops: gradient of {} values for an output of {}",
                g.len(),
                r.len()
            );
        }
        let out: Vec<f32> = g
            .par_iter()
            .zip(r)
            .with_min_len(1 << 12)
            .map(|(&g, &r)| if r <= 0.0 { 0.0 } else { g })
            .collect();
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// `(a: N × C × H × W, b: N × O × OH × OW) → O × C × k × k` where `b` lives on the output
/// side of the convolution over `a`: the convolution's weight gradient (a the input, b the
/// output gradient). Holds the weight's shape, which it checks.
struct WeightGrad(Geometry, (usize, usize, usize, usize));

impl CustomOp2 for WeightGrad {
    fn name(&self) -> &'static str {
        "rivernav-conv-weight-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (n, c, h, w) = l1.shape().dims4()?;
        let (n2, o, oh, ow) = l2.shape().dims4()?;
        let p = Plane {
            g: self.0,
            c,
            h,
            w,
            oh,
            ow,
        };
        let (k, shape) = (self.0.k, self.1);
        let fits = self.0.conv_out(h)? == oh && self.0.conv_out(w)? == ow;
        if n2 != n || !fits || shape != (o, c, k, k) {
            bail!(
                "conv_ops: weight gradient of {:?} and {:?} for a weight {shape:?}",
                l1.shape(),
                l2.shape()
            );
        }
        let dw = weight_grad(n, p, o, data(s1, l1, "input")?, data(s2, l2, "gradient")?);
        Ok((CpuStorage::F32(dw), Shape::from(shape)))
    }
}

#[cfg(test)]
mod tests {
    use candle_core::Var;
    use candle_nn::{Conv2dConfig, ConvTranspose2dConfig, Module};

    use super::*;

    /// Deterministic values in [-1, 1).
    fn values(n: usize, seed: u32) -> Vec<f32> {
        (0..n as u32)
            .map(|i| {
                let h = (i.wrapping_mul(2_654_435_761) ^ seed.wrapping_mul(40_503))
                    .wrapping_mul(2_246_822_519);
                (h >> 8) as f32 / (1u32 << 23) as f32 - 1.0
            })
            .collect()
    }

    fn var(shape: (usize, usize, usize, usize), seed: u32) -> Result<Var> {
        let n = shape.0 * shape.1 * shape.2 * shape.3;
        Var::from_tensor(&Tensor::from_vec(values(n, seed), shape, &Device::Cpu)?)
    }

    fn bias(o: usize, seed: u32) -> Result<Var> {
        Var::from_tensor(&Tensor::from_vec(values(o, seed), o, &Device::Cpu)?)
    }

    fn max_diff(a: &Tensor, b: &Tensor) -> Result<f32> {
        (a - b)?.abs()?.flatten_all()?.max(0)?.to_scalar::<f32>()
    }

    /// Output and the three gradients of ours and candle's agree, for a loss that weighs
    /// every output differently.
    fn agree(ours: &Tensor, theirs: &Tensor, vars: [(&Var, &str); 3]) -> Result<()> {
        assert!(max_diff(ours, theirs)? < 1e-4, "outputs differ");
        let weights = Tensor::from_vec(values(ours.elem_count(), 7), ours.shape(), &Device::Cpu)?;
        let g_ours = (ours * &weights)?.sum_all()?.backward()?;
        let g_theirs = (theirs * &weights)?.sum_all()?.backward()?;
        for (v, name) in vars {
            let (a, b) = (
                g_ours.get(v).expect("ours"),
                g_theirs.get(v).expect("candle's"),
            );
            let scale = b.abs()?.flatten_all()?.max(0)?.to_scalar::<f32>()?.max(1.0);
            assert!(max_diff(a, b)? < 1e-4 * scale, "{name} gradients differ");
        }
        Ok(())
    }

    #[test]
    fn convolutions_and_their_gradients_equal_candles() -> Result<()> {
        // (batch, in, out, side, kernel, stride, padding): the VAE's 4×4 stride 2 (one
        // image per product, and several on a small map), the ResNet-8's 5×5 stem, 3×3
        // and 1×1 stride-2 shortcut, an odd side, a kernel wider than the image, and a
        // batch that leaves a part group.
        for (i, &(n, c, o, side, k, stride, padding)) in [
            (3, 3, 8, 32, 4, 2, 1),
            (11, 4, 6, 8, 4, 2, 1),
            (2, 4, 6, 13, 5, 2, 2),
            (9, 5, 4, 7, 3, 1, 1),
            (2, 3, 5, 9, 1, 2, 0),
            (2, 2, 3, 3, 5, 1, 2),
        ]
        .iter()
        .enumerate()
        {
            let x = var((n, c, side, side), 2 * i as u32)?;
            let w = var((o, c, k, k), 2 * i as u32 + 1)?;
            let b = bias(o, 99)?;
            let cfg = Conv2dConfig {
                stride,
                padding,
                ..Default::default()
            };
            let conv = Conv2d::new(w.as_tensor().clone(), Some(b.as_tensor().clone()), cfg);
            let relu = i % 2 == 0;
            let theirs = conv.forward(x.as_tensor())?;
            let theirs = if relu { theirs.relu()? } else { theirs };
            let vars = [(&x, "input"), (&w, "weight"), (&b, "bias")];
            agree(&conv2d(x.as_tensor(), &conv, relu)?, &theirs, vars)?;
        }
        Ok(())
    }

    #[test]
    fn transposed_convolutions_and_their_gradients_equal_candles() -> Result<()> {
        for (i, &(n, c, o, side, k, stride, padding)) in [
            (3, 8, 3, 16, 4, 2, 1),
            (2, 4, 6, 5, 3, 1, 1),
            (10, 6, 2, 4, 4, 2, 1),
        ]
        .iter()
        .enumerate()
        {
            let x = var((n, c, side, side), 10 + 2 * i as u32)?;
            let w = var((c, o, k, k), 11 + 2 * i as u32)?;
            let b = bias(o, 98)?;
            let cfg = ConvTranspose2dConfig {
                stride,
                padding,
                output_padding: 0,
                dilation: 1,
            };
            let deconv =
                ConvTranspose2d::new(w.as_tensor().clone(), Some(b.as_tensor().clone()), cfg);
            let relu = i % 2 == 0;
            let theirs = deconv.forward(x.as_tensor())?;
            let theirs = if relu { theirs.relu()? } else { theirs };
            let vars = [(&x, "input"), (&w, "weight"), (&b, "bias")];
            agree(
                &conv_transpose2d(x.as_tensor(), &deconv, relu)?,
                &theirs,
                vars,
            )?;
        }
        Ok(())
    }

    #[test]
    fn weight_gradients_do_not_depend_on_the_threads() -> Result<()> {
        let x = var((20, 3, 12, 12), 1)?;
        let w = var((4, 3, 4, 4), 2)?;
        let cfg = Conv2dConfig {
            stride: 2,
            padding: 1,
            ..Default::default()
        };
        let conv = Conv2d::new(w.as_tensor().clone(), None, cfg);
        let grad = |threads| -> Result<Vec<f32>> {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            pool.install(|| {
                let g = conv2d(x.as_tensor(), &conv, false)?
                    .sqr()?
                    .sum_all()?
                    .backward()?;
                g.get(&w).expect("gradient").flatten_all()?.to_vec1::<f32>()
            })
        };
        assert_eq!(grad(1)?, grad(3)?);
        Ok(())
    }

    #[test]
    fn one_patch_matrix_for_two_products_gives_the_same_bits_as_two() {
        // (batch, in, out, side, kernel, stride, padding): one image per product, eight,
        // four with a part group, and five, whose groups do not tile the blocks.
        for (n, c, o, side, k, stride, pad) in [
            (3, 3, 8, 32, 4, 2, 1),
            (11, 4, 6, 8, 4, 2, 1),
            (13, 3, 5, 16, 4, 2, 1),
            (9, 5, 4, 7, 3, 1, 1),
        ] {
            let g = Geometry { stride, pad, k };
            let side_out = g.conv_out(side).expect("fits");
            let p = Plane {
                g,
                c,
                h: side,
                w: side,
                oh: side_out,
                ow: side_out,
            };
            let x = values(n * p.image_len(), 1);
            let w = values(o * p.rows(), 2);
            let dy = values(n * o * p.positions(), 3);
            let y = conv_forward(n, p, o, (&x, &w), None);
            let dw = weight_grad(n, p, o, &x, &dy);
            let both = conv_and_weight_grad(n, p, o, (&x, &w), &dy);
            assert_eq!(both[..y.len()], y[..]);
            assert_eq!(both[y.len()..], dw[..]);
        }
    }
}
