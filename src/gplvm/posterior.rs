//! The trained GP's posterior: predictions at latent points, and q(x*) for new observations.
//!
//! With the optimal q(u) of the collapsed bound, the predictive at a latent point x* is
//! mean k*ᵀα and variance k** − k*ᵀWk* (+σ² with noise), α = Lm⁻ᵀLB⁻ᵀc and
//! W = Lm⁻ᵀ(I − B⁻¹)Lm⁻¹ = K⁻¹ − (K + βψ2)⁻¹, as GPy's `SparseGP.predict`.
//!
//! A new observation y* is mapped to the latent space as GPy's `infer_newX` does: its q(x*) is
//! fitted with the model held fixed, maximising the per-point bound
//! −½D log(2π/β) − ½β[‖y*‖² − 2y*ᵀαᵀψ1*ᵀ + tr(ααᵀψ2*)] − ½βD[ψ0* − tr(Wψ2*)] − KL(q(x*)‖p),
//! starting from the q(x) of the nearest training observation ([`super::place`]).

use super::bound::{Collapsed, Observations, mul};
use super::kernel::rbf;
use super::params::Params;
use crate::linalg::CholeskyError;
use faer::{Mat, MatRef};

/// Everything needed to predict from, and embed into, a trained model.
#[derive(Clone, Debug)]
pub struct Posterior {
    pub(super) z: Mat<f64>,
    pub(super) kernel_variance: f64,
    pub(super) lengthscales: Vec<f64>,
    noise_variance: f64,
    pub(super) beta: f64,
    /// α (M×D).
    pub(super) alpha: Mat<f64>,
    /// W = K⁻¹ − (K + βψ2)⁻¹ (M×M) per column group of the training data (one when nothing
    /// is missing), with each column's group.
    pub(super) w_groups: Vec<Mat<f64>>,
    pub(super) col_group: Vec<usize>,
    /// Σ_d W_d over the columns (M×M).
    pub(super) w_sum: Mat<f64>,
}

/// Predictive mean (n×D) and variance (n, the mean over the outputs: they share it unless
/// the training data have missing cells).
pub struct Prediction {
    pub mean: Mat<f64>,
    pub variance: Vec<f64>,
}

impl Posterior {
    pub fn new(obs: &Observations, p: &Params) -> Result<Self, CholeskyError> {
        let col = Collapsed::new(obs, p)?;
        let kinv = col.kmm_inverse();
        let m = p.m();
        let mut col_group = vec![0; obs.d()];
        let mut w_sum = Mat::<f64>::zeros(m, m);
        let mut w_groups = Vec::with_capacity(col.groups.len());
        for (k, (g, t)) in obs.missing().groups.iter().zip(&col.groups).enumerate() {
            g.cols.iter().for_each(|&j| col_group[j] = k);
            let w = col.precision_gap(&kinv, t);
            w_sum += &w * t.cols;
            w_groups.push(w);
        }
        Ok(Self {
            z: p.z.clone(),
            kernel_variance: p.kernel_variance,
            lengthscales: p.lengthscales.clone(),
            noise_variance: p.noise_variance,
            beta: col.beta,
            alpha: col.mean_weights(obs),
            w_groups,
            col_group,
            w_sum,
        })
    }

    /// Prediction at latent points `x` (n×Q); `with_noise` adds σ² to the variance.
    pub fn predict(&self, x: MatRef<'_, f64>, with_noise: bool) -> Prediction {
        let ks = rbf(x, self.z.as_ref(), self.kernel_variance, &self.lengthscales);
        let mean = mul(ks.as_ref(), self.alpha.as_ref());
        let w_mean = &self.w_sum * (1.0 / self.alpha.ncols().max(1) as f64);
        let kw = mul(ks.as_ref(), w_mean.as_ref());
        let noise = if with_noise { self.noise_variance } else { 0.0 };
        let variance = (0..x.nrows())
            .map(|i| {
                let quad: f64 = (0..ks.ncols()).map(|j| kw[(i, j)] * ks[(i, j)]).sum();
                (self.kernel_variance - quad).max(0.0) + noise
            })
            .collect();
        Prediction { mean, variance }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::gplvm::bound::tests::problem;
    use crate::gplvm::bound::{add_neg_kl_gradient, kl_divergence};
    use crate::gplvm::missing::{Missing, zero_filled};
    use crate::gplvm::psi::{
        PsiInputs, RowWeights, pack_weights, psi_backward, psi_stats, psi2_rows, unpack_sum,
    };
    use crate::linalg::frobenius_dot;

    /// The per-point bound summed over the rows of `y` (NaN: a missing cell, whose column
    /// drops out of its row's bound) at q(x*) = N(mean, diag var), and its gradient with
    /// respect to `mean` and `var`, from the ψ statistics as the fit computes them: the
    /// reference for [`crate::gplvm::place::RowPlacer`]'s row form.
    pub(crate) fn new_point_bound(
        post: &Posterior,
        y: MatRef<'_, f64>,
        mean: MatRef<'_, f64>,
        var: MatRef<'_, f64>,
    ) -> (f64, Mat<f64>, Mat<f64>) {
        let missing = Missing::of(y);
        let y = zero_filled(y);
        let m = post.z.nrows();
        let cells = missing.observed_cells() as f64;
        let beta = post.beta;
        let inp = PsiInputs {
            mean,
            var,
            z: post.z.as_ref(),
            kernel_variance: post.kernel_variance,
            lengthscales: &post.lengthscales,
        };
        let mut st = psi_stats(&inp);
        let aat = mul(post.alpha.as_ref(), post.alpha.transpose());
        let ya = mul(y.as_ref(), post.alpha.transpose());
        let kl = kl_divergence(mean, var);
        let mut value = -0.5 * cells * (2.0 * std::f64::consts::PI / beta).ln()
            - 0.5 * beta * frobenius_dot(y.as_ref(), y.as_ref())
            + beta * frobenius_dot(ya.as_ref(), st.psi1.as_ref())
            - 0.5 * beta * frobenius_dot(aat.as_ref(), st.psi2.as_ref())
            - 0.5
                * beta
                * (cells * post.kernel_variance
                    - frobenius_dot(post.w_sum.as_ref(), st.psi2.as_ref()))
            - kl;
        // A row's missing columns give back their ααᵀ and W terms: ½β⟨α_dα_dᵀ − W_d, ψ2_n⟩.
        let mut extra = Vec::with_capacity(missing.rows.len());
        if missing.any() {
            let packed = psi2_rows(&inp, &missing.rows);
            for (t, cols) in missing.row_cols.iter().enumerate() {
                let mut x = Mat::<f64>::zeros(m, m);
                for &j in cols {
                    let a = post.alpha.col(j);
                    let w = &post.w_groups[post.col_group[j]];
                    x += Mat::from_fn(m, m, |i, k| a[i] * a[k] - w[(i, k)]);
                }
                let x = x * (0.5 * beta);
                value += frobenius_dot(x.as_ref(), unpack_sum(packed.as_ref(), &[t], m).as_ref());
                extra.push(pack_weights(x.as_ref()));
            }
        }
        let dpsi1 = &ya * beta;
        let dpsi2 = &post.w_sum * (0.5 * beta) - &aat * (0.5 * beta);
        let per_row = RowWeights {
            rows: missing.rows.clone(),
            extra,
        };
        let g = psi_backward(
            &inp,
            &mut st,
            -0.5 * beta * cells,
            dpsi1.as_ref(),
            dpsi2.as_ref(),
            missing.any().then_some(&per_row),
        );
        let (mut dm, mut ds) = (g.mean, g.var);
        add_neg_kl_gradient(mean, var, &mut dm, &mut ds);
        (value, dm, ds)
    }

    /// The new-point bound's gradient against central differences, every coordinate.
    fn check_new_point_gradient(
        post: &Posterior,
        y: MatRef<'_, f64>,
        mean: &Mat<f64>,
        var: &Mat<f64>,
    ) {
        let (_, dm, ds) = new_point_bound(post, y, mean.as_ref(), var.as_ref());
        let f = |m: &Mat<f64>, s: &Mat<f64>| new_point_bound(post, y, m.as_ref(), s.as_ref()).0;
        let h = 1e-6;
        for i in 0..mean.nrows() {
            for k in 0..mean.ncols() {
                let (mut a, mut b) = (mean.clone(), mean.clone());
                a[(i, k)] += h;
                b[(i, k)] -= h;
                let fd = (f(&a, var) - f(&b, var)) / (2.0 * h);
                assert!(
                    (fd - dm[(i, k)]).abs() < 1e-6 * fd.abs().max(1.0),
                    "mean {fd} {}",
                    dm[(i, k)]
                );
                let (mut a, mut b) = (var.clone(), var.clone());
                a[(i, k)] += h;
                b[(i, k)] -= h;
                let fd = (f(mean, &a) - f(mean, &b)) / (2.0 * h);
                assert!(
                    (fd - ds[(i, k)]).abs() < 1e-6 * fd.abs().max(1.0),
                    "var {fd} {}",
                    ds[(i, k)]
                );
            }
        }
    }

    #[test]
    fn new_point_gradient_matches_finite_differences() {
        let (obs, p) = problem(10, 3, 2, 4, 21);
        let post = Posterior::new(&obs, &p).unwrap();
        let y = Mat::from_fn(2, 3, |i, j| 0.3 * (i + j) as f64 - 0.4);
        let mean = Mat::from_fn(2, 2, |i, k| 0.2 * i as f64 - 0.3 * k as f64);
        let var = Mat::from_fn(2, 2, |i, k| 0.1 + 0.05 * (i + k) as f64);
        check_new_point_gradient(&post, y.as_ref(), &mean, &var);
    }

    /// A new row's missing cell drops its column: the bound equals that of the posterior of
    /// the other columns (the same α and W when the training data are complete), and its
    /// gradient matches finite differences.
    #[test]
    fn a_new_rows_missing_cells_drop_their_columns() {
        let (obs, p) = problem(10, 3, 2, 4, 21);
        let post = Posterior::new(&obs, &p).unwrap();
        let mean = Mat::from_fn(1, 2, |_, k| 0.2 - 0.3 * k as f64);
        let var = Mat::from_fn(1, 2, |_, k| 0.1 + 0.05 * k as f64);
        let y = faer::mat![[0.3, f64::NAN, -0.4]];
        let (v, dm, ds) = new_point_bound(&post, y.as_ref(), mean.as_ref(), var.as_ref());
        let keep = [0, 2];
        let sub_obs = Observations::new(Mat::from_fn(10, 2, |i, j| obs.y()[(i, keep[j])]));
        let sub = Posterior::new(&sub_obs, &p).unwrap();
        let y_sub = faer::mat![[0.3, -0.4]];
        let (v_sub, dm_sub, ds_sub) =
            new_point_bound(&sub, y_sub.as_ref(), mean.as_ref(), var.as_ref());
        assert!((v - v_sub).abs() < 1e-10 * v.abs(), "{v} vs {v_sub}");
        for k in 0..2 {
            assert!((dm[(0, k)] - dm_sub[(0, k)]).abs() < 1e-9);
            assert!((ds[(0, k)] - ds_sub[(0, k)]).abs() < 1e-9);
        }
        // With missing cells in the training data too.
        let mut yt = obs.y().to_owned();
        yt[(2, 0)] = f64::NAN;
        yt[(7, 2)] = f64::NAN;
        let post = Posterior::new(&Observations::new(yt), &p).unwrap();
        let y2 = faer::mat![[0.3, f64::NAN, -0.4], [f64::NAN, 0.5, 0.1]];
        let mean2 = Mat::from_fn(2, 2, |i, k| 0.2 * i as f64 - 0.3 * k as f64);
        let var2 = Mat::from_fn(2, 2, |i, k| 0.1 + 0.05 * (i + k) as f64);
        check_new_point_gradient(&post, y2.as_ref(), &mean2, &var2);
    }

    #[test]
    fn the_per_point_bound_at_the_training_data_is_the_collapsed_bound_plus_kl_of_q_u() {
        // The collapsed bound is the uncollapsed one at the optimal q(u) = N(Kα, KGK):
        // Σ_n per-point bound − KL(q(u)‖p(u)) = L, with
        // KL = D/2 [tr(GK) − M + log|K + βψ2| − log|K|] + ½ Σ_d α_dᵀKα_d.
        let (obs, p) = problem(12, 3, 2, 5, 4);
        let post = Posterior::new(&obs, &p).unwrap();
        let (v, _, _) = new_point_bound(&post, obs.y(), p.x_mean.as_ref(), p.x_var.as_ref());
        let col = Collapsed::new(&obs, &p).unwrap();
        let kinv = col.kmm_inverse();
        let gap = col.precision_gap(&kinv, &col.groups[0]);
        let g = &kinv - &gap;
        let mut k = col.kmm_raw.clone();
        for i in 0..p.m() {
            k[(i, i)] += obs.jitter().of(p.kernel_variance);
        }
        let alpha = col.mean_weights(&obs);
        let ka = mul(k.as_ref(), alpha.as_ref());
        let d = obs.d() as f64;
        let kl_u = 0.5
            * d
            * (frobenius_dot(g.as_ref(), k.as_ref()) - p.m() as f64
                + 2.0 * crate::linalg::log_diag_sum(col.groups[0].lb.as_ref()))
            + 0.5 * frobenius_dot(alpha.as_ref(), ka.as_ref());
        let l = crate::gplvm::bound(&obs, &p).unwrap().elbo();
        assert!((v - kl_u - l).abs() < 1e-9 * l.abs(), "{v} − {kl_u} vs {l}");
    }

    #[test]
    fn prediction_interpolates_training_data_with_small_noise() {
        let (obs, mut p) = problem(30, 2, 1, 15, 8);
        p.noise_variance = 1e-4;
        p.x_var = Mat::from_fn(30, 1, |_, _| 1e-6);
        p.z = p.x_mean.subrows(0, 15).to_owned();
        let post = Posterior::new(&obs, &p).unwrap();
        let pr = post.predict(p.z.as_ref(), false);
        for v in &pr.variance {
            assert!(*v >= 0.0 && *v < 0.05, "variance at an inducing point {v}");
        }
        let far = Mat::from_fn(1, 1, |_, _| 50.0);
        let pf = post.predict(far.as_ref(), true);
        assert!((pf.variance[0] - p.kernel_variance - 1e-4).abs() < 1e-9);
        assert!(pf.mean[(0, 0)].abs() < 1e-9);
    }
}
