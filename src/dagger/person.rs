//! A person as DAgger's pilot: each flight is flown live (the pilot app), and the steps the
//! person steers become the data set exactly as a simulated pilot's takeovers do.

use crate::camera::Camera;
use crate::runner::{HookError, StepHook};
use crate::world::World;

/// A person flying DAgger's flights live, instead of a simulated pilot.
pub trait Person: Sync {
    /// The hook that flies one flight live over `world` (`title` says which; `camera`
    /// draws the map the person sees; `agent` names the controller they watch, if any).
    fn flight(
        &self,
        title: &str,
        world: &World,
        camera: &mut Camera,
        agent: Option<&str>,
    ) -> Result<Box<dyn StepHook>, HookError>;

    /// The flight ended: `why`.
    fn ended(&self, why: &str);
}
