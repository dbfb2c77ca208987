//! The network's structure search as a run configures it (exact up to [`MAX_VARS`] variables,
//! hill climbing past them), and the held-out checks by which training chooses between
//! configurations: a validation fold of the training rows, scored by its log-likelihood (the
//! score) or by ln p(target | evidence) (the numbers of states for the question, tables or
//! trees).

use super::config::{PipelineConfig, SearchName};
use super::error::TrainError;
use crate::bn::bootstrap::arc_counts;
use crate::bn::estimate::{Estimator, Rows, fit_parameters_with, log_likelihood};
use crate::bn::evidence::Evidence;
use crate::bn::exact::{ExactOptions, MAX_VARS, exact_search_shared};
use crate::bn::inference::Engine;
use crate::bn::score::Score;
use crate::bn::search::{FamilyMemo, SearchOptions, Shared, hill_climb_shared};
use crate::bn::{DiscreteData, Network};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rayon::prelude::*;

/// The best structure for `discrete` with `score` and the configured search (exact up to
/// [`MAX_VARS`] variables unless told otherwise), and its score.
pub fn learn_structure(
    config: &PipelineConfig,
    discrete: &DiscreteData,
    score: Score,
) -> Result<(Vec<Vec<usize>>, f64), TrainError> {
    learn_structure_shared(config, discrete, score, None).map(|(p, s, _)| (p, s))
}

/// [`learn_structure`] reading and returning family scores through `shared`.
pub fn learn_structure_shared(
    config: &PipelineConfig,
    discrete: &DiscreteData,
    score: Score,
    shared: Option<Shared<'_>>,
) -> Result<(Vec<Vec<usize>>, f64, FamilyMemo), TrainError> {
    search(config, discrete, score, shared, Vec::new())
}

/// The configured search with the arcs of `blacklist` forbidden, over the data's distinct rows
/// where they are fewer than half of its rows (the same family counts in fewer passes'
/// worth of rows: [`DiscreteData::distinct_rows`]).
fn search(
    config: &PipelineConfig,
    discrete: &DiscreteData,
    score: Score,
    shared: Option<Shared<'_>>,
    blacklist: Vec<(usize, usize)>,
) -> Result<(Vec<Vec<usize>>, f64, FamilyMemo), TrainError> {
    let distinct = discrete.distinct_rows();
    let discrete = distinct.as_ref().unwrap_or(discrete);
    if exact_search_for(config, discrete.vars.len()) {
        let opts = ExactOptions {
            score,
            max_parents: config.bn.max_parents,
            blacklist,
            whitelist: Vec::new(),
        };
        exact_search_shared(discrete, &opts, shared).map_err(|e| TrainError::Search(e.to_string()))
    } else {
        let mut opts = SearchOptions::new(score);
        opts.max_parents = Some(config.bn.max_parents);
        opts.restarts = 2;
        opts.seed = config.seed;
        opts.blacklist = blacklist;
        let (r, fresh) = hill_climb_shared(discrete, &opts, shared)
            .map_err(|e| TrainError::Search(e.to_string()))?;
        Ok((r.parents, r.score, fresh))
    }
}

/// A pair of streams is kept in the final structure when joined, either way, in at least this
/// fraction of the bootstrap's structures: the median probability model (Barbieri & Berger
/// 2004) with the bootstrap's frequencies for posterior probabilities (Friedman, Goldszmidt &
/// Wyner 1999).
pub const BOOTSTRAP_KEEP: f64 = 0.5;

/// The bootstrap's skeleton a final structure was searched within.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Skeleton {
    /// Pairs of streams joined in at least [`BOOTSTRAP_KEEP`] of the resamples.
    pub kept: usize,
    pub resamples: usize,
}

/// The run's network structure: [`learn_structure`] over all rows, and with `bn.bootstrap` =
/// R > 0 restricted to the skeleton the data support — the structure is learned again on R
/// bootstrap resamples of the rows (row weights, as `bn bootstrap`; seeded by the run), and
/// every pair of streams joined in fewer than [`BOOTSTRAP_KEEP`] of them is forbidden both
/// ways. The kept pairs' directions are the full data's search's.
pub fn final_structure(
    config: &PipelineConfig,
    discrete: &DiscreteData,
    score: Score,
) -> Result<(Vec<Vec<usize>>, Option<Skeleton>), TrainError> {
    let resamples = config.bn.bootstrap;
    if resamples == 0 {
        return learn_structure(config, discrete, score).map(|(p, _)| (p, None));
    }
    let n = discrete.vars.len();
    let arcs = arc_counts(
        discrete,
        resamples,
        |r| config.seed ^ (r as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        |resampled, _| learn_structure(config, resampled, score).map(|(parents, _)| parents),
    )?;
    let mut blacklist = Vec::new();
    let mut kept = 0;
    for a in 0..n {
        for b in (a + 1)..n {
            // A DAG joins a pair one way at most: the resamples that join it.
            let times = arcs[a * n + b] + arcs[b * n + a];
            if (times as f64) < BOOTSTRAP_KEEP * resamples as f64 {
                blacklist.extend([(a, b), (b, a)]);
            } else {
                kept += 1;
            }
        }
    }
    let (parents, _, _) = search(config, discrete, score, None, blacklist)?;
    Ok((parents, Some(Skeleton { kept, resamples })))
}

/// Equivalent sample sizes BDeu is tried with.
pub const ESS_GRID: [f64; 8] = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0];

/// The scores `score = "auto"` chooses from: BIC, BDeu at each ess of [`ESS_GRID`], and BIC
/// with tree CPTs.
pub fn score_candidates() -> Vec<Score> {
    std::iter::once(Score::Bic)
        .chain(ESS_GRID.iter().map(|&e| Score::Bdeu(e)))
        .chain([Score::BicTree])
        .collect()
}

/// A validation fold of the training rows — every fifth row in an order drawn from the run's
/// seed — and the other rows it is predicted from: the held-out checks by which the run
/// chooses its score, the numbers of states for the question and the pipeline.
pub(crate) struct HeldOut<'a> {
    data: &'a DiscreteData,
    /// `data` with the validation rows weighted 0.
    others: DiscreteData,
    validation: Vec<usize>,
}

impl<'a> HeldOut<'a> {
    pub(crate) fn new(config: &PipelineConfig, data: &'a DiscreteData) -> Self {
        Self::fold(config, data, 0)
    }

    /// The `fold`-th fifth of the order (fold 0 is [`HeldOut::new`]'s).
    fn fold(config: &PipelineConfig, data: &'a DiscreteData, fold: usize) -> Self {
        let n = data.n_rows();
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut StdRng::seed_from_u64(config.seed ^ 0x4845_4c44));
        let validation: Vec<usize> = order.iter().copied().skip(fold).step_by(5).collect();
        let mut weight = data.weights.clone().unwrap_or_else(|| vec![1.0; n]);
        validation.iter().for_each(|&r| weight[r] = 0.0);
        let others = DiscreteData {
            weights: Some(weight),
            ..data.clone()
        };
        HeldOut {
            data,
            others,
            validation,
        }
    }

    /// The network `score` learns from the other rows, its CPTs estimated as the model's.
    pub(crate) fn network(
        &self,
        config: &PipelineConfig,
        score: Score,
    ) -> Result<Network, TrainError> {
        let (parents, _) = learn_structure(config, &self.others, score)?;
        let est = Estimator::Bdeu(config.bn.parameter_ess);
        Ok(fit_parameters_with(
            &self.others,
            &parents,
            est,
            Rows::of(score),
            "fold",
        ))
    }

    /// The validation rows' log-likelihood under `net`, over the rows that observe every
    /// stream (hard columns; a missing cell has none).
    pub(crate) fn log_likelihood(&self, net: &Network) -> f64 {
        let complete = self.data.complete_rows(self.validation.iter().copied());
        log_likelihood(net, self.data, &complete)
    }

    /// Σ ln p(target | evidence) over the validation rows under `net` (hard states).
    pub(crate) fn conditional(
        &self,
        net: &Network,
        target: usize,
        evidence: &[usize],
    ) -> Result<f64, TrainError> {
        Ok(self.conditional_rows(net, target, evidence)?.iter().sum())
    }

    /// ln p(target | evidence) of each validation row whose target is observed, in order.
    fn conditional_rows(
        &self,
        net: &Network,
        target: usize,
        evidence: &[usize],
    ) -> Result<Vec<f64>, TrainError> {
        self.conditional_given(net, target, &|r| self.data.hard_evidence(r, evidence))
    }

    /// ln p(target | evidence_of(row)) of each validation row whose target is observed, in
    /// order: the question asked with any evidence a row has (hard states, or each state's
    /// likelihood as virtual evidence).
    pub(crate) fn conditional_given(
        &self,
        net: &Network,
        target: usize,
        evidence_of: &(dyn Fn(usize) -> Vec<(usize, Evidence)> + Sync),
    ) -> Result<Vec<f64>, TrainError> {
        let (data, engine) = (self.data, Engine::new(net));
        let lls: Vec<f64> = data
            .observed_rows(target, self.validation.iter().copied())
            .par_iter()
            .map(|&r| {
                let p = engine
                    .posterior(&evidence_of(r), target)
                    .map_err(|e| TrainError::Search(e.to_string()))?;
                Ok(p[data.columns[target][r] as usize].ln())
            })
            .collect::<Result<_, TrainError>>()?;
        Ok(lls)
    }
}

/// ln p(target | evidence) of each validation row under the network `score` learns from the
/// other rows (`HeldOut`), their sum the held-out conditional log-likelihood: over the first
/// `states.refine_folds` of the five folds, each row of a fold predicted by the network
/// learned without that fold (all five: five-fold cross-validation, every training row once),
/// the folds' rows one after another (the same rows, in the same order, for every version of
/// the data's columns).
pub fn held_out_conditional(
    config: &PipelineConfig,
    data: &DiscreteData,
    score: Score,
    target: usize,
    evidence: &[usize],
) -> Result<Vec<f64>, TrainError> {
    let folds: Vec<Vec<f64>> = (0..config.states.refine_folds.clamp(1, 5))
        .into_par_iter()
        .map(|f| {
            let held = HeldOut::fold(config, data, f);
            held.conditional_rows(&held.network(config, score)?, target, evidence)
        })
        .collect::<Result<_, _>>()?;
    Ok(folds.concat())
}

/// Index of the largest value (the first of ties).
pub fn argmax(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |b, i| if v[i] > v[b] { i } else { b })
}

/// Whether the configured search is exact for `n` variables.
pub(crate) fn exact_search_for(config: &PipelineConfig, n: usize) -> bool {
    match config.bn.search {
        SearchName::Auto => n <= MAX_VARS,
        SearchName::Exact => true,
        SearchName::HillClimb => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bn::Variable;

    /// A chain a → b → c of strong dependences beside an independent d: the bootstrap keeps
    /// the chain's two pairs and nothing else, and the final structure is the chain's
    /// skeleton; without resamples it is the plain search's.
    #[test]
    fn the_final_structure_keeps_the_pairs_the_resamples_agree_on() {
        let n = 600;
        let mut x: u64 = 12345;
        let mut next = |m: u64| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 33) % m) as u32
        };
        let a: Vec<u32> = (0..n).map(|_| next(3)).collect();
        let noisy = |src: &[u32], next: &mut dyn FnMut(u64) -> u32| -> Vec<u32> {
            src.iter()
                .map(|&v| if next(10) == 0 { next(3) } else { v })
                .collect()
        };
        let b = noisy(&a, &mut next);
        let c = noisy(&b, &mut next);
        let d: Vec<u32> = (0..n).map(|_| next(3)).collect();
        let var = |name: &str| Variable {
            name: name.into(),
            states: (0..3).map(|k| k.to_string()).collect(),
        };
        let data = DiscreteData {
            vars: vec![var("a"), var("b"), var("c"), var("d")],
            columns: vec![a, b, c, d],
            weights: None,
            soft: vec![None; 4],
        };
        let mut config = PipelineConfig::default();
        config.bn.bootstrap = 0;
        let (plain, none) = final_structure(&config, &data, Score::Bic).unwrap();
        assert_eq!(none, None);
        assert_eq!(
            plain,
            learn_structure(&config, &data, Score::Bic).unwrap().0
        );
        config.bn.bootstrap = 12;
        let (parents, kept) = final_structure(&config, &data, Score::Bic).unwrap();
        assert_eq!(
            kept,
            Some(Skeleton {
                kept: 2,
                resamples: 12
            })
        );
        let mut skeleton: Vec<(usize, usize)> = parents
            .iter()
            .enumerate()
            .flat_map(|(v, ps)| ps.iter().map(move |&u| (u.min(v), u.max(v))))
            .collect();
        skeleton.sort_unstable();
        assert_eq!(skeleton, [(0, 1), (1, 2)]);
    }

    /// The validation fold of `data` and the other rows, as [`HeldOut`] draws them; the
    /// fold's rows are the ones it weights 0.
    fn fold_rows(config: &PipelineConfig, data: &DiscreteData) -> (Vec<usize>, Vec<usize>) {
        let HeldOut {
            others, validation, ..
        } = HeldOut::new(config, data);
        let weights = others.weights.expect("the fold's weights");
        let rest = (0..data.n_rows()).filter(|&i| weights[i] > 0.0).collect();
        assert!(validation.iter().all(|&i| weights[i] == 0.0));
        (validation, rest)
    }

    /// With no parents allowed every candidate learns the empty graph, so the held-out
    /// log-likelihood has a closed form: each validation row (every fifth in the seeded order)
    /// scored by its variables' BDeu posterior means (n_k + α/r) / (n + α) over the other rows.
    #[test]
    fn the_validation_fold_is_scored_under_the_other_rows_estimates() {
        let n = 23;
        let columns: Vec<Vec<u32>> = vec![
            (0..n).map(|i| (i * 7 % 3) as u32).collect(),
            (0..n).map(|i| u32::from(i % 5 == 0)).collect(),
        ];
        let var = |name: &str, r: usize| Variable {
            name: name.into(),
            states: (0..r).map(|k| k.to_string()).collect(),
        };
        let data = DiscreteData {
            vars: vec![var("a", 3), var("b", 2)],
            columns: columns.clone(),
            weights: None,
            soft: vec![None, None],
        };
        let mut config = PipelineConfig::default();
        config.bn.max_parents = 0;
        config.bn.parameter_ess = 2.0;
        let held = HeldOut::new(&config, &data);
        let got: Vec<f64> = [Score::Bic, Score::Bdeu(1.0)]
            .iter()
            .map(|&score| held.log_likelihood(&held.network(&config, score).unwrap()))
            .collect();
        let (held, rest) = fold_rows(&config, &data);
        let want: f64 = held
            .iter()
            .map(|&row| {
                columns
                    .iter()
                    .zip([3.0, 2.0])
                    .map(|(col, r)| {
                        let n_k = rest.iter().filter(|&&i| col[i] == col[row]).count() as f64;
                        ((n_k + 2.0 / r) / (rest.len() as f64 + 2.0)).ln()
                    })
                    .sum::<f64>()
            })
            .sum();
        assert_eq!(held.len(), 5);
        for g in got {
            assert!((g - want).abs() < 1e-12 * want.abs(), "{g} {want}");
        }
        // The target's conditional log-likelihood: with no edges p(a | b) is p(a), so only the
        // target's column counts.
        let target_only: f64 = held
            .iter()
            .map(|&row| {
                let n_k = rest
                    .iter()
                    .filter(|&&i| columns[0][i] == columns[0][row])
                    .count();
                ((n_k as f64 + 2.0 / 3.0) / (rest.len() as f64 + 2.0)).ln()
            })
            .sum();
        let conditional = held_out_conditional(&config, &data, Score::Bic, 0, &[1])
            .unwrap()
            .iter()
            .sum::<f64>();
        assert!((conditional - target_only).abs() < 1e-12 * target_only.abs());
    }

    /// Where the target depends on its evidence, the fold's conditional log-likelihood under
    /// the learned edge is that of the other rows' conditional frequencies, and beats the
    /// marginal's.
    #[test]
    fn the_conditional_is_scored_through_the_learned_network() {
        let n = 200;
        // b is a fair coin; a copies b except on every seventh row.
        let b: Vec<u32> = (0..n).map(|i| ((i * 37 + 11) % 100 < 50) as u32).collect();
        let a: Vec<u32> = (0..n)
            .map(|i| if i % 7 == 0 { 1 - b[i] } else { b[i] })
            .collect();
        let var = |name: &str| Variable {
            name: name.into(),
            states: vec!["0".into(), "1".into()],
        };
        let data = DiscreteData {
            vars: vec![var("a"), var("b")],
            columns: vec![a.clone(), b.clone()],
            weights: None,
            soft: vec![None, None],
        };
        let config = PipelineConfig::default();
        let got = held_out_conditional(&config, &data, Score::Bic, 0, &[1])
            .unwrap()
            .iter()
            .sum::<f64>();
        let (held, rest) = fold_rows(&config, &data);
        // BDeu posterior mean with ess 1 over q = 2 rows of r = 2: (n_jk + 1/4) / (n_j + 1/2)
        // (the edge's direction does not matter: p(a | b) comes out of the joint either way).
        let want: f64 = held
            .iter()
            .map(|&row| {
                let same_b: Vec<usize> = rest.iter().copied().filter(|&i| b[i] == b[row]).collect();
                let n_jk = same_b.iter().filter(|&&i| a[i] == a[row]).count() as f64;
                ((n_jk + 0.25) / (same_b.len() as f64 + 0.5)).ln()
            })
            .sum();
        let marginal = held_out_conditional(
            &PipelineConfig {
                bn: super::super::config::BnOptions {
                    max_parents: 0,
                    ..Default::default()
                },
                ..Default::default()
            },
            &data,
            Score::Bic,
            0,
            &[1],
        )
        .unwrap()
        .iter()
        .sum::<f64>();
        assert!((got - want).abs() < 1e-9 * want.abs(), "{got} {want}");
        assert!(got > marginal + 5.0, "{got} {marginal}");

        // Five folds: they partition the rows, and the cross-validated sum is the sum of each
        // fold's conditional under the network learned without it.
        let mut five = config.clone();
        five.states.refine_folds = 5;
        let mut seen = vec![0; n];
        let mut by_fold = 0.0;
        for f in 0..5 {
            let held = HeldOut::fold(&config, &data, f);
            held.validation.iter().for_each(|&r| seen[r] += 1);
            let w = held.others.weights.as_ref().unwrap();
            assert!(held.validation.iter().all(|&r| w[r] == 0.0));
            assert_eq!(
                w.iter().filter(|&&x| x == 0.0).count(),
                held.validation.len()
            );
            by_fold += held
                .conditional(&held.network(&config, Score::Bic).unwrap(), 0, &[1])
                .unwrap();
        }
        assert!(seen.iter().all(|&c| c == 1));
        let cv = held_out_conditional(&five, &data, Score::Bic, 0, &[1])
            .unwrap()
            .iter()
            .sum::<f64>();
        assert!((cv - by_fold).abs() < 1e-9 * cv.abs(), "{cv} {by_fold}");
        assert_eq!(
            HeldOut::fold(&config, &data, 0).validation,
            HeldOut::new(&config, &data).validation
        );
    }
}
