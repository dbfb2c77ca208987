//! A trained GP-LVM for one stream as one self-describing, versioned JSON file.
//!
//! The file holds the parameters under GPy's names (so `latentbn gplvm bound --params` reads a
//! model file too, and a GPy model can be imported), the data the model was fitted to, the column
//! standardisation, the prior and a summary of the fit.

use super::assign::{Assignment, assign, mean_separation, min_separation};
use super::bound::Observations;
use super::fit::{Fit, FitOptions, Progress, fit};
use super::init::pca_init;
use super::params::Params;
use super::place::RowPlacer;
use super::posterior::Posterior;
use super::prior::SeparationPrior;
use super::resize::resize_inducing;
use super::standardise::Standardisation;
use crate::linalg::CholeskyError;
use crate::optim::{Plateau, Stop};
use faer::{Mat, MatRef};
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::path::Path;

/// The `format` tag of a model file.
pub const FORMAT: &str = "latentbn-gplvm";
/// The version of the model file layout this build writes and reads.
pub const VERSION: u32 = 1;

/// How the model was trained.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainOptions {
    pub latent_dim: usize,
    pub inducing: usize,
    pub max_iters: usize,
    pub seed: u64,
    pub prior: Option<SeparationPrior>,
    /// Standardise each column to mean 0, sd 1 before fitting.
    pub standardise: bool,
    /// Fit on at most this many rows, drawn at random (seeded by `seed`), and place the others
    /// as new points with the fitted model held fixed (GPy's `infer_newX`); `None`: every row.
    /// A fit's cost is linear in its rows while the GP's global parameters (Z, θ, σ²) are a
    /// few dozen numbers that a few thousand rows pin down.
    #[serde(default)]
    pub fit_rows: Option<usize>,
}

/// Summary of the fit stored with the model.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FitSummary {
    pub elbo: f64,
    pub log_prior: f64,
    pub iters: usize,
    pub evaluations: usize,
    pub stop: Stop,
    /// The bound after each iteration (index 0: the initial parameters).
    pub trace: Vec<f64>,
    /// How many rows the bound (`elbo`, `trace`) is over when the fit was on a subset
    /// ([`TrainOptions::fit_rows`]); `None`: every row of the model.
    #[serde(default)]
    pub fitted_rows: Option<usize>,
}

/// A raw column constant on the training rows, set aside by the fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConstantColumn {
    /// Its position among the model's raw columns.
    pub index: usize,
    pub value: f64,
}

/// A trained model of one stream.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GplvmModel {
    pub format: String,
    pub version: u32,
    /// The names of the raw columns the model reads (new rows have these, in this order).
    pub columns: Vec<String>,
    pub options: TrainOptions,
    /// Raw columns constant on the training rows: set aside (the GP models the others, as
    /// scikit-learn's scaler keeps such a column at scale 1 and it carries no information),
    /// each with its value, which predictions give back.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set_aside: Vec<ConstantColumn>,
    pub standardisation: Option<Standardisation>,
    /// The values the model was fitted to (standardised when `standardisation` is set), N×D
    /// over the columns not set aside.
    #[serde(with = "crate::serde_mat")]
    pub y: Mat<f64>,
    #[serde(flatten)]
    pub params: Params,
    pub fit: FitSummary,
    /// `crc32:` and the CRC-32 of the file written with this field empty; set by [`Self::save`]
    /// and checked by [`Self::load`], so a corrupted file is refused.
    #[serde(default)]
    pub checksum: String,
}

/// Why training could not start or failed; messages name the offending value.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("the latent dimension Q must be at least 1")]
    ZeroLatent,
    #[error("the number of inducing points M must be at least 1")]
    ZeroInducing,
    #[error("{m} inducing points need at least {m} data rows, but there are {n}")]
    TooFewRows { n: usize, m: usize },
    #[error("every column is constant on the training rows (the first, '{column}', is {value})")]
    Constant { column: String, value: f64 },
    #[error("column '{column}' has no observed value on the training rows")]
    Unobserved { column: String },
    #[error("separation prior: {0}")]
    BadPrior(String),
    #[error("a fit on {fit_rows} rows cannot have {m} inducing points")]
    TooFewFitRows { fit_rows: usize, m: usize },
    #[error("placing the rows beyond the fitted subset: {0}")]
    Place(CholeskyError),
    #[error("a warm start needs the model's latent dimension ({from}), not {to}")]
    WarmLatent { from: usize, to: usize },
    #[error(transparent)]
    Fit(#[from] super::fit::FitError),
}

/// The plateau rule of a warm-started fit ([`GplvmModel::train_warm`]): stop once the bound
/// plus the prior rose by at most `per_row` nats per fitted row over the last `window` steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarmStop {
    pub window: usize,
    pub per_row: f64,
}

/// The explorer's retrain stops when 20 steps together gain at most 10⁻⁴ nats per fitted row
/// (0.4 nats over 20 steps at the default 4 000 rows): a warm start begins near an optimum.
/// Against running on to the iteration cap it gave up at most 0.001 nats per row on the eight
/// streams and Ms BENCHMARKS.md (*Explorer*, `bench/warm_stop.rs`) measures, its ψ1 states
/// agreeing with the cap's at ARI 0.78–1.0.
pub const WARM_STOP: WarmStop = WarmStop {
    window: 20,
    per_row: 1e-4,
};

pub use crate::sealed::LoadError;

impl GplvmModel {
    /// Trains a model on `values` (N×D, raw), calling `on_iter` after every optimiser step.
    pub fn train(
        columns: Vec<String>,
        values: MatRef<'_, f64>,
        opts: &TrainOptions,
        on_iter: impl FnMut(&Progress<'_>) -> ControlFlow<()>,
    ) -> Result<Self, TrainError> {
        let (n, d) = (values.nrows(), values.ncols());
        check_options(opts, n)?;
        if let Some(j) = (0..d).find(|&j| values.col(j).iter().all(|v| v.is_nan())) {
            return Err(TrainError::Unobserved {
                column: columns[j].clone(),
            });
        }
        // Constant over the observed cells (NaN: missing).
        let set_aside: Vec<ConstantColumn> = (0..d)
            .filter_map(|j| {
                let mut seen = values.col(j).iter().copied().filter(|v| !v.is_nan());
                let first = seen.next()?;
                seen.all(|v| v == first).then_some(ConstantColumn {
                    index: j,
                    value: first,
                })
            })
            .collect();
        if set_aside.len() == d {
            return Err(TrainError::Constant {
                column: columns[0].clone(),
                value: set_aside[0].value,
            });
        }
        let values = kept_columns(values, &set_aside);
        let values = values.as_ref();
        let standardisation = opts.standardise.then(|| Standardisation::of(values));
        let y = match &standardisation {
            Some(s) => s.apply(values),
            None => values.to_owned(),
        };
        Self::fit_from(
            columns,
            set_aside,
            standardisation,
            y,
            opts,
            None,
            |y_fit, _, rng| pca_init(y_fit, opts.latent_dim, opts.inducing, rng),
            on_iter,
        )
    }

    /// A fit of `opts` warm-started from this model, on its own rows (the explorer's retrain
    /// after M, the prior or the iterations changed): each fitted row's q(x) where this model
    /// has it, the inducing inputs resized to `opts.inducing` ([`resize_inducing`]: kept,
    /// added where the latent density is highest, or the least used removed), σ_f², ℓ and σ²
    /// as fitted. It stops at `opts.max_iters` steps or at the `stop` plateau (the explorer's
    /// is [`WARM_STOP`]), whichever comes first. The rows fitted are drawn as [`Self::train`]
    /// draws them (the same rows for the same seed and `fit_rows`), the rest placed again.
    pub fn train_warm(
        &self,
        opts: &TrainOptions,
        stop: WarmStop,
        on_iter: impl FnMut(&Progress<'_>) -> ControlFlow<()>,
    ) -> Result<Self, TrainError> {
        check_options(opts, self.y.nrows())?;
        if opts.latent_dim != self.params.q() {
            return Err(TrainError::WarmLatent {
                from: self.params.q(),
                to: opts.latent_dim,
            });
        }
        let z = resize_inducing(&self.params, opts.inducing);
        let p = &self.params;
        let start = |_: MatRef<'_, f64>, rows: Option<&[usize]>, _: &mut StdRng| {
            let (x_mean, x_var) = match rows {
                Some(r) => (rows_of(p.x_mean.as_ref(), r), rows_of(p.x_var.as_ref(), r)),
                None => (p.x_mean.clone(), p.x_var.clone()),
            };
            Params {
                x_mean,
                x_var,
                z,
                ..p.clone()
            }
        };
        Self::fit_from(
            self.columns.clone(),
            self.set_aside.clone(),
            self.standardisation.clone(),
            self.y.clone(),
            opts,
            Some(stop),
            start,
            on_iter,
        )
    }

    /// Fits `opts` to `y` (model space: set-aside columns out, standardised) from the start
    /// `init` makes of the fitted rows (their values, their indices when a subset, the
    /// seeded generator), then places the rows beyond the subset.
    #[allow(clippy::too_many_arguments)]
    fn fit_from(
        columns: Vec<String>,
        set_aside: Vec<ConstantColumn>,
        standardisation: Option<Standardisation>,
        y: Mat<f64>,
        opts: &TrainOptions,
        plateau: Option<WarmStop>,
        init: impl FnOnce(MatRef<'_, f64>, Option<&[usize]>, &mut StdRng) -> Params,
        on_iter: impl FnMut(&Progress<'_>) -> ControlFlow<()>,
    ) -> Result<Self, TrainError> {
        let n = y.nrows();
        let mut rng = StdRng::seed_from_u64(opts.seed);
        let subset = opts
            .fit_rows
            .filter(|&cap| cap < n)
            .map(|cap| fit_subset(n, cap, &mut rng));
        let y_fit = match &subset {
            Some(rows) => rows_of(y.as_ref(), rows),
            None => y.clone(),
        };
        let init = init(y_fit.as_ref(), subset.as_deref(), &mut rng);
        let fitted = y_fit.nrows();
        let obs = Observations::new(y_fit);
        let fit_opts = FitOptions {
            max_iters: opts.max_iters,
            prior: opts.prior,
            plateau: plateau.map(|w| Plateau {
                window: w.window,
                tol: w.per_row * fitted as f64,
            }),
        };
        let Fit {
            mut params,
            elbo,
            log_prior,
            trace,
            iters,
            evaluations,
            stop,
        } = fit(&obs, init, &fit_opts, on_iter)?;
        if let Some(rows) = &subset {
            params = place_rest(&obs, params, y.as_ref(), rows).map_err(TrainError::Place)?;
        }
        Ok(Self {
            format: FORMAT.into(),
            version: VERSION,
            columns,
            options: opts.clone(),
            set_aside,
            standardisation,
            y,
            params,
            checksum: String::new(),
            fit: FitSummary {
                elbo,
                log_prior,
                iters,
                evaluations,
                stop,
                trace,
                fitted_rows: subset.map(|rows| rows.len()),
            },
        })
    }

    /// How many rows the fit's bound is over (all of them unless it was on a subset).
    pub fn fitted_rows(&self) -> usize {
        self.fit.fitted_rows.unwrap_or(self.params.n())
    }

    /// The bound after each iteration per fitted row (the curves that compare fits of
    /// different sizes).
    pub fn trace_per_row(&self) -> Vec<f64> {
        let n = self.fitted_rows() as f64;
        self.fit.trace.iter().map(|v| v / n).collect()
    }

    /// The fitted data as bound observations.
    pub fn observations(&self) -> Observations {
        Observations::new(self.y.clone())
    }

    /// The GP posterior of the fitted model.
    pub fn posterior(&self) -> Result<Posterior, CholeskyError> {
        Posterior::new(&self.observations(), &self.params)
    }

    /// States of the training rows.
    pub fn assign_training(&self) -> Assignment {
        assign(&self.params)
    }

    /// States of new raw observations (N*×D): q(x*) is fitted with the model fixed, then
    /// assigned as the training rows are.
    pub fn assign_new(&self, raw: MatRef<'_, f64>) -> Result<Assignment, CholeskyError> {
        let (mean, var) = self.infer_new(raw)?;
        Ok(self.assign_latent(mean.as_ref(), var.as_ref()))
    }

    /// The ψ1 states of latent points q(x) = N(mean, diag var) (N×Q each) under this model's
    /// inducing points and kernel, as the training rows are assigned.
    pub fn assign_latent(&self, mean: MatRef<'_, f64>, var: MatRef<'_, f64>) -> Assignment {
        assign(&Params {
            x_mean: mean.to_owned(),
            x_var: var.to_owned(),
            ..self.params.clone()
        })
    }

    /// q(x*) = N(mean, diag var) of new raw rows (in the data's units), fitted with the model
    /// fixed as GPy's `infer_newX`: the latent means and variances (each N×Q).
    pub fn infer_new(&self, raw: MatRef<'_, f64>) -> Result<(Mat<f64>, Mat<f64>), CholeskyError> {
        let y = self.model_space(raw);
        let post = self.posterior()?;
        Ok(post.infer(y.as_ref(), self.y.as_ref(), &self.params, PLACE_ITERS))
    }

    /// Each new raw row's bound at its placed q(x*) (the per-point L(μ*, S*) of
    /// [`super::place`], the model held fixed): a lower bound on ln p(y* | model) for a row the
    /// model was not fitted to, in the standardised units of its fit. Models fitted to the same
    /// rows are compared on the same held-out rows by it (`auto_m.criterion = "held-out"`).
    pub fn held_out_bound(&self, raw: MatRef<'_, f64>) -> Result<Vec<f64>, CholeskyError> {
        let y = self.model_space(raw);
        let post = self.posterior()?;
        let (mean, var) = post.infer(y.as_ref(), self.y.as_ref(), &self.params, PLACE_ITERS);
        let placer = RowPlacer::new(&post);
        let row =
            |m: &Mat<f64>, i: usize| -> Vec<f64> { (0..m.ncols()).map(|j| m[(i, j)]).collect() };
        Ok((0..y.nrows())
            .map(|i| placer.bound(&row(&y, i), &row(&mean, i), &row(&var, i)).0)
            .collect())
    }

    /// Raw rows in the space the model was fitted in: its columns not set aside, standardised
    /// as the training rows were.
    pub fn model_space(&self, raw: MatRef<'_, f64>) -> Mat<f64> {
        let raw = kept_columns(raw, &self.set_aside);
        match &self.standardisation {
            Some(s) => s.apply(raw.as_ref()),
            None => raw,
        }
    }

    /// The GP's predictions (`mean`, N×D over the modelled columns, and one variance per row,
    /// both in the model's standardised space) in the raw columns' units: every raw column,
    /// those set aside at their value with variance 0.
    pub fn to_raw_units(&self, mean: MatRef<'_, f64>, variance: &[f64]) -> (Mat<f64>, Mat<f64>) {
        let (n, d) = (mean.nrows(), self.columns.len());
        let (mut out_mean, mut out_var) = (Mat::zeros(n, d), Mat::zeros(n, d));
        for (k, j) in kept(d, &self.set_aside).into_iter().enumerate() {
            let (shift, scale) = self
                .standardisation
                .as_ref()
                .map_or((0.0, 1.0), |s| (s.mean[k], s.sd[k]));
            for i in 0..n {
                out_mean[(i, j)] = mean[(i, k)] * scale + shift;
                out_var[(i, j)] = variance[i] * scale * scale;
            }
        }
        for c in &self.set_aside {
            out_mean
                .col_mut(c.index)
                .iter_mut()
                .for_each(|v| *v = c.value);
        }
        (out_mean, out_var)
    }

    /// Smallest distance between two inducing points in lengthscale units.
    pub fn min_separation(&self) -> f64 {
        min_separation(self.params.z.as_ref(), &self.params.lengthscales)
    }

    /// Mean pairwise distance between inducing points in lengthscale units.
    pub fn mean_separation(&self) -> f64 {
        mean_separation(self.params.z.as_ref(), &self.params.lengthscales)
    }

    /// Writes the model atomically, sealed with its checksum.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        crate::sealed::save(self, path)
    }

    /// The model file's text, sealed with its checksum, as [`Self::save`] writes it.
    pub fn to_text(&self) -> std::io::Result<String> {
        crate::sealed::to_text(self)
    }

    /// Reads and checks a model file.
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        crate::sealed::load(path)
    }

    /// Reads and checks model-file text; `file` names the source in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, LoadError> {
        crate::sealed::parse(text, file)
    }
}

impl crate::sealed::Sealed for GplvmModel {
    const FORMAT: &'static str = FORMAT;
    const VERSION: u32 = VERSION;
    const WHAT: &'static str = "GP-LVM model";

    fn checksum_mut(&mut self) -> &mut String {
        &mut self.checksum
    }
    fn checksum(&self) -> &str {
        &self.checksum
    }

    fn check(&self) -> Result<(), String> {
        self.params.validate()?;
        let (n, d) = (self.y.nrows(), self.y.ncols());
        if n != self.params.n() {
            return Err(format!("y has {n} rows but x_mean has {}", self.params.n()));
        }
        if d + self.set_aside.len() != self.columns.len()
            || self.set_aside.iter().any(|c| c.index >= self.columns.len())
        {
            return Err(format!(
                "y has {d} columns and {} set aside, but {} names",
                self.set_aside.len(),
                self.columns.len()
            ));
        }
        if let Some(s) = &self.standardisation
            && (s.mean.len() != d
                || s.sd.len() != d
                || s.sd.iter().any(|v| v.is_nan() || *v <= 0.0))
        {
            return Err("standardisation does not match the columns".into());
        }
        Ok(())
    }
}

/// The indices of `d` raw columns not set aside, in order.
fn kept(d: usize, set_aside: &[ConstantColumn]) -> Vec<usize> {
    (0..d)
        .filter(|j| set_aside.iter().all(|c| c.index != *j))
        .collect()
}

/// The columns of `m` not set aside, in order.
fn kept_columns(m: MatRef<'_, f64>, set_aside: &[ConstantColumn]) -> Mat<f64> {
    let kept = kept(m.ncols(), set_aside);
    Mat::from_fn(m.nrows(), kept.len(), |i, j| m[(i, kept[j])])
}

/// The given rows of `m`, in that order.
pub(crate) fn rows_of(m: MatRef<'_, f64>, rows: &[usize]) -> Mat<f64> {
    Mat::from_fn(rows.len(), m.ncols(), |i, j| m[(rows[i], j)])
}

/// `cap` of the rows 0..n drawn without replacement, in increasing order.
pub(crate) fn fit_subset(n: usize, cap: usize, rng: &mut StdRng) -> Vec<usize> {
    let mut rows = rand::seq::index::sample(rng, n, cap).into_vec();
    rows.sort_unstable();
    rows
}

/// The parameters over all rows of `y` (N×D, standardised): the fitted subset's q(x) where
/// fitted, and q(x*) of every other row fitted with the model fixed (as test rows are).
fn place_rest(
    fitted: &Observations,
    p: Params,
    y: MatRef<'_, f64>,
    rows: &[usize],
) -> Result<Params, CholeskyError> {
    let (n, q) = (y.nrows(), p.q());
    let mut in_fit = vec![false; n];
    rows.iter().for_each(|&r| in_fit[r] = true);
    let rest: Vec<usize> = (0..n).filter(|&r| !in_fit[r]).collect();
    let y_rest = rows_of(y, &rest);
    let post = Posterior::new(fitted, &p)?;
    let (mean, var) = post.infer(
        y_rest.as_ref(),
        fitted.with_missing().as_ref(),
        &p,
        PLACE_ITERS,
    );
    // Each row's q(x) from where it was fitted or placed.
    let (mut x_mean, mut x_var) = (Mat::zeros(n, q), Mat::zeros(n, q));
    for (from_mean, from_var, at) in [(&p.x_mean, &p.x_var, rows), (&mean, &var, &rest[..])] {
        for (i, &r) in at.iter().enumerate() {
            for k in 0..q {
                x_mean[(r, k)] = from_mean[(i, k)];
                x_var[(r, k)] = from_var[(i, k)];
            }
        }
    }
    Ok(Params { x_mean, x_var, ..p })
}

/// L-BFGS iterations of q(x*) for new rows (those of a test split, or beyond a fitted subset).
pub const PLACE_ITERS: usize = 200;

/// The options' own checks against a fit of `n` rows.
fn check_options(opts: &TrainOptions, n: usize) -> Result<(), TrainError> {
    if opts.latent_dim == 0 {
        return Err(TrainError::ZeroLatent);
    }
    if opts.inducing == 0 {
        return Err(TrainError::ZeroInducing);
    }
    if opts.inducing > n {
        return Err(TrainError::TooFewRows {
            n,
            m: opts.inducing,
        });
    }
    if let Some(cap) = opts.fit_rows
        && cap < opts.inducing
    {
        return Err(TrainError::TooFewFitRows {
            fit_rows: cap,
            m: opts.inducing,
        });
    }
    if let Some(p) = &opts.prior
        && !(p.beta.is_finite() && p.beta >= 0.0 && p.width.is_finite() && p.width > 0.0)
    {
        return Err(TrainError::BadPrior(format!(
            "strength {} must be ≥ 0 and width {} > 0",
            p.beta, p.width
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three clusters of 40 rows seen through a smooth map into four columns.
    fn clusters() -> Mat<f64> {
        Mat::from_fn(120, 4, |i, j| {
            let (c, t) = ((i % 3) as f64, i as f64 * 0.61);
            let x = [c * 2.0 + 0.2 * t.sin(), (c - 1.0).powi(2) + 0.2 * t.cos()];
            [x[0], x[1], (x[0] * 0.8).sin(), x[0] * x[1]][j] + 0.01 * (t * 3.1).sin()
        })
    }

    /// The held-out bound is each new row's per-point bound in the ψ-statistics form at the
    /// q(x*) placement gives it (rows in the model's units), and rows like the fitted ones score
    /// higher than rows unlike them.
    #[test]
    fn the_held_out_bound_is_the_per_point_bound_at_the_placed_rows() {
        let y = clusters();
        let opts = TrainOptions {
            latent_dim: 2,
            inducing: 6,
            max_iters: 200,
            seed: 2,
            prior: Some(SeparationPrior::default()),
            standardise: true,
            fit_rows: None,
        };
        let cols: Vec<String> = ["a", "b", "c", "d"].map(String::from).to_vec();
        let fitted = Mat::from_fn(90, 4, |i, j| y[(i, j)]);
        let model =
            GplvmModel::train(cols, fitted.as_ref(), &opts, |_| ControlFlow::Continue(())).unwrap();
        let mut held = Mat::from_fn(30, 4, |i, j| y[(90 + i, j)]);
        held[(3, 1)] = f64::NAN;
        let bounds = model.held_out_bound(held.as_ref()).unwrap();
        let (mean, var) = model.infer_new(held.as_ref()).unwrap();
        let post = model.posterior().unwrap();
        let units = model.model_space(held.as_ref());
        for (i, b) in bounds.iter().enumerate() {
            let (want, _, _) = crate::gplvm::posterior::tests::new_point_bound(
                &post,
                units.subrows(i, 1),
                mean.subrows(i, 1),
                var.subrows(i, 1),
            );
            // The two forms sum terms of the size of β‖y*‖² that nearly cancel.
            assert!(
                (b - want).abs() < 1e-7 * want.abs().max(1.0),
                "row {i}: {b} {want}"
            );
        }
        // Rows far from every cluster are worse explained than the clusters' own.
        let far = Mat::from_fn(30, 4, |i, j| held[(i, j)] + 5.0);
        let worse = model.held_out_bound(far.as_ref()).unwrap();
        let mean_of = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        assert!(
            mean_of(&worse) < mean_of(&bounds) - 1.0,
            "{worse:?} {bounds:?}"
        );
    }

    /// A warm start begins on the rows the model fitted (its subset, drawn again from the
    /// seed), with its inducing points and more: adding inducing inputs never lowers the
    /// collapsed bound, so the first bound is at least the old optimum's. Fewer inducing
    /// points start from the old ones less the least used; a latent dimension of another
    /// size is refused.
    #[test]
    fn a_warm_start_begins_at_the_old_fit_and_resizes_its_inducing_points() {
        let opts = TrainOptions {
            latent_dim: 2,
            inducing: 5,
            max_iters: 300,
            seed: 4,
            prior: Some(SeparationPrior::default()),
            standardise: true,
            fit_rows: Some(90),
        };
        let cols: Vec<String> = ["a", "b", "c", "d"].map(String::from).to_vec();
        let go = |_: &Progress<'_>| ControlFlow::Continue(());
        let old = GplvmModel::train(cols, clusters().as_ref(), &opts, go).unwrap();
        for m in [7, 3] {
            let more = TrainOptions {
                inducing: m,
                ..opts.clone()
            };
            let mut first_z = None;
            let warm = old
                .train_warm(&more, WARM_STOP, |p| {
                    first_z.get_or_insert_with(|| p.params.z.clone());
                    ControlFlow::Continue(())
                })
                .unwrap();
            assert_eq!((warm.params.m(), warm.params.n()), (m, 120));
            assert_eq!(warm.fit.fitted_rows, Some(90));
            if m > 5 {
                let start = warm.fit.trace[0];
                assert!(
                    start >= old.fit.elbo - 1e-9 * old.fit.elbo.abs(),
                    "{start} < {}",
                    old.fit.elbo
                );
            }
            assert!(
                matches!(
                    warm.fit.stop,
                    Stop::Plateau | Stop::CostTolerance | Stop::GradientTolerance
                ) || warm.fit.iters == more.max_iters,
                "{:?}",
                warm.fit.stop
            );
            assert!(first_z.is_some());
        }
        let wider = TrainOptions {
            latent_dim: 3,
            ..opts.clone()
        };
        assert!(matches!(
            old.train_warm(&wider, WARM_STOP, go),
            Err(TrainError::WarmLatent { from: 2, to: 3 })
        ));
    }

    #[test]
    fn save_then_load_gives_the_same_model_to_the_last_bit() {
        let values = Mat::from_fn(30, 3, |i, j| {
            ((i * 7 + j * 3) as f64 * 0.37).sin() + 0.1 * j as f64
        });
        let opts = TrainOptions {
            latent_dim: 2,
            inducing: 5,
            max_iters: 40,
            seed: 2,
            prior: Some(SeparationPrior::default()),
            standardise: true,
            fit_rows: None,
        };
        let cols = vec!["a".into(), "b".into(), "c".into()];
        let model =
            GplvmModel::train(cols, values.as_ref(), &opts, |_| ControlFlow::Continue(())).unwrap();
        let path = std::env::temp_dir().join(format!("latentbn-model-{}.json", std::process::id()));
        model.save(&path).unwrap();
        let back = GplvmModel::load(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(back.params, model.params);
        assert_eq!(back.y, model.y);
        assert_eq!(back.fit.trace, model.fit.trace);
        assert_eq!(back.standardisation, model.standardisation);
        assert!(back.checksum.starts_with("crc32:"));
        let (a, b) = (model.assign_training(), back.assign_training());
        assert_eq!(a.hard, b.hard);
        assert_eq!(a.soft, b.soft);
    }

    /// A column constant on the training rows is set aside: the fit is the fit without it,
    /// new rows are read with it, and predictions give it back at its value.
    #[test]
    fn a_constant_column_is_set_aside_and_given_back() {
        let values = Mat::from_fn(30, 2, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
        let with = Mat::from_fn(30, 3, |i, j| match j {
            0 => values[(i, 0)],
            1 => 4.5,
            _ => values[(i, 1)],
        });
        let opts = TrainOptions {
            latent_dim: 2,
            inducing: 5,
            max_iters: 30,
            seed: 1,
            prior: None,
            standardise: true,
            fit_rows: None,
        };
        let go = |_: &Progress<'_>| ControlFlow::Continue(());
        let plain =
            GplvmModel::train(vec!["a".into(), "c".into()], values.as_ref(), &opts, go).unwrap();
        let cols = vec!["a".into(), "k".into(), "c".into()];
        let model = GplvmModel::train(cols, with.as_ref(), &opts, go).unwrap();
        assert_eq!(
            model.set_aside,
            vec![ConstantColumn {
                index: 1,
                value: 4.5
            }]
        );
        assert_eq!(model.params, plain.params);
        assert_eq!(model.y, plain.y);
        let fresh = Mat::from_fn(3, 3, |i, j| with[(i + 5, j)] + 0.01 * j as f64);
        let fresh_plain = Mat::from_fn(3, 2, |i, j| fresh[(i, [0, 2][j])]);
        assert_eq!(
            model.infer_new(fresh.as_ref()).unwrap(),
            plain.infer_new(fresh_plain.as_ref()).unwrap()
        );
        let (mean, var) = model.to_raw_units(model.y.as_ref().subrows(0, 2), &[0.25, 1.0]);
        assert_eq!((mean[(0, 1)], var[(1, 1)]), (4.5, 0.0));
        assert!((mean[(1, 2)] - with[(1, 2)]).abs() < 1e-12);
        let sd = plain.standardisation.as_ref().unwrap().sd[1];
        assert!((var[(0, 2)] - 0.25 * sd * sd).abs() < 1e-12);
        let all = Mat::from_fn(10, 2, |_, _| 7.0);
        let e = GplvmModel::train(vec!["a".into(), "b".into()], all.as_ref(), &opts, go);
        assert!(matches!(e, Err(TrainError::Constant { .. })));
    }

    /// A fit on a subset: its bound is over the drawn rows, every row gets its q(x), and the
    /// others are placed where the test rows' q(x*) would be.
    #[test]
    fn a_fit_on_a_subset_places_the_other_rows_as_test_rows() {
        let values = Mat::from_fn(60, 3, |i, j| {
            let t = i as f64 * 0.21;
            [t.sin(), t.cos(), 0.3 * (2.0 * t).sin()][j] + 0.01 * ((i * 13 + j) % 7) as f64
        });
        let opts = TrainOptions {
            latent_dim: 2,
            inducing: 6,
            max_iters: 60,
            seed: 4,
            prior: Some(SeparationPrior::default()),
            standardise: true,
            fit_rows: Some(25),
        };
        let cols = vec!["a".into(), "b".into(), "c".into()];
        let model = GplvmModel::train(cols, values.as_ref(), &opts, |p| {
            assert_eq!(p.params.n(), 25);
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!((model.params.n(), model.fitted_rows()), (60, 25));
        assert_eq!(model.y.nrows(), 60);
        let mut rng = StdRng::seed_from_u64(opts.seed);
        let rows = fit_subset(60, 25, &mut rng);
        let fitted = Observations::new(rows_of(model.y.as_ref(), &rows));
        let sub = Params {
            x_mean: rows_of(model.params.x_mean.as_ref(), &rows),
            x_var: rows_of(model.params.x_var.as_ref(), &rows),
            ..model.params.clone()
        };
        // The subset's parameters reproduce the fit's own bound.
        let (elbo, _, _) = super::super::fit::objective(&fitted, &sub, None).unwrap();
        assert!(
            (elbo - model.fit.elbo).abs() < 1e-9 * elbo.abs(),
            "{elbo} {}",
            model.fit.elbo
        );
        // The other rows are placed as test rows would be (and in their own order) ...
        let post = Posterior::new(&fitted, &sub).unwrap();
        let placed: Vec<usize> = (0..60).filter(|r| !rows.contains(r)).collect();
        assert_eq!(placed.len(), 35);
        let y_rest = rows_of(model.y.as_ref(), &placed);
        let (mean, var) = post.infer(y_rest.as_ref(), fitted.y(), &sub, PLACE_ITERS);
        for (i, &r) in placed.iter().enumerate() {
            for k in 0..2 {
                assert_eq!(model.params.x_mean[(r, k)], mean[(i, k)]);
                assert_eq!(model.params.x_var[(r, k)], var[(i, k)]);
            }
        }
        // ... higher on the per-point bound than where they started: the q(x) of the nearest
        // fitted row.
        let nearest = |r: usize| {
            (0..25)
                .min_by(|&a, &b| {
                    let d = |i: usize| {
                        (0..3)
                            .map(|j| (model.y[(r, j)] - fitted.y()[(i, j)]).powi(2))
                            .sum::<f64>()
                    };
                    d(a).total_cmp(&d(b))
                })
                .unwrap()
        };
        let near: Vec<usize> = placed.iter().map(|&r| nearest(r)).collect();
        let start_mean = rows_of(sub.x_mean.as_ref(), &near);
        let start_var = rows_of(sub.x_var.as_ref(), &near);
        let at = |m: &Mat<f64>, v: &Mat<f64>| {
            crate::gplvm::posterior::tests::new_point_bound(
                &post,
                y_rest.as_ref(),
                m.as_ref(),
                v.as_ref(),
            )
            .0
        };
        let (placed_bound, start_bound) = (at(&mean, &var), at(&start_mean, &start_var));
        assert!(placed_bound > start_bound, "{placed_bound} {start_bound}");
        // Asking for more rows than there are fits them all.
        let all = GplvmModel::train(
            vec!["a".into(), "b".into(), "c".into()],
            values.as_ref(),
            &TrainOptions {
                fit_rows: Some(60),
                ..opts.clone()
            },
            |_| ControlFlow::Continue(()),
        )
        .unwrap();
        assert_eq!(all.fit.fitted_rows, None);
    }
}
