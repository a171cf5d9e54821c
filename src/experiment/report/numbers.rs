//! Every number of a study seed's report, computed from the units' results.

use std::collections::BTreeMap;

use serde::Serialize;

use super::{DIFFICULTIES, VAE};
use crate::dagger::TrainingBudget;
use crate::episode::{FlightMetrics, combine};
use crate::eval::{MeanStd, mean_std, pearson, poisson_interval};
use crate::experiment::Scale;
use crate::experiment::TestFlights;
use crate::experiment::claims::Claim;
use crate::experiment::units::{GuestResult, PilotResult, SimilarityResult, TeachRepeatResult};
use crate::pilot::Level;
use crate::policy::ControllerKind;
use crate::world::resolve;

/// Failures counted over flights: the distance the agent flew per failure, with the 90 %
/// interval of the failure count (exact Poisson).
#[derive(Debug, Clone, Serialize)]
pub(super) struct Counted {
    pub(super) flights: usize,
    pub(super) agent_distance_m: f64,
    pub(super) failures: u64,
    pub(super) per_failure_m: f64,
    /// The interval of `per_failure_m` (upper bound none: no failure, so unbounded).
    pub(super) ci90_m: [Option<f64>; 2],
}

impl Counted {
    pub(super) fn of(flights: &[FlightMetrics]) -> Self {
        let m = combine(flights);
        let d = f64::from(m.agent_distance_m);
        let failures = u64::from(m.failures());
        let (lo, hi) = poisson_interval(failures, 0.90);
        Self {
            flights: flights.len(),
            agent_distance_m: d,
            failures,
            per_failure_m: f64::from(m.distance_per_failure_m),
            ci90_m: [Some(d / hi), (lo > 0.0).then(|| d / lo)],
        }
    }

    /// Failures per km the agent flew itself (none without any such flying). Unlike the
    /// distance per failure, which is the distance flown when nothing failed, it is an
    /// estimate for a controller that never failed too, so groups can be compared on it.
    pub(super) fn failures_per_km(&self) -> Option<f64> {
        (self.agent_distance_m > 0.0).then(|| self.failures as f64 * 1000.0 / self.agent_distance_m)
    }

    pub(super) fn cell(&self) -> String {
        let hi = self.ci90_m[1].map_or("∞".into(), |h| format!("{h:.0}"));
        format!(
            "{:.1} ({} fail.; {:.0}–{hi})",
            self.per_failure_m,
            self.failures,
            self.ci90_m[0].unwrap_or(0.0)
        )
    }
}

/// One controller's test flights, summarised as the report's tables show them.
#[derive(Debug, Clone, Serialize)]
pub(super) struct TestRow {
    /// The controller (`green_bank`, or `vae p11 (best of its group)`).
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
    fn of(controller: String, guest: bool, t: &TestFlights) -> Self {
        Self {
            controller,
            guest,
            trials_m: mean_std(&values(&t.trials_m)),
            random_starts: Counted::of(&t.random_starts),
            lights: t
                .lights
                .iter()
                .map(|(l, m)| (l.clone(), Counted::of(m)))
                .collect(),
            heights: t
                .heights
                .iter()
                .map(|(h, m)| (*h, Counted::of(m)))
                .collect(),
            training_map_m: t.training_map_m,
            processing_ms: t.processing_ms,
        }
    }

    /// A guest's row, named by its model's path as well when `others` holds another guest
    /// of the same name.
    pub(super) fn guest(g: &GuestResult, others: &[&GuestResult]) -> Self {
        let clash = others
            .iter()
            .filter(|o| o.controller == g.controller)
            .count()
            > 1;
        let name = match (clash, &g.spec.weights) {
            (true, Some(model)) => format!("{} ({})", g.controller, model.display()),
            _ => g.controller.clone(),
        };
        Self::of(name, true, &g.tests)
    }

    pub(super) fn group_best(p: &PilotResult) -> Self {
        let name = format!("{} p{} (best of its group)", p.controller.name(), p.pilot);
        Self::of(name, false, &p.tests)
    }
}

/// One pilot's inputs and outputs, as the pilots section shows them.
#[derive(Debug, Clone, Serialize)]
pub(super) struct PilotRow {
    pub(super) pilot: u32,
    pub(super) level: Level,
    pub(super) controller: String,
    /// Label roughness per iteration (0: demonstrations), deg/s per step.
    pub(super) roughness_dps: Vec<Option<f32>>,
    /// Fig. 12's mean, m.
    pub(super) trial_mean_m: f64,
    /// Fig. 13's value, m.
    pub(super) per_failure_m: f64,
    /// Fig. 13's failures per km of the agent's own flying, what the claims test.
    pub(super) failures_per_km: Option<f64>,
    pub(super) reaction_delay_s: f32,
    pub(super) sight_range_m: f32,
    pub(super) half_fov_deg: f32,
    pub(super) side_offset_m: f32,
    pub(super) aggressiveness: f32,
}

/// Every number of the report.
#[derive(Debug, Clone, Serialize)]
pub(super) struct Numbers {
    pub(super) scale: Scale,
    /// The study seed (1…).
    pub(super) study_seed: u32,
    /// Fig. 11: controller → difficulty → per iteration (1…) intervention rate over pilot × map.
    pub(super) fig11: BTreeMap<String, BTreeMap<String, Vec<MeanStd>>>,
    /// Fig. 12: (pilot label, distance before the first crash over trials).
    pub(super) fig12: Vec<(String, MeanStd)>,
    /// Fig. 13: (pilot label, failures over the random-start flights).
    pub(super) fig13: Vec<(String, Counted)>,
    /// Table 4: controller → processing time per frame, ms.
    pub(super) table4: BTreeMap<String, MeanStd>,
    /// The best pilot of each group (lowest last-iteration intervention rate, ties to the
    /// longest mean trial on the test map).
    pub(super) best: BTreeMap<String, u32>,
    /// Fig. 16: controller → light → failures over the best pilot's flights.
    pub(super) fig16: BTreeMap<String, Vec<(String, Counted)>>,
    /// Fig. 17: controller → height → failures over the best pilot's flights.
    pub(super) fig17: BTreeMap<String, Vec<(f32, Counted)>>,
    /// Fig. 18: best VAE and teach-and-repeat, on the training and the test map.
    pub(super) fig18: Fig18,
    pub(super) similarity: SimilarityResult,
    pub(super) test_map_length_m: f32,
    /// The pilots: who they are and what they produced.
    pub(super) pilots: Vec<PilotRow>,
    /// Pearson's r of expertise (expert 1, beginner 0) with the demonstrations' roughness,
    /// the controller's mean trial and its distance per failure.
    pub(super) level_correlation: BTreeMap<String, Option<f64>>,
    /// Fig. 21: the test flights' failures.
    pub(super) fig21: Fig21,
    /// The retraining budget of each group.
    pub(super) budgets: BTreeMap<String, TrainingBudget>,
    /// The users' controllers' test flights, after each group's best for reference (none
    /// of the users': no rows).
    pub(super) guests: Vec<TestRow>,
    /// The paper's claims, tested (`paper_claims::claims`, filled in last).
    pub(super) claims: Vec<Claim>,
}

/// Where the test flights on the test map failed.
#[derive(Debug, Clone, Serialize)]
pub(super) struct Fig21 {
    /// Controller → first cause → failures.
    pub(super) by_group: BTreeMap<String, BTreeMap<String, usize>>,
    /// The stretches of river (10 m each, by start, m) with the most failures, with their
    /// causes.
    pub(super) stretches: Vec<(f32, usize, BTreeMap<String, usize>)>,
}

/// Length of a Fig. 21 stretch, m.
pub(super) const STRETCH_M: f32 = 10.0;

pub(super) fn fig21(pilots: &[&PilotResult]) -> Fig21 {
    let mut by_group: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    let mut stretches: BTreeMap<i64, (usize, BTreeMap<String, usize>)> = BTreeMap::new();
    for p in pilots {
        for f in &p.tests.test_failures {
            let cause = f.tags.first().cloned().unwrap_or_default();
            *by_group
                .entry(p.controller.name().into())
                .or_default()
                .entry(cause)
                .or_default() += 1;
            let s = stretches
                .entry((f.progress_m / STRETCH_M).floor() as i64)
                .or_default();
            s.0 += 1;
            for t in &f.tags {
                *s.1.entry(t.clone()).or_default() += 1;
            }
        }
    }
    let mut stretches: Vec<(f32, usize, BTreeMap<String, usize>)> = stretches
        .into_iter()
        .map(|(k, (n, tags))| (k as f32 * STRETCH_M, n, tags))
        .collect();
    stretches.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.total_cmp(&b.0)));
    stretches.truncate(5);
    Fig21 {
        by_group,
        stretches,
    }
}

#[derive(Debug, Clone, Serialize)]
pub(super) struct Fig18 {
    pub(super) vae_pilot: Option<u32>,
    pub(super) vae_training_map_m: Option<f32>,
    pub(super) vae_test_map_m: Option<f64>,
    pub(super) teach_repeat: TeachRepeatResult,
}

pub(super) fn label(p: &PilotResult) -> String {
    format!("{} p{}", p.controller.name(), p.pilot)
}

pub(super) fn values(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&d| f64::from(d)).collect()
}

/// Distance before the first failure over the pilot's trials on the test map (Fig. 12), m.
pub(super) fn trials(p: &PilotResult) -> MeanStd {
    mean_std(&values(&p.tests.trials_m))
}

pub(super) fn by_group<'a>(pilots: &[&'a PilotResult], c: ControllerKind) -> Vec<&'a PilotResult> {
    pilots
        .iter()
        .copied()
        .filter(|p| p.controller == c)
        .collect()
}

pub(super) fn difficulty_of(map: &str) -> Option<String> {
    resolve(map)
        .ok()
        .map(|s| format!("{:?}", s.difficulty).to_lowercase())
}

/// Intervention rates of iteration `k`, one per pilot × map of `difficulty` (all: none).
pub(super) fn ir_samples(group: &[&PilotResult], difficulty: Option<&str>, k: u32) -> Vec<f64> {
    let mut v = Vec::new();
    for p in group {
        let Some(it) = p.iterations.iter().find(|i| i.iteration == k) else {
            continue;
        };
        if it.by_map.is_empty() {
            // Results kept before the per-map rates: one value per pilot and difficulty.
            v.extend(
                it.by_difficulty
                    .iter()
                    .filter(|(d, _)| difficulty.is_none_or(|x| x == d.as_str()))
                    .map(|(_, m)| f64::from(m.intervention_rate)),
            );
            continue;
        }
        v.extend(
            it.by_map
                .iter()
                .filter(|(map, _)| {
                    difficulty.is_none_or(|d| difficulty_of(map).as_deref() == Some(d))
                })
                .map(|(_, m)| f64::from(m.intervention_rate)),
        );
    }
    v
}

pub(super) fn numbers(
    scale: &Scale,
    study_seed: u32,
    pilots: &[&PilotResult],
    teach_repeat: TeachRepeatResult,
    similarity: SimilarityResult,
    guests: &[&GuestResult],
) -> Numbers {
    let iterations: Vec<u32> = (1..=scale.iterations).collect();
    let mut fig11 = BTreeMap::new();
    for c in ControllerKind::LEARNED {
        let group = by_group(pilots, c);
        let mut per = BTreeMap::new();
        for d in DIFFICULTIES {
            let v: Vec<MeanStd> = iterations
                .iter()
                .map(|&k| mean_std(&ir_samples(&group, Some(d), k)))
                .collect();
            per.insert(d.to_string(), v);
        }
        fig11.insert(c.name().to_string(), per);
    }
    let mut fig12: Vec<(String, MeanStd)> = pilots.iter().map(|p| (label(p), trials(p))).collect();
    fig12.sort_by(|a, b| b.1.mean.total_cmp(&a.1.mean).then(a.0.cmp(&b.0)));
    let mut fig13: Vec<(String, Counted)> = pilots
        .iter()
        .map(|p| (label(p), Counted::of(&p.tests.random_starts)))
        .collect();
    fig13.sort_by(|a, b| {
        b.1.per_failure_m
            .total_cmp(&a.1.per_failure_m)
            .then(a.0.cmp(&b.0))
    });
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
                    .filter_map(|p| p.tests.processing_ms.map(f64::from))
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
                b.tests
                    .lights
                    .iter()
                    .map(|(l, m)| (l.clone(), Counted::of(m)))
                    .collect(),
            );
            fig17.insert(
                c.name().to_string(),
                b.tests
                    .heights
                    .iter()
                    .map(|(h, m)| (*h, Counted::of(m)))
                    .collect(),
            );
        }
    }
    let vae_best = best
        .get(VAE)
        .and_then(|n| pilots.iter().find(|p| p.pilot == *n));
    let fig18 = Fig18 {
        vae_pilot: vae_best.map(|p| p.pilot),
        vae_training_map_m: vae_best.map(|p| p.tests.training_map_m),
        vae_test_map_m: vae_best.map(|p| trials(p).mean),
        teach_repeat,
    };
    let mut rows: Vec<PilotRow> = pilots
        .iter()
        .map(|p| {
            let starts = Counted::of(&p.tests.random_starts);
            PilotRow {
                pilot: p.pilot,
                level: p.level,
                controller: p.controller.name().into(),
                roughness_dps: p.iterations.iter().map(|i| i.label_roughness_dps).collect(),
                trial_mean_m: trials(p).mean,
                per_failure_m: starts.per_failure_m,
                failures_per_km: starts.failures_per_km(),
                reaction_delay_s: p.profile.reaction_delay_s,
                sight_range_m: p.profile.sight.range_m,
                half_fov_deg: p.profile.sight.half_fov_deg,
                side_offset_m: p.profile.strategy.side_offset_m,
                aggressiveness: p.profile.strategy.aggressiveness,
            }
        })
        .collect();
    rows.sort_by_key(|r| r.pilot);
    let expert: Vec<f64> = rows
        .iter()
        .map(|r| f64::from(u8::from(r.level == Level::Expert)))
        .collect();
    let demo_roughness: Vec<f64> = rows
        .iter()
        .map(|r| {
            r.roughness_dps
                .first()
                .copied()
                .flatten()
                .map_or(f64::NAN, f64::from)
        })
        .collect();
    let correlate = |y: Vec<f64>| pearson(&expert, &y).filter(|r| r.is_finite());
    let level_correlation = BTreeMap::from([
        (
            "demonstration_roughness".to_string(),
            correlate(demo_roughness),
        ),
        (
            "trial_distance".to_string(),
            correlate(rows.iter().map(|r| r.trial_mean_m).collect()),
        ),
        (
            "distance_per_failure".to_string(),
            correlate(rows.iter().map(|r| r.per_failure_m).collect()),
        ),
    ]);
    let test_map_length_m = pilots.first().map_or(0.0, |p| p.tests.test_map_length_m);
    let guests = match guests.is_empty() {
        true => Vec::new(),
        false => best
            .values()
            .filter_map(|n| pilots.iter().find(|p| p.pilot == *n))
            .map(|p| TestRow::group_best(p))
            .chain(guests.iter().map(|g| TestRow::guest(g, guests)))
            .collect(),
    };
    Numbers {
        scale: scale.clone(),
        study_seed,
        fig11,
        fig12,
        fig13,
        table4,
        best,
        fig16,
        fig17,
        fig18,
        similarity,
        test_map_length_m,
        pilots: rows,
        level_correlation,
        fig21: fig21(pilots),
        guests,
        budgets: ControllerKind::LEARNED
            .iter()
            .filter_map(|c| {
                let p = by_group(pilots, *c).into_iter().next()?;
                Some((c.name().to_string(), p.budget.clone()))
            })
            .collect(),
        claims: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::Counted;

    fn counted(agent_distance_m: f64, failures: u64) -> Counted {
        Counted {
            flights: 1,
            agent_distance_m,
            failures,
            per_failure_m: 0.0,
            ci90_m: [None, None],
        }
    }

    #[test]
    fn failures_per_km_estimates_a_flight_without_failures_and_needs_some_flying() {
        assert_eq!(counted(500.0, 2).failures_per_km(), Some(4.0));
        assert_eq!(counted(1100.0, 0).failures_per_km(), Some(0.0));
        assert_eq!(counted(0.0, 3).failures_per_km(), None);
    }
}
