//! Levenberg-Marquardt for nonlinear least squares, on nalgebra.
//!
//! Each iteration factors the (robustly reweighted) Jacobian once, J = Q R;
//! every trial damping then solves the small system `[R D^-1; sqrt(l) I]`
//! by a second QR (Moré's scaled LM, as in MINPACK), never the normal
//! equations. Columns are scaled by their norms (D), robust losses enter by
//! iteratively reweighted least squares over blocks of rows (one block per
//! observation), and the reason for stopping is reported.

use nalgebra::{DMatrix, DVector};

/// A least-squares problem: residuals r(x) and their Jacobian dr/dx.
pub trait Problem {
    /// Number of residual rows.
    fn n_residuals(&self) -> usize;
    /// Number of unknowns.
    fn n_unknowns(&self) -> usize;
    /// Rows per observation (robust weights act on whole blocks).
    fn block_rows(&self) -> usize;
    /// Residuals at `x`.
    fn residuals(&self, x: &[f64], r: &mut DVector<f64>);
    /// Residuals and Jacobian at `x`.
    fn jacobian(&self, x: &[f64], r: &mut DVector<f64>, j: &mut DMatrix<f64>);
}

/// Robust loss on the squared norm `s` of a whitened block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Loss {
    /// Plain least squares.
    Squared,
    /// Huber with threshold `k` on the block norm.
    Huber(f64),
    /// Cauchy with scale `k` on the block norm.
    Cauchy(f64),
}

impl Loss {
    /// rho(s).
    pub fn rho(&self, s: f64) -> f64 {
        match *self {
            Loss::Squared => s,
            Loss::Huber(k) => {
                if s <= k * k {
                    s
                } else {
                    2.0 * k * s.sqrt() - k * k
                }
            }
            Loss::Cauchy(k) => k * k * (s / (k * k)).ln_1p(),
        }
    }

    /// rho'(s): the IRLS weight of a block.
    pub fn weight(&self, s: f64) -> f64 {
        match *self {
            Loss::Squared => 1.0,
            Loss::Huber(k) => {
                if s <= k * k {
                    1.0
                } else {
                    k / s.sqrt()
                }
            }
            Loss::Cauchy(k) => 1.0 / (1.0 + s / (k * k)),
        }
    }

    /// The block-norm threshold beyond which an observation is an outlier.
    pub fn threshold(&self) -> Option<f64> {
        match *self {
            Loss::Squared => None,
            Loss::Huber(k) | Loss::Cauchy(k) => Some(k),
        }
    }
}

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
    /// Upper-triangular R of the final weighted Jacobian (p x p).
    pub r: DMatrix<f64>,
}

fn block_weights(loss: Loss, r: &DVector<f64>, b: usize) -> (Vec<f64>, f64) {
    let mut w = Vec::with_capacity(r.len() / b);
    let mut cost = 0.0;
    for blk in r.as_slice().chunks(b) {
        let s: f64 = blk.iter().map(|v| v * v).sum();
        cost += 0.5 * loss.rho(s);
        w.push(loss.weight(s));
    }
    (w, cost)
}

fn robust_cost(loss: Loss, r: &DVector<f64>, b: usize) -> f64 {
    r.as_slice()
        .chunks(b)
        .map(|blk| 0.5 * loss.rho(blk.iter().map(|v| v * v).sum()))
        .sum()
}

/// The R factor of a tall matrix and `Q^T b` (first p entries).
pub fn qr_r_qtb(a: DMatrix<f64>, b: &DVector<f64>) -> (DMatrix<f64>, DVector<f64>) {
    let p = a.ncols();
    let qr = a.qr();
    let mut qtb = b.clone();
    qr.q_tr_mul(&mut qtb);
    let r = qr.r();
    (r, qtb.rows(0, p).into_owned())
}

/// Minimises `1/2 sum rho(|r_i(x)|^2)` from `x0`.
pub fn levenberg_marquardt<P: Problem>(problem: &P, x0: &[f64], loss: Loss, opts: &Options) -> Solution {
    let m = problem.n_residuals();
    let p = problem.n_unknowns();
    let b = problem.block_rows().max(1);
    let mut x = x0.to_vec();
    let mut r = DVector::zeros(m);
    let mut j = DMatrix::zeros(m, p);
    let mut r_new = DVector::zeros(m);
    problem.jacobian(&x, &mut r, &mut j);
    let initial_cost = robust_cost(loss, &r, b);
    let mut sol = Solution {
        x: x.clone(),
        cost: initial_cost,
        initial_cost,
        iterations: 0,
        evaluations: 1,
        stop: Stop::MaxIterations,
        weights: vec![1.0; m / b],
        r: DMatrix::zeros(p, p),
    };
    if !initial_cost.is_finite() || j.iter().any(|v| !v.is_finite()) {
        sol.stop = Stop::NonFinite;
        return sol;
    }
    let mut cost = initial_cost;
    let mut diag = DVector::<f64>::zeros(p);
    let mut lambda: Option<f64> = None;
    for iter in 0..opts.max_iterations {
        sol.iterations = iter + 1;
        // IRLS: weights from the current residuals, applied to whole blocks.
        let (w, _) = block_weights(loss, &r, b);
        let mut jw = j.clone();
        let mut rw = r.clone();
        if loss != Loss::Squared {
            for (blk, wi) in w.iter().enumerate() {
                let s = wi.sqrt();
                for row in blk * b..(blk + 1) * b {
                    rw[row] *= s;
                    jw.row_mut(row).scale_mut(s);
                }
            }
        }
        sol.weights = w;
        // Column scaling (Moré): never decreasing, zero columns left at one.
        for c in 0..p {
            let n = jw.column(c).norm();
            diag[c] = diag[c].max(if n > 0.0 { n } else { 1.0 });
        }
        let g = jw.tr_mul(&rw);
        let (rmat, qtr) = qr_r_qtb(jw, &rw);
        sol.r = rmat.clone();
        let gmax = (0..p).map(|c| (g[c] / diag[c]).abs()).fold(0.0, f64::max);
        if gmax <= opts.gradient_tolerance * (2.0 * cost).sqrt().max(f64::MIN_POSITIVE) {
            sol.stop = Stop::GradientConverged;
            break;
        }
        // Initial damping relative to the scaled curvature.
        let lam = lambda.get_or_insert_with(|| {
            let mut mx: f64 = 0.0;
            for c in 0..p {
                mx = mx.max(rmat.column(c).norm_squared() / (diag[c] * diag[c]));
            }
            1e-3 * mx.max(1e-12)
        });
        let mut accepted = false;
        let mut stop = None;
        for _trial in 0..60 {
            // min |[R D^-1; sqrt(l) I] y + [Q^T r; 0]|, dx = D^-1 y.
            let mut a = DMatrix::zeros(2 * p, p);
            for c in 0..p {
                for rr in 0..=c.min(p - 1) {
                    a[(rr, c)] = rmat[(rr, c)] / diag[c];
                }
                a[(p + c, c)] = lam.sqrt();
            }
            let mut rhs = DVector::zeros(2 * p);
            rhs.rows_mut(0, p).copy_from(&(-&qtr));
            let (r2, qtb2) = qr_r_qtb(a, &rhs);
            let Some(y) = r2.solve_upper_triangular(&qtb2) else {
                *lam *= 4.0;
                continue;
            };
            let dx: Vec<f64> = (0..p).map(|c| y[c] / diag[c]).collect();
            let x_new: Vec<f64> = x.iter().zip(&dx).map(|(a, d)| a + d).collect();
            problem.residuals(&x_new, &mut r_new);
            sol.evaluations += 1;
            let cost_new = robust_cost(loss, &r_new, b);
            // Predicted decrease of the weighted linear model.
            let jdx = &rmat * DVector::from_column_slice(&dx);
            let lin = (&qtr + &jdx).norm_squared();
            let predicted = 0.5 * (qtr.norm_squared() - lin);
            let actual = cost - cost_new;
            let ratio = if predicted > 0.0 { actual / predicted } else { -1.0 };
            let ynorm = y.norm();
            let xnorm: f64 = (0..p).map(|c| (diag[c] * x[c]).powi(2)).sum::<f64>().sqrt();
            if cost_new.is_finite() && ratio > 1e-4 {
                x = x_new;
                std::mem::swap(&mut r, &mut r_new);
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
        if let Some(s) = stop {
            sol.stop = s;
            if accepted {
                problem.jacobian(&x, &mut r, &mut j);
                sol.evaluations += 1;
                refresh_r(&mut sol, loss, &r, &j, b);
            }
            break;
        }
        if !accepted {
            sol.stop = Stop::NoFurtherDecrease;
            break;
        }
        problem.jacobian(&x, &mut r, &mut j);
        sol.evaluations += 1;
        if sol.iterations == opts.max_iterations {
            refresh_r(&mut sol, loss, &r, &j, b);
        }
    }
    sol.x = x;
    sol.cost = cost;
    sol
}

/// The weights and R at the final point (for uncertainties).
fn refresh_r(sol: &mut Solution, loss: Loss, r: &DVector<f64>, j: &DMatrix<f64>, b: usize) {
    let (w, _) = block_weights(loss, r, b);
    let mut jw = j.clone();
    if loss != Loss::Squared {
        for (blk, wi) in w.iter().enumerate() {
            let s = wi.sqrt();
            for row in blk * b..(blk + 1) * b {
                jw.row_mut(row).scale_mut(s);
            }
        }
    }
    sol.r = jw.qr().r();
    sol.weights = w;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as residuals (10 (y - x^2), 1 - x).
    struct Rosen;
    impl Problem for Rosen {
        fn n_residuals(&self) -> usize {
            2
        }
        fn n_unknowns(&self) -> usize {
            2
        }
        fn block_rows(&self) -> usize {
            1
        }
        fn residuals(&self, x: &[f64], r: &mut DVector<f64>) {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
        }
        fn jacobian(&self, x: &[f64], r: &mut DVector<f64>, j: &mut DMatrix<f64>) {
            self.residuals(x, r);
            j[(0, 0)] = -20.0 * x[0];
            j[(0, 1)] = 10.0;
            j[(1, 0)] = -1.0;
            j[(1, 1)] = 0.0;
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
        fn n_residuals(&self) -> usize {
            self.0.len()
        }
        fn n_unknowns(&self) -> usize {
            2
        }
        fn block_rows(&self) -> usize {
            1
        }
        fn residuals(&self, x: &[f64], r: &mut DVector<f64>) {
            for (i, (t, y)) in self.0.iter().enumerate() {
                r[i] = y - (x[0] + x[1] * t);
            }
        }
        fn jacobian(&self, x: &[f64], r: &mut DVector<f64>, j: &mut DMatrix<f64>) {
            self.residuals(x, r);
            for (i, (t, _)) in self.0.iter().enumerate() {
                j[(i, 0)] = -1.0;
                j[(i, 1)] = -t;
            }
        }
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
