//! How big a study is: `quick` (minutes, for CI) or `paper` (the full protocol).

use serde::{Deserialize, Serialize};

use crate::world::TRAINING_MAPS;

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
        }
    }

    /// The paper's protocol: 15 pilots, the six training maps, 3 iterations, 5 trials.
    pub fn paper() -> Self {
        Self {
            name: "paper".into(),
            pilots_per_group: 5,
            maps: TRAINING_MAPS.map(String::from).to_vec(),
            iterations: 3,
            steps_per_flight: 400,
            camera_size: [320, 240],
            test_map: "novel1".into(),
            trials: 5,
            trial_steps: 1200,
            random_starts: 3,
            eval_steps: 400,
            heights_m: vec![3.0, 5.0, 7.0, 9.0],
        }
    }

    /// The Table 2 pilot numbers of the study: the first `pilots_per_group` of each group.
    pub fn pilots(&self) -> Vec<u32> {
        (0..3)
            .flat_map(|g| (1..=self.pilots_per_group.min(5)).map(move |i| g * 5 + i))
            .collect()
    }

    /// The study's independent units, in order: one per pilot, then the teach-and-repeat
    /// baseline and the map similarity.
    pub fn units(&self) -> Vec<String> {
        self.pilots()
            .iter()
            .map(|p| format!("pilot{p}"))
            .chain(["teach-repeat".to_string(), "similarity".to_string()])
            .collect()
    }
}
