//! The paper's claims (and the pilots' calibration), each split into parts over the
//! report's samples.

use super::numbers::{Counted, Numbers, PilotRow, by_group, ir_samples, trials};
use super::{DIFFICULTIES, E2E, RIDGE, VAE};
use crate::episode::FlightMetrics;
use crate::experiment::claims::{Claim, Part};
use crate::experiment::units::PilotResult;
use crate::pilot::Level;
use crate::policy::ControllerKind;

/// The paper's claims (and the pilots' calibration), each split into parts and graded by
/// `claims::RULE`.
pub(super) fn claims(n: &Numbers, pilots: &[&PilotResult]) -> Vec<Claim> {
    let scale = &n.scale;
    let group = |c| by_group(pilots, c);
    let (ridge, e2e, vae) = (
        group(ControllerKind::Ridge),
        group(ControllerKind::E2e),
        group(ControllerKind::Vae),
    );
    let groups = [(RIDGE, &ridge), (E2E, &e2e), (VAE, &vae)];
    let last = scale.iterations;
    let mut out = Vec::new();

    let mut parts = Vec::new();
    for d in DIFFICULTIES {
        for k in 1..=last {
            for (name, other) in [(RIDGE, &ridge), (E2E, &e2e)] {
                parts.push(Part::greater(
                    format!("{d}, iteration {k}: {name} above vae"),
                    &ir_samples(other, Some(d), k),
                    &ir_samples(&vae, Some(d), k),
                ));
            }
        }
    }
    out.push(Claim::new(
        "vae-lowest-intervention-rate",
        "H1, Fig. 11, Table 3",
        "the VAE-based controller has the lowest intervention rate across various maps with different difficulty levels (significantly, Table 3)",
        parts,
    ));
    out.push(Claim::new(
        "intervention-rate-falls",
        "Fig. 11",
        "the intervention rate from human pilots decreases as the training iteration increases",
        groups
            .iter()
            .map(|(name, g)| {
                Part::greater(
                    format!("{name}: iteration 1 above iteration {last}"),
                    &ir_samples(g, None, 1),
                    &ir_samples(g, None, last),
                )
            })
            .collect(),
    ));
    let mut parts = Vec::new();
    for (name, g) in groups {
        for k in 1..=last {
            let mut easier = ir_samples(g, Some("easy"), k);
            easier.extend(ir_samples(g, Some("medium"), k));
            parts.push(Part::greater(
                format!("{name}, iteration {k}: hard above easy and medium"),
                &ir_samples(g, Some("hard"), k),
                &easier,
            ));
        }
    }
    out.push(Claim::new(
        "hard-maps-highest-rate",
        "Fig. 11",
        "the intervention rate in [hard] maps are higher than in the easy and medium maps",
        parts,
    ));
    // The test flights' comparisons take one value per controller: its flights share the
    // controller (trials from one start nearly repeat each other), so they are not
    // independent samples of its group. Figs. 12 and 13 take the pilots' own rows.
    let of_rows = |keep: &dyn Fn(&PilotRow) -> bool, f: &dyn Fn(&PilotRow) -> Option<f64>| {
        n.pilots
            .iter()
            .filter(|r| keep(r))
            .filter_map(f)
            .collect::<Vec<f64>>()
    };
    let of_group =
        |group: &str, f: fn(&PilotRow) -> Option<f64>| of_rows(&|r| r.controller == group, &f);
    let trial_samples = |group: &str| of_group(group, |r| Some(r.trial_mean_m));
    let reach = scale.trial_steps as f32 * 0.2;
    let ceiling = (reach < 0.95 * n.test_map_length_m).then(|| {
        format!(
            "trials stop after {} steps ({reach:.0} m of the {:.0} m river): a ceiling",
            scale.trial_steps, n.test_map_length_m
        )
    });
    let mut c = Claim::new(
        "vae-longest-e2e-shortest",
        "H2, Fig. 12",
        "the VAE-based controller can achieve the longest maximum traveling distance while the end-to-end neural network controller has the shortest",
        vec![
            Part::greater(
                "vae above ridge",
                &trial_samples(VAE),
                &trial_samples(RIDGE),
            ),
            Part::greater("vae above e2e", &trial_samples(VAE), &trial_samples(E2E)),
            Part::greater(
                "ridge above e2e",
                &trial_samples(RIDGE),
                &trial_samples(E2E),
            ),
        ],
    );
    if let Some(note) = &ceiling {
        c = c.note(note.clone());
    }
    out.push(c);
    let end = 0.9 * f64::from(n.test_map_length_m);
    let near_end = vae.iter().filter(|p| trials(p).mean >= end - 2.0).count();
    // Behind a ceiling, whether a controller reaches the end cannot be observed.
    let reaching = |what: String, holds: bool| match ceiling {
        Some(_) => Part::observed(what, holds).undecided(),
        None => Part::observed(what, holds),
    };
    let mut c = Claim::new(
        "two-vae-reach-the-end",
        "Fig. 12",
        "two VAE-based controllers can almost reach the end of the river without any intervention or failure",
        vec![reaching(
            format!(
                "{near_end} VAE controllers fly ≥ 90 % of the river on average (claimed: 2 or more)"
            ),
            near_end >= 2,
        )],
    );
    if let Some(note) = &ceiling {
        c = c.note(note.clone());
    }
    out.push(c);
    // Failures per km, not distance per failure: a controller without failures has flown
    // a lower bound, and two groups of such bounds would differ by their distances alone.
    let flights = |group: &str| of_group(group, |r| r.failures_per_km);
    out.push(Claim::new(
        "vae-most-distance-per-failure",
        "Fig. 13",
        "the VAE achieves a higher average distance flown by itself per failure",
        vec![
            Part::greater(
                "ridge fails more per km than vae",
                &flights(RIDGE),
                &flights(VAE),
            ),
            Part::greater(
                "e2e fails more per km than vae",
                &flights(E2E),
                &flights(VAE),
            ),
        ],
    ));
    let ms = |g: &[&PilotResult]| -> Vec<f64> {
        g.iter()
            .filter_map(|p| p.tests.processing_ms.map(f64::from))
            .collect()
    };
    out.push(
        Claim::new(
            "ridge-slowest-vae-fastest",
            "Table 4",
            "ridge is slowest (feature extraction); the VAE is slightly faster than the ResNet-8",
            vec![
                Part::greater("ridge slower than e2e", &ms(&ridge), &ms(&e2e)),
                Part::greater("ridge slower than vae", &ms(&ridge), &ms(&vae)),
                Part::greater("e2e slower than vae", &ms(&e2e), &ms(&vae)),
            ],
        )
        .note("wall-clock times per pilot on this machine; they vary with its load"),
    );
    // Each controller's failures per km over the flights `pick` finds.
    let per_failure =
        |g: &[&PilotResult], pick: &dyn Fn(&PilotResult) -> Option<&[FlightMetrics]>| -> Vec<f64> {
            g.iter()
                .filter_map(|p| Counted::of(pick(p)?).failures_per_km())
                .collect()
        };
    let condition = |g: &[&PilotResult], light: &str| -> Vec<f64> {
        per_failure(g, &|p| {
            let (_, f) = p.tests.lights.iter().find(|(l, _)| l == light)?;
            Some(f)
        })
    };
    let mut parts = Vec::new();
    for light in ["dark", "normal", "bright"] {
        for (name, other) in [(RIDGE, &ridge), (E2E, &e2e)] {
            parts.push(Part::greater(
                format!("{light}: {name} fails more per km than vae"),
                &condition(other, light),
                &condition(&vae, light),
            ));
        }
    }
    out.push(
        Claim::new(
            "vae-best-under-each-light",
            "Fig. 16",
            "the VAE is robust to the lighting changes and best under each light",
            parts,
        )
        .note(
            "tested on every pilot's failures per km under each light (the figure shows each group's best pilot's distance per failure)",
        ),
    );
    let at_height = |g: &[&PilotResult], h: f32| -> Vec<f64> {
        per_failure(g, &|p| {
            let (_, f) = p
                .tests
                .heights
                .iter()
                .find(|(x, _)| (*x - h).abs() < 1e-3)?;
            Some(f)
        })
    };
    out.push(
        Claim::new(
            "all-drop-at-9-m",
            "Fig. 17",
            "the performances of all three controllers dropped significantly when the drone was flying at 9m",
            groups
                .iter()
                .map(|(name, g)| {
                    Part::greater(
                        format!("{name}: more failures per km at 9 m than at 5 m"),
                        &at_height(g, 9.0),
                        &at_height(g, 5.0),
                    )
                })
                .collect(),
        )
        .note("tested on every pilot's failures per km at each height"),
    );
    let f = &n.fig18;
    out.push(Claim::new(
        "teach-repeat-fails-on-new-map",
        "Fig. 18",
        "teach and repeat follows the demonstrated route but fails on the new map, where the VAE flies on",
        vec![
            Part::observed(
                format!(
                    "teach and repeat flies ≥ 90 % of the taught map {} ({:.0} m)",
                    f.teach_repeat.taught_on, f.teach_repeat.training_map_m
                ),
                f.teach_repeat.training_map_m >= 0.9 * f.teach_repeat.taught_map_length_m,
            ),
            Part::observed(
                format!(
                    "teach and repeat stops short of 90 % of {} ({:.0} m)",
                    scale.test_map, f.teach_repeat.test_map_m
                ),
                f64::from(f.teach_repeat.test_map_m) < end,
            ),
            reaching(
                format!(
                    "the best VAE flies ≥ 90 % of it ({:.0} m)",
                    f.vae_test_map_m.unwrap_or(0.0)
                ),
                f.vae_test_map_m.is_some_and(|v| v >= end),
            ),
        ],
    ));
    let frames = |v: &[crate::eval::FrameSimilarity],
                  f: fn(&crate::eval::FrameSimilarity) -> f64| {
        v.iter().map(f).collect::<Vec<f64>>()
    };
    let (tt, tr) = (&n.similarity.train_vs_test, &n.similarity.train_vs_train);
    out.push(Claim::new(
        "test-map-unseen",
        "section 4.2",
        "the test map is completely unseen, unlike the training maps",
        vec![
            Part::greater(
                "RMSE: training vs test above training vs training",
                &frames(tt, |s| s.rmse),
                &frames(tr, |s| s.rmse),
            ),
            Part::greater(
                "SSIM: training vs training above training vs test",
                &frames(tr, |s| s.ssim),
                &frames(tt, |s| s.ssim),
            ),
        ],
    ));
    let of_level =
        |level: Level, f: &dyn Fn(&PilotRow) -> Option<f64>| of_rows(&|r| r.level == level, f);
    let demo = |r: &PilotRow| r.roughness_dps.first().copied().flatten().map(f64::from);
    out.push(Claim::new(
        "experts-demonstrate-smoother",
        "the pilots' calibration (Table 2; not a claim of the paper)",
        "expert pilots' demonstrations are smoother than beginners' (label roughness, iteration 0)",
        vec![Part::greater(
            "beginners' roughness above experts'",
            &of_level(Level::Beginner, &demo),
            &of_level(Level::Expert, &demo),
        )],
    ));
    out.push(Claim::new(
        "experts-train-better-controllers",
        "the pilots' calibration (Table 2; not a claim of the paper)",
        "expert pilots' controllers fly further than beginners' (Fig. 12 and 13 per pilot)",
        vec![
            Part::greater(
                "experts' mean trial above beginners'",
                &of_level(Level::Expert, &|r| Some(r.trial_mean_m)),
                &of_level(Level::Beginner, &|r| Some(r.trial_mean_m)),
            ),
            Part::greater(
                "beginners' failures per km above experts'",
                &of_level(Level::Beginner, &|r| r.failures_per_km),
                &of_level(Level::Expert, &|r| r.failures_per_km),
            ),
        ],
    ));
    out
}
