//! What a controller is given: the camera `Frame`, the `Sensor` that makes it, and the
//! `Observation` of one control step. A neutral layer, so that the renderer, the
//! controllers (rivernav's own and outside ones) and the step loop share these types
//! without importing each other.

mod frame;
mod sensor;
mod synthetic;

pub use frame::Frame;
pub use sensor::{Sensor, SensorError};
pub use synthetic::synthetic_frames;

/// What a controller is given each control step: the camera alone, never the map.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Time since the flight began, s.
    pub t_s: f32,
    /// The camera frame, when the episode has a camera.
    pub frame: Option<&'a Frame>,
}
