//! A uniform grid over obstacle footprints, so collision and clearance queries look at
//! the few obstacles near a point instead of every tree.

use nalgebra::Vector2;

use super::obstacle::Obstacle;

/// Obstacles bucketed by grid cell (CSR layout).
#[derive(Debug, Clone)]
pub struct ObstacleIndex {
    origin: Vector2<f32>,
    cols: usize,
    rows: usize,
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl ObstacleIndex {
    /// Grid cell size, metres.
    pub const CELL_M: f32 = 4.0;
    /// Footprints are inflated by this much, so a point query within this radius needs only
    /// its own cell, metres.
    pub const INFLATE_M: f32 = 1.0;

    /// Builds the index over `obstacles`, covering the box `lo`–`hi`.
    pub fn new(obstacles: &[Obstacle], lo: Vector2<f32>, hi: Vector2<f32>) -> Self {
        let origin = lo - Vector2::repeat(Self::CELL_M);
        let cols = ((hi.x - origin.x) / Self::CELL_M) as usize + 2;
        let rows = ((hi.y - origin.y) / Self::CELL_M) as usize + 2;
        let mut index = ObstacleIndex {
            origin,
            cols,
            rows,
            starts: vec![0; cols * rows + 1],
            items: Vec::new(),
        };
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); cols * rows];
        for (i, o) in obstacles.iter().enumerate() {
            let [x0, y0, x1, y1] = o.shape.footprint();
            let (c0, r0) = index.cell_of(x0 - Self::INFLATE_M, y0 - Self::INFLATE_M);
            let (c1, r1) = index.cell_of(x1 + Self::INFLATE_M, y1 + Self::INFLATE_M);
            for r in r0..=r1 {
                for c in c0..=c1 {
                    buckets[r * cols + c].push(i as u32);
                }
            }
        }
        for (cell, bucket) in buckets.iter().enumerate() {
            index.starts[cell + 1] = index.starts[cell] + bucket.len() as u32;
        }
        index.items = buckets.concat();
        index
    }

    fn cell_of(&self, x: f32, y: f32) -> (usize, usize) {
        let c = ((x - self.origin.x) / Self::CELL_M)
            .floor()
            .clamp(0.0, (self.cols - 1) as f32);
        let r = ((y - self.origin.y) / Self::CELL_M)
            .floor()
            .clamp(0.0, (self.rows - 1) as f32);
        (c as usize, r as usize)
    }

    /// Obstacles whose inflated footprint covers the cell of `p` (all within `INFLATE_M` of it).
    pub fn near(&self, p: Vector2<f32>) -> &[u32] {
        let (c, r) = self.cell_of(p.x, p.y);
        let cell = r * self.cols + c;
        &self.items[self.starts[cell] as usize..self.starts[cell + 1] as usize]
    }

    /// Calls `f` for every obstacle in the cells overlapping the square of half-size `reach_m`
    /// around `p` (an obstacle may be visited more than once).
    pub fn for_each_within(&self, p: Vector2<f32>, reach_m: f32, mut f: impl FnMut(u32)) {
        let (c0, r0) = self.cell_of(p.x - reach_m, p.y - reach_m);
        let (c1, r1) = self.cell_of(p.x + reach_m, p.y + reach_m);
        for r in r0..=r1 {
            for c in c0..=c1 {
                let cell = r * self.cols + c;
                for &i in &self.items[self.starts[cell] as usize..self.starts[cell + 1] as usize] {
                    f(i);
                }
            }
        }
    }
}
