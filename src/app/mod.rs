//! The live pilot app (`rivernav pilot`, `dagger --pilot human`): a window on its own
//! thread shows the camera, a HUD and a small map while the flight runs on the caller's
//! thread at the paper's 10 Hz. A person takes over by steering (arrow keys, A/D or a
//! gamepad stick) and gives control back by letting go.
//!
//! The two threads share only `Controls` (what the person does) and a channel of
//! `Update`s (what the flight did); the flight reaches the window through a `LiveHook`,
//! one per flight, so every flight rivernav flies (DAgger's too) can be flown live.

mod controls;
mod hook;
#[cfg(feature = "viewer")]
mod input;
#[cfg(feature = "viewer")]
mod minimap;
mod person;
mod stats;
#[cfg(feature = "viewer")]
mod window;

pub use controls::{Controls, SPEEDS, State};
pub use hook::{FlightInfo, LiveHook, LivePort, LiveStep, Stop, Update};
pub use stats::Percentiles;
#[cfg(feature = "viewer")]
pub use window::{AppError, WindowOptions, WindowReport, open};
