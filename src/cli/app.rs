//! `latentbn app` (and `latentbn` with no command): the interactive explorer in a window
//! (eframe, wgpu renderer). It reopens the run last open when its data and configuration are
//! unchanged, else trains in the background from the first frame. Its settings persist in
//! `$XDG_CONFIG_HOME/latentbn/app.json`.

use clap::Args;
use latentbn::app::{Explorer, Settings};
use std::path::PathBuf;

#[derive(Args, Debug, Default)]
pub struct AppArgs {
    /// A dataset directory (streams.json + CSV) to train on, or a run directory (model.json,
    /// from `latentbn run` or the explorer's save) to open; default: the stored settings' data.
    #[arg(value_name = "DIR")]
    dir: Option<PathBuf>,
    /// Start from the default settings (the built-in grasp world) instead of the stored ones.
    #[arg(long)]
    fresh: bool,
    /// Where the settings are stored.
    #[arg(long, value_name = "FILE.json")]
    settings: Option<PathBuf>,
}

struct Shell {
    explorer: Explorer,
    path: PathBuf,
}

impl Shell {
    fn store(&self) {
        if let Err(e) = self.explorer.settings.save(&self.path) {
            eprintln!("warning: {}: settings not saved: {e}", self.path.display());
        }
    }
}

impl eframe::App for Shell {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let before = self.explorer.settings.clone();
        self.explorer.ui(ui);
        // Settings are small: stored when they change, so a crash loses nothing.
        if self.explorer.settings != before && !ui.ctx().egui_is_using_pointer() {
            self.store();
        }
    }

    fn on_exit(&mut self) {
        self.store();
        // Training stops within a second; a save or export in flight is given a little longer.
        if !self.explorer.shutdown(std::time::Duration::from_secs(3)) {
            eprintln!("warning: a background job did not stop in time");
        }
    }
}

/// What to do instead of the explorer on a machine without a display.
const HEADLESS: &str = "headless, `latentbn run --out run` writes the same figures as PNG \
                        (run/figures/) and `latentbn render` draws one";

/// On Linux and the BSDs a window needs an X11 or Wayland server; without one winit fails with
/// an error about its own platform code. Say what is missing and what works without it.
fn check_display() -> anyhow::Result<()> {
    let unix_desktop = cfg!(unix) && !cfg!(target_os = "macos");
    let set = |v: &str| std::env::var_os(v).is_some_and(|x| !x.is_empty());
    if unix_desktop && !set("DISPLAY") && !set("WAYLAND_DISPLAY") && !set("WAYLAND_SOCKET") {
        anyhow::bail!(
            "no display: the explorer needs a window (neither DISPLAY nor WAYLAND_DISPLAY is set); {HEADLESS}"
        );
    }
    Ok(())
}

/// What `latentbn app DIR` opens.
enum Start {
    Train,
    Run(PathBuf),
}

/// Reads DIR: a run directory (model.json) is opened as it is; a dataset directory becomes the
/// data trained on (the per-stream options of other data dropped). Anything else is refused.
fn start_with(dir: Option<PathBuf>, settings: &mut Settings) -> anyhow::Result<Start> {
    let Some(dir) = dir else {
        return Ok(Start::Train);
    };
    if dir.join("model.json").is_file() {
        return Ok(Start::Run(dir));
    }
    if dir.join(latentbn::dataset::MANIFEST).is_file() {
        // Checked now: a problem is one line here, not a failed job in the window.
        latentbn::dataset::Dataset::load(&dir)?;
        settings.source = latentbn::app::Source::Directory(dir);
        settings.stream = None;
        settings.config.streams.clear();
        return Ok(Start::Train);
    }
    anyhow::bail!(
        "{}: neither a dataset directory (streams.json) nor a run directory (model.json)",
        dir.display()
    )
}

pub fn run(a: AppArgs) -> anyhow::Result<()> {
    let path = a.settings.clone().unwrap_or_else(Settings::default_path);
    let (mut settings, problem) = if a.fresh {
        (Settings::default(), None)
    } else {
        let (s, problem) = Settings::load(&path);
        if let Some(p) = &problem {
            eprintln!("warning: {p}");
        }
        (s, problem)
    };
    let start = start_with(a.dir, &mut settings)?;
    check_display()?;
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
        Box::new(move |cc| {
            let mut explorer = match start {
                Start::Train => Explorer::resume(settings),
                Start::Run(dir) => Explorer::with_run(settings, dir),
            };
            // The settings' note in the status bar too, where a user of the window sees it.
            if let Some(p) = problem {
                explorer.message = Some((p, true));
            }
            // A software adapter (lavapipe, llvmpipe) draws each frame on the CPU cores that
            // train: progress is then redrawn once a second.
            let software = cc
                .wgpu_render_state
                .as_ref()
                .is_some_and(|r| r.adapter.get_info().device_type == eframe::wgpu::DeviceType::Cpu);
            if software {
                explorer.refresh = std::time::Duration::from_secs(1);
            }
            Ok(Box::new(Shell { explorer, path }))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window could not open: {e}; {HEADLESS}"))
}
