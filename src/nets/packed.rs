//! The networks' batch-1 inference path: layers packed once from the trained candle tensors
//! into matrices for candle's `gemm` crate, images kept channels last (HWC) so that im2col is
//! a few contiguous copies, bias folded into the product, ReLU applied in place, buffers
//! reused from frame to frame. Training and Grad-CAM stay on candle's autograd (with `conv_ops`).

use candle_core::Result;
use gemm::Parallelism;

/// The `gemm` parallelism for `threads` (1: the calling thread only; 0: all of rayon's, for
/// products of at least `PARALLEL_MIN_MACS`).
pub(crate) fn parallelism(threads: usize) -> Parallelism {
    if threads == 1 {
        Parallelism::None
    } else {
        Parallelism::Rayon(threads)
    }
}

/// Products smaller than this many multiply-adds run on the calling thread whatever the
/// parallelism: waking rayon's workers costs more than they save. Measured on 2 cores at
/// batch 1 with a 2M threshold: ResNet-8 with its 2.4M-MAC first convolution split took
/// 0.42–0.46 ms instead of 0.17, the VAE with two 2–4M-MAC convolutions split 0.71–0.72
/// instead of 0.26. So no layer of either network is split at batch 1.
const PARALLEL_MIN_MACS: usize = 1 << 24;

/// `dst += lhs × rhs` for dense row-major `m × k` and `k × n` matrices.
fn matmul_add(
    (m, n, k): (usize, usize, usize),
    dst: &mut [f32],
    lhs: &[f32],
    rhs: &[f32],
    par: Parallelism,
) {
    assert!(
        dst.len() >= m * n && lhs.len() >= m * k && rhs.len() >= k * n,
        "matmul operands smaller than {m}×{k} · {k}×{n}"
    );
    let par = if m * n * k < PARALLEL_MIN_MACS {
        Parallelism::None
    } else {
        par
    };
    // SAFETY: the three matrices are dense and row-major (column stride 1, row stride their
    // column count); the assert keeps every access in bounds, and `dst` is a unique borrow,
    // so it aliases neither operand.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            true,
            lhs.as_ptr(),
            1,
            k as isize,
            rhs.as_ptr(),
            1,
            n as isize,
            1.0f32,
            1.0f32,
            false,
            false,
            false,
            par,
        )
    }
}

/// `grad` (at a layer's output `out`) through the layer's ReLU, if it has one.
fn through_relu(relu: bool, out: &[f32], grad: &[f32]) -> Vec<f32> {
    grad.iter()
        .zip(out)
        .map(|(&g, &o)| if relu && o <= 0.0 { 0.0 } else { g })
        .collect()
}

/// One dot product with `g` per row of the row-major `w` (rows of `g.len()` values), into
/// `out`: the input gradient of a product with `w` whose output gradient is `g`.
fn rows_dot(w: &[f32], g: &[f32], out: &mut [f32]) {
    for (v, row) in out.iter_mut().zip(w.chunks_exact(g.len())) {
        *v = row.iter().zip(g).map(|(w, g)| w * g).sum();
    }
}

/// Adds each pixel's `k × k × c` patch of `cols` (`h × w` rows, each in (ky, kx, c) order)
/// into the HWC `dst` (`oh × ow × c`), the patch of pixel (y, x) landing at
/// (y·stride + ky − pad, x·stride + kx − pad); what falls outside is dropped. This is
/// col2im: the scatter of a transposed convolution, and of a convolution's input gradient.
fn add_patches(
    cols: &[f32],
    (h, w): (usize, usize),
    (oh, ow): (usize, usize),
    (k, stride, pad, c): (usize, usize, usize, usize),
    dst: &mut [f32],
) {
    let patch = k * k * c;
    for y in 0..h {
        for x in 0..w {
            let src = &cols[(y * w + x) * patch..][..patch];
            for ky in 0..k {
                let oy = (y * stride + ky) as isize - pad as isize;
                if oy < 0 || oy >= oh as isize {
                    continue;
                }
                for kx in 0..k {
                    let ox = (x * stride + kx) as isize - pad as isize;
                    if ox < 0 || ox >= ow as isize {
                        continue;
                    }
                    let d = &mut dst[(oy as usize * ow + ox as usize) * c..][..c];
                    let a = &src[(ky * k + kx) * c..][..c];
                    d.iter_mut().zip(a).for_each(|(d, a)| *d += a);
                }
            }
        }
    }
}

/// A per-channel `scale · x + shift` (an evaluation-mode batch norm), as two vectors.
pub(crate) struct ChannelAffine {
    scale: Vec<f32>,
    shift: Vec<f32>,
}

impl ChannelAffine {
    /// `scale · x + shift` per channel.
    pub(crate) fn new(scale: Vec<f32>, shift: Vec<f32>) -> Self {
        Self { scale, shift }
    }

    /// The affine map of candle's `BatchNorm` in evaluation mode.
    pub(crate) fn from_batch_norm(bn: &candle_nn::BatchNorm) -> Result<Self> {
        let mean = bn.running_mean().to_vec1::<f32>()?;
        let var = bn.running_var().to_vec1::<f32>()?;
        let (gamma, beta) = match bn.weight_and_bias() {
            Some((w, b)) => (w.to_vec1::<f32>()?, b.to_vec1::<f32>()?),
            None => (vec![1.0; mean.len()], vec![0.0; mean.len()]),
        };
        let eps = bn.eps() as f32;
        let scale: Vec<f32> = gamma
            .iter()
            .zip(&var)
            .map(|(g, v)| g / (v + eps).sqrt())
            .collect();
        let shift = beta
            .iter()
            .zip(&mean)
            .zip(&scale)
            .map(|((b, m), s)| b - s * m)
            .collect();
        Ok(Self { scale, shift })
    }

    /// `out = max(0, scale · x + shift)` over an HWC image.
    pub(crate) fn relu_into(&self, x: &[f32], out: &mut Vec<f32>) {
        self.apply_into(x, out, true);
    }

    /// `out = scale · x + shift` over an HWC image, then a ReLU with `relu`.
    pub(crate) fn apply_into(&self, x: &[f32], out: &mut Vec<f32>, relu: bool) {
        let c = self.scale.len();
        out.resize(x.len(), 0.0);
        for (o_px, x_px) in out.chunks_exact_mut(c).zip(x.chunks_exact(c)) {
            for (((o, &v), &s), &t) in o_px.iter_mut().zip(x_px).zip(&self.scale).zip(&self.shift) {
                let y = s * v + t;
                *o = if relu { y.max(0.0) } else { y };
            }
        }
    }

    /// The gradient at the input of the last `relu_into`, given its `out` and the gradient
    /// `grad_out` at it.
    pub(crate) fn relu_input_gradient(&self, out: &[f32], grad_out: &[f32]) -> Vec<f32> {
        let c = self.scale.len();
        out.chunks_exact(c)
            .zip(grad_out.chunks_exact(c))
            .flat_map(|(o, g)| {
                o.iter()
                    .zip(g)
                    .zip(&self.scale)
                    .map(|((&o, &g), &s)| if o > 0.0 { s * g } else { 0.0 })
            })
            .collect()
    }
}

/// A 2-D convolution (square kernel, zero padding) packed for HWC images: the weights as a
/// `(k·k·c_in) × c_out` matrix whose rows follow the im2col layout (ky, kx, c_in).
pub(crate) struct PackedConv {
    c_in: usize,
    c_out: usize,
    k: usize,
    stride: usize,
    pad: usize,
    relu: bool,
    w: Vec<f32>,
    bias: Vec<f32>,
}

impl PackedConv {
    /// Packs candle's `conv` (weight `c_out × c_in × k × k`), optionally followed by the
    /// per-channel `after` (a batch norm folded into weights and bias) and by a ReLU.
    pub(crate) fn new(
        conv: &candle_nn::Conv2d,
        after: Option<&ChannelAffine>,
        relu: bool,
    ) -> Result<Self> {
        let (c_out, c_in, k, k2) = conv.weight().dims4()?;
        if k != k2 {
            candle_core::bail!("square kernels only, got {k}×{k2}");
        }
        let cfg = conv.config();
        if cfg.dilation != 1 || cfg.groups != 1 {
            candle_core::bail!("dilated or grouped convolutions are not packed");
        }
        let src = conv.weight().flatten_all()?.to_vec1::<f32>()?;
        let mut bias = match conv.bias() {
            Some(b) => b.to_vec1::<f32>()?,
            None => vec![0.0; c_out],
        };
        let mut w = vec![0.0; k * k * c_in * c_out];
        for co in 0..c_out {
            let s = after.map_or(1.0, |a| a.scale[co]);
            for ci in 0..c_in {
                for ky in 0..k {
                    for kx in 0..k {
                        let row = (ky * k + kx) * c_in + ci;
                        w[row * c_out + co] = s * src[((co * c_in + ci) * k + ky) * k + kx];
                    }
                }
            }
            if let Some(a) = after {
                bias[co] = a.scale[co] * bias[co] + a.shift[co];
            }
        }
        Ok(Self {
            c_in,
            c_out,
            k,
            stride: cfg.stride,
            pad: cfg.padding,
            relu,
            w,
            bias,
        })
    }

    /// Output height and width for an `h × w` input.
    pub(crate) fn out_size(&self, h: usize, w: usize) -> (usize, usize) {
        (
            (h + 2 * self.pad - self.k) / self.stride + 1,
            (w + 2 * self.pad - self.k) / self.stride + 1,
        )
    }

    /// Output channels.
    pub(crate) fn c_out(&self) -> usize {
        self.c_out
    }

    /// Convolves the HWC `input` (`h × w × c_in`) into `out` (`oh × ow × c_out`), using
    /// `col` as im2col scratch. With `add`, the result is added to what `out` holds.
    pub(crate) fn run(
        &self,
        input: &[f32],
        (h, w): (usize, usize),
        col: &mut Vec<f32>,
        out: &mut Vec<f32>,
        add: bool,
        par: Parallelism,
    ) {
        let (oh, ow) = self.out_size(h, w);
        let m = oh * ow;
        let kk = self.k * self.k * self.c_in;
        if add {
            out.resize(m * self.c_out, 0.0);
            for row in out.chunks_exact_mut(self.c_out) {
                row.iter_mut().zip(&self.bias).for_each(|(o, b)| *o += b);
            }
        } else {
            out.clear();
            for _ in 0..m {
                out.extend_from_slice(&self.bias);
            }
        }
        let lhs: &[f32] = if self.k == 1 && self.stride == 1 && self.pad == 0 {
            input
        } else {
            self.im2col(input, (h, w), (oh, ow), col);
            col
        };
        matmul_add((m, self.c_out, kk), out, lhs, &self.w, par);
        if self.relu {
            out.iter_mut().for_each(|v| *v = v.max(0.0));
        }
    }

    /// The gradient at the input (HWC `h × w × c_in`) of the last `run` on an `h × w`
    /// input, given that run's `out` and the gradient `grad_out` at it (through the ReLU,
    /// if any): each output pixel's gradient spread back over its input patch by the
    /// transposed weights.
    pub(crate) fn input_gradient(
        &self,
        (h, w): (usize, usize),
        out: &[f32],
        grad_out: &[f32],
    ) -> Vec<f32> {
        let (oh, ow) = self.out_size(h, w);
        let n = oh * ow * self.c_out;
        let g = through_relu(self.relu, &out[..n], &grad_out[..n]);
        let patch = self.k * self.k * self.c_in;
        let mut cols = vec![0.0f32; oh * ow * patch];
        for (col, g) in cols.chunks_exact_mut(patch).zip(g.chunks_exact(self.c_out)) {
            rows_dot(&self.w, g, col);
        }
        let mut grad_in = vec![0.0f32; h * w * self.c_in];
        let geometry = (self.k, self.stride, self.pad, self.c_in);
        add_patches(&cols, (oh, ow), (h, w), geometry, &mut grad_in);
        grad_in
    }

    /// Fills `col` (`oh·ow × k·k·c_in`) with the input patches, zeros where they overhang.
    fn im2col(
        &self,
        input: &[f32],
        (h, w): (usize, usize),
        (oh, ow): (usize, usize),
        col: &mut Vec<f32>,
    ) {
        let (k, c, s, p) = (self.k, self.c_in, self.stride, self.pad as isize);
        let kk = k * k * c;
        col.resize(oh * ow * kk, 0.0);
        for oy in 0..oh {
            for ox in 0..ow {
                let row = &mut col[(oy * ow + ox) * kk..][..kk];
                let ix0 = (ox * s) as isize - p;
                let kx_lo = (-ix0).clamp(0, k as isize) as usize;
                let kx_hi = (w as isize - ix0).clamp(0, k as isize) as usize;
                for ky in 0..k {
                    let seg = &mut row[ky * k * c..][..k * c];
                    let iy = (oy * s + ky) as isize - p;
                    if iy < 0 || iy >= h as isize || kx_lo >= kx_hi {
                        seg.fill(0.0);
                        continue;
                    }
                    seg[..kx_lo * c].fill(0.0);
                    seg[kx_hi * c..].fill(0.0);
                    let start = (iy as usize * w + (ix0 + kx_lo as isize) as usize) * c;
                    seg[kx_lo * c..kx_hi * c]
                        .copy_from_slice(&input[start..start + (kx_hi - kx_lo) * c]);
                }
            }
        }
    }
}

/// 2×2 max pooling with stride 2 of an HWC image (`h × w × c` into `h/2 × w/2 × c`).
pub(crate) fn max_pool2(input: &[f32], (h, w, c): (usize, usize, usize), out: &mut Vec<f32>) {
    let (oh, ow) = (h / 2, w / 2);
    out.resize(oh * ow * c, 0.0);
    for oy in 0..oh {
        for ox in 0..ow {
            let o = &mut out[(oy * ow + ox) * c..][..c];
            let at = |dy: usize, dx: usize| &input[((2 * oy + dy) * w + 2 * ox + dx) * c..][..c];
            let (a, b, d, e) = (at(0, 0), at(0, 1), at(1, 0), at(1, 1));
            for i in 0..c {
                o[i] = a[i].max(b[i]).max(d[i].max(e[i]));
            }
        }
    }
}

/// A fully connected layer packed as an `in × out` matrix, optionally followed by a ReLU.
pub(crate) struct PackedLinear {
    n_in: usize,
    n_out: usize,
    relu: bool,
    w: Vec<f32>,
    bias: Vec<f32>,
}

impl PackedLinear {
    /// Packs candle's `linear` (weight `out × in`). With `chw = Some((c, h, w))` its input is
    /// a flattened `c × h × w` map and the packed layer reads it from an HWC buffer instead.
    pub(crate) fn new(
        linear: &candle_nn::Linear,
        chw: Option<(usize, usize, usize)>,
        relu: bool,
    ) -> Result<Self> {
        let (n_out, n_in) = linear.weight().dims2()?;
        let src = linear.weight().flatten_all()?.to_vec1::<f32>()?;
        let bias = match linear.bias() {
            Some(b) => b.to_vec1::<f32>()?,
            None => vec![0.0; n_out],
        };
        let hwc_from_input = |i: usize| match chw {
            Some((c, h, w)) => {
                let (ch, px) = (i / (h * w), i % (h * w));
                px * c + ch
            }
            None => i,
        };
        if let Some((c, h, w)) = chw
            && c * h * w != n_in
        {
            candle_core::bail!("a {c}×{h}×{w} map does not feed {n_in} inputs");
        }
        let mut w = vec![0.0; n_in * n_out];
        for o in 0..n_out {
            for i in 0..n_in {
                w[hwc_from_input(i) * n_out + o] = src[o * n_in + i];
            }
        }
        Ok(Self {
            n_in,
            n_out,
            relu,
            w,
            bias,
        })
    }

    /// `out = layer(x)`; `x` holds `in` values.
    pub(crate) fn run(&self, x: &[f32], out: &mut Vec<f32>, par: Parallelism) {
        out.clear();
        out.extend_from_slice(&self.bias);
        matmul_add((1, self.n_out, self.n_in), out, x, &self.w, par);
        if self.relu {
            out.iter_mut().for_each(|v| *v = v.max(0.0));
        }
    }

    /// The gradient at the input of the last `run`, given that run's `out` and the gradient
    /// `grad_out` at it (through the ReLU, if any): `Wᵀ · (grad_out ⊙ [out > 0])`, in the
    /// input's layout (HWC for a layer packed from a map).
    pub(crate) fn input_gradient(&self, out: &[f32], grad_out: &[f32]) -> Vec<f32> {
        let mut grad_in = vec![0.0f32; self.n_in];
        rows_dot(
            &self.w,
            &through_relu(self.relu, out, grad_out),
            &mut grad_in,
        );
        grad_in
    }
}

/// A 2-D transposed convolution (square kernel, zero padding, no output padding) packed
/// for HWC images: the weights as a `c_in × (k·k·c_out)` matrix, so that one product gives
/// every input pixel's contribution to its `k × k` output patch, then summed in place
/// ("col2im").
pub(crate) struct PackedTransposedConv {
    c_out: usize,
    k: usize,
    stride: usize,
    pad: usize,
    relu: bool,
    w: Vec<f32>,
    bias: Vec<f32>,
}

impl PackedTransposedConv {
    /// Packs candle's `deconv` (weight `c_in × c_out × k × k`), optionally followed by a ReLU.
    pub(crate) fn new(deconv: &candle_nn::ConvTranspose2d, relu: bool) -> Result<Self> {
        let (c_in, c_out, k, k2) = deconv.weight().dims4()?;
        let cfg = deconv.config();
        if k != k2 || cfg.dilation != 1 || cfg.output_padding != 0 {
            candle_core::bail!("square, undilated transposed convolutions only");
        }
        let src = deconv.weight().flatten_all()?.to_vec1::<f32>()?;
        let mut w = vec![0.0; c_in * k * k * c_out];
        for ci in 0..c_in {
            for co in 0..c_out {
                for kk in 0..k * k {
                    w[(ci * k * k + kk) * c_out + co] = src[(ci * c_out + co) * k * k + kk];
                }
            }
        }
        Ok(Self {
            c_out,
            k,
            stride: cfg.stride,
            pad: cfg.padding,
            relu,
            w,
            bias: match deconv.bias() {
                Some(b) => b.to_vec1::<f32>()?,
                None => vec![0.0; c_out],
            },
        })
    }

    /// Output height and width for an `h × w` input.
    pub(crate) fn out_size(&self, h: usize, w: usize) -> (usize, usize) {
        (
            (h - 1) * self.stride + self.k - 2 * self.pad,
            (w - 1) * self.stride + self.k - 2 * self.pad,
        )
    }

    /// Transposed-convolves the HWC `input` (`h × w × c_in`) into `out`
    /// (`oh × ow × c_out`), using `col` as scratch.
    pub(crate) fn run(
        &self,
        input: &[f32],
        (h, w): (usize, usize),
        col: &mut Vec<f32>,
        out: &mut Vec<f32>,
        par: Parallelism,
    ) {
        let (oh, ow) = self.out_size(h, w);
        let (k, c) = (self.k, self.c_out);
        let patch = k * k * c;
        let c_in = self.w.len() / patch;
        col.clear();
        col.resize(h * w * patch, 0.0);
        matmul_add((h * w, patch, c_in), col, input, &self.w, par);
        out.clear();
        for _ in 0..oh * ow {
            out.extend_from_slice(&self.bias);
        }
        add_patches(col, (h, w), (oh, ow), (k, self.stride, self.pad, c), out);
        if self.relu {
            out.iter_mut().for_each(|v| *v = v.max(0.0));
        }
    }
}

/// Reusable buffers for one network's forward pass.
#[derive(Default)]
pub(crate) struct Scratch {
    /// The input image, HWC in [0, 1].
    pub input: Vec<f32>,
    /// im2col patches.
    pub col: Vec<f32>,
    /// Ping-pong activations.
    pub a: Vec<f32>,
    /// Ping-pong activations.
    pub b: Vec<f32>,
    /// A block's pre-activated input.
    pub c: Vec<f32>,
}

#[cfg(test)]
mod tests {
    use candle_core::{DType, Device, Module, Tensor};
    use candle_nn::{Conv2dConfig, VarBuilder, VarMap};

    use super::*;

    fn values(t: &Tensor) -> Result<Vec<f32>> {
        t.flatten_all()?.to_vec1::<f32>()
    }

    /// HWC copy of a `1 × c × h × w` tensor.
    fn hwc(t: &Tensor) -> Result<Vec<f32>> {
        values(&t.squeeze(0)?.permute((1, 2, 0))?.contiguous()?)
    }

    /// `got` has `want`'s length and each value within `tol` of it.
    fn assert_close(got: &[f32], want: &[f32], tol: f32, what: &str) {
        assert_eq!(got.len(), want.len(), "{what}");
        for (a, b) in got.iter().zip(want) {
            assert!((a - b).abs() < tol, "{what}: {a} vs {b}");
        }
    }

    #[test]
    fn packed_conv_matches_candle() -> Result<()> {
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        let x = Tensor::randn(0f32, 1.0, (1, 5, 9, 11), &Device::Cpu)?;
        for (i, (k, stride, padding)) in [(3, 2, 1), (5, 2, 2), (4, 2, 1), (1, 2, 0), (3, 1, 1)]
            .into_iter()
            .enumerate()
        {
            let cfg = Conv2dConfig {
                padding,
                stride,
                ..Default::default()
            };
            let conv = candle_nn::conv2d(5, 7, k, cfg, vb.pp(i))?;
            let want = hwc(&conv.forward(&x)?.relu()?)?;
            let packed = PackedConv::new(&conv, None, true)?;
            let (mut col, mut out) = (Vec::new(), Vec::new());
            packed.run(
                &hwc(&x)?,
                (9, 11),
                &mut col,
                &mut out,
                false,
                Parallelism::None,
            );
            assert_close(&out, &want, 1e-4, &format!("k {k} stride {stride}"));
        }
        Ok(())
    }

    #[test]
    fn packed_transposed_conv_matches_candle() -> Result<()> {
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        let x = Tensor::randn(0f32, 1.0, (1, 5, 4, 6), &Device::Cpu)?;
        for (i, (k, stride, padding)) in [(4, 2, 1), (3, 1, 1), (3, 2, 0)].into_iter().enumerate() {
            let cfg = candle_nn::ConvTranspose2dConfig {
                padding,
                stride,
                output_padding: 0,
                dilation: 1,
            };
            let deconv = candle_nn::conv_transpose2d(5, 7, k, cfg, vb.pp(i))?;
            let want = hwc(&deconv.forward(&x)?.relu()?)?;
            let packed = PackedTransposedConv::new(&deconv, true)?;
            let (mut col, mut out) = (Vec::new(), Vec::new());
            packed.run(&hwc(&x)?, (4, 6), &mut col, &mut out, Parallelism::None);
            assert_close(&out, &want, 1e-4, &format!("k {k} stride {stride}"));
        }
        Ok(())
    }

    #[test]
    fn conv_input_gradient_matches_autograd() -> Result<()> {
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        for (i, (k, stride, padding)) in [(3, 2, 1), (3, 1, 1), (1, 2, 0)].into_iter().enumerate() {
            let cfg = Conv2dConfig {
                padding,
                stride,
                ..Default::default()
            };
            let conv = candle_nn::conv2d(5, 7, k, cfg, vb.pp(i))?;
            let x = candle_core::Var::randn(0f32, 1.0, (1, 5, 6, 4), &Device::Cpu)?;
            let y = conv.forward(x.as_tensor())?.relu()?;
            let g = Tensor::randn(0f32, 1.0, y.dims(), &Device::Cpu)?;
            let grads = (&y * &g)?.sum_all()?.backward()?;
            let want = hwc(grads.get(x.as_tensor()).expect("a gradient at x"))?;
            let packed = PackedConv::new(&conv, None, true)?;
            let (mut col, mut out) = (Vec::new(), Vec::new());
            let input = hwc(x.as_tensor())?;
            packed.run(&input, (6, 4), &mut col, &mut out, false, Parallelism::None);
            let got = packed.input_gradient((6, 4), &out, &hwc(&g)?);
            assert_close(&got, &want, 1e-4, &format!("k {k} stride {stride}"));
        }
        Ok(())
    }

    #[test]
    fn linear_input_gradient_matches_autograd() -> Result<()> {
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        let lin = candle_nn::linear(2 * 3 * 4, 5, vb)?;
        let x = candle_core::Var::randn(0f32, 1.0, (1, 2, 3, 4), &Device::Cpu)?;
        let g = Tensor::randn(0f32, 1.0, (1, 5), &Device::Cpu)?;
        let y = lin.forward(&x.flatten_from(1)?)?.relu()?;
        let grads = (&y * &g)?.sum_all()?.backward()?;
        let want = hwc(grads.get(x.as_tensor()).expect("a gradient at x"))?;
        let packed = PackedLinear::new(&lin, Some((2, 3, 4)), true)?;
        let mut out = Vec::new();
        packed.run(&hwc(x.as_tensor())?, &mut out, Parallelism::None);
        let got = packed.input_gradient(&out, &values(&g)?);
        assert_close(&got, &want, 1e-5, "input gradient");
        Ok(())
    }

    #[test]
    fn packed_linear_reads_hwc_maps() -> Result<()> {
        let vm = VarMap::new();
        let vb = VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        let lin = candle_nn::linear(2 * 3 * 4, 5, vb)?;
        let x = Tensor::randn(0f32, 1.0, (1, 2, 3, 4), &Device::Cpu)?;
        let want = values(&lin.forward(&x.flatten_from(1)?)?)?;
        let packed = PackedLinear::new(&lin, Some((2, 3, 4)), false)?;
        let mut out = Vec::new();
        packed.run(&hwc(&x)?, &mut out, Parallelism::None);
        assert_close(&out, &want, 1e-5, "hwc linear");
        Ok(())
    }
}
