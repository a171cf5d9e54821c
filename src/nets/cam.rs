//! Class activation maps, shared by the networks' own explanations and the candle
//! reference (`gradcam`): the `Heatmap` type, the Grad-CAM of a feature map from its
//! gradient (Selvaraju et al. 2017: channels weighted by their mean gradient, ReLU,
//! divided by the maximum), and bilinear upsampling to the network input and the frame.

use super::net_input;

/// A map of non-negative weights over an image, row-major, top row first, in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// Width, cells.
    pub width: u32,
    /// Height, cells.
    pub height: u32,
    /// `width × height` values in [0, 1].
    pub values: Vec<f32>,
}

/// A Grad-CAM map at three resolutions.
#[derive(Debug, Clone, PartialEq)]
pub struct GradCam {
    /// At the feature map's resolution (4×4).
    pub coarse: Heatmap,
    /// Upsampled to the network input, 64×64.
    pub input: Heatmap,
    /// Upsampled to the camera frame.
    pub frame: Heatmap,
    /// The network's output for the image, deg/s.
    pub yaw_rate_dps: f32,
}

/// The sign under which an output of `yaw_rate_dps` is explained: the map shows the
/// evidence for the command as given, so a left turn (negative) is explained as `−y`.
pub(crate) fn explained_sign(yaw_rate_dps: f32) -> f32 {
    if yaw_rate_dps < 0.0 { -1.0 } else { 1.0 }
}

/// A coarse map upsampled to the network input, 64×64.
pub(crate) fn at_input(coarse: &Heatmap) -> Heatmap {
    let px = net_input::INPUT_PX as u32;
    upsample_bilinear(coarse, px, px)
}

/// The Grad-CAM map from an HWC feature map `maps` (`h × w × c`) and the gradient of the
/// explained output at it, `grad` (same layout): the ReLU of the channels weighted by their
/// mean gradients, divided by its maximum (all zeros when nothing is positive, or when
/// `maps` or `grad` is smaller than `h × w × c`).
pub fn cam_from_gradient(maps: &[f32], grad: &[f32], (h, w, c): (usize, usize, usize)) -> Heatmap {
    let plane = h * w;
    if c == 0 || maps.len() < plane * c || grad.len() < plane * c {
        return Heatmap {
            width: w as u32,
            height: h as u32,
            values: vec![0.0; plane],
        };
    }
    let mut weights = vec![0.0f32; c];
    for px in grad.chunks_exact(c).take(plane) {
        weights
            .iter_mut()
            .zip(px)
            .for_each(|(w, g)| *w += g / plane as f32);
    }
    let mut cam: Vec<f32> = maps
        .chunks_exact(c)
        .take(plane)
        .map(|px| px.iter().zip(&weights).map(|(a, w)| a * w).sum::<f32>())
        .collect();
    let max = cam.iter().fold(0.0f32, |m, &v| m.max(v));
    for v in &mut cam {
        *v = if max > 0.0 { v.max(0.0) / max } else { 0.0 };
    }
    Heatmap {
        width: w as u32,
        height: h as u32,
        values: cam,
    }
}

/// `map` resized to `width × height` by bilinear interpolation (pixel centres aligned, edges
/// clamped, as OpenCV's `INTER_LINEAR`). Values stay within the input's range; a map with
/// fewer values than its size gives zeros.
pub fn upsample_bilinear(map: &Heatmap, width: u32, height: u32) -> Heatmap {
    let (sw, sh) = (map.width as usize, map.height as usize);
    if sw == 0 || sh == 0 || map.values.len() < sw * sh {
        return Heatmap {
            width,
            height,
            values: vec![0.0; (width * height) as usize],
        };
    }
    let taps = |dst: u32, src: usize| -> Vec<(usize, usize, f32)> {
        let scale = src as f32 / dst as f32;
        (0..dst)
            .map(|o| {
                let x = ((o as f32 + 0.5) * scale - 0.5).clamp(0.0, (src - 1) as f32);
                let i0 = x.floor() as usize;
                let i1 = (i0 + 1).min(src - 1);
                (i0, i1, x - i0 as f32)
            })
            .collect()
    };
    let (xs, ys) = (taps(width, sw), taps(height, sh));
    let mut values = Vec::with_capacity((width * height) as usize);
    for &(y0, y1, fy) in &ys {
        for &(x0, x1, fx) in &xs {
            let at = |y: usize, x: usize| map.values[y * sw + x];
            let top = at(y0, x0) * (1.0 - fx) + at(y0, x1) * fx;
            let bottom = at(y1, x0) * (1.0 - fx) + at(y1, x1) * fx;
            values.push(top * (1.0 - fy) + bottom * fy);
        }
    }
    Heatmap {
        width,
        height,
        values,
    }
}

impl GradCam {
    /// The coarse map, upsampled to the network input and to a camera frame of
    /// `frame_size`, with the output it explains.
    pub(crate) fn from_coarse(coarse: Heatmap, yaw_rate_dps: f32, (fw, fh): (u32, u32)) -> Self {
        Self {
            input: at_input(&coarse),
            frame: upsample_bilinear(&coarse, fw, fh),
            coarse,
            yaw_rate_dps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_map_without_activations_is_all_zeros() {
        let empty = cam_from_gradient(&[], &[], (4, 4, 64));
        assert_eq!((empty.width, empty.height), (4, 4));
        assert_eq!(empty.values, vec![0.0; 16]);
        assert_eq!(cam_from_gradient(&[], &[], (0, 0, 0)).values.len(), 0);
    }

    #[test]
    fn upsampling_keeps_range_and_size() {
        let map = Heatmap {
            width: 2,
            height: 2,
            values: vec![0.0, 1.0, 0.5, 0.25],
        };
        let up = upsample_bilinear(&map, 320, 240);
        assert_eq!(
            (up.width, up.height, up.values.len()),
            (320, 240, 320 * 240)
        );
        assert!(up.values.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(up.values[0], 0.0);
        assert_eq!(up.values[319], 1.0);
    }
}
