//! The embedded viewer under Xvfb on the software Vulkan driver: it lays a recording out,
//! writes a screenshot and exits 0.
#![cfg(feature = "viewer")]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

/// A private X server for the test, stopped when dropped.
struct Xvfb(Child, String);

impl Xvfb {
    /// Starts Xvfb on a free display it picks itself (`-displayfd`), and returns once it
    /// has said which: it writes the number only when it accepts connections.
    fn start() -> Self {
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1600x1000x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb must be installed (Debian package xvfb; .ci/run installs it)");
        let mut line = String::new();
        let stdout = child.stdout.take().expect("Xvfb's stdout is piped");
        BufReader::new(stdout)
            .read_line(&mut line)
            .expect("Xvfb says its display");
        let number = line.trim();
        assert!(
            !number.is_empty() && number.chars().all(|c| c.is_ascii_digit()),
            "Xvfb did not start (it said '{number}')"
        );
        Xvfb(child, format!(":{number}"))
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn view_screenshots_a_laid_out_recording_and_exits_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("f.rrd");
    let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args([
            "fly",
            "--map",
            "map1",
            "--pilot",
            "expert",
            "--record",
            rrd.to_str().unwrap(),
        ])
        .env("XDG_RUNTIME_DIR", "/tmp")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let x = Xvfb::start();
    // A scratch data folder: the window geometry that eframe may persist stays out of the
    // user's, and a second size shows that an earlier run's is not restored.
    let data = dir.path().join("data");
    for (size, [w, h]) in [("1024x640", [1024, 640]), ("1200x700", [1200, 700])] {
        let png = dir.path().join(format!("shot-{size}.png"));
        let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
            .args(["view", rrd.to_str().unwrap(), "--screenshot-to"])
            .args([png.to_str().unwrap(), "--window-size", size])
            .env("DISPLAY", &x.1)
            .env("XDG_RUNTIME_DIR", "/tmp")
            .env("XDG_DATA_HOME", &data)
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "view failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let img = image::open(&png).expect("a PNG").to_rgb8();
        assert_eq!([img.width(), img.height()], [w, h], "--window-size {size}");
        // A laid-out viewer is not a blank window: many distinct colours.
        let mut colours: Vec<[u8; 3]> = img.pixels().step_by(97).map(|p| p.0).collect();
        colours.sort();
        colours.dedup();
        assert!(
            colours.len() > 200,
            "only {} colours: blank window?",
            colours.len()
        );
    }
}

#[test]
fn view_names_missing_and_corrupt_files() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.rrd");
    std::fs::write(&bad, b"garbage").unwrap();
    for (file, needle) in [(dir.path().join("nope.rrd"), "nope.rrd"), (bad, "bad.rrd")] {
        let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
            .args(["view", file.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains(needle));
    }
}

#[test]
fn the_pilot_app_flies_renders_and_closes_with_its_recording_and_without_a_display_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let (png, rrd) = (dir.path().join("pilot.png"), dir.path().join("live.rrd"));
    let x = Xvfb::start();
    let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args(["pilot", "--map", "map3", "--controller", "vae", "--overlay"])
        .args(["--record", rrd.to_str().unwrap()])
        .args(["--screenshot-to", png.to_str().unwrap(), "--steps", "20"])
        .env("DISPLAY", &x.1)
        .env("XDG_RUNTIME_DIR", "/tmp")
        .env("XDG_DATA_HOME", dir.path())
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "pilot failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("control loop:") && stdout.contains("window:"),
        "{stdout}"
    );
    let img = image::open(&png).expect("a PNG").to_rgb8();
    assert_eq!([img.width(), img.height()], [1280, 720]);
    let mut colours: Vec<[u8; 3]> = img.pixels().step_by(97).map(|p| p.0).collect();
    colours.sort();
    colours.dedup();
    assert!(
        colours.len() > 200,
        "only {} colours: no camera view?",
        colours.len()
    );
    // Closed mid-flight: the recording is committed with the steps flown.
    let rec = rivernav::inspect::Recording::read(&rrd).expect("the live recording");
    let steps = rec.scalars(&rivernav::record::schema::flight_entity(
        "vae",
        rivernav::record::schema::YAW_EXECUTED,
    ));
    assert!(steps.len() >= 20, "{} steps recorded", steps.len());

    let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args(["pilot", "--map", "map3"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no display") && err.contains("rivernav fly"),
        "{err}"
    );
}

#[test]
fn the_pilot_app_re_flies_a_recording_from_a_moment_with_you_at_the_stick() {
    let dir = tempfile::tempdir().unwrap();
    let (f, b) = (dir.path().join("f.rrd"), dir.path().join("b.rrd"));
    let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args([
            "fly",
            "--map",
            "map1",
            "--controller",
            "straight",
            "--pilot",
            "expert",
        ])
        .args(["--record", f.to_str().unwrap()])
        .env("XDG_RUNTIME_DIR", "/tmp")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let x = Xvfb::start();
    let out = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args([
            "pilot",
            "--from",
            f.to_str().unwrap(),
            "--at",
            "2",
            "--steps",
            "10",
        ])
        .args(["--record", b.to_str().unwrap()])
        .env("DISPLAY", &x.1)
        .env("XDG_RUNTIME_DIR", "/tmp")
        .env("XDG_DATA_HOME", dir.path())
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = rivernav::inspect::Recording::read(&b).unwrap();
    let id = "straight-from-you";
    let steps = rec.scalars(&rivernav::record::schema::flight_entity(
        id,
        rivernav::record::schema::YAW_EXECUTED,
    ));
    assert_eq!(
        steps.first().map(|(s, _)| s.step),
        Some(20),
        "live from 2 s"
    );
    assert!(steps.len() >= 10, "{} live steps recorded", steps.len());
    let meta = rec.flight_meta(id).unwrap();
    assert!(meta.branch.is_some_and(|b| b.at_step == 20 && b.person));
}

#[test]
fn a_key_held_in_the_pilot_app_window_is_one_takeover_flown_left() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("keys.rrd");
    let x = Xvfb::start();
    let mut app = Command::new(env!("CARGO_BIN_EXE_rivernav"))
        .args([
            "pilot",
            "--map",
            "map1",
            "--controller",
            "straight",
            "--go",
            "--respawn",
        ])
        .args(["--steps", "60", "--record", rrd.to_str().unwrap()])
        .env("DISPLAY", &x.1)
        .env("XDG_RUNTIME_DIR", "/tmp")
        .env("XDG_DATA_HOME", dir.path())
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let xdotool = |args: &[&str]| {
        Command::new("xdotool")
            .args(args)
            .env("DISPLAY", &x.1)
            .output()
            .expect("xdotool must be installed (Debian package xdotool; .ci/run installs it)")
    };
    // The window, once it is mapped and viewable (xdotool waits for it): focusing one that
    // exists but is not yet mapped fails (BadMatch), and the keys then go nowhere.
    let found = xdotool(&[
        "search",
        "--sync",
        "--onlyvisible",
        "--name",
        "rivernav pilot",
    ]);
    let window = String::from_utf8_lossy(&found.stdout)
        .lines()
        .next()
        .map(str::to_string)
        .expect("the pilot app's window");
    // Real key events (XTEST) to the focused window; without a window manager, focus it.
    xdotool(&["windowfocus", "--sync", &window]);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    xdotool(&["keydown", "Left"]);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    xdotool(&["keyup", "Left"]);
    assert!(app.wait().unwrap().success());

    let rec = rivernav::inspect::Recording::read(&rrd).unwrap();
    let entity = |leaf| rivernav::record::schema::flight_entity("straight", leaf);
    use rivernav::record::schema::{EVENTS, PILOT_IN_CONTROL, YAW_PILOT};
    let takeovers = rec
        .text_log(&entity(EVENTS))
        .into_iter()
        .filter(|(_, _, t)| t.contains("takeover"))
        .count();
    assert_eq!(takeovers, 1, "one key press, one takeover");
    let held = rec
        .scalars(&entity(PILOT_IN_CONTROL))
        .iter()
        .filter(|(_, v)| *v > 0.0)
        .count();
    // 1.5 s held at 10 Hz, give or take the window's and the X server's latency.
    assert!((8..=25).contains(&held), "{held} steps flown by the person");
    let commands = rec.scalars(&entity(YAW_PILOT));
    assert_eq!(commands.len(), held);
    assert!(
        commands.iter().all(|(_, v)| *v > 0.0),
        "Left turns left: {commands:?}"
    );
}
