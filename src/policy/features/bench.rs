//! Timing of the feature extraction alone, for `rivernav bench controllers`.

use std::time::Instant;

use super::extractor::FeatureExtractor;
use crate::policy::{BenchStats, synthetic_frames};

/// Extracts the features of `frames` frames of `synthetic_frames` in turn (after one
/// untimed frame) with `threads` (1: the calling thread, 0: all cores; see
/// `FeatureExtractor::set_threads`), and returns the time per frame.
pub fn bench_frame_ms(frames: usize, threads: usize) -> BenchStats {
    let sequence = synthetic_frames();
    let mut extractor = FeatureExtractor::default();
    extractor.set_threads(threads);
    extractor.extract(&sequence[0]);
    let times_ms: Vec<f64> = (0..frames)
        .map(|i| {
            let start = Instant::now();
            std::hint::black_box(extractor.extract(&sequence[(i + 1) % sequence.len()]));
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    let n = times_ms.len().max(1) as f64;
    let mean_ms = times_ms.iter().sum::<f64>() / n;
    let var = times_ms.iter().map(|t| (t - mean_ms).powi(2)).sum::<f64>() / n;
    BenchStats {
        mean_ms,
        std_ms: var.sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Prints the time per frame; run in release with `--ignored --nocapture`.
    #[test]
    #[ignore = "timing: run in release"]
    fn print_frame_time() {
        for (threads, label) in [(1, "one thread"), (0, "all threads")] {
            let t = bench_frame_ms(500, threads);
            println!(
                "features, {label}: {:.3} ± {:.3} ms per frame",
                t.mean_ms, t.std_ms
            );
        }
    }
}
