//! Generation parameters per difficulty. The numbers are ours (the paper gives only
//! "easy: wider and straighter, hard: narrower and more curved", section 3.1); they are
//! documented in ARCHITECTURE.md and the difficulty ordering is tested.

use super::spec::{Difficulty, Theme};

/// Centerline and width parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct RiverParams {
    /// Water width range, in metres (easy 16–22, medium 11–15, hard 7–11).
    pub width_m: (f32, f32),
    /// Smallest radius of curvature, in metres (easy 90, medium 40, hard 20).
    pub min_radius_m: f32,
    /// Bends per 100 m of river (easy 0.8, medium 1.6, hard 2.6).
    pub bends_per_100m: f32,
    /// Range of a bend's Gaussian spread (its half-length), in metres.
    pub bend_spread_m: (f32, f32),
    /// Half-width of the corridor kept free of obstacles at 1–12 m height, in metres (default: 1.6).
    pub corridor_half_m: f32,
    /// How far the corridor weaves across the water, as a share of the room there is (0–1).
    pub corridor_weave: f32,
}

/// Terrain shape beside the water.
#[derive(Debug, Clone, PartialEq)]
pub struct TerrainParams {
    /// Bank top height above the water, in metres.
    pub bank_height_m: (f32, f32),
    /// Horizontal width over which the bank rises, in metres.
    pub bank_width_m: f32,
    /// Forest-floor slope away from the bank, in m/m; it makes hills that bound the valley.
    pub floor_slope: f32,
    /// Amplitude of the ground noise, in metres.
    pub noise_m: f32,
}

/// Vegetation density and shape.
#[derive(Debug, Clone, PartialEq)]
pub struct VegetationParams {
    /// Trees per 100 m of river per side in the bank band (up to 8 m from the water).
    pub bank_trees_per_100m: f32,
    /// Trees per 100 m of river per side in the forest band (8–40 m from the water).
    pub forest_trees_per_100m: f32,
    /// Share of bank trees that lean over the water.
    pub lean_share: f32,
    /// Largest lean from vertical, in degrees.
    pub max_lean_deg: f32,
    /// Thin overhanging branches per 100 m of river (both sides together).
    pub branches_per_100m: f32,
    /// Bushes per 100 m per side.
    pub bushes_per_100m: f32,
}

/// All generation parameters of one world.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldParams {
    /// River shape.
    pub river: RiverParams,
    /// Terrain shape.
    pub terrain: TerrainParams,
    /// Vegetation.
    pub vegetation: VegetationParams,
}

impl WorldParams {
    /// The preset for a difficulty, adjusted for a theme (rocky: fewer trees, steeper banks).
    pub fn new(difficulty: Difficulty, theme: Theme) -> Self {
        let mut p = match difficulty {
            Difficulty::Easy => Self {
                river: RiverParams {
                    width_m: (16.0, 22.0),
                    min_radius_m: 90.0,
                    bends_per_100m: 0.8,
                    bend_spread_m: (25.0, 40.0),
                    corridor_half_m: 1.6,
                    corridor_weave: 0.3,
                },
                terrain: TerrainParams {
                    bank_height_m: (0.8, 1.6),
                    bank_width_m: 5.0,
                    floor_slope: 0.10,
                    noise_m: 0.8,
                },
                vegetation: VegetationParams {
                    bank_trees_per_100m: 10.0,
                    forest_trees_per_100m: 22.0,
                    lean_share: 0.10,
                    max_lean_deg: 20.0,
                    branches_per_100m: 3.0,
                    bushes_per_100m: 10.0,
                },
            },
            Difficulty::Medium => Self {
                river: RiverParams {
                    width_m: (11.0, 15.0),
                    min_radius_m: 40.0,
                    bends_per_100m: 1.6,
                    bend_spread_m: (12.0, 22.0),
                    corridor_half_m: 1.6,
                    corridor_weave: 0.5,
                },
                terrain: TerrainParams {
                    bank_height_m: (1.0, 2.0),
                    bank_width_m: 4.0,
                    floor_slope: 0.13,
                    noise_m: 1.0,
                },
                vegetation: VegetationParams {
                    bank_trees_per_100m: 14.0,
                    forest_trees_per_100m: 26.0,
                    lean_share: 0.2,
                    max_lean_deg: 28.0,
                    branches_per_100m: 6.0,
                    bushes_per_100m: 14.0,
                },
            },
            Difficulty::Hard => Self {
                river: RiverParams {
                    width_m: (7.0, 11.0),
                    min_radius_m: 20.0,
                    bends_per_100m: 2.6,
                    bend_spread_m: (7.0, 14.0),
                    corridor_half_m: 1.6,
                    corridor_weave: 0.6,
                },
                terrain: TerrainParams {
                    bank_height_m: (1.2, 2.5),
                    bank_width_m: 3.0,
                    floor_slope: 0.16,
                    noise_m: 1.2,
                },
                vegetation: VegetationParams {
                    bank_trees_per_100m: 20.0,
                    forest_trees_per_100m: 30.0,
                    lean_share: 0.35,
                    max_lean_deg: 35.0,
                    branches_per_100m: 12.0,
                    bushes_per_100m: 18.0,
                },
            },
        };
        if theme == Theme::Rocky {
            p.vegetation.bank_trees_per_100m *= 0.6;
            p.vegetation.forest_trees_per_100m *= 0.6;
            p.vegetation.bushes_per_100m *= 0.5;
            p.terrain.bank_height_m.1 += 1.0;
            p.terrain.floor_slope *= 1.4;
        }
        p
    }
}
