//! Choosing each continuous stream's number of states K together with the network — the
//! paper's future work ("learning the number of states from data").
//!
//! The model is the network over the discrete states times, per continuous stream, an
//! emission of its latent points given the state: the sub-mixture of the state's components
//! (`crate::grouping`). Its complete-data log-likelihood with hard states s_n is
//!
//!   Σ_n log p_net(s_n) + Σ_streams Σ_n log p(x_n | s_n),
//!   log p(x_n | s) = log p(x_n) + log w_n(s) − log Λ_s,
//!
//! with w_n(s) the row's weight on state s and Λ_s the state's share. log p(x_n) does not
//! depend on K; Λ_s is the state's frequency, which the network's own likelihood also holds.
//! With the network scored by BIC (BDeu or BIC-tree when configured; BIC-tree in the trees
//! pipeline of `score = "auto"`) and the emission's M − K free within-state weights
//! penalised as BIC does, the criterion maximised over the K of all streams is
//!
//!   J = score(best network | states) + Σ_streams [Σ_n log w_n(s_n) + N Ĥ(s) − ½ ln N (M − K)].
//!
//! Its terms pull against each other: for a stream the network leaves alone, N Ĥ(s) cancels
//! the network's −N Ĥ(s) and J only sees Σ_n log w_n(s_n), the blur of the states, which falls
//! as states merge — fewer states. A stream that tells the network about others gains N times
//! the information its states carry, and pays for every extra parameter — as many states as
//! the rows can afford. This is the minimum-description-length discretisation of Friedman &
//! Goldszmidt (1996, *Discretizing continuous attributes while learning Bayesian networks*),
//! with the latent mixture as the continuous part. J is maximised one stream at a time (every
//! candidate K of a stream with the others fixed, a full structure search for each), starting
//! from each stream's current K (`states.count`), for `states.sweeps` rounds or until no
//! stream changes; a retrain chooses the retrained stream's K alone, the others fixed at
//! theirs. The searches share their family scores (`bn::search::FamilyMemo`, a column's
//! version being its stream's level): a candidate of one stream rescores only the families that
//! hold that stream.
//!
//! With `states.emission = "gaussian"` a merged state's emission is instead one diagonal
//! Gaussian over the stream's latent means (the naive rules' emission, over the latent space
//! rather than the columns): J = score(best network | states) + Σ_streams [Σ_n ln N(x_n |
//! μ_s, σ²_s) − ½ ln N · 2QK]. Finer states then describe the latent points better, and J
//! weighs that against what the network pays for them; under the sub-mixture ln p(x) is the
//! same at every K, and only a stream the network uses is given states beyond its blur.
//!
//! With `states.emission = "rows"` (the default, `"auto"`, for a one-column stream, whose
//! states are then Ward's intervals: `crate::grouping`) a row's continuous value given its
//! state is coded as one
//! of the state's N_s rows (Friedman & Goldszmidt's own code), ln p(x | s) = −ln N_s: a
//! stream's term is N Ĥ(s) alone, without the sub-mixture's blur or the Gaussian's reward for
//! resolution, and a stream gets as many states as the network pays for.
//!
//! J describes all the data; it does not know which questions the network will be asked. A
//! stream whose states tell the target little per parameter (the hand's orientation telling a
//! rim grasp, for dish-washing) gets the K that describes the whole network best, and its
//! curve may be flat across K. When the run has a question — the evaluation's target among
//! the streams and its evidence — [`refine`] then sets each continuous evidence stream's K, one
//! pass in stream order with the others fixed, to the candidate (of those with at least J's K;
//! one of fewer states only by a clear gain, `states.coarser_se`) whose network (learned
//! without a validation fold, the pipeline's J score) gives that fold's target the highest
//! Σ ln p(target | evidence): the cross-validated conditional likelihood of the target, the
//! discriminative criterion for the states the question is asked with. Ties (a stream the
//! target's posterior does not read at any K) keep J's choice. The streams that are not
//! evidence keep J's K: at question time they are summed out, and their states are there to
//! describe the data.

use super::config::Emission;
use super::error::TrainError;
use super::model::{StatesCurve, StatesPoint, TargetPoint};
use crate::bn::search::{FamilyMemo, Shared};
use crate::bn::{DiscreteData, Variable};
use crate::grouping::Grouping;
use crate::naive::{NaiveBins, StateGaussians};
use faer::MatRef;
use rayon::prelude::*;

/// A structure search for the criterion: the best network's score for some data, reading family
/// scores from the shared memo and returning those it computed.
pub type Search<'a> =
    dyn Fn(&DiscreteData, Shared<'_>) -> Result<(f64, FamilyMemo), TrainError> + Sync + 'a;

/// One candidate discretisation of a stream: its hard states and its emission term.
#[derive(Clone, Debug)]
pub struct Level {
    pub k: usize,
    pub hard: Vec<u32>,
    /// The stream's emission term in J: Σ_n log w_n(s_n) + N Ĥ(s) − ½ ln N (M − K) for the
    /// sub-mixture, N Ĥ(s) for the rows' code, the Gaussians' fit less its BIC penalty.
    pub emission: f64,
    pub mean_max_weight: f64,
}

impl Level {
    /// A level of states `hard` (one of `k` per row of `y`) whose emission is one diagonal
    /// Gaussian per state over the columns of `y` ([`StateGaussians`]): Σ_n ln p(y_n | s_n)
    /// less ½ ln N per free parameter — the naive rules' emission over a stream's columns, and
    /// the merged states' over its latent means with [`Emission::Gaussian`].
    pub fn gaussian(k: usize, hard: Vec<u32>, y: MatRef<'_, f64>, mean_max_weight: f64) -> Self {
        let g = StateGaussians::fit(y, &hard, k);
        let fit: f64 = g.log_density(y, &hard).iter().sum();
        Level {
            k,
            emission: fit - 0.5 * (y.nrows() as f64).ln() * g.parameters() as f64,
            mean_max_weight,
            hard,
        }
    }

    /// A naive discretiser's level (`states.rule = "quantile"` or `"kmeans"`, and the
    /// report's baselines): its states of the rows `y` (raw units), its emission the states'
    /// Gaussians over the columns ([`Self::gaussian`]).
    pub fn naive(bins: &NaiveBins, y: MatRef<'_, f64>) -> Self {
        Self::gaussian(bins.k(), bins.assign(y), y, 1.0)
    }

    /// The level of `grouping` for rows with component responsibilities `resp` (N×M) and
    /// latent means `latent` (N×Q), with the emission `emission`.
    pub fn merged(
        grouping: &Grouping,
        resp: MatRef<'_, f64>,
        latent: MatRef<'_, f64>,
        emission: Emission,
    ) -> Self {
        match (emission, latent.ncols()) {
            (Emission::Rows, _) | (Emission::Auto, 1) => {
                let mut level = Self::of(grouping, resp);
                level.emission = rows_emission(&level.hard, grouping.k);
                level
            }
            (Emission::Mixture | Emission::Auto, _) => Self::of(grouping, resp),
            (Emission::Gaussian, _) => {
                let a = crate::gplvm::Assignment::from_weights(grouping.weights(resp));
                let hard = a.hard.iter().map(|&s| s as u32).collect();
                Self::gaussian(grouping.k, hard, latent, a.mean_max_weight())
            }
        }
    }

    /// The level of `grouping` for rows with component responsibilities `resp` (N×M), its
    /// emission the states' sub-mixtures ([`Emission::Mixture`]).
    pub fn of(grouping: &Grouping, resp: MatRef<'_, f64>) -> Self {
        let a = crate::gplvm::Assignment::from_weights(grouping.weights(resp));
        let n = a.hard.len();
        let hard: Vec<u32> = a.hard.iter().map(|&s| s as u32).collect();
        let blur: f64 = a
            .hard
            .iter()
            .enumerate()
            .map(|(i, &s)| a.soft[(i, s)].max(f64::MIN_POSITIVE).ln())
            .sum();
        let m = resp.ncols();
        Level {
            k: grouping.k,
            emission: blur + rows_emission(&hard, grouping.k)
                - 0.5 * (n as f64).ln() * (m - grouping.k) as f64,
            mean_max_weight: a.mean_max_weight(),
            hard,
        }
    }
}

/// N Ĥ(s) of hard states `hard` (each in 0..k): Σ_n ln p(x_n | s_n) + ln N per row when the
/// continuous value given its state is one of the state's N_s rows, ln p(x | s) = −ln N_s
/// (Friedman & Goldszmidt's code; [`Emission::Rows`]), and the sub-mixture's term besides its
/// blur.
fn rows_emission(hard: &[u32], k: usize) -> f64 {
    let mut counts = vec![0.0; k];
    hard.iter().for_each(|&s| counts[s as usize] += 1.0);
    counts_emission(&counts)
}

/// N Ĥ(s) from the (weighted) number of rows in each state: −Σ_s N_s ln(N_s / N), N = Σ N_s
/// ([`rows_emission`] of rows a reduce has counted).
pub(crate) fn counts_emission(counts: &[f64]) -> f64 {
    let n: f64 = counts.iter().sum();
    counts
        .iter()
        .filter(|&&c| c > 0.0)
        .map(|&c| -c * (c / n).ln())
        .sum()
}

/// The question's criterion for some data: each validation row's ln p(target | evidence)
/// (the same rows, in the same order, for every version of the data); their sum is the
/// criterion, their differences between two versions its noise.
pub type Criterion<'a> = dyn Fn(&DiscreteData) -> Result<Vec<f64>, TrainError> + Sync + 'a;

/// A continuous stream's candidates.
#[derive(Clone, Debug)]
pub struct StreamLevels {
    /// The stream's variable in the network's data.
    pub var: usize,
    /// The candidates, by increasing K; a stream whose K is fixed has one.
    pub levels: Vec<Level>,
    /// Where the choice starts (an index into `levels`).
    pub start: usize,
}

impl StreamLevels {
    /// Stream `var`'s candidate `levels`, the choice starting at the one whose K is nearest
    /// `k` (the stream's current K, or `states.count`: a rule's bins need not have every K).
    pub fn starting_near(var: usize, levels: Vec<Level>, k: usize) -> Self {
        let start = (0..levels.len())
            .min_by_key(|&i| levels[i].k.abs_diff(k))
            .expect("a level");
        StreamLevels { var, levels, start }
    }
}

/// Maximises J over the streams' levels. `base` is the network's data with the discrete
/// streams filled in; `search` returns the score of the best network for some data, reading
/// family scores from the shared memo (the data's column versions are the streams' level
/// indices) and returning those it computed. Returns, per stream, the index of the chosen
/// level and the curve of its last round.
pub fn choose(
    base: &DiscreteData,
    streams: &[StreamLevels],
    sweeps: usize,
    search: &Search<'_>,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<(usize, StatesCurve)>, TrainError> {
    let mut at: Vec<usize> = streams.iter().map(|s| s.start).collect();
    let mut curves: Vec<Option<StatesCurve>> = vec![None; streams.len()];
    let mut memo = FamilyMemo::default();
    for _ in 0..sweeps.max(1) {
        let mut changed = false;
        for s in 0..streams.len() {
            if streams[s].levels.len() < 2 && curves[s].is_some() {
                continue;
            }
            let point = |c: usize, memo: &FamilyMemo| {
                if cancelled() {
                    return Err(TrainError::Cancelled);
                }
                let mut choice = at.clone();
                choice[s] = c;
                let data = with_levels(base, streams, &choice);
                let versions = versions(base.vars.len(), streams, &choice);
                let (network, fresh) = search(
                    &data,
                    Shared {
                        memo,
                        versions: &versions,
                    },
                )?;
                let emission: f64 = streams
                    .iter()
                    .zip(&choice)
                    .map(|(st, &i)| st.levels[i].emission)
                    .sum();
                let level = &streams[s].levels[c];
                let point = StatesPoint {
                    k: level.k,
                    criterion: network + emission,
                    network,
                    emission: level.emission,
                    mean_max_weight: level.mean_max_weight,
                };
                Ok((point, fresh))
            };
            // The current level first, alone: its search scores the families the other
            // candidates share, which they then read in parallel.
            let (current, fresh) = point(at[s], &memo)?;
            memo.absorb(fresh);
            let others: Vec<(usize, (StatesPoint, FamilyMemo))> = (0..streams[s].levels.len())
                .filter(|&c| c != at[s])
                .collect::<Vec<_>>()
                .into_par_iter()
                .map(|c| Ok((c, point(c, &memo)?)))
                .collect::<Result<_, TrainError>>()?;
            let mut points = vec![None; streams[s].levels.len()];
            points[at[s]] = Some(current);
            for (c, (p, fresh)) in others {
                points[c] = Some(p);
                memo.absorb(fresh);
            }
            let points: Vec<StatesPoint> = points.into_iter().map(|p| p.expect("scored")).collect();
            // The largest J; ties (within rounding) go to fewer states.
            let top = points
                .iter()
                .map(|p| p.criterion)
                .fold(f64::NEG_INFINITY, f64::max);
            let best = points
                .iter()
                .position(|p| p.criterion >= top - 1e-9 * top.abs().max(1.0))
                .expect("a candidate");
            changed |= best != at[s];
            at[s] = best;
            // The scores of this stream's other levels are of no further use: the memo keeps
            // the families of the data as chosen so far (at 100 streams, keeping every
            // candidate's ran a run out of its 24 GiB).
            memo.retain_versions(&versions(base.vars.len(), streams, &at));
            curves[s] = Some(StatesCurve {
                chosen: streams[s].levels[best].k,
                points,
            });
        }
        if !changed {
            break;
        }
    }
    Ok(at
        .into_iter()
        .zip(curves)
        .map(|(i, c)| (i, c.expect("every stream has a curve")))
        .collect())
}

/// Sets the level of each stream marked in `which`, one at a time in order with the others at
/// `at`, by the question's `criterion`. Among the levels with at least the current (J's)
/// number of states, the one with the largest criterion; ties keep the current level, then go
/// to fewer states. A level of fewer states than J's is taken only when it beats that choice
/// clearly: by more than `coarser_se` standard errors of the sum of the per-row differences
/// (√n times their standard deviation), the largest sum among those that do; `coarser_se = 0`
/// never goes below J's K — there a validation fold's gain is mostly within its noise, and
/// what the states describe of the data is lost (docs/notebook.md, variant D). Returns, per
/// stream, the curve it was set from (`None` for the others and for a stream with one
/// candidate).
pub fn refine(
    base: &DiscreteData,
    streams: &[StreamLevels],
    at: &mut [usize],
    which: &[bool],
    criterion: &Criterion<'_>,
    coarser_se: f64,
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<Option<Vec<TargetPoint>>>, TrainError> {
    let mut curves = vec![None; streams.len()];
    for s in 0..streams.len() {
        let levels = &streams[s].levels;
        let from = levels[at[s]].k;
        let candidates: Vec<usize> = (0..levels.len())
            .filter(|&c| coarser_se > 0.0 || levels[c].k >= from)
            .collect();
        if !which[s] || candidates.len() < 2 {
            continue;
        }
        let rows: Vec<Vec<f64>> = candidates
            .par_iter()
            .map(|&c| {
                if cancelled() {
                    return Err(TrainError::Cancelled);
                }
                let mut choice = at.to_vec();
                choice[s] = c;
                criterion(&with_levels(base, streams, &choice))
            })
            .collect::<Result<_, _>>()?;
        let values: Vec<f64> = rows.iter().map(|r| r.iter().sum()).collect();
        let finer: Vec<usize> = (0..candidates.len())
            .filter(|&i| levels[candidates[i]].k >= from)
            .collect();
        let top = finer
            .iter()
            .map(|&i| values[i])
            .fold(f64::NEG_INFINITY, f64::max);
        let tied = |i: usize| values[i] >= top - 1e-9 * top.abs().max(1.0);
        // The current level is the first of them (the fewest states among them).
        let mut best = if tied(finer[0]) {
            finer[0]
        } else {
            *finer.iter().find(|&&i| tied(i)).expect("a candidate")
        };
        // Beyond the ties' rounding first: levels the network does not read give the same
        // rows up to round-off, whose spread is no noise to measure a gain against.
        let clearly_better = |i: usize| {
            let d: Vec<f64> = rows[i]
                .iter()
                .zip(&rows[best])
                .map(|(a, b)| a - b)
                .collect();
            values[i] > top + 1e-9 * top.abs().max(1.0) && clear_gain(&d, coarser_se)
        };
        if let Some(i) = (0..candidates.len())
            .filter(|&i| levels[candidates[i]].k < from && clearly_better(i))
            .reduce(|a, b| if values[b] > values[a] { b } else { a })
        {
            best = i;
        }
        at[s] = candidates[best];
        curves[s] = Some(
            candidates
                .iter()
                .zip(values)
                .map(|(&c, log_likelihood)| TargetPoint {
                    k: levels[c].k,
                    log_likelihood,
                })
                .collect(),
        );
    }
    Ok(curves)
}

/// Whether per-row differences `d` sum to more than `se` standard errors of their sum
/// (√n · their sample standard deviation); never for fewer than two rows.
fn clear_gain(d: &[f64], se: f64) -> bool {
    let n = d.len();
    if n < 2 {
        return false;
    }
    let sum: f64 = d.iter().sum();
    let mean = sum / n as f64;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    sum > se * (n as f64 * var).sqrt()
}

/// The column versions of the network's data with each stream at its chosen level: a
/// stream's level index (a discrete stream's column never changes: 0).
fn versions(vars: usize, streams: &[StreamLevels], choice: &[usize]) -> Vec<u32> {
    let mut v = vec![0; vars];
    for (st, &i) in streams.iter().zip(choice) {
        v[st.var] = i as u32;
    }
    v
}

/// The network's data with each stream at its chosen level.
pub fn with_levels(
    base: &DiscreteData,
    streams: &[StreamLevels],
    choice: &[usize],
) -> DiscreteData {
    let mut data = base.clone();
    for (st, &i) in streams.iter().zip(choice) {
        let level = &st.levels[i];
        data.vars[st.var] = Variable {
            name: data.vars[st.var].name.clone(),
            states: merged_state_names(level.k),
        };
        data.columns[st.var] = level.hard.clone();
        if let Some(w) = &base.soft[st.var] {
            // Rows unobserved in the base stay unobserved; the others take their level's state.
            let r0 = base.vars[st.var].card();
            let mut soft = vec![0.0; w.len() / r0 * level.k];
            for (row, &k) in level.hard.iter().enumerate() {
                let cell = &mut soft[row * level.k..(row + 1) * level.k];
                if base.unobserved(st.var, row) {
                    cell.fill(1.0 / level.k as f64);
                } else {
                    cell[k as usize] = 1.0;
                }
            }
            data.soft[st.var] = Some(soft);
        }
    }
    data
}

/// The names of K merged states: `s0`, `s1`, ….
pub fn merged_state_names(k: usize) -> Vec<String> {
    (0..k).map(|i| format!("s{i}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bn::score::Score;
    use faer::Mat;

    /// The tests' structure search: exact, BIC, at most one parent; its score.
    fn exact_bic(d: &DiscreteData, _: Shared<'_>) -> Result<(f64, FamilyMemo), TrainError> {
        let opts = crate::bn::exact::ExactOptions {
            score: Score::Bic,
            max_parents: 1,
            blacklist: vec![],
            whitelist: vec![],
        };
        crate::bn::exact::exact_search(d, &opts)
            .map(|r| (r.1, FamilyMemo::default()))
            .map_err(|e| TrainError::Search(e.to_string()))
    }

    /// A stream whose four components are two clusters of two, beside a discrete variable
    /// that is the cluster: J keeps two states (the cluster), neither one (loses what the
    /// variable tells) nor four (blurred states the network has to pay for).
    #[test]
    fn the_criterion_keeps_the_states_the_network_can_use() {
        let n = 400;
        let resp = Mat::from_fn(n, 4, |i, j| {
            let cluster = i % 2;
            if j / 2 == cluster { 0.5 } else { 0.0 }
        });
        let means = Mat::from_fn(4, 1, |j, _| [0.0, 0.1, 10.0, 10.1][j]);
        let h = crate::grouping::Hierarchy::build(
            &[0.25; 4],
            means.as_ref(),
            &vec![vec![1.0]; 4],
            crate::grouping::Merge::Runnalls,
        );
        assert_eq!(h.level(2).of_component, vec![0, 0, 1, 1]);
        let levels: Vec<Level> = (1..=4)
            .map(|k| Level::of(h.level(k), resp.as_ref()))
            .collect();
        assert_eq!(levels[1].mean_max_weight, 1.0);
        assert!((levels[3].mean_max_weight - 0.5).abs() < 1e-12);
        let base = DiscreteData {
            vars: vec![
                Variable {
                    name: "x".into(),
                    states: vec!["s0".into()],
                },
                Variable {
                    name: "c".into(),
                    states: vec!["a".into(), "b".into()],
                },
            ],
            columns: vec![vec![0; n], (0..n).map(|i| (i % 2) as u32).collect()],
            weights: None,
            soft: vec![None, None],
        };
        let streams = [StreamLevels {
            var: 0,
            levels,
            start: 3,
        }];
        let chosen = choose(&base, &streams, 2, &exact_bic, &|| false).unwrap();
        // Hill climbing through the shared memo gives the curve it gives without one: the
        // memo keeps each level's families apart.
        let climb = |d: &DiscreteData, shared: Option<Shared<'_>>| {
            let opts = crate::bn::search::SearchOptions::new(Score::Bic);
            let (r, fresh) = crate::bn::search::hill_climb_shared(d, &opts, shared).unwrap();
            Ok((r.score, fresh))
        };
        let shared = choose(&base, &streams, 2, &|d, s| climb(d, Some(s)), &|| false).unwrap();
        let alone = choose(&base, &streams, 2, &|d, _| climb(d, None), &|| false).unwrap();
        assert_eq!(shared, alone);
        assert_eq!(shared[0].1.points, chosen[0].1.points);
        let (i, curve) = &chosen[0];
        assert_eq!((*i, curve.chosen), (1, 2), "{curve:?}");
        let j: Vec<f64> = curve.points.iter().map(|p| p.criterion).collect();
        assert!(j[1] > j[0] && j[1] > j[2] && j[1] > j[3], "{j:?}");
        // Two states that are the cluster: J = the network's BIC + the emission, by hand.
        let ln_n = (n as f64).ln();
        let emission = n as f64 * 2f64.ln() - 0.5 * ln_n * 2.0;
        let network = -(n as f64) * 2f64.ln() - 0.5 * ln_n * 3.0;
        assert!((j[1] - (network + emission)).abs() < 1e-9, "{}", j[1]);
    }

    /// The rule of [`Emission::Gaussian`], written before it was measured: a stream alone
    /// (nothing else to tell) whose latent means are four clusters, each two components,
    /// gets the four clusters as its states — the states describe the data. The mixture's
    /// emission cannot tell one state from four there (J is flat: ln p(x) does not depend
    /// on K, and the clusters do not blur), and eight (halves of a cluster) cost more.
    #[test]
    fn a_gaussian_emission_keeps_the_clusters_of_a_stream_alone() {
        let n = 400;
        let latent = Mat::from_fn(n, 1, |i, _| 10.0 * (i % 4) as f64 + (i as f64).sin());
        let resp = Mat::from_fn(n, 8, |i, j| if j / 2 == i % 4 { 0.5 } else { 0.0 });
        let means = Mat::from_fn(8, 1, |j, _| 10.0 * (j / 2) as f64 + 0.1 * (j % 2) as f64);
        let h = crate::grouping::Hierarchy::build(
            &[0.125; 8],
            means.as_ref(),
            &vec![vec![1.0]; 8],
            crate::grouping::Merge::Runnalls,
        );
        let base = DiscreteData {
            vars: vec![Variable {
                name: "x".into(),
                states: vec!["s0".into()],
            }],
            columns: vec![vec![0; n]],
            weights: None,
            soft: vec![None],
        };
        let curve = |emission: Emission| {
            let levels: Vec<Level> = [1, 2, 4, 8]
                .iter()
                .map(|&k| Level::merged(h.level(k), resp.as_ref(), latent.as_ref(), emission))
                .collect();
            let streams = [StreamLevels {
                var: 0,
                levels,
                start: 0,
            }];
            choose(&base, &streams, 2, &exact_bic, &|| false).unwrap()[0]
                .1
                .clone()
        };
        let gaussian = curve(Emission::Gaussian);
        assert_eq!(gaussian.chosen, 4, "{gaussian:?}");
        let mixture = curve(Emission::Mixture);
        let j: Vec<f64> = mixture.points.iter().map(|p| p.criterion).collect();
        assert!((j[0] - j[2]).abs() < 1e-6 * j[0].abs().max(1.0), "{j:?}");
        assert!(j[3] < j[2], "{j:?}");
        // Friedman & Goldszmidt's emission (a row is one of its state's rows): N Ĥ(s) cancels
        // the network's −N Ĥ(s), so a stream alone pays BIC's ½ ln N a state and no more,
        // J = −½ ln N (K − 1) at every K, and keeps one state.
        let rows = curve(Emission::Rows);
        let half_ln_n = 0.5 * (n as f64).ln();
        for (p, k) in rows.points.iter().zip([1.0, 2.0, 4.0, 8.0]) {
            let want = -half_ln_n * (k - 1.0);
            assert!((p.criterion - want).abs() < 1e-9, "{rows:?}");
        }
        assert_eq!(rows.chosen, 1);
        // The default for a one-dimensional latent space is the rows' emission.
        assert_eq!(curve(Emission::Auto), rows);
    }

    fn level(k: usize, hard: Vec<u32>) -> Level {
        Level {
            k,
            hard,
            emission: 0.0,
            mean_max_weight: 1.0,
        }
    }

    /// The target `c` is stream x's cluster (x's two states; its four states split each
    /// cluster in two). Refining x from one state by the held-out ln p(c | x, z, w) takes the
    /// two states: one tells nothing, four tell the same at twice the parameters. A stream
    /// whose levels all give the same columns (z) is a tie and keeps its level, and a stream
    /// that is not marked (y) is left alone. Below J's K: a stream at four states of blocks of
    /// rows (w), which tell nothing of c at two states either, keeps its four; so does a stream
    /// (v) whose two states tell c as well as its four, the fold's rows differing by 1e-5 nats
    /// of either sign, and one whose two states' rows are its four's up to round-off. A stream
    /// (u) whose two clusters tell c where its 32 states cost more than they tell keeps the 32
    /// when the question refines upward only (`coarser_se = 0`) and takes the two when their
    /// fold likelihood is clearly better (`coarser_se = 2`), row by row.
    #[test]
    fn refine_takes_the_states_that_tell_the_target_and_keeps_ties() {
        let n = 500;
        let c: Vec<u32> = (0..n).map(|i| (i % 2) as u32).collect();
        let var = |name: &str, k: usize| Variable {
            name: name.into(),
            states: merged_state_names(k),
        };
        let base = DiscreteData {
            vars: vec![
                var("x", 1),
                var("y", 1),
                var("z", 1),
                var("w", 1),
                var("c", 2),
            ],
            columns: vec![vec![0; n], vec![0; n], vec![0; n], vec![0; n], c.clone()],
            weights: None,
            soft: vec![None; 5],
        };
        let fours: Vec<u32> = (0..n).map(|i| (i % 4) as u32).collect();
        // w's states are blocks of rows, which tell nothing of c.
        let halves: Vec<u32> = (0..n).map(|i| (2 * i / n) as u32).collect();
        let quarters: Vec<u32> = (0..n).map(|i| (4 * i / n) as u32).collect();
        let streams = [
            StreamLevels {
                var: 0,
                levels: vec![level(1, vec![0; n]), level(2, c.clone()), level(4, fours)],
                start: 0,
            },
            StreamLevels {
                var: 1,
                levels: vec![level(1, vec![0; n]), level(2, c.clone())],
                start: 0,
            },
            StreamLevels {
                var: 2,
                levels: vec![level(2, vec![0; n]), level(3, vec![0; n])],
                start: 0,
            },
            StreamLevels {
                var: 3,
                levels: vec![level(2, halves), level(4, quarters)],
                start: 1,
            },
        ];
        let config = super::super::config::PipelineConfig::default();
        let criterion = |d: &DiscreteData| {
            super::super::selection::held_out_conditional(&config, d, Score::Bic, 4, &[0, 1, 2, 3])
        };
        let refined = |coarser_se: f64| {
            let mut at = vec![0, 0, 0, 1];
            let curves = refine(
                &base,
                &streams,
                &mut at,
                &[true, false, true, true],
                &criterion,
                coarser_se,
                &|| false,
            )
            .unwrap();
            (at, curves)
        };
        let (at, curves) = refined(0.0);
        assert_eq!(at, vec![1, 0, 0, 1]);
        assert!(curves[1].is_none() && curves[3].is_none());
        let (below, below_curves) = refined(2.0);
        assert_eq!(below, at);
        assert_eq!(below_curves[0], curves[0]);
        let w: Vec<usize> = below_curves[3]
            .as_ref()
            .unwrap()
            .iter()
            .map(|p| p.k)
            .collect();
        assert_eq!(w, vec![2, 4]);
        let x = curves[0].as_ref().unwrap();
        assert_eq!(x.iter().map(|p| p.k).collect::<Vec<_>>(), vec![1, 2, 4]);
        let x: Vec<f64> = x.iter().map(|p| p.log_likelihood).collect();
        // Each point is the criterion on the data at that level, the others at their choice.
        let at_four = with_levels(&base, &streams, &[2, 0, 0, 1]);
        assert_eq!(x[2], criterion(&at_four).unwrap().iter().sum::<f64>());
        assert!(x[1] > x[2] && x[2] > x[0], "{x:?}");
        let z = curves[2].as_ref().unwrap();
        assert_eq!(z[0].log_likelihood, z[1].log_likelihood);
        // A stream v at four states that tell c, whose two states tell it as well at fewer
        // parameters (a better fold likelihood): it keeps its four.
        let fours: Vec<u32> = (0..n).map(|i| (i % 4) as u32).collect();
        let base = DiscreteData {
            vars: vec![var("v", 1), var("c", 2)],
            columns: vec![vec![0; n], c.clone()],
            weights: None,
            soft: vec![None; 2],
        };
        let streams = [StreamLevels {
            var: 0,
            levels: vec![level(2, c.clone()), level(4, fours)],
            start: 1,
        }];
        let criterion = |d: &DiscreteData| {
            super::super::selection::held_out_conditional(&config, d, Score::Bic, 1, &[0])
        };
        let sum = |at: usize| -> f64 {
            let rows = criterion(&with_levels(&base, &streams, &[at])).unwrap();
            rows.iter().sum()
        };
        let (two, four) = (sum(0), sum(1));
        assert!(two > four, "{two} {four}");
        let mut at = vec![1];
        let curves = refine(&base, &streams, &mut at, &[true], &criterion, 0.0, &|| {
            false
        })
        .unwrap();
        assert_eq!(at, vec![1]);
        assert!(curves[0].is_none());
        // Below J's K the gain must be clear: the two states' is a few 1e-5 nats a row of
        // either sign, so v keeps its four.
        let curves = refine(&base, &streams, &mut at, &[true], &criterion, 2.0, &|| {
            false
        })
        .unwrap();
        assert_eq!(at, vec![1]);
        let v: Vec<(usize, f64)> = curves[0]
            .as_ref()
            .unwrap()
            .iter()
            .map(|p| (p.k, p.log_likelihood))
            .collect();
        assert_eq!(v, vec![(2, two), (4, four)]);
        // A stream u whose two clusters tell c (the same in 65 % of rows), at J's 32 states
        // (each cluster cut in 16 at random): BIC's price for 31 more parameters is above what
        // 1 600 rows gain from them, so the network at 32 states does not read u and the fold
        // gains ~0.046 nats a row (about three standard errors over 400 rows) at two. Upward
        // only keeps the 32; by a clear gain, the two.
        let n = 2000;
        let mut x: u64 = 7;
        let mut next = |m: u64| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 33) % m) as u32
        };
        let (mut a, mut c, mut u) = (vec![], vec![], vec![]);
        for _ in 0..n {
            let cluster = next(2);
            a.push(cluster);
            c.push(if next(100) < 65 { cluster } else { 1 - cluster });
            u.push(16 * cluster + next(16));
        }
        let base = DiscreteData {
            vars: vec![var("u", 1), var("c", 2)],
            columns: vec![vec![0; n], c],
            weights: None,
            soft: vec![None; 2],
        };
        let streams = [StreamLevels {
            var: 0,
            levels: vec![level(2, a), level(32, u)],
            start: 1,
        }];
        let criterion = |d: &DiscreteData| {
            super::super::selection::held_out_conditional(&config, d, Score::Bic, 1, &[0])
        };
        // Round-off is no gain: rows 1e-15 above the four states' at two, every one of them.
        let rounding = |d: &DiscreteData| -> Result<Vec<f64>, TrainError> {
            let above = if d.vars[0].card() == 2 { 1e-15 } else { 0.0 };
            Ok(vec![-0.5 + above; 100])
        };
        let mut at = vec![1];
        refine(&base, &streams, &mut at, &[true], &rounding, 2.0, &|| false).unwrap();
        assert_eq!(at, vec![1]);
        for (coarser_se, want) in [(0.0, 1), (2.0, 0)] {
            let mut at = vec![1];
            let curves = refine(
                &base,
                &streams,
                &mut at,
                &[true],
                &criterion,
                coarser_se,
                &|| false,
            )
            .unwrap();
            let points: Vec<(usize, f64)> = curves[0].as_ref().map_or(vec![], |c| {
                c.iter().map(|p| (p.k, p.log_likelihood)).collect()
            });
            assert_eq!(at, vec![want], "coarser_se {coarser_se}: {points:?}");
        }
    }
}
