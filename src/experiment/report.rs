//! The study's report, a pure function of the units' results: every number as JSON and
//! CSV, each figure as PNG, and `REPORT.md`, which sets each of the paper's claims beside
//! what was measured here and says whether they agree.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::Scale;
use super::plot::{Bars, Histogram, Panel, PlotError, controller_colour, grouped_bars, histograms};
use super::units::{PilotResult, SimilarityResult, TeachRepeatResult, UnitResult};
use crate::eval::{MeanStd, Welch, mean_std, welch_t_test};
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
const SIGNIFICANCE: f64 = 0.10;

/// One Table 3 entry.
#[derive(Debug, Clone, Serialize)]
struct TTest {
    difficulty: String,
    iteration: u32,
    comparison: String,
    test: Option<Welch>,
    significant: bool,
}

/// Every number of the report.
#[derive(Debug, Clone, Serialize)]
struct Numbers {
    scale: Scale,
    /// Fig. 11: controller → difficulty → per iteration (1…) intervention rate over pilots.
    fig11: BTreeMap<String, BTreeMap<String, Vec<MeanStd>>>,
    table3: Vec<TTest>,
    /// Fig. 12: (pilot label, distance before the first crash over trials).
    fig12: Vec<(String, MeanStd)>,
    /// Fig. 13: (pilot label, average distance per failure).
    fig13: Vec<(String, f64)>,
    /// Table 4: controller → processing time per frame, ms.
    table4: BTreeMap<String, MeanStd>,
    /// The best pilot of each group (lowest last-iteration intervention rate, ties to the
    /// longest mean trial on the test map).
    best: BTreeMap<String, u32>,
    /// Fig. 16: controller → light → average distance per failure.
    fig16: BTreeMap<String, Vec<(String, f64)>>,
    /// Fig. 17: controller → height → average distance per failure.
    fig17: BTreeMap<String, Vec<(f32, f64)>>,
    /// Fig. 18: best VAE and teach-and-repeat, on the training and the test map.
    fig18: Fig18,
    similarity: SimilarityResult,
    test_map_length_m: f32,
}

#[derive(Debug, Clone, Serialize)]
struct Fig18 {
    vae_pilot: Option<u32>,
    vae_training_map_m: Option<f32>,
    vae_test_map_m: Option<f64>,
    teach_repeat: TeachRepeatResult,
}

fn label(p: &PilotResult) -> String {
    format!("{} p{}", p.controller.name(), p.pilot)
}

/// Distance before the first failure over the pilot's trials on the test map (Fig. 12), m.
fn trials(p: &PilotResult) -> MeanStd {
    mean_std(&p.trials_m.iter().map(|&d| f64::from(d)).collect::<Vec<_>>())
}

/// Writes the report for `results`: `out/REPORT.md`, and the figures, JSON and CSV files
/// in `out/report/`; returns the path of `REPORT.md`.
pub fn write_report(
    scale: &Scale,
    results: &BTreeMap<String, UnitResult>,
    out: &Path,
) -> Result<PathBuf, ReportError> {
    let dir = &out.join("report");
    let pilots: Vec<&PilotResult> = results
        .values()
        .filter_map(|r| match r {
            UnitResult::Pilot(p) => Some(p),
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
    let n = numbers(scale, &pilots, teach_repeat, similarity);
    write(
        dir,
        "results.json",
        &serde_json::to_vec_pretty(&n).expect("numbers serialise"),
    )?;
    write_csvs(dir, &n)?;
    draw(dir, &n, &pilots)?;
    let md = markdown(&n);
    write(out, "REPORT.md", md.as_bytes())
}

fn by_group<'a>(pilots: &[&'a PilotResult], c: ControllerKind) -> Vec<&'a PilotResult> {
    pilots
        .iter()
        .copied()
        .filter(|p| p.controller == c)
        .collect()
}

fn ir(p: &PilotResult, difficulty: &str, k: u32) -> Option<f64> {
    let it = p.iterations.iter().find(|i| i.iteration == k)?;
    Some(f64::from(
        it.by_difficulty.get(difficulty)?.intervention_rate,
    ))
}

fn numbers(
    scale: &Scale,
    pilots: &[&PilotResult],
    teach_repeat: TeachRepeatResult,
    similarity: SimilarityResult,
) -> Numbers {
    let iterations: Vec<u32> = (1..=scale.iterations).collect();
    let mut fig11 = BTreeMap::new();
    for c in ControllerKind::LEARNED {
        let group = by_group(pilots, c);
        let mut per = BTreeMap::new();
        for d in DIFFICULTIES {
            let v: Vec<MeanStd> = iterations
                .iter()
                .map(|&k| mean_std(&group.iter().filter_map(|p| ir(p, d, k)).collect::<Vec<_>>()))
                .collect();
            per.insert(d.to_string(), v);
        }
        fig11.insert(c.name().to_string(), per);
    }
    let mut table3 = Vec::new();
    for d in DIFFICULTIES {
        for &k in &iterations {
            let rates = |c| {
                by_group(pilots, c)
                    .iter()
                    .filter_map(|p| ir(p, d, k))
                    .collect::<Vec<_>>()
            };
            let vae = rates(ControllerKind::Vae);
            for other in [ControllerKind::Ridge, ControllerKind::E2e] {
                let test = welch_t_test(&rates(other), &vae);
                table3.push(TTest {
                    difficulty: d.into(),
                    iteration: k,
                    comparison: format!("{} vs vae", other.name()),
                    significant: test.is_some_and(|t| t.p < SIGNIFICANCE && t.t > 0.0),
                    test,
                });
            }
        }
    }
    let mut fig12: Vec<(String, MeanStd)> = pilots.iter().map(|p| (label(p), trials(p))).collect();
    fig12.sort_by(|a, b| b.1.mean.total_cmp(&a.1.mean).then(a.0.cmp(&b.0)));
    let mut fig13: Vec<(String, f64)> = pilots
        .iter()
        .map(|p| (label(p), f64::from(p.random_starts.distance_per_failure_m)))
        .collect();
    fig13.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut table4 = BTreeMap::new();
    let mut best = BTreeMap::new();
    let mut fig16 = BTreeMap::new();
    let mut fig17 = BTreeMap::new();
    for c in ControllerKind::LEARNED {
        let group = by_group(pilots, c);
        table4.insert(
            c.name().to_string(),
            mean_std(
                &group
                    .iter()
                    .filter_map(|p| p.processing_ms.map(f64::from))
                    .collect::<Vec<_>>(),
            ),
        );
        let last = |p: &PilotResult| {
            p.iterations
                .last()
                .map_or(f64::INFINITY, |i| f64::from(i.combined.intervention_rate))
        };
        // Ties in the last iteration's rate (often all 0 %) go to the longest flights on
        // the test map, then to the lower pilot number.
        if let Some(b) = group.iter().min_by(|a, b| {
            last(a)
                .total_cmp(&last(b))
                .then(trials(b).mean.total_cmp(&trials(a).mean))
                .then(a.pilot.cmp(&b.pilot))
        }) {
            best.insert(c.name().to_string(), b.pilot);
            fig16.insert(
                c.name().to_string(),
                b.lights
                    .iter()
                    .map(|(l, m)| (l.clone(), f64::from(m.distance_per_failure_m)))
                    .collect(),
            );
            fig17.insert(
                c.name().to_string(),
                b.heights
                    .iter()
                    .map(|(h, m)| (*h, f64::from(m.distance_per_failure_m)))
                    .collect(),
            );
        }
    }
    let vae_best = best
        .get(VAE)
        .and_then(|n| pilots.iter().find(|p| p.pilot == *n));
    let fig18 = Fig18 {
        vae_pilot: vae_best.map(|p| p.pilot),
        vae_training_map_m: vae_best.map(|p| p.training_map_m),
        vae_test_map_m: vae_best.map(|p| trials(p).mean),
        teach_repeat,
    };
    Numbers {
        scale: scale.clone(),
        fig11,
        table3,
        fig12,
        fig13,
        table4,
        best,
        fig16,
        fig17,
        fig18,
        similarity,
        test_map_length_m: pilots.first().map_or(0.0, |p| p.test_map_length_m),
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, ReportError> {
    let path = dir.join(name);
    Ok(write_atomically(&path, bytes)?)
}

fn write_csvs(dir: &Path, n: &Numbers) -> Result<(), ReportError> {
    let mut fig11 = String::from("controller,difficulty,iteration,mean,std,pilots\n");
    for (c, per) in &n.fig11 {
        for (d, v) in per {
            for (k, m) in v.iter().enumerate() {
                let _ = writeln!(
                    fig11,
                    "{c},{d},{},{:.5},{:.5},{}",
                    k + 1,
                    m.mean,
                    m.std,
                    m.n
                );
            }
        }
    }
    write(dir, "fig11_intervention_rate.csv", fig11.as_bytes())?;
    let mut t3 = String::from("difficulty,iteration,comparison,t,df,p,significant\n");
    for t in &n.table3 {
        let (tt, df, p) = t
            .test
            .map_or((f64::NAN, f64::NAN, f64::NAN), |w| (w.t, w.df, w.p));
        let _ = writeln!(
            t3,
            "{},{},{},{tt:.4},{df:.3},{p:.5},{}",
            t.difficulty, t.iteration, t.comparison, t.significant
        );
    }
    write(dir, "table3_welch.csv", t3.as_bytes())?;
    let mut f12 = String::from("pilot,mean_m,std_m,trials\n");
    for (l, m) in &n.fig12 {
        let _ = writeln!(f12, "{l},{:.2},{:.2},{}", m.mean, m.std, m.n);
    }
    write(dir, "fig12_max_distance.csv", f12.as_bytes())?;
    let mut f13 = String::from("pilot,distance_per_failure_m\n");
    for (l, d) in &n.fig13 {
        let _ = writeln!(f13, "{l},{d:.2}");
    }
    write(dir, "fig13_distance_per_failure.csv", f13.as_bytes())?;
    let mut t4 = String::from("controller,mean_ms,std_ms,pilots\n");
    for (c, m) in &n.table4 {
        let _ = writeln!(t4, "{c},{:.4},{:.4},{}", m.mean, m.std, m.n);
    }
    write(dir, "table4_processing_time.csv", t4.as_bytes())?;
    let mut f16 = String::from("controller,pilot,light,distance_per_failure_m\n");
    for (c, v) in &n.fig16 {
        for (l, d) in v {
            let _ = writeln!(f16, "{c},{},{l},{d:.2}", n.best[c]);
        }
    }
    write(dir, "fig16_light.csv", f16.as_bytes())?;
    let mut f17 = String::from("controller,pilot,height_m,distance_per_failure_m\n");
    for (c, v) in &n.fig17 {
        for (h, d) in v {
            let _ = writeln!(f17, "{c},{},{h},{d:.2}", n.best[c]);
        }
    }
    write(dir, "fig17_height.csv", f17.as_bytes())?;
    let f = &n.fig18;
    let f18 = format!(
        "controller,training_map_m,test_map_m,route_error_m\nvae,{},{},\nteach_repeat,{:.2},{:.2},{:.3}\n",
        f.vae_training_map_m
            .map_or(String::new(), |d| format!("{d:.2}")),
        f.vae_test_map_m
            .map_or(String::new(), |d| format!("{d:.2}")),
        f.teach_repeat.training_map_m,
        f.teach_repeat.test_map_m,
        f.teach_repeat.route_error_m
    );
    write(dir, "fig18_teach_repeat.csv", f18.as_bytes())?;
    let mut sim = String::from("pair,at,rmse,ssim,phash_bits\n");
    for (pair, v) in [
        ("train_vs_test", &n.similarity.train_vs_test),
        ("train_vs_train", &n.similarity.train_vs_train),
    ] {
        for s in v {
            let _ = writeln!(
                sim,
                "{pair},{},{:.4},{:.4},{}",
                s.at, s.rmse, s.ssim, s.phash_bits
            );
        }
    }
    write(dir, "map_similarity.csv", sim.as_bytes())?;
    Ok(())
}

fn draw(dir: &Path, n: &Numbers, pilots: &[&PilotResult]) -> Result<(), ReportError> {
    let iterations: Vec<String> = (1..=n.scale.iterations)
        .map(|k| format!("iteration {k}"))
        .collect();
    let panels: Vec<Panel> = DIFFICULTIES
        .iter()
        .map(|d| Panel {
            title: format!("{d} maps"),
            categories: iterations.clone(),
            series: n
                .fig11
                .iter()
                .map(|(c, per)| Bars {
                    name: c.clone(),
                    colour: controller_colour(c),
                    values: per[*d]
                        .iter()
                        .map(|m| {
                            m.mean
                                .is_finite()
                                .then_some((100.0 * m.mean, 100.0 * m.std))
                        })
                        .collect(),
                })
                .collect(),
        })
        .collect();
    grouped_bars(
        &dir.join("fig11_intervention_rate.png"),
        "Fig. 11: intervention rate during DAgger (mean ± std over pilots)",
        "intervention rate (%)",
        &panels,
    )?;
    let single = |labels: Vec<String>, values: Vec<(f64, f64)>| -> Vec<Panel> {
        let series = ControllerKind::LEARNED
            .iter()
            .map(|c| Bars {
                name: c.name().into(),
                colour: controller_colour(c.name()),
                values: labels
                    .iter()
                    .zip(&values)
                    .map(|(l, v)| l.starts_with(&format!("{} ", c.name())).then_some(*v))
                    .collect(),
            })
            .collect();
        vec![Panel {
            title: String::new(),
            categories: labels,
            series,
        }]
    };
    let (l12, v12): (Vec<String>, Vec<(f64, f64)>) = n
        .fig12
        .iter()
        .map(|(l, m)| (l.clone(), (m.mean, m.std)))
        .unzip();
    grouped_bars(
        &dir.join("fig12_max_distance.png"),
        &format!(
            "Fig. 12: distance before the first failure on {} (mean ± std over trials)",
            n.scale.test_map
        ),
        "distance (m)",
        &single(l12, v12),
    )?;
    let (l13, v13): (Vec<String>, Vec<(f64, f64)>) =
        n.fig13.iter().map(|(l, d)| (l.clone(), (*d, 0.0))).unzip();
    grouped_bars(
        &dir.join("fig13_distance_per_failure.png"),
        &format!(
            "Fig. 13: average distance per failure on {}, random starts",
            n.scale.test_map
        ),
        "distance per failure (m)",
        &single(l13, v13),
    )?;
    let t4: Vec<Panel> = vec![Panel {
        title: String::new(),
        categories: vec!["processing time".into()],
        series: n
            .table4
            .iter()
            .map(|(c, m)| Bars {
                name: c.clone(),
                colour: controller_colour(c),
                values: vec![m.mean.is_finite().then_some((m.mean, m.std))],
            })
            .collect(),
    }];
    grouped_bars(
        &dir.join("fig14_processing_time.png"),
        "Fig. 14 / Table 4: processing time per frame",
        "ms per frame",
        &t4,
    )?;
    let lights = ["dark", "normal", "bright"];
    let f16 = vec![Panel {
        title: String::new(),
        categories: lights.iter().map(|l| l.to_string()).collect(),
        series: n
            .fig16
            .iter()
            .map(|(c, v)| Bars {
                name: format!("{c} (pilot {})", n.best[c]),
                colour: controller_colour(c),
                values: lights
                    .iter()
                    .map(|l| v.iter().find(|(x, _)| x == l).map(|(_, d)| (*d, 0.0)))
                    .collect(),
            })
            .collect(),
    }];
    grouped_bars(
        &dir.join("fig16_light.png"),
        "Fig. 16: average distance per failure under three lights",
        "distance per failure (m)",
        &f16,
    )?;
    let f17 = vec![Panel {
        title: String::new(),
        categories: n.scale.heights_m.iter().map(|h| format!("{h} m")).collect(),
        series: n
            .fig17
            .iter()
            .map(|(c, v)| Bars {
                name: format!("{c} (pilot {})", n.best[c]),
                colour: controller_colour(c),
                values: n
                    .scale
                    .heights_m
                    .iter()
                    .map(|h| v.iter().find(|(x, _)| x == h).map(|(_, d)| (*d, 0.0)))
                    .collect(),
            })
            .collect(),
    }];
    grouped_bars(
        &dir.join("fig17_height.png"),
        "Fig. 17: average distance per failure at four heights (leaving the river fails)",
        "distance per failure (m)",
        &f17,
    )?;
    let f = &n.fig18;
    let f18 = vec![Panel {
        title: String::new(),
        categories: vec![
            format!("training map ({})", n.scale.maps[0]),
            format!("test map ({})", n.scale.test_map),
        ],
        series: vec![
            Bars {
                name: format!(
                    "vae (pilot {})",
                    f.vae_pilot.map_or("-".into(), |p| p.to_string())
                ),
                colour: controller_colour(VAE),
                values: vec![
                    f.vae_training_map_m.map(|d| (f64::from(d), 0.0)),
                    f.vae_test_map_m.map(|d| (d, 0.0)),
                ],
            },
            Bars {
                name: "visual teach and repeat".into(),
                colour: RGB_GREY,
                values: vec![
                    Some((f64::from(f.teach_repeat.training_map_m), 0.0)),
                    Some((f64::from(f.teach_repeat.test_map_m), 0.0)),
                ],
            },
        ],
    }];
    grouped_bars(
        &dir.join("fig18_teach_repeat.png"),
        "Fig. 18: distance before the first failure, VAE vs teach and repeat",
        "distance (m)",
        &f18,
    )?;
    let panels19: Vec<(String, Vec<Histogram>)> = ControllerKind::LEARNED
        .iter()
        .map(|c| {
            let group = by_group(pilots, *c);
            let all: Vec<[f32; 2]> = group
                .iter()
                .flat_map(|p| p.commands.iter().copied())
                .collect();
            (
                format!("{} group", c.name()),
                vec![
                    Histogram {
                        name: "pilot".into(),
                        colour: RGB_GREY,
                        values: all.iter().map(|c| f64::from(c[0])).collect(),
                    },
                    Histogram {
                        name: "model".into(),
                        colour: controller_colour(c.name()),
                        values: all.iter().map(|c| f64::from(c[1])).collect(),
                    },
                ],
            )
        })
        .collect();
    histograms(
        &dir.join("fig19_commands.png"),
        "Fig. 19: pilot commands and model predictions",
        "yaw rate (deg/s)",
        (-45.0, 45.0),
        18,
        &panels19,
    )?;
    Ok(())
}

const RGB_GREY: plotters::style::RGBColor = plotters::style::RGBColor(120, 120, 120);

fn verdict(agrees: Option<bool>) -> &'static str {
    match agrees {
        Some(true) => "**agrees**",
        Some(false) => "**does not agree**",
        None => "**not measurable here**",
    }
}

fn markdown(n: &Numbers) -> String {
    let mut s = String::new();
    let scale = &n.scale;
    let _ = writeln!(
        s,
        "# rivernav reproduction report (scale `{}`)\n\n{} pilots ({} per group: ridge, e2e, vae), maps {}, {} DAgger iterations of {} steps per map, camera {}×{}; test map {} ({:.0} m).\nFigures: `report/fig*.png`; every number: `report/results.json` and the CSV files beside it.\n",
        scale.name,
        3 * scale.pilots_per_group,
        scale.pilots_per_group,
        scale.maps.join(", "),
        scale.iterations,
        scale.steps_per_flight,
        scale.camera_size[0],
        scale.camera_size[1],
        scale.test_map,
        n.test_map_length_m
    );
    if scale.name != "paper" {
        let _ = writeln!(
            s,
            "> This is the `{}` scale: few pilots and short flights, so most comparisons rest on 2 values per group and test flights stop after {} steps ({:.0} m). It shows the pipeline end to end; it cannot confirm or refute the paper. Run `--scale paper` for that.\n",
            scale.name,
            scale.trial_steps,
            scale.trial_steps as f32 * 0.2
        );
    }
    let mean_ir = |c: &str, d: &str, k: usize| n.fig11[c][d].get(k).map_or(f64::NAN, |m| m.mean);
    let last = scale.iterations as usize - 1;

    // H1 / Fig. 11.
    let mut wins = 0;
    let mut cells = 0;
    for d in DIFFICULTIES {
        for k in 0..=last {
            let v = mean_ir(VAE, d, k);
            if v.is_finite() {
                cells += 1;
                if v < mean_ir(RIDGE, d, k) && v < mean_ir(E2E, d, k) {
                    wins += 1;
                }
            }
        }
    }
    let _ = writeln!(
        s,
        "## H1 and Fig. 11: intervention rate\n\n| difficulty | iteration | ridge | e2e | vae |\n|---|---|---|---|---|"
    );
    for d in DIFFICULTIES {
        for k in 0..=last {
            let cell = |c: &str| {
                let m = &n.fig11[c][d][k];
                format!("{:.1} ± {:.1} %", 100.0 * m.mean, 100.0 * m.std)
            };
            let _ = writeln!(
                s,
                "| {d} | {} | {} | {} | {} |",
                k + 1,
                cell(RIDGE),
                cell(E2E),
                cell(VAE)
            );
        }
    }
    let _ = writeln!(
        s,
        "\n- Paper: \"the VAE-based controller has the lowest intervention rate across various maps with different difficulty levels\" — here the VAE is lowest in {wins} of {cells} (difficulty, iteration) cells: {}.",
        verdict((cells > 0).then_some(wins == cells))
    );
    let decreasing: Vec<String> = [RIDGE, E2E, VAE]
        .iter()
        .filter(|c| {
            DIFFICULTIES
                .iter()
                .map(|d| mean_ir(c, d, last) - mean_ir(c, d, 0))
                .sum::<f64>()
                < 0.0
        })
        .map(|c| c.to_string())
        .collect();
    let _ = writeln!(
        s,
        "- Paper: \"the intervention rate from human pilots decreases as the training iteration increases\" — from iteration 1 to {}, summed over difficulties, it falls for: {}: {}.",
        scale.iterations,
        if decreasing.is_empty() {
            "none".to_string()
        } else {
            decreasing.join(", ")
        },
        verdict(Some(decreasing.len() == 3))
    );
    let hard_highest = [RIDGE, E2E, VAE].iter().all(|c| {
        (0..=last)
            .all(|k| mean_ir(c, "hard", k) >= mean_ir(c, "easy", k).max(mean_ir(c, "medium", k)))
    });
    let _ = writeln!(
        s,
        "- Paper: \"the intervention rate in [hard] maps are higher than in the easy and medium maps\" — {}.\n",
        verdict(Some(hard_highest))
    );
    if scale.iterations < 2 || n.fig11[VAE]["easy"].first().is_none_or(|m| m.n < 2) {
        let _ = writeln!(
            s,
            "  (With fewer than two pilots per group there is no spread to test.)\n"
        );
    }

    // Table 3.
    let _ = writeln!(
        s,
        "## Table 3: Welch's t-tests of the intervention rate (α = {SIGNIFICANCE})\n\n| difficulty | iteration | comparison | t | df | p | VAE significantly lower |\n|---|---|---|---|---|---|---|"
    );
    let mut significant = 0;
    let mut tested = 0;
    for t in &n.table3 {
        let (tt, df, p) = t.test.map_or(("–".into(), "–".into(), "–".into()), |w| {
            (
                format!("{:.2}", w.t),
                format!("{:.1}", w.df),
                format!("{:.3}", w.p),
            )
        });
        tested += usize::from(t.test.is_some());
        significant += usize::from(t.significant);
        let _ = writeln!(
            s,
            "| {} | {} | {} | {tt} | {df} | {p} | {} |",
            t.difficulty,
            t.iteration,
            t.comparison,
            if t.significant { "yes" } else { "no" }
        );
    }
    let _ = writeln!(
        s,
        "\n- Paper: the VAE \"outperforms\" the other two with p < α in most cells of Table 3 — here {significant} of {tested} tests are significant: {}.\n",
        verdict((tested > 0).then_some(significant * 2 > tested))
    );

    // Fig. 12, 13.
    let group_mean = |v: &[(String, f64)], c: &str| {
        let xs: Vec<f64> = v
            .iter()
            .filter(|(l, _)| l.starts_with(&format!("{c} ")))
            .map(|(_, d)| *d)
            .collect();
        mean_std(&xs).mean
    };
    let f12: Vec<(String, f64)> = n.fig12.iter().map(|(l, m)| (l.clone(), m.mean)).collect();
    let _ = writeln!(
        s,
        "## H2, Fig. 12 and 13: the novel test map\n\n| pilot | distance before the first crash (m) | average distance per failure (m) |\n|---|---|---|"
    );
    for (l, m) in &n.fig12 {
        let d13 = n
            .fig13
            .iter()
            .find(|(x, _)| x == l)
            .map_or(f64::NAN, |(_, d)| *d);
        let _ = writeln!(s, "| {l} | {:.1} ± {:.1} | {d13:.1} |", m.mean, m.std);
    }
    let (r12, e12, v12) = (
        group_mean(&f12, RIDGE),
        group_mean(&f12, E2E),
        group_mean(&f12, VAE),
    );
    let _ = writeln!(
        s,
        "\n- Paper: \"the VAE-based controller can achieve the longest maximum traveling distance while the end-to-end neural network controller has the shortest\" — group means here: ridge {r12:.1} m, e2e {e12:.1} m, vae {v12:.1} m: {}.",
        verdict(Some(v12 > r12 && v12 > e12 && e12 < r12))
    );
    let near_end = n
        .fig12
        .iter()
        .filter(|(l, m)| {
            l.starts_with("vae ")
                && f64::from(n.test_map_length_m) > 0.0
                && m.mean >= 0.9 * f64::from(n.test_map_length_m) - 2.0
        })
        .count();
    let reachable = scale.trial_steps as f32 * 0.2 >= 0.9 * n.test_map_length_m;
    let _ = writeln!(
        s,
        "- Paper: \"two VAE-based controllers can almost reach the end of the river without any intervention or failure\" — here {near_end} VAE controllers fly ≥ 90 % of the {:.0} m river: {}{}.",
        n.test_map_length_m,
        verdict(reachable.then_some(near_end >= 2)),
        if reachable {
            ""
        } else {
            " (the trials stop before the end at this scale)"
        }
    );
    let (r13, e13, v13) = (
        group_mean(&n.fig13, RIDGE),
        group_mean(&n.fig13, E2E),
        group_mean(&n.fig13, VAE),
    );
    let _ = writeln!(
        s,
        "- Paper (Fig. 13): the VAE achieves \"a higher average distance flown by itself\" per failure — ridge {r13:.1} m, e2e {e13:.1} m, vae {v13:.1} m: {}.\n",
        verdict(Some(v13 > r13 && v13 > e13))
    );

    // Table 4.
    let ms = |c: &str| n.table4.get(c).map_or(f64::NAN, |m| m.mean);
    let _ = writeln!(
        s,
        "## Table 4: processing time per frame\n\n| controller | ms per frame (paper) | ms per frame (here) |\n|---|---|---|\n| ridge | 66.8 | {:.2} |\n| e2e | 3.4 | {:.2} |\n| vae | 2.8 | {:.2} |\n",
        ms(RIDGE),
        ms(E2E),
        ms(VAE)
    );
    let _ = writeln!(
        s,
        "- Paper: ridge is slowest (feature extraction), the VAE \"slightly faster\" than the ResNet-8 — {}. Times include resizing and, for ridge, the features; they are wall-clock times on this machine (and vary with its load).\n",
        verdict(Some(
            ms(RIDGE) > ms(E2E) && ms(RIDGE) > ms(VAE) && ms(VAE) <= ms(E2E)
        ))
    );

    // Fig. 16, 17.
    let _ = writeln!(
        s,
        "## Robustness: Fig. 16 (light) and Fig. 17 (height)\n\nBest controller of each group (lowest last-iteration intervention rate; ties: the longest mean trial on the test map): {}. Each cell: average distance per failure (m) on {} over a {:.0} m flight with the pilot watching (a takeover counts as a failure); {:.0} means none.\n",
        n.best
            .iter()
            .map(|(c, p)| format!("{c}: pilot {p}"))
            .collect::<Vec<_>>()
            .join(", "),
        scale.test_map,
        scale.eval_steps as f32 * 0.2,
        scale.eval_steps as f32 * 0.2
    );
    let _ = writeln!(
        s,
        "| controller | dark | normal | bright | {} |\n|---|---|---|---|{}",
        scale
            .heights_m
            .iter()
            .map(|h| format!("{h} m"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(scale.heights_m.len())
    );
    for (c, v) in &n.fig16 {
        let heights = n.fig17.get(c).map_or(String::new(), |h| {
            h.iter()
                .map(|(_, d)| format!("{d:.1}"))
                .collect::<Vec<_>>()
                .join(" | ")
        });
        let _ = writeln!(
            s,
            "| {c} | {} | {heights} |",
            v.iter()
                .map(|(_, d)| format!("{d:.1}"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
    let light_best = ["dark", "normal", "bright"].iter().all(|l| {
        let at = |c: &str| {
            n.fig16
                .get(c)
                .and_then(|v| v.iter().find(|(x, _)| x == l))
                .map_or(f64::NAN, |(_, d)| *d)
        };
        at(VAE) >= at(RIDGE) && at(VAE) >= at(E2E)
    });
    let _ = writeln!(
        s,
        "\n- Paper: the VAE \"is robust to the lighting changes\" and best under each light — {}.",
        verdict(Some(light_best))
    );
    let drop_at_9 = n.fig17.values().all(|v| {
        let at = |h: f32| {
            v.iter()
                .find(|(x, _)| (*x - h).abs() < 1e-3)
                .map_or(f64::NAN, |(_, d)| *d)
        };
        at(9.0) < at(5.0)
    });
    let _ = writeln!(
        s,
        "- Paper: \"the performances of all three controllers dropped significantly when the drone was flying at 9m\" — {}.\n",
        verdict(Some(drop_at_9))
    );

    // Fig. 18.
    let f = &n.fig18;
    let _ = writeln!(
        s,
        "## Fig. 18: visual teach and repeat\n\nTaught on {} ({} keyframes, one per metre); repeated there with a mean distance of {:.2} m from the taught path.\n\n| controller | training map (m) | test map (m) |\n|---|---|---|\n| vae (pilot {}) | {} | {} |\n| teach and repeat | {:.1} | {:.1} |\n",
        scale.maps[0],
        f.teach_repeat.keyframes,
        f.teach_repeat.route_error_m,
        f.vae_pilot.map_or("-".into(), |p| p.to_string()),
        f.vae_training_map_m
            .map_or("–".into(), |d| format!("{d:.1}")),
        f.vae_test_map_m.map_or("–".into(), |d| format!("{d:.1}")),
        f.teach_repeat.training_map_m,
        f.teach_repeat.test_map_m
    );
    // "Fails" and "flies on" as in the claim about reaching the end: 90 % of the river.
    let end = 0.9 * f64::from(n.test_map_length_m);
    let vtr_fails_novel =
        f64::from(f.teach_repeat.test_map_m) < end && f.vae_test_map_m.is_some_and(|v| v >= end);
    let _ = writeln!(
        s,
        "- Paper: teach and repeat follows the demonstrated route but fails on the new map, where the VAE flies on (here: short of 90 % of the river, where the VAE passes it) — {}.\n",
        verdict(Some(vtr_fails_novel))
    );

    // Similarity.
    let avg = |v: &[crate::eval::FrameSimilarity], f: fn(&crate::eval::FrameSimilarity) -> f64| {
        v.iter().map(f).sum::<f64>() / v.len().max(1) as f64
    };
    let (tt, tr) = (&n.similarity.train_vs_test, &n.similarity.train_vs_train);
    let _ = writeln!(
        s,
        "## Map similarity\n\n| pair | RMSE | SSIM | pHash bits differing (of 64) |\n|---|---|---|---|\n| {} vs {} | {:.3} | {:.3} | {:.1} |\n| {} vs {} | {:.3} | {:.3} | {:.1} |\n",
        scale.maps[0],
        scale.test_map,
        avg(tt, |s| s.rmse),
        avg(tt, |s| s.ssim),
        avg(tt, |s| f64::from(s.phash_bits)),
        scale.maps[0],
        scale.maps.get(1).unwrap_or(&scale.maps[0]),
        avg(tr, |s| s.rmse),
        avg(tr, |s| s.ssim),
        avg(tr, |s| f64::from(s.phash_bits)),
    );
    let _ = writeln!(
        s,
        "- Paper: the test map is \"completely unseen\", unlike the training maps — the test map is less similar to the training map than two training maps are (higher RMSE, lower SSIM): {}.\n",
        verdict(Some(
            avg(tt, |s| s.rmse) > avg(tr, |s| s.rmse) && avg(tt, |s| s.ssim) < avg(tr, |s| s.ssim)
        ))
    );
    let _ = writeln!(
        s,
        "## Fig. 19\n\n`report/fig19_commands.png`: histograms of the pilots' commands and the models' predictions on the random-start test flights, per group.\n\n## Why results can differ from the paper\n\n- The pilots are simulated (a planner with privileged map knowledge, a reaction delay, noise and a takeover rule), not 15 people; their takeovers are more regular than a person's.\n- The renderer is rivernav's own, not AirSim's Unreal scenes; the shipped β-VAE encoder was trained on few frames, so the VAE group's advantage depends on it.\n- Smaller scales use fewer pilots and shorter flights than the paper; with 2 values per group a t-test has little power.\n- Nothing here was tuned to match the paper: where a claim does not hold, the table above shows what was measured."
    );
    s
}
