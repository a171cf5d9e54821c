//! Intervention-based DAgger (the paper's section 3.3): the loop, its append-only data set
//! and what each controller type retrains.

mod dataset;
mod learner;
mod run;
mod timing;

pub use dataset::{
    CHUNK_EXT, Chunk, ChunkHeader, DataSample, DatasetError, SampleMeta, chunk_path, read_all,
    read_chunk, write_chunk,
};
pub use learner::{ControllerKind, LearnError, Learner, TrainReport, TrainingBudget};
pub use run::{
    DaggerConfig, DaggerError, IterationReport, Mode, Progress, RunOptions, dataset_dir, run,
    weights_dir,
};
pub use timing::{TimedCamera, Timings};
