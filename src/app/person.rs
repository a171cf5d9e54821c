//! The app as DAgger's pilot: each of the run's flights opens in the window, paused until
//! the person presses Space.

use super::hook::{FlightInfo, LivePort};
use crate::camera::Camera;
use crate::dagger::Person;
use crate::flight::FlightParams;
use crate::runner::{HookError, StepHook};
use crate::world::World;

/// The map's size in the window, pixels.
const TOPDOWN_PX: u32 = 1024;

impl Person for LivePort {
    fn flight(
        &self,
        title: &str,
        world: &World,
        camera: &mut Camera,
        agent: Option<&str>,
    ) -> Result<Box<dyn StepHook>, HookError> {
        let (lo, hi) = world.bounds;
        let info = FlightInfo {
            title: title.to_string(),
            topdown: camera.topdown(world, TOPDOWN_PX)?,
            bounds: ([lo.x, lo.y], [hi.x, hi.y]),
            length_m: world.river.length_m,
            agent: agent.map(str::to_string),
            start_paused: true,
            recorded: None,
        };
        Ok(Box::new(
            self.flight(info, FlightParams::default().control_dt_s)?,
        ))
    }

    fn ended(&self, why: &str) {
        LivePort::ended(self, why);
    }
}
