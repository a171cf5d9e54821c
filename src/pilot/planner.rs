//! The pilots' planner. Each control step it rolls a fan of constant yaw-rate arcs forward
//! and flies the safest one that follows the river's free corridor, knowing only the
//! obstacles in the pilot's view.

use serde::{Deserialize, Serialize};

use super::rollout::predict;
use super::sight::View;
use crate::flight::{FlightParams, FlightState};
use crate::world::World;

/// Planner weights and horizon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerParams {
    /// Look-ahead of each arc, s (default: 3.0).
    pub horizon_s: f32,
    /// Extra radius kept from obstacles when scoring arcs, m (default: 0.6).
    pub safety_margin_m: f32,
    /// Candidate yaw rates, deg/s (default: 13 rates from −45 to 45).
    pub candidates_dps: Vec<f32>,
    /// Weight on the end point's squared distance from the corridor middle, per m² (default: 0.6).
    pub lateral_weight: f32,
    /// Weight on the end heading's squared error from the river's heading, per rad² (default: 30).
    pub heading_weight: f32,
    /// Weight on the squared change of command, per (deg/s)² (default: 0.002).
    pub smooth_weight: f32,
    /// Cost of turning the other way than last planned, so a pilot commits to one side of an
    /// obstacle instead of dithering (default: 250, a little more than 0.2 s of earlier contact).
    pub switch_cost: f32,
    /// Where in the corridor the pilot likes to fly: offset from its middle, m (+ left).
    #[serde(default)]
    pub side_offset_m: f32,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            horizon_s: 3.0,
            safety_margin_m: 0.6,
            candidates_dps: vec![
                -45.0, -35.0, -25.0, -16.0, -9.0, -4.0, 0.0, 4.0, 9.0, 16.0, 25.0, 35.0, 45.0,
            ],
            lateral_weight: 0.6,
            heading_weight: 30.0,
            smooth_weight: 0.002,
            switch_cost: 250.0,
            side_offset_m: 0.0,
        }
    }
}

impl PlannerParams {
    /// The planner of a pilot with `strategy`: an aggressive pilot keeps less margin and
    /// smooths less; each keeps to its side.
    pub fn with_strategy(strategy: &super::Strategy) -> Self {
        let base = Self::default();
        let a = strategy.aggressiveness.clamp(0.0, 1.0);
        Self {
            safety_margin_m: base.safety_margin_m * (1.25 - 0.5 * a),
            smooth_weight: base.smooth_weight * (1.5 - a),
            side_offset_m: strategy.side_offset_m,
            ..base
        }
    }
}

/// Chooses the best candidate yaw rate from `state`, deg/s; `previous_dps` is the last plan;
/// obstacles out of `view` are unknown.
pub fn plan(
    world: &World,
    state: &FlightState,
    previous_dps: f32,
    params: &PlannerParams,
    flight: &FlightParams,
    view: &View,
) -> f32 {
    // A side preference never takes the pilot out of the middle half of the corridor.
    let half = 0.5 * world.river.corridor_half_m;
    let side_m = params.side_offset_m.clamp(-half, half);
    let mut best = (f32::INFINITY, 0.0);
    for &c in &params.candidates_dps {
        let c = flight.clamp_command(c);
        let p = predict(
            world,
            state,
            c,
            params.horizon_s,
            params.safety_margin_m,
            flight,
            view,
        );
        let mut cost = 0.0;
        if let Some(t) = p.contact_s {
            // The sooner an arc touches something, the worse; any touch outweighs tracking.
            cost += 1000.0 * (params.horizon_s - t + 1.0);
        }
        let s_end = p.end.progress_m;
        let lateral_err = p.end_lateral_m - world.river.corridor_offset_at(s_end) - side_m;
        let heading_err = wrap_angle(p.end.heading_rad - world.river.heading_at(s_end));
        cost += params.lateral_weight * lateral_err * lateral_err
            + params.heading_weight * heading_err * heading_err
            + params.smooth_weight * (c - previous_dps).powi(2);
        if c * previous_dps < 0.0 && c.abs() > 3.0 && previous_dps.abs() > 3.0 {
            cost += params.switch_cost;
        }
        if cost < best.0 {
            best = (cost, c);
        }
    }
    best.1
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let w = (a + std::f32::consts::PI).rem_euclid(tau) - std::f32::consts::PI;
    if w <= -std::f32::consts::PI {
        w + tau
    } else {
        w
    }
}
