//! `export-lerobot`: a DAgger run's data set as a LeRobot v3.0 data set. LeRobot's schema
//! rules are checked by `tests/lerobot_check.py` (pyarrow), and the folder is opened by
//! Rerun's own LeRobot reader (what its importer runs).

mod common;

use std::path::Path;
use std::process::Command;

use re_lerobot::common::LeRobotDataset as _;
use re_lerobot::datasetv3::LeRobotDatasetV3;
use rivernav::dagger::{ChunkHeader, DataSample, SampleMeta, chunk_path, dataset_dir, write_chunk};
use rivernav::dagger::{LeRobotError, export_lerobot};
use rivernav::observation::Frame;
use rivernav::pilot::Control;

use common::{python_with, rivernav};

/// `rivernav ARGS`: whether it succeeded, and what it printed (stdout, then stderr).
fn cli(args: &[&str]) -> (bool, String) {
    let (ok, out, err) = rivernav(args);
    (ok, out + &err)
}

/// Runs LeRobot's schema rules over `dir`; returns the checker's output.
fn lerobot_check(dir: &Path) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/lerobot_check.py");
    let out = Command::new(python_with("pyarrow"))
        .arg(script)
        .arg(dir)
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "LeRobot's rules refuse {}:\n{text}",
        dir.display()
    );
    text
}

/// Opens `dir` with Rerun's LeRobot reader; returns each episode's entity paths.
fn rerun_entities(dir: &Path) -> Vec<Vec<String>> {
    let dataset = LeRobotDatasetV3::load_from_directory(dir).expect("rerun opens the data set");
    dataset
        .iter_episode_indices()
        .map(|e| {
            let chunks = dataset
                .load_episode_chunks(e)
                .expect("rerun loads the episode");
            let mut paths: Vec<String> =
                chunks.iter().map(|c| c.entity_path().to_string()).collect();
            paths.sort();
            paths.dedup();
            paths
        })
        .collect()
}

#[test]
fn a_dagger_run_exports_as_a_lerobot_data_set_that_lerobot_rules_and_rerun_accept() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let run_s = run.display().to_string();
    // A beginner on the hard maps, and fresh starts: in iteration 1 the agent flies
    // stretches its demonstrations never showed it, and needs takeovers.
    let (ok, text) = cli(&[
        "dagger",
        "--controller",
        "e2e",
        "--pilot",
        "13",
        "--iterations",
        "1",
        "--maps",
        "map5,map6",
        "--fresh-starts",
        "1",
        "--steps",
        "150",
        "--width",
        "96",
        "--height",
        "72",
        "--out",
        &run_s,
    ]);
    assert!(ok, "{text}");
    let out = dir.path().join("lerobot");
    let out_s = out.display().to_string();
    let (ok, text) = cli(&["export-lerobot", &run_s, "--out", &out_s]);
    assert!(ok, "{text}");
    assert!(text.contains("LeRobot v3.0"), "{text}");

    let checked = lerobot_check(&out);
    assert!(checked.contains("ok:"), "{checked}");
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta/info.json")).unwrap()).unwrap();
    // Two demonstrations (one per map) and at least one takeover segment.
    assert!(info["total_episodes"].as_u64().unwrap() >= 3, "{info}");
    let samples: usize = ["map5", "map6"]
        .iter()
        .flat_map(|m| [0, 1].map(|k| chunk_path(&dataset_dir(&run), k, m)))
        .map(|p| rivernav::dagger::read_chunk(&p).unwrap().samples.len())
        .sum();
    assert_eq!(info["total_frames"].as_u64().unwrap() as usize, samples);

    let episodes = rerun_entities(&out);
    assert_eq!(
        episodes.len() as u64,
        info["total_episodes"].as_u64().unwrap()
    );
    for paths in &episodes {
        for want in [
            "/observation.image",
            "/observation.state",
            "/action",
            "/task",
        ] {
            assert!(
                paths.iter().any(|p| p == want),
                "rerun shows no {want}: {paths:?}"
            );
        }
    }

    // A second export into the now full folder is refused, and the first stays whole.
    let (ok, text) = cli(&["export-lerobot", &run_s, "--out", &out_s]);
    assert!(!ok && text.contains("not empty"), "{text}");
    assert!(lerobot_check(&out).contains("ok:"));
}

fn sample(map: &str, iteration: u32, step: u64, flown_by: Control) -> DataSample {
    DataSample {
        meta: SampleMeta {
            pilot: "pilot13".into(),
            map: map.into(),
            iteration,
            step,
            t_s: step as f32 * 0.1,
            position: [step as f32 * 0.2, 1.0, 5.0],
            heading_deg: 3.0,
            flown_by,
            label_dps: step as f32 - 10.0,
            agent_dps: (iteration > 0).then_some(7.5),
            respawned: false,
        },
        image: Frame {
            width: 64,
            height: 64,
            rgb: (0..64 * 64 * 3)
                .map(|k| ((k + step as usize) % 253) as u8)
                .collect(),
        },
        features: (0..6).map(|k| k as f32 + step as f32).collect(),
    }
}

fn write(run: &Path, iteration: u32, map: &str, samples: &[DataSample]) {
    let header = ChunkHeader {
        format: 1,
        iteration,
        map: map.into(),
        pilot: "pilot13".into(),
        controller: "ridge".into(),
        flights: vec![],
        timings: Default::default(),
        feature_len: 6,
        samples: samples.iter().map(|s| s.meta.clone()).collect(),
    };
    write_chunk(
        &chunk_path(&dataset_dir(run), iteration, map),
        &header,
        samples,
    )
    .unwrap();
}

#[test]
fn every_contiguous_stretch_is_an_episode_and_features_travel_along() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let demo: Vec<_> = (0..5)
        .map(|s| sample("map1", 0, s, Control::Pilot))
        .collect();
    // Iteration 1: two takeovers in one flight (steps 3–5 and 9–10), then a second
    // flight whose steps start again at 0.
    let takeovers: Vec<_> = [3, 4, 5, 9, 10, 0, 1]
        .into_iter()
        .map(|s| sample("map1", 1, s, Control::Pilot))
        .collect();
    write(&run, 0, "map1", &demo);
    write(&run, 1, "map1", &takeovers);
    let out = dir.path().join("lerobot");
    let summary = export_lerobot(&run, &out, &mut |_, _| {}).unwrap();
    assert_eq!(
        (summary.episodes, summary.frames, summary.tasks),
        (4, 12, 1)
    );
    let checked = lerobot_check(&out);
    assert!(checked.contains("ok: 4 episodes, 12 frames"), "{checked}");
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta/info.json")).unwrap()).unwrap();
    assert_eq!(info["features"]["observation.features"]["shape"][0], 6);
    let lengths: Vec<usize> = rerun_entities(&out).iter().map(Vec::len).collect();
    assert_eq!(lengths.len(), 4);
}

#[test]
fn a_run_without_a_data_set_and_a_damaged_chunk_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lerobot");
    let err = export_lerobot(dir.path(), &out, &mut |_, _| {}).unwrap_err();
    assert!(matches!(err, LeRobotError::NoDataset { .. }), "{err}");
    assert!(err.to_string().contains("rivernav dagger"), "{err}");

    let run = dir.path().join("run");
    write(&run, 0, "map1", &[sample("map1", 0, 0, Control::Pilot)]);
    let chunk = chunk_path(&dataset_dir(&run), 0, "map1");
    let mut bytes = std::fs::read(&chunk).unwrap();
    bytes.truncate(bytes.len() - 40);
    std::fs::write(&chunk, bytes).unwrap();
    let err = export_lerobot(&run, &out, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("map1.rnds") && err.contains("corrupt"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written for a damaged data set");
}
