//! The explorer's frame as eframe does its CPU work, shared by the frame benches.

use egui_kittest::Harness;
use latentbn::app::Explorer;
use std::time::Instant;

/// One CPU frame: the egui pass and the tessellation of its output; milliseconds.
pub fn cpu_frame(h: &mut Harness<'_, Explorer>) -> f64 {
    let t = Instant::now();
    h.step();
    let out = h.output().clone();
    let triangles = h.ctx.tessellate(out.shapes, out.pixels_per_point);
    assert!(!triangles.is_empty());
    t.elapsed().as_secs_f64() * 1e3
}
