//! Inspecting recordings: reading them back, merging flights for comparison, and (with
//! the `viewer` feature) the embedded Rerun viewer.

#[cfg(feature = "viewer")]
mod follow;
mod hotspots;
mod merge;
mod read;
#[cfg(feature = "viewer")]
mod viewer;

pub use hotspots::{
    FoundFailure, Hotspot, HotspotError, HotspotReport, analyse, find_recordings, map_entity,
};
pub use merge::{Merge, MergeError, MergedFlight};
pub use read::Stamp;
pub use read::{ReadError, Recording};
#[cfg(feature = "viewer")]
pub use viewer::{ViewError, ViewOptions, ViewReport, has_display, take_screenshot, view};
