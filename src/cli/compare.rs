//! `rivernav compare`: several controllers from the same start into one recording, side by
//! side; or flights merged from existing recordings into the same layout.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;
use rivernav::inspect::Merge;
use rivernav::policy::load_controller;
use rivernav::record::{RrdFile, compare_blueprint, log_summary_table, summary_table};

use super::fly::{FlightOpts, Flown, Setup, check_min_distance, print_summary, summary_json};

/// Flags of `compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Existing recordings to merge instead of flying (their flights keep their ids; clashing
    /// ids get a suffix).
    files: Vec<PathBuf>,
    #[command(flatten)]
    flight: FlightOpts,
    /// Comma-separated controllers to fly from the same start.
    #[arg(long, default_value = "straight")]
    controllers: String,
    /// The comparison recording to write (.rrd).
    #[arg(long)]
    out: PathBuf,
    /// Print the summaries as JSON (one object per flight in a list).
    #[arg(long)]
    json: bool,
}

/// Flies each controller from the same start into one comparison recording at `out`.
pub fn fly_comparison(
    setup: &Setup,
    names: &[&str],
    out: &std::path::Path,
    quiet: bool,
) -> anyhow::Result<Vec<Flown>> {
    let ids: Vec<String> = names.iter().map(|n| setup.flight_id(Some(n))).collect();
    let rrd = RrdFile::create(out, compare_blueprint(&ids))?;
    setup.log_map(&rrd.stream)?;
    let mut flown: Vec<Flown> = Vec::new();
    for name in names {
        flown.push(setup.fly(Some(name), None, Some(&rrd.stream), None, quiet)?);
    }
    let rows: Vec<_> = flown
        .iter()
        .map(|f| (f.id.clone(), f.summary.clone()))
        .collect();
    let title = format!("{} on {} from the same start", names.join(", "), setup.map);
    log_summary_table(&rrd.stream, &title, &rows)?;
    rrd.finish()?;
    Ok(flown)
}

/// Runs `compare`.
pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    if !args.files.is_empty() {
        return merge(args);
    }
    let names: Vec<&str> = args
        .controllers
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    if names.is_empty() {
        bail!("--controllers is empty: name at least one controller");
    }
    for n in &names {
        load_controller(n, None)?;
    }
    let setup = args.flight.setup()?;
    let flown = fly_comparison(&setup, &names, &args.out, args.json)?;
    if args.json {
        let list: Vec<_> = flown.iter().map(|f| summary_json(f, &setup.map)).collect();
        println!("{}", serde_json::to_string(&list)?);
    } else {
        for f in &flown {
            print_summary(f, &setup.map);
        }
        println!(
            "comparison: {} (open with: rivernav view {})",
            args.out.display(),
            args.out.display()
        );
    }
    check_min_distance(&flown, args.flight.min_distance)
}

fn merge(args: &CompareArgs) -> anyhow::Result<()> {
    let paths: Vec<&std::path::Path> = args.files.iter().map(PathBuf::as_path).collect();
    let merge = Merge::plan(&paths)?;
    for source in &merge.sources {
        if let Some(cut) = &source.truncated {
            eprintln!(
                "warning: '{}' ends early ({cut}); merging what was written",
                source.path.display()
            );
        }
    }
    let rrd = RrdFile::create(&args.out, compare_blueprint(&merge.ids()))?;
    merge.write(&rrd.stream);
    let mut rows = Vec::new();
    for f in &merge.flights {
        let summary = f.summary.clone().with_context(|| {
            format!(
                "'{}' has no summary for flight '{}' (was it cut short?)",
                merge.sources[f.source].path.display(),
                f.source_id
            )
        })?;
        rows.push((f.id.clone(), summary));
    }
    log_summary_table(&rrd.stream, "Merged flights", &rows)?;
    rrd.finish()?;
    print!("{}", summary_table("Merged flights", &rows));
    println!(
        "comparison: {} (open with: rivernav view {})",
        args.out.display(),
        args.out.display()
    );
    Ok(())
}
