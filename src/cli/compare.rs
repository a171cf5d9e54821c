//! `rivernav compare` and `rivernav demo`: several controllers from the same start into one
//! recording, side by side; or flights merged from existing recordings into that layout.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use rivernav::inspect::Merge;
use rivernav::policy::{ControllerKind, ControllerSpec, Views};
use rivernav::record::{RrdFile, compare_blueprint, log_summary_table, summary_table};
use rivernav::runner::Scenario;

use super::fly::{Flight, FlightOpts, check_min_distance, fly, print_summary, summary_json};

/// Flags of `compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Existing recordings to merge instead of flying (their flights keep their ids; clashing
    /// ids get a suffix).
    files: Vec<PathBuf>,
    #[command(flatten)]
    flight: FlightOpts,
    /// Comma-separated controllers to fly from the same start (built-in names, or
    /// onnx:MODEL.onnx).
    #[arg(long, value_delimiter = ',', default_value = "straight", value_parser = super::controller_spec)]
    controllers: Vec<ControllerSpec>,
    /// The comparison recording to write (.rrd).
    #[arg(long)]
    out: PathBuf,
    /// Print the summaries as JSON (one object per flight in a list).
    #[arg(long)]
    json: bool,
}

/// Flies each controller from the same start into one comparison recording at `out`.
pub fn fly_comparison(
    scenario: &Scenario,
    controllers: &[ControllerSpec],
    out: &std::path::Path,
    quiet: bool,
) -> anyhow::Result<Vec<Flight>> {
    let flights: Vec<(String, Views)> = controllers
        .iter()
        .map(|c| (scenario.flight_id(Some(c)), c.kind.info().views))
        .collect();
    let rrd = RrdFile::create(out, compare_blueprint(&flights))?;
    scenario.log_map(&rrd.stream)?;
    let mut flown: Vec<Flight> = Vec::new();
    for c in controllers {
        flown.push(fly(scenario, Some(c), Some(&rrd.stream), None, quiet)?);
    }
    let rows: Vec<_> = flown
        .iter()
        .map(|f| (f.id.clone(), f.flown.summary.clone()))
        .collect();
    let names: Vec<String> = controllers.iter().map(ControllerSpec::id).collect();
    let title = format!(
        "{} on {} from the same start",
        names.join(", "),
        scenario.map
    );
    log_summary_table(&rrd.stream, &title, &rows)?;
    rrd.finish()?;
    Ok(flown)
}

/// Runs `compare`.
pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    if !args.files.is_empty() {
        return merge(args);
    }
    if args.controllers.is_empty() {
        bail!("--controllers is empty: name at least one controller");
    }
    // Refuse missing weights before flying any.
    for c in &args.controllers {
        c.load()?;
    }
    let scenario = args.flight.scenario()?;
    let flown = fly_comparison(&scenario, &args.controllers, &args.out, args.json)?;
    if args.json {
        let list: Vec<_> = flown
            .iter()
            .map(|f| summary_json(f, &scenario.map))
            .collect();
        println!("{}", serde_json::to_string(&list)?);
    } else {
        for f in &flown {
            print_summary(f, &scenario.map);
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
    // Merged flights keep their overlays; what each one is, the flight's own metadata says.
    let any = Views {
        attention: Some("attention"),
        ..Views::default()
    };
    let flights: Vec<(String, Views)> = merge.ids().into_iter().map(|id| (id, any)).collect();
    let rrd = RrdFile::create(&args.out, compare_blueprint(&flights))?;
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

/// Flags of `demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Where to write the recording.
    #[arg(long, default_value = "recordings/demo.rrd")]
    out: PathBuf,
    /// Your own controllers to fly beside the shipped ones, comma-separated
    /// (onnx:MODEL.onnx, or built-in names).
    #[arg(long, value_delimiter = ',', value_parser = super::controller_spec)]
    controller: Vec<ControllerSpec>,
}

/// `rivernav demo`: the shipped controllers (and any `--controller`) fly novel1 from one
/// start under the expert's supervision into `recordings/demo.rrd`, which then opens in the
/// embedded viewer.
pub fn demo(args: &DemoArgs) -> anyhow::Result<()> {
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let scenario = FlightOpts {
        pilot: Some("expert".into()),
        seed: 7,
        ..FlightOpts::on("novel1")
    }
    .scenario()?;
    let mut controllers = ControllerKind::LEARNED
        .map(ControllerSpec::shipped)
        .to_vec();
    for c in &args.controller {
        // Refused before anything flies: a model that cannot load, or a name taken.
        c.load()?;
        if controllers.iter().any(|o| o.id() == c.id()) {
            bail!(
                "--controller {}: the demo already flies a controller named '{}'; rename the model file",
                c.id(),
                c.id()
            );
        }
        controllers.push(c.clone());
    }
    let flown = fly_comparison(&scenario, &controllers, &args.out, false)?;
    for f in &flown {
        print_summary(f, &scenario.map);
    }
    let shown = args.out.display();
    open_in_viewer(&args.out, &format!("demo recording: {shown}"))
}

/// Opens a recording in the embedded viewer, or says how to when there is no display.
#[cfg(feature = "viewer")]
fn open_in_viewer(path: &Path, what: &str) -> anyhow::Result<()> {
    if !rivernav::inspect::has_display() {
        println!(
            "{what}
no display here: open it with `rivernav view {}` on a machine with one",
            path.display()
        );
        return Ok(());
    }
    println!("{what} (opening the viewer)");
    rivernav::inspect::view(&[path.to_path_buf()], &Default::default())?;
    Ok(())
}

/// Says how to open a recording (this build has no viewer).
#[cfg(not(feature = "viewer"))]
fn open_in_viewer(path: &Path, what: &str) -> anyhow::Result<()> {
    println!(
        "{what}
this build has no viewer: open it with `rerun {}` (pip install rerun-sdk==0.36.3)",
        path.display()
    );
    Ok(())
}
