//! Where a study's time went: each unit's wall time, the CPU it ran on and the split into
//! DAgger's rendering, pilots, controller and retraining and the test flights
//! (`units/NAME/timing.json`, kept apart from the results, which must not depend on it),
//! and the report's table of them.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::scale::{group_controller, split_unit};
use crate::cpu::{Cpu, Load};
use crate::dagger::Timings;

/// A unit's wall time and the CPU it ran on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Wall time, s.
    pub wall_s: f64,
    /// The CPU (none in studies written before it was kept).
    #[serde(default)]
    pub cpu: Option<Cpu>,
    /// Where the time went (none in studies written before it was kept).
    #[serde(default)]
    pub split: Option<UnitSplit>,
    /// How loaded the machine was meanwhile (none where unknown or not kept).
    #[serde(default)]
    pub load: Option<Load>,
}

/// Where a unit's seconds went. A DAgger flight resumed from its committed chunk counts the
/// seconds it took when it was flown.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct UnitSplit {
    /// DAgger's flights and retraining.
    pub dagger: Timings,
    /// Other training in the unit (Fig. 20's ResNet-8), s.
    #[serde(default)]
    pub other_training_s: f64,
    /// The test flights, everything included, s.
    pub tests_s: f64,
    /// The test flights' rendering, s.
    pub tests_render_s: f64,
}

/// The columns of the report's table, in seconds: wall, then its parts; the last part is
/// what the others leave (I/O, set-up, pictures).
const COLUMNS: [(&str, &str); 8] = [
    ("wall", "wall_s"),
    ("DAgger rendering", "dagger_render_s"),
    ("DAgger pilots and simulation", "dagger_pilots_s"),
    ("DAgger controller", "dagger_controller_s"),
    ("training", "training_s"),
    ("test rendering", "tests_render_s"),
    ("test flights, the rest", "tests_rest_s"),
    ("I/O and the rest", "rest_s"),
];

fn parts(t: &Timing) -> [f64; 8] {
    let s = t.split.unwrap_or_default();
    let d = &s.dagger;
    let controller = d.features_s + d.inference_s;
    let training = d.training_s + s.other_training_s;
    let tests_rest = (s.tests_s - s.tests_render_s).max(0.0);
    let counted = d.render_s + d.simulation_s + controller + training + s.tests_s;
    [
        t.wall_s,
        d.render_s,
        d.simulation_s,
        controller,
        training,
        s.tests_render_s,
        tests_rest,
        (t.wall_s - counted).max(0.0),
    ]
}

/// The group a unit's time is summed in: a pilot's controller kind, or the unit itself.
fn group(unit: &str) -> String {
    let (_, name) = split_unit(unit);
    match name.strip_prefix("pilot").and_then(|n| n.parse().ok()) {
        Some(n) => format!("{} pilots", group_controller(n).name()),
        None if name.starts_with("guest-") => "guests".into(),
        None => name.to_string(),
    }
}

/// One row per unit: its name, its CPU and the share of it stolen, then the columns
/// (`time_split.csv`).
pub(super) fn split_csv(timings: &BTreeMap<String, Timing>) -> String {
    let mut csv = format!(
        "unit,cpu,cpu_stolen_share,{}\n",
        COLUMNS.map(|(_, key)| key).join(",")
    );
    for (unit, t) in timings {
        let cpu = t
            .cpu
            .as_ref()
            .map_or(String::new(), |c| c.model.replace(',', " "));
        let stolen = t.load.map_or(String::new(), |l| format!("{:.3}", l.stolen));
        let cells: Vec<String> = parts(t).iter().map(|v| format!("{v:.1}")).collect();
        let _ = writeln!(csv, "{unit},{cpu},{stolen},{}", cells.join(","));
    }
    csv
}

/// The report's section: seconds per group of units and in all, with each part's share.
pub(super) fn split_markdown(timings: &BTreeMap<String, Timing>, study_seeds: u32) -> String {
    let mut md = String::from("\n## Where the time went\n\n");
    if timings.is_empty() {
        md.push_str("No unit of this study kept its timing (`units/NAME/timing.json`).\n");
        return md;
    }
    let _ = write!(
        md,
        "Seconds summed over the units that kept their timing ({} of them; `report/time_split.csv` has each), on the machines that ran them. Rendering is the camera's; pilots and simulation are the simulated pilots, the flight and its checks; the controller is its features and network; the part after them is what the others leave. Wall-clock figures vary with the machine's load: the last column is the share of the machine's CPU time that its host gave to other machines meanwhile (steal, over the units that kept it, weighted by their wall time).\n\n| units | n | {} | CPU stolen |\n|---|---|{}---|\n",
        timings.len(),
        COLUMNS.map(|(label, _)| label).join(" | "),
        "---|".repeat(COLUMNS.len())
    );
    // Per group: units, the parts' seconds, and the stolen share's wall-weighted sum and weight.
    type Sums = (usize, [f64; 8], [f64; 2]);
    let mut groups: BTreeMap<String, Sums> = BTreeMap::new();
    let mut total: Sums = (0, [0.0; 8], [0.0; 2]);
    for (unit, t) in timings {
        let p = parts(t);
        let stolen = t.load.map(|l| [l.stolen * t.wall_s, t.wall_s]);
        for g in [groups.entry(group(unit)).or_default(), &mut total] {
            g.0 += 1;
            for (sum, part) in g.1.iter_mut().zip(p) {
                *sum += part;
            }
            if let Some([s, w]) = stolen {
                g.2[0] += s;
                g.2[1] += w;
            }
        }
    }
    let row = |md: &mut String, name: &str, (n, v, stolen): &Sums| {
        let cells: Vec<String> = v
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let s_ = match *s < 10.0 {
                    true => format!("{s:.1}"),
                    false => format!("{s:.0}"),
                };
                match (i, v[0] > 0.0) {
                    (0, _) | (_, false) => s_,
                    _ => format!("{s_} ({:.0} %)", 100.0 * s / v[0]),
                }
            })
            .collect();
        let stolen = match stolen[1] > 0.0 {
            true => format!("{:.0} %", 100.0 * stolen[0] / stolen[1]),
            false => "–".to_string(),
        };
        let _ = writeln!(md, "| {name} | {n} | {} | {stolen} |", cells.join(" | "));
    };
    for (name, sums) in &groups {
        row(&mut md, name, sums);
    }
    row(&mut md, "**all**", &total);
    let _ = writeln!(
        md,
        "\nThe units' wall times add up to {:.1} min, {:.1} min per study seed over {study_seeds}: the study's time when one machine runs them one after another.",
        total.1[0] / 60.0,
        total.1[0] / 60.0 / f64::from(study_seeds.max(1))
    );
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timing(wall: f64, render: f64, tests: f64) -> Timing {
        Timing {
            wall_s: wall,
            cpu: None,
            split: Some(UnitSplit {
                dagger: Timings {
                    render_s: render,
                    simulation_s: 1.0,
                    training_s: 2.0,
                    ..Timings::default()
                },
                other_training_s: 0.5,
                tests_s: tests,
                tests_render_s: tests / 2.0,
            }),
            load: None,
        }
    }

    #[test]
    fn parts_add_up_to_the_wall_time() {
        let p = parts(&timing(20.0, 4.0, 6.0));
        assert_eq!(p[1..].iter().sum::<f64>(), 20.0);
        assert_eq!(p[7], 20.0 - 4.0 - 1.0 - 2.5 - 6.0);
        // An old timing without a split counts all of it as the rest.
        let old = Timing {
            wall_s: 5.0,
            cpu: None,
            split: None,
            load: None,
        };
        assert_eq!(parts(&old)[7], 5.0);
    }

    #[test]
    fn units_are_summed_by_group_and_in_all() {
        let stolen = |t: Timing, share| Timing {
            load: Some(Load {
                busy: 1.0 - share,
                idle: 0.0,
                stolen: share,
            }),
            ..t
        };
        let timings: BTreeMap<String, Timing> = [
            (
                "seed1/pilot1".to_string(),
                stolen(timing(20.0, 4.0, 6.0), 0.4),
            ),
            (
                "seed2/pilot2".to_string(),
                stolen(timing(10.0, 2.0, 2.0), 0.1),
            ),
            ("seed1/pilot11".to_string(), timing(30.0, 3.0, 8.0)),
            ("seed1/teach-repeat".to_string(), timing(4.0, 0.0, 3.0)),
        ]
        .into();
        let md = split_markdown(&timings, 2);
        assert!(md.contains("| ridge pilots | 2 | 30 | 6.0 (20 %)"), "{md}");
        assert!(md.contains("| vae pilots | 1 | 30 |"), "{md}");
        assert!(md.contains("| teach-repeat | 1 | 4.0 |"), "{md}");
        assert!(md.contains("| **all** | 4 | 64 |"), "{md}");
        assert!(md.contains("0.5 min per study seed over 2"), "{md}");
        // The stolen share is weighted by wall time, over the units that kept it.
        let line = |start: &str| md.lines().find(|l| l.starts_with(start)).unwrap_or("");
        assert!(line("| ridge pilots |").ends_with("| 30 % |"), "{md}");
        assert!(line("| vae pilots |").ends_with("| – |"), "{md}");
        assert!(line("| **all** |").ends_with("| 30 % |"), "{md}");
        let csv = split_csv(&timings);
        assert_eq!(csv.lines().count(), 5);
        assert!(
            csv.starts_with("unit,cpu,cpu_stolen_share,wall_s,dagger_render_s,"),
            "{csv}"
        );
        assert!(csv.contains("seed1/pilot1,,0.400,20.0,"), "{csv}");
        assert!(csv.contains("seed1/pilot11,,,30.0,"), "{csv}");
    }
}
