//! The behavioural-cloning baseline: each controller (the shipped weights, trained on
//! expert demonstrations from map1–map6 by `rivernav train`) flies alone from the start of
//! each map until its first failure; the distance before it, per map and controller.

use std::fmt::Write as _;

use serde::Serialize;

use crate::episode::{EpisodeConfig, Start};
use crate::policy::ControllerSpec;
use crate::runner::{RunError, Scenario};
use crate::world::{SpecError, World, resolve};

/// One flight of the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaselineTrial {
    /// The map.
    pub map: String,
    /// The controller.
    pub controller: String,
    /// The trial, from 0.
    pub trial: u64,
    /// `start` (the river's start) or `random` (seeded by the trial).
    pub start: String,
    /// Distance flown before the first failure (the whole flight if none), m.
    pub distance_m: f32,
    /// The first failure's cause, `end` when the river's end was reached, else `stopped`.
    pub outcome: String,
    /// The map's river length, m.
    pub map_length_m: f32,
}

/// Why the baseline could not be flown.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    /// A map could not be resolved.
    #[error(transparent)]
    Map(#[from] SpecError),
    /// A flight failed.
    #[error("{controller} on {map}")]
    Flight {
        /// The controller.
        controller: String,
        /// The map.
        map: String,
        /// Why.
        #[source]
        source: Box<RunError>,
    },
}

/// Flies every controller on every map `trials` times (the first from the river's start,
/// the others from random starts seeded by the trial); `on_flight(flown, controller, map)`
/// is called before each flight, with the number of flights flown so far.
pub fn fly_baseline(
    controllers: &[ControllerSpec],
    maps: &[String],
    trials: u64,
    on_flight: &mut dyn FnMut(usize, &ControllerSpec, &str),
) -> Result<Vec<BaselineTrial>, BaselineError> {
    let mut out = Vec::new();
    for map in maps {
        let world = World::generate(&resolve(map)?);
        let length = world.river.length_m;
        let mut scenario = Scenario::new(map, world, EpisodeConfig::default(), None);
        for trial in 0..trials {
            let start = if trial == 0 { "start" } else { "random" };
            scenario.config = EpisodeConfig {
                seed: trial,
                start: if trial == 0 {
                    Start::RiverStart
                } else {
                    Start::Random
                },
                ..EpisodeConfig::default()
            };
            for c in controllers {
                on_flight(out.len(), c, map);
                let s = scenario
                    .fly(Some(c), None, Vec::new())
                    .map_err(|source| BaselineError::Flight {
                        controller: c.id(),
                        map: map.clone(),
                        source: Box::new(source),
                    })?
                    .summary;
                out.push(BaselineTrial {
                    map: map.clone(),
                    controller: c.id(),
                    trial,
                    start: start.into(),
                    distance_m: s.distance_before_first_failure_m,
                    outcome: match s.failures.first() {
                        Some(f) => f.cause.name().to_string(),
                        None if s.finished => "end".into(),
                        None => "stopped".into(),
                    },
                    map_length_m: length,
                });
            }
        }
    }
    Ok(out)
}

/// The table: one row per map, one column per controller; each cell the distance before
/// the first failure (mean over trials when there are several) and the first trial's outcome.
pub fn baseline_table(
    controllers: &[ControllerSpec],
    maps: &[String],
    trials: u64,
    flown: &[BaselineTrial],
) -> String {
    let names: Vec<String> = controllers.iter().map(ControllerSpec::id).collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Distance before the first failure (m), controller flying alone{}\n",
        if trials > 1 {
            format!(", mean of {trials} trials (first from the start)")
        } else {
            " from the river's start".into()
        }
    );
    let _ = writeln!(s, "| map | length (m) | {} |", names.join(" | "));
    let _ = writeln!(s, "|---|---:|{}", "---:|".repeat(names.len()));
    for map in maps {
        let length = flown
            .iter()
            .find(|t| &t.map == map)
            .map_or(0.0, |t| t.map_length_m);
        let cells: Vec<String> = names
            .iter()
            .map(|c| {
                let ts: Vec<&BaselineTrial> = flown
                    .iter()
                    .filter(|t| &t.map == map && t.controller == *c)
                    .collect();
                let mean = ts.iter().map(|t| t.distance_m).sum::<f32>() / ts.len().max(1) as f32;
                let outcome = ts.first().map_or("", |t| t.outcome.as_str());
                format!("{mean:.1} ({outcome})")
            })
            .collect();
        let _ = writeln!(s, "| {map} | {length:.0} | {} |", cells.join(" | "));
    }
    s
}
