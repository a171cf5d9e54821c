//! Rolling a constant yaw-rate command forward through the flight model: the prediction
//! both the expert planner and the takeover rule are built on.

use super::sight::View;
use crate::flight::{FlightParams, FlightState, integrate};
use crate::world::{Contact, World};

/// What a constant command leads to within a horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Time until the UAV, inflated by the margin, first touches something, s (`None`: never).
    pub contact_s: Option<f32>,
    /// Time until it first leaves the water, s (`None`: never).
    pub leaves_water_s: Option<f32>,
    /// Final state.
    pub end: FlightState,
    /// Final lateral offset from the centerline, m.
    pub end_lateral_m: f32,
}

/// Step of the prediction, s.
pub const ROLLOUT_DT_S: f32 = 0.2;

/// Predicts `horizon_s` of flight under a constant `command_dps`, checking for contact with
/// the airframe radius grown by `margin_m`; obstacles out of `view` are not known (the
/// terrain always is).
pub fn predict(
    world: &World,
    start: &FlightState,
    command_dps: f32,
    horizon_s: f32,
    margin_m: f32,
    flight: &FlightParams,
    view: &View,
) -> Prediction {
    let mut state = *start;
    let mut contact_s = None;
    let mut leaves_water_s = None;
    let mut lateral = 0.0;
    let steps = (horizon_s / ROLLOUT_DT_S).ceil() as usize;
    for k in 1..=steps {
        integrate(&mut state, command_dps, flight, ROLLOUT_DT_S, None);
        let coord = world
            .river
            .project_near(state.position.xy(), state.progress_m);
        state.progress_m = coord.s_m;
        lateral = coord.lateral_m;
        let t = k as f32 * ROLLOUT_DT_S;
        if leaves_water_s.is_none() && coord.lateral_m.abs() > world.river.width_at(coord.s_m) * 0.5
        {
            leaves_water_s = Some(t);
        }
        let touches = match world.contact(&state.position, flight.radius_m + margin_m, &coord) {
            Some(Contact::Obstacle(_)) => view.sees(state.position.xy()),
            Some(Contact::Terrain) => true,
            None => false,
        };
        if touches {
            contact_s = Some(t);
            break;
        }
    }
    Prediction {
        contact_s,
        leaves_water_s,
        end: state,
        end_lateral_m: lateral,
    }
}
