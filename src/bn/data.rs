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

use super::network::{Variable, state_lookup};
use crate::grid::{Grid, GridError, Header, parse_grid, read_text};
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
        "{file}:{line}: column '{column}': '{cell}' is not a distribution (~state=weight|…, weights ≥ 0, not all 0)"
    )]
    BadSoft {
        file: String,
        line: usize,
        column: String,
        cell: String,
    },
}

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
    let mut seen: std::collections::HashSet<&str> = std::collections::HashSet::new();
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
        if let Some(j) = cells.iter().position(String::is_empty) {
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

    /// The hard states as CSV text (a header of variable names, one row of state names per
    /// sample), readable by [`Self::read_csv`] and `latentbn bn …`.
    pub fn to_csv(&self) -> String {
        let names: Vec<&str> = self.vars.iter().map(|v| v.name.as_str()).collect();
        let mut out = names.join(",");
        out.push('\n');
        for r in 0..self.n_rows() {
            let row: Vec<&str> = self
                .vars
                .iter()
                .zip(&self.columns)
                .map(|(v, c)| v.states[c[r] as usize].as_str())
                .collect();
            out.push_str(&row.join(","));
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
        let raw = read_raw(text, file)?;
        let vars: Vec<Variable> = raw
            .header
            .iter()
            .enumerate()
            .map(|(j, name)| Variable {
                name: name.clone(),
                states: ordered_states(distinct_states(
                    raw.rows.iter().map(|(_, r)| r[j].as_str()),
                )),
            })
            .collect();
        let cols: Vec<usize> = (0..vars.len()).collect();
        Self::from_raw(&raw, file, vars, &cols)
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
                let cell = cells[j].as_str();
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

    /// Weighted counts N[j][k] of `child` state k under parent configuration j, the first parent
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
        let r = self.vars[child].states.len();
        match parents.split_last() {
            // The last parent is the extension of the others' configurations.
            Some((&last, rest)) => {
                let (base, q) = self.configs(rest);
                self.counts_extended(child, &base, q, last)
            }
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

    /// Counts of `child` under the parents whose row configurations are `base` (from
    /// [`Self::configs`]) plus `extra` as the least significant parent: one pass over the rows,
    /// so scoring every single-parent extension of a family costs one pass each. Hard columns
    /// only.
    pub fn counts_extended(
        &self,
        child: usize,
        base: &[usize],
        q: usize,
        extra: usize,
    ) -> Vec<f64> {
        let (r, ce) = (self.vars[child].card(), self.vars[extra].card());
        let rows = base
            .iter()
            .zip(&self.columns[extra])
            .zip(&self.columns[child]);
        match &self.weights {
            None => {
                // Integer increments: a repeated cell costs one cycle, not a float add's four.
                let mut counts = vec![0u32; q * ce * r];
                for ((&b, &e), &s) in rows {
                    counts[(b * ce + e as usize) * r + s as usize] += 1;
                }
                counts.into_iter().map(f64::from).collect()
            }
            Some(w) => {
                let mut counts = vec![0.0; q * ce * r];
                for (((&b, &e), &s), &wi) in rows.zip(w) {
                    counts[(b * ce + e as usize) * r + s as usize] += wi;
                }
                counts
            }
        }
    }

    /// Expected counts when some of the family is soft: each row contributes the product of its
    /// members' distributions (one-hot for hard cells), i.e. the members are taken as
    /// independent given the row's evidence. Exact for one soft member, an approximation for
    /// several (the network's own dependence between them is not used; EM parameter learning,
    /// [`super::estimate::fit_parameters_em`], does use it).
    fn expected_family_counts(&self, child: usize, parents: &[usize]) -> Vec<f64> {
        let members: Vec<usize> = parents.iter().copied().chain([child]).collect();
        let size: usize = members.iter().map(|&v| self.vars[v].card()).product();
        let mut counts = vec![0.0; size];
        let mut cells: Vec<(usize, f64)> = Vec::new();
        let mut next: Vec<(usize, f64)> = Vec::new();
        for row in 0..self.n_rows() {
            cells.clear();
            cells.push((0, self.weights.as_ref().map_or(1.0, |w| w[row])));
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
        // '=' in a plain state name is a state name.
        let d = DiscreteData::parse_csv("c\n<7.5\n>=7.5\n", "c.csv").unwrap();
        assert_eq!(d.vars[0].states, vec!["<7.5", ">=7.5"]);
    }
}
