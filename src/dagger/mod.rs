//! Learning from a pilot (the paper's section 3.3): expert demonstrations for behavioural
//! cloning (`demos`) and frames for the β-VAE (`views`), steps kept as samples
//! (`samples`), the append-only data set (`dataset`), what each controller kind retrains
//! (`learner`; a user's own command for ONNX controllers: `trainer`), `rivernav train`
//! (`cloning`), and the intervention-based DAgger loop (`run`), with a simulated pilot or
//! a person flying live (`person`); the data set exported as LeRobot's (`lerobot`).

mod cloning;
mod dataset;
mod demos;
mod learner;
mod lerobot;
mod person;
mod run;
mod samples;
mod timing;
mod trainer;
mod views;

pub use cloning::{CloneOptions, VAE_MAX_EPOCHS, clone_expert, train_vae_on_views};
pub use dataset::{
    CHUNK_EXT, Chunk, ChunkHeader, DataSample, DatasetError, SampleMeta, chunk_path, read_all,
    read_chunk, write_chunk,
};
pub use demos::{DemoParams, collect_demos};
pub use learner::{LearnError, Learner, TrainReport, TrainingBudget};
pub use lerobot::{LEROBOT_VERSION, LeRobotError, LeRobotSummary, export_lerobot};
pub use person::Person;
pub use run::{
    DaggerConfig, DaggerError, IterationReport, Mode, Progress, RunOptions, Starts, dataset_dir,
    run, weights_dir,
};
pub use samples::{Keep, SampleKeeper, label_roughness};
pub use timing::{TimedCamera, Timings};
pub use trainer::{TrainerCommand, TrainerError};
pub use views::collect_views;
