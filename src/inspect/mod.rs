//! Inspecting recordings: reading them back, merging flights for comparison, and (with
//! the `viewer` feature) the embedded Rerun viewer.

mod merge;
mod read;
#[cfg(feature = "viewer")]
mod viewer;

pub use merge::{Merge, MergeError, MergedFlight};
pub use read::{ReadError, Recording};
#[cfg(feature = "viewer")]
pub use viewer::{ViewError, ViewOptions, ViewReport, has_display, view};
