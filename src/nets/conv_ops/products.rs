//! The batched products behind the ops: a convolution, its adjoint and the weight
//! gradient, each image group on one of rayon's threads with `gemm` on the calling thread.
//!
//! Images go into products in groups of `group(positions)` from the first; weight
//! gradients are summed per `GRAD_GROUP` images and then in order. Where those groups tile
//! the blocks, one patch matrix per group serves two products with the same bits as two
//! made apart.

use std::mem::MaybeUninit;

use gemm::Parallelism;
use rayon::prelude::*;

use super::GRAD_GROUP;
use super::plane::Plane;
use crate::nets::matmul::{View, ViewMut, product};

/// A layer's bias, and whether a ReLU follows, applied to each image's output as soon as
/// it is written.
#[derive(Debug, Clone, Copy)]
pub(super) struct Finish<'a> {
    pub(super) bias: &'a [f32],
    pub(super) relu: bool,
}

impl Finish<'_> {
    /// `relu(y + bias)` in place for one image's `channels × positions` output.
    fn apply(&self, y: &mut [f32]) {
        let pos = (y.len() / self.bias.len().max(1)).max(1);
        for (row, &b) in y.chunks_mut(pos).zip(self.bias) {
            if self.relu {
                row.iter_mut().for_each(|v| *v = (*v + b).max(0.0));
            } else {
                row.iter_mut().for_each(|v| *v += b);
            }
        }
    }
}

/// `dst ← dst·[accumulate] + lhs·rhs` into a row-major `dst` on the calling thread
/// (the images are already spread over rayon's).
fn matmul(
    (m, n, k): (usize, usize, usize),
    dst: &mut [f32],
    lhs: View<f32>,
    rhs: View<f32>,
    accumulate: bool,
) {
    let dst = ViewMut::rows(dst, n);
    product(
        (m, n, k),
        dst,
        accumulate.then_some(1.0),
        1.0,
        lhs,
        rhs,
        Parallelism::None,
    );
}

/// Images per product: enough that a layer with few positions still gives `gemm` a wide
/// matrix (256 columns), at most `GRAD_GROUP`.
fn group(pos: usize) -> usize {
    (256 / pos.max(1)).clamp(1, GRAD_GROUP)
}

/// Whether groups of `g` images tile the `GRAD_GROUP` blocks, so that the product's
/// groups are the weight gradient's.
fn tiles(g: usize) -> bool {
    GRAD_GROUP.is_multiple_of(g)
}

/// `m` images' `o × pos` maps (`block`, image after image) as one `o × m·pos` matrix, the
/// images side by side: the block itself for one image, else gathered into `out`.
fn side_by_side<'a>(
    block: &'a [f32],
    m: usize,
    o: usize,
    pos: usize,
    out: &'a mut Vec<f32>,
) -> View<'a, f32> {
    if m == 1 {
        return View::rows(block, pos);
    }
    out.resize(o * m * pos, 0.0);
    for j in 0..m {
        for c in 0..o {
            out[(c * m + j) * pos..][..pos].copy_from_slice(&block[(j * o + c) * pos..][..pos]);
        }
    }
    View::rows(out, m * pos)
}

/// The patch matrix of `m` images `x` (image after image) into `col`: `c·k·k` rows of
/// `m·pos`, the images side by side.
fn patches(p: Plane, x: &[f32], m: usize, col: &mut Vec<f32>, phases: &mut Vec<f32>) {
    let (pos, len) = (p.positions(), p.image_len());
    let ld = m * pos;
    col.resize(p.rows() * ld, 0.0);
    for j in 0..m {
        p.im2col(&x[j * len..][..len], &mut col[j * pos..], ld, phases);
    }
}

/// `W · col` for one group of `m` images into their outputs `yb` (`m × o × pos`), each
/// finished; `out` is scratch.
fn forward_group(
    p: Plane,
    o: usize,
    w: &[f32],
    col: &[f32],
    yb: &mut [f32],
    out: &mut Vec<f32>,
    finish: Option<Finish>,
) {
    let (rows, pos) = (p.rows(), p.positions());
    let m = yb.len() / (o * pos).max(1);
    let ld = m * pos;
    let (lhs, rhs) = (View::rows(w, rows), View::rows(col, ld));
    if m == 1 {
        matmul((o, pos, rows), yb, lhs, rhs, false);
    } else {
        out.resize(o * ld, 0.0);
        matmul((o, ld, rows), out, lhs, rhs, false);
        for j in 0..m {
            for c in 0..o {
                yb[(j * o + c) * pos..][..pos].copy_from_slice(&out[(c * m + j) * pos..][..pos]);
            }
        }
    }
    if let Some(f) = finish {
        yb.chunks_mut((o * pos).max(1)).for_each(|yi| f.apply(yi));
    }
}

/// `dw ← dw·[accumulate] + y · colᵀ` for one group of `m` images' output-side maps `yb`
/// (`m × o × pos`); `gathered` is scratch.
fn grad_group(
    p: Plane,
    o: usize,
    yb: &[f32],
    col: &[f32],
    dw: &mut [f32],
    gathered: &mut Vec<f32>,
    accumulate: bool,
) {
    let pos = p.positions();
    let m = yb.len() / (o * pos).max(1);
    let ld = m * pos;
    let lhs = side_by_side(yb, m, o, pos, gathered);
    matmul(
        (o, p.rows(), ld),
        dw,
        lhs,
        View::transposed(col, ld),
        accumulate,
    );
}

/// `y_i = W · im2col(x_i)` for each image, finished: the convolution, its input the
/// plane's image.
pub(super) fn conv_forward(
    n: usize,
    p: Plane,
    o: usize,
    (x, w): (&[f32], &[f32]),
    finish: Option<Finish>,
) -> Vec<f32> {
    let (pos, len) = (p.positions(), p.image_len());
    let g = group(pos);
    let (y, _) = made_in_chunks(
        (n * o * pos, 0),
        g * o * pos,
        || (Vec::new(), Vec::new(), Vec::new()),
        |(col, out, phases), b, yb| {
            let m = yb.len() / (o * pos).max(1);
            patches(p, &x[b * g * len..], m, col, phases);
            forward_group(p, o, w, col, yb, out, finish);
        },
    );
    y
}

/// `x_i = col2im(Wᵀ · y_i)` for each `y_i` (`o × oh·ow`), finished: the transposed
/// convolution, its output the plane's image.
pub(super) fn conv_adjoint(
    n: usize,
    p: Plane,
    o: usize,
    (y, w): (&[f32], &[f32]),
    finish: Option<Finish>,
) -> Vec<f32> {
    let (rows, pos, len) = (p.rows(), p.positions(), p.image_len());
    let g = group(pos);
    let (x, _) = made_in_chunks(
        (n * len, 0),
        g * len,
        || (Vec::new(), Vec::new(), Vec::new()),
        |(col, gathered, phases), b, xb| {
            let m = xb.len() / len.max(1);
            let ld = m * pos;
            let yb = &y[b * g * o * pos..][..m * o * pos];
            let rhs = side_by_side(yb, m, o, pos, gathered);
            col.resize(rows * ld, 0.0);
            matmul((rows, ld, o), col, View::transposed(w, rows), rhs, false);
            for (j, xi) in xb.chunks_mut(len.max(1)).enumerate() {
                p.col2im(&col[j * pos..], ld, xi, phases);
                if let Some(f) = finish {
                    f.apply(xi);
                }
            }
        },
    );
    x
}

/// `Σ_i y_i · im2col(x_i)ᵀ` (`o × c·k·k`): the weight gradient of the convolution from
/// images `x` and output gradients `y`, or of the transposed convolution with the roles
/// of the two swapped. Summed per `GRAD_GROUP` images, then over the blocks in order.
pub(super) fn weight_grad(n: usize, p: Plane, o: usize, x: &[f32], y: &[f32]) -> Vec<f32> {
    let partials: Vec<Vec<f32>> = (0..n.div_ceil(GRAD_GROUP))
        .into_par_iter()
        .map(|b| block_grad(n, p, o, (x, y), b, None))
        .collect();
    sum_in_order(partials, o * p.rows())
}

/// `[conv_forward | weight_grad]` in one vector: the convolution of `x` (the plane's
/// images) with `w`, then the weight gradient from `x`'s patches and the output-side maps
/// `y`, each group's patch matrix made once: a transposed convolution's input gradient and
/// weight gradient from its output gradient `x` and its input `y`, the same bits as the
/// two apart.
pub(super) fn conv_and_weight_grad(
    n: usize,
    p: Plane,
    o: usize,
    (x, w): (&[f32], &[f32]),
    y: &[f32],
) -> Vec<f32> {
    let pos = p.positions();
    if !tiles(group(pos)) {
        let mut both = conv_forward(n, p, o, (x, w), None);
        both.extend(weight_grad(n, p, o, x, y));
        return both;
    }
    let (mut both, partials) = made_in_chunks(
        (n * o * pos, o * p.rows()),
        GRAD_GROUP * o * pos,
        || (),
        |(), b, dxb| block_grad(n, p, o, (x, y), b, Some((w, dxb))),
    );
    both.extend_from_slice(&sum_in_order(partials, o * p.rows()));
    both
}

/// Block `b`'s part of `weight_grad` (its `GRAD_GROUP` images from `b·GRAD_GROUP`, in
/// groups of `group(positions)`), and with `forward = (w, outputs)` also the convolution
/// of the block's images with `w` into the block's outputs, from the same patch matrices.
fn block_grad(
    n: usize,
    p: Plane,
    o: usize,
    (x, y): (&[f32], &[f32]),
    b: usize,
    mut forward: Option<(&[f32], &mut [f32])>,
) -> Vec<f32> {
    let (pos, len) = (p.positions(), p.image_len());
    let g = group(pos);
    let (start, end) = (b * GRAD_GROUP, ((b + 1) * GRAD_GROUP).min(n));
    let (mut col, mut out, mut gathered, mut phases) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut dw = vec![0.0; o * p.rows()];
    for (k, first) in (start..end).step_by(g).enumerate() {
        let m = g.min(end - first);
        patches(p, &x[first * len..], m, &mut col, &mut phases);
        if let Some((w, outputs)) = forward.as_mut() {
            let yb = &mut outputs[(first - start) * o * pos..][..m * o * pos];
            forward_group(p, o, w, &col, yb, &mut out, None);
        }
        let yb = &y[first * o * pos..][..m * o * pos];
        grad_group(p, o, yb, &col, &mut dw, &mut gathered, k > 0);
    }
    dw
}

/// The first `len` values of a vector with room for `spare` more, made on rayon's threads
/// in chunks of `chunk`: each thread zeroes a chunk, then hands it to `f` with its index
/// and the thread's scratch from `init`, so that the zeroing, and the first touch of
/// fresh pages, runs beside the work rather than on one thread before it. Also returns
/// `f`'s results in chunk order.
fn made_in_chunks<S, R: Send>(
    (len, spare): (usize, usize),
    chunk: usize,
    init: impl Fn() -> S + Sync + Send,
    f: impl Fn(&mut S, usize, &mut [f32]) -> R + Sync + Send,
) -> (Vec<f32>, Vec<R>) {
    let mut v = Vec::with_capacity(len + spare);
    let results = v.spare_capacity_mut()[..len]
        .par_chunks_mut(chunk.max(1))
        .enumerate()
        .map_init(init, |s, (b, c)| {
            c.fill(MaybeUninit::new(0.0));
            // SAFETY: every value of the chunk was written just above.
            f(s, b, unsafe { c.assume_init_mut() })
        })
        .collect();
    // SAFETY: the chunks cover the first `len` values and each was written above; had `f`
    // panicked, the unwinding would have passed this line and left the vector empty.
    unsafe { v.set_len(len) };
    (v, results)
}

/// The blocks' partial weight gradients summed in order (zeros of `len` for none).
fn sum_in_order(partials: Vec<Vec<f32>>, len: usize) -> Vec<f32> {
    let mut parts = partials.into_iter();
    let mut sum = parts.next().unwrap_or_else(|| vec![0.0; len]);
    for part in parts {
        sum.iter_mut().zip(&part).for_each(|(s, v)| *s += v);
    }
    sum
}
