//! A dataset from Python: a directory the command line reads (`load_dataset`), or columns in
//! memory — a pandas DataFrame's or numpy arrays, declared as `streams.json` declares them —
//! checked as the library checks a directory (`dataset_from_columns`; the declarations are
//! normalised in `latentbn/data.py`).

use crate::error;
use latentbn::dataset::{Column, Dataset as Data, MISSING, Manifest, StreamValues};
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;
use std::path::PathBuf;

/// A dataset (`latentbn::dataset::Dataset`): the streams' declarations, every row's values and
/// the train/test split. Pickles as its manifest and columns.
#[pyclass(module = "latentbn._latentbn", name = "Dataset", frozen)]
pub struct Dataset {
    pub(crate) data: Data,
}

#[pymethods]
impl Dataset {
    /// The number of rows.
    #[getter]
    fn rows(&self) -> usize {
        self.data.rows
    }

    /// The streams' names, in declaration order.
    #[getter]
    fn streams(&self) -> Vec<String> {
        (self.data.manifest.streams.iter())
            .map(|s| s.name.clone())
            .collect()
    }

    /// The test split's rows (0-based, increasing).
    #[getter]
    fn test_rows(&self) -> Vec<usize> {
        self.data.manifest.split.test.clone()
    }

    /// The manifest, `streams.json`'s text (with the split's test rows).
    fn manifest(&self) -> String {
        serde_json::to_string_pretty(&self.data.manifest).expect("a manifest serialises")
    }

    /// Writes the dataset directory (`streams.json` and its CSV) the command line and
    /// `train` read; each file is written whole or not at all.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.data.save(&path)).map_err(error)
    }

    /// The same declarations, split and cells, a missing cell equal to a missing cell.
    fn __eq__(&self, other: &Self) -> bool {
        let (a, b) = (&self.data, &other.data);
        let same_values = a.values.len() == b.values.len()
            && a.values.iter().zip(&b.values).all(|pair| match pair {
                (StreamValues::Continuous(x), StreamValues::Continuous(y)) => {
                    x.len() == y.len()
                        && x.iter()
                            .zip(y)
                            .all(|(p, q)| p == q || (p.is_nan() && q.is_nan()))
                }
                (x, y) => x == y,
            });
        same_values
            && (&a.manifest, a.rows, &a.row_objects, &a.truth)
                == (&b.manifest, b.rows, &b.row_objects, &b.truth)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Columns<'py>)> {
        let numbers = PyDict::new(py);
        let texts = PyDict::new(py);
        let (m, rows) = (&self.data.manifest, self.data.rows);
        for (s, v) in m.streams.iter().zip(&self.data.values) {
            match v {
                StreamValues::Continuous(v) => {
                    let d = s.columns.len();
                    for (j, c) in s.columns.iter().enumerate() {
                        let col: Vec<f64> = (0..rows).map(|r| v[r * d + j]).collect();
                        numbers.set_item(c, col.into_pyarray(py))?;
                    }
                }
                StreamValues::Discrete(v) => {
                    let col: Vec<Option<&str>> = (v.iter())
                        .map(|&k| (k != MISSING).then(|| s.states[k as usize].as_str()))
                        .collect();
                    texts.set_item(&s.columns[0], col)?;
                }
            }
        }
        if let (Some(c), Some(objects)) = (&m.object_column, &self.data.row_objects) {
            let col: Vec<&str> = (objects.iter())
                .map(|&k| m.objects[k].name.as_str())
                .collect();
            texts.set_item(c, col)?;
        }
        let f = py
            .import("latentbn._latentbn")?
            .getattr("dataset_from_columns")?;
        Ok((f, (self.manifest(), rows, numbers, texts)))
    }
}

/// What `Dataset.__reduce__` hands to `dataset_from_columns`: the manifest, the rows and
/// the columns.
type Columns<'py> = (String, usize, Bound<'py, PyDict>, Bound<'py, PyDict>);

/// The dataset of a directory (`streams.json` and its CSV), as every command reads it.
#[pyfunction]
pub fn load_dataset(py: Python<'_>, path: PathBuf) -> PyResult<Dataset> {
    py.detach(|| Data::load(&path))
        .map(|data| Dataset { data })
        .map_err(error)
}

/// A dataset from a manifest (`streams.json`'s JSON text) and its columns: `numbers` maps a
/// column to its values (float64, NaN missing), `texts` a column to its cells (`None`
/// missing), each of `rows` values; checked as a directory is.
#[pyfunction]
pub fn dataset_from_columns(
    manifest: &str,
    rows: usize,
    numbers: HashMap<String, PyReadonlyArray1<'_, f64>>,
    texts: HashMap<String, Vec<Option<String>>>,
) -> PyResult<Dataset> {
    const SOURCE: &str = "the data frame";
    let manifest = Manifest::parse(manifest, SOURCE).map_err(error)?;
    let mut columns: HashMap<String, Column> = texts
        .into_iter()
        .map(|(k, v)| (k, Column::Texts(v)))
        .collect();
    for (k, v) in numbers {
        let values = v.as_array().iter().copied().collect();
        columns.insert(k, Column::Numbers(values));
    }
    Data::from_columns(manifest, SOURCE, rows, &columns)
        .map(|data| Dataset { data })
        .map_err(error)
}
