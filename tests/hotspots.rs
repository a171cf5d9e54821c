//! Crash hot-spots: each failure tag comes from a scene built to cause it, the flight
//! records it, and `hotspots` counts exactly what the flights recorded.

mod common;

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use rivernav::camera::{Camera, CameraParams};
use rivernav::episode::{EpisodeConfig, Summary};
use rivernav::inspect::{Recording, analyse};
use rivernav::observation::Observation;
use rivernav::policy::Controller;
use rivernav::policy::Views;
use rivernav::record::{RrdFile, flight_blueprint, log_map};
use rivernav::runner::{FlightRun, RecordInto};
use rivernav::world::{Branch, Light, Lighting, World};

/// Turns left at the limit for `turn_s`, then flies straight.
struct TurnThenStraight {
    turn_s: f32,
}

impl Controller for TurnThenStraight {
    fn name(&self) -> &str {
        "turner"
    }
    fn command(&mut self, obs: &Observation<'_>) -> f32 {
        if obs.t_s < self.turn_s { 45.0 } else { 0.0 }
    }
}

fn camera() -> Camera {
    Camera::new(CameraParams {
        width: 160,
        height: 120,
        ..CameraParams::default()
    })
    .expect("a Vulkan adapter (lavapipe: mesa-vulkan-drivers)")
}

/// Flies `agent` over `world` with the camera, recording into `path`.
fn fly_recorded(
    world: &World,
    agent: Box<dyn Controller>,
    path: &Path,
    cam: &mut Camera,
) -> Summary {
    let config = EpisodeConfig {
        max_time_s: Some(40.0),
        ..common::config(3)
    };
    let cam_hfov = cam.params().hfov_deg;
    let id = agent.name().to_string();
    let file = RrdFile::create(path, flight_blueprint(&id, Views::default())).unwrap();
    log_map(&file.stream, world, None).unwrap();
    let map = path.file_stem().unwrap().to_string_lossy().into_owned();
    let summary = FlightRun::new(world, &map, config)
        .agent(agent)
        .sensor(cam)
        .record(RecordInto::Stream {
            stream: &file.stream,
            id,
            hfov_deg: cam_hfov,
        })
        .run()
        .unwrap()
        .summary;
    file.finish().unwrap();
    summary
}

fn straight_agent() -> Box<dyn Controller> {
    Box::new(rivernav::policy::Straight { yaw_rate_dps: 0.0 })
}

/// A branch across the river at 5 m, 40 m downstream.
fn branch_scene() -> World {
    let mut w = common::straight_river(&[(40.0, 12.0)]);
    w.vegetation.branches.push(Branch {
        tree: 0,
        start: Vector3::new(40.0, 12.0, 5.2),
        end: Vector3::new(40.0, -9.0, 4.9),
        radius_m: 0.05,
    });
    w.reindex();
    w
}

/// A tree standing in the river 50 m downstream, the sun behind the UAV, and, when
/// `shaded`, a second canopy high up between the first one's near side and the sun.
fn tree_scene(shaded: bool) -> World {
    let mut w = common::straight_river(&[(50.0, 0.0)]);
    w.appearance.lighting = Lighting::of(Light::Normal, std::f32::consts::PI);
    if shaded {
        let centre = Vector3::new(47.5, 0.0, 5.0) + w.appearance.lighting.sun_dir * 9.0;
        // A tree leaning in from the bank, its trunk well clear of the flight path.
        let mut shade = common::tree_at(centre.x, 10.0);
        shade.canopy_centre = centre;
        shade.canopy_radius_h_m = 3.5;
        shade.canopy_radius_v_m = 3.5;
        shade.axis = (centre - shade.base).normalize();
        shade.trunk_length_m = (centre - shade.base).norm();
        w.vegetation.trees.push(shade);
        w.reindex();
    }
    w
}

/// A row of trees along the left bank, 11 m from the centerline.
fn bank_scene() -> World {
    let trees: Vec<(f32, f32)> = (0..40).map(|i| (5.0 + 2.5 * i as f32, 11.5)).collect();
    common::straight_river(&trees)
}

#[test]
fn each_cause_comes_from_its_scene_and_hotspots_counts_what_the_flights_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let mut cam = camera();
    let path = |name: &str| -> PathBuf { dir.path().join(format!("{name}.rrd")) };

    let branch = fly_recorded(&branch_scene(), straight_agent(), &path("branch"), &mut cam);
    let f = branch
        .failures
        .first()
        .expect("the branch stops the flight");
    assert!(f.tags().contains(&"branch"), "{f:?}");
    assert!((f.position.x - 40.0).abs() < 1.5, "{f:?}");

    let shaded = fly_recorded(
        &tree_scene(true),
        straight_agent(),
        &path("shaded"),
        &mut cam,
    );
    let f = shaded.failures.first().expect("the tree stops the flight");
    assert!(f.tags().contains(&"in_shadow"), "{:?}", f.tags());
    let sunny = fly_recorded(
        &tree_scene(false),
        straight_agent(),
        &path("sunny"),
        &mut cam,
    );
    let f = sunny.failures.first().expect("the tree stops the flight");
    assert!(!f.tags().contains(&"in_shadow"), "{f:?}");

    let bank = fly_recorded(
        &bank_scene(),
        Box::new(TurnThenStraight { turn_s: 2.0 }),
        &path("bank"),
        &mut cam,
    );
    let f = bank
        .failures
        .first()
        .expect("the bank's trees stop the flight");
    assert!(f.tags().contains(&"no_river_in_view"), "{f:?}");
    assert!(f.water_in_view.is_some());

    // hotspots counts exactly the recorded tags.
    let files: Vec<PathBuf> = ["branch", "shaded", "sunny", "bank"]
        .iter()
        .map(|n| path(n))
        .collect();
    let report = analyse(&files, &mut |_| {}).unwrap();
    assert_eq!(report.flights, 4);
    let all = [&branch, &shaded, &sunny, &bank];
    assert_eq!(
        report.failures.len(),
        all.iter().map(|s| s.failures.len()).sum::<usize>()
    );
    for tag in rivernav::failure::TAGS {
        let expected = all
            .iter()
            .flat_map(|s| &s.failures)
            .filter(|f| f.tags().contains(&tag))
            .count();
        assert_eq!(
            report.by_tag.get(tag).copied().unwrap_or(0),
            expected,
            "{tag}"
        );
    }
    assert_eq!(
        report
            .hotspots
            .iter()
            .map(|h| h.failures.len())
            .sum::<usize>(),
        report.failures.len()
    );

    // A foreign file and a symlink loop in the folder are reported and passed over.
    std::fs::write(dir.path().join("junk.rrd"), b"not a recording").unwrap();
    std::os::unix::fs::symlink(dir.path(), dir.path().join("loop")).unwrap();

    // The command writes a laid-out recording with the lead-up frames.
    let out = dir.path().join("out").join("hot.rrd");
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args([
            "hotspots",
            dir.path().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("junk.rrd") && stderr.contains("left out"),
        "{stderr}"
    );
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(json["flights"], 4);
    assert_eq!(
        json["failures"].as_u64().unwrap() as usize,
        report.failures.len()
    );
    assert_eq!(
        json["by_cause"]["branch"].as_u64(),
        report.by_tag.get("branch").map(|&n| n as u64)
    );
    let hot = Recording::read(&out).unwrap();
    assert!(hot.has_blueprint);
    let rows = hot.rows_per_entity();
    assert!(
        rows.keys().any(|k| k.contains("hotspots/1/camera/frame")),
        "{rows:?}"
    );
    assert!(rows.keys().any(|k| k.contains("/heat")), "{rows:?}");
}

#[test]
fn a_folder_without_flights_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args([
            "hotspots",
            dir.path().to_str().unwrap(),
            "--out",
            dir.path().join("h.rrd").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("no flight recordings"), "{err}");
    let missing = std::process::Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args([
            "hotspots",
            "/no/such/folder",
            "--out",
            dir.path().join("h.rrd").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&missing.stderr).contains("does not exist"));
}
