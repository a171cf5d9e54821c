//! Rerun recordings: the schema, prepared layouts, and writers for maps and flights.
//! The only layer (with `inspect`) that imports rerun.

mod blueprint;
mod colors;
mod compare;
mod file;
mod flight;
mod flight_file;
mod images;
mod map;
mod replay;
pub mod schema;

pub use blueprint::replay_blueprint;
pub use blueprint::{Views, compare_blueprint, flight_blueprint, hotspots_blueprint};
pub use compare::{log_summary_table, summary_table};
pub use file::{OutputError, PendingFile, partial_path, write_atomically};
pub use flight::FlightRecorder;
pub use flight_file::{FlightFile, FlightFileSpec};
pub use images::{ImageWriter, heatmap_png, jpeg};
pub use map::{log_map, map_xy};
pub use replay::ReplayRecorder;

use std::path::{Path, PathBuf};

use rerun::RecordingStream;

/// A recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The output path is unusable.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The rerun stream failed.
    #[error("recording stream: {0}")]
    Stream(#[from] rerun::RecordingStreamError),
    /// Data could not be serialised.
    #[error("recording data: {0}")]
    Serialize(#[from] rerun::SerializationError),
    /// An image could not be encoded.
    #[error("encoding images: {0}")]
    Encode(String),
    /// Metadata could not be serialised.
    #[error("recording metadata: {0}")]
    Meta(String),
    /// The stream could not be flushed to disk.
    #[error("flushing '{}': {reason}", path.display())]
    Flush {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// An `.rrd` file being written: a rerun stream into `NAME.partial`, renamed on `finish`.
pub struct RrdFile {
    /// The stream to log into.
    pub stream: RecordingStream,
    file: PendingFile,
}

impl RrdFile {
    /// Creates `path` (as `path.partial` until finished) with a layout.
    pub fn create(
        path: &Path,
        blueprint: rerun::blueprint::Blueprint,
    ) -> Result<Self, RecordError> {
        let file = PendingFile::create(path)?;
        let stream = rerun::RecordingStreamBuilder::new(schema::APP_ID)
            .with_blueprint(blueprint)
            .save(file.partial_path())?;
        // Write the layout first, so that a viewer opening the file (or a cut copy of it)
        // lays it out from the first frame.
        stream.flush_blocking().map_err(|e| RecordError::Flush {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Ok(Self { stream, file })
    }

    /// Flushes everything and moves the file to its final name.
    pub fn finish(self) -> Result<PathBuf, RecordError> {
        self.stream
            .flush_blocking()
            .map_err(|e| RecordError::Flush {
                path: self.file.path().to_path_buf(),
                reason: e.to_string(),
            })?;
        drop(self.stream);
        Ok(self.file.commit()?)
    }
}
