//! When a watching pilot takes control from the agent, and when it gives it back: the
//! heart of intervention-based DAgger (paper, section 3.3).
//!
//! - **Takeover**: the agent's current command, held constant and rolled forward for
//!   `lookahead_s`, brings the airframe (grown by `margin_m`) into contact with something,
//!   or out of the water (a pilot does not let the UAV wander over the forest). The pilot
//!   reacts after its reaction delay.
//! - **Hand-back**: the pilot has flown for at least `min_hold_s`, and the agent's current
//!   command has been safe by the same prediction (over `lookahead_s`, with `margin_m`) for
//!   `safe_time_s` in a row.

use serde::{Deserialize, Serialize};

use super::rollout::predict;
use super::sight::View;
use crate::flight::{FlightParams, FlightState};
use crate::world::World;

/// When the pilot judges the agent about to fail.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TakeoverRule {
    /// How far ahead the agent's command is rolled, s (expert: 3.0; beginner: 2.0).
    pub lookahead_s: f32,
    /// Extra radius the pilot wants kept from obstacles, m (expert: 0.5; beginner: 0.3).
    pub margin_m: f32,
}

/// When the pilot returns control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandbackRule {
    /// Shortest time the pilot keeps control, s (expert: 1.5; beginner: 3.0).
    pub min_hold_s: f32,
    /// How long the agent's command must look safe in a row, s (expert: 1.0; beginner: 1.5).
    pub safe_time_s: f32,
    /// Look-ahead of the safety prediction, s (expert: 3.0; beginner: 2.0).
    pub lookahead_s: f32,
    /// Margin of the safety prediction, m (expert: 0.6; beginner: 0.4).
    pub margin_m: f32,
}

/// Whether the agent's command, held for the look-ahead, touches something in `view`
/// (with the margin) or leaves the water.
pub fn unsafe_command(
    world: &World,
    state: &FlightState,
    agent_dps: f32,
    lookahead_s: f32,
    margin_m: f32,
    flight: &FlightParams,
    view: &View,
) -> bool {
    let p = predict(
        world,
        state,
        flight.clamp_command(agent_dps),
        lookahead_s,
        margin_m,
        flight,
        view,
    );
    p.contact_s.is_some() || p.leaves_water_s.is_some()
}

/// Who flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Control {
    /// The learned agent.
    Agent,
    /// The (simulated or human) pilot.
    Pilot,
}

/// A change of control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Transition {
    /// The pilot took control.
    Takeover,
    /// The pilot gave control back.
    Handback,
}

/// The watching pilot's state machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Supervision {
    /// Who flies now.
    pub control: Control,
    /// Time since the takeover rule first fired while the agent still flies, s.
    pub noticed_s: Option<f32>,
    /// Time the pilot has held control, s.
    pub held_s: f32,
    /// Time the agent's command has looked safe in a row while the pilot flies, s.
    pub safe_s: f32,
}

impl Default for Supervision {
    fn default() -> Self {
        Self {
            control: Control::Agent,
            noticed_s: None,
            held_s: 0.0,
            safe_s: 0.0,
        }
    }
}

impl Supervision {
    /// Advances by one control step of `dt_s`. `agent_unsafe` is the verdict for the agent's
    /// current command (under the takeover rule while the agent flies, the hand-back rule's
    /// prediction while the pilot flies); `reaction_s` is the pilot's reaction delay.
    pub fn update(
        &mut self,
        agent_unsafe: bool,
        dt_s: f32,
        reaction_s: f32,
        handback: &HandbackRule,
    ) -> Option<Transition> {
        match self.control {
            Control::Agent => {
                if agent_unsafe || self.noticed_s.is_some() {
                    let noticed = self.noticed_s.map_or(0.0, |t| t + dt_s);
                    self.noticed_s = Some(noticed);
                    if noticed + 1e-4 >= reaction_s {
                        *self = Supervision {
                            control: Control::Pilot,
                            ..Default::default()
                        };
                        return Some(Transition::Takeover);
                    }
                }
                None
            }
            Control::Pilot => {
                self.held_s += dt_s;
                self.safe_s = if agent_unsafe {
                    0.0
                } else {
                    self.safe_s + dt_s
                };
                if self.held_s + 1e-4 >= handback.min_hold_s
                    && self.safe_s + 1e-4 >= handback.safe_time_s
                {
                    *self = Supervision::default();
                    return Some(Transition::Handback);
                }
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule() -> HandbackRule {
        HandbackRule {
            min_hold_s: 1.0,
            safe_time_s: 0.5,
            lookahead_s: 2.0,
            margin_m: 0.5,
        }
    }

    #[test]
    fn takes_over_after_the_reaction_delay_and_hands_back_when_safe() {
        let mut s = Supervision::default();
        assert_eq!(s.update(false, 0.1, 0.3, &rule()), None);
        // Fires at t=0; reacts 0.3 s later (fourth step).
        assert_eq!(s.update(true, 0.1, 0.3, &rule()), None);
        assert_eq!(s.update(false, 0.1, 0.3, &rule()), None);
        assert_eq!(s.update(false, 0.1, 0.3, &rule()), None);
        assert_eq!(
            s.update(false, 0.1, 0.3, &rule()),
            Some(Transition::Takeover)
        );
        assert_eq!(s.control, Control::Pilot);
        // Held for at least 1 s, safe for 0.5 s: the tenth step hands back.
        let mut t = None;
        for k in 1..=20 {
            if let Some(tr) = s.update(false, 0.1, 0.3, &rule()) {
                t = Some((k, tr));
                break;
            }
        }
        assert_eq!(t, Some((10, Transition::Handback)));
    }

    #[test]
    fn unsafe_moments_reset_the_safe_streak() {
        let mut s = Supervision {
            control: Control::Pilot,
            held_s: 5.0,
            ..Default::default()
        };
        for _ in 0..4 {
            assert_eq!(s.update(false, 0.1, 0.0, &rule()), None);
        }
        assert_eq!(s.update(true, 0.1, 0.0, &rule()), None);
        assert_eq!(s.safe_s, 0.0);
    }
}
