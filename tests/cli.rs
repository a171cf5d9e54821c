//! The command line as a user meets it: bad input gets a clear error and leaves no file.

mod common;

use common::rivernav;

use std::process::Command;

fn fails_with(args: &[&str], needles: &[&str]) {
    let (ok, _, err) = rivernav(args);
    assert!(!ok, "{args:?} should fail");
    for n in needles {
        assert!(
            err.contains(n),
            "{args:?}: stderr {err:?} should mention {n:?}"
        );
    }
}

#[test]
fn bad_maps_heights_speeds_and_starts_are_refused_with_what_is_allowed() {
    fails_with(&["fly", "--map", "map9"], &["map9", "map1"]);
    fails_with(
        &["fly", "--map", "steep:autumn"],
        &["steep", "easy|medium|hard"],
    );
    fails_with(
        &["fly", "--map", "hard:purple"],
        &["purple", "summer|autumn|rocky"],
    );
    fails_with(&["fly", "--map", "easy:seed=abc"], &["abc"]);
    fails_with(&["fly", "--height", "25"], &["25", "1–20"]);
    fails_with(&["fly", "--height", "0.5"], &["0.5", "1–20"]);
    fails_with(&["fly", "--speed", "9"], &["9", "0.5–5"]);
    fails_with(&["fly", "--start", "nowhere"], &["nowhere", "random"]);
    fails_with(&["fly", "--pilot", "pilot16"], &["pilot16", "1–15"]);
    fails_with(&["fly", "--controller", "magic"], &["magic", "straight"]);
}

#[test]
fn unwritable_outputs_fail_before_flying_and_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such/folder/out.rrd");
    fails_with(
        &["fly", "--record", missing.to_str().unwrap()],
        &["no/such/folder", "does not exist"],
    );
    let as_dir = dir.path().to_str().unwrap();
    fails_with(&["fly", "--log", as_dir], &["directory"]);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn an_output_folder_that_is_a_file_is_named_and_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("p");
    std::fs::write(&file, "a user's notes").unwrap();
    let at = file.to_str().unwrap();
    fails_with(
        &["experiment", "paper", "--scale", "quick", "--out", at],
        &[at, "is a file, not a folder"],
    );
    let under_it = file.join("out.rrd");
    fails_with(
        &["fly", "--record", under_it.to_str().unwrap()],
        &[at, "is a file, not a folder"],
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "a user's notes");
}

#[test]
fn fly_json_has_the_fields_scripts_read() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("steps.jsonl");
    let rrd = dir.path().join("flight.rrd");
    let (ok, out, err) = rivernav(&[
        "fly",
        "--map",
        "map3",
        "--pilot",
        "expert",
        "--seed",
        "7",
        "--json",
        "--log",
        log.to_str().unwrap(),
        "--record",
        rrd.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    for key in ["distance_m", "failures", "interventions", "steps", "wall_s"] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert!(v["distance_m"].as_f64().unwrap() > 200.0);
    let lines = std::fs::read_to_string(&log).unwrap();
    assert_eq!(lines.lines().count() as u64, v["steps"].as_u64().unwrap());
    let first: serde_json::Value = serde_json::from_str(lines.lines().next().unwrap()).unwrap();
    for key in [
        "t_s",
        "position",
        "agent_dps",
        "pilot_dps",
        "executed_dps",
        "control",
        "distance_m",
        "clearance_m",
        "events",
    ] {
        assert!(first.get(key).is_some(), "missing {key} in {first}");
    }
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);
    // Only finished files remain: no .partial siblings.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn failing_flights_report_the_cause() {
    let (ok, out, _) = rivernav(&["fly", "--map", "map5", "--controller", "straight", "--json"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let f = &v["failures"][0];
    assert!(
        f["cause"].is_string()
            && f["t_s"].is_number()
            && f["x_m"].is_number()
            && f["y_m"].is_number(),
        "{v}"
    );
}

#[test]
fn baseline_tables_each_controllers_distance_before_its_first_failure() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bc.md");
    let (ok, stdout, err) = rivernav(&[
        "baseline",
        "--controllers",
        "straight,ridge",
        "--maps",
        "hard:seed=5:len=120",
        "--trials",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "baseline failed: {err}");
    let table = std::fs::read_to_string(&out).unwrap();
    assert_eq!(stdout, table, "the printed table is the written one");
    assert!(
        table.contains("| map | length (m) | straight | ridge |"),
        "{table}"
    );
    let trials: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(trials.len(), 4, "2 controllers × 2 trials");
    let straight: Vec<&serde_json::Value> = trials
        .iter()
        .filter(|t| t["controller"] == "straight")
        .collect();
    for t in &straight {
        let d = t["distance_m"].as_f64().unwrap();
        assert!(
            d > 0.0 && d < 120.0,
            "0 deg/s on a hard river fails early: {t}"
        );
        assert_ne!(t["outcome"], "end", "{t}");
    }
    assert_eq!(straight[0]["start"], "start");
    assert_eq!(straight[1]["start"], "random");
    // As the table computes it, in f32.
    let d = |t: &serde_json::Value| t["distance_m"].as_f64().unwrap() as f32;
    let mean = (d(straight[0]) + d(straight[1])) / 2.0;
    let row = table.lines().find(|l| l.starts_with("| hard")).unwrap();
    assert!(
        row.contains(&format!(
            "{mean:.1} ({})",
            straight[0]["outcome"].as_str().unwrap()
        )),
        "the cell is the mean over trials with the first outcome: {row}, mean {mean:.1}"
    );
}

#[test]
fn an_installed_binary_flies_the_shipped_weights_away_from_the_source_tree() {
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin").join("rivernav");
    std::fs::create_dir_all(bin.parent().unwrap()).unwrap();
    std::fs::copy(env!("CARGO_BIN_EXE_rivernav"), &bin).unwrap();
    let out = Command::new(&bin)
        .args([
            "fly",
            "--controller",
            "vae",
            "--map",
            "map1",
            "--start",
            "200",
            "--json",
        ])
        .current_dir(dir.path())
        .env("HOME", dir.path())
        .env_remove("XDG_CACHE_HOME")
        .env_remove("RIVERNAV_ASSETS")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["steps"].as_u64().unwrap() > 0, "{v}");
    let cache = dir.path().join(".cache").join("rivernav");
    let sets: Vec<_> = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(sets.len(), 1, "{sets:?}");
    assert!(sets[0].join("vae_head.safetensors").is_file());
}
