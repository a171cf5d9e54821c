//! The linear controller (paper, section 3.2.1): the hand-made features of each frame,
//! then the ridge model (`nets::RidgeModel`).

use std::time::Instant;

use super::net_controller::clamp_command;
use super::{Controller, Explanation};
use crate::features::{FeatureExtractor, GRID_COLS, GRID_ROWS};
use crate::nets::{Heatmap, RidgeModel};
use crate::observation::Observation;

/// The linear controller: hand-made features, then the ridge model (paper, section 3.2.1).
#[derive(Debug, Clone)]
pub struct RidgeController {
    /// The model.
    pub model: RidgeModel,
    /// Command limit, deg/s (default: 45, the paper's, as in `FlightParams`).
    pub max_yaw_rate_dps: f32,
    extractor: FeatureExtractor,
    /// The features of the last frame, valid when `processing_ms` is set.
    features: Vec<f32>,
    /// Time from frame to command for the last frame, ms (none since the last reset).
    processing_ms: Option<f32>,
}

impl RidgeController {
    /// A controller flying `model`, on one thread, with no previous frame.
    pub fn new(model: RidgeModel) -> Self {
        Self {
            model,
            max_yaw_rate_dps: 45.0,
            extractor: FeatureExtractor::default(),
            features: Vec::new(),
            processing_ms: None,
        }
    }

    /// Each window's share of the last command (before clamping), as `[row][col]`, deg/s;
    /// see `RidgeModel::contributions`.
    pub fn contributions(&self) -> Option<[[f32; GRID_COLS]; GRID_ROWS]> {
        self.features().and_then(|f| self.model.contributions(f))
    }
}

impl Controller for RidgeController {
    fn set_threads(&mut self, threads: usize) {
        self.extractor.set_threads(threads);
    }

    fn name(&self) -> &str {
        super::ControllerKind::Ridge.name()
    }

    /// The model's yaw rate for the frame, clamped to ±`max_yaw_rate_dps`; 0 without a
    /// frame or when the model gives no number.
    fn command(&mut self, obs: &Observation<'_>) -> f32 {
        let Some(frame) = obs.frame else { return 0.0 };
        let start = Instant::now();
        let features = self.extractor.extract(frame);
        self.features.clear();
        self.features.extend_from_slice(features);
        let yaw_rate_dps = self.model.predict(&self.features);
        self.processing_ms = Some(start.elapsed().as_secs_f32() * 1e3);
        clamp_command(yaw_rate_dps, self.max_yaw_rate_dps)
    }

    fn reset(&mut self) {
        self.extractor.reset();
        self.processing_ms = None;
    }

    fn processing_ms(&self) -> Option<f32> {
        self.processing_ms
    }

    /// The features of the last frame commanded on (none since the last reset).
    fn features(&self) -> Option<&[f32]> {
        self.processing_ms.map(|_| &self.features[..])
    }

    /// Processing time, and as attention the windows' contributions (`contributions`) as
    /// an 8 × 6 map of their magnitudes over the largest, so that the windows that swayed
    /// the command most, either way, are brightest.
    fn explain(&self) -> Option<Explanation> {
        let processing_ms = self.processing_ms?;
        let attention = self.contributions().map(|map| {
            let values: Vec<f32> = map.iter().flatten().map(|c| c.abs()).collect();
            let max = values.iter().fold(0.0f32, |m, &v| m.max(v));
            let scale = if max > 0.0 { 1.0 / max } else { 0.0 };
            Heatmap {
                width: GRID_COLS as u32,
                height: GRID_ROWS as u32,
                values: values.iter().map(|v| v * scale).collect(),
            }
        });
        Some(Explanation {
            processing_ms,
            attention,
            input: None,
            reconstruction: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::features::{FEATURES_PER_FRAME, FLOW_OFFSET};
    use crate::observation::synthetic_frames;

    fn frame_model(bias: f32, weight: f32) -> RidgeModel {
        RidgeModel {
            weights: vec![weight; FEATURES_PER_FRAME],
            bias,
            ..RidgeModel::zeros()
        }
    }

    #[test]
    fn the_controller_clamps_to_the_yaw_rate_limit() {
        let frame = &synthetic_frames()[0];
        let obs = Observation {
            t_s: 0.0,
            frame: Some(frame),
        };
        for (bias, expected) in [(1000.0, 45.0), (-1000.0, -45.0), (12.5, 12.5)] {
            let mut c = RidgeController::new(frame_model(bias, 0.0));
            assert_eq!(c.name(), "ridge");
            assert_eq!(c.command(&obs), expected);
        }
        let mut c = RidgeController::new(frame_model(0.0, 1.0));
        assert!(c.model.predict(c.extractor.extract(frame)).abs() > 45.0);
        assert_eq!(c.command(&obs).abs(), 45.0);
        let mut c = RidgeController::new(frame_model(0.0, f32::NAN));
        assert_eq!(c.command(&obs), 0.0);
        let no_frame = Observation {
            t_s: 0.0,
            frame: None,
        };
        assert_eq!(c.command(&no_frame), 0.0);
    }

    #[test]
    fn contributions_add_up_to_the_prediction_and_explain_the_command() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut model = RidgeModel::zeros();
        model.bias = 1.5;
        model
            .weights
            .iter_mut()
            .for_each(|w| *w = rng.random_range(-0.01..0.01));
        let mut c = RidgeController::new(model);
        assert!(c.explain().is_none());
        for (i, frame) in synthetic_frames().iter().take(2).enumerate() {
            c.command(&Observation {
                t_s: 0.1 * i as f32,
                frame: Some(frame),
            });
        }
        let features = c.features().unwrap().to_vec();
        let map = c.contributions().unwrap();
        let total: f32 = map.iter().flatten().sum::<f32>() + c.model.bias;
        assert!((total - c.model.predict(&features)).abs() < 1e-3);
        let explanation = c.explain().unwrap();
        let attention = explanation.attention.unwrap();
        assert_eq!((attention.width, attention.height), (8, 6));
        assert!(attention.values.iter().all(|v| (0.0..=1.0).contains(v)));
        assert!(attention.values.contains(&1.0));
        // The second frame has optical flow somewhere; reset forgets the frame.
        let flow_max = (0..48)
            .map(|w| features[w * 57 + FLOW_OFFSET])
            .fold(0.0, f32::max);
        assert!(flow_max > 0.5, "flow max {flow_max}");
        c.reset();
        assert!(c.contributions().is_none() && c.explain().is_none());
    }
}
