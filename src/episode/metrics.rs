//! The paper's metrics (section 4), each defined once, here, from a flight's step records.
//! DAgger, the experiments and the reports all call these functions.

use serde::{Deserialize, Serialize};

use super::{Event, StepRecord};
use crate::pilot::Control;

/// A flight's metrics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FlightMetrics {
    /// Control steps flown.
    pub steps: u64,
    /// Flight time, s.
    pub time_s: f32,
    /// Time under pilot control, s.
    pub pilot_time_s: f32,
    /// Path length flown, m.
    pub distance_m: f32,
    /// Path length flown under the agent's control, m.
    pub agent_distance_m: f32,
    /// Takeovers by the pilot.
    pub takeovers: u32,
    /// Crashes (collisions, or leaving the river where the rules count it).
    pub crashes: u32,
    /// "Intervention rate from the human pilots during the training": the share of flight
    /// time under pilot control, 0–1.
    pub intervention_rate: f32,
    /// "Maximum distance that an agent can travel without human interventions": the path
    /// length flown from the start to the first failure (takeover or crash), or all of it
    /// when none happened, m.
    pub distance_before_first_failure_m: f32,
    /// "Average distance traveled per failure", where "an intervention from human pilot
    /// is performed and considered as a failure when the UAV is about to crash": the
    /// distance flown by the agent itself divided by the failures (takeovers plus crashes);
    /// a flight without failure counts as one, so the value is a lower bound, m.
    pub distance_per_failure_m: f32,
    /// "Processing time for each frame to generate the control command": mean over the
    /// agent's frames, ms (none when no controller reported it).
    pub processing_ms: Option<f32>,
}

impl FlightMetrics {
    /// Takeovers plus crashes.
    pub fn failures(&self) -> u32 {
        self.takeovers + self.crashes
    }
}

/// Builds `FlightMetrics` step by step, as a flight runs.
#[derive(Debug, Clone, Default)]
pub struct MetricsBuilder {
    m: FlightMetrics,
    last_distance_m: Option<f32>,
    last_control: Option<Control>,
    first_failure_seen: bool,
    step_dt_s: f32,
    processing_sum_ms: f64,
    processing_n: u32,
}

impl MetricsBuilder {
    /// Metrics of a flight whose control steps last `step_dt_s`.
    pub fn new(step_dt_s: f32) -> Self {
        Self {
            step_dt_s,
            ..Self::default()
        }
    }

    /// Adds one step and, when the agent reported it, its processing time.
    pub fn push(&mut self, r: &StepRecord, processing_ms: Option<f32>) {
        self.account_distance(r.distance_m);
        self.m.steps += 1;
        self.m.time_s += self.step_dt_s;
        if r.control == Control::Pilot {
            self.m.pilot_time_s += self.step_dt_s;
        }
        self.last_control = Some(r.control);
        for e in &r.events {
            let failed = match e {
                Event::Takeover => {
                    self.m.takeovers += 1;
                    true
                }
                Event::Failure(_) => {
                    self.m.crashes += 1;
                    true
                }
                _ => false,
            };
            if failed && !self.first_failure_seen {
                self.first_failure_seen = true;
                self.m.distance_before_first_failure_m = r.distance_m;
            }
        }
        if let Some(ms) = processing_ms {
            self.processing_sum_ms += f64::from(ms);
            self.processing_n += 1;
        }
    }

    /// The metrics, given the path length at the flight's end.
    pub fn finish(mut self, final_distance_m: f32) -> FlightMetrics {
        self.account_distance(final_distance_m);
        let m = &mut self.m;
        m.intervention_rate = if m.time_s > 0.0 {
            m.pilot_time_s / m.time_s
        } else {
            0.0
        };
        if !self.first_failure_seen {
            m.distance_before_first_failure_m = m.distance_m;
        }
        m.distance_per_failure_m = m.agent_distance_m / m.failures().max(1) as f32;
        m.processing_ms = (self.processing_n > 0)
            .then(|| (self.processing_sum_ms / f64::from(self.processing_n)) as f32);
        self.m
    }

    /// Credits the path flown since the last observation to whoever was flying.
    fn account_distance(&mut self, distance_m: f32) {
        if let Some(last) = self.last_distance_m {
            let flown = (distance_m - last).max(0.0);
            self.m.distance_m += flown;
            if self.last_control == Some(Control::Agent) {
                self.m.agent_distance_m += flown;
            }
        }
        self.last_distance_m = Some(distance_m);
    }
}

/// Metrics over several flights: times and distances summed, so that rates are
/// time-weighted; the maximum distance is the mean over flights; processing time the mean
/// over flights that report it.
pub fn combine(flights: &[FlightMetrics]) -> FlightMetrics {
    let mut m = FlightMetrics::default();
    let mut processing = Vec::new();
    for f in flights {
        m.steps += f.steps;
        m.time_s += f.time_s;
        m.pilot_time_s += f.pilot_time_s;
        m.distance_m += f.distance_m;
        m.agent_distance_m += f.agent_distance_m;
        m.takeovers += f.takeovers;
        m.crashes += f.crashes;
        m.distance_before_first_failure_m += f.distance_before_first_failure_m;
        processing.extend(f.processing_ms);
    }
    if !flights.is_empty() {
        m.distance_before_first_failure_m /= flights.len() as f32;
    }
    m.intervention_rate = if m.time_s > 0.0 {
        m.pilot_time_s / m.time_s
    } else {
        0.0
    };
    m.distance_per_failure_m = m.agent_distance_m / m.failures().max(1) as f32;
    m.processing_ms =
        (!processing.is_empty()).then(|| processing.iter().sum::<f32>() / processing.len() as f32);
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::failure::{Failure, FailureCause};

    fn step(k: u64, distance_m: f32, control: Control, events: Vec<Event>) -> StepRecord {
        StepRecord {
            step: k,
            t_s: k as f32 * 0.1,
            position: [0.0; 3],
            heading_deg: 0.0,
            yaw_rate_dps: 0.0,
            agent_dps: Some(0.0),
            pilot_dps: Some(0.0),
            executed_dps: 0.0,
            control,
            distance_m,
            progress_m: distance_m,
            lateral_m: 0.0,
            clearance_m: f32::NAN,
            events,
        }
    }

    fn crash() -> Event {
        Event::Failure(Failure {
            t_s: 0.0,
            position: Default::default(),
            progress_m: 0.0,
            cause: FailureCause::Branch,
            obstacle: None,
            in_shadow: false,
            water_in_view: None,
        })
    }

    /// Ten steps of 0.2 m: agent for 3, pilot for 4 (takeover at step 3, hand-back at 7),
    /// agent for 3 with a crash at step 8. Flown: 2 m; by the agent (steps 0–2 and 7–9,
    /// the last one ending at 2.0 m): 1.2 m.
    #[test]
    fn metrics_match_a_hand_computed_trace() {
        use Control::{Agent as A, Pilot as P};
        let controls = [A, A, A, P, P, P, P, A, A, A];
        let mut b = MetricsBuilder::new(0.1);
        for (k, &c) in controls.iter().enumerate() {
            let events = match k {
                3 => vec![Event::Takeover],
                7 => vec![Event::Handback],
                8 => vec![crash(), Event::Respawn],
                _ => vec![],
            };
            b.push(
                &step(k as u64, 0.2 * k as f32, c, events),
                Some(2.0 + k as f32),
            );
        }
        let m = b.finish(2.0);
        assert_eq!(m.steps, 10);
        assert!((m.time_s - 1.0).abs() < 1e-6);
        assert!((m.intervention_rate - 0.4).abs() < 1e-6, "{m:?}");
        assert_eq!((m.takeovers, m.crashes, m.failures()), (1, 1, 2));
        assert!((m.distance_m - 2.0).abs() < 1e-5);
        assert!((m.agent_distance_m - 1.2).abs() < 1e-5, "{m:?}");
        assert!((m.distance_before_first_failure_m - 0.6).abs() < 1e-5);
        assert!((m.distance_per_failure_m - 0.6).abs() < 1e-5);
        assert_eq!(m.processing_ms, Some(6.5));
    }

    #[test]
    fn a_clean_flight_counts_its_whole_distance() {
        let mut b = MetricsBuilder::new(0.1);
        for k in 0..5 {
            b.push(&step(k, k as f32, Control::Agent, vec![]), None);
        }
        let m = b.finish(5.0);
        assert_eq!(m.intervention_rate, 0.0);
        assert_eq!(m.distance_before_first_failure_m, 5.0);
        assert_eq!(m.distance_per_failure_m, 5.0);
        assert_eq!(m.processing_ms, None);
    }

    #[test]
    fn combining_weights_rates_by_time() {
        let a = FlightMetrics {
            time_s: 10.0,
            pilot_time_s: 5.0,
            agent_distance_m: 10.0,
            takeovers: 1,
            distance_before_first_failure_m: 4.0,
            ..FlightMetrics::default()
        };
        let b = FlightMetrics {
            time_s: 30.0,
            pilot_time_s: 3.0,
            agent_distance_m: 50.0,
            crashes: 2,
            distance_before_first_failure_m: 8.0,
            ..FlightMetrics::default()
        };
        let m = combine(&[a, b]);
        assert!((m.intervention_rate - 0.2).abs() < 1e-6);
        assert!((m.distance_per_failure_m - 20.0).abs() < 1e-5);
        assert!((m.distance_before_first_failure_m - 6.0).abs() < 1e-6);
    }
}
