//! A regressor linearised once: its position rows and its orientation rows
//! (the first three and the last three of each block) each reduced to a
//! triangular factor, so that any weighting of the two costs a small QR. It serves the identifiability
//! analysis, the weights settled before the first fit, that fit's first
//! factor and the accuracy expected of a planned experiment.

use nalgebra::DMatrix;

use crate::calibrate::Sigmas;
use crate::calibrate::uncertainty::{Prediction, predict};
use crate::robot::Robot;
use crate::solve::{self, Problem};

/// The regressor's position rows and orientation rows, each reduced to its
/// triangular factor once, so that any weighting of the two is a cheap QR of
/// two stacked triangles.
pub struct RegressorParts {
    pos: DMatrix<f64>,
    rot: Option<DMatrix<f64>>,
    /// `Q^T r` and the rest of `|r|^2` of the position and orientation rows
    /// (unit weights), for the first factor of the fit at the same point.
    rhs: [(Vec<f64>, f64); 2],
    xi: Vec<f64>,
}

impl RegressorParts {
    /// Linearises `problem` (over all of `xi`, unit weights; blocks of three
    /// position rows and, with `orientation`, three orientation rows) once
    /// at `xi`, over two threads for large data sets (as the solver does).
    pub fn of<P: Problem>(problem: &P, xi: &[f64], orientation: bool) -> RegressorParts {
        let p = xi.len();
        let x0 = xi.to_vec();
        let part = |range: std::ops::Range<usize>| {
            let mut tp = solve::Triangular::new(p);
            let mut to = solve::Triangular::new(p);
            problem.linearize(&x0, range, &mut |_, r, j| {
                tp.add(&j[..3 * p], &r[..3], 1.0);
                if orientation {
                    to.add(&j[3 * p..], &r[3..], 1.0);
                }
            });
            (tp, to)
        };
        let n = problem.n_blocks();
        let (mut tp, mut to) = if n < solve::PARALLEL_BLOCKS {
            part(0..n)
        } else {
            let ((mut ap, mut ao), (bp, bo)) = std::thread::scope(|s| {
                let h = s.spawn(|| part(n / 2..n));
                let a = part(0..n / 2);
                (a, h.join().expect("the linearisation thread does not panic"))
            });
            ap.merge(&bp);
            ao.merge(&bo);
            (ap, ao)
        };
        tp.finish();
        to.finish();
        RegressorParts {
            pos: tp.r(),
            rot: orientation.then(|| to.r()),
            rhs: [
                (tp.qtb().as_slice().to_vec(), tp.rest()),
                (to.qtb().as_slice().to_vec(), to.rest()),
            ],
            xi: xi.to_vec(),
        }
    }

    /// The factor and cost of the fit over the parameters `active` at the
    /// point the parts were linearised at, whitened by `sigmas`: the first
    /// factor of that fit without linearising again (the column subset of a
    /// factor of `[J | r]` is a factor of `[J_active | r]`).
    pub fn first_factor(&self, active: &[usize], sigmas: Sigmas) -> (solve::Triangular, f64) {
        let p = self.pos.ncols();
        let mut t = solve::Triangular::new(active.len());
        let mut rest = 0.0;
        let parts = [(Some(&self.pos), sigmas.pos), (self.rot.as_ref(), sigmas.rot)];
        for ((m, sigma), (qtb, r)) in parts.into_iter().zip(&self.rhs) {
            let Some(m) = m else { continue };
            let rows: Vec<f64> = (0..p)
                .flat_map(|row| active.iter().map(move |&c| (row, c)))
                .map(|(row, c)| m[(row, c)])
                .collect();
            t.add(&rows, qtb, 1.0 / sigma);
            rest += r / (sigma * sigma);
        }
        t.finish();
        let cost = 0.5 * (t.qtb().norm_squared() + t.rest() + rest);
        (t, cost)
    }

    /// The position uncertainty a classical calibration on these
    /// configurations (`configs`, those the parts were built from) would
    /// leave for measurement noise `noise` (SI), before any measuring: the
    /// covariance of the identifiable parameters `kept` of the regressor
    /// whitened by that noise, propagated to the tool position. For planning
    /// an experiment (how many poses, which instrument); `None` where the
    /// kept columns are singular.
    pub fn expected_accuracy<R: Robot>(
        &self,
        robot: &R,
        configs: &[Vec<f64>],
        kept: &[usize],
        noise: Sigmas,
    ) -> Option<Prediction> {
        let w = self.weighted(noise);
        let wk = DMatrix::from_fn(w.nrows(), kept.len(), |r, c| w[(r, kept[c])]);
        let cov = solve::Covariance::from_factor(&wk.qr().r(), 1.0, kept)?;
        Some(predict(robot, &self.xi, &cov, configs))
    }

    /// The parameter vector the parts were linearised at.
    pub fn xi(&self) -> &[f64] {
        &self.xi
    }

    /// The factor of the regressor whitened by `sigmas`.
    pub fn weighted(&self, sigmas: Sigmas) -> DMatrix<f64> {
        let p = self.pos.ncols();
        let mut t = solve::Triangular::new(p);
        let rows = |m: &DMatrix<f64>| -> Vec<f64> {
            (0..p)
                .flat_map(|r| (0..p).map(move |c| (r, c)))
                .map(|(r, c)| m[(r, c)])
                .collect()
        };
        t.add(&rows(&self.pos), &vec![0.0; p], 1.0 / sigmas.pos);
        if let Some(rot) = &self.rot {
            t.add(&rows(rot), &vec![0.0; p], 1.0 / sigmas.rot);
        }
        t.finish();
        t.r()
    }
}
