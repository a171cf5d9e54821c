//! Failure and success checks: collisions with vegetation and terrain, optionally leaving
//! the river corridor, and reaching the river's end. Each failure carries its cause.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::flight::{FlightParams, FlightState};
use crate::world::{Contact, ObstacleKind, RiverCoord, World};

/// Why a flight failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureCause {
    /// Hit a tree trunk.
    Trunk,
    /// Flew into a canopy.
    Canopy,
    /// Hit a bush.
    Bush,
    /// Hit a thin overhanging branch.
    Branch,
    /// Hit a bank or the rising forest floor.
    Bank,
    /// Left the water (counted only where the rules say so).
    LeftRiver,
}

impl FailureCause {
    /// Every cause.
    pub const ALL: [FailureCause; 6] = [
        FailureCause::Trunk,
        FailureCause::Canopy,
        FailureCause::Bush,
        FailureCause::Branch,
        FailureCause::Bank,
        FailureCause::LeftRiver,
    ];

    /// Its colour in charts and maps.
    pub const fn colour(self) -> [u8; 3] {
        match self {
            FailureCause::Branch => [255, 60, 200],
            FailureCause::Trunk => [150, 90, 40],
            FailureCause::Canopy => [40, 200, 60],
            FailureCause::Bush => [120, 220, 120],
            FailureCause::Bank => [240, 200, 40],
            FailureCause::LeftRiver => [80, 160, 255],
        }
    }

    /// Snake-case name.
    pub const fn name(self) -> &'static str {
        match self {
            FailureCause::Trunk => "trunk",
            FailureCause::Canopy => "canopy",
            FailureCause::Bush => "bush",
            FailureCause::Branch => "branch",
            FailureCause::Bank => "bank",
            FailureCause::LeftRiver => "left_river",
        }
    }
}

/// A failure event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// When, s.
    pub t_s: f32,
    /// Where, world frame, m.
    pub position: Vector3<f32>,
    /// Progress along the river at the time, m.
    pub progress_m: f32,
    /// Cause.
    pub cause: FailureCause,
    /// The obstacle hit, by index into `World::obstacles`.
    pub obstacle: Option<u32>,
    /// Whether the UAV was in the shadow of vegetation (`World::shaded`).
    #[serde(default)]
    pub in_shadow: bool,
    /// Share of the last camera frame that showed water, 0–1 (none without a camera).
    #[serde(default)]
    pub water_in_view: Option<f32>,
}

/// Below this share of water pixels, a frame has "no river in view".
pub const NO_RIVER_IN_VIEW: f32 = 0.02;
/// The tag of a failure with no river in view.
pub const NO_RIVER_IN_VIEW_TAG: &str = "no_river_in_view";
/// The tag of a failure in a tree's shadow.
pub const IN_SHADOW_TAG: &str = "in_shadow";

/// Every tag a failure can carry (`Failure::tags`), in the order hot-spot charts show them:
/// the causes, thin branches first, then the circumstances.
pub const TAGS: [&str; 8] = [
    FailureCause::Branch.name(),
    FailureCause::Trunk.name(),
    FailureCause::Canopy.name(),
    FailureCause::Bush.name(),
    FailureCause::Bank.name(),
    FailureCause::LeftRiver.name(),
    NO_RIVER_IN_VIEW_TAG,
    IN_SHADOW_TAG,
];

/// The colours of `TAGS` in every chart and map: the causes' own, then grey and dark blue
/// for the circumstances.
pub const TAG_COLOURS: [[u8; 3]; 8] = [
    FailureCause::Branch.colour(),
    FailureCause::Trunk.colour(),
    FailureCause::Canopy.colour(),
    FailureCause::Bush.colour(),
    FailureCause::Bank.colour(),
    FailureCause::LeftRiver.colour(),
    [160, 160, 160],
    [60, 60, 140],
];

/// The colour of a tag of `TAGS` (others: black).
pub fn tag_colour(tag: &str) -> [u8; 3] {
    TAGS.iter()
        .position(|t| *t == tag)
        .map_or([0, 0, 0], |i| TAG_COLOURS[i])
}

impl Failure {
    /// The failure's tags for hot-spot statistics: its cause, then `no_river_in_view` and
    /// `in_shadow` where they apply.
    pub fn tags(&self) -> Vec<&'static str> {
        let mut tags = vec![self.cause.name()];
        if self.water_in_view.is_some_and(|w| w < NO_RIVER_IN_VIEW) {
            tags.push(NO_RIVER_IN_VIEW_TAG);
        }
        if self.in_shadow {
            tags.push(IN_SHADOW_TAG);
        }
        tags
    }
}

/// What counts as failure and success.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureRules {
    /// Whether leaving the water counts as a failure (the height experiment, Fig. 17) (default: false).
    pub leave_river_fails: bool,
    /// The flight succeeds this far before the river's end, m (default: 2.0).
    pub finish_margin_m: f32,
}

impl Default for FailureRules {
    fn default() -> Self {
        Self {
            leave_river_fails: false,
            finish_margin_m: 2.0,
        }
    }
}

/// The result of one check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Nothing happened.
    Clear,
    /// The UAV failed.
    Failed(Failure),
    /// The UAV reached the river's end.
    Finished,
}

/// Checks the UAV at `state` (whose river coordinate is `coord`) against the world.
pub fn check(
    world: &World,
    state: &FlightState,
    coord: &RiverCoord,
    flight: &FlightParams,
    rules: &FailureRules,
) -> Verdict {
    let fail = |cause, obstacle| {
        Verdict::Failed(Failure {
            t_s: state.t_s,
            position: state.position,
            progress_m: coord.s_m,
            cause,
            obstacle,
            in_shadow: world.shaded(&state.position),
            water_in_view: None,
        })
    };
    match world.contact(&state.position, flight.radius_m, coord) {
        Some(Contact::Obstacle(id)) => return fail(cause_of(world.obstacle_kind(id)), Some(id)),
        Some(Contact::Terrain) => return fail(FailureCause::Bank, None),
        None => {}
    }
    if rules.leave_river_fails && coord.lateral_m.abs() > world.river.width_at(coord.s_m) * 0.5 {
        return fail(FailureCause::LeftRiver, None);
    }
    if coord.s_m >= world.river.length_m - rules.finish_margin_m {
        return Verdict::Finished;
    }
    Verdict::Clear
}

/// The failure cause for hitting an obstacle of a kind.
pub fn cause_of(kind: ObstacleKind) -> FailureCause {
    match kind {
        ObstacleKind::Trunk => FailureCause::Trunk,
        ObstacleKind::Canopy => FailureCause::Canopy,
        ObstacleKind::Bush => FailureCause::Bush,
        ObstacleKind::Branch => FailureCause::Branch,
    }
}
