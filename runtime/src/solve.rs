//! Levenberg-Marquardt for nonlinear least squares, on nalgebra.
//!
//! The Jacobian is never stored: each observation's block of rows is folded
//! into the triangular factor R of the (robustly reweighted) Jacobian by
//! Householder updates as it is evaluated ([`Triangular`]), so memory is
//! O(p^2) and the work stays in cache. Every trial damping then solves the
//! small system `[R D^-1; sqrt(l) I]` by a second QR (More's scaled LM, as
//! in MINPACK), never the normal equations. Columns are scaled by their
//! norms (D), robust losses enter by iteratively reweighted least squares
//! over blocks of rows (one block per observation), and the reason for
//! stopping is reported. Where groups of unknowns are seen by their own
//! blocks alone (a ball's centre), [`Problem::structure`] says so and the
//! factor is built and used group by group ([`Arrow`]).

use nalgebra::{DMatrix, DVector};

mod arrow;
pub use arrow::{Arrow, Structure};

/// Receives `(block, residual rows, Jacobian rows row-major)`.
pub type BlockVisitor<'a> = dyn FnMut(usize, &[f64], &[f64]) + 'a;

/// A least-squares problem made of blocks of rows (one per observation).
pub trait Problem: Sync {
    /// Number of blocks.
    fn n_blocks(&self) -> usize;
    /// Rows per block.
    fn block_rows(&self) -> usize;
    /// Number of unknowns.
    fn n_unknowns(&self) -> usize;
    /// Number of residual rows.
    fn n_residuals(&self) -> usize {
        self.n_blocks() * self.block_rows()
    }
    /// All residuals at `x`, block after block.
    fn residuals(&self, x: &[f64], r: &mut [f64]);
    /// Residuals and Jacobian rows at `x` of the blocks in `blocks`:
    /// `visit(block, r_i, j_i)` with `j_i` row-major, `block_rows x
    /// n_unknowns`.
    fn linearize(&self, x: &[f64], blocks: std::ops::Range<usize>, visit: &mut BlockVisitor<'_>);
    /// The unknowns only some blocks see, where there are any: the solver
    /// then eliminates them group by group ([`Arrow`]). The rows
    /// `linearize` gives must be zero outside the block's group and the
    /// shared unknowns.
    fn structure(&self) -> Option<Structure> {
        None
    }
    /// Whether block `i` takes the robust loss: a measurement does, a
    /// prior's pseudo-observation does not (it is not data that can be an
    /// outlier).
    fn robust_block(&self, _i: usize) -> bool {
        true
    }
}

/// The loss and IRLS weight of block `i` of `problem` with squared norm `s`.
fn block_loss<P: Problem + ?Sized>(problem: &P, loss: Loss, i: usize, s: f64) -> (f64, f64) {
    if problem.robust_block(i) {
        (loss.rho(s), loss.weight(s))
    } else {
        (s, 1.0)
    }
}

/// The triangular factor R and `Q^T b` of a tall system `[A | b]`, built
/// row block by row block with Householder reflections: `R^T R = A^T A`
/// without forming `A^T A`. Rows are buffered column-major and folded in
/// batches, so that the inner loops run over contiguous memory.
#[derive(Clone, Debug)]
pub struct Triangular {
    p: usize,
    /// Row-major upper triangle.
    r: Vec<f64>,
    qtb: Vec<f64>,
    /// Squared norm of the part of b orthogonal to the columns of A.
    rest: f64,
    /// Pending rows, column-major with capacity `BATCH` rows per column.
    y: Vec<f64>,
    z: Vec<f64>,
    pending: usize,
}

/// Dot product with four independent partial sums, so that the compiler
/// can keep them in vector registers (a single running sum is a chain of
/// dependent additions it may not reorder).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Rows folded at once.
const BATCH: usize = 96;

/// Folds `k` buffered rows (`y` column-major with stride [`BATCH`], right
/// side `z`) into the row-major triangle `r` and `qtb` by Householder
/// reflections; returns the squared norm left in `z`. Compiled also for
/// AVX2 and chosen at run time: wider vectors, the same operations in the
/// same order (Rust does not contract `a * b + c` into a fused multiply-add),
/// so the same bits on every machine.
#[multiversion::multiversion(targets("x86_64+avx2+avx"))]
fn fold(p: usize, k: usize, r: &mut [f64], qtb: &mut [f64], y: &mut [f64], z: &mut [f64]) -> f64 {
    for c in 0..p {
        let (head, tail) = y.split_at_mut((c + 1) * BATCH);
        let v = &mut head[c * BATCH..c * BATCH + k];
        let sigma = dot(v, v);
        if sigma == 0.0 {
            continue;
        }
        // Reflection taking (r_cc, v) to (beta, 0) (LAPACK dlarfg).
        let alpha = r[c * p + c];
        let norm = (alpha * alpha + sigma).sqrt();
        let beta = if alpha >= 0.0 { -norm } else { norm };
        let tau = (beta - alpha) / beta;
        let inv = 1.0 / (alpha - beta);
        v.iter_mut().for_each(|x| *x *= inv);
        r[c * p + c] = beta;
        let rrow = &mut r[c * p + c + 1..(c + 1) * p];
        for (j, rj) in rrow.iter_mut().enumerate() {
            let yj = &mut tail[j * BATCH..j * BATCH + k];
            let w = tau * (*rj + dot(v, yj));
            *rj -= w;
            yj.iter_mut().zip(v.iter()).for_each(|(y, a)| *y -= w * a);
        }
        let w = tau * (qtb[c] + dot(v, z));
        qtb[c] -= w;
        z.iter_mut().zip(v.iter()).for_each(|(y, a)| *y -= w * a);
    }
    z.iter().map(|v| v * v).sum::<f64>()
}

impl Triangular {
    /// An empty factor for `p` unknowns.
    pub fn new(p: usize) -> Triangular {
        Triangular {
            p,
            r: vec![0.0; p * p],
            qtb: vec![0.0; p],
            rest: 0.0,
            y: vec![0.0; p * BATCH],
            z: vec![0.0; BATCH],
            pending: 0,
        }
    }

    /// Appends rows `a` (row-major, `k x p`) with right-hand side `b` (`k`),
    /// each scaled by `scale`.
    pub fn add(&mut self, a: &[f64], b: &[f64], scale: f64) {
        let p = self.p;
        for (i, &bi) in b.iter().enumerate() {
            if self.pending == BATCH {
                self.flush();
            }
            let row = &a[i * p..(i + 1) * p];
            let at = self.pending;
            for (c, v) in row.iter().enumerate() {
                self.y[c * BATCH + at] = v * scale;
            }
            self.z[at] = bi * scale;
            self.pending += 1;
        }
    }

    /// Folds the pending rows into R.
    fn flush(&mut self) {
        let (p, k) = (self.p, self.pending);
        if k == 0 {
            return;
        }
        self.rest += fold(p, k, &mut self.r, &mut self.qtb, &mut self.y, &mut self.z[..k]);
        self.pending = 0;
    }

    /// Folds another factor of the same unknowns in (its rows are
    /// equivalent to all the rows it was built from).
    pub fn merge(&mut self, other: &Triangular) {
        let mut o = other.clone();
        o.finish();
        self.add(&o.r, &o.qtb, 1.0);
        self.rest += o.rest;
    }

    /// Folds what is pending; R and `Q^T b` are then complete.
    pub fn finish(&mut self) {
        self.flush();
    }

    /// R as a matrix (after [`Triangular::finish`]).
    pub fn r(&self) -> DMatrix<f64> {
        debug_assert_eq!(self.pending, 0, "finish() before reading R");
        DMatrix::from_row_slice(self.p, self.p, &self.r)
    }

    /// `Q^T b` (after [`Triangular::finish`]).
    pub fn qtb(&self) -> DVector<f64> {
        DVector::from_column_slice(&self.qtb)
    }

    /// `|b|^2 - |Q^T b|^2`: the part of `|b|^2` no combination of columns
    /// can remove (after [`Triangular::finish`]).
    pub fn rest(&self) -> f64 {
        self.rest
    }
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
    /// The factor of the final weighted Jacobian.
    pub factor: Factor,
}

/// The factor R of a weighted Jacobian (`R^T R = J^T J`).
#[derive(Clone, Debug)]
pub enum Factor {
    /// Upper triangular, p x p.
    Dense(DMatrix<f64>),
    /// Block-angular, the groups' unknowns eliminated first.
    Arrow(Arrow),
}

impl Factor {
    /// The covariance `s^2 (R^T R)^-1` over the unknowns `index`; `None`
    /// where R is singular.
    pub fn covariance(&self, variance_factor: f64, index: &[usize]) -> Option<Covariance> {
        match self {
            Factor::Dense(r) => Covariance::from_factor(r, variance_factor, index),
            Factor::Arrow(a) => a.covariance(variance_factor, index),
        }
    }
}

/// A linearisation during the solve: the dense triangle, or the arrow.
enum Linear {
    Dense(Triangular),
    Arrow(Arrow),
}

impl Linear {
    fn factor(&self) -> Factor {
        match self {
            Linear::Dense(t) => Factor::Dense(t.r()),
            Linear::Arrow(a) => Factor::Arrow(a.clone()),
        }
    }

    fn into_factor(self) -> Factor {
        match self {
            Linear::Dense(t) => Factor::Dense(t.r()),
            Linear::Arrow(a) => Factor::Arrow(a),
        }
    }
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

/// The reweighted factor at `x`, arrow-shaped where the problem has a
/// structure.
fn linearise<P: Problem>(
    problem: &P,
    structure: &Option<std::sync::Arc<Structure>>,
    x: &[f64],
    loss: Loss,
) -> (Linear, f64, Vec<f64>, bool) {
    match structure {
        Some(st) => {
            let (a, c, w, f) = Arrow::factor(problem, st, x, loss);
            (Linear::Arrow(a), c, w, f)
        }
        None => {
            let (t, c, w, f) = factor(problem, x, loss);
            (Linear::Dense(t), c, w, f)
        }
    }
}

fn robust_cost<P: Problem>(problem: &P, loss: Loss, r: &[f64], b: usize) -> f64 {
    r.chunks(b)
        .enumerate()
        .map(|(i, blk)| 0.5 * block_loss(problem, loss, i, blk.iter().map(|v| v * v).sum()).0)
        .sum()
}

/// Initial damping relative to the largest scaled curvature: small, since
/// calibration starts near the solution (registered frames, nominal
/// geometry), where Gauss-Newton steps are good; failed steps raise it.
pub const INITIAL_DAMPING: f64 = 1e-7;

/// Blocks from which the linearisation is split over two threads. The
/// split is always in two halves, whatever the machine, so that results do
/// not depend on the number of cores.
pub const PARALLEL_BLOCKS: usize = 256;

/// The reweighted triangular factor of blocks `range` at `x`.
fn factor_range<P: Problem>(
    problem: &P,
    x: &[f64],
    loss: Loss,
    range: std::ops::Range<usize>,
) -> (Triangular, f64, Vec<f64>, bool) {
    let mut t = Triangular::new(problem.n_unknowns());
    let mut cost = 0.0;
    let start = range.start;
    let mut weights = vec![1.0; range.len()];
    let mut finite = true;
    problem.linearize(x, range, &mut |i, r, j| {
        let s: f64 = r.iter().map(|v| v * v).sum();
        let (rho, w) = block_loss(problem, loss, i, s);
        cost += 0.5 * rho;
        weights[i - start] = w;
        finite &= s.is_finite() && j.iter().all(|v| v.is_finite());
        t.add(j, r, w.sqrt());
    });
    t.finish();
    (t, cost, weights, finite)
}

/// The reweighted triangular factor at `x`: R, `Q^T r`, the robust cost and
/// the IRLS weight of every block.
pub fn factor<P: Problem>(problem: &P, x: &[f64], loss: Loss) -> (Triangular, f64, Vec<f64>, bool) {
    let n = problem.n_blocks();
    if n < PARALLEL_BLOCKS {
        return factor_range(problem, x, loss, 0..n);
    }
    let half = n / 2;
    let (a, b) = std::thread::scope(|s| {
        let h = s.spawn(|| factor_range(problem, x, loss, half..n));
        let a = factor_range(problem, x, loss, 0..half);
        (a, h.join().expect("the linearisation thread does not panic"))
    });
    let (mut t, cost, mut weights, finite) = a;
    t.merge(&b.0);
    t.finish();
    weights.extend(b.2);
    (t, cost + b.1, weights, finite && b.3)
}

/// The covariance `s^2 (R^T R)^-1` of the estimated unknowns, from the
/// final factor R and the a posteriori variance factor `s^2`.
#[derive(Clone, Debug, PartialEq)]
pub struct Covariance {
    /// The entries of the full vector it covers, in its row order.
    pub index: Vec<usize>,
    /// The matrix.
    pub matrix: DMatrix<f64>,
}

impl Covariance {
    /// From the factor over the unknowns `index`; `None` where R is singular.
    pub fn from_factor(r: &DMatrix<f64>, variance_factor: f64, index: &[usize]) -> Option<Covariance> {
        let rinv = r.clone().try_inverse()?;
        Some(Covariance {
            index: index.to_vec(),
            matrix: &rinv * rinv.transpose() * variance_factor,
        })
    }

    /// The marginal covariance of the covered entries `keep` accepts (a
    /// principal submatrix); `None` when it accepts none.
    pub fn restricted(&self, keep: impl Fn(usize) -> bool) -> Option<Covariance> {
        let rows: Vec<usize> = (0..self.index.len()).filter(|&a| keep(self.index[a])).collect();
        (!rows.is_empty()).then(|| Covariance {
            index: rows.iter().map(|&a| self.index[a]).collect(),
            matrix: DMatrix::from_fn(rows.len(), rows.len(), |i, j| self.matrix[(rows[i], rows[j])]),
        })
    }

    /// Standard deviations over a full vector of `n` (`None` where not covered).
    pub fn std(&self, n: usize) -> Vec<Option<f64>> {
        let mut std = vec![None; n];
        for (a, &k) in self.index.iter().enumerate() {
            std[k] = Some(self.matrix[(a, a)].max(0.0).sqrt());
        }
        std
    }

    /// Correlation of rows `a` and `b`.
    pub fn correlation(&self, a: usize, b: usize) -> f64 {
        self.matrix[(a, b)] / (self.matrix[(a, a)] * self.matrix[(b, b)]).sqrt()
    }

    /// `d^T C^-1 d` of a full-length difference `delta` (its covered
    /// entries): chi-square with as many degrees of freedom as unknowns when
    /// the covariance is right. `None` where C is not positive definite.
    pub fn mahalanobis_sq(&self, delta: &[f64]) -> Option<f64> {
        let d = DVector::from_iterator(self.index.len(), self.index.iter().map(|&k| delta[k]));
        let c = self.matrix.clone().cholesky()?;
        Some(d.dot(&c.solve(&d)))
    }
}

/// Standard deviations over a full vector of `n` from a covariance, all
/// `None` without one.
pub fn standard_deviations(covariance: Option<&Covariance>, n: usize) -> Vec<Option<f64>> {
    covariance.map_or_else(|| vec![None; n], |c| c.std(n))
}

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
    fn triangular_updates_match_a_full_qr() {
        let a = DMatrix::from_fn(40, 5, |r, c| {
            ((r * 7 + c * 3) as f64 * 0.37).sin() + if r == c { 2.0 } else { 0.0 }
        });
        let b = DVector::from_fn(40, |r, _| (r as f64 * 0.9).cos());
        let mut t = Triangular::new(5);
        for blk in 0..8 {
            let rows: Vec<f64> = (0..5)
                .flat_map(|r| (0..5).map(move |c| (r, c)))
                .map(|(r, c)| a[(blk * 5 + r, c)])
                .collect();
            let rhs: Vec<f64> = (0..5).map(|r| b[blk * 5 + r]).collect();
            t.add(&rows, &rhs, 1.0);
        }
        t.finish();
        let r = t.r();
        // Same normal matrix and same least-squares solution as a full QR.
        assert!((r.transpose() * &r - a.transpose() * &a).abs().max() < 1e-10);
        let x = r.solve_upper_triangular(&t.qtb()).unwrap();
        let qr = a.clone().qr();
        let mut qb = b.clone();
        qr.q_tr_mul(&mut qb);
        let qf = qb.rows(0, 5).into_owned();
        let xf = qr.r().solve_upper_triangular(&qf).unwrap();
        assert!((x - xf).abs().max() < 1e-10);
        // Two halves merged give the same factor.
        let mut h1 = Triangular::new(5);
        let mut h2 = Triangular::new(5);
        for r in 0..40 {
            let row: Vec<f64> = (0..5).map(|c| a[(r, c)]).collect();
            if r < 17 {
                h1.add(&row, &[b[r]], 1.0)
            } else {
                h2.add(&row, &[b[r]], 1.0)
            }
        }
        h1.merge(&h2);
        h1.finish();
        let rm = h1.r();
        assert!((rm.transpose() * &rm - a.transpose() * &a).abs().max() < 1e-10);
        assert!((h1.rest() - t.rest()).abs() < 1e-10);
        assert!((t.rest() - (b.norm_squared() - qf.norm_squared())).abs() < 1e-10);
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
