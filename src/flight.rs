//! The UAV: state, parameters and kinematics. Fixed altitude held by a low-level
//! controller, constant forward speed, and one command: the yaw rate (paper, section 3.4).

use nalgebra::{Vector2, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Flight parameters. Defaults are the paper's (section 3.4) unless noted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightParams {
    /// Forward speed, m/s (default: 2.0; allowed 0.5–5).
    pub speed_mps: f32,
    /// Altitude above the water held by the low-level controller, m (default: 5.0; allowed 1–20).
    pub height_m: f32,
    /// Yaw-rate command limit, deg/s (default: 45).
    pub max_yaw_rate_dps: f32,
    /// Time constant of the first-order yaw-rate response, s (default: 0.2; ours).
    pub yaw_time_constant_s: f32,
    /// Control period, s (default: 0.1, i.e. 10 Hz).
    pub control_dt_s: f32,
    /// Integration substeps per control step (default: 5, i.e. 50 Hz).
    pub substeps: u32,
    /// Standard deviation of the altitude-hold error, m (default: 0.05; ours).
    pub altitude_noise_m: f32,
    /// Correlation time of the altitude-hold error, s (default: 1.0; ours).
    pub altitude_noise_time_s: f32,
    /// Collision radius of the airframe, m (default: 0.3, a small quadrotor; ours).
    pub radius_m: f32,
}

impl Default for FlightParams {
    fn default() -> Self {
        Self {
            speed_mps: 2.0,
            height_m: 5.0,
            max_yaw_rate_dps: 45.0,
            yaw_time_constant_s: 0.2,
            control_dt_s: 0.1,
            substeps: 5,
            altitude_noise_m: 0.05,
            altitude_noise_time_s: 1.0,
            radius_m: 0.3,
        }
    }
}

/// A flight parameter out of its allowed range.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{name} = {value} is out of range; allowed {min}–{max}")]
pub struct ParamError {
    /// Parameter name.
    pub name: &'static str,
    /// Value given.
    pub value: f32,
    /// Smallest allowed.
    pub min: f32,
    /// Largest allowed.
    pub max: f32,
}

impl FlightParams {
    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<(), ParamError> {
        let check = |name, value: f32, min, max| {
            if value.is_finite() && (min..=max).contains(&value) {
                Ok(())
            } else {
                Err(ParamError {
                    name,
                    value,
                    min,
                    max,
                })
            }
        };
        check("height (m)", self.height_m, 1.0, 20.0)?;
        check("speed (m/s)", self.speed_mps, 0.5, 5.0)?;
        check("max yaw rate (deg/s)", self.max_yaw_rate_dps, 1.0, 180.0)?;
        check("yaw time constant (s)", self.yaw_time_constant_s, 0.0, 2.0)?;
        Ok(())
    }

    /// Clamps a yaw-rate command to the limit, deg/s (NaN becomes 0).
    pub fn clamp_command(&self, yaw_rate_dps: f32) -> f32 {
        if yaw_rate_dps.is_nan() {
            0.0
        } else {
            yaw_rate_dps.clamp(-self.max_yaw_rate_dps, self.max_yaw_rate_dps)
        }
    }
}

/// The UAV's state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightState {
    /// Time since the flight began, s.
    pub t_s: f32,
    /// Position in the world frame (z up, water at 0), m.
    pub position: Vector3<f32>,
    /// Heading, rad (0 = +x, counter-clockwise).
    pub heading_rad: f32,
    /// Actual yaw rate, deg/s.
    pub yaw_rate_dps: f32,
    /// Path length flown, m.
    pub distance_m: f32,
    /// Progress along the river's centerline, m.
    pub progress_m: f32,
    /// Altitude-hold error, m (part of the state so flights replay exactly).
    pub altitude_error_m: f32,
}

impl FlightState {
    /// A UAV hovering at `position` facing `heading_rad`, at progress `progress_m`.
    pub fn at(position: Vector3<f32>, heading_rad: f32, progress_m: f32) -> Self {
        Self {
            t_s: 0.0,
            position,
            heading_rad,
            yaw_rate_dps: 0.0,
            distance_m: 0.0,
            progress_m,
            altitude_error_m: 0.0,
        }
    }

    /// Unit forward vector in the horizontal plane.
    pub fn forward(&self) -> Vector2<f32> {
        Vector2::new(self.heading_rad.cos(), self.heading_rad.sin())
    }
}

/// Advances the UAV by one integration substep of `dt_s` under a clamped yaw-rate command.
/// The yaw rate follows the command with a first-order lag; altitude follows its set-point
/// plus an Ornstein–Uhlenbeck error drawn from `rng` (none if `rng` is `None`).
pub fn integrate(
    state: &mut FlightState,
    command_dps: f32,
    params: &FlightParams,
    dt_s: f32,
    rng: Option<&mut ChaCha8Rng>,
) {
    let tau = params.yaw_time_constant_s;
    let alpha = if tau > 0.0 {
        1.0 - (-dt_s / tau).exp()
    } else {
        1.0
    };
    let r0 = state.yaw_rate_dps;
    state.yaw_rate_dps += alpha * (command_dps - r0);
    let heading_mid = state.heading_rad + 0.5 * (r0 + state.yaw_rate_dps).to_radians() * 0.5 * dt_s;
    state.heading_rad += 0.5 * (r0 + state.yaw_rate_dps).to_radians() * dt_s;
    let step = params.speed_mps * dt_s;
    state.position.x += heading_mid.cos() * step;
    state.position.y += heading_mid.sin() * step;
    if let Some(rng) = rng {
        let theta = dt_s / params.altitude_noise_time_s;
        let kick = params.altitude_noise_m * (2.0 * theta).sqrt() * gaussian(rng);
        state.altitude_error_m += -theta * state.altitude_error_m + kick;
    }
    state.position.z = params.height_m + state.altitude_error_m;
    state.distance_m += step;
    state.t_s += dt_s;
}

/// A standard normal sample (Box–Muller), so the stream depends only on the seeded RNG.
pub fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_rate_follows_a_first_order_lag() {
        let p = FlightParams::default();
        let mut s = FlightState::at(Vector3::new(0.0, 0.0, 5.0), 0.0, 0.0);
        // After one time constant the rate has covered ~63 % of the step.
        let n = (p.yaw_time_constant_s / 0.02).round() as usize;
        for _ in 0..n {
            integrate(&mut s, 45.0, &p, 0.02, None);
        }
        assert!(
            (s.yaw_rate_dps / 45.0 - 0.632).abs() < 0.02,
            "{}",
            s.yaw_rate_dps
        );
    }

    #[test]
    fn a_full_turn_at_constant_rate_closes_a_circle() {
        let p = FlightParams {
            yaw_time_constant_s: 0.0,
            ..Default::default()
        };
        let mut s = FlightState::at(Vector3::new(0.0, 0.0, 5.0), 0.0, 0.0);
        // 45 deg/s for 8 s is 360 degrees: back where it started.
        for _ in 0..400 {
            integrate(&mut s, 45.0, &p, 0.02, None);
        }
        assert!(s.position.xy().norm() < 0.05, "{:?}", s.position);
        assert!((s.distance_m - 16.0).abs() < 1e-3);
    }
}
