//! Colours used in recordings, so that every view agrees.

/// Agent in control (blue).
pub const AGENT: [u8; 3] = [80, 170, 255];
/// Pilot in control (orange).
pub const PILOT: [u8; 3] = [255, 140, 0];
/// Executed command (white-grey).
pub const EXECUTED: [u8; 3] = [220, 220, 220];
/// Failures (red).
pub const FAILURE: [u8; 3] = [230, 30, 30];
/// Water outline.
pub const WATER: [u8; 3] = [70, 110, 160];
/// Centerline.
pub const CENTERLINE: [u8; 3] = [60, 80, 110];
/// Branches.
pub const BRANCH: [u8; 3] = [150, 90, 40];
/// Trunks.
pub const TRUNK: [u8; 3] = [110, 70, 40];
/// Clearance signal.
pub const CLEARANCE: [u8; 3] = [120, 220, 120];

/// Converts a linear [0, 1] colour to sRGB bytes.
pub fn srgb(c: [f32; 3]) -> [u8; 3] {
    c.map(|v| (v.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8)
}
