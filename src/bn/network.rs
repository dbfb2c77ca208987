//! A discrete Bayesian network: variables with named states, a DAG, and a conditional
//! probability table per variable.

/// A discrete variable and its states, in order.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Variable {
    pub name: String,
    pub states: Vec<String>,
}

impl Variable {
    /// Number of states.
    pub fn card(&self) -> usize {
        self.states.len()
    }
}

/// Each state name's index in `states`, for reading cells (Fx-hashed: a data file looks up
/// every cell).
pub fn state_lookup(states: &[String]) -> rustc_hash::FxHashMap<&str, u32> {
    states
        .iter()
        .enumerate()
        .map(|(k, s)| (s.as_str(), k as u32))
        .collect()
}

/// A DAG over `vars` with one CPT per variable.
///
/// `cpts[v]` is a flat table of q_v × r_v probabilities: row j is the parent configuration with
/// the first parent in `parents[v]` most significant, column k the state of v.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Network {
    pub name: String,
    pub vars: Vec<Variable>,
    pub parents: Vec<Vec<usize>>,
    pub cpts: Vec<Vec<f64>>,
}

/// Largest |Σ_k p − 1| accepted for a CPT row. Published networks carry probabilities rounded
/// to a few digits (hailfinder's rows are off by up to 1e-4 … see the BIF round-trip test).
pub const ROW_SUM_TOLERANCE: f64 = 1e-3;

impl Network {
    /// Every full assignment of the variables (the last variable fastest), handed to `visit`
    /// with its joint probability: Π cards assignments, for checking small networks by brute
    /// force.
    pub fn for_each_joint(&self, mut visit: impl FnMut(&[usize], f64)) {
        let n = self.vars.len();
        let cards: Vec<usize> = self.vars.iter().map(|v| v.card()).collect();
        let total: usize = cards.iter().product();
        let mut x = vec![0usize; n];
        for idx in 0..total {
            let mut rem = idx;
            for v in (0..n).rev() {
                x[v] = rem % cards[v];
                rem /= cards[v];
            }
            let mut p = 1.0;
            for v in 0..n {
                let j = self.parents[v].iter().fold(0, |j, &q| j * cards[q] + x[q]);
                p *= self.cpts[v][j * cards[v] + x[v]];
            }
            visit(&x, p);
        }
    }

    /// Index of the variable called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.vars.iter().position(|v| v.name == name)
    }

    /// Number of parent configurations q_v.
    pub fn configs(&self, v: usize) -> usize {
        self.parents[v]
            .iter()
            .map(|&p| self.vars[p].card())
            .product()
    }

    /// Children of every variable.
    pub fn children(&self) -> Vec<Vec<usize>> {
        let mut ch = vec![Vec::new(); self.vars.len()];
        for (v, ps) in self.parents.iter().enumerate() {
            for &p in ps {
                ch[p].push(v);
            }
        }
        ch
    }

    /// A topological order, or the variables on a cycle when there is one.
    pub fn topological_order(&self) -> Result<Vec<usize>, Vec<usize>> {
        topological_order(&self.parents)
    }

    /// The directed edges (parent, child).
    pub fn edges(&self) -> Vec<(usize, usize)> {
        self.parents
            .iter()
            .enumerate()
            .flat_map(|(v, ps)| ps.iter().map(move |&p| (p, v)))
            .collect()
    }

    /// Checks the DAG and the CPTs; the message names the variable.
    pub fn validate(&self) -> Result<(), String> {
        if let Err(cycle) = self.topological_order() {
            let names: Vec<&str> = cycle.iter().map(|&v| self.vars[v].name.as_str()).collect();
            return Err(format!(
                "the graph has a cycle through {}",
                names.join(" → ")
            ));
        }
        for (v, var) in self.vars.iter().enumerate() {
            let (q, r) = (self.configs(v), var.card());
            let t = &self.cpts[v];
            if t.len() != q * r {
                return Err(format!(
                    "the table of '{}' has {} values, but {q} parent configurations × {r} states need {}",
                    var.name,
                    t.len(),
                    q * r
                ));
            }
            for j in 0..q {
                let row = &t[j * r..(j + 1) * r];
                if let Some(p) = row.iter().find(|p| !(p.is_finite() && **p >= 0.0)) {
                    return Err(format!("the table of '{}' has the value {p}", var.name));
                }
                let s: f64 = row.iter().sum();
                if (s - 1.0).abs() > ROW_SUM_TOLERANCE {
                    return Err(format!(
                        "the table of '{}' has a row summing to {s} (parent configuration {j})",
                        var.name
                    ));
                }
            }
        }
        Ok(())
    }
}

impl Network {
    /// Rescales every CPT row that sums to 1 only within [`ROW_SUM_TOLERANCE`] (published
    /// tables are rounded to a few digits) to sum to 1, so that each row is a distribution and a
    /// variable nobody observes sums out to exactly 1, as exact inference assumes. Rows already
    /// within 1e-12 are left bit for bit, so normalising twice changes nothing.
    pub fn normalise_rows(&mut self) {
        for (v, t) in self.cpts.iter_mut().enumerate() {
            let r = self.vars[v].card();
            for row in t.chunks_mut(r) {
                let s: f64 = row.iter().sum();
                if (s - 1.0).abs() > 1e-12 && s > 0.0 {
                    row.iter_mut().for_each(|p| *p /= s);
                }
            }
        }
    }
}

/// Kahn's algorithm over parent lists; on a cycle, returns the variables left on cycles.
pub fn topological_order(parents: &[Vec<usize>]) -> Result<Vec<usize>, Vec<usize>> {
    let n = parents.len();
    let mut indeg: Vec<usize> = parents.iter().map(Vec::len).collect();
    let mut children = vec![Vec::new(); n];
    for (v, ps) in parents.iter().enumerate() {
        for &p in ps {
            children[p].push(v);
        }
    }
    let mut order = Vec::with_capacity(n);
    let mut ready: Vec<usize> = (0..n).filter(|&v| indeg[v] == 0).collect();
    while let Some(v) = ready.pop() {
        order.push(v);
        for &c in &children[v] {
            indeg[c] -= 1;
            if indeg[c] == 0 {
                ready.push(c);
            }
        }
    }
    if order.len() == n {
        Ok(order)
    } else {
        Err((0..n).filter(|&v| indeg[v] > 0).collect())
    }
}
