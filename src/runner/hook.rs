//! What callers add to a flight, step by step: perturbations of the command flown
//! (behavioural-cloning bursts) and whatever they keep from each step (data set samples,
//! keyframes, a progress bar, a step log).

use crate::episode::StepRecord;
use crate::observation::Frame;
use crate::policy::Controller;

/// An error a hook returns; it ends the flight (what was recorded is kept).
pub type HookError = Box<dyn std::error::Error + Send + Sync>;

/// One step as a hook sees it, after the step.
pub struct StepView<'s> {
    /// What the step emitted.
    pub record: &'s StepRecord,
    /// The frame the step observed (none without a sensor).
    pub frame: Option<&'s Frame>,
    /// The agent, if one flies: its features and processing time describe this step's
    /// frame, also on a step that ended in a respawn.
    pub agent: Option<&'s dyn Controller>,
}

/// Something that takes part in every step of a flight.
pub trait StepHook {
    /// Added to the command flown at step `step`, deg/s (the flown command is clamped to
    /// the yaw-rate limit; default: nothing).
    fn perturbation_dps(&mut self, step: u64) -> f32 {
        let _ = step;
        0.0
    }

    /// What a person steers at step `step`, deg/s, on a flight with a person at the stick
    /// (`FlightRun::person`): while some, they fly (default: hands off).
    fn stick_dps(&mut self, step: u64) -> Option<f32> {
        let _ = step;
        None
    }

    /// Called after each step.
    fn after_step(&mut self, step: &StepView<'_>) -> Result<(), HookError>;
}

/// A hook from a closure run after each step.
pub struct EachStep<F>(pub F);

impl<F: FnMut(&StepView<'_>) -> Result<(), HookError>> StepHook for EachStep<F> {
    fn after_step(&mut self, step: &StepView<'_>) -> Result<(), HookError> {
        (self.0)(step)
    }
}
