//! Subcommands. Each parses its flags into library types and reports; no simulation here.

mod bench;
mod compare;
mod fly;
mod maps;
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
    /// Benchmarks (run them in release mode).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Runs the parsed command.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::Maps(a) => maps::run(&a),
        Command::Fly(a) => fly::run(&a),
        Command::Demo(a) => fly::demo(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Snapshot(a) => snapshot::run(&a),
        Command::View(a) => view::run(&a),
        Command::Train(a) => train::run(&a),
        Command::Bench(b) => bench::run(&b),
    }
}
