//! The networks' input normalisation (paper, sections 3.2.2 and 3.2.3: "the raw image is
//! first resized to 64×64"): the camera frame area-averaged to 64×64 RGB8
//! (`camera::network_input`), each byte divided by 255, so values lie in [0, 1].

use candle_core::{Device, Result, Tensor};
use rayon::prelude::*;

use crate::camera::{NETWORK_INPUT_PX, network_input};

use crate::observation::Frame;

/// Side of the networks' square input, pixels.
pub const INPUT_PX: usize = NETWORK_INPUT_PX as usize;

/// The input normalisation in words, written into every weights file's metadata.
pub const INPUT_NORMALISATION: &str = "RGB8 camera frame area-averaged to 64x64 \
(camera::network_input), channels R,G,B, each byte / 255 -> [0, 1]; tensors are N x 3 x 64 x 64";

/// `frame` as the network sees it: itself when already 64×64, else area-averaged to 64×64.
pub fn input_frame(frame: &Frame) -> Frame {
    if frame.width as usize == INPUT_PX && frame.height as usize == INPUT_PX {
        frame.clone()
    } else {
        network_input(frame)
    }
}

/// Writes the 64×64 RGB8 `image` into `out` channels first (3 planes of 64×64) in [0, 1].
/// `image` must be 64×64 (see `input_frame`), `out` must hold `3 × 64 × 64` values.
pub(crate) fn write_chw(image: &Frame, out: &mut [f32]) {
    let n = INPUT_PX * INPUT_PX;
    let (r, rest) = out.split_at_mut(n);
    let (g, b) = rest.split_at_mut(n);
    for (((px, r), g), b) in image.rgb.chunks_exact(3).zip(r).zip(g).zip(b) {
        *r = f32::from(px[0]) / 255.0;
        *g = f32::from(px[1]) / 255.0;
        *b = f32::from(px[2]) / 255.0;
    }
}

/// The network input for one frame: a `1 × 3 × 64 × 64` tensor in [0, 1] (see
/// `INPUT_NORMALISATION`); frames of another size are area-averaged to 64×64 first.
pub fn to_input(frame: &Frame) -> Result<Tensor> {
    to_batch(std::slice::from_ref(frame), &[0])
}

/// The network input for `frames[i]` for each `i` in `indices`: `N × 3 × 64 × 64`.
pub(crate) fn to_batch(frames: &[Frame], indices: &[usize]) -> Result<Tensor> {
    let len = 3 * INPUT_PX * INPUT_PX;
    let mut data = vec![0.0; indices.len() * len];
    data.par_chunks_mut(len)
        .zip(indices)
        .try_for_each(|(out, &i)| {
            let frame = frames
                .get(i)
                .ok_or_else(|| candle_core::Error::Msg(format!("no image {i} in the batch")))?;
            if frame.width as usize == INPUT_PX && frame.height as usize == INPUT_PX {
                write_chw(frame, out);
            } else {
                write_chw(&network_input(frame), out);
            }
            Ok::<(), candle_core::Error>(())
        })?;
    Tensor::from_vec(data, (indices.len(), 3, INPUT_PX, INPUT_PX), &Device::Cpu)
}

/// Writes the 64×64 RGB8 `image` into `out` channels last (HWC, the fast path's layout) in
/// [0, 1]. `out` must hold `64 × 64 × 3` values.
pub(crate) fn write_hwc(image: &Frame, out: &mut [f32]) {
    for (o, &v) in out.iter_mut().zip(&image.rgb) {
        *o = f32::from(v) / 255.0;
    }
}

/// A `N × 3 × 64 × 64` tensor of values in [0, 1] (e.g. a reconstruction) as RGB8 frames:
/// the reference the packed decoder is checked against.
#[cfg(test)]
pub(crate) fn to_frames(images: &Tensor) -> Result<Vec<Frame>> {
    let (n, c, h, w) = images.dims4()?;
    if c != 3 {
        candle_core::bail!("expected 3 channels, got {c}");
    }
    let data = images.flatten_all()?.to_vec1::<f32>()?;
    let plane = h * w;
    Ok((0..n)
        .map(|i| {
            let img = &data[i * 3 * plane..(i + 1) * 3 * plane];
            let mut rgb = Vec::with_capacity(3 * plane);
            for p in 0..plane {
                for ch in 0..3 {
                    rgb.push((img[ch * plane + p] * 255.0).round().clamp(0.0, 255.0) as u8);
                }
            }
            Frame {
                width: w as u32,
                height: h as u32,
                rgb,
            }
        })
        .collect())
}

/// Synthetic scenes for the networks' tests.
#[cfg(test)]
pub(crate) mod testing {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use crate::observation::Frame;

    /// A 64×64 image: a dim green-grey background with faint fixed speckle, and a bright red
    /// disc of radius 7 centred at (`cx`, `cy`) pixels.
    pub fn blob_image(cx: f32, cy: f32) -> Frame {
        let mut speckle = ChaCha8Rng::seed_from_u64(99);
        let mut rgb = Vec::with_capacity(64 * 64 * 3);
        for y in 0..64 {
            for x in 0..64 {
                let d2 = (x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - cy).powi(2);
                let n: i16 = speckle.random_range(-6..=6);
                let px = if d2 < 49.0 {
                    [230, 40, 30]
                } else {
                    [80 + n, 100 + n, 70 + n]
                };
                rgb.extend(px.map(|v| v.clamp(0, 255) as u8));
            }
        }
        Frame {
            width: 64,
            height: 64,
            rgb,
        }
    }

    /// `n` blob images at random places and the yaw rate steering away from the blob:
    /// −40 deg/s at the right edge's blob to +40 at the left's, linear in between.
    pub fn blob_dataset(n: usize, seed: u64) -> (Vec<Frame>, Vec<f32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let cx = rng.random_range(10.0..54.0);
                let cy = rng.random_range(16.0..48.0);
                (blob_image(cx, cy), -40.0 * (cx - 32.0) / 22.0)
            })
            .unzip()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_is_channels_first_in_unit_range() -> Result<()> {
        let mut rgb = vec![0u8; 320 * 240 * 3];
        for px in rgb.chunks_mut(3) {
            px.copy_from_slice(&[255, 0, 51]);
        }
        let t = to_input(&Frame {
            width: 320,
            height: 240,
            rgb,
        })?;
        assert_eq!(t.dims(), &[1, 3, 64, 64]);
        let v = t.flatten_all()?.to_vec1::<f32>()?;
        assert!((v[0] - 1.0).abs() < 1e-6);
        assert!(v[64 * 64].abs() < 1e-6);
        assert!((v[2 * 64 * 64] - 0.2).abs() < 1e-6);
        let back = to_frames(&t)?;
        assert_eq!(&back[0].rgb[..3], &[255, 0, 51]);
        Ok(())
    }
}
