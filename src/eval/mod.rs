//! Evaluation beyond the metrics of one flight (`episode::FlightMetrics`): the
//! statistics, the behavioural-cloning and teach-and-repeat baselines, and map similarity.

mod baseline;
mod similarity;
mod stats;
mod teach_repeat;

pub use baseline::{BaselineError, BaselineTrial, baseline_table, fly_baseline};
pub use similarity::{FrameSimilarity, compare_maps};
pub use stats::{MeanStd, Welch, hedges_g, mean_std, pearson, poisson_interval, welch_t_test};
pub use teach_repeat::{Keyframe, Route, TeachRepeat, teach};
