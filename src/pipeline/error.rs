//! Why training a pipeline failed: one error for every stage of [`train`](crate::pipeline::train())
//! and the per-stream retrain, from a bad configuration to a numerical failure of one stream.

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("cancelled")]
    Cancelled,
    #[error("config: [streams.{0}] names no continuous stream of the data")]
    UnknownOverride(String),
    #[error(
        "config: stream '{stream}' ({columns} columns) would fit {fit_rows} rows (fit_rows) for {inducing} inducing points; fit_rows must be at least its inducing points"
    )]
    FitRows {
        stream: String,
        columns: usize,
        fit_rows: usize,
        inducing: usize,
    },
    #[error("stream '{stream}': {source}")]
    Gplvm {
        stream: String,
        source: crate::gplvm::model::TrainError,
    },
    #[error("stream '{stream}': placing the held-out rows of the M sweep: {source}")]
    HeldOut {
        stream: String,
        source: crate::linalg::CholeskyError,
    },
    #[error("stream '{stream}': mixture: {source}")]
    Mixture {
        stream: String,
        source: crate::mixture::MixtureError,
    },
    #[error("structure search: {0}")]
    Search(String),
    #[error("parameters: {0}")]
    Parameters(String),
    #[error("the training split is empty")]
    NoTrainingRows,
    #[error("config: [evaluate] target '{0}' is not a discrete stream of the data")]
    UnknownTarget(String),
    #[error("config: [evaluate] evidence group '{0}' has no stream in the data")]
    UnknownGroup(String),
    #[error("no continuous stream is called '{0}'")]
    UnknownStream(String),
    #[error("the model was trained on other streams than the data has")]
    Mismatch,
    #[error("evaluation: {0}")]
    Evaluation(String),
}
