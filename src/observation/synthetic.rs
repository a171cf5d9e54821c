//! Camera frames made without a camera, for tests and benchmarks.

use super::Frame;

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
