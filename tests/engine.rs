//! The engine's behaviour as a user sees it: worlds, flights, pilots, failures.

mod common;

use std::hash::{Hash, Hasher};

use common::{config, fly_pilot, fly_straight, keep_records, straight_river};
use rivernav::episode::{EpisodeConfig, Event, Start, StepRecord};
use rivernav::failure::{FailureCause, FailureRules};
use rivernav::flight::FlightParams;
use rivernav::pilot::{Control, Pilot, PilotProfile};
use rivernav::runner::{EachStep, FlightRun, HookError, StepView};
use rivernav::world::{Difficulty, Light, MapSpec, World, catalogue, resolve};

/// The hash of a trajectory's positions and commands, bit for bit.
fn hash_of(records: &[StepRecord]) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for r in records {
        for v in r.position {
            v.to_bits().hash(&mut h);
        }
        r.executed_dps.to_bits().hash(&mut h);
    }
    h.finish()
}

fn trajectory_hash(world: &World, seed: u64) -> u64 {
    let mut records = Vec::new();
    let mut keep = keep_records(&mut records);
    FlightRun::new(
        world,
        "test",
        EpisodeConfig {
            seed,
            start: Start::Random,
            ..Default::default()
        },
    )
    .pilot(Pilot::new(PilotProfile::beginner(), seed))
    .hook(&mut keep)
    .run()
    .expect("a flight without a camera");
    hash_of(&records)
}

#[test]
fn same_seed_gives_the_same_world_and_trajectory_bit_for_bit() {
    let spec: MapSpec = "hard:autumn:dark:seed=91".parse().unwrap();
    let (a, b) = (World::generate(&spec), World::generate(&spec));
    assert_eq!(a.fingerprint(), b.fingerprint());
    assert_eq!(trajectory_hash(&a, 5), trajectory_hash(&b, 5));
    // And a different seed really changes things.
    let other = World::generate(&MapSpec { seed: 92, ..spec });
    assert_ne!(a.fingerprint(), other.fingerprint());
    assert_ne!(trajectory_hash(&a, 5), trajectory_hash(&a, 6));
}

#[test]
fn another_light_changes_the_look_and_not_the_river() {
    for name in ["novel1", "novel2", "map3"] {
        let spec = resolve(name).unwrap();
        let layouts: Vec<u64> = Light::ALL
            .iter()
            .map(|&light| {
                World::generate(&MapSpec {
                    light,
                    ..spec.clone()
                })
                .fingerprint()
            })
            .collect();
        assert!(
            layouts.windows(2).all(|w| w[0] == w[1]),
            "{name}: {layouts:?}"
        );
        let dark = World::generate(&resolve(&format!("{name}:dark")).unwrap());
        assert_eq!(
            (dark.spec.light, dark.fingerprint()),
            (Light::Dark, layouts[0])
        );
    }
    assert!(resolve("novel1:dusk").is_err() && resolve("novel9:dark").is_err());
    // The test maps keep the rivers they had while the light also seeded the layout
    // (the counts and widths of `rivernav maps` before 2026-12-22).
    for (name, trees, branches, bushes, min_width_m) in [
        ("novel1", 204, 14, 72, 11.355125),
        ("novel2", 162, 28, 48, 8.188547),
    ] {
        let s = World::generate(&resolve(name).unwrap()).stats();
        assert_eq!(
            (s.trees, s.branches, s.bushes),
            (trees, branches, bushes),
            "{name}"
        );
        assert!(
            (s.min_width_m - min_width_m).abs() < 1e-5,
            "{name}: {}",
            s.min_width_m
        );
    }
}

#[test]
fn the_expert_completes_every_catalogue_map_at_5_m() {
    for entry in catalogue() {
        let world = World::generate(&entry.spec);
        let s = fly_pilot(&world, PilotProfile::expert(), config(1));
        assert!(
            s.finished && s.failures.is_empty(),
            "{}: {:?}",
            entry.name,
            s.failures
        );
        assert!(world.river.length_m >= 225.0 && world.river.length_m <= 300.0);
    }
}

#[test]
fn the_expert_completes_generated_maps_of_every_difficulty() {
    for d in Difficulty::ALL {
        for seed in [3, 17, 256, 9001] {
            let spec = MapSpec::new(d, seed);
            let world = World::generate(&spec);
            let s = fly_pilot(&world, PilotProfile::expert(), config(seed));
            assert!(
                s.finished && s.failures.is_empty(),
                "{spec}: {:?}",
                s.failures
            );
        }
    }
}

#[test]
fn harder_rivers_are_narrower_and_more_curved() {
    let mean = |d: Difficulty, f: &dyn Fn(&World) -> f32| {
        (0..6)
            .map(|seed| f(&World::generate(&MapSpec::new(d, seed))))
            .sum::<f32>()
            / 6.0
    };
    let width = |w: &World| w.stats().mean_width_m;
    let curvature = |w: &World| w.stats().max_curvature_per_m;
    let branches = |w: &World| w.stats().branches as f32;
    let [e, m, h] = Difficulty::ALL;
    assert!(mean(e, &width) > mean(m, &width) && mean(m, &width) > mean(h, &width));
    assert!(mean(e, &curvature) < mean(m, &curvature) && mean(m, &curvature) < mean(h, &curvature));
    assert!(mean(e, &branches) < mean(h, &branches));
    // Documented bounds hold for every seed.
    for seed in 0..6 {
        let s = World::generate(&MapSpec::new(h, seed)).stats();
        assert!(
            s.min_radius_m >= 19.0 && s.min_width_m >= 7.0 - 1e-3,
            "{s:?}"
        );
        let s = World::generate(&MapSpec::new(e, seed)).stats();
        assert!(
            s.min_radius_m >= 60.0 && s.min_width_m >= 16.0 - 1e-3,
            "{s:?}"
        );
    }
}

#[test]
fn zero_yaw_into_a_tree_dead_ahead_collides_on_time_and_the_expert_avoids_it() {
    let world = straight_river(&[(50.0, 0.0)]);
    let (s, _) = fly_straight(&world, None, config(0));
    let failure = s
        .failures
        .first()
        .expect("flying straight at the tree must fail");
    assert!(matches!(
        failure.cause,
        FailureCause::Canopy | FailureCause::Trunk
    ));
    // Start at 2 m, canopy radius 2 m, airframe 0.3 m: contact after (50 − 2 − 2.3) / 2 s.
    let expected = (50.0 - 2.0 - 2.3) / 2.0;
    assert!(
        (failure.t_s - expected).abs() < 0.3,
        "collided at {} s, expected ~{expected} s",
        failure.t_s
    );

    let s = fly_pilot(&world, PilotProfile::expert(), config(0));
    assert!(s.finished && s.failures.is_empty(), "{:?}", s.failures);
}

#[test]
fn the_takeover_rule_fires_before_the_collision_and_not_on_a_clear_river() {
    let world = straight_river(&[(50.0, 0.0)]);
    let (_, alone) = fly_straight(&world, None, config(0));
    let crash_t = alone.last().unwrap().t_s;
    for pilot in [PilotProfile::expert(), PilotProfile::beginner()] {
        let (s, records) = fly_straight(&world, Some(pilot.clone()), config(0));
        let takeover = records
            .iter()
            .find(|r| r.events.contains(&Event::Takeover))
            .expect("takeover");
        let lead = pilot.takeover.lookahead_s - 0.5;
        assert!(
            takeover.t_s < crash_t - lead,
            "{}: took over at {} s, crash at {crash_t} s",
            pilot.name,
            takeover.t_s
        );
        if pilot.level == rivernav::pilot::Level::Expert {
            // The expert judges early enough to save the flight and hands control back.
            assert!(s.failures.is_empty() && s.finished, "{:?}", s.failures);
            assert!(records.iter().any(|r| r.events.contains(&Event::Handback)));
            assert_eq!(records.last().unwrap().control, Control::Agent);
        }
    }
    let clear = straight_river(&[]);
    let (s, records) = fly_straight(&clear, Some(PilotProfile::expert()), config(0));
    assert_eq!(s.interventions, 0);
    assert!(records.iter().all(|r| r.control == Control::Agent));
    assert!(s.finished);
}

#[test]
fn leaving_the_river_is_a_failure_only_in_that_mode() {
    // A straight-flying UAV on a bending river leaves the water before it hits anything.
    let world = World::generate(&resolve("map5").unwrap());
    let mut cfg = config(0);
    cfg.rules = FailureRules {
        leave_river_fails: true,
        ..Default::default()
    };
    let (with_rule, _) = fly_straight(&world, None, cfg);
    assert_eq!(with_rule.failures[0].cause, FailureCause::LeftRiver);
    let (without, _) = fly_straight(&world, None, config(0));
    assert_ne!(without.failures[0].cause, FailureCause::LeftRiver);
    assert!(without.failures[0].t_s > with_rule.failures[0].t_s);
}

#[test]
fn the_expert_flies_every_paper_height() {
    let world = World::generate(&resolve("map3").unwrap());
    for height_m in [3.0, 5.0, 7.0, 9.0] {
        let cfg = EpisodeConfig {
            flight: FlightParams {
                height_m,
                ..Default::default()
            },
            rules: FailureRules {
                leave_river_fails: true,
                ..Default::default()
            },
            ..config(2)
        };
        let s = fly_pilot(&world, PilotProfile::expert(), cfg);
        assert!(
            s.finished && s.failures.is_empty(),
            "{height_m} m: {:?}",
            s.failures
        );
    }
}

#[test]
fn yaw_commands_are_clamped_and_speed_is_constant() {
    let world = straight_river(&[]);
    let mut records = Vec::new();
    let mut keep = keep_records(&mut records);
    FlightRun::new(&world, "test", config(0))
        .agent(Box::new(rivernav::policy::Straight {
            yaw_rate_dps: 300.0,
        }))
        .hook(&mut keep)
        .run()
        .expect("a flight without a camera");
    assert!(records.iter().all(|r| r.executed_dps == 45.0));
    let r = &records[20];
    assert!((r.distance_m - r.t_s * 2.0).abs() < 1e-3);
    assert!(
        (r.position[2] - 5.0).abs() < 0.3,
        "altitude {}",
        r.position[2]
    );
}

#[test]
fn random_starts_are_seeded_and_face_downstream() {
    let world = World::generate(&resolve("map2").unwrap());
    // The first step's record is the start.
    let start = |seed| {
        let config = EpisodeConfig {
            seed,
            start: Start::Random,
            max_time_s: Some(0.05),
            ..Default::default()
        };
        let (_, records) = fly_straight(&world, None, config);
        records[0].clone()
    };
    assert_eq!(start(4).progress_m, start(4).progress_m);
    assert_ne!(start(4).progress_m, start(5).progress_m);
    let s = start(4);
    let river_heading = world.river.heading_at(s.progress_m);
    assert!((s.heading_deg.to_radians() - river_heading).abs() < 1e-4);
}

#[test]
fn respawn_mode_counts_every_failure_and_goes_on() {
    let world = straight_river(&[(30.0, 0.0), (90.0, 0.0), (150.0, 0.0)]);
    let cfg = EpisodeConfig {
        on_failure: rivernav::episode::OnFailure::Respawn,
        ..config(0)
    };
    let (s, _) = fly_straight(&world, None, cfg);
    assert_eq!(s.failures.len(), 3);
    assert!(s.finished);
}

/// Flies straight and keeps "features" of its last command, `[commands, resets]`, until
/// it is reset, as the ridge controller keeps its window features.
struct Remembering {
    commands: f32,
    resets: f32,
    features: Option<Vec<f32>>,
}

impl rivernav::policy::Controller for Remembering {
    fn name(&self) -> &str {
        "remembering"
    }
    fn command(&mut self, _obs: &rivernav::observation::Observation<'_>) -> f32 {
        self.commands += 1.0;
        self.features = Some(vec![self.commands, self.resets]);
        0.0
    }
    fn reset(&mut self) {
        self.resets += 1.0;
        self.features = None;
    }
    fn features(&self) -> Option<&[f32]> {
        self.features.as_deref()
    }
}

#[test]
fn the_agents_features_outlast_a_respawn_step_and_it_is_reset_before_the_next_frame() {
    let world = straight_river(&[(30.0, 0.0), (90.0, 0.0)]);
    let cfg = EpisodeConfig {
        on_failure: rivernav::episode::OnFailure::Respawn,
        ..config(0)
    };
    let agent = Remembering {
        commands: 0.0,
        resets: 0.0,
        features: None,
    };
    let mut respawns = 0.0;
    let mut check = EachStep(|s: &StepView<'_>| -> Result<(), HookError> {
        let f = s.agent.and_then(|a| a.features()).map(<[f32]>::to_vec);
        let f = f.expect("every step leaves the features of its own frame");
        // Reset once after each earlier respawn, before this step's command.
        assert_eq!(f[1], respawns, "step {}", s.record.step);
        if s.record.events.contains(&Event::Respawn) {
            respawns += 1.0;
        }
        Ok(())
    });
    FlightRun::new(&world, "test", cfg)
        .agent(Box::new(agent))
        .hook(&mut check)
        .run()
        .expect("a flight without a camera");
    assert_eq!(respawns, 2.0);
}
