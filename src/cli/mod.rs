//! Subcommands. Each parses its flags into library types and reports; no simulation here.

mod bench;
mod compare;
mod dagger;
mod experiment;
mod fly;
mod hotspots;
mod maps;
mod mcap;
mod snapshot;
mod train;
mod view;

use clap::{Parser, Subcommand};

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
    /// The main job: the expert flies a catalogue map; writes recordings/demo.rrd.
    Demo(fly::DemoArgs),
    /// Fly several controllers from the same start into one side-by-side recording, or
    /// merge flights from existing recordings.
    Compare(compare::CompareArgs),
    /// Write the camera frame at a point of a map (and the top-down map) as PNG.
    Snapshot(snapshot::SnapshotArgs),
    /// Open recordings in the embedded Rerun viewer, laid out.
    View(view::ViewArgs),
    /// Train a network or the ridge model on simulated expert data; writes safetensors + JSON.
    Train(train::TrainArgs),
    /// Intervention-based DAgger: the pilot demonstrates, then watches the agent, takes
    /// over when it is about to fail, and the policy is retrained on the takeovers.
    Dagger(dagger::DaggerArgs),
    /// Write a flight recording as MCAP with Foxglove's schemas (opens in Foxglove and Rerun).
    ExportMcap(mcap::ExportMcapArgs),
    /// Run a controller over the camera images of an MCAP file into a recording.
    ReplayMcap(mcap::ReplayMcapArgs),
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

/// Keeps rayon to one thread for commands that render and run networks in the same
/// loop: on the software rasterizer, rayon workers left spinning by small parallel jobs
/// starve its threads (a DAgger iteration on 2 cores took 8× longer, 35 s instead of 4.8 s
/// in `bench dagger --controllers vae --steps 100`).
fn one_rayon_thread() {
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global();
}

/// Runs the parsed command.
pub fn run(args: Args) -> anyhow::Result<()> {
    if matches!(
        args.command,
        Command::Dagger(_)
            | Command::Experiment(_)
            | Command::Bench(bench::BenchCommand::Dagger(_))
    ) {
        one_rayon_thread();
    }
    match args.command {
        Command::Maps(a) => maps::run(&a),
        Command::Fly(a) => fly::run(&a),
        Command::Demo(a) => fly::demo(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Snapshot(a) => snapshot::run(&a),
        Command::View(a) => view::run(&a),
        Command::Train(a) => train::run(&a),
        Command::Dagger(a) => dagger::run_dagger(&a),
        Command::Hotspots(a) => hotspots::run(&a),
        Command::Experiment(e) => experiment::run(&e),
        Command::Bench(b) => bench::run(&b),
        Command::ExportMcap(a) => mcap::export(&a),
        Command::ReplayMcap(a) => mcap::replay_mcap(&a),
    }
}
