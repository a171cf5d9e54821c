//! The visual teach-and-repeat baseline of the paper's Fig. 18. Teach: a pilot flies a
//! route and a keyframe (a small grey image), the pose, the distance along the route and
//! the command flown are stored every metre. Repeat: the repeater tracks its position
//! along the route: it dead-reckons from its fixed forward speed and corrects the estimate
//! whenever a frame matches a keyframe near it (normalised cross-correlation over a few
//! horizontal shifts, above a threshold calibrated on the taught route itself). It
//! replays the route's command at its position and steers out the matched shift (a
//! heading error). When no keyframe has matched for `lost_after_s`, it declares itself
//! lost and stops.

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
/// The route searched around the position estimate, m behind and ahead.
const SEARCH_BEHIND_M: f32 = 2.0;
const SEARCH_AHEAD_M: f32 = 6.0;
/// Horizontal shifts tried, pixels of the keyframe image.
const MAX_SHIFT: i32 = 8;
/// Keyframes apart whose similarity stands for "another place" in the calibration.
const ELSEWHERE_KEYFRAMES: usize = 30;

/// One stored place along the taught route.
#[derive(Debug, Clone)]
pub struct Keyframe {
    /// Grey image, `KEY_W × KEY_H`, zero mean.
    pub image: Vec<f32>,
    /// Where it was taken, world frame, m.
    pub position: [f32; 3],
    /// Path length flown from the route's start to it, m.
    pub route_m: f32,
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
    /// The similarity (normalised cross-correlation) above which a frame matches a
    /// keyframe: halfway between the median similarity of neighbouring keyframes (the same
    /// place, a metre on) and that of keyframes 30 apart (another place on the route).
    pub match_threshold: f32,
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

/// Normalised cross-correlation of `a` against `b` shifted by `dx` columns, over the
/// overlap: 1 for the same image, about 0 for unrelated ones.
fn similarity(a: &[f32], b: &[f32], dx: i32) -> f32 {
    let (w, h) = (KEY_W as i32, KEY_H as i32);
    let (mut ab, mut aa, mut bb) = (0.0_f32, 0.0_f32, 0.0_f32);
    for y in 0..h {
        for x in 0.max(-dx)..w.min(w - dx) {
            let (p, q) = (a[(y * w + x) as usize], b[(y * w + x + dx) as usize]);
            ab += p * q;
            aa += p * p;
            bb += q * q;
        }
    }
    ab / (aa * bb).sqrt().max(1e-6)
}

/// The best horizontal shift of `a` against `b`, with its similarity.
fn best_shift(a: &[f32], b: &[f32]) -> (i32, f32) {
    (-MAX_SHIFT..=MAX_SHIFT)
        .map(|dx| (dx, similarity(a, b, dx)))
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .unwrap_or((0, 0.0))
}

fn median(mut v: Vec<f32>) -> Option<f32> {
    v.sort_by(f32::total_cmp);
    v.get(v.len() / 2).copied()
}

/// The match threshold of a route (see `Route::match_threshold`).
fn calibrate(keys: &[Keyframe]) -> f32 {
    let pairs = |apart: usize| -> Vec<f32> {
        keys.iter()
            .zip(keys.iter().skip(apart))
            .map(|(a, b)| best_shift(&a.image, &b.image).1)
            .collect()
    };
    let same = median(pairs(1)).unwrap_or(1.0);
    let elsewhere = median(pairs(ELSEWHERE_KEYFRAMES)).unwrap_or(0.0);
    0.5 * (same + elsewhere)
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
                route_m: s.record.distance_m,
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
        match_threshold: calibrate(&keyframes),
        keyframes,
        hfov_deg,
    })
}

/// Repeats a taught route.
pub struct TeachRepeat {
    route: Route,
    /// Gain from heading error to yaw rate, 1/s.
    pub gain: f32,
    /// The UAV's forward speed, m/s, for dead reckoning between matches.
    pub speed_mps: f32,
    /// Time without a match after which it is lost, s.
    pub lost_after_s: f32,
    /// The keyframe it is at.
    at: usize,
    /// The last position fix: distance along the route, m, and when, s.
    fix: (f32, f32),
    /// Take the next frame's time as a fix at the current keyframe (at the start, and
    /// after a respawn, which puts the UAV back where it was).
    refix: bool,
    lost: Option<String>,
    processing_ms: Option<f32>,
}

impl TeachRepeat {
    /// A controller that repeats `route` from its start.
    pub fn new(route: Route) -> Self {
        Self {
            route,
            gain: 1.5,
            speed_mps: crate::flight::FlightParams::default().speed_mps,
            lost_after_s: 2.0,
            at: 0,
            fix: (0.0, 0.0),
            refix: true,
            lost: None,
            processing_ms: None,
        }
    }
}

impl Controller for TeachRepeat {
    fn name(&self) -> &str {
        "teach-repeat"
    }

    fn command(&mut self, obs: &Observation<'_>) -> f32 {
        let Some(frame) = obs.frame else { return 0.0 };
        let keys = &self.route.keyframes;
        if keys.is_empty() || self.lost.is_some() {
            return 0.0;
        }
        let start = Instant::now();
        let image = key_image(frame);
        if self.refix {
            self.fix = (keys[self.at].route_m, obs.t_s);
            self.refix = false;
        }
        let (fix_m, fix_t) = self.fix;
        let estimate_m = fix_m + self.speed_mps * (obs.t_s - fix_t);
        let lo = keys.partition_point(|k| k.route_m < estimate_m - SEARCH_BEHIND_M);
        let hi = keys
            .partition_point(|k| k.route_m <= estimate_m + SEARCH_AHEAD_M)
            .max(lo + 1)
            .min(keys.len());
        let lo = lo.min(hi - 1);
        let (best, (shift, score)) = (lo..hi)
            .map(|i| (i, best_shift(&image, &keys[i].image)))
            .max_by(|a, b| a.1.1.total_cmp(&b.1.1))
            .unwrap_or((lo, (0, 0.0)));
        let shift = if score >= self.route.match_threshold {
            self.at = best;
            self.fix = (keys[best].route_m, obs.t_s);
            shift
        } else {
            // No match: fly on by dead reckoning, at the keyframe nearest the estimate.
            self.at = keys
                .partition_point(|k| k.route_m < estimate_m)
                .min(keys.len() - 1);
            if obs.t_s - fix_t > self.lost_after_s {
                self.lost = Some(format!(
                    "lost track: no keyframe matched (similarity ≥ {:.2}) for {:.1} s, about {estimate_m:.0} m along the taught route",
                    self.route.match_threshold,
                    obs.t_s - fix_t
                ));
            }
            best_shift(&image, &keys[self.at].image).0
        };
        // A best shift of −d columns means the scene moved d columns right of where the
        // keyframe had it: the UAV is turned that far left of the route, so turn right.
        let deg_per_px = self.route.hfov_deg / KEY_W as f32;
        let heading_error_deg = -(shift as f32) * deg_per_px;
        self.processing_ms = Some(start.elapsed().as_secs_f32() * 1e3);
        keys[self.at].command_dps - self.gain * heading_error_deg
    }

    fn reset(&mut self) {
        self.refix = true;
        self.processing_ms = None;
    }

    fn explain(&self) -> Option<Explanation> {
        Some(Explanation {
            processing_ms: self.processing_ms?,
            ..Explanation::default()
        })
    }

    fn gave_up(&self) -> Option<String> {
        self.lost.clone()
    }
}
