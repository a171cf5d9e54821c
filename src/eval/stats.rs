//! Summary statistics and Welch's t-test (the paper's Table 3, α = 0.10).

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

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

#[cfg(test)]
mod tests {
    use super::*;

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
