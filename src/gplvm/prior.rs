//! The inducing-point separation prior of the paper (eq. 6).
//!
//! p(U | θ_U, β_U) = N(√D(U, θ_U) | 0, β_U⁻¹) with D(U, θ_U) = Σ_{i≠j} k_u(u_i, u_j; θ_U) and
//! k_u(a, b) = exp(−‖a − b‖² / (2θ_U²)), so log p(U) = −½ β_U D(U) + const. D is large when
//! inducing points crowd together and vanishes as they separate, so the prior pushes them apart
//! and each becomes a cluster centre. The constant ½ log(β_U / 2π) is dropped throughout.

use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

/// Strength β_U and RBF width θ_U (latent units) of the separation prior.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeparationPrior {
    pub beta: f64,
    pub width: f64,
}

impl Default for SeparationPrior {
    /// β_U = 10, θ_U = 0.5: the strength and width used for Fig. 1 (docs/method.md, "Separation
    /// prior"). The latent space has a unit normal prior, so θ_U = 0.5 asks inducing points to be
    /// a good fraction of a standard deviation apart.
    fn default() -> Self {
        Self {
            beta: 10.0,
            width: 0.5,
        }
    }
}

impl SeparationPrior {
    /// D(U, θ_U) = Σ_{i≠j} k_u(u_i, u_j).
    pub fn crowding(&self, z: MatRef<'_, f64>) -> f64 {
        self.value_and_gradient(z).0 / (-0.5 * self.beta)
    }

    /// log p(U) up to its constant.
    pub fn log_prior(&self, z: MatRef<'_, f64>) -> f64 {
        self.value_and_gradient(z).0
    }

    /// log p(U) up to its constant, and its gradient with respect to U (M×Q):
    /// ∂/∂u_i = (β_U/θ_U²) Σ_{j≠i} k_u(u_i, u_j)(u_i − u_j).
    pub fn value_and_gradient(&self, z: MatRef<'_, f64>) -> (f64, Mat<f64>) {
        let (m, q) = (z.nrows(), z.ncols());
        let t2 = self.width * self.width;
        let mut grad = Mat::<f64>::zeros(m, q);
        let mut d = 0.0;
        for i in 0..m {
            for j in (i + 1)..m {
                let r2: f64 = (0..q).map(|k| (z[(i, k)] - z[(j, k)]).powi(2)).sum();
                let k = (-0.5 * r2 / t2).exp();
                d += 2.0 * k;
                let c = self.beta * k / t2;
                for a in 0..q {
                    let diff = z[(i, a)] - z[(j, a)];
                    grad[(i, a)] += c * diff;
                    grad[(j, a)] -= c * diff;
                }
            }
        }
        (-0.5 * self.beta * d, grad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_matches_the_definition_and_gradient_matches_finite_differences() {
        let prior = SeparationPrior {
            beta: 3.0,
            width: 0.7,
        };
        let z = Mat::from_fn(5, 2, |i, k| ((3 * i + k) as f64 * 0.9).sin());
        let mut d = 0.0;
        for i in 0..5 {
            for j in 0..5 {
                if i != j {
                    let r2: f64 = (0..2).map(|k| (z[(i, k)] - z[(j, k)]).powi(2)).sum();
                    d += (-r2 / (2.0 * 0.49)).exp();
                }
            }
        }
        let (v, g) = prior.value_and_gradient(z.as_ref());
        assert!((v + 1.5 * d).abs() < 1e-12);
        assert!((prior.crowding(z.as_ref()) - d).abs() < 1e-12);
        for i in 0..5 {
            for k in 0..2 {
                let h = 1e-5;
                let mut a = z.clone();
                a[(i, k)] += h;
                let mut b = z.clone();
                b[(i, k)] -= h;
                let fd = (prior.log_prior(a.as_ref()) - prior.log_prior(b.as_ref())) / (2.0 * h);
                assert!(
                    (fd - g[(i, k)]).abs() < 1e-8 * fd.abs().max(1.0),
                    "{fd} vs {}",
                    g[(i, k)]
                );
            }
        }
    }

    #[test]
    fn separating_the_points_raises_the_prior() {
        let prior = SeparationPrior::default();
        let near = Mat::from_fn(3, 1, |i, _| 0.1 * i as f64);
        let far = Mat::from_fn(3, 1, |i, _| 2.0 * i as f64);
        assert!(prior.log_prior(far.as_ref()) > prior.log_prior(near.as_ref()));
    }
}
