//! The contract between rivernav and an ONNX controller: how a camera frame becomes the
//! model's input tensor, and what its one output means. Read from the sidecar `MODEL.json`
//! beside `MODEL.onnx` when there is one, else from the model's `metadata_props` entry
//! `rivernav.contract` (JSON, the same text), else the defaults (`docs/onnx.md`).

use serde::{Deserialize, Serialize};

use crate::observation::Frame;

/// The metadata key of the contract inside an ONNX file.
pub const CONTRACT_KEY: &str = "rivernav.contract";

/// The largest input side rivernav feeds a model, pixels.
pub const MAX_INPUT_PX: u32 = 1024;
/// The most frames a model may ask to see at once.
pub const MAX_FRAMES: u32 = 16;

/// How a model sees and what it says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Contract {
    /// The image input.
    pub input: InputContract,
    /// The output.
    pub output: OutputContract,
}

/// The model's image input: the camera frame resized (area-averaged) to `width × height`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InputContract {
    /// Width, pixels (default 64).
    pub width: u32,
    /// Height, pixels (default 64).
    pub height: u32,
    /// Axis order (default NCHW).
    pub layout: Layout,
    /// Channel order (default RGB).
    pub colour: Colour,
    /// What a pixel byte becomes before `mean` and `std` (default `unit`: byte / 255).
    pub scale: Scale,
    /// Subtracted per channel (in `colour` order) after scaling (default 0).
    pub mean: [f32; 3],
    /// Divided per channel after subtracting `mean` (default 1).
    pub std: [f32; 3],
    /// Frames stacked along the channel axis, oldest first (default 1: the current frame).
    pub frames: u32,
    /// Whether the model takes a second input, `1 × 1`: the previous command in the
    /// output's units (default false).
    pub previous_command: bool,
}

impl Default for InputContract {
    fn default() -> Self {
        Self {
            width: 64,
            height: 64,
            layout: Layout::Nchw,
            colour: Colour::Rgb,
            scale: Scale::Unit,
            mean: [0.0; 3],
            std: [1.0; 3],
            frames: 1,
            previous_command: false,
        }
    }
}

/// Axis order of the image input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Layout {
    /// Batch, channels, height, width (PyTorch's).
    #[serde(rename = "NCHW")]
    Nchw,
    /// Batch, height, width, channels (TensorFlow's).
    #[serde(rename = "NHWC")]
    Nhwc,
}

/// Channel order of the image input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Colour {
    /// Red, green, blue.
    #[serde(rename = "RGB")]
    Rgb,
    /// Blue, green, red (OpenCV's).
    #[serde(rename = "BGR")]
    Bgr,
}

/// What a pixel byte becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// byte / 255, in [0, 1].
    Unit,
    /// The byte as it is, in [0, 255].
    Byte,
}

/// The model's output: one value, the yaw-rate command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct OutputContract {
    /// Its units (default `normalised`).
    pub units: Units,
}

/// Units of the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Units {
    /// In [-1, 1], times the command limit (45 deg/s); positive turns left.
    #[default]
    Normalised,
    /// Degrees per second; positive turns left.
    DegPerS,
}

impl Contract {
    /// Parses `text` (JSON), checking its values; `Err` says what is wrong.
    pub fn parse(text: &str) -> Result<Self, String> {
        let contract: Self = serde_json::from_str(text).map_err(|e| e.to_string())?;
        contract.check()?;
        Ok(contract)
    }

    fn check(&self) -> Result<(), String> {
        let i = &self.input;
        for (name, v) in [("width", i.width), ("height", i.height)] {
            if !(1..=MAX_INPUT_PX).contains(&v) {
                return Err(format!("input.{name} is {v}: use 1–{MAX_INPUT_PX} pixels"));
            }
        }
        if !(1..=MAX_FRAMES).contains(&i.frames) {
            return Err(format!("input.frames is {}: use 1–{MAX_FRAMES}", i.frames));
        }
        if let Some(s) = i.std.iter().find(|s| !(s.is_finite() && **s != 0.0)) {
            return Err(format!(
                "input.std holds {s}: every value must be finite and non-zero"
            ));
        }
        if let Some(m) = i.mean.iter().find(|m| !m.is_finite()) {
            return Err(format!("input.mean holds {m}: every value must be finite"));
        }
        Ok(())
    }

    /// The image input's shape for `batch` samples.
    pub fn input_shape(&self, batch: usize) -> [usize; 4] {
        let i = &self.input;
        let (c, h, w) = (3 * i.frames as usize, i.height as usize, i.width as usize);
        match i.layout {
            Layout::Nchw => [batch, c, h, w],
            Layout::Nhwc => [batch, h, w, c],
        }
    }

    /// Appends one sample to `out`: `frames` (each `width × height`, oldest first) as the
    /// model wants them.
    pub fn push_sample(&self, frames: &[&Frame], out: &mut Vec<f32>) {
        let i = &self.input;
        let byte_scale = match i.scale {
            Scale::Unit => 1.0 / 255.0,
            Scale::Byte => 1.0,
        };
        let order: [usize; 3] = match i.colour {
            Colour::Rgb => [0, 1, 2],
            Colour::Bgr => [2, 1, 0],
        };
        let value = |f: &Frame, p: usize, ch: usize| {
            (f32::from(f.rgb[p * 3 + order[ch]]) * byte_scale - i.mean[ch]) / i.std[ch]
        };
        let pixels = (i.width * i.height) as usize;
        match i.layout {
            Layout::Nchw => {
                for f in frames {
                    for (ch, &source) in order.iter().enumerate() {
                        let plane = f.rgb[source..].iter().step_by(3).take(pixels);
                        out.extend(
                            plane.map(|&v| (f32::from(v) * byte_scale - i.mean[ch]) / i.std[ch]),
                        );
                    }
                }
            }
            Layout::Nhwc => {
                for p in 0..pixels {
                    for f in frames {
                        out.extend((0..3).map(|ch| value(f, p, ch)));
                    }
                }
            }
        }
    }

    /// The command for the model's output, deg/s (before the limit's clamp).
    pub fn to_dps(&self, output: f32, limit_dps: f32) -> f32 {
        match self.output.units {
            Units::Normalised => output * limit_dps,
            Units::DegPerS => output,
        }
    }

    /// The model's units for a command in deg/s (the previous-command input).
    pub fn from_dps(&self, dps: f32, limit_dps: f32) -> f32 {
        match self.output.units {
            Units::Normalised => dps / limit_dps,
            Units::DegPerS => dps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_what_a_contract_leaves_out_and_bad_values_are_named() {
        let c = Contract::parse(r#"{"input": {"width": 96, "colour": "BGR"}}"#).unwrap();
        assert_eq!((c.input.width, c.input.height), (96, 64));
        assert_eq!(c.input.colour, Colour::Bgr);
        assert_eq!(c.output.units, Units::Normalised);
        assert_eq!(c.input_shape(2), [2, 3, 64, 96]);
        let err = Contract::parse(r#"{"input": {"width": 0}}"#).unwrap_err();
        assert!(err.contains("input.width is 0"), "{err}");
        let err = Contract::parse(r#"{"input": {"std": [1, 0, 1]}}"#).unwrap_err();
        assert!(err.contains("input.std"), "{err}");
        let err = Contract::parse(r#"{"inputs": {}}"#).unwrap_err();
        assert!(err.contains("unknown field"), "{err}");
        let err = Contract::parse(r#"{"output": {"units": "radians"}}"#).unwrap_err();
        assert!(err.contains("radians"), "{err}");
    }

    #[test]
    fn samples_follow_layout_colour_and_scaling() {
        let f = Frame {
            width: 2,
            height: 1,
            rgb: vec![10, 20, 30, 40, 50, 60],
        };
        let mut c = Contract::default();
        c.input.width = 2;
        c.input.height = 1;
        c.input.scale = Scale::Byte;
        let mut out = Vec::new();
        c.push_sample(&[&f], &mut out);
        assert_eq!(out, [10.0, 40.0, 20.0, 50.0, 30.0, 60.0]);
        c.input.layout = Layout::Nhwc;
        c.input.colour = Colour::Bgr;
        c.input.mean = [0.0, 0.0, 10.0];
        c.input.std = [2.0, 1.0, 1.0];
        out.clear();
        c.push_sample(&[&f], &mut out);
        assert_eq!(out, [15.0, 20.0, 0.0, 30.0, 50.0, 30.0]);
    }
}
