//! `Globals`: the per-view uniform block every shader reads (`struct Globals` in
//! `shaders/common.wgsl`; the two layouts must match field for field).

use bytemuck::{Pod, Zeroable};
use nalgebra::Matrix4;

use super::view::View;
use crate::world::{Appearance, Rgb};

/// Bytes between two views' uniform blocks (a multiple of every adapter's offset alignment).
pub(crate) const GLOBALS_STRIDE: u64 = 512;

/// The uniform block.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub(crate) struct Globals {
    clip_from_world: [[f32; 4]; 4],
    world_from_clip: [[f32; 4]; 4],
    light_clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    pixel: [f32; 4],
    sun_dir: [f32; 4],
    sun_colour: [f32; 4],
    ambient: [f32; 4],
    sky_zenith: [f32; 4],
    sky_horizon: [f32; 4],
    shadow: [f32; 4],
    lightmap: [f32; 4],
    palette: [[f32; 4]; 8],
}

/// How the shadow map is read: its transform, and depth bias in its depth units.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ShadowLookup {
    /// World to the shadow map's clip space.
    pub clip_from_world: Matrix4<f32>,
    /// Subtracted from a point's depth before the comparison.
    pub depth_bias: f32,
    /// Points are pushed this far along their normal before the lookup, m.
    pub normal_offset_m: f32,
}

fn rgb4(c: Rgb, w: f32) -> [f32; 4] {
    [c[0], c[1], c[2], w]
}

impl Globals {
    /// The block for `view` of a world with `look`; `shadow` is `None` while the shadow map
    /// itself is drawn, `lightmap` (see `Lightmap::lookup`) while the lightmap is baked.
    pub fn new(
        view: &View,
        look: &Appearance,
        shadow: Option<&ShadowLookup>,
        lightmap: Option<[f32; 4]>,
    ) -> Self {
        let l = &look.lighting;
        let p = &look.palette;
        let far = view.far_m.min(1e7);
        let fog = if view.ortho { 0.0 } else { l.fog_density };
        let (light, shadow_v) = match shadow {
            Some(s) => (
                s.clip_from_world,
                [1.0, s.depth_bias, s.normal_offset_m, 0.0],
            ),
            None => (Matrix4::identity(), [0.0; 4]),
        };
        Self {
            clip_from_world: view.clip_from_world.into(),
            world_from_clip: view.world_from_clip.into(),
            light_clip_from_world: light.into(),
            eye: [
                view.eye.x,
                view.eye.y,
                view.eye.z,
                if view.ortho { 1.0 } else { 0.0 },
            ],
            pixel: [view.pixel_per_distance, view.pixel_m, far * 0.6, far],
            sun_dir: [l.sun_dir.x, l.sun_dir.y, l.sun_dir.z, fog],
            sun_colour: rgb4(l.sun_colour, l.exposure),
            ambient: rgb4(l.ambient, 0.0),
            sky_zenith: rgb4(l.sky_zenith, 0.0),
            sky_horizon: rgb4(l.sky_horizon, view.sky_floor),
            shadow: shadow_v,
            lightmap: lightmap.unwrap_or([0.0; 4]),
            palette: [
                rgb4(p.ground, 0.0),
                rgb4(p.bank, 0.0),
                rgb4(p.water, 0.0),
                rgb4(p.broadleaf, 0.0),
                rgb4(p.conifer, 0.0),
                rgb4(p.birch, 0.0),
                rgb4(p.bark, 0.0),
                rgb4(p.bush, 0.0),
            ],
        }
    }
}

/// Palette slots, as the shaders index `Globals::palette`.
pub(crate) mod slot {
    /// Broadleaf foliage.
    pub const BROADLEAF: f32 = 3.0;
    /// Conifer needles.
    pub const CONIFER: f32 = 4.0;
    /// Birch foliage.
    pub const BIRCH: f32 = 5.0;
    /// Bushes.
    pub const BUSH: f32 = 7.0;
}
