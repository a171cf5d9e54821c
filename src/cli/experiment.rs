//! `rivernav experiment paper | merge`: the paper's study, whole or sharded, and merging
//! shards into one report.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::camera::{Camera, CameraParams};
use rivernav::experiment::{Guest, Scale, Shard, StudyProgress, merge, run_study};
use rivernav::policy::{ControllerSpec, VAE_ENCODER_FILE, assets_dir};

/// Experiment subcommands.
#[derive(Debug, Subcommand)]
pub enum ExperimentCommand {
    /// Reproduce the paper's study (section 4): DAgger, test flights, robustness, teach
    /// and repeat, map similarity; writes OUT/report (REPORT.md, figures, JSON, CSV).
    Paper(PaperArgs),
    /// Merge shard folders (from `--shard i/n` runs) into one study with its report.
    Merge(MergeArgs),
}

/// Flags of `experiment paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// `quick` (minutes, CI), `paper` (the full protocol) or `smoke` (seconds, plumbing
    /// checks only).
    #[arg(long, default_value = "quick")]
    scale: String,
    /// The study's folder (resumed when it holds the same study).
    #[arg(long, default_value = "runs/paper")]
    out: PathBuf,
    /// Run one slice of the units: `i/n`, or `auto` from Slurm's or Kubernetes'
    /// array-job variables (see deploy/).
    #[arg(long)]
    shard: Option<String>,
    /// Keep every flight as a recording (then `rivernav hotspots OUT`).
    #[arg(long)]
    record: bool,
    /// Run the whole study this many times with independent seeds (pilots, starts,
    /// training, test flights); the report then says per claim in how many it holds.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=10))]
    study_seeds: u32,
    /// Your own controllers (onnx:MODEL.onnx, or built-in names), comma-separated: each is
    /// flown as given through the study's test flights and reported beside the groups'.
    #[arg(long, value_delimiter = ',', value_parser = super::controller_spec)]
    controller: Vec<ControllerSpec>,
}

/// Flags of `experiment merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Shard folders.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// The merged study's folder.
    #[arg(long)]
    out: PathBuf,
}

/// Runs an experiment subcommand.
pub fn run(c: &ExperimentCommand) -> anyhow::Result<()> {
    match c {
        ExperimentCommand::Paper(a) => paper(a),
        ExperimentCommand::Merge(a) => {
            let merged = merge(&a.shards, &a.out)?;
            if merged.mixed_kernels() {
                let listed: Vec<String> = merged
                    .cpus
                    .iter()
                    .map(|(cpu, dirs)| {
                        let dirs: Vec<String> =
                            dirs.iter().map(|d| d.display().to_string()).collect();
                        format!("{cpu} ({})", dirs.join(", "))
                    })
                    .collect();
                eprintln!(
                    "warning: the shards ran on CPUs with different vector extensions: {}. The \
                     networks' matrix kernels (AVX-512 or AVX2) round differently, so units can \
                     differ in their last digits with the node that ran them; {} lists them",
                    listed.join("; "),
                    a.out.join("cpus.json").display()
                );
            }
            println!("{}", merged.report.display());
            Ok(())
        }
    }
}

fn paper(a: &PaperArgs) -> anyhow::Result<()> {
    let guests = a
        .controller
        .iter()
        .map(|spec| {
            // Refused here, before any unit runs, if it cannot fly.
            spec.load()?;
            Ok(Guest::of(spec.clone())?)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let scale = Scale {
        study_seeds: a.study_seeds,
        guests,
        ..Scale::named(&a.scale).ok_or_else(|| {
            anyhow::anyhow!("unknown --scale '{}': use quick, paper or smoke", a.scale)
        })?
    };
    let shard = a
        .shard
        .as_deref()
        .map(|s| Shard::parse(s, &|k| std::env::var(k).ok()))
        .transpose()?;
    let mut camera = Camera::new(CameraParams {
        width: scale.camera_size[0],
        height: scale.camera_size[1],
        ..CameraParams::default()
    })?;
    let started = Instant::now();
    let bar = ProgressBar::new_spinner().with_style(ProgressStyle::with_template(
        "{spinner} unit {msg} ({pos} steps, {elapsed})",
    )?);
    bar.enable_steady_tick(std::time::Duration::from_millis(250));
    let report = run_study(
        &scale,
        shard,
        &a.out,
        a.record,
        &assets_dir()?.join(VAE_ENCODER_FILE),
        &mut camera,
        &mut |p| match p {
            StudyProgress::Unit {
                name,
                index,
                count,
                done,
            } => {
                let state = if done { " (already committed)" } else { "" };
                bar.set_message(format!("{index}/{count} {name}{state}"));
                if done {
                    bar.suspend(|| eprintln!("{name}: already committed"));
                }
            }
            StudyProgress::Step => bar.inc(1),
        },
    )?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    match report {
        Some(r) => println!("{}\nstudy `{}` in {wall:.0} s", r.display(), scale.name),
        None => println!(
            "{}: shard {:?} done in {wall:.0} s; merge the shards with `rivernav experiment merge`",
            a.out.display(),
            shard
        ),
    }
    Ok(())
}
