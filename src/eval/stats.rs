//! Summary statistics, Welch's t-test (the paper's Table 3, α = 0.10), effect sizes,
//! correlation and confidence intervals of counts.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF, StudentsT};

/// Mean and sample standard deviation of some values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanStd {
    /// Mean (NaN when there are no values).
    pub mean: f64,
    /// Sample standard deviation (n − 1; 0 for one value).
    pub std: f64,
    /// Number of values.
    pub n: usize,
}

/// Mean and sample standard deviation of `values`.
pub fn mean_std(values: &[f64]) -> MeanStd {
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = if n > 1 {
        values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    MeanStd {
        mean,
        std: var.sqrt(),
        n,
    }
}

/// The outcome of Welch's two-sided t-test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Welch {
    /// The t statistic (positive when the first sample's mean is larger).
    pub t: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: f64,
    /// Two-sided p-value.
    pub p: f64,
}

/// Welch's unequal-variance t-test of `a` against `b`; none when either has fewer than two
/// values or both have no variance.
pub fn welch_t_test(a: &[f64], b: &[f64]) -> Option<Welch> {
    let (x, y) = (mean_std(a), mean_std(b));
    if x.n < 2 || y.n < 2 {
        return None;
    }
    let (va, vb) = (x.std.powi(2) / x.n as f64, y.std.powi(2) / y.n as f64);
    let se2 = va + vb;
    if se2 <= 0.0 {
        return None;
    }
    let t = (x.mean - y.mean) / se2.sqrt();
    let df = se2.powi(2) / (va.powi(2) / (x.n - 1) as f64 + vb.powi(2) / (y.n - 1) as f64);
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    let p = 2.0 * (1.0 - dist.cdf(t.abs()));
    Some(Welch { t, df, p })
}

/// Hedges' g of `a` against `b`: the difference of means over the pooled standard
/// deviation, corrected for small samples (positive when `a`'s mean is larger); none when
/// either has fewer than two values or both have no spread.
pub fn hedges_g(a: &[f64], b: &[f64]) -> Option<f64> {
    let (x, y) = (mean_std(a), mean_std(b));
    if x.n < 2 || y.n < 2 {
        return None;
    }
    let df = (x.n + y.n - 2) as f64;
    let pooled =
        (((x.n - 1) as f64 * x.std.powi(2) + (y.n - 1) as f64 * y.std.powi(2)) / df).sqrt();
    if pooled <= 0.0 {
        return None;
    }
    let correction = 1.0 - 3.0 / (4.0 * df - 1.0);
    Some(correction * (x.mean - y.mean) / pooled)
}

/// Pearson's correlation of paired values; none with fewer than three pairs or no spread.
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 3 {
        return None;
    }
    let (mx, my) = (mean_std(x).mean, mean_std(y).mean);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
        syy += (b - my).powi(2);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// The exact (Garwood) two-sided `confidence` interval of a Poisson mean from a count `k`.
pub fn poisson_interval(k: u64, confidence: f64) -> (f64, f64) {
    let alpha = 1.0 - confidence;
    let quantile = |df: f64, p: f64| {
        ChiSquared::new(df)
            .map(|c| c.inverse_cdf(p))
            .unwrap_or(f64::NAN)
    };
    let lo = match k {
        0 => 0.0,
        _ => 0.5 * quantile(2.0 * k as f64, alpha / 2.0),
    };
    (lo, 0.5 * quantile(2.0 * k as f64 + 2.0, 1.0 - alpha / 2.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values computed once with numpy 2 (Hedges' g by its textbook formula,
    /// `numpy.corrcoef`) and the published Garwood table (3 events: 0.818–7.754 at 90 %;
    /// none: 0–3.00 = −ln 0.05).
    #[test]
    fn effect_size_correlation_and_count_interval_match_the_references() {
        let g = hedges_g(
            &[0.42, 0.38, 0.51, 0.29, 0.47],
            &[0.21, 0.35, 0.18, 0.26, 0.30],
        )
        .unwrap();
        assert!((g - 1.804_778).abs() < 1e-5, "{g}");
        assert!(hedges_g(&[1.0, 1.0], &[1.0, 1.0]).is_none());
        let r = pearson(&[1.0, 2.0, 3.0, 4.0], &[2.0, 4.1, 5.9, 8.2]).unwrap();
        assert!((r - 0.998_992).abs() < 1e-5, "{r}");
        let (lo, hi) = poisson_interval(3, 0.90);
        assert!(
            (lo - 0.817_691).abs() < 1e-5 && (hi - 7.753_657).abs() < 1e-5,
            "{lo} {hi}"
        );
        let (lo, hi) = poisson_interval(0, 0.90);
        assert!(lo == 0.0 && (hi - 2.995_732).abs() < 1e-5, "{hi}");
    }

    /// Reference values from scipy 1.17.1, `scipy.stats.ttest_ind(a, b, equal_var=False)`,
    /// computed once: the first pair is Wikipedia's "Welch's t-test" example (A1, A2); the
    /// second is five intervention rates per group, as in Table 3.
    #[test]
    fn welch_matches_scipy() {
        let a = [
            27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7,
            21.4,
        ];
        let b = [
            27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5,
            24.4,
        ];
        let w = welch_t_test(&a, &b).unwrap();
        assert!((w.t - -2.455356398286006).abs() < 1e-9, "{w:?}");
        assert!((w.df - 24.988529290231416).abs() < 1e-9, "{w:?}");
        assert!((w.p - 0.021378001462866992).abs() < 1e-9, "{w:?}");
        let w = welch_t_test(
            &[0.42, 0.38, 0.51, 0.29, 0.47],
            &[0.21, 0.35, 0.18, 0.26, 0.30],
        )
        .unwrap();
        assert!((w.t - 3.159348268469541).abs() < 1e-9, "{w:?}");
        assert!((w.df - 7.6396852848756485).abs() < 1e-9, "{w:?}");
        assert!((w.p - 0.014225458342348618).abs() < 1e-9, "{w:?}");
        assert!(welch_t_test(&[1.0], &b).is_none());
        assert!(welch_t_test(&[1.0, 1.0], &[1.0, 1.0]).is_none());
    }

    #[test]
    fn mean_std_is_the_sample_estimate() {
        let m = mean_std(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(m.mean, 5.0);
        assert!((m.std - 2.138_089_935).abs() < 1e-8);
    }
}
