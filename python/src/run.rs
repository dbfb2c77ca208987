//! A whole run from Python, as `latentbn run` makes it: the trained pipeline, its evaluation
//! (Table I, Fig. 2, the structure, the discretisers side by side) and the data — saved to and
//! loaded from the run directory the command line, the explorer and `latentbn infer` read.

use crate::dataset::Dataset;
use crate::error;
use crate::model::{Model, fit};
use latentbn::dataset::Dataset as Data;
use latentbn::pipeline::report::{report_json, report_markdown};
use latentbn::pipeline::{Evaluation, PipelineModel, RunDir, evaluate};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

/// A trained and evaluated run: its model, its evaluation's report and its data.
#[pyclass(module = "latentbn._latentbn", name = "Run", frozen)]
pub struct Run {
    model: PipelineModel,
    evaluation: Evaluation,
    data: Option<Data>,
    /// Seconds per stage (train, evaluate, total), as the report gives them.
    seconds: Vec<(String, f64)>,
}

#[pymethods]
impl Run {
    /// The trained pipeline and its network.
    #[getter]
    fn model(&self) -> Model {
        Model::from(self.model.clone())
    }

    /// The data the run was trained and evaluated on (`None` for a run directory without it).
    #[getter]
    fn dataset(&self) -> Option<Dataset> {
        self.data.clone().map(|data| Dataset { data })
    }

    /// The report as JSON text (report.json's): Table I, its soft-evidence column, the 5-NN,
    /// the structure check, the discretisers side by side, each stream's Q, M and K.
    fn report_json(&self) -> String {
        let report = report_json(&self.evaluation, &self.seconds);
        serde_json::to_string_pretty(&report).expect("a report serialises")
    }

    /// The report as a dict (report.json's, read by `json.loads`).
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?
            .call_method1("loads", (self.report_json(),))
    }

    /// The report as Markdown (report.md's).
    fn report_markdown(&self) -> String {
        report_markdown(&self.evaluation, &self.seconds)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Parts)> {
        let f = py.import("latentbn._latentbn")?.getattr("run_from_parts")?;
        let evaluation = serde_json::to_string(&self.evaluation).map_err(error)?;
        let model = self.model.to_text().map_err(error)?;
        Ok((f, (model, evaluation, self.dataset(), self.seconds.clone())))
    }

    /// Writes the run directory: model.json, evaluation.json, report.json and .md, the
    /// network (BIF, GraphML), states.csv and the data in `data/` — what `latentbn app`,
    /// `latentbn render` and `latentbn infer --model` open. Each file is written whole or not
    /// at all.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| -> std::io::Result<()> {
            RunDir::save(&path, &self.model, &self.evaluation)?;
            RunDir::write_reports(&path, &self.evaluation, &self.seconds)?;
            if let Some(data) = &self.data {
                RunDir::write_states(&path, &self.model, data)?;
                data.save(&path.join("data"))
                    .map_err(std::io::Error::other)?;
            }
            Ok(())
        })
        .map_err(|e| error(format!("{}: {e}", path.display())))
    }
}

/// Trains and evaluates the pipeline on `data` (a `Dataset` or a dataset directory) with
/// `config` (the TOML file's keys as JSON), as `latentbn run --no-figures` does.
#[pyfunction]
#[pyo3(signature = (data, config=None, callback=None))]
pub fn run(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    config: Option<String>,
    callback: Option<Py<PyAny>>,
) -> PyResult<Run> {
    let start = Instant::now();
    let (model, data, (evaluation, trained)) = fit(py, data, config, callback, |model, data| {
        let trained = start.elapsed().as_secs_f64();
        evaluate(model, data)
            .map(|e| (e, trained))
            .map_err(|e| e.to_string())
    })?;
    let total = start.elapsed().as_secs_f64();
    let seconds = vec![
        ("train".to_string(), trained),
        ("evaluate".to_string(), total - trained),
        ("total".to_string(), total),
    ];
    Ok(Run {
        model,
        evaluation,
        data: Some(data),
        seconds,
    })
}

/// Reads a run directory (`latentbn run`'s or `Run.save`'s) with its data when it has them.
#[pyfunction]
pub fn load_run(py: Python<'_>, path: PathBuf) -> PyResult<Run> {
    let dir = py.detach(|| RunDir::load(&path, None)).map_err(error)?;
    let report = std::fs::read_to_string(path.join("report.json")).ok();
    // The stage times the report was written with, so that a saved run's report reads back.
    let seconds = report
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.get("seconds").and_then(|s| s.as_object()).cloned())
        .map(|times| {
            (times.into_iter())
                .filter_map(|(k, v)| v.as_f64().map(|v| (k, v)))
                .collect()
        })
        .unwrap_or_default();
    Ok(Run {
        model: dir.model,
        evaluation: dir.evaluation,
        data: dir.data.map(|(d, _)| d),
        seconds,
    })
}

/// What `Run.__reduce__` hands to [`run_from_parts`]: the model's sealed text, the
/// evaluation's JSON, the data and the stage times.
type Parts = (String, String, Option<Dataset>, Vec<(String, f64)>);

/// A run from the parts it pickles as (the model text is checked as a model file is).
#[pyfunction]
pub fn run_from_parts(
    model: &str,
    evaluation: &str,
    dataset: Option<PyRef<'_, Dataset>>,
    seconds: Vec<(String, f64)>,
) -> PyResult<Run> {
    Ok(Run {
        model: PipelineModel::parse(model, "the pickled run").map_err(error)?,
        evaluation: serde_json::from_str(evaluation)
            .map_err(|e| error(format!("the pickled run's evaluation: {e}")))?,
        data: dataset.map(|d| d.data.clone()),
        seconds,
    })
}
