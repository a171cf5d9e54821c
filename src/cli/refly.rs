//! `rivernav refly`: re-fly a recorded flight from a time with another controller or a
//! pilot, into a recording that shows the original and the branch side by side.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::refly::{Origin, Successor, refly};
use serde_json::json;

/// Flags of `refly`.
#[derive(Debug, Args)]
pub struct ReflyArgs {
    /// The recording holding the flight (from `fly --record`, `compare`, `demo`, …).
    recording: PathBuf,
    /// The flight to re-fly (its id in the recording; default: its only flight).
    #[arg(long)]
    flight: Option<String>,
    /// The time to re-fly from, s of sim time (rounded to the 0.1 s control step).
    #[arg(long)]
    at: f32,
    /// Who flies from there: a controller (straight, ridge, e2e, vae, onnx:MODEL.onnx) in
    /// the agent's place, or pilot:NAME (expert, beginner, 1–15) flying alone.
    #[arg(long, value_parser = successor)]
    controller: Successor,
    /// The recording to write: the original and the branch side by side (.rrd).
    #[arg(long)]
    out: PathBuf,
    /// Print the outcome as one JSON object.
    #[arg(long)]
    json: bool,
}

fn successor(text: &str) -> Result<Successor, String> {
    Successor::parse(text).map_err(|e| e.to_string())
}

/// Runs `refly`.
pub fn run(args: &ReflyArgs) -> anyhow::Result<()> {
    let origin = Origin::read(&args.recording, args.flight.as_deref())?;
    let at_step = origin.step_at(args.at)?;
    let steps = origin.summary.steps * 2;
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(steps)
    };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} steps ({elapsed})")?
            .progress_chars("=> "),
    );
    bar.set_message(format!(
        "re-simulating {} and re-flying it with {}",
        origin.id,
        args.controller.id()
    ));
    let done = refly(&origin, at_step, &args.controller, &args.out, &mut || {
        bar.inc(1)
    })
    .with_context(|| format!("re-flying '{}' from {} s", origin.id, args.at))?;
    bar.finish_and_clear();
    let outcome = |s: &rivernav::episode::Summary| {
        json!({
            "distance_m": s.distance_m,
            "progress_m": s.progress_m,
            "finished": s.finished,
            "failures": s.failures.len(),
            "interventions": s.interventions,
            "steps": s.steps,
        })
    };
    if args.json {
        println!(
            "{}",
            json!({
                "flight": origin.id,
                "branch": done.branch_id,
                "at_step": done.at_step,
                "original": outcome(&done.original.summary),
                "branch_outcome": outcome(&done.branch.summary),
                "recording": done.out,
            })
        );
    } else {
        for (id, s) in [
            (&origin.id, &done.original.summary),
            (&done.branch_id, &done.branch.summary),
        ] {
            println!(
                "{id}: {:.1} m along the river, {} failure(s), {} takeover(s){}",
                s.progress_m,
                s.failures.len(),
                s.interventions,
                if s.finished { ", reached the end" } else { "" }
            );
        }
        println!(
            "side by side: {} (open with: rivernav view {})",
            done.out.display(),
            done.out.display()
        );
    }
    Ok(())
}
