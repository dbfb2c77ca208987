//! The inducing-point separation prior of the paper (eq. 6), measured in the kernel's metric and
//! anchored to the latent prior.
//!
//! p(U | θ_U, β_U) ∝ N(√D(U, θ_U) | 0, β_U⁻¹) · Π_i N(u_i | 0, I) with
//! D(U, θ_U) = Σ_{i≠j} k_u(u_i, u_j; θ_U) and k_u(a, b) = exp(−‖(a − b)/ℓ‖² / (2θ_U²)), ℓ the
//! GP's ARD lengthscales, so
//!
//! log p(U) = −½ β_U D(U) − ½ Σ_i ‖u_i‖² + const.
//!
//! D is large when inducing points crowd together and vanishes as they separate, so the prior
//! pushes them apart and each becomes a cluster centre. Two departures from the paper's raw
//! latent distance, both a modelling decision written down (docs/notebook.md, "Why inducing
//! points leave the rows") before it was measured:
//! - distances are in lengthscales, the units in which the GP tells two inputs apart: along a
//!   dimension ARD switched off, points the GP cannot distinguish count as crowded however far
//!   apart they sit there (in raw units the prior "separated" them along it, leaving K_uu with a
//!   condition number of 10⁸);
//! - each inducing point also has the rows' own latent prior N(0, I), so a point the data do not
//!   hold is drawn back among the rows instead of staying where the repulsion pushed it.
//!
//! The lengthscales enter the prior, so it has a gradient in them: crowding is relieved by
//! shorter lengthscales as well as by moving points, and the fit optimises one objective.
//! The constant (which depends on β_U only) is dropped throughout.

use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

/// Strength β_U and RBF width θ_U (in lengthscales) of the separation prior.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeparationPrior {
    pub beta: f64,
    pub width: f64,
}

impl Default for SeparationPrior {
    /// β_U = 10, θ_U = 0.5: the strength and width used for Fig. 1 (docs/method.md, "Separation
    /// prior"). θ_U = 0.5 asks inducing points to be half a lengthscale apart or more, where the
    /// GP's correlation between them has fallen below 0.9.
    fn default() -> Self {
        Self {
            beta: 10.0,
            width: 0.5,
        }
    }
}

/// log p(U) and its gradients with respect to U (M×Q) and the lengthscales.
pub struct PriorValue {
    pub value: f64,
    pub z: Mat<f64>,
    pub lengthscales: Vec<f64>,
}

impl SeparationPrior {
    /// D(U, θ_U) = Σ_{i≠j} k_u(u_i, u_j), distances in `lengthscales`.
    pub fn crowding(&self, z: MatRef<'_, f64>, lengthscales: &[f64]) -> f64 {
        let mut d = 0.0;
        self.pairs(z, lengthscales, |_, _, k| d += 2.0 * k);
        d
    }

    /// log p(U) up to its constant.
    pub fn log_prior(&self, z: MatRef<'_, f64>, lengthscales: &[f64]) -> f64 {
        -0.5 * self.beta * self.crowding(z, lengthscales) - 0.5 * squared_norm(z)
    }

    /// log p(U) up to its constant, and its gradients:
    /// ∂/∂u_ia = (β_U/θ_U²) Σ_{j≠i} k_u(u_i, u_j)(u_ia − u_ja)/ℓ_a² − u_ia and
    /// ∂/∂ℓ_a = −(β_U/θ_U²) Σ_{i<j} k_u(u_i, u_j)(u_ia − u_ja)²/ℓ_a³.
    pub fn value_and_gradient(&self, z: MatRef<'_, f64>, lengthscales: &[f64]) -> PriorValue {
        let (m, q) = (z.nrows(), z.ncols());
        let t2 = self.width * self.width;
        let mut gz = Mat::from_fn(m, q, |i, a| -z[(i, a)]);
        let mut gl = vec![0.0; q];
        let mut d = 0.0;
        self.pairs(z, lengthscales, |i, j, k| {
            d += 2.0 * k;
            let c = self.beta * k / t2;
            for (a, l) in lengthscales.iter().enumerate() {
                let diff = z[(i, a)] - z[(j, a)];
                gz[(i, a)] += c * diff / (l * l);
                gz[(j, a)] -= c * diff / (l * l);
                gl[a] -= c * diff * diff / (l * l * l);
            }
        });
        PriorValue {
            value: -0.5 * self.beta * d - 0.5 * squared_norm(z),
            z: gz,
            lengthscales: gl,
        }
    }

    /// Calls `f(i, j, k_u(u_i, u_j))` for every pair i < j.
    fn pairs(
        &self,
        z: MatRef<'_, f64>,
        lengthscales: &[f64],
        mut f: impl FnMut(usize, usize, f64),
    ) {
        let t2 = self.width * self.width;
        for i in 0..z.nrows() {
            for j in (i + 1)..z.nrows() {
                let r2: f64 = lengthscales
                    .iter()
                    .enumerate()
                    .map(|(a, l)| ((z[(i, a)] - z[(j, a)]) / l).powi(2))
                    .sum();
                f(i, j, (-0.5 * r2 / t2).exp());
            }
        }
    }
}

fn squared_norm(z: MatRef<'_, f64>) -> f64 {
    (0..z.nrows())
        .flat_map(|i| (0..z.ncols()).map(move |a| (i, a)))
        .map(|(i, a)| z[(i, a)] * z[(i, a)])
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_matches_the_definition_and_gradients_match_finite_differences() {
        let prior = SeparationPrior {
            beta: 3.0,
            width: 0.7,
        };
        let z = Mat::from_fn(5, 2, |i, k| ((3 * i + k) as f64 * 0.9).sin());
        let ell = [0.8, 1.7];
        let mut d = 0.0;
        let mut norm = 0.0;
        for i in 0..5 {
            for a in 0..2 {
                norm += z[(i, a)] * z[(i, a)];
            }
            for j in 0..5 {
                if i != j {
                    let r2: f64 = (0..2)
                        .map(|k| ((z[(i, k)] - z[(j, k)]) / ell[k]).powi(2))
                        .sum();
                    d += (-r2 / (2.0 * 0.49)).exp();
                }
            }
        }
        let g = prior.value_and_gradient(z.as_ref(), &ell);
        assert!((g.value + 1.5 * d + 0.5 * norm).abs() < 1e-12);
        assert!((prior.crowding(z.as_ref(), &ell) - d).abs() < 1e-12);
        assert!((prior.log_prior(z.as_ref(), &ell) - g.value).abs() < 1e-12);
        let h = 1e-5;
        let close =
            |fd: f64, an: f64| assert!((fd - an).abs() < 1e-8 * fd.abs().max(1.0), "{fd} vs {an}");
        for i in 0..5 {
            for k in 0..2 {
                let mut a = z.clone();
                a[(i, k)] += h;
                let mut b = z.clone();
                b[(i, k)] -= h;
                let fd = (prior.log_prior(a.as_ref(), &ell) - prior.log_prior(b.as_ref(), &ell))
                    / (2.0 * h);
                close(fd, g.z[(i, k)]);
            }
        }
        for k in 0..2 {
            let (mut a, mut b) = (ell, ell);
            a[k] += h;
            b[k] -= h;
            let fd =
                (prior.log_prior(z.as_ref(), &a) - prior.log_prior(z.as_ref(), &b)) / (2.0 * h);
            close(fd, g.lengthscales[k]);
        }
    }

    #[test]
    fn separating_the_points_raises_the_prior() {
        let prior = SeparationPrior::default();
        let near = Mat::from_fn(3, 1, |i, _| 0.1 * i as f64);
        let far = Mat::from_fn(3, 1, |i, _| 2.0 * i as f64 - 2.0);
        assert!(prior.log_prior(far.as_ref(), &[1.0]) > prior.log_prior(near.as_ref(), &[1.0]));
    }

    #[test]
    fn points_a_switched_off_dimension_cannot_tell_apart_are_crowded() {
        // Far apart along dimension 2, whose lengthscale is 200: the GP sees one input.
        let z = Mat::from_fn(2, 2, |i, a| if a == 1 { 3.0 * i as f64 } else { 0.0 });
        let prior = SeparationPrior::default();
        assert!(prior.crowding(z.as_ref(), &[1.0, 200.0]) > 1.99);
        assert!(prior.crowding(z.as_ref(), &[1.0, 1.0]) < 1e-6);
    }

    #[test]
    fn a_point_beyond_the_rows_is_drawn_back() {
        // Alone (nothing to repel it), an inducing point at u = 6 is pulled towards 0.
        let z = Mat::from_fn(1, 1, |_, _| 6.0);
        let g = SeparationPrior::default().value_and_gradient(z.as_ref(), &[1.0]);
        assert!((g.z[(0, 0)] + 6.0).abs() < 1e-12);
    }
}
