//! `rivernav baseline`: the behavioural-cloning baseline (`eval::fly_baseline`) as a table.
//! The shipped weights fly (the `RIVERNAV_ASSETS` folder instead when it is set).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rivernav::eval::{baseline_table, fly_baseline};
use rivernav::files::write_atomically;
use rivernav::policy::ControllerSpec;

/// Flags of `baseline`.
#[derive(Debug, Args)]
pub struct BaselineArgs {
    /// Controllers, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "ridge,e2e,vae", value_parser = super::controller_spec)]
    controllers: Vec<ControllerSpec>,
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

/// `rivernav baseline`.
pub fn run(args: &BaselineArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.trials >= 1, "bad --trials 0: fly at least one trial");
    for c in &args.controllers {
        c.load()?;
    }
    let total = (args.maps.len() * args.controllers.len()) as u64 * args.trials;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{msg:28} [{bar:40}] {pos}/{len} flights ({elapsed})")?
            .progress_chars("=> "),
    );
    let trials = fly_baseline(
        &args.controllers,
        &args.maps,
        args.trials,
        &mut |done, c, map| {
            bar.set_position(done as u64);
            bar.set_message(format!("{} on {map}", c.id()));
        },
    )?;
    bar.finish_and_clear();
    let table = baseline_table(&args.controllers, &args.maps, args.trials, &trials);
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
