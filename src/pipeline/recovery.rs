//! How much of a known world a trained model recovers (datasets with [`Truth`], as
//! `latentbn streams generate` writes): per stream the adjusted Rand index between the learned
//! and the true states of the training rows and the two numbers of states; the structure's SHD
//! (between CPDAGs) and the precision and recall of its skeleton; and for random queries the
//! KL divergence of the network's answer from the true network's, beside the divergence of an
//! answer that ignores the evidence.

use super::evaluate::rows::row_evidence;
use super::model::{PipelineModel, QueryError};
use crate::bn::DiscreteData;
use crate::bn::cpdag::shd;
use crate::bn::evidence::{Evidence, InferenceError};
use crate::bn::inference::Engine;
use crate::dataset::{Dataset, Truth};
use rand::rngs::StdRng;
use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// Number of random queries.
pub const QUERIES: usize = 100;

/// One stream's states against the truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StreamRecovery {
    /// Adjusted Rand index of the training rows' hard states against their true states.
    pub ari: f64,
    pub states_true: usize,
    pub states_chosen: usize,
}

/// Everything measured against the truth (`report.json` key `recovery`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recovery {
    pub streams: BTreeMap<String, StreamRecovery>,
    pub shd: usize,
    pub skeleton_precision: f64,
    pub skeleton_recall: f64,
    /// Mean over the queries of KL(true posterior ‖ the network's, mapped to the true states).
    pub query_kl: f64,
    /// Mean over the same queries of KL(true posterior ‖ the true marginal without evidence).
    pub query_kl_baseline: f64,
    /// Queries answered by both networks (the means are over these).
    pub queries: usize,
    /// Queries left out because one network's exact answer would need elimination tables
    /// larger than [`crate::bn::jtree::MAX_ELIMINATION_ENTRIES`] (a dense true network over
    /// many streams).
    #[serde(default)]
    pub queries_too_large: usize,
}

/// The adjusted Rand index of two labelings of the same items (Hubert & Arabie 1985), as
/// scikit-learn's `adjusted_rand_score`: 1 for identical partitions, about 0 for independent
/// ones.
pub fn adjusted_rand_index(a: &[u32], b: &[u32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let pairs = |n: f64| n * (n - 1.0) / 2.0;
    let mut joint: BTreeMap<(u32, u32), f64> = BTreeMap::new();
    let mut rows: BTreeMap<u32, f64> = BTreeMap::new();
    let mut cols: BTreeMap<u32, f64> = BTreeMap::new();
    for (&x, &y) in a.iter().zip(b) {
        *joint.entry((x, y)).or_default() += 1.0;
        *rows.entry(x).or_default() += 1.0;
        *cols.entry(y).or_default() += 1.0;
    }
    let n = a.len() as f64;
    // scikit-learn's special cases: a single cluster each, or every item its own cluster each.
    if rows.len() == cols.len() && (rows.len() <= 1 || rows.len() == a.len()) {
        return 1.0;
    }
    let index: f64 = joint.values().map(|&c| pairs(c)).sum();
    let sa: f64 = rows.values().map(|&c| pairs(c)).sum();
    let sb: f64 = cols.values().map(|&c| pairs(c)).sum();
    let expected = sa * sb / pairs(n);
    let max = 0.5 * (sa + sb);
    if max == expected {
        return 1.0;
    }
    (index - expected) / (max - expected)
}

/// Precision and recall of the learned skeleton (undirected edges) against the true one; an
/// empty learned skeleton has precision 1, an empty true one recall 1.
pub fn skeleton_precision_recall(learned: &[Vec<usize>], truth: &[Vec<usize>]) -> (f64, f64) {
    let skeleton = |parents: &[Vec<usize>]| -> BTreeSet<(usize, usize)> {
        parents
            .iter()
            .enumerate()
            .flat_map(|(c, ps)| ps.iter().map(move |&p| (p.min(c), p.max(c))))
            .collect()
    };
    let (l, t) = (skeleton(learned), skeleton(truth));
    let hit = l.intersection(&t).count() as f64;
    let ratio = |d: usize| if d == 0 { 1.0 } else { hit / d as f64 };
    (ratio(l.len()), ratio(t.len()))
}

/// KL(p ‖ q) in nats; q is floored at 1e-300 where p is positive.
fn kl(p: &[f64], q: &[f64]) -> f64 {
    p.iter()
        .zip(q)
        .filter(|(pi, _)| **pi > 0.0)
        .map(|(pi, qi)| pi * (pi / qi.max(1e-300)).ln())
        .sum()
}

/// P(true state | learned state) from the training rows, with a pseudo-count of one spread
/// evenly over the true states (a learned state no row has maps to the uniform distribution).
fn correspondence(
    learned: &[u32],
    truth: &[u32],
    k_learned: usize,
    k_true: usize,
) -> Vec<Vec<f64>> {
    let mut counts = vec![vec![1.0 / k_true as f64; k_true]; k_learned];
    for (&l, &t) in learned.iter().zip(truth) {
        counts[l as usize][t as usize] += 1.0;
    }
    for row in &mut counts {
        let total: f64 = row.iter().sum();
        row.iter_mut().for_each(|x| *x /= total);
    }
    counts
}

/// Measures the model against the data's truth; `None` when the data has none. `train` is the
/// training rows' discretisation (hard states).
pub fn recovery(
    model: &PipelineModel,
    data: &Dataset,
    train: &DiscreteData,
) -> Result<Option<Recovery>, QueryError> {
    let Some(truth) = &data.truth else {
        return Ok(None);
    };
    let train_rows = data.train_rows();
    let n = model.streams.len();
    // The truth's variable of each model stream (the truth is over the dataset's streams).
    let of: Vec<usize> = model
        .streams
        .iter()
        .map(|s| {
            truth
                .network
                .index_of(&s.name)
                .expect("the truth covers every stream")
        })
        .collect();
    // Each stream's true states of the training rows, aligned with `train`'s columns.
    let true_train: Vec<Vec<u32>> = (0..n)
        .map(|s| train_rows.iter().map(|&r| truth.states[of[s]][r]).collect())
        .collect();
    let mut streams = BTreeMap::new();
    for (s, spec) in model.streams.iter().enumerate() {
        streams.insert(
            spec.name.clone(),
            StreamRecovery {
                ari: adjusted_rand_index(&train.columns[s], &true_train[s]),
                states_true: truth.network.vars[of[s]].card(),
                states_chosen: train.vars[s].card(),
            },
        );
    }
    let true_parents: Vec<Vec<usize>> = (0..n)
        .map(|s| {
            let mut ps: Vec<usize> = truth.network.parents[of[s]]
                .iter()
                .map(|&p| of.iter().position(|&x| x == p).expect("a stream"))
                .collect();
            ps.sort_unstable();
            ps
        })
        .collect();
    let (precision, recall) = skeleton_precision_recall(&model.network.parents, &true_parents);
    let Divergence {
        kl: query_kl,
        baseline: query_kl_baseline,
        answered: queries,
        too_large: queries_too_large,
    } = query_divergence(model, data, truth, train, &true_train, &of)?;
    Ok(Some(Recovery {
        streams,
        shd: shd(&model.network.parents, &true_parents),
        skeleton_precision: precision,
        skeleton_recall: recall,
        query_kl,
        query_kl_baseline,
        queries,
        queries_too_large,
    }))
}

/// The mean KL divergences over the queries both networks answered, and how many were too large.
#[derive(Default)]
struct Divergence {
    kl: f64,
    baseline: f64,
    answered: usize,
    too_large: usize,
}

/// `Ok(None)` where exact inference refused the query as too large.
fn unless_too_large<T>(r: Result<T, QueryError>) -> Result<Option<T>, QueryError> {
    match r {
        Err(QueryError::Inference(InferenceError::TooLarge { .. })) => Ok(None),
        other => other.map(Some),
    }
}

/// [`QUERIES`] random queries, each a test row, a target stream and one to three other
/// streams as hard evidence from that row: the true network answers from the row's true
/// states, the model from its own states of the row (mapped through its GP-LVMs as any new
/// row); the model's answer over its states is mapped to the true states through the training
/// rows' correspondence (`true_train`: their true states, aligned with `train`). Returns the
/// mean KL of the model's answers and of the true marginals over the queries both networks can
/// answer exactly, and how many they could not.
fn query_divergence(
    model: &PipelineModel,
    data: &Dataset,
    truth: &Truth,
    train: &DiscreteData,
    true_train: &[Vec<u32>],
    of: &[usize],
) -> Result<Divergence, QueryError> {
    let n = model.streams.len();
    if n < 2 {
        return Ok(Divergence::default());
    }
    let pool = if data.manifest.split.test.is_empty() {
        data.train_rows()
    } else {
        data.manifest.split.test.clone()
    };
    let mut rng = StdRng::seed_from_u64(0x5155_4552_5953);
    let mut queries = Vec::with_capacity(QUERIES);
    for _ in 0..QUERIES {
        let row = *pool.choose(&mut rng).expect("rows");
        let target = rng.random_range(0..n);
        let mut others: Vec<usize> = (0..n).filter(|&s| s != target).collect();
        others.shuffle(&mut rng);
        others.truncate(rng.random_range(1..=3.min(n - 1)));
        queries.push((row, target, others));
    }
    let rows: Vec<usize> = queries.iter().map(|q| q.0).collect();
    let all: Vec<usize> = (0..n).collect();
    let ours = row_evidence(model, data, &rows, &all)?.hard;
    let engine = Engine::new(&truth.network);
    let maps: Vec<Vec<Vec<f64>>> = (0..n)
        .map(|s| {
            correspondence(
                &train.columns[s],
                &true_train[s],
                train.vars[s].card(),
                truth.network.vars[of[s]].card(),
            )
        })
        .collect();
    // The true marginals without evidence, asked once per target stream (`None`: too large).
    let mut priors: BTreeMap<usize, Option<Vec<f64>>> = BTreeMap::new();
    for &(_, target, _) in &queries {
        if let std::collections::btree_map::Entry::Vacant(e) = priors.entry(target) {
            e.insert(unless_too_large(
                engine.posterior(&[], of[target]).map_err(QueryError::from),
            )?);
        }
    }
    let mut d = Divergence::default();
    for (q, (row, target, given)) in queries.iter().enumerate() {
        let true_evidence: Vec<(usize, Evidence)> = given
            .iter()
            .map(|&s| (of[s], Evidence::Hard(truth.states[of[s]][*row] as usize)))
            .collect();
        let truth_answer = engine
            .posterior(&true_evidence, of[*target])
            .map_err(QueryError::from);
        let evidence: Vec<(usize, Evidence)> = ours[q]
            .iter()
            .filter(|(s, _)| given.contains(s))
            .cloned()
            .collect();
        let (Some(p), Some(mu), Some(prior)) = (
            unless_too_large(truth_answer)?,
            unless_too_large(model.posterior(&evidence, *target))?,
            &priors[target],
        ) else {
            d.too_large += 1;
            continue;
        };
        let map = &maps[*target];
        let mapped: Vec<f64> = (0..p.len())
            .map(|x| mu.iter().zip(map).map(|(m, row)| m * row[x]).sum())
            .collect();
        d.kl += kl(&p, &mapped);
        d.baseline += kl(&p, prior);
        d.answered += 1;
    }
    let m = d.answered.max(1) as f64;
    d.kl /= m;
    d.baseline /= m;
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_adjusted_rand_index_equals_scikit_learn() {
        // tests/fixtures/recovery/make_fixtures.py (scikit-learn 1.9.1).
        let text = include_str!("../../tests/fixtures/recovery/ari.json");
        let fixture: serde_json::Value = serde_json::from_str(text).unwrap();
        let cases = fixture["cases"].as_array().unwrap();
        assert!(cases.len() >= 9);
        let labels = |v: &serde_json::Value| -> Vec<u32> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_u64().unwrap() as u32)
                .collect()
        };
        for c in cases {
            let (a, b) = (labels(&c["a"]), labels(&c["b"]));
            let want = c["ari"].as_f64().unwrap();
            let got = adjusted_rand_index(&a, &b);
            assert!(
                (got - want).abs() < 1e-12,
                "{got} vs {want} on {a:?} / {b:?}"
            );
            // Symmetric, and blind to the names of the clusters.
            assert!((adjusted_rand_index(&b, &a) - want).abs() < 1e-12);
            let renamed: Vec<u32> = a.iter().map(|x| 100 - x).collect();
            assert!((adjusted_rand_index(&renamed, &b) - want).abs() < 1e-12);
        }
    }

    #[test]
    fn skeletons_ignore_direction() {
        // truth: 0 → 1 → 2; learned: 2 → 1 (reversed, still a hit) and 0 → 2 (a false edge).
        let truth = vec![vec![], vec![0], vec![1]];
        let learned = vec![vec![], vec![2], vec![0]];
        assert_eq!(skeleton_precision_recall(&learned, &truth), (0.5, 0.5));
        assert_eq!(skeleton_precision_recall(&truth, &truth), (1.0, 1.0));
        assert_eq!(
            skeleton_precision_recall(&[vec![], vec![]], &truth[..2]),
            (1.0, 0.0)
        );
    }

    #[test]
    fn the_correspondence_maps_a_relabelling_back() {
        let learned = [1, 1, 0, 0, 2, 2];
        let truth = [0, 0, 1, 1, 1, 1];
        let map = correspondence(&learned, &truth, 3, 2);
        // learned 1 → true 0 (2 rows + ½ pseudo-count of 3), learned 0 and 2 → true 1.
        assert!((map[1][0] - 2.5 / 3.0).abs() < 1e-12);
        assert!((map[0][1] - 2.5 / 3.0).abs() < 1e-12 && (map[2][1] - 2.5 / 3.0).abs() < 1e-12);
        assert!(kl(&[0.5, 0.5], &[0.5, 0.5]).abs() < 1e-15);
        assert!(kl(&[1.0, 0.0], &[0.5, 0.5]) > 0.69);
    }
}
