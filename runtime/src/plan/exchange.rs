//! The design algorithm every classical and vision plan shares: a greedy
//! sequence over candidates' information blocks, then an exchange pass,
//! on the accuracy, D or O1 criterion (`docs/methods.md`, "Planning").
//! What a candidate is (a configuration measured by a tracker, an image
//! of a board) only changes its block.

use nalgebra::DMatrix;
use rand::seq::SliceRandom;

use super::{Criterion, o1_gain, o1_objective};

/// Candidates to choose from.
pub(crate) struct Candidates<'a> {
    /// Each candidate's weighted regressor rows on the identifiable
    /// unknowns (k x p, the same k for all; zero rows are allowed).
    pub blocks: Vec<DMatrix<f64>>,
    /// `A`, such that `tr(M^-1 A)` is the mean predicted position variance
    /// of the calibrated tool point over held-out configurations (p x p).
    pub a: DMatrix<f64>,
    /// Whether two candidates are near-duplicates (one adds nothing new
    /// where the other is chosen).
    pub near: &'a (dyn Fn(usize, usize) -> bool + Sync),
    /// The weak prior that keeps the information invertible before the
    /// unknowns are determined.
    pub prior: Prior,
    /// Where the chosen configurations may move off the candidates.
    pub refine: Option<Refine<'a>>,
    /// Whether to compute [`Design::bound`].
    pub bound: bool,
}

/// How chosen configurations move off the candidates.
pub(crate) struct Refine<'a> {
    /// Each candidate's configuration.
    pub configs: &'a [Vec<f64>],
    /// The block of a configuration, `None` where it may not be measured
    /// (outside the limits less the margin, the box, the line of sight).
    pub block: &'a dyn Fn(&[f64]) -> Option<DMatrix<f64>>,
    /// Whether two configurations are near-duplicates.
    pub near: &'a dyn Fn(&[f64], &[f64]) -> bool,
}

/// A millionth of one average candidate's information: on every unknown
/// alike, or on each its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Prior {
    /// The mean over all unknowns: where they share a scale (a tracker's
    /// metres and radians at about a metre's lever).
    Mean,
    /// Each unknown's own: where their information differs by orders of
    /// magnitude (a focal length's pixels against a link's metres, 1e7
    /// apart; the mean made the intrinsics look known and the plan
    /// predicted a fixed camera 4 times too well).
    PerUnknown,
}

/// A design: the chosen candidates in order, and the predicted RMS
/// position uncertainty after the first 1, 2, ... of them and after as
/// many random candidates (up to three times as many).
pub(crate) struct Design {
    pub chosen: Vec<usize>,
    /// Where a chosen configuration was moved off its candidate (in
    /// `chosen`'s order), if it was.
    pub moved: Vec<Option<Vec<f64>>>,
    pub planned: Vec<f64>,
    pub random: Vec<f64>,
    /// The fewest of the chosen, in order, whose information (without the
    /// prior) determines every unknown.
    pub determined: Option<usize>,
    /// A lower bound of the predicted RMS position uncertainty of any n
    /// candidates (repeats allowed), where asked for.
    pub bound: Option<f64>,
}

impl Design {
    /// The plan of this design over the candidates `configs` (the moved
    /// configurations where they were moved), `identifiable` the names of
    /// the unknowns it identifies.
    pub fn into_plan(self, configs: &[Vec<f64>], identifiable: Vec<String>) -> super::Plan {
        super::Plan {
            configs: self
                .chosen
                .iter()
                .zip(self.moved)
                .map(|(&i, m)| m.unwrap_or_else(|| configs[i].clone()))
                .collect(),
            identifiable,
            planned: self.planned,
            random: self.random,
            labels: Vec::new(),
            determined: self.determined,
            bound: self.bound,
            candidates: configs.len(),
        }
    }
}

/// A lower bound of `min tr(M^-1 A)` over designs of total weight 1 on the
/// candidates (`all_t`: their blocks transposed side by side, `k` columns
/// each), so that no n of them predict less than the bound over n: the
/// convex approximate design problem (L-optimality), solved by the
/// multiplicative algorithm `w_i <- w_i sqrt(d_i / phi)` with `d_i = tr(B_i
/// M^-1 A M^-1 B_i^T)`, `phi = sum w_i d_i = tr(M^-1 A)`, and bounded by
/// convexity: `phi* >= 2 phi(w) - max_i d_i(w)` at every iterate.
fn accuracy_bound(all_t: &DMatrix<f64>, k: usize, a: &DMatrix<f64>) -> f64 {
    let n = all_t.ncols() / k.max(1);
    let mut w = vec![1.0 / n as f64; n];
    let mut best = 0.0f64;
    for _ in 0..500 {
        let mut scaled = all_t.clone();
        for (i, wi) in w.iter().enumerate() {
            scaled.columns_mut(i * k, k).scale_mut(wi.sqrt());
        }
        let m = &scaled * scaled.transpose();
        let Some(minv) = m.cholesky().map(|c| c.inverse()) else {
            return 0.0;
        };
        let g = &minv * a * &minv;
        let phi = (&minv * a).trace();
        let ga = &g * all_t;
        let d: Vec<f64> = (0..n)
            .map(|i| (0..k).map(|r| ga.column(i * k + r).dot(&all_t.column(i * k + r))).sum())
            .collect();
        let dmax = d.iter().copied().fold(0.0, f64::max);
        best = best.max(2.0 * phi - dmax);
        if dmax <= phi * (1.0 + 1e-4) {
            break;
        }
        for (wi, di) in w.iter_mut().zip(&d) {
            *wi *= (di / phi).max(0.0).sqrt();
        }
        let total: f64 = w.iter().sum();
        w.iter_mut().for_each(|v| *v /= total);
    }
    best
}

/// Passes of the exchange after the greedy design.
pub(super) const EXCHANGE_PASSES: usize = 1;

/// Greedy sequential design, then one exchange pass: each step adds the
/// candidate that most improves the criterion (rank-k updates of the
/// information matrix, a weak prior keeping it invertible before the
/// parameters are determined), skipping near-duplicates; then each chosen
/// one is replaced by the candidate that best completes the others where
/// that lowers the criterion. The accuracy criterion also starts from the
/// D-optimal design and keeps the better. `rng` orders the random
/// comparison.
pub(crate) fn design(c: &Candidates, n: usize, criterion: Criterion, rng: &mut impl rand::Rng) -> Design {
    let blocks = &c.blocks;
    let a = &c.a;
    let pk = a.nrows();
    let k = blocks.first().map_or(0, |b| b.nrows());
    let prior = match c.prior {
        Prior::Mean => {
            let mean_info = blocks.iter().map(|b| b.norm_squared()).sum::<f64>() / (blocks.len() * pk) as f64;
            DMatrix::identity(pk, pk) * (1e-6 * mean_info)
        }
        Prior::PerUnknown => {
            let mut prior = DMatrix::zeros(pk, pk);
            for col in 0..pk {
                let mean = blocks.iter().map(|b| b.column(col).norm_squared()).sum::<f64>() / blocks.len() as f64;
                prior[(col, col)] = 1e-6 * mean;
            }
            prior
        }
    };
    let variance = |m: &DMatrix<f64>| -> f64 {
        m.clone()
            .cholesky()
            .map_or(f64::INFINITY, |ch| (ch.inverse() * a).trace())
    };
    // Every block transposed, side by side (p x rows): candidate i's rows
    // are columns i k .. (i + 1) k.
    let mut all_t = DMatrix::zeros(pk, blocks.len() * k);
    for (i, b) in blocks.iter().enumerate() {
        all_t.columns_mut(i * k, k).copy_from(&b.transpose());
    }
    // The best candidate to add to information `m`: each candidate's gain,
    // on two threads (halves of the candidates); `skip` are the chosen ones
    // (never taken again, nor their near-duplicates).
    let best_added = |m: &DMatrix<f64>, skip: &[usize], crit: Criterion| -> Option<(usize, f64)> {
        let minv = m.clone().cholesky().map(|ch| ch.inverse())?;
        let g = &minv * a * &minv;
        let score = |range: std::ops::Range<usize>| -> Option<(usize, f64)> {
            // The products with M^-1 and G of all the range's blocks at
            // once (two large products instead of one small one per block).
            let cols = all_t.columns(range.start * k, range.len() * k);
            let cm = &minv * cols;
            let gm = (crit == Criterion::Accuracy).then(|| &g * cols);
            let mut best: Option<(usize, f64)> = None;
            for (at, i) in range.enumerate() {
                if skip.iter().any(|&s| s == i || (c.near)(s, i)) {
                    continue;
                }
                let o = at * k;
                // S = I + B M^-1 B^T.
                let s = DMatrix::from_fn(k, k, |r, q| {
                    f64::from(u8::from(r == q)) + cm.column(o + r).dot(&cols.column(o + q))
                });
                let gain = match (&gm, crit) {
                    // T = B G B^T; the gain is tr(S^-1 T).
                    (Some(gm), _) => {
                        let t = DMatrix::from_fn(k, k, |r, q| gm.column(o + r).dot(&cols.column(o + q)));
                        s.cholesky().map_or(0.0, |ch| ch.solve(&t).trace())
                    }
                    (None, Criterion::O1) => {
                        let b2 = (0..pk).map(|col| (0..k).map(|r| cols[(col, o + r)].powi(2)).sum::<f64>());
                        o1_gain(s.determinant().ln(), b2, m.diagonal().iter().copied())
                    }
                    (None, _) => s.determinant().ln(),
                };
                if best.is_none_or(|(_, v)| gain > v) {
                    best = Some((i, gain));
                }
            }
            best
        };
        let half = blocks.len() / 2;
        let (lo, hi) = std::thread::scope(|sc| {
            let t = sc.spawn(|| score(half..blocks.len()));
            (score(0..half), t.join().expect("a planning thread panicked"))
        });
        // The lower index wins a tie, as one thread would choose.
        match (lo, hi) {
            (Some(x), Some(y)) => Some(if y.1 > x.1 { y } else { x }),
            (x, y) => x.or(y),
        }
    };
    let info = |i: usize| blocks[i].transpose() * &blocks[i];
    // The greedy sequence.
    let greedy = |crit: Criterion| -> (Vec<usize>, DMatrix<f64>) {
        let mut m = prior.clone();
        let mut chosen: Vec<usize> = Vec::with_capacity(n);
        for _ in 0..n {
            let Some((i, _)) = best_added(&m, &chosen, crit) else {
                break;
            };
            chosen.push(i);
            m += info(i);
        }
        (chosen, m)
    };
    // Exchange (Fedorov): each chosen candidate in turn is replaced by the
    // one that best completes the others, where that lowers the criterion;
    // the greedy start cannot undo an early choice.
    let objective = |m: &DMatrix<f64>, crit: Criterion| match crit {
        Criterion::Accuracy => variance(m),
        Criterion::D => -m.clone().cholesky().map_or(f64::NEG_INFINITY, |ch| ch.ln_determinant()),
        Criterion::O1 => o1_objective(m),
    };
    let exchange = |chosen: &mut Vec<usize>, m: &mut DMatrix<f64>, crit: Criterion| {
        for _pass in 0..EXCHANGE_PASSES {
            let mut improved = false;
            for slot in 0..chosen.len() {
                let i = chosen[slot];
                let without = &*m - info(i);
                let others: Vec<usize> = chosen.iter().copied().filter(|&o| o != i).collect();
                let Some((j, _)) = best_added(&without, &others, crit) else {
                    continue;
                };
                if j == i {
                    continue;
                }
                let swapped = &without + info(j);
                if objective(&swapped, crit) < objective(m, crit) * (1.0 - 1e-9) {
                    chosen[slot] = j;
                    *m = swapped;
                    improved = true;
                }
            }
            if !improved {
                break;
            }
        }
    };
    let (mut chosen, mut m) = greedy(criterion);
    exchange(&mut chosen, &mut m, criterion);
    // The accuracy criterion's greedy start is a heuristic: on few poses it
    // can end above the D-optimal design by its own measure (Stanford, 10
    // positions: 0.1413 mm predicted against 0.1190). A second start from
    // the D-optimal design, exchanged on accuracy; the better is kept.
    if criterion == Criterion::Accuracy {
        let (mut c2, mut m2) = greedy(Criterion::D);
        exchange(&mut c2, &mut m2, Criterion::D);
        exchange(&mut c2, &mut m2, Criterion::Accuracy);
        if variance(&m2) < variance(&m) {
            chosen = c2;
        }
    }
    // The chosen blocks, moved off the candidates where a refinement is given.
    let mut chosen_blocks: Vec<DMatrix<f64>> = chosen.iter().map(|&i| blocks[i].clone()).collect();
    let mut moved: Vec<Option<Vec<f64>>> = vec![None; chosen.len()];
    if let Some(rf) = &c.refine {
        refine(rf, &chosen, &mut chosen_blocks, &mut moved, &prior, &|m| {
            objective(m, criterion)
        });
    }
    // The predicted accuracy after the first 1, 2, ... of them, and where
    // their information alone first determines the unknowns.
    let mut mp = prior.clone();
    let mut determined = None;
    let planned: Vec<f64> = chosen_blocks
        .iter()
        .enumerate()
        .map(|(at, b)| {
            mp += b.transpose() * b;
            if determined.is_none() && (at + 1) * k >= pk && full_rank(&(&mp - &prior)) {
                determined = Some(at + 1);
            }
            variance(&mp).sqrt()
        })
        .collect();
    // Random candidates for comparison: up to three times as many.
    let mut order: Vec<usize> = (0..blocks.len()).collect();
    order.shuffle(rng);
    let mut mr = prior;
    let random = order
        .iter()
        .take(3 * n)
        .map(|&i| {
            mr += info(i);
            variance(&mr).sqrt()
        })
        .collect();
    let bound = c.bound.then(|| accuracy_bound(&all_t, k, a) / n as f64).map(f64::sqrt);
    Design {
        chosen,
        moved,
        bound,
        planned,
        random,
        determined,
    }
}

/// Moves each chosen configuration, one joint at a time by steps of 0.2,
/// 0.1, 0.05 and 0.025 (rad or m) either way, where the criterion
/// improves: the candidates are a sample, the best configuration is
/// between them.
fn refine(
    rf: &Refine,
    chosen: &[usize],
    blocks: &mut [DMatrix<f64>],
    moved: &mut [Option<Vec<f64>>],
    prior: &DMatrix<f64>,
    objective: &dyn Fn(&DMatrix<f64>) -> f64,
) {
    let total = |blocks: &[DMatrix<f64>]| blocks.iter().fold(prior.clone(), |m, b| m + b.transpose() * b);
    let mut qs: Vec<Vec<f64>> = chosen.iter().map(|&i| rf.configs[i].clone()).collect();
    let mut m = total(blocks);
    let mut best = objective(&m);
    for step in [0.2, 0.1, 0.05, 0.025] {
        for slot in 0..qs.len() {
            for joint in 0..qs[slot].len() {
                for sign in [1.0, -1.0] {
                    let mut q = qs[slot].clone();
                    q[joint] += sign * step;
                    if qs.iter().enumerate().any(|(o, x)| o != slot && (rf.near)(x, &q)) {
                        continue;
                    }
                    let Some(b) = (rf.block)(&q) else {
                        continue;
                    };
                    let m2 = &m - blocks[slot].transpose() * &blocks[slot] + b.transpose() * &b;
                    let v = objective(&m2);
                    if v < best * (1.0 - 1e-9) {
                        (qs[slot], blocks[slot], m, best) = (q, b, m2, v);
                        moved[slot] = Some(qs[slot].clone());
                        break;
                    }
                }
            }
        }
        // Sums and differences drift: start each step size afresh.
        m = total(blocks);
        best = objective(&m);
    }
}

/// Whether information `m` determines every unknown: its smallest
/// eigenvalue, scaled to a unit diagonal (any unit counts alike), above
/// round-off.
fn full_rank(m: &DMatrix<f64>) -> bool {
    let d: Vec<f64> = m.diagonal().iter().map(|v| v.max(0.0).sqrt()).collect();
    if d.contains(&0.0) {
        return false;
    }
    let s = DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] / (d[i] * d[j]));
    s.symmetric_eigenvalues().min() > 1e-10
}
