//! A small dense Levenberg-Marquardt solver for the fits' polishing step.
//!
//! The problems here have at most a dozen parameters and up to a few hundred
//! thousand residuals, so the solver forms the normal equations
//! `(J^T J + lambda diag(J^T J)) delta = -J^T r` (Marquardt's scaling, which
//! makes the step independent of the parameters' units) and solves them by
//! Cholesky. The Jacobian is the problem's own when it has one, else central
//! differences.

#![allow(
    clippy::needless_range_loop,
    clippy::too_many_arguments,
    clippy::neg_cmp_op_on_partial_ord
)]

use nalgebra::{DMatrix, DVector};

use crate::CalibError;

/// A nonlinear least-squares problem: minimise `0.5 * sum r_i(x)^2`.
pub trait Problem: Sync {
    /// Number of parameters.
    fn n_params(&self) -> usize;
    /// Number of residuals.
    fn n_residuals(&self) -> usize;
    /// Writes the residuals at `x` into `r` (length `n_residuals`).
    fn residuals(&self, x: &[f64], r: &mut [f64]);
    /// A typical magnitude of parameter `j`, for the finite-difference step
    /// (default 1).
    fn typical(&self, j: usize) -> f64 {
        let _ = j;
        1.0
    }
    /// Writes the Jacobian `d r_i / d x_j` into `jac` (`n_residuals` x
    /// `n_params`). The default uses central differences.
    fn jacobian(&self, x: &[f64], jac: &mut DMatrix<f64>) {
        central_differences(self, x, jac);
    }
    /// `(J^T J, J^T r)` at `x`, where `r` holds the residuals at `x`. The
    /// default forms the Jacobian; a problem with many residuals can sum
    /// its rows without storing them.
    fn normal_equations(&self, x: &[f64], r: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
        let mut jac = DMatrix::<f64>::zeros(r.len(), self.n_params());
        self.jacobian(x, &mut jac);
        (jac.tr_mul(&jac), jac.tr_mul(&DVector::from_column_slice(r)))
    }
}

/// Central-difference Jacobian, step `cbrt(eps) * max(|x_j|, typical_j)`.
/// The columns are computed in parallel, each by itself: the same bits
/// with one thread or many.
pub fn central_differences<P: Problem + Sync + ?Sized>(p: &P, x: &[f64], jac: &mut DMatrix<f64>) {
    use rayon::prelude::*;
    let n = p.n_residuals();
    if n == 0 {
        return;
    }
    jac.as_mut_slice()
        .par_chunks_mut(n)
        .enumerate()
        .for_each(|(j, column)| {
            let h = f64::EPSILON.cbrt() * x[j].abs().max(p.typical(j).abs()).max(f64::MIN_POSITIVE);
            let mut xp = x.to_vec();
            let mut rm = vec![0.0; n];
            xp[j] = x[j] + h;
            p.residuals(&xp, column);
            xp[j] = x[j] - h;
            p.residuals(&xp, &mut rm);
            for (c, m) in column.iter_mut().zip(&rm) {
                *c = (*c - m) / (2.0 * h);
            }
        });
}

/// Solver settings. The defaults suit the calibration problems (a few
/// parameters, well scaled by Marquardt's diagonal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Maximum accepted-or-rejected iterations.
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub cost_tol: f64,
    /// Stop when the step is below this fraction of the parameters' size.
    pub step_tol: f64,
    /// Stop when the scaled gradient `max |J^T r| / (|r| |J_j|)` is below this.
    pub gradient_tol: f64,
    /// Initial damping.
    pub lambda_initial: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_iterations: 100,
            cost_tol: 1e-12,
            step_tol: 1e-10,
            gradient_tol: 1e-10,
            lambda_initial: 1e-3,
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The relative cost decrease fell below `cost_tol`.
    CostConverged,
    /// The relative step fell below `step_tol`.
    StepConverged,
    /// The scaled gradient fell below `gradient_tol`.
    GradientConverged,
    /// `max_iterations` reached.
    MaxIterations,
    /// Damping grew without finding a lower cost: a (local) minimum to
    /// numerical precision.
    NoProgress,
}

impl Termination {
    /// True for every reason except running out of iterations.
    pub fn converged(self) -> bool {
        self != Termination::MaxIterations
    }
}

/// The solver's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// The parameters at the minimum.
    pub x: Vec<f64>,
    /// `0.5 * sum r_i^2` there.
    pub cost: f64,
    /// Iterations used.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// `J^T J` at the minimum: its pseudo-inverse times the residual variance
    /// is the parameters' covariance (see [`covariance`]).
    pub jtj: DMatrix<f64>,
}

fn cost_of(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

/// Minimises `0.5 * sum r_i(x)^2` from `x0`.
///
/// Fails when the residuals at `x0` are not finite or there are fewer
/// residuals than parameters.
///
/// ```
/// use calib::lm::{minimize, Problem, Settings};
/// // Fit y = a exp(b t) to exact data with a = 2, b = -0.5.
/// struct Exp;
/// impl Problem for Exp {
///     fn n_params(&self) -> usize { 2 }
///     fn n_residuals(&self) -> usize { 10 }
///     fn residuals(&self, x: &[f64], r: &mut [f64]) {
///         for (i, ri) in r.iter_mut().enumerate() {
///             let t = i as f64;
///             *ri = x[0] * (x[1] * t).exp() - 2.0 * (-0.5 * t).exp();
///         }
///     }
/// }
/// let fit = minimize(&Exp, &[1.0, 0.0], &Settings::default()).unwrap();
/// assert!((fit.x[0] - 2.0).abs() < 1e-8 && (fit.x[1] + 0.5).abs() < 1e-8);
/// ```
pub fn minimize<P: Problem + ?Sized>(
    p: &P,
    x0: &[f64],
    settings: &Settings,
) -> Result<Report, CalibError> {
    let n = p.n_params();
    let m = p.n_residuals();
    if x0.len() != n {
        return Err(CalibError::LengthMismatch {
            what: "initial parameters",
            expected: n,
            got: x0.len(),
        });
    }
    if m < n {
        return Err(CalibError::TooFewSamples {
            what: "residuals for the least-squares fit",
            needed: n,
            got: m,
        });
    }
    let mut x = x0.to_vec();
    let mut r = vec![0.0; m];
    p.residuals(&x, &mut r);
    if let Some(i) = r.iter().position(|v| !v.is_finite()) {
        return Err(CalibError::NotFinite {
            what: "residual at the initial parameters",
            index: i,
        });
    }
    let mut cost = cost_of(&r);
    let mut lambda = settings.lambda_initial;
    let mut trial = vec![0.0; n];
    let mut r_trial = vec![0.0; m];
    let mut termination = Termination::MaxIterations;
    let mut iterations = 0;
    let mut jtj = DMatrix::<f64>::zeros(n, n);
    let mut need_jacobian = true;
    let mut g = DVector::<f64>::zeros(n);
    while iterations < settings.max_iterations {
        iterations += 1;
        if need_jacobian {
            (jtj, g) = p.normal_equations(&x, &r);
            let rnorm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            let scaled = (0..n)
                .map(|j| {
                    let cn = jtj[(j, j)].sqrt();
                    if cn > 0.0 && rnorm > 0.0 {
                        g[j].abs() / (cn * rnorm)
                    } else {
                        0.0
                    }
                })
                .fold(0.0, f64::max);
            if scaled <= settings.gradient_tol || cost == 0.0 {
                termination = Termination::GradientConverged;
                break;
            }
            need_jacobian = false;
        }
        let mut a = jtj.clone();
        for j in 0..n {
            let d = jtj[(j, j)].max(1e-12 * (1.0 + jtj.diagonal().max()));
            a[(j, j)] += lambda * d;
        }
        let Some(chol) = a.cholesky() else {
            lambda *= 10.0;
            continue;
        };
        let delta = chol.solve(&(-&g));
        for j in 0..n {
            trial[j] = x[j] + delta[j];
        }
        p.residuals(&trial, &mut r_trial);
        let new_cost = if r_trial.iter().all(|v| v.is_finite()) {
            cost_of(&r_trial)
        } else {
            f64::INFINITY
        };
        if new_cost < cost {
            let xnorm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
            let dnorm = delta.norm();
            let decrease = (cost - new_cost) / cost;
            std::mem::swap(&mut x, &mut trial);
            std::mem::swap(&mut r, &mut r_trial);
            cost = new_cost;
            lambda = (lambda * 0.1).max(1e-12);
            need_jacobian = true;
            if decrease < settings.cost_tol {
                termination = Termination::CostConverged;
                break;
            }
            if dnorm <= settings.step_tol * (xnorm + settings.step_tol) {
                termination = Termination::StepConverged;
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e16 {
                termination = Termination::NoProgress;
                break;
            }
        }
    }
    if need_jacobian {
        jtj = p.normal_equations(&x, &r).0;
    }
    Ok(Report {
        x,
        cost,
        iterations,
        termination,
        jtj,
    })
}

/// The parameters' covariance `sigma2 * pinv(J^T J)`, with `sigma2` the
/// variance of one (unit-weight) residual. Directions the data do not
/// constrain get a huge variance instead of a failure.
pub fn covariance(jtj: &DMatrix<f64>, sigma2: f64) -> DMatrix<f64> {
    let svd = jtj.clone().svd(true, true);
    let max = svd.singular_values.max();
    let pinv = svd
        .pseudo_inverse(max * 1e-14)
        .unwrap_or_else(|_| DMatrix::from_element(jtj.nrows(), jtj.ncols(), f64::INFINITY));
    pinv * sigma2
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as least squares: r = (10 (y - x^2), 1 - x), minimum (1, 1).
    struct Rosenbrock;
    impl Problem for Rosenbrock {
        fn n_params(&self) -> usize {
            2
        }
        fn n_residuals(&self) -> usize {
            2
        }
        fn residuals(&self, x: &[f64], r: &mut [f64]) {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
        }
    }

    /// Linear fit y = a + b t with known noise-free answer plus an exact
    /// analytic Jacobian, to check the Jacobian hook is used.
    struct Line {
        t: Vec<f64>,
        y: Vec<f64>,
    }
    impl Problem for Line {
        fn n_params(&self) -> usize {
            2
        }
        fn n_residuals(&self) -> usize {
            self.t.len()
        }
        fn residuals(&self, x: &[f64], r: &mut [f64]) {
            for i in 0..self.t.len() {
                r[i] = x[0] + x[1] * self.t[i] - self.y[i];
            }
        }
        fn jacobian(&self, _x: &[f64], jac: &mut DMatrix<f64>) {
            for i in 0..self.t.len() {
                jac[(i, 0)] = 1.0;
                jac[(i, 1)] = self.t[i];
            }
        }
    }

    const TIGHT: f64 = 1e-8;

    #[test]
    fn rosenbrock_from_the_classic_start() {
        let fit = minimize(&Rosenbrock, &[-1.2, 1.0], &Settings::default()).unwrap();
        assert!(fit.termination.converged(), "{:?}", fit.termination);
        assert!(
            (fit.x[0] - 1.0).abs() < TIGHT && (fit.x[1] - 1.0).abs() < TIGHT,
            "{:?}",
            fit.x
        );
    }

    #[test]
    fn line_fit_matches_the_closed_form_and_its_covariance() {
        // Residuals with known values: y = 1 + 2 t + e, e = +-0.1 alternating.
        let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.5).collect();
        let y: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| 1.0 + 2.0 * t + if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let p = Line {
            t: t.clone(),
            y: y.clone(),
        };
        let fit = minimize(&p, &[0.0, 0.0], &Settings::default()).unwrap();
        // Closed form ordinary least squares.
        let n = t.len() as f64;
        let (st, sy) = (t.iter().sum::<f64>(), y.iter().sum::<f64>());
        let stt = t.iter().map(|v| v * v).sum::<f64>();
        let sty = t.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>();
        let b = (n * sty - st * sy) / (n * stt - st * st);
        let a = (sy - b * st) / n;
        assert!((fit.x[0] - a).abs() < TIGHT && (fit.x[1] - b).abs() < TIGHT);
        // var(b) = sigma^2 / sum (t - tbar)^2.
        let cov = covariance(&fit.jtj, 1.0);
        let tbar = st / n;
        let sxx = t.iter().map(|v| (v - tbar) * (v - tbar)).sum::<f64>();
        assert!((cov[(1, 1)] - 1.0 / sxx).abs() < 1e-10);
    }

    #[test]
    fn numerical_jacobian_matches_analytic() {
        let p = Line {
            t: vec![0.0, 1.0, 3.0],
            y: vec![0.0; 3],
        };
        let mut num = DMatrix::zeros(3, 2);
        let mut ana = DMatrix::zeros(3, 2);
        central_differences(&p, &[0.3, -0.7], &mut num);
        p.jacobian(&[0.3, -0.7], &mut ana);
        assert!((num - ana).abs().max() < 1e-9);
    }

    #[test]
    fn rejects_non_finite_start_and_too_few_residuals() {
        struct Bad;
        impl Problem for Bad {
            fn n_params(&self) -> usize {
                1
            }
            fn n_residuals(&self) -> usize {
                1
            }
            fn residuals(&self, x: &[f64], r: &mut [f64]) {
                r[0] = x[0].ln();
            }
        }
        assert!(matches!(
            minimize(&Bad, &[-1.0], &Settings::default()),
            Err(CalibError::NotFinite { .. })
        ));
        let p = Line {
            t: vec![1.0],
            y: vec![1.0],
        };
        assert!(matches!(
            minimize(&p, &[0.0, 0.0], &Settings::default()),
            Err(CalibError::TooFewSamples { .. })
        ));
    }
}
