//! `FeatureExtractor`: a frame in, its 2,736 hand-made features out (paper, section 3.2.1).

use super::flow::{FLOW_FEATURES, Flow, FlowParams};
use super::grid::{WINDOWS, WindowGrid};
use super::hough::{HOUGH_FEATURES, Hough};
use super::laws::{LAWS_FEATURES, Laws};
use super::layout::{
    FEATURES_PER_FRAME, FEATURES_PER_WINDOW, FLOW_OFFSET, HOUGH_OFFSET, LAWS_OFFSET,
    STRUCTURE_OFFSET,
};
use super::plane::{Plane, sobel};
use super::structure_tensor::{ORIENTATION_BINS, StructureTensor};
use crate::observation::Frame;

/// Computes the features of successive frames. It keeps the previous frame for the
/// optical flow and reuses its buffers, so extracting allocates only when the frame size
/// changes.
///
/// All four features work on the Y channel of YCrCb (`0.299 R + 0.587 G + 0.114 B`,
/// scaled to 0–1). The Hough transform votes with the Sobel gradient magnitude, the
/// structure tensor uses the same gradients, and the Laws masks filter Y directly. The
/// values' order is in the `features` module's docs.
///
/// The work splits into two independent halves: the gradient features (Hough, structure
/// tensor) and those of Y itself (Laws, optical flow). On one thread (the default) they
/// run one after the other; otherwise (`set_threads`) as a `rayon::join` on the global
/// rayon pool. The results are the same either way, bit for bit.
#[derive(Debug, Clone)]
pub struct FeatureExtractor {
    grid: WindowGrid,
    grey: Plane,
    gx: Plane,
    gy: Plane,
    edges: Plane,
    tmp: [Plane; 2],
    hough: Hough,
    laws: Laws,
    tensor: StructureTensor,
    flow: Flow,
    hough_out: [[f32; HOUGH_FEATURES]; WINDOWS],
    laws_out: [[f32; LAWS_FEATURES]; WINDOWS],
    tensor_out: [[f32; ORIENTATION_BINS]; WINDOWS],
    flow_out: [[f32; FLOW_FEATURES]; WINDOWS],
    features: Vec<f32>,
    parallel: bool,
}

impl Default for FeatureExtractor {
    fn default() -> Self {
        Self::new(FlowParams::default())
    }
}

impl FeatureExtractor {
    /// An extractor with no previous frame, whose optical flow uses `flow`.
    pub fn new(flow: FlowParams) -> Self {
        Self {
            grid: WindowGrid::new(0, 0),
            grey: Plane::default(),
            gx: Plane::default(),
            gy: Plane::default(),
            edges: Plane::default(),
            tmp: Default::default(),
            hough: Hough::default(),
            laws: Laws::default(),
            tensor: StructureTensor::default(),
            flow: Flow::new(flow),
            hough_out: [[0.0; HOUGH_FEATURES]; WINDOWS],
            laws_out: [[0.0; LAWS_FEATURES]; WINDOWS],
            tensor_out: [[0.0; ORIENTATION_BINS]; WINDOWS],
            flow_out: [[0.0; FLOW_FEATURES]; WINDOWS],
            features: vec![0.0; FEATURES_PER_FRAME],
            parallel: false,
        }
    }

    /// Threads to extract on: 1 (default) the calling thread; any other number, both
    /// halves at once on the global rayon pool (there are only two halves, so at most two
    /// threads are used).
    pub fn set_threads(&mut self, threads: usize) {
        self.parallel = threads != 1;
    }

    /// Forgets the previous frame: the next frame's optical flow is zero.
    pub fn reset(&mut self) {
        self.flow.reset();
    }

    /// The features of `frame` (`FEATURES_PER_FRAME` values), its optical flow taken
    /// against the previous frame given. A frame with no pixels, or with fewer bytes than
    /// its size says, gives zeros and clears the previous frame.
    pub fn extract(&mut self, frame: &Frame) -> &[f32] {
        let (w, h) = (frame.width as usize, frame.height as usize);
        if w == 0 || h == 0 || frame.rgb.len() < w * h * 3 {
            self.features.fill(0.0);
            self.flow.reset();
            return &self.features;
        }
        self.grid = WindowGrid::new(w, h);
        self.grey.resize(w, h);
        for (g, px) in self.grey.data.iter_mut().zip(frame.rgb.chunks_exact(3)) {
            let (r, gr, b) = (f32::from(px[0]), f32::from(px[1]), f32::from(px[2]));
            *g = (0.299 / 255.0) * r + (0.587 / 255.0) * gr + (0.114 / 255.0) * b;
        }
        let Self {
            grid,
            grey,
            gx,
            gy,
            edges,
            tmp: [t0, t1],
            hough,
            laws,
            tensor,
            flow,
            hough_out,
            laws_out,
            tensor_out,
            flow_out,
            parallel,
            ..
        } = self;
        let (grid, grey) = (&*grid, &*grey);
        let mut gradient_features = || {
            sobel(grey, gx, gy, t0, t1);
            edges.resize(w, h);
            for ((e, &x), &y) in edges.data.iter_mut().zip(&gx.data).zip(&gy.data) {
                *e = (x * x + y * y).sqrt();
            }
            hough.compute(edges, grid, hough_out);
            tensor.compute(gx, gy, grid, tensor_out);
        };
        let mut grey_features = || {
            flow.compute(grey, grid, flow_out);
            laws.compute(grey, grid, laws_out);
        };
        if *parallel {
            rayon::join(gradient_features, grey_features);
        } else {
            gradient_features();
            grey_features();
        }
        for (w, block) in self
            .features
            .chunks_exact_mut(FEATURES_PER_WINDOW)
            .enumerate()
        {
            block[HOUGH_OFFSET..LAWS_OFFSET].copy_from_slice(&self.hough_out[w]);
            block[LAWS_OFFSET..STRUCTURE_OFFSET].copy_from_slice(&self.laws_out[w]);
            block[STRUCTURE_OFFSET..FLOW_OFFSET].copy_from_slice(&self.tensor_out[w]);
            block[FLOW_OFFSET..].copy_from_slice(&self.flow_out[w]);
        }
        &self.features
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::synthetic_frames;

    #[test]
    fn a_frame_gives_finite_features_and_the_first_has_no_flow() {
        let frames = synthetic_frames();
        let mut e = FeatureExtractor::default();
        let first = e.extract(&frames[0]).to_vec();
        assert_eq!(first.len(), FEATURES_PER_FRAME);
        assert!(first.iter().all(|v| v.is_finite()));
        let flow = |f: &[f32]| -> f32 {
            f.chunks_exact(FEATURES_PER_WINDOW)
                .map(|w| w[FLOW_OFFSET..].iter().sum::<f32>())
                .sum()
        };
        assert_eq!(flow(&first), 0.0);
        assert!(flow(e.extract(&frames[1])) > 0.0);
        e.reset();
        assert_eq!(flow(e.extract(&frames[2])), 0.0);
    }

    #[test]
    fn odd_and_broken_frames_do_not_panic() {
        let mut e = FeatureExtractor::default();
        for (width, height, bytes) in [
            (0, 0, 0),
            (320, 240, 100),
            (7, 5, 105),
            (100, 50, 15_000),
            (17, 600, 30_600),
        ] {
            let frame = Frame {
                width,
                height,
                rgb: vec![128; bytes],
            };
            let f = e.extract(&frame);
            assert_eq!(f.len(), FEATURES_PER_FRAME);
            assert!(f.iter().all(|v| v.is_finite()), "{width} × {height}");
        }
    }

    #[test]
    fn one_thread_and_all_threads_give_the_same_features() {
        let frames = synthetic_frames();
        let (mut one, mut all) = (FeatureExtractor::default(), FeatureExtractor::default());
        all.set_threads(0);
        for f in &frames[..3] {
            assert_eq!(one.extract(f), all.extract(f));
        }
    }
}
