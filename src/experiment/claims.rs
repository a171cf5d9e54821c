//! The paper's claims as tests: each claim splits into parts (one comparison of two
//! samples, or one observation), each part is decided by Welch's test at α = 0.10 with
//! Hedges' g beside it, and one rule grades every claim from its parts.

use serde::{Deserialize, Serialize};

use crate::eval::{hedges_g, mean_std, welch_t_test};

/// The significance level of every test.
pub const ALPHA: f64 = 0.10;

/// The grading rule, as the report states it.
pub const RULE: &str = "Each claim splits into parts. A *comparison* part sets two samples side by side (one value per pilot × map for intervention rates; for test flights one value per controller, its mean trial or its failures per km over its flights, since one controller's flights are not independent samples of its group, and a controller that never failed has flown only a lower bound of its distance per failure) and is **supported** when the difference has the sign the paper claims and Welch's two-sided test gives p < 0.10, **contradicted** when it has the other sign with p < 0.10, and **undecided** otherwise (including when neither sample has any spread). An *observation* part (a count against a threshold) is supported or contradicted as it is. A claim **agrees** when every part is supported, **does not agree** when no part is supported and at least one is contradicted, is **inconclusive** when no part is supported or contradicted, and agrees **partly** otherwise. Effect sizes are Hedges' g of the claimed-larger sample against the other (positive: in the claimed direction).";

/// How one part came out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// As claimed, and significant (or observed).
    Supported,
    /// Against the claim, and significant (or observed).
    Contradicted,
    /// The test cannot separate the samples.
    Undecided,
}

/// One part of a claim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Part {
    /// What is compared or observed.
    pub what: String,
    /// Mean of the sample claimed larger, and of the other (observations: none).
    pub means: Option<[f64; 2]>,
    /// Sizes of the two samples.
    pub n: [usize; 2],
    /// Welch's t statistic (positive in the claimed direction).
    pub t: Option<f64>,
    /// Welch's degrees of freedom.
    pub df: Option<f64>,
    /// Two-sided p.
    pub p: Option<f64>,
    /// Hedges' g (positive in the claimed direction).
    pub g: Option<f64>,
    /// The decision.
    pub outcome: Outcome,
}

impl Part {
    /// The claim that `larger`'s mean exceeds `smaller`'s.
    pub fn greater(what: impl Into<String>, larger: &[f64], smaller: &[f64]) -> Self {
        let test = welch_t_test(larger, smaller);
        let outcome = match test {
            Some(w) if w.p < ALPHA && w.t > 0.0 => Outcome::Supported,
            Some(w) if w.p < ALPHA && w.t < 0.0 => Outcome::Contradicted,
            _ => Outcome::Undecided,
        };
        let (a, b) = (mean_std(larger), mean_std(smaller));
        Self {
            what: what.into(),
            means: Some([a.mean, b.mean]),
            n: [a.n, b.n],
            t: test.map(|w| w.t),
            df: test.map(|w| w.df),
            p: test.map(|w| w.p),
            g: hedges_g(larger, smaller),
            outcome,
        }
    }

    /// An observation that holds or does not.
    pub fn observed(what: impl Into<String>, holds: bool) -> Self {
        Self {
            what: what.into(),
            means: None,
            n: [0, 0],
            t: None,
            df: None,
            p: None,
            g: None,
            outcome: match holds {
                true => Outcome::Supported,
                false => Outcome::Contradicted,
            },
        }
    }

    /// The same part, left undecided (what it observes is hidden here, by a ceiling say).
    pub fn undecided(self) -> Self {
        Self {
            outcome: Outcome::Undecided,
            ..self
        }
    }
}

/// A claim's grade.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Grade {
    /// Every part supported.
    Agrees,
    /// Some parts supported, not all.
    Partly,
    /// None supported, some contradicted.
    DoesNotAgree,
    /// Nothing decided.
    Inconclusive,
}

impl Grade {
    /// The rule: grades parts into a claim.
    pub fn of(parts: &[Part]) -> Self {
        let count = |o| parts.iter().filter(|p| p.outcome == o).count();
        let (supported, contradicted) = (count(Outcome::Supported), count(Outcome::Contradicted));
        match (supported, contradicted) {
            (s, _) if s == parts.len() && s > 0 => Grade::Agrees,
            (0, 0) => Grade::Inconclusive,
            (0, _) => Grade::DoesNotAgree,
            _ => Grade::Partly,
        }
    }

    /// As the report writes it.
    pub fn label(self) -> &'static str {
        match self {
            Grade::Agrees => "agrees",
            Grade::Partly => "partly",
            Grade::DoesNotAgree => "does not agree",
            Grade::Inconclusive => "inconclusive",
        }
    }
}

/// One of the paper's claims, tested.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// A stable key (the same in every study seed).
    pub id: String,
    /// Where the paper makes it.
    pub source: String,
    /// The paper's words.
    pub paper: String,
    /// Its parts.
    pub parts: Vec<Part>,
    /// The grade.
    pub grade: Grade,
    /// What limits the test here, if anything.
    pub note: Option<String>,
}

impl Claim {
    /// A claim graded from its parts.
    pub fn new(id: &str, source: &str, paper: &str, parts: Vec<Part>) -> Self {
        Self {
            id: id.into(),
            source: source.into(),
            paper: paper.into(),
            grade: Grade::of(&parts),
            parts,
            note: None,
        }
    }

    /// With a note on what limits the test.
    pub fn note(mut self, note: impl Into<String>) -> Self {
        self.note = Some(note.into());
        self
    }

    /// `supported/contradicted/undecided` counts of its parts.
    pub fn tally(&self) -> [usize; 3] {
        let count = |o| self.parts.iter().filter(|p| p.outcome == o).count();
        [
            count(Outcome::Supported),
            count(Outcome::Contradicted),
            count(Outcome::Undecided),
        ]
    }

    /// The range of its parts' effect sizes.
    pub fn g_range(&self) -> Option<[f64; 2]> {
        let gs: Vec<f64> = self.parts.iter().filter_map(|p| p.g).collect();
        let lo = gs.iter().copied().reduce(f64::min)?;
        let hi = gs.iter().copied().reduce(f64::max)?;
        Some([lo, hi])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_decided_by_sign_and_significance_and_claims_by_the_rule() {
        let high = [5.0, 6.0, 5.5, 6.5, 5.2];
        let low = [1.0, 1.5, 0.8, 1.2, 1.1];
        let same = [3.0, 3.1, 2.9, 3.2, 2.8];
        let yes = Part::greater("a > b", &high, &low);
        assert_eq!(yes.outcome, Outcome::Supported);
        assert!(yes.g.unwrap() > 0.0 && yes.p.unwrap() < ALPHA);
        let no = Part::greater("b > a", &low, &high);
        assert_eq!(no.outcome, Outcome::Contradicted);
        let open = Part::greater("a > a'", &same, &[3.05, 2.95, 3.1, 2.9, 3.0]);
        assert_eq!(open.outcome, Outcome::Undecided);
        let flat = Part::greater("0 > 0", &[0.0, 0.0], &[0.0, 0.0]);
        assert_eq!(flat.outcome, Outcome::Undecided);
        assert_eq!(Grade::of(&[yes.clone(), yes.clone()]), Grade::Agrees);
        assert_eq!(Grade::of(&[yes.clone(), open.clone()]), Grade::Partly);
        assert_eq!(Grade::of(&[yes, no.clone()]), Grade::Partly);
        assert_eq!(Grade::of(&[no, open.clone()]), Grade::DoesNotAgree);
        assert_eq!(Grade::of(&[open.clone(), open]), Grade::Inconclusive);
        assert_eq!(Grade::of(&[]), Grade::Inconclusive);
    }
}
