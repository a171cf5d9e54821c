//! A controller replayed over recorded frames (`rivernav replay-mcap`), under
//! `flights/<id>/` like a flight: the frames with their attention overlays, the network
//! views, the controller's command (`yaw/agent`) and warnings (`events`). There is no map,
//! pilot or pose in a replay.

use rerun::{RecordingStream, Scalars, SeriesLines, TextDocument, TextLog};
use serde::Serialize;

use super::RecordError;
use super::colors;
use super::images::ImageWriter;
use super::schema::{self, flight_entity};
use crate::observation::Frame;
use crate::policy::Explanation;

/// Records one replay into an open recording.
pub struct ReplayRecorder<'r> {
    rec: &'r RecordingStream,
    id: String,
    images: ImageWriter,
}

impl<'r> ReplayRecorder<'r> {
    /// Starts replay `id` (the controller's name), logging its metadata (any serialisable
    /// description) and the command's series style.
    pub fn new(
        rec: &'r RecordingStream,
        id: &str,
        meta: &impl Serialize,
    ) -> Result<Self, RecordError> {
        let json = serde_json::to_string_pretty(meta)?;
        rec.log_static(
            flight_entity(id, schema::META),
            &TextDocument::new(format!("# Replay `{id}`\n\n```json\n{json}\n```\n"))
                .with_media_type(rerun::MediaType::markdown()),
        )?;
        rec.log_static(
            flight_entity(id, schema::YAW_AGENT),
            &SeriesLines::new()
                .with_names([format!("{id}: command (deg/s)")])
                .with_colors([colors::AGENT]),
        )?;
        Ok(Self {
            rec,
            id: id.to_string(),
            images: ImageWriter::new(rec, id),
        })
    }

    fn set_time(&self, t_s: f64, step: u64) {
        self.rec.set_duration_secs(schema::TIMELINE_SIM, t_s);
        self.rec
            .set_time_sequence(schema::TIMELINE_STEP, step as i64);
    }

    /// Adds one frame, the controller's command for it (deg/s) and its explanation.
    pub fn record(
        &mut self,
        t_s: f64,
        step: u64,
        frame: &Frame,
        command_dps: f32,
        explanation: Option<&Explanation>,
    ) -> Result<(), RecordError> {
        self.images.push(t_s as f32, step, frame, explanation)?;
        self.set_time(t_s, step);
        self.rec.log(
            flight_entity(&self.id, schema::YAW_AGENT),
            &Scalars::new([f64::from(command_dps)]),
        )?;
        Ok(())
    }

    /// Logs a warning (a frame skipped, the input cut short) into the event log.
    pub fn warn(&self, t_s: f64, step: u64, text: &str) -> Result<(), RecordError> {
        self.set_time(t_s, step);
        self.rec.log(
            flight_entity(&self.id, schema::EVENTS),
            &TextLog::new(format!("[{}] {text}", self.id)).with_level("WARN"),
        )?;
        Ok(())
    }

    /// Waits for the images to be written and logs the replay's outcome (JSON, static).
    pub fn finish(self, summary: &impl Serialize) -> Result<(), RecordError> {
        self.images.finish()?;
        let json = serde_json::to_string(summary)?;
        self.rec.log_static(
            flight_entity(&self.id, schema::SUMMARY),
            &TextDocument::new(json),
        )?;
        Ok(())
    }
}
