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
    trajectory_of(Command::new(env!("CARGO_BIN_EXE_rivernav")), args, threads)
}

/// The trajectory hash of `rivernav fly --json` with `args`, run by `cmd`.
fn trajectory_of(mut cmd: Command, args: &[&str], threads: Option<usize>) -> String {
    cmd.arg("fly").args(args).arg("--json");
    if let Some(t) = threads {
        on_threads(&mut cmd, t);
    }
    let summary: serde_json::Value = serde_json::from_slice(&succeed(&mut cmd)).unwrap();
    summary["trajectory_sha256"].as_str().unwrap().to_string()
}

/// Sets `cmd`'s rayon and lavapipe thread counts to `threads`.
fn on_threads(cmd: &mut Command, threads: usize) -> &mut Command {
    cmd.env("RAYON_NUM_THREADS", threads.to_string())
        .env("LP_NUM_THREADS", threads.to_string())
}

/// Runs `cmd`, which must succeed; its standard output.
fn succeed(cmd: &mut Command) -> Vec<u8> {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// The expert flying map5 alone, seed 3 (1,247 steps).
const EXPERT_MAP5_SEED3: &str = "15d6935283cbf1c2c2ff50b64690adc04f17ffc089566723bfb425bd0b7277ec";
/// vae flying map5, seed 3 (252 steps, to its failure at 50 m), on AVX-512 with Mesa
/// 25.0.7's lavapipe.
const VAE_MAP5_SEED3_AVX512_MESA25: &str =
    "07c0ded617bb445ac95c02f2379b9f491329c38031922e0737836e0bfbbb1c51";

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

/// QEMU's user-mode emulator, whose `max` CPU has AVX2 and FMA but no AVX-512 (`.ci/run`
/// installs it).
const QEMU: &str = "qemu-x86_64";

/// The weights a short DAgger run (the pilot's demonstrations and the first training)
/// writes for `controller` with `threads` rayon and lavapipe threads.
fn dagger_weights(controller: &str, threads: usize) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rivernav"));
    cmd.args(["dagger", "--controller", controller, "--pilot", "1"])
        .args(["--iterations", "0", "--maps", "map5", "--steps", "80"])
        .arg("--out")
        .arg(dir.path());
    succeed(on_threads(&mut cmd, threads));
    let file = format!("{controller}.safetensors");
    std::fs::read(dir.path().join("weights/iter-0").join(file)).unwrap()
}

// A retraining takes every core (`threads::on_every_core`) although DAgger flies on one.
#[test]
fn a_dagger_training_gives_the_same_weights_on_one_and_four_threads() {
    for controller in ["e2e", "ridge"] {
        let one = dagger_weights(controller, 1);
        assert!(dagger_weights(controller, 4) == one, "{controller}");
    }
}

#[test]
fn the_pilots_hash_holds_on_a_cpu_without_avx512() {
    let probe = Command::new(QEMU).arg("--version").output();
    assert!(
        probe.is_ok_and(|o| o.status.success()),
        "{QEMU} is needed to run rivernav on a CPU without AVX-512: apt-get install qemu-user"
    );
    let mut cmd = Command::new(QEMU);
    cmd.args(["-cpu", "max", env!("CARGO_BIN_EXE_rivernav")]);
    let expert = ["--map", "map5", "--pilot", "expert", "--seed", "3"];
    assert_eq!(trajectory_of(cmd, &expert, None), EXPERT_MAP5_SEED3);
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

/// The shipped e2e and vae controllers' commands on 12 fixed frames (a seeded pattern over
/// a sky-to-water gradient), deg/s, and whether this CPU has AVX-512.
fn network_commands() -> (bool, Vec<f32>) {
    use rivernav::observation::{Frame, Observation};
    use rivernav::policy::ControllerKind;
    let mut commands = Vec::new();
    for kind in [ControllerKind::E2e, ControllerKind::Vae] {
        let mut controller = kind.load(None).unwrap().controller;
        for i in 0..12u32 {
            let rgb = (0..320 * 240 * 3u32)
                .map(|p| {
                    let (x, y) = (p / 3 % 320, p / 3 / 320);
                    (y / 2 + (x * 7 + y * 13 + i * 31 + p % 3 * 57) % 61) as u8
                })
                .collect();
            let frame = Frame {
                width: 320,
                height: 240,
                rgb,
            };
            let obs = Observation {
                t_s: i as f32 * 0.1,
                frame: Some(&frame),
            };
            commands.push(controller.command(&obs));
        }
    }
    (std::arch::is_x86_feature_detected!("avx512f"), commands)
}

/// Prints `network_commands` for `network_commands_agree_with_and_without_avx512`, which
/// runs this test binary under QEMU.
#[test]
#[ignore = "run under QEMU by network_commands_agree_with_and_without_avx512"]
fn print_network_commands() {
    println!(
        "COMMANDS {}",
        serde_json::to_string(&network_commands()).unwrap()
    );
}

/// The networks' commands differ between gemm's AVX-512 and AVX2 kernels only in their last
/// bits: the bound the docs state.
const KERNEL_BOUND_DPS: f32 = 1e-4;

#[test]
fn network_commands_agree_with_and_without_avx512() {
    let (_, native) = network_commands();
    let out = Command::new(QEMU)
        .args(["-cpu", "max"])
        .arg(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "print_network_commands",
            "--ignored",
            "--nocapture",
        ])
        .output()
        .expect("qemu-x86_64 (apt-get install qemu-user)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("COMMANDS "))
        .unwrap_or_else(|| panic!("{stdout}\n{}", String::from_utf8_lossy(&out.stderr)));
    let (avx512, emulated): (bool, Vec<f32>) = serde_json::from_str(line).unwrap();
    assert!(!avx512, "QEMU's CPU was to lack AVX-512");
    let worst = native
        .iter()
        .zip(&emulated)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    eprintln!("largest difference without AVX-512: {worst:e} deg/s");
    assert_eq!(native.len(), emulated.len());
    assert!(worst <= KERNEL_BOUND_DPS, "{native:?}\n{emulated:?}");
}
