//! The noise texture every shader samples for procedural detail: four octaves of tileable
//! value noise in the four channels, with mipmaps (so detail fades with distance instead of
//! aliasing). Cheaper on a software rasteriser than hashing noise per pixel. Fetches read the
//! nearest mip level (bilinear within it): blending two levels cost lavapipe 12–19 % of a
//! frame and changed the image by a fraction of a level.

use crate::seed::unit_from_bits;

/// Texels per side.
const SIZE: u32 = 256;
/// Lattice cells per side of each channel, coarsest first.
const CELLS: [u32; 4] = [8, 16, 32, 64];

/// The texture's view and its repeating, filtering sampler.
#[derive(Debug)]
pub(crate) struct NoiseTexture {
    /// Texture view.
    pub view: wgpu::TextureView,
    /// Sampler (repeat, bilinear within the nearest mip level).
    pub sampler: wgpu::Sampler,
}

fn lattice(channel: u32, x: u32, y: u32) -> f32 {
    unit_from_bits(
        x.wrapping_mul(0x9e37_79b9)
            ^ y.wrapping_mul(0x85eb_ca6b)
            ^ channel.wrapping_mul(0xc2b2_ae35),
    )
}

/// Smooth tileable value noise of `channel` at texel (`x`, `y`), in [0, 1].
fn value(channel: u32, x: u32, y: u32) -> f32 {
    let cells = CELLS[channel as usize];
    let per = SIZE as f32 / cells as f32;
    let (fx, fy) = ((x as f32 + 0.5) / per, (y as f32 + 0.5) / per);
    let (ix, iy) = (fx.floor() as u32, fy.floor() as u32);
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let (tx, ty) = (s(fx - ix as f32), s(fy - iy as f32));
    let l = |dx: u32, dy: u32| lattice(channel, (ix + dx) % cells, (iy + dy) % cells);
    let top = l(0, 0) + (l(1, 0) - l(0, 0)) * tx;
    let bottom = l(0, 1) + (l(1, 1) - l(0, 1)) * tx;
    top + (bottom - top) * ty
}

impl NoiseTexture {
    /// Generates and uploads the texture with its full mip chain.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let levels = SIZE.ilog2() + 1;
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("noise"),
            size: wgpu::Extent3d {
                width: SIZE,
                height: SIZE,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let mut level: Vec<f32> = (0..SIZE * SIZE)
            .flat_map(|i| (0..4).map(move |c| value(c, i % SIZE, i / SIZE)))
            .collect();
        let mut size = SIZE;
        for mip in 0..levels {
            let bytes: Vec<u8> = level.iter().map(|v| (v * 255.0).round() as u8).collect();
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: mip,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                &bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * size),
                    rows_per_image: Some(size),
                },
                wgpu::Extent3d {
                    width: size,
                    height: size,
                    depth_or_array_layers: 1,
                },
            );
            // Box-filter down to the next level.
            let half = (size / 2).max(1);
            level = (0..half * half * 4)
                .map(|i| {
                    let (c, t) = (i % 4, i / 4);
                    let (x, y) = ((t % half) * 2, (t / half) * 2);
                    let at = |dx: u32, dy: u32| {
                        level[(((y + dy).min(size - 1) * size + (x + dx).min(size - 1)) * 4 + c)
                            as usize]
                    };
                    (at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1)) * 0.25
                })
                .collect();
            size = half;
        }
        Self {
            view: texture.create_view(&Default::default()),
            sampler: device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("noise"),
                address_mode_u: wgpu::AddressMode::Repeat,
                address_mode_v: wgpu::AddressMode::Repeat,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                mipmap_filter: wgpu::MipmapFilterMode::Nearest,
                ..Default::default()
            }),
        }
    }
}
