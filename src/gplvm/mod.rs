//! Sparse variational (Bayesian) GP-LVM with the inducing-point separation prior of the paper.
//!
//! Each continuous stream is embedded in a Q-dimensional latent space by a Bayesian GP-LVM
//! (Titsias & Lawrence 2010) with an ARD RBF kernel and M inducing inputs; the inducing inputs,
//! pushed apart by the prior of eq. 6 ([`prior`]), are the stream's discrete states ([`assign()`]).

pub mod ard;
pub mod assign;
pub mod bound;
pub mod fit;
pub mod init;
pub mod kernel;
pub mod missing;
pub mod model;
pub mod params;
pub mod place;
pub mod posterior;
pub mod prior;
pub mod psi;
pub mod resize;
pub mod standardise;

pub use assign::{Assignment, assign, mean_separation, min_separation};
pub use bound::{Bound, Observations, bound, bound_and_gradient};
pub use fit::{Fit, FitOptions, Progress, fit};
pub use init::pca_init;
pub use model::GplvmModel;
pub use params::Params;
pub use posterior::{Posterior, Prediction};
pub use prior::SeparationPrior;
