//! Crash safety, measured: runs a command of this binary, kills it with SIGKILL at random
//! moments, checks what it left after each kill, resumes it, and at the end compares the
//! outcome with an uninterrupted run's.
//!
//! - `dagger`: after every kill each committed chunk reads back whole; at the end the data
//!   set equals the uninterrupted run's, sample for sample.
//! - `experiment`: after every kill each committed unit's `result.json` parses; at the end
//!   `report/results.json` equals the uninterrupted run's (wall-clock fields aside).
//! - `fly`: a recorded flight killed mid-way; its recording (`F.rrd.partial` until the
//!   flight ends) must open, up to its last flush, whenever the kill came after the first
//!   one (`rivernav bench read`).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::dagger::{DataSample, dataset_dir, read_all, read_chunk};

/// What one target's kills gave.
#[derive(Debug, Clone, Serialize)]
pub struct KillReport {
    /// `dagger`, `experiment` or `fly`.
    pub target: String,
    /// Kills that landed (the process was still running).
    pub kills: usize,
    /// Kills after which something was already committed (chunks, units, a flushed
    /// recording): the kills that test what was left.
    pub with_data: usize,
    /// Kills after which everything committed read back whole.
    pub consistent: usize,
    /// Samples (dagger) or units (experiment) of the uninterrupted run missing at the end.
    pub lost: usize,
    /// Extra samples or units at the end (duplicates).
    pub duplicated: usize,
    /// Whether the resumed outcome equals the uninterrupted run's.
    pub same_outcome: bool,
    /// The uninterrupted run's wall time, s (the kills fall uniformly within it).
    pub reference_s: f64,
}

/// Why the harness could not run.
#[derive(Debug, thiserror::Error)]
pub enum KillError {
    /// The binary or a folder could not be used.
    #[error("{0}")]
    Io(String),
    /// The uninterrupted run failed.
    #[error("the uninterrupted `{target}` run failed: {stderr}")]
    Reference {
        /// Which.
        target: String,
        /// Its last words.
        stderr: String,
    },
}

/// The targets `bench kills` knows.
pub const KILL_TARGETS: [&str; 3] = ["dagger", "experiment", "fly"];

const MAPS: [&str; 2] = ["map1", "map5"];

fn args(target: &str, out: &Path) -> Vec<String> {
    let out = out.display().to_string();
    let v: Vec<&str> = match target {
        "dagger" => vec![
            "dagger",
            "--controller",
            "vae",
            "--pilot",
            "3",
            "--iterations",
            "2",
            "--maps",
            "map1,map5",
            "--steps",
            "60",
            "--width",
            "96",
            "--height",
            "72",
            "--resume",
            "--out",
        ],
        "experiment" => vec!["experiment", "paper", "--scale", "smoke", "--out"],
        _ => vec![
            "fly",
            "--map",
            "map2",
            "--controller",
            "vae",
            "--seed",
            "1",
            "--record",
        ],
    };
    v.into_iter().map(String::from).chain([out]).collect()
}

/// Runs `kills` kills of `target` (one of `KILL_TARGETS`) at random moments drawn from
/// `seed`, in a scratch folder under `work`.
pub fn bench_kills(
    binary: &Path,
    target: &str,
    kills: usize,
    seed: u64,
    work: &Path,
    on_kill: &mut dyn FnMut(usize),
) -> Result<KillReport, KillError> {
    let io = |what: &str, e: std::io::Error| KillError::Io(format!("{what}: {e}"));
    let dir = work.join(format!("kills-{target}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| io(&dir.display().to_string(), e))?;
    let reference = dir.join(match target {
        "fly" => "whole.rrd",
        _ => "whole",
    });
    let started = Instant::now();
    let out = Command::new(binary)
        .args(args(target, &reference))
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .output()
        .map_err(|e| io(&binary.display().to_string(), e))?;
    if !out.status.success() {
        return Err(KillError::Reference {
            target: target.into(),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    let reference_s = started.elapsed().as_secs_f64();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut report = KillReport {
        target: target.into(),
        kills: 0,
        with_data: 0,
        consistent: 0,
        lost: 0,
        duplicated: 0,
        same_outcome: false,
        reference_s,
    };
    let cut = dir.join(match target {
        "fly" => "cut.rrd",
        _ => "cut",
    });
    let mut attempts = 0;
    while report.kills < kills {
        attempts += 1;
        if attempts > 20 * kills {
            return Err(KillError::Io(format!(
                "{target}: only {} of {kills} kills landed in {attempts} attempts",
                report.kills
            )));
        }
        if target == "fly" {
            let _ = std::fs::remove_file(format!("{}.partial", cut.display()));
        }
        let mut child = Command::new(binary)
            .args(args(target, &cut))
            .env("XDG_RUNTIME_DIR", std::env::temp_dir())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| io(&binary.display().to_string(), e))?;
        let at = Duration::from_secs_f64(rng.random_range(0.0..reference_s));
        let spawned = Instant::now();
        let finished = loop {
            if child.try_wait().ok().flatten().is_some() {
                break true;
            }
            if spawned.elapsed() >= at {
                break false;
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        if finished {
            // It ended before the kill: a finished dagger or study starts over from empty
            // so that later kills still fall in a run.
            if target != "fly" {
                let _ = std::fs::remove_dir_all(&cut);
            }
            continue;
        }
        let _ = child.kill();
        let _ = child.wait();
        report.kills += 1;
        on_kill(report.kills);
        let (had_data, readable) = left_behind(binary, target, &cut);
        report.with_data += usize::from(had_data);
        report.consistent += usize::from(readable);
    }
    // Let the resumed run finish, then compare with the uninterrupted one.
    if target != "fly" {
        let out = Command::new(binary)
            .args(args(target, &cut))
            .env("XDG_RUNTIME_DIR", std::env::temp_dir())
            .output()
            .map_err(|e| io(&binary.display().to_string(), e))?;
        report.same_outcome = out.status.success();
    }
    match target {
        "dagger" => {
            let maps: Vec<String> = MAPS.map(String::from).to_vec();
            let read = |d: &Path| -> Vec<DataSample> {
                read_all(&dataset_dir(d), 2, &maps)
                    .map(|c| c.into_iter().flat_map(|c| c.samples).collect())
                    .unwrap_or_default()
            };
            let (a, b) = (read(&reference), read(&cut));
            report.lost = a.len().saturating_sub(b.len());
            report.duplicated = b.len().saturating_sub(a.len());
            report.same_outcome &= !a.is_empty() && a == b;
        }
        "experiment" => {
            let results = |d: &Path| -> Option<serde_json::Value> {
                let bytes = std::fs::read(d.join("report/results.json")).ok()?;
                let mut v: serde_json::Value = serde_json::from_slice(&bytes).ok()?;
                strip_timings(&mut v);
                Some(v)
            };
            let units = |d: &Path| files(&d.join("units"), "result.json").len();
            let (a, b) = (units(&reference), units(&cut));
            report.lost = a.saturating_sub(b);
            report.duplicated = b.saturating_sub(a);
            report.same_outcome &=
                results(&reference).is_some() && results(&reference) == results(&cut);
        }
        _ => report.same_outcome = report.consistent == report.kills,
    }
    Ok(report)
}

/// What a killed run left: whether anything was committed yet, and whether all of it
/// reads back (every committed chunk or unit, or the recording up to its last flush).
fn left_behind(binary: &Path, target: &str, cut: &Path) -> (bool, bool) {
    match target {
        "dagger" => {
            let found = chunks(&dataset_dir(cut));
            (
                !found.is_empty(),
                found.iter().all(|p| read_chunk(p).is_ok()),
            )
        }
        "experiment" => {
            let found = files(&cut.join("units"), "result.json");
            let parse = |p: &PathBuf| {
                std::fs::read(p)
                    .ok()
                    .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
                    .is_some()
            };
            (!found.is_empty(), found.iter().all(parse))
        }
        _ => {
            // The recording is `PATH.partial` until the flight ends; a copy under an `.rrd`
            // name is what a user would open.
            let partial = PathBuf::from(format!("{}.partial", cut.display()));
            let opened = cut.with_extension("opened.rrd");
            match std::fs::metadata(&partial) {
                // Killed before the recording's first flush: nothing to open yet.
                Err(_) => (false, true),
                Ok(m) if m.len() == 0 => (false, true),
                Ok(_) => {
                    let ok = std::fs::copy(&partial, &opened).is_ok()
                        && Command::new(binary)
                            .args(["bench", "read", &opened.display().to_string(), "--json"])
                            .output()
                            .is_ok_and(|o| o.status.success());
                    (true, ok)
                }
            }
        }
    }
}

fn files(dir: &Path, name: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files(&p, name));
        } else if p.file_name().is_some_and(|n| n == name) {
            out.push(p);
        }
    }
    out
}

fn chunks(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(iters) = std::fs::read_dir(dir) else {
        return out;
    };
    for it in iters.flatten() {
        if let Ok(maps) = std::fs::read_dir(it.path()) {
            out.extend(
                maps.flatten()
                    .map(|m| m.path())
                    .filter(|p| p.extension().is_some_and(|e| e == "rnds")),
            );
        }
    }
    out
}

/// Removes what differs between two runs of the same study: wall-clock figures and the
/// claim tested on them.
fn strip_timings(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            let timed = m.get("id").and_then(|i| i.as_str()) == Some("ridge-slowest-vae-fastest");
            m.retain(|k, _| {
                k != "processing_ms" && k != "table4" && !(timed && (k == "parts" || k == "grade"))
            });
            m.values_mut().for_each(strip_timings);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_timings),
        _ => {}
    }
}
