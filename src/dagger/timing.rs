//! Where a DAgger unit's wall time goes: rendering, features, inference, the rest of the
//! simulation (flight, pilot, checks), retraining and I/O.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::camera::Camera;

use crate::flight::FlightState;
use crate::observation::{Frame, Sensor};
use crate::world::World;

/// Seconds spent per activity.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Rendering camera frames.
    pub render_s: f64,
    /// Extracting hand-made features outside a controller (the pilot's own flights).
    pub features_s: f64,
    /// The controller's processing (for ridge, its feature extraction included).
    pub inference_s: f64,
    /// Flight dynamics, the pilot, failure checks and sample keeping.
    pub simulation_s: f64,
    /// Retraining.
    pub training_s: f64,
    /// Reading and writing the data set, weights and recordings.
    pub io_s: f64,
}

impl Timings {
    /// The sum.
    pub fn total_s(&self) -> f64 {
        self.render_s
            + self.features_s
            + self.inference_s
            + self.simulation_s
            + self.training_s
            + self.io_s
    }

    /// Adds `other` in.
    pub fn add(&mut self, other: &Timings) {
        self.render_s += other.render_s;
        self.features_s += other.features_s;
        self.inference_s += other.inference_s;
        self.simulation_s += other.simulation_s;
        self.training_s += other.training_s;
        self.io_s += other.io_s;
    }
}

/// A camera that counts the time it takes to render.
pub struct TimedCamera<'c> {
    /// The camera timed.
    pub camera: &'c mut Camera,
    /// Seconds spent rendering so far.
    pub seconds: f64,
}

impl Sensor for TimedCamera<'_> {
    fn observe(&mut self, world: &World, state: &FlightState) -> Frame {
        let t = Instant::now();
        let frame = self.camera.observe(world, state);
        self.seconds += t.elapsed().as_secs_f64();
        frame
    }

    fn water_in_view(&self) -> Option<f32> {
        self.camera.water_in_view()
    }
}
