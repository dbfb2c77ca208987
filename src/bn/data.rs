//! Discrete data: one row per sample, one column per variable, each cell a state name.
//!
//! States of a variable are the values seen in its column, ordered numerically when every value
//! is a number and lexicographically otherwise (a documented, stable order: the same data always
//! gives the same state indices). When scoring against a network, the network's declared states
//! take precedence ([`DiscreteData::parse_csv_with_states`]).
//!
//! Soft evidence: a cell may hold a distribution over the variable's states instead of one
//! state, written `~state=weight|state=weight…` (weights ≥ 0, normalised per cell; states not
//! named get 0). This is how a GP-LVM's soft discretisation enters the network. The leading `~`
//! marks it (published networks have state names such as `>=7.5`); a state name may not start
//! with `~`, and inside a soft cell may not contain `=` or `|`.

use super::evidence::Evidence;
use super::network::{Variable, state_lookup};
use crate::grid::{Grid, GridError, Header, parse_grid, read_text};
use rustc_hash::FxHashMap as HashMap;
use std::path::Path;

/// Samples of discrete variables, stored column by column as state indices, with optional row
/// weights (expected counts from soft evidence; 1 each when absent).
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteData {
    pub vars: Vec<Variable>,
    /// `columns[v][row]` is the state index of variable v in that row (for a soft column, the
    /// most probable state).
    pub columns: Vec<Vec<u32>>,
    pub weights: Option<Vec<f64>>,
    /// Per variable, when its column holds soft evidence: the distributions, row-major N×r.
    pub soft: Vec<Option<Vec<f64>>>,
}

/// Why discrete data could not be read; one line naming the place.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error(transparent)]
    Grid(#[from] GridError),
    #[error("{file}:{line}: column '{column}' is empty")]
    EmptyCell {
        file: String,
        line: usize,
        column: String,
    },
    #[error(
        "{file}:{line}: column '{column}': state '{state}' is not one of the network's ({known})"
    )]
    UnknownState {
        file: String,
        line: usize,
        column: String,
        state: String,
        known: String,
    },
    #[error("{file}: the network's variable '{name}' is not a column of the data")]
    MissingColumn { file: String, name: String },
    #[error(
        "{file}: no '{COUNT_COLUMN}' column (a counts table is the variables' state columns and a '{COUNT_COLUMN}' per row)"
    )]
    NoCountColumn { file: String },
    #[error("{file}:{line}: '{COUNT_COLUMN}' is '{cell}', not a finite number ≥ 0")]
    BadCount {
        file: String,
        line: usize,
        cell: String,
    },
    #[error(
        "{file}:{line}: column '{column}': '{cell}' is not a distribution (~state=weight|…, weights ≥ 0, not all 0)"
    )]
    BadSoft {
        file: String,
        line: usize,
        column: String,
        cell: String,
    },
}

/// The column of a counts table ([`DiscreteData::parse_counts`]) that holds each row's count.
pub const COUNT_COLUMN: &str = "count";

/// A family's rows without its last parent, as [`DiscreteData::family_rows`] combines them.
pub struct FamilyRows {
    /// Per row, `configuration · r + child state`.
    cells: Vec<usize>,
    /// Parent configurations.
    q: usize,
    /// Child states.
    r: usize,
}

/// Largest count table (in cells) counted in four interleaved lanes; larger tables are sparse
/// enough that neighbouring rows rarely share a cell.
const COUNT_LANES_UP_TO: usize = 1 << 14;

/// One cell: a state name or a distribution over states.
enum Cell<'a> {
    Hard(&'a str),
    Soft(Vec<(&'a str, f64)>),
}

fn parse_cell(cell: &str) -> Option<Cell<'_>> {
    let Some(body) = cell.strip_prefix('~') else {
        return Some(Cell::Hard(cell));
    };
    let mut parts = Vec::new();
    for item in body.split('|') {
        let (state, w) = item.split_once('=')?;
        let w: f64 = w.trim().parse().ok()?;
        if !(w.is_finite() && w >= 0.0) || state.trim().is_empty() {
            return None;
        }
        parts.push((state.trim(), w));
    }
    (parts.iter().map(|p| p.1).sum::<f64>() > 0.0).then_some(Cell::Soft(parts))
}

/// The distinct state names a column's cells mention (each name copied once, not once per
/// row: reading 5 000 ALARM rows spent a fifth of its time copying and sorting every cell).
fn distinct_states<'a>(cells: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut seen = rustc_hash::FxHashSet::<&str>::default();
    for cell in cells {
        match parse_cell(cell) {
            Some(Cell::Soft(parts)) => seen.extend(parts.into_iter().map(|(s, _)| s)),
            _ => {
                seen.insert(cell);
            }
        }
    }
    seen.into_iter().map(str::to_string).collect()
}

/// The cells of a data file, every one non-empty.
fn read_raw(text: &str, file: &str) -> Result<Grid, DataError> {
    let grid = parse_grid(text, file, Header::Required)?;
    for (line, cells) in &grid.rows {
        if let Some(j) = cells.iter().position(|c| c.is_empty()) {
            return Err(DataError::EmptyCell {
                file: file.into(),
                line: *line,
                column: grid.header[j].clone(),
            });
        }
    }
    Ok(grid)
}

/// Observed states in the documented order: numeric when all parse as numbers, else
/// lexicographic.
fn ordered_states(mut seen: Vec<String>) -> Vec<String> {
    seen.sort();
    let numeric: Option<Vec<f64>> = seen.iter().map(|s| s.parse::<f64>().ok()).collect();
    if let Some(values) = numeric {
        let mut idx: Vec<usize> = (0..seen.len()).collect();
        idx.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(seen[a].cmp(&seen[b])));
        idx.into_iter().map(|i| seen[i].clone()).collect()
    } else {
        seen
    }
}

impl DiscreteData {
    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// Row `row` as hard evidence on the variables `vars` (each at its column's state), those
    /// unobserved on the row left out.
    pub fn hard_evidence(&self, row: usize, vars: &[usize]) -> Vec<(usize, Evidence)> {
        vars.iter()
            .filter(|&&v| !self.unobserved(v, row))
            .map(|&v| (v, Evidence::Hard(self.columns[v][row] as usize)))
            .collect()
    }

    /// Whether variable `v` is unobserved on row `row`: a soft cell with equal weight on
    /// every state (a missing cell; no evidence).
    pub fn unobserved(&self, v: usize, row: usize) -> bool {
        self.soft[v].as_ref().is_some_and(|w| {
            let r = self.vars[v].card();
            let cell = &w[row * r..(row + 1) * r];
            cell.iter().all(|&x| x == cell[0])
        })
    }

    /// Makes variable `v` unobserved on the rows where `observed` is false (missing cells):
    /// its column becomes soft evidence, uniform there and the column's state elsewhere
    /// (an existing soft column keeps its other rows). Nothing changes when every row is
    /// observed.
    pub fn mark_unobserved(&mut self, v: usize, observed: &[bool]) {
        if observed.iter().all(|&o| o) {
            return;
        }
        let r = self.vars[v].card();
        let column = &mut self.columns[v];
        let weights = self.soft[v].get_or_insert_with(|| {
            let mut w = vec![0.0; column.len() * r];
            for (i, &k) in column.iter().enumerate() {
                if (k as usize) < r {
                    w[i * r + k as usize] = 1.0;
                }
            }
            w
        });
        for (i, _) in observed.iter().enumerate().filter(|(_, o)| !**o) {
            weights[i * r..(i + 1) * r].fill(1.0 / r as f64);
            column[i] = 0;
        }
    }

    /// Row `row`'s weight (1 without row weights).
    pub fn row_weight(&self, row: usize) -> f64 {
        self.weights.as_ref().map_or(1.0, |w| w[row])
    }

    /// Whether variable `v` on row `row` is its column's one state: a hard column, or a soft
    /// cell with all its weight there (an observed cell of a column whose soft evidence only
    /// marks missing cells).
    pub fn one_state(&self, v: usize, row: usize) -> bool {
        self.soft[v].as_ref().is_none_or(|d| {
            let r = self.vars[v].card();
            let k = self.columns[v][row] as usize;
            d[row * r..(row + 1) * r]
                .iter()
                .enumerate()
                .all(|(s, &p)| p == if s == k { 1.0 } else { 0.0 })
        })
    }

    /// The rows among `rows` on which every variable is observed.
    pub fn complete_rows(&self, rows: impl IntoIterator<Item = usize>) -> Vec<usize> {
        rows.into_iter()
            .filter(|&r| (0..self.vars.len()).all(|v| !self.unobserved(v, r)))
            .collect()
    }

    /// The rows among `rows` where `v` is observed.
    pub fn observed_rows(&self, v: usize, rows: impl IntoIterator<Item = usize>) -> Vec<usize> {
        rows.into_iter()
            .filter(|&r| !self.unobserved(v, r))
            .collect()
    }

    /// Total weight (the sample size N of the scores).
    pub fn total_weight(&self) -> f64 {
        match &self.weights {
            Some(w) => w.iter().sum(),
            None => self.n_rows() as f64,
        }
    }

    /// Index of the variable called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.vars.iter().position(|v| v.name == name)
    }

    /// The data as CSV text (a header of variable names, one row per sample), readable by
    /// [`Self::read_csv`] and `latentbn bn …`: a state name where a row's state is known, and
    /// the soft cell `~s1=w1|s2=w2…` where it is not one state — an unobserved cell, whose
    /// weights are uniform, reads back as no evidence rather than as a state.
    pub fn to_csv(&self) -> String {
        use std::fmt::Write as _;
        let names: Vec<&str> = self.vars.iter().map(|v| v.name.as_str()).collect();
        let mut out = names.join(",");
        out.push('\n');
        for r in 0..self.n_rows() {
            for (j, (v, c)) in self.vars.iter().zip(&self.columns).enumerate() {
                if j > 0 {
                    out.push(',');
                }
                let k = v.card();
                match self.soft[j].as_ref().map(|w| &w[r * k..(r + 1) * k]) {
                    Some(w) if w.iter().filter(|&&x| x > 0.0).count() > 1 => {
                        out.push('~');
                        for (i, (name, x)) in v.states.iter().zip(w).enumerate() {
                            let sep = if i > 0 { "|" } else { "" };
                            let _ = write!(out, "{sep}{name}={x}");
                        }
                    }
                    _ => out.push_str(&v.states[c[r] as usize]),
                }
            }
            out.push('\n');
        }
        out
    }

    /// Reads a CSV file of state names.
    pub fn read_csv(path: &Path) -> Result<Self, DataError> {
        let file = path.display().to_string();
        let text = read_text(path)?;
        Self::parse_csv(&text, &file)
    }

    /// Parses CSV text of state names; `file` names the source in errors.
    pub fn parse_csv(text: &str, file: &str) -> Result<Self, DataError> {
        Self::from_grid(&read_raw(text, file)?, file)
    }

    /// Reads a counts table ([`Self::parse_counts`]).
    pub fn read_counts(path: &Path) -> Result<Self, DataError> {
        let file = path.display().to_string();
        let text = read_text(path)?;
        Self::parse_counts(&text, &file)
    }

    /// Parses a counts table: the variables' state columns and a [`COUNT_COLUMN`], each row
    /// a configuration and how many rows had it. Its rows weighted by their counts are the
    /// sufficient statistics of every family score and of the CPTs, so a table merged from
    /// many partitions (counts of a configuration summed, in any order) learns what the rows
    /// themselves learn (`bn learn --counts`, the reduce of a run past one machine).
    pub fn parse_counts(text: &str, file: &str) -> Result<Self, DataError> {
        let mut raw = read_raw(text, file)?;
        let j = (raw.header.iter().position(|h| h == COUNT_COLUMN))
            .ok_or_else(|| DataError::NoCountColumn { file: file.into() })?;
        raw.header.remove(j);
        let mut weights = Vec::with_capacity(raw.rows.len());
        for (line, cells) in &mut raw.rows {
            let cell = cells.get(j).unwrap_or_default().to_string();
            let w = (cell.trim().parse::<f64>().ok())
                .filter(|w| w.is_finite() && *w >= 0.0)
                .ok_or_else(|| DataError::BadCount {
                    file: file.into(),
                    line: *line,
                    cell: cell.clone(),
                })?;
            weights.push(w);
            *cells = cells
                .iter()
                .enumerate()
                .filter(|&(k, _)| k != j)
                .map(|(_, c)| c)
                .collect();
        }
        let mut d = Self::from_grid(&raw, file)?;
        d.weights = Some(weights);
        Ok(d)
    }

    /// The data of a grid of state names, each column's states as they occur (ordered).
    fn from_grid(raw: &Grid, file: &str) -> Result<Self, DataError> {
        let vars: Vec<Variable> = raw
            .header
            .iter()
            .enumerate()
            .map(|(j, name)| Variable {
                name: name.clone(),
                states: ordered_states(distinct_states(raw.rows.iter().map(|(_, r)| &r[j]))),
            })
            .collect();
        let cols: Vec<usize> = (0..vars.len()).collect();
        Self::from_raw(raw, file, vars, &cols)
    }

    /// Re-reads CSV text against declared variables (a network's): columns are matched by name
    /// and reordered to `vars`, extra columns ignored, and every cell must be a declared state.
    pub fn parse_csv_with_states(
        text: &str,
        file: &str,
        vars: &[Variable],
    ) -> Result<Self, DataError> {
        let raw = read_raw(text, file)?;
        let cols = vars
            .iter()
            .map(|v| {
                raw.header.iter().position(|h| *h == v.name).ok_or_else(|| {
                    DataError::MissingColumn {
                        file: file.into(),
                        name: v.name.clone(),
                    }
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::from_raw(&raw, file, vars.to_vec(), &cols)
    }

    /// Encodes column `cols[v]` of the raw cells against `vars[v]`'s states.
    fn from_raw(
        raw: &Grid,
        file: &str,
        vars: Vec<Variable>,
        cols: &[usize],
    ) -> Result<Self, DataError> {
        let n = raw.rows.len();
        let mut columns = Vec::with_capacity(vars.len());
        let mut soft = Vec::with_capacity(vars.len());
        for (v, &j) in vars.iter().zip(cols) {
            let r = v.card();
            let index = state_lookup(&v.states);
            let unknown = |line: usize, state: &str| DataError::UnknownState {
                file: file.into(),
                line,
                column: v.name.clone(),
                state: state.into(),
                known: v.states.join(", "),
            };
            let mut col = Vec::with_capacity(n);
            let mut dist: Option<Vec<f64>> = None;
            for (row, (line, cells)) in raw.rows.iter().enumerate() {
                let cell = &cells[j];
                match parse_cell(cell) {
                    Some(Cell::Hard(s)) => {
                        let k = *index.get(s).ok_or_else(|| unknown(*line, s))?;
                        col.push(k);
                        if let Some(d) = dist.as_mut() {
                            d[row * r + k as usize] = 1.0;
                        }
                    }
                    Some(Cell::Soft(parts)) => {
                        let d = dist.get_or_insert_with(|| {
                            // Earlier rows were hard: one-hot.
                            let mut d = vec![0.0; n * r];
                            for (i, &k) in col.iter().enumerate() {
                                d[i * r + k as usize] = 1.0;
                            }
                            d
                        });
                        let total: f64 = parts.iter().map(|p| p.1).sum();
                        for (s, w) in &parts {
                            let k = *index.get(s).ok_or_else(|| unknown(*line, s))?;
                            d[row * r + k as usize] += w / total;
                        }
                        // The most probable state, the first on ties.
                        let best = (0..r).fold(0, |b, k| {
                            if d[row * r + k] > d[row * r + b] {
                                k
                            } else {
                                b
                            }
                        });
                        col.push(best as u32);
                    }
                    None => {
                        return Err(DataError::BadSoft {
                            file: file.into(),
                            line: *line,
                            column: v.name.clone(),
                            cell: cell.into(),
                        });
                    }
                }
            }
            columns.push(col);
            soft.push(dist);
        }
        Ok(Self {
            vars,
            columns,
            weights: None,
            soft,
        })
    }

    /// Reads a CSV file against declared variables; see [`Self::parse_csv_with_states`].
    pub fn read_csv_with_states(path: &Path, vars: &[Variable]) -> Result<Self, DataError> {
        let file = path.display().to_string();
        let text = read_text(path)?;
        Self::parse_csv_with_states(&text, &file, vars)
    }

    /// Weighted counts `N[j][k]` of `child` state k under parent configuration j, the first parent
    /// most significant, as a flat q×r table (row j). Every configuration is present, observed
    /// or not.
    pub fn family_counts(&self, child: usize, parents: &[usize]) -> Vec<f64> {
        if parents
            .iter()
            .chain([&child])
            .any(|&v| self.soft[v].is_some())
        {
            return self.expected_family_counts(child, parents);
        }
        self.hard_family_counts(child, parents)
    }

    /// [`Self::family_counts`] of the hard columns, whatever the soft ones say.
    fn hard_family_counts(&self, child: usize, parents: &[usize]) -> Vec<f64> {
        let r = self.vars[child].states.len();
        match parents.split_last() {
            // The last parent is the extension of the others' configurations.
            Some((&last, rest)) => self.counts_extended(&self.family_rows(child, rest), last),
            None => {
                let mut counts = vec![0.0; r];
                match &self.weights {
                    None => self.columns[child]
                        .iter()
                        .for_each(|&s| counts[s as usize] += 1.0),
                    Some(w) => {
                        for (&s, &wi) in self.columns[child].iter().zip(w) {
                            counts[s as usize] += wi;
                        }
                    }
                }
                counts
            }
        }
    }
}

impl DiscreteData {
    /// The data as its distinct rows, each weighted by the summed weight of the rows it stands
    /// for (in the order first seen), when they are at most half of the rows: every family's
    /// counts are the same (exactly, for integer weights), so a score or a structure search
    /// reads them in a pass over the distinct rows instead of all of them: once the rows far
    /// outnumber the configurations of the variables' states (docs/scale.md). A cell is its
    /// state or unobserved (a uniform soft cell); `None` where a soft cell is neither (its
    /// distribution would have to be part of the row), where a row's cells do not fit one
    /// 64-bit key, or where the rows do not halve (the hashing stops at the first row past
    /// half).
    pub fn distinct_rows(&self) -> Option<DiscreteData> {
        let (n, width) = (self.n_rows(), self.vars.len());
        // A row's key: its cells in mixed radix, 0 for an unobserved cell and state + 1
        // otherwise (a row of cells that do not fit in 64 bits is not compressed).
        let radix: Vec<u64> = self.vars.iter().map(|v| v.card() as u64 + 1).collect();
        radix.iter().try_fold(1u64, |a, &r| a.checked_mul(r))?;
        let cell = |v: usize, row: usize| -> Option<u64> {
            if self.soft[v].is_none() || self.one_state(v, row) {
                Some(u64::from(self.columns[v][row]) + 1)
            } else if self.unobserved(v, row) {
                Some(0)
            } else {
                None
            }
        };
        let mut index: HashMap<u64, usize> = HashMap::default();
        let (mut keys, mut weights) = (Vec::new(), Vec::new());
        for row in 0..n {
            let mut key = 0;
            for (v, &r) in radix.iter().enumerate() {
                key = key * r + cell(v, row)?;
            }
            let w = self.row_weight(row);
            match index.get(&key) {
                Some(&at) => weights[at] += w,
                None => {
                    if 2 * (weights.len() + 1) > n {
                        return None;
                    }
                    index.insert(key, weights.len());
                    keys.push(key);
                    weights.push(w);
                }
            }
        }
        // Each distinct row's cells, last variable first out of its key.
        let mut cells = vec![vec![0u64; keys.len()]; width];
        for (r, mut key) in keys.into_iter().enumerate() {
            for v in (0..width).rev() {
                cells[v][r] = key % radix[v];
                key /= radix[v];
            }
        }
        let soft = (0..width)
            .map(|v| {
                self.soft[v].as_ref()?;
                let card = self.vars[v].card();
                let mut d = vec![0.0; cells[v].len() * card];
                for (cell, &c) in d.chunks_exact_mut(card).zip(&cells[v]) {
                    match c {
                        0 => cell.fill(1.0 / card as f64),
                        c => cell[c as usize - 1] = 1.0,
                    }
                }
                Some(d)
            })
            .collect();
        let columns = (cells.iter())
            .map(|c| c.iter().map(|&c| c.saturating_sub(1) as u32).collect())
            .collect();
        Some(DiscreteData {
            vars: self.vars.clone(),
            columns,
            weights: Some(weights),
            soft,
        })
    }

    /// Whether any of `vars` has a soft column.
    pub fn any_soft(&self, vars: &[usize]) -> bool {
        vars.iter().any(|&v| self.soft[v].is_some())
    }

    /// The configuration index of `parents` in every row (first parent most significant), and
    /// the number q of configurations. Hard columns only.
    pub fn configs(&self, parents: &[usize]) -> (Vec<usize>, usize) {
        let mut config = vec![0usize; self.n_rows()];
        let mut q = 1;
        for &p in parents {
            let card = self.vars[p].card();
            q *= card;
            for (c, &s) in config.iter_mut().zip(&self.columns[p]) {
                *c = *c * card + s as usize;
            }
        }
        (config, q)
    }

    /// Each row's family cell without its last parent: `config · r + state`, the configuration of
    /// `parents` (from [`Self::configs`]) and the state of `child` (r of them) combined, so that
    /// counting one more parent reads two columns per row. Hard columns only.
    pub fn family_rows(&self, child: usize, parents: &[usize]) -> FamilyRows {
        let (mut cells, q) = self.configs(parents);
        let r = self.vars[child].card();
        for (c, &s) in cells.iter_mut().zip(&self.columns[child]) {
            *c = *c * r + s as usize;
        }
        FamilyRows { cells, q, r }
    }

    /// Counts of the family `rows` describes with `extra` added as the least significant parent,
    /// as [`Self::family_counts`] lays them out: one pass over the rows, so scoring every
    /// single-parent extension of a family costs one pass each. Hard columns only.
    ///
    /// The rows are counted in (configuration, child state, extra state) order — one
    /// multiply-add per row — and the small table is transposed at the end. Unweighted rows go
    /// round-robin to four tables summed at the end: consecutive rows that hit the same cell
    /// (few states, skewed data) would otherwise wait on each other's increment; measured 1.5-2×
    /// faster per pass on 5 000 rows.
    pub fn counts_extended(&self, rows: &FamilyRows, extra: usize) -> Vec<f64> {
        let (q, r, ce) = (rows.q, rows.r, self.vars[extra].card());
        let size = q * r * ce;
        let cell = |b: usize, e: u32| b * ce + e as usize;
        let cols = rows.cells.iter().zip(&self.columns[extra]);
        let by_extra_last: Vec<f64> = match &self.weights {
            Some(w) => {
                let mut counts = vec![0.0; size];
                for ((&b, &e), &wi) in cols.zip(w) {
                    counts[cell(b, e)] += wi;
                }
                counts
            }
            None if size <= COUNT_LANES_UP_TO => {
                let mut lanes = vec![[0u32; 4]; size];
                let mut quads = rows
                    .cells
                    .chunks_exact(4)
                    .zip(self.columns[extra].chunks_exact(4));
                for (b, e) in &mut quads {
                    for k in 0..4 {
                        lanes[cell(b[k], e[k])][k] += 1;
                    }
                }
                let done = rows.cells.len() / 4 * 4;
                for (&b, &e) in cols.skip(done) {
                    lanes[cell(b, e)][0] += 1;
                }
                lanes
                    .iter()
                    .map(|l| f64::from(l.iter().sum::<u32>()))
                    .collect()
            }
            None => {
                let mut counts = vec![0u32; size];
                for (&b, &e) in cols {
                    counts[cell(b, e)] += 1;
                }
                counts.into_iter().map(f64::from).collect()
            }
        };
        let mut out = vec![0.0; size];
        for j in 0..q {
            for s in 0..r {
                for e in 0..ce {
                    out[(j * ce + e) * r + s] = by_extra_last[(j * r + s) * ce + e];
                }
            }
        }
        out
    }

    /// Expected counts when some of the family is soft: each row contributes the product of its
    /// members' distributions (one-hot for hard cells), i.e. the members are taken as
    /// independent given the row's evidence. Exact for one soft member, an approximation for
    /// several (the network's own dependence between them is not used; EM parameter learning,
    /// [`super::estimate::fit_parameters_em`], does use it).
    ///
    /// A soft cell that is one state — its column's — counts as that hard cell: the rows whose
    /// members are all such (every observed row, when the soft columns only mark missing cells)
    /// are counted the hard way, in one pass, and only the others are expanded: their hard
    /// count is taken back out and their product of distributions put in.
    fn expected_family_counts(&self, child: usize, parents: &[usize]) -> Vec<f64> {
        let members: Vec<usize> = parents.iter().copied().chain([child]).collect();
        let n = self.n_rows();
        let blurred: Vec<usize> = (0..n)
            .filter(|&row| members.iter().any(|&v| !self.one_state(v, row)))
            .collect();
        let (mut counts, rows) = if 2 * blurred.len() < n {
            let mut counts = self.hard_family_counts(child, parents);
            for &row in &blurred {
                let idx = members.iter().fold(0, |idx, &v| {
                    idx * self.vars[v].card() + self.columns[v][row] as usize
                });
                counts[idx] -= self.row_weight(row);
            }
            (counts, blurred)
        } else {
            let size: usize = members.iter().map(|&v| self.vars[v].card()).product();
            (vec![0.0; size], (0..n).collect())
        };
        let mut cells: Vec<(usize, f64)> = Vec::new();
        let mut next: Vec<(usize, f64)> = Vec::new();
        for row in rows {
            cells.clear();
            cells.push((0, self.row_weight(row)));
            for &v in &members {
                let r = self.vars[v].card();
                next.clear();
                match &self.soft[v] {
                    Some(d) => {
                        for &(idx, w) in &cells {
                            for k in 0..r {
                                let p = d[row * r + k];
                                if p > 0.0 {
                                    next.push((idx * r + k, w * p));
                                }
                            }
                        }
                    }
                    None => {
                        let k = self.columns[v][row] as usize;
                        next.extend(cells.iter().map(|&(idx, w)| (idx * r + k, w)));
                    }
                }
                std::mem::swap(&mut cells, &mut next);
            }
            for &(idx, w) in &cells {
                counts[idx] += w;
            }
        }
        counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_are_ordered_and_counted() {
        let d = DiscreteData::parse_csv("a,b\n10,x\n2,y\n10,x\n2,x\n", "d.csv").unwrap();
        assert_eq!(d.vars[0].states, vec!["2", "10"]);
        assert_eq!(d.vars[1].states, vec!["x", "y"]);
        assert_eq!(d.columns[0], vec![1, 0, 1, 0]);
        // b | a: a=2 → (x:1, y:1), a=10 → (x:2, y:0).
        assert_eq!(d.family_counts(1, &[0]), vec![1.0, 1.0, 2.0, 0.0]);
        assert_eq!(d.family_counts(0, &[]), vec![2.0, 2.0]);
    }

    /// The counting kernel (four lanes for small tables, one for large, weighted rows) against
    /// a row-by-row count in the layout of `family_counts`: first parent most significant,
    /// the child's state last.
    #[test]
    fn extended_counts_match_a_row_by_row_count() {
        let cards = [3usize, 40, 40, 12];
        let n = 1_001; // not a multiple of the four lanes
        let mut x: u64 = 7;
        let mut draw = |m: usize| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 33) % m as u64) as u32
        };
        let columns: Vec<Vec<u32>> = cards
            .iter()
            .map(|&c| {
                (0..n)
                    .map(|i| if i % 3 == 0 { 0 } else { draw(c) })
                    .collect()
            })
            .collect();
        let vars = cards
            .iter()
            .enumerate()
            .map(|(v, &c)| Variable {
                name: format!("v{v}"),
                states: (0..c).map(|k| k.to_string()).collect(),
            })
            .collect();
        let mut d = DiscreteData {
            vars,
            columns,
            weights: None,
            soft: vec![None; cards.len()],
        };
        let brute = |d: &DiscreteData, child: usize, parents: &[usize]| {
            let size: usize = parents.iter().chain([&child]).map(|&v| cards[v]).product();
            let mut counts = vec![0.0; size];
            for i in 0..n {
                let cell = parents
                    .iter()
                    .chain([&child])
                    .fold(0, |c, &v| c * cards[v] + d.columns[v][i] as usize);
                counts[cell] += d.weights.as_ref().map_or(1.0, |w| w[i]);
            }
            counts
        };
        // 3·40 cells (lanes), 12·40·40 = 19 200 cells (above COUNT_LANES_UP_TO: one lane).
        let families: [(usize, &[usize]); 4] = [(0, &[1]), (3, &[1, 2]), (1, &[0, 3]), (2, &[])];
        const { assert!(12 * 40 * 40 > COUNT_LANES_UP_TO && 3 * 40 <= COUNT_LANES_UP_TO) };
        for (child, parents) in families {
            assert_eq!(d.family_counts(child, parents), brute(&d, child, parents));
        }
        d.weights = Some((0..n).map(|i| 0.5 + (i % 5) as f64).collect());
        for (child, parents) in families {
            assert_eq!(d.family_counts(child, parents), brute(&d, child, parents));
        }
    }

    /// The distinct rows count every family as the rows do — hard, weighted and with missing
    /// cells — and data that would not halve, or that holds a soft cell that is neither a state
    /// nor missing, is not compressed.
    #[test]
    fn distinct_rows_count_as_the_rows() {
        let rows = "x,u,0\nx,u,0\ny,u,1\nx,v,0\nx,u,0\ny,u,1\nx,u,1\ny,u,1\n";
        let mut d = DiscreteData::parse_csv(&format!("a,b,c\n{rows}{rows}"), "d").unwrap();
        let families: [(usize, &[usize]); 5] =
            [(0, &[]), (1, &[0]), (2, &[0, 1]), (0, &[2, 1]), (1, &[2])];
        let check = |d: &DiscreteData, rows: usize| {
            let c = d.distinct_rows().expect("halves");
            assert_eq!(c.n_rows(), rows);
            assert_eq!(c.total_weight(), d.total_weight());
            for (child, parents) in families {
                assert_eq!(
                    c.family_counts(child, parents),
                    d.family_counts(child, parents)
                );
            }
        };
        check(&d, 4);
        d.weights = Some((0..16).map(|i| 1.0 + (i % 3) as f64).collect());
        check(&d, 4);
        // b missing on the second and third rows of each half: (x, ?, 0) and (y, ?, 1) more.
        let seen: Vec<bool> = (0..16).map(|i| !matches!(i % 8, 1 | 2)).collect();
        d.mark_unobserved(1, &seen);
        check(&d, 6);
        // A soft cell that is a distribution: not compressed; nor rows that do not repeat.
        let mut soft = d.clone();
        soft.soft[1].as_mut().unwrap()[0..2].copy_from_slice(&[0.7, 0.3]);
        assert!(soft.distinct_rows().is_none());
        let few = DiscreteData::parse_csv("a,b\nx,u\ny,u\nx,v\nx,u\n", "f").unwrap();
        assert!(few.distinct_rows().is_none());
        // 27 configurations over 20 rows, of which three are met.
        let wide = format!("a,b,c\n{}1,1,1\n2,2,2\n", "0,0,0\n".repeat(18));
        let wide = DiscreteData::parse_csv(&wide, "w").unwrap();
        assert_eq!(
            wide.distinct_rows().unwrap().weights,
            Some(vec![18.0, 1.0, 1.0])
        );
    }

    /// A counts table is its configurations weighted by their counts: the same family counts
    /// as the rows it stands for; a missing column or a bad count names the place.
    #[test]
    fn a_counts_table_is_its_rows_weighted() {
        let rows = DiscreteData::parse_csv("a,b\nx,u\nx,u\ny,u\nx,v\nx,u\n", "rows").unwrap();
        let counts =
            DiscreteData::parse_counts("b,count,a\nu,3,x\nu,1,y\nv,1,x\nv,0,y\n", "c").unwrap();
        assert_eq!(counts.vars[1].name, "a");
        assert_eq!(counts.weights.as_deref(), Some(&[3.0, 1.0, 1.0, 0.0][..]));
        let (a_r, b_r) = (rows.index_of("a").unwrap(), rows.index_of("b").unwrap());
        let (a_c, b_c) = (counts.index_of("a").unwrap(), counts.index_of("b").unwrap());
        assert_eq!(
            rows.family_counts(b_r, &[a_r]),
            counts.family_counts(b_c, &[a_c])
        );
        assert_eq!(rows.total_weight(), counts.total_weight());
        let err = |text: &str| {
            DiscreteData::parse_counts(text, "t.csv")
                .unwrap_err()
                .to_string()
        };
        assert!(err("a,b\nx,u\n").starts_with("t.csv: no 'count' column"));
        assert_eq!(
            err("a,count\nx,2\ny,-1\n"),
            "t.csv:3: 'count' is '-1', not a finite number ≥ 0"
        );
        assert!(err("a,count\nx,NaN\n").starts_with("t.csv:2: 'count' is 'NaN'"));
    }

    #[test]
    fn declared_states_take_precedence_and_errors_name_the_place() {
        let vars = vec![Variable {
            name: "b".into(),
            states: vec!["y".into(), "x".into(), "z".into()],
        }];
        let d = DiscreteData::parse_csv_with_states("a,b\n1,x\n2,y\n", "d.csv", &vars).unwrap();
        assert_eq!(d.columns, vec![vec![1, 0]]);
        let e = DiscreteData::parse_csv_with_states("a,b\n1,w\n", "d.csv", &vars).unwrap_err();
        assert_eq!(
            e.to_string(),
            "d.csv:2: column 'b': state 'w' is not one of the network's (y, x, z)"
        );
        let e = DiscreteData::parse_csv_with_states("a\n1\n", "d.csv", &vars).unwrap_err();
        assert!(e.to_string().contains("variable 'b' is not a column"));
        let e = |t: &str| DiscreteData::parse_csv(t, "d.csv").unwrap_err().to_string();
        assert_eq!(e(""), "d.csv: no data rows");
        assert_eq!(e("a,b\n"), "d.csv: no data rows");
        assert_eq!(e("a,b\n1\n"), "d.csv:2: 1 values where the header has 2");
        assert_eq!(e("a,b\n1,\n"), "d.csv:2: column 'b' is empty");
        assert_eq!(e("a,a\n1,2\n"), "d.csv:1: column name 'a' appears twice");
        assert!(
            e("a,b\n1,~x=0.5|y=-1\n")
                .contains("d.csv:2: column 'b': '~x=0.5|y=-1' is not a distribution")
        );
        assert!(e("a,b\n1,~x=0|y=0\n").contains("is not a distribution"));
        assert!(e("a,b\n1,~\n").contains("is not a distribution"));
    }

    /// Soft columns that mostly hold one state (missing cells marked unobserved, a few real
    /// distributions, a one-state cell away from its column's state): the counts of the rows
    /// taken the hard way plus the others expanded equal every row expanded, with and
    /// without row weights, and whether few or most rows are blurred.
    #[test]
    fn mostly_hard_soft_columns_count_as_every_row_expanded() {
        let (n, cards) = (300usize, [3usize, 4, 2]);
        let columns: Vec<Vec<u32>> = (0..3)
            .map(|v| {
                (0..n)
                    .map(|i| ((i * (v + 2) + i / 7) % cards[v]) as u32)
                    .collect()
            })
            .collect();
        let vars: Vec<Variable> = (0..3)
            .map(|v| Variable {
                name: format!("v{v}"),
                states: (0..cards[v]).map(|k| k.to_string()).collect(),
            })
            .collect();
        let expand_all = |d: &DiscreteData, members: &[usize]| {
            let size: usize = members.iter().map(|&v| cards[v]).product();
            let mut counts = vec![0.0; size];
            for i in 0..n {
                let mut cells = vec![(0usize, d.weights.as_ref().map_or(1.0, |w| w[i]))];
                for &v in members {
                    let r = cards[v];
                    let dist: Vec<f64> = match &d.soft[v] {
                        Some(w) => w[i * r..(i + 1) * r].to_vec(),
                        None => (0..r)
                            .map(|k| (k == d.columns[v][i] as usize) as u8 as f64)
                            .collect(),
                    };
                    cells = cells
                        .iter()
                        .flat_map(|&(c, w)| {
                            dist.iter()
                                .enumerate()
                                .map(move |(k, p)| (c * r + k, w * p))
                        })
                        .collect();
                }
                cells.iter().for_each(|&(c, w)| counts[c] += w);
            }
            counts
        };
        for blurred_every in [11, 2] {
            let mut d = DiscreteData {
                vars: vars.clone(),
                columns: columns.clone(),
                weights: None,
                soft: vec![None; 3],
            };
            let observed: Vec<bool> = (0..n)
                .map(|i| i % blurred_every != 5 % blurred_every)
                .collect();
            d.mark_unobserved(0, &observed);
            d.mark_unobserved(2, &(0..n).map(|i| i % 13 != 1).collect::<Vec<_>>());
            let w = d.soft[2].as_mut().unwrap();
            w[2 * 40..2 * 41].copy_from_slice(&[0.3, 0.7]);
            // A one-state cell on the state its column does not hold.
            let k = d.columns[2][41] as usize;
            w[2 * 41 + k] = 0.0;
            w[2 * 41 + 1 - k] = 1.0;
            for weights in [None, Some((0..n).map(|i| 0.5 + (i % 4) as f64).collect())] {
                d.weights = weights;
                for (child, parents) in [(0, vec![1]), (2, vec![0, 1]), (1, vec![2]), (2, vec![])] {
                    let members: Vec<usize> = parents.iter().copied().chain([child]).collect();
                    let ours = d.family_counts(child, &parents);
                    let all = expand_all(&d, &members);
                    for (a, b) in ours.iter().zip(&all) {
                        assert!(
                            (a - b).abs() < 1e-9,
                            "{child} {parents:?}: {ours:?} {all:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn soft_cells_give_expected_counts() {
        let d =
            DiscreteData::parse_csv("a,b\n0,x\n1,~x=0.25|y=0.75\n0,~y=2|x=2\n", "s.csv").unwrap();
        assert_eq!(d.vars[1].states, vec!["x", "y"]);
        assert!(d.soft[0].is_none());
        assert_eq!(
            d.soft[1].as_ref().unwrap(),
            &vec![1.0, 0.0, 0.25, 0.75, 0.5, 0.5]
        );
        assert_eq!(d.columns[1], vec![0, 1, 0]);
        // b | a: a=0 → x 1 + 0.5, y 0.5; a=1 → x 0.25, y 0.75.
        assert_eq!(d.family_counts(1, &[0]), vec![1.5, 0.5, 0.25, 0.75]);
        assert_eq!(d.family_counts(0, &[1]), vec![1.5, 0.25, 0.5, 0.75]);
        assert_eq!(d.family_counts(1, &[]), vec![1.75, 1.25]);
        // Written back: one-state rows as their state, the others as soft cells, and read
        // again to the same data; an unobserved cell is written as uniform weights.
        let again = DiscreteData::parse_csv(&d.to_csv(), "again.csv").unwrap();
        assert_eq!(
            (again.columns.clone(), again.soft.clone()),
            (d.columns.clone(), d.soft.clone())
        );
        let mut hidden = d.clone();
        hidden.mark_unobserved(0, &[true, false, true]);
        assert!(
            hidden
                .to_csv()
                .lines()
                .nth(2)
                .unwrap()
                .starts_with("~0=0.5|1=0.5,")
        );
        // '=' in a plain state name is a state name.
        let d = DiscreteData::parse_csv("c\n<7.5\n>=7.5\n", "c.csv").unwrap();
        assert_eq!(d.vars[0].states, vec!["<7.5", ">=7.5"]);
    }
}
