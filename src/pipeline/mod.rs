//! The method end to end (paper Sections II–III): every continuous stream discretised by its
//! own GP-LVM, a network learned over all streams, questions answered with the junction tree,
//! and answers taken back to the continuous domain through a latent mixture and the GP.

pub mod config;
pub mod discrete;
pub mod discretisers;
pub mod error;
pub mod evaluate;
pub mod model;
pub mod partition;
pub mod recovery;
pub mod report;
pub mod rundir;
pub mod selection;
pub mod state_count;
pub mod sweep;
pub mod train;
pub mod worker;

pub use config::PipelineConfig;
pub use error::TrainError;
pub use evaluate::{Evaluation, Extent, evaluate, evaluate_to};
pub use model::PipelineModel;
pub use partition::{relearn_network, restate_network};
pub use rundir::{OnLoad, RunDir};
pub use train::{Event, Refit, complete_stream, retrain_stream, train};
