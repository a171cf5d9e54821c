//! `Sensor`: what the step loop observes the world through.

use super::Frame;
use crate::flight::FlightState;
use crate::world::World;

/// Why a sensor could not observe (the camera's own error, boxed so that this module
/// needs no renderer).
pub type SensorError = Box<dyn std::error::Error + Send + Sync>;

/// Anything that turns the UAV's pose into a camera frame.
pub trait Sensor {
    /// Renders what the camera sees from `state`; on failure a blank frame, with the error
    /// kept for `take_error`.
    fn observe(&mut self, world: &World, state: &FlightState) -> Frame;
    /// Share of the last observed frame that shows water, 0–1, when the sensor knows it
    /// (tags failures with "no river in view").
    fn water_in_view(&self) -> Option<f32> {
        None
    }
    /// The error behind the last blank frame, once.
    fn take_error(&mut self) -> Option<SensorError> {
        None
    }
}
