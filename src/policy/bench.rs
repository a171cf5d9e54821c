//! Timing of the network controllers at batch 1 (for `rivernav bench controllers`): the
//! time from camera frame to command, resizing to 64×64 included, mean ± standard deviation.

use std::time::Instant;

use super::e2e_controller::E2eController;
use super::mlp_head::{MlpHead, MlpHeadConfig};
use super::net_input;
use super::resnet8::{ResNet8, ResNet8Config};
use super::train::{TrainConfig, TrainError, train_e2e, train_head, train_vae};
use super::vae::{BetaVae, VaeConfig};
use super::vae_controller::VaeController;
use super::weights::Model;
use super::{Controller, Observation};
use crate::camera::Frame;

/// Time per frame.
#[derive(Debug, Clone, Copy, PartialEq)]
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

/// Times `iterations` commands of `controller` on `frames` in turn, after a few untimed
/// ones; runs on the calling thread (the controller's own thread setting applies).
pub fn bench_controller(
    controller: &mut dyn Controller,
    frames: &[Frame],
    iterations: usize,
) -> BenchStats {
    if frames.is_empty() {
        return stats(&[]);
    }
    let observe = |i: usize| Observation {
        t_s: 0.1 * i as f32,
        frame: Some(&frames[i % frames.len()]),
    };
    for i in 0..5 {
        std::hint::black_box(controller.command(&observe(i)));
    }
    let times_ms: Vec<f64> = (0..iterations)
        .map(|i| {
            let start = Instant::now();
            std::hint::black_box(controller.command(&observe(i)));
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    stats(&times_ms)
}

/// Eight 320×240 frames of a bright blob drifting over a graded, striped background.
pub fn synthetic_frames() -> Vec<Frame> {
    (0..8)
        .map(|i| {
            let (w, h) = (320u32, 240u32);
            let (cx, cy) = (60.0 + 25.0 * i as f32, 120.0);
            let mut rgb = Vec::with_capacity((w * h * 3) as usize);
            for y in 0..h {
                for x in 0..w {
                    let d2 = (x as f32 - cx).powi(2) + (y as f32 - cy).powi(2);
                    let blob = 200.0 * (-d2 / 800.0).exp();
                    let stripe = 30.0 * ((x + 2 * y) as f32 * 0.2).sin();
                    let v = |base: f32| (base + blob + stripe).clamp(0.0, 255.0) as u8;
                    rgb.extend([v(40.0 + 0.3 * y as f32), v(90.0), v(60.0 + 0.2 * x as f32)]);
                }
            }
            Frame {
                width: w,
                height: h,
                rgb,
            }
        })
        .collect()
}

/// The ResNet-8 controller (fresh seeded weights; the time does not depend on them) on
/// `synthetic_frames`, with `threads` (1: one thread, 0: all cores).
pub fn bench_e2e_ms(iterations: usize, threads: usize) -> candle_core::Result<BenchStats> {
    let mut controller = E2eController::new(Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?)?;
    controller.set_threads(threads);
    Ok(bench_controller(
        &mut controller,
        &synthetic_frames(),
        iterations,
    ))
}

/// The β-VAE encoder + MLP controller (fresh seeded weights) on `synthetic_frames`, with
/// `threads` (1: one thread, 0: all cores).
pub fn bench_vae_ms(iterations: usize, threads: usize) -> candle_core::Result<BenchStats> {
    let vae = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
    let head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 0)?;
    let mut controller = VaeController::new(vae, head)?;
    controller.set_threads(threads);
    Ok(bench_controller(
        &mut controller,
        &synthetic_frames(),
        iterations,
    ))
}

/// For comparison: the same two networks through stock candle at batch 1 (`forward` on a
/// `1 × 3 × 64 × 64` tensor), resizing included; candle picks its own threads.
/// Returns (ResNet-8, β-VAE encoder + MLP).
pub fn bench_candle_ms(iterations: usize) -> candle_core::Result<(BenchStats, BenchStats)> {
    let frames = synthetic_frames();
    let resnet = Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?;
    let vae = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
    let head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 0)?;
    let time = |f: &dyn Fn(&Frame) -> candle_core::Result<f32>| {
        let mut times_ms = Vec::with_capacity(iterations);
        for i in 0..iterations + 5 {
            let start = Instant::now();
            std::hint::black_box(f(&frames[i % frames.len()])?);
            if i >= 5 {
                times_ms.push(start.elapsed().as_secs_f64() * 1e3);
            }
        }
        candle_core::Result::Ok(stats(&times_ms))
    };
    let e2e = time(&|frame| {
        resnet
            .net
            .forward(&net_input::to_input(frame)?)?
            .flatten_all()?
            .to_vec1::<f32>()?
            .first()
            .copied()
            .ok_or_else(|| candle_core::Error::Msg("no output".to_string()))
    })?;
    let vae_mlp = time(&|frame| {
        let (mu, _) = vae.net.encoder().forward(&net_input::to_input(frame)?)?;
        head.net
            .forward(&mu)?
            .flatten_all()?
            .to_vec1::<f32>()?
            .first()
            .copied()
            .ok_or_else(|| candle_core::Error::Msg("no output".to_string()))
    })?;
    Ok((e2e, vae_mlp))
}

/// Training speed, images per second, each network trained one epoch on synthetic images.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainingThroughput {
    /// The β-VAE (encoder and decoder).
    pub vae_images_per_s: f64,
    /// The ResNet-8.
    pub e2e_images_per_s: f64,
    /// The MLP head, latents computed once included.
    pub head_images_per_s: f64,
}

/// Trains each network for one epoch of `images` synthetic images in minibatches of
/// `batch_size` (candle's threads) and reports images per second.
pub fn bench_training(images: usize, batch_size: usize) -> Result<TrainingThroughput, TrainError> {
    let frames: Vec<Frame> = synthetic_frames()
        .iter()
        .map(net_input::input_frame)
        .cycle()
        .take(images)
        .collect();
    let yaw: Vec<f32> = (0..images).map(|i| (i % 17) as f32 * 5.0 - 40.0).collect();
    let cfg = TrainConfig {
        epochs: 1,
        batch_size,
        holdout_fraction: 0.0,
        ..TrainConfig::default()
    };
    let rate = |start: Instant| images as f64 / start.elapsed().as_secs_f64();
    let mut vae = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
    let start = Instant::now();
    train_vae(&mut vae, &frames, &cfg, &mut |_| {})?;
    let vae_images_per_s = rate(start);
    let mut resnet = Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?;
    let start = Instant::now();
    train_e2e(&mut resnet, &frames, &yaw, &cfg, &mut |_| {})?;
    let e2e_images_per_s = rate(start);
    let mut head = Model::<MlpHead>::new(&MlpHeadConfig::paper(), 0)?;
    let start = Instant::now();
    train_head(&mut head, &vae, &frames, &yaw, &cfg, &mut |_| {})?;
    Ok(TrainingThroughput {
        vae_images_per_s,
        e2e_images_per_s,
        head_images_per_s: rate(start),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[ignore = "timing: run in release"]
    fn print_batch1_times() -> candle_core::Result<()> {
        for threads in [1, 0] {
            let e2e = bench_e2e_ms(500, threads)?;
            let vae = bench_vae_ms(500, threads)?;
            println!(
                "threads {threads}: e2e {:.3} ± {:.3} ms, vae {:.3} ± {:.3} ms",
                e2e.mean_ms, e2e.std_ms, vae.mean_ms, vae.std_ms
            );
        }
        let (e2e, vae) = bench_candle_ms(200)?;
        println!(
            "stock candle: e2e {:.3} ± {:.3} ms, vae {:.3} ± {:.3} ms",
            e2e.mean_ms, e2e.std_ms, vae.mean_ms, vae.std_ms
        );
        // Where the time goes, one thread: minimum and median of 400 runs, ms.
        let min_med = |f: &mut dyn FnMut()| {
            let mut t: Vec<f64> = (0..420)
                .map(|_| {
                    let start = Instant::now();
                    f();
                    start.elapsed().as_secs_f64() * 1e3
                })
                .skip(20)
                .collect();
            t.sort_by(f64::total_cmp);
            (t[0], t[t.len() / 2])
        };
        let frames = synthetic_frames();
        let small = net_input::input_frame(&frames[0]);
        let resize = min_med(&mut || {
            std::hint::black_box(net_input::input_frame(&frames[1]));
        });
        let mut resnet = Model::<ResNet8>::new(&ResNet8Config::dronet(), 0)?
            .net
            .pack()?;
        let resnet = min_med(&mut || {
            std::hint::black_box(resnet.forward(&small));
        });
        let vae = Model::<BetaVae>::new(&VaeConfig::paper(), 0)?;
        let mut encoder = vae.net.encoder().pack()?;
        let encoder = min_med(&mut || {
            std::hint::black_box(encoder.mu(&small));
        });
        println!("min, median ms: resize {resize:?}, resnet8 {resnet:?}, encoder {encoder:?}");
        Ok(())
    }

    #[test]
    #[ignore = "timing: run in release"]
    fn print_training_throughput() -> Result<(), TrainError> {
        let t = bench_training(256, 64)?;
        println!("training at batch 64: {t:?}");
        Ok(())
    }
}
