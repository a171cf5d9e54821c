//! Reading `.rrd` files back with rerun's own decoder: for merging, checks and tests.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rerun::external::re_log_encoding::{
    Decodable, DecoderApp, MessageHeader, MessageKind, StreamFooter, StreamHeader,
};
use rerun::log::{Chunk, LogMsg};

use crate::episode::Summary;
use crate::errors::contain_panic;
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
        // Read once, whole: the framing is checked on these bytes, then decoded from them.
        let bytes = std::fs::read(path).map_err(|source| ReadError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        let corrupt = |reason: String| ReadError::Corrupt {
            path: path.to_path_buf(),
            reason,
        };
        let file_len = bytes.len() as u64;
        let (whole, cut) = framed_len(&bytes);
        let mut decoder =
            DecoderApp::decode_eager(&bytes[..whole]).map_err(|e| corrupt(e.to_string()))?;
        let mut out = Recording {
            path: path.to_path_buf(),
            truncated: cut.clone(),
            ..Default::default()
        };
        let mut saw_any = false;
        // rerun's decoder (arrow's IPC reader under it) can panic on damaged bytes: that is
        // a decoding error here, and the decoder is not asked for more after it.
        let mut broken = false;
        while !broken {
            let next = contain_panic(|| decoder.next().map(|m| m.map_err(|e| e.to_string())))
                .unwrap_or_else(|panic| {
                    broken = true;
                    Some(Err(format!("rerun's decoder failed on it: {panic}")))
                });
            let Some(msg) = next else { break };
            let msg = match msg {
                Ok(m) => m,
                Err(e) if saw_any => {
                    out.truncated = Some(e);
                    break;
                }
                Err(e) => return Err(corrupt(e)),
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
                    let chunk =
                        contain_panic(|| Chunk::from_arrow_msg(&arrow).map_err(|e| e.to_string()))
                            .unwrap_or_else(|panic| {
                                Err(format!("rerun's decoder failed on it: {panic}"))
                            });
                    match chunk {
                        Ok(chunk) => out.chunks.push(chunk),
                        Err(e) => {
                            out.truncated = Some(e);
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
            return Err(corrupt(
                cut.unwrap_or_else(|| "the file holds no messages".into()),
            ));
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

/// The most one recorded message may decompress to, bytes (rivernav's are a few MB).
const MAX_DECOMPRESSED: u64 = 256 << 20;

/// The fields of rerun's `ArrowMsg` protobuf (`rerun.log_msg.v1alpha1`) that its decoding
/// trusts; the others are skipped.
#[derive(Clone, PartialEq, prost::Message)]
struct ArrowMsgSize {
    /// `rerun.common.v1alpha1.Compression`: 2 is LZ4.
    #[prost(int32, tag = "2")]
    compression: i32,
    #[prost(uint64, tag = "3")]
    uncompressed_size: u64,
    /// An Arrow IPC stream (LZ4-compressed with compression 2).
    #[prost(bytes = "vec", tag = "5")]
    payload: Vec<u8>,
}

/// What is wrong with an Arrow message whose sizes would make rerun's decoder (and arrow's
/// IPC reader under it) allocate more than the message holds: a decompressed size beyond
/// what LZ4 gives, or an IPC message claiming metadata or a body beyond the stream's end.
/// `None` when it is sound, or broken in a way the decoder reports without allocating.
fn oversized_arrow(body: &[u8]) -> Option<String> {
    use prost::Message as _;
    let m = ArrowMsgSize::decode(body).ok()?;
    if m.compression != 2 {
        return ipc_overrun(&m.payload);
    }
    let most = (m.payload.len() as u64)
        .saturating_mul(255)
        .min(MAX_DECOMPRESSED);
    if m.uncompressed_size > most {
        return Some(format!(
            "it claims to decompress to {} bytes from {}, beyond what LZ4 gives (255:1, at most {MAX_DECOMPRESSED} bytes)",
            m.uncompressed_size,
            m.payload.len()
        ));
    }
    let data = lz4_flex::block::decompress(&m.payload, m.uncompressed_size as usize).ok()?;
    ipc_overrun(&data)
}

/// The first message of the Arrow IPC stream `data` whose metadata or body runs past the
/// stream's end (arrow allocates the claimed length before reading it).
fn ipc_overrun(data: &[u8]) -> Option<String> {
    let word = |at: usize| Some(i32::from_le_bytes(data.get(at..at + 4)?.try_into().ok()?));
    let mut at = 0usize;
    while let Some(first) = word(at) {
        // A continuation marker, then the length; or the length alone (older streams).
        let (meta_len, meta_at) = if first == -1 {
            (word(at + 4)?, at + 8)
        } else {
            (first, at + 4)
        };
        if meta_len <= 0 {
            return None;
        }
        let room = data.len().saturating_sub(meta_at);
        let meta_len = meta_len as usize;
        if meta_len > room {
            return Some(format!(
                "its Arrow message at byte {at} claims {meta_len} bytes of metadata, {room} follow"
            ));
        }
        let message = arrow::ipc::root_as_message(&data[meta_at..meta_at + meta_len]).ok()?;
        let body_at = meta_at + meta_len;
        let room = (data.len() - body_at) as i64;
        let body = message.bodyLength();
        if body < 0 || body > room {
            return Some(format!(
                "its Arrow message at byte {at} claims a body of {body} bytes, {room} follow"
            ));
        }
        at = body_at + body as usize;
    }
    None
}

/// How many of the file's bytes the decoder may be given, and why it may not have the
/// rest: the file's framing (stream headers, message headers, footers) walked as rerun's
/// decoder walks it, stopping before a message that claims more bytes than the file holds,
/// an Arrow message whose sizes claim more than it holds, or a footer claiming more than one
/// entry. The decoder allocates such claims before reading, so a crafted length could make
/// it ask for exabytes. Wherever the framing is not understood, the decoder is left to say so.
fn framed_len(bytes: &[u8]) -> (usize, Option<String>) {
    enum Expect {
        Stream,
        Message,
        Footer,
    }
    let mut at = 0usize;
    let mut expect = Expect::Stream;
    loop {
        match expect {
            Expect::Stream => {
                let Some(stream) = bytes.get(at..at + StreamHeader::ENCODED_SIZE_BYTES) else {
                    return (bytes.len(), None);
                };
                let valid = StreamHeader::from_rrd_bytes(stream)
                    .and_then(|h| h.to_version_and_options())
                    .is_ok();
                if !valid {
                    return (bytes.len(), None);
                }
                at += stream.len();
                expect = Expect::Message;
            }
            Expect::Message => {
                let Some(header) = bytes.get(at..at + MessageHeader::ENCODED_SIZE_BYTES) else {
                    return (bytes.len(), None);
                };
                let Ok(h) = MessageHeader::from_rrd_bytes(header) else {
                    // Perhaps a concatenated recording's stream header, as the decoder tries.
                    expect = Expect::Stream;
                    continue;
                };
                let body_at = at + header.len();
                let room = bytes.len() - body_at;
                if h.len > room as u64 {
                    let reason = format!(
                        "it ends in the middle of the message at byte {at}: the message claims {} bytes, {room} follow",
                        h.len
                    );
                    return (at, Some(reason));
                }
                let body = &bytes[body_at..body_at + h.len as usize];
                if h.kind == MessageKind::ArrowMsg
                    && let Some(why) = oversized_arrow(body)
                {
                    return (
                        at,
                        Some(format!("the message at byte {at} is damaged: {why}")),
                    );
                }
                at = body_at + body.len();
                if h.kind == MessageKind::End {
                    expect = Expect::Footer;
                }
            }
            Expect::Footer => {
                let Some(footer) = bytes.get(at..at + StreamFooter::ENCODED_SIZE_BYTES) else {
                    return (bytes.len(), None);
                };
                // Its last 12 bytes: "RRF2", "FOOT", the entry count (rerun writes one, and
                // the decoder reserves room for the count before it checks it).
                let entries = u32::from_le_bytes(footer[28..32].try_into().expect("4 bytes"));
                if footer[20..28] == *b"RRF2FOOT" && entries > 1 {
                    let reason = format!(
                        "the stream footer at byte {at} claims {entries} entries, where rerun writes one"
                    );
                    return (at, Some(reason));
                }
                at += footer.len();
                expect = Expect::Stream;
            }
        }
    }
}
