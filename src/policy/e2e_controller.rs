//! The end-to-end controller (paper, section 3.2.2, Fig. 5): the camera frame resized to
//! 64×64, the ResNet-8's yaw rate, clamped to the command limit. Commands and their
//! explanation (Grad-CAM, from the command's own activations) run on the packed batch-1 path
//! (`ResNet8Fast`).

use std::path::Path;

use super::ControllerKind;
use super::net_controller::{NetController, PackedNetwork};
use crate::nets::{Heatmap, Model, ResNet8, ResNet8Fast, WeightsError};
use crate::observation::Frame;

/// The ResNet-8, as the `e2e` controller flies it.
pub struct E2eNet {
    model: Model<ResNet8>,
    fast: ResNet8Fast,
}

/// The ResNet-8 controller (`e2e`).
pub type E2eController = NetController<E2eNet>;

impl PackedNetwork for E2eNet {
    const KIND: ControllerKind = ControllerKind::E2e;

    fn yaw_rate_dps(&mut self, input: &Frame) -> f32 {
        self.fast.forward(input)
    }

    fn set_threads(&mut self, threads: usize) {
        self.fast.set_threads(threads);
    }

    fn coarse_cam(&self, _yaw_rate_dps: f32) -> Heatmap {
        self.fast.grad_cam()
    }
}

impl NetController<E2eNet> {
    /// A controller flying `model` (packed once here), on one thread.
    pub fn new(model: Model<ResNet8>) -> candle_core::Result<Self> {
        let fast = model.net.pack()?;
        Ok(Self::flying(E2eNet { model, fast }))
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
        &self.net.model
    }

    /// The model back, e.g. to fine-tune it (build a new controller afterwards).
    pub fn into_model(self) -> Model<ResNet8> {
        self.net.model
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::{ResNet8Config, net_input};
    use crate::observation::{Observation, synthetic_frames};
    use crate::policy::Controller;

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
