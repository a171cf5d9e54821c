//! Occlusion sensitivity (Zeiler and Fergus, 2014): a model-agnostic attention map for any
//! model, since an ONNX runtime gives no gradients for Grad-CAM. Each window of the input is
//! covered with the frame's mean colour in turn (the 48 runs spread over the cores), and the
//! map is how far each covering moves the command.

use super::OnnxError;
use super::model::OnnxModel;
use crate::nets::Heatmap;
use crate::observation::Frame;

/// Windows across and down: the paper's 8 × 6 grid of the hand-made features.
pub const OCCLUSION_GRID: (u32, u32) = (8, 6);

/// What the map is, as recordings label it.
pub const OCCLUSION_LABEL: &str = "occlusion sensitivity";

/// The occlusion map of `frames` (at the model's input size, oldest first), whose command
/// was `output` (model units): per window, |output with the window covered − `output`|,
/// scaled so that the largest is 1 (all 0 when no covering changes anything).
pub fn occlusion_map(
    model: &OnnxModel,
    frames: &[&Frame],
    previous: Option<f32>,
    output: f32,
) -> Result<Heatmap, OnnxError> {
    let (cols, rows) = OCCLUSION_GRID;
    let means: Vec<[u8; 3]> = frames.iter().map(|f| mean_colour(f)).collect();
    let mut data = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let covered: Vec<Frame> = frames
                .iter()
                .zip(&means)
                .map(|(f, m)| cover(f, window(f, c, r), *m))
                .collect();
            let refs: Vec<&Frame> = covered.iter().collect();
            model.contract.push_sample(&refs, &mut data);
        }
    }
    let outputs = model.run(&data, (cols * rows) as usize, previous)?;
    let mut values: Vec<f32> = outputs
        .iter()
        .map(|o| {
            let d = (o - output).abs();
            if d.is_finite() { d } else { 0.0 }
        })
        .collect();
    let max = values.iter().copied().fold(0.0f32, f32::max);
    if max > 0.0 {
        values.iter_mut().for_each(|v| *v /= max);
    }
    Ok(Heatmap {
        width: cols,
        height: rows,
        values,
    })
}

/// Window (`c`, `r`) of the grid over `frame`: x0, y0, x1, y1 in pixels.
fn window(frame: &Frame, c: u32, r: u32) -> [u32; 4] {
    let (cols, rows) = OCCLUSION_GRID;
    [
        c * frame.width / cols,
        r * frame.height / rows,
        (c + 1) * frame.width / cols,
        (r + 1) * frame.height / rows,
    ]
}

fn mean_colour(frame: &Frame) -> [u8; 3] {
    let mut sum = [0u64; 3];
    for px in frame.rgb.chunks_exact(3) {
        for ch in 0..3 {
            sum[ch] += u64::from(px[ch]);
        }
    }
    let n = (frame.rgb.len() / 3).max(1) as u64;
    sum.map(|s| (s / n) as u8)
}

fn cover(frame: &Frame, [x0, y0, x1, y1]: [u32; 4], colour: [u8; 3]) -> Frame {
    let mut out = frame.clone();
    for y in y0..y1 {
        for x in x0..x1 {
            let p = ((y * frame.width + x) * 3) as usize;
            out.rgb[p..p + 3].copy_from_slice(&colour);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_tiles_the_frame_without_gaps() {
        let f = Frame {
            width: 64,
            height: 64,
            rgb: vec![0; 64 * 64 * 3],
        };
        let mut covered = vec![0u32; 64 * 64];
        for r in 0..OCCLUSION_GRID.1 {
            for c in 0..OCCLUSION_GRID.0 {
                let [x0, y0, x1, y1] = window(&f, c, r);
                for y in y0..y1 {
                    for x in x0..x1 {
                        covered[(y * 64 + x) as usize] += 1;
                    }
                }
            }
        }
        assert!(covered.iter().all(|&n| n == 1));
        let white = cover(&f, [0, 0, 2, 1], [255, 255, 255]);
        assert_eq!(&white.rgb[..7], &[255, 255, 255, 255, 255, 255, 0]);
    }
}
