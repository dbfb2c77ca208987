//! Variable elimination on the part of a network one query depends on.
//!
//! A junction tree answers every query through the cliques on the way between the evidence and
//! the target; on a network such as andes one 18-variable clique lies on most of those ways, and
//! a query pays for all of it. The answer to a single query needs much less (Geiger, Verma &
//! Pearl 1990; Baker & Boult 1990; Koller & Friedman 2009, §9.4):
//!
//! * **barren variables** — neither observed, nor the target, nor an ancestor of either — sum
//!   out to 1 and are dropped: only the ancestral set of the target and the evidence is kept;
//! * **hard evidence** is entered by slicing: an observed variable leaves every table it is in;
//! * **evidence the target is d-separated from** adds only a constant: once the observed
//!   variables are sliced away, only the tables connected to the target through unobserved
//!   variables are kept (on the moral graph of the ancestral set, this is d-separation).
//!
//! What is left is eliminated in a greedy order (each step the variable whose elimination makes
//! the smallest table, ties broken by fewest fill edges, then by index), bucket by bucket. The
//! plan's cost — the summed sizes of the tables its eliminations multiply — is known before
//! anything is multiplied, so the caller can choose between it and the junction tree.

use crate::bn::Network;
use crate::bn::evidence::{Evidence, InferenceError};
use crate::bn::layout::{Offsets, strides};
use std::borrow::Cow;

/// A table over `vars` (in this order, the last fastest); a CPT no evidence restricts is
/// borrowed from the network, not copied.
#[derive(Clone, Debug)]
struct Factor<'a> {
    vars: Vec<usize>,
    cards: Vec<usize>,
    values: Cow<'a, [f64]>,
}

impl<'a> Factor<'a> {
    /// Stride of each variable of `scope` in this table, 0 for one it does not hold.
    fn strides_over(&self, scope: &[usize]) -> Vec<usize> {
        let own = strides(&self.cards);
        scope
            .iter()
            .map(|v| self.vars.iter().position(|x| x == v).map_or(0, |i| own[i]))
            .collect()
    }

    /// The CPT of `v` in `net` with the hard-observed variables of its family fixed at their
    /// states (they leave the scope), in one pass.
    fn restricted_cpt(net: &'a Network, v: usize, hard: &[Option<usize>]) -> Self {
        let fam: Vec<usize> = net.parents[v].iter().copied().chain([v]).collect();
        let all_cards: Vec<usize> = fam.iter().map(|&x| net.vars[x].card()).collect();
        let table = &net.cpts[v];
        if fam.iter().all(|&x| hard[x].is_none()) {
            return Factor {
                vars: fam,
                cards: all_cards,
                values: Cow::Borrowed(table),
            };
        }
        let stride = strides(&all_cards);
        let mut base = 0;
        let (mut vars, mut cards, mut steps) = (Vec::new(), Vec::new(), Vec::new());
        for (i, &x) in fam.iter().enumerate() {
            match hard[x] {
                Some(k) => base += k * stride[i],
                None => {
                    vars.push(x);
                    cards.push(all_cards[i]);
                    steps.push(stride[i]);
                }
            }
        }
        let values = Offsets::new(&cards, steps, base)
            .map(|o| table[o])
            .collect();
        Factor {
            vars,
            cards,
            values: Cow::Owned(values),
        }
    }

    /// A table over one variable.
    fn over_one(v: usize, values: Vec<f64>) -> Self {
        Factor {
            vars: vec![v],
            cards: vec![values.len()],
            values: Cow::Owned(values),
        }
    }
}

/// The product of `factors`, with `elim` (when given) summed out; the result's scope is `keep`.
fn combine(
    factors: &[Factor],
    keep: &[usize],
    cards: &[usize],
    elim: Option<usize>,
) -> Factor<'static> {
    let keep_cards: Vec<usize> = keep.iter().map(|&v| cards[v]).collect();
    let size: usize = keep_cards.iter().product();
    let (r, elim_steps): (usize, Vec<usize>) = match elim {
        Some(e) => (
            cards[e],
            factors.iter().map(|f| f.strides_over(&[e])[0]).collect(),
        ),
        None => (1, vec![0; factors.len()]),
    };
    let tables: Vec<&[f64]> = factors.iter().map(|f| &*f.values).collect();
    let mut walks: Vec<Offsets> = factors
        .iter()
        .map(|f| Offsets::new(&keep_cards, f.strides_over(keep), 0))
        .collect();
    let mut off = vec![0usize; factors.len()];
    let mut values = vec![0.0; size];
    for out in values.iter_mut() {
        for (o, w) in off.iter_mut().zip(&mut walks) {
            *o = w.next().expect("one offset per entry");
        }
        let mut acc = 0.0;
        for s in 0..r {
            let mut p = 1.0;
            for (f, t) in tables.iter().enumerate() {
                p *= t[off[f] + s * elim_steps[f]];
            }
            acc += p;
        }
        *out = acc;
    }
    Factor {
        vars: keep.to_vec(),
        cards: keep_cards,
        values: Cow::Owned(values),
    }
}

/// The ancestral set of `vars`: they and every ancestor (the variables outside it are barren).
pub(crate) fn ancestral_set(net: &Network, vars: impl IntoIterator<Item = usize>) -> Vec<bool> {
    let mut keep = vec![false; net.vars.len()];
    let mut stack: Vec<usize> = vars.into_iter().collect();
    while let Some(v) = stack.pop() {
        if !keep[v] {
            keep[v] = true;
            stack.extend(net.parents[v].iter().copied().filter(|&p| !keep[p]));
        }
    }
    keep
}

/// The relevant tables of one query and the order that eliminates them.
pub(crate) struct Plan<'a> {
    /// Number of states of every variable of the network.
    cards: &'a [usize],
    target: usize,
    factors: Vec<Factor<'a>>,
    /// Variables to sum out, in elimination order.
    order: Vec<usize>,
    /// Summed sizes of the tables the eliminations multiply (entries).
    cost: f64,
    /// The largest of them (entries).
    largest: f64,
}

impl<'a> Plan<'a> {
    /// Plans p(target | evidence) in `net`, whose variables have `cards` states, over `keep`,
    /// the [`ancestral_set`] of the target and the evidence. Evidence is hard or virtual (no
    /// fixed-marginal), checked by the caller, at most one entry per variable.
    pub(crate) fn new(
        net: &'a Network,
        cards: &'a [usize],
        keep: &[bool],
        evidence: &[(usize, Evidence)],
        target: usize,
    ) -> Self {
        let n = net.vars.len();
        // Hard evidence off the target is sliced away; virtual evidence (and evidence on the
        // target itself) becomes a table of its own.
        let mut hard = vec![None; n];
        let mut factors: Vec<Factor<'a>> = Vec::new();
        for (v, ev) in evidence {
            match ev {
                Evidence::Hard(k) if *v != target => hard[*v] = Some(*k),
                Evidence::Hard(k) => {
                    let mut l = vec![0.0; cards[*v]];
                    l[*k] = 1.0;
                    factors.push(Factor::over_one(*v, l));
                }
                Evidence::Virtual(l) => factors.push(Factor::over_one(*v, l.clone())),
                Evidence::Marginal(_) => unreachable!("fixed-marginal evidence is not planned"),
            }
        }
        for v in (0..n).filter(|&v| keep[v]) {
            let f = Factor::restricted_cpt(net, v, &hard);
            if !f.vars.is_empty() {
                factors.push(f);
            }
        }
        // Only the tables connected to the target through unobserved variables matter.
        let mut holding: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, f) in factors.iter().enumerate() {
            for &x in &f.vars {
                holding[x].push(i);
            }
        }
        let mut reached = vec![false; n];
        let mut used = vec![false; factors.len()];
        reached[target] = true;
        let mut frontier = vec![target];
        while let Some(v) = frontier.pop() {
            for &i in &holding[v] {
                if !used[i] {
                    used[i] = true;
                    for &x in &factors[i].vars {
                        if !reached[x] {
                            reached[x] = true;
                            frontier.push(x);
                        }
                    }
                }
            }
        }
        let factors: Vec<Factor<'a>> = factors
            .into_iter()
            .zip(used)
            .filter_map(|(f, u)| u.then_some(f))
            .collect();
        let (order, cost, largest) = greedy_order(&factors, &reached, cards, target);
        Self {
            cards,
            target,
            factors,
            order,
            cost,
            largest,
        }
    }

    /// Number of tables the plan starts from.
    pub(crate) fn n_factors(&self) -> usize {
        self.factors.len()
    }

    /// Summed sizes of the tables the eliminations will multiply.
    pub(crate) fn cost(&self) -> f64 {
        self.cost
    }

    /// The largest table the eliminations multiply.
    pub(crate) fn largest(&self) -> f64 {
        self.largest
    }

    /// Eliminates and returns the normalised posterior of the target.
    pub(crate) fn run(self) -> Result<Vec<f64>, InferenceError> {
        let cards = self.cards;
        let n = cards.len();
        let mut rank = vec![usize::MAX; n];
        for (i, &v) in self.order.iter().enumerate() {
            rank[v] = i;
        }
        // Bucket elimination: each table waits in the bucket of its first variable to go.
        let first = |f: &Factor| f.vars.iter().map(|&v| rank[v]).min().unwrap_or(usize::MAX);
        let mut buckets: Vec<Vec<Factor<'a>>> = vec![Vec::new(); self.order.len() + 1];
        let last = self.order.len();
        for f in self.factors {
            let b = first(&f).min(last);
            buckets[b].push(f);
        }
        for (i, &v) in self.order.iter().enumerate() {
            let bucket = std::mem::take(&mut buckets[i]);
            if bucket.is_empty() {
                continue;
            }
            let mut scope: Vec<usize> = bucket
                .iter()
                .flat_map(|f| f.vars.iter().copied())
                .filter(|&x| x != v)
                .collect();
            scope.sort_unstable();
            scope.dedup();
            let f = combine(&bucket, &scope, cards, Some(v));
            let b = first(&f).min(last);
            buckets[b].push(f);
        }
        let rest = std::mem::take(&mut buckets[last]);
        let mut out = combine(&rest, &[self.target], cards, None)
            .values
            .into_owned();
        let z: f64 = out.iter().sum();
        if z.is_nan() || z <= 0.0 {
            return Err(InferenceError::Impossible);
        }
        out.iter_mut().for_each(|x| *x /= z);
        Ok(out)
    }
}

/// Greedy elimination order of every reached variable but the target over the tables'
/// interaction graph: each step the variable whose elimination makes the smallest table (ties:
/// fewest fill edges, then the lowest index). Returns the order, the summed table sizes and the
/// largest table.
fn greedy_order(
    factors: &[Factor],
    reached: &[bool],
    cards: &[usize],
    target: usize,
) -> (Vec<usize>, f64, f64) {
    let vars: Vec<usize> = (0..reached.len()).filter(|&v| reached[v]).collect();
    let k = vars.len();
    let mut local = vec![usize::MAX; reached.len()];
    for (i, &v) in vars.iter().enumerate() {
        local[v] = i;
    }
    let words = k.div_ceil(64);
    let mut adj = vec![0u64; k * words];
    let set = |adj: &mut [u64], a: usize, b: usize| adj[a * words + b / 64] |= 1 << (b % 64);
    for f in factors {
        for &a in &f.vars {
            for &b in &f.vars {
                if a != b {
                    set(&mut adj, local[a], local[b]);
                }
            }
        }
    }
    let neighbours = |adj: &[u64], a: usize| -> Vec<usize> {
        let row = &adj[a * words..(a + 1) * words];
        let mut out = Vec::new();
        for (w, &bits) in row.iter().enumerate() {
            let mut b = bits;
            while b != 0 {
                out.push(w * 64 + b.trailing_zeros() as usize);
                b &= b - 1;
            }
        }
        out
    };
    let score = |adj: &[u64], a: usize| -> (f64, usize) {
        let row = &adj[a * words..(a + 1) * words];
        let mut weight = cards[vars[a]] as f64;
        let mut fill = 0;
        for (w, &bits) in row.iter().enumerate() {
            let mut b = bits;
            while b != 0 {
                let x = w * 64 + b.trailing_zeros() as usize;
                b &= b - 1;
                weight *= cards[vars[x]] as f64;
                // Neighbours of a after x that x is not adjacent to.
                let xrow = &adj[x * words..(x + 1) * words];
                for (w2, (&r, &xr)) in row.iter().zip(xrow).enumerate().skip(w) {
                    let mut missing = r & !xr;
                    if w2 == w {
                        missing &= u64::MAX.checked_shl((x % 64) as u32 + 1).unwrap_or(0);
                    }
                    fill += missing.count_ones() as usize;
                }
            }
        }
        (weight, fill)
    };
    let t = local[target];
    let mut alive = vec![true; k];
    let mut scores: Vec<(f64, usize)> = (0..k).map(|a| score(&adj, a)).collect();
    let mut order = Vec::with_capacity(k.saturating_sub(1));
    let (mut cost, mut largest) = (0.0, 0.0f64);
    for _ in 1..k {
        let a = (0..k)
            .filter(|&a| alive[a] && a != t)
            .min_by(|&x, &y| {
                scores[x]
                    .0
                    .total_cmp(&scores[y].0)
                    .then(scores[x].1.cmp(&scores[y].1))
                    .then(x.cmp(&y))
            })
            .expect("a variable left to eliminate");
        cost += scores[a].0;
        largest = largest.max(scores[a].0);
        let nb = neighbours(&adj, a);
        for &x in &nb {
            for &y in &nb {
                if x != y {
                    set(&mut adj, x, y);
                }
            }
            adj[x * words + a / 64] &= !(1 << (a % 64));
        }
        alive[a] = false;
        order.push(vars[a]);
        for &x in &nb {
            scores[x] = score(&adj, x);
        }
    }
    (order, cost, largest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bn::bif::parse_bif;
    use crate::bn::jtree::JunctionTree;

    fn plan<'a>(
        net: &'a Network,
        cards: &'a [usize],
        ev: &[(usize, Evidence)],
        t: usize,
    ) -> Plan<'a> {
        let keep = ancestral_set(net, ev.iter().map(|(v, _)| *v).chain([t]));
        Plan::new(net, cards, &keep, ev, t)
    }

    /// a → b → c, a → d, with evidence below, above and beside the target.
    const NET: &str = "variable a { type discrete [ 2 ] { y, n }; }\n\
        variable b { type discrete [ 3 ] { x, y, z }; }\n\
        variable c { type discrete [ 2 ] { y, n }; }\n\
        variable d { type discrete [ 2 ] { y, n }; }\n\
        probability ( a ) { table 0.3, 0.7; }\n\
        probability ( b | a ) { (y) 0.5, 0.3, 0.2; (n) 0.1, 0.6, 0.3; }\n\
        probability ( c | b ) { (x) 0.9, 0.1; (y) 0.4, 0.6; (z) 0.2, 0.8; }\n\
        probability ( d | a ) { (y) 0.7, 0.3; (n) 0.25, 0.75; }\n";

    #[test]
    fn pruned_elimination_equals_the_junction_tree() {
        let net = parse_bif(NET, "t.bif").unwrap();
        let jt = JunctionTree::new(&net);
        let cards: Vec<usize> = net.vars.iter().map(|v| v.card()).collect();
        let cases: Vec<Vec<(usize, Evidence)>> = vec![
            vec![],
            vec![(2, Evidence::Hard(1))],
            vec![(1, Evidence::Hard(0)), (3, Evidence::Hard(1))],
            vec![
                (2, Evidence::Virtual(vec![0.2, 0.9])),
                (3, Evidence::Hard(0)),
            ],
            vec![(0, Evidence::Hard(1))],
        ];
        for ev in &cases {
            for t in 0..4 {
                if ev.iter().any(|(v, _)| *v == t) {
                    continue;
                }
                let want = jt.query(ev).unwrap().marginal(&jt, t);
                let got = plan(&net, &cards, ev, t).run().unwrap();
                for k in 0..want.len() {
                    assert!(
                        (got[k] - want[k]).abs() < 1e-14,
                        "{ev:?} t{t}: {got:?} vs {want:?}"
                    );
                }
            }
        }
    }

    /// Random queries on five published networks — hard evidence on up to four variables,
    /// virtual evidence on one — against the junction tree's full propagation.
    #[test]
    fn equals_the_junction_tree_on_published_networks() {
        use rand::rngs::StdRng;
        use rand::{Rng, SeedableRng};
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/bif");
        let mut rng = StdRng::seed_from_u64(11);
        let mut checked = 0;
        for name in ["asia", "sachs", "child", "insurance", "alarm"] {
            let path = format!("{dir}/{name}.bif.gz");
            let net = crate::bn::bif::read_bif(std::path::Path::new(&path)).unwrap();
            let jt = JunctionTree::new(&net);
            let n = net.vars.len();
            let cards: Vec<usize> = net.vars.iter().map(|v| v.card()).collect();
            for _ in 0..40 {
                let mut vars: Vec<usize> = (0..n).collect();
                for i in 0..n {
                    vars.swap(i, rng.random_range(i..n));
                }
                let hard = rng.random_range(0..=4.min(n - 2));
                let mut ev: Vec<(usize, Evidence)> = vars[..hard]
                    .iter()
                    .map(|&v| (v, Evidence::Hard(rng.random_range(0..cards[v]))))
                    .collect();
                let soft = vars[hard];
                ev.push((
                    soft,
                    Evidence::Virtual((0..cards[soft]).map(|_| rng.random::<f64>()).collect()),
                ));
                let t = vars[hard + 1];
                let Ok(beliefs) = jt.query(&ev) else { continue };
                let want = beliefs.marginal(&jt, t);
                let got = plan(&net, &cards, &ev, t).run().unwrap();
                for k in 0..want.len() {
                    assert!((got[k] - want[k]).abs() < 1e-12, "{name} {ev:?} t{t}");
                }
                checked += 1;
            }
        }
        assert!(checked >= 150, "only {checked} possible queries");
    }

    #[test]
    fn barren_and_separated_variables_are_left_out() {
        let net = parse_bif(NET, "t.bif").unwrap();
        let cards: Vec<usize> = net.vars.iter().map(|v| v.card()).collect();
        // p(d): b and c are barren, only a is summed out, over one 2 × 2 table.
        let p = plan(&net, &cards, &[], 3);
        assert_eq!(p.order, vec![0]);
        assert_eq!(p.cost, 4.0);
        // p(c | b = x): a and d are separated by b.
        let p = plan(&net, &cards, &[(1, Evidence::Hard(0))], 2);
        assert!(p.order.is_empty());
        assert_eq!(p.factors.len(), 1);
    }

    #[test]
    fn impossible_relevant_evidence_is_reported() {
        let text = NET
            .replace("(y) 0.5, 0.3, 0.2", "(y) 0.0, 0.5, 0.5")
            .replace("table 0.3, 0.7", "table 1.0, 0.0");
        let net = parse_bif(&text, "t.bif").unwrap();
        let cards: Vec<usize> = net.vars.iter().map(|v| v.card()).collect();
        // p(c | b = x) reads only c's table: the impossibility of b = x lies in the part that
        // b separates from c, which is not propagated.
        let r = plan(&net, &cards, &[(1, Evidence::Hard(0))], 2).run();
        assert_eq!(r, Ok(vec![0.9, 0.1]));
        let r = plan(&net, &cards, &[(1, Evidence::Hard(0))], 3).run();
        assert_eq!(r, Err(InferenceError::Impossible));
    }
}
