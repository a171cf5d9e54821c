//! Rerun recordings: the schema, prepared layouts, and writers for maps and flights.
//! The only layer (with `inspect`) that imports rerun.

mod blueprint;
mod colors;
mod compare;
mod flight;
mod flight_file;
mod images;
mod layout;
mod map;
mod replay;
pub mod schema;

pub use blueprint::{compare_blueprint, flight_blueprint, hotspots_blueprint, replay_blueprint};
pub use compare::{log_summary_table, summary_table};
pub use flight::FlightRecorder;
pub use flight_file::{FlightFile, FlightFileSpec};
pub use images::{ImageWriter, heat_colour, heatmap_png, jpeg};
pub use map::{log_map, map_xy};
pub use replay::ReplayRecorder;

use std::path::{Path, PathBuf};

use rerun::RecordingStream;

use crate::files::{FileError, PendingFile};

/// A recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The output file could not be written.
    #[error(transparent)]
    File(#[from] FileError),
    /// The rerun stream failed.
    #[error("recording stream: {0}")]
    Stream(#[from] rerun::RecordingStreamError),
    /// Data could not be serialised.
    #[error("recording data: {0}")]
    Serialize(#[from] rerun::SerializationError),
    /// A camera frame could not be encoded as JPEG.
    #[error("encoding a frame as JPEG")]
    Jpeg(#[from] jpeg_encoder::EncodingError),
    /// A frame is larger than JPEG allows (65,535 pixels a side).
    #[error("a {width}×{height} frame is too large for JPEG")]
    FrameTooLarge {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// An image could not be encoded as PNG.
    #[error("encoding an image as PNG")]
    Png(#[from] image::ImageError),
    /// The image worker stopped before the flight ended (it panicked).
    #[error("the image encoder stopped early")]
    EncoderStopped,
    /// Metadata could not be serialised.
    #[error("recording metadata")]
    Meta(#[from] serde_json::Error),
    /// The stream could not be flushed to disk.
    #[error("flushing '{}'{}", path.display(), disk.as_ref().map(|d| format!(" ({d})")).unwrap_or_default())]
    Flush {
        /// The file.
        path: PathBuf,
        /// What is wrong with its file system, when the sink did not say.
        disk: Option<String>,
        /// Why.
        #[source]
        source: rerun::sink::SinkFlushError,
    },
}

impl RecordError {
    /// A failed flush of `path`, with what is wrong with its file system, if anything.
    pub fn flush(path: PathBuf, source: rerun::sink::SinkFlushError) -> Self {
        Self::Flush {
            disk: crate::files::disk_trouble(&path),
            path,
            source,
        }
    }
}

/// How a file's rows are gathered into chunks: up to 5 s or 8 MiB at a time, so a flight's
/// frames land in a few large chunks (rerun's default, 200 ms or 2 MiB, cut a flight into
/// thousands, which the viewer then reads slowly). The flight recorder's bulk columns come
/// in 10 s blocks (`flight::FLUSH_ROWS`) to match.
fn batching() -> rerun::log::ChunkBatcherConfig {
    rerun::log::ChunkBatcherConfig {
        flush_tick: std::time::Duration::from_secs(5),
        flush_num_bytes: 8 * 1024 * 1024,
        ..rerun::log::ChunkBatcherConfig::DEFAULT
    }
}

/// An `.rrd` file being written: a rerun stream into `NAME.partial`, renamed on `finish`.
pub struct RrdFile {
    /// The stream to log into.
    pub stream: RecordingStream,
    file: PendingFile,
}

impl RrdFile {
    /// Creates `path` (as `path.partial` until finished) with a layout; its folder must exist.
    pub fn create(
        path: &Path,
        blueprint: rerun::blueprint::Blueprint,
    ) -> Result<Self, RecordError> {
        Self::open(PendingFile::create(path)?, blueprint)
    }

    /// Like `create`, making the file's missing folders first.
    pub fn create_in_new_folder(
        path: &Path,
        blueprint: rerun::blueprint::Blueprint,
    ) -> Result<Self, RecordError> {
        Self::open(PendingFile::create_in_new_folder(path)?, blueprint)
    }

    fn open(
        file: PendingFile,
        blueprint: rerun::blueprint::Blueprint,
    ) -> Result<Self, RecordError> {
        let path = file.path().to_path_buf();
        let stream = rerun::RecordingStreamBuilder::new(schema::APP_ID)
            .batcher_config(batching())
            .save(file.partial_path())?;
        layout::send(&stream, &blueprint)?;
        // Write the layout first, so that a viewer opening the file (or a cut copy of it)
        // lays it out from the first frame.
        stream
            .flush_blocking()
            .map_err(|e| RecordError::flush(path.clone(), e))?;
        Ok(Self { stream, file })
    }

    /// Flushes everything and moves the file to its final name.
    pub fn finish(self) -> Result<PathBuf, RecordError> {
        self.stream
            .flush_blocking()
            .map_err(|e| RecordError::flush(self.file.path().to_path_buf(), e))?;
        drop(self.stream);
        Ok(self.file.commit()?)
    }
}
