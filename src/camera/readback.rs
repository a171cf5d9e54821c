//! `Target`: off-screen colour layers (one per view) with a depth buffer, and reading all
//! layers back at once.

use std::sync::mpsc;

use super::error::CameraError;
use super::gpu::Gpu;
use super::gpu::texture_2d;
use super::pipelines::{COLOUR_FORMAT, DEPTH_FORMAT};

/// Where frames are drawn and how they come back.
#[derive(Debug)]
pub(crate) struct Target {
    /// Size of a layer, pixels.
    pub width: u32,
    /// Size of a layer, pixels.
    pub height: u32,
    /// Number of layers.
    pub layers: u32,
    colour: wgpu::Texture,
    /// Colour attachment of each layer.
    pub layer_views: Vec<wgpu::TextureView>,
    /// Depth attachment (shared by the layers, cleared for each).
    pub depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
}

impl Target {
    /// A target of `layers` layers of `width × height` pixels.
    pub fn new(device: &wgpu::Device, width: u32, height: u32, layers: u32) -> Self {
        let texture = |label, format, usage, layers| {
            device.create_texture(&texture_2d(label, width, height, layers, format, usage))
        };
        let colour = texture(
            "camera colour",
            COLOUR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            layers,
        );
        let depth = texture(
            "camera depth",
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            1,
        );
        let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let layer_views = (0..layers)
            .map(|i| {
                colour.create_view(&wgpu::TextureViewDescriptor {
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: i,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        Self {
            width,
            height,
            layers,
            layer_views,
            depth_view: depth.create_view(&Default::default()),
            colour,
            readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("camera readback"),
                size: padded_row as u64 * height as u64 * layers as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            }),
            padded_row,
        }
    }

    /// Records the copy of every colour layer into the readback buffer.
    pub fn copy_out(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.colour,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: self.layers,
            },
        );
    }

    /// Waits for `submission` and returns the RGBA bytes of every layer in turn, rows top
    /// first, unpadded.
    pub fn read(
        &self,
        gpu: &Gpu,
        submission: wgpu::SubmissionIndex,
    ) -> Result<Vec<u8>, CameraError> {
        let slice = self.readback.slice(..);
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            // The receiver waits below; if it is gone there is nobody left to tell.
            let _ = tx.send(r);
        });
        gpu.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: None,
            })
            .map_err(|e| CameraError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| CameraError::Readback(e.to_string()))?
            .map_err(|e| CameraError::Readback(e.to_string()))?;
        let row = (self.width * 4) as usize;
        let rows = (self.height * self.layers) as usize;
        let mut out = Vec::with_capacity(row * rows);
        {
            let view = slice
                .get_mapped_range()
                .map_err(|e| CameraError::Readback(e.to_string()))?;
            for y in 0..rows {
                let start = y * self.padded_row as usize;
                out.extend_from_slice(&view[start..start + row]);
            }
        }
        self.readback.unmap();
        Ok(out)
    }
}
