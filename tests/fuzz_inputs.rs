//! The fuzz targets (`tests/fuzz/targets.rs`) in the test build: every kept seed and every
//! crash the fuzzer found is replayed, then each target gets a short, seeded mutation smoke
//! (byte flips, cuts, insertions and splices of its seeds). The coverage-guided runs are
//! `tools/fuzz.sh`'s; this keeps their findings fixed and catches a plain regression in CI.

use std::path::{Path, PathBuf};

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

#[path = "fuzz/targets.rs"]
mod targets;

/// Mutated inputs per target in the smoke.
const SMOKE_INPUTS: usize = 300;

fn fuzz_dir(kind: &str, target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz")
        .join(kind)
        .join(target)
}

/// The files of `tests/fuzz/<kind>/<target>/`, sorted (none when the folder is absent).
fn inputs(kind: &str, target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let Ok(entries) = std::fs::read_dir(fuzz_dir(kind, target)) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries.map(|e| e.unwrap().path()).collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

/// Runs `target` on `data`; a panic fails with the input saved where a user can replay it.
fn run_saving(name: &str, target: fn(&[u8]), data: &[u8], what: &str) {
    if std::panic::catch_unwind(|| target(data)).is_err() {
        let saved = std::env::temp_dir().join(format!("rivernav-fuzz-failure-{name}.bin"));
        std::fs::write(&saved, data).unwrap();
        panic!(
            "fuzz target {name} panicked on {what}; the input is saved at {} (keep it in tests/fuzz/crashes/{name}/ once fixed)",
            saved.display()
        );
    }
}

/// One mutation of `seed`, drawing from `others` for splices.
fn mutate(rng: &mut StdRng, seed: &[u8], others: &[(PathBuf, Vec<u8>)]) -> Vec<u8> {
    let mut data = seed.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        let len = data.len();
        match rng.random_range(0..6) {
            0 if len > 0 => {
                let i = rng.random_range(0..len);
                data[i] ^= 1 << rng.random_range(0..8);
            }
            1 if len > 0 => {
                let i = rng.random_range(0..len);
                data[i] = [0x00, 0xff, 0x7f, 0x80][rng.random_range(0..4)];
            }
            2 => data.truncate(rng.random_range(0..=len)),
            3 => {
                let i = rng.random_range(0..=len);
                let n = rng.random_range(1..=16);
                let bytes: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                data.splice(i..i, bytes);
            }
            4 if len > 0 => {
                // A stretch of itself repeated (lengths and counts that no longer match).
                let a = rng.random_range(0..len);
                let b = rng.random_range(a..len.min(a + 64) + 1);
                let copy = data[a..b].to_vec();
                let at = rng.random_range(0..=len);
                data.splice(at..at, copy);
            }
            _ if !others.is_empty() => {
                let other = &others[rng.random_range(0..others.len())].1;
                let cut = rng.random_range(0..=data.len());
                let from = rng.random_range(0..=other.len());
                data.truncate(cut);
                data.extend_from_slice(&other[from..]);
            }
            _ => {}
        }
    }
    data
}

#[test]
fn every_target_has_seeds_and_none_of_them_or_of_the_kept_crashes_fails() {
    for (name, target) in targets::TARGETS {
        let seeds = inputs("corpus", name);
        assert!(
            !seeds.is_empty(),
            "no seeds in {}",
            fuzz_dir("corpus", name).display()
        );
        for (path, data) in seeds.iter().chain(&inputs("crashes", name)) {
            run_saving(name, target, data, &path.display().to_string());
        }
    }
}

#[test]
fn seeded_mutations_of_the_seeds_fail_no_target() {
    for (index, (name, target)) in targets::TARGETS.into_iter().enumerate() {
        let seeds = inputs("corpus", name);
        let mut rng = StdRng::seed_from_u64(index as u64 + 1);
        for n in 0..SMOKE_INPUTS {
            let seed = &seeds[n % seeds.len()].1;
            let data = mutate(&mut rng, seed, &seeds);
            run_saving(name, target, &data, &format!("mutation {n}"));
        }
    }
}
