//! What a step emits and what a flight adds up to.

use serde::{Deserialize, Serialize};

use crate::failure::Failure;
use crate::pilot::Control;

/// Something that happened during a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The pilot took control from the agent.
    Takeover,
    /// The pilot gave control back.
    Handback,
    /// The UAV failed.
    Failure(Failure),
    /// The UAV was put back after a failure.
    Respawn,
    /// The UAV reached the river's end.
    Finished,
    /// The time limit ran out.
    TimeLimit,
}

/// One control step, as observed: the pose the decision was made from, the commands, and
/// what happened until the next step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Step index from 0.
    pub step: u64,
    /// Sim time at the observation, s.
    pub t_s: f32,
    /// Position at the observation, world frame, m.
    pub position: [f32; 3],
    /// Heading, degrees (0 = +x, counter-clockwise).
    pub heading_deg: f32,
    /// Actual yaw rate, deg/s.
    pub yaw_rate_dps: f32,
    /// The agent's command, deg/s (none without an agent).
    pub agent_dps: Option<f32>,
    /// The pilot's command, deg/s (none without a pilot).
    pub pilot_dps: Option<f32>,
    /// The command flown, deg/s.
    pub executed_dps: f32,
    /// Who flew this step.
    pub control: Control,
    /// Path length flown, m.
    pub distance_m: f32,
    /// Progress along the river, m.
    pub progress_m: f32,
    /// Lateral offset from the centerline, m (left positive).
    pub lateral_m: f32,
    /// Distance to the nearest obstacle surface (capped at 5 m; NaN when not measured), m.
    pub clearance_m: f32,
    /// Events during this step.
    pub events: Vec<Event>,
}

/// A flight's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Control steps flown.
    pub steps: u64,
    /// Sim time, s.
    pub sim_time_s: f32,
    /// Path length flown, m.
    pub distance_m: f32,
    /// Progress along the river at the end, m.
    pub progress_m: f32,
    /// Whether the river's end was reached.
    pub finished: bool,
    /// Failures, in order.
    pub failures: Vec<Failure>,
    /// Number of takeovers.
    pub interventions: u32,
    /// Time under pilot control, s.
    pub pilot_time_s: f32,
    /// Path length flown before the first failure (all of it if none), m.
    pub distance_before_first_failure_m: f32,
}
