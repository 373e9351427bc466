//! Robust losses on a whitened block's squared norm, and the cost and IRLS
//! weight they give a block (a prior's pseudo-observation is never
//! down-weighted).
use super::Problem;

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

/// The loss and IRLS weight of block `i` of `problem` with squared norm `s`.
pub(super) fn block_loss<P: Problem + ?Sized>(problem: &P, loss: Loss, i: usize, s: f64) -> (f64, f64) {
    if problem.robust_block(i) {
        (loss.rho(s), loss.weight(s))
    } else {
        (s, 1.0)
    }
}

/// The robust cost `1/2 sum rho(s_i)` of residuals `r` in blocks of `b` rows.
pub(super) fn robust_cost<P: Problem>(problem: &P, loss: Loss, r: &[f64], b: usize) -> f64 {
    r.chunks(b)
        .enumerate()
        .map(|(i, blk)| 0.5 * block_loss(problem, loss, i, blk.iter().map(|v| v * v).sum()).0)
        .sum()
}
