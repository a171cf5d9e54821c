//! What the camera needs to know about a world's look: colours per theme, and the sun and
//! sky per lighting preset.

use nalgebra::Vector3;
use serde::Serialize;

use super::spec::{Light, Theme};

/// Linear RGB colour in [0, 1].
pub type Rgb = [f32; 3];

/// Colours of a landscape theme.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Palette {
    /// Forest floor.
    pub ground: Rgb,
    /// Bank slope (mud, grass or rock).
    pub bank: Rgb,
    /// Deep water body colour.
    pub water: Rgb,
    /// Broadleaf foliage.
    pub broadleaf: Rgb,
    /// Conifer needles.
    pub conifer: Rgb,
    /// Birch foliage.
    pub birch: Rgb,
    /// Bark.
    pub bark: Rgb,
    /// Bushes.
    pub bush: Rgb,
}

/// Sun, sky and fog of a lighting preset.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Lighting {
    /// Unit vector pointing from the ground towards the sun, world frame.
    pub sun_dir: Vector3<f32>,
    /// Sun radiance multiplier per channel.
    pub sun_colour: Rgb,
    /// Ambient (sky) light per channel.
    pub ambient: Rgb,
    /// Sky colour at the zenith.
    pub sky_zenith: Rgb,
    /// Sky colour at the horizon (also the fog colour).
    pub sky_horizon: Rgb,
    /// Fog density, 1/m.
    pub fog_density: f32,
    /// Exposure multiplier applied before tone mapping.
    pub exposure: f32,
}

/// A world's complete look.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Appearance {
    /// Theme colours.
    pub palette: Palette,
    /// Lighting.
    pub lighting: Lighting,
}

impl Palette {
    /// The colours of a theme.
    pub fn of(theme: Theme) -> Self {
        match theme {
            Theme::Summer => Palette {
                ground: [0.16, 0.24, 0.08],
                bank: [0.30, 0.27, 0.16],
                water: [0.05, 0.12, 0.12],
                broadleaf: [0.10, 0.30, 0.06],
                conifer: [0.05, 0.18, 0.07],
                birch: [0.22, 0.38, 0.10],
                bark: [0.22, 0.15, 0.09],
                bush: [0.12, 0.28, 0.07],
            },
            Theme::Autumn => Palette {
                ground: [0.30, 0.20, 0.09],
                bank: [0.32, 0.24, 0.14],
                water: [0.06, 0.10, 0.10],
                broadleaf: [0.60, 0.25, 0.05],
                conifer: [0.10, 0.20, 0.08],
                birch: [0.75, 0.55, 0.10],
                bark: [0.20, 0.13, 0.08],
                bush: [0.50, 0.18, 0.06],
            },
            Theme::Rocky => Palette {
                ground: [0.33, 0.32, 0.30],
                bank: [0.45, 0.43, 0.40],
                water: [0.04, 0.10, 0.16],
                broadleaf: [0.12, 0.26, 0.10],
                conifer: [0.06, 0.16, 0.09],
                birch: [0.20, 0.32, 0.12],
                bark: [0.25, 0.20, 0.16],
                bush: [0.18, 0.25, 0.12],
            },
        }
    }
}

impl Lighting {
    /// The lighting preset with the sun at `azimuth_rad` (counter-clockwise from +x).
    pub fn of(light: Light, azimuth_rad: f32) -> Self {
        let (elevation_deg, sun, ambient, zenith, horizon, fog, exposure) = match light {
            Light::Dark => (
                10.0f32,
                [0.55, 0.35, 0.25],
                [0.06, 0.06, 0.09],
                [0.05, 0.06, 0.14],
                [0.30, 0.20, 0.18],
                0.012,
                0.45,
            ),
            Light::Normal => (
                45.0,
                [1.0, 0.96, 0.88],
                [0.28, 0.32, 0.40],
                [0.25, 0.45, 0.85],
                [0.70, 0.80, 0.92],
                0.006,
                1.0,
            ),
            Light::Bright => (
                68.0,
                [1.35, 1.30, 1.20],
                [0.45, 0.48, 0.52],
                [0.45, 0.65, 0.95],
                [0.92, 0.95, 1.0],
                0.004,
                1.5,
            ),
        };
        let e = elevation_deg.to_radians();
        Lighting {
            sun_dir: Vector3::new(
                e.cos() * azimuth_rad.cos(),
                e.cos() * azimuth_rad.sin(),
                e.sin(),
            ),
            sun_colour: sun,
            ambient,
            sky_zenith: zenith,
            sky_horizon: horizon,
            fog_density: fog,
            exposure,
        }
    }
}
