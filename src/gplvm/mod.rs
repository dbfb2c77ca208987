//! Sparse variational (Bayesian) GP-LVM with the inducing-point separation prior of the paper.
//!
//! Each continuous stream is embedded in a Q-dimensional latent space by a Bayesian GP-LVM
//! (Titsias & Lawrence 2010) with an ARD RBF kernel and M inducing inputs; the inducing inputs,
//! pushed apart by the prior of eq. 6 ([`prior`]), are the stream's discrete states.

pub mod bound;
pub mod kernel;
pub mod params;
pub mod psi;

pub use bound::{Bound, Observations, bound, bound_and_gradient};
pub use params::Params;
