//! The paper's study: the quick scale writes a complete report, and shards merged equal
//! the unsharded study.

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

/// Running a finished study again redoes none of its `units`.
fn assert_resumes(scale: &str, out: &Path, units: usize) {
    let o = rivernav(&[
        "experiment",
        "paper",
        "--scale",
        scale,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let said = String::from_utf8_lossy(&o.stderr);
    assert_eq!(said.matches("already committed").count(), units, "{said}");
}

/// A results file with its wall-clock fields removed.
fn without_timings(path: &Path) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| k != "processing_ms" && k != "table4");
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
        "fig11_intervention_rate.png",
        "fig12_max_distance.png",
        "fig13_distance_per_failure.png",
        "fig14_processing_time.png",
        "fig16_light.png",
        "fig17_height.png",
        "fig18_teach_repeat.png",
        "fig19_commands.png",
        "fig11_intervention_rate.csv",
        "table3_welch.csv",
        "fig12_max_distance.csv",
        "fig13_distance_per_failure.csv",
        "table4_processing_time.csv",
        "fig16_light.csv",
        "fig17_height.csv",
        "fig18_teach_repeat.csv",
        "map_similarity.csv",
    ] {
        let p = report.join(f);
        assert!(
            std::fs::metadata(&p).is_ok_and(|m| m.len() > 0),
            "missing {f}"
        );
        if f.ends_with(".png") {
            let img = image::open(&p).unwrap();
            assert!(img.width() >= 500 && img.height() >= 400, "{f}");
        }
    }
    let md = std::fs::read_to_string(whole.join("REPORT.md")).unwrap();
    for claim in [
        "H1",
        "Table 3",
        "H2",
        "almost reach the end",
        "Table 4",
        "lighting",
        "9m",
        "teach and repeat",
        "Map similarity",
    ] {
        assert!(md.contains(claim), "REPORT.md does not address {claim}");
    }
    assert!(
        md.matches("**agrees**").count()
            + md.matches("**does not agree**").count()
            + md.matches("**not measurable here**").count()
            >= 10
    );

    // A finished study resumes without redoing anything.
    assert_resumes("quick", &whole, 8);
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

    assert_resumes("smoke", &whole, 5);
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
    let summary = FlightRun::new(&world, "map1", config(1))
        .agent(Box::new(TeachRepeat::new(route)))
        .sensor(&mut camera)
        .hook(&mut keep)
        .run()
        .expect("the camera renders")
        .summary;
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
}
