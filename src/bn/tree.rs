//! Local structure: a CPT whose rows are tied by a decision tree over the parents' states
//! (Friedman & Goldszmidt 1996, *Learning Bayesian networks with local structure*; Chickering,
//! Heckerman & Meek 1997), scored by BIC or by BDeu.
//!
//! A full table pays for every parent configuration: task | obcl, upos, dir with 6 × 3 × 8
//! configurations and 4 tasks is 432 parameters, which BIC's ½ ln N each will not buy at a few
//! thousand rows even when `dir` matters for one class only. A tree asks one question per node —
//! "is parent p in state v?" — and keeps a distribution over the child at each leaf, so the
//! family pays (r − 1) parameters per leaf and only where the data say the answer differs.
//!
//! The tree is grown greedily from the family's counts: at a node, the split of largest gain,
//! S(yes) + S(no) − S(node), is made when the gain is positive, and both sides are grown the
//! same way; ties go to the first parent and the smallest state, so the tree is a function of
//! the counts. The family's score is its leaves' Σ_l S(l), with a leaf's S by [`LeafScore`]:
//!
//! - BIC: Σ_k N_lk ln(N_lk / N_l) − ½ ln N (r − 1);
//! - BDeu with equivalent sample size α (Chickering, Heckerman & Meek's Bayesian score of a
//!   tree, the leaf a Dirichlet over the child whose weight is the α of the configurations it
//!   holds, α_l = α c_l / q with c_l of the q configurations, observed or not):
//!   lnΓ(α_l) − lnΓ(N_l + α_l) + Σ_k [lnΓ(N_lk + α_l / r) − lnΓ(α_l / r)]. A tree with one
//!   leaf per configuration is the BDeu table; asymptotically a leaf costs ½ ln N_l per
//!   parameter rather than BIC's ½ ln N, so a split deep in the tree, among few rows, is cheaper.
//!
//! A tree that never asks about one of its parents is the tree of the smaller family; such a
//! family scores −∞, so that a search keeps the parents its trees use. The network's CPT rows
//! of configurations that share a leaf are that leaf's estimate (`estimate::fit_parameters_with`
//! with rows tied by the family's tree, `Rows::Tree` or `Rows::BdeuTree`).

use libm::lgamma;

/// One node of a tree: a leaf (its index), or the question "is parent `parent` in state
/// `state`?" with the node to go to on yes and on no.
#[derive(Clone, Debug, PartialEq)]
enum Node {
    Leaf(usize),
    Split {
        parent: usize,
        state: usize,
        yes: usize,
        no: usize,
    },
}

/// A family's tree over its parents' states (the parents in the family's order).
#[derive(Clone, Debug, PartialEq)]
pub struct Tree {
    nodes: Vec<Node>,
    leaves: usize,
    /// Each parent's number of states.
    cards: Vec<usize>,
}

/// How a leaf is scored (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LeafScore {
    Bic,
    /// BDeu with this equivalent sample size.
    Bdeu(f64),
}

/// A grown tree and its score.
#[derive(Clone, Debug)]
pub struct Grown {
    pub tree: Tree,
    /// Σ over leaves of the leaf's score.
    pub score: f64,
    /// Whether the tree asks about every parent.
    pub uses_every_parent: bool,
}

impl Tree {
    /// The number of leaves: the CPT's distinct rows.
    pub fn leaves(&self) -> usize {
        self.leaves
    }

    /// The leaf of a parent configuration (its index in the family's counts, the first parent
    /// most significant).
    pub fn leaf_of(&self, config: usize) -> usize {
        let mut at = 0;
        loop {
            match self.nodes[at] {
                Node::Leaf(l) => return l,
                Node::Split {
                    parent,
                    state,
                    yes,
                    no,
                } => {
                    at = if self.state_of(config, parent) == state {
                        yes
                    } else {
                        no
                    }
                }
            }
        }
    }

    fn state_of(&self, config: usize, parent: usize) -> usize {
        let stride: usize = self.cards[parent + 1..].iter().product();
        config / stride % self.cards[parent]
    }
}

/// Grows the tree of a family by `leaf` from its q×r counts (row = parent configuration, the
/// first parent most significant), `cards` the parents' numbers of states, `n_total` the rows'
/// total weight.
pub fn grow(counts: &[f64], cards: &[usize], r: usize, n_total: f64, leaf: LeafScore) -> Grown {
    let q: usize = cards.iter().product();
    debug_assert_eq!(counts.len(), q * r);
    let mut grower = Grower {
        counts,
        r,
        leaf,
        penalty: 0.5 * n_total.ln() * (r - 1) as f64,
        q: q as f64,
        used: vec![false; cards.len()],
        tree: Tree {
            nodes: Vec::new(),
            leaves: 0,
            cards: cards.to_vec(),
        },
    };
    let seen: Vec<usize> = (0..q)
        .filter(|&c| counts[c * r..(c + 1) * r].iter().any(|&x| x > 0.0))
        .collect();
    let score = grower.node(seen, cards.to_vec());
    Grown {
        tree: grower.tree,
        score,
        uses_every_parent: grower.used.iter().all(|&u| u),
    }
}

/// A tree being grown: its nodes are pushed into `tree` as they are made.
struct Grower<'a> {
    counts: &'a [f64],
    r: usize,
    leaf: LeafScore,
    /// BIC's ½ ln N (r − 1).
    penalty: f64,
    /// The family's number of parent configurations.
    q: f64,
    used: Vec<bool>,
    tree: Tree,
}

impl Grower<'_> {
    /// The score of a leaf with child counts `counts` over `configs` parent configurations
    /// (observed or not).
    fn leaf_score(&self, counts: &[f64], configs: usize) -> f64 {
        match self.leaf {
            LeafScore::Bic => log_likelihood(counts) - self.penalty,
            LeafScore::Bdeu(ess) => {
                let a = ess * configs as f64 / self.q;
                let ak = a / self.r as f64;
                let n: f64 = counts.iter().sum();
                let lg_ak = lgamma(ak);
                // An empty cell adds lnΓ(α_k) − lnΓ(α_k) = 0 exactly: skipped.
                lgamma(a) - lgamma(n + a)
                    + counts
                        .iter()
                        .filter(|&&c| c > 0.0)
                        .map(|&c| lgamma(c + ak) - lg_ak)
                        .sum::<f64>()
            }
        }
    }

    /// Grows the subtree of the configurations `configs` (those with counts; their parents
    /// range over `sizes[p]` states each) and returns its score; the subtree's root is the
    /// node pushed first.
    fn node(&mut self, configs: Vec<usize>, sizes: Vec<usize>) -> f64 {
        let r = self.r;
        let at = self.tree.nodes.len();
        self.tree.nodes.push(Node::Leaf(usize::MAX));
        let mut total = vec![0.0; r];
        // by_state[p][v·r + k]: the counts of child state k where parent p is in state v.
        let mut by_state: Vec<Vec<f64>> =
            self.tree.cards.iter().map(|&c| vec![0.0; c * r]).collect();
        for &c in &configs {
            let row = &self.counts[c * r..(c + 1) * r];
            for (t, &x) in total.iter_mut().zip(row) {
                *t += x;
            }
            for (p, table) in by_state.iter_mut().enumerate() {
                let v = self.tree.state_of(c, p);
                for (t, &x) in table[v * r..(v + 1) * r].iter_mut().zip(row) {
                    *t += x;
                }
            }
        }
        let here_configs: usize = sizes.iter().product();
        let here = self.leaf_score(&total, here_configs);
        let mut best: Option<(usize, usize, f64)> = None;
        let mut rest = vec![0.0; r];
        for (p, table) in by_state.iter().enumerate() {
            for (v, yes) in table.chunks(r).enumerate() {
                for ((o, &t), &y) in rest.iter_mut().zip(&total).zip(yes) {
                    *o = (t - y).max(0.0);
                }
                let (n_yes, n_no): (f64, f64) = (yes.iter().sum(), rest.iter().sum());
                if n_yes <= 0.0 || n_no <= 1e-12 * (n_yes + n_no) {
                    continue;
                }
                // "Is parent p in state v?" keeps one of its sizes[p] states on the yes side.
                let c_yes = here_configs / sizes[p];
                let gain = self.leaf_score(yes, c_yes)
                    + self.leaf_score(&rest, here_configs - c_yes)
                    - here;
                if gain > 0.0 && best.is_none_or(|b| gain > b.2) {
                    best = Some((p, v, gain));
                }
            }
        }
        match best {
            None => {
                self.tree.nodes[at] = Node::Leaf(self.tree.leaves);
                self.tree.leaves += 1;
                here
            }
            Some((parent, state, _)) => {
                self.used[parent] = true;
                let (yes, no): (Vec<usize>, Vec<usize>) = configs
                    .into_iter()
                    .partition(|&c| self.tree.state_of(c, parent) == state);
                let (mut s_yes, mut s_no) = (sizes.clone(), sizes);
                s_yes[parent] = 1;
                s_no[parent] -= 1;
                let yes_at = self.tree.nodes.len();
                let score_yes = self.node(yes, s_yes);
                let no_at = self.tree.nodes.len();
                let score_no = self.node(no, s_no);
                self.tree.nodes[at] = Node::Split {
                    parent,
                    state,
                    yes: yes_at,
                    no: no_at,
                };
                score_yes + score_no
            }
        }
    }
}

/// Σ_k n_k ln(n_k / n).
fn log_likelihood(counts: &[f64]) -> f64 {
    let n: f64 = counts.iter().sum();
    if n <= 0.0 {
        return 0.0;
    }
    counts
        .iter()
        .filter(|&&c| c > 0.0)
        .map(|&c| c * (c / n).ln())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A child that depends on parent b only where parent a is in state 0: the tree asks about
    /// a, then about b on one side — three leaves where the table has four rows — and its score
    /// is the leaves' BIC, by hand.
    #[test]
    fn a_dependence_in_one_context_is_one_extra_leaf() {
        // configurations (a, b) = (0,0), (0,1), (1,0), (1,1); child with 2 states.
        let counts = [40.0, 40.0, 70.0, 10.0, 40.0, 40.0, 40.0, 40.0];
        let n: f64 = counts.iter().sum();
        let g = grow(&counts, &[2, 2], 2, n, LeafScore::Bic);
        assert_eq!(g.tree.leaves(), 3);
        assert!(g.uses_every_parent);
        let leaves: Vec<usize> = (0..4).map(|c| g.tree.leaf_of(c)).collect();
        // (1,0) and (1,1) share a leaf; (0,0) and (0,1) have their own.
        assert_eq!(leaves[2], leaves[3]);
        assert!(leaves[0] != leaves[1] && leaves[0] != leaves[2] && leaves[1] != leaves[2]);
        let ll = |a: f64, b: f64| a * (a / (a + b)).ln() + b * (b / (a + b)).ln();
        let want = ll(40.0, 40.0) + ll(70.0, 10.0) + ll(80.0, 80.0) - 3.0 * 0.5 * n.ln();
        assert!((g.score - want).abs() < 1e-9, "{} {want}", g.score);
        // Above the table's BIC by the leaf it saves.
        let table = crate::bn::score::Score::Bic.family_from_counts(&counts, &[2, 2], 2, n);
        assert!(g.score > table, "{} {table}", g.score);
    }

    /// Splits that do not pay for themselves are not made; a family whose tree ignores a parent
    /// says so.
    #[test]
    fn an_independent_child_is_one_leaf() {
        let counts = [50.0, 50.0, 51.0, 49.0, 49.0, 51.0];
        let g = grow(&counts, &[3], 2, 300.0, LeafScore::Bic);
        assert_eq!(g.tree.leaves(), 1);
        assert!(!g.uses_every_parent);
        assert!((g.score - (log_likelihood(&[150.0, 150.0]) - 0.5 * 300f64.ln())).abs() < 1e-9);
        // No parents: the child's marginal.
        let g = grow(&[30.0, 70.0], &[], 2, 100.0, LeafScore::Bic);
        assert_eq!(g.tree.leaves(), 1);
        assert!(g.uses_every_parent);
    }

    /// With every configuration its own distinct distribution and rows enough, the tree is the
    /// table: its score equals the table's BIC.
    #[test]
    fn a_full_dependence_is_the_table() {
        let counts = [90.0, 10.0, 10.0, 90.0, 50.0, 50.0];
        let n = 300.0;
        let g = grow(&counts, &[3], 2, n, LeafScore::Bic);
        assert_eq!(g.tree.leaves(), 3);
        let table = crate::bn::score::Score::Bic.family_from_counts(&counts, &[3], 2, n);
        assert!((g.score - table).abs() < 1e-9, "{} {table}", g.score);
        // By BDeu too: three leaves of one configuration each, α/q apiece — the BDeu table.
        let g = grow(&counts, &[3], 2, n, LeafScore::Bdeu(6.0));
        assert_eq!(g.tree.leaves(), 3);
        let table = crate::bn::score::Score::Bdeu(6.0).family_from_counts(&counts, &[3], 2, n);
        assert!((g.score - table).abs() < 1e-9, "{} {table}", g.score);
    }

    /// BDeu ties two configurations with the same distribution into one leaf whose Dirichlet
    /// has their two shares of α, and splits the third off: the score by hand, and above the
    /// BDeu table's.
    #[test]
    fn a_bdeu_leaf_holds_its_configurations_share_of_the_ess() {
        // a ∈ {0, 1, 2}; a = 0 and a = 2 alike, a = 1 different.
        let counts = [30.0, 10.0, 5.0, 35.0, 29.0, 11.0];
        let (ess, n) = (3.0, 120.0);
        let g = grow(&counts, &[3], 2, n, LeafScore::Bdeu(ess));
        assert_eq!(g.tree.leaves(), 2);
        assert_eq!(g.tree.leaf_of(0), g.tree.leaf_of(2));
        assert_ne!(g.tree.leaf_of(0), g.tree.leaf_of(1));
        // A leaf of c configurations: α_l = 3 c / 3 = c, α_lk = c / 2.
        let leaf = |c: f64, a: f64, b: f64| {
            lgamma(c) - lgamma(a + b + c) + lgamma(a + c / 2.0) + lgamma(b + c / 2.0)
                - 2.0 * lgamma(c / 2.0)
        };
        let want = leaf(1.0, 5.0, 35.0) + leaf(2.0, 59.0, 21.0);
        assert!((g.score - want).abs() < 1e-9, "{} {want}", g.score);
        let table = crate::bn::score::Score::Bdeu(ess).family_from_counts(&counts, &[3], 2, n);
        assert!(g.score > table, "{} {table}", g.score);
    }
}
