//! rivernav: vision-based UAV navigation in riverine worlds, after "Vision-Based 2D
//! Navigation of UAVs in Riverine Environments with Imitation Learning".
//!
//! Data flows one way: `world` → `camera` → `policy` (the controller) → `flight` →
//! `episode` (the step loop) → `runner` (one whole flight) → `record` (Rerun). The core
//! (`world`, `flight`, `failure`, `pilot`) knows nothing of rendering, learning, rerun or
//! the command line; ARCHITECTURE.md draws the layers, and `tests/architecture.rs` checks
//! that no module imports one below it in them.
#![warn(missing_docs)]

pub mod app;
pub mod bench;
pub mod camera;
pub mod cpu;
pub mod dagger;
pub mod episode;
pub mod errors;
pub mod eval;
pub mod experiment;
pub mod failure;
pub mod features;
pub mod files;
pub mod flight;
pub mod inspect;
pub mod mcap;
pub mod memory;
pub mod nets;
pub mod observation;
pub mod pilot;
pub mod policy;
pub mod record;
pub mod refly;
pub mod runner;
pub mod seed;
pub mod threads;
pub mod world;

/// The crate version, written into every recording and model file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
