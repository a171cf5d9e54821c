//! Inspecting recordings: reading them back, merging flights for comparison, and (with
//! the `viewer` feature) the embedded Rerun viewer.

mod merge;
mod read;

pub use merge::{Merge, MergeError, MergedFlight};
pub use read::{ReadError, Recording};
