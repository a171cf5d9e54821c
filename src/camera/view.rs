//! `View`: where one render looks from — matrices, frustum, and how large a pixel is.

use nalgebra::{Matrix4, Point3, Vector2, Vector3};

use super::frustum::Frustum;
use super::params::CameraParams;
use crate::flight::FlightState;

/// Focal length at which the level-of-detail distances are tuned (320 px at 90°), pixels.
const REFERENCE_FOCAL_PX: f32 = 160.0;
/// Ground nearer than this ahead of the camera is always drawn (the terrain reaches ~120 m
/// out from the banks and 100 m past the river's ends), m. Below the image line through
/// it, at `SKY_LOW_Z_M`, no sky can show.
const SKY_NEAREST_GAP_M: f32 = 70.0;
/// The lowest ground that line is taken at, m.
const SKY_LOW_Z_M: f32 = -5.0;

/// One view to render.
#[derive(Debug, Clone)]
pub(crate) struct View {
    /// World to clip space (reversed depth: near is 1, far is 0).
    pub clip_from_world: Matrix4<f32>,
    /// Clip to world space.
    pub world_from_clip: Matrix4<f32>,
    /// Eye position (perspective), or unit direction towards the viewer (orthographic).
    pub eye: Vector3<f32>,
    /// Whether the projection is orthographic.
    pub ortho: bool,
    /// Size of a pixel per metre of distance (perspective), m/m.
    pub pixel_per_distance: f32,
    /// Size of a pixel at any distance (orthographic), m.
    pub pixel_m: f32,
    /// Nothing beyond this distance is drawn, m.
    pub far_m: f32,
    /// Level-of-detail distances are multiplied by this (the focal length relative to 160 px).
    pub lod_scale: f32,
    /// Culling planes.
    pub frustum: Frustum,
    /// How far down the image the sky is drawn, in clip-space y (−1: the whole image). The
    /// sky shader is lavapipe's cheapest draw per pixel, but a full-screen triangle touches
    /// every 4×4 block to depth-test it.
    pub sky_floor: f32,
}

impl View {
    /// The forward camera of a UAV in `state`.
    pub fn from_pose(state: &FlightState, p: &CameraParams) -> Self {
        let (yaw, pitch) = (state.heading_rad, -p.pitch_deg.to_radians());
        let forward = Vector3::new(
            pitch.cos() * yaw.cos(),
            pitch.cos() * yaw.sin(),
            pitch.sin(),
        );
        let eye = state.position;
        let world_to_view = Matrix4::look_at_rh(
            &Point3::from(eye),
            &Point3::from(eye + forward),
            &Vector3::z(),
        );
        let fx = 1.0 / (p.hfov_deg.to_radians() * 0.5).tan();
        let fy = fx * p.width as f32 / p.height as f32;
        let (n, f) = (p.near_m, p.far_m);
        #[rustfmt::skip]
        let proj = Matrix4::new(
            fx, 0.0, 0.0, 0.0,
            0.0, fy, 0.0, 0.0,
            0.0, 0.0, n / (f - n), n * f / (f - n),
            0.0, 0.0, -1.0, 0.0,
        );
        let clip_from_world = proj * world_to_view;
        let focal = p.focal_px();
        // No roll, so the line is level in the image.
        let ahead = Vector3::new(forward.x, forward.y, 0.0).normalize() * SKY_NEAREST_GAP_M;
        let low = clip_from_world * (eye + ahead - Vector3::z() * (eye.z - SKY_LOW_Z_M)).push(1.0);
        let sky_floor = if low.w > 0.0 {
            (low.y / low.w).clamp(-1.0, 1.0)
        } else {
            -1.0
        };
        Self {
            world_from_clip: clip_from_world
                .try_inverse()
                .unwrap_or_else(Matrix4::identity),
            clip_from_world,
            eye,
            ortho: false,
            pixel_per_distance: 1.0 / focal,
            pixel_m: 0.0,
            far_m: f,
            lod_scale: focal / REFERENCE_FOCAL_PX,
            frustum: Frustum::of(&clip_from_world),
            sky_floor,
        }
    }

    /// Straight down onto the rectangle `lo`–`hi` (x to the right, y up the image), seeing
    /// heights `z_lo`–`z_hi`, with pixels of `pixel_m`.
    pub fn topdown(lo: Vector2<f32>, hi: Vector2<f32>, z_lo: f32, z_hi: f32, pixel_m: f32) -> Self {
        let (sx, sy) = (2.0 / (hi.x - lo.x), 2.0 / (hi.y - lo.y));
        let sz = 1.0 / (z_hi - z_lo);
        #[rustfmt::skip]
        let clip_from_world = Matrix4::new(
            sx, 0.0, 0.0, -(hi.x + lo.x) * 0.5 * sx,
            0.0, sy, 0.0, -(hi.y + lo.y) * 0.5 * sy,
            0.0, 0.0, sz, -z_lo * sz,
            0.0, 0.0, 0.0, 1.0,
        );
        Self {
            world_from_clip: clip_from_world
                .try_inverse()
                .unwrap_or_else(Matrix4::identity),
            clip_from_world,
            eye: Vector3::z(),
            ortho: true,
            pixel_per_distance: 0.0,
            pixel_m,
            far_m: f32::INFINITY,
            lod_scale: 1.0,
            frustum: Frustum::of(&clip_from_world),
            sky_floor: -1.0,
        }
    }

    /// Distance from the eye to a point (0 for orthographic views), m.
    pub fn distance_to(&self, p: &Vector3<f32>) -> f32 {
        if self.ortho {
            0.0
        } else {
            (p - self.eye).norm()
        }
    }

    /// Distance from the eye to the nearest point of a box (0 for orthographic views), m.
    pub fn distance_to_box(&self, lo: &Vector3<f32>, hi: &Vector3<f32>) -> f32 {
        if self.ortho {
            return 0.0;
        }
        let nearest = self.eye.sup(lo).inf(hi);
        (nearest - self.eye).norm()
    }
}
