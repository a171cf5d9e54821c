//! The ground: riverbed, banks rising from the water, and a forest floor that climbs
//! into hills away from the river. Water level is z = 0.

use super::noise::fbm;
use super::params::TerrainParams;
use super::river::{River, RiverCoord, smoothstep};

/// The terrain's shape for one world.
#[derive(Debug, Clone)]
pub struct Terrain {
    /// Shape parameters.
    pub params: TerrainParams,
    /// Noise seed.
    pub seed: u32,
}

/// What kind of ground lies at a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ground {
    /// Under the water surface.
    Water,
    /// The bank slope beside the water.
    Bank,
    /// The forest floor beyond the bank.
    Floor,
}

impl Terrain {
    /// Ground height at a point given by its river coordinates and world position, in metres.
    pub fn height(&self, river: &River, coord: &RiverCoord, x: f32, y: f32) -> f32 {
        let p = &self.params;
        let half = river.width_at(coord.s_m) * 0.5;
        let d = coord.lateral_m.abs();
        if d < half {
            let depth = 0.6 + 0.08 * half * 2.0;
            return -depth * (1.0 - (d / half).powi(2));
        }
        let along = fbm(
            self.seed ^ 0x5bd1,
            coord.s_m,
            coord.lateral_m.signum() * 7.0,
            40.0,
        );
        let bank =
            p.bank_height_m.0 + (p.bank_height_m.1 - p.bank_height_m.0) * 0.5 * (1.0 + along);
        let rise = smoothstep(half, half + p.bank_width_m, d);
        let beyond = (d - half - p.bank_width_m).max(0.0);
        let detail = fbm(self.seed, x, y, 9.0) * p.noise_m * smoothstep(0.0, 4.0, beyond);
        bank * rise + p.floor_slope * beyond + 0.02 * beyond * beyond * p.floor_slope + detail
    }

    /// The kind of ground at a point.
    pub fn ground(&self, river: &River, coord: &RiverCoord) -> Ground {
        let half = river.width_at(coord.s_m) * 0.5;
        let d = coord.lateral_m.abs();
        if d < half {
            Ground::Water
        } else if d < half + self.params.bank_width_m {
            Ground::Bank
        } else {
            Ground::Floor
        }
    }
}
