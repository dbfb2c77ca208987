//! Score-based structure search: greedy hill climbing with a tabu list (as pgmpy's
//! `HillClimbSearch`), random restarts, and the constraints users need (maximum number of
//! parents, forbidden edges, required edges, a starting DAG).
//!
//! Each step evaluates every legal single-edge addition, removal and reversal and takes the best
//! if it improves the score by more than `epsilon`. Scores are decomposable, so a move changes
//! one or two families; family scores are cached, and the ones a step needs that are not cached
//! yet are computed in parallel. The inverse of every move taken goes on the tabu list, so the
//! search does not undo its recent steps; like pgmpy (and unlike bnlearn's `tabu`), no move that
//! lowers the score is ever taken.
//!
//! Whitelisted edges follow bnlearn: they are required — present from the start and never
//! removed or reversed. Blacklisted edges are never added.

use super::data::DiscreteData;
use super::score::Score;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use std::collections::{HashMap, HashSet, VecDeque};

/// Options of the search.
#[derive(Clone, Debug)]
pub struct SearchOptions {
    pub score: Score,
    pub max_parents: Option<usize>,
    /// Length of the tabu list (pgmpy's default 100).
    pub tabu: usize,
    /// Stop when the best move improves the score by less than this (pgmpy's 1e-4).
    pub epsilon: f64,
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
    /// Seed of tie-breaking between equally good moves and of the restarts.
    pub seed: u64,
}

impl SearchOptions {
    /// Defaults for `score`: no parent limit, tabu 100, epsilon 1e-4, no restarts.
    pub fn new(score: Score) -> Self {
        Self {
            score,
            max_parents: None,
            tabu: 100,
            epsilon: 1e-4,
            max_iters: 1_000_000,
            blacklist: Vec::new(),
            whitelist: Vec::new(),
            start: None,
            restarts: 0,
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

/// Family-score cache keyed by (child, sorted parents).
struct Cache<'a> {
    data: &'a DiscreteData,
    score: Score,
    map: HashMap<(usize, Vec<usize>), f64>,
}

impl Cache<'_> {
    fn key(child: usize, parents: &[usize]) -> (usize, Vec<usize>) {
        let mut p = parents.to_vec();
        p.sort_unstable();
        (child, p)
    }

    /// Scores every missing family in parallel.
    fn fill(&mut self, keys: Vec<(usize, Vec<usize>)>) {
        let missing: Vec<(usize, Vec<usize>)> = keys
            .into_iter()
            .filter(|k| !self.map.contains_key(k))
            .collect::<HashSet<_>>()
            .into_iter()
            .collect();
        let (data, score) = (self.data, self.score);
        let scored: Vec<((usize, Vec<usize>), f64)> = missing
            .into_par_iter()
            .map(|k| {
                let s = score.family(data, k.0, &k.1);
                (k, s)
            })
            .collect();
        self.map.extend(scored);
    }

    fn get(&self, child: usize, parents: &[usize]) -> f64 {
        self.map[&Self::key(child, parents)]
    }
}

/// Is there a directed path from `from` to `to` (optionally ignoring the edge from → skip)?
fn reaches(children: &[Vec<usize>], from: usize, to: usize, skip: Option<usize>) -> bool {
    let mut seen = vec![false; children.len()];
    let mut stack = vec![from];
    seen[from] = true;
    while let Some(x) = stack.pop() {
        for &c in &children[x] {
            if x == from && Some(c) == skip {
                continue;
            }
            if c == to {
                return true;
            }
            if !seen[c] {
                seen[c] = true;
                stack.push(c);
            }
        }
    }
    false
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

/// The legal moves from `parents`, each with the families it needs scored.
fn legal_moves(parents: &[Vec<usize>], c: &Constraints) -> Vec<Move> {
    let n = parents.len();
    let children = children_of(parents);
    let mut moves = Vec::new();
    for v in 0..n {
        for u in 0..n {
            if u == v {
                continue;
            }
            if parents[v].contains(&u) {
                if !c.white.contains(&(u, v)) {
                    moves.push(Move::Remove(u, v));
                    if !c.black.contains(&(v, u))
                        && parents[u].len() < c.max_parents
                        && !reaches(&children, u, v, Some(v))
                    {
                        moves.push(Move::Reverse(u, v));
                    }
                }
            } else if !parents[u].contains(&v)
                && !c.black.contains(&(u, v))
                && parents[v].len() < c.max_parents
                && !reaches(&children, v, u, None)
            {
                moves.push(Move::Add(u, v));
            }
        }
    }
    moves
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

/// One climb from `start`.
fn climb(
    cache: &mut Cache<'_>,
    start: Vec<Vec<usize>>,
    c: &Constraints,
    opts: &SearchOptions,
    rng: &mut StdRng,
) -> (Vec<Vec<usize>>, f64, usize) {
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
    let mut tabu: VecDeque<Move> = VecDeque::new();
    let mut steps = 0;
    while steps < opts.max_iters {
        let moves: Vec<Move> = legal_moves(&parents, c)
            .into_iter()
            .filter(|m| !tabu.contains(m))
            .collect();
        let fams: Vec<Vec<(usize, Vec<usize>)>> =
            moves.iter().map(|&m| touched(&parents, m)).collect();
        cache.fill(
            fams.iter()
                .flatten()
                .map(|(v, p)| Cache::key(*v, p))
                .collect(),
        );
        // The best move; ties (common: score-equivalent DAGs tie exactly) are broken uniformly
        // at random, as a fixed scan order would bias every tied edge one way.
        let mut best: Option<(f64, Move)> = None;
        let mut tied = 0u32;
        for (m, f) in moves.iter().zip(&fams) {
            let delta: f64 = f.iter().map(|(v, p)| cache.get(*v, p) - current[*v]).sum();
            match best {
                Some((d, _)) if delta < d - 1e-9 * d.abs().max(1.0) => {}
                Some((d, _)) if delta <= d + 1e-9 * d.abs().max(1.0) => {
                    tied += 1;
                    if rng.random_range(0..tied) == 0 {
                        best = Some((delta.max(d), *m));
                    }
                }
                _ => {
                    best = Some((delta, *m));
                    tied = 1;
                }
            }
        }
        let Some((delta, m)) = best else { break };
        if delta < opts.epsilon {
            break;
        }
        for (v, p) in touched(&parents, m) {
            current[v] = cache.get(v, &p);
        }
        apply(&mut parents, m);
        tabu.push_back(m.inverse());
        if tabu.len() > opts.tabu {
            tabu.pop_front();
        }
        steps += 1;
    }
    let total = current.iter().sum();
    (parents, total, steps)
}

/// Hill climbing on `data` (see the module documentation).
pub fn hill_climb(data: &DiscreteData, opts: &SearchOptions) -> Result<SearchResult, SearchError> {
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
    let mut cache = Cache {
        data,
        score: opts.score,
        map: HashMap::new(),
    };
    let mut rng = StdRng::seed_from_u64(opts.seed);
    let (mut best, mut best_score, mut best_steps) = climb(&mut cache, start, &c, opts, &mut rng);
    for _ in 0..opts.restarts {
        // Perturb: a handful of random legal moves from the best DAG.
        let mut p = best.clone();
        for _ in 0..(n / 2).max(3) {
            let moves = legal_moves(&p, &c);
            if moves.is_empty() {
                break;
            }
            apply(&mut p, moves[rng.random_range(0..moves.len())]);
        }
        let (q, s, steps) = climb(&mut cache, p, &c, opts, &mut rng);
        if s > best_score {
            (best, best_score, best_steps) = (q, s, steps);
        }
    }
    for p in &mut best {
        p.sort_unstable();
    }
    Ok(SearchResult {
        parents: best,
        score: best_score,
        steps: best_steps,
        families_scored: cache.map.len(),
    })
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
        assert_eq!(edges, HashSet::from([(0, 1), (1, 2)]));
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
}
