//! Parameter learning for a fixed DAG: maximum likelihood, or the posterior mean under a BDeu
//! (Dirichlet) prior; with soft evidence, by EM over expected counts.

use super::data::DiscreteData;
use super::network::Network;
use crate::bn::jtree::{Evidence, InferenceError, JunctionTree};

/// How CPTs are estimated from counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Estimator {
    /// θ_jk = N_jk / N_j; a parent configuration never seen gets a uniform row (as pgmpy).
    MaximumLikelihood,
    /// θ_jk = (N_jk + α/(qr)) / (N_j + α/q), the BDeu posterior mean with equivalent sample
    /// size α (pgmpy's `BayesianEstimator` with `prior_type="BDeu"`).
    Bdeu(f64),
}

/// Fits the CPTs of the DAG `parents` (over the data's variables) to `data`.
pub fn fit_parameters(
    data: &DiscreteData,
    parents: &[Vec<usize>],
    est: Estimator,
    name: &str,
) -> Network {
    let counts: Vec<Vec<f64>> = parents
        .iter()
        .enumerate()
        .map(|(v, ps)| data.family_counts(v, ps))
        .collect();
    from_counts(data, parents, counts, est, name)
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

/// CPTs from (expected) counts, one q×r table per variable.
fn from_counts(
    data: &DiscreteData,
    parents: &[Vec<usize>],
    counts: Vec<Vec<f64>>,
    est: Estimator,
    name: &str,
) -> Network {
    let cpts = counts
        .into_iter()
        .enumerate()
        .map(|(v, counts)| {
            let r = data.vars[v].card();
            let q = counts.len() / r;
            let mut t = counts;
            for row in t.chunks_mut(r) {
                let nj: f64 = row.iter().sum();
                match est {
                    Estimator::MaximumLikelihood if nj > 0.0 => {
                        row.iter_mut().for_each(|x| *x /= nj)
                    }
                    Estimator::MaximumLikelihood => {
                        row.iter_mut().for_each(|x| *x = 1.0 / r as f64)
                    }
                    Estimator::Bdeu(ess) => {
                        let (a, b) = (ess / (q * r) as f64, ess / q as f64);
                        row.iter_mut().for_each(|x| *x = (*x + a) / (nj + b));
                    }
                }
            }
            t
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
/// virtual (likelihood) evidence on its variable — a GP-LVM soft assignment r_nk ∝ ψ1[n,k] is a
/// likelihood of the observation under each state — and hard cells are hard evidence.
///
/// Start: the CPTs of [`fit_parameters`] (expected counts with the soft members independent).
/// E-step: per row, one junction-tree propagation gives every family's posterior joint; their
/// weighted sums are the expected counts. M-step: `est` on the expected counts (MLE, or BDeu
/// pseudo-counts: then EM climbs the posterior, not the likelihood). Stops when the
/// log-likelihood improves by less than `tol` relative, or after `max_iters`. Each step is exact;
/// EM converges to a local optimum.
pub fn fit_parameters_em(
    data: &DiscreteData,
    parents: &[Vec<usize>],
    est: Estimator,
    name: &str,
    max_iters: usize,
    tol: f64,
) -> Result<EmFit, InferenceError> {
    let mut net = fit_parameters(data, parents, est, name);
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
    let mut previous = f64::NEG_INFINITY;
    let (mut iterations, mut converged, mut log_likelihood) = (0, false, f64::NEG_INFINITY);
    while iterations < max_iters {
        let jt = JunctionTree::try_new(&net)?;
        let mut counts: Vec<Vec<f64>> = net.cpts.iter().map(|t| vec![0.0; t.len()]).collect();
        let mut ll = 0.0;
        for row in 0..rows {
            let w = data.weights.as_ref().map_or(1.0, |w| w[row]);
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
        net = from_counts(data, parents, counts, est, name);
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

    #[test]
    fn em_with_hard_data_is_maximum_likelihood_and_soft_data_raises_the_likelihood() {
        let d = DiscreteData::parse_csv("a,b\n0,x\n0,x\n1,y\n1,x\n0,y\n", "d.csv").unwrap();
        let parents = vec![vec![], vec![0]];
        let em =
            fit_parameters_em(&d, &parents, Estimator::MaximumLikelihood, "n", 20, 1e-12).unwrap();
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
            let f = fit_parameters_em(&s, &parents, Estimator::MaximumLikelihood, "n", iters, 0.0)
                .unwrap();
            lls.push(f.log_likelihood);
        }
        for w in lls.windows(2) {
            assert!(w[1] >= w[0] - 1e-12, "{lls:?}");
        }
        assert!(lls[4] > lls[0]);
    }
}
