//! What a flight is set up with: where it starts, what happens after a failure, the
//! parameters and rules, and the metadata that lets a recording re-simulate it.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::failure::FailureRules;
use crate::flight::FlightParams;
use crate::policy::ControllerSpec;

/// Where a flight starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// At the river's start (2 m downstream of it), in the corridor's middle.
    RiverStart,
    /// At a seeded random point in the first 70 % of the river (`random_start_m`).
    Random,
    /// At a given progress along the river, m.
    At(f32),
}

/// A random start, `u` (in [0, 1)) of the way through the first 70 % of a river of
/// `length_m`, from 5 m on, m. Every random start (`Start::Random`, DAgger's units, the
/// demonstrations) is drawn through here.
pub fn random_start_m(length_m: f32, u: f32) -> f32 {
    5.0 + u * (0.7 * length_m - 5.0).max(0.0)
}

impl Start {
    /// The progress along a river of `length_m` where the flight starts, m (`Random`
    /// draws from `rng`).
    pub fn progress_m(self, length_m: f32, rng: &mut impl Rng) -> f32 {
        match self {
            Start::RiverStart => 2.0,
            Start::Random => random_start_m(length_m, rng.random_range(0.0..1.0)),
            Start::At(s) => s.clamp(0.0, length_m),
        }
    }
}

/// What happens after a failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnFailure {
    /// The flight ends.
    Stop,
    /// The UAV is put back in the corridor 1 m further on, and the flight goes on.
    Respawn,
}

/// Everything an episode needs besides the world and who flies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeConfig {
    /// Flight parameters.
    pub flight: FlightParams,
    /// Failure rules.
    pub rules: FailureRules,
    /// Start position.
    pub start: Start,
    /// Seed of altitude noise, random starts and pilot noise.
    pub seed: u64,
    /// Time limit, s (default: three times the river's length at the set speed).
    pub max_time_s: Option<f32>,
    /// After a failure (default: stop).
    pub on_failure: OnFailure,
    /// Whether each step measures the clearance to the nearest obstacle for its record
    /// (default: true; the simulation itself does not need it).
    pub measure_clearance: bool,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            flight: FlightParams::default(),
            rules: FailureRules::default(),
            start: Start::RiverStart,
            seed: 0,
            max_time_s: None,
            on_failure: OnFailure::Stop,
            measure_clearance: true,
        }
    }
}

/// Everything needed to re-simulate a flight exactly (written into recordings).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FlightMeta {
    /// rivernav version that flew it.
    pub rivernav_version: String,
    /// Map as given (catalogue name or spec).
    pub map: String,
    /// Full map spec (difficulty, theme, light, length, seed).
    pub map_spec: crate::world::MapSpec,
    /// Episode configuration (flight parameters, rules, start, seed).
    pub config: EpisodeConfig,
    /// Controller name, if an agent flew.
    pub controller: Option<String>,
    /// The controller as `--controller` names it, with its weights or model file (absolute),
    /// when it was built from the registry (recordings before 0.2 lack it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_spec: Option<ControllerSpec>,
    /// SHA-256 of the controller's weights file, if it has one.
    pub weights_sha256: Option<String>,
    /// Pilot profile, if a pilot flew or watched.
    pub pilot: Option<crate::pilot::PilotProfile>,
    /// A person steered it in the live app (their commands are recorded, not re-simulated).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub person: bool,
    /// It is a branch of another flight, re-flown from a step by someone else.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub branch: Option<BranchMeta>,
}

/// Who flew a branch, from which step.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BranchMeta {
    /// The first step the successor flew.
    pub at_step: u64,
    /// Its controller's name, when a controller took over.
    pub controller: Option<String>,
    /// That controller as `--controller` names it.
    pub controller_spec: Option<ControllerSpec>,
    /// SHA-256 of its weights.
    pub weights_sha256: Option<String>,
    /// The pilot, when a pilot took over alone.
    pub pilot: Option<crate::pilot::PilotProfile>,
    /// A person took over at the stick (the live app).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub person: bool,
}

impl FlightMeta {
    /// The metadata of a flight over `map` (as given), generated as `map_spec`, under
    /// `config`, that nobody flies yet (the runner fills in who does).
    pub fn new(map: &str, map_spec: &crate::world::MapSpec, config: &EpisodeConfig) -> Self {
        Self {
            rivernav_version: crate::VERSION.into(),
            map: map.to_string(),
            map_spec: map_spec.clone(),
            config: config.clone(),
            controller: None,
            controller_spec: None,
            weights_sha256: None,
            pilot: None,
            person: false,
            branch: None,
        }
    }
}
