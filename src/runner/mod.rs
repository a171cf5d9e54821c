//! The flight runner: one flight from setup to summary, above the step loop (`episode`)
//! and the recordings (`record`). It owns what every flight needs: explanations only when
//! recording, a camera failure ending the flight with an event, finishing the recording,
//! and the metrics. Callers add per-step hooks for what they keep (samples, keyframes,
//! step logs) and for perturbation bursts.

mod flight_run;
mod hook;
mod recording;
mod scenario;

pub use flight_run::{FlightRun, Flown, RunError};
pub use hook::{EachStep, HookError, StepHook, StepView};
pub use recording::RecordInto;
pub use scenario::Scenario;
