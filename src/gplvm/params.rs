//! The free parameters of a Bayesian GP-LVM, in their natural (constrained) space.

use faer::Mat;
use serde::{Deserialize, Serialize};

/// Variational posterior q(X), inducing inputs and ARD RBF / Gaussian-noise hyperparameters.
///
/// The same struct carries gradients (∂bound/∂parameter, field by field). The JSON keys are the
/// ones GPy users know: `x_mean`, `x_var`, `z`, `kernel_variance`, `lengthscales`,
/// `noise_variance`, matrices as lists of rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Means μ of q(X) (N×Q).
    #[serde(with = "crate::serde_mat")]
    pub x_mean: Mat<f64>,
    /// Diagonal variances S of q(X) (N×Q).
    #[serde(with = "crate::serde_mat")]
    pub x_var: Mat<f64>,
    /// Inducing inputs Z (M×Q), the paper's U.
    #[serde(with = "crate::serde_mat")]
    pub z: Mat<f64>,
    /// RBF signal variance σ_f².
    pub kernel_variance: f64,
    /// ARD lengthscales ℓ_1..ℓ_Q.
    pub lengthscales: Vec<f64>,
    /// Gaussian noise variance σ².
    pub noise_variance: f64,
}

impl Params {
    /// Number of data rows N.
    pub fn n(&self) -> usize {
        self.x_mean.nrows()
    }
    /// Latent dimension Q.
    pub fn q(&self) -> usize {
        self.x_mean.ncols()
    }
    /// Number of inducing points M.
    pub fn m(&self) -> usize {
        self.z.nrows()
    }

    /// Checks that shapes agree and every value is finite (and positive where it must be);
    /// the message names the offending key.
    pub fn validate(&self) -> Result<(), String> {
        let (n, q) = (self.n(), self.q());
        if q == 0 {
            return Err("x_mean has no columns (latent dimension Q = 0)".into());
        }
        if self.x_var.nrows() != n || self.x_var.ncols() != q {
            return Err(format!(
                "x_var is {}×{} but x_mean is {n}×{q}",
                self.x_var.nrows(),
                self.x_var.ncols()
            ));
        }
        if self.z.ncols() != q || self.m() == 0 {
            return Err(format!(
                "z is {}×{} but must be M×{q} with M ≥ 1",
                self.z.nrows(),
                self.z.ncols()
            ));
        }
        if self.lengthscales.len() != q {
            return Err(format!(
                "lengthscales has {} values but Q = {q}",
                self.lengthscales.len()
            ));
        }
        let finite = |name: &str, m: &Mat<f64>| -> Result<(), String> {
            for j in 0..m.ncols() {
                for i in 0..m.nrows() {
                    if !m[(i, j)].is_finite() {
                        return Err(format!("{name}[{i}][{j}] is {}", m[(i, j)]));
                    }
                }
            }
            Ok(())
        };
        finite("x_mean", &self.x_mean)?;
        finite("z", &self.z)?;
        for j in 0..q {
            for i in 0..n {
                let s = self.x_var[(i, j)];
                if !(s.is_finite() && s > 0.0) {
                    return Err(format!("x_var[{i}][{j}] is {s}; variances must be > 0"));
                }
            }
        }
        let positive = [
            ("kernel_variance", self.kernel_variance),
            ("noise_variance", self.noise_variance),
        ];
        for (name, v) in positive
            .into_iter()
            .chain(self.lengthscales.iter().map(|&l| ("lengthscales", l)))
        {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} is {v}; it must be a positive number"));
            }
        }
        Ok(())
    }
}
