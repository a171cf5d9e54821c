//! `Pipelines`: the shader modules and render pipelines, compiled once per camera.

use std::borrow::Cow;

use super::unit_mesh::UnitVertex;
use super::valley::{TerrainVertex, WaterVertex};
use super::vegetation::{CanopyInstance, RibbonInstance};

/// Colour target format: display colour (gamma 2, encoded by the shaders) in rgb, the pixel's
/// label code in alpha. Also the lightmap's format.
pub(crate) const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Depth format (reversed: 1 near, 0 far) of views and of the shadow map (0 near, 1 far).
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

const COMMON: &str = include_str!("../../shaders/common.wgsl");

const CANOPY_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![2 => Float32x4, 3 => Float32x4, 4 => Float32x4];
const IMPOSTOR_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4, 2 => Float32x4];

/// Every render pipeline, and the layouts their bind groups follow.
#[derive(Debug)]
pub(crate) struct Pipelines {
    /// Views: the globals, the shadow map, the noise texture and the lightmap, with samplers.
    pub view_layout: wgpu::BindGroupLayout,
    /// The shadow pass: the globals only.
    pub shadow_layout: wgpu::BindGroupLayout,
    /// Comparison sampler of the shadow map.
    pub shadow_sampler: wgpu::Sampler,
    /// Bilinear, clamped sampler of the lightmap.
    pub lightmap_sampler: wgpu::Sampler,
    /// Terrain.
    pub terrain: wgpu::RenderPipeline,
    /// Terrain into the lightmap.
    pub terrain_bake: wgpu::RenderPipeline,
    /// Water.
    pub water: wgpu::RenderPipeline,
    /// Canopy and bush meshes.
    pub canopy: wgpu::RenderPipeline,
    /// Far canopies.
    pub impostor: wgpu::RenderPipeline,
    /// Trunks and branches.
    pub ribbon: wgpu::RenderPipeline,
    /// Sky.
    pub sky: wgpu::RenderPipeline,
    /// Terrain into the shadow map.
    pub terrain_shadow: wgpu::RenderPipeline,
    /// Canopies into the shadow map.
    pub canopy_shadow: wgpu::RenderPipeline,
    /// Trunks into the shadow map.
    pub ribbon_shadow: wgpu::RenderPipeline,
}

fn uniform_entry(visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: true,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A 2D texture at `binding`, read by fragment shaders.
fn texture_entry(binding: u32, sample_type: wgpu::TextureSampleType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// A sampler at `binding`, used by fragment shaders.
fn sampler_entry(binding: u32, ty: wgpu::SamplerBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(ty),
        count: None,
    }
}

/// How a pipeline draws: its vertex inputs, culling and depth test.
struct Recipe<'a> {
    label: &'a str,
    module: &'a wgpu::ShaderModule,
    vs: &'a str,
    /// `None` for depth-only (shadow) pipelines.
    fs: Option<&'a str>,
    buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    cull: Option<wgpu::Face>,
    depth_compare: wgpu::CompareFunction,
    depth_write: bool,
}

impl Pipelines {
    /// Compiles every shader and pipeline.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = |label: &str, source: &str| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(Cow::Owned(format!("{COMMON}\n{source}"))),
            })
        };
        let terrain_m = module("terrain", include_str!("../../shaders/terrain.wgsl"));
        let water_m = module("water", include_str!("../../shaders/water.wgsl"));
        let canopy_m = module("canopy", include_str!("../../shaders/canopy.wgsl"));
        let impostor_m = module("impostor", include_str!("../../shaders/impostor.wgsl"));
        let ribbon_m = module("ribbon", include_str!("../../shaders/ribbon.wgsl"));
        let sky_m = module("sky", include_str!("../../shaders/sky.wgsl"));

        let all = wgpu::ShaderStages::VERTEX_FRAGMENT;
        let view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view globals"),
            entries: &[
                uniform_entry(all),
                texture_entry(1, wgpu::TextureSampleType::Depth),
                sampler_entry(2, wgpu::SamplerBindingType::Comparison),
                texture_entry(3, wgpu::TextureSampleType::Float { filterable: true }),
                sampler_entry(4, wgpu::SamplerBindingType::Filtering),
                texture_entry(5, wgpu::TextureSampleType::Float { filterable: true }),
                sampler_entry(6, wgpu::SamplerBindingType::Filtering),
            ],
        });
        let shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow globals"),
            entries: &[uniform_entry(wgpu::ShaderStages::VERTEX)],
        });
        let layout = |bgl: &wgpu::BindGroupLayout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &[Some(bgl)],
                immediate_size: 0,
            })
        };
        let view_pl = layout(&view_layout);
        let shadow_pl = layout(&shadow_layout);

        let build = |r: Recipe| {
            let targets = [Some(wgpu::ColorTargetState {
                format: COLOUR_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })];
            let shadow = r.fs.is_none();
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(r.label),
                layout: Some(if shadow { &shadow_pl } else { &view_pl }),
                vertex: wgpu::VertexState {
                    module: r.module,
                    entry_point: Some(r.vs),
                    compilation_options: Default::default(),
                    buffers: r.buffers,
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: r.cull,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(r.depth_write),
                    depth_compare: Some(r.depth_compare),
                    stencil: Default::default(),
                    bias: if shadow {
                        wgpu::DepthBiasState {
                            constant: 0,
                            slope_scale: 1.5,
                            clamp: 0.0,
                        }
                    } else {
                        Default::default()
                    },
                }),
                multisample: Default::default(),
                fragment: r.fs.map(|fs| wgpu::FragmentState {
                    module: r.module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let canopy_buffers = [
            Some(UnitVertex::LAYOUT),
            Some(CanopyInstance::layout(&CANOPY_ATTRIBUTES)),
        ];
        let impostor_buffers = [Some(CanopyInstance::layout(&IMPOSTOR_ATTRIBUTES))];
        let ribbon_buffers = [Some(RibbonInstance::LAYOUT)];
        use wgpu::CompareFunction::{Greater, GreaterEqual, Less};
        let opaque = |label, module, vs, fs, buffers, cull| Recipe {
            label,
            module,
            vs,
            fs: Some(fs),
            buffers,
            cull,
            depth_compare: Greater,
            depth_write: true,
        };
        let caster = |label, module, vs, buffers, cull| Recipe {
            label,
            module,
            vs,
            fs: None,
            buffers,
            cull,
            depth_compare: Less,
            depth_write: true,
        };
        let back = Some(wgpu::Face::Back);
        Self {
            terrain: build(opaque(
                "terrain",
                &terrain_m,
                "vs_terrain",
                "fs_terrain",
                &[Some(TerrainVertex::LAYOUT)],
                back,
            )),
            terrain_bake: build(opaque(
                "terrain bake",
                &terrain_m,
                "vs_terrain_bake",
                "fs_terrain_bake",
                &[Some(TerrainVertex::LAYOUT)],
                None,
            )),
            water: build(opaque(
                "water",
                &water_m,
                "vs_water",
                "fs_water",
                &[Some(WaterVertex::LAYOUT)],
                None,
            )),
            canopy: build(opaque(
                "canopy",
                &canopy_m,
                "vs_canopy",
                "fs_canopy",
                &canopy_buffers,
                back,
            )),
            impostor: build(opaque(
                "impostor",
                &impostor_m,
                "vs_impostor",
                "fs_impostor",
                &impostor_buffers,
                None,
            )),
            ribbon: build(opaque(
                "ribbon",
                &ribbon_m,
                "vs_ribbon",
                "fs_ribbon",
                &ribbon_buffers,
                None,
            )),
            sky: build(Recipe {
                label: "sky",
                module: &sky_m,
                vs: "vs_sky",
                fs: Some("fs_sky"),
                buffers: &[],
                cull: None,
                depth_compare: GreaterEqual,
                depth_write: false,
            }),
            terrain_shadow: build(caster(
                "terrain shadow",
                &terrain_m,
                "vs_terrain_shadow",
                &[Some(TerrainVertex::POSITION_LAYOUT)],
                None,
            )),
            canopy_shadow: build(caster(
                "canopy shadow",
                &canopy_m,
                "vs_canopy_shadow",
                &canopy_buffers,
                None,
            )),
            ribbon_shadow: build(caster(
                "ribbon shadow",
                &ribbon_m,
                "vs_ribbon_shadow",
                &ribbon_buffers,
                None,
            )),
            shadow_sampler: device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("shadow"),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                compare: Some(wgpu::CompareFunction::LessEqual),
                ..Default::default()
            }),
            lightmap_sampler: device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("lightmap"),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            }),
            view_layout,
            shadow_layout,
        }
    }
}
