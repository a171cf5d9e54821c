//! Unit canopy meshes, scaled per instance in the vertex shader: lumpy spheres (broadleaf,
//! birch, bushes) and tiered cones (conifers), each at two levels of detail.

use bytemuck::{Pod, Zeroable};
use nalgebra::Vector3;
use wgpu::util::DeviceExt;

/// A unit-mesh vertex: position on the unit shape, and its normal.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct UnitVertex {
    pos: [f32; 3],
    normal: [f32; 3],
}

impl UnitVertex {
    /// Vertex buffer layout (locations 0–1).
    pub const LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<UnitVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
    };
}

/// Which unit shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Shape {
    /// A sphere (radius 1).
    Sphere,
    /// Stacked cones from z = −1 to 1, radius 1 at the bottom.
    Cone,
}

/// Where one shape at one level of detail lies in the shared buffers.
#[derive(Debug, Clone)]
pub(crate) struct MeshRange {
    /// Index range.
    pub indices: std::ops::Range<u32>,
    /// Added to every index.
    pub base_vertex: i32,
}

/// All unit meshes in one vertex and one index buffer.
#[derive(Debug)]
pub(crate) struct UnitMeshes {
    /// Vertices.
    pub vertices: wgpu::Buffer,
    /// Indices (u32).
    pub indices: wgpu::Buffer,
    ranges: [[MeshRange; 2]; 2],
}

impl UnitMeshes {
    /// Builds and uploads the meshes.
    pub fn new(device: &wgpu::Device) -> Self {
        let meshes = [
            [sphere(1), sphere(0)],
            [cone(&CONE_TIERS_NEAR, 8), cone(&CONE_TIERS_FAR, 6)],
        ];
        let (mut verts, mut idx) = (Vec::new(), Vec::new());
        let ranges = meshes.map(|lods| {
            lods.map(|(v, i): Mesh| {
                let r = MeshRange {
                    indices: idx.len() as u32..(idx.len() + i.len()) as u32,
                    base_vertex: verts.len() as i32,
                };
                verts.extend(v);
                idx.extend(i);
                r
            })
        });
        let buffer = |label, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        Self {
            vertices: buffer(
                "unit mesh vertices",
                bytemuck::cast_slice(&verts),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: buffer(
                "unit mesh indices",
                bytemuck::cast_slice(&idx),
                wgpu::BufferUsages::INDEX,
            ),
            ranges,
        }
    }

    /// The range of `shape` at level of detail `lod` (0 near, 1 far).
    pub fn range(&self, shape: Shape, lod: usize) -> MeshRange {
        self.ranges[shape as usize][lod].clone()
    }
}

type Mesh = (Vec<UnitVertex>, Vec<u32>);

/// An icosphere: an icosahedron subdivided `levels` times (20 × 4^levels faces), faces
/// counter-clockwise seen from outside.
fn sphere(levels: u32) -> Mesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut pts: Vec<Vector3<f32>> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vector3::new(x, y, z).normalize())
    .collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mids = std::collections::BTreeMap::new();
        let mut mid = |a: u32, b: u32, pts: &mut Vec<Vector3<f32>>| {
            *mids.entry((a.min(b), a.max(b))).or_insert_with(|| {
                pts.push(((pts[a as usize] + pts[b as usize]) * 0.5).normalize());
                pts.len() as u32 - 1
            })
        };
        faces = faces
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (
                    mid(a, b, &mut pts),
                    mid(b, c, &mut pts),
                    mid(c, a, &mut pts),
                );
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    let verts = pts
        .iter()
        .map(|p| UnitVertex {
            pos: (*p).into(),
            normal: (*p).into(),
        })
        .collect();
    (verts, faces.into_iter().flatten().collect())
}

/// Cone tiers of a conifer: (bottom z, top z, bottom radius), in the unit box.
const CONE_TIERS_NEAR: [(f32, f32, f32); 3] =
    [(-1.0, 0.05, 1.0), (-0.42, 0.55, 0.78), (0.12, 1.0, 0.52)];
const CONE_TIERS_FAR: [(f32, f32, f32); 2] = [(-1.0, 0.3, 1.0), (-0.2, 1.0, 0.66)];

/// Stacked closed cones with `sides` sides each.
fn cone(tiers: &[(f32, f32, f32)], sides: u32) -> Mesh {
    let (mut v, mut idx) = (Vec::new(), Vec::new());
    let ring = |k: u32| {
        let a = k as f32 / sides as f32 * std::f32::consts::TAU;
        (a.cos(), a.sin())
    };
    for &(z0, z1, r) in tiers {
        let h = z1 - z0;
        for k in 0..sides {
            let ((c0, s0), (c1, s1)) = (ring(k), ring((k + 1) % sides));
            let side_n = |c: f32, s: f32| Vector3::new(c * h, s * h, r).normalize();
            let base = v.len() as u32;
            let mid = ((k as f32 + 0.5) / sides as f32) * std::f32::consts::TAU;
            v.push(UnitVertex {
                pos: [c0 * r, s0 * r, z0],
                normal: side_n(c0, s0).into(),
            });
            v.push(UnitVertex {
                pos: [c1 * r, s1 * r, z0],
                normal: side_n(c1, s1).into(),
            });
            v.push(UnitVertex {
                pos: [0.0, 0.0, z1],
                normal: side_n(mid.cos(), mid.sin()).into(),
            });
            idx.extend([base, base + 1, base + 2]);
        }
        // Closed underneath, so back faces can be culled.
        let centre = v.len() as u32;
        v.push(UnitVertex {
            pos: [0.0, 0.0, z0],
            normal: [0.0, 0.0, -1.0],
        });
        for k in 0..sides {
            let (c, s) = ring(k);
            v.push(UnitVertex {
                pos: [c * r, s * r, z0],
                normal: [0.0, 0.0, -1.0],
            });
        }
        for k in 0..sides {
            let (a, b) = (centre + 1 + k, centre + 1 + (k + 1) % sides);
            idx.extend([centre, b, a]);
        }
    }
    (v, idx)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Side faces point away from the axis, caps point down.
    fn outward(mesh: &Mesh) -> bool {
        let p = |i: u32| Vector3::from(mesh.0[i as usize].pos);
        mesh.1.chunks(3).all(|t| {
            let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
            let n = (b - a).cross(&(c - a));
            let cap = a.z == b.z && b.z == c.z;
            let centre = (a + b + c) / 3.0;
            if cap {
                n.z < 0.0
            } else {
                n.dot(&Vector3::new(centre.x, centre.y, 0.0)) > 0.0
            }
        })
    }

    #[test]
    fn faces_wind_counter_clockwise_from_outside() {
        for levels in 0..2 {
            let m = sphere(levels);
            let p = |i: u32| Vector3::from(m.0[i as usize].pos);
            assert!(m.1.chunks(3).all(|t| {
                let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
                (b - a).cross(&(c - a)).dot(&(a + b + c)) > 0.0
            }));
            assert_eq!(m.1.len() / 3, 20 * 4usize.pow(levels));
        }
        assert!(outward(&cone(&CONE_TIERS_NEAR, 8)));
    }
}
