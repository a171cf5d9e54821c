//! MCAP out and in. `export_flight` writes a flight recording as MCAP with Foxglove's
//! protobuf schemas (frames, pose, events, yaw rates), so it opens in Foxglove, Lichtblick
//! and Rerun. `replay` runs a controller over the image stream of any MCAP file (Foxglove
//! protobuf or ROS 2 CDR images) into a recording laid out like a flight.

mod decode;
mod export;
mod replay;
mod source;

pub use decode::{FRAME_HEIGHT, FRAME_WIDTH, decode_frame, to_controller_size};
pub use export::{ExportReport, YawRates, export_flight};
pub use replay::{ReplayOptions, ReplayReport, SkippedFrame, replay};
pub use source::{ImageKind, ImageTopic, McapSource, Message};

use std::path::PathBuf;

use crate::files::FileError;
use crate::inspect::ReadError;
use crate::record::RecordError;

/// An MCAP file that cannot be read, replayed or written.
#[derive(Debug, thiserror::Error)]
pub enum McapError {
    /// The file cannot be opened or read.
    #[error("cannot read '{}'", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Not an MCAP file, or corrupt before its first message.
    #[error("'{}' is not a readable MCAP file: {reason}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// No channel carries images in a format rivernav reads.
    #[error("'{}' has no image topic (rivernav reads {}); its channels: {channels}", path.display(), ImageKind::SUPPORTED)]
    NoImageTopic {
        /// The file.
        path: PathBuf,
        /// Its channels, with schema and encoding.
        channels: String,
    },
    /// Several image topics and none chosen.
    #[error("'{}' has several image topics: {topics}; choose one with --topic", path.display())]
    SeveralImageTopics {
        /// The file.
        path: PathBuf,
        /// The image topics.
        topics: String,
    },
    /// The topic asked for is not in the file.
    #[error("'{}' has no topic '{topic}'; its image topics: {topics}", path.display())]
    UnknownTopic {
        /// The file.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
        /// The image topics there are.
        topics: String,
    },
    /// The topic asked for carries something rivernav cannot read as images.
    #[error("topic '{topic}' of '{}' is {what}, not images rivernav reads ({}); its image topics: {topics}", path.display(), ImageKind::SUPPORTED)]
    NotAnImageTopic {
        /// The file.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
        /// Its schema and encoding.
        what: String,
        /// The image topics there are.
        topics: String,
    },
    /// Every frame of the topic was skipped (or it has none).
    #[error("no frame of topic '{topic}' in '{}' could be replayed: {reason}", path.display())]
    NoFrames {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Why (the first frame's problem, or that there are none).
        reason: String,
    },
    /// The recording to export holds no flight, or several and none was chosen.
    #[error("'{}': {reason}", path.display())]
    Flight {
        /// The recording.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The MCAP file could not be written.
    #[error("writing '{}': {reason}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The recording to export cannot be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The output path is unusable.
    #[error(transparent)]
    Output(#[from] FileError),
    /// The replay's recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
}
