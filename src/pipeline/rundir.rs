//! A run directory written by `latentbn run`: the model, its evaluation, the dataset it was
//! trained on (beside it in `data/`, or named by `run.json`) — what figures, the app and
//! `infer` read back.

use super::{Evaluation, PipelineModel};
use crate::dataset::{Dataset, Split};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Where a load reports how far it is: the part being read (`model.json`, `posteriors`,
/// `evaluation.json`) and the fraction of it done; `Break` cancels the load.
pub type OnLoad<'a> = &'a mut dyn FnMut(&str, f64) -> ControlFlow<()>;

/// A loaded run directory.
pub struct RunDir {
    pub model: PipelineModel,
    pub evaluation: Evaluation,
    /// The dataset and its directory (`--data`, or RUNDIR/data when it exists).
    pub data: Option<(Dataset, PathBuf)>,
}

/// Why a run directory cannot be read; one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    #[error(transparent)]
    Model(#[from] crate::sealed::LoadError),
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: not an evaluation written by `latentbn run`: {detail}")]
    Evaluation { file: String, detail: String },
    #[error(transparent)]
    Data(#[from] crate::dataset::DatasetError),
    #[error("{data}: not the data of the model in {dir}: {detail}")]
    Mismatch {
        data: String,
        dir: String,
        detail: String,
    },
}

/// The file of a run directory that names the dataset directory it was trained on and the
/// rows it held out.
pub const SOURCE: &str = "run.json";

#[derive(serde::Serialize, serde::Deserialize)]
struct Source {
    /// The dataset directory, absolute.
    data: PathBuf,
    /// The split the run used, its test rows listed: `streams.json`'s `split` as written, so a
    /// split drawn from a seed can be given again as it was (runs before it have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    split: Option<Split>,
}

impl RunDir {
    /// Writes `dir/run.json` naming `data` (made absolute), the dataset directory the run was
    /// trained on, so the run opens with its data from wherever it is opened, and its `split`
    /// with the test rows listed (a value `streams.json` takes), so a drawn split can be
    /// repeated.
    pub fn record_data(dir: &Path, data: &Path, split: &Split) -> std::io::Result<()> {
        let data = std::fs::canonicalize(data)?;
        let source = Source {
            data,
            split: Some(split.clone()),
        };
        let json = serde_json::to_vec(&source).map_err(std::io::Error::other)?;
        crate::fsutil::write_atomic(&dir.join(SOURCE), &json)
    }

    /// The dataset directory `dir/run.json` names, when it names one.
    pub fn recorded_data(dir: &Path) -> Option<PathBuf> {
        Self::source(dir).map(|s| s.data)
    }

    /// `dir/run.json`, when it is there and readable.
    fn source(dir: &Path) -> Option<Source> {
        let text = std::fs::read_to_string(dir.join(SOURCE)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// The run's own dataset directory: `dir/data` when it holds a dataset, else the one
    /// `dir/run.json` names when that does.
    pub fn own_data(dir: &Path) -> Option<PathBuf> {
        let is_dataset = |d: &Path| d.join(crate::dataset::MANIFEST).is_file();
        let beside = dir.join("data");
        if is_dataset(&beside) {
            return Some(beside);
        }
        Self::recorded_data(dir).filter(|d| is_dataset(d))
    }

    /// Writes `dir/model.json` and `dir/evaluation.json` (each atomically), the part of a run
    /// directory that [`RunDir::load`] needs, and the network for other tools
    /// ([`RunDir::write_network`]); creates `dir`.
    pub fn save(dir: &Path, model: &PipelineModel, evaluation: &Evaluation) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        model.save(&dir.join("model.json"))?;
        let json = serde_json::to_vec(evaluation).map_err(std::io::Error::other)?;
        crate::fsutil::write_atomic(&dir.join("evaluation.json"), &json)?;
        Self::write_network(dir, model)
    }

    /// Writes `dir/report.json` and `dir/report.md` (each atomically): the evaluation's report
    /// with the run's `seconds` per stage. Returns the JSON report.
    pub fn write_reports(
        dir: &Path,
        evaluation: &Evaluation,
        seconds: &[(String, f64)],
    ) -> std::io::Result<serde_json::Value> {
        let report = super::report::report_json(evaluation, seconds);
        let json = serde_json::to_string_pretty(&report).map_err(std::io::Error::other)?;
        crate::fsutil::write_atomic(&dir.join("report.json"), json.as_bytes())?;
        let md = super::report::report_markdown(evaluation, seconds);
        crate::fsutil::write_atomic(&dir.join("report.md"), md.as_bytes())?;
        Ok(report)
    }

    /// Writes `dir/states.csv` (atomically): every training row's state of every stream, hard
    /// evidence, the table `latentbn bn learn --csv` reads.
    pub fn write_states(dir: &Path, model: &PipelineModel, data: &Dataset) -> std::io::Result<()> {
        let states = super::discrete::discretise(
            data,
            &data.train_rows(),
            &model.models,
            super::config::EvidenceMode::Hard,
        );
        crate::fsutil::write_atomic(&dir.join("states.csv"), states.to_csv().as_bytes())
    }

    /// Writes the model's network for other tools, each file atomically: `dir/network.bif`
    /// (pgmpy, bnlearn, GeNIe) and `dir/network.graphml` (networkx, Gephi) with each node's
    /// stream group and kind.
    pub fn write_network(dir: &Path, model: &PipelineModel) -> std::io::Result<()> {
        let network = &model.network;
        crate::fsutil::write_atomic(
            &dir.join("network.bif"),
            crate::bn::bif::to_bif(network).as_bytes(),
        )?;
        let facts: Vec<_> = model
            .streams
            .iter()
            .map(|s| crate::bn::graphml::NodeFacts {
                group: &s.group,
                kind: s.kind.name(),
            })
            .collect();
        crate::fsutil::write_atomic(
            &dir.join("network.graphml"),
            crate::bn::graphml::to_graphml(network, &facts).as_bytes(),
        )
    }

    /// Reads `dir/model.json`, `dir/evaluation.json` and the dataset (`data`, else the run's
    /// own, [`RunDir::own_data`], when it has one), which must hold the model's streams
    /// ([`PipelineModel::check_data`]).
    pub fn load(dir: &Path, data: Option<&Path>) -> Result<RunDir, RunDirError> {
        Self::load_with(dir, data, &mut |_, _| ControlFlow::Continue(()))
    }

    /// [`RunDir::load`] telling `progress` how far it is ([`OnLoad`]): the model as it streams
    /// in ([`PipelineModel::load_with`]), then the evaluation; the data is read meanwhile on a
    /// thread of its own (at 10⁶ rows the model's JSON and the data's CSV take a core each for
    /// seconds). An unreadable model is reported before unreadable data.
    pub fn load_with(
        dir: &Path,
        data: Option<&Path>,
        progress: OnLoad<'_>,
    ) -> Result<RunDir, RunDirError> {
        let data_dir = data.map(Path::to_path_buf).or_else(|| Self::own_data(dir));
        let (model, evaluation, dataset) = std::thread::scope(|scope| {
            let dataset = data_dir
                .as_deref()
                .map(|d| scope.spawn(move || Dataset::load(d)));
            let model = PipelineModel::load_with(&dir.join("model.json"), progress);
            let evaluation = model
                .is_ok()
                .then(|| Self::load_evaluation(&dir.join("evaluation.json"), progress));
            let dataset =
                dataset.map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
            (model, evaluation, dataset)
        });
        let model = model?;
        let evaluation = evaluation.expect("read after a model")?;
        let data = match (data_dir, dataset) {
            (Some(data_dir), Some(dataset)) => {
                let dataset = dataset?;
                // The figures and the explorer index the data by the model's streams.
                model
                    .check_data(&dataset)
                    .map_err(|detail| RunDirError::Mismatch {
                        data: data_dir.display().to_string(),
                        dir: dir.display().to_string(),
                        detail,
                    })?;
                Some((dataset, data_dir))
            }
            _ => None,
        };
        Ok(RunDir {
            model,
            evaluation,
            data,
        })
    }

    /// Reads `path`, a run's evaluation.json.
    fn load_evaluation(path: &Path, progress: OnLoad<'_>) -> Result<Evaluation, RunDirError> {
        let file = path.display().to_string();
        if progress("evaluation.json", 0.0).is_break() {
            return Err(crate::sealed::LoadError::Cancelled { file }.into());
        }
        let text = std::fs::read_to_string(path).map_err(|source| RunDirError::Read {
            file: file.clone(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| RunDirError::Evaluation {
            file,
            detail: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A split drawn from a seed is recorded with its rows, and given back as `streams.json`'s
    /// `split` it names the same rows without drawing again.
    #[test]
    fn run_json_records_the_split_as_streams_json_takes_it() {
        let dir = std::env::temp_dir().join(format!("latentbn-split-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut split = Split {
            seed: 7,
            test_fraction: 0.25,
            ..Split::default()
        };
        split.test = split.drawn(40);
        split.draw = false;
        RunDir::record_data(&dir, &dir, &split).unwrap();
        let recorded = RunDir::source(&dir)
            .and_then(|s| s.split)
            .expect("a split in run.json");
        assert_eq!(recorded, split);
        assert_eq!(recorded.test.len(), 10);
        let text = std::fs::read_to_string(dir.join(SOURCE)).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        let again: Split = serde_json::from_value(json["split"].clone()).unwrap();
        assert!(!again.draw, "listed rows are not drawn again");
        assert_eq!(again.test, split.test);
        assert_eq!(
            RunDir::recorded_data(&dir),
            Some(std::fs::canonicalize(&dir).unwrap())
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
