//! The study's independent units and what each measures. A pilot unit trains its group's
//! controller with DAgger, then flies the test map (Fig. 12, 13, Table 4), the test map
//! under three lights and four heights (Fig. 16, 17) and a training map (Fig. 18). The
//! teach-and-repeat unit is Fig. 18's baseline; the similarity unit compares the maps.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::Scale;
use crate::camera::Camera;
use crate::dagger::{
    self, DaggerConfig, DaggerError, Learner, Mode, RunOptions, TrainingBudget, weights_dir,
};
use crate::episode::{EpisodeConfig, FlightMetrics, OnFailure, Start, combine};
use crate::eval::{FrameSimilarity, TeachRepeat, compare_maps, teach};
use crate::flight::FlightParams;
use crate::pilot::{Level, Pilot, PilotProfile};
use crate::policy::{Controller, ControllerKind};
use crate::runner::{EachStep, FlightRun, HookError, RecordInto, StepView};
use crate::world::{Light, World, resolve};

/// One DAgger iteration of a pilot, per difficulty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationResult {
    /// The iteration (0: demonstrations).
    pub iteration: u32,
    /// Metrics per difficulty (`easy`, `medium`, `hard`).
    pub by_difficulty: BTreeMap<String, FlightMetrics>,
    /// All maps.
    pub combined: FlightMetrics,
    /// Samples in the aggregate after it.
    pub total_samples: usize,
}

/// What a pilot unit measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PilotResult {
    /// Table 2 number.
    pub pilot: u32,
    /// Its level.
    pub level: Level,
    /// The controller its group trained.
    pub controller: ControllerKind,
    /// The training study (Fig. 11, Table 3).
    pub iterations: Vec<IterationResult>,
    /// Fig. 12: distance before the first crash, per trial from the test map's start, m.
    pub trials_m: Vec<f32>,
    /// Fig. 13: flights from random starts, the pilot watching (takeovers are failures).
    pub random_starts: FlightMetrics,
    /// Table 4: mean processing time per frame over the test flights, ms.
    pub processing_ms: Option<f32>,
    /// Fig. 16: the test map under each light, the pilot watching.
    pub lights: Vec<(String, FlightMetrics)>,
    /// Fig. 17: the test map at each height, leaving the river counted as a failure.
    pub heights: Vec<(f32, FlightMetrics)>,
    /// Fig. 18: distance before the first crash on the first training map from its start, m.
    pub training_map_m: f32,
    /// Fig. 19: `(pilot, model)` commands over the random-start flights, deg/s.
    pub commands: Vec<[f32; 2]>,
    /// The test map's river length, m.
    pub test_map_length_m: f32,
}

/// What the teach-and-repeat unit measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeachRepeatResult {
    /// Keyframes taught.
    pub keyframes: usize,
    /// Distance before the first crash repeating on the taught map, m.
    pub training_map_m: f32,
    /// Mean distance of the repeated path from the taught one, m.
    pub route_error_m: f32,
    /// Distance before the first crash repeating the same route on the test map, m.
    pub test_map_m: f32,
}

/// What the similarity unit measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimilarityResult {
    /// The first training map against the test map.
    pub train_vs_test: Vec<FrameSimilarity>,
    /// The first training map against the second (a reference for "alike").
    pub train_vs_train: Vec<FrameSimilarity>,
}

/// A unit's result, as `units/NAME/result.json` holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "unit", rename_all = "snake_case")]
pub enum UnitResult {
    /// A pilot's training and tests.
    Pilot(PilotResult),
    /// The teach-and-repeat baseline.
    TeachRepeat(TeachRepeatResult),
    /// Map similarity.
    Similarity(SimilarityResult),
}

/// The controller group `g` (1–3) of Table 2 trained.
pub fn group_controller(pilot: u32) -> ControllerKind {
    match PilotProfile::group_of(pilot) {
        Some(1) => ControllerKind::Ridge,
        Some(2) => ControllerKind::E2e,
        _ => ControllerKind::Vae,
    }
}

/// What a unit needs from the study.
pub struct UnitContext<'a> {
    /// The study's size.
    pub scale: &'a Scale,
    /// The unit's folder.
    pub dir: &'a Path,
    /// Keep flights as recordings.
    pub record: bool,
    /// The frozen β-VAE encoder.
    pub encoder: &'a Path,
    /// The camera.
    pub camera: &'a mut Camera,
    /// Called after each control step flown.
    pub on_step: &'a mut (dyn FnMut() + Send),
}

/// Runs unit `name`.
pub fn run_unit(name: &str, cx: &mut UnitContext<'_>) -> Result<UnitResult, DaggerError> {
    match name {
        "teach-repeat" => teach_repeat_unit(cx).map(UnitResult::TeachRepeat),
        "similarity" => similarity_unit(cx).map(UnitResult::Similarity),
        _ => {
            let n = name
                .strip_prefix("pilot")
                .and_then(|n| n.parse().ok())
                .ok_or_else(|| DaggerError::Config(format!("unknown study unit '{name}'")))?;
            pilot_unit(n, cx).map(UnitResult::Pilot)
        }
    }
}

fn pilot_unit(n: u32, cx: &mut UnitContext<'_>) -> Result<PilotResult, DaggerError> {
    let scale = cx.scale;
    let profile = PilotProfile::table2(n)
        .ok_or_else(|| DaggerError::Config(format!("no Table 2 pilot {n}")))?;
    let controller = group_controller(n);
    let learner = Learner::new(controller, cx.encoder, None)?;
    let config = DaggerConfig {
        controller,
        pilot: profile.clone(),
        iterations: scale.iterations,
        mode: Mode::Intervention,
        maps: scale.maps.clone(),
        steps_per_flight: scale.steps_per_flight,
        seed: u64::from(n),
        camera_size: scale.camera_size,
        budget: TrainingBudget::default(),
        encoder_sha256: None,
        trainer: None,
        person: false,
    };
    let dagger_dir = cx.dir.join("dagger");
    let on_step = &mut *cx.on_step;
    let reports = dagger::run(
        &config,
        &RunOptions {
            out: &dagger_dir,
            resume: true,
            record: cx.record,
            encoder: cx.encoder,
            person: None,
        },
        cx.camera,
        &mut |p| {
            if matches!(p, dagger::Progress::Step) {
                on_step();
            }
        },
    )?;
    let difficulty = |map: &str| resolve(map).map(|s| format!("{:?}", s.difficulty).to_lowercase());
    let iterations = reports
        .iter()
        .map(|r| {
            let mut by: BTreeMap<String, Vec<FlightMetrics>> = BTreeMap::new();
            for (map, m) in &r.maps {
                by.entry(difficulty(map)?).or_default().push(m.clone());
            }
            Ok(IterationResult {
                iteration: r.iteration,
                by_difficulty: by.into_iter().map(|(d, v)| (d, combine(&v))).collect(),
                combined: r.combined.clone(),
                total_samples: r.total_samples,
            })
        })
        .collect::<Result<Vec<_>, DaggerError>>()?;
    let weights = weights_dir(&dagger_dir, scale.iterations);
    let agent = || learner.controller(&weights).map(|l| l.controller);
    let test_spec = resolve(&scale.test_map)?;
    let test = World::generate(&test_spec);
    let mut tester = Tester {
        camera: cx.camera,
        record_dir: cx.record.then(|| cx.dir.join("recordings")),
        on_step: cx.on_step,
        processing: Vec::new(),
    };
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
    let mut trials_m = Vec::new();
    for t in 0..scale.trials {
        let f = tester.fly(
            &test,
            &scale.test_map,
            alone(t as u64, scale.trial_steps),
            agent()?,
            None,
            &format!("trial{t}"),
        )?;
        trials_m.push(f.metrics.distance_before_first_failure_m);
    }
    // The pilot watches the test flights below (takeovers count as failures).
    let mut watched_flight = |world: &World, cfg: EpisodeConfig, id: &str| {
        let pilot = Pilot::new(profile.clone(), cfg.seed);
        tester.fly(world, &scale.test_map, cfg, agent()?, Some(pilot), id)
    };
    let mut random = Vec::new();
    let mut commands = Vec::new();
    for r in 0..scale.random_starts {
        let cfg = watched(100 + r as u64, Start::Random, scale.eval_steps);
        let f = watched_flight(&test, cfg, &format!("random{r}"))?;
        random.push(f.metrics);
        commands.extend(f.commands);
    }
    let mut lights = Vec::new();
    for light in [Light::Dark, Light::Normal, Light::Bright] {
        let world = World::generate(&crate::world::MapSpec {
            light,
            ..test_spec.clone()
        });
        let name = format!("{light:?}").to_lowercase();
        let cfg = watched(200, Start::RiverStart, scale.eval_steps);
        let f = watched_flight(&world, cfg, &format!("light-{name}"))?;
        lights.push((name, f.metrics));
    }
    let mut heights = Vec::new();
    for &h in &scale.heights_m {
        let mut cfg = watched(300, Start::RiverStart, scale.eval_steps);
        cfg.flight.height_m = h;
        cfg.rules.leave_river_fails = true;
        heights.push((
            h,
            watched_flight(&test, cfg, &format!("height-{h}"))?.metrics,
        ));
    }
    let train_spec = resolve(&scale.maps[0])?;
    let on_training = tester.fly(
        &World::generate(&train_spec),
        &scale.maps[0],
        alone(0, scale.trial_steps),
        agent()?,
        None,
        "training-map",
    )?;
    let processing_ms = (!tester.processing.is_empty())
        .then(|| tester.processing.iter().sum::<f32>() / tester.processing.len() as f32);
    Ok(PilotResult {
        pilot: n,
        level: profile.level,
        controller,
        iterations,
        trials_m,
        random_starts: combine(&random),
        processing_ms,
        lights,
        heights,
        training_map_m: on_training.metrics.distance_before_first_failure_m,
        commands,
        test_map_length_m: test.river.length_m,
    })
}

/// What an evaluation flight gave.
struct TestFlight {
    metrics: FlightMetrics,
    /// `(pilot, agent)` commands of the steps where both spoke, deg/s.
    commands: Vec<[f32; 2]>,
    /// The UAV's position at each step.
    positions: Vec<[f32; 3]>,
}

/// Flies evaluation flights, optionally keeping each as a recording.
struct Tester<'a> {
    camera: &'a mut Camera,
    record_dir: Option<std::path::PathBuf>,
    on_step: &'a mut (dyn FnMut() + Send),
    processing: Vec<f32>,
}

impl Tester<'_> {
    /// One flight of `agent` (watched by `pilot`, if any).
    fn fly(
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
        let processing = &mut self.processing;
        let on_step = &mut self.on_step;
        let mut keep = EachStep(|s: &StepView<'_>| -> Result<(), HookError> {
            let r = s.record;
            positions.push(r.position);
            processing.extend(s.agent.and_then(|a| a.processing_ms()));
            if let (Some(p), Some(a)) = (r.pilot_dps, r.agent_dps) {
                commands.push([p, a]);
            }
            on_step();
            Ok(())
        });
        let mut run = FlightRun::new(world, map, config)
            .agent(agent)
            .sensor(&mut *self.camera)
            .hook(&mut keep);
        if let Some(p) = pilot {
            run = run.pilot(p);
        }
        if let Some(r) = recording {
            run = run.record(r);
        }
        let flown = run.run()?;
        Ok(TestFlight {
            metrics: flown.metrics,
            commands,
            positions,
        })
    }
}

fn teach_repeat_unit(cx: &mut UnitContext<'_>) -> Result<TeachRepeatResult, DaggerError> {
    let scale = cx.scale;
    let flight = FlightParams::default();
    let dt = flight.control_dt_s;
    let config = |seed| EpisodeConfig {
        seed,
        start: Start::RiverStart,
        max_time_s: Some(scale.trial_steps as f32 * dt - dt / 2.0),
        measure_clearance: false,
        ..EpisodeConfig::default()
    };
    let taught = World::generate(&resolve(&scale.maps[0])?);
    let hfov = cx.camera.params().hfov_deg;
    let route = teach(
        &taught,
        config(0),
        PilotProfile::expert(),
        &mut *cx.camera,
        hfov,
        1.0,
    )?;
    let keyframes = route.keyframes.len();
    let path: Vec<[f32; 3]> = route.keyframes.iter().map(|k| k.position).collect();
    let mut tester = Tester {
        camera: cx.camera,
        record_dir: cx.record.then(|| cx.dir.join("recordings")),
        on_step: cx.on_step,
        processing: Vec::new(),
    };
    let repeater = || Box::new(TeachRepeat::new(route.clone()));
    let on_taught = tester.fly(
        &taught,
        &scale.maps[0],
        config(1),
        repeater(),
        None,
        "repeat-training-map",
    )?;
    let test = World::generate(&resolve(&scale.test_map)?);
    let on_test = tester.fly(
        &test,
        &scale.test_map,
        config(1),
        repeater(),
        None,
        "repeat-test-map",
    )?;
    let positions = &on_taught.positions;
    let error = |p: &[f32; 3]| {
        path.iter()
            .map(|q| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(f32::INFINITY, f32::min)
    };
    let route_error_m = positions.iter().map(error).sum::<f32>() / positions.len().max(1) as f32;
    Ok(TeachRepeatResult {
        keyframes,
        training_map_m: on_taught.metrics.distance_before_first_failure_m,
        route_error_m,
        test_map_m: on_test.metrics.distance_before_first_failure_m,
    })
}

fn similarity_unit(cx: &mut UnitContext<'_>) -> Result<SimilarityResult, DaggerError> {
    let scale = cx.scale;
    let flight = FlightParams::default();
    let at = [0.2, 0.4, 0.6, 0.8];
    let a = World::generate(&resolve(&scale.maps[0])?);
    let b = World::generate(&resolve(scale.maps.get(1).unwrap_or(&scale.maps[0]))?);
    let test = World::generate(&resolve(&scale.test_map)?);
    Ok(SimilarityResult {
        train_vs_test: compare_maps(cx.camera, &a, &test, &at, &flight)?,
        train_vs_train: compare_maps(cx.camera, &a, &b, &at, &flight)?,
    })
}
