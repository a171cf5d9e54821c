//! Ridge regression from the hand-made features to the yaw rate (paper, section 3.2.1:
//! "the feature vector is normalized to have zero means and unit variances … a ridge
//! regression is performed").

use nalgebra::{DMatrix, DVector};

use super::matmul::{View, ViewMut, product};

use crate::features::{FEATURES_PER_FRAME, FEATURES_PER_WINDOW, GRID_COLS, GRID_ROWS};

/// Standard deviation below which a feature counts as constant and is left unscaled.
const MIN_STD: f64 = 1e-6;

/// A linear model on z-scored features: `yaw_rate_dps = bias + Σ weights[i] · (x[i] −
/// mean[i]) / std[i]`. The fields are public so that a model file can be written and read.
#[derive(Debug, Clone, PartialEq)]
pub struct RidgeModel {
    /// One weight per z-scored feature, deg/s per standard deviation.
    pub weights: Vec<f32>,
    /// Output for a frame whose features are all at their mean, deg/s.
    pub bias: f32,
    /// Mean of each feature over the training data.
    pub mean: Vec<f32>,
    /// Standard deviation of each feature over the training data (1 for a constant one).
    pub std: Vec<f32>,
    /// The regularisation the weights were fitted with (see `RidgeFitParams::lambdas`).
    pub lambda: f32,
}

/// How `RidgeModel::fit` chooses the regularisation.
#[derive(Debug, Clone, PartialEq)]
pub struct RidgeFitParams {
    /// Candidate λ, each > 0, for the objective `mean((y − ŷ)²) + λ ‖w‖²` on z-scored
    /// features (default: 1e-4, 1e-3, …, 1e3, a decade apart: the held-out error is flat
    /// near its optimum, and each candidate costs one Cholesky factorisation).
    pub lambdas: Vec<f32>,
    /// Fraction of the samples, taken from the end, held out to choose λ (default: 0.2).
    /// Consecutive frames are alike, so a contiguous tail is a fairer test than a random
    /// draw: pass samples in recording order.
    pub holdout_fraction: f32,
}

impl Default for RidgeFitParams {
    fn default() -> Self {
        Self {
            lambdas: log_spaced(1e-4, 1e3, 8),
            holdout_fraction: 0.2,
        }
    }
}

/// `count` values from `min` to `max`, evenly spaced in log scale.
pub fn log_spaced(min: f32, max: f32, count: usize) -> Vec<f32> {
    let (a, b) = (min.ln(), max.ln());
    let step = if count > 1 {
        (b - a) / (count - 1) as f32
    } else {
        0.0
    };
    (0..count).map(|i| (a + step * i as f32).exp()).collect()
}

/// Held-out error of one candidate λ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LambdaScore {
    /// The regularisation.
    pub lambda: f32,
    /// Mean squared error on the held-out samples, (deg/s)².
    pub holdout_mse: f32,
}

/// A fitted model and how each λ scored.
#[derive(Debug, Clone, PartialEq)]
pub struct RidgeFit {
    /// The model, refitted on all the samples with the best λ.
    pub model: RidgeModel,
    /// Every candidate's held-out error, in the order given (empty when only one λ was
    /// given and none had to be chosen).
    pub scores: Vec<LambdaScore>,
}

/// Why a ridge fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RidgeError {
    /// No samples, or samples with no features.
    #[error("no samples to fit (targets: {targets}, feature values: {values})")]
    Empty {
        /// Targets given.
        targets: usize,
        /// Feature values given.
        values: usize,
    },
    /// The feature values do not split into one row per target.
    #[error("{values} feature values do not split into {targets} rows")]
    Ragged {
        /// Targets given.
        targets: usize,
        /// Feature values given.
        values: usize,
    },
    /// A feature value or target is NaN or infinite.
    #[error("sample {sample} has a value that is not finite")]
    NotFinite {
        /// Index of the sample.
        sample: usize,
    },
    /// No candidate λ, or one that is not a positive number.
    #[error("bad regularisation grid {0:?}: need at least one λ, each > 0")]
    BadGrid(Vec<f32>),
    /// Too few samples to hold some out and still fit on the rest.
    #[error("{samples} samples are too few to hold out {fraction} of them")]
    TooFewToHoldOut {
        /// Samples given.
        samples: usize,
        /// The held-out fraction asked for.
        fraction: f32,
    },
    /// The normal equations could not be solved (λ too small for the data).
    #[error("the normal equations are singular at λ = {0}")]
    Singular(f32),
}

impl RidgeModel {
    /// Fits a model to `features` (one row of `features.len() / targets.len()` values per
    /// sample, row after row) and `targets` (yaw rates, deg/s). The z-scoring statistics
    /// come from all the samples; λ is the candidate with the lowest error on the
    /// held-out tail when fitted on the rest (ties go to the larger λ); the returned
    /// model is then refitted on all the samples.
    pub fn fit(
        features: &[f32],
        targets: &[f32],
        params: &RidgeFitParams,
    ) -> Result<RidgeFit, RidgeError> {
        let (n, values) = (targets.len(), features.len());
        if n == 0 || values == 0 {
            return Err(RidgeError::Empty { targets: n, values });
        }
        if values % n != 0 {
            return Err(RidgeError::Ragged { targets: n, values });
        }
        let p = values / n;
        if let Some(sample) = (0..n).find(|&i| {
            !targets[i].is_finite() || features[i * p..(i + 1) * p].iter().any(|v| !v.is_finite())
        }) {
            return Err(RidgeError::NotFinite { sample });
        }
        let lambdas = &params.lambdas;
        if lambdas.is_empty() || lambdas.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(RidgeError::BadGrid(lambdas.clone()));
        }

        // z-scoring statistics over all samples.
        let rows = DMatrix::from_fn(n, p, |i, j| f64::from(features[i * p + j]));
        let mean: Vec<f64> = rows.column_iter().map(|c| c.mean()).collect();
        let std: Vec<f64> = rows
            .column_iter()
            .zip(&mean)
            .map(|(c, m)| {
                let var = c.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64;
                if var.sqrt() > MIN_STD {
                    var.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        let mut z = rows;
        for (j, mut c) in z.column_iter_mut().enumerate() {
            c.iter_mut().for_each(|v| *v = (*v - mean[j]) / std[j]);
        }
        let y = DVector::from_iterator(n, targets.iter().map(|&t| f64::from(t)));

        // Choose λ on the held-out tail.
        let mut scores = Vec::new();
        let lambda = if lambdas.len() == 1 {
            lambdas[0]
        } else {
            let held = (n as f64 * f64::from(params.holdout_fraction)).round() as usize;
            if held == 0 || held + 2 > n {
                return Err(RidgeError::TooFewToHoldOut {
                    samples: n,
                    fraction: params.holdout_fraction,
                });
            }
            let train = n - held;
            let (zt, yt) = (z.rows(0, train).into_owned(), y.rows(0, train).into_owned());
            let (zv, yv) = (z.rows(train, held), y.rows(train, held));
            let system = NormalEquations::new(zt, yt);
            for &lambda in lambdas {
                let (w, b) = system.solve(lambda).ok_or(RidgeError::Singular(lambda))?;
                let residual = (zv * &w).add_scalar(b) - yv;
                scores.push(LambdaScore {
                    lambda,
                    holdout_mse: (residual.norm_squared() / held as f64) as f32,
                });
            }
            let better = |s: &LambdaScore, best: &LambdaScore| {
                s.holdout_mse < best.holdout_mse
                    || (s.holdout_mse == best.holdout_mse && s.lambda > best.lambda)
            };
            scores
                .iter()
                .fold(
                    scores[0],
                    |best, s| if better(s, &best) { *s } else { best },
                )
                .lambda
        };

        let (w, b) = NormalEquations::new(z, y)
            .solve(lambda)
            .ok_or(RidgeError::Singular(lambda))?;
        let model = RidgeModel {
            weights: w.iter().map(|&v| v as f32).collect(),
            bias: b as f32,
            mean: mean.iter().map(|&v| v as f32).collect(),
            std: std.iter().map(|&v| v as f32).collect(),
            lambda,
        };
        Ok(RidgeFit { model, scores })
    }

    /// A model of a frame's features that always answers 0 (zero weights and bias, unit
    /// standard deviations): a placeholder for timing and tests.
    pub fn zeros() -> Self {
        Self {
            weights: vec![0.0; FEATURES_PER_FRAME],
            bias: 0.0,
            mean: vec![0.0; FEATURES_PER_FRAME],
            std: vec![1.0; FEATURES_PER_FRAME],
            lambda: 1.0,
        }
    }

    /// Number of features the model takes.
    pub fn n_features(&self) -> usize {
        self.weights.len()
    }

    /// The yaw rate for `features`, deg/s (unclamped). `features` should hold
    /// `n_features()` values; any beyond the shorter of the two are ignored.
    pub fn predict(&self, features: &[f32]) -> f32 {
        debug_assert_eq!(features.len(), self.weights.len());
        self.bias + self.terms(features).sum::<f32>()
    }

    /// Each window's share of the prediction for a frame's `features`, deg/s: the sum of
    /// weight × z-scored value over the window's 57 features, as `[row][col]` (top row
    /// first). The shares plus `bias` make the prediction. `None` unless the model and
    /// `features` both have one value per feature of a frame.
    pub fn contributions(&self, features: &[f32]) -> Option<[[f32; GRID_COLS]; GRID_ROWS]> {
        let n = FEATURES_PER_FRAME;
        if self.weights.len() != n
            || self.mean.len() != n
            || self.std.len() != n
            || features.len() != n
        {
            return None;
        }
        let mut map = [[0.0; GRID_COLS]; GRID_ROWS];
        let mut terms = self.terms(features);
        for cell in map.iter_mut().flatten() {
            *cell = terms.by_ref().take(FEATURES_PER_WINDOW).sum();
        }
        Some(map)
    }

    /// `weights[i] · (x[i] − mean[i]) / std[i]` for each feature.
    fn terms<'a>(&'a self, features: &'a [f32]) -> impl Iterator<Item = f32> + 'a {
        features
            .iter()
            .zip(&self.weights)
            .zip(self.mean.iter().zip(&self.std))
            .map(|((x, w), (m, s))| w * (x - m) / s)
    }
}

/// Centred data for the ridge normal equations, in whichever form is smaller: the
/// `p × p` Gram matrix `ZᵀZ` when there are more samples than features, else the `n × n`
/// kernel `ZZᵀ` (then `w = Zᵀ (ZZᵀ + nλI)⁻¹ y`).
struct NormalEquations {
    /// Centred samples, `n × p`.
    z: DMatrix<f64>,
    /// Centred targets.
    y: DVector<f64>,
    /// Column means removed from `z`, and the target mean removed from `y`.
    z_mean: DVector<f64>,
    y_mean: f64,
    /// `ZᵀZ` or `ZZᵀ`.
    gram: DMatrix<f64>,
}

impl NormalEquations {
    fn new(mut z: DMatrix<f64>, mut y: DVector<f64>) -> Self {
        let z_mean = DVector::from_iterator(z.ncols(), z.column_iter().map(|c| c.mean()));
        for (mut c, m) in z.column_iter_mut().zip(z_mean.iter()) {
            c.add_scalar_mut(-m);
        }
        let y_mean = y.mean();
        y.add_scalar_mut(-y_mean);
        let gram = gram(&z);
        Self {
            z,
            y,
            z_mean,
            y_mean,
            gram,
        }
    }

    /// Weights and bias minimising `mean((y − b − Z w)²) + λ ‖w‖²`.
    fn solve(&self, lambda: f32) -> Option<(DVector<f64>, f64)> {
        let n = self.z.nrows();
        let mut a = self.gram.clone();
        for i in 0..a.nrows() {
            a[(i, i)] += n as f64 * f64::from(lambda);
        }
        let l = cholesky(a)?;
        let solve = |b: &DVector<f64>| {
            let y = l.solve_lower_triangular(b)?;
            l.tr_solve_lower_triangular(&y)
        };
        let w = if n >= self.z.ncols() {
            solve(&self.z.tr_mul(&self.y))?
        } else {
            self.z.tr_mul(&solve(&self.y)?)
        };
        let b = self.y_mean - w.dot(&self.z_mean);
        Some((w, b))
    }
}

/// The ridge's products run on `gemm`'s threads in rayon's current pool.
const THREADS: gemm::Parallelism = gemm::Parallelism::Rayon(0);

/// `ZᵀZ` when `z` has at least as many rows as columns, else `ZZᵀ`.
fn gram(z: &DMatrix<f64>) -> DMatrix<f64> {
    let (n, p) = z.shape();
    let d = z.as_slice();
    // `z` is column-major with n rows, so its data read as row-major n columns is `Zᵀ`.
    let (side, inner, lhs, rhs) = match n >= p {
        true => (p, n, View::rows(d, n), View::columns(d, n)),
        false => (n, p, View::columns(d, n), View::rows(d, n)),
    };
    let mut g = DMatrix::zeros(side, side);
    let dst = ViewMut::columns(g.as_mut_slice(), side);
    product((side, side, inner), dst, None, 1.0, lhs, rhs, THREADS);
    g
}

/// Columns per block of `cholesky`.
const BLOCK: usize = 128;

/// The lower Cholesky factor of the symmetric positive definite `a` (its upper part zeroed),
/// blocked so that most of the work is one `gemm` update per block: nalgebra's own
/// factorisation works column by column and took most of a ridge fit's time on the
/// 2,736-feature Gram matrix. `None` when `a` is not positive definite.
fn cholesky(mut a: DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    for k in (0..n).step_by(BLOCK) {
        let b = BLOCK.min(n - k);
        let l11 = a.view((k, k), (b, b)).clone_owned().cholesky()?.unpack();
        a.view_mut((k, k), (b, b)).copy_from(&l11);
        let m = n - k - b;
        if m == 0 {
            break;
        }
        // The panel below it: A21 ← A21 · L11⁻ᵀ, then the rest: A22 ← A22 − A21 · A21ᵀ.
        let panel = l11
            .solve_lower_triangular(&a.view((k + b, k), (m, b)).transpose())?
            .transpose();
        a.view_mut((k + b, k), (m, b)).copy_from(&panel);
        let rest = &mut a.as_mut_slice()[(k + b) * n + k + b..];
        let x = panel.as_slice();
        let (l, lt) = (View::columns(x, m), View::rows(x, m));
        product(
            (m, m, b),
            ViewMut::columns(rest, n),
            Some(1.0),
            -1.0,
            l,
            lt,
            THREADS,
        );
    }
    a.fill_upper_triangle(0.0, 1);
    Some(a)
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// A standard normal draw (Box–Muller).
    fn normal(rng: &mut ChaCha8Rng) -> f32 {
        let (u, v): (f32, f32) = (rng.random_range(1e-7..1.0), rng.random());
        (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * v).cos()
    }

    /// The true raw weights of `linear_data`.
    fn true_weights(p: usize) -> Vec<f32> {
        (0..p).map(|i| 2.0 * (1.3 * i as f32).sin()).collect()
    }

    /// `n` samples of `p` features with assorted means and scales, and targets
    /// `3 + Σ w_i x_i + noise` with `w = true_weights(p)`.
    fn linear_data(n: usize, p: usize, noise: f32, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let w = true_weights(p);
        let scale: Vec<f32> = (0..p).map(|i| 0.1 * (1 + i % 7) as f32).collect();
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for _ in 0..n {
            let row: Vec<f32> = (0..p).map(|i| 5.0 + scale[i] * normal(&mut rng)).collect();
            let truth: f32 = 3.0 + row.iter().zip(&w).map(|(a, b)| a * b).sum::<f32>();
            y.push(truth + noise * normal(&mut rng));
            x.extend(row);
        }
        (x, y)
    }

    #[test]
    fn recovers_a_known_linear_relation() {
        let (p, n) = (30, 400);
        let (x, y) = linear_data(n, p, 1e-3, 1);
        let fit = RidgeModel::fit(&x, &y, &RidgeFitParams::default()).unwrap();
        let m = &fit.model;
        let raw: Vec<f32> = m.weights.iter().zip(&m.std).map(|(w, s)| w / s).collect();
        for (i, (r, t)) in raw.iter().zip(true_weights(p)).enumerate() {
            assert!((r - t).abs() < 0.02, "weight {i}: {r} vs {t}");
        }
        // Fresh samples from the same relation.
        let (xt, yt) = linear_data(50, p, 0.0, 2);
        for (row, t) in xt.chunks_exact(p).zip(&yt) {
            let predicted = m.predict(row);
            assert!((predicted - t).abs() < 0.05, "{predicted} vs {t}");
        }
        assert_eq!(fit.scores.len(), RidgeFitParams::default().lambdas.len());
    }

    #[test]
    fn noisier_data_choose_a_larger_lambda() {
        let params = RidgeFitParams::default();
        // Fewer samples than features: the dual form.
        for (n, p) in [(300, 40), (60, 100)] {
            let lambda = |noise| {
                let (x, y) = linear_data(n, p, noise, 7);
                RidgeModel::fit(&x, &y, &params).unwrap().model.lambda
            };
            let (clean, noisy) = (lambda(0.01), lambda(20.0));
            assert!(
                noisy > 10.0 * clean,
                "n {n}, p {p}: clean λ {clean}, noisy λ {noisy}"
            );
        }
    }

    #[test]
    fn the_blocked_factorisation_and_the_gram_matrices_equal_nalgebras() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for (n, p) in [(300, 290), (40, 300)] {
            let z = DMatrix::from_fn(n, p, |_, _| f64::from(normal(&mut rng)));
            let g = gram(&z);
            let reference = if n >= p {
                z.tr_mul(&z)
            } else {
                &z * z.transpose()
            };
            assert!(
                (&g - &reference).amax() < 1e-9 * reference.amax(),
                "{n}×{p}"
            );
        }
        let z = DMatrix::from_fn(400, BLOCK * 2 + 37, |_, _| f64::from(normal(&mut rng)));
        let mut a = gram(&z);
        a.fill_diagonal(400.0 * 1e-3 + a[(0, 0)]);
        let ours = cholesky(a.clone()).unwrap();
        let theirs = a.clone().cholesky().unwrap().unpack();
        assert!((&ours - &theirs).amax() < 1e-9 * theirs.amax());
        assert!(
            cholesky(-a).is_none(),
            "a negative definite matrix has no factor"
        );
    }

    #[test]
    fn bad_inputs_are_errors() {
        let p = RidgeFitParams::default();
        assert!(matches!(
            RidgeModel::fit(&[], &[], &p),
            Err(RidgeError::Empty { .. })
        ));
        assert!(matches!(
            RidgeModel::fit(&[1.0; 5], &[0.0; 2], &p),
            Err(RidgeError::Ragged { .. })
        ));
        let mut x = vec![1.0; 20];
        x[7] = f32::NAN;
        assert_eq!(
            RidgeModel::fit(&x, &[0.0; 10], &p),
            Err(RidgeError::NotFinite { sample: 3 })
        );
        let grid = RidgeFitParams {
            lambdas: vec![1.0, 0.0],
            ..p.clone()
        };
        assert!(matches!(
            RidgeModel::fit(&[1.0; 20], &[0.0; 10], &grid),
            Err(RidgeError::BadGrid(_))
        ));
        assert!(matches!(
            RidgeModel::fit(&[1.0; 4], &[0.0; 2], &p),
            Err(RidgeError::TooFewToHoldOut { .. })
        ));
        let all_held = RidgeFitParams {
            holdout_fraction: 1.5,
            ..p.clone()
        };
        assert!(matches!(
            RidgeModel::fit(&[1.0; 20], &[0.0; 10], &all_held),
            Err(RidgeError::TooFewToHoldOut { .. })
        ));
        // A single λ needs no held-out samples.
        let one = RidgeFitParams {
            lambdas: vec![0.1],
            ..all_held
        };
        let fit = RidgeModel::fit(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0], &one).unwrap();
        assert!(fit.scores.is_empty() && fit.model.lambda == 0.1);
    }
}
