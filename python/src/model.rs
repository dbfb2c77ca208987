//! A trained pipeline from Python: `train` on a dataset directory with the TOML file's keys as
//! a dict, `load_model` of a run's model.json, and the network's questions (`query`) with
//! hard, observed-vector or soft evidence, as `latentbn infer` asks them.

use crate::dataset::Dataset;
use crate::{CHECK_EVERY, Reduced, error, reduce_by_text};
use latentbn::bn::DiscreteData;
use latentbn::bn::query::likelihoods;
use latentbn::dataset::Dataset as Data;
use latentbn::pipeline::config::EvidenceMode;
use latentbn::pipeline::discrete::place_rows;
use latentbn::pipeline::partition::{
    LevelTable, columns_len, level_ks, partition_levels, question_counts,
};
use latentbn::pipeline::{
    Event, PipelineConfig, PipelineModel, relearn_network, restate_network, train as train_pipeline,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use rand::SeedableRng;
use rand::rngs::StdRng;
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A trained pipeline (`latentbn::pipeline::PipelineModel`): the streams' GP-LVMs, their
/// states and the network over them. Pickles as its model file's sealed text.
#[pyclass(module = "latentbn._latentbn", name = "Model", frozen)]
pub struct Model {
    model: PipelineModel,
}

/// Evidence as a question gives it: state names, observed vectors of continuous streams and
/// per-state likelihoods (soft), read from Python before the GIL is released.
struct Asked {
    names: BTreeMap<String, String>,
    vectors: Vec<(String, Vec<f64>)>,
    soft: BTreeMap<String, Vec<f64>>,
}

impl Asked {
    fn of(
        evidence: Option<&Bound<'_, PyDict>>,
        soft: Option<BTreeMap<String, Vec<f64>>>,
    ) -> PyResult<Asked> {
        let (mut names, mut vectors) = (BTreeMap::new(), Vec::new());
        for (k, v) in evidence.iter().flat_map(|e| e.iter()) {
            let name: String = k.extract()?;
            if v.is_instance_of::<PyString>() {
                names.insert(name, v.extract::<String>()?);
            } else {
                let x: Vec<f64> = v.extract().map_err(|_| {
                    error(format!(
                        "evidence '{name}': a state name or a vector of numbers"
                    ))
                })?;
                vectors.push((name, x));
            }
        }
        Ok(Asked {
            names,
            vectors,
            soft: soft.unwrap_or_default(),
        })
    }

    /// The posterior over `target`'s states given this evidence, and `target`'s index.
    fn posterior(&self, model: &PipelineModel, target: &str) -> PyResult<(usize, Vec<f64>)> {
        let mut ev = model.evidence(&self.names).map_err(error)?;
        for (name, x) in &self.vectors {
            let s = model.stream(name).map_err(error)?;
            ev.push((s, model.observed(s, x).map_err(error)?));
        }
        for (name, values) in &self.soft {
            let (v, e) = likelihoods(&model.network, name, values, true).map_err(error)?;
            if ev.iter().any(|(s, _)| *s == v) {
                return Err(error(format!(
                    "'{name}' is given as evidence and as soft evidence"
                )));
            }
            ev.push((v, e));
        }
        let t = model.stream(target).map_err(error)?;
        if ev.iter().any(|(s, _)| *s == t) {
            return Err(error(format!("'{target}' is both the target and observed")));
        }
        Ok((t, model.posterior(&ev, t).map_err(error)?))
    }
}

impl From<PipelineModel> for Model {
    fn from(model: PipelineModel) -> Self {
        Model { model }
    }
}

/// A run directory's model.json, or the file itself.
fn model_file(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join("model.json")
    } else {
        path.to_path_buf()
    }
}

#[pymethods]
impl Model {
    /// The streams (the network's nodes), in the data's order.
    #[getter]
    fn streams(&self) -> Vec<String> {
        self.model.streams.iter().map(|s| s.name.clone()).collect()
    }

    /// The states of `stream`.
    fn states(&self, stream: &str) -> PyResult<Vec<String>> {
        let s = self.model.stream(stream).map_err(error)?;
        Ok(self.model.network.vars[s].states.clone())
    }

    /// The network's edges as (parent, child) names.
    fn edges(&self) -> Vec<(String, String)> {
        let net = &self.model.network;
        (0..net.vars.len())
            .flat_map(|c| {
                net.parents[c]
                    .iter()
                    .map(move |&p| (net.vars[p].name.clone(), net.vars[c].name.clone()))
            })
            .collect()
    }

    /// The parents of `stream`, in the order its CPT's rows enumerate them.
    fn parents(&self, stream: &str) -> PyResult<Vec<String>> {
        let s = self.model.stream(stream).map_err(error)?;
        let net = &self.model.network;
        Ok(net.parents[s]
            .iter()
            .map(|&p| net.vars[p].name.clone())
            .collect())
    }

    /// The network as BIF text, as a run directory's `network.bif` holds it (pgmpy's
    /// `BIFReader`, `latentbn bn …`).
    fn to_bif(&self) -> String {
        latentbn::bn::bif::to_bif(&self.model.network)
    }

    /// p(stream | parents) as an array of (parent configurations × states): row j is the
    /// configuration whose last parent varies fastest (pgmpy's and BIF's order).
    fn cpt<'py>(&self, py: Python<'py>, stream: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let s = self.model.stream(stream).map_err(error)?;
        let net = &self.model.network;
        let r = net.vars[s].card();
        let rows = net.cpts[s].len() / r;
        Ok(Array2::from_shape_fn((rows, r), |(j, k)| net.cpts[s][j * r + k]).into_pyarray(py))
    }

    /// p(target | evidence) by state name. `evidence` maps a stream to a state name or, for a
    /// continuous stream, an observed vector in its units (placed through its GP-LVM); `soft`
    /// maps a stream to a likelihood per state (virtual evidence).
    #[pyo3(signature = (target, evidence=None, soft=None))]
    fn query(
        &self,
        py: Python<'_>,
        target: &str,
        evidence: Option<&Bound<'_, PyDict>>,
        soft: Option<BTreeMap<String, Vec<f64>>>,
    ) -> PyResult<BTreeMap<String, f64>> {
        let asked = Asked::of(evidence, soft)?;
        let model = &self.model;
        py.detach(|| {
            let (t, p) = asked.posterior(model, target)?;
            Ok(model.network.vars[t]
                .states
                .iter()
                .cloned()
                .zip(p)
                .collect())
        })
    }

    /// `n` samples of continuous `stream` given the evidence (as `query` takes it), decoded
    /// through its GP into the stream's units (eq. 9): the network's posterior over the
    /// stream's states reweights its latent mixture, latent points are drawn from it (seeded
    /// by `seed`) and mapped through the GP. Returns the predictive means and variances
    /// (each n × the stream's columns) and the latent points (n × Q).
    #[pyo3(signature = (stream, evidence=None, soft=None, n=100, seed=0))]
    #[allow(clippy::type_complexity)]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        stream: &str,
        evidence: Option<&Bound<'_, PyDict>>,
        soft: Option<BTreeMap<String, Vec<f64>>>,
        n: usize,
        seed: u64,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let asked = Asked::of(evidence, soft)?;
        let model = &self.model;
        let decoded = py.detach(|| {
            let (s, mu) = asked.posterior(model, stream)?;
            let mut rng = StdRng::seed_from_u64(seed);
            model.decode(s, &mu, n, &mut rng).map_err(error)
        })?;
        let array = |m: &faer::Mat<f64>| {
            Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
        };
        Ok((
            array(&decoded.mean),
            array(&decoded.variance),
            array(&decoded.latent),
        ))
    }

    /// Every stream's state of each row of `data` (a `Dataset` with the model's streams), as
    /// `latentbn states` places them: a continuous stream's rows with its GP-LVM fixed (GPy's
    /// `infer_newX`), a discrete stream's cell as it is. An (n × streams) array of state
    /// indices in the order of `streams` (names: `states(stream)`), −1 where a stream is
    /// missing on a row. `rows`: "all", "train" or "test".
    #[pyo3(signature = (data, rows="all"))]
    fn place<'py>(
        &self,
        py: Python<'py>,
        data: PyRef<'_, Dataset>,
        rows: &str,
    ) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let data = &data.data;
        let rows = named_rows(data, rows)?;
        let model = &self.model;
        let states = py.detach(|| {
            model.check_data(data).map_err(error)?;
            place_rows(model, data, &rows, EvidenceMode::Hard).map_err(error)
        })?;
        let k = states.vars.len();
        Ok(Array2::from_shape_fn((rows.len(), k), |(r, v)| {
            if states.unobserved(v, r) {
                -1
            } else {
                i64::from(states.columns[v][r])
            }
        })
        .into_pyarray(py))
    }

    /// A partition's rows through the model at every candidate number of states, for the
    /// numbers of states to be chosen again over all partitions (`restate`): `(states, sums)`,
    /// states an (n × columns) int16 array (compact: a partition's table travels) — each
    /// stream's state at the model's K, or one
    /// column per candidate K of a stream whose K is chosen; −1 where a row misses the stream
    /// — and sums a float64 array of each candidate level's additive emission terms. Two
    /// partitions' distinct rows with their counts, and their sums, add.
    #[pyo3(signature = (data, rows = "all"))]
    fn levels<'py>(
        &self,
        py: Python<'py>,
        data: PyRef<'_, Dataset>,
        rows: &str,
    ) -> PyResult<Levels<'py>> {
        let data = &data.data;
        let rows = named_rows(data, rows)?;
        let model = &self.model;
        let l = py.detach(|| partition_levels(model, data, &rows).map_err(error))?;
        let states =
            Array2::from_shape_vec((l.rows, l.columns), l.states).expect("rows × columns states");
        Ok((states.into_pyarray(py), l.sums.into_pyarray(py)))
    }

    /// The model's question asked of a dataset's rows (`rows`: all, train or test) whose
    /// target is observed, with the evidence Table I uses: `(classes, counts, log_likelihood)`
    /// — the target's states, the confusion matrix's counts (true × predicted, int64) and
    /// Σ ln p(true | evidence) — or None when the model has no question. Over a run's test
    /// rows it is the report's Table I; over partitions the counts and sums add.
    #[pyo3(signature = (data, rows = "all"))]
    fn confusion<'py>(
        &self,
        py: Python<'py>,
        data: PyRef<'_, Dataset>,
        rows: &str,
    ) -> PyResult<Option<Confusion<'py>>> {
        let data = &data.data;
        let rows = named_rows(data, rows)?;
        let model = &self.model;
        let asked = py.detach(|| question_counts(model, data, &rows).map_err(error))?;
        Ok(asked.map(|q| {
            let k = q.classes.len();
            let counts = Array2::from_shape_fn((k, k), |(t, p)| q.counts[t][p] as i64);
            (q.classes, counts.into_pyarray(py), q.log_likelihood)
        }))
    }

    /// The model with each merged stream's number of states chosen again over the rows that
    /// `states` (distinct rows of `levels`' columns) with `counts` and the partitions' summed
    /// `sums` describe — by the joint criterion training uses, from the same start — and its
    /// network learned from them; the GP-LVMs and latent mixtures stay.
    fn restate(
        &self,
        py: Python<'_>,
        states: PyReadonlyArray2<'_, i16>,
        counts: PyReadonlyArray1<'_, f64>,
        sums: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Model> {
        let width = columns_len(&level_ks(&self.model));
        if states.as_array().ncols() != width {
            return Err(error(format!(
                "states: {} columns for the model's {width} level columns (are these levels of this model?)",
                states.as_array().ncols()
            )));
        }
        let table = LevelTable {
            states: states.as_array().iter().copied().collect(),
            counts: counts.as_array().iter().copied().collect(),
            sums: sums.as_array().iter().copied().collect(),
        };
        let model = &self.model;
        py.detach(|| restate_network(model, &table))
            .map(Model::from)
            .map_err(error)
    }

    /// The model with its network learned again from `states` (an (n × streams) array of
    /// state indices in the order of `streams`, −1 missing: what `place` gives) with `counts`
    /// (n row weights; default 1 each): the partitions' distinct rows with their summed
    /// counts are all a run past one machine sends to the reduce. The structure by the run's
    /// own search and score, the CPTs as training fits them; the GP-LVMs and states stay.
    #[pyo3(signature = (states, counts=None))]
    fn relearn(
        &self,
        py: Python<'_>,
        states: PyReadonlyArray2<'_, i64>,
        counts: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Model> {
        let net = &self.model.network;
        let a = states.as_array();
        let (n, k) = a.dim();
        if k != net.vars.len() {
            return Err(error(format!(
                "states: {k} columns for the model's {} streams",
                net.vars.len()
            )));
        }
        let weights: Option<Vec<f64>> = counts.map(|c| c.as_array().iter().copied().collect());
        if let Some(w) = &weights {
            if w.len() != n {
                return Err(error(format!("counts: {} values for {n} rows", w.len())));
            }
            if let Some(bad) = w.iter().find(|c| !(c.is_finite() && **c >= 0.0)) {
                return Err(error(format!("counts: {bad} is not a count")));
            }
        }
        let mut columns = vec![vec![0u32; n]; k];
        let mut observed = vec![vec![true; n]; k];
        for r in 0..n {
            for v in 0..k {
                let x = a[(r, v)];
                let card = net.vars[v].card() as i64;
                match x {
                    -1 => observed[v][r] = false,
                    x if (0..card).contains(&x) => columns[v][r] = x as u32,
                    x => {
                        return Err(error(format!(
                            "states: row {r}, stream '{}': {x} is not one of its {card} states (or -1)",
                            net.vars[v].name
                        )));
                    }
                }
            }
        }
        let mut data = DiscreteData {
            vars: net.vars.clone(),
            columns,
            weights,
            soft: vec![None; k],
        };
        for (v, seen) in observed.iter().enumerate() {
            data.mark_unobserved(v, seen);
        }
        let model = &self.model;
        py.detach(|| relearn_network(model, &data))
            .map(Model::from)
            .map_err(error)
    }

    /// The network as pgmpy's `DiscreteBayesianNetwork` (pgmpy installed): the same nodes,
    /// edges, state names and CPTs.
    fn to_pgmpy<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        slf.py()
            .import("latentbn._pgmpy")?
            .getattr("to_pgmpy")?
            .call1((slf,))
    }

    /// Writes the model file (what `latentbn infer --model` and `latentbn states` read).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.model
            .save(&path)
            .map_err(|e| error(format!("{}: {e}", path.display())))
    }

    /// The model file's sealed text.
    fn to_json(&self) -> PyResult<String> {
        self.model.to_text().map_err(error)
    }

    /// A model from its file's text (checked and prepared as a model file is).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        PipelineModel::parse(text, "the model text")
            .map(|model| Model { model })
            .map_err(error)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        reduce_by_text::<Self>(py, self.to_json()?)
    }
}

/// Reads a run directory's model.json (or a model file).
#[pyfunction]
pub fn load_model(py: Python<'_>, path: PathBuf) -> PyResult<Model> {
    let file = model_file(&path);
    py.detach(|| PipelineModel::load(&file))
        .map(|model| Model { model })
        .map_err(error)
}

/// Trains the pipeline on `data` — a [`Dataset`] or a dataset directory (`streams.json` and
/// its CSV) — with `config`, the keys of the TOML configuration file as a dict (docs/cli.md;
/// missing keys take their defaults). `callback(stage)` is called at each stage; Ctrl-C stops
/// the training.
#[pyfunction]
#[pyo3(signature = (data, config=None, callback=None))]
pub fn train(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    config: Option<String>,
    callback: Option<Py<PyAny>>,
) -> PyResult<Model> {
    fit(py, data, config, callback, |_, _| Ok(())).map(|(model, _, ())| Model { model })
}

/// The data of a `train` or `run` call: a [`Dataset`] or a dataset directory.
enum Source {
    Given(Box<Data>),
    Directory(PathBuf),
}

/// Trains the pipeline as [`train`] describes, then runs `then(model, data)` with the GIL
/// still released (the evaluation of `run`); the model, the data and what `then` gave.
pub(crate) fn fit<T: Send>(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    config: Option<String>,
    callback: Option<Py<PyAny>>,
    then: impl FnOnce(&PipelineModel, &Data) -> Result<T, String> + Send,
) -> PyResult<(PipelineModel, Data, T)> {
    let source = match data.cast::<Dataset>() {
        Ok(d) => Source::Given(Box::new(d.get().data.clone())),
        Err(_) => Source::Directory(data.extract()?),
    };
    let config: PipelineConfig = match config {
        Some(json) => {
            serde_json::from_str(&json).map_err(|e| error(format!("the configuration: {e}")))?
        }
        None => PipelineConfig::default(),
    };
    let stopped: Mutex<Option<PyErr>> = Mutex::new(None);
    let trained = py.detach(|| -> Result<_, String> {
        let data = match source {
            Source::Given(d) => *d,
            Source::Directory(p) => Data::load(&p).map_err(|e| e.to_string())?,
        };
        let events = |e: Event<'_>| -> ControlFlow<()> {
            // The GIL is taken at each stage, and every few optimiser steps for Ctrl-C only.
            let stage = match e {
                Event::Stage(s) => Some(s.to_string()),
                Event::StreamDone { stream, .. } => Some(format!("{stream} fitted")),
                Event::Iteration { iter, .. } if iter % CHECK_EVERY == 0 => None,
                _ => return ControlFlow::Continue(()),
            };
            let outcome = Python::attach(|py| {
                py.check_signals()?;
                match (&callback, stage) {
                    (Some(f), Some(s)) => f.call1(py, (s,)).map(drop),
                    _ => Ok(()),
                }
            });
            match outcome {
                Ok(()) => ControlFlow::Continue(()),
                Err(e) => {
                    *stopped.lock().expect("one error") = Some(e);
                    ControlFlow::Break(())
                }
            }
        };
        let model = train_pipeline(&data, &config, &events).map_err(|e| e.to_string())?;
        let extra = then(&model, &data)?;
        Ok((model, data, extra))
    });
    if let Some(e) = stopped.into_inner().expect("one error") {
        return Err(e);
    }
    trained.map_err(error)
}

/// `Model.levels`' answer: the rows' states at every level, and the levels' sums.
type Levels<'py> = (Bound<'py, PyArray2<i16>>, Bound<'py, PyArray1<f64>>);

/// `Model.confusion`'s answer: the classes, the counts (true × predicted), Σ ln p(true).
type Confusion<'py> = (Vec<String>, Bound<'py, PyArray2<i64>>, f64);

/// The rows a call names: `all`, `train` or `test` of `data`.
fn named_rows(data: &Data, rows: &str) -> PyResult<Vec<usize>> {
    match rows {
        "all" => Ok((0..data.rows).collect()),
        "train" => Ok(data.train_rows()),
        "test" => Ok(data.manifest.split.test.clone()),
        other => Err(error(format!(
            "rows: '{other}' is not one of all, train, test"
        ))),
    }
}
