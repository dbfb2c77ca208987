//! Stream datasets: the directory format every command reads — the built-in grasp world and a
//! user's own data alike.
//!
//! A dataset directory holds `streams.json` (the manifest) and one CSV with every column. The
//! manifest lists per stream its name, group (e.g. O, A, C, T), kind (`continuous` or
//! `discrete`), CSV columns and, for a discrete stream, its states; optionally the objects (name,
//! class, mesh file) and the CSV column naming each row's object; the train/test split (test
//! row indices, with the seed that drew them); and the true structure when it is known (edges
//! parent → child between stream names). A generated world whose every level is known (see
//! [`crate::synthetic`]) also names its truth files: each row's true state of every stream, and
//! the true network over those states. Loading validates everything and reports the first
//! problem as one line naming the file (and line or column).
//!
//! A cell may be missing: empty, `NA`, `N/A` or `NaN` (as R and pandas write them; for a
//! discrete stream only when that is not one of its states). Nothing is imputed: a continuous
//! stream's GP-LVM takes each row's observed columns ([`crate::gplvm::missing`]), and a stream
//! missing on a row is unobserved there in the network.

use crate::bn::Network;
use crate::bn::bif::{parse_bif, to_bif};
use crate::bn::network::state_lookup;
use crate::fsutil::{write_atomic, write_atomic_with};
use crate::grid::{self, Header};
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub const MANIFEST: &str = "streams.json";
pub const FORMAT: &str = "latentbn-streams";
pub const VERSION: u32 = 1;

/// Continuous streams go through a GP-LVM; discrete ones are BN variables as they are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StreamKind {
    Continuous,
    Discrete,
}

impl StreamKind {
    /// The kind as `streams.json` writes it.
    pub fn name(self) -> &'static str {
        match self {
            StreamKind::Continuous => "continuous",
            StreamKind::Discrete => "discrete",
        }
    }
}

/// One stream as the manifest describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamSpec {
    pub name: String,
    pub group: String,
    pub kind: StreamKind,
    pub columns: Vec<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub states: Vec<String>,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
}

/// An object the rows refer to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectEntry {
    pub name: String,
    pub class: String,
    /// Mesh file (Wavefront OBJ) relative to the dataset directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<String>,
}

/// Which rows are held out. In `streams.json` the split may be left out, or given as
/// `{"seed", "test_fraction"}` alone: the test rows are then drawn when the data is read —
/// `round(test_fraction · rows)` of them, uniformly without replacement from the seed, so the
/// same file gives the same split — and written into the dataset a run saves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, from = "SplitSpec")]
pub struct Split {
    pub seed: u64,
    pub test_fraction: f64,
    /// Test rows (0-based data rows, increasing).
    pub test: Vec<usize>,
    /// The manifest named no test rows: they are drawn from `seed` and `test_fraction` once
    /// the rows are counted ([`Dataset::load`]).
    #[serde(skip)]
    pub draw: bool,
}

/// The test fraction of a split that names none.
pub const DEFAULT_TEST_FRACTION: f64 = 0.3;

/// A split as `streams.json` may give it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SplitSpec {
    #[serde(default)]
    seed: u64,
    #[serde(default = "default_test_fraction")]
    test_fraction: f64,
    #[serde(default)]
    test: Option<Vec<usize>>,
}

fn default_test_fraction() -> f64 {
    DEFAULT_TEST_FRACTION
}

impl From<SplitSpec> for Split {
    fn from(s: SplitSpec) -> Split {
        Split {
            seed: s.seed,
            test_fraction: s.test_fraction,
            draw: s.test.is_none(),
            test: s.test.unwrap_or_default(),
        }
    }
}

impl Default for Split {
    /// No split given: drawn from seed 0 at [`DEFAULT_TEST_FRACTION`].
    fn default() -> Split {
        Split {
            seed: 0,
            test_fraction: DEFAULT_TEST_FRACTION,
            test: Vec::new(),
            draw: true,
        }
    }
}

impl Split {
    /// The test rows of `rows` data rows drawn from the seed and the fraction (increasing).
    pub fn drawn(&self, rows: usize) -> Vec<usize> {
        use rand::SeedableRng;
        let k = ((self.test_fraction * rows as f64).round() as usize).min(rows);
        let mut rng = rand::rngs::StdRng::seed_from_u64(self.seed);
        let mut test = rand::seq::index::sample(&mut rng, rows, k).into_vec();
        test.sort_unstable();
        test
    }
}

/// The manifest, `streams.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    /// The CSV file, relative to the directory.
    pub csv: String,
    pub streams: Vec<StreamSpec>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub objects: Vec<ObjectEntry>,
    /// CSV column naming each row's object (one of `objects`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object_column: Option<String>,
    #[serde(default)]
    pub split: Split,
    /// True structure, as (parent, child) stream names, when known.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub structure: Vec<(String, String)>,
    /// The question the data is for: the discrete stream to predict and the groups whose
    /// streams are its evidence. `run` and the explorer ask it unless the configuration's
    /// `[evaluate]` names another.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub question: Option<Question>,
    /// The best accuracy any classifier of a discrete stream can reach against the labeller's
    /// own noise, when the generator knows it (the grasp world's tutor ceiling).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<Ceiling>,
    /// The generator's hidden truth, when it is known at every level.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<TruthFiles>,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub notes: String,
}

/// A dataset's own question: `target` (a discrete stream) given the streams of
/// `evidence_groups`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Question {
    pub target: String,
    pub evidence_groups: Vec<String>,
}

/// Where a dataset's truth is, relative to its directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthFiles {
    /// CSV with one column per stream (named as the stream): each row's true state.
    pub states: String,
    /// BIF: the true network over the streams' true states (variables named as the streams).
    pub network: String,
}

impl Default for TruthFiles {
    fn default() -> Self {
        TruthFiles {
            states: "truth.csv".into(),
            network: "truth.bif".into(),
        }
    }
}

/// The truth itself: every stream's true state per row (state indices of `network`'s
/// variable of the same position) and the network that generated them.
#[derive(Clone, Debug, PartialEq)]
pub struct Truth {
    pub states: Vec<Vec<u32>>,
    pub network: Network,
}

/// A labeller's ceiling: per state of the `target` stream, the share of its rows the
/// Bayes-optimal guess from the generator's hidden causes gets right (recall), and overall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ceiling {
    pub target: String,
    pub accuracy_per_state: Vec<f64>,
    pub accuracy: f64,
}

/// The values of one stream, one row per data row.
#[derive(Clone, Debug, PartialEq)]
pub enum StreamValues {
    /// Row-major, `columns.len()` values per row; NaN is a missing cell.
    Continuous(Vec<f64>),
    /// State index per row; [`MISSING`] is a missing cell.
    Discrete(Vec<u32>),
}

/// The state index of a missing discrete cell.
pub const MISSING: u32 = u32::MAX;

/// The cell texts that mean "missing".
const MISSING_MARKS: [&str; 4] = ["", "NA", "N/A", "NaN"];

impl StreamValues {
    /// The number of missing cells.
    pub fn missing_cells(&self) -> usize {
        match self {
            StreamValues::Continuous(v) => v.iter().filter(|x| x.is_nan()).count(),
            StreamValues::Discrete(v) => v.iter().filter(|&&k| k == MISSING).count(),
        }
    }
}

/// A loaded, validated dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    pub manifest: Manifest,
    /// Aligned with `manifest.streams`.
    pub values: Vec<StreamValues>,
    /// Index into `manifest.objects` per row, when there is an object column.
    pub row_objects: Option<Vec<usize>>,
    pub rows: usize,
    /// Loaded from [`Manifest::truth`] when the manifest names it.
    pub truth: Option<Truth>,
    /// Whether the CSV's first column had no name (pandas' index) and was left out.
    pub index_column: bool,
}

/// Why a dataset cannot be loaded or saved; one line naming the place.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: cannot write: {source}")]
    Write {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}:{column}: {message}")]
    Json {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
    #[error("{file}:{line}: {message}")]
    Row {
        file: String,
        line: usize,
        message: String,
    },
    #[error(transparent)]
    Grid(#[from] grid::GridError),
}

impl Manifest {
    /// A manifest from its JSON text, checked; `file` names it in messages.
    pub fn parse(text: &str, file: &str) -> Result<Manifest, DatasetError> {
        let manifest: Manifest = serde_json::from_str(text).map_err(|e| DatasetError::Json {
            file: file.to_string(),
            line: e.line(),
            column: e.column(),
            message: e
                .to_string()
                .split(" at line ")
                .next()
                .unwrap_or_default()
                .to_string(),
        })?;
        validate_manifest(&manifest, file)?;
        Ok(manifest)
    }

    /// The groups of the streams other than `stream`'s own group, in manifest order: a
    /// target's evidence groups when the data's question does not name them.
    pub fn other_groups(&self, stream: &str) -> Vec<String> {
        let own = self
            .streams
            .iter()
            .find(|s| s.name == stream)
            .map(|s| &s.group);
        let mut groups: Vec<String> = Vec::new();
        for s in &self.streams {
            if Some(&s.group) != own && !groups.contains(&s.group) {
                groups.push(s.group.clone());
            }
        }
        groups
    }
}

impl Dataset {
    /// Index of a stream by name.
    pub fn stream(&self, name: &str) -> Option<usize> {
        self.manifest.streams.iter().position(|s| s.name == name)
    }

    /// Whether stream `stream` is observed on row `row`: any of a continuous stream's cells,
    /// a discrete stream's cell.
    pub fn observed(&self, stream: usize, row: usize) -> bool {
        match &self.values[stream] {
            StreamValues::Discrete(v) => v[row] != MISSING,
            StreamValues::Continuous(v) => {
                let d = self.manifest.streams[stream].columns.len();
                v[row * d..(row + 1) * d].iter().any(|x| !x.is_nan())
            }
        }
    }

    /// Training rows (those not in the test split), increasing.
    pub fn train_rows(&self) -> Vec<usize> {
        let test: HashSet<usize> = self.manifest.split.test.iter().copied().collect();
        (0..self.rows).filter(|r| !test.contains(r)).collect()
    }

    /// Loads and validates the dataset in `dir`.
    pub fn load(dir: &Path) -> Result<Dataset, DatasetError> {
        let manifest_path = dir.join(MANIFEST);
        let file = manifest_path.display().to_string();
        let text =
            std::fs::read_to_string(&manifest_path).map_err(|source| DatasetError::Read {
                file: file.clone(),
                source,
            })?;
        let manifest = Manifest::parse(&text, &file)?;
        let csv_path = dir.join(&manifest.csv);
        let csv_file = csv_path.display().to_string();
        // The CSV is read row by row into each stream's columnar values: neither its text nor
        // its cells are held whole (a million rows of ten streams are 1.1 GB of text).
        // Each stream's columns and the object column, once the header is read.
        let layout: std::cell::OnceCell<(Vec<Vec<usize>>, Option<usize>)> = Default::default();
        let mut values: Vec<StreamValues> = manifest
            .streams
            .iter()
            .map(|s| match s.kind {
                StreamKind::Continuous => StreamValues::Continuous(Vec::new()),
                StreamKind::Discrete => StreamValues::Discrete(Vec::new()),
            })
            .collect();
        let lookups: Vec<_> = manifest
            .streams
            .iter()
            .map(|s| state_lookup(&s.states))
            .collect();
        let by_name: HashMap<&str, usize> = manifest
            .objects
            .iter()
            .enumerate()
            .map(|(k, o)| (o.name.as_str(), k))
            .collect();
        let mut objects = Vec::new();
        let mut rows = 0;
        let index_column = std::cell::Cell::new(false);
        let start = |header: &[String], index: bool| -> Result<(), DatasetError> {
            index_column.set(index);
            let column = |name: &str, what: &str| {
                header
                    .iter()
                    .position(|h| h == name)
                    .ok_or_else(|| DatasetError::Invalid {
                        file: csv_file.clone(),
                        message: format!("{what} is missing from the header"),
                    })
            };
            let mut columns = Vec::with_capacity(manifest.streams.len());
            for s in &manifest.streams {
                let idx = s
                    .columns
                    .iter()
                    .map(|c| column(c, &format!("column '{c}' of stream '{}'", s.name)))
                    .collect::<Result<Vec<_>, _>>()?;
                columns.push(idx);
            }
            let object_at = match &manifest.object_column {
                Some(name) => Some(column(name, &format!("object column '{name}'"))?),
                None => None,
            };
            let _ = layout.set((columns, object_at));
            Ok(())
        };
        let row = |line: usize, cells: &[&str]| -> Result<(), DatasetError> {
            let bad = |message: String| DatasetError::Row {
                file: csv_file.clone(),
                line,
                message,
            };
            let (columns, object_at) = layout.get().expect("the header comes first");
            for (k, s) in manifest.streams.iter().enumerate() {
                match &mut values[k] {
                    StreamValues::Continuous(data) => {
                        for (&i, name) in columns[k].iter().zip(&s.columns) {
                            let cell = cells[i];
                            match cell.parse::<f64>() {
                                Ok(v) if v.is_finite() => data.push(v),
                                _ if MISSING_MARKS.contains(&cell) => data.push(f64::NAN),
                                _ => {
                                    return Err(bad(format!(
                                        "column '{name}': '{cell}' is not a finite number"
                                    )));
                                }
                            }
                        }
                    }
                    StreamValues::Discrete(data) => {
                        let cell = cells[columns[k][0]];
                        match lookups[k].get(cell) {
                            Some(&v) => data.push(v),
                            None if MISSING_MARKS.contains(&cell) => data.push(MISSING),
                            None => {
                                return Err(bad(format!(
                                    "column '{}': '{cell}' is not a state of stream '{}' ({})",
                                    s.columns[0],
                                    s.name,
                                    s.states.join(", ")
                                )));
                            }
                        }
                    }
                }
            }
            if let Some(i) = *object_at {
                let Some(&k) = by_name.get(cells[i]) else {
                    return Err(bad(format!(
                        "object '{}' is not in the manifest's objects",
                        cells[i]
                    )));
                };
                objects.push(k);
            }
            rows += 1;
            Ok(())
        };
        grid::read_rows(&csv_path, Header::Required, start, row)?;
        let row_objects = layout
            .get()
            .and_then(|(_, object_at)| object_at.map(|_| objects));
        let manifest = split_rows(manifest, rows, &file)?;
        let truth = match &manifest.truth {
            None => None,
            Some(files) => Some(load_truth(dir, files, &manifest, rows)?),
        };
        Ok(Dataset {
            manifest,
            values,
            row_objects,
            rows,
            truth,
            index_column: index_column.get(),
        })
    }

    /// A dataset from columns in memory (a data frame's: numpy arrays from Python) and a
    /// manifest, checked as [`Self::load`] checks a directory's: every column a stream names
    /// must be there with `rows` values; a continuous one holds numbers (NaN is a missing
    /// cell, an infinite value is refused), a discrete one state names (`None` or a missing
    /// mark is a missing cell). `source` names the data in messages (`frame: column 'x', row 3:
    /// …`). The manifest's `csv` is the file [`Self::save`] would write; a manifest naming
    /// truth files needs a directory and is refused.
    pub fn from_columns(
        manifest: Manifest,
        source: &str,
        rows: usize,
        columns: &HashMap<String, Column>,
    ) -> Result<Dataset, DatasetError> {
        validate_manifest(&manifest, source)?;
        let bad = |message: String| DatasetError::Invalid {
            file: source.to_string(),
            message,
        };
        if manifest.truth.is_some() {
            return Err(bad("truth files need a dataset directory".into()));
        }
        let column = |name: &str| -> Result<&Column, DatasetError> {
            let c = columns
                .get(name)
                .ok_or_else(|| bad(format!("column '{name}' is missing")))?;
            if c.len() != rows {
                return Err(bad(format!(
                    "column '{name}' has {} values for {rows} rows",
                    c.len()
                )));
            }
            Ok(c)
        };
        let mut values = Vec::with_capacity(manifest.streams.len());
        for s in &manifest.streams {
            match s.kind {
                StreamKind::Continuous => {
                    let cols: Vec<&[f64]> = (s.columns.iter())
                        .map(|name| match column(name)? {
                            Column::Numbers(v) => Ok(v.as_slice()),
                            Column::Texts(_) => Err(bad(format!(
                                "column '{name}' of continuous stream '{}' holds text, not numbers",
                                s.name
                            ))),
                        })
                        .collect::<Result<_, _>>()?;
                    let mut data = Vec::with_capacity(rows * cols.len());
                    for r in 0..rows {
                        for (c, name) in cols.iter().zip(&s.columns) {
                            if c[r].is_infinite() {
                                return Err(bad(format!(
                                    "column '{name}', row {r}: {} is not a finite number",
                                    c[r]
                                )));
                            }
                            data.push(c[r]);
                        }
                    }
                    values.push(StreamValues::Continuous(data));
                }
                StreamKind::Discrete => {
                    let name = &s.columns[0];
                    let lookup = state_lookup(&s.states);
                    let Column::Texts(cells) = column(name)? else {
                        return Err(bad(format!(
                            "column '{name}' of discrete stream '{}' holds numbers: give its states' names",
                            s.name
                        )));
                    };
                    let data = (cells.iter().enumerate())
                        .map(|(r, cell)| match cell.as_deref() {
                            None => Ok(MISSING),
                            Some(text) => match lookup.get(text) {
                                Some(&v) => Ok(v),
                                None if MISSING_MARKS.contains(&text) => Ok(MISSING),
                                None => Err(bad(format!(
                                    "column '{name}', row {r}: '{text}' is not a state of stream '{}' ({})",
                                    s.name,
                                    s.states.join(", ")
                                ))),
                            },
                        })
                        .collect::<Result<_, _>>()?;
                    values.push(StreamValues::Discrete(data));
                }
            }
        }
        let row_objects = match &manifest.object_column {
            None => None,
            Some(name) => {
                let Column::Texts(cells) = column(name)? else {
                    return Err(bad(format!(
                        "object column '{name}' holds numbers, not names"
                    )));
                };
                let by_name: HashMap<&str, usize> = (manifest.objects.iter().enumerate())
                    .map(|(k, o)| (o.name.as_str(), k))
                    .collect();
                let objects = (cells.iter().enumerate())
                    .map(|(r, cell)| {
                        let text = cell.as_deref().unwrap_or("");
                        by_name.get(text).copied().ok_or_else(|| {
                            bad(format!(
                                "column '{name}', row {r}: object '{text}' is not in the manifest's objects"
                            ))
                        })
                    })
                    .collect::<Result<_, _>>()?;
                Some(objects)
            }
        };
        Ok(Dataset {
            manifest: split_rows(manifest, rows, source)?,
            values,
            row_objects,
            rows,
            truth: None,
            index_column: false,
        })
    }

    /// Writes `streams.json` and the CSV into `dir` (created if missing), each atomically.
    pub fn save(&self, dir: &Path) -> Result<(), DatasetError> {
        validate_manifest(&self.manifest, &dir.join(MANIFEST).display().to_string())?;
        std::fs::create_dir_all(dir).map_err(|source| DatasetError::Write {
            file: dir.display().to_string(),
            source,
        })?;
        let write = |path: PathBuf, bytes: &[u8]| {
            write_atomic(&path, bytes).map_err(|source| DatasetError::Write {
                file: path.display().to_string(),
                source,
            })
        };
        let csv = dir.join(&self.manifest.csv);
        write_atomic_with(&csv, |w| self.write_csv(w)).map_err(|source| DatasetError::Write {
            file: csv.display().to_string(),
            source,
        })?;
        if let (Some(files), Some(truth)) = (&self.manifest.truth, &self.truth) {
            write(dir.join(&files.network), to_bif(&truth.network).as_bytes())?;
            write(dir.join(&files.states), truth_csv(truth).as_bytes())?;
        }
        let mut json = serde_json::to_string_pretty(&self.manifest).expect("a manifest serialises");
        json.push('\n');
        write(dir.join(MANIFEST), json.as_bytes())
    }

    /// The CSV text: the object column (if any), then every stream's columns in order.
    pub fn to_csv(&self) -> String {
        let mut out = Vec::new();
        self.write_csv(&mut out).expect("writing to memory");
        String::from_utf8(out).expect("the CSV is UTF-8")
    }

    /// [`Self::to_csv`] written row by row to `out`.
    pub fn write_csv(&self, out: &mut dyn std::io::Write) -> std::io::Result<()> {
        let m = &self.manifest;
        let mut header: Vec<&str> = Vec::new();
        if let Some(c) = &m.object_column {
            header.push(c);
        }
        for s in &m.streams {
            header.extend(s.columns.iter().map(String::as_str));
        }
        out.write_all(header.join(",").as_bytes())?;
        out.write_all(b"\n")?;
        let mut line = String::new();
        for r in 0..self.rows {
            line.clear();
            let mut first = true;
            let mut sep = |line: &mut String| {
                if !first {
                    line.push(',');
                }
                first = false;
            };
            if let Some(objects) = &self.row_objects {
                sep(&mut line);
                line.push_str(&m.objects[objects[r]].name);
            }
            for (s, v) in m.streams.iter().zip(&self.values) {
                match v {
                    StreamValues::Continuous(data) => {
                        let d = s.columns.len();
                        for x in &data[r * d..(r + 1) * d] {
                            sep(&mut line);
                            if !x.is_nan() {
                                let _ = write!(line, "{x}");
                            }
                        }
                    }
                    StreamValues::Discrete(data) => {
                        sep(&mut line);
                        if data[r] != MISSING {
                            line.push_str(&s.states[data[r] as usize]);
                        }
                    }
                }
            }
            line.push('\n');
            out.write_all(line.as_bytes())?;
        }
        Ok(())
    }
}

/// The truth's states as CSV: a header of variable names, then each row's state names.
fn truth_csv(truth: &Truth) -> String {
    crate::bn::DiscreteData {
        vars: truth.network.vars.clone(),
        columns: truth.states.clone(),
        weights: None,
        soft: vec![None; truth.states.len()],
    }
    .to_csv()
}

/// Reads and checks the truth files: the network's variables are the streams, in order, and
/// the states file has one valid state per stream for each of the dataset's rows.
fn load_truth(
    dir: &Path,
    files: &TruthFiles,
    manifest: &Manifest,
    rows: usize,
) -> Result<Truth, DatasetError> {
    let bif_path = dir.join(&files.network);
    let bif_file = bif_path.display().to_string();
    let text = grid::read_text(&bif_path)?;
    let network = parse_bif(&text, &bif_file).map_err(|e| DatasetError::Invalid {
        file: bif_file.clone(),
        message: e.to_string(),
    })?;
    let names: Vec<&str> = network.vars.iter().map(|v| v.name.as_str()).collect();
    let streams: Vec<&str> = manifest.streams.iter().map(|s| s.name.as_str()).collect();
    if names != streams {
        return Err(DatasetError::Invalid {
            file: bif_file,
            message: format!(
                "the true network's variables ({}) are not the streams ({})",
                names.join(", "),
                streams.join(", ")
            ),
        });
    }
    let csv_path = dir.join(&files.states);
    let csv_file = csv_path.display().to_string();
    let text = grid::read_text(&csv_path)?;
    let grid = grid::parse_grid(&text, &csv_file, Header::Required)?;
    if grid.rows.len() != rows {
        return Err(DatasetError::Invalid {
            file: csv_file,
            message: format!("{} rows, but the data has {rows}", grid.rows.len()),
        });
    }
    let mut states = Vec::with_capacity(network.vars.len());
    for v in &network.vars {
        let col = grid
            .header
            .iter()
            .position(|h| *h == v.name)
            .ok_or_else(|| DatasetError::Invalid {
                file: csv_file.clone(),
                message: format!("no column for stream '{}'", v.name),
            })?;
        let index = state_lookup(&v.states);
        let mut column = Vec::with_capacity(rows);
        for (line, cells) in &grid.rows {
            let Some(&k) = index.get(&cells[col]) else {
                return Err(DatasetError::Row {
                    file: csv_file.clone(),
                    line: *line,
                    message: format!("'{}' is not a state of '{}'", &cells[col], v.name),
                });
            };
            column.push(k);
        }
        states.push(column);
    }
    Ok(Truth { states, network })
}

/// Checks the manifest on its own: names, kinds, states, split, structure.
/// One column of a data frame in memory ([`Dataset::from_columns`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// A continuous stream's column; NaN is a missing cell.
    Numbers(Vec<f64>),
    /// A discrete stream's column (state names) or the object column; `None` is missing.
    Texts(Vec<Option<String>>),
}

impl Column {
    /// Its number of values.
    pub fn len(&self) -> usize {
        match self {
            Column::Numbers(v) => v.len(),
            Column::Texts(v) => v.len(),
        }
    }

    /// Whether it has no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The manifest with its split's test rows drawn when it names none, and checked against the
/// `rows` the data has.
fn split_rows(mut manifest: Manifest, rows: usize, file: &str) -> Result<Manifest, DatasetError> {
    if manifest.split.draw {
        manifest.split.test = manifest.split.drawn(rows);
        manifest.split.draw = false;
    }
    if let Some(&bad) = manifest.split.test.iter().find(|&&r| r >= rows) {
        return Err(DatasetError::Invalid {
            file: file.to_string(),
            message: format!("split: test row {bad} is beyond the {rows} data rows"),
        });
    }
    Ok(manifest)
}

fn validate_manifest(m: &Manifest, file: &str) -> Result<(), DatasetError> {
    let bad = |message: String| DatasetError::Invalid {
        file: file.to_string(),
        message,
    };
    if m.format != FORMAT {
        return Err(bad(format!(
            "format is '{}', expected '{FORMAT}'",
            m.format
        )));
    }
    if m.version != VERSION {
        return Err(bad(format!(
            "format version {} is not supported (this build reads version {VERSION})",
            m.version
        )));
    }
    if m.streams.is_empty() {
        return Err(bad("no streams".into()));
    }
    let mut names = HashSet::new();
    let mut columns = HashSet::new();
    if let Some(c) = &m.object_column {
        columns.insert(c.as_str());
    }
    for s in &m.streams {
        if s.name.is_empty() || s.name.contains([',', '=', '|', '~']) || s.name.trim() != s.name {
            return Err(bad(format!(
                "stream name '{}' is empty or contains , = | ~ or spaces at its ends",
                s.name
            )));
        }
        if !names.insert(s.name.as_str()) {
            return Err(bad(format!("stream name '{}' appears twice", s.name)));
        }
        if s.columns.is_empty() {
            return Err(bad(format!("stream '{}' has no columns", s.name)));
        }
        for c in &s.columns {
            if !columns.insert(c.as_str()) {
                return Err(bad(format!(
                    "column '{c}' (stream '{}') is used twice",
                    s.name
                )));
            }
        }
        match s.kind {
            StreamKind::Discrete => {
                if s.columns.len() != 1 {
                    return Err(bad(format!(
                        "discrete stream '{}' must have exactly one column",
                        s.name
                    )));
                }
                if s.states.is_empty() {
                    return Err(bad(format!("discrete stream '{}' lists no states", s.name)));
                }
                let mut seen = HashSet::new();
                if let Some(dup) = s.states.iter().find(|x| !seen.insert(x.as_str())) {
                    return Err(bad(format!(
                        "stream '{}': state '{dup}' appears twice",
                        s.name
                    )));
                }
            }
            StreamKind::Continuous => {
                if !s.states.is_empty() {
                    return Err(bad(format!(
                        "continuous stream '{}' must not list states",
                        s.name
                    )));
                }
            }
        }
    }
    let mut objects = HashSet::new();
    if let Some(dup) = m.objects.iter().find(|o| !objects.insert(o.name.as_str())) {
        return Err(bad(format!("object '{}' appears twice", dup.name)));
    }
    if m.object_column.is_some() && m.objects.is_empty() {
        return Err(bad(
            "an object column is named but no objects are listed".into()
        ));
    }
    let f = m.split.test_fraction;
    if !(0.0..1.0).contains(&f) {
        return Err(bad(format!("split: test_fraction {f} is not in [0, 1)")));
    }
    if m.split.test.windows(2).any(|w| w[0] >= w[1]) {
        return Err(bad("split: test rows must be strictly increasing".into()));
    }
    for (p, c) in &m.structure {
        for n in [p, c] {
            if !names.contains(n.as_str()) {
                return Err(bad(format!("structure: '{n}' is not a stream")));
            }
        }
        if p == c {
            return Err(bad(format!("structure: self-loop on '{p}'")));
        }
    }
    if let Some(cycle) = find_cycle(m) {
        return Err(bad(format!("structure: cycle {cycle}")));
    }
    if let Some(q) = &m.question {
        if !m
            .streams
            .iter()
            .any(|s| s.name == q.target && s.kind == StreamKind::Discrete)
        {
            return Err(bad(format!(
                "question: target '{}' is not a discrete stream",
                q.target
            )));
        }
        if let Some(g) = q
            .evidence_groups
            .iter()
            .find(|g| !m.streams.iter().any(|s| &s.group == *g))
        {
            return Err(bad(format!(
                "question: no stream is in evidence group '{g}'"
            )));
        }
    }
    if let Some(c) = &m.ceiling {
        let Some(t) = m
            .streams
            .iter()
            .find(|s| s.name == c.target && s.kind == StreamKind::Discrete)
        else {
            return Err(bad(format!(
                "ceiling: '{}' is not a discrete stream",
                c.target
            )));
        };
        if c.accuracy_per_state.len() != t.states.len() {
            return Err(bad(format!(
                "ceiling: {} accuracies for the {} states of '{}'",
                c.accuracy_per_state.len(),
                t.states.len(),
                c.target
            )));
        }
        if let Some(a) = c
            .accuracy_per_state
            .iter()
            .chain([&c.accuracy])
            .find(|a| !(0.0..=1.0).contains(*a))
        {
            return Err(bad(format!("ceiling: accuracy {a} is not in [0, 1]")));
        }
    }
    Ok(())
}

/// A directed cycle of the structure, if there is one, as `a → b → a`.
fn find_cycle(m: &Manifest) -> Option<String> {
    let index: HashMap<&str, usize> = m
        .streams
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.as_str(), i))
        .collect();
    let n = m.streams.len();
    let mut indegree = vec![0; n];
    let mut children = vec![Vec::new(); n];
    for (p, c) in &m.structure {
        let (p, c) = (index[p.as_str()], index[c.as_str()]);
        children[p].push(c);
        indegree[c] += 1;
    }
    let mut ready: Vec<usize> = (0..n).filter(|&i| indegree[i] == 0).collect();
    while let Some(v) = ready.pop() {
        for &c in &children[v] {
            indegree[c] -= 1;
            if indegree[c] == 0 {
                ready.push(c);
            }
        }
    }
    // What is left is on a cycle or downstream of one; each such stream has a parent left.
    // Walking parents from any of them repeats a stream, and the walk between the two visits
    // is a cycle.
    let left = |i: usize| indegree[i] > 0;
    let start = (0..n).find(|&i| left(i))?;
    let parent_left = |c: usize| {
        m.structure
            .iter()
            .map(|(p, ch)| (index[p.as_str()], index[ch.as_str()]))
            .find(|&(p, ch)| ch == c && left(p))
            .map(|(p, _)| p)
            .expect("a stream left has a parent left")
    };
    let mut walk = vec![start];
    let mut seen = vec![usize::MAX; n];
    seen[start] = 0;
    loop {
        let p = parent_left(*walk.last().expect("non-empty"));
        if seen[p] != usize::MAX {
            // walk[seen[p]..] are children-to-parents; the cycle reads parents to children.
            // told from the stream that comes first in the manifest.
            let mut cycle: Vec<usize> = walk[seen[p]..].iter().rev().copied().collect();
            let first = (0..cycle.len())
                .min_by_key(|&i| cycle[i])
                .expect("non-empty");
            cycle.rotate_left(first);
            cycle.push(cycle[0]);
            let cycle: Vec<&str> = cycle.iter().map(|&i| m.streams[i].name.as_str()).collect();
            return Some(cycle.join(" → "));
        }
        seen[p] = walk.len();
        walk.push(p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Dataset {
        let manifest = Manifest {
            format: FORMAT.into(),
            version: VERSION,
            csv: "data.csv".into(),
            streams: vec![
                StreamSpec {
                    name: "pos".into(),
                    group: "A".into(),
                    kind: StreamKind::Continuous,
                    columns: vec!["pos_x".into(), "pos_y".into()],
                    states: vec![],
                    description: String::new(),
                },
                StreamSpec {
                    name: "task".into(),
                    group: "T".into(),
                    kind: StreamKind::Discrete,
                    columns: vec!["task".into()],
                    states: vec!["a".into(), "b".into()],
                    description: String::new(),
                },
            ],
            objects: vec![ObjectEntry {
                name: "cup".into(),
                class: "mug".into(),
                mesh: None,
            }],
            object_column: Some("object".into()),
            split: Split {
                seed: 3,
                test_fraction: 0.34,
                test: vec![1],
                draw: false,
            },
            structure: vec![("pos".into(), "task".into())],
            question: None,
            ceiling: None,
            truth: None,
            notes: String::new(),
        };
        Dataset {
            manifest,
            index_column: false,
            values: vec![
                StreamValues::Continuous(vec![0.1, -2.5, 1e-9, 3.0, 7.25, 0.0]),
                StreamValues::Discrete(vec![1, 0, 1]),
            ],
            row_objects: Some(vec![0, 0, 0]),
            rows: 3,
            truth: None,
        }
    }

    fn scratch(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("latentbn-dataset-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// A dataset from columns in memory is the dataset its directory loads as, missing cells
    /// and a drawn split alike; every bad column is refused naming the column (and row).
    #[test]
    fn columns_in_memory_are_the_dataset_a_directory_holds() {
        let data = tiny();
        let texts = |v: &[&str]| Column::Texts(v.iter().map(|t| Some(t.to_string())).collect());
        let columns = |pos_y: Column, task: Column| -> HashMap<String, Column> {
            [
                ("pos_x".to_string(), Column::Numbers(vec![0.1, 1e-9, 7.25])),
                ("pos_y".into(), pos_y),
                ("task".into(), task),
                ("object".into(), texts(&["cup", "cup", "cup"])),
            ]
            .into_iter()
            .collect()
        };
        let good = columns(
            Column::Numbers(vec![-2.5, 3.0, 0.0]),
            texts(&["b", "a", "b"]),
        );
        let made = Dataset::from_columns(data.manifest.clone(), "frame", 3, &good).unwrap();
        assert_eq!(made, data);
        // Missing cells: NaN, None and the CSV's marks.
        let blanks = columns(
            Column::Numbers(vec![f64::NAN, 3.0, 0.0]),
            Column::Texts(vec![None, Some("NA".into()), Some("b".into())]),
        );
        let made = Dataset::from_columns(data.manifest.clone(), "frame", 3, &blanks).unwrap();
        assert_eq!(
            (
                made.values[0].missing_cells(),
                made.values[1].missing_cells()
            ),
            (1, 2)
        );
        // A split left to be drawn is drawn from its seed, as loading does.
        let mut drawn = data.manifest.clone();
        drawn.split = Split::default();
        let made = Dataset::from_columns(drawn.clone(), "frame", 3, &good).unwrap();
        assert_eq!(made.manifest.split.test, drawn.split.drawn(3));
        let refused = |cols: &HashMap<String, Column>, rows: usize| {
            Dataset::from_columns(data.manifest.clone(), "frame", rows, cols)
                .unwrap_err()
                .to_string()
        };
        let mut short = good.clone();
        short.remove("pos_y");
        assert_eq!(refused(&short, 3), "frame: column 'pos_y' is missing");
        assert_eq!(
            refused(&good, 4),
            "frame: column 'pos_x' has 3 values for 4 rows"
        );
        let inf = columns(
            Column::Numbers(vec![0.0, f64::INFINITY, 0.0]),
            texts(&["a", "a", "a"]),
        );
        assert_eq!(
            refused(&inf, 3),
            "frame: column 'pos_y', row 1: inf is not a finite number"
        );
        let words = columns(texts(&["x", "y", "z"]), texts(&["a", "a", "a"]));
        assert!(refused(&words, 3).contains("holds text, not numbers"));
        let state = columns(Column::Numbers(vec![0.0; 3]), texts(&["a", "c", "a"]));
        assert_eq!(
            refused(&state, 3),
            "frame: column 'task', row 1: 'c' is not a state of stream 'task' (a, b)"
        );
        let numbers = columns(Column::Numbers(vec![0.0; 3]), Column::Numbers(vec![0.0; 3]));
        assert!(refused(&numbers, 3).contains("give its states' names"));
        let mut truth = data.manifest.clone();
        truth.truth = Some(TruthFiles::default());
        let e = Dataset::from_columns(truth, "frame", 3, &good).unwrap_err();
        assert_eq!(e.to_string(), "frame: truth files need a dataset directory");
    }

    /// Blank, `NA`, `N/A` and `NaN` are missing cells; `NA` stays a state of a discrete stream
    /// that has it. Saving writes them blank, and they read back missing.
    #[test]
    fn missing_cells_are_read_and_written_as_missing() {
        let d = scratch("blanks");
        let mut data = tiny();
        data.save(&d).unwrap();
        let csv = d.join(&data.manifest.csv);
        let text = std::fs::read_to_string(&csv).unwrap();
        let text = text.replacen("-2.5", "NA", 1).replacen("7.25", "", 1);
        std::fs::write(&csv, &text).unwrap();
        let back = Dataset::load(&d).unwrap();
        let StreamValues::Continuous(v) = &back.values[0] else {
            panic!()
        };
        assert!(v[1].is_nan() && v[4].is_nan() && v[0] == 0.1);
        assert_eq!(back.values[0].missing_cells(), 2);
        assert!(back.observed(0, 0));
        // A discrete cell: N/A is missing; `NA` is a state where the stream has one.
        let states = data.manifest.streams[1].states.clone();
        let lines: Vec<String> = text.lines().map(str::to_string).collect();
        let mut rows = lines.clone();
        rows[2] = rows[2].replace(&format!(",{}", states[0]), ",N/A");
        std::fs::write(&csv, rows.join("\n") + "\n").unwrap();
        let back = Dataset::load(&d).unwrap();
        assert_eq!(back.values[1], StreamValues::Discrete(vec![1, MISSING, 1]));
        assert!(!back.observed(1, 1));
        back.save(&d).unwrap();
        // (NaN ≠ NaN: compared as written)
        assert_eq!(
            format!("{:?}", Dataset::load(&d).unwrap().values),
            format!("{:?}", back.values)
        );
        data.manifest.streams[1].states[0] = "NA".into();
        data.save(&d).unwrap();
        let again = Dataset::load(&d).unwrap();
        assert_eq!(again.values[1], StreamValues::Discrete(vec![1, 0, 1]));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn save_then_load_is_the_identity() {
        let d = scratch("roundtrip");
        let data = tiny();
        data.save(&d).unwrap();
        let back = Dataset::load(&d).unwrap();
        assert_eq!(back, data);
        assert_eq!(back.train_rows(), vec![0, 2]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// A split left out, or given as its seed and fraction alone, is drawn from them when the
    /// rows are read: the same rows on every read, another seed another draw; a list of test
    /// rows is kept as given.
    #[test]
    fn a_split_without_test_rows_is_drawn_from_its_seed_and_fraction() {
        let d = scratch("drawn-split");
        let mut data = tiny();
        let rows = 60;
        let StreamValues::Continuous(v) = &mut data.values[0] else {
            panic!()
        };
        *v = (0..rows * 2).map(|i| i as f64 * 0.5).collect();
        data.values[1] = StreamValues::Discrete((0..rows as u32).map(|i| i % 2).collect());
        data.rows = rows;
        data.row_objects = None;
        data.manifest.objects.clear();
        data.manifest.object_column = None;
        data.save(&d).unwrap();
        let manifest = d.join(MANIFEST);
        let text = std::fs::read_to_string(&manifest).unwrap();
        let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
        let load = |json: &serde_json::Value| {
            std::fs::write(&manifest, json.to_string()).unwrap();
            Dataset::load(&d).unwrap().manifest.split
        };
        json.as_object_mut().unwrap().remove("split");
        let none = load(&json);
        assert_eq!((none.seed, none.test.len()), (0, 18), "{none:?}");
        assert!(none.test.windows(2).all(|w| w[0] < w[1]) && !none.draw);
        assert_eq!(load(&json), none, "another read, another split");
        json["split"] = serde_json::json!({"seed": 5, "test_fraction": 0.5});
        let drawn = load(&json);
        assert_eq!(drawn.test.len(), 30);
        assert_ne!(drawn.test, none.test);
        json["split"] = serde_json::json!({"seed": 5, "test_fraction": 0.5, "test": [2, 7]});
        assert_eq!(load(&json).test, vec![2, 7]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    fn load_err(edit: impl Fn(&mut String, &mut String), name: &str) -> String {
        let d = scratch(name);
        tiny().save(&d).unwrap();
        let mut manifest = std::fs::read_to_string(d.join(MANIFEST)).unwrap();
        let mut csv = std::fs::read_to_string(d.join("data.csv")).unwrap();
        edit(&mut manifest, &mut csv);
        std::fs::write(d.join(MANIFEST), manifest).unwrap();
        std::fs::write(d.join("data.csv"), csv).unwrap();
        let e = Dataset::load(&d).unwrap_err().to_string();
        std::fs::remove_dir_all(&d).unwrap();
        assert!(!e.contains('\n'), "{e}");
        e
    }

    #[test]
    fn bad_directories_are_one_line_errors_naming_the_problem() {
        let e = load_err(|_, c| *c = c.replace("pos_y", "pos_z"), "missing");
        assert!(
            e.contains("data.csv") && e.contains("'pos_y' of stream 'pos' is missing"),
            "{e}"
        );
        let e = load_err(
            |m, _| *m = m.replace("\"continuous\"", "\"ordinal\""),
            "kind",
        );
        assert!(
            e.contains("streams.json:") && e.contains("unknown variant `ordinal`"),
            "{e}"
        );
        let e = load_err(|_, c| *c = c.replace("-2.5", "inf"), "inf");
        assert!(
            e.contains("data.csv:2: column 'pos_y': 'inf' is not a finite number"),
            "{e}"
        );
        let e = load_err(
            |m, _| *m = m.replace("\"task\",\n      \"group\"", "\"pos\",\n      \"group\""),
            "dup",
        );
        assert!(e.contains("stream name 'pos' appears twice"), "{e}");
        let e = load_err(|_, c| *c = c.replacen(",b\n", ",c\n", 1), "state");
        assert!(
            e.contains("'c' is not a state of stream 'task' (a, b)"),
            "{e}"
        );
        let e = load_err(|_, c| *c = c.replacen("cup", "pan", 1), "object");
        assert!(e.contains("data.csv:2: object 'pan'"), "{e}");
        let e = load_err(
            |m, _| *m = m.replace("\"version\": 1", "\"version\": 9"),
            "version",
        );
        assert!(e.contains("version 9 is not supported"), "{e}");
        let e = load_err(
            |m, _| *m = m.replace("\"test\": [\n      1\n    ]", "\"test\": [7]"),
            "split",
        );
        assert!(e.contains("test row 7 is beyond the 3 data rows"), "{e}");
        let e = load_err(
            |m, _| *m = m.replace("\"structure\": [", "\"structure\": [[\"task\", \"pos\"],"),
            "cycle",
        );
        assert!(e.contains("structure: cycle pos → task → pos"), "{e}");
        let question = |q: &'static str| {
            move |m: &mut String, _: &mut String| {
                *m = m.replace(
                    "\"structure\": [",
                    &format!("\"question\": {q},\n\"structure\": ["),
                )
            }
        };
        for (q, name, want) in [
            (
                r#"{"target": "pos", "evidence_groups": ["A"]}"#,
                "question-target",
                "question: target 'pos' is not a discrete stream",
            ),
            (
                r#"{"target": "task", "evidence_groups": ["Z"]}"#,
                "question-group",
                "question: no stream is in evidence group 'Z'",
            ),
        ] {
            let e = load_err(question(q), name);
            assert!(e.contains(want), "{e}");
        }
        // A stream downstream of a cycle is not named as on it.
        let mut m = tiny().manifest;
        let names = ["a", "b", "c", "d"];
        m.streams = names
            .iter()
            .map(|n| StreamSpec {
                name: n.to_string(),
                columns: vec![n.to_string()],
                ..m.streams[0].clone()
            })
            .collect();
        m.structure = [("a", "b"), ("b", "c"), ("c", "b"), ("c", "d")]
            .map(|(p, c)| (p.to_string(), c.to_string()))
            .to_vec();
        assert_eq!(find_cycle(&m).as_deref(), Some("b → c → b"));
        let e = load_err(|m, _| m.truncate(m.len() / 2), "truncated");
        assert!(e.contains("streams.json:") && e.contains("EOF"), "{e}");
    }
}
