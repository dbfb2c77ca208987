//! Score-based structure search: greedy hill climbing with a tabu list (as pgmpy's
//! `HillClimbSearch`), random restarts, independent chains run in parallel (the best kept), and
//! the constraints users need (maximum number of parents, forbidden edges, required edges, a
//! starting DAG).
//!
//! Each step evaluates every legal single-edge addition, removal and reversal and takes the best
//! if it improves the score by more than `epsilon`. Scores are decomposable, so a move changes
//! one or two families; family scores are cached, and the ones a step needs that are not cached
//! yet are computed in parallel. The inverse of every move taken goes on the tabu list, so the
//! search does not undo its recent steps. With `escape = 0` no move that lowers the score is
//! ever taken (pgmpy's `HillClimbSearch`); with `escape = k`, at a local optimum the climb goes
//! on with the best move the tabu list allows even if it lowers the score, until k steps in a
//! row have not found a better DAG than the best so far, and returns the best (bnlearn's `tabu`
//! with `max.tabu = k`).
//!
//! Searches on data sets that differ only in some columns (the states' criterion of
//! `pipeline::state_count` runs one per candidate discretisation of each stream) share their family
//! scores through a [`FamilyMemo`]: a family is scored once per version of its members' columns.
//!
//! Whitelisted edges follow bnlearn: they are required — present from the start and never
//! removed or reversed. Blacklisted edges are never added.

use super::data::DiscreteData;
use super::score::Score;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::collections::VecDeque;

/// Options of the search.
#[derive(Clone, Debug)]
pub struct SearchOptions {
    pub score: Score,
    pub max_parents: Option<usize>,
    /// Length of the tabu list (pgmpy's default 100).
    pub tabu: usize,
    /// Stop when the best move improves the score by less than this (pgmpy's 1e-4).
    pub epsilon: f64,
    /// Steps without a better DAG than the best so far that a climb may take past a local
    /// optimum, each the best move the tabu list allows (bnlearn's `max.tabu`; 0: pgmpy's
    /// climb, which stops at the first local optimum).
    pub escape: usize,
    pub max_iters: usize,
    /// Edges (from, to) that may not be added.
    pub blacklist: Vec<(usize, usize)>,
    /// Edges (from, to) that must be present.
    pub whitelist: Vec<(usize, usize)>,
    /// Starting DAG as parent lists (empty graph when absent).
    pub start: Option<Vec<Vec<usize>>>,
    /// Random restarts after the first climb: each perturbs the best DAG found by random moves
    /// and climbs again.
    pub restarts: usize,
    /// Independent searches run in parallel, each with its own tie-break order and restarts
    /// (chain c is seeded from `seed` and c; chain 0 is the search `chains = 1` runs); the best
    /// DAG found by any is kept.
    pub chains: usize,
    /// Seed of tie-breaking between equally good moves and of the restarts.
    pub seed: u64,
}

impl SearchOptions {
    /// Defaults for `score`: no parent limit, tabu 100, epsilon 1e-4, no escape from local
    /// optima, no restarts, one chain (pgmpy's search).
    pub fn new(score: Score) -> Self {
        Self {
            score,
            max_parents: None,
            tabu: 100,
            epsilon: 1e-4,
            escape: 0,
            max_iters: 1_000_000,
            blacklist: Vec::new(),
            whitelist: Vec::new(),
            start: None,
            restarts: 0,
            chains: 1,
            seed: 0,
        }
    }
}

/// Why a search could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    #[error("the starting DAG has a cycle")]
    CyclicStart,
    #[error("the required edges form a cycle")]
    CyclicWhitelist,
    #[error("edge {0} → {1} is both required and forbidden")]
    Conflict(String, String),
    #[error("'{0}' would need more than the maximum number of parents to hold its required edges")]
    TooManyRequired(String),
}

/// The result of a search.
#[derive(Clone, Debug)]
pub struct SearchResult {
    pub parents: Vec<Vec<usize>>,
    pub score: f64,
    /// Moves taken in the best climb.
    pub steps: usize,
    /// Family scores computed.
    pub families_scored: usize,
}

/// A single-edge move.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Move {
    Add(usize, usize),
    Remove(usize, usize),
    Reverse(usize, usize),
}

impl Move {
    fn inverse(self) -> Move {
        match self {
            Move::Add(u, v) => Move::Remove(u, v),
            Move::Remove(u, v) => Move::Add(u, v),
            Move::Reverse(u, v) => Move::Reverse(v, u),
        }
    }
}

/// A fixed random priority per ordered pair of variables, for breaking ties between moves.
struct Priority {
    n: usize,
    pair: Vec<u32>,
    /// Gains within this relative distance of each other are ties.
    tie: f64,
}

impl Priority {
    fn new(n: usize, rng: &mut StdRng, tie: f64) -> Self {
        Self {
            n,
            pair: (0..n * n).map(|_| rng.random()).collect(),
            tie,
        }
    }

    /// Larger wins: the kind first (add > remove > reverse), then the pair.
    fn rank(&self, m: Move) -> (u8, u32) {
        match m {
            Move::Add(u, v) => (2, self.pair[u * self.n + v]),
            Move::Remove(u, v) => (1, self.pair[u * self.n + v]),
            Move::Reverse(u, v) => (0, self.pair[u * self.n + v]),
        }
    }
}

/// Family scores kept across searches on data sets whose columns are versioned: the score of
/// a family is stored under its child, its sorted parents and the version of each member's
/// column, so a search on data whose columns carry the same versions reuses it. The caller
/// keeps the versions honest: equal versions of a variable mean equal columns, and one memo
/// serves one score.
#[derive(Clone, Debug, Default)]
pub struct FamilyMemo {
    map: HashMap<Vec<u64>, f64>,
}

impl FamilyMemo {
    /// The key of a family: child first, then the sorted parents, each packed with its column's
    /// version.
    fn key(child: usize, sorted_parents: &[usize], versions: &[u32]) -> Vec<u64> {
        std::iter::once(child)
            .chain(sorted_parents.iter().copied())
            .map(|v| (v as u64) << 32 | u64::from(versions[v]))
            .collect()
    }

    /// The score of a family (parents sorted) at these column versions, when held.
    pub(super) fn get(
        &self,
        child: usize,
        sorted_parents: &[usize],
        versions: &[u32],
    ) -> Option<f64> {
        self.map
            .get(&Self::key(child, sorted_parents, versions))
            .copied()
    }

    /// Holds a family's score (parents sorted) at these column versions.
    pub(super) fn insert(
        &mut self,
        child: usize,
        sorted_parents: &[usize],
        versions: &[u32],
        score: f64,
    ) {
        self.map
            .insert(Self::key(child, sorted_parents, versions), score);
    }

    /// Family scores held.
    pub fn len(&self) -> usize {
        self.map.len()
    }

    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    /// Adds the scores of `other` (a later search's new families).
    pub fn absorb(&mut self, other: FamilyMemo) {
        self.map.extend(other.map);
    }

    /// Keeps only the families whose every member's column is at its version in `versions`:
    /// a caller that has moved on from a column's other versions drops their scores, so the
    /// memo holds one data set's families, not every candidate's ever tried.
    pub fn retain_versions(&mut self, versions: &[u32]) {
        self.map.retain(|key, _| {
            key.iter()
                .all(|&k| (k & 0xffff_ffff) as u32 == versions[(k >> 32) as usize])
        });
    }
}

/// A search's shared scores: the memo and the versions of this data's columns.
#[derive(Clone, Copy)]
pub struct Shared<'a> {
    pub memo: &'a FamilyMemo,
    pub versions: &'a [u32],
}

/// A family: (child, sorted parents).
type Family = (usize, Vec<usize>);

/// A family's score, and whether this chain computed it (rather than read it from the memo).
type Scored = (f64, bool);

/// Family-score cache of one chain, backed by the shared memo.
struct Cache<'a> {
    data: &'a DiscreteData,
    score: Score,
    shared: Option<Shared<'a>>,
    map: HashMap<Family, Scored>,
}

impl Cache<'_> {
    fn key(child: usize, parents: &[usize]) -> Family {
        let mut p = parents.to_vec();
        p.sort_unstable();
        (child, p)
    }

    /// Whether the family is known, copying it from the shared memo when it is there.
    fn known(&mut self, k: &Family) -> bool {
        if self.map.contains_key(k) {
            return true;
        }
        let held = self
            .shared
            .and_then(|s| s.memo.map.get(&FamilyMemo::key(k.0, &k.1, s.versions)));
        if let Some(&v) = held {
            self.map.insert(k.clone(), (v, false));
        }
        held.is_some()
    }

    /// Scores every missing family in parallel.
    fn fill(&mut self, keys: Vec<Family>) {
        let missing: Vec<Family> = keys
            .into_iter()
            .collect::<HashSet<_>>()
            .into_iter()
            .filter(|k| !self.known(k))
            .collect();
        let (data, score) = (self.data, self.score);
        let scored: Vec<(Family, Scored)> = missing
            .into_par_iter()
            .map(|k| {
                let s = score.family(data, k.0, &k.1);
                (k, (s, true))
            })
            .collect();
        self.map.extend(scored);
    }

    /// Scores every family one edge away from (x, pa): pa + u for each candidate u (in one pass
    /// per u over the rows, from pa's configuration indices computed once) and pa − u for each
    /// u in pa.
    fn fill_column(&mut self, x: usize, pa: &[usize]) {
        let n = self.data.vars.len();
        let mut adds = Vec::new();
        for u in (0..n).filter(|&u| u != x && !pa.contains(&u)) {
            let mut p = pa.to_vec();
            p.push(u);
            if !self.known(&Self::key(x, &p)) {
                adds.push(u);
            }
        }
        let mut fam: Vec<usize> = pa.to_vec();
        fam.push(x);
        let counted = !self.data.any_soft(&fam) && !self.data.any_soft(&adds);
        if !adds.is_empty() && counted {
            let (data, score) = (self.data, self.score);
            let rows = data.family_rows(x, pa);
            let (r, total) = (data.vars[x].card(), data.total_weight());
            let cards: Vec<usize> = pa.iter().map(|&p| data.vars[p].card()).collect();
            let scored: Vec<(Family, Scored)> = adds
                .par_iter()
                .map(|&u| {
                    let counts = data.counts_extended(&rows, u);
                    let mut p = pa.to_vec();
                    p.push(u);
                    let mut c = cards.clone();
                    c.push(data.vars[u].card());
                    (
                        Self::key(x, &p),
                        (score.family_from_counts(&counts, &c, r, total), true),
                    )
                })
                .collect();
            self.map.extend(scored);
        }
        // Removals, and additions on soft data, the general way (additions already known or
        // counted above are not looked up again).
        let mut rest: Vec<Family> = pa
            .iter()
            .map(|&u| {
                let p: Vec<usize> = pa.iter().copied().filter(|&y| y != u).collect();
                Self::key(x, &p)
            })
            .collect();
        if !counted {
            rest.extend(adds.iter().map(|&u| {
                let mut p = pa.to_vec();
                p.push(u);
                Self::key(x, &p)
            }));
        }
        self.fill(rest);
    }

    /// Scores every one-parent family among the parentless hard variables `vars`, both
    /// directions of a pair from one pass over the rows: the counts of u | v are those of v | u
    /// transposed.
    fn fill_pairs(&mut self, vars: &[usize]) {
        let data = self.data;
        let vars: Vec<usize> = vars
            .iter()
            .copied()
            .filter(|&v| !data.any_soft(&[v]))
            .collect();
        let pairs: Vec<(usize, usize)> = vars
            .iter()
            .enumerate()
            .flat_map(|(i, &a)| vars[i + 1..].iter().map(move |&b| (a, b)))
            .filter(|&(a, b)| !self.known(&(a, vec![b])) || !self.known(&(b, vec![a])))
            .collect();
        let (score, total) = (self.score, data.total_weight());
        let scored: Vec<[(Family, Scored); 2]> = pairs
            .into_par_iter()
            .map(|(a, b)| {
                let (ra, rb) = (data.vars[a].card(), data.vars[b].card());
                let a_given_b = data.counts_extended(&data.family_rows(a, &[]), b);
                let b_given_a: Vec<f64> = (0..ra * rb)
                    .map(|k| a_given_b[(k % rb) * ra + k / rb])
                    .collect();
                [
                    (
                        (a, vec![b]),
                        (score.family_from_counts(&a_given_b, &[rb], ra, total), true),
                    ),
                    (
                        (b, vec![a]),
                        (score.family_from_counts(&b_given_a, &[ra], rb, total), true),
                    ),
                ]
            })
            .collect();
        self.map.extend(scored.into_iter().flatten());
    }

    /// Scores every family one edge away from `dag` (what a climb from it reads first).
    fn fill_around(&mut self, dag: &[Vec<usize>]) {
        let roots: Vec<usize> = (0..dag.len()).filter(|&v| dag[v].is_empty()).collect();
        self.fill_pairs(&roots);
        self.fill(
            dag.iter()
                .enumerate()
                .map(|(v, p)| Self::key(v, p))
                .collect(),
        );
        for (x, pa) in dag.iter().enumerate() {
            self.fill_column(x, pa);
        }
    }

    fn get(&self, child: usize, parents: &[usize]) -> f64 {
        self.map[&Self::key(child, parents)].0
    }

    /// A cache for another search on the same data, holding this one's scores as known (not
    /// computed by it).
    fn seeded(&self) -> Self {
        Cache {
            data: self.data,
            score: self.score,
            shared: self.shared,
            map: self
                .map
                .iter()
                .map(|(k, v)| (k.clone(), (v.0, false)))
                .collect(),
        }
    }

    /// Family scores this cache computed.
    fn computed(&self) -> usize {
        self.map.values().filter(|v| v.1).count()
    }

    /// The scores this chain computed, as memo entries for `versions`.
    fn fresh(&self, versions: &[u32]) -> FamilyMemo {
        FamilyMemo {
            map: self
                .map
                .iter()
                .filter(|(_, v)| v.1)
                .map(|((c, p), v)| (FamilyMemo::key(*c, p, versions), v.0))
                .collect(),
        }
    }
}

fn children_of(parents: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let mut ch = vec![Vec::new(); parents.len()];
    for (v, ps) in parents.iter().enumerate() {
        for &p in ps {
            ch[p].push(v);
        }
    }
    ch
}

struct Constraints {
    black: HashSet<(usize, usize)>,
    white: HashSet<(usize, usize)>,
    max_parents: usize,
}

/// Every single-edge move from `parents` outside the required edges, in a fixed order (per
/// child v, per other variable u: removing and reversing u → v, or adding it), each handed to
/// `visit` with its legality check — acyclicity (a reversal only when no other path joins the
/// pair), the parent limit and the forbidden edges — to call only where the caller needs it.
fn each_move(
    parents: &[Vec<usize>],
    c: &Constraints,
    mut visit: impl FnMut(Move, &dyn Fn() -> bool),
) {
    let n = parents.len();
    let reach = reachability(parents);
    let children = children_of(parents);
    for v in 0..n {
        for u in (0..n).filter(|&u| u != v) {
            if parents[v].contains(&u) {
                if c.white.contains(&(u, v)) {
                    continue;
                }
                visit(Move::Remove(u, v), &|| true);
                visit(Move::Reverse(u, v), &|| {
                    !c.black.contains(&(v, u))
                        && parents[u].len() < c.max_parents
                        && !children[u].iter().any(|&w| w != v && has(&reach[w], v))
                });
            } else if !parents[u].contains(&v) {
                visit(Move::Add(u, v), &|| {
                    !c.black.contains(&(u, v))
                        && parents[v].len() < c.max_parents
                        && !has(&reach[v], u)
                });
            }
        }
    }
}

/// The legal moves from `parents` (the restarts' random perturbations draw from them).
fn legal_moves(parents: &[Vec<usize>], c: &Constraints) -> Vec<Move> {
    let mut moves = Vec::new();
    each_move(parents, c, |m, legal| {
        if legal() {
            moves.push(m);
        }
    });
    moves
}

/// The best legal move that `is_tabu` allows, by `gain` and then `priority`, among the moves of
/// [`each_move`] in its order; a move's legality and tabu status are looked up only when its
/// gain would make it the best so far (at 100 variables, building every step's ten thousand
/// legal moves and looking each up in the tabu list was a quarter of choosing the states).
fn best_move(
    parents: &[Vec<usize>],
    c: &Constraints,
    gain: impl Fn(Move) -> f64,
    is_tabu: impl Fn(Move) -> bool,
    priority: &Priority,
) -> Option<(f64, Move)> {
    let mut best: Option<(f64, Move)> = None;
    each_move(parents, c, |m, legal| {
        let delta = gain(m);
        let better = match best {
            None => true,
            Some((d, bm)) => {
                let tol = priority.tie * d.abs().max(1.0);
                delta > d + tol || (delta >= d - tol && priority.rank(m) > priority.rank(bm))
            }
        };
        if better && legal() && !is_tabu(m) {
            best = Some((delta, m));
        }
    });
    best
}

/// The families (child, new parents) a move produces.
fn touched(parents: &[Vec<usize>], m: Move) -> Vec<(usize, Vec<usize>)> {
    let with = |v: usize, u: usize| {
        let mut p = parents[v].clone();
        p.push(u);
        p
    };
    let without = |v: usize, u: usize| {
        parents[v]
            .iter()
            .copied()
            .filter(|&x| x != u)
            .collect::<Vec<_>>()
    };
    match m {
        Move::Add(u, v) => vec![(v, with(v, u))],
        Move::Remove(u, v) => vec![(v, without(v, u))],
        Move::Reverse(u, v) => vec![(v, without(v, u)), (u, with(u, v))],
    }
}

fn apply(parents: &mut [Vec<usize>], m: Move) {
    match m {
        Move::Add(u, v) => parents[v].push(u),
        Move::Remove(u, v) => parents[v].retain(|&x| x != u),
        Move::Reverse(u, v) => {
            parents[v].retain(|&x| x != u);
            parents[u].push(v);
        }
    }
}

/// Descendants of every variable as bitsets (`reach[a]` holds every b with a path a ⇝ b).
fn reachability(parents: &[Vec<usize>]) -> Vec<Vec<u64>> {
    let n = parents.len();
    let words = n.div_ceil(64);
    let order =
        super::network::topological_order(parents).expect("the search keeps the graph acyclic");
    let children = children_of(parents);
    let mut reach = vec![vec![0u64; words]; n];
    for &a in order.iter().rev() {
        let mut r = vec![0u64; words];
        for &c in &children[a] {
            r[c / 64] |= 1 << (c % 64);
            for (x, y) in r.iter_mut().zip(&reach[c]) {
                *x |= y;
            }
        }
        reach[a] = r;
    }
    reach
}

fn has(bits: &[u64], b: usize) -> bool {
    bits[b / 64] >> (b % 64) & 1 == 1
}

/// The change of a score from `old` to `new`. A score may refuse a family with −∞ (a tree CPT
/// that ignores one of its parents, `Score::BicTree`), and a restart's random moves may start a
/// climb from such a family: leaving it is an infinite gain, and going from one refused family
/// to another is −∞ rather than NaN, which no comparison would rank.
fn change(new: f64, old: f64) -> f64 {
    let d = new - old;
    if d.is_nan() { f64::NEG_INFINITY } else { d }
}

/// One climb from `start`.
///
/// Every move's gain is a sum of family gains: add(u → v) = s(v, pa(v) + u) − s(v, pa(v)),
/// remove likewise, reverse(u → v) = remove-gain(u, v) + add-gain(v, u). The gains of the
/// families into x are kept in column x of two n×n tables and recomputed only when a move
/// changes pa(x); legality is read from a reachability table rebuilt each step.
fn climb(
    cache: &mut Cache<'_>,
    start: Vec<Vec<usize>>,
    c: &Constraints,
    opts: &SearchOptions,
    priority: &Priority,
) -> (Vec<Vec<usize>>, f64, usize) {
    let n = start.len();
    let mut parents = start;
    cache.fill(
        parents
            .iter()
            .enumerate()
            .map(|(v, p)| Cache::key(v, p))
            .collect(),
    );
    let mut current: Vec<f64> = parents
        .iter()
        .enumerate()
        .map(|(v, p)| cache.get(v, p))
        .collect();
    // gain_add[u * n + x], gain_rem[u * n + x]: the change of family x's score.
    let mut gain_add = vec![f64::NEG_INFINITY; n * n];
    let mut gain_rem = vec![f64::NEG_INFINITY; n * n];
    let mut dirty: Vec<usize> = (0..n).collect();
    let mut tabu: VecDeque<Move> = VecDeque::new();
    let mut tabu_count: HashMap<Move, usize> = HashMap::default();
    let mut steps = 0;
    // The best DAG of the climb, and the steps taken since it was found.
    let mut best = (parents.clone(), current.iter().sum::<f64>(), 0);
    let mut worse = 0;
    while steps < opts.max_iters {
        // Refresh the gains of the families that changed.
        for &x in &dirty {
            cache.fill_column(x, &parents[x]);
        }
        for &x in &dirty {
            for u in (0..n).filter(|&u| u != x) {
                let i = u * n + x;
                let present = parents[x].contains(&u);
                let mut p = parents[x].clone();
                if present {
                    p.retain(|&y| y != u);
                    gain_rem[i] = change(cache.get(x, &p), current[x]);
                    gain_add[i] = f64::NEG_INFINITY;
                } else {
                    p.push(u);
                    gain_add[i] = change(cache.get(x, &p), current[x]);
                    gain_rem[i] = f64::NEG_INFINITY;
                }
            }
        }
        // The best legal, non-tabu move; the larger gain wins as computed, as in pgmpy, so that
        // score-equivalent moves (which differ only by round-off) are decided consistently by
        // the data. Exact ties go to a fixed random priority of the moves drawn once per search
        // from the seed, additions first, then removals, then reversals (pgmpy's generator
        // order). Measured on ALARM (10 seeds): treating gains within 1e-9 as ties and breaking
        // them by priority lowered the median BIC by ~120, redrawing the order at every step by ~320.
        let gain = |m: Move| match m {
            Move::Add(u, v) => gain_add[u * n + v],
            Move::Remove(u, v) => gain_rem[u * n + v],
            Move::Reverse(u, v) => change(gain_rem[u * n + v], -gain_add[v * n + u]),
        };
        let next = best_move(&parents, c, gain, |m| tabu_count.contains_key(&m), priority);
        let Some((delta, m)) = next else { break };
        if delta < opts.epsilon && (worse >= opts.escape || delta == f64::NEG_INFINITY) {
            break;
        }
        dirty.clear();
        for (v, p) in touched(&parents, m) {
            current[v] = cache.get(v, &p);
            dirty.push(v);
        }
        apply(&mut parents, m);
        let inv = m.inverse();
        tabu.push_back(inv);
        *tabu_count.entry(inv).or_insert(0) += 1;
        if tabu.len() > opts.tabu {
            let old = tabu.pop_front().expect("non-empty");
            if let Some(k) = tabu_count.get_mut(&old) {
                *k -= 1;
                if *k == 0 {
                    tabu_count.remove(&old);
                }
            }
        }
        steps += 1;
        let total: f64 = current.iter().sum();
        if total > best.1 {
            best = (parents.clone(), total, steps);
            worse = 0;
        } else {
            worse += 1;
        }
    }
    best
}

/// Hill climbing on `data` (see the module documentation).
pub fn hill_climb(data: &DiscreteData, opts: &SearchOptions) -> Result<SearchResult, SearchError> {
    hill_climb_shared(data, opts, None).map(|(r, _)| r)
}

/// Hill climbing that reads family scores from `shared` (the memo and the versions of `data`'s
/// columns) and returns, beside the result, the scores it computed that the memo lacks. The
/// result is the one [`hill_climb`] finds: only the work differs.
pub fn hill_climb_shared(
    data: &DiscreteData,
    opts: &SearchOptions,
    shared: Option<Shared<'_>>,
) -> Result<(SearchResult, FamilyMemo), SearchError> {
    let n = data.vars.len();
    let name = |v: usize| data.vars[v].name.clone();
    let c = Constraints {
        black: opts.blacklist.iter().copied().collect(),
        white: opts.whitelist.iter().copied().collect(),
        max_parents: opts.max_parents.unwrap_or(usize::MAX),
    };
    if let Some(&(u, v)) = c.white.iter().find(|e| c.black.contains(e)) {
        return Err(SearchError::Conflict(name(u), name(v)));
    }
    let mut start = opts.start.clone().unwrap_or_else(|| vec![Vec::new(); n]);
    if super::network::topological_order(&start).is_err() {
        return Err(SearchError::CyclicStart);
    }
    for &(u, v) in &opts.whitelist {
        if !start[v].contains(&u) {
            start[v].push(u);
        }
    }
    if super::network::topological_order(&start).is_err() {
        return Err(SearchError::CyclicWhitelist);
    }
    if let Some(v) = (0..n).find(|&v| start[v].len() > c.max_parents) {
        return Err(SearchError::TooManyRequired(name(v)));
    }
    // Every chain's first climb reads the same families around the start: score them once,
    // with all threads, and hand each chain a copy.
    let mut around = Cache {
        data,
        score: opts.score,
        shared,
        map: HashMap::default(),
    };
    around.fill_around(&start);
    let results: Vec<(SearchResult, FamilyMemo)> = (0..opts.chains.max(1) as u64)
        .into_par_iter()
        .map(|k| {
            let seed = opts
                .seed
                .wrapping_add(k.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            climb_with_restarts(&around, start.clone(), &c, opts, seed, k)
        })
        .collect();
    let scored = around.computed() + results.iter().map(|r| r.0.families_scored).sum::<usize>();
    let mut fresh = shared.map(|s| around.fresh(s.versions)).unwrap_or_default();
    let mut best: Option<SearchResult> = None;
    for (r, f) in results {
        fresh.absorb(f);
        if best.as_ref().is_none_or(|b| r.score > b.score) {
            best = Some(r);
        }
    }
    let mut best = best.expect("at least one chain");
    best.families_scored = scored;
    Ok((best, fresh))
}

/// One chain (number `chain`): a climb from `start`, then `opts.restarts` climbs from
/// perturbations of the best DAG so far, ties broken and perturbations drawn from `seed`; with
/// the scores it computed.
fn climb_with_restarts(
    around: &Cache<'_>,
    start: Vec<Vec<usize>>,
    c: &Constraints,
    opts: &SearchOptions,
    seed: u64,
    chain: u64,
) -> (SearchResult, FamilyMemo) {
    let n = start.len();
    let mut cache = around.seeded();
    let mut rng = StdRng::seed_from_u64(seed);
    // Chains after the first treat gains within 1e-9 of each other as ties, broken by their own
    // priority: score-equivalent moves (every first addition u → v has its twin v → u) differ
    // only by round-off, which decides them the same way in every chain, and the chains' first
    // climbs were one climb.
    let tie = if chain > 0 { 1e-9 } else { 0.0 };
    let priority = Priority::new(n, &mut rng, tie);
    let (mut best, mut best_score, mut best_steps) = climb(&mut cache, start, c, opts, &priority);
    for _ in 0..opts.restarts {
        // Perturb: a handful of random removals and reversals of the best DAG's edges (random
        // additions anywhere, which the next climb removes again, led back to the same
        // optimum; additions only where there is no edge to move).
        let mut p = best.clone();
        for _ in 0..(n / 2).max(3) {
            let mut moves = legal_moves(&p, c);
            if moves.iter().any(|m| !matches!(m, Move::Add(..))) {
                moves.retain(|m| !matches!(m, Move::Add(..)));
            }
            if moves.is_empty() {
                break;
            }
            apply(&mut p, moves[rng.random_range(0..moves.len())]);
        }
        let (q, s, steps) = climb(&mut cache, p, c, opts, &priority);
        if s > best_score {
            (best, best_score, best_steps) = (q, s, steps);
        }
    }
    for p in &mut best {
        p.sort_unstable();
    }
    let result = SearchResult {
        parents: best,
        score: best_score,
        steps: best_steps,
        families_scored: cache.computed(),
    };
    let fresh = cache
        .shared
        .map(|s| cache.fresh(s.versions))
        .unwrap_or_default();
    (result, fresh)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// a → b → c chain with strong dependence, 400 rows.
    fn chain() -> DiscreteData {
        let mut text = String::from("a,b,c\n");
        let mut x: u64 = 12345;
        for _ in 0..400 {
            let mut r = || {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (x >> 33) as f64 / (1u64 << 31) as f64
            };
            let a = (r() < 0.4) as u8;
            let b = if r() < 0.9 { a } else { 1 - a };
            let c = if r() < 0.85 { b } else { 1 - b };
            text += &format!("{a},{b},{c}\n");
        }
        DiscreteData::parse_csv(&text, "chain.csv").unwrap()
    }

    #[test]
    fn recovers_the_chain_skeleton_and_respects_constraints() {
        let d = chain();
        let r = hill_climb(&d, &SearchOptions::new(Score::Bic)).unwrap();
        let edges: HashSet<(usize, usize)> = r
            .parents
            .iter()
            .enumerate()
            .flat_map(|(v, ps)| ps.iter().map(move |&p| (p.min(v), p.max(v))))
            .collect();
        assert_eq!(edges, HashSet::from_iter([(0, 1), (1, 2)]));
        assert!((r.score - Score::Bic.dag(&d, &r.parents)).abs() < 1e-9);

        let mut o = SearchOptions::new(Score::Bic);
        o.blacklist = vec![(0, 1), (1, 0)];
        o.whitelist = vec![(2, 0)];
        o.max_parents = Some(1);
        let r = hill_climb(&d, &o).unwrap();
        assert!(!r.parents[1].contains(&0) && !r.parents[0].contains(&1));
        assert!(r.parents[0].contains(&2));
        assert!(r.parents.iter().all(|p| p.len() <= 1));
        assert!(super::super::network::topological_order(&r.parents).is_ok());

        o.whitelist = vec![(0, 1)];
        assert!(matches!(hill_climb(&d, &o), Err(SearchError::Conflict(..))));
    }

    /// With tree CPTs a family whose tree ignores a parent scores −∞: a climb started there
    /// (as a restart's random moves may leave it) drops the parent, and restarts end at a
    /// finite score that is the DAG's own.
    #[test]
    fn climbs_leave_families_a_tree_score_refuses() {
        let d = chain();
        assert_eq!(Score::BicTree.family(&d, 2, &[0, 1]), f64::NEG_INFINITY);
        let mut o = SearchOptions::new(Score::BicTree);
        o.start = Some(vec![vec![], vec![0], vec![0, 1]]);
        let r = hill_climb(&d, &o).unwrap();
        assert_eq!(r.parents[2], vec![1], "{:?}", r.parents);
        o.start = None;
        o.restarts = 4;
        o.chains = 2;
        let r = hill_climb(&d, &o).unwrap();
        assert!(r.score.is_finite());
        assert!((r.score - Score::BicTree.dag(&d, &r.parents)).abs() < 1e-9);
    }

    /// Both directions of a pair scored from one pass are the families' own scores, for a
    /// plain and a weighted data set.
    #[test]
    fn pair_scores_are_the_family_scores() {
        let mut d = chain();
        for weighted in [false, true] {
            if weighted {
                d.weights = Some((0..d.n_rows()).map(|i| 1.0 + (i % 3) as f64).collect());
            }
            for score in [Score::Bic, Score::Bdeu(10.0)] {
                let mut cache = Cache {
                    data: &d,
                    score,
                    shared: None,
                    map: HashMap::default(),
                };
                cache.fill_pairs(&[0, 1, 2]);
                assert_eq!(cache.computed(), 6);
                for a in 0..3 {
                    for b in (0..3).filter(|&b| b != a) {
                        let want = score.family(&d, a, &[b]);
                        assert!((cache.get(a, &[b]) - want).abs() < 1e-9 * want.abs());
                    }
                }
            }
        }
    }

    /// The search over the data's distinct rows, weighted by how often each occurs, is the
    /// search over its rows: the same DAG and the same score to the last bit, under every
    /// score and with restarts (the counts are the same integers).
    #[test]
    fn the_distinct_rows_climb_as_the_rows_do() {
        let d = chain();
        let c = d
            .distinct_rows()
            .expect("400 rows of three binaries repeat");
        assert_eq!(c.n_rows(), 8);
        for score in [Score::Bic, Score::Bdeu(1.0), Score::BicTree] {
            let mut o = SearchOptions::new(score);
            o.restarts = 3;
            o.seed = 5;
            let (rows, distinct) = (hill_climb(&d, &o).unwrap(), hill_climb(&c, &o).unwrap());
            assert_eq!(
                (&rows.parents, rows.score),
                (&distinct.parents, distinct.score)
            );
        }
    }

    /// Chain 0 is the one-chain search; more chains can only find a better DAG, and the result
    /// does not depend on how the chains were scheduled.
    #[test]
    fn parallel_chains_keep_the_best_and_are_deterministic() {
        let d = chain();
        let mut o = SearchOptions::new(Score::Bic);
        o.restarts = 1;
        o.seed = 7;
        let one = hill_climb(&d, &o).unwrap();
        o.chains = 4;
        let four = hill_climb(&d, &o).unwrap();
        assert!(four.score >= one.score);
        let again = hill_climb(&d, &o).unwrap();
        assert_eq!(four.parents, again.parents);
        assert_eq!(four.score, again.score);
        assert!((four.score - Score::Bic.dag(&d, &four.parents)).abs() < 1e-9);
    }

    /// A search through the memo finds what a search without it finds; the same data again
    /// costs nothing, and data with one column replaced (its version bumped) costs only the
    /// families that hold that column.
    #[test]
    fn the_memo_changes_the_work_not_the_result() {
        let d = chain();
        let o = SearchOptions::new(Score::Bic);
        let plain = hill_climb(&d, &o).unwrap();
        let mut memo = FamilyMemo::default();
        let search = |data: &DiscreteData, memo: &FamilyMemo, versions: &[u32]| {
            hill_climb_shared(data, &o, Some(Shared { memo, versions })).unwrap()
        };
        let (first, fresh) = search(&d, &memo, &[0, 0, 0]);
        assert_eq!((&first.parents, first.score), (&plain.parents, plain.score));
        assert_eq!(fresh.len(), first.families_scored);
        memo.absorb(fresh);
        let (again, none) = search(&d, &memo, &[0, 0, 0]);
        assert_eq!((&again.parents, again.score), (&plain.parents, plain.score));
        assert!(none.is_empty() && again.families_scored == 0);

        let mut e = d.clone();
        e.columns[2] = (0..d.n_rows())
            .map(|i| d.columns[0][i] ^ u32::from(i % 7 == 0))
            .collect();
        let direct = hill_climb(&e, &o).unwrap();
        let (changed, fresh) = search(&e, &memo, &[0, 0, 1]);
        assert_eq!(
            (&changed.parents, changed.score),
            (&direct.parents, direct.score)
        );
        assert_ne!(direct.parents, plain.parents);
        assert!(changed.families_scored > 0 && changed.families_scored < direct.families_scored);
        let c1 = 2u64 << 32 | 1;
        assert!(fresh.map.keys().all(|k| k.contains(&c1)));
        // Moving on to version 1 of c drops every family that holds c at version 0.
        memo.absorb(fresh);
        let before = memo.len();
        memo.retain_versions(&[0, 0, 1]);
        assert!(memo.len() < before && !memo.is_empty());
        let c0 = 2u64 << 32;
        assert!(memo.map.keys().all(|k| !k.contains(&c0)));
    }
}
