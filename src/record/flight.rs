//! One flight into a recording: trajectory, UAV, yaw rates, signals, events and metadata
//! under `flights/<id>/`. Rows are buffered and written in bulk (`send_columns`) every
//! 10 s of sim time, so a killed run keeps all but its last 10 s.

use rerun::{
    LineStrips2D, Points2D, RecordingStream, Scalars, SeriesLines, TextDocument, TextLog,
    TimeColumn,
};
use serde::Serialize;

use super::RecordError;
use super::colors;
use super::images::ImageWriter;
use super::map::map_xy;
use super::schema::{self, flight_entity};
use crate::episode::{Event, StepRecord, Summary};
use crate::observation::Frame;
use crate::pilot::Control;
use crate::policy::Explanation;

/// Length of the frustum lines drawn on the map, m.
const FRUSTUM_M: f32 = 8.0;

/// Rows buffered before a bulk write (100 steps = 10 s of sim time at 10 Hz): large
/// chunks keep files small and quick to open; a killed run loses at most its last 10 s.
const FLUSH_ROWS: usize = 100;
/// Steps per block when a viewer follows the file as it is written (`live`): 0.5 s.
const LIVE_FLUSH_ROWS: usize = 5;

/// A time series being buffered.
#[derive(Default)]
struct Series {
    times: Vec<f64>,
    steps: Vec<i64>,
    values: Vec<f64>,
}

impl Series {
    fn push(&mut self, t: f32, step: u64, v: f32) {
        self.times.push(t as f64);
        self.steps.push(step as i64);
        self.values.push(v as f64);
    }

    fn flush(&mut self, rec: &RecordingStream, path: &str) -> Result<(), RecordError> {
        if self.times.is_empty() {
            return Ok(());
        }
        rec.send_columns(
            path,
            [
                TimeColumn::new_duration_secs(schema::TIMELINE_SIM, self.times.drain(..)),
                TimeColumn::new_sequence(schema::TIMELINE_STEP, self.steps.drain(..)),
            ],
            Scalars::new(self.values.drain(..)).columns_of_unit_batches()?,
        )?;
        Ok(())
    }
}

/// Buffered UAV rows: times, steps, map positions, colours.
type UavRows = (Vec<f64>, Vec<i64>, Vec<[f32; 2]>, Vec<[u8; 3]>);

/// Records one flight into an open recording.
pub struct FlightRecorder {
    rec: RecordingStream,
    id: String,
    series: Vec<(String, Series)>,
    uav: UavRows,
    frustums: Vec<[[f32; 2]; 3]>,
    images: Option<ImageWriter>,
    hfov_deg: f32,
    spans: Vec<(Control, Vec<[f32; 2]>)>,
    rows: usize,
    live: bool,
}

impl FlightRecorder {
    /// Starts flight `id`, logging its metadata (any serialisable description) and series
    /// styles; `hfov_deg` is the camera's horizontal field of view (for the map's frustum).
    pub fn new(
        rec: &RecordingStream,
        id: &str,
        meta: &impl Serialize,
        hfov_deg: f32,
    ) -> Result<Self, RecordError> {
        let e = |leaf| flight_entity(id, leaf);
        let json = serde_json::to_string_pretty(meta)?;
        rec.log_static(
            e(schema::META),
            &TextDocument::new(format!("# Flight `{id}`\n\n```json\n{json}\n```\n"))
                .with_media_type(rerun::MediaType::markdown()),
        )?;
        let styles: [(&str, &str, [u8; 3]); 6] = [
            (schema::YAW_AGENT, "agent (deg/s)", colors::AGENT),
            (schema::YAW_PILOT, "pilot (deg/s)", colors::PILOT),
            (schema::YAW_EXECUTED, "executed (deg/s)", colors::EXECUTED),
            (
                schema::PILOT_IN_CONTROL,
                "pilot in control (×45)",
                colors::FAILURE,
            ),
            (schema::DISTANCE, "distance (m)", colors::AGENT),
            (schema::CLEARANCE, "clearance (m)", colors::CLEARANCE),
        ];
        rec.log_static(
            e(schema::UAV),
            &Points2D::update_fields()
                .with_radii([0.6])
                .with_draw_order(10.0),
        )?;
        for (leaf, name, colour) in styles {
            rec.log_static(
                e(leaf),
                &SeriesLines::new()
                    .with_names([format!("{id}: {name}")])
                    .with_colors([colour]),
            )?;
        }
        Ok(Self {
            rec: rec.clone(),
            id: id.to_string(),
            series: styles
                .iter()
                .map(|(leaf, ..)| (e(leaf), Series::default()))
                .collect(),
            uav: Default::default(),
            frustums: Vec::new(),
            images: None,
            hfov_deg,
            spans: Vec::new(),
            rows: 0,
            live: false,
        })
    }

    /// Adds one step with what the camera saw and how the controller explained its command.
    pub fn record(
        &mut self,
        r: &StepRecord,
        frame: Option<&Frame>,
        explanation: Option<&Explanation>,
    ) -> Result<(), RecordError> {
        let (t, k) = (r.t_s, r.step);
        if let Some(frame) = frame {
            let writer = self
                .images
                .get_or_insert_with(|| ImageWriter::new(&self.rec, &self.id));
            writer.push(t, k, frame, explanation)?;
        }
        let values = [
            r.agent_dps,
            r.pilot_dps,
            Some(r.executed_dps),
            Some(if r.control == Control::Pilot {
                45.0
            } else {
                0.0
            }),
            Some(r.distance_m),
            Some(r.clearance_m),
        ];
        for ((_, s), v) in self.series.iter_mut().zip(values) {
            if let Some(v) = v {
                s.push(t, k, v);
            }
        }
        let xy = map_xy(r.position[0], r.position[1]);
        let colour = match r.control {
            Control::Agent => colors::AGENT,
            Control::Pilot => colors::PILOT,
        };
        self.uav.0.push(t as f64);
        self.uav.1.push(k as i64);
        self.uav.2.push(xy);
        self.uav.3.push(colour);
        let h = r.heading_deg.to_radians();
        let half = (self.hfov_deg * 0.5).to_radians();
        let ray = |a: f32| {
            map_xy(
                r.position[0] + FRUSTUM_M * a.cos(),
                r.position[1] + FRUSTUM_M * a.sin(),
            )
        };
        self.frustums.push([ray(h + half), xy, ray(h - half)]);
        match self.spans.last_mut() {
            Some((c, pts)) if *c == r.control => pts.push(xy),
            _ => {
                // Start the new span where the last one ended, so the path has no gaps.
                let mut pts: Vec<[f32; 2]> = self
                    .spans
                    .last()
                    .and_then(|(_, p)| p.last().copied())
                    .into_iter()
                    .collect();
                pts.push(xy);
                self.spans.push((r.control, pts));
            }
        }
        for event in &r.events {
            self.log_event(r, event)?;
        }
        self.rows += 1;
        let block = if self.live {
            LIVE_FLUSH_ROWS
        } else {
            FLUSH_ROWS
        };
        if self.rows.is_multiple_of(block) {
            self.flush()?;
            if self.live {
                // Past the batcher's 5 s tick, to the file now. A sink that fails here fails
                // again in the file's final flush, which names the file (`RecordError::Flush`).
                let _ = self.rec.flush_async();
            }
        }
        Ok(())
    }

    /// Logs why the flight stopped early at sim time `t_s`, step `step` (the camera failed,
    /// say), as an error in the flight's events.
    pub fn stopped(&self, t_s: f32, step: u64, why: &str) -> Result<(), RecordError> {
        self.log_text(t_s, step, &format!("stopped: {why}"), "ERROR")
    }

    fn log_event(&self, r: &StepRecord, event: &Event) -> Result<(), RecordError> {
        let (text, level) = match event {
            Event::Takeover => ("takeover: the pilot took control".to_string(), "WARN"),
            Event::Handback => ("hand-back: the agent flies again".to_string(), "INFO"),
            Event::Failure(f) => (
                format!(
                    "failure: {} at ({:.1}, {:.1}) m, {:.1} m along the river",
                    f.tags().join(", "),
                    f.position.x,
                    f.position.y,
                    f.progress_m
                ),
                "ERROR",
            ),
            Event::Respawn => ("respawn: put back in the corridor".to_string(), "INFO"),
            Event::Finished => ("success: reached the river's end".to_string(), "INFO"),
            Event::TimeLimit => ("time limit reached".to_string(), "WARN"),
        };
        self.log_text(r.t_s, r.step, &text, level)
    }

    fn log_text(&self, t_s: f32, step: u64, text: &str, level: &str) -> Result<(), RecordError> {
        self.rec.set_duration_secs(schema::TIMELINE_SIM, t_s as f64);
        self.rec
            .set_time_sequence(schema::TIMELINE_STEP, step as i64);
        self.rec.log(
            flight_entity(&self.id, schema::EVENTS),
            &TextLog::new(format!("[{}] {text}", self.id)).with_level(level),
        )?;
        Ok(())
    }

    fn flush(&mut self) -> Result<(), RecordError> {
        for (path, s) in &mut self.series {
            s.flush(&self.rec, path)?;
        }
        let (times, steps, xy, colours) = &mut self.uav;
        if !times.is_empty() {
            self.rec.send_columns(
                flight_entity(&self.id, schema::FRUSTUM),
                [
                    TimeColumn::new_duration_secs(schema::TIMELINE_SIM, times.iter().copied()),
                    TimeColumn::new_sequence(schema::TIMELINE_STEP, steps.iter().copied()),
                ],
                LineStrips2D::new(self.frustums.drain(..)).columns_of_unit_batches()?,
            )?;
            self.rec.send_columns(
                flight_entity(&self.id, schema::UAV),
                [
                    TimeColumn::new_duration_secs(schema::TIMELINE_SIM, times.drain(..)),
                    TimeColumn::new_sequence(schema::TIMELINE_STEP, steps.drain(..)),
                ],
                Points2D::new(xy.drain(..))
                    .with_colors(std::mem::take(colours))
                    .columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }

    /// Writes the flight in half-second blocks, for a viewer that follows the file as it
    /// is written (`rivernav view --follow`), instead of 10 s ones.
    pub fn set_live(&mut self) {
        self.live = true;
    }

    /// Writes what is buffered, the whole path (coloured by who flew) and the failure markers.
    pub fn finish(mut self, summary: &Summary) -> Result<(), RecordError> {
        self.flush()?;
        if let Some(images) = self.images.take() {
            images.finish()?;
        }
        self.rec.log_static(
            flight_entity(&self.id, schema::PATH),
            &LineStrips2D::new(self.spans.iter().map(|(_, p)| p.clone()))
                .with_colors(self.spans.iter().map(|(c, _)| match c {
                    Control::Agent => colors::AGENT,
                    Control::Pilot => colors::PILOT,
                }))
                .with_radii([0.7])
                .with_draw_order(5.0),
        )?;
        let json = serde_json::to_string(summary)?;
        self.rec.log_static(
            flight_entity(&self.id, schema::SUMMARY),
            &TextDocument::new(json),
        )?;
        let f = &summary.failures;
        self.rec.log_static(
            flight_entity(&self.id, schema::FAILURES),
            &Points2D::new(f.iter().map(|f| map_xy(f.position.x, f.position.y)))
                .with_radii([0.8])
                .with_colors([colors::FAILURE])
                .with_labels(f.iter().map(|f| {
                    format!(
                        "{}: {} at {:.0} m",
                        self.id,
                        f.tags().join(", "),
                        f.progress_m
                    )
                }))
                .with_show_labels(true)
                .with_draw_order(20.0),
        )?;
        Ok(())
    }
}
