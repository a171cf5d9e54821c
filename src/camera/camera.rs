//! `Camera`: renders worlds from UAV poses — the step loop's `Sensor` — with per-pixel
//! labels, batches of views in one submission, and the top-down map.

use std::ops::Range;

use super::error::CameraError;
use super::gpu::Gpu;
use super::label::{Label, LabelImage};
use super::lightmap::Lightmap;
use super::noise::NoiseTexture;
use super::params::CameraParams;
use super::pipelines::Pipelines;
use super::readback::Target;
use super::scene::{Scene, globals_entry, globals_offset, world_key};
use super::uniforms::{GLOBALS_STRIDE, Globals};
use super::unit_mesh::{Shape, UnitMeshes};
use super::vegetation::Selection;
use super::view::View;
use crate::flight::FlightState;
use crate::observation::Frame;
use crate::observation::{Sensor, SensorError};
use crate::world::World;

/// Views one submission can hold (uniform slots and target layers); `render_batch` splits
/// longer lists.
pub const MAX_VIEWS: usize = 32;
/// Worlds whose scenes are kept, most recently used last.
const SCENE_CACHE: usize = 4;
/// Render targets kept, by size.
const TARGET_CACHE: usize = 2;
/// Heights the top-down view sees, m.
const TOPDOWN_Z_M: (f32, f32) = (-5.0, 120.0);

/// A rendered view: the image and what each of its pixels shows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Capture {
    /// The camera image.
    pub frame: Frame,
    /// The label of every pixel.
    pub labels: LabelImage,
}

/// The UAV's forward camera. Holds the GPU device, the compiled pipelines and the scenes of
/// the last few worlds it rendered (a scene, with its shadow map, is built the first time a
/// world is seen). The same world, pose and adapter always give the same pixels.
#[derive(Debug)]
pub struct Camera {
    params: CameraParams,
    gpu: Gpu,
    pipelines: Pipelines,
    units: UnitMeshes,
    noise: NoiseTexture,
    placeholder: wgpu::TextureView,
    globals: wgpu::Buffer,
    shadow_bind_group: wgpu::BindGroup,
    canopies: InstanceBuffer,
    ribbons: InstanceBuffer,
    scenes: Vec<Scene>,
    targets: Vec<Target>,
    error: Option<CameraError>,
    water_in_view: Option<f32>,
}

/// What one view draws.
struct ViewDraws {
    terrain: Vec<Range<u32>>,
    water: Vec<Range<u32>>,
    vegetation: Selection,
}

/// A vertex buffer of instances that grows as needed.
#[derive(Debug)]
struct InstanceBuffer {
    label: &'static str,
    buffer: wgpu::Buffer,
}

impl InstanceBuffer {
    fn with_capacity(device: &wgpu::Device, label: &'static str, bytes: u64) -> Self {
        Self {
            label,
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        }
    }

    fn write(&mut self, gpu: &Gpu, bytes: &[u8]) {
        if bytes.len() as u64 > self.buffer.size() {
            *self = Self::with_capacity(
                &gpu.device,
                self.label,
                (bytes.len() as u64).next_power_of_two(),
            );
        }
        if !bytes.is_empty() {
            gpu.queue.write_buffer(&self.buffer, 0, bytes);
        }
    }
}

impl Camera {
    /// A camera on the best adapter there is (see `Gpu::new`).
    pub fn new(params: CameraParams) -> Result<Self, CameraError> {
        params.validate()?;
        Self::with_gpu(Gpu::new()?, params)
    }

    /// A camera on an opened device (cameras can share one).
    pub fn with_gpu(gpu: Gpu, params: CameraParams) -> Result<Self, CameraError> {
        params.validate()?;
        let device = &gpu.device;
        let pipelines = Pipelines::new(device);
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: GLOBALS_STRIDE * MAX_VIEWS as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let shadow_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow globals"),
            layout: &pipelines.shadow_layout,
            entries: &[globals_entry(&globals)],
        });
        Ok(Self {
            units: UnitMeshes::new(device),
            noise: NoiseTexture::new(device, &gpu.queue),
            placeholder: Lightmap::placeholder(device),
            canopies: InstanceBuffer::with_capacity(device, "canopy instances", 1 << 16),
            ribbons: InstanceBuffer::with_capacity(device, "ribbon instances", 1 << 15),
            params,
            pipelines,
            globals,
            shadow_bind_group,
            scenes: Vec::new(),
            targets: Vec::new(),
            error: None,
            water_in_view: None,
            gpu,
        })
    }

    /// The camera's parameters.
    pub fn params(&self) -> &CameraParams {
        &self.params
    }

    /// The device it renders on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The camera image from `state`.
    pub fn render(&mut self, world: &World, state: &FlightState) -> Result<Frame, CameraError> {
        let view = View::from_pose(state, &self.params);
        let rgba = self.draw(world, &[view], self.params.width, self.params.height)?;
        Ok(frame_of(&rgba, self.params.width, self.params.height))
    }

    /// The camera image from `state` with its labels.
    pub fn capture(&mut self, world: &World, state: &FlightState) -> Result<Capture, CameraError> {
        let view = View::from_pose(state, &self.params);
        let (w, h) = (self.params.width, self.params.height);
        let rgba = self.draw(world, &[view], w, h)?;
        Ok(Capture {
            frame: frame_of(&rgba, w, h),
            labels: labels_of(&rgba, w, h),
        })
    }

    /// The camera images from many poses in one world, several per GPU submission (cheaper
    /// per frame than `render` one by one).
    pub fn render_batch(
        &mut self,
        world: &World,
        states: &[FlightState],
    ) -> Result<Vec<Frame>, CameraError> {
        let (w, h) = (self.params.width, self.params.height);
        let per_submission =
            MAX_VIEWS.min(self.gpu.device.limits().max_texture_array_layers as usize);
        let mut frames = Vec::with_capacity(states.len());
        for group in states.chunks(per_submission) {
            let views: Vec<View> = group
                .iter()
                .map(|s| View::from_pose(s, &self.params))
                .collect();
            let rgba = self.draw(world, &views, w, h)?;
            let bytes = (w * h * 4) as usize;
            frames.extend(rgba.chunks(bytes).map(|one| frame_of(one, w, h)));
        }
        Ok(frames)
    }

    /// The whole map (`World::bounds`) seen straight down, north (+y) up, scaled so that its
    /// longer side is `max_side_px` pixels (16–8192).
    pub fn topdown(&mut self, world: &World, max_side_px: u32) -> Result<Frame, CameraError> {
        let limit = self.gpu.device.limits().max_texture_dimension_2d.min(8192);
        if !(16..=limit).contains(&max_side_px) {
            return Err(CameraError::Params(format!(
                "top-down size {max_side_px} px is outside 16–{limit}"
            )));
        }
        let (lo, hi) = world.bounds;
        let size = hi - lo;
        let px_per_m = max_side_px as f32 / size.x.max(size.y);
        let (w, h) = (
            ((size.x * px_per_m).round() as u32).max(1),
            ((size.y * px_per_m).round() as u32).max(1),
        );
        let view = View::topdown(lo, hi, TOPDOWN_Z_M.0, TOPDOWN_Z_M.1, 1.0 / px_per_m);
        let rgba = self.draw(world, &[view], w, h)?;
        Ok(frame_of(&rgba, w, h))
    }

    /// The scene of `world`, built (with its shadow map) if it is not cached.
    fn scene_index(&mut self, world: &World) -> usize {
        let key = world_key(world);
        if let Some(i) = self.scenes.iter().position(|s| s.key == key) {
            let scene = self.scenes.remove(i);
            self.scenes.push(scene);
            return self.scenes.len() - 1;
        }
        if self.scenes.len() >= SCENE_CACHE {
            self.scenes.remove(0);
        }
        let scene = Scene::new(
            &self.gpu.device,
            &self.pipelines,
            &self.globals,
            &self.noise,
            &self.placeholder,
            world,
            self.params.shadow_map_texels,
        );
        self.draw_shadow_map(&scene, world);
        self.bake_lightmap(&scene, world);
        self.scenes.push(scene);
        self.scenes.len() - 1
    }

    /// Draws the shadow map of a new scene (the static world, once).
    fn draw_shadow_map(&mut self, scene: &Scene, world: &World) {
        let globals = Globals::new(&scene.sun, &world.appearance, None, None);
        self.gpu
            .queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let (mut canopies, mut ribbons) = (Vec::new(), Vec::new());
        let sel = scene
            .vegetation
            .select(&scene.sun, &mut canopies, &mut ribbons);
        self.canopies
            .write(&self.gpu, bytemuck::cast_slice(&canopies));
        self.ribbons
            .write(&self.gpu, bytemuck::cast_slice(&ribbons));
        let terrain = scene.terrain.select(&scene.sun, Some(2));
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow map"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &scene.shadow_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.shadow_bind_group, &[0]);
            let p = &self.pipelines;
            pass.set_pipeline(&p.terrain_shadow);
            pass.set_vertex_buffer(0, scene.terrain.vertices.slice(..));
            pass.set_index_buffer(scene.terrain.indices.slice(..), wgpu::IndexFormat::Uint32);
            for r in terrain {
                pass.draw_indexed(r, 0, 0..1);
            }
            pass.set_pipeline(&p.canopy_shadow);
            self.draw_canopies(&mut pass, &sel, &[1]);
            pass.set_pipeline(&p.ribbon_shadow);
            pass.set_vertex_buffer(0, self.ribbons.buffer.slice(..));
            pass.draw(0..6, sel.trunks.clone());
        }
        self.gpu.queue.submit([encoder.finish()]);
    }

    /// Bakes the lightmap of a new scene (after its shadow map).
    fn bake_lightmap(&mut self, scene: &Scene, world: &World) {
        let view = scene.lightmap.bake_view();
        let globals = Globals::new(&view, &world.appearance, Some(&scene.lookup), None);
        self.gpu
            .queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let depth = scene.lightmap.bake_depth(&self.gpu.device);
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = colour_pass(&mut encoder, "lightmap", &scene.lightmap.view, &depth);
            pass.set_bind_group(0, &scene.bake_bind_group, &[0]);
            pass.set_pipeline(&self.pipelines.terrain_bake);
            pass.set_vertex_buffer(0, scene.terrain.vertices.slice(..));
            pass.set_index_buffer(scene.terrain.indices.slice(..), wgpu::IndexFormat::Uint32);
            for r in scene.terrain.select(&view, Some(0)) {
                pass.draw_indexed(r, 0, 0..1);
            }
        }
        self.gpu.queue.submit([encoder.finish()]);
    }

    /// Draws the canopy meshes of `sel` at the given levels (pipeline already set).
    fn draw_canopies(&self, pass: &mut wgpu::RenderPass<'_>, sel: &Selection, lods: &[usize]) {
        pass.set_vertex_buffer(0, self.units.vertices.slice(..));
        pass.set_vertex_buffer(1, self.canopies.buffer.slice(..));
        pass.set_index_buffer(self.units.indices.slice(..), wgpu::IndexFormat::Uint32);
        for &lod in lods {
            for (shape, instances) in [
                (Shape::Sphere, &sel.sphere[lod]),
                (Shape::Cone, &sel.cone[lod]),
            ] {
                if !instances.is_empty() {
                    let m = self.units.range(shape, lod);
                    pass.draw_indexed(m.indices, m.base_vertex, instances.clone());
                }
            }
        }
    }

    /// Renders `views` of `world` (each `width × height`, one target layer each) in one
    /// submission; returns their RGBA bytes one view after the other.
    fn draw(
        &mut self,
        world: &World,
        views: &[View],
        width: u32,
        height: u32,
    ) -> Result<Vec<u8>, CameraError> {
        let si = self.scene_index(world);
        let (mut canopies, mut ribbons) = (Vec::new(), Vec::new());
        let mut globals = vec![0u8; views.len() * GLOBALS_STRIDE as usize];
        let scene = &self.scenes[si];
        let draws: Vec<ViewDraws> = views
            .iter()
            .enumerate()
            .map(|(i, view)| {
                let g = Globals::new(
                    view,
                    &world.appearance,
                    Some(&scene.lookup),
                    Some(scene.lightmap.lookup()),
                );
                let bytes = bytemuck::bytes_of(&g);
                globals[globals_offset(i) as usize..][..bytes.len()].copy_from_slice(bytes);
                let lod = view.ortho.then_some(1);
                ViewDraws {
                    terrain: scene.terrain.select(view, lod),
                    water: scene.water.select(view, lod),
                    vegetation: scene.vegetation.select(view, &mut canopies, &mut ribbons),
                }
            })
            .collect();
        self.gpu.queue.write_buffer(&self.globals, 0, &globals);
        self.canopies
            .write(&self.gpu, bytemuck::cast_slice(&canopies));
        self.ribbons
            .write(&self.gpu, bytemuck::cast_slice(&ribbons));
        let ti = self.target_index(width, height, views.len() as u32);
        let target = &self.targets[ti];
        let scene = &self.scenes[si];
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        for (i, d) in draws.iter().enumerate() {
            let mut pass = colour_pass(
                &mut encoder,
                "camera",
                &target.layer_views[i],
                &target.depth_view,
            );
            pass.set_bind_group(0, &scene.bind_group, &[globals_offset(i)]);
            self.draw_view(&mut pass, scene, d);
        }
        target.copy_out(&mut encoder);
        let submission = self.gpu.queue.submit([encoder.finish()]);
        target.read(&self.gpu, submission)
    }

    /// Records one view's draws (bind group already set).
    fn draw_view(&self, pass: &mut wgpu::RenderPass<'_>, scene: &Scene, d: &ViewDraws) {
        let p = &self.pipelines;
        let sel = &d.vegetation;
        pass.set_pipeline(&p.canopy);
        self.draw_canopies(pass, sel, &[0, 1]);
        // Impostors discard outside their crowns, so lavapipe shades all their fragments
        // and tests depth afterwards: drawn before the terrain, they at least hide the
        // far terrain behind them from its (early-tested) shader. Same image, ~10–20 %
        // more frames per second.
        if !sel.impostor.is_empty() {
            pass.set_pipeline(&p.impostor);
            pass.set_vertex_buffer(0, self.canopies.buffer.slice(..));
            pass.draw(0..3, sel.impostor.clone());
        }
        pass.set_pipeline(&p.ribbon);
        pass.set_vertex_buffer(0, self.ribbons.buffer.slice(..));
        pass.draw(0..6, sel.trunks.start..sel.branches.end);
        pass.set_pipeline(&p.terrain);
        pass.set_vertex_buffer(0, scene.terrain.vertices.slice(..));
        pass.set_index_buffer(scene.terrain.indices.slice(..), wgpu::IndexFormat::Uint32);
        for r in &d.terrain {
            pass.draw_indexed(r.clone(), 0, 0..1);
        }
        pass.set_pipeline(&p.water);
        pass.set_vertex_buffer(0, scene.water.vertices.slice(..));
        pass.set_index_buffer(scene.water.indices.slice(..), wgpu::IndexFormat::Uint32);
        for r in &d.water {
            pass.draw_indexed(r.clone(), 0, 0..1);
        }
        pass.set_pipeline(&p.sky);
        pass.draw(0..3, 0..1);
    }

    /// A render target of `layers × width × height`, from the cache or new.
    fn target_index(&mut self, width: u32, height: u32, layers: u32) -> usize {
        if let Some(i) = self
            .targets
            .iter()
            .position(|t| t.width == width && t.height == height && t.layers == layers)
        {
            return i;
        }
        if self.targets.len() >= TARGET_CACHE {
            self.targets.remove(0);
        }
        self.targets
            .push(Target::new(&self.gpu.device, width, height, layers));
        self.targets.len() - 1
    }
}

impl Sensor for Camera {
    /// Renders the frame; if rendering fails, returns a black frame and keeps the error for
    /// `take_error`.
    fn observe(&mut self, world: &World, state: &FlightState) -> Frame {
        match self.capture(world, state) {
            Ok(c) => {
                self.water_in_view = Some(c.labels.share_all(Label::Water));
                c.frame
            }
            Err(e) => {
                self.water_in_view = None;
                self.error = Some(e);
                let (w, h) = (self.params.width, self.params.height);
                Frame {
                    width: w,
                    height: h,
                    rgb: vec![0; (w * h * 3) as usize],
                }
            }
        }
    }

    fn water_in_view(&self) -> Option<f32> {
        self.water_in_view
    }

    fn take_error(&mut self) -> Option<SensorError> {
        self.error.take().map(SensorError::from)
    }
}

/// A pass drawing into `colour` with depth test against `depth` (reversed-Z: cleared to
/// 0), both cleared first; the depth is not kept.
fn colour_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    colour: &wgpu::TextureView,
    depth: &wgpu::TextureView,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: colour,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(0.0),
                store: wgpu::StoreOp::Discard,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

fn frame_of(rgba: &[u8], width: u32, height: u32) -> Frame {
    Frame {
        width,
        height,
        rgb: rgba
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
    }
}

fn labels_of(rgba: &[u8], width: u32, height: u32) -> LabelImage {
    LabelImage {
        width,
        height,
        labels: rgba
            .chunks_exact(4)
            .map(|p| Label::from_code(p[3]))
            .collect(),
    }
}
