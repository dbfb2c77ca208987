//! latentbn: Bayesian networks over high-dimensional observation streams, discretised by sparse
//! variational GP-LVMs (Ek, Song & Kragic).
//!
//! Each continuous stream of a [`dataset`] gets its own Bayesian GP-LVM ([`gplvm`]) whose
//! inducing points, pushed apart by a separation prior, carry a latent [`mixture`]; groups of
//! its components are the stream's discrete states ([`grouping`]). A discrete network over all
//! streams is learned and queried exactly ([`bn`]), and answers go back to the continuous
//! domain through the mixture and the GP. [`pipeline`] joins the steps (train, evaluate, report); [`figures`]
//! draws the results; [`app`] is the explorer; the command line is a thin shell over these.
//!
//! | module | what it is for |
//! |---|---|
//! | [`dataset`] | the dataset directory (`streams.json` + CSV), checked on load |
//! | [`gplvm`] | the Bayesian GP-LVM: ψ statistics, bound, prior, fit, q(x*) of new rows |
//! | [`mixture`], [`grouping`] | the latent mixture (eqs. 8–9) and its merged components as states |
//! | [`naive`] | equal-frequency and k-means discretisers, the baselines |
//! | [`nearest`] | exact k-nearest rows (a vantage-point tree): warm starts, the 5-NN |
//! | [`bn`] | discrete networks: scores, structure search, parameters, junction tree, queries |
//! | [`pipeline`] | the method end to end: configuration, training, the model, evaluation, reports |
//! | [`grasp`], [`synthetic`] | the built-in grasp world; worlds whose truth is known |
//! | [`figures`], [`app`] | the paper's figures (egui + wgpu, headless PNG); the explorer |
//!
//! Features: `figures` (the figures and the explorer: egui, wgpu, winit), `cli` (the `latentbn`
//! binary; turns on `figures`), `rerun` (logging to the rerun viewer); all on by default. With
//! `default-features = false` the library is the method alone and compiles none of egui, wgpu,
//! winit or the rerun SDK.
//!
//! The library without the command line — load a dataset, train, ask a question:
//!
//! ```
//! use latentbn::dataset::Dataset;
//! use latentbn::pipeline::evaluate::row_evidence;
//! use latentbn::pipeline::{PipelineConfig, train};
//! use std::ops::ControlFlow;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // 300 handwritten digits in two views, and the digit (its own question: digit | views).
//! let data = Dataset::load(std::path::Path::new("tests/fixtures/real/mfeat"))?;
//! let mut config = PipelineConfig::default();
//! config.gplvm.inducing = 6; // a quick model: 6 inducing points, 60 iterations
//! config.gplvm.iters = 60;
//! config.gplvm.compare_without_prior = false;
//! config.states.candidates = vec![2, 3, 4];
//! let model = train(&data, &config, &|_event| ControlFlow::Continue(()))?;
//!
//! // p(digit | the views of the first test row), the views mapped through their GP-LVMs.
//! let row = data.manifest.split.test[0];
//! let views = [model.stream("pix")?, model.stream("mor")?];
//! let evidence = row_evidence(&model, &data, &[row], &views)?;
//! let p = model.posterior(&evidence.hard[0], model.stream("digit")?)?;
//! assert_eq!(p.len(), 10);
//! assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9);
//! # Ok(())
//! # }
//! ```

#[cfg(feature = "figures")]
pub mod app;
pub mod bn;
pub mod dataset;
#[cfg(feature = "figures")]
pub mod figures;
pub mod fsutil;
pub mod gplvm;
pub mod grasp;
pub mod grid;
pub mod grouping;
pub mod linalg;
pub mod mixture;
pub mod naive;
pub mod nearest;
pub mod optim;
pub mod pipeline;
#[cfg(feature = "rerun")]
pub mod rerun_log;
pub mod sealed;
pub mod serde_mat;
pub mod synthetic;
pub mod table;
