//! The reweighted factor of a problem's Jacobian at a point: dense (a
//! [`Triangular`] folded block by block, split over two threads for large
//! problems) or block-angular ([`Arrow`]) where the problem has a structure.
use nalgebra::DMatrix;

use super::loss::block_loss;
use super::{Arrow, Covariance, Loss, Problem, Structure, Triangular};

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
pub(super) enum Linear {
    Dense(Triangular),
    Arrow(Arrow),
}

impl Linear {
    pub(super) fn factor(&self) -> Factor {
        match self {
            Linear::Dense(t) => Factor::Dense(t.r()),
            Linear::Arrow(a) => Factor::Arrow(a.clone()),
        }
    }

    pub(super) fn into_factor(self) -> Factor {
        match self {
            Linear::Dense(t) => Factor::Dense(t.r()),
            Linear::Arrow(a) => Factor::Arrow(a),
        }
    }
}

/// The reweighted factor at `x`, arrow-shaped where the problem has a
/// structure.
pub(super) fn linearise<P: Problem>(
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
