//! Subcommands. Each parses its flags into library types and reports; no simulation here.

mod bench;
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
        Command::Bench(b) => bench::run(&b),
    }
}
