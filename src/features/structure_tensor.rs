//! Structure tensor of each window: local coherency accumulated in a 15-bin orientation
//! histogram (paper, section 3.2.1, feature 3).
//!
//! The tensor `J = G ∗ [gx², gx·gy; gx·gy, gy²]` is smoothed by the 5-tap binomial
//! `G = [1, 4, 6, 4, 1] / 16` (σ ≈ 1 pixel) in each direction. At each pixel:
//! - coherency `(λ₁ − λ₂) / (λ₁ + λ₂) = √((Jxx − Jyy)² + 4 Jxy²) / (Jxx + Jyy)`, 0 to 1,
//!   and 0 where the image is flat;
//! - orientation `φ = ½ atan2(2 Jxy, Jxx − Jyy)` of the dominant gradient, with y up
//!   (the same convention as the Hough angles: `φ = 0` for vertical stripes).
//!
//! Bin `k` is centred on `k · 12°` and covers `[k · 12° − 6°, k · 12° + 6°)` modulo 180°, so
//! bin `k` answers to the lines of Hough angle `k`. Each pixel adds its coherency to its
//! bin, and the sums are divided by the window's pixel count.

use super::grid::{GRID_COLS, GRID_ROWS, WindowGrid};
use super::plane::{Kernel5, Plane, convolve_columns, convolve_rows};

/// Orientation bins per window.
pub const ORIENTATION_BINS: usize = 15;

/// The smoothing of the tensor's components.
const BINOMIAL: Kernel5 = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];

/// Adding and subtracting this rounds an f32 of magnitude below 2²² to an integer.
const ROUNDING: f32 = 12_582_912.0;

/// Trace below which a pixel counts as flat (no orientation), (grey levels / pixel)².
const FLAT_TRACE: f32 = 1e-8;

/// Scratch: the tensor's components and a temporary.
#[derive(Debug, Clone, Default)]
pub(crate) struct StructureTensor {
    jxx: Plane,
    jxy: Plane,
    jyy: Plane,
    tmp: Plane,
    /// One row's coherency and orientation bin.
    coherency: Vec<f32>,
    bin: Vec<f32>,
}

impl StructureTensor {
    /// The 15-bin coherency histogram of every window, from the image's Sobel gradients
    /// (`gx` rightwards, `gy` downwards).
    pub fn compute(
        &mut self,
        gx: &Plane,
        gy: &Plane,
        grid: &WindowGrid,
        out: &mut [[f32; ORIENTATION_BINS]; GRID_ROWS * GRID_COLS],
    ) {
        out.iter_mut().for_each(|o| o.fill(0.0));
        if grid.window_pixels() == 0 {
            return;
        }
        // Products, with y up: gy_up = −gy, so Jxy_up = −gx·gy.
        smoothed_product(gx, gy, |x, _| x * x, &mut self.tmp, &mut self.jxx);
        smoothed_product(gx, gy, |x, y| -x * y, &mut self.tmp, &mut self.jxy);
        smoothed_product(gx, gy, |_, y| y * y, &mut self.tmp, &mut self.jyy);
        let (w, ww) = (gx.width, grid.window_width);
        let used = ww * GRID_COLS;
        self.coherency.resize(used, 0.0);
        self.bin.resize(used, 0.0);
        let per_bin = ORIENTATION_BINS as f32 / std::f32::consts::TAU;
        for y in 0..gx.height {
            let Some(r) = grid.row_of(y) else { break };
            let range = y * w..y * w + used;
            let tensor = self.jxx.data[range.clone()]
                .iter()
                .zip(&self.jxy.data[range.clone()])
                .zip(&self.jyy.data[range]);
            let outputs = self.coherency.iter_mut().zip(self.bin.iter_mut());
            for ((coherency, bin), ((&a, &b), &c)) in outputs.zip(tensor) {
                let trace = a + c;
                let (dx, dy) = (a - c, 2.0 * b);
                let k = (dx * dx + dy * dy).sqrt() / trace.max(FLAT_TRACE);
                *coherency = if trace > FLAT_TRACE { k } else { 0.0 };
                // 2φ in [−π, π]; bins of 2φ are 24° wide, bin 0 centred on 0. Rounded by
                // adding and removing 1.5 · 2²³ (the loop stays vectorised, unlike with
                // `round`), then wrapped into 0–14.
                let t = atan2_approx(dy, dx) * per_bin + ROUNDING - ROUNDING;
                *bin = t + if t < 0.0 {
                    ORIENTATION_BINS as f32
                } else {
                    0.0
                };
            }
            for (c, (coh, bins)) in self
                .coherency
                .chunks_exact(ww)
                .zip(self.bin.chunks_exact(ww))
                .enumerate()
            {
                let histogram = &mut out[WindowGrid::index(r, c)];
                for (&k, &b) in coh.iter().zip(bins) {
                    histogram[(b as usize).min(ORIENTATION_BINS - 1)] += k;
                }
            }
        }
        let scale = 1.0 / grid.window_pixels() as f32;
        out.iter_mut().flatten().for_each(|v| *v *= scale);
    }
}

/// `product(gx, gy)` at each pixel, smoothed by `BINOMIAL` in both directions, into `dst`.
fn smoothed_product(
    gx: &Plane,
    gy: &Plane,
    product: impl Fn(f32, f32) -> f32,
    tmp: &mut Plane,
    dst: &mut Plane,
) {
    dst.resize(gx.width, gx.height);
    for ((d, &x), &y) in dst.data.iter_mut().zip(&gx.data).zip(&gy.data) {
        *d = product(x, y);
    }
    convolve_rows(dst, &BINOMIAL, tmp);
    convolve_columns(tmp, &BINOMIAL, dst);
}

/// `atan2(y, x)` in [−π, π], to within 0.0015 rad (a fraction of a degree; bins are 12°).
/// Branch-free, so that the loop calling it vectorises.
fn atan2_approx(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let z = ax.min(ay) / ax.max(ay).max(f32::MIN_POSITIVE);
    // atan on [0, 1]: π/4·z − z(z − 1)(0.2447 + 0.0663 z), error ≤ 0.0015 rad.
    let a = FRAC_PI_4 * z - z * (z - 1.0) * (0.2447 + 0.0663 * z);
    let a = if ay > ax { FRAC_PI_2 - a } else { a };
    let a = if x < 0.0 { PI - a } else { a };
    a.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::super::plane::sobel;
    use super::*;

    fn histograms(f: impl Fn(f32, f32) -> f32) -> [[f32; ORIENTATION_BINS]; GRID_ROWS * GRID_COLS] {
        let mut grey = Plane::default();
        grey.resize(320, 240);
        for y in 0..240 {
            for x in 0..320 {
                grey.data[y * 320 + x] = f(x as f32, 239.0 - y as f32);
            }
        }
        let (mut gx, mut gy, mut t1, mut t2) = Default::default();
        sobel(&grey, &mut gx, &mut gy, &mut t1, &mut t2);
        let mut out = [[0.0; ORIENTATION_BINS]; GRID_ROWS * GRID_COLS];
        StructureTensor::default().compute(&gx, &gy, &WindowGrid::new(320, 240), &mut out);
        out
    }

    #[test]
    fn an_oriented_pattern_fills_its_orientation_bin() {
        for k in [0, 2, 5, 7, 9, 13] {
            let (sin, cos) = (k as f32 * 12.0).to_radians().sin_cos();
            // Stripes of period 10 pixels whose gradient points at k · 12° (y up).
            let out = histograms(|x, y| {
                0.5 + 0.4 * ((x * cos + y * sin) * std::f32::consts::TAU / 10.0).sin()
            });
            for (w, h) in out.iter().enumerate() {
                let total: f32 = h.iter().sum();
                assert!(h[k] > 0.9 * total, "bin {k}, window {w}: {h:?}");
                assert!(h[k] > 0.8, "bin {k}, window {w}: coherency {}", h[k]);
            }
        }
    }

    #[test]
    fn a_flat_image_has_no_orientation() {
        let out = histograms(|_, _| 0.3);
        assert!(out.iter().flatten().all(|&v| v == 0.0));
    }

    #[test]
    fn fast_atan2_is_close() {
        for i in 0..720 {
            let a = (i as f32 * 0.5 - 179.75).to_radians();
            let (s, c) = a.sin_cos();
            let e = (atan2_approx(3.0 * s, 3.0 * c) - (3.0 * s).atan2(3.0 * c)).abs();
            assert!(e < 0.0016, "angle {a}: error {e}");
        }
    }
}
