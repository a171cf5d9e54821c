//! The end-to-end controller (paper, section 3.2.2, Fig. 5): the camera frame resized to
//! 64×64, the ResNet-8's yaw rate, clamped to the command limit. Commands and their
//! explanation (Grad-CAM, from the command's own activations) run on the packed batch-1 path
//! (`ResNet8Fast`).

use std::path::Path;
use std::time::Instant;

use super::{Controller, Explanation};
use crate::nets::net_input;
use crate::nets::{GradCam, at_input};
use crate::nets::{Model, WeightsError};
use crate::nets::{ResNet8, ResNet8Fast};
use crate::observation::Frame;
use crate::observation::Observation;

/// What a network controller keeps of its last frame, to explain it.
pub(crate) struct LastFrame {
    /// The network's 64×64 input.
    pub input: Frame,
    /// The camera frame's width and height, pixels.
    pub frame_size: (u32, u32),
    /// Time from frame to command, resizing included, ms.
    pub processing_ms: f32,
    /// The network's output before the clamp, deg/s.
    pub yaw_rate_dps: f32,
}

impl LastFrame {
    /// Runs `net` on the 64×64 input of `frame`, timing the whole (resizing included).
    pub(crate) fn run(frame: &Frame, net: impl FnOnce(&Frame) -> f32) -> Self {
        let start = Instant::now();
        let input = net_input::input_frame(frame);
        let yaw_rate_dps = net(&input);
        Self {
            input,
            frame_size: (frame.width, frame.height),
            processing_ms: start.elapsed().as_secs_f32() * 1e3,
            yaw_rate_dps,
        }
    }
}

/// `yaw_rate_dps` clamped to ±`limit`; 0 when not finite.
pub(crate) fn clamp_command(yaw_rate_dps: f32, limit: f32) -> f32 {
    if yaw_rate_dps.is_finite() {
        yaw_rate_dps.clamp(-limit, limit)
    } else {
        0.0
    }
}

/// The ResNet-8 controller (`e2e`).
pub struct E2eController {
    model: Model<ResNet8>,
    fast: ResNet8Fast,
    /// Command limit, deg/s (default: 45, the paper's).
    pub max_yaw_rate_dps: f32,
    last: Option<LastFrame>,
}

impl E2eController {
    /// A controller flying `model` (packed once here), on one thread.
    pub fn new(model: Model<ResNet8>) -> candle_core::Result<Self> {
        let fast = model.net.pack()?;
        Ok(Self {
            model,
            fast,
            max_yaw_rate_dps: 45.0,
            last: None,
        })
    }

    /// A controller flying the weights in `path` (see `Model::load`).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, WeightsError> {
        let path = path.as_ref();
        Self::new(Model::load(path)?).map_err(|source| WeightsError::Candle {
            path: path.to_path_buf(),
            source,
        })
    }

    /// The model flown.
    pub fn model(&self) -> &Model<ResNet8> {
        &self.model
    }

    /// The model back, e.g. to fine-tune it (build a new controller afterwards).
    pub fn into_model(self) -> Model<ResNet8> {
        self.model
    }

    /// Grad-CAM of the last frame commanded on, from the packed network's activations
    /// (none since the last reset: `None`).
    pub fn grad_cam(&self) -> Option<GradCam> {
        let last = self.last.as_ref()?;
        Some(GradCam::from_coarse(
            self.fast.grad_cam(),
            last.yaw_rate_dps,
            last.frame_size,
        ))
    }
}

impl Controller for E2eController {
    fn views(&self) -> super::Views {
        super::ControllerKind::E2e.info().views
    }

    fn set_threads(&mut self, threads: usize) {
        self.fast.set_threads(threads);
    }

    fn name(&self) -> &str {
        super::ControllerKind::E2e.name()
    }

    /// The network's yaw rate for the frame, clamped to ±`max_yaw_rate_dps`; 0 without a
    /// frame.
    fn command(&mut self, obs: &Observation<'_>) -> f32 {
        let Some(frame) = obs.frame else { return 0.0 };
        let last = self
            .last
            .insert(LastFrame::run(frame, |x| self.fast.forward(x)));
        clamp_command(last.yaw_rate_dps, self.max_yaw_rate_dps)
    }

    fn reset(&mut self) {
        self.last = None;
    }

    fn processing_ms(&self) -> Option<f32> {
        self.last.as_ref().map(|l| l.processing_ms)
    }

    /// Processing time, the 64×64 input and its Grad-CAM map (64×64; `grad_cam` also gives
    /// it at the frame's size).
    fn explain(&self) -> Option<Explanation> {
        let last = self.last.as_ref()?;
        Some(Explanation {
            processing_ms: last.processing_ms,
            attention: Some(at_input(&self.fast.grad_cam())),
            input: Some(last.input.clone()),
            reconstruction: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::ResNet8Config;
    use crate::observation::synthetic_frames;

    #[test]
    fn commands_clamp_and_explain() -> candle_core::Result<()> {
        let model = Model::<ResNet8>::new(&ResNet8Config::dronet(), 4)?;
        let frames = synthetic_frames();
        let want = model.net.forward(&net_input::to_input(&frames[0])?)?;
        let want = want.flatten_all()?.to_vec1::<f32>()?[0];
        let mut c = E2eController::new(model)?;
        assert_eq!(c.name(), "e2e");
        let obs = |frame| Observation {
            t_s: 0.0,
            frame: Some(frame),
        };
        assert!((c.command(&obs(&frames[0])) - want.clamp(-45.0, 45.0)).abs() < 1e-3);
        let e = c
            .explain()
            .ok_or_else(|| candle_core::Error::Msg("no explanation".into()))?;
        assert!(e.processing_ms.is_finite() && e.processing_ms >= 0.0);
        let attention = e
            .attention
            .ok_or_else(|| candle_core::Error::Msg("no map".into()))?;
        assert_eq!((attention.width, attention.height), (64, 64));
        assert_eq!(e.input.map(|f| (f.width, f.height)), Some((64, 64)));
        assert!(e.reconstruction.is_none());
        let cam = c
            .grad_cam()
            .ok_or_else(|| candle_core::Error::Msg("no map".into()))?;
        assert_eq!((cam.frame.width, cam.frame.height), (320, 240));
        c.max_yaw_rate_dps = 1e-6;
        assert!(c.command(&obs(&frames[1])).abs() <= 1e-6);
        c.reset();
        assert!(c.explain().is_none());
        let none = Observation {
            t_s: 0.0,
            frame: None,
        };
        assert_eq!(c.command(&none), 0.0);
        Ok(())
    }
}
