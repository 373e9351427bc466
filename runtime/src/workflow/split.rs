//! Whole items (groups, images) held out and cross-validated: one seeded
//! order serves the held-out split and the folds.

use rand::SeedableRng;
use rand::seq::SliceRandom;

use super::{Error, Request};

/// The items in the seeded shuffled order and how many of its first are
/// held out by `request.holdout`, leaving at least `keep` to fit.
pub(super) fn holdout_split(
    request: &Request,
    n: usize,
    what: &str,
    keep: usize,
) -> Result<(Vec<usize>, usize), Error> {
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(request.seed));
    if request.holdout == 0.0 {
        return Ok((order, 0));
    }
    if n <= keep {
        return Err(Error::Input(format!(
            "--holdout holds out whole {what}: {} has {n}, at least {} are needed",
            request.data.display(),
            keep + 1
        )));
    }
    let n_test = ((request.holdout * n as f64).round() as usize).clamp(1, n - keep);
    Ok((order, n_test))
}

/// `k` where K-fold cross-validation over `n` items (`what`) can run:
/// between 2 and `n`.
pub(super) fn fold_count(k: usize, n: usize, what: &str) -> Result<usize, Error> {
    if k < 2 || k > n {
        return Err(Error::Input(format!(
            "--folds {k} must be between 2 and the number of {what} ({n})"
        )));
    }
    Ok(k)
}

/// A fold: the held-out items and the rest, both sorted.
type Fold = (Vec<usize>, Vec<usize>);

/// The `k` folds over `order` (every k-th item from the fold's offset),
/// each as (held, rest), both sorted; an error where `k` is not between 2
/// and the number of items.
pub(super) fn folds(order: &[usize], k: usize, what: &str) -> Result<Vec<Fold>, Error> {
    let n = order.len();
    fold_count(k, n, what)?;
    Ok((0..k)
        .map(|f| {
            let mut held: Vec<usize> = order.iter().copied().skip(f).step_by(k).collect();
            held.sort_unstable();
            let rest: Vec<usize> = (0..n).filter(|i| held.binary_search(i).is_err()).collect();
            (held, rest)
        })
        .collect())
}
