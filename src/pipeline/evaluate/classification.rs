//! Table I: the target classified from the evidence streams on the test rows, by the model's
//! network (hard and soft evidence), by networks over the same states learned with other
//! scores, by the declared structure, and by a k-nearest-neighbour classifier on the raw
//! features.

use super::rows::{RowEvidence, StreamStates, evidence_of, posteriors};
use super::structure::mean_log_likelihood;
use crate::bn::cpdag::shd;
use crate::bn::estimate::{Estimator, Rows, fit_parameters_with};
use crate::bn::evidence::Evidence;
use crate::bn::inference::Engine;
use crate::bn::score::Score;
use crate::bn::{DiscreteData, Network};
use crate::dataset::{Dataset, MISSING, StreamValues};
use crate::nearest::NearestRows;
use crate::pipeline::config::ScoreName;
use crate::pipeline::discrete::rows_of;
use crate::pipeline::model::{PipelineModel, QueryError};
use crate::pipeline::selection::{argmax, learn_structure, score_candidates};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A confusion matrix: rows the true class, columns the predicted one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confusion {
    pub counts: Vec<Vec<usize>>,
    pub accuracy_per_class: Vec<f64>,
    pub accuracy: f64,
    /// Mean over the rows of ln p(true class | evidence), for a probabilistic classifier.
    #[serde(default)]
    pub mean_log_likelihood: Option<f64>,
}

impl Confusion {
    /// Argmax classification of posteriors (`posteriors[i]` over the classes of row i).
    pub(crate) fn of_posteriors(truth: &[usize], posteriors: &[Vec<f64>], classes: usize) -> Self {
        let predicted: Vec<usize> = posteriors.iter().map(|p| argmax(p)).collect();
        let ll = truth
            .iter()
            .zip(posteriors)
            .map(|(&t, p)| p[t].max(1e-300).ln())
            .sum::<f64>()
            / truth.len().max(1) as f64;
        Confusion {
            mean_log_likelihood: Some(ll),
            ..Confusion::of(truth, &predicted, classes)
        }
    }

    fn of(truth: &[usize], predicted: &[usize], classes: usize) -> Self {
        let mut counts = vec![vec![0; classes]; classes];
        for (&t, &p) in truth.iter().zip(predicted) {
            counts[t][p] += 1;
        }
        let accuracy_per_class = counts
            .iter()
            .enumerate()
            .map(|(i, row)| row[i] as f64 / row.iter().sum::<usize>().max(1) as f64)
            .collect();
        let right = (0..classes).map(|i| counts[i][i]).sum::<usize>();
        Confusion {
            counts,
            accuracy_per_class,
            accuracy: right as f64 / truth.len().max(1) as f64,
            mean_log_likelihood: None,
        }
    }
}

/// Table I: classification of the target from the evidence streams on the test split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Classification {
    pub target: String,
    pub classes: Vec<String>,
    pub evidence: Vec<String>,
    pub test_rows: usize,
    /// The learned network with the question's evidence (`evaluate.evidence`,
    /// [`PipelineModel::soft_question`]): each test row's continuous streams as their hard
    /// state, or as their states' likelihoods where the run takes soft evidence — Table I.
    pub network: Confusion,
    /// The same network with hard evidence, when Table I takes soft (else it is `network`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network_hard: Option<Confusion>,
    /// The same network, continuous streams as virtual evidence: the state weights of q(x*).
    #[serde(default)]
    pub network_soft: Option<Confusion>,
    /// The generator's true structure over the same states (CPTs fitted as the network's).
    #[serde(default)]
    pub true_structure: Option<Confusion>,
    /// The learned network on its own training rows (their hard states): near the test rows'
    /// figure, what limits Table I is the states and the families the network affords, not
    /// overfitting; far above it, the network overfits.
    #[serde(default)]
    pub training_rows: Option<Confusion>,
    pub baseline: Confusion,
    pub baseline_name: String,
    /// The labeller's ceiling per class, when the data knows it.
    #[serde(default)]
    pub ceiling: Option<Vec<f64>>,
    /// Networks over the same states learned with other scores (see `variants`).
    #[serde(default)]
    pub variants: Vec<Variant>,
}

impl Classification {
    /// The network with hard evidence.
    pub fn hard(&self) -> &Confusion {
        self.network_hard.as_ref().unwrap_or(&self.network)
    }

    /// Whether Table I (`network`) takes soft evidence.
    pub fn soft_headline(&self) -> bool {
        self.network_hard.is_some()
    }
}

/// A network over the model's training states learned with another score, judged on the
/// same test rows (with Table I's evidence).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// What chose it, e.g. "BDeu, ess by marginal likelihood".
    pub name: String,
    pub score: String,
    /// The target's parents and children.
    pub target_neighbours: Vec<String>,
    pub edges: usize,
    pub shd: Option<usize>,
    pub confusion: Confusion,
    /// Mean ln p(row) of the test rows, every stream at its hard state.
    #[serde(default)]
    pub test_log_likelihood: Option<f64>,
}

pub(super) fn classify(
    model: &PipelineModel,
    data: &Dataset,
    train: &DiscreteData,
    test_rows: Option<(&[StreamStates], &DiscreteData)>,
    truth_net: Option<&Network>,
    with_variants: bool,
) -> Result<Option<Classification>, QueryError> {
    let opts = &model.config.evaluate;
    let specs = &data.manifest.streams;
    let test = &data.manifest.split.test;
    let (Some((target, evidence)), Some((test_rows, test_states))) =
        (opts.question(specs), test_rows)
    else {
        return Ok(None);
    };
    let StreamValues::Discrete(labels) = &data.values[target] else {
        unreachable!()
    };
    // The rows whose target is missing cannot be judged.
    let judged: Vec<usize> = (0..test.len())
        .filter(|&i| labels[test[i]] != MISSING)
        .collect();
    let truth: Vec<usize> = judged.iter().map(|&i| labels[test[i]] as usize).collect();
    let classes = specs[target].states.clone();
    let RowEvidence { hard, soft } = evidence_of(
        test_rows.iter().filter(|st| evidence.contains(&st.stream)),
        test.len(),
    );
    let pick = |e: Vec<Vec<(usize, Evidence)>>| -> Vec<Vec<(usize, Evidence)>> {
        judged.iter().map(|&i| e[i].clone()).collect()
    };
    let (hard, soft) = (pick(hard), pick(soft));
    let judge = |engine: &Engine, e: &[Vec<(usize, Evidence)>]| -> Result<Confusion, QueryError> {
        let p = posteriors(engine, e, target)?;
        Ok(Confusion::of_posteriors(&truth, &p, classes.len()))
    };
    let network_hard = judge(model.engine(), &hard)?;
    let network_soft = judge(model.engine(), &soft)?;
    // Table I's evidence, for the networks it is compared with too.
    let soft_question = model.soft_question();
    let asked = if soft_question { &soft } else { &hard };
    let (network, network_hard) = if soft_question {
        (network_soft.clone(), Some(network_hard))
    } else {
        (network_hard, None)
    };
    let true_structure = truth_net
        .map(|net| judge(&Engine::new(net), asked))
        .transpose()?;
    let training_rows = {
        let judged = train.observed_rows(target, 0..train.n_rows());
        let in_sample: Vec<Vec<(usize, Evidence)>> = judged
            .iter()
            .map(|&r| train.hard_evidence(r, &evidence))
            .collect();
        let labels: Vec<usize> = judged
            .iter()
            .map(|&r| train.columns[target][r] as usize)
            .collect();
        let p = posteriors(model.engine(), &in_sample, target)?;
        Confusion::of_posteriors(&labels, &p, classes.len())
    };
    let variants = with_variants
        .then(|| variants(model, train))
        .transpose()?
        .unwrap_or_default()
        .into_iter()
        .map(|(name, score, net)| {
            let names = |vs: Vec<usize>| -> Vec<String> {
                vs.into_iter().map(|v| specs[v].name.clone()).collect()
            };
            let mut neighbours = net.parents[target].clone();
            neighbours.extend((0..specs.len()).filter(|&v| net.parents[v].contains(&target)));
            Ok(Variant {
                name,
                score,
                target_neighbours: names(neighbours),
                edges: net.parents.iter().map(Vec::len).sum(),
                shd: truth_net.map(|t| shd(&net.parents, &t.parents)),
                confusion: judge(&Engine::new(&net), asked)?,
                test_log_likelihood: Some(mean_log_likelihood(&net, test_states)),
            })
        })
        .collect::<Result<_, QueryError>>()?;
    let baseline: Vec<usize> = {
        let all = nearest_neighbours(data, &evidence, target, opts.neighbours);
        judged.iter().map(|&i| all[i]).collect()
    };
    let ceiling = data
        .manifest
        .ceiling
        .as_ref()
        .filter(|c| opts.target.as_deref() == Some(c.target.as_str()))
        .map(|c| c.accuracy_per_state.clone());
    Ok(Some(Classification {
        target: specs[target].name.clone(),
        evidence: evidence.iter().map(|&s| specs[s].name.clone()).collect(),
        test_rows: judged.len(),
        network,
        network_hard,
        network_soft: Some(network_soft),
        true_structure,
        training_rows: Some(training_rows),
        baseline: Confusion::of(&truth, &baseline, classes.len()),
        baseline_name: format!(
            "{}-nearest-neighbour vote on the raw evidence streams (continuous columns standardised on the training split, discrete streams one-hot)",
            opts.neighbours
        ),
        classes,
        ceiling,
        variants,
    }))
}

/// Networks over the training states `train` by three rules, each with its CPTs fitted as the
/// model's — BIC; BDeu with the ess of largest marginal likelihood (the BDeu score of its best
/// structure) over [`ESS_GRID`](crate::pipeline::selection::ESS_GRID); BIC with tree CPTs — and the model's
/// own network last (`score = "auto"`: the score by held-out log-likelihood, tables or trees
/// by the target's).
pub(super) fn variants(
    model: &PipelineModel,
    train: &DiscreteData,
) -> Result<Vec<(String, String, Network)>, QueryError> {
    let config = &model.config;
    let estimator = Estimator::Bdeu(config.bn.parameter_ess);
    let search = |e: crate::pipeline::error::TrainError| QueryError::Search(e.to_string());
    let scores = score_candidates();
    let full: Vec<(Vec<Vec<usize>>, f64)> = scores
        .par_iter()
        .map(|&sc| learn_structure(config, train, sc))
        .collect::<Result<_, _>>()
        .map_err(search)?;
    let marginal = |i: usize| match scores[i] {
        Score::Bdeu(_) => full[i].1,
        _ => f64::NEG_INFINITY,
    };
    let ml = argmax(&(0..scores.len()).map(marginal).collect::<Vec<_>>());
    let tree = scores
        .iter()
        .position(|&s| s == Score::BicTree)
        .expect("a candidate");
    let net = |i: usize| {
        fit_parameters_with(train, &full[i].0, estimator, Rows::of(scores[i]), "variant")
    };
    Ok(vec![
        ("BIC".into(), scores[0].to_string(), net(0)),
        (
            "BDeu, ess by marginal likelihood".into(),
            scores[ml].to_string(),
            net(ml),
        ),
        ("BIC, tree CPTs".into(), scores[tree].to_string(), net(tree)),
        (
            if config.bn.score == ScoreName::Auto {
                "the model's (score by held-out log-likelihood)"
            } else {
                "the model's (score as configured)"
            }
            .into(),
            model.score.clone(),
            model.network.clone(),
        ),
    ])
}

/// The baseline: k-NN on the raw features of the evidence streams.
pub(super) fn nearest_neighbours(
    data: &Dataset,
    evidence: &[usize],
    target: usize,
    k: usize,
) -> Vec<usize> {
    let train = data.train_rows();
    let test = &data.manifest.split.test;
    let features = |rows: &[usize]| -> Vec<Vec<f64>> {
        let mut out = vec![Vec::new(); rows.len()];
        for &s in evidence {
            match &data.values[s] {
                StreamValues::Continuous(_) => {
                    let all = rows_of(data, s, &train);
                    let x = rows_of(data, s, rows);
                    for j in 0..x.ncols() {
                        let seen = || all.col(j).iter().copied().filter(|v| !v.is_nan());
                        let n = seen().count().max(1) as f64;
                        let mean = seen().sum::<f64>() / n;
                        let sd = (seen().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
                        let sd = if sd > 0.0 { sd } else { 1.0 };
                        for (i, f) in out.iter_mut().enumerate() {
                            f.push((x[(i, j)] - mean) / sd);
                        }
                    }
                }
                StreamValues::Discrete(v) => {
                    let card = data.manifest.streams[s].states.len();
                    for (f, &r) in out.iter_mut().zip(rows) {
                        f.extend((0..card).map(|c| match v[r] {
                            MISSING => f64::NAN,
                            k if k as usize == c => 1.0,
                            _ => 0.0,
                        }));
                    }
                }
            }
        }
        out
    };
    let StreamValues::Discrete(labels) = &data.values[target] else {
        unreachable!()
    };
    // Neighbours are training rows with a label; a missing feature (NaN) drops out of a
    // distance, which is the mean over the features both rows have.
    let labelled: Vec<usize> = train
        .iter()
        .copied()
        .filter(|&r| labels[r] != MISSING)
        .collect();
    let (ftrain, ftest) = (features(&labelled), features(test));
    let classes = data.manifest.streams[target].states.len();
    let width = ftrain.first().or(ftest.first()).map_or(0, Vec::len);
    let index = NearestRows::new(ftrain.concat(), width);
    ftest
        .par_iter()
        .map(|x| {
            let near = index.nearest(x, k);
            let mut votes = vec![0usize; classes];
            near.iter()
                .for_each(|&(_, i)| votes[labels[labelled[i]] as usize] += 1);
            let top = *votes.iter().max().expect("a class");
            // Ties go to the nearest neighbour among the tied classes.
            near.iter()
                .map(|&(_, i)| labels[labelled[i]] as usize)
                .find(|&c| votes[c] == top)
                .expect("a neighbour")
        })
        .collect()
}

/// The exact McNemar test of two classifiers judged on the same rows (`a[i]`, `b[i]`: row i
/// classified right): the two-sided p-value that the rows one gets right and the other wrong
/// split as they do by chance, 2 · P(X ≤ min(n₁₀, n₀₁)) for X ~ Binomial(n₁₀ + n₀₁, ½), at most
/// 1 (McNemar 1947; the exact form, as statsmodels' `mcnemar(exact=True)`). It answers whether
/// two accuracies on one test set differ by more than the rows they disagree on allow; 1 when
/// they agree on every row. Summed in logarithms, so a test set of any size is safe.
pub fn mcnemar_exact(a: &[bool], b: &[bool]) -> f64 {
    assert_eq!(a.len(), b.len(), "the same rows");
    let only_a = a.iter().zip(b).filter(|&(&x, &y)| x && !y).count();
    let only_b = a.iter().zip(b).filter(|&(&x, &y)| !x && y).count();
    let n = only_a + only_b;
    let k = only_a.min(only_b);
    // ln C(n, i) − n ln 2 for i = 0..=k, then log-sum-exp.
    let mut term = -(n as f64) * std::f64::consts::LN_2;
    let mut terms = Vec::with_capacity(k + 1);
    for i in 0..=k {
        terms.push(term);
        term += ((n - i) as f64).ln() - ((i + 1) as f64).ln();
    }
    let top = terms.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let tail = top + terms.iter().map(|t| (t - top).exp()).sum::<f64>().ln();
    (2.0 * tail.exp()).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mcnemar_is_the_binomial_tail_of_the_disagreements() {
        // One row only `a` gets right, six only `b`: 2 · (1 + 7) / 2⁷ = 0.125.
        let a = [true, false, false, false, false, false, false, true, false];
        let b = [false, true, true, true, true, true, true, true, false];
        assert!((mcnemar_exact(&a, &b) - 0.125).abs() < 1e-15);
        assert_eq!(mcnemar_exact(&a, &b), mcnemar_exact(&b, &a));
        // No disagreement, or an even split: no evidence of a difference.
        assert_eq!(mcnemar_exact(&a, &a), 1.0);
        assert_eq!(mcnemar_exact(&[true, false], &[false, true]), 1.0);
        // Large and lopsided: 2 · 2⁻²⁰⁰⁰ underflows to 0, never NaN.
        let (x, y) = (vec![true; 2000], vec![false; 2000]);
        assert_eq!(mcnemar_exact(&x, &y), 0.0);
        // 10 against 20 of 30 disagreements: statsmodels gives 0.09873714670538905.
        let x: Vec<bool> = (0..30).map(|i| i < 10).collect();
        let y: Vec<bool> = x.iter().map(|v| !v).collect();
        assert!((mcnemar_exact(&x, &y) / 0.09873714670538905 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn confusion_counts_rows_as_truth() {
        let c = Confusion::of(&[0, 0, 1, 1, 1], &[0, 1, 1, 1, 0], 2);
        assert_eq!(c.counts, vec![vec![1, 1], vec![1, 2]]);
        assert_eq!(c.accuracy_per_class, vec![0.5, 2.0 / 3.0]);
        assert!((c.accuracy - 0.6).abs() < 1e-12);
    }
}
