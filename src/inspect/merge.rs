//! Merging flights from existing recordings into one comparison recording.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use rerun::RecordingStream;

use super::read::{ReadError, Recording};
use crate::episode::Summary;
use crate::record::schema;

/// One flight taken from a source recording, under the id it gets in the merged one.
#[derive(Debug)]
pub struct MergedFlight {
    /// Id in the merged recording (the source id, suffixed with `-2`, `-3`… on a clash).
    pub id: String,
    /// Id in the source recording.
    pub source_id: String,
    /// Index of the source in `Merge::sources`.
    pub source: usize,
    /// Its outcome, as the source stored it.
    pub summary: Option<Summary>,
}

/// Flights read from several recordings, with the ids they will have when merged.
#[derive(Debug)]
pub struct Merge {
    /// The source recordings, read.
    pub sources: Vec<Recording>,
    /// Every flight, in file order.
    pub flights: Vec<MergedFlight>,
}

/// A merge that cannot be done.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// A source could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A source holds no flight.
    #[error("'{}' holds no flights", .0.display())]
    NoFlights(PathBuf),
}

impl Merge {
    /// Reads every file and plans the ids (reading fails before anything is written).
    pub fn plan(files: &[&Path]) -> Result<Self, MergeError> {
        let mut taken = BTreeSet::new();
        let mut merge = Merge {
            sources: Vec::new(),
            flights: Vec::new(),
        };
        for (index, path) in files.iter().enumerate() {
            let recording = Recording::read(path)?;
            let ids = recording.flight_ids();
            if ids.is_empty() {
                return Err(MergeError::NoFlights(path.to_path_buf()));
            }
            for source_id in ids {
                let mut id = source_id.clone();
                let mut n = 2;
                while taken.contains(&id) {
                    id = format!("{source_id}-{n}");
                    n += 1;
                }
                taken.insert(id.clone());
                merge.flights.push(MergedFlight {
                    summary: recording.summary(&source_id),
                    id,
                    source_id,
                    source: index,
                });
            }
            merge.sources.push(recording);
        }
        Ok(merge)
    }

    /// The merged flight ids, in order.
    pub fn ids(&self) -> Vec<String> {
        self.flights.iter().map(|f| f.id.clone()).collect()
    }

    /// Writes the map (from the first source) and every flight into `rec`.
    pub fn write(&self, rec: &RecordingStream) {
        for (index, recording) in self.sources.iter().enumerate() {
            let renames: Vec<(String, String)> = self
                .flights
                .iter()
                .filter(|f| f.source == index)
                .map(|f| (schema::flight(&f.source_id), schema::flight(&f.id)))
                .collect();
            for chunk in &recording.chunks {
                let path = chunk.entity_path().to_string();
                let path = path.trim_start_matches('/');
                if path.starts_with(schema::MAP) {
                    if index == 0 {
                        rec.send_chunk(chunk.clone());
                    }
                    continue;
                }
                let renamed = renames.iter().find_map(|(from, to)| {
                    let rest = path.strip_prefix(from.as_str())?;
                    (rest.is_empty() || rest.starts_with('/')).then(|| format!("{to}{rest}"))
                });
                match renamed {
                    Some(new_path) if new_path != path => {
                        rec.send_chunk(chunk.clone_with_new_entity_path(new_path.as_str().into()))
                    }
                    Some(_) => rec.send_chunk(chunk.clone()),
                    None => {}
                }
            }
        }
    }
}
