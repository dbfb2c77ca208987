//! Parameter learning for a fixed DAG: maximum likelihood, or the posterior mean under a BDeu
//! (Dirichlet) prior; with soft evidence, by EM over expected counts.

use super::data::DiscreteData;
use super::network::Network;
use super::score::Score;
use super::tree::{LeafScore, Tree, grow};
use crate::bn::evidence::{Evidence, InferenceError};
use crate::bn::jtree::JunctionTree;

/// How CPTs are estimated from counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Estimator {
    /// θ_jk = N_jk / N_j; a parent configuration never seen gets a uniform row (as pgmpy).
    MaximumLikelihood,
    /// θ_jk = (N_jk + α/(qr)) / (N_j + α/q), the BDeu posterior mean with equivalent sample
    /// size α (pgmpy's `BayesianEstimator` with `prior_type="BDeu"`).
    Bdeu(f64),
}

/// How the rows of each family's CPT are tied.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Rows {
    /// One row per parent configuration.
    #[default]
    Table,
    /// One row per leaf of the family's BIC tree (`bn::tree`): the local structure that
    /// [`Score::BicTree`] learns, every configuration of a leaf estimated from the leaf's counts.
    Tree,
    /// One row per leaf of the family's BDeu tree at this ess ([`Score::BdeuTree`]).
    #[serde(rename = "bdeu-tree")]
    BdeuTree(f64),
}

impl Rows {
    /// The tying a network learned with `score` is estimated with.
    pub fn of(score: Score) -> Self {
        match score {
            Score::BicTree => Rows::Tree,
            Score::BdeuTree(ess) => Rows::BdeuTree(ess),
            _ => Rows::Table,
        }
    }

    /// How the tree of each family is grown; `None` for tables.
    pub fn leaf_score(self) -> Option<LeafScore> {
        match self {
            Rows::Table => None,
            Rows::Tree => Some(LeafScore::Bic),
            Rows::BdeuTree(ess) => Some(LeafScore::Bdeu(ess)),
        }
    }
}

/// Fits the CPTs of the DAG `parents` (over the data's variables) to `data`, one row per
/// parent configuration.
pub fn fit_parameters(
    data: &DiscreteData,
    parents: &[Vec<usize>],
    est: Estimator,
    name: &str,
) -> Network {
    fit_parameters_with(data, parents, est, Rows::Table, name)
}

/// Fits the CPTs of the DAG `parents` to `data` with their rows tied as `rows` says.
pub fn fit_parameters_with(
    data: &DiscreteData,
    parents: &[Vec<usize>],
    est: Estimator,
    rows: Rows,
    name: &str,
) -> Network {
    let counts = family_counts(data, parents);
    let trees = trees_of(data, parents, &counts, rows);
    from_counts(data, parents, counts, est, trees.as_deref(), name)
}

/// Every family's (expected) counts.
fn family_counts(data: &DiscreteData, parents: &[Vec<usize>]) -> Vec<Vec<f64>> {
    parents
        .iter()
        .enumerate()
        .map(|(v, ps)| data.family_counts(v, ps))
        .collect()
}

/// Each family's tree from its counts, when the rows are tied by trees.
fn trees_of(
    data: &DiscreteData,
    parents: &[Vec<usize>],
    counts: &[Vec<f64>],
    rows: Rows,
) -> Option<Vec<Tree>> {
    let leaf = rows.leaf_score()?;
    Some(
        parents
            .iter()
            .zip(counts)
            .enumerate()
            .map(|(v, (ps, c))| {
                let cards: Vec<usize> = ps.iter().map(|&p| data.vars[p].card()).collect();
                grow(c, &cards, data.vars[v].card(), data.total_weight(), leaf).tree
            })
            .collect(),
    )
}

/// Σ over `rows` of ln p(row) in `net`, from the hard columns of `data` (the network's
/// variables, in its order).
pub fn log_likelihood(net: &Network, data: &DiscreteData, rows: &[usize]) -> f64 {
    (0..net.vars.len())
        .map(|v| {
            let (configs, _) = data.configs(&net.parents[v]);
            let r = net.vars[v].card();
            rows.iter()
                .map(|&i| net.cpts[v][configs[i] * r + data.columns[v][i] as usize].ln())
                .sum::<f64>()
        })
        .sum()
}

/// CPTs from (expected) counts, one q×r table per variable; with `trees`, the rows of the
/// configurations that share a leaf are estimated together from the leaf's counts (the BDeu
/// prior then spreads its α over the leaves instead of the configurations).
fn from_counts(
    data: &DiscreteData,
    parents: &[Vec<usize>],
    counts: Vec<Vec<f64>>,
    est: Estimator,
    trees: Option<&[Tree]>,
    name: &str,
) -> Network {
    let cpts = counts
        .into_iter()
        .enumerate()
        .map(|(v, counts)| {
            let r = data.vars[v].card();
            let q = counts.len() / r;
            let tree = trees.map(|t| &t[v]);
            // Each row's group (its leaf, or itself) and the groups' pooled counts.
            let group: Vec<usize> = (0..q).map(|j| tree.map_or(j, |t| t.leaf_of(j))).collect();
            let groups = tree.map_or(q, Tree::leaves);
            let mut pooled = vec![0.0; groups * r];
            for (j, row) in counts.chunks(r).enumerate() {
                for (p, &x) in pooled[group[j] * r..(group[j] + 1) * r].iter_mut().zip(row) {
                    *p += x;
                }
            }
            for row in pooled.chunks_mut(r) {
                let nj: f64 = row.iter().sum();
                match est {
                    Estimator::MaximumLikelihood if nj > 0.0 => {
                        row.iter_mut().for_each(|x| *x /= nj)
                    }
                    Estimator::MaximumLikelihood => {
                        row.iter_mut().for_each(|x| *x = 1.0 / r as f64)
                    }
                    Estimator::Bdeu(ess) => {
                        let (a, b) = (ess / (groups * r) as f64, ess / groups as f64);
                        row.iter_mut().for_each(|x| *x = (*x + a) / (nj + b));
                    }
                }
            }
            group
                .iter()
                .flat_map(|&g| pooled[g * r..(g + 1) * r].iter().copied())
                .collect()
        })
        .collect();
    Network {
        name: name.into(),
        vars: data.vars.clone(),
        parents: parents.to_vec(),
        cpts,
    }
}

/// The outcome of EM.
#[derive(Clone, Debug)]
pub struct EmFit {
    pub network: Network,
    /// Σ_rows w_row · log P(row's evidence) under the final parameters.
    pub log_likelihood: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// EM for the CPTs of a fixed DAG when some columns hold soft evidence: each soft cell is
/// virtual (likelihood) evidence on its variable — a GP-LVM soft assignment r_nk ∝ `ψ1[n,k]` is a
/// likelihood of the observation under each state — and hard cells are hard evidence.
///
/// Start: the CPTs of [`fit_parameters`] (expected counts with the soft members independent).
/// E-step: per row, one junction-tree propagation gives every family's posterior joint; their
/// weighted sums are the expected counts. M-step: `est` on the expected counts (MLE, or BDeu
/// pseudo-counts: then EM climbs the posterior, not the likelihood). Stops when the
/// log-likelihood improves by less than `tol` relative, or after `max_iters`. Each step is exact;
/// EM converges to a local optimum. With [`Rows::Tree`] the trees are grown once, from the
/// starting counts, and every M-step ties the rows by them.
pub fn fit_parameters_em(
    data: &DiscreteData,
    parents: &[Vec<usize>],
    est: Estimator,
    rows_tied: Rows,
    name: &str,
    max_iters: usize,
    tol: f64,
) -> Result<EmFit, InferenceError> {
    let start = family_counts(data, parents);
    let trees = trees_of(data, parents, &start, rows_tied);
    let mut net = from_counts(data, parents, start, est, trees.as_deref(), name);
    let n = data.vars.len();
    let rows = data.n_rows();
    let evidence_of = |row: usize| -> Vec<(usize, Evidence)> {
        (0..n)
            .map(|v| match &data.soft[v] {
                Some(d) => {
                    let r = data.vars[v].card();
                    (v, Evidence::Virtual(d[row * r..(row + 1) * r].to_vec()))
                }
                None => (v, Evidence::Hard(data.columns[v][row] as usize)),
            })
            .collect()
    };
    // A row on which every variable is one state (hard, or a soft cell all on its column's
    // state) has its own counts as expected counts at every iteration, and the CPTs' entries
    // at its cells as its likelihood: those rows are counted once, and only the others go
    // through the junction tree.
    let (clean, blurred): (Vec<usize>, Vec<usize>) =
        (0..rows).partition(|&row| (0..n).all(|v| data.one_state(v, row)));
    let clean_counts = family_counts(
        &DiscreteData {
            vars: data.vars.clone(),
            columns: data.columns.clone(),
            weights: Some({
                let mut w = vec![0.0; rows];
                clean.iter().for_each(|&row| w[row] = data.row_weight(row));
                w
            }),
            soft: vec![None; n],
        },
        parents,
    );
    let mut previous = f64::NEG_INFINITY;
    let (mut iterations, mut converged, mut log_likelihood) = (0, false, f64::NEG_INFINITY);
    while iterations < max_iters {
        let jt = JunctionTree::try_new(&net)?;
        let mut counts = clean_counts.clone();
        let mut ll: f64 = (clean_counts.iter().zip(&net.cpts))
            .flat_map(|(c, t)| c.iter().zip(t))
            .filter(|(c, _)| **c > 0.0)
            .map(|(c, p)| c * p.ln())
            .sum();
        for &row in &blurred {
            let w = data.row_weight(row);
            if w == 0.0 {
                continue;
            }
            let b = jt.query(&evidence_of(row))?;
            ll += w * b.log_evidence();
            for (v, c) in counts.iter_mut().enumerate() {
                for (x, p) in c.iter_mut().zip(b.family(&jt, v)) {
                    *x += w * p;
                }
            }
        }
        log_likelihood = ll;
        net = from_counts(data, parents, counts, est, trees.as_deref(), name);
        iterations += 1;
        if ll - previous <= tol * ll.abs() {
            converged = true;
            break;
        }
        previous = ll;
    }
    Ok(EmFit {
        network: net,
        log_likelihood,
        iterations,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mle_and_bdeu_rows() {
        let d = DiscreteData::parse_csv("a,b\n0,x\n0,x\n0,y\n", "d.csv").unwrap();
        let parents = vec![vec![], vec![0]];
        let mle = fit_parameters(&d, &parents, Estimator::MaximumLikelihood, "n");
        assert_eq!(mle.cpts[1], vec![2.0 / 3.0, 1.0 / 3.0]);
        let d2 = DiscreteData::parse_csv("a,b\n0,x\n1,x\n0,y\n", "d.csv").unwrap();
        let mle = fit_parameters(&d2, &parents, Estimator::MaximumLikelihood, "n");
        assert_eq!(mle.cpts[1], vec![0.5, 0.5, 1.0, 0.0]);
        let b = fit_parameters(&d2, &parents, Estimator::Bdeu(4.0), "n");
        // q = 2, r = 2: α_jk = 1, α_j = 2 → a=0: (1+1, 1+1)/(2+2); a=1: (1+1, 0+1)/(1+2).
        assert_eq!(b.cpts[1], vec![0.5, 0.5, 2.0 / 3.0, 1.0 / 3.0]);
        b.validate().unwrap();
    }

    /// Tied rows: the configurations of one leaf share the leaf's estimate, with BDeu's α
    /// spread over the leaves; with every configuration its own leaf the table comes back.
    #[test]
    fn tree_rows_share_their_leaf_estimate() {
        // c depends on b only where a = x; where a = y it is 0 whatever b is.
        let mut csv = String::from("a,b,c\n");
        for (a, b, c, times) in [
            ("x", "u", "0", 30),
            ("x", "u", "1", 10),
            ("x", "v", "0", 10),
            ("x", "v", "1", 30),
            ("y", "u", "0", 40),
            ("y", "v", "0", 40),
        ] {
            csv.push_str(&format!("{a},{b},{c}\n").repeat(times));
        }
        let d = DiscreteData::parse_csv(&csv, "d.csv").unwrap();
        let parents = vec![vec![], vec![], vec![0, 1]];
        let tied = fit_parameters_with(&d, &parents, Estimator::Bdeu(3.0), Rows::Tree, "t");
        let t = &tied.cpts[2];
        // Configurations (x,u), (x,v), (y,u), (y,v): three leaves, the two y rows one.
        assert_eq!(t[4..6], t[6..8]);
        // α = 3 over 3 leaves of 2 states: (N_lk + 1/2) / (N_l + 1).
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(
            close(t[0], 30.5 / 41.0) && close(t[1], 10.5 / 41.0),
            "{t:?}"
        );
        assert!(close(t[2], 10.5 / 41.0), "{t:?}");
        assert!(close(t[4], 80.5 / 81.0) && close(t[5], 0.5 / 81.0), "{t:?}");
        tied.validate().unwrap();
        // The table spreads α over the four configurations instead: (N_jk + 3/8) / (N_j + 3/4).
        let table = fit_parameters(&d, &parents, Estimator::Bdeu(3.0), "t");
        assert!(close(table.cpts[2][0], 30.375 / 40.75));
        assert!(Score::BicTree.family(&d, 2, &[0, 1]) > Score::Bic.family(&d, 2, &[0, 1]));
        // The BDeu tree finds the same leaves, and is tied the same way.
        let bdeu =
            fit_parameters_with(&d, &parents, Estimator::Bdeu(3.0), Rows::BdeuTree(2.0), "t");
        assert_eq!(bdeu.cpts, tied.cpts);
        assert!(
            Score::BdeuTree(2.0).family(&d, 2, &[0, 1]) > Score::Bdeu(2.0).family(&d, 2, &[0, 1])
        );
        // How a model file names the tying: "tree" (BIC) as before, and the BDeu tree's ess.
        let json = serde_json::to_string(&[Rows::Table, Rows::Tree, Rows::BdeuTree(2.0)]).unwrap();
        assert_eq!(json, r#"["table","tree",{"bdeu-tree":2.0}]"#);
        let back: Vec<Rows> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, [Rows::Table, Rows::Tree, Rows::BdeuTree(2.0)]);
    }

    /// EM on data whose soft columns mostly mark missing cells (with one real distribution)
    /// takes the rows that are one state everywhere the hard way: one iteration gives the
    /// network and log-likelihood of sending every row through the junction tree, with and
    /// without row weights.
    #[test]
    fn em_counts_one_state_rows_as_propagating_every_row() {
        let n = 120;
        let mut d = DiscreteData {
            vars: (0..3)
                .map(|v| crate::bn::Variable {
                    name: format!("v{v}"),
                    states: (0..3).map(|k| k.to_string()).collect(),
                })
                .collect(),
            columns: (0..3)
                .map(|v| (0..n).map(|i| ((i * (v + 1) + i / 5) % 3) as u32).collect())
                .collect(),
            weights: None,
            soft: vec![None; 3],
        };
        d.mark_unobserved(0, &(0..n).map(|i| i % 9 != 2).collect::<Vec<_>>());
        d.mark_unobserved(2, &(0..n).map(|i| i % 7 != 3).collect::<Vec<_>>());
        d.soft[2].as_mut().unwrap()[..3].copy_from_slice(&[0.2, 0.5, 0.3]);
        let parents = vec![vec![], vec![0], vec![0, 1]];
        let est = Estimator::Bdeu(1.0);
        for weights in [None, Some((0..n).map(|i| 0.5 + (i % 3) as f64).collect())] {
            d.weights = weights;
            let start = from_counts(&d, &parents, family_counts(&d, &parents), est, None, "n");
            let jt = JunctionTree::try_new(&start).unwrap();
            let mut counts: Vec<Vec<f64>> = start.cpts.iter().map(|t| vec![0.0; t.len()]).collect();
            let mut ll = 0.0;
            for row in 0..n {
                let w = d.weights.as_ref().map_or(1.0, |w| w[row]);
                let evidence: Vec<(usize, Evidence)> = (0..3)
                    .map(|v| match &d.soft[v] {
                        Some(p) => (v, Evidence::Virtual(p[row * 3..row * 3 + 3].to_vec())),
                        None => (v, Evidence::Hard(d.columns[v][row] as usize)),
                    })
                    .collect();
                let b = jt.query(&evidence).unwrap();
                ll += w * b.log_evidence();
                for (v, c) in counts.iter_mut().enumerate() {
                    for (x, p) in c.iter_mut().zip(b.family(&jt, v)) {
                        *x += w * p;
                    }
                }
            }
            let every_row = from_counts(&d, &parents, counts, est, None, "n");
            let ours = fit_parameters_em(&d, &parents, est, Rows::Table, "n", 1, 0.0).unwrap();
            assert!(
                (ours.log_likelihood - ll).abs() < 1e-9 * ll.abs(),
                "{} {ll}",
                ours.log_likelihood
            );
            for (a, b) in (ours.network.cpts.iter().flatten()).zip(every_row.cpts.iter().flatten())
            {
                assert!((a - b).abs() < 1e-12, "{a} {b}");
            }
        }
    }

    #[test]
    fn em_with_hard_data_is_maximum_likelihood_and_soft_data_raises_the_likelihood() {
        let d = DiscreteData::parse_csv("a,b\n0,x\n0,x\n1,y\n1,x\n0,y\n", "d.csv").unwrap();
        let parents = vec![vec![], vec![0]];
        let em = fit_parameters_em(
            &d,
            &parents,
            Estimator::MaximumLikelihood,
            Rows::Table,
            "n",
            20,
            1e-12,
        )
        .unwrap();
        let mle = fit_parameters(&d, &parents, Estimator::MaximumLikelihood, "n");
        for (a, b) in em
            .network
            .cpts
            .iter()
            .flatten()
            .zip(mle.cpts.iter().flatten())
        {
            assert!((a - b).abs() < 1e-12);
        }
        // Soft b: EM's log-likelihood never decreases and ends above its start.
        let s = DiscreteData::parse_csv(
            "a,b\n0,~x=0.9|y=0.1\n0,~x=0.8|y=0.2\n1,~x=0.1|y=0.9\n1,x\n0,~y=0.7|x=0.3\n",
            "s.csv",
        )
        .unwrap();
        let mut lls = Vec::new();
        for iters in 1..6 {
            let f = fit_parameters_em(
                &s,
                &parents,
                Estimator::MaximumLikelihood,
                Rows::Table,
                "n",
                iters,
                0.0,
            )
            .unwrap();
            lls.push(f.log_likelihood);
        }
        for w in lls.windows(2) {
            assert!(w[1] >= w[0] - 1e-12, "{lls:?}");
        }
        assert!(lls[4] > lls[0]);
    }
}
