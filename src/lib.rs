//! latentbn: Bayesian networks over high-dimensional observation streams, discretised by sparse
//! variational GP-LVMs (Ek, Song & Kragic).

pub mod gplvm;
pub mod linalg;
pub mod serde_mat;
