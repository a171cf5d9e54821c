//! Vegetation as instances: every canopy and bush is a scaled unit mesh (near), a low-poly mesh
//! (middle distance) or a camera-facing impostor (far); trunks and branches are camera-facing
//! ribbons at least a pixel wide. Each view culls and picks levels of detail on the CPU.

use std::ops::Range;

use bytemuck::{Pod, Zeroable};
use nalgebra::Vector3;

use super::uniforms::slot;
use super::unit_mesh::Shape;
use super::view::View;
use crate::seed::unit_from_bits;
use crate::world::{Species, World};

/// A canopy or bush instance (`a`: centre and horizontal radius; `b`: vertical radius,
/// rotation about z, lump seed, palette slot + tint; `c`: for impostors, the trunk below the
/// centre — its length and radius, and 1 for birch bark — all 0 for bushes).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct CanopyInstance {
    a: [f32; 4],
    b: [f32; 4],
    c: [f32; 4],
}

impl CanopyInstance {
    /// Per-instance layout, attributes at `first`, `first + 1`, `first + 2`.
    pub const fn layout(
        attributes: &'static [wgpu::VertexAttribute; 3],
    ) -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<CanopyInstance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes,
        }
    }
}

/// A ribbon instance (`a`: start and radius; `b`: end and material: 0 bark, 1 birch bark,
/// 2 branch).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct RibbonInstance {
    a: [f32; 4],
    b: [f32; 4],
}

impl RibbonInstance {
    /// Per-instance layout, attributes at 0 and 1.
    pub const LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<RibbonInstance>() as u64,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4],
    };
}

/// One canopy with what culling and level of detail need.
#[derive(Debug, Clone)]
struct Canopy {
    instance: CanopyInstance,
    shape: Shape,
    centre: Vector3<f32>,
    radius: f32,
    /// Beyond this distance (from its surface) the low-poly mesh is used, m.
    near_m: f32,
    /// Beyond this distance the impostor is used, m.
    mid_m: f32,
    /// The tree's trunk (index into `Vegetation::trunks`), drawn as a ribbon unless the
    /// canopy is an impostor (which draws its trunk itself); `None` for bushes.
    trunk: Option<usize>,
}

/// One ribbon with its bounding sphere.
#[derive(Debug, Clone)]
struct Ribbon {
    instance: RibbonInstance,
    centre: Vector3<f32>,
    radius: f32,
}

/// Instance ranges of one view's vegetation in the frame's instance arrays.
#[derive(Debug, Clone, Default)]
pub(crate) struct Selection {
    /// Sphere meshes, near and middle level.
    pub sphere: [Range<u32>; 2],
    /// Cone meshes, near and middle level.
    pub cone: [Range<u32>; 2],
    /// Impostors.
    pub impostor: Range<u32>,
    /// Trunk ribbons.
    pub trunks: Range<u32>,
    /// Branch ribbons.
    pub branches: Range<u32>,
}

/// All vegetation of a world as instances.
#[derive(Debug, Clone)]
pub(crate) struct Vegetation {
    canopies: Vec<Canopy>,
    trunks: Vec<Ribbon>,
    branches: Vec<Ribbon>,
}

/// A deterministic number in [0, 1) from an index and a salt.
fn unit_hash(i: usize, salt: u32) -> f32 {
    unit_from_bits((i as u32).wrapping_mul(0x9e37_79b9) ^ salt.wrapping_mul(0x85eb_ca6b))
}

fn ribbon(a: Vector3<f32>, b: Vector3<f32>, radius: f32, material: f32) -> Ribbon {
    Ribbon {
        instance: RibbonInstance {
            a: [a.x, a.y, a.z, radius],
            b: [b.x, b.y, b.z, material],
        },
        centre: (a + b) * 0.5,
        radius: (b - a).norm() * 0.5 + radius,
    }
}

impl Vegetation {
    /// The instances of `world`'s trees, bushes and branches.
    pub fn new(world: &World) -> Self {
        let v = &world.vegetation;
        let tau = std::f32::consts::TAU;
        let mut canopies = Vec::with_capacity(v.trees.len() + v.bushes.len());
        for (i, t) in v.trees.iter().enumerate() {
            let (slot, shape) = match t.species {
                Species::Broadleaf => (slot::BROADLEAF, Shape::Sphere),
                Species::Conifer => (slot::CONIFER, Shape::Cone),
                Species::Birch => (slot::BIRCH, Shape::Sphere),
            };
            let (rh, rv) = (t.canopy_radius_h_m, t.canopy_radius_v_m);
            let birch = if t.species == Species::Birch {
                1.0
            } else {
                0.0
            };
            canopies.push(Canopy {
                instance: CanopyInstance {
                    a: [t.canopy_centre.x, t.canopy_centre.y, t.canopy_centre.z, rh],
                    b: [
                        rv,
                        unit_hash(i, 1) * tau,
                        unit_hash(i, 2) * tau,
                        slot + 0.5 + 0.45 * t.tint.clamp(-1.0, 1.0),
                    ],
                    c: [t.canopy_centre.z - t.base.z, t.trunk_radius_m, birch, 0.0],
                },
                shape,
                centre: t.canopy_centre,
                radius: rh.max(rv) * 1.2,
                near_m: 12.0,
                mid_m: 24.0,
                trunk: Some(i),
            });
        }
        for (i, b) in v.bushes.iter().enumerate() {
            canopies.push(Canopy {
                instance: CanopyInstance {
                    a: [b.centre.x, b.centre.y, b.centre.z, b.radius_h_m],
                    b: [
                        b.radius_v_m,
                        unit_hash(i, 3) * tau,
                        unit_hash(i, 4) * tau,
                        slot::BUSH + 0.5 + 0.45 * (unit_hash(i, 5) * 2.0 - 1.0),
                    ],
                    c: [0.0; 4],
                },
                shape: Shape::Sphere,
                centre: b.centre,
                radius: b.radius_h_m.max(b.radius_v_m) * 1.2,
                near_m: 6.0,
                mid_m: 14.0,
                trunk: None,
            });
        }
        let trunks = v
            .trees
            .iter()
            .map(|t| {
                let material = if t.species == Species::Birch {
                    1.0
                } else {
                    0.0
                };
                ribbon(t.base, t.canopy_centre, t.trunk_radius_m, material)
            })
            .collect();
        let branches = v
            .branches
            .iter()
            .map(|b| ribbon(b.start, b.end, b.radius_m, 2.0))
            .collect();
        Self {
            canopies,
            trunks,
            branches,
        }
    }

    /// Culls for `view`, picks levels of detail, and appends the instances to draw; orthographic
    /// views get the middle level everywhere and no impostors.
    pub fn select(
        &self,
        view: &View,
        canopies: &mut Vec<CanopyInstance>,
        ribbons: &mut Vec<RibbonInstance>,
    ) -> Selection {
        // Level per visible canopy: 0 near mesh, 1 middle mesh, 2 impostor.
        let visible: Vec<(u8, &Canopy)> = self
            .canopies
            .iter()
            .filter(|c| {
                view.frustum.sees_sphere(&c.centre, c.radius)
                    && view.distance_to(&c.centre) - c.radius < view.far_m
            })
            .map(|c| {
                let d = (view.distance_to(&c.centre) - c.radius) / view.lod_scale;
                let lod = if view.ortho {
                    1
                } else if d < c.near_m {
                    0
                } else if d < c.mid_m {
                    1
                } else {
                    2
                };
                (lod, c)
            })
            .collect();
        let mut take = |lod: u8, shape: Option<Shape>| {
            let start = canopies.len() as u32;
            canopies.extend(
                visible
                    .iter()
                    .filter(|(l, c)| *l == lod && shape.is_none_or(|s| c.shape == s))
                    .map(|(_, c)| c.instance),
            );
            start..canopies.len() as u32
        };
        let sphere = [take(0, Some(Shape::Sphere)), take(1, Some(Shape::Sphere))];
        let cone = [take(0, Some(Shape::Cone)), take(1, Some(Shape::Cone))];
        let impostor = take(2, None);
        let seen = |r: &Ribbon| {
            view.frustum.sees_sphere(&r.centre, r.radius)
                && view.distance_to(&r.centre) - r.radius < view.far_m
        };
        let start = ribbons.len() as u32;
        ribbons.extend(
            visible
                .iter()
                .filter(|(lod, _)| *lod < 2)
                .filter_map(|(_, c)| c.trunk.map(|t| &self.trunks[t]))
                .filter(|r| seen(r))
                .map(|r| r.instance),
        );
        let trunks = start..ribbons.len() as u32;
        ribbons.extend(self.branches.iter().filter(|r| seen(r)).map(|r| r.instance));
        let branches = trunks.end..ribbons.len() as u32;
        Selection {
            sphere,
            cone,
            impostor,
            trunks,
            branches,
        }
    }
}
