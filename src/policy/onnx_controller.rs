//! A user's ONNX network as a controller (`--controller onnx:MODEL.onnx`): the camera frame
//! resized and laid out as the model's contract says, its one output turned into a yaw rate
//! and clamped to the command limit. Its attention map is occlusion sensitivity, since the
//! runtime gives no gradients for Grad-CAM.

use std::collections::VecDeque;
use std::path::Path;
use std::time::Instant;

use super::net_controller::clamp_command;
use super::{Controller, ControllerKind, Explanation, Views};
use crate::camera::downsample;
use crate::nets::{OnnxError, OnnxModel, occlusion_map};
use crate::observation::{Frame, Observation};

/// What the controller keeps of its last command, to explain it.
struct Last {
    /// The model's output (its units).
    output: f32,
    /// The previous command fed with it (model units).
    previous: Option<f32>,
    /// Time from frame to command, resizing included, ms.
    processing_ms: f32,
}

/// An ONNX model flying.
pub struct OnnxController {
    model: OnnxModel,
    name: String,
    /// Command limit, deg/s (default: 45, the paper's).
    pub max_yaw_rate_dps: f32,
    /// The last frames at the model's input size, oldest first (as many as it stacks).
    history: VecDeque<Frame>,
    previous_dps: f32,
    last: Option<Last>,
    failure: Option<String>,
}

impl OnnxController {
    /// The controller flying the model in `path` (see `OnnxModel::load`).
    pub fn load(path: &Path) -> Result<Self, OnnxError> {
        let model = OnnxModel::load(path)?;
        Ok(Self {
            name: onnx_name(path),
            model,
            max_yaw_rate_dps: 45.0,
            history: VecDeque::new(),
            previous_dps: 0.0,
            last: None,
            failure: None,
        })
    }

    /// The model flown.
    pub fn model(&self) -> &OnnxModel {
        &self.model
    }

    fn stack(&self) -> Vec<&Frame> {
        self.history.iter().collect()
    }
}

/// The flight id of an ONNX model: its file's stem in letters, digits, `-` and `_`, with
/// `onnx-` before it where it would clash with a built-in controller's name.
pub fn onnx_name(path: &Path) -> String {
    let stem: String = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if stem.is_empty() || ControllerKind::parse(&stem).is_ok() {
        format!("onnx-{stem}")
    } else {
        stem
    }
}

impl Controller for OnnxController {
    fn name(&self) -> &str {
        &self.name
    }

    /// The model's command for the frame, clamped; 0 without a frame, and 0 with the
    /// failure kept (`failure`) when the model fails or gives no finite value.
    fn command(&mut self, obs: &Observation<'_>) -> f32 {
        let Some(frame) = obs.frame else { return 0.0 };
        if self.failure.is_some() {
            return 0.0;
        }
        let start = Instant::now();
        let contract = &self.model.contract;
        let input = downsample(frame, contract.input.width, contract.input.height);
        let frames = contract.input.frames as usize;
        self.history.push_back(input);
        while self.history.len() < frames {
            let oldest = self.history.front().expect("just pushed").clone();
            self.history.push_front(oldest);
        }
        while self.history.len() > frames {
            self.history.pop_front();
        }
        let previous = contract
            .input
            .previous_command
            .then(|| contract.from_dps(self.previous_dps, self.max_yaw_rate_dps));
        let mut sample = Vec::new();
        contract.push_sample(&self.stack(), &mut sample);
        let output = match self.model.run(&sample, 1, previous) {
            Ok(out) => out[0],
            Err(e) => {
                self.failure = Some(crate::errors::error_chain(&e));
                return 0.0;
            }
        };
        if !output.is_finite() {
            self.failure = Some(format!(
                "the ONNX model '{}' gave {output} for output '{}'",
                self.model.path().display(),
                self.model.output_name
            ));
            return 0.0;
        }
        let dps = clamp_command(
            self.model.contract.to_dps(output, self.max_yaw_rate_dps),
            self.max_yaw_rate_dps,
        );
        self.previous_dps = dps;
        self.last = Some(Last {
            output,
            previous,
            processing_ms: start.elapsed().as_secs_f32() * 1e3,
        });
        dps
    }

    fn reset(&mut self) {
        self.history.clear();
        self.previous_dps = 0.0;
        self.last = None;
    }

    fn processing_ms(&self) -> Option<f32> {
        self.last.as_ref().map(|l| l.processing_ms)
    }

    /// Processing time, the model's newest input frame and its occlusion map (48 runs
    /// of the model over the covered frames, spread over the cores).
    fn explain(&self) -> Option<Explanation> {
        let last = self.last.as_ref()?;
        let attention = occlusion_map(&self.model, &self.stack(), last.previous, last.output).ok();
        Some(Explanation {
            processing_ms: last.processing_ms,
            attention,
            input: self.history.back().cloned(),
            reconstruction: None,
        })
    }

    fn views(&self) -> Views {
        ControllerKind::Onnx.info().views
    }

    fn failure(&self) -> Option<String> {
        self.failure.clone()
    }
}
