//! Dense optical flow against the previous frame, and its magnitude's maximum, minimum
//! and mean in each window (paper, section 3.2.1, feature 4).
//!
//! The flow is a dense pyramidal Lucas–Kanade, not Farnebäck's polynomial expansion: at
//! every pixel it finds the displacement `d` with `prev(x + d) ≈ cur(x)` that best fits a
//! `(2r + 1)²` box around it, coarse to fine over a 2× pyramid, a few steps per level. Each
//! step linearises `prev` around every box pixel's own current displacement, as
//! Farnebäck's method does, and solves for the box's displacement with a damping term
//! that holds it near its current value (Levenberg–Marquardt), so textureless regions keep
//! the coarser level's flow, zero at the top. The steps use the current frame's
//! gradients, so the 2 × 2 normal matrices are built once per level and each step costs
//! one warp, two products and two box means: several times fewer operations than
//! Farnebäck's five-coefficient expansion and per-step matrix blurs. The only output used,
//! the magnitude's statistics per window, is insensitive to the differences between the
//! two methods.
//!
//! The pyramid starts at half the frame's size (160 × 120 for the 320 × 240 frame), and
//! magnitudes are scaled back to full-frame pixels: 20 × 20 flow vectors per window are
//! plenty for a maximum, a minimum and a mean, and it quarters the cost, which keeps all
//! the features of a frame within the 5 ms budget.
//!
//! The first frame, or a frame of a new size, has no previous frame: its flow is zero.

use super::grid::{GRID_COLS, GRID_ROWS, WindowGrid};
use super::plane::{Plane, box_mean, downsample, sample_bilinear, sobel};

/// Flow values per window: magnitude maximum, minimum, mean, full-frame pixels.
pub const FLOW_FEATURES: usize = 3;

/// Smallest side of a pyramid level, pixels.
const MIN_LEVEL_SIDE: usize = 8;

/// Parameters of the dense optical flow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowParams {
    /// Pyramid levels, from half the frame's size down (default: 3, so 160 × 120 to
    /// 40 × 30 for a 320 × 240 frame; displacements up to about 20 frame pixels are
    /// followed).
    pub levels: usize,
    /// Steps per level (default: 3).
    pub iterations: usize,
    /// Half-side `r` of the `(2r + 1)²` box each displacement is fitted over, pixels of
    /// the level (default: 4).
    pub window_radius: usize,
    /// Damping added to the normal matrix's diagonal, pulling each step's displacement
    /// towards the current one, mean squared gradient ((grey levels / pixel)², grey in
    /// 0–1), ≥ 0 (default: 1e-4). Where the squared gradients are much weaker than this, as
    /// on a flat sky, the flow stays at the coarser level's.
    pub damping: f32,
}

impl Default for FlowParams {
    fn default() -> Self {
        Self {
            levels: 3,
            iterations: 3,
            window_radius: 4,
            damping: 1e-4,
        }
    }
}

/// One pyramid level: both frames, and the flow found at it.
#[derive(Debug, Clone, Default)]
struct Level {
    cur: Plane,
    prev: Plane,
    /// Displacement to the previous frame, pixels of this level: x rightwards, y down.
    u: Plane,
    v: Plane,
}

/// The flow's state (the previous frame's pyramid) and scratch.
#[derive(Debug, Clone, Default)]
pub(crate) struct Flow {
    params: FlowParams,
    levels: Vec<Level>,
    /// Levels in use for the current frame size.
    used: usize,
    has_prev: bool,
    /// Scratch: gradients of a level, their Sobel temporaries, the inverse normal
    /// matrices, and the residual products' box means.
    gx: Plane,
    gy: Plane,
    tmp: [Plane; 2],
    inv: [Plane; 3],
    residual: [Plane; 3],
}

impl Flow {
    /// A flow with these parameters and no previous frame.
    pub fn new(params: FlowParams) -> Self {
        Self {
            params,
            ..Self::default()
        }
    }

    /// Forgets the previous frame.
    pub fn reset(&mut self) {
        self.has_prev = false;
    }

    /// The flow magnitude's (max, min, mean) in every window of `grey` (0–1) against the
    /// previous frame given, then keeps `grey` as the previous frame.
    pub fn compute(
        &mut self,
        grey: &Plane,
        grid: &WindowGrid,
        out: &mut [[f32; FLOW_FEATURES]; GRID_ROWS * GRID_COLS],
    ) {
        out.iter_mut().for_each(|o| o.fill(0.0));
        let half = (grey.width / 2, grey.height / 2);
        if half.0 < 2 || half.1 < 2 {
            self.has_prev = false;
            return;
        }
        let same_size = self
            .levels
            .first()
            .is_some_and(|l| (l.prev.width, l.prev.height) == half);
        self.build_pyramid(grey);
        if self.has_prev && same_size {
            for l in (0..self.used).rev() {
                self.solve_level(l);
            }
            window_statistics(&self.levels[0], &WindowGrid::new(half.0, half.1), grid, out);
        }
        for level in &mut self.levels[..self.used] {
            std::mem::swap(&mut level.cur, &mut level.prev);
        }
        self.has_prev = true;
    }

    /// Fills the levels' `cur` images from `grey`, halved and halved again.
    fn build_pyramid(&mut self, grey: &Plane) {
        let wanted = self.params.levels.max(1);
        if self.levels.len() < wanted {
            self.levels.resize_with(wanted, Level::default);
        }
        downsample(grey, &mut self.levels[0].cur);
        self.used = 1;
        while self.used < wanted {
            let (below, above) = self.levels.split_at_mut(self.used);
            let src = &below[self.used - 1].cur;
            if src.width / 2 < MIN_LEVEL_SIDE || src.height / 2 < MIN_LEVEL_SIDE {
                break;
            }
            downsample(src, &mut above[0].cur);
            self.used += 1;
        }
    }

    /// Refines the flow of level `l`, starting from the level above (or zero at the top).
    fn solve_level(&mut self, l: usize) {
        let (w, h) = (self.levels[l].cur.width, self.levels[l].cur.height);
        // Initial flow: the coarser level's, doubled.
        let (fine, coarse) = self.levels.split_at_mut(l + 1);
        let level = &mut fine[l];
        level.u.resize(w, h);
        level.v.resize(w, h);
        match coarse.first().filter(|_| l + 1 < self.used) {
            Some(c) => upsample_flow(c, level),
            None => {
                level.u.data.fill(0.0);
                level.v.data.fill(0.0);
            }
        }
        // Gradients of the current frame, and the inverse normal matrices from the box
        // means of their products.
        let [t0, t1] = &mut self.tmp;
        let (gx, gy) = (&mut self.gx, &mut self.gy);
        sobel(&level.cur, gx, gy, t0, t1);
        let r = self.params.window_radius;
        let eps = self.params.damping;
        let [ixx, ixy, iyy] = &mut self.inv;
        product_mean(gx, gy, |x, _| x * x, r, t0, t1, ixx);
        product_mean(gx, gy, |x, y| x * y, r, t0, t1, ixy);
        product_mean(gx, gy, |_, y| y * y, r, t0, t1, iyy);
        for ((a, b), c) in ixx.data.iter_mut().zip(&mut ixy.data).zip(&mut iyy.data) {
            let (sxx, sxy, syy) = (*a + eps, *b, *c + eps);
            let det = sxx * syy - sxy * sxy;
            // Without damping a flat box has no inverse: it gets zero flow.
            let inv_det = if det > f32::MIN_POSITIVE {
                1.0 / det
            } else {
                0.0
            };
            (*a, *b, *c) = (syy * inv_det, -sxy * inv_det, sxx * inv_det);
        }
        // Steps. With `g` the gradient, `d̃` each pixel's current displacement and
        // `e = prev(x + d̃) − cur(x) − g·d̃`, the box's displacement solves
        // `(M + εI) d = ε d̃ − mean(g e)`.
        let [bx, by, scratch] = &mut self.residual;
        for _ in 0..self.params.iterations {
            t0.resize(w, h);
            t1.resize(w, h);
            for y in 0..h {
                let range = y * w..(y + 1) * w;
                let inputs = level.cur.data[range.clone()]
                    .iter()
                    .zip(&level.u.data[range.clone()])
                    .zip(&level.v.data[range.clone()])
                    .zip(gx.data[range.clone()].iter().zip(&gy.data[range.clone()]));
                let outputs = t0.data[range.clone()].iter_mut().zip(&mut t1.data[range]);
                for (x, ((px, py), (((&c, &u), &v), (&gxv, &gyv)))) in
                    outputs.zip(inputs).enumerate()
                {
                    let e = sample_bilinear(&level.prev, x as f32 + u, y as f32 + v)
                        - c
                        - (gxv * u + gyv * v);
                    *px = gxv * e;
                    *py = gyv * e;
                }
            }
            box_mean(t0, r, scratch, bx);
            box_mean(t1, r, scratch, by);
            let inverse = ixx.data.iter().zip(&ixy.data).zip(&iyy.data);
            let residual = bx.data.iter().zip(&by.data);
            let flow = level.u.data.iter_mut().zip(level.v.data.iter_mut());
            for ((u, v), (((&a, &b), &c), (&rx, &ry))) in flow.zip(inverse.zip(residual)) {
                let (qx, qy) = (eps * *u - rx, eps * *v - ry);
                *u = a * qx + b * qy;
                *v = b * qx + c * qy;
            }
        }
    }
}

/// The box mean of `product(gx, gy)` into `dst`; `t0`, `t1` are scratch.
#[allow(clippy::too_many_arguments)]
fn product_mean(
    gx: &Plane,
    gy: &Plane,
    product: impl Fn(f32, f32) -> f32,
    r: usize,
    t0: &mut Plane,
    t1: &mut Plane,
    dst: &mut Plane,
) {
    t0.resize(gx.width, gx.height);
    for ((t, &x), &y) in t0.data.iter_mut().zip(&gx.data).zip(&gy.data) {
        *t = product(x, y);
    }
    box_mean(t0, r, t1, dst);
}

/// Sets `fine`'s flow to the doubled flow of the coarser level `coarse` (nearest pixel).
fn upsample_flow(coarse: &Level, fine: &mut Level) {
    let (cw, ch) = (coarse.u.width, coarse.u.height);
    let w = fine.u.width;
    for y in 0..fine.u.height {
        let cy = (y / 2).min(ch - 1);
        let (cu, cv) = (coarse.u.row(cy), coarse.v.row(cy));
        let (fu, fv) = (fine.u.row_mut(y), &mut fine.v.data[y * w..(y + 1) * w]);
        for (x, (u, v)) in fu.iter_mut().zip(fv.iter_mut()).enumerate() {
            let cx = (x / 2).min(cw - 1);
            *u = 2.0 * cu[cx];
            *v = 2.0 * cv[cx];
        }
    }
}

/// The flow magnitude's (max, min, mean) per window, in frame pixels, from the flow of
/// `level` (half the frame's size) over `half`, the grid of the half-size image.
fn window_statistics(
    level: &Level,
    half: &WindowGrid,
    frame: &WindowGrid,
    out: &mut [[f32; FLOW_FEATURES]; GRID_ROWS * GRID_COLS],
) {
    if half.window_pixels() == 0 || frame.window_pixels() == 0 {
        return;
    }
    out.iter_mut().for_each(|o| *o = [0.0, f32::INFINITY, 0.0]);
    let ww = half.window_width;
    for y in 0..level.u.height {
        let Some(r) = half.row_of(y) else { break };
        let (u, v) = (level.u.row(y), level.v.row(y));
        for (c, (u, v)) in u
            .chunks_exact(ww)
            .zip(v.chunks_exact(ww))
            .take(GRID_COLS)
            .enumerate()
        {
            let o = &mut out[WindowGrid::index(r, c)];
            for (&u, &v) in u.iter().zip(v) {
                let m = 2.0 * (u * u + v * v).sqrt();
                o[0] = o[0].max(m);
                o[1] = o[1].min(m);
                o[2] += m;
            }
        }
    }
    let scale = 1.0 / half.window_pixels() as f32;
    out.iter_mut().for_each(|o| o[2] *= scale);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth random texture, 0–1, shifted right by `dx` and down by `dy` pixels.
    fn texture(dx: f32, dy: f32) -> Plane {
        let mut p = Plane::default();
        p.resize(320, 240);
        // A sum of sinusoids at incommensurate frequencies and directions.
        let waves: Vec<(f32, f32, f32)> = (0..12)
            .map(|i| {
                let a = i as f32 * 2.399; // golden angle
                let f = 0.05 + 0.035 * (i % 5) as f32;
                (f * a.cos(), f * a.sin(), i as f32 * 1.7)
            })
            .collect();
        for y in 0..240 {
            for x in 0..320 {
                let (xs, ys) = (x as f32 - dx, y as f32 - dy);
                let s: f32 = waves
                    .iter()
                    .map(|&(kx, ky, ph)| (kx * xs + ky * ys + ph).sin())
                    .sum();
                p.data[y * 320 + x] = 0.5 + s / 30.0;
            }
        }
        p
    }

    fn flow_between(a: &Plane, b: &Plane) -> [[f32; FLOW_FEATURES]; GRID_ROWS * GRID_COLS] {
        let grid = WindowGrid::new(320, 240);
        let mut flow = Flow::new(FlowParams::default());
        let mut out = [[0.0; FLOW_FEATURES]; GRID_ROWS * GRID_COLS];
        for frame in [a, b] {
            flow.compute(frame, &grid, &mut out);
        }
        out
    }

    #[test]
    fn a_shifted_texture_gives_a_flow_magnitude_near_the_shift() {
        for (dx, dy) in [
            (1.0, 0.0),
            (0.0, 2.0),
            (3.0, -4.0),
            (-6.5, 2.5),
            (12.0, -5.0),
            (-16.0, 8.0),
        ] {
            let shift = f32::hypot(dx, dy);
            let out = flow_between(&texture(0.0, 0.0), &texture(dx, dy));
            // Interior windows: away from the borders, where content enters the frame.
            let mut means = Vec::new();
            for r in 1..GRID_ROWS - 1 {
                for c in 1..GRID_COLS - 1 {
                    let [max, min, mean] = out[WindowGrid::index(r, c)];
                    let msg = format!("shift {shift}, window ({r}, {c}): {:?}", [max, min, mean]);
                    assert!((mean - shift).abs() < 0.05 * shift, "{msg}");
                    assert!(
                        max < 1.2 * shift && min > 0.8 * shift && min <= mean,
                        "{msg}"
                    );
                    means.push(mean);
                }
            }
            let average = means.iter().sum::<f32>() / means.len() as f32;
            assert!(
                (average - shift).abs() < 0.02 * shift,
                "shift {shift}: average {average}"
            );
        }
    }

    #[test]
    fn the_first_frame_and_a_still_scene_have_no_flow() {
        let t = texture(0.0, 0.0);
        let grid = WindowGrid::new(320, 240);
        let mut flow = Flow::new(FlowParams::default());
        let mut out = [[1.0; FLOW_FEATURES]; GRID_ROWS * GRID_COLS];
        flow.compute(&t, &grid, &mut out);
        assert!(out.iter().flatten().all(|&v| v == 0.0));
        flow.compute(&t, &grid, &mut out);
        assert!(out.iter().flatten().all(|&v| v.abs() < 1e-3), "{out:?}");
    }
}
