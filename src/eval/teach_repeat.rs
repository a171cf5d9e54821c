//! The visual teach-and-repeat baseline of the paper's Fig. 18. Teach: a pilot flies a
//! route and a keyframe (a small grey image), the pose and the command flown are stored
//! every metre. Repeat: each frame is matched against the keyframes just ahead of the last
//! match (zero-mean image difference), the route's command at the match is replayed, and
//! the horizontal shift between the frame and the keyframe (a heading error) is steered
//! out.

use std::time::Instant;

use crate::camera::downsample;
use crate::episode::EpisodeConfig;
use crate::observation::{Frame, Observation, Sensor};
use crate::pilot::{Pilot, PilotProfile};
use crate::policy::{Controller, Explanation};
use crate::runner::{EachStep, FlightRun, HookError, RunError, StepView};
use crate::world::World;

/// Keyframe image size, pixels.
const KEY_W: u32 = 48;
const KEY_H: u32 = 36;
/// Keyframes searched ahead of, and behind, the last match.
const SEARCH_AHEAD: usize = 6;
const SEARCH_BEHIND: usize = 1;
/// Horizontal shifts tried, pixels of the keyframe image.
const MAX_SHIFT: i32 = 8;

/// One stored place along the taught route.
#[derive(Debug, Clone)]
pub struct Keyframe {
    /// Grey image, `KEY_W × KEY_H`, zero mean.
    pub image: Vec<f32>,
    /// Where it was taken, world frame, m.
    pub position: [f32; 3],
    /// The command flown there, deg/s.
    pub command_dps: f32,
}

/// A taught route.
#[derive(Debug, Clone)]
pub struct Route {
    /// Keyframes, in route order.
    pub keyframes: Vec<Keyframe>,
    /// The camera's horizontal field of view, degrees.
    pub hfov_deg: f32,
}

/// The keyframe image of a camera frame: grey, downsampled, zero mean.
fn key_image(frame: &Frame) -> Vec<f32> {
    let small = downsample(frame, KEY_W, KEY_H);
    let grey: Vec<f32> = small
        .rgb
        .chunks_exact(3)
        .map(|p| 0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2]))
        .collect();
    let mean = grey.iter().sum::<f32>() / grey.len() as f32;
    grey.into_iter().map(|g| g - mean).collect()
}

/// Mean squared difference of `a` against `b` shifted by `dx` columns, over the overlap.
fn shifted_difference(a: &[f32], b: &[f32], dx: i32) -> f32 {
    let (w, h) = (KEY_W as i32, KEY_H as i32);
    let (mut sum, mut n) = (0.0_f32, 0_u32);
    for y in 0..h {
        for x in 0.max(-dx)..w.min(w - dx) {
            let d = a[(y * w + x) as usize] - b[(y * w + x + dx) as usize];
            sum += d * d;
            n += 1;
        }
    }
    sum / n.max(1) as f32
}

/// Teaches a route: `pilot` flies `world` under `config` with `sensor`, and a keyframe is
/// kept every `spacing_m` of path.
pub fn teach(
    world: &World,
    config: EpisodeConfig,
    pilot: PilotProfile,
    sensor: &mut dyn Sensor,
    hfov_deg: f32,
    spacing_m: f32,
) -> Result<Route, RunError> {
    let mut keyframes = Vec::new();
    let mut next_at = 0.0;
    let mut keep = EachStep(|s: &StepView<'_>| -> Result<(), HookError> {
        if let Some(frame) = s.frame
            && s.record.distance_m >= next_at
        {
            keyframes.push(Keyframe {
                image: key_image(frame),
                position: s.record.position,
                command_dps: s.record.executed_dps,
            });
            next_at = s.record.distance_m + spacing_m;
        }
        Ok(())
    });
    let map = world.spec.to_string();
    FlightRun::new(world, &map, config)
        .pilot(Pilot::new(pilot, 0))
        .sensor(sensor)
        .hook(&mut keep)
        .run()?;
    Ok(Route {
        keyframes,
        hfov_deg,
    })
}

/// Repeats a taught route.
pub struct TeachRepeat {
    route: Route,
    /// Gain from heading error to yaw rate, 1/s.
    pub gain: f32,
    at: usize,
    processing_ms: Option<f32>,
}

impl TeachRepeat {
    /// A controller that repeats `route` from its start.
    pub fn new(route: Route) -> Self {
        Self {
            route,
            gain: 1.5,
            at: 0,
            processing_ms: None,
        }
    }

    /// The index of the keyframe matched last.
    pub fn matched(&self) -> usize {
        self.at
    }
}

impl Controller for TeachRepeat {
    fn name(&self) -> &str {
        "teach-repeat"
    }

    fn command(&mut self, obs: &Observation<'_>) -> f32 {
        let Some(frame) = obs.frame else { return 0.0 };
        let keys = &self.route.keyframes;
        if keys.is_empty() {
            return 0.0;
        }
        let start = Instant::now();
        let image = key_image(frame);
        let lo = self.at.saturating_sub(SEARCH_BEHIND);
        let hi = (self.at + SEARCH_AHEAD).min(keys.len() - 1);
        let best = (lo..=hi)
            .min_by(|&a, &b| {
                let da = shifted_difference(&image, &keys[a].image, 0);
                let db = shifted_difference(&image, &keys[b].image, 0);
                da.total_cmp(&db)
            })
            .unwrap_or(self.at);
        self.at = best.max(self.at);
        let key = &keys[self.at];
        let shift = (-MAX_SHIFT..=MAX_SHIFT)
            .min_by(|&a, &b| {
                shifted_difference(&image, &key.image, a)
                    .total_cmp(&shifted_difference(&image, &key.image, b))
            })
            .unwrap_or(0);
        // A best shift of −d columns means the scene moved d columns right of where the
        // keyframe had it: the UAV is turned that far left of the route, so turn right.
        let deg_per_px = self.route.hfov_deg / KEY_W as f32;
        let heading_error_deg = -(shift as f32) * deg_per_px;
        self.processing_ms = Some(start.elapsed().as_secs_f32() * 1e3);
        key.command_dps - self.gain * heading_error_deg
    }

    fn reset(&mut self) {
        self.processing_ms = None;
    }

    fn explain(&self) -> Option<Explanation> {
        Some(Explanation {
            processing_ms: self.processing_ms?,
            ..Explanation::default()
        })
    }
}
