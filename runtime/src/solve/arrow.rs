//! The factor of a problem whose unknowns split into shared ones (the
//! robot's parameters) and groups of local ones that only the group's own
//! blocks see (a ball's centre, a plane): the Jacobian is block-angular
//! ("arrow" shaped once ordered locals first).
//!
//! Each group's rows are folded on their own into a small triangle over
//! `[its locals | shared]`; the part of that triangle below the locals is
//! the group's contribution to the Schur complement of the shared
//! unknowns, folded into one shared triangle. The result is the QR factor
//! of the whole Jacobian with its columns permuted, `R = [[R_kk, R_ks], [0,
//! T]]`: every operation on it (the damped steps, the covariance, the
//! identifiability of the shared unknowns) works group by group, so that
//! the cost grows linearly with the number of groups instead of with the
//! cube of the number of unknowns (`docs/methods.md`, "Grouped unknowns").

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use super::{Covariance, Loss, PARALLEL_BLOCKS, Problem, Triangular};

/// Which unknowns each block sees.
#[derive(Clone, Debug, PartialEq)]
pub struct Structure {
    /// Unknowns (indices into x) any block may see.
    pub shared: Vec<usize>,
    /// Each group's own unknowns (indices into x): seen by the group's
    /// blocks alone.
    pub groups: Vec<Vec<usize>>,
    /// The group of each block; `None` for a block that sees shared
    /// unknowns only.
    pub block_group: Vec<Option<usize>>,
}

impl Structure {
    /// The blocks of each group, in block order, and the blocks of none.
    fn blocks_by_group(&self) -> (Vec<Vec<usize>>, Vec<usize>) {
        let mut by = vec![Vec::new(); self.groups.len()];
        let mut none = Vec::new();
        for (b, g) in self.block_group.iter().enumerate() {
            match g {
                Some(g) => by[*g].push(b),
                None => none.push(b),
            }
        }
        (by, none)
    }
}

/// One group's rows of R: `R_kk` (upper triangular), `R_ks` and `Q^T b`.
#[derive(Clone, Debug)]
struct Local {
    /// `m x m`, row-major.
    r: Vec<f64>,
    /// `m x s`, row-major.
    rs: Vec<f64>,
    q: Vec<f64>,
}

/// The block-angular QR factor of a structured problem (see the module
/// documentation).
#[derive(Clone, Debug)]
pub struct Arrow {
    structure: Arc<Structure>,
    locals: Vec<Local>,
    /// The shared triangle T (`s x s`, row-major) and its `Q^T b`.
    t: Vec<f64>,
    qs: Vec<f64>,
    rest: f64,
}

/// A block's rows, compacted to the columns it can see.
struct Rows {
    block: usize,
    a: Vec<f64>,
    b: Vec<f64>,
}

/// Folds one group's compacted rows (`[locals | shared]`, `m + s` wide)
/// into its [`Local`], and its reduced rows into `shared`; returns the
/// squared residual norm no column removes.
fn reduce(m: usize, s: usize, rows: &[&Rows], shared: &mut Triangular) -> (Local, f64) {
    let w = m + s;
    let mut t = Triangular::new(w);
    let mut n = 0;
    for r in rows {
        t.add(&r.a, &r.b, 1.0);
        n += r.b.len();
    }
    t.finish();
    let local = Local {
        r: (0..m).flat_map(|i| t.r[i * w..i * w + m].to_vec()).collect(),
        rs: (0..m).flat_map(|i| t.r[i * w + m..(i + 1) * w].to_vec()).collect(),
        q: t.qtb[..m].to_vec(),
    };
    // Rows past the locals' are the Schur complement's: at most n - m of
    // them are not zero.
    let reduced = m..(m + s.min(n.saturating_sub(m)));
    let a: Vec<f64> = reduced
        .clone()
        .flat_map(|i| t.r[i * w + m..(i + 1) * w].to_vec())
        .collect();
    shared.add(&a, &t.qtb[reduced], 1.0);
    (local, t.rest)
}

impl Arrow {
    /// The reweighted factor at `x` (as [`super::factor`]): the blocks are
    /// linearised in two halves from [`PARALLEL_BLOCKS`] on, and the groups
    /// reduced in two halves, whatever the number of cores.
    pub fn factor<P: Problem>(
        problem: &P,
        structure: &Arc<Structure>,
        x: &[f64],
        loss: Loss,
    ) -> (Arrow, f64, Vec<f64>, bool) {
        let st = structure.as_ref();
        let n = problem.n_blocks();
        let s = st.shared.len();
        let linearize = |range: std::ops::Range<usize>| {
            let start = range.start;
            let mut rows = Vec::with_capacity(range.len());
            let mut weights = vec![1.0; range.len()];
            let (mut cost, mut finite) = (0.0, true);
            problem.linearize(x, range, &mut |i, r, j| {
                let ss: f64 = r.iter().map(|v| v * v).sum();
                let (rho, w) = super::loss::block_loss(problem, loss, i, ss);
                cost += 0.5 * rho;
                weights[i - start] = w;
                finite &= ss.is_finite() && j.iter().all(|v| v.is_finite());
                let scale = w.sqrt();
                let width = j.len() / r.len().max(1);
                let local: &[usize] = st.block_group[i].map_or(&[], |g| &st.groups[g]);
                let mut a = Vec::with_capacity(r.len() * (local.len() + s));
                for row in j.chunks(width) {
                    a.extend(local.iter().chain(&st.shared).map(|&c| row[c] * scale));
                }
                rows.push(Rows {
                    block: i,
                    a,
                    b: r.iter().map(|v| v * scale).collect(),
                });
            });
            (rows, weights, cost, finite)
        };
        let (rows, weights, cost, finite) = if n < PARALLEL_BLOCKS {
            linearize(0..n)
        } else {
            let half = n / 2;
            let (a, b) = std::thread::scope(|sc| {
                let h = sc.spawn(|| linearize(half..n));
                (
                    linearize(0..half),
                    h.join().expect("the linearisation thread does not panic"),
                )
            });
            let (mut rows, mut weights) = (a.0, a.1);
            rows.extend(b.0);
            weights.extend(b.1);
            (rows, weights, a.2 + b.2, a.3 && b.3)
        };
        let (by_group, none) = st.blocks_by_group();
        let reduce_groups = |groups: std::ops::Range<usize>, with_shared_blocks: bool| {
            let mut shared = Triangular::new(s);
            let mut rest = 0.0;
            let mut locals = Vec::with_capacity(groups.len());
            for g in groups {
                let own: Vec<&Rows> = by_group[g].iter().map(|&b| &rows[b]).collect();
                let (local, r) = reduce(st.groups[g].len(), s, &own, &mut shared);
                locals.push(local);
                rest += r;
            }
            if with_shared_blocks {
                for &b in &none {
                    shared.add(&rows[b].a, &rows[b].b, 1.0);
                }
            }
            shared.finish();
            (locals, shared, rest)
        };
        debug_assert!(rows.iter().enumerate().all(|(i, r)| r.block == i));
        let k = st.groups.len();
        let (locals, shared, rest) = if n < PARALLEL_BLOCKS {
            reduce_groups(0..k, true)
        } else {
            let half = k / 2;
            let (a, b) = std::thread::scope(|sc| {
                let h = sc.spawn(|| reduce_groups(half..k, false));
                (
                    reduce_groups(0..half, true),
                    h.join().expect("the reduction thread does not panic"),
                )
            });
            let (mut locals, mut shared, rest) = a;
            shared.merge(&b.1);
            shared.finish();
            locals.extend(b.0);
            (locals, shared, rest + b.2)
        };
        let arrow = Arrow {
            structure: structure.clone(),
            locals,
            t: shared.r.clone(),
            qs: shared.qtb.clone(),
            rest: rest + shared.rest,
        };
        (arrow, cost, weights, finite)
    }

    /// The structure it was built on.
    pub fn structure(&self) -> &Structure {
        &self.structure
    }

    fn s(&self) -> usize {
        self.structure.shared.len()
    }

    /// The shared triangle T: the QR factor of the shared unknowns' columns
    /// once every group's unknowns are eliminated (their Schur complement).
    pub fn reduced(&self) -> DMatrix<f64> {
        let s = self.s();
        DMatrix::from_row_slice(s, s, &self.t)
    }

    /// Group `g`'s own triangle `R_kk`.
    pub fn local(&self, g: usize) -> DMatrix<f64> {
        let m = self.structure.groups[g].len();
        DMatrix::from_row_slice(m, m, &self.locals[g].r)
    }

    /// `|Q^T b|^2`: what the Gauss-Newton step would remove from `|b|^2`.
    pub fn qtb_norm_squared(&self) -> f64 {
        self.locals
            .iter()
            .flat_map(|l| &l.q)
            .chain(&self.qs)
            .map(|v| v * v)
            .sum()
    }

    /// `|b|^2 - |Q^T b|^2`.
    pub fn rest(&self) -> f64 {
        self.rest
    }

    /// `sum_i f(R_ic, (Q^T b)_i)` over each column c's rows, in x's order.
    fn column_sums(&self, n: usize, f: impl Fn(f64, f64) -> f64) -> Vec<f64> {
        let st = &self.structure;
        let s = self.s();
        let mut out = vec![0.0; n];
        let mut shared = vec![0.0; s];
        for (k, l) in self.locals.iter().enumerate() {
            let m = st.groups[k].len();
            for (j, &c) in st.groups[k].iter().enumerate() {
                out[c] = (0..=j).map(|i| f(l.r[i * m + j], l.q[i])).sum();
            }
            for i in 0..m {
                for (c, v) in shared.iter_mut().enumerate() {
                    *v += f(l.rs[i * s + c], l.q[i]);
                }
            }
        }
        for i in 0..s {
            for (c, v) in shared.iter_mut().enumerate().skip(i) {
                *v += f(self.t[i * s + c], self.qs[i]);
            }
        }
        for (c, &at) in st.shared.iter().enumerate() {
            out[at] = shared[c];
        }
        out
    }

    /// The squared norm of each column of the Jacobian, in x's order.
    pub fn column_norms_squared(&self, n: usize) -> Vec<f64> {
        self.column_sums(n, |r, _| r * r)
    }

    /// `R^T Q^T b` in x's order (the gradient of `|b|^2 / 2`).
    pub fn gradient(&self, n: usize) -> Vec<f64> {
        self.column_sums(n, |r, q| r * q)
    }

    /// `|Q^T b + R dx|^2` for a step `dx` in x's order: the linear model's
    /// residual after the step.
    pub fn model_residual_squared(&self, dx: &[f64]) -> f64 {
        let st = &self.structure;
        let s = self.s();
        let ds: Vec<f64> = st.shared.iter().map(|&c| dx[c]).collect();
        let mut sum = 0.0;
        for (k, l) in self.locals.iter().enumerate() {
            let m = st.groups[k].len();
            for i in 0..m {
                let own: f64 = (i..m).map(|j| l.r[i * m + j] * dx[st.groups[k][j]]).sum();
                let cross: f64 = (0..s).map(|c| l.rs[i * s + c] * ds[c]).sum();
                sum += (l.q[i] + own + cross).powi(2);
            }
        }
        for i in 0..s {
            let v: f64 = (i..s).map(|c| self.t[i * s + c] * ds[c]).sum();
            sum += (self.qs[i] + v).powi(2);
        }
        sum
    }

    /// The scaled damped step `y` (x's order) minimising `|[R D^-1;
    /// sqrt(lambda) I] y + [Q^T b; 0]|`, group by group; `None` where a
    /// damped triangle is singular.
    pub fn damped_step(&self, diag: &[f64], lambda: f64) -> Option<Vec<f64>> {
        let st = &self.structure;
        let s = self.s();
        let sl = lambda.sqrt();
        let mut shared = Triangular::new(s);
        // Each group: [R_kk D_k^-1 | R_ks D_s^-1 | -q_k] over sqrt(l) I.
        let mut reduced_locals = Vec::with_capacity(self.locals.len());
        for (k, l) in self.locals.iter().enumerate() {
            let m = st.groups[k].len();
            let w = m + s;
            let mut a = vec![0.0; 2 * m * w];
            let mut b = vec![0.0; 2 * m];
            for i in 0..m {
                for j in i..m {
                    a[i * w + j] = l.r[i * m + j] / diag[st.groups[k][j]];
                }
                for c in 0..s {
                    a[i * w + m + c] = l.rs[i * s + c] / diag[st.shared[c]];
                }
                b[i] = -l.q[i];
                a[(m + i) * w + i] = sl;
            }
            let rows = Rows { block: 0, a, b };
            let (local, _) = reduce(m, s, &[&rows], &mut shared);
            reduced_locals.push(local);
        }
        let mut top = vec![0.0; s * s];
        for i in 0..s {
            for c in i..s {
                top[i * s + c] = self.t[i * s + c] / diag[st.shared[c]];
            }
        }
        let neg: Vec<f64> = self.qs.iter().map(|v| -v).collect();
        shared.add(&top, &neg, 1.0);
        let mut damping = vec![0.0; s * s];
        for c in 0..s {
            damping[c * s + c] = sl;
        }
        shared.add(&damping, &vec![0.0; s], 1.0);
        shared.finish();
        let ys = shared.r().solve_upper_triangular(&shared.qtb())?;
        let mut y = vec![0.0; diag.len()];
        for (c, &at) in st.shared.iter().enumerate() {
            y[at] = ys[c];
        }
        for (k, l) in reduced_locals.iter().enumerate() {
            let m = st.groups[k].len();
            let rhs = DVector::from_fn(m, |i, _| l.q[i] - (0..s).map(|c| l.rs[i * s + c] * ys[c]).sum::<f64>());
            let yk = DMatrix::from_row_slice(m, m, &l.r).solve_upper_triangular(&rhs)?;
            for (j, &at) in st.groups[k].iter().enumerate() {
                y[at] = yk[j];
            }
        }
        y.iter().all(|v| v.is_finite()).then_some(y)
    }

    /// The covariance `s^2 (R^T R)^-1` over the unknowns `index` (x's
    /// order), block by block: with `U = T^-1` and `V_k = -R_kk^-1 R_ks U`,
    /// `C_ss = U U^T`, `C_ks = V_k U^T`, `C_kj = V_k V_j^T` plus `R_kk^-1
    /// R_kk^-T` where `k = j`. `None` where R is singular.
    pub fn covariance(&self, variance_factor: f64, index: &[usize]) -> Option<Covariance> {
        let st = &self.structure;
        let s = self.s();
        let n = index.len();
        let u = self.reduced().solve_upper_triangular(&DMatrix::identity(s, s))?;
        let mut inv = Vec::with_capacity(self.locals.len());
        let mut v = Vec::with_capacity(self.locals.len());
        for (k, l) in self.locals.iter().enumerate() {
            let m = st.groups[k].len();
            let rinv = self.local(k).solve_upper_triangular(&DMatrix::identity(m, m))?;
            let rs = DMatrix::from_row_slice(m, s, &l.rs);
            v.push(-(&rinv * rs * &u));
            inv.push(rinv);
        }
        // Each unknown's row of R^-1: its row of U or V_k over the shared
        // columns, and for a group's unknown (group, row) of R_kk^-1.
        struct InverseRow {
            shared: Vec<f64>,
            own: Option<(usize, usize)>,
        }
        let mut rows: Vec<Option<InverseRow>> = (0..n).map(|_| None).collect();
        for (a, &at) in st.shared.iter().enumerate() {
            rows[at] = Some(InverseRow {
                shared: u.row(a).iter().copied().collect(),
                own: None,
            });
        }
        for (k, group) in st.groups.iter().enumerate() {
            for (j, &at) in group.iter().enumerate() {
                rows[at] = Some(InverseRow {
                    shared: v[k].row(j).iter().copied().collect(),
                    own: Some((k, j)),
                });
            }
        }
        let rows: Vec<InverseRow> = rows.into_iter().collect::<Option<_>>()?;
        let mut c = DMatrix::zeros(n, n);
        for a in 0..n {
            for b in a..n {
                let (ra, rb) = (&rows[a], &rows[b]);
                let mut sum: f64 = ra.shared.iter().zip(&rb.shared).map(|(x, y)| x * y).sum();
                if let (Some((ka, ja)), Some((kb, jb))) = (ra.own, rb.own)
                    && ka == kb
                {
                    sum += inv[ka].row(ja).dot(&inv[ka].row(jb));
                }
                c[(a, b)] = sum * variance_factor;
                c[(b, a)] = c[(a, b)];
            }
        }
        Some(Covariance {
            index: index.to_vec(),
            matrix: c,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::{BlockVisitor, Options, factor, levenberg_marquardt};

    /// A block-angular problem: 3 shared unknowns and 5 groups of 2, each
    /// group seen by 4 blocks of 2 rows, plus 2 blocks of shared unknowns
    /// only; unknowns interleaved (the groups' are not at the end), rows
    /// `a . x + 0.1 sin(x_0) - b` (mildly nonlinear).
    struct Angular {
        structure: Structure,
        rows: Vec<(Vec<f64>, f64)>,
    }

    impl Angular {
        fn new() -> Angular {
            let n = 13;
            // Shared unknowns at 0, 6 and 12, the groups' between.
            let shared = vec![0, 6, 12];
            let free: Vec<usize> = (0..n).filter(|c| !shared.contains(c)).collect();
            let groups: Vec<Vec<usize>> = free.chunks(2).map(|c| c.to_vec()).collect();
            let mut block_group = Vec::new();
            let mut rows = Vec::new();
            let mut seed = 0.37f64;
            let mut next = || {
                seed = (seed * 97.13 + 0.61).fract();
                seed - 0.5
            };
            for (g, own) in groups.iter().enumerate() {
                for _ in 0..4 {
                    block_group.push(Some(g));
                    for _ in 0..2 {
                        let mut a = vec![0.0; n];
                        for &c in own.iter().chain(&shared) {
                            a[c] = next();
                        }
                        rows.push((a, next()));
                    }
                }
            }
            for _ in 0..2 {
                block_group.push(None);
                for _ in 0..2 {
                    let mut a = vec![0.0; n];
                    for &c in &shared {
                        a[c] = next();
                    }
                    rows.push((a, next()));
                }
            }
            let structure = Structure {
                shared,
                groups,
                block_group,
            };
            Angular { structure, rows }
        }
    }

    /// The problem, its structure told (`false`) or hidden (`true`).
    struct Shown(Angular, bool);

    impl Problem for Shown {
        fn n_blocks(&self) -> usize {
            self.0.rows.len() / 2
        }
        fn block_rows(&self) -> usize {
            2
        }
        fn n_unknowns(&self) -> usize {
            13
        }
        fn residuals(&self, x: &[f64], r: &mut [f64]) {
            for (i, (a, b)) in self.0.rows.iter().enumerate() {
                r[i] = a.iter().zip(x).map(|(a, x)| a * x).sum::<f64>() + 0.1 * x[0].sin() - b;
            }
        }
        fn linearize(&self, x: &[f64], blocks: std::ops::Range<usize>, visit: &mut BlockVisitor<'_>) {
            let mut r = vec![0.0; self.0.rows.len()];
            self.residuals(x, &mut r);
            for k in blocks {
                let mut j = Vec::new();
                for i in 2 * k..2 * k + 2 {
                    let mut a = self.0.rows[i].0.clone();
                    a[0] += 0.1 * x[0].cos();
                    j.extend(a);
                }
                visit(k, &r[2 * k..2 * k + 2], &j);
            }
        }
        fn structure(&self) -> Option<Structure> {
            (!self.1).then(|| self.0.structure.clone())
        }
    }

    fn problems() -> (Shown, Shown) {
        (Shown(Angular::new(), false), Shown(Angular::new(), true))
    }

    #[test]
    fn the_arrow_is_the_dense_factor_in_another_order() {
        let (arrow, dense) = problems();
        let x: Vec<f64> = (0..13).map(|i| 0.1 * i as f64 - 0.4).collect();
        let st = Arc::new(arrow.structure().unwrap());
        let (a, cost_a, _, finite) = Arrow::factor(&arrow, &st, &x, Loss::Squared);
        let (t, cost_d, _, _) = factor(&dense, &x, Loss::Squared);
        assert!(finite && (cost_a - cost_d).abs() < 1e-14 * cost_d);
        let r = t.r();
        // Same column norms, gradient, |Q^T b|^2, rest.
        let norms = a.column_norms_squared(13);
        let g = a.gradient(13);
        let gd = r.tr_mul(&t.qtb());
        for c in 0..13 {
            assert!((norms[c] - r.column(c).norm_squared()).abs() < 1e-12, "column {c}");
            assert!((g[c] - gd[c]).abs() < 1e-12, "gradient {c}");
        }
        assert!((a.qtb_norm_squared() - t.qtb().norm_squared()).abs() < 1e-12);
        assert!((a.rest() - t.rest()).abs() < 1e-12);
        // The same covariance.
        let index: Vec<usize> = (100..113).collect();
        let ca = a.covariance(2.0, &index).unwrap();
        let cd = Covariance::from_factor(&r, 2.0, &index).unwrap();
        assert_eq!(ca.index, cd.index);
        assert!((&ca.matrix - &cd.matrix).abs().max() < 1e-10 * cd.matrix.abs().max());
        // The same damped step, and the same predicted decrease.
        let diag: Vec<f64> = (0..13).map(|c| r.column(c).norm()).collect();
        for lambda in [1e-6, 0.3, 40.0] {
            let y = a.damped_step(&diag, lambda).unwrap();
            let mut big = DMatrix::zeros(26, 13);
            for i in 0..13 {
                for j in 0..13 {
                    big[(i, j)] = r[(i, j)] / diag[j];
                }
                big[(13 + i, i)] = lambda.sqrt();
            }
            let mut rhs = DVector::zeros(26);
            rhs.rows_mut(0, 13).copy_from(&-t.qtb());
            let yd = big.svd(true, true).solve(&rhs, 1e-14).unwrap();
            for c in 0..13 {
                assert!((y[c] - yd[c]).abs() < 1e-10 * yd.amax(), "lambda {lambda}, entry {c}");
            }
            let dx: Vec<f64> = (0..13).map(|c| y[c] / diag[c]).collect();
            let jdx = &r * DVector::from_column_slice(&dx);
            let dense_model = (t.qtb() + jdx).norm_squared();
            assert!((a.model_residual_squared(&dx) - dense_model).abs() < 1e-12);
        }
    }

    #[test]
    fn a_solve_with_the_arrow_reaches_the_dense_solution() {
        let (arrow, dense) = problems();
        let x0 = vec![0.0; 13];
        let sa = levenberg_marquardt(&arrow, &x0, Loss::Squared, &Options::default());
        let sd = levenberg_marquardt(&dense, &x0, Loss::Squared, &Options::default());
        assert!(sa.stop.converged() && sd.stop.converged());
        assert_eq!(sa.iterations, sd.iterations);
        for c in 0..13 {
            assert!(
                (sa.x[c] - sd.x[c]).abs() < 1e-12,
                "unknown {c}: {} against {}",
                sa.x[c],
                sd.x[c]
            );
        }
        assert!(matches!(sa.factor, crate::solve::Factor::Arrow(_)));
        let index: Vec<usize> = (0..13).collect();
        let (ca, cd) = (
            sa.factor.covariance(1.0, &index).unwrap(),
            sd.factor.covariance(1.0, &index).unwrap(),
        );
        assert!((&ca.matrix - &cd.matrix).abs().max() < 1e-10 * cd.matrix.abs().max());
    }
}
