//! The live pilot app's flight side, without a window: a stick held for n steps is a
//! takeover of n steps and the recording says so; closing the window mid-flight stops the
//! flight with everything flown so far committed to the recording.

use std::sync::Arc;
use std::sync::mpsc;
use std::time::Duration;

use rivernav::app::{Controls, FlightInfo, LivePort, Stop, Update};
use rivernav::camera::{Camera, CameraParams};
use rivernav::episode::EpisodeConfig;
use rivernav::inspect::Recording;
use rivernav::observation::Frame;
use rivernav::policy::Straight;
use rivernav::record::schema;
use rivernav::runner::{FlightRun, RecordInto, RunError};
use rivernav::world::{World, resolve};

/// The steps the person steers, and what.
const HELD: std::ops::Range<u64> = 5..15;
const STICK_DPS: f32 = 20.0;
/// The window closes after this step.
const CLOSE_AFTER: u64 = 24;

#[test]
fn a_stick_held_for_n_steps_is_a_takeover_of_n_steps_and_closing_keeps_what_was_flown() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("live.rrd");
    let world = World::generate(&resolve("map1").unwrap());
    let config = EpisodeConfig::default();
    let mut camera = Camera::new(CameraParams::default()).unwrap();

    // Paused: the person (a thread here) lets the flight go one step at a time.
    let controls = Controls::new(true);
    let (tx, rx) = mpsc::channel();
    let port = LivePort::new(controls.clone(), tx, Arc::new(|| {}));
    let info = FlightInfo {
        title: "test".into(),
        topdown: Frame {
            width: 1,
            height: 1,
            rgb: vec![0; 3],
        },
        bounds: ([0.0, 0.0], [1.0, 1.0]),
        length_m: world.river.length_m,
        agent: Some("straight".into()),
        start_paused: true,
        recorded: None,
    };
    let mut hook = port.flight(info, config.flight.control_dt_s).unwrap();
    let person = std::thread::spawn(move || {
        let next_step = |rx: &mpsc::Receiver<Update>| loop {
            match rx
                .recv_timeout(Duration::from_secs(60))
                .expect("the flight goes on")
            {
                Update::Step(s) => return s.record.step,
                _ => continue,
            }
        };
        assert_eq!(next_step(&rx), 0);
        for k in 1..=CLOSE_AFTER {
            controls.update(|s| {
                s.stick_dps = HELD.contains(&k).then_some(STICK_DPS);
                s.step_once += 1;
            });
            assert_eq!(next_step(&rx), k);
        }
        controls.update(|s| s.closed = true);
    });

    let recording = RecordInto::file(path.clone(), "straight", &mut camera, &world).unwrap();
    let result = FlightRun::new(&world, "map1", config)
        .person()
        .agent(Box::new(Straight { yaw_rate_dps: 0.0 }))
        .sensor(&mut camera)
        .record(recording)
        .hook(&mut hook)
        .run();
    person.join().unwrap();
    match result {
        Err(RunError::Hook { step, source }) => {
            assert_eq!(step, CLOSE_AFTER);
            assert_eq!(source.downcast_ref::<Stop>(), Some(&Stop::Closed));
        }
        other => panic!(
            "closing the window stops the flight, not {:?}",
            other.map(|f| f.summary)
        ),
    }

    // Committed (no .partial left), with every step flown.
    assert!(path.exists());
    let rec = Recording::read(&path).unwrap();
    assert!(rec.truncated.is_none());
    let pilot = rec.scalars(&schema::flight_entity("straight", schema::PILOT_IN_CONTROL));
    assert_eq!(
        pilot.len() as u64,
        CLOSE_AFTER + 1,
        "every step flown is recorded"
    );
    let flown_by_person: Vec<i64> = pilot
        .iter()
        .filter(|(_, v)| *v > 0.0)
        .map(|(s, _)| s.step)
        .collect();
    assert_eq!(
        flown_by_person,
        HELD.map(|k| k as i64).collect::<Vec<_>>(),
        "a stick held for {} steps is a takeover of {} steps",
        HELD.end - HELD.start,
        HELD.end - HELD.start
    );
    let commands = rec.scalars(&schema::flight_entity("straight", schema::YAW_PILOT));
    assert!(commands.iter().all(|(_, v)| *v == f64::from(STICK_DPS)));
    assert_eq!(commands.len(), HELD.count());
    let events = rec.text_log(&schema::flight_entity("straight", schema::EVENTS));
    let at = |what: &str| {
        events
            .iter()
            .filter(|(_, _, t)| t.contains(what))
            .map(|(s, ..)| s.step)
            .collect::<Vec<_>>()
    };
    assert_eq!(at("takeover"), vec![HELD.start as i64]);
    assert_eq!(at("hand-back"), vec![HELD.end as i64]);
    assert_eq!(at("window was closed").len(), 1, "{events:?}");
    let summary = rec.summary("straight").unwrap();
    assert_eq!(summary.interventions, 1);
    assert!((summary.pilot_time_s - 1.0).abs() < 1e-4);
}

/// A person at the app, played by a thread: each flight goes one step at a time, the stick
/// held on `held` steps; the window closes at `close_at` (iteration, step), if given.
fn person(
    controls: Arc<Controls>,
    rx: mpsc::Receiver<Update>,
    held: std::ops::Range<u64>,
    close_at: Option<(u32, u64)>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let mut flight = 0u32;
        while let Ok(update) = rx.recv_timeout(Duration::from_secs(120)) {
            match update {
                Update::Flight(_) => flight += 1,
                Update::Step(s) => {
                    let next = s.record.step + 1;
                    if close_at == Some((flight - 1, next)) {
                        controls.update(|c| c.closed = true);
                        return;
                    }
                    controls.update(|c| {
                        c.stick_dps = held.contains(&next).then_some(-STICK_DPS);
                        c.step_once += 1;
                    });
                }
                Update::Ended(_) => {}
            }
        }
    })
}

#[test]
fn a_person_is_a_dagger_pilot_and_closing_mid_flight_commits_nothing_of_it() {
    use rivernav::dagger::{
        DaggerConfig, Mode, RunOptions, Starts, TrainingBudget, chunk_path, dataset_dir,
        read_chunk, run,
    };
    use rivernav::pilot::{Control, PilotProfile};
    use rivernav::policy::{ControllerKind, assets_dir};

    let dir = tempfile::tempdir().unwrap();
    let encoder = assets_dir().unwrap().join("vae.safetensors");
    let mut camera = Camera::new(CameraParams {
        width: 128,
        height: 96,
        ..CameraParams::default()
    })
    .unwrap();
    let config = DaggerConfig {
        controller: ControllerKind::Vae,
        pilot: PilotProfile {
            name: "human".into(),
            ..PilotProfile::expert()
        },
        iterations: 1,
        mode: Mode::Intervention,
        maps: vec!["map1".into()],
        steps_per_flight: 30,
        seed: 3,
        camera_size: [128, 96],
        budget: TrainingBudget::default(),
        encoder_sha256: None,
        trainer: None,
        person: true,
        starts: Starts::SameStretch,
    };
    let mut fly = |close_at, resume| {
        let controls = Controls::new(true);
        let (tx, rx) = mpsc::channel();
        let port = LivePort::new(controls.clone(), tx, Arc::new(|| {}));
        let driver = person(controls, rx, 10..20, close_at);
        let options = RunOptions {
            out: dir.path(),
            resume,
            record: false,
            encoder: &encoder,
            person: Some(&port),
        };
        let result = run(&config, &options, &mut camera, &mut |_| {});
        drop(port);
        driver.join().unwrap();
        result
    };

    // Closed in iteration 1, step 15: iteration 0 is kept, nothing of iteration 1.
    let err = fly(Some((1, 15)), false).expect_err("closing stops the run");
    let chain = rivernav::errors::error_chain(&err);
    assert!(chain.contains("window was closed"), "{chain}");
    let data = dataset_dir(dir.path());
    assert!(
        chunk_path(&data, 0, "map1").exists(),
        "the demonstration is committed"
    );
    assert!(
        !chunk_path(&data, 1, "map1").exists(),
        "nothing of the closed flight"
    );

    // Resumed: the person flies iteration 1 again; the 10 steps they steered are its data.
    let reports = fly(None, true).unwrap();
    assert_eq!(reports.len(), 2);
    assert_eq!(
        reports[0].new_samples, 30,
        "alone, every step a person flies is a label"
    );
    let chunk = read_chunk(&chunk_path(&data, 1, "map1")).unwrap();
    let steps: Vec<u64> = chunk.samples.iter().map(|s| s.meta.step).collect();
    assert_eq!(steps, (10..20).collect::<Vec<_>>());
    assert!(
        chunk
            .samples
            .iter()
            .all(|s| s.meta.flown_by == Control::Pilot
                && s.meta.label_dps == -STICK_DPS
                && s.meta.pilot == "human")
    );
}
