//! `REPORT.md`: each claim beside what was measured, graded by the one rule; and, for a
//! study of several seeds, each claim's stability across them.

use std::fmt::Write as _;

use super::numbers::{Numbers, STRETCH_M};
use super::{DIFFICULTIES, E2E, RIDGE, VAE};
use crate::experiment::Scale;
use crate::experiment::claims::{ALPHA, Claim, Grade, Outcome, RULE};

pub(super) fn num(v: Option<f64>, digits: usize) -> String {
    v.filter(|x| x.is_finite())
        .map_or("–".into(), |x| format!("{x:.digits$}"))
}

/// One claim: the paper's words, the grade, and its parts as a table.
pub(super) fn claim_block(s: &mut String, c: &Claim) {
    let [sup, con, und] = c.tally();
    let g = c.g_range().map_or(String::new(), |[lo, hi]| {
        format!("; Hedges' g {lo:.2} to {hi:.2}")
    });
    let _ = writeln!(
        s,
        "- {}: \"{}\" — **{}** ({sup} supported, {con} contradicted, {und} undecided{g}).{}\n",
        c.source,
        c.paper,
        c.grade.label(),
        c.note
            .as_ref()
            .map_or(String::new(), |n| format!(" Note: {n}."))
    );
    let _ = writeln!(
        s,
        "  | part | claimed larger | other | n | t | df | p | g | outcome |\n  |---|---|---|---|---|---|---|---|---|"
    );
    for p in &c.parts {
        let [a, b] = p.means.map_or(["–".into(), "–".into()], |m| {
            [num(Some(m[0]), 3), num(Some(m[1]), 3)]
        });
        let n = match p.means {
            Some(_) => format!("{}/{}", p.n[0], p.n[1]),
            None => "observed".into(),
        };
        let _ = writeln!(
            s,
            "  | {} | {a} | {b} | {n} | {} | {} | {} | {} | {} |",
            p.what,
            num(p.t, 2),
            num(p.df, 1),
            num(p.p, 3),
            num(p.g, 2),
            match p.outcome {
                Outcome::Supported => "supported",
                Outcome::Contradicted => "contradicted",
                Outcome::Undecided => "undecided",
            }
        );
    }
    s.push('\n');
}

/// The columns of the lights and heights (Fig. 16, 17) of `scale`, and their rule.
pub(super) fn condition_columns(scale: &Scale) -> (String, String) {
    let heights: Vec<String> = scale.heights_m.iter().map(|h| format!("{h} m")).collect();
    let columns = format!("dark | normal | bright | {}", heights.join(" | "));
    (columns, "---|".repeat(3 + heights.len()))
}

pub(super) fn claim<'a>(n: &'a Numbers, id: &str) -> Option<&'a Claim> {
    n.claims.iter().find(|c| c.id == id)
}

pub(super) fn markdown(n: &Numbers) -> String {
    let mut s = String::new();
    let scale = &n.scale;
    let _ = writeln!(
        s,
        "# rivernav reproduction report (scale `{}`, study seed {})\n\n{} pilots ({} per group: ridge, e2e, vae), maps {}, {} DAgger iterations of up to {} steps per map ({}), camera {}×{}; test map {} ({:.0} m), trials of up to {} steps, {} flights per light and height.\nFigures: `report/fig*.png`; every number: `report/results.json`, the CSV files beside it, and each unit's own result in `report/units/`.\n",
        scale.name,
        n.study_seed,
        3 * scale.pilots_per_group,
        scale.pilots_per_group,
        scale.maps.join(", "),
        scale.iterations,
        scale.steps_per_flight,
        if scale.fresh_starts {
            "fresh starts each iteration, the same for every pilot"
        } else {
            "the same stretch each iteration"
        },
        scale.camera_size[0],
        scale.camera_size[1],
        scale.test_map,
        n.test_map_length_m,
        scale.trial_steps,
        scale.condition_flights
    );
    if scale.name != "paper" {
        let _ = writeln!(
            s,
            "> This is the `{}` scale: few pilots and short flights. It shows the pipeline end to end; its tests have little power, so most claims come out inconclusive. Run `--scale paper` to test the paper.\n",
            scale.name
        );
    }
    let _ = writeln!(
        s,
        "## How verdicts are graded\n\n{RULE}\n\n| claim | source | verdict | supported / contradicted / undecided | Hedges' g |\n|---|---|---|---|---|"
    );
    for c in &n.claims {
        let [a, b, u] = c.tally();
        let _ = writeln!(
            s,
            "| {} | {} | **{}** | {a} / {b} / {u} | {} |",
            c.id,
            c.source,
            c.grade.label(),
            c.g_range()
                .map_or("–".into(), |[lo, hi]| format!("{lo:.2} to {hi:.2}"))
        );
    }
    s.push('\n');

    // Fig. 11 and Table 3.
    let _ = writeln!(
        s,
        "## H1, Fig. 11 and Table 3: intervention rate\n\nMean ± std over pilot × map (n = pilots × maps of the difficulty; the paper's degrees of freedom suggest 10).\n\n| difficulty | iteration | ridge | e2e | vae |\n|---|---|---|---|---|"
    );
    for d in DIFFICULTIES {
        for k in 0..scale.iterations as usize {
            let cell = |c: &str| {
                let m = &n.fig11[c][d][k];
                format!("{:.1} ± {:.1} % (n={})", 100.0 * m.mean, 100.0 * m.std, m.n)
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
    s.push('\n');
    for id in [
        "vae-lowest-intervention-rate",
        "intervention-rate-falls",
        "hard-maps-highest-rate",
    ] {
        if let Some(c) = claim(n, id) {
            claim_block(&mut s, c);
        }
    }

    let b = n.budgets.values().next();
    let _ = writeln!(
        s,
        "![Fig. 11](report/fig11_intervention_rate.png)\n\nTraining budget of each retraining, the same for every pilot and for both trained networks: the ResNet-8 and the VAE's head (on the frozen encoder) each train {} epochs on the pilot's demonstrations and {} on each aggregate, in minibatches of {}, so every image of the aggregate is seen as often by either; ridge is fitted in closed form (leave-one-out choice of λ). An epoch of the head costs a small fraction of one of the ResNet-8 (the time each took is in `report/units/`).\n",
        b.map_or(0, |b| b.first_epochs),
        b.map_or(0, |b| b.finetune_epochs),
        b.map_or(0, |b| b.batch_size),
    );

    // Fig. 12, 13.
    let _ = writeln!(
        s,
        "## H2, Fig. 12 and 13: the novel test map\n\nFig. 12: distance before the first failure from the river's start, mean ± std over trials. Fig. 13: distance the agent flew per failure from random starts with the pilot watching (a takeover is a failure), with the failures counted and the exact 90 % Poisson interval of the distance per failure.\n\n| pilot | distance before the first failure (m) | distance per failure (m; failures; 90 % interval) |\n|---|---|---|"
    );
    for (l, m) in &n.fig12 {
        let d13 = n
            .fig13
            .iter()
            .find(|(x, _)| x == l)
            .map_or("–".into(), |(_, c)| c.cell());
        let _ = writeln!(s, "| {l} | {:.1} ± {:.1} | {d13} |", m.mean, m.std);
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "![Fig. 12](report/fig12_max_distance.png)\n\n![Fig. 13](report/fig13_distance_per_failure.png)\n\nFig. 10: the first trial of each group's best controller over the river.\n\n![Fig. 10](report/fig10_trajectories.png)\n"
    );
    for id in [
        "vae-longest-e2e-shortest",
        "two-vae-reach-the-end",
        "vae-most-distance-per-failure",
    ] {
        if let Some(c) = claim(n, id) {
            claim_block(&mut s, c);
        }
    }

    // Table 4.
    let ms = |c: &str| n.table4.get(c).map_or(f64::NAN, |m| m.mean);
    let _ = writeln!(
        s,
        "## Table 4: processing time per frame\n\n| controller | ms per frame (paper) | ms per frame (here) |\n|---|---|---|\n| ridge | 66.8 | {:.2} |\n| e2e | 3.4 | {:.2} |\n| vae | 2.8 | {:.2} |\n\nTimes include resizing and, for ridge, the features.\n",
        ms(RIDGE),
        ms(E2E),
        ms(VAE)
    );
    let _ = writeln!(s, "![Fig. 14](report/fig14_processing_time.png)\n");
    if let Some(c) = claim(n, "ridge-slowest-vae-fastest") {
        claim_block(&mut s, c);
    }

    // Fig. 16, 17.
    let _ = writeln!(
        s,
        "## Robustness: Fig. 16 (light) and Fig. 17 (height)\n\nBest controller of each group (lowest last-iteration intervention rate; ties: the longest mean trial): {}. Each cell: distance per failure (m), failures, and its 90 % interval, over {} flight(s) of up to {:.0} m on {} with the pilot watching (a takeover counts as a failure).\n",
        n.best
            .iter()
            .map(|(c, p)| format!("{c}: pilot {p}"))
            .collect::<Vec<_>>()
            .join(", "),
        scale.condition_flights,
        scale.eval_steps as f32 * 0.2,
        scale.test_map,
    );
    let (columns, rule) = condition_columns(scale);
    let _ = writeln!(s, "| controller | {columns} |\n|---|{rule}");
    for (c, v) in &n.fig16 {
        let heights = n.fig17.get(c).map_or(String::new(), |h| {
            h.iter()
                .map(|(_, d)| d.cell())
                .collect::<Vec<_>>()
                .join(" | ")
        });
        let _ = writeln!(
            s,
            "| {c} | {} | {heights} |",
            v.iter()
                .map(|(_, d)| d.cell())
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
    s.push('\n');
    let _ = writeln!(
        s,
        "Fig. 15: the test map under the three lights.\n\n![Fig. 15](report/fig15_lighting.png)\n\n![Fig. 16](report/fig16_light.png)\n\n![Fig. 17](report/fig17_height.png)\n"
    );
    for id in ["vae-best-under-each-light", "all-drop-at-9-m"] {
        if let Some(c) = claim(n, id) {
            claim_block(&mut s, c);
        }
    }

    // Fig. 18.
    let f = &n.fig18;
    let _ = writeln!(
        s,
        "## Fig. 18: visual teach and repeat\n\nTaught on {} ({} keyframes, one per metre; match threshold {:.2}, calibrated on the route); repeated there with a mean distance of {:.2} m from the taught path. On the taught map it {}; on {} it {}.\n\n| controller | taught map (m) | test map (m) |\n|---|---|---|\n| vae (pilot {}) | {} | {} |\n| teach and repeat | {:.1} | {:.1} |\n",
        f.teach_repeat.taught_on,
        f.teach_repeat.keyframes,
        f.teach_repeat.match_threshold,
        f.teach_repeat.route_error_m,
        f.teach_repeat
            .training_map_lost
            .as_deref()
            .map_or("did not lose track".into(), |w| format!("stopped: {w}")),
        scale.test_map,
        f.teach_repeat
            .test_map_lost
            .as_deref()
            .map_or("did not lose track".into(), |w| format!("stopped: {w}")),
        f.vae_pilot.map_or("-".into(), |p| p.to_string()),
        f.vae_training_map_m
            .map_or("–".into(), |d| format!("{d:.1}")),
        f.vae_test_map_m.map_or("–".into(), |d| format!("{d:.1}")),
        f.teach_repeat.training_map_m,
        f.teach_repeat.test_map_m
    );
    let _ = writeln!(s, "![Fig. 18](report/fig18_teach_repeat.png)\n");
    if let Some(c) = claim(n, "teach-repeat-fails-on-new-map") {
        claim_block(&mut s, c);
    }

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
    if let Some(c) = claim(n, "test-map-unseen") {
        claim_block(&mut s, c);
    }

    // The pilots.
    let _ = writeln!(
        s,
        "## The pilots (Table 2)\n\nEach simulated pilot plans from what it sees (a view cone of limited range, with distances misjudged), keeps to its own side of the river with its own aggressiveness, reacts after its own delay, and tires: its delay and noise grow each iteration. Label roughness: the mean change of the pilot's command between consecutive steps (deg/s per step; lower is smoother), per iteration from the demonstrations (0) on.\n\n| pilot | level | group | reaction (s) | sight (m, ±deg) | side (m) | aggressiveness | roughness by iteration | Fig. 12 (m) | Fig. 13 (m) |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in &n.pilots {
        let rough = r
            .roughness_dps
            .iter()
            .map(|v| v.map_or("–".into(), |x| format!("{x:.2}")))
            .collect::<Vec<_>>()
            .join(" → ");
        let _ = writeln!(
            s,
            "| {} | {:?} | {} | {:.2} | {:.1}, ±{:.0} | {:+.2} | {:.2} | {rough} | {:.1} | {:.1} |",
            r.pilot,
            r.level,
            r.controller,
            r.reaction_delay_s,
            r.sight_range_m,
            r.half_fov_deg,
            r.side_offset_m,
            r.aggressiveness,
            r.trial_mean_m,
            r.per_failure_m
        );
    }
    let _ = writeln!(
        s,
        "\nCorrelation of expertise (expert 1, beginner 0; Pearson's r, point-biserial) with: {}.\n",
        n.level_correlation
            .iter()
            .map(|(k, v)| format!("{} {}", k.replace('_', " "), num(*v, 2)))
            .collect::<Vec<_>>()
            .join("; ")
    );
    for id in [
        "experts-demonstrate-smoother",
        "experts-train-better-controllers",
    ] {
        if let Some(c) = claim(n, id) {
            claim_block(&mut s, c);
        }
    }
    let _ = writeln!(
        s,
        "## Fig. 19: commands\n\nThe pilots' commands and the models' predictions on the random-start test flights, per group.\n\n![Fig. 19](report/fig19_commands.png)\n\n## Fig. 20: where the networks look\n\nGrad-CAM over the test map's frames at 30, 50 and 70 % of its length, of the VAE controller of the study's first VAE pilot and of a ResNet-8 trained on that pilot's final aggregate with the same budget.\n\n![Fig. 20](report/fig20_attention.png)\n\n## Fig. 21: where the test flights failed\n\nEvery test flight on {} of every pilot (trials, random starts, lights, heights): crashes by their first cause, and takeovers.\n\n![Fig. 21](report/fig21_failure_spots.png)\n\n| controller | failures by first cause |\n|---|---|",
        scale.test_map
    );
    for (c, causes) in &n.fig21.by_group {
        let _ = writeln!(
            s,
            "| {c} | {} |",
            causes
                .iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let _ = writeln!(
        s,
        "\nThe {STRETCH_M:.0} m stretches of the river with the most failures (every tag counted, so a crash in a shadow counts under its cause and under `in_shadow`):\n\n| from (m) | failures | tags |\n|---|---|---|"
    );
    for (from, count, tags) in &n.fig21.stretches {
        let _ = writeln!(
            s,
            "| {from:.0} | {count} | {} |",
            tags.iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let _ = writeln!(
        s,
        "\nWith `--record`, every flight is also a recording: `rivernav hotspots OUT/units` clusters the same failures and shows each one's last frames in the viewer.\n\n## Why results can differ from the paper\n\n- The pilots are simulated people (a planner over what they see, a reaction delay, noise, fatigue and a takeover rule), not 15 people.\n- The renderer is rivernav's own, not AirSim's Unreal scenes; the shipped β-VAE encoder was trained on far fewer frames than the paper's, so the VAE group's advantage depends on it.\n- Nothing here was tuned to match the paper: where a claim does not hold, the tables above show what was measured, at α = {ALPHA}."
    );
    s
}

/// The stability report of a study run under several study seeds.
pub(super) fn stability_markdown(scale: &Scale, per_seed: &[(u32, Vec<Claim>)]) -> String {
    let mut s = String::new();
    let seeds = per_seed.len();
    let note = match scale.name.as_str() {
        "paper" => String::new(),
        name => format!(
            "> The `{name}` scale has few pilots and short flights: its tests have little power, so most claims are inconclusive in every seed. It shows how stability is reported; run `--scale paper` to test the paper.\n\n"
        ),
    };
    let _ = writeln!(
        s,
        "# rivernav reproduction report (scale `{}`, {seeds} study seeds)\n\nThe whole study was run {seeds} times with independent seeds (the pilots' individual variation, the DAgger starts, the training initialisation and the test flights). Each seed's full report: {}.\n\n{note}## How verdicts are graded\n\n{RULE}\n\nA claim's verdict is **stable** when every seed gives the same grade; otherwise it **flips**, and the row says how.\n\n| claim | source | {} | agrees in | stable | Hedges' g over seeds |\n|---|---|{}---|---|---|",
        scale.name,
        per_seed
            .iter()
            .map(|(k, _)| format!("[seed {k}](seed-{k}/REPORT.md)"))
            .collect::<Vec<_>>()
            .join(", "),
        per_seed
            .iter()
            .map(|(k, _)| format!("seed {k}"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(seeds)
    );
    let Some((_, first)) = per_seed.first() else {
        return s;
    };
    for c in first {
        let grades: Vec<Option<Grade>> = per_seed
            .iter()
            .map(|(_, cs)| cs.iter().find(|x| x.id == c.id).map(|x| x.grade))
            .collect();
        let agrees = grades.iter().filter(|g| **g == Some(Grade::Agrees)).count();
        let stable = grades.windows(2).all(|w| w[0] == w[1]);
        let gs: Vec<[f64; 2]> = per_seed
            .iter()
            .filter_map(|(_, cs)| cs.iter().find(|x| x.id == c.id)?.g_range())
            .collect();
        let g = match (
            gs.iter().map(|r| r[0]).reduce(f64::min),
            gs.iter().map(|r| r[1]).reduce(f64::max),
        ) {
            (Some(lo), Some(hi)) => format!("{lo:.2} to {hi:.2}"),
            _ => "–".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {agrees} of {seeds} | {} | {g} |",
            c.id,
            c.source,
            grades
                .iter()
                .map(|g| g.map_or("–", Grade::label))
                .collect::<Vec<_>>()
                .join(" | "),
            if stable { "stable" } else { "**flips**" }
        );
    }
    s
}
