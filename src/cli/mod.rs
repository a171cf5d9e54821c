//! Subcommands. Each parses its flags into library types and reports; no simulation here.

mod baseline;
mod bench;
mod compare;
mod dagger;
mod experiment;
mod export_lerobot;
mod export_onnx;
mod fly;
mod hotspots;
mod maps;
mod mcap;
mod pilot;
mod refly;
mod snapshot;
mod train;
mod view;

use clap::{Parser, Subcommand};

pub use pilot::NoWindow;

/// rivernav: fly a UAV down simulated rivers, train vision controllers, inspect flights in Rerun.
#[derive(Debug, Parser)]
#[command(name = "rivernav", version, about)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// List the catalogue maps with their statistics.
    Maps(maps::MapsArgs),
    /// Fly one flight headless and print a summary.
    Fly(fly::FlyArgs),
    /// The main job: ridge, e2e and vae fly novel1 under the expert's supervision into
    /// recordings/demo.rrd, which opens in the viewer.
    Demo(compare::DemoArgs),
    /// Fly several controllers from the same start into one side-by-side recording, or
    /// merge flights from existing recordings.
    Compare(compare::CompareArgs),
    /// Write the camera frame at a point of a map (and the top-down map) as PNG.
    Snapshot(snapshot::SnapshotArgs),
    /// The behavioural-cloning baseline: each controller flies alone from the start of each
    /// map until its first failure; a table of the distances.
    Baseline(baseline::BaselineArgs),
    /// Open recordings in the embedded Rerun viewer, laid out.
    View(view::ViewArgs),
    /// Train a network or the ridge model on simulated expert data; writes safetensors + JSON.
    Train(train::TrainArgs),
    /// Intervention-based DAgger: the pilot demonstrates, then watches the agent, takes
    /// over when it is about to fail, and the policy is retrained on the takeovers.
    Dagger(dagger::DaggerArgs),
    /// Fly it yourself in a window: the agent flies until you steer (arrow keys, A/D or a
    /// gamepad), and the flight streams into a recording.
    Pilot(pilot::PilotArgs),
    /// Re-fly a recorded flight from a time with another controller or a pilot; the
    /// original and the branch side by side in one recording.
    Refly(refly::ReflyArgs),
    /// Write a flight recording as MCAP with Foxglove's schemas (opens in Foxglove and Rerun).
    ExportMcap(mcap::ExportMcapArgs),
    /// Run a controller over the camera images of an MCAP file into a recording.
    ReplayMcap(mcap::ReplayMcapArgs),
    /// Write rivernav's e2e or vae network as ONNX, with its input/output contract.
    ExportOnnx(export_onnx::ExportOnnxArgs),
    /// Write a DAgger run's data set as a LeRobot v3.0 data set (Parquet), for LeRobot
    /// and Rerun's LeRobot importer.
    ExportLerobot(export_lerobot::ExportLeRobotArgs),
    /// The paper's evaluation: DAgger for 15 pilots, test flights, robustness, baselines,
    /// a report with figures and statistics; shardable across a batch scheduler.
    #[command(subcommand)]
    Experiment(experiment::ExperimentCommand),
    /// Crash hot-spots over many flight recordings: heat maps, causes, lead-up frames.
    Hotspots(hotspots::HotspotsArgs),
    /// Benchmarks (run them in release mode).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Parses a `--controller` (clap's value parser; the error lists the names).
fn controller_spec(text: &str) -> Result<rivernav::policy::ControllerSpec, String> {
    rivernav::policy::ControllerSpec::parse(text).map_err(|e| e.to_string())
}

/// Parses a controller kind that learns (clap's value parser).
fn learned_kind(name: &str) -> Result<rivernav::policy::ControllerKind, String> {
    rivernav::policy::ControllerKind::parse_learned(name).map_err(|e| e.to_string())
}

/// Runs the parsed command.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::Maps(a) => maps::run(&a),
        Command::Fly(a) => fly::run(&a),
        Command::Demo(a) => compare::demo(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Snapshot(a) => snapshot::run(&a),
        Command::View(a) => view::run(&a),
        Command::Train(a) => train::run(&a),
        Command::Baseline(a) => baseline::run(&a),
        Command::Dagger(a) => dagger::run_dagger(&a),
        Command::Hotspots(a) => hotspots::run(&a),
        Command::Experiment(e) => experiment::run(&e),
        Command::Bench(b) => bench::run(&b),
        Command::ExportMcap(a) => mcap::export(&a),
        Command::ReplayMcap(a) => mcap::replay_mcap(&a),
        Command::ExportOnnx(a) => export_onnx::run(&a),
        Command::ExportLerobot(a) => export_lerobot::run(&a),
        Command::Refly(a) => refly::run(&a),
        Command::Pilot(a) => pilot::run(&a),
    }
}
