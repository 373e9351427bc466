//! Levenberg-Marquardt: More's scaled damping, each trial step solved by a
//! second QR of the damped triangle, robust losses by IRLS, and why it
//! stopped.
use nalgebra::{DMatrix, DVector};

use super::factor::{Linear, linearise};
use super::loss::robust_cost;
use super::{Arrow, Factor, Loss, Problem, Triangular};

/// Stopping criteria.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Most iterations (Jacobian evaluations).
    pub max_iterations: usize,
    /// Stop when the cost falls by less than this fraction.
    pub cost_tolerance: f64,
    /// Stop when the scaled step is this small relative to the scaled x.
    pub step_tolerance: f64,
    /// Stop when the scaled gradient's largest entry is this small.
    pub gradient_tolerance: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_iterations: 100,
            cost_tolerance: 1e-10,
            step_tolerance: 1e-10,
            gradient_tolerance: 1e-12,
        }
    }
}

/// Why the solver stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The relative decrease of the cost fell below the tolerance.
    CostConverged,
    /// The step fell below the tolerance.
    StepConverged,
    /// The gradient vanished.
    GradientConverged,
    /// No damping gives a decrease: x is a minimum to machine precision.
    NoFurtherDecrease,
    /// The iteration limit was reached.
    MaxIterations,
    /// Residuals became NaN or infinite at the start.
    NonFinite,
}

impl Stop {
    /// Whether this counts as convergence.
    pub fn converged(self) -> bool {
        matches!(
            self,
            Stop::CostConverged | Stop::StepConverged | Stop::GradientConverged | Stop::NoFurtherDecrease
        )
    }

    /// A short explanation.
    pub fn describe(self) -> &'static str {
        match self {
            Stop::CostConverged => "the cost stopped decreasing (relative change below tolerance)",
            Stop::StepConverged => "the step became negligible",
            Stop::GradientConverged => "the gradient vanished",
            Stop::NoFurtherDecrease => "no step decreases the cost further (minimum to machine precision)",
            Stop::MaxIterations => "the iteration limit was reached before convergence",
            Stop::NonFinite => "the residuals are not finite at the start",
        }
    }
}

/// Result of a solve.
#[derive(Clone, Debug)]
pub struct Solution {
    /// The estimate.
    pub x: Vec<f64>,
    /// Final robust cost 1/2 sum rho(s_i).
    pub cost: f64,
    /// Initial robust cost.
    pub initial_cost: f64,
    /// Iterations (Jacobian evaluations).
    pub iterations: usize,
    /// Residual evaluations.
    pub evaluations: usize,
    /// Why it stopped.
    pub stop: Stop,
    /// Final IRLS weight of each block (1 for plain least squares).
    pub weights: Vec<f64>,
    /// The factor of the final weighted Jacobian.
    pub factor: Factor,
}

/// One iteration's view of the linearisation: the dense triangle as a
/// matrix with `Q^T r` (the factor was built on r, the step solves `R dx =
/// -Q^T r`), or the arrow.
enum View<'a> {
    Dense(DMatrix<f64>, DVector<f64>),
    Arrow(&'a Arrow),
}

impl View<'_> {
    /// `|J e_c|^2 = |R e_c|^2` of every column.
    fn column_norms_squared(&self, p: usize) -> Vec<f64> {
        match self {
            View::Dense(r, _) => (0..p).map(|c| r.column(c).norm_squared()).collect(),
            View::Arrow(a) => a.column_norms_squared(p),
        }
    }

    fn column_norm(&self, c: usize, norms_squared: &[f64]) -> f64 {
        match self {
            View::Dense(r, _) => r.column(c).norm(),
            View::Arrow(_) => norms_squared[c].sqrt(),
        }
    }

    fn qtb_norm_squared(&self) -> f64 {
        match self {
            View::Dense(_, q) => q.norm_squared(),
            View::Arrow(a) => a.qtb_norm_squared(),
        }
    }

    /// `R^T Q^T r`.
    fn gradient(&self, p: usize) -> Vec<f64> {
        match self {
            View::Dense(r, q) => r.tr_mul(q).iter().copied().collect(),
            View::Arrow(a) => a.gradient(p),
        }
    }

    /// The scaled step y of `min |[R D^-1; sqrt(l) I] y + [Q^T r; 0]|`
    /// (`dx = D^-1 y`); `None` where the damped triangle is singular.
    fn damped_step(&self, diag: &[f64], lambda: f64) -> Option<DVector<f64>> {
        match self {
            View::Dense(r, q) => {
                // The triangle plus p diagonal rows, folded by the same
                // updater.
                let p = diag.len();
                let rd: Vec<f64> = (0..p * p).map(|i| r[(i / p, i % p)] / diag[i % p]).collect();
                let neg_qtr: Vec<f64> = q.iter().map(|v| -v).collect();
                let mut t = Triangular::new(p);
                t.add(&rd, &neg_qtr, 1.0);
                let sl = lambda.sqrt();
                let mut damping = vec![0.0; p * p];
                for c in 0..p {
                    damping[c * p + c] = sl;
                }
                t.add(&damping, &vec![0.0; p], 1.0);
                t.finish();
                t.r().solve_upper_triangular(&t.qtb())
            }
            View::Arrow(a) => a.damped_step(diag, lambda).map(DVector::from_vec),
        }
    }

    /// The decrease of the linear model's cost by the step dx.
    fn predicted_decrease(&self, dx: &[f64]) -> f64 {
        match self {
            View::Dense(r, q) => {
                let jdx = r * DVector::from_column_slice(dx);
                0.5 * (q.norm_squared() - (q + &jdx).norm_squared())
            }
            View::Arrow(a) => 0.5 * (a.qtb_norm_squared() - a.model_residual_squared(dx)),
        }
    }
}

/// Initial damping relative to the largest scaled curvature: small, since
/// calibration starts near the solution (registered frames, nominal
/// geometry), where Gauss-Newton steps are good; failed steps raise it.
pub const INITIAL_DAMPING: f64 = 1e-7;

/// Minimises `1/2 sum rho(|r_i(x)|^2)` from `x0`.
pub fn levenberg_marquardt<P: Problem>(problem: &P, x0: &[f64], loss: Loss, opts: &Options) -> Solution {
    levenberg_marquardt_from(problem, x0, loss, opts, None)
}

/// [`levenberg_marquardt`] from a factor of the system at `x0` the caller
/// already has (`R`, `Q^T r` of the whitened rows, and the cost): saves
/// the first linearisation. Only for [`Loss::Squared`] (no IRLS weights at
/// the start); with another loss the factor is ignored.
pub fn levenberg_marquardt_from<P: Problem>(
    problem: &P,
    x0: &[f64],
    loss: Loss,
    opts: &Options,
    first: Option<(Triangular, f64)>,
) -> Solution {
    let p = problem.n_unknowns();
    let b = problem.block_rows().max(1);
    let structure = problem.structure().map(std::sync::Arc::new);
    let mut x = x0.to_vec();
    let mut r_new = vec![0.0; problem.n_residuals()];
    let (mut lin, initial_cost, weights, finite) = match first {
        Some((t, cost)) if loss == Loss::Squared && t.p == p && structure.is_none() => {
            let finite = cost.is_finite() && t.r.iter().chain(&t.qtb).all(|v| v.is_finite());
            (Linear::Dense(t), cost, vec![1.0; problem.n_blocks()], finite)
        }
        _ => linearise(problem, &structure, &x, loss),
    };
    let mut sol = Solution {
        x: x.clone(),
        cost: initial_cost,
        initial_cost,
        iterations: 0,
        evaluations: 1,
        stop: Stop::MaxIterations,
        weights,
        factor: lin.factor(),
    };
    if !finite || !initial_cost.is_finite() {
        sol.stop = Stop::NonFinite;
        return sol;
    }
    let mut cost = initial_cost;
    let mut diag = DVector::<f64>::zeros(p);
    let mut lambda: Option<f64> = None;
    for iter in 0..opts.max_iterations {
        sol.iterations = iter + 1;
        let view = match &lin {
            Linear::Dense(tri) => View::Dense(tri.r(), tri.qtb()),
            Linear::Arrow(a) => View::Arrow(a),
        };
        let norms_sq = view.column_norms_squared(p);
        let qtr_sq = view.qtb_norm_squared();
        let g = view.gradient(p);
        // Column scaling (More): never decreasing; |J e_c| = |R e_c|.
        for c in 0..p {
            let n = view.column_norm(c, &norms_sq);
            diag[c] = diag[c].max(if n > 0.0 { n } else { 1.0 });
        }
        // The Gauss-Newton step would lower the cost by |Q^T r|^2 / 2: where
        // that is below the tolerance, this is the last iteration: one
        // trial, kept if it lowers the cost, and no more trials (they would
        // only see rounding) nor a new factor.
        let last = 0.5 * qtr_sq <= opts.cost_tolerance * cost;
        let gmax = (0..p).map(|c| (g[c] / diag[c]).abs()).fold(0.0, f64::max);
        if gmax <= opts.gradient_tolerance * (2.0 * cost).sqrt().max(f64::MIN_POSITIVE) {
            sol.stop = Stop::GradientConverged;
            break;
        }
        let lam = lambda.get_or_insert_with(|| {
            let mut mx: f64 = 0.0;
            for c in 0..p {
                mx = mx.max(norms_sq[c] / (diag[c] * diag[c]));
            }
            INITIAL_DAMPING * mx.max(1e-12)
        });
        let mut accepted = false;
        let mut stop = None;
        for _trial in 0..if last { 1 } else { 60 } {
            let Some(y) = view.damped_step(diag.as_slice(), *lam) else {
                *lam *= 4.0;
                continue;
            };
            let dx: Vec<f64> = (0..p).map(|c| y[c] / diag[c]).collect();
            let x_new: Vec<f64> = x.iter().zip(&dx).map(|(a, d)| a + d).collect();
            problem.residuals(&x_new, &mut r_new);
            sol.evaluations += 1;
            let cost_new = robust_cost(problem, loss, &r_new, b);
            // Predicted decrease of the reweighted linear model.
            let predicted = view.predicted_decrease(&dx);
            let actual = cost - cost_new;
            let ratio = if predicted > 0.0 { actual / predicted } else { -1.0 };
            let ynorm = y.norm();
            let xnorm: f64 = (0..p).map(|c| (diag[c] * x[c]).powi(2)).sum::<f64>().sqrt();
            if cost_new.is_finite() && ratio > 1e-4 {
                x = x_new;
                let old = cost;
                cost = cost_new;
                *lam *= (1.0 - (2.0 * ratio - 1.0).powi(3)).max(1.0 / 3.0);
                accepted = true;
                if actual <= opts.cost_tolerance * old {
                    stop = Some(Stop::CostConverged);
                } else if ynorm <= opts.step_tolerance * (xnorm + opts.step_tolerance) {
                    stop = Some(Stop::StepConverged);
                }
                break;
            }
            if ynorm <= opts.step_tolerance * (xnorm + opts.step_tolerance) || predicted <= 0.0 {
                stop = Some(Stop::NoFurtherDecrease);
                break;
            }
            *lam *= 4.0;
        }
        if last {
            sol.stop = Stop::CostConverged;
            break;
        }
        // Relinearise at the new point, unless the solve has converged on a
        // step too small to change R (the uncertainties use R).
        if accepted && stop != Some(Stop::CostConverged) {
            let (l, c, w, _) = linearise(problem, &structure, &x, loss);
            lin = l;
            cost = c;
            sol.weights = w;
            sol.evaluations += 1;
        }
        if let Some(s) = stop {
            sol.stop = s;
            break;
        }
        if !accepted {
            sol.stop = Stop::NoFurtherDecrease;
            break;
        }
    }
    sol.factor = lin.into_factor();
    sol.x = x;
    sol.cost = cost;
    sol
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::BlockVisitor;

    /// Rosenbrock as residuals (10 (y - x^2), 1 - x).
    struct Rosen;
    impl Problem for Rosen {
        fn n_blocks(&self) -> usize {
            2
        }
        fn n_unknowns(&self) -> usize {
            2
        }
        fn block_rows(&self) -> usize {
            1
        }
        fn residuals(&self, x: &[f64], r: &mut [f64]) {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
        }
        fn linearize(&self, x: &[f64], _: std::ops::Range<usize>, visit: &mut BlockVisitor<'_>) {
            let mut r = [0.0; 2];
            self.residuals(x, &mut r);
            visit(0, &r[..1], &[-20.0 * x[0], 10.0]);
            visit(1, &r[1..], &[-1.0, 0.0]);
        }
    }

    #[test]
    fn solves_rosenbrock() {
        let s = levenberg_marquardt(&Rosen, &[-1.2, 1.0], Loss::Squared, &Options::default());
        assert!(s.stop.converged(), "{:?}", s.stop);
        assert!((s.x[0] - 1.0).abs() < 1e-8 && (s.x[1] - 1.0).abs() < 1e-8, "{:?}", s.x);
    }

    /// Line fit with one gross outlier: the robust fit ignores it.
    struct Line(Vec<(f64, f64)>);
    impl Problem for Line {
        fn n_blocks(&self) -> usize {
            self.0.len()
        }
        fn n_unknowns(&self) -> usize {
            2
        }
        fn block_rows(&self) -> usize {
            1
        }
        fn residuals(&self, x: &[f64], r: &mut [f64]) {
            for (i, (t, y)) in self.0.iter().enumerate() {
                r[i] = y - (x[0] + x[1] * t);
            }
        }
        fn linearize(&self, x: &[f64], blocks: std::ops::Range<usize>, visit: &mut BlockVisitor<'_>) {
            for (i, (t, y)) in self.0.iter().enumerate().skip(blocks.start).take(blocks.len()) {
                visit(i, &[y - (x[0] + x[1] * t)], &[-1.0, -t]);
            }
        }
    }

    /// A linear problem is solved in a step or two (the start's damping
    /// is small, not zero); at the solution the factor predicts no
    /// decrease, so the solver makes one last trial and stops, instead of
    /// damping trials that only see rounding. The data sit far from zero
    /// (1e6) so that the cost's rounding dwarfs what is left to gain.
    #[test]
    fn a_linear_problem_stops_after_one_step() {
        let pts: Vec<(f64, f64)> = (0..30)
            .map(|i| (i as f64 * 0.1, 1e6 + 0.3 * i as f64 + (i as f64).sin()))
            .collect();
        let s = levenberg_marquardt(&Line(pts), &[0.0, 0.0], Loss::Squared, &Options::default());
        assert_eq!(s.stop, Stop::CostConverged);
        assert!(s.iterations <= 4, "{} iterations", s.iterations);
        // Every iteration: one trial, and but for the last a factor at the
        // new point (the first factor counts one evaluation).
        assert_eq!(s.evaluations, 2 * s.iterations, "{} iterations", s.iterations);
    }

    #[test]
    fn robust_losses_reject_an_outlier_also_in_parallel() {
        // Enough blocks for the two-thread linearisation.
        let mut pts: Vec<(f64, f64)> = (0..600)
            .map(|i| (i as f64 * 0.01, 2.0 + 0.5 * i as f64 * 0.01))
            .collect();
        pts[300].1 += 50.0;
        let s = levenberg_marquardt(&Line(pts), &[0.0, 0.0], Loss::Huber(0.05), &Options::default());
        assert!((s.x[1] - 0.5).abs() < 1e-6 && s.weights[300] < 0.01 && s.weights.len() == 600);
    }

    #[test]
    fn robust_losses_reject_an_outlier() {
        let mut pts: Vec<(f64, f64)> = (0..20)
            .map(|i| (i as f64, 2.0 + 0.5 * i as f64 + 0.01 * ((i * 7 % 5) as f64 - 2.0)))
            .collect();
        pts[7].1 += 50.0;
        let plain = levenberg_marquardt(&Line(pts.clone()), &[0.0, 0.0], Loss::Squared, &Options::default());
        for loss in [Loss::Huber(0.05), Loss::Cauchy(0.05)] {
            let s = levenberg_marquardt(&Line(pts.clone()), &[0.0, 0.0], loss, &Options::default());
            assert!(s.stop.converged());
            assert!((s.x[1] - 0.5).abs() < 2e-3, "{loss:?}: {:?}", s.x);
            assert!(s.weights[7] < 0.01, "{loss:?} keeps the outlier: {}", s.weights[7]);
            assert!((plain.x[1] - 0.5).abs() > (s.x[1] - 0.5).abs());
        }
    }
}
