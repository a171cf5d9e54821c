//! The flight runner's contract: one flight gives the same trajectory with or without a
//! recording and with or without a pilot that never takes over; a camera failure ends the
//! flight with the error and a readable recording; a failing hook stops the flight at its
//! step; perturbations change the command flown, not what was decided.

mod common;

use common::{config, keep_records, straight_river};
use rivernav::episode::StepRecord;
use rivernav::flight::FlightState;
use rivernav::inspect::Recording;
use rivernav::observation::{Frame, Sensor, SensorError};
use rivernav::pilot::{Pilot, PilotProfile};
use rivernav::policy::{Straight, Views};
use rivernav::record::{RrdFile, flight_blueprint, schema};
use rivernav::runner::{EachStep, FlightRun, HookError, RecordInto, RunError, StepHook, StepView};
use rivernav::world::World;

/// A camera without a GPU: a grey frame, failing from step `fail_at` on when set.
struct FakeCamera {
    frames: u64,
    fail_at: Option<u64>,
    failed: bool,
}

impl FakeCamera {
    fn new(fail_at: Option<u64>) -> Self {
        Self {
            frames: 0,
            fail_at,
            failed: false,
        }
    }
}

impl Sensor for FakeCamera {
    fn observe(&mut self, _world: &World, _state: &FlightState) -> Frame {
        self.failed = self.fail_at.is_some_and(|k| self.frames >= k);
        self.frames += 1;
        Frame {
            width: 32,
            height: 24,
            rgb: vec![128; 32 * 24 * 3],
        }
    }

    fn take_error(&mut self) -> Option<SensorError> {
        std::mem::take(&mut self.failed).then(|| "the fake camera broke".into())
    }
}

/// Positions and commands flown, bit for bit.
fn flown(records: &[StepRecord]) -> Vec<[u32; 4]> {
    records
        .iter()
        .map(|r| {
            let [x, y, z] = r.position.map(f32::to_bits);
            [x, y, z, r.executed_dps.to_bits()]
        })
        .collect()
}

/// Flies an agent down a clear river with the fake camera, optionally
/// watched by the expert and recorded into `rrd`.
fn fly(pilot: bool, rrd: Option<&RrdFile>) -> Vec<StepRecord> {
    let world = straight_river(&[]);
    let mut camera = FakeCamera::new(None);
    let mut records = Vec::new();
    let mut keep = keep_records(&mut records);
    let mut run = FlightRun::new(&world, "straight", config(4))
        .agent(Box::new(Straight { yaw_rate_dps: 0.0 }))
        .sensor(&mut camera)
        .hook(&mut keep);
    if pilot {
        run = run.pilot(Pilot::new(PilotProfile::expert(), 4));
    }
    if let Some(f) = rrd {
        run = run.record(RecordInto::Stream {
            stream: &f.stream,
            id: "straight".into(),
            hfov_deg: 90.0,
        });
    }
    let summary = run.run().expect("the flight runs").summary;
    assert!(summary.finished, "{summary:?}");
    assert_eq!(
        summary.interventions, 0,
        "the expert never needs to take over"
    );
    records
}

#[test]
fn one_flight_flies_the_same_with_or_without_a_recording_and_a_watching_pilot() {
    let dir = tempfile::tempdir().expect("a scratch folder");
    let alone = fly(false, None);
    let watched = fly(true, None);
    let path = dir.path().join("flight.rrd");
    let rrd = RrdFile::create(&path, flight_blueprint("straight", Views::default())).unwrap();
    let recorded = fly(true, Some(&rrd));
    rrd.finish().unwrap();
    assert_eq!(flown(&alone), flown(&watched));
    assert_eq!(flown(&alone), flown(&recorded));
    assert!(watched.iter().all(|r| r.pilot_dps.is_some()));
    assert!(alone.iter().all(|r| r.pilot_dps.is_none()));
    let rec = Recording::read(&path).unwrap();
    let summary = rec
        .summary("straight")
        .expect("the recording has the summary");
    assert_eq!(summary.steps, recorded.len() as u64);
}

#[test]
fn a_camera_failure_stops_the_flight_with_the_error_and_keeps_the_recording() {
    let dir = tempfile::tempdir().expect("a scratch folder");
    let path = dir.path().join("broken.rrd");
    let world = straight_river(&[]);
    let mut camera = FakeCamera::new(Some(7));
    let rrd = RrdFile::create(&path, flight_blueprint("straight", Views::default())).unwrap();
    let err = FlightRun::new(&world, "straight", config(0))
        .agent(Box::new(Straight { yaw_rate_dps: 0.0 }))
        .sensor(&mut camera)
        .record(RecordInto::Stream {
            stream: &rrd.stream,
            id: "straight".into(),
            hfov_deg: 90.0,
        })
        .run()
        .expect_err("the camera broke at step 7");
    rrd.finish().unwrap();
    match &err {
        RunError::Sensor { step, source } => {
            assert_eq!(*step, 7);
            assert!(source.to_string().contains("fake camera broke"));
        }
        other => panic!("expected a camera error, got {other:?}"),
    }
    let rec = Recording::read(&path).unwrap();
    assert_eq!(rec.summary("straight").map(|s| s.steps), Some(7));
    let events = rec.text_log(&schema::flight_entity("straight", schema::EVENTS));
    assert!(
        events
            .iter()
            .any(|(_, _, text)| text.contains("stopped") && text.contains("fake camera")),
        "{events:?}"
    );
}

#[test]
fn a_failing_hook_stops_the_flight_at_its_step() {
    let world = straight_river(&[]);
    let mut seen = 0;
    let mut hook = EachStep(|s: &StepView<'_>| -> Result<(), HookError> {
        seen += 1;
        if s.record.step == 3 {
            return Err("disk full".into());
        }
        Ok(())
    });
    let err = FlightRun::new(&world, "straight", config(0))
        .agent(Box::new(Straight { yaw_rate_dps: 0.0 }))
        .hook(&mut hook)
        .run()
        .expect_err("the hook failed");
    assert_eq!(seen, 4);
    assert!(matches!(err, RunError::Hook { step: 3, .. }), "{err:?}");
}

/// Adds 20 deg/s to steps 10–19.
struct Burst;

impl StepHook for Burst {
    fn perturbation_dps(&mut self, step: u64) -> f32 {
        if (10..20).contains(&step) { 20.0 } else { 0.0 }
    }
    fn after_step(&mut self, _: &StepView<'_>) -> Result<(), HookError> {
        Ok(())
    }
}

#[test]
fn a_perturbation_changes_the_command_flown_not_the_decision() {
    let world = straight_river(&[]);
    let mut records = Vec::new();
    let mut keep = keep_records(&mut records);
    let mut burst = Burst;
    FlightRun::new(&world, "straight", config(0))
        .pilot(Pilot::new(PilotProfile::expert(), 0))
        .hook(&mut burst)
        .hook(&mut keep)
        .run()
        .expect("the flight runs");
    for r in &records {
        let decided = r.pilot_dps.expect("the pilot flies");
        let extra = if (10..20).contains(&r.step) {
            20.0
        } else {
            0.0
        };
        assert_eq!(
            r.executed_dps,
            (decided + extra).clamp(-45.0, 45.0),
            "step {}",
            r.step
        );
    }
    // The burst moved the UAV off its line.
    let before = records[9].lateral_m;
    assert!(
        records[10..=30]
            .iter()
            .any(|r| (r.lateral_m - before).abs() > 0.05),
        "the burst moved nothing"
    );
}
