//! The integration tests, as one crate of modules so that the whole tree (eframe, wgpu, rerun)
//! is linked into one test executable instead of one per file. Each module tests one part end
//! to end; `common` holds the helpers they share.

mod common;

mod app;
mod bn_pgmpy;
mod cli_bn;
mod cli_gplvm;
mod docs;
mod figures;
mod gplvm_gpy;
mod gplvm_oil;
mod grasp_world;
mod jtree_pgmpy;
mod kill_save;
mod mixture_sklearn;
mod network_export;
mod pipeline_e2e;
mod prop_bn;
mod prop_gplvm;
mod real_data;
#[cfg(feature = "rerun")]
mod rerun_log;
mod stress;
mod synthetic;
