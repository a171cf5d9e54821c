//! `rivernav train vae|e2e|ridge|head`: behavioural cloning on simulated expert
//! demonstrations and the β-VAE on frames from random poses (`dagger::clone_expert`,
//! `dagger::train_vae_on_views`), with progress bars.
//!
//! The shipped weights in `assets/` are made (head after vae) by the release build with
//! the defaults: `rivernav train vae`, then `e2e`, `head` and `ridge`.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::dagger::{CloneOptions, clone_expert, train_vae_on_views};
use rivernav::files::sha256_file;
use rivernav::nets::Progress;
use rivernav::policy::{ControllerKind, VAE_ENCODER_FILE};
use rivernav::world::TRAINING_MAPS;

/// What to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Kind {
    /// The β-VAE (encoder and decoder) on frames from random poses.
    Vae,
    /// The end-to-end ResNet-8 on expert demonstrations.
    E2e,
    /// The ridge regression on the demonstrations' hand-made features.
    Ridge,
    /// The MLP head on a trained β-VAE's latents of the demonstrations.
    Head,
}

/// Flags of `train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// What to train.
    #[arg(value_enum)]
    kind: Kind,
    /// Maps to take the data from, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = TRAINING_MAPS.map(String::from))]
    maps: Vec<String>,
    /// Expert flights per map (e2e, ridge, head).
    #[arg(long, default_value_t = 2)]
    episodes: usize,
    /// Control steps kept per flight at most (10 per second).
    #[arg(long, default_value_t = 150)]
    steps: usize,
    /// Random views per map (vae).
    #[arg(long, default_value_t = 300)]
    views: usize,
    /// Training epochs (default: vae 3, e2e 4, head 30; ridge has none).
    #[arg(long)]
    epochs: Option<usize>,
    /// Seed of the data, the initialisation and the training.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output weights file (default: assets/vae.safetensors, e2e, ridge, vae_head).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The β-VAE whose latents the head is trained on (head).
    #[arg(long, default_value = "assets/vae.safetensors")]
    vae: PathBuf,
}

/// Runs `train`.
pub fn run(a: &TrainArgs) -> anyhow::Result<()> {
    let controller = match a.kind {
        Kind::Vae => None,
        Kind::E2e => Some(ControllerKind::E2e),
        Kind::Ridge => Some(ControllerKind::Ridge),
        Kind::Head => Some(ControllerKind::Vae),
    };
    let out = a.out.clone().unwrap_or_else(|| {
        let file = controller.map_or(VAE_ENCODER_FILE, |c| c.weights_file().unwrap_or_default());
        PathBuf::from("assets").join(file)
    });
    let options = CloneOptions {
        maps: a.maps.clone(),
        episodes: a.episodes,
        steps: a.steps,
        views: a.views,
        epochs: a.epochs,
        seed: a.seed,
        out: out.clone(),
        encoder: a.vae.clone(),
    };
    let started = Instant::now();
    let batches = bar("epoch {msg} [{bar:40}] {pos} batches ({elapsed})")?;
    let mut on_batch = |p: &Progress| {
        batches.set_message(format!("{}/{} loss {:.4}", p.epoch, p.epochs, p.loss));
        batches.inc(1);
    };
    match controller {
        None => {
            let views = bar("rendering [{bar:40}] {pos}/{len} views ({elapsed})")?;
            views.set_length((a.views * a.maps.len()) as u64);
            let (sha, losses) =
                train_vae_on_views(&options, &mut |n| views.inc(n as u64), &mut on_batch)?;
            views.finish_and_clear();
            batches.finish_and_clear();
            for l in &losses {
                let holdout = l
                    .holdout
                    .map_or(String::new(), |h| format!(", holdout {h:.4}"));
                eprintln!(
                    "epoch {}: train {:.4}{holdout} ({:.0} s)",
                    l.epoch, l.train, l.seconds
                );
            }
            println!("{}: sha256 {sha}", out.display());
        }
        Some(kind) => {
            let steps = bar("expert flights [{bar:40}] {pos}/{len} steps ({elapsed})")?;
            steps.set_length((a.episodes * a.steps * a.maps.len()) as u64);
            let report = clone_expert(kind, &options, &mut || steps.inc(1), &mut on_batch)?;
            steps.finish_and_clear();
            batches.finish_and_clear();
            let loss = report
                .loss
                .map_or(String::new(), |l| format!(", final training loss {l:.4}"));
            eprintln!(
                "trained on {} samples{loss} in {:.0} s",
                report.samples,
                started.elapsed().as_secs_f64()
            );
            println!("{}: sha256 {}", out.display(), sha256_file(&out)?);
        }
    }
    Ok(())
}

/// A progress bar in `template`.
fn bar(template: &str) -> anyhow::Result<ProgressBar> {
    let bar = ProgressBar::new(0);
    bar.set_style(ProgressStyle::with_template(template)?.progress_chars("=> "));
    Ok(bar)
}
