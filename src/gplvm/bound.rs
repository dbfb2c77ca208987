//! The variational lower bound of the Bayesian GP-LVM and its analytic gradient (Titsias &
//! Lawrence 2010, eq. 13, in the numerically stable form of GPy's `VarDTC`).
//!
//! With β = 1/σ², Kmm = K(Z,Z) + δI = Lm Lmᵀ (δ = 1e-8 + 1e-6 σ_f², [`Jitter`]),
//! A = β Lm⁻¹ ψ2 Lm⁻ᵀ, B = I + A = LB LBᵀ and c = LB⁻¹ Lm⁻¹ ψ1ᵀ (βY):
//!
//! L = −½ND(log 2π − log β) − ½β tr(YᵀY) − ½D(βψ0 − tr A) − D Σ log diag LB + ½‖c‖² − KL(q‖p),
//! KL(q‖p) = ½ Σ (μ² + S − log S) − ½NQ for the standard normal prior p(X).
//!
//! The gradient is derived with G = (Kmm + βψ2)⁻¹ = RᵀR, R = LB⁻¹Lm⁻¹, and H_β = Rᵀc = βGψ1ᵀY:
//! ∂L/∂ψ0 = −½Dβ, ∂L/∂ψ1 = βY H_βᵀ, ∂L/∂ψ2 = ½Dβ(K⁻¹ − G) − ½β H_βH_βᵀ,
//! ∂L/∂Kmm = ½D(K⁻¹ − G) − ½Dβ K⁻¹ψ2K⁻¹ − ½H_βH_βᵀ, and ∂L/∂β in closed form below; these are
//! pushed through the ψ statistics ([`super::psi`]) and the kernel ([`super::kernel`]).

use super::kernel::{rbf, rbf_self_backward};
use super::missing::{Missing, zero_filled};
use super::params::Params;
use super::psi::{
    PsiInputs, PsiStats, RowWeights, pack_weights, psi_backward, psi_stats, psi2_rows, unpack_sum,
};
pub(super) use crate::linalg::mul;
use crate::linalg::{
    CholeskyError, frobenius_dot, jitchol, log_diag_sum, lower_inverse, solve_lower,
};
use faer::{Mat, MatRef};

/// Constant jitter on Kmm and floor on the noise variance, as GPy's `VarDTC.const_jitter`.
pub const CONST_JITTER: f64 = 1e-8;

/// Jitter on Kmm relative to the kernel variance, on top of [`CONST_JITTER`].
///
/// GPy's constant 1e-8 alone lets Kmm's condition number grow past 10⁹ when inducing points
/// crowd (a dimension ARD switches off puts them on a line, within 0.02 lengthscales): then
/// A = β Lm⁻¹ψ2Lm⁻ᵀ carries round-off of whole units, B = I + A fails its Cholesky, the jitter
/// retry moves the bound by hundreds of nats between points 10⁻¹³ apart, and L-BFGS stops on a
/// failed line search thousands of nats below the optimum (a six-column stream of the 40-stream
/// world: 2 000–7 700 at 49–97 iterations, 17 400–18 000 with this jitter). 10⁻⁶ σ_f² is the
/// jitter GPy's `jitchol` tries first, here added always, so the bound stays smooth; Kmm's
/// condition number is then below about M · 10⁶. It is part of the model (u ~ N(0, Kmm + δI))
/// and of its gradient in σ_f².
pub const RELATIVE_JITTER: f64 = 1e-6;

/// The jitter on Kmm's diagonal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Jitter {
    /// δ = [`CONST_JITTER`] + [`RELATIVE_JITTER`] σ_f²: the model's, in every fit.
    #[default]
    Relative,
    /// δ = [`CONST_JITTER`], GPy's `VarDTC`: for comparing with GPy at given parameters.
    Gpy,
}

impl Jitter {
    /// δ for kernel variance σ_f².
    pub fn of(self, kernel_variance: f64) -> f64 {
        CONST_JITTER + self.per_variance() * kernel_variance
    }
    /// ∂δ/∂σ_f².
    fn per_variance(self) -> f64 {
        match self {
            Jitter::Relative => RELATIVE_JITTER,
            Jitter::Gpy => 0.0,
        }
    }
}

/// Observed data Y (N×D): NaN marks a missing cell ([`super::missing`]). Held with the
/// missing cells at 0 and each column group's tr(YᵀY).
pub struct Observations {
    y: Mat<f64>,
    missing: Missing,
    tr_yy: Vec<f64>,
    jitter: Jitter,
}

impl Observations {
    pub fn new(y: Mat<f64>) -> Self {
        let missing = Missing::of(y.as_ref());
        let y = if missing.any() {
            zero_filled(y.as_ref())
        } else {
            y
        };
        let tr_yy = missing
            .groups
            .iter()
            .map(|g| sum_of_squares(y.as_ref(), &g.cols))
            .collect();
        Self {
            y,
            missing,
            tr_yy,
            jitter: Jitter::default(),
        }
    }
    /// The same data with GPy's Kmm jitter, so that the bound is GPy's at given parameters.
    pub fn with_gpy_jitter(mut self) -> Self {
        self.jitter = Jitter::Gpy;
        self
    }
    /// The jitter policy the bound uses on Kmm.
    pub fn jitter(&self) -> Jitter {
        self.jitter
    }
    /// Y with its missing cells at 0.
    pub fn y(&self) -> MatRef<'_, f64> {
        self.y.as_ref()
    }
    /// Y with its missing cells NaN, as given.
    pub fn with_missing(&self) -> Mat<f64> {
        let mut y = self.y.clone();
        for (&i, cols) in self.missing.rows.iter().zip(&self.missing.row_cols) {
            cols.iter().for_each(|&j| y[(i, j)] = f64::NAN);
        }
        y
    }
    pub fn missing(&self) -> &Missing {
        &self.missing
    }
    pub fn n(&self) -> usize {
        self.y.nrows()
    }
    pub fn d(&self) -> usize {
        self.y.ncols()
    }
}

/// Σ of the squared entries of the columns `cols` of `m` (all of them: the Frobenius product,
/// as the bound of complete data computes it).
fn sum_of_squares(m: MatRef<'_, f64>, cols: &[usize]) -> f64 {
    if cols.len() == m.ncols() {
        frobenius_dot(m, m)
    } else {
        cols.iter()
            .map(|&j| frobenius_dot(m.subcols(j, 1), m.subcols(j, 1)))
            .sum()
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
            kl += kl_entry(mean[(i, j)], var[(i, j)]).0;
        }
    }
    kl
}

/// One entry's KL(N(μ, S) ‖ N(0, 1)) = ½(μ² + S − ln S − 1), with the gradient of −KL in μ
/// and S: (−μ, −½(1 − 1/S)).
pub(super) fn kl_entry(mu: f64, s: f64) -> (f64, f64, f64) {
    (
        0.5 * (mu * mu + s - s.ln() - 1.0),
        -mu,
        -0.5 * (1.0 - 1.0 / s),
    )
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
            let (_, dm, ds) = kl_entry(mean[(i, j)], var[(i, j)]);
            dmean[(i, j)] += dm;
            dvar[(i, j)] += ds;
        }
    }
}

/// The collapsed bound's matrices for one column group ([`super::missing::ColumnGroup`]):
/// those of eq. 13 over the rows where its columns are observed.
pub(super) struct GroupTerms {
    /// Observed rows N_g and columns D_g.
    pub rows: f64,
    pub cols: f64,
    /// ψ2 over the observed rows.
    pub psi2: Mat<f64>,
    pub lb: Mat<f64>,
    /// R = LB⁻¹ Lm⁻¹, so that G = (Kmm + βψ2)⁻¹ = RᵀR.
    pub r: Mat<f64>,
    pub tr_a: f64,
}

/// The quantities of the collapsed bound shared by its value, its gradient and the posterior.
pub(super) struct Collapsed {
    pub st: PsiStats,
    pub kmm_raw: Mat<f64>,
    pub lm_inv: Mat<f64>,
    /// Per column group of the observations.
    pub groups: Vec<GroupTerms>,
    /// c = β R ψ1ᵀ Y (M×D), each column with its group's R.
    pub c: Mat<f64>,
    pub beta: f64,
}

impl Collapsed {
    pub fn new(obs: &Observations, p: &Params) -> Result<Self, CholeskyError> {
        let m = p.m();
        let beta = 1.0 / p.noise_variance.max(CONST_JITTER);
        let inp = psi_inputs(p);
        let st = psi_stats(&inp);
        let kmm_raw = rbf(
            p.z.as_ref(),
            p.z.as_ref(),
            p.kernel_variance,
            &p.lengthscales,
        );
        let mut kmm = kmm_raw.clone();
        let jitter = obs.jitter.of(p.kernel_variance);
        for i in 0..m {
            kmm[(i, i)] += jitter;
        }
        let (lm, _) = jitchol(kmm.as_ref(), "Kmm")?;
        let lm_inv = lower_inverse(lm.as_ref());
        let missing = obs.missing();
        let packed = missing.any().then(|| psi2_rows(&inp, &missing.rows));
        let f = mul(st.psi1.transpose(), obs.y());
        let mut c = Mat::<f64>::zeros(m, obs.d());
        let mut groups = Vec::with_capacity(missing.groups.len());
        for g in &missing.groups {
            let psi2 = match &packed {
                Some(pk) if !g.missing_at.is_empty() => {
                    &st.psi2 - unpack_sum(pk.as_ref(), &g.missing_at, m)
                }
                _ => st.psi2.clone(),
            };
            let a = mul(
                mul(lm_inv.as_ref(), psi2.as_ref()).as_ref(),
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
            let fg = Mat::from_fn(m, g.cols.len(), |i, t| f[(i, g.cols[t])]);
            let cg = mul(r.as_ref(), fg.as_ref()) * beta;
            for (t, &j) in g.cols.iter().enumerate() {
                c.col_mut(j).copy_from(cg.col(t));
            }
            groups.push(GroupTerms {
                rows: (obs.n() - g.missing_rows.len()) as f64,
                cols: g.cols.len() as f64,
                psi2,
                lb,
                r,
                tr_a,
            });
        }
        Ok(Self {
            st,
            kmm_raw,
            lm_inv,
            groups,
            c,
            beta,
        })
    }

    /// H_β = Rᵀc = β G ψ1ᵀY (M×D): the posterior mean weights, each column with its group's G.
    pub fn mean_weights(&self, obs: &Observations) -> Mat<f64> {
        let mut h = Mat::<f64>::zeros(self.c.nrows(), self.c.ncols());
        for (g, terms) in obs.missing().groups.iter().zip(&self.groups) {
            let cg = Mat::from_fn(self.c.nrows(), g.cols.len(), |i, t| self.c[(i, g.cols[t])]);
            let hg = mul(terms.r.transpose(), cg.as_ref());
            for (t, &j) in g.cols.iter().enumerate() {
                h.col_mut(j).copy_from(hg.col(t));
            }
        }
        h
    }

    /// K⁻¹.
    pub fn kmm_inverse(&self) -> Mat<f64> {
        mul(self.lm_inv.transpose(), self.lm_inv.as_ref())
    }

    /// K⁻¹ − G for a group, G = RᵀR.
    pub fn precision_gap(&self, kinv: &Mat<f64>, group: &GroupTerms) -> Mat<f64> {
        kinv - mul(group.r.transpose(), group.r.as_ref())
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
    let mut col = Collapsed::new(obs, p)?;
    let beta = col.beta;
    let missing = obs.missing();
    let log_2pi_beta = (2.0 * std::f64::consts::PI).ln() - beta.ln();
    let mut likelihood = 0.0;
    let mut data_fits = Vec::with_capacity(col.groups.len());
    for ((g, t), &tr_yy) in missing.groups.iter().zip(&col.groups).zip(&obs.tr_yy) {
        let data_fit = sum_of_squares(col.c.as_ref(), &g.cols);
        let psi0 = t.rows * p.kernel_variance;
        likelihood += -0.5 * t.rows * t.cols * log_2pi_beta
            - 0.5 * beta * tr_yy
            - 0.5 * t.cols * (beta * psi0 - t.tr_a)
            - t.cols * log_diag_sum(t.lb.as_ref())
            + 0.5 * data_fit;
        data_fits.push(data_fit);
    }
    let value = Bound {
        likelihood,
        kl: kl_divergence(p.x_mean.as_ref(), p.x_var.as_ref()),
    };
    if !want_grad {
        return Ok((value, None));
    }

    let m = p.m();
    let hb = col.mean_weights(obs);
    let kinv = col.kmm_inverse();
    let dpsi1 = mul(obs.y(), hb.transpose()) * beta;
    let mut dpsi0 = 0.0;
    let mut dpsi2 = Mat::<f64>::zeros(m, m);
    let mut dkmm = Mat::<f64>::zeros(m, m);
    let mut dbeta = 0.0;
    let mut extra: Vec<Vec<f64>> = vec![vec![0.0; m * (m + 1) / 2]; missing.rows.len()];
    for (((g, t), &tr_yy), &data_fit) in missing
        .groups
        .iter()
        .zip(&col.groups)
        .zip(&obs.tr_yy)
        .zip(&data_fits)
    {
        let (nr, dc) = (t.rows, t.cols);
        let hg = Mat::from_fn(m, g.cols.len(), |i, s| hb[(i, g.cols[s])]);
        let hh = mul(hg.as_ref(), hg.transpose());
        let diff = col.precision_gap(&kinv, t);
        let dpsi2_g = &diff * (0.5 * dc * beta) - &hh * (0.5 * beta);
        let kpk = mul(mul(kinv.as_ref(), t.psi2.as_ref()).as_ref(), kinv.as_ref());
        dkmm += &diff * (0.5 * dc) - &kpk * (0.5 * dc * beta) - &hh * 0.5;
        let psi2_hb = mul(t.psi2.as_ref(), hg.as_ref());
        dbeta += 0.5 * nr * dc / beta - 0.5 * tr_yy - 0.5 * dc * (nr * p.kernel_variance)
            + 0.5 * dc * frobenius_dot(diff.as_ref(), t.psi2.as_ref())
            + data_fit / beta
            - 0.5 * frobenius_dot(psi2_hb.as_ref(), hg.as_ref());
        dpsi0 += -0.5 * dc * beta * nr;
        // A missing row's ψ2_n is not in this group's ψ2: it takes the group's weight back.
        if !g.missing_at.is_empty() {
            let w = pack_weights(dpsi2_g.as_ref());
            for &at in &g.missing_at {
                extra[at].iter_mut().zip(&w).for_each(|(e, w)| *e -= w);
            }
        }
        dpsi2 += dpsi2_g;
    }
    let per_row = RowWeights {
        rows: missing.rows.clone(),
        extra,
    };

    let g = psi_backward(
        &psi_inputs(p),
        &mut col.st,
        dpsi0,
        dpsi1.as_ref(),
        dpsi2.as_ref(),
        missing.any().then_some(&per_row),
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
        // δ moves with σ_f²: ∂L/∂σ_f² gains ∂δ/∂σ_f² · tr ∂L/∂Kmm.
        kernel_variance: g.kernel_variance
            + dv_k
            + obs.jitter.per_variance() * (0..m).map(|i| dkmm[(i, i)]).sum::<f64>(),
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

    /// Every coordinate of the analytic gradient against finite differences.
    fn check_every_gradient(obs: &Observations, p: &Params) {
        let (_, g) = bound_and_gradient(obs, p).unwrap();
        for i in 0..p.n() {
            for k in 0..p.q() {
                let x0 = p.x_mean[(i, k)];
                close(
                    g.x_mean[(i, k)],
                    fd(obs, p, |p, x| p.x_mean[(i, k)] = x, x0),
                    "x_mean",
                );
                let x0 = p.x_var[(i, k)];
                close(
                    g.x_var[(i, k)],
                    fd(obs, p, |p, x| p.x_var[(i, k)] = x, x0),
                    "x_var",
                );
            }
        }
        for j in 0..p.m() {
            for k in 0..p.q() {
                let x0 = p.z[(j, k)];
                close(g.z[(j, k)], fd(obs, p, |p, x| p.z[(j, k)] = x, x0), "z");
            }
        }
        for k in 0..p.q() {
            let x0 = p.lengthscales[k];
            close(
                g.lengthscales[k],
                fd(obs, p, |p, x| p.lengthscales[k] = x, x0),
                "ell",
            );
        }
        close(
            g.kernel_variance,
            fd(obs, p, |p, x| p.kernel_variance = x, p.kernel_variance),
            "kernel_variance",
        );
        close(
            g.noise_variance,
            fd(obs, p, |p, x| p.noise_variance = x, p.noise_variance),
            "noise_variance",
        );
    }

    #[test]
    fn every_gradient_matches_central_finite_differences() {
        for (seed, (n, d, q, m)) in [(5, 3, 2, 4), (12, 4, 3, 6), (9, 2, 1, 3)]
            .into_iter()
            .enumerate()
        {
            let (obs, p) = problem(n, d, q, m, seed as u64);
            check_every_gradient(&obs, &p);
        }
    }

    /// `problem` with a few cells missing: two in one column, one elsewhere, a whole row of a
    /// column pair, and one row with nothing observed.
    fn with_missing(n: usize, d: usize, q: usize, m: usize, seed: u64) -> (Observations, Params) {
        let (obs, p) = problem(n, d, q, m, seed);
        let mut y = obs.y().to_owned();
        for &(i, j) in &[(1, 0), (3, 0), (2, 1), (4, 0), (4, 1), (n - 1, d - 1)] {
            y[(i, j)] = f64::NAN;
        }
        (0..d).for_each(|j| y[(5, j)] = f64::NAN);
        (Observations::new(y), p)
    }

    /// With missing cells the bound is, column by column, the complete-data bound over the
    /// rows where that column is observed (its q(x) and the shared Z, θ, σ²), with the KL of
    /// every row counted once.
    #[test]
    fn missing_cells_give_each_column_the_bound_of_its_observed_rows() {
        let (obs, p) = with_missing(11, 3, 2, 4, 3);
        let y = obs.with_missing();
        let mut likelihood = 0.0;
        for j in 0..y.ncols() {
            let rows: Vec<usize> = (0..y.nrows()).filter(|&i| !y[(i, j)].is_nan()).collect();
            let yj = Mat::from_fn(rows.len(), 1, |i, _| y[(rows[i], j)]);
            let sub = Params {
                x_mean: Mat::from_fn(rows.len(), p.q(), |i, k| p.x_mean[(rows[i], k)]),
                x_var: Mat::from_fn(rows.len(), p.q(), |i, k| p.x_var[(rows[i], k)]),
                ..p.clone()
            };
            likelihood += bound(&Observations::new(yj), &sub).unwrap().likelihood;
        }
        let b = bound(&obs, &p).unwrap();
        assert!(
            (b.likelihood - likelihood).abs() < 1e-10 * likelihood.abs(),
            "{} vs {likelihood}",
            b.likelihood
        );
        assert_eq!(b.kl, kl_divergence(p.x_mean.as_ref(), p.x_var.as_ref()));
        assert_eq!(obs.missing().cells(), 9);
    }

    #[test]
    fn gradients_with_missing_cells_match_finite_differences() {
        let (obs, p) = with_missing(9, 3, 2, 4, 7);
        check_every_gradient(&obs, &p);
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
