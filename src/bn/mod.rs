//! Discrete Bayesian networks: data, the BIF format, decomposable scores, structure and
//! parameter learning. Exact inference lives in [`crate::jtree`].

pub mod bif;
pub mod bootstrap;
pub mod cpdag;
pub mod data;
pub mod estimate;
pub mod exact;
pub mod network;
pub mod score;
pub mod search;

pub use data::DiscreteData;
pub use network::{Network, Variable};
