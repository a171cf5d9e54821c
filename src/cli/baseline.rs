//! `rivernav baseline`: the behavioural-cloning baseline. Each controller (the shipped
//! weights, trained on expert demonstrations from map1–map6 by `rivernav train`; the
//! `RIVERNAV_ASSETS` folder instead when it is set) flies alone from the start of each map until its first
//! failure; the distance before it, per map and controller, as a table.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::record::write_atomically;
use serde::Serialize;

use super::fly::FlightOpts;

/// Flags of `baseline`.
#[derive(Debug, Args)]
pub struct BaselineArgs {
    /// Controllers, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = ["ridge".to_string(), "e2e".to_string(), "vae".to_string()])]
    controllers: Vec<String>,
    /// Maps, comma-separated (default: the six training maps and the two novel ones).
    #[arg(long, value_delimiter = ',', default_values_t = ["map1", "map2", "map3", "map4", "map5", "map6", "novel1", "novel2"].map(String::from))]
    maps: Vec<String>,
    /// Flights per map and controller: the first from the river's start, the others from
    /// seeded random starts.
    #[arg(long, default_value_t = 1)]
    trials: u64,
    /// Write the table here as Markdown, with every flight as JSON beside it (`.json`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print every flight as JSON instead of the table.
    #[arg(long)]
    json: bool,
}

/// One flight of the baseline.
#[derive(Debug, Serialize)]
struct Trial {
    map: String,
    controller: String,
    trial: u64,
    /// `start` (the river's start) or `random` (seeded by the trial).
    start: String,
    /// Distance flown before the first failure (the whole flight if none), m.
    distance_m: f32,
    /// The first failure's cause, or `end` when the river's end was reached.
    outcome: String,
    map_length_m: f32,
}

/// `rivernav baseline`.
pub fn run(args: &BaselineArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.trials >= 1, "bad --trials 0: fly at least one trial");
    for c in &args.controllers {
        rivernav::policy::load_controller(c, None)?;
    }
    let total = (args.maps.len() * args.controllers.len()) as u64 * args.trials;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{msg:28} [{bar:40}] {pos}/{len} flights ({elapsed})")?
            .progress_chars("=> "),
    );
    let mut trials = Vec::new();
    for map in &args.maps {
        for trial in 0..args.trials {
            let start = setup_start(trial);
            let setup = FlightOpts {
                seed: trial,
                start: start.into(),
                ..FlightOpts::on(map)
            }
            .setup()?;
            for c in &args.controllers {
                bar.set_message(format!("{c} on {map}"));
                let flown = setup.fly(Some(c), None, None, None, true)?;
                let s = &flown.summary;
                trials.push(Trial {
                    map: map.clone(),
                    controller: c.clone(),
                    trial,
                    start: start.into(),
                    distance_m: s.distance_before_first_failure_m,
                    outcome: match s.failures.first() {
                        Some(f) => f.cause.name().to_string(),
                        None if s.finished => "end".into(),
                        None => "stopped".into(),
                    },
                    map_length_m: setup.world.river.length_m,
                });
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    let table = markdown(args, &trials);
    if let Some(out) = &args.out {
        write_atomically(out, table.as_bytes())?;
        let json = out.with_extension("json");
        write_atomically(&json, serde_json::to_string_pretty(&trials)?.as_bytes())
            .with_context(|| format!("writing {}", json.display()))?;
        eprintln!("wrote {} and {}", out.display(), json.display());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&trials)?);
    } else {
        print!("{table}");
    }
    Ok(())
}

/// The table: one row per map, one column per controller; each cell the distance before
/// the first failure (mean over trials when there are several) and the first trial's outcome.
fn markdown(args: &BaselineArgs, trials: &[Trial]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Distance before the first failure (m), controller flying alone{}\n",
        if args.trials > 1 {
            format!(", mean of {} trials (first from the start)", args.trials)
        } else {
            " from the river's start".into()
        }
    );
    let _ = writeln!(s, "| map | length (m) | {} |", args.controllers.join(" | "));
    let _ = writeln!(s, "|---|---:|{}", "---:|".repeat(args.controllers.len()));
    for map in &args.maps {
        let length = trials
            .iter()
            .find(|t| &t.map == map)
            .map_or(0.0, |t| t.map_length_m);
        let cells: Vec<String> = args
            .controllers
            .iter()
            .map(|c| {
                let ts: Vec<&Trial> = trials
                    .iter()
                    .filter(|t| &t.map == map && &t.controller == c)
                    .collect();
                let mean = ts.iter().map(|t| t.distance_m).sum::<f32>() / ts.len().max(1) as f32;
                let outcome = ts.first().map_or("", |t| t.outcome.as_str());
                format!("{mean:.1} ({outcome})")
            })
            .collect();
        let _ = writeln!(s, "| {map} | {length:.0} | {} |", cells.join(" | "));
    }
    s
}

/// Where trial `k` starts.
fn setup_start(k: u64) -> &'static str {
    if k == 0 { "start" } else { "random" }
}
