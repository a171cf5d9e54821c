//! Controllers: from what the camera sees to a yaw-rate command.

mod explanation;

pub use explanation::{Explanation, Heatmap};

use crate::camera::Frame;

/// What a controller is given each control step: the camera alone, never the map.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Time since the flight began, s.
    pub t_s: f32,
    /// The camera frame, when the episode has a camera.
    pub frame: Option<&'a Frame>,
}

/// A vision controller.
pub trait Controller {
    /// Short name for summaries and recordings (`ridge`, `e2e`, `vae`, `straight`).
    fn name(&self) -> &str;
    /// The yaw-rate command for this step, deg/s (the episode clamps it to the limit).
    fn command(&mut self, obs: &Observation<'_>) -> f32;
    /// Forgets state kept from earlier frames (after a respawn).
    fn reset(&mut self) {}
    /// How the last command came about (processing time, attention, reconstruction).
    fn explain(&self) -> Option<Explanation> {
        None
    }
}

/// Flies a constant yaw rate whatever it sees: the paper's "no input" UAV, and a baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Straight {
    /// The constant command, deg/s.
    pub yaw_rate_dps: f32,
}

impl Controller for Straight {
    fn name(&self) -> &str {
        "straight"
    }
    fn command(&mut self, _obs: &Observation<'_>) -> f32 {
        self.yaw_rate_dps
    }
}
