//! One flight in a file of its own: the flight layout, the map with its top-down view, and
//! the flight, renamed into place when finished (the DAgger and study flights use it).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{FlightRecorder, RecordError, RrdFile, flight_blueprint, log_map};
use crate::episode::Summary;
use crate::observation::Frame;
use crate::policy::Views;
use crate::world::World;

/// A flight being recorded into `PATH` (as `PATH.partial` until `finish`).
pub struct FlightFile {
    file: RrdFile,
    recorder: FlightRecorder,
}

/// What a flight's file shows besides the flight itself.
pub struct FlightFileSpec<'a, M: Serialize> {
    /// The flight's id (its entity subtree and its name in the layout).
    pub id: &'a str,
    /// Which views the layout has.
    pub views: Views,
    /// The world flown.
    pub world: &'a World,
    /// The rendered top-down view of the world, beneath the map.
    pub topdown: Option<&'a Frame>,
    /// The re-simulation metadata.
    pub meta: &'a M,
    /// The camera's horizontal field of view, deg (for the frustum on the map).
    pub hfov_deg: f32,
}

impl FlightFile {
    /// Creates `path` (and its folder) with the layout and the map, ready for the
    /// flight's steps.
    pub fn create<M: Serialize>(
        path: &Path,
        spec: &FlightFileSpec<'_, M>,
    ) -> Result<Self, RecordError> {
        let file = RrdFile::create_in_new_folder(path, flight_blueprint(spec.id, spec.views))?;
        log_map(&file.stream, spec.world, spec.topdown)?;
        let recorder = FlightRecorder::new(&file.stream, spec.id, spec.meta, spec.hfov_deg)?;
        Ok(Self { file, recorder })
    }

    /// The flight's recorder, to add its steps to.
    pub fn recorder(&mut self) -> &mut FlightRecorder {
        &mut self.recorder
    }

    /// Writes the path, failures and summary, flushes, and moves the file into place.
    pub fn finish(self, summary: &Summary) -> Result<PathBuf, RecordError> {
        self.recorder.finish(summary)?;
        self.file.finish()
    }
}
