//! Image messages into camera frames. Foxglove's protobuf messages are decoded with the
//! prost types the `foxglove` crate generates; ROS 2 CDR with rerun's decoder (`re_mcap`),
//! into serde structs that spell out the two `sensor_msgs` layouts. JPEG and PNG payloads
//! are decoded with `image`.

use image::ImageFormat;
use prost::Message as _;
use serde::Deserialize;

use super::ImageKind;
use crate::observation::Frame;

/// Width of the frames the controllers see (the camera's default, what they were trained on).
pub const FRAME_WIDTH: u32 = 320;
/// Height of the frames the controllers see.
pub const FRAME_HEIGHT: u32 = 240;

/// `std_msgs/msg/Header`: the stamp (seconds, nanoseconds) and the frame id.
type Ros2Header = ((i32, u32), String);

/// `sensor_msgs/msg/CompressedImage` (CDR fields are read by position).
#[derive(Deserialize)]
struct Ros2CompressedImage<'a> {
    _header: Ros2Header,
    format: String,
    #[serde(borrow)]
    data: &'a serde_bytes::Bytes,
}

/// `sensor_msgs/msg/Image`.
#[derive(Deserialize)]
struct Ros2Image<'a> {
    _header: Ros2Header,
    height: u32,
    width: u32,
    encoding: String,
    _is_bigendian: u8,
    step: u32,
    #[serde(borrow)]
    data: &'a serde_bytes::Bytes,
}

/// Decodes one image message of `kind` into an RGB8 frame of its own size; the error says
/// what is wrong with the message.
pub fn decode_frame(kind: ImageKind, data: &[u8]) -> Result<Frame, String> {
    match kind {
        ImageKind::FoxgloveCompressed => {
            let m = foxglove::messages::CompressedImage::decode(data)
                .map_err(|e| format!("not a foxglove.CompressedImage: {e}"))?;
            compressed(&m.format, &m.data)
        }
        ImageKind::FoxgloveRaw => {
            let m = foxglove::messages::RawImage::decode(data)
                .map_err(|e| format!("not a foxglove.RawImage: {e}"))?;
            raw(m.width, m.height, &m.encoding, m.step, &m.data)
        }
        ImageKind::Ros2Compressed => {
            let m: Ros2CompressedImage = re_mcap::cdr::try_decode_message(data)
                .map_err(|e| format!("not a sensor_msgs/msg/CompressedImage: {e}"))?;
            compressed(&m.format, m.data)
        }
        ImageKind::Ros2Raw => {
            let m: Ros2Image = re_mcap::cdr::try_decode_message(data)
                .map_err(|e| format!("not a sensor_msgs/msg/Image: {e}"))?;
            raw(m.width, m.height, &m.encoding, m.step, m.data)
        }
    }
}

/// A JPEG or PNG payload (recognised by its bytes; `format` only names it in errors).
fn compressed(format: &str, data: &[u8]) -> Result<Frame, String> {
    let unsupported =
        || format!("unsupported image format '{format}' (rivernav reads jpeg and png)");
    let kind = image::guess_format(data).map_err(|_| unsupported())?;
    if !matches!(kind, ImageFormat::Jpeg | ImageFormat::Png) {
        return Err(unsupported());
    }
    let rgb = image::load_from_memory_with_format(data, kind)
        .map_err(|e| format!("a broken {format} image: {e}"))?
        .into_rgb8();
    Ok(Frame {
        width: rgb.width(),
        height: rgb.height(),
        rgb: rgb.into_raw(),
    })
}

/// Raw pixels with a ROS / Foxglove encoding name, rows `step` bytes apart.
fn raw(width: u32, height: u32, encoding: &str, step: u32, data: &[u8]) -> Result<Frame, String> {
    // Bytes per pixel and where red, green and blue are.
    let (bpp, order): (usize, [usize; 3]) = match encoding {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        "mono8" => (1, [0, 0, 0]),
        other => {
            return Err(format!(
                "unsupported pixel encoding '{other}' (rivernav reads rgb8, bgr8, rgba8, bgra8 and mono8)"
            ));
        }
    };
    if width == 0 || height == 0 {
        return Err(format!("an empty {width}×{height} image"));
    }
    let (w, h) = (width as usize, height as usize);
    let row = w * bpp;
    let step = if step == 0 { row } else { step as usize };
    // Checked: the sizes come from the file.
    let need = step
        .checked_mul(h - 1)
        .and_then(|n| n.checked_add(row))
        .unwrap_or(usize::MAX);
    if step < row || data.len() < need {
        return Err(format!(
            "{} bytes of pixels with a row step of {step}, for a {width}×{height} {encoding} image that needs {need}",
            data.len()
        ));
    }
    let mut rgb = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        let line = &data[y * step..y * step + row];
        for px in line.chunks_exact(bpp) {
            rgb.extend(order.map(|i| px[i]));
        }
    }
    Ok(Frame { width, height, rgb })
}

/// The frame at the size the controllers expect (`FRAME_WIDTH × FRAME_HEIGHT`): stretched
/// with a triangle filter when it has another size (the whole field of view is kept).
pub fn to_controller_size(frame: Frame) -> Frame {
    if frame.width == FRAME_WIDTH && frame.height == FRAME_HEIGHT {
        return frame;
    }
    let image = image::RgbImage::from_raw(frame.width, frame.height, frame.rgb)
        .expect("a frame holds width × height × 3 bytes");
    let resized = image::imageops::resize(
        &image,
        FRAME_WIDTH,
        FRAME_HEIGHT,
        image::imageops::FilterType::Triangle,
    );
    Frame {
        width: FRAME_WIDTH,
        height: FRAME_HEIGHT,
        rgb: resized.into_raw(),
    }
}
