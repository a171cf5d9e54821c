//! `rivernav export-mcap` (a flight recording as MCAP for Foxglove) and `rivernav
//! replay-mcap` (a controller over the camera stream of any MCAP file).

use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::mcap::{FRAME_HEIGHT, FRAME_WIDTH, McapSource, ReplayOptions, export_flight, replay};
use rivernav::policy::ControllerSpec;

/// Flags of `export-mcap`.
#[derive(Debug, Args)]
pub struct ExportMcapArgs {
    /// The flight recording to export (.rrd).
    file: PathBuf,
    /// The MCAP file to write.
    #[arg(long)]
    out: PathBuf,
    /// The flight to export, when the recording holds several (a comparison).
    #[arg(long)]
    flight: Option<String>,
}

/// Flags of `replay-mcap`.
#[derive(Debug, Args)]
pub struct ReplayMcapArgs {
    /// The MCAP file with camera images (Foxglove protobuf or ROS 2 CDR).
    file: PathBuf,
    /// Controller to run over the frames: straight, ridge, e2e, vae or onnx:MODEL.onnx.
    #[arg(long, value_parser = super::controller_spec)]
    controller: ControllerSpec,
    /// The image topic (default: the file's only one).
    #[arg(long)]
    topic: Option<String>,
    /// Weights instead of the shipped ones (for vae: the MLP head; its encoder
    /// `vae.safetensors` is taken from the same folder when there is one).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// The recording to write (.rrd).
    #[arg(long)]
    out: PathBuf,
}

/// Runs `export-mcap`.
pub fn export(args: &ExportMcapArgs) -> anyhow::Result<()> {
    let report = export_flight(&args.file, args.flight.as_deref(), &args.out)?;
    if let Some(cut) = &report.truncated {
        eprintln!(
            "warning: '{}' is cut short ({cut}); exported up to the cut",
            args.file.display()
        );
    }
    println!(
        "flight '{}' → {} ({:.1} MB, {} bytes)",
        report.flight,
        report.path.display(),
        report.bytes as f64 / 1e6,
        report.bytes
    );
    for (topic, schema, n) in &report.topics {
        println!("  {topic:<26} {schema:<26} {n:>6} messages");
    }
    Ok(())
}

/// Runs `replay-mcap`.
pub fn replay_mcap(args: &ReplayMcapArgs) -> anyhow::Result<()> {
    let source = McapSource::open(&args.file)?;
    // Refuse a bad topic before loading weights or creating the output.
    let topic = source.choose(args.topic.as_deref())?;
    let loaded = args
        .controller
        .with_weights(args.weights.as_deref())
        .load()?;
    let mut controller = loaded.controller;
    if let Some(why) = &source.truncated {
        eprintln!("warning: '{}': {why}", args.file.display());
    }
    let bar = match topic.messages {
        Some(n) => ProgressBar::new(n),
        None => ProgressBar::no_length(),
    };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames ({elapsed})")?
            .progress_chars("=> "),
    );
    bar.set_message(format!("{} on {}", args.controller.id(), topic.topic));
    let options = ReplayOptions {
        topic: Some(&topic.topic),
        out: &args.out,
        weights_sha256: loaded.weights_sha256.as_deref(),
    };
    let result = replay(&source, controller.as_mut(), &options, &mut |done, _| {
        bar.set_position(done)
    });
    bar.finish_and_clear();
    let report = result?;
    if !report.skipped.is_empty() {
        let listed: Vec<String> = report
            .skipped
            .iter()
            .take(5)
            .map(|s| format!("frame {} ({})", s.index, s.reason))
            .collect();
        let more = report.skipped.len().saturating_sub(listed.len());
        eprintln!(
            "warning: skipped {} of {} frames of {} in '{}': {}{}",
            report.skipped.len(),
            report.skipped.len() as u64 + report.frames,
            report.topic,
            args.file.display(),
            listed.join("; "),
            if more > 0 {
                format!("; and {more} more")
            } else {
                String::new()
            }
        );
    }
    if let Some(cut) = &report.cut {
        eprintln!("warning: '{}': {cut}", args.file.display());
    }
    if let Some([w, h]) = report.resized_from {
        println!("frames resized from {w}×{h} to {FRAME_WIDTH}×{FRAME_HEIGHT}");
    }
    println!(
        "{} on {}: {} frames in {:.2} s ({:.1} frames/s) → {} (open with: rivernav view {})",
        args.controller.id(),
        report.topic,
        report.frames,
        report.wall_s,
        report.frames as f64 / report.wall_s.max(1e-9),
        report.out.display(),
        report.out.display()
    );
    Ok(())
}
