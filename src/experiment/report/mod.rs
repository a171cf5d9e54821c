//! The study's report, a pure function of the units' results and timings: every number as
//! JSON and CSV, each figure as PNG, and `REPORT.md`, which sets each of the paper's claims
//! beside what was measured here and says whether they agree, and where the time went.

mod csv;
mod figures;
mod guests;
mod markdown;
mod numbers;
mod paper_claims;

use csv::write_csvs;
use figures::draw;
use guests::guests_markdown;
use markdown::{markdown, stability_markdown};
use numbers::numbers;
use paper_claims::claims;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::Scale;
use super::claims::Claim;
use super::plot::PlotError;
use super::scale::split_unit;
use super::timing::{Timing, split_csv, split_markdown};
use super::units::{GuestResult, PilotResult, UnitResult};
use crate::files::write_atomically;
use crate::policy::ControllerKind;

/// The report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A figure failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] crate::files::FileError),
    /// Results are missing.
    #[error("the study's results lack {0}")]
    Missing(String),
}

const DIFFICULTIES: [&str; 3] = ["easy", "medium", "hard"];
/// The groups' controllers by name, as the results are keyed.
const RIDGE: &str = ControllerKind::Ridge.name();
const E2E: &str = ControllerKind::E2e.name();
const VAE: &str = ControllerKind::Vae.name();

/// Writes the report for `results` into `out` (`REPORT.md`; the figures, JSON and CSV
/// files and every unit's result in `report/`); with several study seeds, one report per
/// seed in `out/seed-S/` and, in `out/REPORT.md`, each claim's stability across them.
/// Each report ends with where its units' time went (`timings`, `report/time_split.csv`).
/// Returns the path of `out/REPORT.md`.
pub fn write_report(
    scale: &Scale,
    results: &BTreeMap<String, UnitResult>,
    timings: &BTreeMap<String, Timing>,
    out: &Path,
) -> Result<PathBuf, ReportError> {
    if scale.study_seeds <= 1 {
        return Ok(write_seed_report(scale, 1, results, timings, out)?.0);
    }
    let mut per_seed = Vec::new();
    for seed in 1..=scale.study_seeds {
        let of_seed = |u: &&String| split_unit(u).0 == seed;
        let unprefixed = |u: &String| split_unit(u).1.to_string();
        let mine: BTreeMap<String, UnitResult> = results
            .iter()
            .filter(|(u, _)| of_seed(u))
            .map(|(u, r)| (unprefixed(u), r.clone()))
            .collect();
        let my_timings: BTreeMap<String, Timing> = timings
            .iter()
            .filter(|(u, _)| of_seed(u))
            .map(|(u, t)| (unprefixed(u), t.clone()))
            .collect();
        let dir = out.join(format!("seed-{seed}"));
        let (_, claims) = write_seed_report(scale, seed, &mine, &my_timings, &dir)?;
        per_seed.push((seed, claims));
    }
    let dir = out.join("report");
    write(
        &dir,
        "claims_by_seed.json",
        &serde_json::to_vec_pretty(&per_seed).expect("claims serialise"),
    )?;
    write(&dir, "time_split.csv", split_csv(timings).as_bytes())?;
    let md = stability_markdown(scale, &per_seed) + &split_markdown(timings, scale.study_seeds);
    write(out, "REPORT.md", md.as_bytes())
}

/// One study seed's report in `out`; returns its path and its claims.
fn write_seed_report(
    scale: &Scale,
    study_seed: u32,
    results: &BTreeMap<String, UnitResult>,
    timings: &BTreeMap<String, Timing>,
    out: &Path,
) -> Result<(PathBuf, Vec<Claim>), ReportError> {
    let dir = &out.join("report");
    let pilots: Vec<&PilotResult> = results
        .values()
        .filter_map(|r| match r {
            UnitResult::Pilot(p) => Some(p.as_ref()),
            _ => None,
        })
        .collect();
    let teach_repeat = results
        .values()
        .find_map(|r| match r {
            UnitResult::TeachRepeat(t) => Some(t.clone()),
            _ => None,
        })
        .ok_or_else(|| ReportError::Missing("the teach-and-repeat unit".into()))?;
    let similarity = results
        .values()
        .find_map(|r| match r {
            UnitResult::Similarity(s) => Some(s.clone()),
            _ => None,
        })
        .ok_or_else(|| ReportError::Missing("the similarity unit".into()))?;
    let guests: Vec<&GuestResult> = results
        .values()
        .filter_map(|r| match r {
            UnitResult::Guest(g) => Some(g.as_ref()),
            _ => None,
        })
        .collect();
    let mut n = numbers(
        scale,
        study_seed,
        &pilots,
        teach_repeat,
        similarity,
        &guests,
    );
    n.claims = claims(&n, &pilots);
    write(
        dir,
        "results.json",
        &serde_json::to_vec_pretty(&n).expect("numbers serialise"),
    )?;
    for (unit, r) in results {
        write(
            &dir.join("units"),
            &format!("{unit}.json"),
            &serde_json::to_vec_pretty(r).expect("results serialise"),
        )?;
    }
    write_csvs(dir, &n)?;
    draw(dir, &n, &pilots)?;
    write(dir, "time_split.csv", split_csv(timings).as_bytes())?;
    let md = markdown(&n) + &guests_markdown(scale, &n.guests) + &split_markdown(timings, 1);
    Ok((write(out, "REPORT.md", md.as_bytes())?, n.claims))
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, ReportError> {
    let path = dir.join(name);
    Ok(write_atomically(&path, bytes)?)
}
