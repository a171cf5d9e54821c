//! Evaluation: the paper's metrics, defined once, the statistics, the baselines and map
//! similarity the experiments use.

mod metrics;
mod similarity;
mod stats;
mod teach_repeat;

pub use metrics::{FlightMetrics, MetricsBuilder, combine};
pub use similarity::{FrameSimilarity, compare_maps};
pub use stats::{MeanStd, Welch, mean_std, welch_t_test};
pub use teach_repeat::{Keyframe, Route, TeachRepeat, teach};
