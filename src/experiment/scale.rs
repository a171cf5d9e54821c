//! How big a study is: `quick` (minutes, for CI) or `paper` (the full protocol), and the
//! users' own controllers it also tests.

use serde::{Deserialize, Serialize};

use crate::files::{FileError, sha256_file};
use crate::pilot::PilotProfile;
use crate::policy::{ControllerKind, ControllerSpec};
use crate::world::TRAINING_MAPS;

/// A controller of the user's that the study puts through its test flights beside the
/// groups' (not trained: flown as given).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Guest {
    /// The controller (`onnx:MODEL.onnx`, or a built-in kind with its shipped weights).
    pub spec: ControllerSpec,
    /// The SHA-256 of its model or weights file (none: shipped weights), so that a resumed
    /// or merged study refuses a changed model.
    pub sha256: Option<String>,
}

impl Guest {
    /// `spec`, with its file's hash.
    pub fn of(spec: ControllerSpec) -> Result<Self, FileError> {
        let sha256 = spec.weights.as_deref().map(sha256_file).transpose()?;
        Ok(Self { spec, sha256 })
    }
}

/// The study's size. Everything a unit does follows from it and the unit's name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scale {
    /// `quick` or `paper`.
    pub name: String,
    /// Pilots per group (the paper: 5, one group per controller type).
    pub pilots_per_group: u32,
    /// Training maps.
    pub maps: Vec<String>,
    /// DAgger iterations after the demonstrations (the paper: 3).
    pub iterations: u32,
    /// Control steps per training flight.
    pub steps_per_flight: usize,
    /// Camera size, pixels.
    pub camera_size: [u32; 2],
    /// The novel test map.
    pub test_map: String,
    /// Fig. 12: trials from the test map's start.
    pub trials: usize,
    /// Fig. 12 and Fig. 18: steps per trial at most (the river's length at 2 m/s is
    /// ~1,150 steps).
    pub trial_steps: usize,
    /// Fig. 13: flights from random starts.
    pub random_starts: usize,
    /// Fig. 13, 16, 17: steps per flight.
    pub eval_steps: usize,
    /// Fig. 17: flight heights, m.
    pub heights_m: Vec<f32>,
    /// Fig. 16, 17: flights per light and per height, each from its own seed.
    #[serde(default = "one")]
    pub condition_flights: usize,
    /// Each DAgger iteration starts from fresh random places, the same for every pilot of
    /// a study seed (common random numbers); else each pilot flies its own fixed stretch.
    #[serde(default)]
    pub fresh_starts: bool,
    /// Independent repetitions of the whole study (pilot jitter, starts, training
    /// initialisation and test seeds all change with the study seed).
    #[serde(default = "one_u32")]
    pub study_seeds: u32,
    /// The users' controllers flown through the test flights (units `guest-1`, …).
    #[serde(default)]
    pub guests: Vec<Guest>,
}

fn one() -> usize {
    1
}

fn one_u32() -> u32 {
    1
}

impl Scale {
    /// `smoke`, `quick` or `paper`.
    pub fn named(name: &str) -> Option<Self> {
        match name {
            "smoke" => Some(Self::smoke()),
            "quick" => Some(Self::quick()),
            "paper" => Some(Self::paper()),
            _ => None,
        }
    }

    /// Seconds: one pilot per group, two maps, one iteration, tiny flights. For checking
    /// the plumbing (shards, merge, resume), not for numbers.
    pub fn smoke() -> Self {
        Self {
            name: "smoke".into(),
            pilots_per_group: 1,
            maps: vec!["map1".into(), "map5".into()],
            iterations: 1,
            steps_per_flight: 30,
            camera_size: [128, 96],
            test_map: "novel1".into(),
            trials: 1,
            trial_steps: 40,
            random_starts: 1,
            eval_steps: 30,
            heights_m: vec![5.0, 9.0],
            condition_flights: 1,
            fresh_starts: true,
            study_seeds: 1,
            guests: Vec::new(),
        }
    }

    /// A few minutes on 2 cores: two pilots per group, one map per difficulty, short
    /// flights, a small camera.
    pub fn quick() -> Self {
        Self {
            name: "quick".into(),
            pilots_per_group: 2,
            maps: vec!["map1".into(), "map3".into(), "map5".into()],
            iterations: 2,
            steps_per_flight: 60,
            camera_size: [160, 120],
            test_map: "novel1".into(),
            trials: 2,
            trial_steps: 150,
            random_starts: 1,
            eval_steps: 80,
            heights_m: vec![3.0, 5.0, 7.0, 9.0],
            condition_flights: 2,
            fresh_starts: true,
            study_seeds: 1,
            guests: Vec::new(),
        }
    }

    /// The paper's protocol: 15 pilots, the six training maps flown whole (≈ 1,250 steps)
    /// from fresh starts, 3 iterations, 5 trials, and test flights the length of the test
    /// map (no ceiling), 5 per condition.
    pub fn paper() -> Self {
        Self {
            name: "paper".into(),
            pilots_per_group: 5,
            maps: TRAINING_MAPS.map(String::from).to_vec(),
            iterations: 3,
            steps_per_flight: 1250,
            camera_size: [320, 240],
            test_map: "novel1".into(),
            trials: 5,
            trial_steps: 1250,
            random_starts: 5,
            eval_steps: 1250,
            heights_m: vec![3.0, 5.0, 7.0, 9.0],
            condition_flights: 5,
            fresh_starts: true,
            study_seeds: 1,
            guests: Vec::new(),
        }
    }

    /// The Table 2 pilot numbers of the study: the first `pilots_per_group` of each group.
    pub fn pilots(&self) -> Vec<u32> {
        (0..3)
            .flat_map(|g| (1..=self.pilots_per_group.min(5)).map(move |i| g * 5 + i))
            .collect()
    }

    /// This study (stored in a folder) with the `given` study's guests that it lacks added
    /// after its own, when the two differ in nothing else; none when they do, or when a
    /// guest of the same controller has a changed model file.
    pub fn with_new_guests(&self, given: &Scale) -> Option<Scale> {
        let bare = |s: &Scale| Scale {
            guests: Vec::new(),
            ..s.clone()
        };
        if bare(self) != bare(given) {
            return None;
        }
        let mut joined = self.clone();
        for guest in &given.guests {
            match joined.guests.iter().find(|g| g.spec == guest.spec) {
                Some(same) if same == guest => {}
                Some(_) => return None,
                None => joined.guests.push(guest.clone()),
            }
        }
        Some(joined)
    }

    /// The study's independent units, in order: one per pilot, then the teach-and-repeat
    /// baseline, the map similarity and one per guest controller; with several study
    /// seeds, each is `seedS/UNIT`.
    pub fn units(&self) -> Vec<String> {
        let one: Vec<String> = self
            .pilots()
            .iter()
            .map(|p| format!("pilot{p}"))
            .chain(["teach-repeat".to_string(), "similarity".to_string()])
            .chain((1..=self.guests.len()).map(|g| format!("guest-{g}")))
            .collect();
        match self.study_seeds {
            0 | 1 => one,
            n => (1..=n)
                .flat_map(|s| one.iter().map(move |u| format!("seed{s}/{u}")))
                .collect(),
        }
    }
}

/// Seeds of a study seed's flights: seed 1 keeps the numbers of a one-seed study.
pub(super) fn seeded(study_seed: u32, seed: u64) -> u64 {
    seed + 10_000 * u64::from(study_seed.saturating_sub(1))
}

/// A unit's name split into its study seed (1 without a `seedS/` prefix) and the unit.
pub fn split_unit(name: &str) -> (u32, &str) {
    name.strip_prefix("seed")
        .and_then(|rest| rest.split_once('/'))
        .and_then(|(s, unit)| Some((s.parse().ok()?, unit)))
        .unwrap_or((1, name))
}

/// The controller that Table 2's group of `pilot` (groups 1–3) trains.
pub fn group_controller(pilot: u32) -> ControllerKind {
    match PilotProfile::group_of(pilot) {
        Some(1) => ControllerKind::Ridge,
        Some(2) => ControllerKind::E2e,
        _ => ControllerKind::Vae,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stored_study_takes_new_guests_after_its_own_and_nothing_else() {
        let guest = |name: &str| Guest::of(ControllerSpec::parse(name).unwrap()).unwrap();
        let mut stored = Scale::smoke();
        stored.guests = vec![guest("straight")];
        let mut given = Scale::smoke();
        given.guests = vec![guest("ridge"), guest("straight"), guest("ridge")];
        let joined = stored.with_new_guests(&given).unwrap();
        assert_eq!(joined.guests, [guest("straight"), guest("ridge")]);
        // Given none, or the same: the stored study as it is.
        assert_eq!(stored.with_new_guests(&Scale::smoke()).unwrap(), stored);
        // A changed model under the same controller, or another scale, is another study.
        let mut changed = stored.clone();
        changed.guests[0].sha256 = Some("0".repeat(64));
        assert!(stored.with_new_guests(&changed).is_none());
        let mut other = given.clone();
        other.iterations += 1;
        assert!(stored.with_new_guests(&other).is_none());
    }

    #[test]
    fn several_study_seeds_repeat_every_unit_under_its_seed() {
        let mut s = Scale::smoke();
        assert_eq!(s.units().len(), 5);
        s.study_seeds = 3;
        let units = s.units();
        assert_eq!(units.len(), 15);
        assert_eq!(units[5], "seed2/pilot1");
        assert_eq!(split_unit(&units[5]), (2, "pilot1"));
        assert_eq!(split_unit("teach-repeat"), (1, "teach-repeat"));
        s.guests = vec![Guest::of(ControllerSpec::parse("straight").unwrap()).unwrap()];
        assert_eq!(s.units().len(), 18);
        assert_eq!(s.units()[5], "seed1/guest-1");
    }
}
