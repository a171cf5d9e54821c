//! Reading `.rrd` files back with rerun's own decoder: for merging, checks and tests.

use std::collections::BTreeMap;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

use crate::episode::Summary;
use crate::record::schema;

/// A recording that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The path does not exist or cannot be opened.
    #[error("cannot open '{}': {reason}", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Not an `.rrd` file, or corrupt from the start.
    #[error("'{}' is not a readable Rerun recording: {reason}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The decoder's complaint.
        reason: String,
    },
    /// A recording of another application.
    #[error("'{}' is a recording of application '{app}', not of rivernav", path.display())]
    OtherApplication {
        /// The file.
        path: PathBuf,
        /// Its application id.
        app: String,
    },
}

/// What a recording holds.
#[derive(Debug, Default)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// Data chunks of the recording store (blueprint chunks excluded), in file order.
    pub chunks: Vec<Chunk>,
    /// Whether a blueprint (layout) is in the file.
    pub has_blueprint: bool,
    /// Set when the file ends early (a kill or a cut): what the decoder said. The chunks
    /// before the cut are all there.
    pub truncated: Option<String>,
}

impl Recording {
    /// Reads a rivernav recording.
    pub fn read(path: &Path) -> Result<Self, ReadError> {
        let file = std::fs::File::open(path).map_err(|e| ReadError::Open {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let corrupt = |reason: String| ReadError::Corrupt {
            path: path.to_path_buf(),
            reason,
        };
        let file_len = file.metadata().map(|m| m.len()).unwrap_or(0);
        let mut decoder =
            DecoderApp::decode_eager(BufReader::new(file)).map_err(|e| corrupt(e.to_string()))?;
        let mut out = Recording {
            path: path.to_path_buf(),
            ..Default::default()
        };
        let mut saw_any = false;
        for msg in decoder.by_ref() {
            let msg = match msg {
                Ok(m) => m,
                Err(e) if saw_any => {
                    out.truncated = Some(e.to_string());
                    break;
                }
                Err(e) => return Err(corrupt(e.to_string())),
            };
            saw_any = true;
            let app = msg.store_id().application_id().to_string();
            if app != schema::APP_ID {
                return Err(ReadError::OtherApplication {
                    path: path.to_path_buf(),
                    app,
                });
            }
            match msg {
                LogMsg::ArrowMsg(store, arrow) if !store.is_blueprint() => {
                    match Chunk::from_arrow_msg(&arrow) {
                        Ok(chunk) => out.chunks.push(chunk),
                        Err(e) => {
                            out.truncated = Some(e.to_string());
                            break;
                        }
                    }
                }
                LogMsg::ArrowMsg(..) | LogMsg::BlueprintActivationCommand(_) => {
                    out.has_blueprint = true
                }
                LogMsg::SetStoreInfo(info) => {
                    out.has_blueprint |= info.info.store_id.is_blueprint()
                }
            }
        }
        if !saw_any {
            return Err(corrupt("the file holds no messages".into()));
        }
        let read = decoder.num_bytes_processed();
        if out.truncated.is_none() && read < file_len {
            out.truncated = Some(format!(
                "it ends in the middle of a message: the last {} of {file_len} bytes are incomplete",
                file_len - read
            ));
        }
        Ok(out)
    }

    /// Rows per entity path (summed over chunks).
    pub fn rows_per_entity(&self) -> BTreeMap<String, usize> {
        let mut rows = BTreeMap::new();
        for c in &self.chunks {
            *rows.entry(c.entity_path().to_string()).or_default() += c.num_rows();
        }
        rows
    }

    /// Names of every timeline used.
    pub fn timelines(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .chunks
            .iter()
            .flat_map(|c| c.timelines().keys().map(|t| t.to_string()))
            .collect();
        names.sort();
        names.dedup();
        names
    }

    /// The flight ids in the recording (the `<id>` of `flights/<id>/…`).
    pub fn flight_ids(&self) -> Vec<String> {
        let mut ids: Vec<String> = self
            .chunks
            .iter()
            .filter_map(|c| {
                let path = c.entity_path().to_string();
                let rest = path.trim_start_matches('/').strip_prefix("flights/")?;
                Some(rest.split('/').next()?.to_string())
            })
            .collect();
        ids.sort();
        ids.dedup();
        ids
    }

    /// The outcome of flight `id`, as its recording stored it.
    pub fn summary(&self, id: &str) -> Option<Summary> {
        let entity = schema::flight_entity(id, schema::SUMMARY);
        let text = rerun::TextDocument::descriptor_text().component;
        self.chunks
            .iter()
            .filter(|c| c.entity_path().to_string().trim_start_matches('/') == entity)
            .flat_map(|c| {
                c.iter_component::<rerun::components::Text>(text)
                    .flat_map(|batch| batch.to_vec())
                    .collect::<Vec<_>>()
            })
            .find_map(|t| serde_json::from_str(t.as_str()).ok())
    }
}
