//! The users' own controllers (`experiment paper --controller …`) beside the groups' best,
//! on the same test flights.

use std::fmt::Write as _;

use serde::Serialize;

use super::numbers::{Counted, values};
use crate::episode::FlightMetrics;
use crate::eval::{MeanStd, mean_std};
use crate::experiment::Scale;
use crate::experiment::units::{GuestResult, PilotResult};

/// One controller's test flights, summarised as the report's tables show them.
#[derive(Debug, Clone, Serialize)]
pub(super) struct TestRow {
    /// The controller (`green_bank`, or `vae p11` for a group's best).
    pub(super) controller: String,
    /// A user's controller (else a group's best, for reference).
    pub(super) guest: bool,
    /// Fig. 12: distance before the first failure from the test map's start, m.
    pub(super) trials_m: MeanStd,
    /// Fig. 13: failures over the random-start flights.
    pub(super) random_starts: Counted,
    /// Fig. 16: failures per light.
    pub(super) lights: Vec<(String, Counted)>,
    /// Fig. 17: failures per height.
    pub(super) heights: Vec<(f32, Counted)>,
    /// Fig. 18: distance before the first failure on the training map, m.
    pub(super) training_map_m: f32,
    /// Table 4: ms per frame.
    pub(super) processing_ms: Option<f32>,
}

impl TestRow {
    #[allow(clippy::too_many_arguments)]
    fn of(
        controller: String,
        guest: bool,
        trials_m: &[f32],
        random_starts: &[FlightMetrics],
        lights: &[(String, Vec<FlightMetrics>)],
        heights: &[(f32, Vec<FlightMetrics>)],
        training_map_m: f32,
        processing_ms: Option<f32>,
    ) -> Self {
        Self {
            controller,
            guest,
            trials_m: mean_std(&values(trials_m)),
            random_starts: Counted::of(random_starts),
            lights: lights
                .iter()
                .map(|(l, m)| (l.clone(), Counted::of(m)))
                .collect(),
            heights: heights.iter().map(|(h, m)| (*h, Counted::of(m))).collect(),
            training_map_m,
            processing_ms,
        }
    }

    pub(super) fn guest(g: &GuestResult) -> Self {
        let t = &g.tests;
        Self::of(
            g.controller.clone(),
            true,
            &t.trials_m,
            &t.random_starts,
            &t.lights,
            &t.heights,
            t.training_map_m,
            t.processing_ms,
        )
    }

    pub(super) fn group_best(p: &PilotResult) -> Self {
        Self::of(
            format!("{} p{} (best of its group)", p.controller.name(), p.pilot),
            false,
            &p.trials_m,
            &p.random_starts,
            &p.lights,
            &p.heights,
            p.training_map_m,
            p.processing_ms,
        )
    }
}

/// The section on the users' controllers (empty when the study had none).
pub(super) fn guests_markdown(scale: &Scale, rows: &[TestRow]) -> String {
    let mut s = String::new();
    if !rows.iter().any(|r| r.guest) {
        return s;
    }
    let _ = writeln!(
        s,
        "## Your controllers\n\nFlown as given (not trained) through the same test flights as the groups' controllers, from the same seeds, the expert watching where the protocol has a pilot watch (a takeover counts as a failure). Fig. 12: distance before the first failure from {}'s start (mean ± std over {} trial(s)); Fig. 13: distance per failure from random starts; Fig. 16, 17: distance per failure, failures and 90 % interval per light and height; Fig. 18: distance before the first failure on the training map.\n",
        scale.test_map, scale.trials
    );
    let _ = writeln!(
        s,
        "| controller | Fig. 12 (m) | Fig. 13 (m) | dark | normal | bright | {} | Fig. 18 (m) | ms per frame |\n|---|---|---|---|---|---|{}---|---|",
        scale
            .heights_m
            .iter()
            .map(|h| format!("{h} m"))
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(scale.heights_m.len())
    );
    for r in rows {
        let cells = |v: Vec<&Counted>| v.iter().map(|c| c.cell()).collect::<Vec<_>>().join(" | ");
        let name = match r.guest {
            true => format!("**{}**", r.controller),
            false => r.controller.clone(),
        };
        let _ = writeln!(
            s,
            "| {name} | {:.1} ± {:.1} | {} | {} | {} | {:.1} | {} |",
            r.trials_m.mean,
            r.trials_m.std,
            r.random_starts.cell(),
            cells(r.lights.iter().map(|(_, c)| c).collect()),
            cells(r.heights.iter().map(|(_, c)| c).collect()),
            r.training_map_m,
            r.processing_ms
                .map_or("–".to_string(), |ms| format!("{ms:.2}")),
        );
    }
    s.push('\n');
    s
}
