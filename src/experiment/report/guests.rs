//! The report's section on the users' own controllers (`experiment paper --controller …`),
//! beside the groups' best on the same test flights.

use std::fmt::Write as _;

use super::markdown::condition_columns;
use super::numbers::{Counted, TestRow};
use crate::experiment::Scale;

/// The section on the users' controllers (empty when the study had none).
pub(super) fn guests_markdown(scale: &Scale, rows: &[TestRow]) -> String {
    let mut s = String::new();
    if !rows.iter().any(|r| r.guest) {
        return s;
    }
    let _ = writeln!(
        s,
        "## Your controllers\n\nFlown as given (not trained) through the same test flights as the groups' controllers, from the same seeds, the expert watching them where the protocol has a pilot watch (a takeover counts as a failure; the groups' controllers were watched by their own pilots). Fig. 12: distance before the first failure from {}'s start (mean ± std over {} trial(s)); Fig. 13: distance per failure from random starts; Fig. 16, 17: distance per failure, failures and 90 % interval per light and height; Fig. 18: distance before the first failure on the training map. Trials stop after {} steps ({:.0} m) and the other test flights after {} ({:.0} m): a distance at that length is the flight's end, not a failure.\n",
        scale.test_map,
        scale.trials,
        scale.trial_steps,
        scale.trial_steps as f32 * 0.2,
        scale.eval_steps,
        scale.eval_steps as f32 * 0.2,
    );
    let (columns, rule) = condition_columns(scale);
    let _ = writeln!(
        s,
        "| controller | Fig. 12 (m) | Fig. 13 (m) | {columns} | Fig. 18 (m) | ms per frame |\n|---|---|---|{rule}---|---|"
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
