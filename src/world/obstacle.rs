//! Collision shapes: every solid thing in the world is a capsule or an ellipsoid.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// What an obstacle is, which becomes a failure's cause.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    /// A tree trunk.
    Trunk,
    /// A tree's foliage canopy.
    Canopy,
    /// A bush on the bank.
    Bush,
    /// A thin branch overhanging the water.
    Branch,
}

/// A solid shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// All points within `radius` of the segment `a`–`b`.
    Capsule {
        /// One end, world frame, metres.
        a: Vector3<f32>,
        /// Other end, world frame, metres.
        b: Vector3<f32>,
        /// Radius, metres.
        radius: f32,
    },
    /// An axis-aligned ellipsoid with equal horizontal radii.
    Ellipsoid {
        /// Centre, world frame, metres.
        centre: Vector3<f32>,
        /// Horizontal radius, metres.
        radius_h: f32,
        /// Vertical radius, metres.
        radius_v: f32,
    },
}

/// One obstacle with its kind and the tree or bush it belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Kind, for failure causes.
    pub kind: ObstacleKind,
    /// Geometry.
    pub shape: Shape,
    /// Index of the owning plant in `World::trees` (trunk, canopy, branch) or `World::bushes`.
    pub owner: u32,
}

impl Shape {
    /// Distance from `p` to the surface, in metres (negative inside; for the ellipsoid an
    /// estimate scaled by its smaller radius, exact on the axes).
    pub fn distance(&self, p: &Vector3<f32>) -> f32 {
        match *self {
            Shape::Capsule { a, b, radius } => {
                let ab = b - a;
                let t = ((p - a).dot(&ab) / ab.norm_squared().max(1e-12)).clamp(0.0, 1.0);
                (p - (a + ab * t)).norm() - radius
            }
            Shape::Ellipsoid {
                centre,
                radius_h,
                radius_v,
            } => {
                let q = p - centre;
                let k = Vector3::new(q.x / radius_h, q.y / radius_h, q.z / radius_v).norm();
                (k - 1.0) * radius_h.min(radius_v)
            }
        }
    }

    /// Horizontal bounding box `(min_x, min_y, max_x, max_y)`, in metres.
    pub fn footprint(&self) -> [f32; 4] {
        match *self {
            Shape::Capsule { a, b, radius } => [
                a.x.min(b.x) - radius,
                a.y.min(b.y) - radius,
                a.x.max(b.x) + radius,
                a.y.max(b.y) + radius,
            ],
            Shape::Ellipsoid {
                centre, radius_h, ..
            } => [
                centre.x - radius_h,
                centre.y - radius_h,
                centre.x + radius_h,
                centre.y + radius_h,
            ],
        }
    }

    /// Vertical extent `(min_z, max_z)`, in metres.
    pub fn height_range(&self) -> (f32, f32) {
        match *self {
            Shape::Capsule { a, b, radius } => (a.z.min(b.z) - radius, a.z.max(b.z) + radius),
            Shape::Ellipsoid {
                centre, radius_v, ..
            } => (centre.z - radius_v, centre.z + radius_v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_are_exact_on_axes() {
        let c = Shape::Capsule {
            a: Vector3::zeros(),
            b: Vector3::new(0.0, 0.0, 10.0),
            radius: 0.5,
        };
        assert!((c.distance(&Vector3::new(2.0, 0.0, 5.0)) - 1.5).abs() < 1e-6);
        let e = Shape::Ellipsoid {
            centre: Vector3::new(0.0, 0.0, 5.0),
            radius_h: 2.0,
            radius_v: 2.0,
        };
        assert!((e.distance(&Vector3::new(3.0, 0.0, 5.0)) - 1.0).abs() < 1e-6);
        assert!(e.distance(&Vector3::new(0.0, 0.0, 5.0)) < 0.0);
    }
}
