//! Camera frames per second at 320×240, readback included.

use std::time::Instant;

use serde::Serialize;

use crate::camera::{Camera, CameraError, CameraParams};
use crate::cpu::Cpu;
use crate::episode::spawn_state;
use crate::flight::FlightParams;
use crate::world::{SpecError, World, resolve};

/// What `bench camera` measured.
#[derive(Debug, Clone, Serialize)]
pub struct CameraBench {
    /// One view per submission, frames/s.
    pub fps: f64,
    /// Batches of `batch_views`, frames/s.
    pub batch_fps: f64,
    /// Views per batch.
    pub batch_views: u32,
    /// The graphics adapter.
    pub adapter: String,
    /// lavapipe's rasteriser threads, when set (`main` sets them unless the caller did).
    pub lp_num_threads: Option<String>,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frames timed in each mode.
    pub frames: usize,
    /// The CPU.
    pub cpu: Cpu,
}

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum CameraBenchError {
    /// The map could not be resolved.
    #[error(transparent)]
    Map(#[from] SpecError),
    /// The camera failed.
    #[error(transparent)]
    Camera(#[from] CameraError),
}

/// Flies the camera down map5 (0.2 m per frame, as at 2 m/s and 10 Hz) and times `frames`
/// frames one view per submission, then as many in batches of `batch`.
pub fn bench_camera(frames: u32, batch: u32) -> Result<CameraBench, CameraBenchError> {
    let world = World::generate(&resolve("map5")?);
    let mut cam = Camera::new(CameraParams::default())?;
    let flight = FlightParams::default();
    let states: Vec<_> = (0..frames.max(1))
        .map(|i| spawn_state(&world, (i as f32 * 0.2) % world.river.length_m, &flight))
        .collect();
    cam.render(&world, &states[0])?; // builds the scene and its shadow map
    let started = Instant::now();
    for s in &states {
        cam.render(&world, s)?;
    }
    let fps = states.len() as f64 / started.elapsed().as_secs_f64();
    let started = Instant::now();
    for chunk in states.chunks(batch.max(1) as usize) {
        cam.render_batch(&world, chunk)?;
    }
    let batch_fps = states.len() as f64 / started.elapsed().as_secs_f64();
    Ok(CameraBench {
        fps,
        batch_fps,
        batch_views: batch,
        adapter: cam.gpu().adapter_name(),
        lp_num_threads: std::env::var("LP_NUM_THREADS").ok(),
        width: cam.params().width,
        height: cam.params().height,
        frames: states.len(),
        cpu: Cpu::here(),
    })
}
