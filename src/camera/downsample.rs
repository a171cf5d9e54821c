//! Area-averaged downsampling, and the controllers' 64×64 input.

use crate::observation::Frame;

/// Side of the networks' square input image, pixels.
pub const NETWORK_INPUT_PX: u32 = 64;

/// The network input: `frame` area-averaged to 64×64 (the aspect ratio is not kept).
pub fn network_input(frame: &Frame) -> Frame {
    downsample(frame, NETWORK_INPUT_PX, NETWORK_INPUT_PX)
}

/// `frame` resized to `width × height` by area averaging: each output pixel is the mean of the
/// source area it covers, partial source pixels weighted by their covered fraction. Meant for
/// shrinking; a size of 0 gives an empty frame.
pub fn downsample(frame: &Frame, width: u32, height: u32) -> Frame {
    if width == 0 || height == 0 || frame.width == 0 || frame.height == 0 {
        return Frame {
            width,
            height,
            rgb: vec![0; (width * height * 3) as usize],
        };
    }
    if (frame.width, frame.height) == (width, height) {
        return frame.clone();
    }
    let cols = weights(frame.width, width);
    let rows = weights(frame.height, height);
    let (src_w, out_w) = (frame.width as usize * 3, width as usize * 3);
    // Horizontal pass into floats, then vertical pass, each weighted sum taken over the taps
    // in order (the vertical one a whole row at a time, which vectorises).
    let mut wide = vec![0.0f32; frame.height as usize * out_w];
    let mut row_f = vec![0.0f32; src_w];
    for (src, out) in frame
        .rgb
        .chunks_exact(src_w)
        .zip(wide.chunks_exact_mut(out_w))
    {
        row_f
            .iter_mut()
            .zip(src)
            .for_each(|(f, &v)| *f = f32::from(v));
        for (o, taps) in out.chunks_exact_mut(3).zip(&cols) {
            let mut acc = [0.0f32; 3];
            for &(sx, w) in taps {
                let p = &row_f[sx * 3..sx * 3 + 3];
                for c in 0..3 {
                    acc[c] += w * p[c];
                }
            }
            o.copy_from_slice(&acc);
        }
    }
    let mut rgb = vec![0u8; height as usize * out_w];
    let mut acc = vec![0.0f32; out_w];
    for (out, taps) in rgb.chunks_exact_mut(out_w).zip(&rows) {
        acc.fill(0.0);
        for &(sy, w) in taps {
            let src = &wide[sy * out_w..][..out_w];
            acc.iter_mut().zip(src).for_each(|(a, &v)| *a += w * v);
        }
        out.iter_mut()
            .zip(&acc)
            .for_each(|(o, a)| *o = a.round().clamp(0.0, 255.0) as u8);
    }
    Frame { width, height, rgb }
}

/// For each output index, the source indices it covers and their weights (summing to 1).
fn weights(src: u32, dst: u32) -> Vec<Vec<(usize, f32)>> {
    let scale = src as f64 / dst as f64;
    (0..dst)
        .map(|o| {
            let (a, b) = (o as f64 * scale, (o + 1) as f64 * scale);
            let mut taps = Vec::new();
            let mut s = a.floor() as usize;
            while (s as f64) < b && s < src as usize {
                let covered = (b.min(s as f64 + 1.0) - a.max(s as f64)).max(0.0);
                if covered > 0.0 {
                    taps.push((s, (covered / scale) as f32));
                }
                s += 1;
            }
            taps
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averages_areas_and_keeps_flat_images_flat() {
        let flat = Frame {
            width: 320,
            height: 240,
            rgb: vec![77; 320 * 240 * 3],
        };
        let small = network_input(&flat);
        assert_eq!((small.width, small.height), (64, 64));
        assert!(small.rgb.iter().all(|&v| v == 77));

        // Two black pixels, three white: the first output pixel covers half a white one.
        let mut rgb = vec![0u8; 5 * 3];
        rgb[6..].fill(255);
        let halves = Frame {
            width: 5,
            height: 1,
            rgb,
        };
        let two = downsample(&halves, 2, 1);
        assert_eq!(two.rgb[0], 51);
        assert_eq!(two.rgb[3], 255);
    }
}
