//! `latentbn._latentbn`: the native half of the Python package — datasets from directories
//! or columns in memory ([`dataset`]), a stream's Bayesian GP-LVM ([`gplvm`]), a trained
//! pipeline with its network's questions ([`model`]) and a whole evaluated run saved as the
//! command line's run directory ([`run`]), over numpy arrays. The scikit-learn estimator around the GP-LVM is Python (`latentbn/discretiser.py`);
//! this module holds no policy.
//!
//! Long calls release the GIL and take it back every few optimiser steps only to run the
//! progress callback and to look for Ctrl-C (`KeyboardInterrupt` stops them). Errors are
//! [`LatentbnError`] with the library's one-line message, as the command line prints it.

mod dataset;
mod gplvm;
mod model;
mod run;

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(
    _latentbn,
    LatentbnError,
    PyException,
    "An error of latentbn: its message is the one the command line prints."
);

/// How often (in optimiser steps) a fit takes the GIL back for the callback and Ctrl-C.
const CHECK_EVERY: usize = 10;

fn error(e: impl std::fmt::Display) -> PyErr {
    LatentbnError::new_err(e.to_string())
}

/// What a class that pickles as its model file's text returns from `__reduce__`:
/// `(C.from_json, (text,))`.
type Reduced<'py> = (Bound<'py, PyAny>, (String,));

fn reduce_by_text<'py, C: pyo3::PyTypeInfo>(
    py: Python<'py>,
    text: String,
) -> PyResult<Reduced<'py>> {
    Ok((py.get_type::<C>().getattr("from_json")?, (text,)))
}

#[pymodule]
fn _latentbn(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<dataset::Dataset>()?;
    m.add_class::<gplvm::GplvmFit>()?;
    m.add_class::<model::Model>()?;
    m.add_class::<run::Run>()?;
    m.add_function(wrap_pyfunction!(dataset::dataset_from_columns, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::load_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(gplvm::fit_gplvm, m)?)?;
    m.add_function(wrap_pyfunction!(model::load_model, m)?)?;
    m.add_function(wrap_pyfunction!(model::train, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::load_run, m)?)?;
    m.add_function(wrap_pyfunction!(run::run_from_parts, m)?)?;
    m.add("LatentbnError", m.py().get_type::<LatentbnError>())?;
    Ok(())
}
