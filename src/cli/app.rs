//! `latentbn app`: the interactive explorer in a window (eframe, wgpu renderer), training the
//! built-in grasp world in the background from the first frame.

use latentbn::app::Explorer;
use latentbn::grasp::WorldConfig;
use latentbn::pipeline::PipelineConfig;

struct Shell(Explorer);

impl eframe::App for Shell {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.0.ui(ui);
    }
}

pub fn run() -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("latentbn")
            .with_inner_size([1280.0, 800.0]),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "latentbn",
        options,
        Box::new(|_cc| {
            Ok(Box::new(Shell(Explorer::new(
                WorldConfig::default(),
                PipelineConfig::default(),
            ))))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window could not open: {e}"))
}
