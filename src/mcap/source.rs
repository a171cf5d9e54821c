//! An MCAP file to replay: its channels, its image topics, and the messages of one topic.
//! Read with the `mcap` crate's sans-io readers (the version rerun's importer uses, zstd and
//! lz4 chunks), from disk piece by piece.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use ::mcap::records::Record;
use ::mcap::sans_io::{
    LinearReadEvent, LinearReader, LinearReaderOptions, SummaryReadEvent, SummaryReader,
    SummaryReaderOptions,
};

use super::McapError;
use crate::errors::contain_panic;

/// How a channel's images are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageKind {
    /// `foxglove.CompressedImage` in protobuf.
    FoxgloveCompressed,
    /// `foxglove.RawImage` in protobuf.
    FoxgloveRaw,
    /// ROS 2 `sensor_msgs/msg/CompressedImage` in CDR.
    Ros2Compressed,
    /// ROS 2 `sensor_msgs/msg/Image` in CDR.
    Ros2Raw,
}

impl ImageKind {
    /// The image messages rivernav reads, for error messages.
    pub const SUPPORTED: &'static str = "foxglove.CompressedImage or foxglove.RawImage in protobuf, \
        sensor_msgs/msg/CompressedImage or sensor_msgs/msg/Image in CDR";

    /// The message's schema name.
    pub fn name(self) -> &'static str {
        match self {
            Self::FoxgloveCompressed => "foxglove.CompressedImage",
            Self::FoxgloveRaw => "foxglove.RawImage",
            Self::Ros2Compressed => "sensor_msgs/msg/CompressedImage",
            Self::Ros2Raw => "sensor_msgs/msg/Image",
        }
    }

    /// The kind of a channel with schema `schema` and message encoding `encoding`, if images.
    pub fn of(schema: &str, encoding: &str) -> Option<Self> {
        match (schema, encoding) {
            ("foxglove.CompressedImage", "protobuf") => Some(Self::FoxgloveCompressed),
            ("foxglove.RawImage", "protobuf") => Some(Self::FoxgloveRaw),
            ("sensor_msgs/msg/CompressedImage" | "sensor_msgs/CompressedImage", "cdr") => {
                Some(Self::Ros2Compressed)
            }
            ("sensor_msgs/msg/Image" | "sensor_msgs/Image", "cdr") => Some(Self::Ros2Raw),
            _ => None,
        }
    }
}

/// One channel of the file.
#[derive(Debug, Clone)]
struct ChannelInfo {
    id: u16,
    topic: String,
    schema: String,
    encoding: String,
    messages: Option<u64>,
}

impl ChannelInfo {
    /// What the file says of channel `c`, with `messages` counted.
    fn of(c: &::mcap::Channel<'_>, messages: Option<u64>) -> Self {
        Self {
            id: c.id,
            topic: c.topic.clone(),
            schema: c
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default(),
            encoding: c.message_encoding.clone(),
            messages,
        }
    }

    fn describe(&self) -> String {
        let schema = if self.schema.is_empty() {
            "no schema"
        } else {
            &self.schema
        };
        format!("{} ({schema}, {})", self.topic, self.encoding)
    }
}

/// The camera's topic in rivernav's exports, replayed when no topic is named.
pub const CAMERA_TOPIC: &str = "/camera";

/// A topic of images in a format rivernav reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageTopic {
    /// The topic.
    pub topic: String,
    /// How its images are encoded.
    pub kind: ImageKind,
    /// Its message count, when the file's summary says.
    pub messages: Option<u64>,
    channel_ids: Vec<u16>,
}

/// The largest record (or decompressed chunk) rivernav reads from an MCAP file: a file that
/// claims more is refused before anything that size is allocated.
pub const RECORD_LIMIT: usize = 256 << 20;

/// How much of the file is read from disk at a time.
const READ_SIZE: usize = 1 << 20;

/// An MCAP file to replay, with its channels. Its messages are read from disk as they are
/// needed, in bounded memory whatever the file's size.
pub struct McapSource {
    path: PathBuf,
    channels: Vec<ChannelInfo>,
    /// Set when the file has no readable summary (it was cut short, or its end is damaged):
    /// its channels were then found by reading it through, up to the damage.
    pub truncated: Option<String>,
}

impl McapSource {
    /// Opens `path` and reads its channels (from the summary, or by reading it through when it
    /// has none).
    pub fn open(path: &Path) -> Result<Self, McapError> {
        let open_error = |source| McapError::Open {
            path: path.to_path_buf(),
            source,
        };
        let mut file = File::open(path).map_err(open_error)?;
        let mut magic = [0u8; 8];
        let starts = file.read_exact(&mut magic).is_ok() && magic.starts_with(::mcap::MAGIC);
        if !starts {
            return Err(McapError::Corrupt {
                path: path.to_path_buf(),
                reason: "it does not begin with the MCAP magic bytes".into(),
            });
        }
        let mut source = Self {
            path: path.to_path_buf(),
            channels: Vec::new(),
            truncated: None,
        };
        let summary = contain_panic(|| read_summary(&mut file)).unwrap_or_else(reader_panic);
        match summary {
            Ok(Some(summary)) => source.channels_from_summary(&summary),
            Ok(None) => source.scan_channels("it has no summary (it may have been cut short)")?,
            Err(e) => source.scan_channels(&format!(
                "its summary is unreadable ({e}); it may have been cut short"
            ))?,
        }
        Ok(source)
    }

    fn channels_from_summary(&mut self, summary: &::mcap::Summary) {
        let counts = summary.stats.as_ref().map(|s| &s.channel_message_counts);
        let mut channels: Vec<ChannelInfo> = summary
            .channels
            .values()
            .map(|c| ChannelInfo::of(c, counts.map(|m| m.get(&c.id).copied().unwrap_or(0))))
            .collect();
        channels.sort_by_key(|c| c.id);
        self.channels = channels;
    }

    /// Finds the channels by reading every message up to the first damage.
    fn scan_channels(&mut self, why: &str) -> Result<(), McapError> {
        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
        let mut records = self.records()?;
        let mut stopped = None;
        while let Some(msg) = records.next() {
            match msg {
                Ok(m) => *counts.entry(m.channel).or_default() += 1,
                Err(e) => {
                    stopped = Some(e);
                    break;
                }
            }
        }
        if counts.is_empty() {
            return Err(McapError::Corrupt {
                path: self.path.clone(),
                reason: format!(
                    "{why}, and no message could be read{}",
                    stopped.map(|e| format!(": {e}")).unwrap_or_default()
                ),
            });
        }
        self.channels = records
            .channels
            .into_values()
            .filter_map(|mut c| {
                c.messages = Some(*counts.get(&c.id)?);
                Some(c)
            })
            .collect();
        self.truncated = Some(match stopped {
            Some(e) => format!("{why}; reading stopped at: {e}"),
            None => why.to_string(),
        });
        Ok(())
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The topics of images in a format rivernav reads, by topic name.
    pub fn image_topics(&self) -> Vec<ImageTopic> {
        let mut topics: Vec<ImageTopic> = Vec::new();
        for c in &self.channels {
            let Some(kind) = ImageKind::of(&c.schema, &c.encoding) else {
                continue;
            };
            match topics
                .iter_mut()
                .find(|t| t.topic == c.topic && t.kind == kind)
            {
                Some(t) => {
                    t.channel_ids.push(c.id);
                    t.messages = t.messages.zip(c.messages).map(|(a, b)| a + b);
                }
                None => topics.push(ImageTopic {
                    topic: c.topic.clone(),
                    kind,
                    messages: c.messages,
                    channel_ids: vec![c.id],
                }),
            }
        }
        topics.sort_by(|a, b| a.topic.cmp(&b.topic));
        topics
    }

    /// The image topic to replay: `topic` if given, else the only one there is, else
    /// `/camera` (the camera's topic in rivernav's own exports) when it is one of them.
    pub fn choose(&self, topic: Option<&str>) -> Result<ImageTopic, McapError> {
        let images = self.image_topics();
        let listed = || {
            if images.is_empty() {
                "none".to_string()
            } else {
                images
                    .iter()
                    .map(|t| match t.messages {
                        Some(n) => format!("{} ({n} messages)", t.topic),
                        None => t.topic.clone(),
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        let path = self.path.clone();
        match topic {
            Some(name) => {
                if let Some(t) = images.iter().find(|t| t.topic == name) {
                    return Ok(t.clone());
                }
                match self.channels.iter().find(|c| c.topic == name) {
                    Some(c) => Err(McapError::NotAnImageTopic {
                        path,
                        topic: name.to_string(),
                        what: format!("{}, {}", c.schema, c.encoding),
                        topics: listed(),
                    }),
                    None => Err(McapError::UnknownTopic {
                        path,
                        topic: name.to_string(),
                        topics: listed(),
                    }),
                }
            }
            None => match images.as_slice() {
                [only] => Ok(only.clone()),
                several if several.iter().any(|t| t.topic == CAMERA_TOPIC) => Ok(several
                    .iter()
                    .find(|t| t.topic == CAMERA_TOPIC)
                    .expect("checked")
                    .clone()),
                [] => Err(McapError::NoImageTopic {
                    path,
                    channels: self.describe_channels(),
                }),
                _ => Err(McapError::SeveralImageTopics {
                    path,
                    topics: listed(),
                }),
            },
        }
    }

    fn describe_channels(&self) -> String {
        if self.channels.is_empty() {
            return "none".into();
        }
        self.channels
            .iter()
            .map(ChannelInfo::describe)
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The messages of `topic` in file order, `Err` (once, last) where reading fails.
    pub fn messages<'a>(
        &self,
        topic: &'a ImageTopic,
    ) -> Result<impl Iterator<Item = Result<Message, String>> + 'a, McapError> {
        let mut records = self.records()?;
        let mut failed = false;
        Ok(std::iter::from_fn(move || {
            while !failed {
                match records.next()? {
                    Ok(m) if topic.channel_ids.contains(&m.channel) => return Some(Ok(m)),
                    Ok(_) => {}
                    Err(e) => {
                        failed = true;
                        return Some(Err(e));
                    }
                }
            }
            None
        }))
    }

    fn records(&self) -> Result<Records, McapError> {
        let file = File::open(&self.path).map_err(|source| McapError::Open {
            path: self.path.clone(),
            source,
        })?;
        Ok(Records {
            file,
            reader: LinearReader::new_with_options(
                // Chunks checked whole before their messages: a chunk claiming more than
                // the limit is refused at its header.
                LinearReaderOptions::default()
                    .with_record_length_limit(RECORD_LIMIT)
                    .with_prevalidate_chunk_crcs(true),
            ),
            schemas: HashMap::new(),
            channels: BTreeMap::new(),
            failed: false,
        })
    }
}

/// One message of the file, copied out of its chunk.
pub struct Message {
    /// Its channel's id.
    pub channel: u16,
    /// When it was logged, in nanoseconds.
    pub log_time: u64,
    /// Its payload.
    pub data: Vec<u8>,
}

/// The file's messages from start to end, read from disk piece by piece, with the schemas
/// and channels met on the way.
struct Records {
    file: File,
    reader: LinearReader,
    schemas: HashMap<u16, String>,
    channels: BTreeMap<u16, ChannelInfo>,
    failed: bool,
}

impl Records {
    fn next(&mut self) -> Option<Result<Message, String>> {
        while !self.failed {
            // The reader's arithmetic on lengths from the file can overflow (a panic where
            // overflow checks are on): that is a damaged file, read no further.
            let event = match contain_panic(|| self.reader.next_event()) {
                Ok(event) => event?,
                Err(panic) => return self.fail(format!("the MCAP reader failed on it: {panic}")),
            };
            let event = match event {
                Ok(event) => event,
                Err(e) => return self.fail(e.to_string()),
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let buf = self.reader.insert(need.clamp(1, READ_SIZE));
                    match self.file.read(buf) {
                        Ok(n) => self.reader.notify_read(n),
                        Err(e) => return self.fail(e.to_string()),
                    }
                }
                LinearReadEvent::Record { data, opcode } => {
                    // `parse_record` indexes past a record's end on some damaged records.
                    let record = contain_panic(|| ::mcap::parse_record(opcode, data))
                        .unwrap_or_else(reader_panic);
                    match record {
                        Ok(Record::Message { header, data }) => {
                            return Some(Ok(Message {
                                channel: header.channel_id,
                                log_time: header.log_time,
                                data: data.into_owned(),
                            }));
                        }
                        Ok(Record::Schema { header, .. }) => {
                            self.schemas.insert(header.id, header.name);
                        }
                        Ok(Record::Channel(c)) => {
                            let schema =
                                self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                            self.channels.insert(
                                c.id,
                                ChannelInfo {
                                    id: c.id,
                                    topic: c.topic,
                                    schema,
                                    encoding: c.message_encoding,
                                    messages: None,
                                },
                            );
                        }
                        Ok(_) => {}
                        Err(e) => {
                            self.failed = true;
                            return Some(Err(e.to_string()));
                        }
                    }
                }
            }
        }
        None
    }

    fn fail(&mut self, reason: String) -> Option<Result<Message, String>> {
        self.failed = true;
        Some(Err(reason))
    }
}

/// The file's summary, read from its end (seeking there), or `None` when it has none.
fn read_summary(file: &mut File) -> ::mcap::McapResult<Option<::mcap::Summary>> {
    let size = file.seek(SeekFrom::End(0))?;
    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(size)
            .with_record_length_limit(RECORD_LIMIT),
    );
    while let Some(event) = reader.next_event() {
        match event? {
            SummaryReadEvent::ReadRequest(need) => {
                let n = file.read(reader.insert(need))?;
                reader.notify_read(n);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = file.seek(to)?;
                reader.notify_seeked(pos);
            }
        }
    }
    Ok(reader.finish())
}

/// A panic of the `mcap` crate's reader on a damaged file, as its error.
fn reader_panic<T>(panic: String) -> ::mcap::McapResult<T> {
    Err(::mcap::McapError::Io(std::io::Error::other(format!(
        "the MCAP reader failed on it: {panic}"
    ))))
}
