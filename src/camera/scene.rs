//! `Scene`: one world's static GPU data — the valley ribbons, the vegetation instances, the
//! shadow map and the lightmap (both drawn once, by the camera, when the scene is built).

use std::hash::{Hash, Hasher};
use std::ops::Range;

use bytemuck::Pod;
use wgpu::util::DeviceExt;

use super::lightmap::Lightmap;
use super::noise::NoiseTexture;
use super::pipelines::{DEPTH_FORMAT, Pipelines};
use super::shadow::sun_view;
use super::uniforms::{GLOBALS_STRIDE, Globals, ShadowLookup};
use super::valley::{CHUNK_LODS, Group, Piece, Ribbon, Valley};
use super::vegetation::Vegetation;
use super::view::View;
use crate::world::World;

/// Distances (from the eye to a piece's bounds) beyond which ribbons drop to the next level
/// of detail (rows every 1, 2, 4, 8, 16, 32 m), m at the reference focal length.
const RIBBON_LOD_M: [f32; 5] = [5.0, 10.0, 20.0, 40.0, 80.0];

/// A ribbon uploaded to the GPU.
#[derive(Debug)]
pub(crate) struct GpuRibbon {
    /// Vertices.
    pub vertices: wgpu::Buffer,
    /// Indices (u32).
    pub indices: wgpu::Buffer,
    groups: Vec<Group>,
}

impl GpuRibbon {
    fn new<V: Pod>(device: &wgpu::Device, label: &str, ribbon: &Ribbon<V>) -> Self {
        let upload = |contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        Self {
            vertices: upload(
                bytemuck::cast_slice(&ribbon.vertices),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: upload(
                bytemuck::cast_slice(&ribbon.indices),
                wgpu::BufferUsages::INDEX,
            ),
            groups: ribbon.groups.clone(),
        }
    }

    /// The index ranges to draw for `view`: culled, each piece at the level its distance asks
    /// for (or at `lod` everywhere) but never finer than its strip allows, neighbouring ranges
    /// merged.
    pub fn select(&self, view: &View, lod: Option<usize>) -> Vec<Range<u32>> {
        let mut out: Vec<Range<u32>> = Vec::new();
        let mut push = |r: &Range<u32>| {
            if r.is_empty() {
                return;
            }
            match out.last_mut() {
                Some(last) if last.end == r.start => last.end = r.end,
                _ => out.push(r.clone()),
            }
        };
        let visible = |p: &Piece| {
            view.frustum.sees_box(&p.lo, &p.hi) && view.distance_to_box(&p.lo, &p.hi) <= view.far_m
        };
        let level = |p: &Piece, finest: usize| {
            lod.unwrap_or_else(|| {
                let d = view.distance_to_box(&p.lo, &p.hi) / view.lod_scale;
                RIBBON_LOD_M.iter().take_while(|&&limit| d >= limit).count()
            })
            .max(finest)
        };
        for g in &self.groups {
            if !visible(&g.whole) {
                continue;
            }
            let l = level(&g.whole, g.finest);
            if l >= CHUNK_LODS {
                push(&g.whole.lods[l - CHUNK_LODS]);
                continue;
            }
            for c in g.chunks.iter().filter(|c| visible(c)) {
                push(&c.lods[level(c, g.finest).min(CHUNK_LODS - 1)]);
            }
        }
        out
    }
}

/// One world, ready to draw.
#[derive(Debug)]
pub(crate) struct Scene {
    /// Identifies the world it was built from (see `world_key`).
    pub key: u64,
    /// Terrain ribbon.
    pub terrain: GpuRibbon,
    /// Water ribbon.
    pub water: GpuRibbon,
    /// Vegetation instances.
    pub vegetation: Vegetation,
    /// The sun's view, for drawing the shadow map.
    pub sun: View,
    /// How views read the shadow map.
    pub lookup: ShadowLookup,
    /// The shadow map (drawn by the camera after building).
    pub shadow_view: wgpu::TextureView,
    /// The lightmap (baked by the camera after the shadow map).
    pub lightmap: Lightmap,
    /// Views' bind group: the camera's globals, this scene's shadow map and lightmap.
    pub bind_group: wgpu::BindGroup,
    /// The same with a placeholder for the lightmap, for baking it.
    pub bake_bind_group: wgpu::BindGroup,
}

impl Scene {
    /// Builds the scene of `world`; `globals` is the camera's uniform buffer.
    pub fn new(
        device: &wgpu::Device,
        pipelines: &Pipelines,
        globals: &wgpu::Buffer,
        noise: &NoiseTexture,
        placeholder: &wgpu::TextureView,
        world: &World,
        shadow_texels: u32,
    ) -> Self {
        let valley = Valley::new(world);
        let (lo, hi) = valley.terrain.groups.iter().map(|g| &g.whole).fold(
            (
                nalgebra::Vector2::repeat(f32::INFINITY),
                nalgebra::Vector2::repeat(f32::NEG_INFINITY),
            ),
            |(lo, hi), p| (lo.inf(&p.lo.xy()), hi.sup(&p.hi.xy())),
        );
        let lightmap = Lightmap::new(device, lo, hi);
        let (sun, lookup) = sun_view(world, shadow_texels);
        let shadow = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadow map"),
            size: wgpu::Extent3d {
                width: shadow_texels,
                height: shadow_texels,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let shadow_view = shadow.create_view(&Default::default());
        let bind = |lightmap_view: &wgpu::TextureView| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("view globals"),
                layout: &pipelines.view_layout,
                entries: &[
                    globals_entry(globals),
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&shadow_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(&pipelines.shadow_sampler),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::TextureView(&noise.view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::Sampler(&noise.sampler),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: wgpu::BindingResource::TextureView(lightmap_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 6,
                        resource: wgpu::BindingResource::Sampler(&pipelines.lightmap_sampler),
                    },
                ],
            })
        };
        let bind_group = bind(&lightmap.view);
        let bake_bind_group = bind(placeholder);
        Self {
            key: world_key(world),
            terrain: GpuRibbon::new(device, "terrain", &valley.terrain),
            water: GpuRibbon::new(device, "water", &valley.water),
            vegetation: Vegetation::new(world),
            sun,
            lookup,
            shadow_view,
            lightmap,
            bind_group,
            bake_bind_group,
        }
    }
}

/// The uniform-buffer entry (binding 0) of a globals bind group: one view's block.
pub(crate) fn globals_entry(globals: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding: 0,
        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: globals,
            offset: 0,
            size: wgpu::BufferSize::new(std::mem::size_of::<Globals>() as u64),
        }),
    }
}

/// A hash of everything the camera draws from a world (so a changed world gets a new scene).
pub(crate) fn world_key(world: &World) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    world.spec.to_string().hash(&mut h);
    world.fingerprint().hash(&mut h);
    let mut put = |v: f32| v.to_bits().hash(&mut h);
    let v = &world.vegetation;
    for t in &v.trees {
        [t.base, t.axis, t.canopy_centre]
            .iter()
            .flat_map(|p| p.iter())
            .for_each(|x| put(*x));
        [
            t.trunk_length_m,
            t.trunk_radius_m,
            t.canopy_radius_h_m,
            t.canopy_radius_v_m,
            t.tint,
            t.species as u8 as f32,
        ]
        .into_iter()
        .for_each(&mut put);
    }
    for b in &v.bushes {
        b.centre.iter().for_each(|x| put(*x));
        put(b.radius_h_m);
        put(b.radius_v_m);
    }
    for b in &v.branches {
        b.start.iter().chain(b.end.iter()).for_each(|x| put(*x));
        put(b.radius_m);
    }
    let l = &world.appearance.lighting;
    let p = &world.appearance.palette;
    l.sun_dir.iter().for_each(|x| put(*x));
    [
        l.sun_colour,
        l.ambient,
        l.sky_zenith,
        l.sky_horizon,
        p.ground,
        p.bank,
        p.water,
        p.broadleaf,
        p.conifer,
        p.birch,
        p.bark,
        p.bush,
    ]
    .iter()
    .flatten()
    .for_each(|x| put(*x));
    put(l.fog_density);
    put(l.exposure);
    h.finish()
}

/// Byte offset of view `i`'s globals block.
pub(crate) fn globals_offset(i: usize) -> u32 {
    (i as u64 * GLOBALS_STRIDE) as u32
}
