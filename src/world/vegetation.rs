//! Trees, bushes and thin overhanging branches, planted along both banks.
//!
//! Planting keeps the river's free corridor clear at 1–12 m height, so every seed gives a
//! flyable river; leaning trees and branches reach into the water up to the corridor's edge.

use nalgebra::{Vector2, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::obstacle::{Obstacle, ObstacleKind, Shape};
use super::params::VegetationParams;
use super::river::River;
use super::spec::Theme;
use super::terrain::Terrain;

/// Tree species, which set shape and colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Species {
    /// Round canopy on a stout trunk.
    Broadleaf,
    /// Tall narrow cone.
    Conifer,
    /// Slim white trunk, small canopy.
    Birch,
}

/// A tree: a (possibly leaning) trunk and an ellipsoidal canopy.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    /// Species.
    pub species: Species,
    /// Trunk base on the ground, world frame, metres.
    pub base: Vector3<f32>,
    /// Unit trunk axis (vertical unless the tree leans over the water).
    pub axis: Vector3<f32>,
    /// Trunk length from the base to the canopy centre, metres.
    pub trunk_length_m: f32,
    /// Trunk radius at the base, metres.
    pub trunk_radius_m: f32,
    /// Canopy centre, world frame, metres.
    pub canopy_centre: Vector3<f32>,
    /// Canopy horizontal radius, metres.
    pub canopy_radius_h_m: f32,
    /// Canopy vertical radius, metres.
    pub canopy_radius_v_m: f32,
    /// Per-tree colour variation in [-1, 1].
    pub tint: f32,
}

/// A bush on the bank.
#[derive(Debug, Clone, PartialEq)]
pub struct Bush {
    /// Centre, world frame, metres.
    pub centre: Vector3<f32>,
    /// Horizontal radius, metres.
    pub radius_h_m: f32,
    /// Vertical radius, metres.
    pub radius_v_m: f32,
}

/// A thin branch: a capsule from a tree's trunk out over the water.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Index of the tree it grows from.
    pub tree: u32,
    /// Start on the trunk, world frame, metres.
    pub start: Vector3<f32>,
    /// Tip, world frame, metres.
    pub end: Vector3<f32>,
    /// Radius, metres (a pixel or two at 320×240 from a few metres).
    pub radius_m: f32,
}

/// Everything planted in one world.
#[derive(Debug, Clone, Default)]
pub struct Vegetation {
    /// Trees.
    pub trees: Vec<Tree>,
    /// Bushes.
    pub bushes: Vec<Bush>,
    /// Thin branches.
    pub branches: Vec<Branch>,
}

/// Heights between which the corridor is kept free, metres.
const CORRIDOR_Z: (f32, f32) = (1.0, 12.0);
/// Extra clearance kept between any obstacle and the corridor, metres.
const CORRIDOR_MARGIN_M: f32 = 0.3;

/// Whether a shape reaches into the river's free corridor.
pub fn intrudes_corridor(river: &River, shape: &Shape) -> bool {
    let (z0, z1) = shape.height_range();
    if z1 < CORRIDOR_Z.0 || z0 > CORRIDOR_Z.1 {
        return false;
    }
    let (points, reach): (Vec<Vector3<f32>>, f32) = match *shape {
        Shape::Capsule { a, b, radius } => (
            (0..=12).map(|i| a.lerp(&b, i as f32 / 12.0)).collect(),
            radius,
        ),
        Shape::Ellipsoid {
            centre, radius_h, ..
        } => (vec![centre], radius_h),
    };
    points.iter().any(|p| {
        if p.z < CORRIDOR_Z.0 - reach || p.z > CORRIDOR_Z.1 + reach {
            return false;
        }
        let c = river.project(p.xy());
        let gap = (c.lateral_m - river.corridor_offset_at(c.s_m)).abs() - river.corridor_half_m;
        gap - reach < CORRIDOR_MARGIN_M
    })
}

fn species_for(theme: Theme, rng: &mut ChaCha8Rng) -> Species {
    let u: f32 = rng.random();
    match theme {
        Theme::Summer if u < 0.6 => Species::Broadleaf,
        Theme::Summer if u < 0.85 => Species::Birch,
        Theme::Summer => Species::Conifer,
        Theme::Autumn if u < 0.7 => Species::Broadleaf,
        Theme::Autumn => Species::Birch,
        Theme::Rocky if u < 0.8 => Species::Conifer,
        Theme::Rocky => Species::Birch,
    }
}

fn grow(species: Species, base: Vector3<f32>, axis: Vector3<f32>, rng: &mut ChaCha8Rng) -> Tree {
    let (trunk_r, trunk_len, rh, rv) = match species {
        Species::Broadleaf => {
            let rv = rng.random_range(1.8..3.0);
            (
                rng.random_range(0.2..0.4),
                rng.random_range(2.5..5.0) + rv * 0.8,
                rng.random_range(2.0..3.5),
                rv,
            )
        }
        Species::Conifer => {
            let rv = rng.random_range(3.5..6.0);
            (
                rng.random_range(0.15..0.3),
                1.5 + rv,
                rng.random_range(1.2..2.2),
                rv,
            )
        }
        Species::Birch => {
            let rv = rng.random_range(1.5..2.5);
            (
                rng.random_range(0.1..0.18),
                rng.random_range(4.0..6.0) + rv * 0.6,
                rng.random_range(1.2..2.0),
                rv,
            )
        }
    };
    Tree {
        species,
        base,
        axis,
        trunk_length_m: trunk_len,
        trunk_radius_m: trunk_r,
        canopy_centre: base + axis * trunk_len,
        canopy_radius_h_m: rh,
        canopy_radius_v_m: rv,
        tint: rng.random_range(-1.0..1.0),
    }
}

impl Tree {
    /// The trunk's and canopy's collision shapes.
    pub fn shapes(&self) -> [(ObstacleKind, Shape); 2] {
        [
            (
                ObstacleKind::Trunk,
                Shape::Capsule {
                    a: self.base,
                    b: self.canopy_centre,
                    radius: self.trunk_radius_m,
                },
            ),
            (
                ObstacleKind::Canopy,
                Shape::Ellipsoid {
                    centre: self.canopy_centre,
                    radius_h: self.canopy_radius_h_m,
                    radius_v: self.canopy_radius_v_m,
                },
            ),
        ]
    }
}

impl Vegetation {
    /// Plants a world's vegetation.
    pub fn plant(
        river: &River,
        terrain: &Terrain,
        params: &VegetationParams,
        theme: Theme,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let mut veg = Vegetation::default();
        let len = river.length_m;
        let ground_at = |p: Vector2<f32>| {
            let c = river.project(p);
            (c, terrain.height(river, &c, p.x, p.y))
        };
        // Trees, bank band then forest band, on both sides.
        let bands = [
            (params.bank_trees_per_100m, 1.0f32, 8.0f32),
            (params.forest_trees_per_100m, 8.0, 40.0),
        ];
        for side in [-1.0f32, 1.0] {
            for (band, &(per_100m, near, far)) in bands.iter().enumerate() {
                let count = (per_100m * (len + 30.0) / 100.0).round() as usize;
                for _ in 0..count {
                    let s = rng.random_range(-15.0..len + 15.0);
                    let half = river.width_at(s) * 0.5;
                    let lateral = side * (half + rng.random_range(near..far));
                    let xy = river.point_in_world(s, lateral);
                    let (coord, z) = ground_at(xy);
                    // A bend can bring another stretch of river close; keep trees on land.
                    if coord.lateral_m.abs() < river.width_at(coord.s_m) * 0.5 + 0.8 {
                        continue;
                    }
                    let species = species_for(theme, rng);
                    let base = Vector3::new(xy.x, xy.y, z - 0.2);
                    let leans = band == 0 && rng.random::<f32>() < params.lean_share;
                    let mut lean_deg = if leans {
                        rng.random_range(0.4..1.0) * params.max_lean_deg
                    } else {
                        rng.random_range(0.0..4.0)
                    };
                    // Lean toward the water (a bank tree) or in a random direction (slightly).
                    let towards_water = -side * {
                        let h = river.heading_at(coord.s_m);
                        Vector2::new(-h.sin(), h.cos())
                    };
                    let dir = if leans {
                        towards_water
                    } else {
                        let a: f32 = rng.random_range(0.0..std::f32::consts::TAU);
                        Vector2::new(a.cos(), a.sin())
                    };
                    let template = grow(species, base, Vector3::z(), rng);
                    loop {
                        let t = lean_deg.to_radians();
                        let axis = Vector3::new(dir.x * t.sin(), dir.y * t.sin(), t.cos());
                        let tree = Tree {
                            axis,
                            canopy_centre: base + axis * template.trunk_length_m,
                            ..template.clone()
                        };
                        if !tree
                            .shapes()
                            .iter()
                            .any(|(_, s)| intrudes_corridor(river, s))
                        {
                            veg.trees.push(tree);
                            break;
                        }
                        if lean_deg <= 0.0 {
                            break;
                        }
                        lean_deg = (lean_deg - 5.0).max(0.0);
                    }
                }
            }
        }
        veg.plant_branches(river, params, rng);
        veg.plant_bushes(river, terrain, params, rng);
        veg
    }

    fn plant_branches(&mut self, river: &River, params: &VegetationParams, rng: &mut ChaCha8Rng) {
        let bank_trees: Vec<u32> = (0..self.trees.len() as u32)
            .filter(|&i| {
                let t = &self.trees[i as usize];
                let c = river.project(t.base.xy());
                c.lateral_m.abs() < river.width_at(c.s_m) * 0.5 + 5.0
                    && c.s_m > 5.0
                    && c.s_m < river.length_m
            })
            .collect();
        if bank_trees.is_empty() {
            return;
        }
        let count = (params.branches_per_100m * river.length_m / 100.0).round() as usize;
        for _ in 0..count {
            let tree_index = bank_trees[rng.random_range(0..bank_trees.len())];
            let tree = &self.trees[tree_index as usize];
            let height = rng.random_range(3.0..8.0);
            let along = (height - tree.base.z) / tree.axis.z.max(0.3);
            if along <= 0.5 || along >= tree.trunk_length_m + tree.canopy_radius_v_m * 0.5 {
                continue;
            }
            let start = tree.base + tree.axis * along;
            let c = river.project(start.xy());
            let h = river.heading_at(c.s_m) + rng.random_range(-0.5..0.5);
            let inward = -c.lateral_m.signum() * Vector2::new(-h.sin(), h.cos());
            let radius = rng.random_range(0.025..0.06);
            let slope = rng.random_range(-0.15..0.12);
            // Grow outward until the next step would enter the corridor (or 9 m).
            let mut length = 0.0;
            let mut end = start;
            while length < 9.0 {
                let next_len = length + 0.25;
                let next = start + Vector3::new(inward.x, inward.y, slope) * next_len;
                let shape = Shape::Capsule {
                    a: start,
                    b: next,
                    radius,
                };
                if intrudes_corridor(river, &shape) {
                    break;
                }
                (length, end) = (next_len, next);
            }
            // Keep only branches that reach over the water.
            let tip = river.project(end.xy());
            if length < 1.5 || tip.lateral_m.abs() > river.width_at(tip.s_m) * 0.5 {
                continue;
            }
            let end = start + (end - start) * rng.random_range(0.75..1.0);
            self.branches.push(Branch {
                tree: tree_index,
                start,
                end,
                radius_m: radius,
            });
        }
    }

    fn plant_bushes(
        &mut self,
        river: &River,
        terrain: &Terrain,
        params: &VegetationParams,
        rng: &mut ChaCha8Rng,
    ) {
        for side in [-1.0f32, 1.0] {
            let count = (params.bushes_per_100m * (river.length_m + 30.0) / 100.0).round() as usize;
            for _ in 0..count {
                let s = rng.random_range(-15.0..river.length_m + 15.0);
                let lateral = side * (river.width_at(s) * 0.5 + rng.random_range(0.8..6.0));
                let xy = river.point_in_world(s, lateral);
                let c = river.project(xy);
                if c.lateral_m.abs() < river.width_at(c.s_m) * 0.5 + 0.5 {
                    continue;
                }
                let z = terrain.height(river, &c, xy.x, xy.y);
                let radius_v = rng.random_range(0.5..1.1);
                self.bushes.push(Bush {
                    centre: Vector3::new(xy.x, xy.y, z + radius_v * 0.6),
                    radius_h_m: rng.random_range(0.6..1.4),
                    radius_v_m: radius_v,
                });
            }
        }
    }

    /// All collision obstacles: each tree's trunk and canopy, each bush, each branch.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        let mut out =
            Vec::with_capacity(self.trees.len() * 2 + self.bushes.len() + self.branches.len());
        for (i, t) in self.trees.iter().enumerate() {
            for (kind, shape) in t.shapes() {
                out.push(Obstacle {
                    kind,
                    shape,
                    owner: i as u32,
                });
            }
        }
        for (i, b) in self.bushes.iter().enumerate() {
            out.push(Obstacle {
                kind: ObstacleKind::Bush,
                shape: Shape::Ellipsoid {
                    centre: b.centre,
                    radius_h: b.radius_h_m,
                    radius_v: b.radius_v_m,
                },
                owner: i as u32,
            });
        }
        for b in &self.branches {
            out.push(Obstacle {
                kind: ObstacleKind::Branch,
                shape: Shape::Capsule {
                    a: b.start,
                    b: b.end,
                    radius: b.radius_m,
                },
                owner: b.tree,
            });
        }
        out
    }
}
