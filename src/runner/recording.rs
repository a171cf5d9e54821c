//! Where a flight's recording goes: into an open recording beside other flights, or into
//! a file of its own, laid out with the map.

use std::path::PathBuf;

use rerun::RecordingStream;

use crate::camera::{Camera, CameraError};
use crate::episode::{FlightMeta, Summary};
use crate::observation::Frame;
use crate::policy::Views;
use crate::record::{FlightFile, FlightFileSpec, FlightRecorder, RecordError};
use crate::world::World;

/// The longer side of the top-down map beneath a recording's map view, pixels.
pub(super) const TOPDOWN_PX: u32 = 2048;

/// Where a flight is recorded.
pub enum RecordInto<'a> {
    /// Into an open recording (a comparison's flights share one; the caller lays it out
    /// and logs the map).
    Stream {
        /// The recording.
        stream: &'a RecordingStream,
        /// The flight's id (its entity subtree).
        id: String,
        /// The camera's horizontal field of view, deg (the frustum on the map).
        hfov_deg: f32,
    },
    /// Into a file of its own (`NAME.partial` until the flight is finished), with the
    /// flight's layout and the map.
    File {
        /// The file.
        path: PathBuf,
        /// The flight's id.
        id: String,
        /// The rendered top-down view beneath the map.
        topdown: Frame,
        /// The camera's horizontal field of view, deg.
        hfov_deg: f32,
        /// Written in half-second blocks for a viewer following it (`RecordInto::live`).
        live: bool,
    },
}

impl<'a> RecordInto<'a> {
    /// A file of its own at `path` for flight `id` over `world`, with `camera`'s top-down
    /// view of it and field of view.
    pub fn file(
        path: PathBuf,
        id: &str,
        camera: &mut Camera,
        world: &World,
    ) -> Result<Self, CameraError> {
        Ok(RecordInto::File {
            path,
            id: id.to_string(),
            topdown: camera.topdown(world, TOPDOWN_PX)?,
            hfov_deg: camera.params().hfov_deg,
            live: false,
        })
    }

    /// The same, written in half-second blocks so that a viewer following the file
    /// (`rivernav view --follow`) shows the flight as it is flown.
    pub fn live(self) -> Self {
        match self {
            RecordInto::File {
                path,
                id,
                topdown,
                hfov_deg,
                ..
            } => RecordInto::File {
                path,
                id,
                topdown,
                hfov_deg,
                live: true,
            },
            stream => stream,
        }
    }

    /// Starts recording a flight over `world` that shows `views`.
    pub(crate) fn start(
        self,
        world: &World,
        meta: &FlightMeta,
        views: Views,
    ) -> Result<Sink, RecordError> {
        Ok(match self {
            RecordInto::Stream {
                stream,
                id,
                hfov_deg,
            } => Sink::Stream(FlightRecorder::new(stream, &id, meta, hfov_deg)?),
            RecordInto::File {
                path,
                id,
                topdown,
                hfov_deg,
                live,
            } => {
                let mut file = FlightFile::create(
                    &path,
                    &FlightFileSpec {
                        id: &id,
                        views,
                        world,
                        topdown: Some(&topdown),
                        meta,
                        hfov_deg,
                    },
                )?;
                if live {
                    file.recorder().set_live();
                }
                Sink::File(file)
            }
        })
    }
}

/// A flight being recorded.
pub(crate) enum Sink {
    Stream(FlightRecorder),
    File(FlightFile),
}

impl Sink {
    pub(crate) fn recorder(&mut self) -> &mut FlightRecorder {
        match self {
            Sink::Stream(r) => r,
            Sink::File(f) => f.recorder(),
        }
    }

    /// Writes the path, failures and summary; a file of its own is moved into place and
    /// its path returned.
    pub(crate) fn finish(self, summary: &Summary) -> Result<Option<PathBuf>, RecordError> {
        match self {
            Sink::Stream(r) => r.finish(summary).map(|()| None),
            Sink::File(f) => f.finish(summary).map(Some),
        }
    }
}
