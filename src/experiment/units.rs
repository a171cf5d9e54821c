//! The study's independent units and what each measures. A pilot unit trains its group's
//! controller with DAgger, then flies the test map (Fig. 12, 13, Table 4), the test map
//! under three lights and four heights (Fig. 16, 17) and a training map (Fig. 18). The
//! teach-and-repeat unit is Fig. 18's baseline; the similarity unit compares the maps; a
//! guest unit flies a user's controller through the same test flights (`test_flights`).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::Scale;
use super::pictures::{Picture, overlay};
use super::scale::{group_controller, seeded, split_unit};
use super::test_flights::{TEACH_MAP, TestFlights, Tester, fly_tests};
use super::timing::UnitSplit;
use crate::camera::Camera;
use crate::dagger::{
    self, DaggerConfig, DaggerError, DataSample, Learner, Mode, RunOptions, Starts, TrainingBudget,
    dataset_dir, read_all, weights_dir,
};
use crate::episode::{EpisodeConfig, FlightMetrics, Start, combine, spawn_state};
use crate::eval::{FrameSimilarity, TeachRepeat, compare_maps, teach};
use crate::flight::FlightParams;
use crate::observation::Observation;
use crate::pilot::{Level, PilotProfile};
use crate::policy::{Controller, ControllerKind, ControllerSpec};
use crate::world::{Light, World, resolve};

/// One DAgger iteration of a pilot, per difficulty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationResult {
    /// The iteration (0: demonstrations).
    pub iteration: u32,
    /// Metrics per difficulty (`easy`, `medium`, `hard`).
    pub by_difficulty: BTreeMap<String, FlightMetrics>,
    /// Metrics per map (the pilot × map samples of Table 3).
    #[serde(default)]
    pub by_map: BTreeMap<String, FlightMetrics>,
    /// All maps.
    pub combined: FlightMetrics,
    /// Samples in the aggregate after it.
    pub total_samples: usize,
    /// How unsteady the pilot's labels were, deg/s per step (`dagger::label_roughness`).
    #[serde(default)]
    pub label_roughness_dps: Option<f32>,
    /// Seconds the retraining after it took (none when it was not timed).
    #[serde(default)]
    pub training_s: Option<f64>,
}

/// What a pilot unit measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PilotResult {
    /// Table 2 number.
    pub pilot: u32,
    /// Its level.
    pub level: Level,
    /// The study seed (1…) the unit ran under.
    #[serde(default = "first_seed")]
    pub study_seed: u32,
    /// The simulated person: sight, strategy, skills, fatigue.
    pub profile: PilotProfile,
    /// The controller its group trained.
    pub controller: ControllerKind,
    /// How much each retraining did.
    #[serde(default)]
    pub budget: TrainingBudget,
    /// The training study (Fig. 11, Table 3).
    pub iterations: Vec<IterationResult>,
    /// Its controller's test flights (Fig. 10, 12, 13, 16–19, 21, Table 4).
    #[serde(flatten)]
    pub tests: TestFlights,
    /// Fig. 20: the attention of this pilot's controller and of the other network trained
    /// on the same data (the first VAE pilot of a study only).
    pub attention: Option<AttentionPair>,
}

/// Fig. 20: where two networks trained from the same pilot's data look.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AttentionPair {
    /// Per place on the test map: the VAE controller's attention over the frame, then the
    /// ResNet-8's.
    pub places: Vec<[Picture; 2]>,
    /// Their commands there, deg/s (vae, e2e).
    pub commands_dps: Vec<[f32; 2]>,
}

fn first_seed() -> u32 {
    1
}

/// What the teach-and-repeat unit measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeachRepeatResult {
    /// The map it was taught on.
    #[serde(default)]
    pub taught_on: String,
    /// Its river's length, m.
    #[serde(default)]
    pub taught_map_length_m: f32,
    /// Keyframes taught.
    pub keyframes: usize,
    /// The route's match threshold (normalised cross-correlation).
    #[serde(default)]
    pub match_threshold: f32,
    /// Distance before the first crash (or losing track) repeating on the taught map, m.
    pub training_map_m: f32,
    /// Why it stopped there, if it lost track.
    #[serde(default)]
    pub training_map_lost: Option<String>,
    /// Mean distance of the repeated path from the taught one, m.
    pub route_error_m: f32,
    /// Distance before the first crash (or losing track) repeating the same route on the
    /// test map, m.
    pub test_map_m: f32,
    /// Why it stopped there, if it lost track.
    #[serde(default)]
    pub test_map_lost: Option<String>,
}

/// What the similarity unit measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimilarityResult {
    /// The first training map against the test map.
    pub train_vs_test: Vec<FrameSimilarity>,
    /// The first training map against the second (a reference for "alike").
    pub train_vs_train: Vec<FrameSimilarity>,
    /// Fig. 15: the test map from one place under each light (dark, normal, bright).
    #[serde(default)]
    pub lights: Vec<Picture>,
}

/// What a guest unit measured: a user's controller through the same test flights as the
/// groups' (not trained).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GuestResult {
    /// Its name in the report (an ONNX model's file stem, or the kind).
    pub controller: String,
    /// The controller as named.
    pub spec: ControllerSpec,
    /// The pilot who watched it where the protocol has one watch (takeovers are failures).
    pub watcher: String,
    /// Its test flights.
    pub tests: TestFlights,
}

/// A unit's result, as `units/NAME/result.json` holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "unit", rename_all = "snake_case")]
pub enum UnitResult {
    /// A pilot's training and tests.
    Pilot(Box<PilotResult>),
    /// The teach-and-repeat baseline.
    TeachRepeat(TeachRepeatResult),
    /// Map similarity.
    Similarity(SimilarityResult),
    /// A user's controller through the test flights.
    Guest(Box<GuestResult>),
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
    /// Where the unit's time went, filled in as it runs.
    pub split: UnitSplit,
}

impl UnitContext<'_> {
    /// Runs `fly` with a tester on the unit's camera (keeping recordings in `recordings/`
    /// when asked) and books its seconds as the unit's test flights.
    fn test_flights<R>(
        &mut self,
        fly: impl FnOnce(&mut Tester<'_>) -> Result<R, DaggerError>,
    ) -> Result<R, DaggerError> {
        let record_dir = self.record.then(|| self.dir.join("recordings"));
        let mut tester = Tester::new(self.camera, record_dir, self.on_step);
        let flown = fly(&mut tester);
        (self.split.tests_s, self.split.tests_render_s) = (tester.flying_s, tester.render_s);
        flown
    }
}

/// Runs unit `name` (`UNIT` or `seedS/UNIT`).
pub fn run_unit(name: &str, cx: &mut UnitContext<'_>) -> Result<UnitResult, DaggerError> {
    let (study_seed, name) = split_unit(name);
    match name {
        "teach-repeat" => teach_repeat_unit(study_seed, cx).map(UnitResult::TeachRepeat),
        "similarity" => similarity_unit(cx).map(UnitResult::Similarity),
        _ if name.starts_with("guest-") => {
            let guest = name
                .strip_prefix("guest-")
                .and_then(|g| g.parse::<usize>().ok())
                .and_then(|g| cx.scale.guests.get(g.checked_sub(1)?))
                .ok_or_else(|| DaggerError::Config(format!("unknown study unit '{name}'")))?;
            let spec = guest.spec.clone();
            guest_unit(&spec, study_seed, cx).map(|g| UnitResult::Guest(Box::new(g)))
        }
        _ => {
            let n = name
                .strip_prefix("pilot")
                .and_then(|n| n.parse().ok())
                .ok_or_else(|| DaggerError::Config(format!("unknown study unit '{name}'")))?;
            pilot_unit(n, study_seed, cx).map(|p| UnitResult::Pilot(Box::new(p)))
        }
    }
}

fn pilot_unit(
    n: u32,
    study_seed: u32,
    cx: &mut UnitContext<'_>,
) -> Result<PilotResult, DaggerError> {
    let scale = cx.scale;
    let profile = PilotProfile::table2_drawn(n, u64::from(study_seed.saturating_sub(1)))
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
        seed: seeded(study_seed, u64::from(n)),
        camera_size: scale.camera_size,
        budget: TrainingBudget::default(),
        encoder_sha256: None,
        trainer: None,
        person: false,
        starts: match scale.fresh_starts {
            true => Starts::Fresh {
                seed: seeded(study_seed, 7),
            },
            false => Starts::SameStretch,
        },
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
    for r in &reports {
        cx.split.dagger.add(&r.timings);
    }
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
                by_map: r.maps.iter().cloned().collect(),
                combined: r.combined.clone(),
                total_samples: r.total_samples,
                label_roughness_dps: r.label_roughness_dps,
                training_s: r.training.as_ref().map(|t| t.seconds),
            })
        })
        .collect::<Result<Vec<_>, DaggerError>>()?;
    let weights = weights_dir(&dagger_dir, scale.iterations);
    let agent = || -> Result<Box<dyn Controller>, DaggerError> {
        Ok(learner.controller(&weights)?.controller)
    };
    let encoder = cx.encoder;
    let tests = cx.test_flights(|t| fly_tests(scale, study_seed, &agent, &profile, t))?;
    let first_vae = scale
        .pilots()
        .into_iter()
        .find(|&p| group_controller(p) == ControllerKind::Vae);
    let attention = match first_vae == Some(n) {
        true => Some(attention_pair(
            &config,
            &dagger_dir,
            encoder,
            &weights,
            // Only Fig. 20's pilot needs the test map here (the test flights build their own).
            &World::generate(&resolve(&scale.test_map)?),
            cx.camera,
            &mut cx.split.other_training_s,
        )?),
        false => None,
    };
    Ok(PilotResult {
        pilot: n,
        level: profile.level,
        study_seed,
        profile,
        controller,
        budget: config.budget.clone(),
        iterations,
        tests,
        attention,
    })
}

/// A user's controller through the test flights, watched by the expert.
fn guest_unit(
    spec: &ControllerSpec,
    study_seed: u32,
    cx: &mut UnitContext<'_>,
) -> Result<GuestResult, DaggerError> {
    let agent = || -> Result<Box<dyn Controller>, DaggerError> {
        let loaded = spec
            .load()
            .map_err(|e| DaggerError::Config(format!("the guest controller {}: {e}", spec.id())))?;
        Ok(loaded.controller)
    };
    let watcher = PilotProfile::expert();
    let scale = cx.scale;
    let tests = cx.test_flights(|t| fly_tests(scale, study_seed, &agent, &watcher, t))?;
    Ok(GuestResult {
        controller: spec.id(),
        spec: spec.clone(),
        watcher: watcher.name,
        tests,
    })
}

/// Fig. 20: trains a ResNet-8 on the aggregate that `config`'s run (a VAE pilot's, in
/// `dagger_dir`) ended with, with the same budget, and shows where each network looks at
/// three places of the test map; adds the seconds its training took to `training_s`.
fn attention_pair(
    config: &DaggerConfig,
    dagger_dir: &Path,
    encoder: &Path,
    vae_weights: &Path,
    test: &World,
    camera: &mut Camera,
    training_s: &mut f64,
) -> Result<AttentionPair, DaggerError> {
    let aggregate: Vec<Vec<DataSample>> =
        read_all(&dataset_dir(dagger_dir), config.iterations, &config.maps)?
            .into_iter()
            .map(|c| c.samples)
            .collect();
    let mut e2e = Learner::new(ControllerKind::E2e, encoder, None)?;
    let e2e_dir = dagger_dir.join("fig20-e2e");
    let e2e_weights = e2e.weights_in(&e2e_dir);
    if !e2e_weights.exists() {
        *training_s += e2e
            .train(
                &aggregate,
                None,
                &e2e_weights,
                &config.budget,
                config.seed,
                format!(
                    "Fig. 20: a ResNet-8 trained on {}'s VAE aggregate",
                    config.pilot.name
                ),
                &mut |_| {},
            )?
            .seconds;
    }
    let vae = Learner::new(ControllerKind::Vae, encoder, None)?;
    let mut nets = [
        vae.controller(vae_weights)?.controller,
        e2e.controller(&e2e_dir)?.controller,
    ];
    let flight = FlightParams::default();
    let mut places = Vec::new();
    let mut commands_dps = Vec::new();
    for share in [0.3, 0.5, 0.7] {
        let s_m = share * test.river.length_m;
        let frame = camera.render(test, &spawn_state(test, s_m, &flight))?;
        let obs = Observation {
            t_s: 0.0,
            frame: Some(&frame),
        };
        let look = |net: &mut Box<dyn Controller>| -> Result<(Picture, f32), DaggerError> {
            net.reset();
            let command = net.command(&obs);
            let seen = match net.explain().and_then(|e| e.attention) {
                Some(heat) => overlay(&frame, &heat),
                None => frame.clone(),
            };
            let caption = format!("{} at {s_m:.0} m: {command:+.1} deg/s", net.name());
            Ok((Picture::of(caption, &seen)?, command))
        };
        let (a, ca) = look(&mut nets[0])?;
        let (b, cb) = look(&mut nets[1])?;
        places.push([a, b]);
        commands_dps.push([ca, cb]);
    }
    Ok(AttentionPair {
        places,
        commands_dps,
    })
}

fn teach_repeat_unit(
    study_seed: u32,
    cx: &mut UnitContext<'_>,
) -> Result<TeachRepeatResult, DaggerError> {
    let scale = cx.scale;
    let flight = FlightParams::default();
    let dt = flight.control_dt_s;
    let taught = World::generate(&resolve(TEACH_MAP)?);
    let test = World::generate(&resolve(&scale.test_map)?);
    // Every flight may cover its whole river (and a tenth more), whatever the scale.
    let config = |seed, world: &World| {
        let whole = world.river.length_m * 1.1 / flight.speed_mps;
        EpisodeConfig {
            seed: seeded(study_seed, seed),
            start: Start::RiverStart,
            max_time_s: Some(whole.max(scale.trial_steps as f32 * dt) - dt / 2.0),
            measure_clearance: false,
            ..EpisodeConfig::default()
        }
    };
    let hfov = cx.camera.params().hfov_deg;
    let route = teach(
        &taught,
        config(0, &taught),
        PilotProfile::expert(),
        &mut *cx.camera,
        hfov,
        1.0,
    )?;
    let keyframes = route.keyframes.len();
    let path: Vec<[f32; 3]> = route.keyframes.iter().map(|k| k.position).collect();
    let repeater = || Box::new(TeachRepeat::new(route.clone()));
    let (on_taught, on_test) = cx.test_flights(|tester| {
        let on_taught = tester.fly(
            &taught,
            TEACH_MAP,
            config(1, &taught),
            repeater(),
            None,
            "repeat-training-map",
        )?;
        let on_test = tester.fly(
            &test,
            &scale.test_map,
            config(1, &test),
            repeater(),
            None,
            "repeat-test-map",
        )?;
        Ok((on_taught, on_test))
    })?;
    let positions = &on_taught.positions;
    let error = |p: &[f32; 3]| {
        path.iter()
            .map(|q| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(f32::INFINITY, f32::min)
    };
    let route_error_m = positions.iter().map(error).sum::<f32>() / positions.len().max(1) as f32;
    Ok(TeachRepeatResult {
        taught_on: TEACH_MAP.into(),
        taught_map_length_m: taught.river.length_m,
        keyframes,
        match_threshold: route.match_threshold,
        training_map_m: on_taught.metrics.distance_before_first_failure_m,
        training_map_lost: on_taught.gave_up,
        route_error_m,
        test_map_m: on_test.metrics.distance_before_first_failure_m,
        test_map_lost: on_test.gave_up,
    })
}

fn similarity_unit(cx: &mut UnitContext<'_>) -> Result<SimilarityResult, DaggerError> {
    let scale = cx.scale;
    let flight = FlightParams::default();
    let at = [0.2, 0.4, 0.6, 0.8];
    let a = World::generate(&resolve(&scale.maps[0])?);
    let b = World::generate(&resolve(scale.maps.get(1).unwrap_or(&scale.maps[0]))?);
    let test_spec = resolve(&scale.test_map)?;
    let test = World::generate(&test_spec);
    let mut lights = Vec::new();
    for light in [Light::Dark, Light::Normal, Light::Bright] {
        let world = World::generate(&crate::world::MapSpec {
            light,
            ..test_spec.clone()
        });
        let s_m = 0.4 * world.river.length_m;
        let frame = cx
            .camera
            .render(&world, &spawn_state(&world, s_m, &flight))?;
        let caption = format!("{} {light:?}, {s_m:.0} m", scale.test_map).to_lowercase();
        lights.push(Picture::of(caption, &frame)?);
    }
    Ok(SimilarityResult {
        train_vs_test: compare_maps(cx.camera, &a, &test, &at, &flight)?,
        train_vs_train: compare_maps(cx.camera, &a, &b, &at, &flight)?,
        lights,
    })
}
