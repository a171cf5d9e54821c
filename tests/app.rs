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
