//! The paper's evaluation (section 4) as one study: independent units (one per pilot, the
//! teach-and-repeat baseline, map similarity), each committed as `units/NAME/result.json`
//! when done, so that a killed study resumes without redoing finished units and shards
//! run on any batch scheduler merge into the same report.

mod claims;
mod pictures;
mod plot;
mod report;
mod scale;
mod shard;
mod test_flights;
mod timing;
mod units;

pub use claims::{ALPHA, Claim, Grade, Outcome, Part, RULE};
pub use pictures::{Picture, overlay};
pub use plot::{
    Bars, Histogram, Line, LinePanel, Panel, PlotError, Track, controller_colour, grouped_bars,
    histograms, line_panels, picture_grid, trajectories,
};
pub use report::{ReportError, write_report};
pub use scale::{Guest, Scale, group_controller, split_unit};
pub use shard::{Shard, ShardError, shard_from_env};
pub use test_flights::TestFlights;
pub use timing::{Timing, UnitSplit};
pub use units::{
    GuestResult, IterationResult, PilotResult, SimilarityResult, TeachRepeatResult, UnitContext,
    UnitResult, run_unit,
};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::cpu::{Cpu, CpuTimes};
use crate::dagger::DaggerError;
use crate::files::write_atomically;

/// What `study.json` holds: the scale and which slice of the units this folder runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyFile {
    /// The study's size.
    pub scale: Scale,
    /// The slice (none: every unit).
    pub shard: Option<Shard>,
}

/// Why a study stopped.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A unit failed.
    #[error("unit {unit}: {source}")]
    Unit {
        /// The unit.
        unit: String,
        /// Why.
        source: Box<DaggerError>,
    },
    /// A file could not be read.
    #[error("cannot read '{}'", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A results file is not what the study wrote.
    #[error("'{}' is corrupt", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        #[source]
        source: serde_json::Error,
    },
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] crate::files::FileError),
    /// Folders that do not fit together.
    #[error("{0}")]
    Mismatch(String),
    /// The report could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
}

/// Progress of a study.
#[derive(Debug)]
pub enum StudyProgress<'a> {
    /// A unit starts (`done`: it was committed before).
    Unit {
        /// Its name.
        name: &'a str,
        /// Its position among the units run here, from 1.
        index: usize,
        /// Units run here.
        count: usize,
        /// Whether it was already committed.
        done: bool,
    },
    /// A control step was flown.
    Step,
}

/// The result file of unit `name` under `out`.
pub fn result_path(out: &Path, name: &str) -> PathBuf {
    out.join("units").join(name).join("result.json")
}

fn read_file(path: &Path) -> Result<Vec<u8>, StudyError> {
    std::fs::read(path).map_err(|source| StudyError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// Runs the units of `shard` (all without one) into `out`, resuming committed ones, and,
/// when every unit is here, writes the report (`out/REPORT.md`, the rest in `out/report/`). Wall times go to
/// `units/NAME/timing.json`, apart from the results. An unsharded study resumed with
/// guests it lacks keeps its own and flies only the new ones.
pub fn run_study(
    scale: &Scale,
    shard: Option<Shard>,
    out: &Path,
    record: bool,
    encoder: &Path,
    camera: &mut Camera,
    progress: &mut (dyn FnMut(StudyProgress<'_>) + Send),
) -> Result<Option<PathBuf>, StudyError> {
    crate::threads::on_one_rayon_thread(|| {
        let study_path = out.join("study.json");
        let given = StudyFile {
            scale: scale.clone(),
            shard,
        };
        // The study in the folder, with any new guests joined; written once they flew.
        let (mut joined, mut grew) = (None, false);
        if study_path.exists() {
            let stored: StudyFile = read_json(&study_path)?;
            let same = stored == given;
            // An unsharded study takes further guests; a shard's units would renumber.
            let grown = (!same && stored.shard.is_none() && shard.is_none())
                .then(|| stored.scale.with_new_guests(scale))
                .flatten();
            if !same && grown.is_none() {
                return Err(StudyError::Mismatch(format!(
                    "{} holds a study of another scale, shard or --controller model ({} {:?}); \
                     choose another --out",
                    out.display(),
                    stored.scale.name,
                    stored.shard
                )));
            }
            grew = grown.is_some();
            joined = Some(grown.unwrap_or(stored.scale));
        } else {
            write_json(&study_path, &given)?;
        }
        let scale = joined.as_ref().unwrap_or(scale);
        let all = scale.units();
        let mine: Vec<&String> = all
            .iter()
            .enumerate()
            .filter(|(i, _)| shard.is_none_or(|s| s.owns(*i)))
            .map(|(_, u)| u)
            .collect();
        for (i, name) in mine.iter().enumerate() {
            let path = result_path(out, name);
            let done = path.exists();
            progress(StudyProgress::Unit {
                name,
                index: i + 1,
                count: mine.len(),
                done,
            });
            if done {
                continue;
            }
            let dir = path.parent().expect("units/NAME").to_path_buf();
            let started = Instant::now();
            let ticks = CpuTimes::now();
            let mut on_step = || progress(StudyProgress::Step);
            let mut cx = UnitContext {
                scale,
                dir: &dir,
                record,
                encoder,
                camera,
                on_step: &mut on_step,
                split: UnitSplit::default(),
            };
            let result = run_unit(name, &mut cx).map_err(|source| StudyError::Unit {
                unit: name.to_string(),
                source: Box::new(source),
            })?;
            write_json(
                &dir.join("timing.json"),
                &Timing {
                    wall_s: started.elapsed().as_secs_f64(),
                    cpu: Some(Cpu::here()),
                    split: Some(cx.split),
                    load: ticks.zip(CpuTimes::now()).and_then(|(a, b)| a.until(&b)),
                },
            )?;
            write_json(&path, &result)?;
        }
        if grew {
            write_json(
                &study_path,
                &StudyFile {
                    scale: scale.clone(),
                    shard,
                },
            )?;
        }
        if mine.len() == all.len() {
            let results = read_results(out, &all)?;
            let timings = read_timings(out, &all);
            return Ok(Some(write_report(scale, &results, &timings, out)?));
        }
        Ok(None)
    })
}

/// What `merge` wrote.
#[derive(Debug, Clone)]
pub struct Merged {
    /// The report.
    pub report: PathBuf,
    /// Each distinct CPU that ran units, with the shard folders it ran in.
    pub cpus: Vec<(Cpu, Vec<PathBuf>)>,
}

impl Merged {
    /// Whether the units ran on CPUs with different vector extensions: the networks'
    /// matrix kernels (AVX-512 or AVX2) then round differently, so a unit's figures can
    /// differ in their last digits with the node that ran it.
    pub fn mixed_kernels(&self) -> bool {
        let mut ext: Vec<&Vec<String>> = self.cpus.iter().map(|(c, _)| &c.extensions).collect();
        ext.sort();
        ext.dedup();
        ext.len() > 1
    }
}

/// Merges shard folders into `out`: checks they ran the same scale and, together, every
/// unit; copies the results and the units' timings; keeps which CPUs ran them
/// (`out/cpus.json`); writes the report.
pub fn merge(shards: &[PathBuf], out: &Path) -> Result<Merged, StudyError> {
    let mut scale: Option<Scale> = None;
    let mut found: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut cpus: Vec<(Cpu, Vec<PathBuf>)> = Vec::new();
    for dir in shards {
        let study: StudyFile = read_json(&dir.join("study.json"))?;
        match &scale {
            Some(s) if *s != study.scale => {
                return Err(StudyError::Mismatch(format!(
                    "{} ran scale '{}', the others '{}'",
                    dir.display(),
                    study.scale.name,
                    s.name
                )));
            }
            _ => scale = Some(study.scale.clone()),
        }
        for unit in study.scale.units() {
            let p = result_path(dir, &unit);
            if p.exists() {
                found.entry(unit).or_insert(p.clone());
                let timing = p.with_file_name("timing.json");
                if let Some(cpu) = read_json::<Timing>(&timing).ok().and_then(|t| t.cpu) {
                    match cpus.iter_mut().find(|(c, _)| *c == cpu) {
                        Some((_, dirs)) if dirs.contains(dir) => {}
                        Some((_, dirs)) => dirs.push(dir.clone()),
                        None => cpus.push((cpu, vec![dir.clone()])),
                    }
                }
            }
        }
    }
    let scale = scale.ok_or_else(|| StudyError::Mismatch("no shard folders given".into()))?;
    let all = scale.units();
    let missing: Vec<&String> = all.iter().filter(|u| !found.contains_key(*u)).collect();
    if !missing.is_empty() {
        return Err(StudyError::Mismatch(format!(
            "the shards lack units {missing:?}: run their shards (or resume them) first"
        )));
    }
    write_json(
        &out.join("study.json"),
        &StudyFile {
            scale: scale.clone(),
            shard: None,
        },
    )?;
    for (unit, from) in &found {
        let bytes = read_file(from)?;
        write_atomically(&result_path(out, unit), &bytes)?;
        let timing = from.with_file_name("timing.json");
        if timing.exists() {
            let to = result_path(out, unit).with_file_name("timing.json");
            write_atomically(&to, &read_file(&timing)?)?;
        }
    }
    let listed: Vec<serde_json::Value> = cpus
        .iter()
        .map(|(cpu, dirs)| serde_json::json!({ "cpu": cpu, "shards": dirs }))
        .collect();
    write_json(&out.join("cpus.json"), &listed)?;
    let results = read_results(out, &all)?;
    let timings = read_timings(out, &all);
    Ok(Merged {
        report: write_report(&scale, &results, &timings, out)?,
        cpus,
    })
}

fn read_results(out: &Path, units: &[String]) -> Result<BTreeMap<String, UnitResult>, StudyError> {
    units
        .iter()
        .map(|u| Ok((u.clone(), read_json(&result_path(out, u))?)))
        .collect()
}

/// The units' timings where they kept one (a missing or unreadable `timing.json` only
/// leaves that unit out of the report's time table).
fn read_timings(out: &Path, units: &[String]) -> BTreeMap<String, Timing> {
    units
        .iter()
        .filter_map(|u| {
            let path = result_path(out, u).with_file_name("timing.json");
            Some((u.clone(), read_json(&path).ok()?))
        })
        .collect()
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, StudyError> {
    serde_json::from_slice(&read_file(path)?).map_err(|source| StudyError::Corrupt {
        path: path.to_path_buf(),
        source,
    })
}

fn write_json(path: &Path, value: &impl Serialize) -> Result<(), StudyError> {
    let bytes = serde_json::to_vec_pretty(value).expect("results serialise");
    write_atomically(path, &bytes)?;
    Ok(())
}
