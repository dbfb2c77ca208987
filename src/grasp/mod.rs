//! The synthetic grasp world: objects, a 20-DoF hand, a BADGr-like planner, the observation
//! streams of each grasp and a rule-based tutor that labels tasks.

pub mod features;
pub mod hand;
pub mod mesh;
pub mod objects;
pub mod planner;
pub mod tutor;
pub mod world;

pub use world::{World, WorldConfig, generate, generate_cancellable};
