//! Fitting: maximise L + log p(U) (the bound plus the separation prior of eq. 6, [`super::prior`]) with L-BFGS over
//! all parameters, the positive ones (S, σ_f², ℓ, σ²) through softplus as GPy's `Logexp`.

use super::bound::{Observations, bound_and_gradient};
use super::params::Params;
use super::prior::SeparationPrior;
use crate::optim::{Iterate, LbfgsOptions, Plateau, Stop, minimize};
use faer::Mat;
use std::ops::ControlFlow;

/// softplus(x) = log(1 + eˣ), GPy's `Logexp` transform.
pub fn softplus(x: f64) -> f64 {
    if x > 36.0 { x } else { x.exp().ln_1p() }
}

/// Inverse of [`softplus`] for f > 0.
pub fn softplus_inv(f: f64) -> f64 {
    if f > 36.0 { f } else { f.exp_m1().ln() }
}

/// d softplus / dx = 1/(1 + e⁻ˣ).
pub fn softplus_grad(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// Options of a fit.
#[derive(Clone, Copy, Debug)]
pub struct FitOptions {
    pub max_iters: usize,
    /// The separation prior on the inducing inputs; `None` fits the plain Bayesian GP-LVM.
    pub prior: Option<SeparationPrior>,
    /// Stop once the objective stops moving ([`Plateau`]); `None`: run to `max_iters` or to
    /// the optimiser's own tolerances.
    pub plateau: Option<Plateau>,
}

/// What a progress callback sees after each accepted optimiser step.
pub struct Progress<'a> {
    pub iter: usize,
    /// The bound L (without the prior).
    pub elbo: f64,
    pub log_prior: f64,
    pub params: &'a Params,
}

/// A fitted model's parameters and how the fit went.
#[derive(Clone, Debug)]
pub struct Fit {
    pub params: Params,
    pub elbo: f64,
    pub log_prior: f64,
    /// The bound L after each iteration (index 0: at the initial parameters).
    pub trace: Vec<f64>,
    pub iters: usize,
    pub evaluations: usize,
    pub stop: Stop,
}

/// Why a fit could not run.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("the bound cannot be evaluated at the initial parameters: {0}")]
    Initial(#[from] crate::linalg::CholeskyError),
    #[error("the bound is not finite at the initial parameters")]
    NotFinite,
}

/// Layout of the optimiser's vector: [μ, softplus⁻¹ S, Z, softplus⁻¹ σ_f², softplus⁻¹ ℓ,
/// softplus⁻¹ σ²], matrices row by row.
struct Layout {
    n: usize,
    q: usize,
    m: usize,
}

impl Layout {
    fn pack(&self, p: &Params) -> Vec<f64> {
        let mut x = Vec::with_capacity(2 * self.n * self.q + self.m * self.q + self.q + 2);
        push_rows(&mut x, &p.x_mean, |v| v);
        push_rows(&mut x, &p.x_var, softplus_inv);
        push_rows(&mut x, &p.z, |v| v);
        x.push(softplus_inv(p.kernel_variance));
        x.extend(p.lengthscales.iter().map(|&l| softplus_inv(l)));
        x.push(softplus_inv(p.noise_variance));
        x
    }

    fn unpack(&self, x: &[f64]) -> Params {
        let (n, q, m) = (self.n, self.q, self.m);
        let nq = n * q;
        let z0 = 2 * nq;
        let k0 = z0 + m * q;
        Params {
            x_mean: Mat::from_fn(n, q, |i, k| x[i * q + k]),
            x_var: Mat::from_fn(n, q, |i, k| softplus(x[nq + i * q + k])),
            z: Mat::from_fn(m, q, |j, k| x[z0 + j * q + k]),
            kernel_variance: softplus(x[k0]),
            lengthscales: (0..q).map(|k| softplus(x[k0 + 1 + k])).collect(),
            noise_variance: softplus(x[k0 + 1 + q]),
        }
    }

    /// Chain rule from natural-parameter gradients to the optimiser's coordinates at `x`.
    fn chain(&self, x: &[f64], g: &Params) -> Vec<f64> {
        let mut out = Vec::with_capacity(x.len());
        push_rows(&mut out, &g.x_mean, |v| v);
        push_rows(&mut out, &g.x_var, |v| v);
        push_rows(&mut out, &g.z, |v| v);
        out.push(g.kernel_variance);
        out.extend(&g.lengthscales);
        out.push(g.noise_variance);
        let nq = self.n * self.q;
        let k0 = 2 * nq + self.m * self.q;
        for t in (nq..2 * nq).chain(k0..x.len()) {
            out[t] *= softplus_grad(x[t]);
        }
        out
    }
}

fn push_rows(x: &mut Vec<f64>, m: &Mat<f64>, f: impl Fn(f64) -> f64) {
    for i in 0..m.nrows() {
        x.extend(m.row(i).iter().map(|&v| f(v)));
    }
}

/// The objective L + log p(U) and its gradient with respect to the natural parameters.
pub fn objective(
    obs: &Observations,
    p: &Params,
    prior: Option<&SeparationPrior>,
) -> Result<(f64, f64, Params), crate::linalg::CholeskyError> {
    let (b, mut g) = bound_and_gradient(obs, p)?;
    let log_prior = match prior {
        Some(pr) => {
            let lp = pr.value_and_gradient(p.z.as_ref(), &p.lengthscales);
            g.z += &lp.z;
            for (g, d) in g.lengthscales.iter_mut().zip(&lp.lengthscales) {
                *g += d;
            }
            lp.value
        }
        None => 0.0,
    };
    Ok((b.elbo(), log_prior, g))
}

/// Fits from `init`, calling `on_iter` after every accepted step; returning `Break` from it stops
/// the fit (the parameters reached so far are returned).
pub fn fit(
    obs: &Observations,
    init: Params,
    opts: &FitOptions,
    mut on_iter: impl FnMut(&Progress<'_>) -> ControlFlow<()>,
) -> Result<Fit, FitError> {
    let layout = Layout {
        n: init.n(),
        q: init.q(),
        m: init.m(),
    };
    let prior = opts.prior.as_ref();
    let (elbo0, _, _) = objective(obs, &init, prior)?;
    if !elbo0.is_finite() {
        return Err(FitError::NotFinite);
    }
    let mut trace = vec![elbo0];
    let f = |x: &[f64]| {
        let p = layout.unpack(x);
        let (elbo, lp, g) = objective(obs, &p, prior).ok()?;
        let grad = layout.chain(x, &g);
        Some((-(elbo + lp), grad.into_iter().map(|v| -v).collect()))
    };
    let lbfgs = LbfgsOptions {
        max_iters: opts.max_iters,
        plateau: opts.plateau,
        ..LbfgsOptions::default()
    };
    let callback = |it: &Iterate<'_>| {
        let p = layout.unpack(it.x);
        let log_prior = prior.map_or(0.0, |pr| pr.log_prior(p.z.as_ref(), &p.lengthscales));
        let elbo = -it.value - log_prior;
        trace.push(elbo);
        on_iter(&Progress {
            iter: it.iter,
            elbo,
            log_prior,
            params: &p,
        })
    };
    let min = minimize(layout.pack(&init), f, &lbfgs, callback).ok_or(FitError::NotFinite)?;
    let params = layout.unpack(&min.x);
    let log_prior = prior.map_or(0.0, |pr| {
        pr.log_prior(params.z.as_ref(), &params.lengthscales)
    });
    Ok(Fit {
        elbo: -min.value - log_prior,
        log_prior,
        params,
        trace,
        iters: min.iters,
        evaluations: min.evaluations,
        stop: min.stop,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gplvm::bound::tests::problem;

    #[test]
    fn pack_unpack_round_trips_and_chain_rule_matches_finite_differences() {
        let (obs, p) = problem(6, 2, 2, 3, 9);
        let layout = Layout { n: 6, q: 2, m: 3 };
        let x = layout.pack(&p);
        let back = layout.unpack(&x);
        assert!((back.x_var[(2, 1)] - p.x_var[(2, 1)]).abs() < 1e-14);
        assert!((back.noise_variance - p.noise_variance).abs() < 1e-14);
        let prior = SeparationPrior::default();
        let (_, _, g) = objective(&obs, &p, Some(&prior)).unwrap();
        let gx = layout.chain(&x, &g);
        let total = |x: &[f64]| {
            let (e, lp, _) = objective(&obs, &layout.unpack(x), Some(&prior)).unwrap();
            e + lp
        };
        for t in 0..x.len() {
            let h = 1e-5;
            let (mut a, mut b) = (x.clone(), x.clone());
            a[t] += h;
            b[t] -= h;
            let fd = (total(&a) - total(&b)) / (2.0 * h);
            assert!(
                (fd - gx[t]).abs() < 1e-6 * fd.abs().max(1.0),
                "coordinate {t}: {fd} vs {}",
                gx[t]
            );
        }
    }

    #[test]
    fn softplus_inverts() {
        for v in [1e-8, 0.1, 1.0, 30.0, 100.0] {
            assert!((softplus(softplus_inv(v)) - v).abs() < 1e-12 * v.max(1.0));
        }
    }
}
