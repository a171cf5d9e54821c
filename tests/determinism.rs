//! Determinism: the same seed gives the same flight bit for bit whatever the thread counts
//! (rayon's and lavapipe's), and known flights keep their trajectory hashes (test vectors).
//!
//! A pilot flying alone uses neither the camera nor a network, so its hash is the same on
//! every x86-64 machine. A network controller's hash depends on the matrix kernels gemm
//! picks at run time (AVX-512 or AVX2 sum in different orders) and on the Mesa version
//! that renders its frames; its vector is checked where both match the machine it was
//! taken on, and docs/performance.md bounds the difference elsewhere.

use std::process::Command;

/// `rivernav fly --json` with `args` and the thread counts; returns the trajectory hash.
fn trajectory(args: &[&str], threads: Option<usize>) -> String {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rivernav"));
    cmd.arg("fly").args(args).arg("--json");
    if let Some(t) = threads {
        cmd.env("RAYON_NUM_THREADS", t.to_string())
            .env("LP_NUM_THREADS", t.to_string());
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    summary["trajectory_sha256"].as_str().unwrap().to_string()
}

/// The expert flying map5 alone, seed 3 (1,247 steps).
const EXPERT_MAP5_SEED3: &str = "15d6935283cbf1c2c2ff50b64690adc04f17ffc089566723bfb425bd0b7277ec";
/// vae flying map5, seed 3 (1,273 steps), on AVX-512 with Mesa 25.0.7's lavapipe.
const VAE_MAP5_SEED3_AVX512_MESA25: &str =
    "c177608b513538ca044e97fd0cf9989793e9aae1f10382a8f20e1d1dac42c013";

#[test]
fn a_flight_is_the_same_on_one_two_and_four_threads() {
    let args = [
        "--map",
        "hard:seed=5:len=100",
        "--controller",
        "vae",
        "--seed",
        "3",
    ];
    let one = trajectory(&args, Some(1));
    for t in [2, 4] {
        assert_eq!(trajectory(&args, Some(t)), one, "{t} threads");
    }
}

#[test]
fn known_flights_keep_their_trajectory_hashes() {
    let expert = ["--map", "map5", "--pilot", "expert", "--seed", "3"];
    assert_eq!(trajectory(&expert, None), EXPERT_MAP5_SEED3);
    let vae = trajectory(
        &["--map", "map5", "--controller", "vae", "--seed", "3"],
        None,
    );
    let avx512 = std::arch::is_x86_feature_detected!("avx512f");
    let mesa = Command::new("sh")
        .args([
            "-c",
            "dpkg-query -W -f '${Version}' mesa-vulkan-drivers 2>/dev/null",
        ])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    if avx512 && mesa.starts_with("25.0.7") {
        assert_eq!(vae, VAE_MAP5_SEED3_AVX512_MESA25);
    } else {
        eprintln!(
            "vae's vector was taken with AVX-512 and Mesa 25.0.7; here avx512f={avx512}, Mesa '{mesa}': hash {vae}"
        );
    }
}
