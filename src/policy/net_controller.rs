//! What the network controllers share: each command runs a packed network on the frame's
//! 64×64 input, timed with the resizing, clamped to the command limit, and kept so that the
//! command can be explained (Grad-CAM from the command's own activations).

use std::time::Instant;

use super::{Controller, ControllerKind, Explanation, Reconstruction, Views};
use crate::nets::{GradCam, Heatmap, at_input, input_frame};
use crate::observation::{Frame, Observation};

/// A network flown at batch 1 on the packed path (`e2e`'s ResNet-8, `vae`'s encoder and
/// head).
pub trait PackedNetwork {
    /// Its kind in the registry.
    const KIND: ControllerKind;
    /// The yaw rate for a 64×64 input, deg/s, before clamping.
    fn yaw_rate_dps(&mut self, input: &Frame) -> f32;
    /// Threads: 1 the calling thread, 0 all cores.
    fn set_threads(&mut self, threads: usize);
    /// The coarse Grad-CAM map of the last command, whose output was `yaw_rate_dps`.
    fn coarse_cam(&self, yaw_rate_dps: f32) -> Heatmap;
    /// The reconstruction of the last input, for a network with a decoder.
    fn reconstruction(&self) -> Option<Reconstruction> {
        None
    }
}

/// What a network controller keeps of its last frame, to explain it.
struct LastFrame {
    /// The network's 64×64 input.
    input: Frame,
    /// The camera frame's width and height, pixels.
    frame_size: (u32, u32),
    /// Time from frame to command, resizing included, ms.
    processing_ms: f32,
    /// The network's output before the clamp, deg/s.
    yaw_rate_dps: f32,
}

/// A controller flying a packed network.
pub struct NetController<N> {
    pub(super) net: N,
    /// Command limit, deg/s (default: 45, the paper's).
    pub max_yaw_rate_dps: f32,
    last: Option<LastFrame>,
}

impl<N: PackedNetwork> NetController<N> {
    /// A controller flying `net`, on one thread.
    pub(super) fn flying(net: N) -> Self {
        Self {
            net,
            max_yaw_rate_dps: 45.0,
            last: None,
        }
    }

    /// Grad-CAM of the last frame commanded on, at the network's, the input's and the
    /// frame's resolution (none since the last reset).
    pub fn grad_cam(&self) -> Option<GradCam> {
        let last = self.last.as_ref()?;
        Some(GradCam::from_coarse(
            self.net.coarse_cam(last.yaw_rate_dps),
            last.yaw_rate_dps,
            last.frame_size,
        ))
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

impl<N: PackedNetwork> Controller for NetController<N> {
    fn name(&self) -> &str {
        N::KIND.name()
    }

    /// The network's yaw rate for the frame, clamped to ±`max_yaw_rate_dps`; 0 without a
    /// frame.
    fn command(&mut self, obs: &Observation<'_>) -> f32 {
        let Some(frame) = obs.frame else { return 0.0 };
        let start = Instant::now();
        let input = input_frame(frame);
        let yaw_rate_dps = self.net.yaw_rate_dps(&input);
        self.last = Some(LastFrame {
            input,
            frame_size: (frame.width, frame.height),
            processing_ms: start.elapsed().as_secs_f32() * 1e3,
            yaw_rate_dps,
        });
        clamp_command(yaw_rate_dps, self.max_yaw_rate_dps)
    }

    fn reset(&mut self) {
        self.last = None;
    }

    fn processing_ms(&self) -> Option<f32> {
        self.last.as_ref().map(|l| l.processing_ms)
    }

    /// Processing time, the 64×64 input, its Grad-CAM map (64×64; `grad_cam` also gives it
    /// at the frame's size) and, for the VAE, the reconstruction (decoded when asked for).
    fn explain(&self) -> Option<Explanation> {
        let last = self.last.as_ref()?;
        Some(Explanation {
            processing_ms: last.processing_ms,
            attention: Some(at_input(&self.net.coarse_cam(last.yaw_rate_dps))),
            input: Some(last.input.clone()),
            reconstruction: self.net.reconstruction(),
        })
    }

    fn set_threads(&mut self, threads: usize) {
        self.net.set_threads(threads);
    }

    fn views(&self) -> Views {
        N::KIND.info().views
    }
}
