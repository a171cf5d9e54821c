//! `rivernav pilot`: fly it yourself in a window, the agent flying until you steer.

use std::path::PathBuf;

#[cfg(feature = "viewer")]
use anyhow::bail;
use clap::Args;
use rivernav::policy::ControllerSpec;

use super::fly::FlightOpts;

/// Flags of `pilot`.
#[derive(Debug, Args)]
pub struct PilotArgs {
    #[command(flatten)]
    flight: FlightOpts,
    /// The agent that flies until you steer (straight, ridge, e2e, vae, onnx:MODEL.onnx);
    /// without one you fly alone.
    #[arg(long, value_parser = super::controller_spec)]
    controller: Option<ControllerSpec>,
    /// Weights to fly instead of the shipped ones.
    #[arg(long, requires = "controller")]
    weights: Option<PathBuf>,
    /// Stream the flight into this recording as it is flown (.rrd).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Also show the flight in the embedded Rerun viewer, in a window beside the app, as
    /// it is flown (it follows the --record file, or one in the temp folder).
    #[arg(long)]
    viewer: bool,
    /// Fly at once instead of waiting for Space.
    #[arg(long)]
    go: bool,
    /// Pace, × real time: 0.5, 1 or 2 (keys 1/2/3 in the app).
    #[arg(long, default_value_t = 1.0)]
    pace: f32,
    /// Show the agent's attention over the camera from the start (key O).
    #[arg(long)]
    overlay: bool,
    /// Window size in points, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    window_size: String,
    /// Close the window after this many steps (with --screenshot-to: take the picture then;
    /// default 40 for a picture).
    #[arg(long, value_name = "N")]
    steps: Option<u64>,
    /// Fly, write a PNG of the window after --steps steps, and close.
    #[arg(long)]
    screenshot_to: Option<PathBuf>,
    /// Re-fly a recorded flight: pick a moment of it in the app ("Re-fly from here"); it is
    /// re-simulated to there with its own controller and pilot, and you take the pilot's
    /// place (the map and flight flags are the recording's).
    #[arg(long, value_name = "F.rrd", conflicts_with_all = ["controller", "weights"])]
    from: Option<PathBuf>,
    /// The flight of --from to re-fly (default: its only flight).
    #[arg(long, requires = "from")]
    flight_id: Option<String>,
    /// Re-fly --from from this time, s, instead of picking it in the app.
    #[arg(long, requires = "from")]
    at: Option<f32>,
}

/// The app cannot open here (no display, or a build without the viewer): exit status 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NoWindow(pub String);

#[cfg(feature = "viewer")]
impl PilotArgs {
    /// A scripted session (the benchmark): `controller` flies `map` at once for `steps`
    /// steps, nobody steering.
    pub fn scripted(map: &str, controller: ControllerSpec, steps: u64) -> Self {
        Self {
            flight: FlightOpts::on(map),
            controller: Some(controller),
            weights: None,
            record: None,
            viewer: false,
            go: true,
            pace: 1.0,
            overlay: false,
            window_size: "1280x720".into(),
            steps: Some(steps),
            screenshot_to: None,
            from: None,
            flight_id: None,
            at: None,
        }
    }
}

/// What a session in the app measured.
#[cfg(feature = "viewer")]
pub struct LiveReport {
    /// How late the last flight's steps started against the 10 Hz schedule.
    pub lateness: Option<rivernav::app::Percentiles>,
    /// What the window measured.
    pub window: rivernav::app::WindowReport,
}

/// Runs `pilot`.
#[cfg(feature = "viewer")]
pub fn run(args: &PilotArgs) -> anyhow::Result<()> {
    let report = session(args)?;
    if let Some(p) = report.lateness {
        println!("control loop: steps started late by {p}");
    }
    if let Some(p) = report.window.frame_ms {
        println!("window: {} frames, frame time {p}", report.window.frames);
    }
    if let Some(p) = &args.screenshot_to {
        println!("screenshot: {}", p.display());
    }
    Ok(())
}

/// Flies in the app until the window closes.
#[cfg(feature = "viewer")]
pub fn session(args: &PilotArgs) -> anyhow::Result<LiveReport> {
    use rivernav::app::{self, AppError, FlightInfo, Stop, WindowOptions};
    use rivernav::runner::{FlightRun, RecordInto, RunError};

    if args.flight.pilot.is_some() {
        bail!("--pilot names a simulated pilot, but in the app you are the pilot: drop --pilot");
    }
    if !rivernav::app::SPEEDS.contains(&args.pace) {
        bail!("bad --pace {}: use 0.5, 1 or 2 (× real time)", args.pace);
    }
    let size = super::view::window_size(&args.window_size)?;
    let origin = args
        .from
        .as_deref()
        .map(|f| rivernav::refly::Origin::read(f, args.flight_id.as_deref()))
        .transpose()?;
    let scenario = match &origin {
        Some(o) => o.scenario(),
        None => args.flight.scenario()?,
    };
    let controller = args
        .controller
        .as_ref()
        .map(|c| c.with_weights(args.weights.as_deref()));
    // A fresh agent for each attempt: the recording's own, or the one named.
    let load_agent = || -> anyhow::Result<Option<rivernav::policy::Loaded>> {
        match &origin {
            Some(o) => Ok(o.controller()?),
            None => load(controller.as_ref()),
        }
    };
    let agent = load_agent()?;
    let id = match (&origin, &controller) {
        (Some(o), _) => format!("{}-from-you", o.id),
        (None, Some(c)) => c.id(),
        (None, None) => "person".to_string(),
    };
    let title = match (&origin, &agent) {
        (Some(o), _) => format!("re-fly {} on {}", o.id, scenario.map),
        (None, Some(_)) => format!("{id} on {} — you watch and take over", scenario.map),
        (None, None) => format!("you fly {}", scenario.map),
    };
    let (port, window) = app::open(WindowOptions {
        title: format!("rivernav pilot: {title}"),
        size,
        close_after: args.steps.or(args.screenshot_to.as_ref().map(|_| 40)),
        screenshot_to: args.screenshot_to.clone(),
    })
    .map_err(|e| match e {
        AppError::NoDisplay => anyhow::Error::new(NoWindow(e.to_string())),
        e => e.into(),
    })?;
    port.controls().update(|s| {
        s.speed = args.pace;
        s.overlay = args.overlay;
    });
    let world = &scenario.world;
    let dt = scenario.config.flight.control_dt_s;
    let mut camera = scenario.camera()?;
    let topdown = camera.topdown(world, 1024)?;
    let (lo, hi) = world.bounds;
    let agent_name = agent.as_ref().map(|a| a.controller.name().to_string());
    let mut agent = agent;
    let mut lateness = None;
    let info = |recorded| FlightInfo {
        title: title.clone(),
        topdown: topdown.clone(),
        bounds: ([lo.x, lo.y], [hi.x, hi.y]),
        length_m: world.river.length_m,
        agent: agent_name.clone(),
        start_paused: !args.go && args.screenshot_to.is_none() && args.steps.is_none(),
        recorded,
    };
    // The recording the viewer beside the app follows: --record's, or a scratch one.
    let record = match (&args.record, args.viewer) {
        (Some(p), _) => Some(p.clone()),
        (None, true) => {
            Some(std::env::temp_dir().join(format!("rivernav-pilot-{}.rrd", std::process::id())))
        }
        (None, false) => None,
    };
    if let (true, Some(path)) = (args.viewer, &record) {
        if args.record.is_none() {
            eprintln!("the viewer beside the app follows {}", path.display());
        }
        open_viewer_beside(path, size);
    }
    let outcome = loop {
        // Re-flying: the person picks the moment first.
        let live_from = match (&origin, args.at) {
            (Some(o), Some(t)) => o.step_at(t)?,
            (Some(o), None) => match port.pick_time(info(Some((o.path(), dt)))) {
                Ok(t) => o.step_at(t)?,
                Err(_) => break None,
            },
            (None, _) => 0,
        };
        let mut hook = match port.flight(info(None), dt) {
            Ok(h) => h.from_step(live_from),
            Err(_) => break None,
        };
        let recording = record
            .as_ref()
            .map(|p| {
                let into = RecordInto::file(p.clone(), &id, &mut camera, world)?;
                Ok::<_, rivernav::camera::CameraError>(match args.viewer {
                    true => into.live(),
                    false => into,
                })
            })
            .transpose()?;
        let mut run =
            FlightRun::new(world, &scenario.map, scenario.config.clone()).sensor(&mut *camera);
        if let Some(a) = agent.take() {
            run = run.loaded(a);
        }
        run = match &origin {
            // The recording's pilot watches until the moment picked; then you do.
            Some(o) => match o.pilot() {
                Some(p) => run.pilot(p),
                None => run,
            }
            .branch_to_person(live_from)
            .record_from(live_from),
            None => run.person(),
        };
        if let Some(r) = recording {
            run = run.record(r);
        }
        let result = run.hook(&mut hook).run();
        lateness = hook.lateness();
        agent = load_agent()?;
        match result {
            Ok(flown) => {
                let s = &flown.summary;
                let why = match (s.finished, s.failures.last()) {
                    (true, _) => "reached the river's end".to_string(),
                    (false, Some(f)) => format!("failed: {}", f.cause.name()),
                    (false, None) => "time limit reached".to_string(),
                };
                println!(
                    "{why}: {:.1} m flown, {} takeover(s), {:.1} s flown by you",
                    s.distance_m, s.interventions, s.pilot_time_s
                );
                port.ended(&why);
                if port.wait_for_restart() == Stop::Closed {
                    break Some(flown.summary);
                }
            }
            Err(RunError::Hook { step, source }) => match source.downcast_ref::<Stop>() {
                Some(Stop::Restart) => continue,
                Some(Stop::Closed) => {
                    println!(
                        "the window was closed at step {step}; the recording keeps the flight up to there"
                    );
                    break None;
                }
                None => return Err(RunError::Hook { step, source }.into()),
            },
            Err(e) => {
                port.ended(&format!("stopped: {e}"));
                return Err(e.into());
            }
        }
    };
    drop(camera);
    let window = window
        .join()
        .map_err(|_| anyhow::anyhow!("the pilot app's thread panicked"))??;
    if let (Some(p), Some(_)) = (&args.record, outcome) {
        println!(
            "recording: {} (open with: rivernav view {})",
            p.display(),
            p.display()
        );
    }
    Ok(LiveReport { lateness, window })
}

/// Opens `rivernav view --follow PATH` in a window of its own beside the app: the embedded
/// viewer shows each attempt as it is flown and stays open after the app closes.
#[cfg(feature = "viewer")]
fn open_viewer_beside(path: &std::path::Path, size: [f32; 2]) {
    // Its output goes to a log of its own: on the caller's pipes it would hold them open
    // until the viewer closes.
    let log = std::env::temp_dir().join(format!("rivernav-viewer-{}.log", std::process::id()));
    let started = std::fs::File::create(&log).and_then(|out| {
        let err = out.try_clone()?;
        let exe = std::env::current_exe()?;
        std::process::Command::new(exe)
            .args(["view", "--follow"])
            .arg(path)
            .args(["--window-size", &format!("{}x{}", size[0], size[1])])
            .stdin(std::process::Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
    });
    if started.is_ok() {
        eprintln!("the viewer's messages: {}", log.display());
    }
    if let Err(e) = started {
        eprintln!(
            "warning: cannot open the viewer beside the app ({e}); open it yourself: rivernav view --follow {}",
            path.display()
        );
    }
}

/// Builds `spec`'s controller, when one is named.
#[cfg(feature = "viewer")]
fn load(spec: Option<&ControllerSpec>) -> anyhow::Result<Option<rivernav::policy::Loaded>> {
    match spec {
        Some(c) => Ok(Some(c.load()?)),
        None => Ok(None),
    }
}

/// Runs `pilot` (this build has no window).
#[cfg(not(feature = "viewer"))]
pub fn run(_args: &PilotArgs) -> anyhow::Result<()> {
    Err(NoWindow(
        "this rivernav was built without the `viewer` feature, which the pilot app needs: rebuild with default features, or fly headless with `rivernav fly`".into(),
    )
    .into())
}
