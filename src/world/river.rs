//! The river: a centerline of continuous curvature, a width profile, and the free
//! flight corridor that generation keeps clear of obstacles.

use nalgebra::Vector2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::params::RiverParams;

/// Distance between centerline samples, in metres.
pub const SAMPLE_STEP_M: f32 = 0.5;
/// Straight water generated before the start and after the end, in metres.
pub const RUN_OUT_M: f32 = 40.0;

/// A point's position relative to the river.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RiverCoord {
    /// Arc length along the centerline from the river's start, in metres.
    pub s_m: f32,
    /// Signed distance from the centerline, in metres (positive to the left, looking downstream).
    pub lateral_m: f32,
    /// Index of the centerline sample just upstream of the projection.
    pub index: usize,
}

/// A generated river: centerline samples from `-RUN_OUT_M` to `length_m + RUN_OUT_M`.
#[derive(Debug, Clone)]
pub struct River {
    /// River length from start to finish line, in metres.
    pub length_m: f32,
    /// Centerline points in the world frame, every `SAMPLE_STEP_M`.
    pub points: Vec<Vector2<f32>>,
    /// Downstream heading of each sample, in radians (0 = +x, counter-clockwise).
    pub headings: Vec<f32>,
    /// Signed curvature of each sample, in 1/m (positive turns left).
    pub curvature: Vec<f32>,
    /// Water width at each sample, in metres.
    pub width: Vec<f32>,
    /// Lateral offset of the free corridor's middle at each sample, in metres.
    pub corridor_offset: Vec<f32>,
    /// Half-width of the free corridor kept clear of obstacles at 1–12 m height, in metres.
    pub corridor_half_m: f32,
    grid: SampleGrid,
}

impl River {
    /// Generates a river of `length_m` with the given parameters.
    pub fn generate(length_m: f32, params: &RiverParams, rng: &mut ChaCha8Rng) -> Self {
        let total = length_m + 2.0 * RUN_OUT_M;
        let n = (total / SAMPLE_STEP_M).round() as usize + 1;
        let s_of = |i: usize| i as f32 * SAMPLE_STEP_M - RUN_OUT_M;

        // Curvature: alternating smooth (Gaussian) bends, faded in and out at both ends.
        let bend_count = ((length_m / 100.0) * params.bends_per_100m)
            .round()
            .max(1.0) as usize;
        let mut bends = Vec::with_capacity(bend_count);
        let mut sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
        for b in 0..bend_count {
            let centre = (b as f32 + rng.random_range(0.25..0.75)) * length_m / bend_count as f32;
            let spread = rng.random_range(params.bend_spread_m.0..params.bend_spread_m.1);
            let amp = rng.random_range(0.6..1.0) * sign / params.min_radius_m;
            bends.push((centre, spread, amp));
            if rng.random::<f32>() < 0.8 {
                sign = -sign;
            }
        }
        let mut curvature: Vec<f32> = (0..n)
            .map(|i| {
                let s = s_of(i);
                let fade = smoothstep(0.0, 25.0, s) * smoothstep(length_m, length_m - 25.0, s);
                fade * bends
                    .iter()
                    .map(|(c, w, a)| a * (-((s - c) / w).powi(2)).exp())
                    .sum::<f32>()
            })
            .collect();
        let peak = curvature.iter().fold(0.0f32, |m, k| m.max(k.abs()));
        let limit = 1.0 / params.min_radius_m;
        if peak > limit {
            curvature.iter_mut().for_each(|k| *k *= limit / peak);
        }

        let mut points = Vec::with_capacity(n);
        let mut headings = Vec::with_capacity(n);
        let (mut p, mut h) = (Vector2::new(-RUN_OUT_M, 0.0), 0.0f32);
        for k in &curvature {
            points.push(p);
            headings.push(h);
            // Midpoint integration keeps the heading smooth between samples.
            let h_mid = h + 0.5 * k * SAMPLE_STEP_M;
            p += Vector2::new(h_mid.cos(), h_mid.sin()) * SAMPLE_STEP_M;
            h += k * SAMPLE_STEP_M;
        }

        let (w_lo, w_hi) = params.width_m;
        let phases: [f32; 2] = [
            rng.random_range(0.0..std::f32::consts::TAU),
            rng.random_range(0.0..std::f32::consts::TAU),
        ];
        let w_base = rng.random_range(w_lo + 0.3 * (w_hi - w_lo)..w_lo + 0.7 * (w_hi - w_lo));
        let w_amp = 0.5
            * (w_hi - w_lo)
                .min(2.0 * (w_base - w_lo))
                .min(2.0 * (w_hi - w_base));
        let width: Vec<f32> = (0..n)
            .map(|i| {
                let s = s_of(i);
                let v = 0.6 * (s / 37.0 + phases[0]).sin() + 0.4 * (s / 13.0 + phases[1]).sin();
                (w_base + w_amp * v).clamp(w_lo, w_hi)
            })
            .collect();

        let corridor_half_m = params.corridor_half_m;
        let phase: f32 = rng.random_range(0.0..std::f32::consts::TAU);
        let corridor_offset = (0..n)
            .map(|i| {
                let room = (width[i] * 0.5 - corridor_half_m - 1.5).max(0.0);
                params.corridor_weave * room * (s_of(i) / 29.0 + phase).sin()
            })
            .collect();

        let grid = SampleGrid::new(&points);
        River {
            length_m,
            points,
            headings,
            curvature,
            width,
            corridor_offset,
            corridor_half_m,
            grid,
        }
    }

    /// A straight river along +x of constant width, with the corridor in the middle: the
    /// hand-built scene of tests and examples.
    pub fn straight(length_m: f32, width_m: f32, corridor_half_m: f32) -> Self {
        let n = ((length_m + 2.0 * RUN_OUT_M) / SAMPLE_STEP_M).round() as usize + 1;
        let points: Vec<Vector2<f32>> = (0..n)
            .map(|i| Vector2::new(i as f32 * SAMPLE_STEP_M - RUN_OUT_M, 0.0))
            .collect();
        let grid = SampleGrid::new(&points);
        River {
            length_m,
            points,
            headings: vec![0.0; n],
            curvature: vec![0.0; n],
            width: vec![width_m; n],
            corridor_offset: vec![0.0; n],
            corridor_half_m,
            grid,
        }
    }

    /// Arc length of sample `i`, in metres.
    pub fn s_at_index(&self, i: usize) -> f32 {
        i as f32 * SAMPLE_STEP_M - RUN_OUT_M
    }

    fn index_at(&self, s_m: f32) -> (usize, f32) {
        let f = ((s_m + RUN_OUT_M) / SAMPLE_STEP_M).clamp(0.0, (self.points.len() - 2) as f32);
        let i = f.floor() as usize;
        (i, f - i as f32)
    }

    /// Centerline point at arc length `s_m` (clamped to the generated range).
    pub fn point_at(&self, s_m: f32) -> Vector2<f32> {
        let (i, t) = self.index_at(s_m);
        self.points[i].lerp(&self.points[i + 1], t)
    }

    /// Downstream heading at `s_m`, in radians.
    pub fn heading_at(&self, s_m: f32) -> f32 {
        let (i, t) = self.index_at(s_m);
        self.headings[i] + t * (self.headings[i + 1] - self.headings[i])
    }

    /// Water width at `s_m`, in metres.
    pub fn width_at(&self, s_m: f32) -> f32 {
        let (i, t) = self.index_at(s_m);
        self.width[i] + t * (self.width[i + 1] - self.width[i])
    }

    /// Lateral offset of the free corridor's middle at `s_m`, in metres.
    pub fn corridor_offset_at(&self, s_m: f32) -> f32 {
        let (i, t) = self.index_at(s_m);
        self.corridor_offset[i] + t * (self.corridor_offset[i + 1] - self.corridor_offset[i])
    }

    /// World point at arc length `s_m` and lateral offset `lateral_m` (left positive).
    pub fn point_in_world(&self, s_m: f32, lateral_m: f32) -> Vector2<f32> {
        let h = self.heading_at(s_m);
        self.point_at(s_m) + Vector2::new(-h.sin(), h.cos()) * lateral_m
    }

    /// Projects a world point onto the centerline (global search through the sample grid).
    pub fn project(&self, p: Vector2<f32>) -> RiverCoord {
        let i = self.grid.nearest(&self.points, p);
        self.refine(p, i)
    }

    /// Projects a point that is known to be near arc length `s_hint_m` (a local walk; fast).
    pub fn project_near(&self, p: Vector2<f32>, s_hint_m: f32) -> RiverCoord {
        let (mut i, _) = self.index_at(s_hint_m);
        let d2 = |i: usize| (self.points[i] - p).norm_squared();
        while i + 1 < self.points.len() && d2(i + 1) < d2(i) {
            i += 1;
        }
        while i > 0 && d2(i - 1) < d2(i) {
            i -= 1;
        }
        // A local walk can stop in the wrong minimum far from the hint; fall back then.
        if d2(i) > 900.0 {
            return self.project(p);
        }
        self.refine(p, i)
    }

    fn refine(&self, p: Vector2<f32>, nearest: usize) -> RiverCoord {
        // Choose the segment on whichever side of the nearest sample the point lies.
        let i = if nearest + 1 >= self.points.len() {
            nearest - 1
        } else if nearest > 0 {
            let fwd = self.points[nearest + 1] - self.points[nearest];
            if (p - self.points[nearest]).dot(&fwd) < 0.0 {
                nearest - 1
            } else {
                nearest
            }
        } else {
            nearest
        };
        let (a, b) = (self.points[i], self.points[i + 1]);
        let ab = b - a;
        let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
        let foot = a + ab * t;
        let h = self.headings[i] + t * (self.headings[i + 1] - self.headings[i]);
        let left = Vector2::new(-h.sin(), h.cos());
        RiverCoord {
            s_m: self.s_at_index(i) + t * SAMPLE_STEP_M,
            lateral_m: (p - foot).dot(&left),
            index: i,
        }
    }

    /// Largest absolute curvature between start and finish, in 1/m.
    pub fn max_curvature(&self) -> f32 {
        self.curvature.iter().fold(0.0f32, |m, k| m.max(k.abs()))
    }

    /// Mean water width between start and finish, in metres.
    pub fn mean_width(&self) -> f32 {
        let range = self.flown_range();
        self.width[range.clone()].iter().sum::<f32>() / range.len() as f32
    }

    /// Sample indices between start (s = 0) and finish (s = length).
    pub fn flown_range(&self) -> std::ops::Range<usize> {
        let first = (RUN_OUT_M / SAMPLE_STEP_M) as usize;
        first..first + (self.length_m / SAMPLE_STEP_M) as usize + 1
    }

    /// Smallest distance between two centerline samples more than 60 m apart along the river.
    /// Generation rejects rivers that fold back close to themselves.
    pub fn min_self_distance(&self) -> f32 {
        let gap = (60.0 / SAMPLE_STEP_M) as usize;
        let mut best = f32::INFINITY;
        for i in (0..self.points.len()).step_by(4) {
            for j in (i + gap..self.points.len()).step_by(4) {
                best = best.min((self.points[i] - self.points[j]).norm());
            }
        }
        best
    }
}

/// Hermite smoothstep from `e0` to `e1` (works for e0 > e1 too).
pub fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A uniform grid over the centerline samples, for global projection.
#[derive(Debug, Clone)]
struct SampleGrid {
    origin: Vector2<f32>,
    cell_m: f32,
    cols: usize,
    rows: usize,
    /// Every sample that lies in each cell, in CSR layout.
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl SampleGrid {
    const CELL_M: f32 = 10.0;

    fn new(points: &[Vector2<f32>]) -> Self {
        let (lo, hi) = bounds(points);
        let cell_m = Self::CELL_M;
        let cols = ((hi.x - lo.x) / cell_m) as usize + 1;
        let rows = ((hi.y - lo.y) / cell_m) as usize + 1;
        let cell = |p: &Vector2<f32>| {
            let c = ((p.x - lo.x) / cell_m) as usize;
            let r = ((p.y - lo.y) / cell_m) as usize;
            r * cols + c
        };
        let mut counts = vec![0u32; cols * rows + 1];
        for p in points {
            counts[cell(p) + 1] += 1;
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; points.len()];
        for (i, p) in points.iter().enumerate() {
            let c = cell(p);
            items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        SampleGrid {
            origin: lo,
            cell_m,
            cols,
            rows,
            starts: counts,
            items,
        }
    }

    /// The sample nearest to `p`: searches rings of cells outward until the answer is certain.
    fn nearest(&self, points: &[Vector2<f32>], p: Vector2<f32>) -> usize {
        let cx = ((p.x - self.origin.x) / self.cell_m).floor() as i64;
        let cy = ((p.y - self.origin.y) / self.cell_m).floor() as i64;
        let (mut best, mut best_d2) = (0usize, f32::INFINITY);
        let max_ring = (self.cols.max(self.rows) as i64) + cx.abs().max(cy.abs());
        for ring in 0..=max_ring {
            for r in cy - ring..=cy + ring {
                for c in cx - ring..=cx + ring {
                    let on_ring = (r - cy).abs() == ring || (c - cx).abs() == ring;
                    if !on_ring || r < 0 || c < 0 || r >= self.rows as i64 || c >= self.cols as i64
                    {
                        continue;
                    }
                    let cell = r as usize * self.cols + c as usize;
                    for &i in
                        &self.items[self.starts[cell] as usize..self.starts[cell + 1] as usize]
                    {
                        let d2 = (points[i as usize] - p).norm_squared();
                        if d2 < best_d2 {
                            (best, best_d2) = (i as usize, d2);
                        }
                    }
                }
            }
            // Every unvisited cell is at least `ring * cell` away.
            let reach = ring as f32 * self.cell_m;
            if best_d2.is_finite() && best_d2 <= reach * reach {
                break;
            }
        }
        best
    }
}

/// Axis-aligned bounds of a point set.
pub fn bounds(points: &[Vector2<f32>]) -> (Vector2<f32>, Vector2<f32>) {
    points.iter().fold(
        (
            Vector2::repeat(f32::INFINITY),
            Vector2::repeat(f32::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    )
}
