//! The sun's view for the shadow map: an orthographic box along the sun direction around
//! everything that casts a shadow, drawn once per world.

use nalgebra::{Matrix4, Vector3};

use super::frustum::Frustum;
use super::uniforms::ShadowLookup;
use super::view::View;
use crate::world::World;

/// Casters this far outside the map bounds still cast shadows in, m.
const MARGIN_M: f32 = 20.0;

/// The sun's view of `world` on a map of `texels` per side, and how to read the map back.
pub(crate) fn sun_view(world: &World, texels: u32) -> (View, ShadowLookup) {
    let s = world.appearance.lighting.sun_dir.normalize();
    let (lo, hi) = world.bounds;
    let top = world
        .vegetation
        .trees
        .iter()
        .map(|t| t.canopy_centre.z + t.canopy_radius_v_m)
        .fold(5.0f32, f32::max)
        + 1.0;
    let forward = -s;
    let up = if s.z.abs() < 0.99 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let right = forward.cross(&up).normalize();
    let up = right.cross(&forward);
    let mut min = Vector3::repeat(f32::INFINITY);
    let mut max = Vector3::repeat(f32::NEG_INFINITY);
    for i in 0..8 {
        let corner = Vector3::new(
            if i & 1 == 0 {
                lo.x - MARGIN_M
            } else {
                hi.x + MARGIN_M
            },
            if i & 2 == 0 {
                lo.y - MARGIN_M
            } else {
                hi.y + MARGIN_M
            },
            if i & 4 == 0 { -5.0 } else { top },
        );
        let q = Vector3::new(right.dot(&corner), up.dot(&corner), forward.dot(&corner));
        min = min.inf(&q);
        max = max.sup(&q);
    }
    let half = (max - min) * 0.5;
    let mid = (max + min) * 0.5;
    let depth = max.z - min.z;
    #[rustfmt::skip]
    let clip_from_world = Matrix4::new(
        right.x / half.x, right.y / half.x, right.z / half.x, -mid.x / half.x,
        up.x / half.y, up.y / half.y, up.z / half.y, -mid.y / half.y,
        forward.x / depth, forward.y / depth, forward.z / depth, -min.z / depth,
        0.0, 0.0, 0.0, 1.0,
    );
    let texel_m = 2.0 * half.x.max(half.y) / texels as f32;
    let view = View {
        world_from_clip: clip_from_world
            .try_inverse()
            .unwrap_or_else(Matrix4::identity),
        clip_from_world,
        eye: s,
        ortho: true,
        pixel_per_distance: 0.0,
        pixel_m: texel_m,
        far_m: f32::INFINITY,
        lod_scale: 1.0,
        frustum: Frustum::of(&clip_from_world),
        sky_floor: -1.0,
    };
    let lookup = ShadowLookup {
        clip_from_world,
        depth_bias: 0.05 / depth,
        normal_offset_m: 0.1 + texel_m,
    };
    (view, lookup)
}
