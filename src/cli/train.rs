//! `rivernav train vae|e2e|ridge|head|assets`: behavioural cloning on simulated expert
//! demonstrations and the β-VAE on frames from random poses (`dagger::clone_expert`,
//! `dagger::train_vae_on_views`), with progress bars.
//!
//! The shipped weights in `assets/` are made by one command: `rivernav train assets` (the
//! β-VAE on 51,000 frames until its held-out curves level off, then the ResNet-8, the head
//! on the new encoder, and the ridge); docs/vae-training says how the shipped set was run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::dagger::{CloneOptions, VAE_MAX_EPOCHS, clone_expert, train_vae_on_views};
use rivernav::experiment::{Line, LinePanel, line_panels};
use rivernav::files::{sha256_file, write_atomically};
use rivernav::nets::{EpochLoss, Plateau, Progress};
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
    /// All shipped weights into the folder `--out` (default assets/): vae, e2e, head on
    /// the new encoder, ridge; the β-VAE's curves into `--curves` (default docs/vae-training).
    Assets,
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
    /// Random views per map (vae): 8,500 × the 6 training maps = 51,000 frames.
    #[arg(long, default_value_t = 8500)]
    views: usize,
    /// Training epochs (default: e2e 4, head 30; vae at most 40, fewer at a plateau).
    #[arg(long)]
    epochs: Option<usize>,
    /// The β-VAE stops once the means of its held-out reconstruction and KL terms over
    /// this many epochs each moved from the window before by at most --plateau-tolerance
    /// of the range the term has spanned (0: train all epochs).
    #[arg(long, default_value_t = 3)]
    plateau_window: usize,
    /// Change of a window mean, as a share of the term's range, that counts as level (vae).
    #[arg(long, default_value_t = 0.05)]
    plateau_tolerance: f64,
    /// Seed of the data, the initialisation and the training.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output weights file (default: assets/vae.safetensors, e2e, ridge, vae_head); for
    /// assets, the folder (default: assets).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The β-VAE whose latents the head is trained on (head).
    #[arg(long, default_value = "assets/vae.safetensors")]
    vae: PathBuf,
    /// Folder for the β-VAE's curves per epoch, vae_curves.csv and vae_curves.png (vae;
    /// for assets the default is docs/vae-training).
    #[arg(long)]
    curves: Option<PathBuf>,
}

/// Runs `train`.
pub fn run(a: &TrainArgs) -> anyhow::Result<()> {
    if !(a.plateau_tolerance.is_finite() && a.plateau_tolerance >= 0.0) {
        anyhow::bail!(
            "--plateau-tolerance {}: give a finite share of 0 or more, e.g. 0.05",
            a.plateau_tolerance
        );
    }
    let plateau = (a.plateau_window > 0).then_some(Plateau {
        window: a.plateau_window,
        tolerance: a.plateau_tolerance,
    });
    let options = |out: PathBuf, encoder: PathBuf| CloneOptions {
        maps: a.maps.clone(),
        episodes: a.episodes,
        steps: a.steps,
        views: a.views,
        epochs: a.epochs,
        plateau,
        seed: a.seed,
        out,
        encoder,
    };
    let controller = |kind| match kind {
        Kind::Vae | Kind::Assets => None,
        Kind::E2e => Some(ControllerKind::E2e),
        Kind::Head => Some(ControllerKind::Vae),
        Kind::Ridge => Some(ControllerKind::Ridge),
    };
    let file = |c: Option<ControllerKind>| {
        c.map_or(VAE_ENCODER_FILE, |c| c.weights_file().unwrap_or_default())
    };
    if a.kind != Kind::Assets {
        let c = controller(a.kind);
        let out = a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("assets").join(file(c)));
        train_one(c, &options(out, a.vae.clone()), a.curves.as_deref())?;
        if let Some(dir) = &a.curves {
            eprintln!("curves: {}", dir.join("vae_curves.png").display());
        }
        return Ok(());
    }
    // All four into a staging folder beside the target, moved in only once all are made,
    // so that a failed run never leaves a new encoder beside a head trained on the old.
    let dir = a.out.clone().unwrap_or_else(|| PathBuf::from("assets"));
    let curves = a
        .curves
        .clone()
        .unwrap_or_else(|| PathBuf::from("docs/vae-training"));
    let staging = dir.join(".train-assets.partial");
    if staging.exists() {
        // What a stopped run left: started again from nothing.
        std::fs::remove_dir_all(&staging)
            .with_context(|| format!("{}: cannot clear the staging folder", staging.display()))?;
    }
    let kinds = [Kind::Vae, Kind::E2e, Kind::Head, Kind::Ridge];
    for (i, kind) in kinds.into_iter().enumerate() {
        eprintln!("[{}/{}] {kind:?}", i + 1, kinds.len());
        let c = controller(kind);
        let o = options(staging.join(file(c)), staging.join(VAE_ENCODER_FILE));
        train_one(c, &o, Some(&staging))?;
    }
    for (from, to) in std::fs::read_dir(&staging)
        .with_context(|| format!("{}: cannot list the new weights", staging.display()))?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<Vec<_>>>()?
        .into_iter()
        .map(|p| {
            let name = p.file_name().unwrap_or_default().to_owned();
            let to = if name.to_string_lossy().starts_with("vae_curves.") {
                curves.join(name)
            } else {
                dir.join(name)
            };
            (p, to)
        })
    {
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("{}: cannot create the folder", parent.display()))?;
        }
        std::fs::rename(&from, &to)
            .with_context(|| format!("cannot move {} to {}", from.display(), to.display()))?;
    }
    std::fs::remove_dir(&staging)
        .with_context(|| format!("{}: cannot remove the staging folder", staging.display()))?;
    eprintln!(
        "the weights are in {}, the β-VAE's curves in {}",
        dir.display(),
        curves.display()
    );
    Ok(())
}

/// Trains one weights file: the β-VAE (`controller` none, its curves into `curves`) or a
/// controller's.
fn train_one(
    controller: Option<ControllerKind>,
    options: &CloneOptions,
    curves: Option<&Path>,
) -> anyhow::Result<()> {
    let started = Instant::now();
    let batches = bar("epoch {msg} [{bar:40}] {pos} batches ({elapsed})")?;
    let mut on_batch = |p: &Progress| {
        batches.set_message(format!("{}/{} loss {:.4}", p.epoch, p.epochs, p.loss));
        batches.inc(1);
    };
    let out = &options.out;
    match controller {
        None => {
            let views = bar("rendering [{bar:40}] {pos}/{len} views ({elapsed})")?;
            views.set_length((options.views * options.maps.len()) as u64);
            // Each epoch's row as it ends, and the curves so far, so a run of hours shows
            // where it is and a stopped one keeps them (its weights are kept per epoch).
            let mut on_epoch = |so_far: &[EpochLoss]| {
                let table = epoch_table(so_far);
                let (header, row) = (table.lines().next(), table.lines().last());
                batches.suspend(|| {
                    if so_far.len() == 1 {
                        eprintln!("{}", header.unwrap_or_default());
                    }
                    eprintln!("{}", row.unwrap_or_default());
                });
                if let Some(dir) = curves
                    && let Err(e) = write_curves(dir, so_far)
                {
                    batches.suspend(|| eprintln!("warning: {e:#}"));
                }
            };
            let (sha, losses) = train_vae_on_views(
                options,
                &mut |n| views.inc(n as u64),
                &mut on_batch,
                &mut on_epoch,
            )?;
            views.finish_and_clear();
            batches.finish_and_clear();
            let epochs = options.epochs.unwrap_or(VAE_MAX_EPOCHS);
            let held_out = losses.iter().all(|l| l.holdout_recon.is_some());
            match options.plateau {
                Some(p) if p.reached(&losses) => eprintln!(
                    "held-out reconstruction and KL levelled off (window {}, tolerance {}) \
                     after {} epochs",
                    p.window,
                    p.tolerance,
                    losses.len()
                ),
                Some(_) if !held_out => eprintln!(
                    "too few images to hold any out: trained all {epochs} epochs, with no \
                     plateau test"
                ),
                Some(p) if epochs < p.window.saturating_mul(2) => eprintln!(
                    "{epochs} epochs are fewer than two windows of {}: no plateau test",
                    p.window
                ),
                Some(_) => eprintln!(
                    "the held-out curves had not levelled off by the last of {epochs} epochs"
                ),
                None => {}
            }
            if let Some(dir) = curves {
                write_curves(dir, &losses)?;
            }
            println!("{}: sha256 {sha}", out.display());
        }
        Some(kind) => {
            let steps = bar("expert flights [{bar:40}] {pos}/{len} steps ({elapsed})")?;
            steps.set_length((options.episodes * options.steps * options.maps.len()) as u64);
            let report = clone_expert(kind, options, &mut || steps.inc(1), &mut on_batch)?;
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
            println!("{}: sha256 {}", out.display(), sha256_file(out)?);
        }
    }
    Ok(())
}

/// The β-VAE's losses per epoch as a table (the CSV's columns).
fn epoch_table(losses: &[EpochLoss]) -> String {
    let cell = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
    let mut table = String::from("epoch,train,recon,kl,holdout,holdout_recon,holdout_kl,seconds\n");
    for l in losses {
        table.push_str(&format!(
            "{},{:.4},{},{},{},{},{},{:.1}\n",
            l.epoch,
            l.train,
            cell(l.recon),
            cell(l.kl),
            cell(l.holdout),
            cell(l.holdout_recon),
            cell(l.holdout_kl),
            l.seconds
        ));
    }
    table
}

/// Writes `vae_curves.csv` and `vae_curves.png` (reconstruction and KL terms, training and
/// held out, per epoch) into `dir`.
fn write_curves(dir: &Path, losses: &[EpochLoss]) -> anyhow::Result<()> {
    write_atomically(&dir.join("vae_curves.csv"), epoch_table(losses).as_bytes())?;
    let line = |name: &str, colour, f: fn(&EpochLoss) -> Option<f64>| Line {
        name: name.to_string(),
        colour,
        points: losses
            .iter()
            .filter_map(|l| Some((l.epoch as f64, f(l)?)))
            .collect(),
    };
    let (train, held) = (
        plotters::style::RGBColor(70, 110, 200),
        plotters::style::RGBColor(220, 110, 40),
    );
    let panels = [
        LinePanel {
            title: "reconstruction (summed BCE per image)".into(),
            y_label: "nats".into(),
            lines: vec![
                line("training", train, |l| l.recon),
                line("held out, at the mean", held, |l| l.holdout_recon),
            ],
        },
        LinePanel {
            title: "KL term per image (before β)".into(),
            y_label: "nats".into(),
            lines: vec![
                line("training", train, |l| l.kl),
                line("held out", held, |l| l.holdout_kl),
            ],
        },
    ];
    line_panels(
        &dir.join("vae_curves.png"),
        "β-VAE training curves",
        "epoch",
        &panels,
    )?;
    Ok(())
}

/// A progress bar in `template`.
fn bar(template: &str) -> anyhow::Result<ProgressBar> {
    let bar = ProgressBar::new(0);
    bar.set_style(ProgressStyle::with_template(template)?.progress_chars("=> "));
    Ok(bar)
}
