//! Discrete Bayesian networks: data, the BIF format, decomposable scores, structure and
//! parameter learning, exact inference by the junction tree ([`jtree`]) or, per query, by
//! variable elimination on its relevant part ([`elimination`]) — [`inference`] picks one for a
//! network — and questions by name ([`query`]).

pub mod bif;
pub mod bootstrap;
pub mod cpdag;
pub mod data;
pub mod elimination;
pub mod estimate;
pub mod evidence;
pub mod exact;
pub mod graphml;
pub mod inference;
pub mod jtree;
mod layout;
pub mod network;
pub mod query;
pub mod score;
pub mod search;
pub mod tree;

pub use data::DiscreteData;
pub use network::{Network, Variable};
