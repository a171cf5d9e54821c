//! Recordings as a researcher opens them: complete, laid out, and robust to cuts.

use std::path::Path;
use std::process::Command;

use rivernav::inspect::{ReadError, Recording};

fn rivernav(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args(args)
        .output()
        .expect("run rivernav")
}

fn fly_recorded(dir: &Path, name: &str, extra: &[&str]) -> std::path::PathBuf {
    let path = dir.join(name);
    let mut args = vec!["fly", "--record", path.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = rivernav(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    path
}

#[test]
fn a_flight_recording_has_the_map_the_flight_and_its_layout() {
    let dir = tempfile::tempdir().unwrap();
    let path = fly_recorded(
        dir.path(),
        "f.rrd",
        &[
            "--map",
            "map5",
            "--controller",
            "straight",
            "--pilot",
            "expert",
            "--seed",
            "3",
        ],
    );
    let rec = Recording::read(&path).unwrap();
    assert!(rec.has_blueprint, "the recording must carry its layout");
    assert!(rec.truncated.is_none());
    let timelines = rec.timelines();
    assert!(
        timelines.contains(&"sim_time".to_string()) && timelines.contains(&"step".to_string()),
        "{timelines:?}"
    );
    assert_eq!(rec.flight_ids(), vec!["straight".to_string()]);
    let rows = rec.rows_per_entity();
    for entity in [
        "/map/river/banks",
        "/map/river/centerline",
        "/map/trees",
        "/map/trunks",
        "/map/branches",
        "/map/bushes",
        "/flights/straight/path",
        "/flights/straight/uav",
        "/flights/straight/uav/frustum",
        "/flights/straight/failures",
        "/flights/straight/yaw/agent",
        "/flights/straight/yaw/pilot",
        "/flights/straight/yaw/executed",
        "/flights/straight/yaw/pilot_in_control",
        "/flights/straight/signals/distance",
        "/flights/straight/signals/clearance",
        "/flights/straight/events",
        "/flights/straight/meta",
        "/flights/straight/summary",
    ] {
        assert!(
            rows.contains_key(entity),
            "missing {entity}; have {:?}",
            rows.keys().collect::<Vec<_>>()
        );
    }
    let summary = rec.summary("straight").expect("summary");
    let steps = summary.steps as usize;
    // One row per step for every per-step series (their style rows are static extras).
    for series in [
        "/flights/straight/yaw/executed",
        "/flights/straight/yaw/agent",
    ] {
        assert_eq!(rows[series], steps + 1, "{series}");
    }
    assert!(rows["/flights/straight/uav/frustum"] >= steps);
    assert!(rows["/flights/straight/uav"] >= steps);
    // Takeovers are in the event log.
    assert!(summary.interventions > 0);
    assert!(rows["/flights/straight/events"] as u32 >= summary.interventions);
}

#[test]
fn merged_flights_keep_their_own_subtrees_and_start_from_the_same_pose() {
    let dir = tempfile::tempdir().unwrap();
    let a = fly_recorded(dir.path(), "a.rrd", &["--map", "map2", "--pilot", "expert"]);
    let b = fly_recorded(
        dir.path(),
        "b.rrd",
        &["--map", "map2", "--pilot", "beginner"],
    );
    let c = fly_recorded(
        dir.path(),
        "c.rrd",
        &["--map", "map2", "--pilot", "expert", "--seed", "9"],
    );
    let out = dir.path().join("cmp.rrd");
    let o = rivernav(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        c.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec = Recording::read(&out).unwrap();
    assert!(rec.has_blueprint);
    assert_eq!(
        rec.flight_ids(),
        vec![
            "beginner".to_string(),
            "expert".to_string(),
            "expert-2".to_string()
        ]
    );
    let rows = rec.rows_per_entity();
    assert!(rows.contains_key("/compare/summary"));
    let first_position = |id: &str| {
        let entity = format!("/flights/{id}/uav");
        let positions = rerun::Points2D::descriptor_positions().component;
        rec.chunks
            .iter()
            .filter(|c| c.entity_path().to_string() == entity)
            .flat_map(|c| {
                c.iter_component::<rerun::components::Position2D>(positions)
                    .map(|b| b.to_vec())
                    .collect::<Vec<_>>()
            })
            .find_map(|b| b.first().copied())
            .expect("a position")
    };
    let start = first_position("expert");
    assert_eq!(first_position("beginner"), start);
    assert_eq!(first_position("expert-2"), start);
}

#[test]
fn a_cut_recording_opens_up_to_the_cut_and_garbage_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = fly_recorded(dir.path(), "f.rrd", &["--map", "map1", "--pilot", "expert"]);
    let full = Recording::read(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.rrd");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let partial = Recording::read(&cut).expect("a cut recording still opens");
    assert!(partial.truncated.is_some(), "the cut must be reported");
    assert!(!partial.chunks.is_empty() && partial.chunks.len() < full.chunks.len());
    assert!(partial.has_blueprint);

    let garbage = dir.path().join("garbage.rrd");
    std::fs::write(&garbage, b"this is not a recording at all, just some bytes").unwrap();
    let err = Recording::read(&garbage).unwrap_err();
    assert!(matches!(err, ReadError::Corrupt { .. }), "{err}");
    assert!(err.to_string().contains("garbage.rrd"));

    let missing = dir.path().join("missing.rrd");
    let err = Recording::read(&missing).unwrap_err();
    assert!(matches!(err, ReadError::Open { .. }) && err.to_string().contains("missing.rrd"));
}

#[test]
fn a_recording_of_another_application_is_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let other = dir.path().join("other.rrd");
    let rec = rerun::RecordingStreamBuilder::new("someone_else")
        .save(&other)
        .unwrap();
    rec.log("points", &rerun::Points2D::new([[0.0, 0.0]]))
        .unwrap();
    rec.flush_blocking().unwrap();
    drop(rec);
    let err = Recording::read(&other).unwrap_err();
    assert!(err.to_string().contains("someone_else"), "{err}");
    let out = rivernav(&[
        "compare",
        other.to_str().unwrap(),
        "--out",
        dir.path().join("x.rrd").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("someone_else"));
}

#[test]
fn min_distance_gates_ci_and_the_recording_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gate.rrd");
    let out = rivernav(&[
        "fly",
        "--map",
        "map5",
        "--controller",
        "straight",
        "--min-distance",
        "100",
        "--record",
        path.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("flight 'straight'") && err.contains("--min-distance 100"),
        "{err}"
    );
    assert!(Recording::read(&path).is_ok());
    let ok = rivernav(&[
        "fly",
        "--map",
        "map1",
        "--pilot",
        "expert",
        "--min-distance",
        "100",
    ]);
    assert!(ok.status.success());
}

/// The recordings the fuzzer made (tests/fuzz/crashes/rrd/): each claims more than it holds,
/// and is read up to the claim or refused, by name, with what was claimed.
#[test]
fn recordings_claiming_more_than_they_hold_are_cut_there_or_refused_by_name() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz/crashes/rrd");
    for (file, said) in [
        ("message-claiming-exabytes.rrd", "claims"),
        ("arrow-metadata-claiming-2gb.rrd", "bytes of metadata"),
        (
            "footer-claiming-billions-of-entries.rrd",
            "entries, where rerun writes one",
        ),
        (
            "arrow-buffer-beyond-its-body.rrd",
            "rerun's decoder failed on it",
        ),
    ] {
        let path = dir.join(file);
        let why = match Recording::read(&path) {
            Ok(rec) => rec
                .truncated
                .unwrap_or_else(|| panic!("{file}: read whole")),
            Err(e @ ReadError::Corrupt { .. }) => {
                let text = e.to_string();
                assert!(text.contains(file), "{text}");
                text
            }
            Err(e) => panic!("{file}: {e}"),
        };
        assert!(why.contains(said), "{file}: {why}");
    }
}
