//! One flight, step by step: the configuration it starts from, the step loop (`Episode`,
//! the paper's Fig. 9), what each step emits (`StepRecord`), what a flight adds up to
//! (`Summary`), and the paper's metrics over the steps (`FlightMetrics`), defined once.
//! No I/O: the flight runner (`runner`) drives it and writes what it emits.

mod branch;
mod config;
#[allow(clippy::module_inception)]
mod episode;
mod metrics;
mod step;

pub use branch::{Branch, Successor};
pub use config::{BranchMeta, EpisodeConfig, FlightMeta, OnFailure, Start, random_start_m};
pub use episode::{CLEARANCE_REACH_M, Episode, spawn_state};
pub use metrics::{FlightMetrics, MetricsBuilder, combine};
pub use step::{Event, StepRecord, Summary};
