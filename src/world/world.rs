//! `World`: a generated riverine map, and the geometric queries flight and pilots need.

use std::hash::{Hash, Hasher};

use nalgebra::{Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::appearance::{Appearance, Lighting, Palette};
use super::obstacle::{Obstacle, ObstacleKind};
use super::params::WorldParams;
use super::river::{River, RiverCoord, bounds};
use super::spatial::ObstacleIndex;
use super::spec::{Light, MapSpec};
use super::terrain::Terrain;
use super::vegetation::Vegetation;

/// A generated world. Immutable once built; shared by reference.
#[derive(Debug, Clone)]
pub struct World {
    /// The spec it was generated from.
    pub spec: MapSpec,
    /// Generation parameters (from the spec's difficulty and theme).
    pub params: WorldParams,
    /// The river.
    pub river: River,
    /// The ground.
    pub terrain: Terrain,
    /// Trees, bushes, branches.
    pub vegetation: Vegetation,
    /// Collision shapes of all vegetation.
    pub obstacles: Vec<Obstacle>,
    /// Colours and lighting.
    pub appearance: Appearance,
    /// Map bounds `(min, max)` in the world frame, metres.
    pub bounds: (Vector2<f32>, Vector2<f32>),
    index: ObstacleIndex,
}

/// What a point touches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Contact {
    /// An obstacle, by index into `World::obstacles`.
    Obstacle(u32),
    /// The ground (a bank or the forest floor rising above the UAV).
    Terrain,
}

/// Distance to the nearest obstacle surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Distance, metres (capped at the query's reach).
    pub distance_m: f32,
    /// Nearest obstacle, if one was within reach.
    pub obstacle: Option<u32>,
}

/// Summary statistics of a world (what `rivernav maps` prints).
#[derive(Debug, Clone, Serialize)]
pub struct MapStats {
    /// River length, metres.
    pub length_m: f32,
    /// Mean water width, metres.
    pub mean_width_m: f32,
    /// Smallest water width, metres.
    pub min_width_m: f32,
    /// Largest curvature, 1/m.
    pub max_curvature_per_m: f32,
    /// Smallest radius of curvature, metres.
    pub min_radius_m: f32,
    /// Number of trees.
    pub trees: usize,
    /// Number of thin overhanging branches.
    pub branches: usize,
    /// Number of bushes.
    pub bushes: usize,
}

/// The light's term in the layout's seed: the light changes only how a map looks, so a map
/// under another light is the same river (the paper's Fig. 15 and 16). It is the term that
/// normal light had when the light also seeded the layout (until 2026-12-22), so every
/// normal-light map keeps its layout.
const LAYOUT_LIGHT: u64 = Light::Normal as u64;

impl World {
    /// Generates the world of a spec (deterministic: same spec, same world, bit for bit;
    /// the light changes the look only).
    pub fn generate(spec: &MapSpec) -> Self {
        let params = WorldParams::new(spec.difficulty, spec.theme);
        let salt = (spec.difficulty as u64) << 8 | (spec.theme as u64) << 4 | LAYOUT_LIGHT;
        let mut rng =
            ChaCha8Rng::seed_from_u64(spec.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ salt);
        // Reject rivers that fold back within reach of themselves (rare; deterministic).
        let mut river = River::generate(spec.length_m, &params.river, &mut rng);
        for _ in 0..20 {
            if river.min_self_distance() > params.river.width_m.1 + 60.0 {
                break;
            }
            river = River::generate(spec.length_m, &params.river, &mut rng);
        }
        let terrain = Terrain {
            params: params.terrain.clone(),
            seed: rng.random(),
        };
        let vegetation =
            Vegetation::plant(&river, &terrain, &params.vegetation, spec.theme, &mut rng);
        let azimuth = rng.random_range(0.0..std::f32::consts::TAU);
        Self::assemble(spec.clone(), params, river, terrain, vegetation, azimuth)
    }

    /// Builds a world from hand-made parts (tests and examples use this for scenes such as
    /// a straight river with one tree dead ahead) and indexes its obstacles.
    pub fn assemble(
        spec: MapSpec,
        params: WorldParams,
        river: River,
        terrain: Terrain,
        vegetation: Vegetation,
        sun_azimuth_rad: f32,
    ) -> Self {
        let obstacles = vegetation.obstacles();
        let (lo, hi) = bounds(&river.points);
        let margin = Vector2::repeat(60.0);
        let (lo, hi) = (lo - margin, hi + margin);
        let index = ObstacleIndex::new(&obstacles, lo, hi);
        World {
            appearance: Appearance {
                palette: Palette::of(spec.theme),
                lighting: Lighting::of(spec.light, sun_azimuth_rad),
            },
            spec,
            params,
            river,
            terrain,
            vegetation,
            obstacles,
            bounds: (lo, hi),
            index,
        }
    }

    /// Rebuilds the obstacle list and index after `vegetation` was edited by hand.
    pub fn reindex(&mut self) {
        self.obstacles = self.vegetation.obstacles();
        self.index = ObstacleIndex::new(&self.obstacles, self.bounds.0, self.bounds.1);
    }

    /// Ground height at a world point whose river coordinates are known, metres.
    pub fn ground_height(&self, xy: Vector2<f32>, coord: &RiverCoord) -> f32 {
        self.terrain.height(&self.river, coord, xy.x, xy.y)
    }

    /// Ground height at any world point, metres (projects onto the river first).
    pub fn ground_height_at(&self, xy: Vector2<f32>) -> f32 {
        let c = self.river.project(xy);
        self.ground_height(xy, &c)
    }

    /// What a sphere of `radius_m` at `p` touches, if anything; `coord` is `p`'s river coordinate.
    pub fn contact(&self, p: &Vector3<f32>, radius_m: f32, coord: &RiverCoord) -> Option<Contact> {
        for &i in self.index.near(p.xy()) {
            if self.obstacles[i as usize].shape.distance(p) < radius_m {
                return Some(Contact::Obstacle(i));
            }
        }
        if self.ground_height(p.xy(), coord) > p.z - radius_m {
            return Some(Contact::Terrain);
        }
        None
    }

    /// Whether vegetation stands between `p` and the sun: a march towards the sun, from
    /// 1 m off `p` (so that an obstacle touching `p` does not count) up to 40 m, in 0.5 m
    /// steps, meets an obstacle.
    pub fn shaded(&self, p: &Vector3<f32>) -> bool {
        let sun = self.appearance.lighting.sun_dir;
        (2..=80).any(|k| {
            let q = p + sun * (0.5 * k as f32);
            self.index
                .near(q.xy())
                .iter()
                .any(|&i| self.obstacles[i as usize].shape.distance(&q) < 0.0)
        })
    }

    /// Distance from `p` to the nearest obstacle surface, up to `reach_m`.
    pub fn clearance(&self, p: &Vector3<f32>, reach_m: f32) -> Clearance {
        let mut best = Clearance {
            distance_m: reach_m,
            obstacle: None,
        };
        self.index.for_each_within(p.xy(), reach_m, |i| {
            let d = self.obstacles[i as usize].shape.distance(p);
            if d < best.distance_m {
                best = Clearance {
                    distance_m: d,
                    obstacle: Some(i),
                };
            }
        });
        best
    }

    /// The kind of an obstacle.
    pub fn obstacle_kind(&self, id: u32) -> ObstacleKind {
        self.obstacles[id as usize].kind
    }

    /// Summary statistics.
    pub fn stats(&self) -> MapStats {
        let range = self.river.flown_range();
        let k = self.river.max_curvature();
        MapStats {
            length_m: self.river.length_m,
            mean_width_m: self.river.mean_width(),
            min_width_m: self.river.width[range]
                .iter()
                .fold(f32::INFINITY, |m, w| m.min(*w)),
            max_curvature_per_m: k,
            min_radius_m: 1.0 / k.max(1e-6),
            trees: self.vegetation.trees.len(),
            branches: self.vegetation.branches.len(),
            bushes: self.vegetation.bushes.len(),
        }
    }

    /// A hash of every generated number, for determinism checks.
    pub fn fingerprint(&self) -> u64 {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        let mut put = |v: f32| v.to_bits().hash(&mut h);
        for p in &self.river.points {
            put(p.x);
            put(p.y);
        }
        self.river.width.iter().for_each(|w| put(*w));
        for o in &self.obstacles {
            let [a, b, c, d] = o.shape.footprint();
            [a, b, c, d].into_iter().for_each(&mut put);
            let (z0, z1) = o.shape.height_range();
            put(z0);
            put(z1);
        }
        put(self.terrain.seed as f32);
        h.finish()
    }
}
