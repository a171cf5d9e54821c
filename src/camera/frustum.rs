//! `Frustum`: the six clip planes of a view, for culling on the CPU.

use nalgebra::{Matrix4, Vector3, Vector4};

/// Six inward-facing planes `n·p + d ≥ 0`, normalised.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frustum {
    planes: [Vector4<f32>; 6],
}

impl Frustum {
    /// The planes of a wgpu clip-space transform (−w ≤ x, y ≤ w; 0 ≤ z ≤ w).
    pub fn of(clip_from_world: &Matrix4<f32>) -> Self {
        let r = |i: usize| clip_from_world.row(i).transpose();
        let raw = [
            r(3) + r(0),
            r(3) - r(0),
            r(3) + r(1),
            r(3) - r(1),
            r(2),
            r(3) - r(2),
        ];
        Self {
            planes: raw.map(|p| p / p.xyz().norm().max(1e-12)),
        }
    }

    /// Whether the axis-aligned box `lo`–`hi` may be visible.
    pub fn sees_box(&self, lo: &Vector3<f32>, hi: &Vector3<f32>) -> bool {
        self.planes.iter().all(|p| {
            let far_corner = Vector3::new(
                if p.x >= 0.0 { hi.x } else { lo.x },
                if p.y >= 0.0 { hi.y } else { lo.y },
                if p.z >= 0.0 { hi.z } else { lo.z },
            );
            p.xyz().dot(&far_corner) + p.w >= 0.0
        })
    }

    /// Whether the sphere at `centre` of `radius` may be visible.
    pub fn sees_sphere(&self, centre: &Vector3<f32>, radius: f32) -> bool {
        self.planes
            .iter()
            .all(|p| p.xyz().dot(centre) + p.w >= -radius)
    }
}
