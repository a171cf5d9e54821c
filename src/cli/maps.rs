//! `rivernav maps`: the catalogue with statistics.

use clap::Args;
use rivernav::world::{World, catalogue};

/// Flags of `maps`.
#[derive(Debug, Args)]
pub struct MapsArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Prints every catalogue map.
pub fn run(args: &MapsArgs) -> anyhow::Result<()> {
    let rows: Vec<_> = catalogue()
        .into_iter()
        .map(|e| {
            let stats = World::generate(&e.spec).stats();
            (e, stats)
        })
        .collect();
    if args.json {
        let list: Vec<_> = rows
            .iter()
            .map(|(e, s)| serde_json::json!({"name": e.name, "role": e.role, "spec": e.spec.to_string(), "stats": s}))
            .collect();
        println!("{}", serde_json::to_string_pretty(&list)?);
        return Ok(());
    }
    let specs: Vec<String> = rows.iter().map(|(e, _)| e.spec.to_string()).collect();
    let w = specs.iter().map(String::len).max().unwrap_or(0);
    println!(
        "{:<7} {:<8} {:<w$} {:>8} {:>10} {:>9} {:>10} {:>6} {:>9} {:>7}",
        "name",
        "role",
        "spec",
        "length",
        "mean width",
        "min width",
        "min radius",
        "trees",
        "branches",
        "bushes"
    );
    for ((e, s), spec) in rows.iter().zip(&specs) {
        println!(
            "{:<7} {:<8} {:<w$} {:>6.0} m {:>8.1} m {:>7.1} m {:>8.0} m {:>6} {:>9} {:>7}",
            e.name,
            e.role,
            spec,
            s.length_m,
            s.mean_width_m,
            s.min_width_m,
            s.min_radius_m,
            s.trees,
            s.branches,
            s.bushes
        );
    }
    Ok(())
}
