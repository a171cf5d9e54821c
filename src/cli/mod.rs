//! Subcommands. Each parses its flags into library types and reports; no simulation here.

mod bench;
mod compare;
mod fly;
mod maps;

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
        Command::Bench(b) => bench::run(&b),
    }
}
