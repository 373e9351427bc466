//! The triangular factor of a tall system, folded row block by row block
//! by Householder reflections: how the solver holds a Jacobian without
//! storing it.
use nalgebra::{DMatrix, DVector};

/// The triangular factor R and `Q^T b` of a tall system `[A | b]`, built
/// row block by row block with Householder reflections: `R^T R = A^T A`
/// without forming `A^T A`. Rows are buffered column-major and folded in
/// batches, so that the inner loops run over contiguous memory.
#[derive(Clone, Debug)]
pub struct Triangular {
    pub(super) p: usize,
    /// Row-major upper triangle.
    pub(super) r: Vec<f64>,
    pub(super) qtb: Vec<f64>,
    /// Squared norm of the part of b orthogonal to the columns of A.
    pub(super) rest: f64,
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
