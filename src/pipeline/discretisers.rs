//! The model's discretisation beside four others, each put through the same search: the
//! paper's (one state per inducing point, by ψ1, from the same GP-LVMs), two naive ones —
//! equal-frequency bins and k-means on the standardised stream ([`crate::naive`]) — and
//! k-means on the GP-LVMs' latent means, which tells what the latent space keeps from what
//! the states' rule makes of it. This is the
//! measurement behind the paper's claim that its discretisation serves structure learning
//! better than a generic one.
//!
//! Every discretiser's numbers of states are chosen by the model's own machinery: the naive
//! ones by the criterion J of [`super::state_count`] over `states.candidates` (or `states.count`
//! when K is not automatic) and, when the run has a question, the evidence streams' K by the
//! held-out ln p(target | evidence) ([`super::state_count::refine`]), both under the score the
//! model's own K was chosen with (its pipeline's, [`super::model::Pipeline::states_score`]);
//! the paper's rule has M states.
//! A naive level's emission term in J is its own density model: Σ_n ln p(y_n | s_n) under a
//! diagonal Gaussian per state over the standardised columns ([`StateGaussians`]), less
//! ½ ln N per free parameter — with the network's share of each state, the classification
//! likelihood of a Gaussian mixture, as BIC counts it. The structure and the CPTs are then
//! learned with the score the model's network was learned with and estimated as its CPTs are.
//!
//! Each is judged on the test rows (their states by each discretiser's own mapping: the
//! naive bins' cuts and centres, the GP-LVM's q(x*)): edges; SHD between CPDAGs and skeleton
//! precision, recall and F1 against a declared structure; the target's accuracy and mean
//! ln p(target | evidence) when there is a question; and one criterion comparable across
//! discretisers in the continuous space, the test rows' mean
//!
//!   ln p_net(s) + Σ_continuous streams ln N(y | μ_s, diag σ²_s)
//!
//! with each discretiser's states s, its network, and per-state Gaussians fitted on the
//! training rows over the same standardised columns for every discretiser — the held-out
//! density of a row under "network times each state's emission".

use super::config::PipelineConfig;
use super::discrete::{rows_of, soft_evidence};
use super::evaluate::classification::{Confusion, mcnemar_exact};
use super::evaluate::rows::{StreamStates, posteriors};
use super::model::{PipelineModel, QueryError};
use super::recovery::skeleton_precision_recall;
use super::selection::{argmax, final_structure, held_out_conditional, learn_structure_shared};
use super::state_count::{Level, StreamLevels, choose, merged_state_names, refine, with_levels};
use crate::bn::cpdag::shd;
use crate::bn::estimate::{
    Estimator, Rows, fit_parameters_em, fit_parameters_with, log_likelihood,
};
use crate::bn::inference::Engine;
use crate::bn::score::Score;
use crate::bn::search::Shared;
use crate::bn::{DiscreteData, Network, Variable};
use crate::dataset::Dataset;
use crate::naive::{NaiveBins, NaiveRule, StateGaussians};
use faer::Mat;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One discretiser's states, network and scores on the test rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscretiserResult {
    pub name: String,
    /// Each continuous stream's number of states.
    pub states: Vec<(String, usize)>,
    pub edges: usize,
    /// Against the data's declared structure, when it has one.
    pub shd: Option<usize>,
    pub skeleton_precision: Option<f64>,
    pub skeleton_recall: Option<f64>,
    pub skeleton_f1: Option<f64>,
    /// The question's target on the test rows (hard evidence), when there is one.
    pub accuracy: Option<f64>,
    pub target_log_likelihood: Option<f64>,
    /// The exact McNemar p-value of this discretiser's test-row classifications against the
    /// model's ([`mcnemar_exact`]): whether the two accuracies differ by more than one test
    /// set allows. None for the model's own row and without a question.
    #[serde(default)]
    pub mcnemar_p: Option<f64>,
    /// Mean over the test rows of ln p_net(s) + Σ ln N(y | s) (module doc).
    pub test_density: f64,
}

impl DiscretiserResult {
    /// The columns of [`DiscretiserResult::cells`], as the report and the explorer head them.
    pub const COLUMNS: [&'static str; 9] = [
        "discretiser",
        "states K",
        "edges",
        "SHD",
        "skeleton precision / recall / F1",
        "accuracy",
        "McNemar p",
        "mean ln p(target | evidence)",
        "density",
    ];

    /// The row as text, "—" where a measure does not apply: K per stream ("fou 16, fac 12")
    /// or, with `per_stream` false, its range over the streams ("12–16").
    pub fn cells(&self, per_stream: bool) -> [String; 9] {
        let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("—".into(), f);
        let ks = if per_stream {
            let ks: Vec<String> = (self.states.iter())
                .map(|(n, k)| format!("{n} {k}"))
                .collect();
            ks.join(", ")
        } else {
            let lo = self.states.iter().map(|s| s.1).min().unwrap_or(0);
            let hi = self.states.iter().map(|s| s.1).max().unwrap_or(0);
            if lo == hi {
                lo.to_string()
            } else {
                format!("{lo}–{hi}")
            }
        };
        let skeleton = match (
            self.skeleton_precision,
            self.skeleton_recall,
            self.skeleton_f1,
        ) {
            (Some(p), Some(q), Some(f)) => format!("{p:.2} / {q:.2} / {f:.2}"),
            _ => "—".into(),
        };
        [
            self.name.clone(),
            ks,
            self.edges.to_string(),
            self.shd.map_or("—".into(), |d| d.to_string()),
            skeleton,
            opt(self.accuracy, &|a| format!("{:.1} %", 100.0 * a)),
            opt(self.mcnemar_p, &|p| {
                if p < 1e-3 {
                    "< 0.001".into()
                } else {
                    format!("{p:.3}")
                }
            }),
            opt(self.target_log_likelihood, &|l| format!("{l:.3}")),
            format!("{:.3}", self.test_density),
        ]
    }
}

/// A discretiser's result with the test rows whose target its network classified right
/// (those that observe the target, in order), for the paired test against the model's.
struct Judged {
    result: DiscretiserResult,
    correct: Option<Vec<bool>>,
}

/// What the comparison needs of the evaluation: the model's training states, the test rows'
/// states by the model (with their q(x*)), and the declared structure's parents.
pub(super) struct Inputs<'a> {
    pub train: &'a DiscreteData,
    pub test: &'a [StreamStates],
    pub truth: Option<&'a [Vec<usize>]>,
}

/// The five discretisers side by side (the model's first); empty without test rows.
/// `go_on` is asked before each rule's search; `false` stops with [`QueryError::Cancelled`].
pub(super) fn compare(
    model: &PipelineModel,
    data: &Dataset,
    inputs: &Inputs<'_>,
    go_on: &dyn Fn() -> bool,
) -> Result<Vec<DiscretiserResult>, QueryError> {
    let check = || {
        if go_on() {
            Ok(())
        } else {
            Err(QueryError::Cancelled)
        }
    };
    if inputs.test.is_empty() || inputs.test[0].hard.is_empty() {
        return Ok(Vec::new());
    }
    let score = Score::from_display(&model.score).unwrap_or(Score::Bic);
    // The naive rules' K as the model's own: J and the refinement under its pipeline's score.
    let j = model.pipeline.states_score(&model.config);
    let train_rows = data.train_rows();
    let test_rows = &data.manifest.split.test;
    let continuous: Vec<usize> = (0..model.streams.len())
        .filter(|&s| model.is_continuous(s))
        .collect();
    let raw_train: Vec<Mat<f64>> = continuous
        .iter()
        .map(|&s| rows_of(data, s, &train_rows))
        .collect();
    let raw_test: Vec<Mat<f64>> = continuous
        .iter()
        .map(|&s| rows_of(data, s, test_rows))
        .collect();
    let judge = Judge {
        model,
        inputs,
        continuous: &continuous,
        raw_train: &raw_train,
        raw_test: &raw_test,
    };
    let model_test = states_data(
        inputs.train,
        inputs.test.iter().map(|st| hard_u32(&st.hard)),
    );
    let mut out = vec![judge.result_with(
        "the model's (GP-LVM states)",
        inputs.train,
        &model_test,
        &model.network,
        model.soft_question(),
    )?];

    // The paper's rule: one state per inducing point by ψ1, training rows from their q(x),
    // test rows from the same q(x*) as the model's states.
    let mut psi_train = inputs.train.clone();
    let mut psi_test = model_test.clone();
    for &s in &continuous {
        let m = model.continuous(s)?;
        let var = Variable {
            name: psi_train.vars[s].name.clone(),
            states: merged_state_names(m.gplvm.params.m()),
        };
        let column = hard_u32(&m.gplvm.assign_training().hard);
        set_column(&mut psi_train, s, var.clone(), column);
        let (mean, q_var) = inputs.test[s]
            .latent
            .as_ref()
            .expect("a continuous stream's q(x*)");
        let a = m.gplvm.assign_latent(mean.as_ref(), q_var.as_ref());
        psi_test.vars[s] = var;
        psi_test.columns[s] = hard_u32(&a.hard);
    }
    check()?;
    let net = judge.network(&psi_train, score)?;
    out.push(judge.result(
        "the paper's (ψ1, one state per inducing point)",
        &psi_train,
        &psi_test,
        &net,
    )?);

    for rule in [NaiveRule::Quantile, NaiveRule::Kmeans] {
        check()?;
        let (train, test) = judge.naive(rule, j, &raw_train, &raw_test)?;
        let net = judge.network(&train, score)?;
        out.push(judge.result(rule.name(), &train, &test, &net)?);
    }
    // k-means on the GP-LVMs' latent means (training rows' q(x), test rows' q(x*)): what the
    // latent space keeps of a stream, cut without the mixture — it tells a loss in the latent
    // space from a loss in the states' rule.
    let latent_train: Vec<Mat<f64>> = continuous
        .iter()
        .map(|&s| Ok(model.continuous(s)?.gplvm.params.x_mean.clone()))
        .collect::<Result<_, QueryError>>()?;
    let latent_test: Vec<Mat<f64>> = continuous
        .iter()
        .map(|&s| inputs.test[s].latent.as_ref().expect("q(x*)").0.clone())
        .collect();
    check()?;
    let (train, test) = judge.naive(NaiveRule::Kmeans, j, &latent_train, &latent_test)?;
    let net = judge.network(&train, score)?;
    out.push(judge.result("k-means on the latent means", &train, &test, &net)?);
    let model_correct = out[0].correct.clone();
    Ok(out
        .into_iter()
        .enumerate()
        .map(|(i, j)| DiscretiserResult {
            mcnemar_p: match (i, &model_correct, &j.correct) {
                (1.., Some(a), Some(b)) => Some(mcnemar_exact(a, b)),
                _ => None,
            },
            ..j.result
        })
        .collect())
}

struct Judge<'a> {
    model: &'a PipelineModel,
    inputs: &'a Inputs<'a>,
    /// The continuous streams, and their raw training and test rows (aligned).
    continuous: &'a [usize],
    raw_train: &'a [Mat<f64>],
    raw_test: &'a [Mat<f64>],
}

impl Judge<'_> {
    fn config(&self) -> &PipelineConfig {
        &self.model.config
    }

    /// The network `score` learns over `train` as the model's was (its final structure), its
    /// CPTs estimated as the model's: by EM where a stream is unobserved on some rows.
    fn network(&self, train: &DiscreteData, score: Score) -> Result<Network, QueryError> {
        let (parents, _) = final_structure(self.config(), train, score)
            .map_err(|e| QueryError::Search(e.to_string()))?;
        let est = Estimator::Bdeu(self.config().bn.parameter_ess);
        let rows = Rows::of(score);
        if train.soft.iter().any(Option::is_some) {
            return fit_parameters_em(train, &parents, est, rows, "discretiser", 50, 1e-6)
                .map(|fit| fit.network)
                .map_err(|e| QueryError::Search(e.to_string()));
        }
        Ok(fit_parameters_with(
            train,
            &parents,
            est,
            rows,
            "discretiser",
        ))
    }

    /// A naive discretiser's training and test states of the continuous streams' rows
    /// `train_rows` and `test_rows` (aligned with `continuous`), each stream's K chosen as the
    /// model's: J and the question's refinement under the score `j`.
    fn naive(
        &self,
        rule: NaiveRule,
        j: Score,
        train_rows: &[Mat<f64>],
        test_rows: &[Mat<f64>],
    ) -> Result<(DiscreteData, DiscreteData), QueryError> {
        let config = self.config();
        let fail = |e: super::error::TrainError| QueryError::Search(e.to_string());
        let automatic = config.states.automatic;
        // Per stream, the candidate bins (by increasing K, distinct).
        let bins: Vec<Vec<NaiveBins>> = self
            .continuous
            .par_iter()
            .zip(train_rows)
            .map(|(&s, y)| {
                let name = &self.model.streams[s].name;
                // The stream's M bounds every rule's K, as it bounds the model's.
                let m = self.model.models[s]
                    .as_ref()
                    .expect("a continuous stream's model")
                    .gplvm
                    .params
                    .m();
                let columns = self.model.streams[s].columns.len();
                // A fixed K, else the candidates, else (none at most M, or not automatic)
                // `states.count`.
                let ks: Vec<usize> = match config.k_fixed(name, columns, m) {
                    Some(k) => vec![k],
                    None => Some(config.states.candidates_within(m))
                        .filter(|ks| automatic && !ks.is_empty())
                        .unwrap_or_else(|| vec![config.states.count.min(m)]),
                };
                NaiveBins::candidates(rule, y.as_ref(), &ks, config.seed.wrapping_add(s as u64))
            })
            .collect();
        let streams: Vec<StreamLevels> = self
            .continuous
            .iter()
            .zip(train_rows)
            .zip(&bins)
            .map(|((&s, y), bins)| {
                let levels: Vec<Level> = bins.iter().map(|b| Level::naive(b, y.as_ref())).collect();
                // Where the model's choice starts: `states.count`, or the nearest K the rule has.
                StreamLevels::starting_near(s, levels, config.states.count)
            })
            .collect();
        let search = |d: &DiscreteData, shared: Shared<'_>| {
            learn_structure_shared(config, d, j, Some(shared)).map(|(_, sc, fresh)| (sc, fresh))
        };
        let never = || false;
        let mut at: Vec<usize> = if automatic {
            choose(
                self.inputs.train,
                &streams,
                config.states.sweeps,
                &search,
                &never,
            )
            .map_err(fail)?
            .into_iter()
            .map(|(i, _)| i)
            .collect()
        } else {
            vec![0; streams.len()]
        };
        if let Some((target, evidence)) = config
            .evaluate
            .question(&self.model.streams)
            .filter(|_| automatic && config.states.refine)
        {
            let which: Vec<bool> = streams
                .iter()
                .map(|st| evidence.contains(&st.var))
                .collect();
            let criterion =
                |d: &DiscreteData| held_out_conditional(config, d, j, target, &evidence);
            refine(
                self.inputs.train,
                &streams,
                &mut at,
                &which,
                &criterion,
                config.states.coarser_se,
                &never,
            )
            .map_err(fail)?;
        }
        let train = with_levels(self.inputs.train, &streams, &at);
        let mut test = states_data(&train, self.inputs.test.iter().map(|st| hard_u32(&st.hard)));
        for (i, &s) in self.continuous.iter().enumerate() {
            test.columns[s] = bins[i]
                .iter()
                .find(|b| b.k() == streams[i].levels[at[i]].k)
                .expect("the chosen level's bins")
                .assign(test_rows[i].as_ref());
        }
        Ok((train, test))
    }

    /// A discretiser's scores from its training and test states and its network. A stream
    /// missing on a test row gives no evidence there; the target is judged where it is
    /// observed, and the density over the rows that observe every stream.
    fn result(
        &self,
        name: &str,
        train: &DiscreteData,
        test: &DiscreteData,
        net: &Network,
    ) -> Result<Judged, QueryError> {
        self.result_with(name, train, test, net, false)
    }

    /// [`Self::result`], the question asked with each continuous evidence stream's states'
    /// likelihoods at the test row (soft evidence, the model's own states only) when `soft`.
    fn result_with(
        &self,
        name: &str,
        train: &DiscreteData,
        test: &DiscreteData,
        net: &Network,
        soft: bool,
    ) -> Result<Judged, QueryError> {
        let model = self.model;
        let mut test = test.clone();
        for st in self.inputs.test {
            test.mark_unobserved(st.stream, &st.observed);
        }
        let test = &test;
        let (shd, precision, recall) = match self.inputs.truth {
            Some(t) => {
                let (p, r) = skeleton_precision_recall(&net.parents, t);
                (Some(shd(&net.parents, t)), Some(p), Some(r))
            }
            None => (None, None, None),
        };
        let (accuracy, target_log_likelihood, correct) =
            match model.config.evaluate.question(&model.streams) {
                Some((target, evidence)) => {
                    let judged = test.observed_rows(target, 0..test.n_rows());
                    let likelihood = |v: usize| {
                        (self.inputs.test.iter())
                            .find(|st| st.stream == v)
                            .and_then(|st| st.likelihoods.as_ref())
                            .filter(|_| soft)
                    };
                    let e: Vec<_> = (judged.iter())
                        .map(|&r| soft_evidence(test, r, &evidence, likelihood))
                        .collect();
                    let p = posteriors(&Engine::new(net), &e, target)?;
                    let truth: Vec<usize> = (judged.iter())
                        .map(|&r| test.columns[target][r] as usize)
                        .collect();
                    let c = Confusion::of_posteriors(&truth, &p, net.vars[target].card());
                    let correct = truth.iter().zip(&p).map(|(&t, p)| argmax(p) == t).collect();
                    (Some(c.accuracy), c.mean_log_likelihood, Some(correct))
                }
                None => (None, None, None),
            };
        let rows = test.complete_rows(0..test.n_rows());
        let mut density = log_likelihood(net, test, &rows);
        for (i, &s) in self.continuous.iter().enumerate() {
            let k = train.vars[s].card();
            let g = StateGaussians::fit(self.raw_train[i].as_ref(), &train.columns[s], k);
            let lp = g.log_density(self.raw_test[i].as_ref(), &test.columns[s]);
            density += rows.iter().map(|&r| lp[r]).sum::<f64>();
        }
        let result = DiscretiserResult {
            name: name.into(),
            states: self
                .continuous
                .iter()
                .map(|&s| (model.streams[s].name.clone(), train.vars[s].card()))
                .collect(),
            edges: net.parents.iter().map(Vec::len).sum(),
            shd,
            skeleton_precision: precision,
            skeleton_recall: recall,
            skeleton_f1: precision.zip(recall).map(|(p, r)| {
                if p + r > 0.0 {
                    2.0 * p * r / (p + r)
                } else {
                    0.0
                }
            }),
            accuracy,
            target_log_likelihood,
            mcnemar_p: None,
            test_density: density / rows.len().max(1) as f64,
        };
        Ok(Judged { result, correct })
    }
}

fn hard_u32(hard: &[usize]) -> Vec<u32> {
    hard.iter().map(|&k| k as u32).collect()
}

/// Stream `s` of `d` as `var` with the states `column`; its rows unobserved in `d` stay
/// unobserved (and no other soft weights are kept: a discretiser's states are hard).
fn set_column(d: &mut DiscreteData, s: usize, var: Variable, column: Vec<u32>) {
    let observed: Vec<bool> = (0..d.n_rows()).map(|r| !d.unobserved(s, r)).collect();
    d.vars[s] = var;
    d.columns[s] = column;
    d.soft[s] = None;
    d.mark_unobserved(s, &observed);
}

/// Discrete data over `like`'s variables with the given columns (stream order).
fn states_data(like: &DiscreteData, columns: impl Iterator<Item = Vec<u32>>) -> DiscreteData {
    let columns: Vec<Vec<u32>> = columns.collect();
    DiscreteData {
        vars: like.vars.clone(),
        soft: vec![None; columns.len()],
        columns,
        weights: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::selection::learn_structure;

    /// The comparison's J for a naive level is the Gaussian mixture's classification BIC:
    /// two well-separated clusters in one column, beside a discrete copy of the cluster,
    /// get two states from J — whatever the candidates above — and the network links them.
    #[test]
    fn naive_levels_choose_the_clusters() {
        let n = 400;
        let y = Mat::from_fn(n, 1, |i, _| {
            (i % 2) as f64 * 8.0 + ((i * 37) % 100) as f64 / 100.0
        });
        let c: Vec<u32> = (0..n).map(|i| (i % 2) as u32).collect();
        let base = DiscreteData {
            vars: vec![
                Variable {
                    name: "x".into(),
                    states: merged_state_names(1),
                },
                Variable {
                    name: "c".into(),
                    states: vec!["a".into(), "b".into()],
                },
            ],
            columns: vec![vec![0; n], c.clone()],
            weights: None,
            soft: vec![None, None],
        };
        let levels: Vec<Level> = [1, 2, 3, 4, 6]
            .iter()
            .map(|&k| {
                Level::naive(
                    &NaiveBins::fit(NaiveRule::Kmeans, y.as_ref(), k, 0),
                    y.as_ref(),
                )
            })
            .collect();
        let streams = [StreamLevels {
            var: 0,
            levels,
            start: 2,
        }];
        let config = PipelineConfig::default();
        let search = |d: &DiscreteData, shared: Shared<'_>| {
            learn_structure_shared(&config, d, Score::Bic, Some(shared)).map(|(_, s, f)| (s, f))
        };
        let chosen = choose(&base, &streams, 2, &search, &|| false).unwrap();
        assert_eq!(chosen[0].1.chosen, 2, "{:?}", chosen[0].1);
        let data = with_levels(&base, &streams, &[chosen[0].0]);
        assert_eq!(
            crate::pipeline::recovery::adjusted_rand_index(&data.columns[0], &c),
            1.0
        );
        let (parents, _) = learn_structure(&config, &data, Score::Bic).unwrap();
        assert_eq!(parents.iter().map(Vec::len).sum::<usize>(), 1);
    }
}
