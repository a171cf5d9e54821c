//! How alike two maps look (the paper's section 4.2): camera frames from the same share of
//! each river's length, compared by RMSE and SSIM (`image-compare`) and by the Hamming
//! distance of their 64-bit DCT perceptual hashes (pHash: the 8×8 lowest frequencies of a
//! 32×32 grey image against their median).

use image::RgbImage;
use image_compare::Algorithm;
use serde::{Deserialize, Serialize};

use crate::camera::{Camera, CameraError, downsample};

use crate::episode::spawn_state;
use crate::flight::FlightParams;
use crate::observation::Frame;
use crate::world::World;

/// Two frames compared.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameSimilarity {
    /// Where along each river, as a share of its length.
    pub at: f32,
    /// Root-mean-square difference of the RGB values, 0–1 of full scale.
    pub rmse: f64,
    /// Mean structural similarity over 8×8 windows, −1–1 (1: identical).
    pub ssim: f64,
    /// Bits that differ between the 64-bit perceptual hashes (0: alike, ~32: unrelated).
    pub phash_bits: u32,
}

/// Compares frames of `a` and `b` taken at each share of their rivers' lengths in `at`,
/// from the corridor's middle at the flight height, facing downstream.
pub fn compare_maps(
    camera: &mut Camera,
    a: &World,
    b: &World,
    at: &[f32],
    flight: &FlightParams,
) -> Result<Vec<FrameSimilarity>, CameraError> {
    at.iter()
        .map(|&share| {
            let fa = camera.render(a, &spawn_state(a, share * a.river.length_m, flight))?;
            let fb = camera.render(b, &spawn_state(b, share * b.river.length_m, flight))?;
            let (ia, ib) = (rgb(&fa), rgb(&fb));
            let score = |alg| {
                image_compare::rgb_similarity_structure(&alg, &ia, &ib)
                    .map_or(f64::NAN, |s| s.score)
            };
            let phash_bits = (phash(&fa) ^ phash(&fb)).count_ones();
            Ok(FrameSimilarity {
                at: share,
                rmse: 1.0 - score(Algorithm::RootMeanSquared),
                ssim: score(Algorithm::MSSIMSimple),
                phash_bits,
            })
        })
        .collect()
}

fn rgb(f: &Frame) -> RgbImage {
    RgbImage::from_raw(f.width, f.height, f.rgb.clone())
        .expect("a frame holds width × height × 3 bytes")
}

/// The 64-bit DCT perceptual hash of a frame.
pub fn phash(f: &Frame) -> u64 {
    const N: usize = 32;
    let small = downsample(f, N as u32, N as u32);
    let grey: Vec<f64> = small
        .rgb
        .chunks_exact(3)
        .map(|p| 0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]))
        .collect();
    let basis = |k: usize, x: usize| {
        (std::f64::consts::PI * (2 * x + 1) as f64 * k as f64 / (2 * N) as f64).cos()
    };
    let mut low = [0.0_f64; 64];
    for v in 0..8 {
        for u in 0..8 {
            let mut sum = 0.0;
            for y in 0..N {
                let by = basis(v, y);
                for x in 0..N {
                    sum += grey[y * N + x] * basis(u, x) * by;
                }
            }
            low[v * 8 + u] = sum;
        }
    }
    // The median of the 63 coefficients after the mean (DC) term.
    let mut ac: Vec<f64> = low[1..].to_vec();
    ac.sort_by(f64::total_cmp);
    let median = ac[ac.len() / 2];
    low.iter()
        .enumerate()
        .fold(0, |h, (i, &c)| if c > median { h | 1 << i } else { h })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(flip: bool) -> Frame {
        let (w, h) = (64u32, 48u32);
        let rgb = (0..w * h)
            .flat_map(|i| {
                let x = (i % w) as f32 / w as f32;
                let v = (if flip { 1.0 - x } else { x } * 255.0) as u8;
                [v, v, v]
            })
            .collect();
        Frame {
            width: w,
            height: h,
            rgb,
        }
    }

    #[test]
    fn phash_is_stable_and_tells_images_apart() {
        let (a, b) = (gradient(false), gradient(true));
        assert_eq!(phash(&a), phash(&a.clone()));
        assert!((phash(&a) ^ phash(&b)).count_ones() > 16);
    }
}
