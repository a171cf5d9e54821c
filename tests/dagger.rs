//! Intervention-based DAgger: it aggregates every takeover and retrains on the whole
//! aggregate, its starts are common to pilots, its data set survives kills, and a damaged
//! data set is reported, never used.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rivernav::camera::{Camera, CameraParams};
use rivernav::dagger::{
    DaggerConfig, DataSample, Mode, RunOptions, Starts, TrainingBudget, chunk_path, dataset_dir,
    read_all, run, weights_dir,
};
use rivernav::pilot::PilotProfile;
use rivernav::policy::{ControllerKind, assets_dir};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rivernav"))
}

fn config(seed: u64, maps: &[&str], steps: usize, iterations: u32) -> DaggerConfig {
    DaggerConfig {
        controller: ControllerKind::Vae,
        pilot: PilotProfile::named("11").unwrap(),
        iterations,
        mode: Mode::Intervention,
        maps: maps.iter().map(|m| m.to_string()).collect(),
        steps_per_flight: steps,
        seed,
        camera_size: [128, 96],
        budget: TrainingBudget::default(),
        encoder_sha256: None,
        trainer: None,
        person: false,
        starts: Starts::SameStretch,
    }
}

/// The camera of these tests' runs (`config`'s size).
fn small_camera() -> Camera {
    Camera::new(CameraParams {
        width: 128,
        height: 96,
        ..CameraParams::default()
    })
    .unwrap()
}

/// A fresh run into `out`.
fn options<'a>(out: &'a Path, encoder: &'a Path) -> RunOptions<'a> {
    RunOptions {
        out,
        resume: false,
        record: false,
        encoder,
        person: None,
    }
}

/// The bytes of iteration `k`'s weights.
fn weights(out: &Path, k: u32) -> Vec<u8> {
    std::fs::read(weights_dir(out, k).join("vae_head.safetensors")).unwrap()
}

// Whether intervention rates fall over the iterations is one of the paper's claims, which
// the study's report tests; here the loop's mechanics are checked.
#[test]
fn dagger_aggregates_every_takeover_and_retrains_on_the_whole_aggregate() {
    let encoder = assets_dir().unwrap().join("vae.safetensors");
    let mut camera = small_camera();
    // Beginner pilot 1 on the two hard maps, 15 s each: its first policy, from 300
    // demonstration samples, needs help (with the shipped encoder: takeovers in iteration
    // 1, none in 2 and 3, so both the retraining and the kept policy are checked).
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config(1, &["map5", "map6"], 150, 3);
    cfg.pilot = PilotProfile::named("1").unwrap();
    let reports = run(
        &cfg,
        &options(dir.path(), &encoder),
        &mut camera,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(reports.len(), 4);
    let mut total = 0;
    for r in &reports {
        // Demonstrations keep every step; later iterations every takeover step, no more.
        let expected = match r.iteration {
            0 => r.combined.steps as usize,
            _ => (r.combined.pilot_time_s / 0.1).round() as usize,
        };
        assert_eq!(r.new_samples, expected, "iteration {}", r.iteration);
        total += r.new_samples;
        assert_eq!(r.total_samples, total, "iteration {}", r.iteration);
        // Each retraining saw the whole aggregate so far (or kept the policy when nothing
        // was added).
        let training = r.training.as_ref().unwrap();
        assert_eq!(training.samples, total, "iteration {}", r.iteration);
        if r.iteration > 0 {
            let changed = weights(dir.path(), r.iteration) != weights(dir.path(), r.iteration - 1);
            assert_eq!(changed, r.new_samples > 0, "iteration {}", r.iteration);
            assert_eq!(training.loss.is_none(), r.new_samples == 0);
        }
        assert!(r.label_roughness_dps.is_some() || r.new_samples < 2);
    }
    assert!(reports[1].new_samples > 0, "no takeover in iteration 1");
    // The data set on disk is exactly the aggregate, in order, labelled by the pilot.
    let on_disk = samples(dir.path(), 3, &["map5", "map6"]);
    assert_eq!(on_disk.len(), total);
    assert!(on_disk.iter().all(|s| s.meta.pilot == "pilot1"));
}

#[test]
fn fresh_starts_are_common_to_every_pilot_with_the_same_seed() {
    let encoder = assets_dir().unwrap().join("vae.safetensors");
    let mut camera = small_camera();
    // Different pilots in runs of different seeds: only the start seed is shared.
    let mut first_position = |pilot: &str, run_seed: u64, starts: Starts| {
        let dir = tempfile::tempdir().unwrap();
        let mut cfg = config(run_seed, &["map1"], 5, 0);
        cfg.pilot = PilotProfile::named(pilot).unwrap();
        cfg.starts = starts;
        run(
            &cfg,
            &options(dir.path(), &encoder),
            &mut camera,
            &mut |_| {},
        )
        .unwrap();
        samples(dir.path(), 0, &["map1"])[0].meta.position
    };
    let a = first_position("3", 1, Starts::Fresh { seed: 7 });
    assert_eq!(a, first_position("12", 2, Starts::Fresh { seed: 7 }));
    assert_ne!(a, first_position("3", 1, Starts::Fresh { seed: 8 }));
    assert_ne!(a, first_position("3", 1, Starts::SameStretch));
}

/// The run's samples, in data set order.
fn samples(out: &Path, iterations: u32, maps: &[&str]) -> Vec<DataSample> {
    let maps: Vec<String> = maps.iter().map(|m| m.to_string()).collect();
    read_all(&dataset_dir(out), iterations, &maps)
        .unwrap()
        .into_iter()
        .flat_map(|c| c.samples)
        .collect()
}

fn committed(out: &Path) -> usize {
    fn count(p: &Path) -> usize {
        std::fs::read_dir(p).map_or(0, |d| {
            d.flatten()
                .map(|e| {
                    let p = e.path();
                    if p.is_dir() {
                        count(&p)
                    } else {
                        usize::from(!p.to_string_lossy().ends_with(".partial"))
                    }
                })
                .sum()
        })
    }
    count(out)
}

const MAPS: [&str; 2] = ["map1", "map2"];

fn dagger_args(out: &Path) -> Vec<String> {
    [
        "dagger",
        "--controller",
        "vae",
        "--pilot",
        "3",
        "--iterations",
        "2",
        "--maps",
        "map1,map2",
        "--steps",
        "40",
        "--width",
        "96",
        "--height",
        "72",
        "--resume",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([out.display().to_string()])
    .collect()
}

#[test]
fn a_killed_run_resumes_without_losing_or_duplicating_samples() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let ok = bin().args(dagger_args(&whole)).output().unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );

    // Kill the run as soon as each unit is committed, until it finishes: every round
    // makes one unit of progress and is then killed inside the next, whatever the machine's
    // speed, so the number of kills is the number of units less one.
    let cut = dir.path().join("cut");
    let mut kills = 0;
    for round in 0.. {
        assert!(round < 60, "the run never finished");
        let before = committed(&cut);
        let mut child = bin()
            .args(dagger_args(&cut))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let started = Instant::now();
        let exited = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break Some(s);
            }
            if committed(&cut) > before {
                break None;
            }
            assert!(started.elapsed() < Duration::from_secs(300), "no progress");
            std::thread::sleep(Duration::from_millis(2));
        };
        // A run that ended by itself must have succeeded, and then the run is complete.
        let exited = exited.or_else(|| {
            let _ = child.kill();
            let s = child.wait().unwrap();
            // Killed: no exit code. Exited between the commit and the kill: its own status.
            s.code().map(|_| s)
        });
        match exited {
            Some(s) => {
                assert!(s.success(), "the resumed run failed: {s}");
                break;
            }
            None => kills += 1,
        }
    }
    assert!(kills >= 3, "only {kills} kills landed");
    let a = samples(&whole, 2, &MAPS);
    let b = samples(&cut, 2, &MAPS);
    assert!(!a.is_empty());
    assert_eq!(a.len(), b.len(), "samples lost or duplicated");
    assert!(a == b, "the resumed data set differs");
    // The resumed run's weights were trained on the same data.
    for k in 0..=2 {
        assert!(weights_dir(&cut, k).join("vae_head.safetensors").exists());
    }
    let metrics = std::fs::read_to_string(cut.join("metrics.csv")).unwrap();
    assert_eq!(metrics.lines().filter(|l| l.contains(",all,")).count(), 3);
}

#[test]
fn a_damaged_data_set_is_reported_with_the_file_and_place() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let ok = bin().args(dagger_args(&out)).output().unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let chunk: PathBuf = chunk_path(&dataset_dir(&out), 1, "map2");
    let good = std::fs::read(&chunk).unwrap();

    std::fs::write(&chunk, &good[..good.len() * 2 / 3]).unwrap();
    let err = bin().args(dagger_args(&out)).output().unwrap();
    assert!(!err.status.success());
    let msg = String::from_utf8_lossy(&err.stderr);
    assert!(
        msg.contains("map2.rnds") && msg.contains("truncated") && msg.contains("byte"),
        "{msg}"
    );

    let mut altered = good.clone();
    altered[good.len() / 2] ^= 0xff;
    std::fs::write(&chunk, &altered).unwrap();
    let err = bin().args(dagger_args(&out)).output().unwrap();
    let msg = String::from_utf8_lossy(&err.stderr);
    assert!(!err.status.success() && msg.contains("map2.rnds"), "{msg}");
}

#[test]
fn bad_pilots_and_occupied_folders_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let bad = bin()
        .args(["dagger", "--controller", "e2e", "--pilot", "99", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown pilot '99'"));
    assert!(!out.exists(), "nothing written for a refused run");

    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("run.json"), "{}").unwrap();
    let occupied = bin()
        .args(["dagger", "--controller", "e2e", "--pilot", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&occupied.stderr);
    assert!(
        !occupied.status.success() && msg.contains("--resume"),
        "{msg}"
    );
}
