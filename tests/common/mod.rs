//! Scene builders shared by the integration tests, and the binary as a user runs it.
#![allow(dead_code)]

use std::process::Command;

use nalgebra::Vector3;
use rivernav::episode::{EpisodeConfig, Start, StepRecord, Summary};
use rivernav::pilot::{Pilot, PilotProfile};
use rivernav::policy::Straight;
use rivernav::runner::{FlightRun, HookError, StepHook, StepView};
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
) -> (Summary, Vec<StepRecord>) {
    let mut records = Vec::new();
    let mut keep = keep_records(&mut records);
    let mut run = FlightRun::new(world, "test", config)
        .agent(Box::new(Straight { yaw_rate_dps: 0.0 }))
        .hook(&mut keep);
    if let Some(p) = pilot {
        run = run.pilot(Pilot::new(p, 0));
    }
    let summary = run.run().expect("a flight without a camera").summary;
    (summary, records)
}

/// Flies `world` with the pilot alone.
pub fn fly_pilot(world: &World, pilot: PilotProfile, config: EpisodeConfig) -> Summary {
    FlightRun::new(world, "test", config)
        .pilot(Pilot::new(pilot, 0))
        .run()
        .expect("a flight without a camera")
        .summary
}

/// A hook that keeps every step's record.
pub struct KeepRecords<'r>(pub &'r mut Vec<StepRecord>);

impl StepHook for KeepRecords<'_> {
    fn after_step(&mut self, s: &StepView<'_>) -> Result<(), HookError> {
        self.0.push(s.record.clone());
        Ok(())
    }
}

/// A hook that keeps every step's record in `records`.
pub fn keep_records(records: &mut Vec<StepRecord>) -> KeepRecords<'_> {
    KeepRecords(records)
}

/// The default configuration, starting at the river's start.
pub fn config(seed: u64) -> EpisodeConfig {
    EpisodeConfig {
        seed,
        start: Start::RiverStart,
        ..Default::default()
    }
}

/// Runs the `rivernav` binary with `args`: whether it succeeded, its stdout and its stderr.
pub fn rivernav(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args(args)
        .output()
        .expect("run rivernav");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The Python the tests run: `RIVERNAV_PYTHON` (`.ci/run` sets it), else `python3`; it must
/// import `modules` (e.g. `"numpy, onnx"`), else the test fails saying how to get them.
pub fn python_with(modules: &str) -> String {
    let py = std::env::var("RIVERNAV_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&py)
        .args(["-c", &format!("import {modules}")])
        .status()
        .is_ok_and(|s| s.success());
    let pip = modules.replace(',', "");
    assert!(
        ok,
        "this test needs the Python packages {modules}: `{py} -m pip install {pip}`, or set RIVERNAV_PYTHON to a Python that has them (.ci/run does)"
    );
    py
}
