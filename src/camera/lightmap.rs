//! The lightmap: the ground's colour and the sunlight that reaches it, baked once per world
//! from above (terrain albedo from the expensive procedural shader, sun visibility from the
//! shadow map at the ground or, over the river, at the water surface). Views then read one
//! texel per ground pixel instead of shading the ground from scratch.

use nalgebra::Vector2;

use super::gpu::texture_2d;
use super::pipelines::{COLOUR_FORMAT, DEPTH_FORMAT};
use super::view::View;

/// Ground size of a lightmap texel, m (coarser for maps too large for `MAX_TEXELS`).
const TEXEL_M: f32 = 0.4;
/// Largest lightmap side, texels.
const MAX_TEXELS: u32 = 2048;
/// Heights the bake sees, m.
const BAKE_Z_M: (f32, f32) = (-5.0, 150.0);

/// A world's lightmap.
#[derive(Debug)]
pub(crate) struct Lightmap {
    /// Texture view (rgb: square root of the albedo; a: sun visibility).
    pub view: wgpu::TextureView,
    /// Lower corner of the covered ground, m.
    pub lo: Vector2<f32>,
    /// Upper corner of the covered ground, m.
    pub hi: Vector2<f32>,
    width: u32,
    height: u32,
}

impl Lightmap {
    /// An empty lightmap over the rectangle `lo`–`hi`.
    pub fn new(device: &wgpu::Device, lo: Vector2<f32>, hi: Vector2<f32>) -> Self {
        let size = hi - lo;
        let texel = TEXEL_M.max(size.x.max(size.y) / MAX_TEXELS as f32);
        let (width, height) = (
            ((size.x / texel).ceil() as u32).clamp(1, MAX_TEXELS),
            ((size.y / texel).ceil() as u32).clamp(1, MAX_TEXELS),
        );
        let texture = device.create_texture(&texture_2d(
            "lightmap",
            width,
            height,
            1,
            COLOUR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        ));
        Self {
            view: texture.create_view(&Default::default()),
            lo,
            hi,
            width,
            height,
        }
    }

    /// A 1×1 stand-in, bound while the real lightmap is being baked.
    pub fn placeholder(device: &wgpu::Device) -> wgpu::TextureView {
        device
            .create_texture(&texture_2d(
                "lightmap placeholder",
                1,
                1,
                1,
                COLOUR_FORMAT,
                wgpu::TextureUsages::TEXTURE_BINDING,
            ))
            .create_view(&Default::default())
    }

    /// The view straight down that bakes it.
    pub fn bake_view(&self) -> View {
        let texel = (self.hi.x - self.lo.x) / self.width as f32;
        View::topdown(self.lo, self.hi, BAKE_Z_M.0, BAKE_Z_M.1, texel)
    }

    /// A depth buffer for the bake.
    pub fn bake_depth(&self, device: &wgpu::Device) -> wgpu::TextureView {
        device
            .create_texture(&texture_2d(
                "lightmap depth",
                self.width,
                self.height,
                1,
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ))
            .create_view(&Default::default())
    }

    /// How shaders find a ground point's texel: (lo.x, hi.y, 1/width, 1/height), metres.
    pub fn lookup(&self) -> [f32; 4] {
        [
            self.lo.x,
            self.hi.y,
            1.0 / (self.hi.x - self.lo.x),
            1.0 / (self.hi.y - self.lo.y),
        ]
    }
}
