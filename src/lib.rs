//! latentbn: Bayesian networks over high-dimensional observation streams, discretised by sparse
//! variational GP-LVMs (Ek, Song & Kragic).

pub mod app;
pub mod bn;
pub mod dataset;
pub mod figures;
pub mod fsutil;
pub mod gplvm;
pub mod grasp;
pub mod grid;
pub mod linalg;
pub mod mixture;
pub mod naive;
pub mod optim;
pub mod pipeline;
#[cfg(feature = "rerun")]
pub mod rerun_log;
pub mod sealed;
pub mod serde_mat;
pub mod states;
pub mod synthetic;
pub mod table;
