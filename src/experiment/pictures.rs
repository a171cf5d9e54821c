//! Pictures that units keep in their results (Fig. 15's lights, Fig. 20's attention): camera
//! frames as base64 JPEG, so a unit's `result.json` carries them through shards and merges
//! like any number; and attention maps blended over a frame.

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD;
use serde::{Deserialize, Serialize};

use crate::nets::{Heatmap, upsample_bilinear};
use crate::observation::Frame;
use crate::record::{RecordError, heat_colour, jpeg};

/// A frame as base64 JPEG.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Picture {
    /// What it shows.
    pub caption: String,
    /// JPEG bytes, base64.
    pub jpeg_base64: String,
}

impl Picture {
    /// `frame` under `caption`.
    pub fn of(caption: impl Into<String>, frame: &Frame) -> Result<Self, RecordError> {
        Ok(Self {
            caption: caption.into(),
            jpeg_base64: STANDARD.encode(jpeg(frame)?),
        })
    }

    /// The decoded image (none when the text is not base64 JPEG).
    pub fn image(&self) -> Option<image::RgbImage> {
        let bytes = STANDARD.decode(&self.jpeg_base64).ok()?;
        image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
            .ok()
            .map(|i| i.to_rgb8())
    }
}

/// `heat` (any resolution, stretched over the frame, bilinear) blended over `frame`: the
/// heat's colour at an opacity growing with its value, up to 60 %.
pub fn overlay(frame: &Frame, heat: &Heatmap) -> Frame {
    let heat = upsample_bilinear(heat, frame.width, frame.height);
    let mut rgb = frame.rgb.clone();
    for (px, &v) in rgb.chunks_exact_mut(3).zip(&heat.values) {
        let v = v.clamp(0.0, 1.0);
        let alpha = 0.6 * v.sqrt();
        for (c, k) in px.iter_mut().zip(heat_colour(v)) {
            *c = (f32::from(*c) * (1.0 - alpha) + f32::from(k) * alpha).round() as u8;
        }
    }
    Frame { rgb, ..*frame }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pictures_round_trip_and_heat_shows_where_it_is_high() {
        let frame = Frame {
            width: 32,
            height: 24,
            rgb: vec![100; 32 * 24 * 3],
        };
        let p = Picture::of("grey", &frame).unwrap();
        let back = p.image().unwrap();
        assert_eq!(back.dimensions(), (32, 24));
        assert!(
            back.pixels()
                .all(|px| px.0.iter().all(|&c| c.abs_diff(100) < 6))
        );
        let heat = Heatmap {
            width: 2,
            height: 1,
            values: vec![0.0, 1.0],
        };
        let o = overlay(&frame, &heat);
        assert_eq!(&o.rgb[..3], &[100, 100, 100], "no heat: unchanged");
        let right = (24 / 2 * 32 + 31) * 3;
        assert_ne!(&o.rgb[right..right + 3], &[100, 100, 100], "hot: coloured");
        assert!(
            Picture {
                caption: String::new(),
                jpeg_base64: "%%".into()
            }
            .image()
            .is_none()
        );
    }
}
