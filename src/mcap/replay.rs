//! A controller over the image stream of an MCAP file, into a recording laid out like a
//! flight: each frame (resized to what the controllers expect) with the command, the
//! attention and the reconstruction. Frames that cannot be decoded are skipped and named.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::McapError;
use super::decode::{FRAME_HEIGHT, FRAME_WIDTH, decode_frame, to_controller_size};
use super::source::{ImageTopic, McapSource};
use crate::observation::Observation;
use crate::policy::Controller;
use crate::record::{ReplayRecorder, RrdFile, replay_blueprint};

/// What to replay, with what, and where to write it.
#[derive(Debug, Clone, Copy)]
pub struct ReplayOptions<'a> {
    /// The image topic (`None`: the file's only one).
    pub topic: Option<&'a str>,
    /// The recording to write (.rrd).
    pub out: &'a Path,
    /// SHA-256 of the controller's weights, for the recording's metadata.
    pub weights_sha256: Option<&'a str>,
}

/// A frame that was not replayed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkippedFrame {
    /// Its index among the topic's messages (its `step` in the recording).
    pub index: u64,
    /// Its log time, ns since the epoch.
    pub log_time_ns: u64,
    /// What is wrong with it.
    pub reason: String,
}

/// What a replay did.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    /// The MCAP file replayed.
    pub source: PathBuf,
    /// The recording written.
    pub out: PathBuf,
    /// The topic replayed.
    pub topic: String,
    /// Frames the controller was run on.
    pub frames: u64,
    /// Frames skipped, in order.
    pub skipped: Vec<SkippedFrame>,
    /// Size of the topic's frames when they had to be resized (the first frame's).
    pub resized_from: Option<[u32; 2]>,
    /// Set when the file was damaged or cut short: where reading stopped (the frames
    /// before it were replayed).
    pub cut: Option<String>,
    /// Wall time, decoding, controller and recording included, s.
    pub wall_s: f64,
}

/// The recording's metadata: where the frames came from and what looked at them.
#[derive(Serialize)]
struct ReplayMeta<'a> {
    rivernav_version: &'a str,
    source: String,
    topic: &'a str,
    encoding: &'static str,
    controller: &'a str,
    weights_sha256: Option<&'a str>,
}

/// Runs `controller` over the frames of an image topic of `source` and writes a recording
/// to `options.out` (it appears under its name only when complete). `on_frame(done,
/// total)` is called after each message of the topic (`total` when the file says).
pub fn replay(
    source: &McapSource,
    controller: &mut dyn Controller,
    options: &ReplayOptions<'_>,
    on_frame: &mut dyn FnMut(u64, Option<u64>),
) -> Result<ReplayReport, McapError> {
    let topic = source.choose(options.topic)?;
    let id = controller.name().to_string();
    let rrd = RrdFile::create(options.out, replay_blueprint(&id, controller.views()))?;
    let meta = ReplayMeta {
        rivernav_version: crate::VERSION,
        source: source.path().display().to_string(),
        topic: &topic.topic,
        encoding: topic.kind.name(),
        controller: &id,
        weights_sha256: options.weights_sha256,
    };
    let mut recorder = ReplayRecorder::new(&rrd.stream, &id, &meta)?;
    let started = Instant::now();
    let mut report = ReplayReport {
        source: source.path().to_path_buf(),
        out: options.out.to_path_buf(),
        topic: topic.topic.clone(),
        frames: 0,
        skipped: Vec::new(),
        resized_from: None,
        cut: source.truncated.clone(),
        wall_s: 0.0,
    };
    let mut first_ns = None;
    let mut last_t_s = 0.0;
    let mut index = 0u64;
    for msg in source.messages(&topic)? {
        let msg = match msg {
            Ok(m) => m,
            Err(e) => {
                let text = format!("reading stopped after {index} frames: {e}");
                recorder.warn(last_t_s, index, &text)?;
                report.cut = Some(text);
                break;
            }
        };
        let t0 = *first_ns.get_or_insert(msg.log_time);
        let t_s = msg.log_time.saturating_sub(t0) as f64 * 1e-9;
        last_t_s = t_s;
        match decode_frame(topic.kind, &msg.data) {
            Ok(frame) => {
                if report.resized_from.is_none()
                    && (frame.width, frame.height) != (FRAME_WIDTH, FRAME_HEIGHT)
                {
                    report.resized_from = Some([frame.width, frame.height]);
                }
                let frame = to_controller_size(frame);
                let command = controller.command(&Observation {
                    t_s: t_s as f32,
                    frame: Some(&frame),
                });
                let explanation = controller.explain();
                recorder.record(t_s, index, &frame, command, explanation.as_ref())?;
                report.frames += 1;
            }
            Err(reason) => {
                recorder.warn(t_s, index, &format!("frame {index} skipped: {reason}"))?;
                report.skipped.push(SkippedFrame {
                    index,
                    log_time_ns: msg.log_time,
                    reason,
                });
            }
        }
        index += 1;
        on_frame(index, topic.messages);
    }
    if report.frames == 0 {
        return Err(no_frames(source, &topic, &report));
    }
    recorder.finish(&report)?;
    rrd.finish()?;
    report.wall_s = started.elapsed().as_secs_f64();
    Ok(report)
}

fn no_frames(source: &McapSource, topic: &ImageTopic, report: &ReplayReport) -> McapError {
    let reason = match (report.skipped.first(), &report.cut) {
        (Some(s), _) => format!(
            "all {} frames were skipped; the first: {}",
            report.skipped.len(),
            s.reason
        ),
        (None, Some(cut)) => cut.clone(),
        (None, None) => format!("the topic has no messages ({})", topic.kind.name()),
    };
    McapError::NoFrames {
        path: source.path().to_path_buf(),
        topic: topic.topic.clone(),
        reason,
    }
}
