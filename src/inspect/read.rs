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
    #[error("cannot open '{}'", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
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
        let file = std::fs::File::open(path).map_err(|source| ReadError::Open {
            path: path.to_path_buf(),
            source,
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
        self.text_documents(&schema::flight_entity(id, schema::SUMMARY))
            .iter()
            .find_map(|t| serde_json::from_str(t).ok())
    }

    /// The texts of the `TextDocument`s logged at `entity`.
    fn text_documents(&self, entity: &str) -> Vec<String> {
        let text = rerun::TextDocument::descriptor_text().component;
        self.chunks
            .iter()
            .filter(|c| c.entity_path().to_string().trim_start_matches('/') == entity)
            .flat_map(|c| {
                c.iter_component::<rerun::components::Text>(text)
                    .flat_map(|batch| batch.to_vec())
                    .map(|t| t.as_str().to_string())
                    .collect::<Vec<_>>()
            })
            .collect()
    }
}

/// When a row was logged on the flight timelines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamp {
    /// Sim time since the flight began, s.
    pub t_s: f64,
    /// Control step.
    pub step: i64,
}

/// Per-step rows of one entity, read back as plain values (for exports and checks). Each
/// returns the rows logged on both flight timelines, in step order; static rows are left out.
impl Recording {
    /// The first value of each row of a `Scalars` entity.
    pub fn scalars(&self, entity: &str) -> Vec<(Stamp, f64)> {
        self.timed::<rerun::components::Scalar>(entity, rerun::Scalars::descriptor_scalars())
            .into_iter()
            .filter_map(|(s, v)| Some((s, v.first()?.0.0)))
            .collect()
    }

    /// The bytes (JPEG or PNG) of each row of an `EncodedImage` entity.
    pub fn encoded_images(&self, entity: &str) -> Vec<(Stamp, Vec<u8>)> {
        self.timed::<rerun::components::Blob>(entity, rerun::EncodedImage::descriptor_blob())
            .into_iter()
            .filter_map(|(s, v)| Some((s, v.first()?.0.to_vec())))
            .collect()
    }

    /// The first position of each row of a `Points2D` entity.
    pub fn points2d(&self, entity: &str) -> Vec<(Stamp, [f32; 2])> {
        self.timed::<rerun::components::Position2D>(entity, rerun::Points2D::descriptor_positions())
            .into_iter()
            .filter_map(|(s, v)| Some((s, v.first()?.0.0)))
            .collect()
    }

    /// The first strip of each row of a `LineStrips2D` entity.
    pub fn strips2d(&self, entity: &str) -> Vec<(Stamp, Vec<[f32; 2]>)> {
        self.timed::<rerun::components::LineStrip2D>(
            entity,
            rerun::LineStrips2D::descriptor_strips(),
        )
        .into_iter()
        .filter_map(|(s, v)| Some((s, v.first()?.0.iter().map(|p| p.0).collect())))
        .collect()
    }

    /// Level (`INFO`, `WARN`, `ERROR`, empty when none) and text of each row of a `TextLog`
    /// entity.
    pub fn text_log(&self, entity: &str) -> Vec<(Stamp, String, String)> {
        let mut rows = Vec::new();
        for c in self.entity_chunks(entity) {
            let texts = chunk_rows::<rerun::components::Text>(c, rerun::TextLog::descriptor_text());
            let levels = chunk_rows::<rerun::components::TextLogLevel>(
                c,
                rerun::TextLog::descriptor_level(),
            );
            // Rows without a level leave gaps in its column, so only a full column pairs up.
            let paired = levels.len() == texts.len();
            for (i, (stamp, text)) in texts.into_iter().enumerate() {
                let Some(text) = text.first() else { continue };
                let level = levels
                    .get(i)
                    .filter(|_| paired)
                    .and_then(|(_, l)| l.first())
                    .map_or_else(String::new, |l| l.as_str().to_string());
                rows.push((stamp, level, text.as_str().to_string()));
            }
        }
        rows.sort_by_key(|(s, ..)| s.step);
        rows
    }

    /// What flight `id` was (map, configuration, controller), as its recording stored it.
    pub fn flight_meta(&self, id: &str) -> Option<crate::episode::FlightMeta> {
        self.text_documents(&schema::flight_entity(id, schema::META))
            .iter()
            .find_map(|t| {
                // The metadata is markdown around one fenced JSON block.
                let body = t.split_once("```json")?.1.rsplit_once("```")?.0;
                serde_json::from_str(body).ok()
            })
    }

    /// The component batches of `entity`'s rows with both flight timelines, in step order.
    fn timed<C: rerun::Component + Clone>(
        &self,
        entity: &str,
        descriptor: rerun::ComponentDescriptor,
    ) -> Vec<(Stamp, Vec<C>)> {
        let mut rows: Vec<_> = self
            .entity_chunks(entity)
            .flat_map(|c| chunk_rows::<C>(c, descriptor.clone()))
            .collect();
        // Stable: rows of one step keep their file order.
        rows.sort_by_key(|(s, _)| s.step);
        rows
    }

    /// The temporal chunks of `entity`.
    fn entity_chunks<'a>(&'a self, entity: &'a str) -> impl Iterator<Item = &'a Chunk> + 'a {
        let entity = entity.trim_start_matches('/');
        self.chunks.iter().filter(move |c| {
            !c.is_static() && c.entity_path().to_string().trim_start_matches('/') == entity
        })
    }
}

/// The rows of one chunk that hold `descriptor`'s component and both flight timelines.
fn chunk_rows<C: rerun::Component + Clone>(
    c: &Chunk,
    descriptor: rerun::ComponentDescriptor,
) -> Vec<(Stamp, Vec<C>)> {
    let component = descriptor.component;
    let sim = rerun::TimelineName::from_static_str(schema::TIMELINE_SIM);
    let step = rerun::TimelineName::from_static_str(schema::TIMELINE_STEP);
    let times = c.iter_component_indices(sim, component);
    let steps = c.iter_component_indices(step, component);
    times
        .zip(steps)
        .zip(c.iter_component::<C>(component))
        .map(|(((t, _), (k, _)), batch)| {
            let stamp = Stamp {
                t_s: t.as_i64() as f64 * 1e-9,
                step: k.as_i64(),
            };
            (stamp, batch.to_vec())
        })
        .collect()
}
