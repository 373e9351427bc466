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

mod arrow;
mod covariance;
mod factor;
mod lm;
mod loss;
mod triangular;
pub use arrow::{Arrow, Structure};
pub use covariance::{Covariance, standard_deviations};
pub use factor::{Factor, PARALLEL_BLOCKS, factor};
pub use lm::{INITIAL_DAMPING, Options, Solution, Stop, levenberg_marquardt, levenberg_marquardt_from};
pub use loss::Loss;
pub use triangular::Triangular;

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
