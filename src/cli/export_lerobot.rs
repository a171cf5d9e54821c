//! `rivernav export-lerobot`: a DAgger run's data set as a LeRobot v3.0 data set.

use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::dagger::{LEROBOT_VERSION, export_lerobot};

/// Flags of `export-lerobot`.
#[derive(Debug, Args)]
pub struct ExportLeRobotArgs {
    /// The `--out` folder of a `rivernav dagger` run.
    run: PathBuf,
    /// The LeRobot data set folder to write (new, or empty).
    #[arg(long)]
    out: PathBuf,
}

/// Runs `export-lerobot`.
pub fn run(args: &ExportLeRobotArgs) -> anyhow::Result<()> {
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} episodes")
            .expect("a valid template"),
    );
    bar.set_message("encoding");
    let summary = export_lerobot(&args.run, &args.out, &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    println!(
        "{} → {} (LeRobot {LEROBOT_VERSION}): {} episodes, {} frames, {} tasks, {} data file(s)",
        args.run.display(),
        summary.dir.display(),
        summary.episodes,
        summary.frames,
        summary.tasks,
        summary.data_files
    );
    println!(
        "open it: rerun {}   load it: LeRobotDataset(\"rivernav\", root=\"{}\")",
        summary.dir.display(),
        summary.dir.display()
    );
    Ok(())
}
