//! Frames for the β-VAE: rendered from seeded random poses inside the corridor, with
//! random heading offsets, so that the encoder sees the river from everywhere a UAV flies.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::camera::{Camera, CameraError, network_input};
use crate::flight::{FlightParams, FlightState};
use crate::observation::Frame;
use crate::seed::name_hash;
use crate::world::World;

/// Poses rendered per batch: the full-size frames of one batch are kept at a time, so that
/// tens of thousands of views fit in memory as their 64×64 network inputs.
const RENDER_BATCH: usize = 256;

/// `count` network inputs (64×64) from seeded random poses over `world` (named `map`):
/// anywhere along the river, anywhere across the corridor, the heading off the river's by
/// up to `±max_offset_deg`; poses touching an obstacle are skipped. `on_views` after each
/// rendered batch, with its size.
#[allow(clippy::too_many_arguments)]
pub fn collect_views(
    camera: &mut Camera,
    world: &World,
    map: &str,
    flight: &FlightParams,
    count: usize,
    max_offset_deg: f32,
    seed: u64,
    on_views: &mut dyn FnMut(usize),
) -> Result<Vec<Frame>, CameraError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ name_hash(map));
    let river = &world.river;
    let half = river.corridor_half_m.max(0.1);
    let mut poses = Vec::with_capacity(count);
    let mut tries = 0;
    while poses.len() < count && tries < count * 20 {
        tries += 1;
        let s = rng.random_range(2.0..(river.length_m - 2.0).max(2.1));
        let lateral = river.corridor_offset_at(s) + rng.random_range(-half..=half);
        let xy = river.point_in_world(s, lateral);
        let offset = rng
            .random_range(-max_offset_deg..=max_offset_deg)
            .to_radians();
        let state = FlightState::at(
            nalgebra::Vector3::new(xy.x, xy.y, flight.height_m),
            river.heading_at(s) + offset,
            s,
        );
        let coord = river.project_near(xy, s);
        if world
            .contact(&state.position, flight.radius_m, &coord)
            .is_none()
        {
            poses.push(state);
        }
    }
    let mut inputs = Vec::with_capacity(poses.len());
    for batch in poses.chunks(RENDER_BATCH) {
        inputs.extend(camera.render_batch(world, batch)?.iter().map(network_input));
        on_views(batch.len());
    }
    Ok(inputs)
}
