//! `Plane`: a single-channel f32 image, and the filters the features share. Borders
//! replicate the nearest edge pixel, so a flat image filters to a flat image.

/// A single-channel f32 image, row-major, top row first.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Plane {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// `width × height` values.
    pub data: Vec<f32>,
}

impl Plane {
    /// Resizes to `width × height`, keeping the allocation when it is large enough. The
    /// values are unspecified afterwards: every filter below overwrites all of them.
    pub fn resize(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.data.resize(width * height, 0.0);
    }

    /// Row `y`.
    pub fn row(&self, y: usize) -> &[f32] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// Row `y`, mutable.
    pub fn row_mut(&mut self, y: usize) -> &mut [f32] {
        &mut self.data[y * self.width..(y + 1) * self.width]
    }

    /// Row `y` clamped into the image (replicated border).
    pub fn row_clamped(&self, y: isize) -> &[f32] {
        self.row(y.clamp(0, self.height as isize - 1) as usize)
    }
}

/// A 5-tap kernel, applied centred: `out[x] = Σ k[j] · in[x + j − 2]`.
pub(crate) type Kernel5 = [f32; 5];

/// Filters each row of `src` with `k` into `dst`.
pub(crate) fn convolve_rows(src: &Plane, k: &Kernel5, dst: &mut Plane) {
    dst.resize(src.width, src.height);
    let w = src.width;
    for y in 0..src.height {
        let s = src.row(y);
        let d = &mut dst.data[y * w..(y + 1) * w];
        convolve_row(s, k, d);
    }
}

/// One row of `convolve_rows`.
fn convolve_row(s: &[f32], k: &Kernel5, d: &mut [f32]) {
    let w = s.len();
    let at = |x: isize| s[x.clamp(0, w as isize - 1) as usize];
    let edge = |x: usize| {
        let x = x as isize;
        k[0] * at(x - 2) + k[1] * at(x - 1) + k[2] * at(x) + k[3] * at(x + 1) + k[4] * at(x + 2)
    };
    if w < 5 {
        for (x, o) in d.iter_mut().enumerate() {
            *o = edge(x);
        }
        return;
    }
    // Five shifted views of the row, zipped, so that the loop vectorises.
    let n = w - 4;
    let taps = s[..n]
        .iter()
        .zip(&s[1..])
        .zip(&s[2..])
        .zip(&s[3..])
        .zip(&s[4..]);
    for (o, ((((a, b), c), e), f)) in d[2..w - 2].iter_mut().zip(taps) {
        *o = k[0] * a + k[1] * b + k[2] * c + k[3] * e + k[4] * f;
    }
    for x in [0, 1, w - 2, w - 1] {
        d[x] = edge(x);
    }
}

/// Filters row `y` of `src` vertically with `k` into `d` (one output row).
pub(crate) fn convolve_column_row(src: &Plane, k: &Kernel5, y: usize, d: &mut [f32]) {
    let y = y as isize;
    let [r0, r1, r2, r3, r4] = [-2, -1, 0, 1, 2].map(|j| src.row_clamped(y + j));
    let rows = r0.iter().zip(r1).zip(r2).zip(r3).zip(r4);
    for (o, ((((a, b), c), e), f)) in d.iter_mut().zip(rows) {
        *o = k[0] * a + k[1] * b + k[2] * c + k[3] * e + k[4] * f;
    }
}

/// Filters each column of `src` with `k` into `dst`.
pub(crate) fn convolve_columns(src: &Plane, k: &Kernel5, dst: &mut Plane) {
    dst.resize(src.width, src.height);
    let w = src.width;
    for y in 0..src.height {
        convolve_column_row(src, k, y, &mut dst.data[y * w..(y + 1) * w]);
    }
}

/// Sobel gradients of `src`, scaled by 1/8 so that a ramp of slope 1 per pixel has a
/// gradient of 1. `gx` points right and `gy` points down (image rows). `tmp_diff` and
/// `tmp_smooth` are scratch.
pub(crate) fn sobel(
    src: &Plane,
    gx: &mut Plane,
    gy: &mut Plane,
    tmp_diff: &mut Plane,
    tmp_smooth: &mut Plane,
) {
    convolve_rows(src, &[0.0, -1.0, 0.0, 1.0, 0.0], tmp_diff);
    convolve_rows(src, &[0.0, 1.0, 2.0, 1.0, 0.0], tmp_smooth);
    convolve_columns(tmp_diff, &[0.0, 0.125, 0.25, 0.125, 0.0], gx);
    convolve_columns(tmp_smooth, &[0.0, -0.125, 0.0, 0.125, 0.0], gy);
}

/// Mean of `src` over the `(2r + 1)²` box around each pixel, into `dst`; `tmp` is scratch.
pub(crate) fn box_mean(src: &Plane, r: usize, tmp: &mut Plane, dst: &mut Plane) {
    let (w, h) = (src.width, src.height);
    tmp.resize(w, h);
    dst.resize(w, h);
    if w == 0 || h == 0 {
        return;
    }
    let r = r as isize;
    let scale = 1.0 / ((2 * r + 1) * (2 * r + 1)) as f32;
    // Horizontal running sums, scaled here so the vertical sums are already means.
    let ri = r as usize;
    for y in 0..h {
        let s = src.row(y);
        let d = tmp.row_mut(y);
        let at = |x: isize| s[x.clamp(0, w as isize - 1) as usize];
        let mut acc: f32 = (-r..=r).map(at).sum();
        // Borders (clamped reads) on both sides, plain reads in between.
        let head = (ri + 1).min(w);
        let tail = w.saturating_sub(ri + 1).max(head);
        for (x, o) in d.iter_mut().enumerate().take(head) {
            *o = acc * scale;
            let x = x as isize;
            acc += at(x + r + 1) - at(x - r);
        }
        for x in head..tail {
            d[x] = acc * scale;
            acc += s[x + ri + 1] - s[x - ri];
        }
        for (x, o) in d.iter_mut().enumerate().skip(tail) {
            *o = acc * scale;
            let x = x as isize;
            acc += at(x + r + 1) - at(x - r);
        }
    }
    // Vertical running sums, a whole row at a time: each output row is the one above
    // plus the row entering the box minus the row leaving it.
    let first = &mut dst.data[..w];
    first.fill(0.0);
    for j in -r..=r {
        for (a, v) in first.iter_mut().zip(tmp.row_clamped(j)) {
            *a += v;
        }
    }
    for y in 1..h {
        let yi = y as isize;
        let (add, sub) = (tmp.row_clamped(yi + r), tmp.row_clamped(yi - r - 1));
        let (above, rest) = dst.data[(y - 1) * w..(y + 1) * w].split_at_mut(w);
        for (((o, a), p), m) in rest.iter_mut().zip(&*above).zip(add).zip(sub) {
            *o = a + p - m;
        }
    }
}

/// Halves `src` into `dst` by averaging 2 × 2 blocks (an odd last row or column is dropped).
pub(crate) fn downsample(src: &Plane, dst: &mut Plane) {
    let (w, h) = (src.width / 2, src.height / 2);
    dst.resize(w, h);
    for y in 0..h {
        let (a, b) = (src.row(2 * y), src.row(2 * y + 1));
        let d = dst.row_mut(y);
        for x in 0..w {
            d[x] = 0.25 * (a[2 * x] + a[2 * x + 1] + b[2 * x] + b[2 * x + 1]);
        }
    }
}

/// Bilinear sample of `p` at `(x, y)`, pixels, clamped into the image. `p` must be at
/// least 2 × 2.
#[inline]
pub(crate) fn sample_bilinear(p: &Plane, x: f32, y: f32) -> f32 {
    let x = x.clamp(0.0, (p.width - 1) as f32);
    let y = y.clamp(0.0, (p.height - 1) as f32);
    // The cell's top-left corner, at most one pixel in from the last row and column.
    let (x0, y0) = (
        (x as usize).min(p.width - 2),
        (y as usize).min(p.height - 2),
    );
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let i = y0 * p.width + x0;
    let (a, b) = (p.data[i], p.data[i + 1]);
    let (c, d) = (p.data[i + p.width], p.data[i + p.width + 1]);
    let top = a + fx * (b - a);
    let bottom = c + fx * (d - c);
    top + fy * (bottom - top)
}
