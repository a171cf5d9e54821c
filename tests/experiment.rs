//! The paper's study: the quick scale writes a complete report, shards merged equal the
//! unsharded study, study seeds each get a report and the claims' stability, and teach and
//! repeat tracks a taught route and knows when it is lost.

use std::path::Path;
use std::process::Command;

fn rivernav(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args(args)
        .output()
        .unwrap()
}

/// `experiment paper --scale SCALE --out OUT` and `extra` flags; fails the test unless it
/// succeeds.
fn study(scale: &str, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "experiment",
        "paper",
        "--scale",
        scale,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = rivernav(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Running a finished study (with `extra` flags) again redoes none of its `units`.
fn assert_resumes(scale: &str, out: &Path, extra: &[&str], units: usize) {
    let mut args = vec![
        "experiment",
        "paper",
        "--scale",
        scale,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = rivernav(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stderr);
    assert_eq!(said.matches("already committed").count(), units, "{said}");
}

/// A results file with its wall-clock fields (and the claim tested on them) removed.
fn without_timings(path: &Path) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                let timed =
                    m.get("id").and_then(|i| i.as_str()) == Some("ridge-slowest-vae-fastest");
                m.retain(|k, _| {
                    k != "processing_ms"
                        && k != "table4"
                        && !(timed && (k == "parts" || k == "grade"))
                });
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    strip(&mut v);
    v
}

#[test]
fn quick_study_writes_every_figure_table_and_claim_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    study("quick", &whole, &[]);
    let report = whole.join("report");
    for f in [
        "results.json",
        "fig10_trajectories.png",
        "fig11_intervention_rate.png",
        "fig12_max_distance.png",
        "fig13_distance_per_failure.png",
        "fig14_processing_time.png",
        "fig16_light.png",
        "fig17_height.png",
        "fig18_teach_repeat.png",
        "fig19_commands.png",
        "fig15_lighting.png",
        "fig20_attention.png",
        "fig21_failure_spots.png",
        "fig11_intervention_rate.csv",
        "claims.csv",
        "pilots_roughness.csv",
        "units/pilot1.json",
        "units/teach-repeat.json",
        "fig12_max_distance.csv",
        "fig13_distance_per_failure.csv",
        "table4_processing_time.csv",
        "fig16_light.csv",
        "fig17_height.csv",
        "fig18_teach_repeat.csv",
        "map_similarity.csv",
        "time_split.csv",
    ] {
        let p = report.join(f);
        assert!(
            std::fs::metadata(&p).is_ok_and(|m| m.len() > 0),
            "missing {f}"
        );
        if f.ends_with(".png") {
            let img = image::open(&p).unwrap();
            assert!(img.width() >= 500 && img.height() >= 300, "{f}");
        }
    }
    let md = std::fs::read_to_string(whole.join("REPORT.md")).unwrap();
    for claim in [
        "How verdicts are graded",
        "H1",
        "Table 3",
        "H2",
        "almost reach the end",
        "Table 4",
        "lighting",
        "9m",
        "teach and repeat",
        "Map similarity",
        "The pilots (Table 2)",
        "Hedges' g",
        "Where the time went",
    ] {
        assert!(md.contains(claim), "REPORT.md does not address {claim}");
    }
    // Every claim is graded by the one rule, in the summary and in its section.
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("results.json")).unwrap()).unwrap();
    let claims = results["claims"].as_array().unwrap();
    assert_eq!(claims.len(), 13);
    let graded = |pattern: &dyn Fn(&str) -> String| {
        ["agrees", "partly", "does not agree", "inconclusive"]
            .iter()
            .map(|g| md.matches(&pattern(g)).count())
            .sum::<usize>()
    };
    assert_eq!(graded(&|g| format!("| **{g}** |")), claims.len(), "{md}");
    assert_eq!(graded(&|g| format!("\" — **{g}** (")), claims.len(), "{md}");
    // Table 3 tests pilot × map samples: 2 pilots × 1 map of each difficulty at this scale.
    let h1 = &claims[0]["parts"][0];
    assert_eq!(h1["n"], serde_json::json!([2, 2]), "{h1}");
    // The test flights' comparisons take one value per controller, not one per flight:
    // 2 trials and 2 flights per light here, yet 2 samples per group.
    for id in ["vae-longest-e2e-shortest", "vae-best-under-each-light"] {
        let c = claims.iter().find(|c| c["id"] == id).unwrap();
        assert_eq!(c["parts"][0]["n"], serde_json::json!([2, 2]), "{c}");
    }

    // A finished study resumes without redoing anything.
    assert_resumes("quick", &whole, &[], 8);
}

#[test]
fn shards_merged_equal_the_unsharded_study() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    study("smoke", &whole, &[]);
    let report = whole.join("report");
    let shard = |i: &str| dir.path().join(format!("shard-{i}"));
    for i in ["0", "1"] {
        study("smoke", &shard(i), &["--shard", &format!("{i}/2")]);
        assert!(
            !shard(i).join("report").exists(),
            "a shard alone has no report"
        );
    }
    let merged = dir.path().join("merged");
    let only_one = rivernav(&[
        "experiment",
        "merge",
        shard("0").to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(!only_one.status.success());
    assert!(String::from_utf8_lossy(&only_one.stderr).contains("lack units"));
    let out = rivernav(&[
        "experiment",
        "merge",
        shard("0").to_str().unwrap(),
        shard("1").to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        without_timings(&merged.join("report/results.json")),
        without_timings(&report.join("results.json"))
    );
    // The merge keeps which CPUs ran the units, and says when their kernels differ.
    let cpus: serde_json::Value =
        serde_json::from_slice(&std::fs::read(merged.join("cpus.json")).unwrap()).unwrap();
    assert_eq!(cpus.as_array().unwrap().len(), 1, "{cpus}");
    assert_eq!(cpus[0]["shards"].as_array().unwrap().len(), 2, "{cpus}");
    assert!(!String::from_utf8_lossy(&out.stderr).contains("different vector extensions"));
    let unit = std::fs::read_dir(shard("1").join("units"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let timing = unit.join("timing.json");
    let mut t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&timing).unwrap()).unwrap();
    t["cpu"]["extensions"] = serde_json::json!(["sse2"]);
    std::fs::write(&timing, serde_json::to_vec(&t).unwrap()).unwrap();
    let mixed = rivernav(&[
        "experiment",
        "merge",
        shard("0").to_str().unwrap(),
        shard("1").to_str().unwrap(),
        "--out",
        dir.path().join("mixed").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&mixed.stderr);
    assert!(
        mixed.status.success()
            && err.contains("different vector extensions")
            && err.contains("sse2"),
        "{err}"
    );

    assert_resumes("smoke", &whole, &[], 5);
    // A requeued shard resumes in its folder.
    let owned = std::fs::read_dir(shard("0").join("units")).unwrap().count();
    assert_resumes("smoke", &shard("0"), &["--shard", "0/2"], owned);
}

#[test]
fn several_study_seeds_give_one_report_each_and_the_claims_stability() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("seeds");
    study("smoke", &out, &["--study-seeds", "2"]);
    for seed in ["seed-1", "seed-2"] {
        assert!(out.join(seed).join("REPORT.md").exists(), "{seed}");
        assert!(
            out.join(seed).join("report/results.json").exists(),
            "{seed}"
        );
    }
    let md = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(
        md.contains("2 study seeds") && md.contains("| seed 1 | seed 2 |"),
        "{md}"
    );
    assert_eq!(md.matches(" of 2 |").count(), 13, "{md}");
    // Where every unit of both seeds spent its time, each part within its wall time.
    assert!(md.contains("## Where the time went"), "{md}");
    let csv = std::fs::read_to_string(out.join("report/time_split.csv")).unwrap();
    assert_eq!(csv.lines().count(), 11, "{csv}");
    for row in csv.lines().skip(1) {
        let cells: Vec<f64> = row.split(',').skip(3).map(|c| c.parse().unwrap()).collect();
        let stolen: f64 = row.split(',').nth(2).unwrap().parse().unwrap();
        assert!((0.0..=1.0).contains(&stolen), "{row}");
        assert!(cells[0] > 0.0, "{row}");
        assert!(
            (cells[1..].iter().sum::<f64>() - cells[0]).abs() < 0.5,
            "{row}"
        );
    }
    assert!(csv.contains("seed2/pilot1,"), "{csv}");
    // The seeds are independent: pilot 1 is another person under seed 2.
    let pilot = |seed: &str| -> serde_json::Value {
        serde_json::from_slice(
            &std::fs::read(out.join(seed).join("report/units/pilot1.json")).unwrap(),
        )
        .unwrap()
    };
    assert_ne!(pilot("seed-1")["profile"], pilot("seed-2")["profile"]);
    assert_resumes("smoke", &out, &["--study-seeds", "2"], 10);
}

#[test]
fn bad_shards_and_scales_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let o = rivernav(&[
        "experiment",
        "paper",
        "--scale",
        "huge",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown --scale 'huge'"));
    let o = rivernav(&[
        "experiment",
        "paper",
        "--shard",
        "5/2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("not i/n"));
    let o = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args([
            "experiment",
            "paper",
            "--shard",
            "auto",
            "--out",
            out.to_str().unwrap(),
        ])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("found no scheduler"));
}

#[test]
fn teach_and_repeat_repeats_a_taught_route_with_small_error() {
    use rivernav::camera::{Camera, CameraParams};
    use rivernav::episode::EpisodeConfig;
    use rivernav::eval::{TeachRepeat, teach};
    use rivernav::pilot::PilotProfile;
    use rivernav::runner::{EachStep, FlightRun, HookError, StepView};
    use rivernav::world::{World, resolve};

    let world = World::generate(&resolve("map3").unwrap());
    let mut camera = Camera::new(CameraParams {
        width: 128,
        height: 96,
        ..CameraParams::default()
    })
    .unwrap();
    let config = |seed| EpisodeConfig {
        seed,
        max_time_s: Some(40.0),
        measure_clearance: false,
        ..EpisodeConfig::default()
    };
    let hfov = camera.params().hfov_deg;
    let route = teach(
        &world,
        config(0),
        PilotProfile::expert(),
        &mut camera,
        hfov,
        1.0,
    )
    .expect("the camera renders");
    assert!(
        route.keyframes.len() > 60,
        "{} keyframes",
        route.keyframes.len()
    );
    let taught: Vec<[f32; 3]> = route.keyframes.iter().map(|k| k.position).collect();
    let mut flown = Vec::new();
    let mut keep = EachStep(|s: &StepView<'_>| -> Result<(), HookError> {
        flown.push(s.record.position);
        Ok(())
    });
    let flown_here = FlightRun::new(&world, "map3", config(1))
        .agent(Box::new(TeachRepeat::new(route.clone())))
        .sensor(&mut camera)
        .hook(&mut keep)
        .run()
        .expect("the camera renders");
    assert_eq!(flown_here.gave_up, None, "lost on its own route");
    let summary = flown_here.summary;
    assert!(summary.failures.is_empty(), "{:?}", summary.failures);
    assert!(summary.distance_m > 70.0, "{summary:?}");
    let error = |p: &[f32; 3]| {
        taught
            .iter()
            .map(|q| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(f32::INFINITY, f32::min)
    };
    let mean = flown.iter().map(error).sum::<f32>() / flown.len() as f32;
    let worst = flown.iter().map(error).fold(0.0_f32, f32::max);
    assert!(
        mean < 0.5 && worst < 1.5,
        "mean {mean} m, worst {worst} m from the taught route"
    );
    // On another river nothing matches: it declares itself lost and the flight ends there.
    let elsewhere = World::generate(&resolve("novel1").unwrap());
    let lost = FlightRun::new(&elsewhere, "novel1", config(1))
        .agent(Box::new(TeachRepeat::new(route)))
        .sensor(&mut camera)
        .run()
        .expect("the camera renders");
    let why = lost.gave_up.expect("it never noticed it was lost");
    assert!(why.contains("lost track"), "{why}");
    assert!(lost.summary.sim_time_s < 20.0, "{:?}", lost.summary);
}

#[test]
fn a_users_controller_flies_the_studys_test_flights_and_is_reported_beside_the_groups() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("mine.onnx");
    let o = rivernav(&[
        "export-onnx",
        "--controller",
        "vae",
        "--out",
        model.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A second model of the same name, elsewhere: its row must be told apart.
    let twin = dir.path().join("b").join("mine.onnx");
    std::fs::create_dir_all(twin.parent().unwrap()).unwrap();
    std::fs::copy(&model, &twin).unwrap();
    let spec = format!("onnx:{},onnx:{}", model.display(), twin.display());
    let out = dir.path().join("guests");
    study("smoke", &out, &["--controller", &spec]);
    let guest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report/units/guest-1.json")).unwrap())
            .unwrap();
    let tests = &guest["tests"];
    // The smoke protocol: 1 trial, 1 random start, 3 lights and 2 heights of 1 flight each.
    assert_eq!(tests["trials_m"].as_array().unwrap().len(), 1, "{guest}");
    assert_eq!(tests["random_starts"].as_array().unwrap().len(), 1);
    assert_eq!(tests["lights"].as_array().unwrap().len(), 3);
    assert_eq!(tests["heights"].as_array().unwrap().len(), 2);
    assert!(tests["processing_ms"].as_f64().unwrap() > 0.0, "{guest}");
    let md = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(md.contains("## Your controllers"), "{md}");
    for m in [&model, &twin] {
        let row = format!(
            "| **{} ({})** |",
            guest["controller"].as_str().unwrap(),
            m.display()
        );
        assert!(md.contains(&row), "no row {row}:\n{md}");
    }
    assert_eq!(md.matches("(best of its group)").count(), 3, "{md}");
    assert_resumes("smoke", &out, &["--controller", &spec], 7);
    // A further controller joins the finished study: only it flies, and the report and
    // study.json keep all three.
    assert_resumes("smoke", &out, &["--controller", "straight"], 7);
    let third: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report/units/guest-3.json")).unwrap())
            .unwrap();
    assert_eq!(third["controller"], "straight", "{third}");
    let study_json = std::fs::read_to_string(out.join("study.json")).unwrap();
    assert_eq!(study_json.matches("\"spec\"").count(), 3, "{study_json}");
    assert_resumes("smoke", &out, &[], 8);

    // Another model under the same name is another study; a missing one is refused at once.
    let o = rivernav(&[
        "export-onnx",
        "--controller",
        "e2e",
        "--out",
        model.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let again = rivernav(&[
        "experiment",
        "paper",
        "--scale",
        "smoke",
        "--out",
        out.to_str().unwrap(),
        "--controller",
        &spec,
    ]);
    let said = String::from_utf8_lossy(&again.stderr);
    assert!(
        !again.status.success() && said.contains("--controller"),
        "{said}"
    );
    let fresh = dir.path().join("none");
    let missing = rivernav(&[
        "experiment",
        "paper",
        "--scale",
        "smoke",
        "--out",
        fresh.to_str().unwrap(),
        "--controller",
        "onnx:nowhere.onnx",
    ]);
    let said = String::from_utf8_lossy(&missing.stderr);
    assert!(
        !missing.status.success() && said.contains("nowhere.onnx"),
        "{said}"
    );
    assert!(
        !fresh.exists(),
        "nothing is written for a controller that cannot fly"
    );
}
