//! The study's test flights of a controller (Fig. 10, 12, 13, 16–19, 21 and Table 4): trials
//! alone from the test map's start, random starts watched by a pilot, the three lights and
//! the heights, and a training map; the same for a group's controller and a user's.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::Scale;
use super::scale::seeded;
use crate::camera::Camera;
use crate::dagger::{DaggerError, TimedCamera};
use crate::episode::{EpisodeConfig, Event, FlightMetrics, OnFailure, Start};
use crate::flight::FlightParams;
use crate::pilot::{Pilot, PilotProfile};
use crate::policy::Controller;
use crate::runner::{EachStep, FlightRun, HookError, RecordInto, StepView};
use crate::world::{Light, World, resolve};

/// The map the teach-and-repeat baseline is taught on (the paper's: map3, 263 m).
pub const TEACH_MAP: &str = "map3";

/// Where a test flight failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureSpot {
    /// The flight (`trial0`, `random2`, `light-dark-0`, …).
    pub flight: String,
    /// Position, m.
    pub xy: [f32; 2],
    /// Progress along the river, m.
    pub progress_m: f32,
    /// Causes (`hard_hit`, `branch`, `in_shadow`, …) or `takeover`.
    pub tags: Vec<String>,
}

/// What a controller's test flights measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestFlights {
    /// Fig. 12: distance before the first crash, per trial from the test map's start, m.
    pub trials_m: Vec<f32>,
    /// The first trial's path on the test map, every fifth step, `[x, y]` m (Fig. 10).
    pub trial_path: Vec<[f32; 2]>,
    /// Fig. 13: flights from random starts, the pilot watching (takeovers are failures).
    pub random_starts: Vec<FlightMetrics>,
    /// Table 4: mean processing time per frame over the test flights, ms.
    pub processing_ms: Option<f32>,
    /// Fig. 16: the test map under each light, the pilot watching: one entry per flight.
    pub lights: Vec<(String, Vec<FlightMetrics>)>,
    /// Fig. 17: the test map at each height, leaving the river counted as a failure.
    pub heights: Vec<(f32, Vec<FlightMetrics>)>,
    /// Fig. 18: distance before the first crash on `TEACH_MAP` from its start, m.
    pub training_map_m: f32,
    /// Fig. 19: `(pilot, model)` commands over the random-start flights, deg/s.
    pub commands: Vec<[f32; 2]>,
    /// The test map's river length, m.
    pub test_map_length_m: f32,
    /// Fig. 21: where the test flights on the test map failed.
    pub test_failures: Vec<FailureSpot>,
}

/// Flies `agent` (a fresh one per flight) through the study's test flights, `watcher`
/// watching where the protocol has a pilot watch.
pub(super) fn fly_tests(
    scale: &Scale,
    study_seed: u32,
    agent: &dyn Fn() -> Result<Box<dyn Controller>, DaggerError>,
    watcher: &PilotProfile,
    tester: &mut Tester<'_>,
) -> Result<TestFlights, DaggerError> {
    let test_spec = resolve(&scale.test_map)?;
    let test = World::generate(&test_spec);
    let flight = FlightParams::default();
    let dt = flight.control_dt_s;
    let alone = |seed: u64, steps: usize| EpisodeConfig {
        seed,
        start: Start::RiverStart,
        on_failure: OnFailure::Stop,
        max_time_s: Some(steps as f32 * dt - dt / 2.0),
        measure_clearance: false,
        ..EpisodeConfig::default()
    };
    let watched = |seed: u64, start: Start, steps: usize| EpisodeConfig {
        start,
        on_failure: OnFailure::Respawn,
        ..alone(seed, steps)
    };
    let seed = |s: u64| seeded(study_seed, s);
    let mut test_failures = Vec::new();
    let mut trials_m = Vec::new();
    let mut trial_path = Vec::new();
    for t in 0..scale.trials {
        let f = tester.fly(
            &test,
            &scale.test_map,
            alone(seed(t as u64), scale.trial_steps),
            agent()?,
            None,
            &format!("trial{t}"),
        )?;
        trials_m.push(f.metrics.distance_before_first_failure_m);
        test_failures.extend(f.failures);
        if t == 0 {
            trial_path = f
                .positions
                .iter()
                .step_by(5)
                .map(|p| [p[0], p[1]])
                .collect();
        }
    }
    // The pilot watches the test flights below (takeovers count as failures).
    let mut watched_flight = |world: &World, cfg: EpisodeConfig, id: &str| {
        let pilot = Pilot::new(watcher.clone(), cfg.seed);
        tester.fly(world, &scale.test_map, cfg, agent()?, Some(pilot), id)
    };
    let mut random = Vec::new();
    let mut commands = Vec::new();
    for r in 0..scale.random_starts {
        let cfg = watched(seed(100 + r as u64), Start::Random, scale.eval_steps);
        let f = watched_flight(&test, cfg, &format!("random{r}"))?;
        random.push(f.metrics);
        commands.extend(f.commands);
        test_failures.extend(f.failures);
    }
    let mut lights = Vec::new();
    for light in [Light::Dark, Light::Normal, Light::Bright] {
        let world = World::generate(&crate::world::MapSpec {
            light,
            ..test_spec.clone()
        });
        let name = format!("{light:?}").to_lowercase();
        let mut flights = Vec::new();
        for c in 0..scale.condition_flights {
            let cfg = watched(seed(200 + c as u64), Start::RiverStart, scale.eval_steps);
            let f = watched_flight(&world, cfg, &format!("light-{name}-{c}"))?;
            flights.push(f.metrics);
            test_failures.extend(f.failures);
        }
        lights.push((name, flights));
    }
    let mut heights = Vec::new();
    for &h in &scale.heights_m {
        let mut flights = Vec::new();
        for c in 0..scale.condition_flights {
            let mut cfg = watched(seed(300 + c as u64), Start::RiverStart, scale.eval_steps);
            cfg.flight.height_m = h;
            cfg.rules.leave_river_fails = true;
            let f = watched_flight(&test, cfg, &format!("height-{h}-{c}"))?;
            flights.push(f.metrics);
            test_failures.extend(f.failures);
        }
        heights.push((h, flights));
    }
    let on_training = tester.fly(
        &World::generate(&resolve(TEACH_MAP)?),
        TEACH_MAP,
        alone(seed(0), scale.trial_steps),
        agent()?,
        None,
        "training-map",
    )?;
    let processing_ms = (!tester.processing.is_empty())
        .then(|| tester.processing.iter().sum::<f32>() / tester.processing.len() as f32);
    Ok(TestFlights {
        trials_m,
        trial_path,
        random_starts: random,
        processing_ms,
        lights,
        heights,
        training_map_m: on_training.metrics.distance_before_first_failure_m,
        commands,
        test_map_length_m: test.river.length_m,
        test_failures,
    })
}

/// What an evaluation flight gave.
pub(super) struct TestFlight {
    pub(super) metrics: FlightMetrics,
    /// `(pilot, agent)` commands of the steps where both spoke, deg/s.
    pub(super) commands: Vec<[f32; 2]>,
    /// The UAV's position at each step.
    pub(super) positions: Vec<[f32; 3]>,
    /// Why the agent gave up, if it did.
    pub(super) gave_up: Option<String>,
    /// Where it failed.
    pub(super) failures: Vec<FailureSpot>,
}

/// Flies evaluation flights, optionally keeping each as a recording.
pub(super) struct Tester<'a> {
    pub(super) camera: &'a mut Camera,
    record_dir: Option<std::path::PathBuf>,
    on_step: &'a mut (dyn FnMut() + Send),
    processing: Vec<f32>,
    /// Seconds spent in flights so far, and of them rendering.
    pub(super) flying_s: f64,
    pub(super) render_s: f64,
}

impl<'a> Tester<'a> {
    /// Flies with `camera`, calling `on_step` after each step, keeping each flight as a
    /// recording in `record_dir` when there is one.
    pub(super) fn new(
        camera: &'a mut Camera,
        record_dir: Option<std::path::PathBuf>,
        on_step: &'a mut (dyn FnMut() + Send),
    ) -> Self {
        Self {
            camera,
            record_dir,
            on_step,
            processing: Vec::new(),
            flying_s: 0.0,
            render_s: 0.0,
        }
    }

    /// One flight of `agent` (watched by `pilot`, if any).
    pub(super) fn fly(
        &mut self,
        world: &World,
        map: &str,
        config: EpisodeConfig,
        agent: Box<dyn Controller>,
        pilot: Option<Pilot>,
        id: &str,
    ) -> Result<TestFlight, DaggerError> {
        let name = agent.name().to_string();
        let recording = match &self.record_dir {
            Some(dir) => Some(RecordInto::file(
                dir.join(format!("{id}.rrd")),
                &name,
                self.camera,
                world,
            )?),
            None => None,
        };
        let mut commands = Vec::new();
        let mut positions = Vec::new();
        let mut failures = Vec::new();
        let processing = &mut self.processing;
        let on_step = &mut self.on_step;
        let mut keep = EachStep(|s: &StepView<'_>| -> Result<(), HookError> {
            let r = s.record;
            positions.push(r.position);
            for e in &r.events {
                let (xy, tags) = match e {
                    Event::Failure(f) => (
                        [f.position.x, f.position.y],
                        f.tags().iter().map(|t| t.to_string()).collect(),
                    ),
                    Event::Takeover => ([r.position[0], r.position[1]], vec!["takeover".into()]),
                    _ => continue,
                };
                failures.push(FailureSpot {
                    flight: id.to_string(),
                    xy,
                    progress_m: r.progress_m,
                    tags,
                });
            }
            processing.extend(s.agent.and_then(|a| a.processing_ms()));
            if let (Some(p), Some(a)) = (r.pilot_dps, r.agent_dps) {
                commands.push([p, a]);
            }
            on_step();
            Ok(())
        });
        let started = Instant::now();
        let mut camera = TimedCamera {
            camera: &mut *self.camera,
            seconds: 0.0,
        };
        let mut run = FlightRun::new(world, map, config)
            .agent(agent)
            .sensor(&mut camera)
            .hook(&mut keep);
        if let Some(p) = pilot {
            run = run.pilot(p);
        }
        if let Some(r) = recording {
            run = run.record(r);
        }
        let flown = run.run();
        self.render_s += camera.seconds;
        self.flying_s += started.elapsed().as_secs_f64();
        let flown = flown?;
        Ok(TestFlight {
            metrics: flown.metrics,
            commands,
            positions,
            gave_up: flown.gave_up,
            failures,
        })
    }
}
