//! Camera frames and network views into a recording, compressed (and the VAE's
//! reconstruction decoded) on a worker thread so that recording adds little to a flight's
//! wall time.

use std::sync::mpsc;
use std::thread::JoinHandle;

use image::ImageEncoder;
use image::codecs::png::PngEncoder;
use rerun::{EncodedImage, RecordingStream, Transform3D};

use super::RecordError;
use super::schema::{self, flight_entity};
use crate::nets::Heatmap;
use crate::observation::Frame;
use crate::policy::Explanation;

/// JPEG quality of camera frames (1–100).
pub const FRAME_JPEG_QUALITY: u8 = 60;
/// Opacity of the attention overlay.
pub const ATTENTION_OPACITY: f32 = 0.55;
/// Steps queued for the worker at most (1 s of sim time at 10 Hz), so that the encoder
/// never falls far behind the flight.
const QUEUE_STEPS: usize = 10;

struct Job {
    t_s: f32,
    step: u64,
    frame: Frame,
    explanation: Option<Explanation>,
}

/// Encodes and logs the images of one flight in the background.
pub struct ImageWriter {
    tx: Option<mpsc::SyncSender<Job>>,
    worker: Option<JoinHandle<Result<(), RecordError>>>,
}

impl ImageWriter {
    /// Starts the worker for flight `id`.
    pub fn new(rec: &RecordingStream, id: &str) -> Self {
        let (tx, rx) = mpsc::sync_channel::<Job>(QUEUE_STEPS);
        let rec = rec.clone();
        let id = id.to_string();
        let worker = std::thread::spawn(move || -> Result<(), RecordError> {
            // The encoder takes the CPU the renderer and the control loop leave idle.
            crate::threads::lower_this_threads_priority(WORKER_NICE);
            let mut scaled_for: Option<(u32, u32, u32, u32)> = None;
            for job in rx {
                rec.set_duration_secs(schema::TIMELINE_SIM, job.t_s as f64);
                rec.set_time_sequence(schema::TIMELINE_STEP, job.step as i64);
                let e = |leaf| flight_entity(&id, leaf);
                rec.log(
                    e(schema::CAMERA_FRAME),
                    &EncodedImage::from_file_contents(jpeg(&job.frame)?).with_draw_order(0.0),
                )?;
                let Some(x) = job.explanation else { continue };
                if let Some(h) = &x.attention {
                    // Stretch the heatmap over the frame (logged once per resolution).
                    let key = (h.width, h.height, job.frame.width, job.frame.height);
                    if scaled_for != Some(key) {
                        let sx = job.frame.width as f32 / h.width as f32;
                        let sy = job.frame.height as f32 / h.height as f32;
                        rec.log_static(
                            e(schema::CAMERA_ATTENTION),
                            &Transform3D::from_scale([sx, sy, 1.0]),
                        )?;
                        scaled_for = Some(key);
                    }
                    rec.log(
                        e(schema::CAMERA_ATTENTION),
                        &EncodedImage::from_file_contents(heatmap_png(h)?)
                            .with_opacity(ATTENTION_OPACITY)
                            .with_draw_order(1.0),
                    )?;
                }
                if let Some(input) = &x.input {
                    rec.log(
                        e(schema::NETWORK_INPUT),
                        &EncodedImage::from_file_contents(jpeg(input)?),
                    )?;
                }
                if let Some(r) = &x.reconstruction {
                    rec.log(
                        e(schema::NETWORK_RECONSTRUCTION),
                        &EncodedImage::from_file_contents(jpeg(&r.image())?),
                    )?;
                }
            }
            Ok(())
        });
        Self {
            tx: Some(tx),
            worker: Some(worker),
        }
    }

    /// Queues the images of one step.
    pub fn push(
        &self,
        t_s: f32,
        step: u64,
        frame: &Frame,
        explanation: Option<&Explanation>,
    ) -> Result<(), RecordError> {
        let job = Job {
            t_s,
            step,
            frame: frame.clone(),
            explanation: explanation.cloned(),
        };
        match &self.tx {
            Some(tx) if tx.send(job).is_ok() => Ok(()),
            // The worker stopped early; `finish` reports why.
            _ => Err(RecordError::EncoderStopped),
        }
    }

    /// Waits until every queued image is written.
    pub fn finish(mut self) -> Result<(), RecordError> {
        drop(self.tx.take());
        match self.worker.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(RecordError::EncoderStopped),
            None => Ok(()),
        }
    }
}

/// The image worker's nice value: it yields to the renderer's threads on an idle machine
/// (bench record, medians: +26 % at nice 0, +19 % here) and still gets about a third of a
/// normal thread's CPU share on a busy one, enough to keep up (a recorded flight beside two
/// busy loops: 11.8 s at nice 0, 13.3 s here, 21 s at nice 10, 62 s at nice 19).
const WORKER_NICE: i32 = 5;

/// JPEG bytes of a frame.
pub fn jpeg(frame: &Frame) -> Result<Vec<u8>, RecordError> {
    let too_large = || RecordError::FrameTooLarge {
        width: frame.width,
        height: frame.height,
    };
    let width = u16::try_from(frame.width).map_err(|_| too_large())?;
    let height = u16::try_from(frame.height).map_err(|_| too_large())?;
    let mut out = Vec::with_capacity(16 * 1024);
    jpeg_encoder::Encoder::new(&mut out, FRAME_JPEG_QUALITY).encode(
        &frame.rgb,
        width,
        height,
        jpeg_encoder::ColorType::Rgb,
    )?;
    Ok(out)
}

/// A heatmap as a PNG with a "turbo-like" colour ramp, transparent where the value is low.
pub fn heatmap_png(h: &Heatmap) -> Result<Vec<u8>, RecordError> {
    let rgba: Vec<u8> = h
        .values
        .iter()
        .flat_map(|&v| {
            let v = v.clamp(0.0, 1.0);
            let [r, g, b] = heat_colour(v);
            [r, g, b, (v.sqrt() * 255.0) as u8]
        })
        .collect();
    let mut out = Vec::new();
    PngEncoder::new(&mut out).write_image(
        &rgba,
        h.width,
        h.height,
        image::ExtendedColorType::Rgba8,
    )?;
    Ok(out)
}

/// The colour of a heat value in [0, 1]: blue → green → yellow → red.
pub fn heat_colour(v: f32) -> [u8; 3] {
    let stops = [
        [0.1, 0.2, 0.9],
        [0.1, 0.8, 0.3],
        [1.0, 0.9, 0.1],
        [0.95, 0.15, 0.1],
    ];
    let x = v * 3.0;
    let i = (x.floor() as usize).min(2);
    let t = x - i as f32;
    let (a, b) = (stops[i], stops[i + 1]);
    [0, 1, 2].map(|c| ((a[c] + (b[c] - a[c]) * t) * 255.0) as u8)
}
