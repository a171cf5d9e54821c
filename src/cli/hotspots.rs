//! `rivernav hotspots`: failures over many flight recordings, as one recording (heat maps,
//! cause bar charts, lead-up frames of each hot-spot) and, with `--json`, counts for scripts.

use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::inspect::{analyse, find_recordings, map_entity};
use rivernav::record::{RrdFile, hotspots_blueprint};

/// Flags of `hotspots`.
#[derive(Debug, Args)]
pub struct HotspotsArgs {
    /// Flight recordings (.rrd), or folders searched for them.
    #[arg(required = true)]
    paths: Vec<PathBuf>,
    /// The hot-spots recording to write.
    #[arg(long, default_value = "recordings/hotspots.rrd")]
    out: PathBuf,
    /// Print the counts and hot-spot positions as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `hotspots`.
pub fn run(a: &HotspotsArgs) -> anyhow::Result<()> {
    let files = find_recordings(&a.paths)?;
    // The output may sit inside a folder given: never read it back as a source.
    let files: Vec<PathBuf> = files
        .into_iter()
        .filter(|f| std::fs::canonicalize(f).ok() != std::fs::canonicalize(&a.out).ok())
        .collect();
    let bar = ProgressBar::new(files.len() as u64).with_style(
        ProgressStyle::with_template("reading recordings [{bar:40}] {pos}/{len} ({elapsed})")?
            .progress_chars("=> "),
    );
    let report = analyse(&files, &mut |_| bar.inc(1))?;
    bar.finish_and_clear();
    let maps: Vec<String> = report.maps().iter().map(|m| map_entity(m)).collect();
    let by_controller: Vec<String> = report.by_flown_by.keys().map(|m| map_entity(m)).collect();
    let by_map: Vec<String> = report.by_map.keys().map(|m| map_entity(m)).collect();
    let file = RrdFile::create(
        &a.out,
        hotspots_blueprint(&maps, report.with_frames(), &by_controller, &by_map),
    )?;
    report.write(&file.stream)?;
    let out = file.finish()?;
    for s in &report.unreadable {
        eprintln!("warning: left out {s}");
    }
    for s in &report.skipped {
        eprintln!("warning: left out {s}: the recording holds no outcome (cut short?)");
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "files": report.files,
                "flights": report.flights,
                "failures": report.failures.len(),
                "by_cause": report.by_tag,
                "by_controller": report.by_flown_by,
                "by_map": report.by_map,
                "hotspots": report.hotspots.iter().map(|h| serde_json::json!({
                    "map": h.map, "x_m": h.centre[0], "y_m": h.centre[1],
                    "failures": h.failures.len(), "causes": h.tags,
                })).collect::<Vec<_>>(),
                "out": out,
            }))?
        );
    } else {
        println!("{}\n\n{}", report.markdown(), out.display());
    }
    Ok(())
}
