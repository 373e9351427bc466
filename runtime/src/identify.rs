//! Identifiability: which parameters the measurements can tell apart.
//!
//! On a regressor W (rows: whitened residuals, columns: parameters) the
//! columns are scaled to unit norm; the numerical rank comes from the SVD of
//! R (W = QR), the kept columns from a QR with pivoting on the column norm
//! (Businger-Golub; not nalgebra's `ColPivQR`, which pivots on the largest
//! entry), and each dropped column is written as a combination of the kept
//! ones, W_2 = W_1 B (`docs/methods.md`, identifiability).

use nalgebra::DMatrix;

use crate::solve::Arrow;

/// Why a parameter is left out.
#[derive(Clone, Debug, PartialEq)]
pub enum Absorbed {
    /// Its column is zero: the measurements do not see it at all.
    NoEffect,
    /// Its effect is that of a combination of kept parameters:
    /// `(kept index, coefficient)` in physical units, d(kept) = c d(dropped).
    By(Vec<(usize, f64)>),
}

/// One parameter that cannot be identified.
#[derive(Clone, Debug, PartialEq)]
pub struct Dropped {
    /// Index among the analysed parameters.
    pub index: usize,
    /// How its effect is absorbed.
    pub absorbed: Absorbed,
}

/// The identifiability report.
#[derive(Clone, Debug)]
pub struct Identifiability {
    /// Names of the analysed parameters.
    pub names: Vec<String>,
    /// Indices of the identifiable parameters, in vector order.
    pub kept: Vec<usize>,
    /// The others, with how they are absorbed.
    pub dropped: Vec<Dropped>,
    /// Singular values of the column-scaled regressor, largest first.
    pub singular_values: Vec<f64>,
    /// Singular values restricted to the kept columns.
    pub kept_singular_values: Vec<f64>,
    /// Relative threshold used for the rank.
    pub tolerance: f64,
    /// Number of observations (poses) behind the regressor.
    pub observations: usize,
}

impl Identifiability {
    /// Numerical rank (the number of identifiable parameters).
    pub fn rank(&self) -> usize {
        self.kept.len()
    }

    /// Condition number of the kept, scaled columns.
    pub fn condition(&self) -> f64 {
        match (self.kept_singular_values.first(), self.kept_singular_values.last()) {
            (Some(a), Some(b)) if *b > 0.0 => a / b,
            _ => f64::INFINITY,
        }
    }

    /// Observability indices O1..O5 of the kept, scaled columns:
    /// O1 = (s_1..s_r)^(1/r)/sqrt(N) (Borm & Menq), O2 = s_r/s_1 (inverse
    /// condition number), O3 = s_r (minimum singular value), O4 = s_r^2/s_1
    /// (noise amplification, Nahvi & Hollerbach), O5 = 1/sum(1/s_i).
    pub fn observability(&self) -> [f64; 5] {
        let s = &self.kept_singular_values;
        if s.is_empty() {
            return [0.0; 5];
        }
        let r = s.len() as f64;
        let (s1, sr) = (s[0], s[s.len() - 1]);
        let o1 = (s.iter().map(|v| v.ln()).sum::<f64>() / r).exp() / (self.observations.max(1) as f64).sqrt();
        let o5 = 1.0 / s.iter().map(|v| 1.0 / v).sum::<f64>();
        [o1, sr / s1, sr, sr * sr / s1, o5]
    }

    /// A sentence on how a dropped parameter is absorbed.
    pub fn describe(&self, d: &Dropped) -> String {
        let name = &self.names[d.index];
        match &d.absorbed {
            Absorbed::NoEffect => format!("{name} has no effect on these measurements"),
            Absorbed::By(list) if list.is_empty() => format!("{name} is not identifiable"),
            Absorbed::By(list) => {
                if let [(k, c)] = list.as_slice()
                    && (c.abs() - 1.0).abs() < 1e-6
                {
                    let how = if *c > 0.0 { "sum" } else { "difference" };
                    return format!("{} and {name} act only as their {how}", self.names[*k]);
                }
                let parts: Vec<String> = list
                    .iter()
                    .map(|(k, c)| format!("{} (x {:.4})", self.names[*k], c))
                    .collect();
                format!("{name} is absorbed by {}", parts.join(", "))
            }
        }
    }
}

/// The columns of `w` with an effect, scaled to unit norm and reduced to
/// a triangular factor where `w` is tall (only the column geometry
/// matters), with the norms and the indices of those columns.
struct Scaled {
    seen: Vec<usize>,
    norms: Vec<f64>,
    r: DMatrix<f64>,
    singular_values: Vec<f64>,
    /// The identifiable columns, indices into `seen`, ascending.
    kept: Vec<usize>,
}

/// `prefer`: columns of `w` to keep first where the rank allows (an earlier
/// identifiable set, judged again elsewhere).
fn scaled(w: &DMatrix<f64>, tolerance: f64, prefer: &[usize]) -> Scaled {
    let norms: Vec<f64> = (0..w.ncols()).map(|c| w.column(c).norm()).collect();
    let nmax = norms.iter().cloned().fold(0.0, f64::max);
    scaled_with(w, norms, nmax, tolerance, prefer)
}

/// [`scaled`] with the columns' norms given (those of the whole regressor
/// where `w` is a reduced one) and the largest norm `nmax` columns are
/// judged against.
fn scaled_with(w: &DMatrix<f64>, norms: Vec<f64>, nmax: f64, tolerance: f64, prefer: &[usize]) -> Scaled {
    let p = w.ncols();
    let seen: Vec<usize> = (0..p)
        .filter(|&c| norms[c] > 1e-12 * nmax.max(f64::MIN_POSITIVE))
        .collect();
    let mut ws = DMatrix::zeros(w.nrows(), seen.len());
    for (i, &c) in seen.iter().enumerate() {
        ws.column_mut(i).copy_from(&(w.column(c) / norms[c]));
    }
    // Only the column geometry of W matters: a tall W is reduced to its
    // triangular factor; a factor already (a few rows per column) is kept.
    let r = if ws.nrows() > 2 * ws.ncols() { ws.qr().r() } else { ws };
    let sv = sorted_singular_values(&r);
    let smax = sv.first().cloned().unwrap_or(0.0);
    let rank = sv.iter().filter(|&&s| s > tolerance * smax).count();
    let first: Vec<usize> = prefer.iter().filter_map(|c| seen.iter().position(|s| s == c)).collect();
    let mut kept: Vec<usize> = pivoted_columns(&r, rank, &first)[..rank].to_vec();
    // The preferred columns may have become dependent: then the plain
    // pivoting decides.
    let well_conditioned = |kept: &[usize]| {
        sorted_singular_values(&select(&r, kept))
            .last()
            .is_some_and(|&s| s > tolerance * smax)
    };
    if !first.is_empty() && !well_conditioned(&kept) {
        kept = norm_pivoted_columns(&r, rank)[..rank].to_vec();
    }
    kept.sort_unstable();
    Scaled {
        seen,
        norms,
        r,
        singular_values: sv,
        kept,
    }
}

/// The identifiable columns of regressor `w` (what [`analyse`] keeps),
/// without the absorption of the others and the kept set's singular values.
pub fn identifiable_columns(w: &DMatrix<f64>, tolerance: f64) -> Vec<usize> {
    let s = scaled(w, tolerance, &[]);
    s.kept.iter().map(|&k| s.seen[k]).collect()
}

/// [`analyse`], keeping the columns `keep` (an identifiable set found
/// before, at another linearisation point) where they are still
/// independent, and adding what became identifiable: a set judged again
/// at an estimate does not trade a fitted parameter for an equivalent one
/// (which would move the fit along the dependency, far at first order).
pub fn analyse_keeping(
    w: &DMatrix<f64>,
    names: &[String],
    observations: usize,
    tolerance: f64,
    keep: &[usize],
) -> Identifiability {
    let p = w.ncols();
    let scaled = scaled(w, tolerance, keep);
    absorption(p, scaled, names, observations, tolerance)
}

/// The report from the scaled columns: the dropped ones written as
/// combinations of the kept ones.
fn absorption(p: usize, scaled: Scaled, names: &[String], observations: usize, tolerance: f64) -> Identifiability {
    let Scaled {
        seen,
        norms,
        r,
        singular_values: sv,
        kept: kept_local,
    } = scaled;
    let mut dropped: Vec<Dropped> = (0..p)
        .filter(|c| !seen.contains(c))
        .map(|index| Dropped {
            index,
            absorbed: Absorbed::NoEffect,
        })
        .collect();
    let rest: Vec<usize> = (0..seen.len()).filter(|c| !kept_local.contains(c)).collect();
    // B from least squares of the dropped on the kept columns (scaled).
    let rk = select(&r, &kept_local);
    let kept_sv = sorted_singular_values(&rk);
    if !rest.is_empty() {
        let rd = select(&r, &rest);
        let b = least_squares(&rk, &rd);
        for (di, &d) in rest.iter().enumerate() {
            let mut list = Vec::new();
            for (ki, &k) in kept_local.iter().enumerate() {
                let scaled = b[(ki, di)];
                if scaled.abs() > 1e-6 {
                    // W_d = sum_k W_k (s_d / s_k) B_kd.
                    list.push((seen[k], scaled * norms[seen[d]] / norms[seen[k]]));
                }
            }
            dropped.push(Dropped {
                index: seen[d],
                absorbed: Absorbed::By(list),
            });
        }
    }
    dropped.sort_by_key(|d| d.index);
    Identifiability {
        names: names.to_vec(),
        kept: kept_local.iter().map(|&k| seen[k]).collect(),
        dropped,
        singular_values: sv,
        kept_singular_values: kept_sv,
        tolerance,
        observations,
    }
}

/// [`analyse_keeping`] of a regressor with groups of unknowns that only
/// their own rows see (a ball's centre; [`Arrow`]): a group's unknowns are
/// identifiable where its own triangle is well conditioned (within
/// `tolerance`, columns scaled to unit norm), and the shared unknowns are
/// analysed on their Schur complement, the groups' unknowns free: the
/// singular values and the absorptions are those of the shared unknowns
/// once the groups' are eliminated. The columns are scaled by their norms
/// in the whole regressor, so that the rank is judged as on it. `None`
/// where a group's own triangle is not well conditioned (the caller then
/// analyses the whole regressor).
pub fn analyse_arrow(
    arrow: &Arrow,
    names: &[String],
    observations: usize,
    tolerance: f64,
    keep: &[usize],
) -> Option<Identifiability> {
    let st = arrow.structure();
    let norms: Vec<f64> = arrow
        .column_norms_squared(names.len())
        .iter()
        .map(|v| v.sqrt())
        .collect();
    let nmax = norms.iter().cloned().fold(0.0, f64::max);
    for (g, group) in st.groups.iter().enumerate() {
        let mut r = arrow.local(g);
        for (j, &c) in group.iter().enumerate() {
            if norms[c] <= 1e-12 * nmax.max(f64::MIN_POSITIVE) {
                return None;
            }
            r.column_mut(j).scale_mut(1.0 / norms[c]);
        }
        let sv = sorted_singular_values(&r);
        if sv.last().is_none_or(|&smin| smin <= tolerance * sv[0]) {
            return None;
        }
    }
    let shared_norms: Vec<f64> = st.shared.iter().map(|&c| norms[c]).collect();
    let shared_names: Vec<String> = st.shared.iter().map(|&c| names[c].clone()).collect();
    let prefer: Vec<usize> = keep
        .iter()
        .filter_map(|k| st.shared.iter().position(|c| c == k))
        .collect();
    let reduced = scaled_with(&arrow.reduced(), shared_norms, nmax, tolerance, &prefer);
    let id = absorption(st.shared.len(), reduced, &shared_names, observations, tolerance);
    let at = |k: usize| st.shared[k];
    let mut kept: Vec<usize> = id
        .kept
        .iter()
        .map(|&k| at(k))
        .chain(st.groups.iter().flatten().copied())
        .collect();
    kept.sort_unstable();
    let mut dropped: Vec<Dropped> = id
        .dropped
        .into_iter()
        .map(|d| Dropped {
            index: at(d.index),
            absorbed: match d.absorbed {
                Absorbed::NoEffect => Absorbed::NoEffect,
                Absorbed::By(list) => Absorbed::By(list.into_iter().map(|(k, c)| (at(k), c)).collect()),
            },
        })
        .collect();
    dropped.sort_by_key(|d| d.index);
    Some(Identifiability {
        names: names.to_vec(),
        kept,
        dropped,
        singular_values: id.singular_values,
        kept_singular_values: id.kept_singular_values,
        tolerance,
        observations,
    })
}

/// Analyses regressor `w` whose columns are the parameters `names`, from
/// `observations` poses. `tolerance` is the rank threshold relative to the
/// largest singular value.
pub fn analyse(w: &DMatrix<f64>, names: &[String], observations: usize, tolerance: f64) -> Identifiability {
    analyse_keeping(w, names, observations, tolerance, &[])
}

/// How much smaller than the best remaining norm a preferred column may be.
pub const PIVOT_SLACK: f64 = 0.25;

fn select(m: &DMatrix<f64>, cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), cols.len(), |r, c| m[(r, cols[c])])
}

fn sorted_singular_values(m: &DMatrix<f64>) -> Vec<f64> {
    if m.ncols() == 0 || m.nrows() == 0 {
        return Vec::new();
    }
    let mut s: Vec<f64> = m.clone().svd(false, false).singular_values.iter().cloned().collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// Column order of a QR with pivoting on the remaining column norm. Among
/// the columns within a factor [`PIVOT_SLACK`] of the largest norm the
/// earliest is taken, so that the base frame absorbs the first joint and the
/// last joint absorbs the tool (the usual convention), while a nearly
/// dependent column is never chosen over a clearly independent one.
pub fn norm_pivoted_columns(m: &DMatrix<f64>, count: usize) -> Vec<usize> {
    pivoted_columns(m, count, &[])
}

/// [`norm_pivoted_columns`] with the columns `first` taken first, in their
/// order, before the pivoting chooses among the others.
pub fn pivoted_columns(m: &DMatrix<f64>, count: usize, first: &[usize]) -> Vec<usize> {
    let (rows, n) = (m.nrows(), m.ncols());
    // Modified Gram-Schmidt on a column-major copy, twice per projection.
    let mut a: Vec<f64> = m.as_slice().to_vec();
    let mut left: Vec<usize> = (0..n).collect();
    let mut order = Vec::with_capacity(n);
    let norm = |a: &[f64], c: usize| a[c * rows..(c + 1) * rows].iter().map(|v| v * v).sum::<f64>().sqrt();
    while !left.is_empty() && order.len() < count.min(n) {
        let norms: Vec<f64> = left.iter().map(|&c| norm(&a, c)).collect();
        let best = norms.iter().cloned().fold(0.0, f64::max);
        let preferred = first.get(order.len()).and_then(|f| left.iter().position(|c| c == f));
        let pos = preferred.unwrap_or_else(|| {
            norms
                .iter()
                .position(|&v| v >= best * PIVOT_SLACK)
                .expect("some column reaches the maximum")
        });
        let pick = left.remove(pos);
        order.push(pick);
        let nrm = norms[pos];
        if nrm == 0.0 {
            continue;
        }
        let q: Vec<f64> = a[pick * rows..(pick + 1) * rows].iter().map(|v| v / nrm).collect();
        for &c in &left {
            let col = &mut a[c * rows..(c + 1) * rows];
            for _ in 0..2 {
                let d: f64 = q.iter().zip(col.iter()).map(|(x, y)| x * y).sum();
                col.iter_mut().zip(&q).for_each(|(y, x)| *y -= d * x);
            }
        }
    }
    order.extend(left);
    order
}

/// Least-squares solution X of A X = B (A tall or square, full column
/// rank: the kept columns, conditioned within the rank tolerance), by QR.
fn least_squares(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let qr = a.clone().qr();
    let qtb = qr.q().transpose() * b;
    qr.r()
        .solve_upper_triangular(&qtb)
        .unwrap_or_else(|| DMatrix::zeros(a.ncols(), b.ncols()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn finds_sums_scales_and_dead_columns() {
        // Columns: a, b, a+b... : c0 = u, c1 = v, c2 = 2 u (acts as 2x c0),
        // c3 = 0, c4 = u + v.
        let rows = 12;
        let u = DVector::from_fn(rows, |i, _| (i as f64 * 0.7).sin());
        let v = DVector::from_fn(rows, |i, _| (i as f64 * 1.3).cos());
        let x = DVector::from_fn(rows, |i, _| (i as f64 * 0.31).cos() * i as f64);
        let w = DMatrix::from_columns(&[u.clone(), v.clone(), 2.0 * &u, DVector::zeros(rows), &u + &v, x]);
        let names: Vec<String> = ["a", "b", "c", "d", "e", "f"].iter().map(|s| s.to_string()).collect();
        let id = analyse(&w, &names, 4, 1e-9);
        assert_eq!(id.kept, vec![0, 1, 5]);
        assert_eq!(id.rank(), 3);
        let by_index = |i: usize| id.dropped.iter().find(|d| d.index == i).unwrap().clone();
        assert_eq!(by_index(3).absorbed, Absorbed::NoEffect);
        match &by_index(2).absorbed {
            Absorbed::By(l) => {
                assert_eq!(l.len(), 1);
                assert_eq!(l[0].0, 0);
                assert!((l[0].1 - 2.0).abs() < 1e-9, "{l:?}");
            }
            other => panic!("{other:?}"),
        }
        let e = by_index(4);
        assert_eq!(id.describe(&e), "e is absorbed by a (x 1.0000), b (x 1.0000)");
        assert!(id.condition().is_finite());
        let o = id.observability();
        assert!(o.iter().all(|v| *v > 0.0) && o[1] <= 1.0);
    }

    #[test]
    fn judged_again_the_earlier_set_is_kept_where_it_still_holds() {
        // c0 = u, c1 = 3 u (the same after scaling: the earlier is taken),
        // c2 = v: plain analysis keeps c0 and c2; told to keep c1 it does.
        let rows = 12;
        let u = DVector::from_fn(rows, |i, _| (i as f64 * 0.7).sin());
        let v = DVector::from_fn(rows, |i, _| (i as f64 * 1.3).cos());
        let w = DMatrix::from_columns(&[u.clone(), 3.0 * &u, v.clone()]);
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        assert_eq!(analyse(&w, &names, 4, 1e-9).kept, vec![0, 2]);
        let again = analyse_keeping(&w, &names, 4, 1e-9, &[1]);
        assert_eq!(again.kept, vec![1, 2]);
        match &again.dropped[0].absorbed {
            Absorbed::By(l) => assert!(
                l.len() == 1 && l[0].0 == 1 && (l[0].1 - 1.0 / 3.0).abs() < 1e-9,
                "{l:?}"
            ),
            other => panic!("{other:?}"),
        }
        // A preferred pair that is dependent: the plain pivoting decides.
        assert_eq!(analyse_keeping(&w, &names, 4, 1e-9, &[1, 0]).kept, vec![0, 2]);
    }

    #[test]
    fn pivoting_follows_the_norm_not_the_entry() {
        // Column 0 has the largest single entry (0.5 against 0.4), column 1
        // the larger norm (2.4 against 0.5): entry pivoting would take 0.
        let rows = 36;
        let m = DMatrix::from_fn(rows, 2, |r, c| {
            if c == 1 {
                0.4
            } else if r == 0 {
                0.5
            } else {
                0.0
            }
        });
        assert_eq!(norm_pivoted_columns(&m, 2)[0], 1);
        // Within the slack, the earlier column is preferred.
        let m = DMatrix::from_fn(rows, 2, |r, c| {
            if c == 1 {
                0.4
            } else if r < 20 {
                0.5
            } else {
                0.0
            }
        });
        assert_eq!(norm_pivoted_columns(&m, 2)[0], 0);
    }
}
