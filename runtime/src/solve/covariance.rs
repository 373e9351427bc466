//! The covariance of the estimated unknowns from the final factor, its
//! marginals, standard deviations, correlations and Mahalanobis distances.
use nalgebra::{DMatrix, DVector};

/// The covariance `s^2 (R^T R)^-1` of the estimated unknowns, from the
/// final factor R and the a posteriori variance factor `s^2`.
#[derive(Clone, Debug, PartialEq)]
pub struct Covariance {
    /// The entries of the full vector it covers, in its row order.
    pub index: Vec<usize>,
    /// The matrix.
    pub matrix: DMatrix<f64>,
}

impl Covariance {
    /// From the factor over the unknowns `index`; `None` where R is singular.
    pub fn from_factor(r: &DMatrix<f64>, variance_factor: f64, index: &[usize]) -> Option<Covariance> {
        let rinv = r.clone().try_inverse()?;
        Some(Covariance {
            index: index.to_vec(),
            matrix: &rinv * rinv.transpose() * variance_factor,
        })
    }

    /// The marginal covariance of the covered entries `keep` accepts (a
    /// principal submatrix); `None` when it accepts none.
    pub fn restricted(&self, keep: impl Fn(usize) -> bool) -> Option<Covariance> {
        let rows: Vec<usize> = (0..self.index.len()).filter(|&a| keep(self.index[a])).collect();
        (!rows.is_empty()).then(|| Covariance {
            index: rows.iter().map(|&a| self.index[a]).collect(),
            matrix: DMatrix::from_fn(rows.len(), rows.len(), |i, j| self.matrix[(rows[i], rows[j])]),
        })
    }

    /// Standard deviations over a full vector of `n` (`None` where not covered).
    pub fn std(&self, n: usize) -> Vec<Option<f64>> {
        let mut std = vec![None; n];
        for (a, &k) in self.index.iter().enumerate() {
            std[k] = Some(self.matrix[(a, a)].max(0.0).sqrt());
        }
        std
    }

    /// Correlation of rows `a` and `b`.
    pub fn correlation(&self, a: usize, b: usize) -> f64 {
        self.matrix[(a, b)] / (self.matrix[(a, a)] * self.matrix[(b, b)]).sqrt()
    }

    /// `d^T C^-1 d` of a full-length difference `delta` (its covered
    /// entries): chi-square with as many degrees of freedom as unknowns when
    /// the covariance is right. `None` where C is not positive definite.
    pub fn mahalanobis_sq(&self, delta: &[f64]) -> Option<f64> {
        let d = DVector::from_iterator(self.index.len(), self.index.iter().map(|&k| delta[k]));
        let c = self.matrix.clone().cholesky()?;
        Some(d.dot(&c.solve(&d)))
    }
}

/// Standard deviations over a full vector of `n` from a covariance, all
/// `None` without one.
pub fn standard_deviations(covariance: Option<&Covariance>, n: usize) -> Vec<Option<f64>> {
    covariance.map_or_else(|| vec![None; n], |c| c.std(n))
}
