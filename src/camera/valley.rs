//! The valley mesh: terrain and water as ribbons that follow the river's centerline, cut into
//! chunks of 8 m along it and groups of four chunks. A chunk has levels of detail that keep
//! every 1st, 2nd, 4th or 8th row, a group every 16th or 32nd; columns never change, so
//! neighbours at different levels meet without cracks.
//!
//! Each terrain row runs out from the shore on both sides until it reaches ground that is
//! nearer another part of the river (the inside of a bend, or the next loop), plus a little
//! overlap; there the remaining columns collapse. Heights come from `World`, so overlapping
//! ribbons agree.

use std::ops::Range;

use bytemuck::{Pod, Zeroable};
use nalgebra::{Vector2, Vector3};

use crate::world::{World, smoothstep};

/// Distance between ribbon rows at the finest level, m.
const ROW_STEP_M: f32 = 1.0;
/// Rows per chunk (at the finest level).
const CHUNK_ROWS: usize = 8;
/// Chunks per group.
const GROUP_CHUNKS: usize = 4;
/// Levels of detail of a chunk (rows every 1, 2, 4, 8 m).
pub(crate) const CHUNK_LODS: usize = 4;
/// Levels of detail of a group (rows every 16, 32 m), after the chunks' levels.
pub(crate) const GROUP_LODS: usize = 2;
/// How far the ribbons continue straight past the river's generated ends, m.
const EXTEND_M: f32 = 100.0;
/// Terrain columns per side.
const COLUMNS: usize = 12;
/// Quad-column ranges of the inner (bank), middle and outer bands of a side. Each band also
/// covers the last column of the band inside it: where neighbouring bands are drawn at
/// different levels of detail, the overlap hides the cracks along their shared column.
const BANDS: [Range<usize>; 3] = [0..4, 3..7, 6..11];
/// The water is flat and its edges lie under the banks, so it needs no rows closer than every
/// 8 m (level 3): on the tightest bends (20 m radius) such a chord cuts the edge by < 0.4 m of
/// the 1.5 m it reaches under the bank. Each row it leaves out is a row of 4×4 blocks that
/// lavapipe does not shade twice.
const WATER_FINEST: usize = 3;
/// How far the water surface reaches under the banks, m.
const WATER_OVERLAP_M: f32 = 1.5;
/// A terrain row may run this far into ground that is nearer another part of the river, m.
const RIBBON_OVERLAP_M: f32 = 4.0;

/// A terrain vertex.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct TerrainVertex {
    pos: [f32; 3],
    normal: [f32; 3],
    /// 1 on the bank beside the water, 0 on the forest floor.
    bank: f32,
    /// Distance beyond the shore, m (negative under the water).
    beyond: f32,
    /// How much tree canopy is overhead (0 open sky, about 1 under a crown).
    cover: f32,
}

impl TerrainVertex {
    /// Vertex buffer layout (locations 0–2).
    pub const LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<TerrainVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Float32, 3 => Float32, 4 => Float32
        ],
    };
    /// Position only, for the shadow pass.
    pub const POSITION_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<TerrainVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3],
    };
}

/// A water-surface vertex (the surface is at z = 0).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct WaterVertex {
    xy: [f32; 2],
    /// Signed distance from the centerline, m (left positive).
    lateral: f32,
    /// Half the water width here, m.
    half: f32,
    /// Unit vector to the river's left.
    left: [f32; 2],
}

impl WaterVertex {
    /// Vertex buffer layout (locations 0–3).
    pub const LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<WaterVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32, 2 => Float32, 3 => Float32x2],
    };
}

/// One cullable piece of a ribbon: its bounds and its index range at each level of detail.
#[derive(Debug, Clone)]
pub(crate) struct Piece {
    /// Bounds, lower corner, m.
    pub lo: Vector3<f32>,
    /// Bounds, upper corner, m.
    pub hi: Vector3<f32>,
    /// Index ranges, finest level first.
    pub lods: Vec<Range<u32>>,
}

/// Four chunks along one strip of a ribbon: the group itself at its coarse levels, and its
/// chunks at theirs.
#[derive(Debug, Clone)]
pub(crate) struct Group {
    /// The whole group (`GROUP_LODS` levels).
    pub whole: Piece,
    /// Its chunks (`CHUNK_LODS` levels each).
    pub chunks: Vec<Piece>,
    /// The finest level it is drawn at (its strip's).
    pub finest: usize,
}

/// A ribbon's vertices, indices and groups, ready to upload.
#[derive(Debug, Clone)]
pub(crate) struct Ribbon<V> {
    /// Vertices, row by row.
    pub vertices: Vec<V>,
    /// Indices, grouped by level of detail, then strip, then chunk or group.
    pub indices: Vec<u32>,
    /// The groups, strip by strip.
    pub groups: Vec<Group>,
}

/// The terrain and water ribbons of a world.
#[derive(Debug, Clone)]
pub(crate) struct Valley {
    /// Terrain.
    pub terrain: Ribbon<TerrainVertex>,
    /// Water surface.
    pub water: Ribbon<WaterVertex>,
}

/// A ribbon row's frame.
struct Row {
    centre: Vector2<f32>,
    left: Vector2<f32>,
    half: f32,
    /// Arc length, clamped to the generated river.
    s_m: f32,
}

fn row(world: &World, s_m: f32) -> Row {
    let r = &world.river;
    let (lo, hi) = (r.s_at_index(0), r.s_at_index(r.points.len() - 1));
    let s = s_m.clamp(lo, hi);
    let h = r.heading_at(s);
    let dir = Vector2::new(h.cos(), h.sin());
    Row {
        centre: r.point_at(s) + dir * (s_m - s),
        left: Vector2::new(-h.sin(), h.cos()),
        half: r.width_at(s) * 0.5,
        s_m: s,
    }
}

impl Valley {
    /// Builds the ribbons of `world`.
    pub fn new(world: &World) -> Self {
        let r = &world.river;
        let s_begin = r.s_at_index(0) - EXTEND_M;
        let span = r.s_at_index(r.points.len() - 1) + EXTEND_M - s_begin;
        let group_m = ROW_STEP_M * (CHUNK_ROWS * GROUP_CHUNKS) as f32;
        let chunks = (span / group_m).ceil() as usize * GROUP_CHUNKS;
        let rows: Vec<Row> = (0..=chunks * CHUNK_ROWS)
            .map(|i| row(world, s_begin + i as f32 * ROW_STEP_M))
            .collect();
        Self {
            terrain: terrain(world, &rows, chunks),
            water: water(&rows, chunks),
        }
    }
}

/// Offsets of the terrain columns beyond the shore, m (negative: under the water).
fn column_offsets(bank_width_m: f32) -> [f32; COLUMNS] {
    let b = bank_width_m;
    [
        -WATER_OVERLAP_M,
        0.0,
        0.3 * b,
        0.7 * b,
        b,
        b + 3.0,
        b + 9.0,
        b + 18.0,
        b + 32.0,
        b + 55.0,
        b + 85.0,
        b + 115.0,
    ]
}

fn terrain(world: &World, rows: &[Row], chunks: usize) -> Ribbon<TerrainVertex> {
    let river = &world.river;
    let bank_w = world.params.terrain.bank_width_m;
    let offsets = column_offsets(bank_w);
    let owned = |xy: Vector2<f32>, s_m: f32| (river.project(xy).s_m - s_m).abs() < 4.0;
    let height = |xy: Vector2<f32>| world.ground_height_at(xy);
    let canopy = Cover::new(world);
    let mut vertices = Vec::with_capacity(rows.len() * 2 * COLUMNS);
    for row in rows {
        for side in [1.0f32, -1.0] {
            let at = |d: f32| row.centre + row.left * side * (row.half + d);
            let mut d_end = f32::INFINITY;
            for (j, &d) in offsets.iter().enumerate() {
                if j > 1 && d_end.is_infinite() && !owned(at(d), row.s_m) {
                    // Bisect for where the ground starts to belong to another stretch.
                    let (mut lo, mut hi) = (offsets[j - 1], d);
                    for _ in 0..6 {
                        let mid = 0.5 * (lo + hi);
                        if owned(at(mid), row.s_m) {
                            lo = mid
                        } else {
                            hi = mid
                        }
                    }
                    d_end = (lo + RIBBON_OVERLAP_M).min(d);
                }
                let xy = at(d.min(d_end));
                let c = river.project(xy);
                let z = world.ground_height(xy, &c);
                let e = 0.5;
                let dx = height(xy + Vector2::new(e, 0.0)) - height(xy - Vector2::new(e, 0.0));
                let dy = height(xy + Vector2::new(0.0, e)) - height(xy - Vector2::new(0.0, e));
                let normal = Vector3::new(-dx, -dy, 2.0 * e).normalize();
                let beyond = c.lateral_m.abs() - river.width_at(c.s_m) * 0.5;
                vertices.push(TerrainVertex {
                    pos: [xy.x, xy.y, z],
                    normal: normal.into(),
                    bank: 1.0 - smoothstep(bank_w, bank_w + 2.5, beyond),
                    beyond,
                    cover: canopy.at(xy),
                });
            }
        }
    }
    let strips: Vec<Strip> = (0..2)
        .flat_map(|side| {
            BANDS.iter().map(move |b| Strip {
                quads: b.clone().map(|j| side * COLUMNS + j).collect(),
                finest: 0,
            })
        })
        .collect();
    let positions: Vec<Vector3<f32>> = vertices.iter().map(|v| Vector3::from(v.pos)).collect();
    let (indices, groups) = grid(&positions, 2 * COLUMNS, chunks, &strips);
    Ribbon {
        vertices,
        indices,
        groups,
    }
}

fn water(rows: &[Row], chunks: usize) -> Ribbon<WaterVertex> {
    let vertices: Vec<WaterVertex> = rows
        .iter()
        .flat_map(|row| {
            [1.0f32, -1.0].map(|side| {
                let lateral = side * (row.half + WATER_OVERLAP_M);
                let xy = row.centre + row.left * lateral;
                WaterVertex {
                    xy: xy.into(),
                    lateral,
                    half: row.half,
                    left: row.left.into(),
                }
            })
        })
        .collect();
    let positions: Vec<Vector3<f32>> = vertices
        .iter()
        .map(|v| Vector3::new(v.xy[0], v.xy[1], 0.0))
        .collect();
    let strip = Strip {
        quads: vec![0],
        finest: WATER_FINEST,
    };
    let (indices, groups) = grid(&positions, 2, chunks, &[strip]);
    Ribbon {
        vertices,
        indices,
        groups,
    }
}

/// Quad columns drawn together (quad `j` joins vertex columns `j` and `j + 1`), and the finest
/// level of detail they are drawn at.
struct Strip {
    quads: Vec<usize>,
    finest: usize,
}

/// Indices and groups of a grid of rows of `width` vertices, for `strips`.
fn grid(
    pos: &[Vector3<f32>],
    width: usize,
    chunks: usize,
    strips: &[Strip],
) -> (Vec<u32>, Vec<Group>) {
    let index = |r: usize, j: usize| (r * width + j) as u32;
    // Counter-clockwise seen from above, so that the camera can cull the terrain's back faces:
    // slopes turned away from it, hidden behind the ground in front, except where the ribbons
    // of two stretches overlap and one's back pokes through the other's front as a stripe.
    let facing_up = |[a, b, c]: [u32; 3]| {
        let [p, q, r] = [a, b, c].map(|i| pos[i as usize].xy());
        if (q - p).perp(&(r - p)) >= 0.0 {
            [a, b, c]
        } else {
            [a, c, b]
        }
    };
    // Quads of `strip` over rows `first..first + rows`, every `step` rows.
    let quads = |strip: &[usize], first: usize, rows: usize, step: usize| {
        let mut out = Vec::new();
        for r in (first..first + rows).step_by(step) {
            for &j in strip {
                let (a, b) = (index(r, j), index(r, j + 1));
                let (c, d) = (index(r + step, j), index(r + step, j + 1));
                // Columns that collapsed at both rows leave nothing to draw.
                if pos[a as usize] != pos[b as usize] || pos[c as usize] != pos[d as usize] {
                    out.extend(facing_up([a, b, d]));
                    out.extend(facing_up([a, d, c]));
                }
            }
        }
        out
    };
    let bounds_of = |strip: &[usize], first: usize, rows: usize| {
        bounds((first..=first + rows).flat_map(|r| {
            strip
                .iter()
                .flat_map(move |&j| [pos[index(r, j) as usize], pos[index(r, j + 1) as usize]])
        }))
    };
    let mut indices = Vec::new();
    let groups_per_strip = chunks / GROUP_CHUNKS;
    let group_rows = CHUNK_ROWS * GROUP_CHUNKS;
    let mut chunk_lods = vec![Vec::new(); strips.len() * chunks];
    for lod in 0..CHUNK_LODS {
        for (k, strip) in strips.iter().enumerate() {
            for c in 0..chunks {
                let start = indices.len() as u32;
                indices.extend(quads(&strip.quads, c * CHUNK_ROWS, CHUNK_ROWS, 1 << lod));
                chunk_lods[k * chunks + c].push(start..indices.len() as u32);
            }
        }
    }
    let mut group_lods = vec![Vec::new(); strips.len() * groups_per_strip];
    for lod in 0..GROUP_LODS {
        for (k, strip) in strips.iter().enumerate() {
            for grp in 0..groups_per_strip {
                let start = indices.len() as u32;
                let step = 1 << (CHUNK_LODS + lod);
                indices.extend(quads(&strip.quads, grp * group_rows, group_rows, step));
                group_lods[k * groups_per_strip + grp].push(start..indices.len() as u32);
            }
        }
    }
    let mut chunk_lods = chunk_lods.into_iter();
    let mut groups = Vec::with_capacity(group_lods.len());
    for (k, strip) in strips.iter().enumerate() {
        for grp in 0..groups_per_strip {
            let chunks = (0..GROUP_CHUNKS)
                .map(|i| {
                    let (lo, hi) = bounds_of(
                        &strip.quads,
                        (grp * GROUP_CHUNKS + i) * CHUNK_ROWS,
                        CHUNK_ROWS,
                    );
                    let lods = chunk_lods.next().unwrap_or_default();
                    Piece { lo, hi, lods }
                })
                .collect();
            let (lo, hi) = bounds_of(&strip.quads, grp * group_rows, group_rows);
            let lods = group_lods[k * groups_per_strip + grp].clone();
            groups.push(Group {
                whole: Piece { lo, hi, lods },
                chunks,
                finest: strip.finest,
            });
        }
    }
    (indices, groups)
}

/// Crowns (centre, radius) in each grid cell.
type CrownCells = std::collections::BTreeMap<(i32, i32), Vec<(Vector2<f32>, f32)>>;

/// Tree crowns bucketed on a grid, for how much canopy is over a ground point.
struct Cover {
    cell_m: f32,
    cells: CrownCells,
}

impl Cover {
    fn new(world: &World) -> Self {
        let cell_m = 8.0;
        let mut cells: std::collections::BTreeMap<_, Vec<_>> = Default::default();
        for t in &world.vegetation.trees {
            let c = t.canopy_centre.xy();
            let key = ((c.x / cell_m).floor() as i32, (c.y / cell_m).floor() as i32);
            cells.entry(key).or_default().push((c, t.canopy_radius_h_m));
        }
        Self { cell_m, cells }
    }

    /// Summed crown footprints over `xy` (Gaussian, a little wider than the crown).
    fn at(&self, xy: Vector2<f32>) -> f32 {
        let (cx, cy) = (
            (xy.x / self.cell_m).floor() as i32,
            (xy.y / self.cell_m).floor() as i32,
        );
        let mut sum = 0.0;
        for key in (cx - 1..=cx + 1).flat_map(|x| (cy - 1..=cy + 1).map(move |y| (x, y))) {
            for (c, r) in self.cells.get(&key).into_iter().flatten() {
                sum += (-(xy - c).norm_squared() / (1.7 * r * r)).exp();
            }
        }
        sum.min(1.5)
    }
}

fn bounds(points: impl Iterator<Item = Vector3<f32>>) -> (Vector3<f32>, Vector3<f32>) {
    points.fold(
        (
            Vector3::repeat(f32::INFINITY),
            Vector3::repeat(f32::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(&p), hi.sup(&p)),
    )
}
