//! Scene builders shared by the integration tests.
#![allow(dead_code)]

use nalgebra::Vector3;
use rivernav::episode::{Episode, EpisodeConfig, Start, Summary};
use rivernav::pilot::{Pilot, PilotProfile};
use rivernav::policy::Straight;
use rivernav::world::{
    Difficulty, MapSpec, River, Species, Terrain, Theme, Tree, Vegetation, World, WorldParams,
};

/// A straight river along +x, 16 m wide and 200 m long, with trees at `(s_m, lateral_m)`.
/// Each tree is a broadleaf whose canopy spans 3–7 m above the water.
pub fn straight_river(trees: &[(f32, f32)]) -> World {
    let spec = MapSpec::new(Difficulty::Easy, 0);
    let params = WorldParams::new(Difficulty::Easy, Theme::Summer);
    let river = River::straight(200.0, 16.0, 1.6);
    let terrain = Terrain {
        params: params.terrain.clone(),
        seed: 1,
    };
    let vegetation = Vegetation {
        trees: trees.iter().map(|&(s, l)| tree_at(s, l)).collect(),
        ..Default::default()
    };
    World::assemble(spec, params, river, terrain, vegetation, 0.5)
}

/// A broadleaf standing at `(x, y)` (its base under water for a mid-river tree).
pub fn tree_at(x: f32, y: f32) -> Tree {
    let base = Vector3::new(x, y, -1.0);
    Tree {
        species: Species::Broadleaf,
        base,
        axis: Vector3::z(),
        trunk_length_m: 6.0,
        trunk_radius_m: 0.3,
        canopy_centre: base + Vector3::new(0.0, 0.0, 6.0),
        canopy_radius_h_m: 2.0,
        canopy_radius_v_m: 2.0,
        tint: 0.0,
    }
}

/// Flies `world` with a constant-command agent (optionally watched by `pilot`).
pub fn fly_straight(
    world: &World,
    pilot: Option<PilotProfile>,
    config: EpisodeConfig,
) -> (Summary, Vec<rivernav::episode::StepRecord>) {
    let mut e = Episode::new(world, config).with_agent(Box::new(Straight { yaw_rate_dps: 0.0 }));
    if let Some(p) = pilot {
        e = e.with_pilot(Pilot::new(p, 0));
    }
    let mut records = Vec::new();
    let summary = e.run(|r, _| records.push(r.clone()));
    (summary, records)
}

/// Flies `world` with the pilot alone.
pub fn fly_pilot(world: &World, pilot: PilotProfile, config: EpisodeConfig) -> Summary {
    Episode::new(world, config)
        .with_pilot(Pilot::new(pilot, 0))
        .run(|_, _| {})
}

/// The default configuration, starting at the river's start.
pub fn config(seed: u64) -> EpisodeConfig {
    EpisodeConfig {
        seed,
        start: Start::RiverStart,
        ..Default::default()
    }
}
