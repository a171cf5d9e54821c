//! Re-fly from here: the same controller from the recorded state flies on bit for bit as
//! the original did; another flies somewhere else; times outside the flight and flights
//! without re-simulation metadata are refused with the flight and its range named.

use std::path::Path;
use std::process::Command;

use rivernav::inspect::Recording;
use rivernav::record::schema;

fn rivernav(args: &[&str], dir: &Path) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args(args)
        .current_dir(dir)
        .env("XDG_RUNTIME_DIR", "/tmp")
        .output()
        .expect("rivernav runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Every recorded step of flight `id` from `from` on: the UAV's position and the command
/// flown, as stored.
fn steps_from(rec: &Recording, id: &str, from: i64) -> Vec<(i64, [f32; 2], f64)> {
    let uav = rec.points2d(&schema::flight_entity(id, schema::UAV));
    let yaw = rec.scalars(&schema::flight_entity(id, schema::YAW_EXECUTED));
    assert_eq!(uav.len(), yaw.len(), "{id}: one position per command");
    uav.into_iter()
        .zip(yaw)
        .filter(|((s, _), _)| s.step >= from)
        .map(|((s, xy), (_, dps))| (s.step, xy, dps))
        .collect()
}

#[test]
fn the_same_controller_re_flies_bit_for_bit_and_another_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A pilot watches, so that the re-simulated state includes its takeovers and delays.
    let (ok, err) = rivernav(
        &[
            "fly",
            "--map",
            "hard:len=100",
            "--controller",
            "vae",
            "--pilot",
            "beginner",
            "--seed",
            "4",
            "--record",
            "f.rrd",
        ],
        d,
    );
    assert!(ok, "{err}");

    let (ok, err) = rivernav(
        &[
            "refly",
            "f.rrd",
            "--flight",
            "vae",
            "--at",
            "6",
            "--controller",
            "vae",
            "--out",
            "same.rrd",
        ],
        d,
    );
    assert!(ok, "{err}");
    let rec = Recording::read(&d.join("same.rrd")).unwrap();
    let branch = "vae-from-6.0s";
    assert_eq!(
        rec.flight_ids(),
        vec!["vae".to_string(), branch.to_string()]
    );
    let original = steps_from(&rec, "vae", 60);
    let again = steps_from(&rec, branch, 0);
    assert_eq!(
        again.first().map(|s| s.0),
        Some(60),
        "the branch starts at 6 s"
    );
    assert!(original.len() > 100, "the flight goes on after 6 s");
    assert_eq!(original, again, "the same controller flies on bit for bit");
    assert_eq!(rec.summary("vae"), rec.summary(branch));
    let meta = rec.flight_meta(branch).unwrap();
    assert_eq!(meta.branch.as_ref().map(|b| b.at_step), Some(60));

    let (ok, err) = rivernav(
        &[
            "refly",
            "f.rrd",
            "--at",
            "6",
            "--controller",
            "straight",
            "--out",
            "other.rrd",
        ],
        d,
    );
    assert!(ok, "{err}");
    let rec = Recording::read(&d.join("other.rrd")).unwrap();
    let original = steps_from(&rec, "vae", 60);
    let other = steps_from(&rec, "straight-from-6.0s", 0);
    assert_eq!(original[0].1, other[0].1, "both start from the same state");
    assert_ne!(original, other, "another controller flies another way");

    let (ok, err) = rivernav(
        &[
            "refly",
            "f.rrd",
            "--at",
            "9999",
            "--controller",
            "e2e",
            "--out",
            "x.rrd",
        ],
        d,
    );
    assert!(!ok);
    assert!(
        err.contains("flight 'vae' lasted") && err.contains("re-fly from a time in 0–"),
        "{err}"
    );
    assert!(!d.join("x.rrd").exists());
}

#[test]
fn a_recording_without_re_simulation_metadata_is_refused_naming_the_flight() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (ok, err) = rivernav(
        &[
            "fly",
            "--map",
            "easy:len=100",
            "--pilot",
            "expert",
            "--record",
            "f.rrd",
        ],
        d,
    );
    assert!(ok, "{err}");
    // Rewrite the flight's metadata document as one without its JSON block.
    let rec = rerun::RecordingStreamBuilder::new(schema::APP_ID)
        .save(d.join("bare.rrd"))
        .unwrap();
    for c in Recording::read(&d.join("f.rrd")).unwrap().chunks {
        if !c.entity_path().to_string().ends_with("/meta") {
            rec.send_chunk(c);
        }
    }
    rec.flush_blocking().unwrap();
    drop(rec);
    let (ok, err) = rivernav(
        &[
            "refly",
            "bare.rrd",
            "--at",
            "1",
            "--controller",
            "vae",
            "--out",
            "x.rrd",
        ],
        d,
    );
    assert!(!ok);
    assert!(
        err.contains("flight 'expert'") && err.contains("no re-simulation metadata"),
        "{err}"
    );
}
