//! `CameraParams`: image size, optics and mounting of the forward camera.

use super::error::CameraError;

/// Camera parameters. The camera sits at the UAV's position, looks along its heading and is
/// pitched down so that the river ahead fills the lower half of the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraParams {
    /// Image width, pixels (default: 320, the paper's AirSim camera; allowed 16–4096).
    pub width: u32,
    /// Image height, pixels (default: 240; allowed 16–4096).
    pub height: u32,
    /// Horizontal field of view, degrees (default: 90, so 73.7° vertically at 4:3; allowed 20–150).
    pub hfov_deg: f32,
    /// Downward pitch of the optical axis below the horizon, degrees (default: 10; allowed −45–80).
    pub pitch_deg: f32,
    /// Near clipping distance, m (default: 0.05).
    pub near_m: f32,
    /// Far distance: nothing beyond is drawn, and fog fades everything into the sky before it, m
    /// (default: 200).
    pub far_m: f32,
    /// Shadow-map size, texels per side, covering the whole map once (default: 2048; allowed 256–8192).
    pub shadow_map_texels: u32,
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            width: 320,
            height: 240,
            hfov_deg: 90.0,
            pitch_deg: 10.0,
            near_m: 0.05,
            far_m: 200.0,
            shadow_map_texels: 2048,
        }
    }
}

impl CameraParams {
    /// Checks every field against its allowed range.
    pub fn validate(&self) -> Result<(), CameraError> {
        let bad = |what: String| Err(CameraError::Params(what));
        if !(16..=4096).contains(&self.width) || !(16..=4096).contains(&self.height) {
            return bad(format!(
                "image size {}×{} px is outside 16–4096",
                self.width, self.height
            ));
        }
        if !(20.0..=150.0).contains(&self.hfov_deg) {
            return bad(format!(
                "horizontal field of view {}° is outside 20–150°",
                self.hfov_deg
            ));
        }
        if !(-45.0..=80.0).contains(&self.pitch_deg) {
            return bad(format!("pitch {}° is outside −45–80°", self.pitch_deg));
        }
        if !(self.near_m > 0.0 && self.far_m > self.near_m * 10.0) {
            return bad(format!(
                "near {} m and far {} m: need 0 < 10 × near < far",
                self.near_m, self.far_m
            ));
        }
        if !(256..=8192).contains(&self.shadow_map_texels) {
            return bad(format!(
                "shadow map {} texels is outside 256–8192",
                self.shadow_map_texels
            ));
        }
        Ok(())
    }

    /// Focal length, pixels.
    pub fn focal_px(&self) -> f32 {
        self.width as f32 * 0.5 / (self.hfov_deg.to_radians() * 0.5).tan()
    }
}
