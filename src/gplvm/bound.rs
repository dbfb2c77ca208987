//! The variational lower bound of the Bayesian GP-LVM and its analytic gradient (Titsias &
//! Lawrence 2010, eq. 13, in the numerically stable form of GPy's `VarDTC`).
//!
//! With β = 1/σ², Kmm = K(Z,Z) + 1e-8 I = Lm Lmᵀ, A = β Lm⁻¹ ψ2 Lm⁻ᵀ, B = I + A = LB LBᵀ and
//! c = LB⁻¹ Lm⁻¹ ψ1ᵀ (βY):
//!
//! L = −½ND(log 2π − log β) − ½β tr(YᵀY) − ½D(βψ0 − tr A) − D Σ log diag LB + ½‖c‖² − KL(q‖p),
//! KL(q‖p) = ½ Σ (μ² + S − log S) − ½NQ for the standard normal prior p(X).
//!
//! The gradient is derived with G = (Kmm + βψ2)⁻¹ = RᵀR, R = LB⁻¹Lm⁻¹, and H_β = Rᵀc = βGψ1ᵀY:
//! ∂L/∂ψ0 = −½Dβ, ∂L/∂ψ1 = βY H_βᵀ, ∂L/∂ψ2 = ½Dβ(K⁻¹ − G) − ½β H_βH_βᵀ,
//! ∂L/∂Kmm = ½D(K⁻¹ − G) − ½Dβ K⁻¹ψ2K⁻¹ − ½H_βH_βᵀ, and ∂L/∂β in closed form below; these are
//! pushed through the ψ statistics ([`super::psi`]) and the kernel ([`super::kernel`]).

use super::kernel::{rbf, rbf_self_backward};
use super::params::Params;
use super::psi::{PsiInputs, PsiStats, psi_backward, psi_stats};
pub(super) use crate::linalg::mul;
use crate::linalg::{
    CholeskyError, frobenius_dot, jitchol, log_diag_sum, lower_inverse, solve_lower,
};
use faer::{Mat, MatRef};

/// Constant jitter on Kmm and floor on the noise variance, as GPy's `VarDTC.const_jitter`.
pub const CONST_JITTER: f64 = 1e-8;

/// Observed data Y (N×D) with its precomputed trace tr(YᵀY).
pub struct Observations {
    y: Mat<f64>,
    tr_yy: f64,
}

impl Observations {
    pub fn new(y: Mat<f64>) -> Self {
        let tr_yy = frobenius_dot(y.as_ref(), y.as_ref());
        Self { y, tr_yy }
    }
    pub fn y(&self) -> MatRef<'_, f64> {
        self.y.as_ref()
    }
    pub fn n(&self) -> usize {
        self.y.nrows()
    }
    pub fn d(&self) -> usize {
        self.y.ncols()
    }
}

/// The two parts of the bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// The collapsed sparse-GP likelihood term (everything in L but the KL).
    pub likelihood: f64,
    /// KL(q(X) ‖ p(X)).
    pub kl: f64,
}

impl Bound {
    /// The evidence lower bound L = likelihood − KL.
    pub fn elbo(&self) -> f64 {
        self.likelihood - self.kl
    }
}

/// The bound L at `p`.
pub fn bound(obs: &Observations, p: &Params) -> Result<Bound, CholeskyError> {
    evaluate(obs, p, false).map(|(b, _)| b)
}

/// The bound L at `p` and its gradient ∂L/∂(μ, S, Z, σ_f², ℓ, σ²) in the natural parameters.
pub fn bound_and_gradient(
    obs: &Observations,
    p: &Params,
) -> Result<(Bound, Params), CholeskyError> {
    evaluate(obs, p, true).map(|(b, g)| (b, g.expect("gradient requested")))
}

/// KL(q(X) ‖ N(0, I)) = ½ Σ (μ² + S − log S − 1) for q(X) = N(mean, diag var).
pub(super) fn kl_divergence(mean: MatRef<'_, f64>, var: MatRef<'_, f64>) -> f64 {
    let mut kl = 0.0;
    for j in 0..mean.ncols() {
        for i in 0..mean.nrows() {
            let (mu, s) = (mean[(i, j)], var[(i, j)]);
            kl += 0.5 * (mu * mu + s - s.ln() - 1.0);
        }
    }
    kl
}

/// Adds the gradient of −KL to gradients with respect to the mean and variance of q(X):
/// ∂/∂μ = −μ, ∂/∂S = −½(1 − 1/S).
pub(super) fn add_neg_kl_gradient(
    mean: MatRef<'_, f64>,
    var: MatRef<'_, f64>,
    dmean: &mut Mat<f64>,
    dvar: &mut Mat<f64>,
) {
    for j in 0..mean.ncols() {
        for i in 0..mean.nrows() {
            dmean[(i, j)] -= mean[(i, j)];
            dvar[(i, j)] -= 0.5 * (1.0 - 1.0 / var[(i, j)]);
        }
    }
}

/// The quantities of the collapsed bound shared by its value, its gradient and the posterior.
pub(super) struct Collapsed {
    pub st: PsiStats,
    pub kmm_raw: Mat<f64>,
    pub lm_inv: Mat<f64>,
    pub lb: Mat<f64>,
    /// R = LB⁻¹ Lm⁻¹, so that G = (Kmm + βψ2)⁻¹ = RᵀR.
    pub r: Mat<f64>,
    /// c = β R ψ1ᵀ Y (M×D).
    pub c: Mat<f64>,
    pub beta: f64,
    pub tr_a: f64,
}

impl Collapsed {
    pub fn new(obs: &Observations, p: &Params) -> Result<Self, CholeskyError> {
        let m = p.m();
        let beta = 1.0 / p.noise_variance.max(CONST_JITTER);
        let st = psi_stats(&psi_inputs(p));
        let kmm_raw = rbf(
            p.z.as_ref(),
            p.z.as_ref(),
            p.kernel_variance,
            &p.lengthscales,
        );
        let mut kmm = kmm_raw.clone();
        for i in 0..m {
            kmm[(i, i)] += CONST_JITTER;
        }
        let (lm, _) = jitchol(kmm.as_ref(), "Kmm")?;
        let lm_inv = lower_inverse(lm.as_ref());
        let a = mul(
            mul(lm_inv.as_ref(), st.psi2.as_ref()).as_ref(),
            lm_inv.transpose(),
        ) * beta;
        let tr_a: f64 = (0..m).map(|i| a[(i, i)]).sum();
        let mut b = a;
        for i in 0..m {
            b[(i, i)] += 1.0;
        }
        let (lb, _) = jitchol(b.as_ref(), "B = I + A")?;
        let mut r = lm_inv.clone();
        solve_lower(lb.as_ref(), r.as_mut());
        let f = mul(st.psi1.transpose(), obs.y());
        let c = mul(r.as_ref(), f.as_ref()) * beta;
        Ok(Self {
            st,
            kmm_raw,
            lm_inv,
            lb,
            r,
            c,
            beta,
            tr_a,
        })
    }

    /// H_β = Rᵀc = β G ψ1ᵀY (M×D): the posterior mean weights.
    pub fn mean_weights(&self) -> Mat<f64> {
        mul(self.r.transpose(), self.c.as_ref())
    }

    /// (K⁻¹ − G, K⁻¹) with G = RᵀR.
    pub fn precision_gap(&self) -> (Mat<f64>, Mat<f64>) {
        let kinv = mul(self.lm_inv.transpose(), self.lm_inv.as_ref());
        let ginv = mul(self.r.transpose(), self.r.as_ref());
        (&kinv - &ginv, kinv)
    }
}

/// The ψ inputs of a parameter set.
pub(super) fn psi_inputs(p: &Params) -> PsiInputs<'_> {
    PsiInputs {
        mean: p.x_mean.as_ref(),
        var: p.x_var.as_ref(),
        z: p.z.as_ref(),
        kernel_variance: p.kernel_variance,
        lengthscales: &p.lengthscales,
    }
}

fn evaluate(
    obs: &Observations,
    p: &Params,
    want_grad: bool,
) -> Result<(Bound, Option<Params>), CholeskyError> {
    let (n, d) = (obs.n() as f64, obs.d() as f64);
    let mut col = Collapsed::new(obs, p)?;
    let (beta, st) = (col.beta, &col.st);
    let data_fit = frobenius_dot(col.c.as_ref(), col.c.as_ref());
    let likelihood = -0.5 * n * d * ((2.0 * std::f64::consts::PI).ln() - beta.ln())
        - 0.5 * beta * obs.tr_yy
        - 0.5 * d * (beta * st.psi0 - col.tr_a)
        - d * log_diag_sum(col.lb.as_ref())
        + 0.5 * data_fit;
    let value = Bound {
        likelihood,
        kl: kl_divergence(p.x_mean.as_ref(), p.x_var.as_ref()),
    };
    if !want_grad {
        return Ok((value, None));
    }

    let hb = col.mean_weights();
    let hh = mul(hb.as_ref(), hb.transpose());
    let (diff, kinv) = col.precision_gap();
    let dpsi0 = -0.5 * d * beta;
    let dpsi1 = mul(obs.y(), hb.transpose()) * beta;
    let dpsi2 = &diff * (0.5 * d * beta) - &hh * (0.5 * beta);
    let kpk = mul(mul(kinv.as_ref(), st.psi2.as_ref()).as_ref(), kinv.as_ref());
    let dkmm = &diff * (0.5 * d) - &kpk * (0.5 * d * beta) - &hh * 0.5;
    let psi2_hb = mul(st.psi2.as_ref(), hb.as_ref());
    let dbeta = 0.5 * n * d / beta - 0.5 * obs.tr_yy - 0.5 * d * st.psi0
        + 0.5 * d * frobenius_dot(diff.as_ref(), st.psi2.as_ref())
        + data_fit / beta
        - 0.5 * frobenius_dot(psi2_hb.as_ref(), hb.as_ref());

    let g = psi_backward(
        &psi_inputs(p),
        &mut col.st,
        dpsi0,
        dpsi1.as_ref(),
        dpsi2.as_ref(),
    );
    let (dz_k, dv_k, dell_k) = rbf_self_backward(
        p.z.as_ref(),
        col.kmm_raw.as_ref(),
        dkmm.as_ref(),
        p.kernel_variance,
        &p.lengthscales,
    );
    let mut x_mean = g.mean;
    let mut x_var = g.var;
    add_neg_kl_gradient(p.x_mean.as_ref(), p.x_var.as_ref(), &mut x_mean, &mut x_var);
    let noise_variance = if p.noise_variance > CONST_JITTER {
        -dbeta * beta * beta
    } else {
        0.0
    };
    let grad = Params {
        x_mean,
        x_var,
        z: g.z + dz_k,
        kernel_variance: g.kernel_variance + dv_k,
        lengthscales: g
            .lengthscales
            .iter()
            .zip(&dell_k)
            .map(|(a, b)| a + b)
            .collect(),
        noise_variance,
    };
    Ok((value, Some(grad)))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// A random but well-conditioned problem of the given size.
    pub(crate) fn problem(
        n: usize,
        d: usize,
        q: usize,
        m: usize,
        seed: u64,
    ) -> (Observations, Params) {
        let mut rng = StdRng::seed_from_u64(seed);
        let y = Mat::from_fn(n, d, |_, _| rng.random_range(-1.5..1.5));
        let p = Params {
            x_mean: Mat::from_fn(n, q, |_, _| rng.random_range(-1.0..1.0)),
            x_var: Mat::from_fn(n, q, |_, _| rng.random_range(0.05..0.5)),
            z: Mat::zeros(m, q),
            kernel_variance: rng.random_range(0.5..2.0),
            lengthscales: (0..q).map(|_| rng.random_range(0.7..2.5)).collect(),
            noise_variance: rng.random_range(0.05..0.5),
        };
        // Inducing points at least 0.8 lengthscales apart keep Kmm well conditioned, so that
        // finite differences are accurate to far below the 1e-6 tolerance.
        let mut p = p;
        let spread = 1.5 * (m as f64).powf(1.0 / q as f64);
        let mut j = 0;
        while j < m {
            let cand: Vec<f64> = (0..q).map(|_| rng.random_range(-spread..spread)).collect();
            let far = (0..j).all(|i| {
                let d2: f64 = (0..q)
                    .map(|k| ((cand[k] - p.z[(i, k)]) / p.lengthscales[k]).powi(2))
                    .sum();
                d2 > 0.64
            });
            if far {
                (0..q).for_each(|k| p.z[(j, k)] = cand[k]);
                j += 1;
            }
        }
        (Observations::new(y), p)
    }

    /// Five-point central finite difference of the ELBO along one coordinate (O(h⁴) error).
    fn fd(obs: &Observations, p: &Params, set: impl Fn(&mut Params, f64), x0: f64) -> f64 {
        let h = 1e-4 * x0.abs().max(0.1);
        let at = |x: f64| {
            let mut a = p.clone();
            set(&mut a, x);
            bound(obs, &a).unwrap().elbo()
        };
        (at(x0 - 2.0 * h) - 8.0 * at(x0 - h) + 8.0 * at(x0 + h) - at(x0 + 2.0 * h)) / (12.0 * h)
    }

    fn close(analytic: f64, numeric: f64, what: &str) {
        let err = (analytic - numeric).abs() / numeric.abs().max(1.0);
        assert!(
            err < 1e-6,
            "{what}: analytic {analytic} vs numeric {numeric} (rel {err:e})"
        );
    }

    #[test]
    fn every_gradient_matches_central_finite_differences() {
        for (seed, (n, d, q, m)) in [(5, 3, 2, 4), (12, 4, 3, 6), (9, 2, 1, 3)]
            .into_iter()
            .enumerate()
        {
            let (obs, p) = problem(n, d, q, m, seed as u64);
            let (_, g) = bound_and_gradient(&obs, &p).unwrap();
            for i in 0..n {
                for k in 0..q {
                    let x0 = p.x_mean[(i, k)];
                    close(
                        g.x_mean[(i, k)],
                        fd(&obs, &p, |p, x| p.x_mean[(i, k)] = x, x0),
                        "x_mean",
                    );
                    let x0 = p.x_var[(i, k)];
                    close(
                        g.x_var[(i, k)],
                        fd(&obs, &p, |p, x| p.x_var[(i, k)] = x, x0),
                        "x_var",
                    );
                }
            }
            for j in 0..m {
                for k in 0..q {
                    let x0 = p.z[(j, k)];
                    close(g.z[(j, k)], fd(&obs, &p, |p, x| p.z[(j, k)] = x, x0), "z");
                }
            }
            for k in 0..q {
                let x0 = p.lengthscales[k];
                close(
                    g.lengthscales[k],
                    fd(&obs, &p, |p, x| p.lengthscales[k] = x, x0),
                    "ell",
                );
            }
            close(
                g.kernel_variance,
                fd(&obs, &p, |p, x| p.kernel_variance = x, p.kernel_variance),
                "kernel_variance",
            );
            close(
                g.noise_variance,
                fd(&obs, &p, |p, x| p.noise_variance = x, p.noise_variance),
                "noise_variance",
            );
        }
    }

    #[test]
    fn gradients_hold_with_enough_rows_for_several_parallel_chunks() {
        // 300 rows span three ψ chunks; check a sample of coordinates.
        let (obs, p) = problem(300, 3, 2, 5, 11);
        let (_, g) = bound_and_gradient(&obs, &p).unwrap();
        for &(i, k) in &[(0, 0), (127, 1), (128, 0), (299, 1)] {
            let x0 = p.x_mean[(i, k)];
            close(
                g.x_mean[(i, k)],
                fd(&obs, &p, |p, x| p.x_mean[(i, k)] = x, x0),
                "x_mean",
            );
            let x0 = p.x_var[(i, k)];
            close(
                g.x_var[(i, k)],
                fd(&obs, &p, |p, x| p.x_var[(i, k)] = x, x0),
                "x_var",
            );
        }
        let x0 = p.z[(2, 1)];
        close(g.z[(2, 1)], fd(&obs, &p, |p, x| p.z[(2, 1)] = x, x0), "z");
        close(
            g.lengthscales[0],
            fd(&obs, &p, |p, x| p.lengthscales[0] = x, p.lengthscales[0]),
            "ell",
        );
    }
}
