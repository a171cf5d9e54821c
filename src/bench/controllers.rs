//! Processing time per frame of each shipped controller (resizing and, for ridge, the
//! features included), on one thread and on all; for the two networks also the network
//! alone on frames already 64×64 (as onnxruntime is timed) and stock candle's batch-1
//! forward pass; the two networks exported as ONNX and flown through tract, with the cost of
//! their occlusion maps; the features alone; and training throughput.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::cpu::Cpu;
use crate::features::FeatureExtractor;
use crate::nets::{
    BetaVae, EpochLoss, MlpHead, MlpHeadConfig, Model, OnnxError, OnnxModel, ResNet8,
    ResNet8Config, TrainConfig, TrainError, VaeConfig, input_frame, to_input, train_e2e,
    train_head, train_vae, write_onnx,
};
use crate::observation::{Frame, Observation, synthetic_frames};
use crate::policy::{Controller, ControllerError, ControllerKind, network_as_onnx};

/// Time per frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BenchStats {
    /// Mean, ms.
    pub mean_ms: f64,
    /// Standard deviation, ms.
    pub std_ms: f64,
}

/// Mean and standard deviation of `times_ms`.
fn stats(times_ms: &[f64]) -> BenchStats {
    let n = times_ms.len().max(1) as f64;
    let mean_ms = times_ms.iter().sum::<f64>() / n;
    let var = times_ms.iter().map(|t| (t - mean_ms).powi(2)).sum::<f64>() / n;
    BenchStats {
        mean_ms,
        std_ms: var.sqrt(),
    }
}

/// Times `calls` calls of `f(i)` (`i` counting on from the `warmup` untimed calls before
/// them), ms per call.
fn per_call<E>(
    warmup: usize,
    calls: usize,
    mut f: impl FnMut(usize) -> Result<(), E>,
) -> Result<BenchStats, E> {
    let mut times_ms = Vec::with_capacity(calls);
    for i in 0..warmup + calls {
        let start = Instant::now();
        f(i)?;
        if i >= warmup {
            times_ms.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(stats(&times_ms))
}

/// Times `iterations` commands of `controller` on `frames` in turn, after a few untimed
/// ones; runs on the calling thread (the controller's own thread setting applies).
fn bench_controller(
    controller: &mut dyn Controller,
    frames: &[Frame],
    iterations: usize,
) -> BenchStats {
    if frames.is_empty() {
        return stats(&[]);
    }
    let Ok(timed) = per_call(5, iterations, |i| {
        let obs = Observation {
            t_s: 0.1 * i as f32,
            frame: Some(&frames[i % frames.len()]),
        };
        std::hint::black_box(controller.command(&obs));
        Ok::<(), std::convert::Infallible>(())
    });
    timed
}

/// For comparison: the same two networks through stock candle at batch 1 (`forward` on a
/// `1 × 3 × 64 × 64` tensor), resizing included; candle picks its own threads.
/// Returns (ResNet-8, β-VAE encoder + MLP).
fn bench_candle_ms(iterations: usize) -> candle_core::Result<(BenchStats, BenchStats)> {
    let frames = synthetic_frames();
    let resnet = Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?;
    let vae = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
    let head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 0)?;
    let time = |f: &dyn Fn(&Frame) -> candle_core::Result<f32>| {
        per_call(5, iterations, |i| {
            std::hint::black_box(f(&frames[i % frames.len()])?);
            Ok::<(), candle_core::Error>(())
        })
    };
    let first = |t: candle_core::Tensor| -> candle_core::Result<f32> {
        t.flatten_all()?
            .to_vec1::<f32>()?
            .first()
            .copied()
            .ok_or_else(|| candle_core::Error::Msg("no output".to_string()))
    };
    let e2e = time(&|frame| first(resnet.net.forward(&to_input(frame)?)?))?;
    let vae_mlp = time(&|frame| {
        let (mu, _) = vae.net.encoder().forward(&to_input(frame)?)?;
        first(head.net.forward(&mu)?)
    })?;
    Ok((e2e, vae_mlp))
}

/// Training speed, images per second over the second of two epochs on synthetic images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrainingThroughput {
    /// The β-VAE (encoder and decoder).
    pub vae_images_per_s: f64,
    /// The ResNet-8.
    pub e2e_images_per_s: f64,
    /// The MLP head, on latents encoded before its epochs.
    pub head_images_per_s: f64,
}

/// The peer framework's training of the same β-VAE (`tools/vae_training_peer.py`: the
/// network, objective, optimiser and batch of `nets::vae`, in PyTorch).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeerTraining {
    /// The framework and its version, as the script reports them.
    pub framework: String,
    /// Threads it was given (rayon's, the same as rivernav's).
    pub threads: usize,
    /// Images per second over its timed epoch, after one untimed epoch.
    pub images_per_s: f64,
}

/// One round of the comparison: rivernav's β-VAE training and the peer's, one after the
/// other.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeerRound {
    /// rivernav's images per second (`TrainingThroughput::vae_images_per_s`).
    pub rivernav_images_per_s: f64,
    /// The peer's.
    pub peer_images_per_s: f64,
    /// Whether the peer ran first in this round.
    pub peer_first: bool,
}

/// rivernav's β-VAE training against the peer's in rounds, the order swapped every other
/// round, so that a shared host's drift falls on both alike.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeerComparison {
    /// The peer's framework and version, as its script reports them.
    pub framework: String,
    /// Threads each was given.
    pub threads: usize,
    /// The rounds in order.
    pub rounds: Vec<PeerRound>,
    /// The median over the rounds of rivernav's rate over the peer's.
    pub median_ratio: f64,
}

/// Why the peer's training could not be measured.
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    /// The script could not be written or its interpreter started.
    #[error("could not run the peer's training with {python}")]
    Start {
        /// The interpreter.
        python: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The script failed or printed no result.
    #[error("the peer's training with {python} failed: {tail}")]
    Failed {
        /// The interpreter.
        python: String,
        /// The last lines it printed.
        tail: String,
    },
}

const PEER_SCRIPT: &str = include_str!("../../tools/vae_training_peer.py");

/// Runs the peer script with `python` on `images` images, batch 64, rayon's threads.
pub fn bench_peer_training(python: &str, images: usize) -> Result<PeerTraining, PeerError> {
    let start_err = |source| PeerError::Start {
        python: python.to_string(),
        source,
    };
    let scratch = tempfile_dir();
    let script = scratch.join("vae_training_peer.py");
    std::fs::create_dir_all(&scratch)
        .and_then(|()| std::fs::write(&script, PEER_SCRIPT))
        .map_err(start_err)?;
    let out = std::process::Command::new(python)
        .arg(&script)
        .args(["--images", &images.to_string(), "--epochs", "1"])
        .args(["--threads", &rayon::current_num_threads().to_string()])
        .output()
        .map_err(start_err);
    let _ = std::fs::remove_dir_all(&scratch);
    let out = out?;
    let text = String::from_utf8_lossy(&out.stdout);
    let parsed = text
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok());
    match parsed {
        Some(peer) if out.status.success() => Ok(peer),
        _ => {
            let err = String::from_utf8_lossy(&out.stderr);
            let lines: Vec<&str> = err.lines().chain(text.lines()).collect();
            Err(PeerError::Failed {
                python: python.to_string(),
                tail: format!(
                    "{} ({})",
                    lines[lines.len().saturating_sub(5)..].join(" | "),
                    out.status
                ),
            })
        }
    }
}

/// `rounds` rounds (at least one) of rivernav's β-VAE training on `images` synthetic
/// images beside the peer's (`bench_peer_training` with `python`), rivernav first in the
/// first round and the order swapped in each next.
pub fn compare_with_peer(
    python: &str,
    images: usize,
    rounds: usize,
) -> Result<PeerComparison, ControllersBenchError> {
    let frames = training_frames(images);
    let ours = || crate::threads::on_every_core(|| trained_vae(&frames, 64).map(|(_, rate)| rate));
    let (mut framework, mut threads) = (String::new(), 0);
    let mut done = Vec::new();
    for round in 0..rounds.max(1) {
        let peer_first = round % 2 == 1;
        let (rivernav, peer) = if peer_first {
            let peer = bench_peer_training(python, images)?;
            (ours()?, peer)
        } else {
            let rivernav = ours()?;
            (rivernav, bench_peer_training(python, images)?)
        };
        (framework, threads) = (peer.framework, peer.threads);
        done.push(PeerRound {
            rivernav_images_per_s: rivernav,
            peer_images_per_s: peer.images_per_s,
            peer_first,
        });
    }
    let median_ratio = super::median(
        done.iter()
            .map(|r| r.rivernav_images_per_s / r.peer_images_per_s)
            .collect(),
    );
    Ok(PeerComparison {
        framework,
        threads,
        rounds: done,
        median_ratio,
    })
}

/// `images` training images: the synthetic frames at the networks' input size, in turn.
fn training_frames(images: usize) -> Vec<Frame> {
    synthetic_frames()
        .iter()
        .map(input_frame)
        .cycle()
        .take(images)
        .collect()
}

/// The epochs every network trains in the bench: two, the second timed.
fn bench_config(batch_size: usize) -> TrainConfig {
    TrainConfig {
        epochs: 2,
        batch_size,
        holdout_fraction: 0.0,
        ..TrainConfig::default()
    }
}

/// Images per second over the timed (last) epoch of `losses`, `images` an epoch.
fn rate(images: usize, losses: &[EpochLoss]) -> f64 {
    let seconds = losses.last().map_or(f64::NAN, |l| l.seconds);
    images as f64 / seconds
}

/// A fresh β-VAE trained on `frames` as the bench trains it, and its images per second.
fn trained_vae(frames: &[Frame], batch_size: usize) -> Result<(Model<BetaVae>, f64), TrainError> {
    let mut vae = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
    let cfg = bench_config(batch_size);
    let losses = train_vae(&mut vae, frames, &cfg, &mut |_| {}, &mut |_, _, _| Ok(()))?;
    Ok((vae, rate(frames.len(), &losses)))
}

/// Trains each network for two epochs of `images` synthetic images in minibatches of
/// `batch_size` and reports images per second over the second, as the peer script times
/// its epoch after an untimed one. It runs on a rayon pool of its own, as DAgger's
/// retraining does (`threads::on_every_core`), so that the training's serial steps do not
/// share the cores with rayon's workers.
pub fn bench_training(images: usize, batch_size: usize) -> Result<TrainingThroughput, TrainError> {
    crate::threads::on_every_core(|| train_each(images, batch_size))
}

/// `bench_training` on the current rayon pool.
fn train_each(images: usize, batch_size: usize) -> Result<TrainingThroughput, TrainError> {
    let frames = training_frames(images);
    let yaw: Vec<f32> = (0..images).map(|i| (i % 17) as f32 * 5.0 - 40.0).collect();
    let cfg = bench_config(batch_size);
    let (vae, vae_images_per_s) = trained_vae(&frames, batch_size)?;
    let mut resnet = Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?;
    let e2e_images_per_s = rate(
        images,
        &train_e2e(&mut resnet, &frames, &yaw, &cfg, &mut |_| {})?,
    );
    let mut head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 0)?;
    let head_images_per_s = rate(
        images,
        &train_head(&mut head, &vae, &frames, &yaw, &cfg, &mut |_| {})?,
    );
    Ok(TrainingThroughput {
        vae_images_per_s,
        e2e_images_per_s,
        head_images_per_s,
    })
}

/// The features alone: `frames` frames of `synthetic_frames` in turn (after one untimed
/// frame) with `threads` (1: the calling thread, 0: all cores).
fn bench_features_ms(frames: usize, threads: usize) -> BenchStats {
    let sequence = synthetic_frames();
    let mut extractor = FeatureExtractor::default();
    extractor.set_threads(threads);
    let Ok(timed) = per_call(1, frames, |i| {
        std::hint::black_box(extractor.extract(&sequence[i % sequence.len()]));
        Ok::<(), std::convert::Infallible>(())
    });
    timed
}

/// A scratch folder of this process's own.
fn tempfile_dir() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("rivernav-bench-{}", std::process::id()))
}

/// One controller on one thread setting.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerBench {
    /// The controller.
    pub controller: String,
    /// `one` thread or `all`.
    pub threads: String,
    /// Frame to command, 320×240 frames.
    pub frame: BenchStats,
    /// The network alone, on frames already 64×64 (networks only).
    pub network: Option<BenchStats>,
}

/// What `bench controllers` measured.
#[derive(Debug, Clone, Serialize)]
pub struct ControllersBench {
    /// Each shipped controller, one thread and all.
    pub controllers: Vec<ControllerBench>,
    /// The hand-made features alone, one thread and all.
    pub features: [BenchStats; 2],
    /// Stock candle's batch-1 forward pass (ResNet-8, β-VAE encoder + MLP), fresh weights.
    pub candle: [BenchStats; 2],
    /// The occlusion-sensitivity map of the exported ResNet-8 and VAE flown as ONNX: one
    /// `explain` (48 covered inputs, spread over the cores), 320×240 frames.
    pub occlusion: [BenchStats; 2],
    /// What ran the exported ResNet-8 and VAE (`OnnxRuntime`, in words).
    pub onnx_runtime: [String; 2],
    /// Training throughput (none when skipped).
    pub training: Option<TrainingThroughput>,
    /// The peer framework's β-VAE training on as many images, in rounds beside rivernav's
    /// (none unless asked for).
    pub peer: Option<PeerComparison>,
    /// The CPU.
    pub cpu: Cpu,
}

/// Why `bench controllers` failed.
#[derive(Debug, thiserror::Error)]
pub enum ControllersBenchError {
    /// A shipped controller could not be loaded.
    #[error(transparent)]
    Controller(Box<ControllerError>),
    /// An exported network could not be written.
    #[error(transparent)]
    Onnx(#[from] OnnxError),
    /// Training failed.
    #[error(transparent)]
    Train(#[from] TrainError),
    /// The peer's training could not be measured.
    #[error(transparent)]
    Peer(#[from] PeerError),
    /// candle failed.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}

impl From<ControllerError> for ControllersBenchError {
    fn from(e: ControllerError) -> Self {
        Self::Controller(Box::new(e))
    }
}

/// Times each shipped controller `iterations` times per thread setting on synthetic
/// frames, and training on `train_images` images (0: skip), also against the peer framework
/// in `peer_rounds` rounds when `peer_python` names its interpreter.
pub fn bench_controllers(
    iterations: usize,
    train_images: usize,
    (peer_python, peer_rounds): (Option<&str>, usize),
) -> Result<ControllersBench, ControllersBenchError> {
    let frames = synthetic_frames();
    let small: Vec<Frame> = frames.iter().map(input_frame).collect();
    let mut controllers = Vec::new();
    for (threads, label) in [(1, "one"), (0, "all")] {
        for kind in ControllerKind::LEARNED {
            let mut c = kind.load(None)?.controller;
            c.set_threads(threads);
            let frame = bench_controller(c.as_mut(), &frames, iterations);
            let network = kind
                .info()
                .views
                .network_input
                .then(|| bench_controller(c.as_mut(), &small, iterations));
            controllers.push(ControllerBench {
                controller: kind.name().to_string(),
                threads: label.to_string(),
                frame,
                network,
            });
        }
    }
    // The two networks exported and flown as ONNX models, on one thread.
    let scratch = tempfile_dir();
    let mut occlusion = Vec::new();
    let mut onnx_runtime = Vec::new();
    for kind in [ControllerKind::E2e, ControllerKind::Vae] {
        let path = scratch.join(format!("{}.onnx", kind.name()));
        write_onnx(&network_as_onnx(kind, None)?, &path)?;
        onnx_runtime.push(OnnxModel::load(&path)?.runtime.to_string());
        let mut c = ControllerKind::Onnx.load(Some(&path))?.controller;
        let frame = bench_controller(c.as_mut(), &frames, iterations);
        let network = Some(bench_controller(c.as_mut(), &small, iterations));
        controllers.push(ControllerBench {
            controller: format!("onnx:{}", kind.name()),
            threads: "one".to_string(),
            frame,
            network,
        });
        let Ok(explained) = per_call(2, iterations.div_ceil(10), |i| {
            c.command(&Observation {
                t_s: 0.0,
                frame: Some(&frames[i % frames.len()]),
            });
            std::hint::black_box(c.explain());
            Ok::<(), std::convert::Infallible>(())
        });
        // The command is timed with it; its own mean is taken off.
        occlusion.push(BenchStats {
            mean_ms: explained.mean_ms - frame.mean_ms,
            std_ms: explained.std_ms,
        });
    }
    let _ = std::fs::remove_dir_all(&scratch);
    let (e2e, vae) = bench_candle_ms(iterations)?;
    Ok(ControllersBench {
        occlusion: [occlusion[0], occlusion[1]],
        onnx_runtime: [onnx_runtime[0].clone(), onnx_runtime[1].clone()],
        controllers,
        features: [
            bench_features_ms(iterations, 1),
            bench_features_ms(iterations, 0),
        ],
        candle: [e2e, vae],
        training: (train_images > 0)
            .then(|| bench_training(train_images, 64))
            .transpose()?,
        peer: peer_python
            .filter(|_| train_images > 0)
            .map(|python| compare_with_peer(python, train_images, peer_rounds))
            .transpose()?,
        cpu: Cpu::here(),
    })
}
