//! A stream's Bayesian GP-LVM from Python: `fit_gplvm` on a numpy array, and the fitted
//! model's latent space, states and new rows placed (the estimator's native half).

use crate::{CHECK_EVERY, Reduced, error, reduce_by_text};
use faer::{Mat, MatRef};
use latentbn::gplvm::model::{GplvmModel, TrainOptions};
use latentbn::gplvm::{Assignment, SeparationPrior};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use std::ops::ControlFlow;

/// A numpy array (rows × columns) as a faer matrix; NaN cells stay NaN (missing).
fn matrix(a: &PyReadonlyArray2<'_, f64>) -> Mat<f64> {
    let a = a.as_array();
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[[i, j]])
}

fn array<'py>(py: Python<'py>, m: MatRef<'_, f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// Hard states (N) and soft weights (N × M).
type States<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray2<f64>>);

/// Latent means and variances (each N × Q).
type Latent<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Hard states (N) and soft weights (N × M) as numpy arrays.
fn states<'py>(py: Python<'py>, a: &Assignment) -> States<'py> {
    let hard: Vec<i64> = a.hard.iter().map(|&k| k as i64).collect();
    (hard.into_pyarray(py), array(py, a.soft.as_ref()))
}

/// A fitted Bayesian GP-LVM of one stream (`latentbn::gplvm::GplvmModel`). Pickles (as the
/// model file's JSON), so that Dask workers and joblib receive it whole.
#[pyclass(module = "latentbn._latentbn", name = "GplvmFit", frozen)]
pub struct GplvmFit {
    model: GplvmModel,
}

#[pymethods]
impl GplvmFit {
    /// Latent means of the training rows (N × Q), GPy's `X.mean`.
    fn latent_mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array(py, self.model.params.x_mean.as_ref())
    }

    /// Latent variances of the training rows (N × Q), GPy's `X.variance`.
    fn latent_variance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array(py, self.model.params.x_var.as_ref())
    }

    /// Inducing inputs (M × Q), GPy's `Z`: the states' centres.
    fn inducing_inputs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array(py, self.model.params.z.as_ref())
    }

    /// ARD lengthscales (Q).
    fn lengthscales<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.model.params.lengthscales.clone().into_pyarray(py)
    }

    /// The variational bound at the end of the fit (over the fitted rows) and its iterations.
    #[getter]
    fn elbo(&self) -> f64 {
        self.model.fit.elbo
    }

    #[getter]
    fn iterations(&self) -> usize {
        self.model.fit.iters
    }

    /// The training rows' states: hard (N) and soft (N × M, rows summing to 1).
    fn training_states<'py>(&self, py: Python<'py>) -> States<'py> {
        states(py, &self.model.assign_training())
    }

    /// New rows (in the training data's units and columns) placed with the model fixed
    /// (GPy's `infer_newX`), then their states: hard (N*) and soft (N* × M).
    fn states_of<'py>(
        &self,
        py: Python<'py>,
        rows: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<States<'py>> {
        let y = self.checked(&rows)?;
        let a = py
            .detach(|| self.model.assign_new(y.as_ref()))
            .map_err(error)?;
        Ok(states(py, &a))
    }

    /// q(x*) of new rows: latent means and variances (each N* × Q).
    fn place<'py>(
        &self,
        py: Python<'py>,
        rows: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Latent<'py>> {
        let y = self.checked(&rows)?;
        let (mean, var) = py
            .detach(|| self.model.infer_new(y.as_ref()))
            .map_err(error)?;
        Ok((array(py, mean.as_ref()), array(py, var.as_ref())))
    }

    /// The model file's text, sealed with its checksum (what `latentbn gplvm train --out`
    /// writes).
    fn to_json(&self) -> PyResult<String> {
        self.model.to_text().map_err(error)
    }

    /// A model from its file's text (checked as a model file is).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        GplvmModel::parse(text, "the model text")
            .map(|model| GplvmFit { model })
            .map_err(error)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        reduce_by_text::<Self>(py, self.to_json()?)
    }
}

impl GplvmFit {
    /// New rows as a matrix, refused when their columns are not the model's.
    fn checked(&self, rows: &PyReadonlyArray2<'_, f64>) -> PyResult<Mat<f64>> {
        let d = self.model.columns.len();
        let got = rows.as_array().ncols();
        if got != d {
            return Err(error(format!(
                "the model was fitted on {d} columns, these rows have {got}"
            )));
        }
        Ok(matrix(rows))
    }
}

/// Fits a stream's Bayesian GP-LVM to `rows` (N × D; NaN: missing) with the separation prior
/// on the inducing inputs (eq. 6) unless `prior_beta` is None. `callback(iteration, bound)`,
/// when given, is called every few steps; Ctrl-C stops the fit with `KeyboardInterrupt`.
#[pyfunction]
#[pyo3(signature = (rows, *, latent_dim, inducing, max_iters, seed, prior_beta, prior_width, standardise, fit_rows=None, columns=None, callback=None))]
#[allow(clippy::too_many_arguments)]
pub fn fit_gplvm(
    py: Python<'_>,
    rows: PyReadonlyArray2<'_, f64>,
    latent_dim: usize,
    inducing: usize,
    max_iters: usize,
    seed: u64,
    prior_beta: Option<f64>,
    prior_width: f64,
    standardise: bool,
    fit_rows: Option<usize>,
    columns: Option<Vec<String>>,
    callback: Option<Py<PyAny>>,
) -> PyResult<GplvmFit> {
    let y = matrix(&rows);
    let columns = columns.unwrap_or_else(|| (0..y.ncols()).map(|j| format!("x{j}")).collect());
    if columns.len() != y.ncols() {
        return Err(error(format!(
            "{} column names for {} columns",
            columns.len(),
            y.ncols()
        )));
    }
    let opts = TrainOptions {
        latent_dim,
        inducing,
        max_iters,
        seed,
        prior: prior_beta.map(|beta| SeparationPrior {
            beta,
            width: prior_width,
        }),
        standardise,
        fit_rows,
    };
    let mut stopped: Option<PyErr> = None;
    let fitted = py.detach(|| {
        GplvmModel::train(columns, y.as_ref(), &opts, |p| {
            if p.iter % CHECK_EVERY != 0 {
                return ControlFlow::Continue(());
            }
            Python::attach(|py| {
                let outcome = py.check_signals().and_then(|()| match &callback {
                    Some(f) => f.call1(py, (p.iter, p.elbo)).map(drop),
                    None => Ok(()),
                });
                match outcome {
                    Ok(()) => ControlFlow::Continue(()),
                    Err(e) => {
                        stopped = Some(e);
                        ControlFlow::Break(())
                    }
                }
            })
        })
    });
    if let Some(e) = stopped {
        return Err(e);
    }
    fitted.map(|model| GplvmFit { model }).map_err(error)
}
