//! Discrete Bayesian networks: data, the BIF format, decomposable scores, structure and
//! parameter learning. Exact inference lives in [`crate::jtree`].

pub mod bif;
pub mod data;
pub mod network;
pub mod score;

pub use data::DiscreteData;
pub use network::{Network, Variable};
