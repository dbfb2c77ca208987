//! A run directory written by `latentbn run`: the model, its evaluation and (when present) the
//! dataset it was trained on — what figures, the app and `infer` read back.

use super::{Evaluation, PipelineModel};
use crate::dataset::Dataset;
use std::path::{Path, PathBuf};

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

impl RunDir {
    /// Writes `dir/model.json` and `dir/evaluation.json` (each atomically), the part of a run
    /// directory that [`RunDir::load`] needs; creates `dir`.
    pub fn save(dir: &Path, model: &PipelineModel, evaluation: &Evaluation) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        model.save(&dir.join("model.json"))?;
        let json = serde_json::to_vec(evaluation).map_err(std::io::Error::other)?;
        crate::fsutil::write_atomic(&dir.join("evaluation.json"), &json)
    }

    /// Reads `dir/model.json`, `dir/evaluation.json` and the dataset (`data`, or `dir/data`),
    /// which must hold the model's streams ([`PipelineModel::check_data`]).
    pub fn load(dir: &Path, data: Option<&Path>) -> Result<RunDir, RunDirError> {
        let model = PipelineModel::load(&dir.join("model.json"))?;
        let path = dir.join("evaluation.json");
        let file = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|source| RunDirError::Read {
            file: file.clone(),
            source,
        })?;
        let evaluation = serde_json::from_str(&text).map_err(|e| RunDirError::Evaluation {
            file,
            detail: e.to_string(),
        })?;
        let data_dir = data.map_or_else(|| dir.join("data"), Path::to_path_buf);
        let data = if data.is_some() || data_dir.join(crate::dataset::MANIFEST).is_file() {
            let dataset = Dataset::load(&data_dir)?;
            // The figures and the explorer index the data by the model's streams.
            model
                .check_data(&dataset)
                .map_err(|detail| RunDirError::Mismatch {
                    data: data_dir.display().to_string(),
                    dir: dir.display().to_string(),
                    detail,
                })?;
            Some((dataset, data_dir))
        } else {
            None
        };
        Ok(RunDir {
            model,
            evaluation,
            data,
        })
    }
}
