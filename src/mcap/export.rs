//! A flight recording as MCAP with Foxglove's protobuf schemas, written by the `foxglove`
//! crate through a private context (nothing else logged in the process can reach the file):
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/camera` | `foxglove.CompressedImage` | the camera frames (JPEG) |
//! | `/camera/attention` | `foxglove.CompressedImage` | Grad-CAM / ridge attention (PNG) |
//! | `/network/input`, `/network/reconstruction` | `foxglove.CompressedImage` | the network's input and the VAE's reconstruction |
//! | `/tf` | `foxglove.FrameTransform` | `world` → `uav` (x east, y north, z up, m) |
//! | `/uav/pose` | `foxglove.PoseInFrame` | the UAV's pose in `world` |
//! | `/events` | `foxglove.Log` | takeover, hand-back, failure, respawn, success |
//! | `/yaw` | `yawrates.YawRates` | agent, pilot and executed yaw rate, deg/s |
//!
//! Message times are sim time since the flight began (so the file starts at the epoch).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use foxglove::messages::{
    CompressedImage, FrameTransform, Log, Pose, PoseInFrame, Quaternion, Timestamp, Vector3,
    log::Level,
};
use foxglove::{Context, Encode};

use super::McapError;
use crate::files::PendingFile;
use crate::inspect::{Recording, Stamp};
use crate::record::schema::{self, flight_entity};

/// The yaw rates of one control step, in a message Foxglove plots (`/yaw.executed_dps`, …).
#[derive(Debug, Clone, PartialEq, foxglove::Encode)]
pub struct YawRates {
    /// The agent's command, deg/s (absent when no agent flew).
    pub agent_dps: Option<f64>,
    /// The pilot's command, deg/s (absent when no pilot flew or watched).
    pub pilot_dps: Option<f64>,
    /// The command flown, deg/s.
    pub executed_dps: Option<f64>,
    /// Whether the pilot flew this step.
    pub pilot_in_control: bool,
}

/// What an export wrote.
#[derive(Debug, Clone)]
pub struct ExportReport {
    /// The MCAP file.
    pub path: PathBuf,
    /// The flight exported.
    pub flight: String,
    /// Size of the file, bytes.
    pub bytes: u64,
    /// Topic, schema and message count of each channel written, by topic.
    pub topics: Vec<(String, String, usize)>,
    /// Set when the recording was cut short: what its reader said (the flight is exported up
    /// to the cut).
    pub truncated: Option<String>,
}

/// Image entities of a flight and the topics they go to.
const IMAGE_TOPICS: [(&str, &str); 4] = [
    (schema::CAMERA_FRAME, "/camera"),
    (schema::CAMERA_ATTENTION, "/camera/attention"),
    (schema::NETWORK_INPUT, "/network/input"),
    (schema::NETWORK_RECONSTRUCTION, "/network/reconstruction"),
];

/// Writes flight `flight` of recording `rrd` (the only one when `None`) to `out` as MCAP.
/// The file appears under its name only when complete.
pub fn export_flight(
    rrd: &Path,
    flight: Option<&str>,
    out: &Path,
) -> Result<ExportReport, McapError> {
    let rec = Recording::read(rrd)?;
    let id = pick_flight(&rec, flight)?;
    let pending = PendingFile::create(out)?;
    let failed = |reason: String| McapError::Write {
        path: out.to_path_buf(),
        reason,
    };
    let file = File::create(pending.partial_path()).map_err(|e| failed(e.to_string()))?;
    let ctx = Context::new();
    let writer = foxglove::McapWriter::new()
        .context(&ctx)
        .create(Checked::new(BufWriter::new(file)))
        .map_err(|e| failed(e.to_string()))?;
    let mut out_topics = Vec::new();
    let mut tally = |topic: &str, schema: &str, n: usize| {
        if n > 0 {
            out_topics.push((topic.to_string(), schema.to_string(), n));
        }
    };
    for (leaf, topic) in IMAGE_TOPICS {
        tally(
            topic,
            "foxglove.CompressedImage",
            write_images(&ctx, &rec, &id, leaf, topic),
        );
    }
    let poses = write_pose(&ctx, &rec, &id);
    tally("/tf", "foxglove.FrameTransform", poses);
    tally("/uav/pose", "foxglove.PoseInFrame", poses);
    tally("/events", "foxglove.Log", write_events(&ctx, &rec, &id));
    tally("/yaw", "yawrates.YawRates", write_yaw(&ctx, &rec, &id));
    out_topics.sort();
    if let Some(meta) = rec.flight_meta(&id) {
        let mut info = BTreeMap::from([
            ("flight".to_string(), id.clone()),
            ("map".to_string(), meta.map),
            ("rivernav_version".to_string(), meta.rivernav_version),
        ]);
        info.extend(meta.controller.map(|c| ("controller".to_string(), c)));
        info.extend(meta.pilot.map(|p| ("pilot".to_string(), p.name)));
        writer
            .write_metadata("rivernav", info)
            .map_err(|e| failed(e.to_string()))?;
    }
    let checked = writer.close().map_err(|e| failed(e.to_string()))?;
    checked.finish().map_err(failed)?;
    let path = pending.commit()?;
    let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
    Ok(ExportReport {
        path,
        flight: id,
        bytes,
        topics: out_topics,
        truncated: rec.truncated.clone(),
    })
}

/// The flight to export: `wanted`, or the only one.
fn pick_flight(rec: &Recording, wanted: Option<&str>) -> Result<String, McapError> {
    let ids = rec.flight_ids();
    let err = |reason: String| McapError::Flight {
        path: rec.path.clone(),
        reason,
    };
    match (wanted, ids.as_slice()) {
        (Some(w), _) if ids.iter().any(|i| i == w) => Ok(w.to_string()),
        (Some(w), _) => Err(err(format!(
            "no flight '{w}' in it; its flights: {}",
            ids.join(", ")
        ))),
        (None, [only]) => Ok(only.clone()),
        (None, []) => Err(err("it holds no flight".into())),
        (None, _) => Err(err(format!(
            "it holds several flights ({}); choose one with --flight",
            ids.join(", ")
        ))),
    }
}

fn nanos(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

fn timestamp(t_s: f64) -> Option<Timestamp> {
    let n = nanos(t_s);
    Some(Timestamp::new(
        (n / 1_000_000_000) as u32,
        (n % 1_000_000_000) as u32,
    ))
}

fn channel<T: Encode>(ctx: &Arc<Context>, topic: &str) -> foxglove::Channel<T> {
    ctx.channel_builder(topic).build::<T>()
}

fn write_images(ctx: &Arc<Context>, rec: &Recording, id: &str, leaf: &str, topic: &str) -> usize {
    let images = rec.encoded_images(&flight_entity(id, leaf));
    if images.is_empty() {
        return 0;
    }
    let ch = channel::<CompressedImage>(ctx, topic);
    for (s, bytes) in &images {
        let format = match image::guess_format(bytes) {
            Ok(image::ImageFormat::Png) => "png",
            _ => "jpeg",
        };
        let msg = CompressedImage {
            timestamp: timestamp(s.t_s),
            frame_id: "camera".into(),
            data: bytes.clone().into(),
            format: format.into(),
        };
        ch.log_with_time(&msg, nanos(s.t_s));
    }
    images.len()
}

/// The UAV's pose per step: position from `uav` (map coordinates, y south), heading from
/// the frustum drawn around it, height from the flight's metadata.
fn write_pose(ctx: &Arc<Context>, rec: &Recording, id: &str) -> usize {
    let points = rec.points2d(&flight_entity(id, schema::UAV));
    if points.is_empty() {
        return 0;
    }
    let headings: BTreeMap<i64, f64> = rec
        .strips2d(&flight_entity(id, schema::FRUSTUM))
        .into_iter()
        .filter_map(|(s, strip)| Some((s.step, heading_rad(&strip)?)))
        .collect();
    let height = rec
        .flight_meta(id)
        .map_or(0.0, |m| f64::from(m.config.flight.height_m));
    let tf = channel::<FrameTransform>(ctx, "/tf");
    let pose = channel::<PoseInFrame>(ctx, "/uav/pose");
    for (s, [x, y]) in &points {
        let h = headings.get(&s.step).copied().unwrap_or(0.0);
        let translation = Vector3 {
            x: f64::from(*x),
            y: -f64::from(*y),
            z: height,
        };
        let rotation = Quaternion {
            x: 0.0,
            y: 0.0,
            z: (h * 0.5).sin(),
            w: (h * 0.5).cos(),
        };
        tf.log_with_time(
            &FrameTransform {
                timestamp: timestamp(s.t_s),
                parent_frame_id: "world".into(),
                child_frame_id: "uav".into(),
                translation: Some(translation),
                rotation: Some(rotation),
            },
            nanos(s.t_s),
        );
        pose.log_with_time(
            &PoseInFrame {
                timestamp: timestamp(s.t_s),
                frame_id: "world".into(),
                pose: Some(Pose {
                    position: Some(translation),
                    orientation: Some(rotation),
                }),
            },
            nanos(s.t_s),
        );
    }
    points.len()
}

/// World heading (counter-clockwise from east, rad) of a frustum `[left ray end, apex, right
/// ray end]` in map coordinates (y south).
fn heading_rad(strip: &[[f32; 2]]) -> Option<f64> {
    let [a, c, b] = strip else { return None };
    let dx = f64::from((a[0] + b[0]) * 0.5 - c[0]);
    let dy = f64::from((a[1] + b[1]) * 0.5 - c[1]);
    (dx != 0.0 || dy != 0.0).then(|| (-dy).atan2(dx))
}

fn write_events(ctx: &Arc<Context>, rec: &Recording, id: &str) -> usize {
    let events = rec.text_log(&flight_entity(id, schema::EVENTS));
    if events.is_empty() {
        return 0;
    }
    let ch = channel::<Log>(ctx, "/events");
    for (s, level, text) in &events {
        let level = match level.as_str() {
            "ERROR" => Level::Error,
            "WARN" => Level::Warning,
            "DEBUG" => Level::Debug,
            _ => Level::Info,
        };
        let msg = Log {
            timestamp: timestamp(s.t_s),
            level: level as i32,
            message: text.clone(),
            name: format!("rivernav/{id}"),
            file: String::new(),
            line: 0,
        };
        ch.log_with_time(&msg, nanos(s.t_s));
    }
    events.len()
}

/// Puts one series' value into a step's `YawRates`.
type SetRate = fn(&mut YawRates, f64);

fn write_yaw(ctx: &Arc<Context>, rec: &Recording, id: &str) -> usize {
    let mut steps: BTreeMap<i64, (f64, YawRates)> = BTreeMap::new();
    let series: [(&str, SetRate); 4] = [
        (schema::YAW_AGENT, |y, v| y.agent_dps = Some(v)),
        (schema::YAW_PILOT, |y, v| y.pilot_dps = Some(v)),
        (schema::YAW_EXECUTED, |y, v| y.executed_dps = Some(v)),
        (schema::PILOT_IN_CONTROL, |y, v| {
            y.pilot_in_control = v > 0.0
        }),
    ];
    for (leaf, set) in series {
        for (Stamp { t_s, step }, v) in rec.scalars(&flight_entity(id, leaf)) {
            let (_, rates) = steps.entry(step).or_insert_with(|| {
                (
                    t_s,
                    YawRates {
                        agent_dps: None,
                        pilot_dps: None,
                        executed_dps: None,
                        pilot_in_control: false,
                    },
                )
            });
            set(rates, v);
        }
    }
    if steps.is_empty() {
        return 0;
    }
    let ch = channel::<YawRates>(ctx, "/yaw");
    for (t_s, rates) in steps.values() {
        ch.log_with_time(rates, nanos(*t_s));
    }
    steps.len()
}

/// A writer that keeps its first error: the foxglove sink reports write errors to its log,
/// not to the caller, so `finish` checks them at the end.
struct Checked<W: Write> {
    inner: W,
    error: Option<String>,
}

impl<W: Write> Checked<W> {
    fn new(inner: W) -> Self {
        Self { inner, error: None }
    }

    fn keep<T>(&mut self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            self.error.get_or_insert_with(|| e.to_string());
        }
        r
    }
}

impl Checked<BufWriter<File>> {
    /// The first write error, else the file flushed to disk.
    fn finish(mut self) -> Result<(), String> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let file = self.inner.into_inner().map_err(|e| e.error().to_string())?;
        file.sync_all().map_err(|e| e.to_string())
    }
}

impl<W: Write> Write for Checked<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.inner.write(buf);
        self.keep(r)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.inner.flush();
        self.keep(r)
    }
}

impl<W: Write + Seek> Seek for Checked<W> {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        let r = self.inner.seek(pos);
        self.keep(r)
    }
}
