//! What a pilot can see: a view cone ahead of the UAV, limited in range, with distances
//! misjudged. A pilot plans and judges the agent only by the obstacles inside it; the
//! banks (leaving the water, the ground) it always sees.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::flight::FlightState;

/// A pilot's perception.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sight {
    /// How far ahead obstacles are noticed, m (expert: 8; beginner: 5).
    pub range_m: f32,
    /// Half the view cone's angle about the heading, degrees (expert: 55; beginner: 40).
    pub half_fov_deg: f32,
    /// Standard deviation of the misjudged clearance at each decision, m (expert: 0.05;
    /// beginner: 0.2).
    pub distance_noise_m: f32,
}

impl Default for Sight {
    /// Sees everything, exactly (the planner's privileged view).
    fn default() -> Self {
        Self {
            range_m: 1000.0,
            half_fov_deg: 180.0,
            distance_noise_m: 0.0,
        }
    }
}

/// The view cone from one pose.
#[derive(Debug, Clone, Copy)]
pub struct View {
    origin: Vector2<f32>,
    forward: Vector2<f32>,
    range_m: f32,
    cos_half_fov: f32,
}

impl View {
    /// Everything is seen (no cone, no range).
    pub fn everything() -> Self {
        Self {
            origin: Vector2::zeros(),
            forward: Vector2::x(),
            range_m: f32::INFINITY,
            cos_half_fov: -1.0,
        }
    }

    /// What `sight` covers from `state`.
    pub fn from(sight: &Sight, state: &FlightState) -> Self {
        Self {
            origin: state.position.xy(),
            forward: Vector2::new(state.heading_rad.cos(), state.heading_rad.sin()),
            range_m: sight.range_m,
            cos_half_fov: sight.half_fov_deg.min(180.0).to_radians().cos(),
        }
    }

    /// Whether a point is in view.
    pub fn sees(&self, p: Vector2<f32>) -> bool {
        let d = p - self.origin;
        let r = d.norm();
        if r > self.range_m {
            return false;
        }
        r < 1e-3 || d.dot(&self.forward) >= self.cos_half_fov * r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn a_cone_sees_ahead_within_range_and_not_behind_or_beyond() {
        let state = FlightState {
            t_s: 0.0,
            position: Vector3::new(1.0, 1.0, 5.0),
            heading_rad: std::f32::consts::FRAC_PI_2,
            yaw_rate_dps: 0.0,
            distance_m: 0.0,
            progress_m: 0.0,
            altitude_error_m: 0.0,
        };
        let sight = Sight {
            range_m: 5.0,
            half_fov_deg: 45.0,
            distance_noise_m: 0.0,
        };
        let v = View::from(&sight, &state);
        assert!(v.sees(Vector2::new(1.0, 5.0)));
        assert!(v.sees(Vector2::new(3.0, 4.0)));
        assert!(!v.sees(Vector2::new(1.0, 7.0)), "beyond range");
        assert!(!v.sees(Vector2::new(4.0, 2.0)), "outside the cone");
        assert!(!v.sees(Vector2::new(1.0, -1.0)), "behind");
        assert!(View::everything().sees(Vector2::new(-100.0, 3.0)));
    }
}
