//! Exact inference in a discrete Bayesian network with the junction tree (Hugin architecture;
//! Lauritzen & Spiegelhalter 1988, Jensen et al. 1990).
//!
//! Build: moralise the DAG, triangulate by greedy elimination (min-fill and min-weight are both
//! tried and the smaller total clique table kept), keep the maximal elimination cliques, and join them by a maximum
//! spanning tree on separator size — separators may be empty, so forests and disconnected
//! networks work. Each CPT goes to the smallest clique holding its family.
//!
//! Query: evidence enters the clique tables, one collect and one distribute pass make every
//! clique hold the joint of its variables and the evidence, and each marginal is read from the
//! smallest clique holding the variable. Messages are renormalised on the way up and their
//! scales summed in log space, so P(evidence) is exact and nothing underflows on large networks.
//!
//! Evidence kinds, kept distinct: hard (a state), virtual or likelihood evidence (Pearl: a
//! likelihood vector multiplied in, as pgmpy's `virtual_evidence`), and fixed-marginal (Jeffrey)
//! evidence (the posterior of the variable is set to the given distribution, by iterative
//! proportional fitting of likelihoods when there are several).

use crate::bn::Network;
use crate::bn::elimination::{Plan, ancestral_set};
use crate::bn::evidence::{Evidence, InferenceError};
use crate::bn::layout::{Offsets, strides};
use rayon::prelude::*;

/// Per-variable likelihood vectors: hard and virtual evidence as the tree absorbs it.
type Likelihoods = Vec<(usize, Vec<f64>)>;

/// Most bytes a compiled junction tree may take with one query's working tables (2 GiB): per
/// clique entry its potential, its calibrated prior and a query's copy (f64 each), and a u32
/// index into a smaller table for each tree edge at the clique and each CPT assigned to it
/// (see `tree_bytes`). munin, the largest of pgmpy's example networks (largest clique 10⁶
/// entries), compiles in about 0.5 GB. A denser network is refused with
/// [`InferenceError::TreeTooLarge`] instead of exhausting memory, and
/// [`crate::bn::inference::Engine`] answers it query by query.
pub const MAX_TREE_BYTES: f64 = (1u64 << 31) as f64;

/// Most table entries one query's variable elimination may hold at once (2²⁷: 1 GiB of f64).
pub const MAX_ELIMINATION_ENTRIES: f64 = (1u64 << 27) as f64;

#[derive(Clone, Debug)]
struct Clique {
    vars: Vec<usize>,
    cards: Vec<usize>,
    /// Product of the CPTs assigned here.
    potential: Vec<f64>,
}

#[derive(Clone, Debug)]
struct Edge {
    /// The clique nearer the root.
    parent: usize,
    child: usize,
    sep_len: usize,
    /// For every entry of the child clique, the separator entry it sums into.
    child_map: Vec<u32>,
    /// The same for the parent clique.
    parent_map: Vec<u32>,
}

/// A compiled junction tree of a network.
#[derive(Clone, Debug)]
pub struct JunctionTree {
    cards: Vec<usize>,
    cliques: Vec<Clique>,
    /// Edges in collect order (children before parents).
    edges: Vec<Edge>,
    /// Roots of the tree (one here: components are joined by empty separators).
    root: usize,
    /// Smallest clique holding each variable.
    home: Vec<usize>,
    /// Per variable, in its home clique's table: the stride of its index and its number of
    /// states (runs of `stride` entries share one of its states, cycling).
    layout: Vec<(usize, usize)>,
    /// Per clique, the index of the edge to its parent (unused for the root).
    up: Vec<usize>,
    /// Per variable: the clique holding its CPT, the projection of that clique's entries onto
    /// the family (parents…, variable), and the family table's size.
    families: Vec<(usize, Vec<u32>, usize)>,
    /// The calibrated tree without evidence: normalised clique marginals …
    prior_tables: Tables,
    /// … and separator marginals, per edge.
    prior_seps: Vec<Vec<f64>>,
    /// The network itself: its names for messages, its CPTs for variable elimination on a
    /// query's relevant part.
    net: Network,
}

/// What setting up one table costs variable elimination, in clique-table entries of the tree's
/// passes: measured by least squares over 100 random queries each on alarm and andes (a pass
/// costs 5–9 ns per clique entry, elimination 0.3–0.8 µs per table besides its entries).
const TABLE_SETUP: f64 = 64.0;

/// Clique tables of one propagation in one buffer (a query allocates once); a clique that the
/// propagation did not touch has an empty table.
#[derive(Clone, Debug, Default)]
struct Tables {
    buf: Vec<f64>,
    /// (start, length) in `buf` per clique.
    spans: Vec<(usize, usize)>,
}

impl Tables {
    fn gather<'a>(parts: impl Iterator<Item = Option<&'a [f64]>>) -> Self {
        let parts: Vec<Option<&[f64]>> = parts.collect();
        let total = parts.iter().flatten().map(|p| p.len()).sum();
        let mut buf = Vec::with_capacity(total);
        let spans = parts
            .into_iter()
            .map(|p| match p {
                Some(t) => {
                    let start = buf.len();
                    buf.extend_from_slice(t);
                    (start, t.len())
                }
                None => (0, 0),
            })
            .collect();
        Self { buf, spans }
    }

    fn is_empty(&self) -> bool {
        self.spans.is_empty()
    }
}

impl std::ops::Index<usize> for Tables {
    type Output = [f64];
    fn index(&self, c: usize) -> &[f64] {
        let (start, len) = self.spans[c];
        &self.buf[start..start + len]
    }
}

impl std::ops::IndexMut<usize> for Tables {
    fn index_mut(&mut self, c: usize) -> &mut [f64] {
        let (start, len) = self.spans[c];
        &mut self.buf[start..start + len]
    }
}

/// Beliefs after one propagation.
#[derive(Clone, Debug)]
pub struct Beliefs {
    tables: Tables,
    log_evidence: f64,
}

/// The bytes of a compiled tree with one query's working tables, from its cliques' entries
/// (`sizes`), the tree edges at each clique and the CPTs assigned to each: an entry holds three
/// f64 (potential, calibrated prior, a query's copy) and one u32 index per edge (into the
/// separator) and per CPT (into the family); the separators are smaller than their cliques and
/// are left out.
fn tree_bytes(sizes: &[f64], edges_at: &[usize], families_at: &[usize]) -> f64 {
    sizes
        .iter()
        .zip(edges_at.iter().zip(families_at))
        .map(|(&entries, (&e, &f))| entries * (3.0 * 8.0 + 4.0 * (e + f) as f64))
        .sum()
}

/// Sums a clique table into a separator table through a projection map.
fn marginalise(table: &[f64], map: &[u32], len: usize) -> Vec<f64> {
    let mut sep = vec![0.0; len];
    for (&k, &t) in map.iter().zip(table) {
        sep[k as usize] += t;
    }
    sep
}

/// Multiplies a clique table by ratio[k] = new[k] / old[k] (0 where old is 0) through a map.
fn absorb(table: &mut [f64], map: &[u32], new: &[f64], old: &[f64]) {
    let ratio: Vec<f64> = new
        .iter()
        .zip(old)
        .map(|(&n, &o)| if o > 0.0 { n / o } else { 0.0 })
        .collect();
    for (&k, t) in map.iter().zip(table.iter_mut()) {
        *t *= ratio[k as usize];
    }
}

/// The maximal cliques of a greedy elimination of the undirected graph `adj`: each step removes
/// the variable whose elimination adds the fewest fill edges (ties: smallest clique table), or
/// with `by_weight` the one with the smallest clique table (ties: fewest fill edges).
fn eliminate(adj: &[Vec<bool>], cards: &[usize], by_weight: bool) -> Vec<Vec<usize>> {
    let n = adj.len();
    let mut adj = adj.to_vec();
    let mut alive = vec![true; n];
    let mut cliques: Vec<Vec<usize>> = Vec::new();
    for _ in 0..n {
        let mut best = ((f64::INFINITY, f64::INFINITY), usize::MAX);
        for v in (0..n).filter(|&v| alive[v]) {
            let nb: Vec<usize> = (0..n).filter(|&u| alive[u] && adj[v][u]).collect();
            let mut fill = 0usize;
            for (i, &a) in nb.iter().enumerate() {
                for &b in &nb[i + 1..] {
                    if !adj[a][b] {
                        fill += 1;
                    }
                }
            }
            let weight: f64 =
                nb.iter().map(|&u| cards[u] as f64).product::<f64>() * cards[v] as f64;
            let key = if by_weight {
                (weight, fill as f64)
            } else {
                (fill as f64, weight)
            };
            if key < best.0 {
                best = (key, v);
            }
        }
        let v = best.1;
        let nb: Vec<usize> = (0..n).filter(|&u| alive[u] && adj[v][u]).collect();
        for &a in &nb {
            for &b in &nb {
                if a != b {
                    adj[a][b] = true;
                }
            }
        }
        let mut c: Vec<usize> = nb.into_iter().chain([v]).collect();
        c.sort_unstable();
        if !cliques.iter().any(|k| c.iter().all(|x| k.contains(x))) {
            cliques.retain(|k| !k.iter().all(|x| c.contains(x)));
            cliques.push(c);
        }
        alive[v] = false;
    }
    cliques
}

/// For each entry of a table over (vars, cards), the index of the entry of a table over the
/// sub-list `sub` (in its own order) that it projects to.
fn projection(vars: &[usize], cards: &[usize], sub: &[usize]) -> Vec<u32> {
    let sub_cards: Vec<usize> = sub
        .iter()
        .map(|v| cards[vars.iter().position(|x| x == v).expect("sub-list")])
        .collect();
    let sub_strides = strides(&sub_cards);
    // Stride in the sub-table of each variable of the big table (0 when absent).
    let step: Vec<usize> = vars
        .iter()
        .map(|v| {
            sub.iter()
                .position(|x| x == v)
                .map_or(0, |i| sub_strides[i])
        })
        .collect();
    Offsets::new(cards, step, 0).map(|k| k as u32).collect()
}

/// Checks one piece of evidence on variable `var` of `net`: a state index in range, or one
/// finite, non-negative, not all-zero value per state.
pub(crate) fn check_evidence(
    net: &Network,
    var: usize,
    ev: &Evidence,
) -> Result<(), InferenceError> {
    let bad = |message: String| InferenceError::BadEvidence {
        var: net.vars[var].name.clone(),
        message,
    };
    let r = net.vars[var].card();
    match ev {
        Evidence::Hard(k) if *k >= r => Err(bad(format!("state index {k} of {r}"))),
        Evidence::Virtual(l) | Evidence::Marginal(l) if l.len() != r => {
            Err(bad(format!("{} values for {r} states", l.len())))
        }
        Evidence::Virtual(l) | Evidence::Marginal(l)
            if l.iter().any(|x| !(x.is_finite() && *x >= 0.0)) =>
        {
            Err(bad("values must be finite and ≥ 0".into()))
        }
        Evidence::Virtual(l) | Evidence::Marginal(l) if l.iter().all(|x| *x == 0.0) => {
            Err(bad("all values are 0".into()))
        }
        _ => Ok(()),
    }
}

impl JunctionTree {
    /// Compiles the junction tree of `net`; panics where [`Self::try_new`] refuses.
    pub fn new(net: &Network) -> Self {
        Self::try_new(net).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Compiles the junction tree of `net`, or says that it would take more than
    /// [`MAX_TREE_BYTES`] (checked before any table is allocated).
    pub fn try_new(net: &Network) -> Result<Self, InferenceError> {
        let n = net.vars.len();
        let cards: Vec<usize> = net.vars.iter().map(|v| v.card()).collect();
        // Moral graph.
        let mut adj = vec![vec![false; n]; n];
        for (v, ps) in net.parents.iter().enumerate() {
            let fam: Vec<usize> = ps.iter().copied().chain([v]).collect();
            for &a in &fam {
                for &b in &fam {
                    if a != b {
                        adj[a][b] = true;
                    }
                }
            }
        }
        // Triangulate twice — greedy min-fill and greedy min-weight — and keep the cheaper.
        let clique_entries = |c: &Vec<usize>| c.iter().map(|&v| cards[v] as f64).product::<f64>();
        let size = |cs: &[Vec<usize>]| -> f64 { cs.iter().map(clique_entries).sum() };
        let by_fill = eliminate(&adj, &cards, false);
        let by_weight = eliminate(&adj, &cards, true);
        let raw_cliques = if size(&by_weight) < size(&by_fill) {
            by_weight
        } else {
            by_fill
        };
        let m = raw_cliques.len();
        // Maximum spanning tree on separator size (Kruskal), joining components by empty ones.
        let mut pairs: Vec<(usize, usize, usize)> = Vec::new();
        for i in 0..m {
            for j in (i + 1)..m {
                let s = raw_cliques[i]
                    .iter()
                    .filter(|x| raw_cliques[j].contains(x))
                    .count();
                pairs.push((s, i, j));
            }
        }
        pairs.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut comp: Vec<usize> = (0..m).collect();
        fn find(c: &mut [usize], x: usize) -> usize {
            let mut r = x;
            while c[r] != r {
                r = c[r];
            }
            let mut y = x;
            while c[y] != r {
                let next = c[y];
                c[y] = r;
                y = next;
            }
            r
        }
        let mut tree = vec![Vec::new(); m];
        for (_, i, j) in pairs {
            let (a, b) = (find(&mut comp, i), find(&mut comp, j));
            if a != b {
                comp[a] = b;
                tree[i].push(j);
                tree[j].push(i);
            }
        }
        // Each CPT goes into the smallest clique holding its family; the tree's size is known
        // before any table is allocated.
        let sizes: Vec<f64> = raw_cliques.iter().map(clique_entries).collect();
        let smallest_holding = |vars: &[usize]| {
            (0..m)
                .filter(|&c| vars.iter().all(|x| raw_cliques[c].contains(x)))
                .min_by(|&a, &b| sizes[a].total_cmp(&sizes[b]))
                .expect("a clique holds every family")
        };
        let fams: Vec<Vec<usize>> = (0..n)
            .map(|v| net.parents[v].iter().copied().chain([v]).collect())
            .collect();
        let family_home: Vec<usize> = fams.iter().map(|f| smallest_holding(f)).collect();
        let home: Vec<usize> = (0..n).map(|v| smallest_holding(&[v])).collect();
        let mut families_at = vec![0; m];
        family_home.iter().for_each(|&c| families_at[c] += 1);
        let edges_at: Vec<usize> = tree.iter().map(Vec::len).collect();
        let bytes = tree_bytes(&sizes, &edges_at, &families_at);
        if bytes > MAX_TREE_BYTES {
            return Err(InferenceError::TreeTooLarge {
                entries: sizes.iter().sum(),
                largest: sizes.iter().copied().fold(0.0, f64::max),
                bytes,
                limit: MAX_TREE_BYTES,
            });
        }
        let mut cliques: Vec<Clique> = raw_cliques
            .iter()
            .map(|vars| {
                let cc: Vec<usize> = vars.iter().map(|&v| cards[v]).collect();
                let size = cc.iter().product();
                Clique {
                    vars: vars.clone(),
                    cards: cc,
                    potential: vec![1.0; size],
                }
            })
            .collect();
        let mut families = Vec::with_capacity(n);
        for (v, (&target, fam)) in family_home.iter().zip(&fams).enumerate() {
            let c = &mut cliques[target];
            let map = projection(&c.vars, &c.cards, fam);
            for (p, &k) in c.potential.iter_mut().zip(&map) {
                *p *= net.cpts[v][k as usize];
            }
            families.push((target, map, net.cpts[v].len()));
        }
        // Orient the tree from clique 0; list edges children-first (reverse BFS order).
        let root = 0;
        let mut order = vec![root];
        let mut parent_of = vec![usize::MAX; m];
        parent_of[root] = root;
        let mut head = 0;
        while head < order.len() {
            let c = order[head];
            head += 1;
            for &d in &tree[c] {
                if parent_of[d] == usize::MAX {
                    parent_of[d] = c;
                    order.push(d);
                }
            }
        }
        let edges: Vec<Edge> = order
            .iter()
            .rev()
            .filter(|&&c| c != root)
            .map(|&c| {
                let p = parent_of[c];
                let sep: Vec<usize> = cliques[c]
                    .vars
                    .iter()
                    .copied()
                    .filter(|x| cliques[p].vars.contains(x))
                    .collect();
                let sep_len = sep.iter().map(|&v| cards[v]).product();
                Edge {
                    parent: p,
                    child: c,
                    sep_len,
                    child_map: projection(&cliques[c].vars, &cliques[c].cards, &sep),
                    parent_map: projection(&cliques[p].vars, &cliques[p].cards, &sep),
                }
            })
            .collect();
        let mut up = vec![usize::MAX; m];
        for (i, e) in edges.iter().enumerate() {
            up[e.child] = i;
        }
        let layout = (0..n)
            .map(|v| {
                let c = &cliques[home[v]];
                let pos = c
                    .vars
                    .iter()
                    .position(|&x| x == v)
                    .expect("home clique holds the variable");
                (c.cards[pos + 1..].iter().product(), c.cards[pos])
            })
            .collect();
        let mut jt = Self {
            cards,
            cliques,
            edges,
            root,
            home,
            layout,
            up,
            families,
            prior_tables: Tables::default(),
            prior_seps: Vec::new(),
            net: net.clone(),
        };
        // Calibrate once without evidence; targeted queries start from here. A network whose
        // tables have no mass (all-zero CPT rows everywhere) keeps empty priors and is answered
        // by full propagation only.
        if let Ok(b) = jt.propagate_likelihoods(&[]) {
            jt.prior_seps = jt
                .edges
                .iter()
                .map(|e| marginalise(&b.tables[e.child], &e.child_map, e.sep_len))
                .collect();
            jt.prior_tables = b.tables;
        }
        Ok(jt)
    }

    /// Number of variables.
    pub fn n_vars(&self) -> usize {
        self.cards.len()
    }

    /// Largest clique table (entries).
    pub fn max_clique_size(&self) -> usize {
        self.cliques
            .iter()
            .map(|c| c.potential.len())
            .max()
            .unwrap_or(0)
    }

    /// Multiplies the home-clique table of `v` by the likelihood `l` of v's states.
    fn multiply_likelihood(&self, table: &mut [f64], v: usize, l: &[f64]) {
        let (stride, card) = self.layout[v];
        let mut k = 0;
        for run in table.chunks_mut(stride) {
            let lk = l[k];
            run.iter_mut().for_each(|t| *t *= lk);
            k = if k + 1 == card { 0 } else { k + 1 };
        }
    }

    /// One propagation with hard and virtual evidence given as per-variable likelihoods, over
    /// the whole tree from the clique potentials.
    fn propagate_likelihoods(&self, lik: &[(usize, Vec<f64>)]) -> Result<Beliefs, InferenceError> {
        let tables = Tables::gather(self.cliques.iter().map(|c| Some(&c.potential[..])));
        self.hugin(tables, lik, self.root, |_| true, None)
    }

    /// Hugin passes over the subtree of cliques where `inside` holds, whose top is `top`:
    /// evidence likelihoods into their home cliques, collect to `top` (each message normalised,
    /// its scale summed in log space), distribute back down. `start_seps` are the separators the
    /// tables are calibrated to — collect messages are divided by them — or `None` when the
    /// tables are bare potentials.
    fn hugin(
        &self,
        mut tables: Tables,
        lik: &[(usize, Vec<f64>)],
        top: usize,
        inside: impl Fn(usize) -> bool,
        start_seps: Option<&[Vec<f64>]>,
    ) -> Result<Beliefs, InferenceError> {
        for (v, l) in lik {
            self.multiply_likelihood(&mut tables[self.home[*v]], *v, l);
        }
        let below_top = |c: usize| inside(c) && c != top;
        let mut log_evidence = 0.0;
        let mut sent: Vec<Vec<f64>> = vec![Vec::new(); self.edges.len()];
        // Collect towards the top (edges are stored children first).
        for (i, e) in self.edges.iter().enumerate() {
            if !below_top(e.child) {
                continue;
            }
            let mut sep = marginalise(&tables[e.child], &e.child_map, e.sep_len);
            let s: f64 = sep.iter().sum();
            if s.is_nan() || s <= 0.0 {
                return Err(InferenceError::Impossible);
            }
            sep.iter_mut().for_each(|x| *x /= s);
            log_evidence += s.ln();
            match start_seps {
                Some(old) => absorb(&mut tables[e.parent], &e.parent_map, &sep, &old[i]),
                None => {
                    for (&k, t) in e.parent_map.iter().zip(tables[e.parent].iter_mut()) {
                        *t *= sep[k as usize];
                    }
                }
            }
            sent[i] = sep;
        }
        let z: f64 = tables[top].iter().sum();
        if z.is_nan() || z <= 0.0 {
            return Err(InferenceError::Impossible);
        }
        log_evidence += z.ln();
        tables[top].iter_mut().for_each(|t| *t /= z);
        // Distribute back down, dividing out what each child sent.
        for (i, e) in self.edges.iter().enumerate().rev() {
            if !below_top(e.child) {
                continue;
            }
            let sep = marginalise(&tables[e.parent], &e.parent_map, e.sep_len);
            let child = &mut tables[e.child];
            absorb(child, &e.child_map, &sep, &sent[i]);
            let s: f64 = child.iter().sum();
            if s > 0.0 {
                child.iter_mut().for_each(|t| *t /= s);
            }
        }
        Ok(Beliefs {
            tables,
            log_evidence,
        })
    }

    /// Evidence as per-variable likelihoods, checked; `None` when some of it is fixed-marginal.
    fn likelihoods(
        &self,
        evidence: &[(usize, Evidence)],
    ) -> Result<Option<Likelihoods>, InferenceError> {
        let mut lik = Vec::with_capacity(evidence.len());
        for (v, ev) in evidence {
            check_evidence(&self.net, *v, ev)?;
            match ev {
                Evidence::Hard(k) => {
                    let mut l = vec![0.0; self.cards[*v]];
                    l[*k] = 1.0;
                    lik.push((*v, l));
                }
                Evidence::Virtual(l) => lik.push((*v, l.clone())),
                Evidence::Marginal(_) => return Ok(None),
            }
        }
        Ok(Some(lik))
    }

    /// Like [`Self::query`], but only the beliefs of the cliques holding `targets` are made
    /// current (read them with [`Beliefs::marginal`] for those variables only). It starts from the
    /// calibrated tree without evidence and passes Hugin ratio messages only inside the smallest
    /// subtree joining the evidence and the targets — elsewhere every message would be 1 — which
    /// is what makes single queries fast. Falls back to full propagation for fixed-marginal
    /// evidence.
    pub fn query_targets(
        &self,
        evidence: &[(usize, Evidence)],
        targets: &[usize],
    ) -> Result<Beliefs, InferenceError> {
        let Some(lik) = self.likelihoods(evidence)? else {
            return self.query(evidence);
        };
        if targets.is_empty() || self.prior_tables.is_empty() {
            return self.query(evidence);
        }
        let (top, inside) = self.subtree(evidence, targets);
        self.subtree_pass(&lik, top, &inside)
    }

    /// Hugin ratio messages from the calibrated prior inside one subtree.
    fn subtree_pass(
        &self,
        lik: &[(usize, Vec<f64>)],
        top: usize,
        inside: &[bool],
    ) -> Result<Beliefs, InferenceError> {
        let tables = Tables::gather(
            (0..self.cliques.len()).map(|c| inside[c].then(|| &self.prior_tables[c])),
        );
        self.hugin(tables, lik, top, |c| inside[c], Some(&self.prior_seps))
    }

    /// The smallest subtree joining the home cliques of the evidence and the targets, in the
    /// tree's own orientation: count how many of their root paths pass each clique; the lowest
    /// clique all paths pass is the subtree's top, and the subtree is every counted clique below
    /// it. Returns the top and, per clique, whether it is inside.
    fn subtree(&self, evidence: &[(usize, Evidence)], targets: &[usize]) -> (usize, Vec<bool>) {
        let m = self.cliques.len();
        let mut homes: Vec<usize> = evidence
            .iter()
            .map(|(v, _)| self.home[*v])
            .chain(targets.iter().map(|&t| self.home[t]))
            .collect();
        homes.sort_unstable();
        homes.dedup();
        let mut count = vec![0usize; m];
        for &h in &homes {
            let mut c = h;
            loop {
                count[c] += 1;
                if c == self.root {
                    break;
                }
                c = self.edges[self.up[c]].parent;
            }
        }
        let mut top = homes[0];
        while count[top] < homes.len() {
            top = self.edges[self.up[top]].parent;
        }
        let inside = (0..m)
            .map(|c| count[c] > 0 && (count[c] < homes.len() || c == top))
            .collect();
        (top, inside)
    }

    /// The posterior marginal of `target`, by whichever is cheaper for this query: the subtree
    /// pass of [`Self::query_targets`], or variable elimination on the part of the network the
    /// query depends on (barren variables and evidence the target is separated from left out;
    /// `bn::elimination`). Costs are counted in table entries: the subtree's clique tables
    /// against the CPT entries elimination reads, the tables it multiplies and
    /// `TABLE_SETUP` per table. On networks with a large clique that most queries cross
    /// (andes) elimination wins; on small trees (alarm) the subtree pass mostly does. Evidence
    /// the target is separated from is not propagated, so an impossible combination of it goes
    /// unnoticed on the elimination path.
    pub fn posterior(
        &self,
        evidence: &[(usize, Evidence)],
        target: usize,
    ) -> Result<Vec<f64>, InferenceError> {
        let mut one = self.marginals(evidence, &[target])?;
        Ok(one.pop().expect("one target, one marginal"))
    }

    /// The posterior marginal of each of `targets`, by whichever is cheaper for the set, with
    /// the costs of [`Self::posterior`]: one subtree pass joining the evidence and all targets,
    /// or one elimination per target (in parallel). A tree near its size limit whose queries
    /// each touch a few families is the case for the second: a 100-stream network with a
    /// 10⁸-entry tree answered 98 marginals in 14 s by the pass, in 25 ms by elimination.
    pub fn marginals(
        &self,
        evidence: &[(usize, Evidence)],
        targets: &[usize],
    ) -> Result<Vec<Vec<f64>>, InferenceError> {
        match self.elimination_plans(evidence, targets)? {
            Some(plans) => plans.into_par_iter().map(Plan::run).collect(),
            None => {
                let beliefs = self.query_targets(evidence, targets)?;
                Ok(targets.iter().map(|&v| beliefs.marginal(self, v)).collect())
            }
        }
    }

    /// One elimination plan per target where together they cost fewer table entries than the
    /// subtree pass, else `None` (also for fixed-marginal evidence, which only the tree takes).
    /// Elimination reads the relevant CPTs and sets up a table for each: where the subtree's
    /// tables cost no more than that, the tree is cheaper before any plan is made.
    pub(crate) fn elimination_plans(
        &self,
        evidence: &[(usize, Evidence)],
        targets: &[usize],
    ) -> Result<Option<Vec<Plan<'_>>>, InferenceError> {
        if self.likelihoods(evidence)?.is_none()
            || self.prior_tables.is_empty()
            || targets.is_empty()
        {
            return Ok(None);
        }
        let (_, inside) = self.subtree(evidence, targets);
        let tree_cost: f64 = (0..self.cliques.len())
            .filter(|&c| inside[c])
            .map(|c| self.cliques[c].potential.len() as f64)
            .sum();
        let keeps: Vec<Vec<bool>> = targets
            .iter()
            .map(|&t| ancestral_set(&self.net, evidence.iter().map(|(v, _)| *v).chain([t])))
            .collect();
        let mut cpt_entries = 0.0;
        let mut bound = 0.0;
        for keep in &keeps {
            let kept = (0..keep.len()).filter(|&v| keep[v]);
            let (entries, tables) = kept.fold((0.0, 0.0), |(e, t), v| {
                (e + self.net.cpts[v].len() as f64, t + 1.0)
            });
            cpt_entries += entries;
            bound += entries + TABLE_SETUP * (tables - evidence.len() as f64);
        }
        if bound >= tree_cost {
            return Ok(None);
        }
        let plans: Vec<Plan<'_>> = targets
            .iter()
            .zip(&keeps)
            .map(|(&t, keep)| Plan::new(&self.net, &self.cards, keep, evidence, t))
            .collect();
        let cost: f64 = plans
            .iter()
            .map(|p| p.cost() + TABLE_SETUP * p.n_factors() as f64)
            .sum::<f64>()
            + cpt_entries;
        Ok((cost < tree_cost).then_some(plans))
    }

    /// Propagates `evidence` (at most one entry per variable).
    pub fn query(&self, evidence: &[(usize, Evidence)]) -> Result<Beliefs, InferenceError> {
        let (fixed_ev, other): (Vec<_>, Vec<_>) = evidence
            .iter()
            .cloned()
            .partition(|(_, e)| matches!(e, Evidence::Marginal(_)));
        let mut lik = self
            .likelihoods(&other)?
            .expect("no fixed-marginal evidence left");
        let mut fixed: Vec<(usize, Vec<f64>)> = Vec::new();
        for (v, ev) in &fixed_ev {
            check_evidence(&self.net, *v, ev)?;
            if let Evidence::Marginal(q) = ev {
                let s: f64 = q.iter().sum();
                fixed.push((*v, q.iter().map(|x| x / s).collect()));
            }
        }
        if fixed.is_empty() {
            return self.propagate_likelihoods(&lik);
        }
        // Jeffrey's rule by iterative proportional fitting of one likelihood per fixed variable.
        const ROUNDS: usize = 500;
        let base = lik.len();
        for (v, _) in &fixed {
            lik.push((*v, vec![1.0; self.cards[*v]]));
        }
        for _ in 0..ROUNDS {
            let mut worst: f64 = 0.0;
            for (i, (v, q)) in fixed.iter().enumerate() {
                let b = self.propagate_likelihoods(&lik)?;
                let p = b.marginal(self, *v);
                let l = &mut lik[base + i].1;
                for k in 0..q.len() {
                    if q[k] > 0.0 && p[k] <= 0.0 {
                        return Err(InferenceError::MarginalUnreachable(
                            self.net.vars[*v].name.clone(),
                        ));
                    }
                    worst = worst.max((p[k] - q[k]).abs());
                    l[k] = if q[k] > 0.0 { l[k] * q[k] / p[k] } else { 0.0 };
                }
                let s: f64 = l.iter().sum();
                l.iter_mut().for_each(|x| *x /= s);
            }
            if worst < 1e-14 {
                return self.propagate_likelihoods(&lik);
            }
        }
        Err(InferenceError::NoConvergence(ROUNDS))
    }

    /// Joint posterior of `targets` (the first most significant in the flat result, the last
    /// fastest). Read from one clique when they share one, otherwise by conditioning on each
    /// joint state of all but the first target in turn.
    pub fn joint(
        &self,
        targets: &[usize],
        evidence: &[(usize, Evidence)],
    ) -> Result<Vec<f64>, InferenceError> {
        let b = self.query(evidence)?;
        if let Some(c) = (0..self.cliques.len())
            .filter(|&c| targets.iter().all(|t| self.cliques[c].vars.contains(t)))
            .min_by_key(|&c| self.cliques[c].potential.len())
        {
            let cl = &self.cliques[c];
            let size: usize = targets.iter().map(|&t| self.cards[t]).product();
            let mut out = vec![0.0; size];
            for (&k, &t) in projection(&cl.vars, &cl.cards, targets)
                .iter()
                .zip(&b.tables[c])
            {
                out[k as usize] += t;
            }
            return Ok(out);
        }
        // p(t1, rest | e) = p(rest | e) p(t1 | rest, e), rest enumerated as hard evidence.
        let (first, rest) = (targets[0], &targets[1..]);
        let rest_joint = self.joint(rest, evidence)?;
        let r0 = self.cards[first];
        let mut out = vec![0.0; r0 * rest_joint.len()];
        let rest_cards: Vec<usize> = rest.iter().map(|&t| self.cards[t]).collect();
        for (j, &pj) in rest_joint.iter().enumerate() {
            if pj <= 0.0 {
                continue;
            }
            let mut ev: Vec<(usize, Evidence)> = evidence.to_vec();
            let mut rem = j;
            for i in (0..rest.len()).rev() {
                ev.retain(|(v, _)| *v != rest[i]);
                ev.push((rest[i], Evidence::Hard(rem % rest_cards[i])));
                rem /= rest_cards[i];
            }
            let m = self.query(&ev)?.marginal(self, first);
            for k in 0..r0 {
                out[k * rest_joint.len() + j] = pj * m[k];
            }
        }
        Ok(out)
    }
}

impl Beliefs {
    /// Posterior marginal of variable `v`.
    ///
    /// # Panics
    /// When `v` was not a target of the [`JunctionTree::query_targets`] that made these beliefs
    /// (its clique was not propagated; reading it would give no distribution).
    pub fn marginal(&self, jt: &JunctionTree, v: usize) -> Vec<f64> {
        let (stride, card) = jt.layout[v];
        assert!(
            !self.tables[jt.home[v]].is_empty(),
            "variable {v} was not a target of this query"
        );
        let mut out = vec![0.0; card];
        let mut k = 0;
        for run in self.tables[jt.home[v]].chunks(stride) {
            out[k] += crate::linalg::sum(run);
            k = if k + 1 == card { 0 } else { k + 1 };
        }
        let s: f64 = out.iter().sum();
        out.iter_mut().for_each(|x| *x /= s);
        out
    }

    /// Posterior joint of variable `v` and its parents, as a table laid out like its CPT (row =
    /// parent configuration, first parent most significant), summing to 1. Needs beliefs from
    /// [`JunctionTree::query`] (all cliques current).
    pub fn family(&self, jt: &JunctionTree, v: usize) -> Vec<f64> {
        let (c, map, len) = &jt.families[v];
        let mut out = vec![0.0; *len];
        for (&k, &t) in map.iter().zip(&self.tables[*c]) {
            out[k as usize] += t;
        }
        let s: f64 = out.iter().sum();
        out.iter_mut().for_each(|x| *x /= s);
        out
    }

    /// log P(evidence) for hard and virtual evidence (with virtual evidence, the likelihood of
    /// the virtual observations). With fixed-marginal evidence it includes the fitted
    /// likelihoods and is not a probability of the evidence.
    pub fn log_evidence(&self) -> f64 {
        self.log_evidence
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::bn::bif::parse_bif;

    /// Brute-force marginals by enumerating the joint.
    pub(crate) fn brute_force(
        net: &Network,
        evidence: &[(usize, Evidence)],
        target: usize,
    ) -> (Vec<f64>, f64) {
        let mut out = vec![0.0; net.vars[target].card()];
        let mut z = 0.0;
        net.for_each_joint(|x, mut p| {
            for (v, ev) in evidence {
                p *= match ev {
                    Evidence::Hard(k) => (x[*v] == *k) as u8 as f64,
                    Evidence::Virtual(l) => l[x[*v]],
                    Evidence::Marginal(_) => unreachable!(),
                };
            }
            out[x[target]] += p;
            z += p;
        });
        out.iter_mut().for_each(|v| *v /= z);
        (out, z)
    }

    /// No evidence, hard, hard with virtual, and evidence in both components of the forest.
    fn evidence_cases() -> Vec<Vec<(usize, Evidence)>> {
        vec![
            vec![],
            vec![(3, Evidence::Hard(1))],
            vec![
                (3, Evidence::Hard(0)),
                (1, Evidence::Virtual(vec![0.2, 1.0, 0.5])),
            ],
            vec![(4, Evidence::Hard(1)), (2, Evidence::Hard(0))],
        ]
    }

    const NET: &str = "variable a { type discrete [ 2 ] { 0, 1 }; }\nvariable b { type discrete [ 3 ] { x, y, z }; }\n\
        variable c { type discrete [ 2 ] { u, v }; }\nvariable d { type discrete [ 2 ] { p, q }; }\n\
        variable e { type discrete [ 2 ] { s, t }; }\n\
        probability ( a ) { table 0.3, 0.7; }\nprobability ( b | a ) { (0) 0.2, 0.5, 0.3; (1) 0.6, 0.1, 0.3; }\n\
        probability ( c | a, b ) { (0, x) 0.1, 0.9; (0, y) 0.4, 0.6; (0, z) 0.5, 0.5; (1, x) 0.7, 0.3; (1, y) 0.2, 0.8; (1, z) 0.9, 0.1; }\n\
        probability ( d | c ) { (u) 0.25, 0.75; (v) 0.6, 0.4; }\nprobability ( e ) { table 0.45, 0.55; }\n";

    #[test]
    fn marginals_and_evidence_probability_equal_enumeration_on_a_forest() {
        let net = parse_bif(NET, "t.bif").unwrap();
        let jt = JunctionTree::new(&net);
        let cases = evidence_cases();
        for ev in &cases {
            let b = jt.query(ev).unwrap();
            for t in 0..5 {
                let (expect, z) = brute_force(&net, ev, t);
                let got = b.marginal(&jt, t);
                for k in 0..expect.len() {
                    assert!(
                        (got[k] - expect[k]).abs() < 1e-14,
                        "{ev:?} target {t}: {got:?} vs {expect:?}"
                    );
                }
                assert!((b.log_evidence() - z.ln()).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn targeted_queries_equal_full_propagation() {
        let net = parse_bif(NET, "t.bif").unwrap();
        let jt = JunctionTree::new(&net);
        let cases = evidence_cases();
        for ev in &cases {
            let full = jt.query(ev).unwrap();
            for t in 0..5 {
                for other in 0..5 {
                    let b = jt.query_targets(ev, &[t, other]).unwrap();
                    for v in [t, other] {
                        let (a, f) = (b.marginal(&jt, v), full.marginal(&jt, v));
                        for k in 0..a.len() {
                            assert!((a[k] - f[k]).abs() < 1e-14, "{ev:?} {v}: {a:?} vs {f:?}");
                        }
                    }
                    assert!((b.log_evidence() - full.log_evidence()).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn fixed_marginal_evidence_sets_the_posterior() {
        let net = parse_bif(NET, "t.bif").unwrap();
        let jt = JunctionTree::new(&net);
        let q = vec![0.1, 0.6, 0.3];
        let b = jt.query(&[(1, Evidence::Marginal(q.clone()))]).unwrap();
        let got = b.marginal(&jt, 1);
        for k in 0..3 {
            assert!((got[k] - q[k]).abs() < 1e-13);
        }
        // Jeffrey's rule: p'(a) = Σ_b p(a | b) q(b).
        let mut expect = [0.0; 2];
        for (bk, qb) in q.iter().enumerate() {
            let (pa, _) = brute_force(&net, &[(1, Evidence::Hard(bk))], 0);
            expect[0] += qb * pa[0];
            expect[1] += qb * pa[1];
        }
        let pa = b.marginal(&jt, 0);
        assert!((pa[0] - expect[0]).abs() < 1e-13);
    }

    #[test]
    fn joints_and_impossible_evidence() {
        let net = parse_bif(NET, "t.bif").unwrap();
        let jt = JunctionTree::new(&net);
        // p(a, d) and p(a, e) (different cliques) against enumeration through conditioning.
        for (x, y) in [(0usize, 3usize), (0, 4), (1, 3)] {
            let j = jt.joint(&[x, y], &[]).unwrap();
            let (py, _) = brute_force(&net, &[], y);
            for ky in 0..net.vars[y].card() {
                let (px, _) = brute_force(&net, &[(y, Evidence::Hard(ky))], x);
                for kx in 0..net.vars[x].card() {
                    let e = py[ky] * px[kx];
                    let got = j[kx * net.vars[y].card() + ky];
                    assert!((got - e).abs() < 1e-14, "p({x}={kx},{y}={ky}) {got} vs {e}");
                }
            }
        }
        let zero = "variable a { type discrete [ 2 ] { 0, 1 }; }\nvariable b { type discrete [ 2 ] { 0, 1 }; }\n\
            probability ( a ) { table 1.0, 0.0; }\nprobability ( b | a ) { (0) 1.0, 0.0; (1) 0.5, 0.5; }\n";
        let net = parse_bif(zero, "z.bif").unwrap();
        let jt = JunctionTree::new(&net);
        assert_eq!(
            jt.query(&[(1, Evidence::Hard(1))]).unwrap_err(),
            InferenceError::Impossible
        );
        assert!(matches!(
            jt.query(&[(0, Evidence::Marginal(vec![0.5, 0.5]))])
                .unwrap_err(),
            InferenceError::MarginalUnreachable(_)
        ));
    }

    /// The budget counts what a compiled tree holds: its potentials, calibrated priors and one
    /// query's tables, and every index map of its edges and families.
    #[test]
    fn the_tree_bytes_are_what_the_tree_holds() {
        let net = band(14, 4);
        let jt = JunctionTree::new(&net);
        let sizes: Vec<f64> = jt
            .cliques
            .iter()
            .map(|c| c.potential.len() as f64)
            .collect();
        let mut edges_at = vec![0; sizes.len()];
        let mut families_at = vec![0; sizes.len()];
        let mut maps = 0;
        for e in &jt.edges {
            edges_at[e.parent] += 1;
            edges_at[e.child] += 1;
            maps += e.child_map.len() + e.parent_map.len();
        }
        for (c, map, _) in &jt.families {
            families_at[*c] += 1;
            maps += map.len();
        }
        let entries: usize = jt.cliques.iter().map(|c| c.potential.len()).sum();
        assert_eq!(jt.prior_tables.buf.len(), entries);
        let query = jt
            .propagate_likelihoods(&[(0, vec![1.0, 0.0, 0.0, 0.0])])
            .unwrap();
        assert_eq!(query.tables.buf.len(), entries);
        let held = 8 * (entries + jt.prior_tables.buf.len() + query.tables.buf.len()) + 4 * maps;
        assert!(jt.edges.len() > 5 && maps > 2 * entries, "{maps} {entries}");
        assert_eq!(tree_bytes(&sizes, &edges_at, &families_at), held as f64);
    }

    /// `n` variables of `states` states, each a child of the previous one and of the one ten
    /// back.
    fn band(n: usize, states: usize) -> Network {
        let parents: Vec<Vec<usize>> = (0..n)
            .map(|i| match i {
                0 => vec![],
                1..=9 => vec![i - 1],
                _ => vec![i - 10, i - 1],
            })
            .collect();
        let p = 1.0 / states as f64;
        Network {
            name: "band".into(),
            vars: (0..n)
                .map(|i| crate::bn::Variable {
                    name: format!("v{i}"),
                    states: (0..states).map(|k| format!("s{k}")).collect(),
                })
                .collect(),
            cpts: parents
                .iter()
                .map(|ps| vec![p; states.pow(ps.len() as u32 + 1)])
                .collect(),
            parents,
        }
    }

    /// A network whose tables would not fit is refused with its sizes, not compiled: 40
    /// variables of 8 states, each a child of the previous one and of the one ten back, give
    /// cliques of about eleven variables (8¹¹ entries), while every CPT has 512.
    #[test]
    fn a_tree_too_large_is_refused_not_built() {
        match JunctionTree::try_new(&band(40, 8)) {
            Err(InferenceError::TreeTooLarge {
                entries,
                largest,
                bytes,
                ..
            }) => {
                assert!(bytes > MAX_TREE_BYTES && entries >= largest, "{largest}");
            }
            other => panic!(
                "expected TreeTooLarge, got {:?}",
                other.map(|t| t.max_clique_size())
            ),
        }
    }
}
