//! Behavioural-cloning data: the expert flies a map from seeded random starts while small
//! seeded yaw-rate bursts are added to what is flown (the pilot's label is not changed), so
//! the images cover drifting off the line and the expert's recovery from it. Each control
//! step keeps the 64×64 network input (`camera::network_input`), the pilot's command and,
//! when asked, the frame's 2,736 hand-made features (extracted in flight order, since the
//! optical flow needs the previous frame). Full 320×240 frames are not kept.
//!
//! For the β-VAE, `collect_views` renders frames from random poses inside the corridor with
//! random heading offsets.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::features::FeatureExtractor;
use crate::camera::{Camera, CameraError, Frame, network_input};
use crate::episode::spawn_state;
use crate::failure::{FailureRules, Verdict, check};
use crate::flight::{FlightParams, FlightState, integrate};
use crate::pilot::{Pilot, PilotProfile};
use crate::world::World;

/// How demonstrations are flown.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoParams {
    /// Flights per map, each from its own seeded random start in the first 70 % of the river.
    pub episodes: usize,
    /// Control steps kept per flight at most (10 per second).
    pub max_steps: usize,
    /// Chance per control step that a perturbation burst starts (default: 0.03).
    pub burst_rate: f32,
    /// Largest burst, deg/s added to the flown command (default: 25).
    pub burst_dps: f32,
    /// Burst length, control steps (default: 3–10, i.e. 0.3–1 s).
    pub burst_steps: std::ops::Range<usize>,
    /// Whether to extract the hand-made features of each frame (for ridge).
    pub features: bool,
    /// Seed of the starts, the bursts, the pilot's noise and the altitude noise.
    pub seed: u64,
}

impl Default for DemoParams {
    fn default() -> Self {
        Self {
            episodes: 4,
            max_steps: 200,
            burst_rate: 0.03,
            burst_dps: 25.0,
            burst_steps: 3..11,
            features: false,
            seed: 0,
        }
    }
}

/// One control step of a demonstration.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The map flown.
    pub map: String,
    /// The flight's number on this map, from 0.
    pub episode: usize,
    /// The step within the flight, from 0.
    pub step: usize,
    /// The camera frame as the networks see it (64×64 RGB8).
    pub image: Frame,
    /// The expert's yaw-rate command, deg/s: the label.
    pub yaw_rate_dps: f32,
    /// The frame's hand-made features (empty unless `DemoParams::features`).
    pub features: Vec<f32>,
}

/// Flies `params.episodes` expert demonstrations over `world` (named `map`), calling
/// `on_step` after each control step.
pub fn collect_demos(
    camera: &mut Camera,
    world: &World,
    map: &str,
    flight: &FlightParams,
    params: &DemoParams,
    on_step: &mut dyn FnMut(),
) -> Result<Vec<Sample>, CameraError> {
    let rules = FailureRules::default();
    let mut out = Vec::new();
    let mut extractor = FeatureExtractor::default();
    for episode in 0..params.episodes {
        let seed = params
            .seed
            .wrapping_mul(0x9e37_79b9_7f4a_7c15)
            .wrapping_add(episode as u64);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ name_hash(map));
        let s0 = rng.random_range(5.0..(world.river.length_m * 0.7).max(5.1));
        let mut state = spawn_state(world, s0, flight);
        let mut coord = world.river.project_near(state.position.xy(), s0);
        let mut pilot = Pilot::new(PilotProfile::expert(), seed);
        extractor.reset();
        let (mut burst, mut burst_left) = (0.0_f32, 0_usize);
        for step in 0..params.max_steps {
            let frame = camera.render(world, &state)?;
            let label = pilot.command(world, &state, flight);
            let features = if params.features {
                extractor.extract(&frame).to_vec()
            } else {
                Vec::new()
            };
            out.push(Sample {
                map: map.to_string(),
                episode,
                step,
                image: network_input(&frame),
                yaw_rate_dps: label,
                features,
            });
            on_step();
            if burst_left == 0 && rng.random::<f32>() < params.burst_rate {
                let most = params.burst_dps.abs();
                burst = rng.random_range(-most..=most);
                burst_left = if params.burst_steps.is_empty() {
                    1
                } else {
                    rng.random_range(params.burst_steps.clone()).max(1)
                };
            }
            let flown = if burst_left > 0 {
                burst_left -= 1;
                flight.clamp_command(label + burst)
            } else {
                label
            };
            if !advance(
                world, &mut state, &mut coord, flown, flight, &rules, &mut rng,
            ) {
                break;
            }
        }
    }
    Ok(out)
}

/// One control step of flight; false once the UAV has failed or reached the end.
fn advance(
    world: &World,
    state: &mut FlightState,
    coord: &mut crate::world::RiverCoord,
    command_dps: f32,
    flight: &FlightParams,
    rules: &FailureRules,
    rng: &mut ChaCha8Rng,
) -> bool {
    let sub_dt = flight.control_dt_s / flight.substeps as f32;
    for _ in 0..flight.substeps {
        integrate(state, command_dps, flight, sub_dt, Some(rng));
        *coord = world.river.project_near(state.position.xy(), coord.s_m);
        state.progress_m = coord.s_m;
        if check(world, state, coord, flight, rules) != Verdict::Clear {
            return false;
        }
    }
    true
}

/// `count` network inputs (64×64) from seeded random poses over `world` (named `map`): anywhere along the
/// river, anywhere across the corridor, the heading off the river's by up to
/// `±max_offset_deg`; poses touching an obstacle are skipped.
pub fn collect_views(
    camera: &mut Camera,
    world: &World,
    map: &str,
    flight: &FlightParams,
    count: usize,
    max_offset_deg: f32,
    seed: u64,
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
    let frames = camera.render_batch(world, &poses)?;
    Ok(frames.iter().map(network_input).collect())
}

/// A stable 64-bit hash of a map name (FNV-1a), so that maps get distinct streams.
fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}
