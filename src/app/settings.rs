//! What the explorer remembers between runs: the data it trains on, the run configuration
//! (with the per-stream changes made in the streams panel), the view and the folders last
//! used. Stored as JSON in the user's configuration directory, written atomically.

use crate::grasp::WorldConfig;
use crate::pipeline::PipelineConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where the data comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Source {
    /// The built-in grasp world, generated into [`Settings::workdir`].
    World(WorldConfig),
    /// A dataset directory (streams.json + CSV).
    Directory(PathBuf),
}

/// The views of the central area.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum View {
    Latent,
    Network,
    Confusion,
    Affordance,
}

/// The explorer's persistent state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub source: Source,
    pub config: PipelineConfig,
    pub view: View,
    /// The stream shown in the latent view.
    pub stream: Option<String>,
    /// The stream whose states colour the latent points.
    pub colour_by: Option<String>,
    /// Latent view: with and without the prior side by side.
    pub compare: bool,
    /// Where the built-in world is written (figures need its meshes on disk).
    pub workdir: PathBuf,
    /// Folders last used by the file dialogs.
    pub run_dir: PathBuf,
    pub export_dir: PathBuf,
    /// Log each finished training to rerun, and where to (`spawn`, `save FILE.rrd`,
    /// `connect [ADDR]`).
    pub rerun: bool,
    pub rerun_sink: String,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            source: Source::World(WorldConfig::default()),
            config: PipelineConfig::default(),
            view: View::Latent,
            stream: None,
            colour_by: Some("task".into()),
            compare: false,
            workdir: cache_dir().join("world"),
            run_dir: PathBuf::from("run"),
            export_dir: PathBuf::from("figures"),
            rerun: false,
            rerun_sink: "spawn".into(),
        }
    }
}

/// `$XDG_CACHE_HOME/latentbn` (or `~/.cache/latentbn`, or the temporary directory).
fn cache_dir() -> PathBuf {
    base("XDG_CACHE_HOME", ".cache").join("latentbn")
}

fn base(var: &str, home_dir: &str) -> PathBuf {
    if let Some(d) = std::env::var_os(var).filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    match std::env::var_os("HOME").filter(|d| !d.is_empty()) {
        Some(h) => PathBuf::from(h).join(home_dir),
        None => std::env::temp_dir(),
    }
}

impl Settings {
    /// `$XDG_CONFIG_HOME/latentbn/app.json` (or `~/.config/latentbn/app.json`).
    pub fn default_path() -> PathBuf {
        base("XDG_CONFIG_HOME", ".config")
            .join("latentbn")
            .join("app.json")
    }

    /// The stored settings; the defaults when there are none. A file that cannot be read is
    /// reported (and the defaults used) rather than stopping the app.
    pub fn load(path: &Path) -> (Settings, Option<String>) {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return (Settings::default(), None);
            }
            Err(e) => {
                return (
                    Settings::default(),
                    Some(format!("{}: cannot read: {e}", path.display())),
                );
            }
        };
        match serde_json::from_str(&text) {
            Ok(s) => (s, None),
            Err(e) => (
                Settings::default(),
                Some(format!(
                    "{}: ignored (not latentbn settings: {e})",
                    path.display()
                )),
            ),
        }
    }

    /// Writes the settings atomically (creating the folder).
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let json = serde_json::to_vec_pretty(self).map_err(std::io::Error::other)?;
        crate::fsutil::write_atomic(path, &json)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_round_trip_and_bad_files_fall_back_to_the_defaults() {
        let dir = std::env::temp_dir().join(format!("latentbn-settings-{}", std::process::id()));
        let path = dir.join("app.json");
        let mut s = Settings {
            view: View::Network,
            ..Settings::default()
        };
        s.config.stream_overrides_mut("fcfg").inducing = Some(6);
        s.save(&path).unwrap();
        assert_eq!(Settings::load(&path), (s, None));
        std::fs::write(&path, "{ not json").unwrap();
        let (fallback, message) = Settings::load(&path);
        assert_eq!(fallback, Settings::default());
        assert!(message.unwrap().contains("app.json: ignored"));
        assert_eq!(Settings::load(&dir.join("missing.json")).1, None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
