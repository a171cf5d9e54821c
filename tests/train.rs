//! `rivernav train`: tiny runs of each kind write files that load back, and the shipped
//! weights in `assets/` load.

use std::path::{Path, PathBuf};
use std::process::Command;

use rivernav::nets::{BetaVae, MlpHead, Model, ResNet8, RidgeFile};

/// Runs `rivernav train ARGS…` and fails the test with its stderr when it fails.
fn train(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .arg("train")
        .args(args)
        .env("XDG_RUNTIME_DIR", "/tmp")
        .output()
        .expect("run rivernav");
    assert!(
        out.status.success(),
        "train {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A scratch folder of its own for each test (they run in parallel).
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rivernav-train-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch directory");
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 temp path")
}

#[test]
fn tiny_runs_of_each_kind_write_files_that_load() {
    let dir = scratch("tiny");
    let tiny = ["--maps", "map1", "--episodes", "1", "--steps", "8"];
    let tiny = |extra: &[&'static str]| -> Vec<&'static str> {
        tiny.iter().chain(extra).copied().collect()
    };

    let vae = dir.join("vae.safetensors");
    let mut args = vec!["vae", "--maps", "map1", "--views", "8", "--epochs", "1"];
    args.extend(["--out", s(&vae)]);
    train(&args);
    let vae_model = Model::<BetaVae>::load(&vae).expect("the β-VAE loads");
    assert_eq!(vae_model.meta.training.maps, ["map1"]);
    assert_eq!(vae_model.meta.losses.len(), 1);

    let head = dir.join("head.safetensors");
    let mut args = vec!["head"];
    args.extend(tiny(&["--epochs", "1"]));
    args.extend(["--vae", s(&vae), "--out", s(&head)]);
    train(&args);
    let head_model = Model::<MlpHead>::load(&head).expect("the head loads");
    assert_eq!(head_model.meta.training.encoder_sha256, vae_model.sha256);
    assert!(head_model.meta.training.samples > 0);

    let e2e = dir.join("e2e.safetensors");
    let mut args = vec!["e2e"];
    args.extend(tiny(&["--epochs", "1"]));
    args.extend(["--out", s(&e2e)]);
    train(&args);
    let e2e_model = Model::<ResNet8>::load(&e2e).expect("the ResNet-8 loads");
    assert!(e2e_model.meta.training.description.contains("expert"));

    let ridge = dir.join("ridge.safetensors");
    let mut args = vec!["ridge"];
    args.extend(tiny(&[]));
    args.extend(["--out", s(&ridge)]);
    train(&args);
    let ridge_file = RidgeFile::load(&ridge).expect("the ridge model loads");
    assert_eq!(ridge_file.meta.training.samples, 8);
    assert!(ridge_file.model.lambda > 0.0);

    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn assets_are_made_by_one_command_with_the_vae_curves() {
    let dir = scratch("assets");
    let curves = dir.join("curves");
    let mut args = vec![
        "assets",
        "--maps",
        "map1",
        "--views",
        "12",
        "--episodes",
        "1",
    ];
    args.extend(["--steps", "8", "--epochs", "2", "--plateau-window", "1"]);
    args.extend(["--out", s(&dir), "--curves", s(&curves)]);
    train(&args);
    let vae = Model::<BetaVae>::load(dir.join("vae.safetensors")).expect("the β-VAE loads");
    let head = Model::<MlpHead>::load(dir.join("vae_head.safetensors")).expect("the head loads");
    assert_eq!(
        head.meta.training.encoder_sha256, vae.sha256,
        "the head is trained on the new encoder"
    );
    Model::<ResNet8>::load(dir.join("e2e.safetensors")).expect("the ResNet-8 loads");
    RidgeFile::load(dir.join("ridge.safetensors")).expect("the ridge model loads");
    // Both held-out curves are recorded per epoch, in the weights and in the CSV.
    assert!(!vae.meta.losses.is_empty() && vae.meta.losses.len() <= 2);
    assert!(
        vae.meta
            .losses
            .iter()
            .all(|l| l.holdout_recon.is_some() && l.holdout_kl.is_some())
    );
    let csv = std::fs::read_to_string(curves.join("vae_curves.csv")).expect("the curves' CSV");
    assert!(csv.starts_with("epoch,train,recon,kl,holdout,holdout_recon,holdout_kl"));
    assert_eq!(csv.lines().count(), 1 + vae.meta.losses.len());
    let png = image::open(curves.join("vae_curves.png")).expect("the curves' PNG");
    assert!(png.width() > 500);
    assert!(
        !dir.join(".train-assets.partial").exists(),
        "the staging folder is gone once the weights are in place"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_plateau_tolerance_is_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args([
            "train",
            "vae",
            "--plateau-tolerance=-1",
            "--maps",
            "map1",
            "--views",
            "1",
            "--epochs",
            "1",
            "--out",
            "/nonexistent/x",
        ])
        .output()
        .expect("run rivernav");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--plateau-tolerance -1"), "{err}");
}

#[test]
fn the_shipped_weights_load() {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let vae = Model::<BetaVae>::load(assets.join("vae.safetensors")).expect("shipped β-VAE");
    let head = Model::<MlpHead>::load(assets.join("vae_head.safetensors")).expect("shipped head");
    assert_eq!(
        head.meta.training.encoder_sha256, vae.sha256,
        "the shipped head was trained on the shipped encoder"
    );
    Model::<ResNet8>::load(assets.join("e2e.safetensors")).expect("shipped ResNet-8");
    RidgeFile::load(assets.join("ridge.safetensors")).expect("shipped ridge model");
    let total: u64 = std::fs::read_dir(&assets)
        .expect("assets/")
        .filter_map(|e| e.ok()?.metadata().ok())
        .map(|m| m.len())
        .sum();
    assert!(
        total < 10_000_000,
        "assets/ holds {total} bytes, over 10 MB"
    );
}
