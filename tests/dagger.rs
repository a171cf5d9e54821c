//! Intervention-based DAgger: it learns from takeovers, its data set survives kills, and
//! a damaged data set is reported, never used.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rivernav::camera::{Camera, CameraParams};
use rivernav::dagger::{
    DaggerConfig, DataSample, Mode, RunOptions, TrainingBudget, chunk_path, dataset_dir, read_all,
    run, weights_dir,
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
    }
}

#[test]
fn dagger_adds_takeover_data_and_lowers_the_intervention_rate_over_seeds() {
    let encoder = assets_dir().unwrap().join("vae.safetensors");
    let mut camera = Camera::new(CameraParams {
        width: 128,
        height: 96,
        ..CameraParams::default()
    })
    .unwrap();
    let mut first = Vec::new();
    let mut last = Vec::new();
    let mut added = 0;
    // Seeds 1-12 in a row, on the two hard maps, where the first policy needs help most.
    // Retraining is chaotic: pixels one level apart (Mesa 25 against 22.3) turned one seed's
    // iteration 3 from 0 to 0.18, which six seeds could not absorb; twelve leave a margin
    // of ~2.5x the threshold on both drivers.
    for seed in 1..=12 {
        let dir = tempfile::tempdir().unwrap();
        let cfg = config(seed, &["map5", "map6"], 300, 3);
        let options = RunOptions {
            out: dir.path(),
            resume: false,
            record: false,
            encoder: &encoder,
            person: None,
        };
        let reports = run(&cfg, &options, &mut camera, &mut |_| {}).unwrap();
        assert_eq!(reports.len(), 4);
        for r in &reports[1..] {
            // Every takeover step became a sample.
            let pilot_steps = (r.combined.pilot_time_s / 0.1).round() as usize;
            assert_eq!(r.new_samples, pilot_steps, "iteration {}", r.iteration);
        }
        added += reports[1].new_samples;
        first.push(reports[1].combined.intervention_rate);
        last.push(reports[3].combined.intervention_rate);
    }
    assert!(added > 0, "no takeover data in iteration 1 for any seed");
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    eprintln!("intervention rate, iteration 1: {first:?}; iteration 3: {last:?}");
    assert!(
        mean(&last) < mean(&first) - 0.02,
        "iteration 1: {first:?}, iteration 3: {last:?}"
    );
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
