//! `Sensor`: what the step loop observes the world through.

use crate::camera::Frame;
use crate::flight::FlightState;
use crate::world::World;

/// Anything that turns the UAV's pose into a camera frame.
pub trait Sensor {
    /// Renders what the camera sees from `state`.
    fn observe(&mut self, world: &World, state: &FlightState) -> Frame;
    /// Share of the last observed frame that shows water, 0–1, when the sensor knows it
    /// (tags failures with "no river in view").
    fn water_in_view(&self) -> Option<f32> {
        None
    }
}
