//! Riverine worlds: map specs, the river, terrain, vegetation, the catalogue and the
//! spatial queries everything else stands on. Knows nothing of rendering, learning or I/O.

mod appearance;
mod catalogue;
mod noise;
mod obstacle;
mod params;
mod river;
mod spatial;
mod spec;
mod terrain;
mod vegetation;
#[allow(clippy::module_inception)]
mod world;

pub use appearance::{Appearance, Lighting, Palette, Rgb};
pub use catalogue::{CatalogueEntry, TRAINING_MAPS, catalogue, resolve};
pub use obstacle::{Obstacle, ObstacleKind, Shape};
pub use params::{RiverParams, TerrainParams, VegetationParams, WorldParams};
pub use river::{River, RiverCoord, SAMPLE_STEP_M, smoothstep};
pub use spatial::ObstacleIndex;
pub use spec::{Difficulty, Light, MapSpec, SpecError, Theme};
pub use terrain::{Ground, Terrain};
pub use vegetation::{Branch, Bush, Species, Tree, Vegetation, intrudes_corridor};
pub use world::{Clearance, Contact, MapStats, World};
