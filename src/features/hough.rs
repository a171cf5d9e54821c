//! Hough transform of each window over 15 angles: the strength of its dominant lines
//! (paper, section 3.2.1, feature 1).
//!
//! Each pixel of the window's gradient-magnitude image votes, with its magnitude, for
//! the lines through it at the 15 normal angles `θ_k = k · 12°`, `k = 0..15`, measured
//! counter-clockwise from the image's +x axis (rightwards) with y up: `θ = 0` is a
//! vertical line, `θ = 90°` a horizontal one. The distance `ρ = x cos θ + y sin θ` is
//! taken from the window's centre and rounded to whole pixels, giving the accumulator's
//! rows. Every 5 rows are averaged (the last group padded with zeros); this is done by
//! voting directly into 5-row distance bins and dividing by 5, which gives the same
//! numbers. The two largest averaged values of each angle are the 30 features.

use super::grid::{GRID_COLS, GRID_ROWS, WindowGrid};
use super::plane::Plane;

/// Angles of the transform (paper: "across 15 angles").
pub const HOUGH_ANGLES: usize = 15;
/// Accumulator rows averaged together (paper: "averaging every five rows").
pub const HOUGH_ROWS_AVERAGED: usize = 5;
/// Largest values kept per angle (paper: "the largest two values for each angle").
pub const HOUGH_PEAKS: usize = 2;
/// Hough values per window: `HOUGH_ANGLES × HOUGH_PEAKS`, angle-major: `[θ_0 largest,
/// θ_0 second, θ_1 largest, …]`.
pub const HOUGH_FEATURES: usize = HOUGH_ANGLES * HOUGH_PEAKS;

/// Largest window side the runs' `u16` fields allow, pixels; larger windows get zeros.
const MAX_WINDOW: usize = 4096;

/// Normal angle of Hough column `k`, degrees.
pub fn hough_angle_deg(k: usize) -> f32 {
    k as f32 * 180.0 / HOUGH_ANGLES as f32
}

/// A run of pixels of one window row that vote for the same accumulator cell at one angle.
#[derive(Debug, Clone, Copy)]
struct Run {
    /// First pixel, from the window's left edge.
    start: u16,
    /// One past the last pixel.
    end: u16,
    /// Accumulator cell, `k · bins + bin`.
    cell: u16,
}

/// The transform's scratch: the vote runs for the current window size, and the accumulator.
///
/// Along a window row, `ρ` changes monotonically with x at every angle, so the pixels
/// voting for one cell form a run. Summing each run from the row's prefix sums gives the
/// same accumulator as voting pixel by pixel (up to rounding), with a few runs per angle
/// instead of one vote per pixel.
#[derive(Debug, Clone, Default)]
pub(crate) struct Hough {
    /// Window size the runs were built for, pixels.
    window: (usize, usize),
    /// Averaged distance bins per angle.
    bins: usize,
    /// The runs of every window row, row after row, all angles of a row together.
    runs: Vec<Run>,
    /// `runs[row_runs[j]..row_runs[j + 1]]` are the runs of window row `j`.
    row_runs: Vec<usize>,
    /// Prefix sums of one window row's magnitudes.
    prefix: Vec<f32>,
    /// `HOUGH_ANGLES × bins` accumulator, angle-major.
    acc: Vec<f32>,
}

impl Hough {
    /// Builds the vote runs for `ww × wh` windows unless they are already built.
    fn prepare(&mut self, ww: usize, wh: usize) {
        if self.window == (ww, wh) && !self.acc.is_empty() {
            return;
        }
        let half_diagonal = ((ww * ww + wh * wh) as f32).sqrt() / 2.0;
        let offset = half_diagonal.ceil() as i32;
        let rows = 2 * offset as usize + 1;
        self.bins = rows.div_ceil(HOUGH_ROWS_AVERAGED);
        self.window = (ww, wh);
        let (cx, cy) = ((ww as f32 - 1.0) / 2.0, (wh as f32 - 1.0) / 2.0);
        let trig: Vec<(f32, f32)> = (0..HOUGH_ANGLES)
            .map(|k| hough_angle_deg(k).to_radians().sin_cos())
            .collect();
        self.runs.clear();
        self.row_runs.clear();
        for j in 0..wh {
            self.row_runs.push(self.runs.len());
            let y_up = cy - j as f32;
            for (k, &(sin, cos)) in trig.iter().enumerate() {
                let cell = |i: usize| {
                    let x = i as f32 - cx;
                    let row = ((x * cos + y_up * sin).round() as i32 + offset) as usize;
                    (k * self.bins + row / HOUGH_ROWS_AVERAGED) as u16
                };
                let mut start = 0;
                for i in 1..=ww {
                    if i == ww || cell(i) != cell(start) {
                        self.runs.push(Run {
                            start: start as u16,
                            end: i as u16,
                            cell: cell(start),
                        });
                        start = i;
                    }
                }
            }
        }
        self.row_runs.push(self.runs.len());
        self.prefix.resize(ww + 1, 0.0);
        self.acc.clear();
        self.acc.resize(HOUGH_ANGLES * self.bins, 0.0);
    }

    /// The 30 Hough values of every window of `edges` (a gradient-magnitude image).
    pub fn compute(
        &mut self,
        edges: &Plane,
        grid: &WindowGrid,
        out: &mut [[f32; HOUGH_FEATURES]; GRID_ROWS * GRID_COLS],
    ) {
        let (ww, wh) = (grid.window_width, grid.window_height);
        if ww == 0 || wh == 0 || ww.max(wh) > MAX_WINDOW {
            out.iter_mut().for_each(|o| o.fill(0.0));
            return;
        }
        self.prepare(ww, wh);
        for (w, o) in out.iter_mut().enumerate() {
            let (x0, y0) = ((w % GRID_COLS) * ww, (w / GRID_COLS) * wh);
            self.acc.fill(0.0);
            for j in 0..wh {
                let row = &edges.row(y0 + j)[x0..x0 + ww];
                let mut sum = 0.0;
                for (p, &m) in self.prefix[1..].iter_mut().zip(row) {
                    sum += m;
                    *p = sum;
                }
                for run in &self.runs[self.row_runs[j]..self.row_runs[j + 1]] {
                    self.acc[usize::from(run.cell)] +=
                        self.prefix[usize::from(run.end)] - self.prefix[usize::from(run.start)];
                }
            }
            for (k, peaks) in o.chunks_exact_mut(HOUGH_PEAKS).enumerate() {
                let column = &self.acc[k * self.bins..(k + 1) * self.bins];
                let (mut first, mut second) = (0.0f32, 0.0f32);
                for &v in column {
                    if v > first {
                        second = first;
                        first = v;
                    } else if v > second {
                        second = v;
                    }
                }
                let scale = 1.0 / HOUGH_ROWS_AVERAGED as f32;
                peaks[0] = first * scale;
                peaks[1] = second * scale;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gradient magnitude of a bright 2-pixel-wide line in a 40 × 40 window, with its
    /// normal at `theta_deg` and 3 pixels from the centre: in the middle of a 5-pixel
    /// distance bin, so that its votes are not split between two bins.
    fn line_edges(theta_deg: f32) -> Plane {
        let mut grey = Plane::default();
        grey.resize(40, 40);
        let (sin, cos) = theta_deg.to_radians().sin_cos();
        for y in 0..40 {
            for x in 0..40 {
                let (xc, yc) = (x as f32 - 19.5, 19.5 - y as f32);
                let rho = xc * cos + yc * sin;
                grey.data[y * 40 + x] = if (rho - 3.0).abs() < 1.0 { 1.0 } else { 0.0 };
            }
        }
        let (mut gx, mut gy, mut t1, mut t2) = Default::default();
        super::super::plane::sobel(&grey, &mut gx, &mut gy, &mut t1, &mut t2);
        let mut mag = grey.clone();
        for ((m, x), y) in mag.data.iter_mut().zip(&gx.data).zip(&gy.data) {
            *m = x.hypot(*y);
        }
        mag
    }

    fn largest_per_angle(theta_deg: f32) -> Vec<f32> {
        let mut h = Hough::default();
        let grid = WindowGrid::new(40 * GRID_COLS, 40 * GRID_ROWS);
        // Only window 0 is looked at; the other windows read outside `edges`, so give
        // the transform a full-size image with the line in window 0.
        let edges = line_edges(theta_deg);
        let mut full = Plane::default();
        full.resize(grid.width, grid.height);
        full.data.fill(0.0);
        for y in 0..40 {
            full.row_mut(y)[..40].copy_from_slice(edges.row(y));
        }
        let mut out = [[0.0; HOUGH_FEATURES]; GRID_ROWS * GRID_COLS];
        h.compute(&full, &grid, &mut out);
        out[0].chunks_exact(HOUGH_PEAKS).map(|p| p[0]).collect()
    }

    fn argmax(v: &[f32]) -> usize {
        (0..v.len()).fold(0, |b, i| if v[i] > v[b] { i } else { b })
    }

    #[test]
    fn a_single_strong_line_peaks_at_its_angle() {
        for k in [0, 3, 5, 8, 11, 14] {
            let peaks = largest_per_angle(hough_angle_deg(k));
            assert_eq!(
                argmax(&peaks),
                k,
                "line at {}°: {peaks:?}",
                hough_angle_deg(k)
            );
            let others = (0..HOUGH_ANGLES).filter(|&j| j.abs_diff(k) > 1 && j.abs_diff(k) < 14);
            for j in others {
                assert!(peaks[j] < 0.6 * peaks[k], "angle {j} too strong: {peaks:?}");
            }
        }
    }

    #[test]
    fn an_empty_window_has_no_lines() {
        let mut h = Hough::default();
        let grid = WindowGrid::new(320, 240);
        let mut edges = Plane::default();
        edges.resize(320, 240);
        edges.data.fill(0.0);
        let mut out = [[1.0; HOUGH_FEATURES]; GRID_ROWS * GRID_COLS];
        h.compute(&edges, &grid, &mut out);
        assert!(out.iter().flatten().all(|&v| v == 0.0));
    }
}
