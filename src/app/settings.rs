//! What the explorer remembers between runs: the data it trains on, the run configuration
//! (with the per-stream changes made in the streams panel), the view and the folders last
//! used. Stored as JSON in the user's configuration directory, written atomically. The
//! configuration is stored as its changes from this version's defaults (`config_changes`),
//! so that a later version's new defaults reach a user who did not change those keys.

use crate::grasp::WorldConfig;
use crate::pipeline::PipelineConfig;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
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
    /// The M sweep's grid ([`super::sweep`]).
    Sweep,
}

/// The explorer's persistent state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub source: Source,
    /// Stored as its changes from the defaults ([`config_changes`]).
    #[serde(rename = "config_changes", with = "config_changes")]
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
    /// The run last open, reopened at the next launch when its data and configuration are
    /// still the settings' ([`LastRun::reopens`]).
    pub last_run: Option<LastRun>,
}

/// The run last open in the explorer — one it trained (kept in [`Settings::kept_run`]) or a
/// run directory it loaded — with what it was made from, so that `latentbn app` without a
/// directory opens it again at once instead of training, unless the data or the
/// configuration changed since.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LastRun {
    pub dir: PathBuf,
    pub source: Source,
    /// The configuration less its per-stream options (JSON, so a later version's keys never
    /// make the settings unreadable): a per-stream change not yet retrained is what the
    /// streams panel already shows, not a reason to train everything again.
    pub config: Value,
    /// The data directory's files (name, size, modification time in ns) when it was opened.
    pub stamp: Vec<(String, u64, u128)>,
}

impl LastRun {
    pub fn new(dir: PathBuf, source: Source, config: &PipelineConfig, data_dir: &Path) -> LastRun {
        LastRun {
            dir,
            source,
            config: shared_config(config),
            stamp: stamp(data_dir),
        }
    }

    /// Whether the run reopens under `settings`: the same data source and configuration, its
    /// data's files unchanged (`data_dir`: the directory its run.json or data/ names), and its
    /// model file still there.
    pub fn reopens(&self, settings: &Settings, data_dir: &Path) -> bool {
        self.source == settings.source
            && self.config == shared_config(&settings.config)
            && self.stamp == stamp(data_dir)
            && self.dir.join("model.json").is_file()
    }
}

fn shared_config(c: &PipelineConfig) -> Value {
    let mut c = c.clone();
    c.streams.clear();
    serde_json::to_value(c).unwrap_or(Value::Null)
}

/// The files directly in `dir` by name, size and modification time (what changes when the data
/// is rewritten), sorted by name; none for a directory that cannot be read.
fn stamp(dir: &Path) -> Vec<(String, u64, u128)> {
    let mut files: Vec<(String, u64, u128)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let meta = e.metadata().ok().filter(|m| m.is_file())?;
            let modified = meta.modified().ok()?;
            let ns = modified
                .duration_since(std::time::UNIX_EPOCH)
                .ok()?
                .as_nanos();
            Some((e.file_name().to_string_lossy().into_owned(), meta.len(), ns))
        })
        .collect();
    files.sort();
    files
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
            last_run: None,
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
    /// Where the explorer keeps the run it trained last (beside the built-in world's
    /// directory: `$XDG_CACHE_HOME/latentbn/last-run` by default).
    pub fn kept_run(&self) -> PathBuf {
        let parent = self.workdir.parent().unwrap_or(Path::new("."));
        parent.join("last-run")
    }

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
        let parsed = serde_json::from_str::<Value>(&text).and_then(|v| {
            // Before `config_changes`, the whole configuration was stored: its keys cannot be
            // told from that version's defaults, so it gives way to this version's.
            let earlier = v.get("config").is_some() && v.get("config_changes").is_none();
            serde_json::from_value::<Settings>(v).map(|s| (s, earlier))
        });
        match parsed {
            Ok((s, false)) => (s, None),
            Ok((s, true)) => (
                s,
                Some(format!(
                    "{}: from an earlier version; the run configuration is reset to this \
                     version's defaults (the data, view and folders are kept)",
                    path.display()
                )),
            ),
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

/// A configuration (de)serialised as its changes from [`PipelineConfig::default`]: the leaves
/// of its JSON that differ from the default's, merged back onto the default on reading.
mod config_changes {
    use super::*;

    pub fn serialize<S: serde::Serializer>(c: &PipelineConfig, s: S) -> Result<S::Ok, S::Error> {
        let value = serde_json::to_value(c).map_err(serde::ser::Error::custom)?;
        let default =
            serde_json::to_value(PipelineConfig::default()).map_err(serde::ser::Error::custom)?;
        changes(&value, &default)
            .unwrap_or_else(|| Value::Object(Map::new()))
            .serialize(s)
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<PipelineConfig, D::Error> {
        let edits = Value::deserialize(d)?;
        let mut value =
            serde_json::to_value(PipelineConfig::default()).map_err(serde::de::Error::custom)?;
        merge(&mut value, &edits);
        serde_json::from_value(value).map_err(serde::de::Error::custom)
    }

    /// The parts of `value` that differ from `default` (objects key by key), or None.
    pub fn changes(value: &Value, default: &Value) -> Option<Value> {
        match (value, default) {
            (Value::Object(v), Value::Object(d)) => {
                let out: Map<String, Value> = (v.iter())
                    .filter_map(|(k, x)| match d.get(k) {
                        Some(y) => changes(x, y).map(|c| (k.clone(), c)),
                        None => Some((k.clone(), x.clone())),
                    })
                    .collect();
                (!out.is_empty()).then_some(Value::Object(out))
            }
            _ => (value != default).then(|| value.clone()),
        }
    }

    /// `base` with `edits` written over it (objects key by key).
    pub fn merge(base: &mut Value, edits: &Value) {
        match (base, edits) {
            (Value::Object(b), Value::Object(e)) => {
                for (k, x) in e {
                    match b.get_mut(k) {
                        Some(y) => merge(y, x),
                        None => {
                            b.insert(k.clone(), x.clone());
                        }
                    }
                }
            }
            (b, e) => *b = e.clone(),
        }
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

    /// Only the configuration's changes are stored, so a key left at its default follows the
    /// defaults of the version that reads the file; an earlier version's whole configuration
    /// gives way to the defaults, with a note, the rest of its settings kept.
    #[test]
    fn the_configuration_is_stored_as_its_changes_from_the_defaults() {
        let dir = std::env::temp_dir().join(format!("latentbn-changes-{}", std::process::id()));
        let path = dir.join("app.json");
        let mut s = Settings::default();
        s.config.gplvm.inducing = 12;
        s.config.stream_overrides_mut("fcfg").inducing = Some(6);
        s.save(&path).unwrap();
        let stored: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        let changes = &stored["config_changes"];
        assert_eq!(changes["gplvm"], serde_json::json!({"inducing": 12}));
        assert_eq!(changes["streams"]["fcfg"]["inducing"], 6);
        assert_eq!(changes.as_object().unwrap().len(), 2, "{changes}");
        assert_eq!(Settings::load(&path), (s, None));
        // A file that changed one key: every other key is this version's default.
        let edited = r#"{"view": "Network", "config_changes": {"gplvm": {"iters": 50}}}"#;
        std::fs::write(&path, edited).unwrap();
        let (loaded, note) = Settings::load(&path);
        let mut expected = PipelineConfig::default();
        expected.gplvm.iters = 50;
        assert_eq!(
            (loaded.config, loaded.view, note),
            (expected, View::Network, None)
        );
        // An earlier version's file, its whole configuration stored.
        let mut old = serde_json::to_value(Settings::default()).unwrap();
        let mut full = serde_json::to_value(PipelineConfig::default()).unwrap();
        full["gplvm"]["wide_columns"] = 0.into();
        old.as_object_mut().unwrap().remove("config_changes");
        old["config"] = full;
        old["view"] = "Confusion".into();
        std::fs::write(&path, old.to_string()).unwrap();
        let (loaded, note) = Settings::load(&path);
        assert_eq!(loaded.config, PipelineConfig::default());
        assert_eq!(loaded.view, View::Confusion);
        assert!(note.unwrap().contains("from an earlier version"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
