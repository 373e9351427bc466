//! Identifiability: which parameters the measurements can tell apart.
//!
//! On a regressor W (rows: whitened residuals, columns: parameters) the
//! columns are scaled to unit norm; the numerical rank comes from the SVD of
//! R (W = QR), the kept columns from a QR with pivoting on the column norm
//! (Businger-Golub; not nalgebra's `ColPivQR`, which pivots on the largest
//! entry) of the columns scaled to the effect of a typical error of each
//! parameter ([`typical_errors`]), and each dropped column is written as a
//! combination of the kept ones, W_2 = W_1 B (`docs/methods.md`,
//! identifiability).

use nalgebra::DMatrix;

use crate::model::Unit;
use crate::solve::Arrow;

/// A typical error of a length (m): what the choice among dependent
/// parameters weighs a length's effect by.
pub const TYPICAL_LENGTH: f64 = 1e-3;
/// A typical error of an angle (rad), 0.1 degree.
pub const TYPICAL_ANGLE: f64 = 0.1 * std::f64::consts::PI / 180.0;
/// A typical relative error of a gear ratio.
pub const TYPICAL_GEAR: f64 = 1e-3;

/// The typical error of each unknown of `units`, the first `robot` of
/// them the robot's parameters (a ratio there is a gear): NaN for the
/// other dimensionless unknowns (a camera's pixels and distortion), which
/// have no common size and are weighed as the median of the others.
///
/// Of a dependent group the analysis keeps the parameters whose typical
/// errors have the largest effects and holds the others: the kept ones
/// absorb the smallest error. Absorbing is exact to first order only: a
/// Panda's flange on its last axis hides that axis's distance (`j7.r`,
/// `tool.z`) behind the sixth joint's offset and the seventh's `d`, and
/// holding the distance made its 1 mm error a 1.4 degree turn of the
/// sixth frame, which tilts the last axis under a marker 1 mm off it: 9 %
/// more held-out mean square error (120 seeds, 40 positions) than holding
/// the offset, whose 0.1 degree error two lengths absorb.
pub fn typical_errors(units: &[Unit], robot: usize) -> Vec<f64> {
    units
        .iter()
        .enumerate()
        .map(|(c, u)| match u {
            Unit::Length => TYPICAL_LENGTH,
            Unit::Angle => TYPICAL_ANGLE,
            Unit::Ratio if c < robot => TYPICAL_GEAR,
            Unit::Ratio => f64::NAN,
        })
        .collect()
}

/// [`typical_errors`] of a robot's free parameters.
pub fn robot_typical_errors(model: &crate::model::Model) -> Vec<f64> {
    let units: Vec<Unit> = model.free_params().map(|p| p.unit()).collect();
    typical_errors(&units, units.len())
}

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
/// identifiable set, judged again elsewhere); `typical`: the typical error
/// of each column's parameter (empty: the columns weigh alike).
fn scaled(w: &DMatrix<f64>, typical: &[f64], tolerance: f64, prefer: &[usize]) -> Scaled {
    let norms: Vec<f64> = (0..w.ncols()).map(|c| w.column(c).norm()).collect();
    let nmax = norms.iter().cloned().fold(0.0, f64::max);
    scaled_with(w, norms, typical, nmax, tolerance, prefer)
}

/// The factor `r` of the unit columns `seen` (norms `norms`) scaled to the
/// effects of their typical errors, what the pivoting chooses on (`r`
/// itself without them); a NaN typical error weighs as the median effect.
fn effects(r: &DMatrix<f64>, seen: &[usize], norms: &[f64], typical: &[f64]) -> DMatrix<f64> {
    if typical.is_empty() {
        return r.clone();
    }
    let effect: Vec<f64> = seen.iter().map(|&c| typical[c] * norms[c]).collect();
    let mut known: Vec<f64> = effect.iter().copied().filter(|v| v.is_finite()).collect();
    known.sort_by(f64::total_cmp);
    let median = known.get(known.len() / 2).copied().unwrap_or(1.0);
    let mut out = r.clone();
    for (i, e) in effect.iter().enumerate() {
        out.column_mut(i).scale_mut(if e.is_finite() { *e } else { median });
    }
    out
}

/// [`scaled`] with the columns' norms given (those of the whole regressor
/// where `w` is a reduced one) and the largest norm `nmax` columns are
/// judged against.
fn scaled_with(
    w: &DMatrix<f64>,
    norms: Vec<f64>,
    typical: &[f64],
    nmax: f64,
    tolerance: f64,
    prefer: &[usize],
) -> Scaled {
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
    let weighed = effects(&r, &seen, &norms, typical);
    let kind: Vec<f64> = if typical.is_empty() {
        Vec::new()
    } else {
        seen.iter().map(|&c| typical[c]).collect()
    };
    let mut kept: Vec<usize> = pivot_order(&weighed, rank, &first, &kind)[..rank].to_vec();
    // The preferred columns may have become dependent: then the plain
    // pivoting decides; and where the typical errors chose a set that is
    // not conditioned within the tolerance, the unit columns do.
    let well_conditioned = |kept: &[usize]| {
        sorted_singular_values(&select(&r, kept))
            .last()
            .is_some_and(|&s| s > tolerance * smax)
    };
    if !well_conditioned(&kept) && !first.is_empty() {
        kept = pivot_order(&weighed, rank, &[], &kind)[..rank].to_vec();
    }
    if !well_conditioned(&kept) && !typical.is_empty() {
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
pub fn identifiable_columns(w: &DMatrix<f64>, typical: &[f64], tolerance: f64) -> Vec<usize> {
    let s = scaled(w, typical, tolerance, &[]);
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
    typical: &[f64],
    observations: usize,
    tolerance: f64,
    keep: &[usize],
) -> Identifiability {
    let p = w.ncols();
    let scaled = scaled(w, typical, tolerance, keep);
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
    typical: &[f64],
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
    let shared_typical: Vec<f64> = if typical.is_empty() {
        Vec::new()
    } else {
        st.shared.iter().map(|&c| typical[c]).collect()
    };
    let reduced = scaled_with(
        &arrow.reduced(),
        shared_norms,
        &shared_typical,
        nmax,
        tolerance,
        &prefer,
    );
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

/// Analyses regressor `w` whose columns are the parameters `names` (of
/// typical errors `typical`, [`typical_errors`]; empty: weighed alike),
/// from `observations` poses. `tolerance` is the rank threshold relative to
/// the largest singular value.
pub fn analyse(
    w: &DMatrix<f64>,
    names: &[String],
    typical: &[f64],
    observations: usize,
    tolerance: f64,
) -> Identifiability {
    analyse_keeping(w, names, typical, observations, tolerance, &[])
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
    pivot_order(m, count, first, &[])
}

/// [`pivoted_columns`] where a near-tie goes to the earliest column of the
/// best one's kind (`kind`, one value per column; empty: all of one kind):
/// the convention orders a length against a length, the effects decide
/// between a length and an angle.
fn pivot_order(m: &DMatrix<f64>, count: usize, first: &[usize], kind: &[f64]) -> Vec<usize> {
    let (rows, n) = (m.nrows(), m.ncols());
    let same_kind = |a: usize, b: usize| kind.is_empty() || kind[a].to_bits() == kind[b].to_bits();
    // Modified Gram-Schmidt on a column-major copy, twice per projection.
    let mut a: Vec<f64> = m.as_slice().to_vec();
    let mut left: Vec<usize> = (0..n).collect();
    let mut order = Vec::with_capacity(n);
    let norm = |a: &[f64], c: usize| a[c * rows..(c + 1) * rows].iter().map(|v| v * v).sum::<f64>().sqrt();
    while !left.is_empty() && order.len() < count.min(n) {
        let norms: Vec<f64> = left.iter().map(|&c| norm(&a, c)).collect();
        let (top, best) = norms
            .iter()
            .enumerate()
            .fold((0, 0.0), |(i, b), (j, &v)| if v > b { (j, v) } else { (i, b) });
        let preferred = first.get(order.len()).and_then(|f| left.iter().position(|c| c == f));
        let pos = preferred.unwrap_or_else(|| {
            (0..left.len())
                .find(|&i| norms[i] >= best * PIVOT_SLACK && same_kind(left[i], left[top]))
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

    /// Of an angle and two lengths that act together (the angle's effect
    /// that of the lengths' sum over a 0.14 m lever), the unit columns
    /// hold the second length (the earlier columns win near-ties), the
    /// typical errors the angle, whose 0.1 degree moves the point 0.24 mm
    /// where a length's error moves it 1 mm.
    #[test]
    fn the_typical_errors_hold_the_parameter_of_smallest_effect() {
        let rows = 12;
        let u = DVector::from_fn(rows, |i, _| (i as f64 * 0.7).sin());
        let v = DVector::from_fn(rows, |i, _| (i as f64 * 1.3).cos());
        let x = DVector::from_fn(rows, |i, _| (i as f64 * 0.31).cos() * i as f64);
        let w = DMatrix::from_columns(&[0.14 * (&u + &v), u, v, x]);
        let names: Vec<String> = ["j6.theta", "j7.d", "j7.r", "j1.d"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let units = [Unit::Angle, Unit::Length, Unit::Length, Unit::Length];
        let typical = typical_errors(&units, 4);
        assert_eq!(analyse(&w, &names, &[], 4, 1e-9).kept, vec![0, 1, 3]);
        let id = analyse(&w, &names, &typical, 4, 1e-9);
        assert_eq!(id.kept, vec![1, 2, 3]);
        assert_eq!(id.rank(), 3);
        // The angle, written through the lengths: d(j7.d) = d(j7.r) = 0.14 d(theta).
        match &id.dropped[0].absorbed {
            Absorbed::By(l) => assert!(l.iter().all(|(_, c)| (c - 0.14).abs() < 1e-9), "{l:?}"),
            other => panic!("{other:?}"),
        }
        // A dimensionless unknown (a camera's) weighs as the median effect,
        // whatever the scale of its column: a pixel is no metre.
        let camera = typical_errors(&[Unit::Ratio, Unit::Length, Unit::Length, Unit::Length], 0);
        assert!(camera[0].is_nan() && camera[1] == TYPICAL_LENGTH);
        let kept_at = |scale: f64| {
            let mut ws = w.clone();
            ws.column_mut(0).scale_mut(scale);
            analyse(&ws, &names, &camera, 4, 1e-9).kept
        };
        assert_eq!(kept_at(1e3), kept_at(1e-3));
        assert_eq!(typical_errors(&[Unit::Ratio], 1), vec![TYPICAL_GEAR]);
    }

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
        let id = analyse(&w, &names, &[], 4, 1e-9);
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
        assert_eq!(analyse(&w, &names, &[], 4, 1e-9).kept, vec![0, 2]);
        let again = analyse_keeping(&w, &names, &[], 4, 1e-9, &[1]);
        assert_eq!(again.kept, vec![1, 2]);
        match &again.dropped[0].absorbed {
            Absorbed::By(l) => assert!(
                l.len() == 1 && l[0].0 == 1 && (l[0].1 - 1.0 / 3.0).abs() < 1e-9,
                "{l:?}"
            ),
            other => panic!("{other:?}"),
        }
        // A preferred pair that is dependent: the plain pivoting decides.
        assert_eq!(analyse_keeping(&w, &names, &[], 4, 1e-9, &[1, 0]).kept, vec![0, 2]);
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
