//! Parameter learning for a fixed DAG: maximum likelihood, or the posterior mean under a BDeu
//! (Dirichlet) prior.

use super::data::DiscreteData;
use super::network::Network;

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
    let cpts = parents
        .iter()
        .enumerate()
        .map(|(v, ps)| {
            let counts = data.family_counts(v, ps);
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
}
