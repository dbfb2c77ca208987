//! Exact structure search by dynamic programming over variable subsets (Silander & Myllymäki
//! 2006): the DAG of globally maximal decomposable score, for up to [`MAX_VARS`] variables.
//!
//! 1. For each variable v and each candidate parent set S (within the parent limit, without
//!    forbidden parents, with all required ones) the family score s(v, S).
//! 2. bps(v, C): the best parent set inside each C ⊆ V∖{v}, by bps(v, C) = max(s(v, C),
//!    max_{c ∈ C} bps(v, C∖{c})).
//! 3. Best sink order: best(W) = max_{v ∈ W} best(W∖{v}) + bps(v, W∖{v}).
//!
//! Time and memory grow as n·2ⁿ⁻¹; 20 variables take about half a million family scores at
//! the default parent limit of 3 and 80 MiB of tables.

use super::data::DiscreteData;
use super::score::Score;
use super::search::{FamilyMemo, SearchError, Shared};
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Largest number of variables exact search accepts.
pub const MAX_VARS: usize = 20;

/// Why exact search cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExactError {
    #[error("exact search handles at most {MAX_VARS} variables, the data has {0}")]
    TooMany(usize),
    #[error(transparent)]
    Constraint(#[from] SearchError),
    #[error("no DAG satisfies the required and forbidden edges with the parent limit")]
    Infeasible,
}

/// Options: score, parent limit, forbidden and required edges.
#[derive(Clone, Debug)]
pub struct ExactOptions {
    pub score: Score,
    pub max_parents: usize,
    pub blacklist: Vec<(usize, usize)>,
    pub whitelist: Vec<(usize, usize)>,
}

/// The optimal DAG (parent lists, sorted) and its score.
pub fn exact_search(
    data: &DiscreteData,
    opts: &ExactOptions,
) -> Result<(Vec<Vec<usize>>, f64), ExactError> {
    exact_search_shared(data, opts, None).map(|(p, s, _)| (p, s))
}

/// [`exact_search`] reading family scores from `shared` (those of the same columns at the
/// same versions, from earlier searches over data that differ in some columns) and returning
/// the ones it computed: a search after one column changed scores only the families that
/// hold it.
pub fn exact_search_shared(
    data: &DiscreteData,
    opts: &ExactOptions,
    shared: Option<Shared<'_>>,
) -> Result<(Vec<Vec<usize>>, f64, FamilyMemo), ExactError> {
    let n = data.vars.len();
    if n > MAX_VARS {
        return Err(ExactError::TooMany(n));
    }
    if let Some(&(u, v)) = opts.whitelist.iter().find(|e| opts.blacklist.contains(e)) {
        return Err(
            SearchError::Conflict(data.vars[u].name.clone(), data.vars[v].name.clone()).into(),
        );
    }
    let full = 1usize << n;
    // For v, candidate sets are masks over the other n−1 variables, packed to n−1 bits.
    let others = |v: usize| -> Vec<usize> { (0..n).filter(|&u| u != v).collect() };
    let bps: Vec<(Vec<f64>, Vec<u32>, FamilyMemo)> = (0..n)
        .into_par_iter()
        .map(|v| {
            let mut fresh = FamilyMemo::default();
            let oth = others(v);
            let m = oth.len();
            let forbidden: u32 = oth
                .iter()
                .enumerate()
                .filter(|(_, u)| opts.blacklist.contains(&(**u, v)))
                .fold(0, |acc, (i, _)| acc | (1 << i));
            let required: u32 = oth
                .iter()
                .enumerate()
                .filter(|(_, u)| opts.whitelist.contains(&(**u, v)))
                .fold(0, |acc, (i, _)| acc | (1 << i));
            let eligible = |c: u32| {
                c.count_ones() as usize <= opts.max_parents
                    && c & forbidden == 0
                    && c & required == required
            };
            let family = family_scores(data, opts, shared, v, &oth, eligible, &mut fresh);
            let mut best = vec![f64::NEG_INFINITY; 1 << m];
            let mut arg = vec![u32::MAX; 1 << m];
            for c in 0..(1u32 << m) {
                if eligible(c) {
                    best[c as usize] = family[c as usize];
                    arg[c as usize] = c;
                }
                for i in 0..m {
                    if c >> i & 1 == 1 {
                        let sub = (c & !(1 << i)) as usize;
                        if best[sub] > best[c as usize] {
                            best[c as usize] = best[sub];
                            arg[c as usize] = arg[sub];
                        }
                    }
                }
            }
            (best, arg, fresh)
        })
        .collect();
    let mut fresh = FamilyMemo::default();
    let bps: Vec<(Vec<f64>, Vec<u32>)> = bps
        .into_iter()
        .map(|(best, arg, f)| {
            fresh.absorb(f);
            (best, arg)
        })
        .collect();
    // Pack W∖{v} (a mask over all n) into v's n−1 bit space.
    let pack = |v: usize, w: usize| -> usize {
        let low = w & ((1 << v) - 1);
        let high = (w >> (v + 1)) << v;
        low | high
    };
    let mut best = vec![f64::NEG_INFINITY; full];
    let mut sink = vec![usize::MAX; full];
    best[0] = 0.0;
    for w in 1..full {
        for (v, (table, _)) in bps.iter().enumerate() {
            if w >> v & 1 == 1 {
                let rest = w & !(1 << v);
                let s = best[rest] + table[pack(v, rest)];
                if s > best[w] {
                    best[w] = s;
                    sink[w] = v;
                }
            }
        }
    }
    if best[full - 1] == f64::NEG_INFINITY {
        return Err(ExactError::Infeasible);
    }
    let mut parents = vec![Vec::new(); n];
    let mut w = full - 1;
    while w != 0 {
        let v = sink[w];
        let rest = w & !(1 << v);
        let c = bps[v].1[pack(v, rest)];
        let oth = others(v);
        parents[v] = (0..oth.len())
            .filter(|i| c >> i & 1 == 1)
            .map(|i| oth[i])
            .collect();
        w = rest;
    }
    Ok((parents, best[full - 1], fresh))
}

/// Step 1 for child `v`: s(v, S) of every `eligible` candidate set S (a mask over `oth`, the
/// other variables in order; −∞ elsewhere), read from `shared` where it holds them and
/// recorded in `fresh` where computed. The sets are counted in groups sharing all members but
/// the last: the others' configurations are formed once per group, then each set is one pass
/// over the rows ([`DiscreteData::counts_extended`], the counts
/// [`DiscreteData::family_counts`] gives, so the same scores), and the total weight is summed
/// once.
fn family_scores(
    data: &DiscreteData,
    opts: &ExactOptions,
    shared: Option<Shared<'_>>,
    v: usize,
    oth: &[usize],
    eligible: impl Fn(u32) -> bool,
    fresh: &mut FamilyMemo,
) -> Vec<f64> {
    let m = oth.len();
    let parents_of =
        |c: u32| -> Vec<usize> { (0..m).filter(|i| c >> i & 1 == 1).map(|i| oth[i]).collect() };
    let (r, total) = (data.vars[v].card(), data.total_weight());
    let cards = |ps: &[usize]| -> Vec<usize> { ps.iter().map(|&p| data.vars[p].card()).collect() };
    let mut family = vec![f64::NEG_INFINITY; 1 << m];
    let mut record = |c: u32, ps: &[usize], f: f64, family: &mut [f64]| {
        if let Some(s) = shared {
            fresh.insert(v, ps, s.versions, f);
        }
        family[c as usize] = f;
    };
    // The sets to compute, by the set without its last member.
    let mut groups: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for c in (0..(1u32 << m)).filter(|&c| eligible(c)) {
        let ps = parents_of(c);
        if let Some(held) = shared.and_then(|s| s.memo.get(v, &ps, s.versions)) {
            family[c as usize] = held;
        } else if c == 0 {
            let f = opts
                .score
                .family_from_counts(&data.family_counts(v, &[]), &[], r, total);
            record(0, &ps, f, &mut family);
        } else {
            let last = 1 << (31 - c.leading_zeros());
            groups.entry(c & !last).or_default().push(c);
        }
    }
    for (rest, sets) in groups {
        let base = parents_of(rest);
        let mut members = base.clone();
        members.push(v);
        let rows = (!data.any_soft(&members)).then(|| data.family_rows(v, &base));
        for c in sets {
            let ps = parents_of(c);
            let last = *ps.last().expect("a set of one member or more");
            let counts = match &rows {
                Some(rows) if !data.any_soft(&[last]) => data.counts_extended(rows, last),
                _ => data.family_counts(v, &ps),
            };
            let f = opts
                .score
                .family_from_counts(&counts, &cards(&ps), r, total);
            record(c, &ps, f, &mut family);
        }
    }
    family
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bn::search::{SearchOptions, hill_climb};

    /// Every DAG over n ≤ 4 variables, by brute force.
    fn brute_force_best(data: &DiscreteData, score: Score, max_parents: usize) -> f64 {
        let n = data.vars.len();
        let pairs: Vec<(usize, usize)> = (0..n)
            .flat_map(|a| (0..n).map(move |b| (a, b)))
            .filter(|(a, b)| a != b)
            .collect();
        let mut best = f64::NEG_INFINITY;
        for mask in 0u64..(1 << pairs.len()) {
            let mut parents = vec![Vec::new(); n];
            for (i, &(a, b)) in pairs.iter().enumerate() {
                if mask >> i & 1 == 1 {
                    parents[b].push(a);
                }
            }
            if parents.iter().any(|p| p.len() > max_parents)
                || crate::bn::network::topological_order(&parents).is_err()
            {
                continue;
            }
            best = best.max(score.dag(data, &parents));
        }
        best
    }

    fn random_data(seed: u64, n: usize, rows: usize) -> DiscreteData {
        let mut x = seed
            .wrapping_mul(2862933555777941757)
            .wrapping_add(3037000493);
        let mut r = move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) as f64 / (1u64 << 31) as f64
        };
        let header: Vec<String> = (0..n).map(|i| format!("v{i}")).collect();
        let mut text = header.join(",") + "\n";
        for _ in 0..rows {
            let mut row: Vec<u8> = Vec::new();
            for i in 0..n {
                let base = if i > 0 && r() < 0.7 {
                    row[i - 1]
                } else {
                    (r() * 3.0) as u8
                };
                row.push(if i > 1 && r() < 0.3 {
                    (base + row[i - 2]) % 3
                } else {
                    base
                });
            }
            text += &(row
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(",")
                + "\n");
        }
        DiscreteData::parse_csv(&text, "random.csv").unwrap()
    }

    #[test]
    fn equals_brute_force_and_is_never_below_hill_climbing() {
        for seed in 0..4 {
            let data = random_data(seed, 4, 300);
            for score in [Score::Bic, Score::Bdeu(10.0), Score::K2] {
                let opts = ExactOptions {
                    score,
                    max_parents: 3,
                    blacklist: vec![],
                    whitelist: vec![],
                };
                let (parents, s) = exact_search(&data, &opts).unwrap();
                assert!((s - score.dag(&data, &parents)).abs() < 1e-9);
                let bf = brute_force_best(&data, score, 3);
                assert!(
                    (s - bf).abs() < 1e-9,
                    "seed {seed} {score}: exact {s} brute force {bf}"
                );
                let hc = hill_climb(&data, &SearchOptions::new(score)).unwrap();
                assert!(s >= hc.score - 1e-9);
            }
        }
    }

    /// A search reading an earlier search's family scores, on data where one column changed
    /// (its version bumped), finds what a fresh search finds, and scores only the families
    /// that hold the changed column.
    #[test]
    fn a_shared_memo_changes_nothing_but_the_work() {
        let (a, b) = (random_data(3, 5, 300), random_data(4, 5, 300));
        let mut changed = a.clone();
        changed.columns[2] = b.columns[2].clone();
        changed.vars[2] = b.vars[2].clone();
        let opts = ExactOptions {
            score: Score::BicTree,
            max_parents: 2,
            blacklist: vec![],
            whitelist: vec![],
        };
        let (v0, v1) = ([0u32; 5], [0, 0, 1, 0, 0]);
        let empty = FamilyMemo::default();
        let start = Shared {
            memo: &empty,
            versions: &v0,
        };
        let (_, _, memo) = exact_search_shared(&a, &opts, Some(start)).unwrap();
        // 5 children × (1 + 4 + 6) parent sets of at most two.
        assert_eq!(memo.len(), 55);
        let (p, sc, fresh) = exact_search_shared(
            &changed,
            &opts,
            Some(Shared {
                memo: &memo,
                versions: &v1,
            }),
        )
        .unwrap();
        let (p0, s0) = exact_search(&changed, &opts).unwrap();
        assert_eq!((p, sc), (p0, s0));
        // Families holding column 2: its own 11, and 4 children × (1 + 3) sets naming it.
        assert_eq!(fresh.len(), 11 + 16);
    }

    #[test]
    fn respects_constraints() {
        let data = random_data(9, 5, 300);
        let opts = ExactOptions {
            score: Score::Bic,
            max_parents: 1,
            blacklist: vec![(0, 1), (1, 0)],
            whitelist: vec![(4, 3)],
        };
        let (parents, _) = exact_search(&data, &opts).unwrap();
        assert!(parents.iter().all(|p| p.len() <= 1));
        assert!(!parents[1].contains(&0) && !parents[0].contains(&1));
        assert_eq!(parents[3], vec![4]);
    }
}
