//! Exact inference on a network of any size: its junction tree where it fits in
//! [`MAX_TREE_BYTES`], and otherwise variable elimination per query on the part of the
//! network that query depends on ([`crate::bn::elimination`]: barren variables dropped,
//! evidence the target is separated from left out).
//!
//! A network learned over 100 streams can need 10⁹ junction-tree entries (its moral graph is
//! dense where several streams share children) while each of its queries touches a few
//! families: such a network is still answered exactly, one query at a time, and only a query
//! whose own elimination would exceed [`MAX_ELIMINATION_ENTRIES`] is refused
//! ([`InferenceError::TooLarge`]).
//! Answers agree with the junction tree to round-off (the test below checks 1e-12 on ALARM).

use crate::bn::Network;
use crate::bn::elimination::{Plan, ancestral_set};
use crate::bn::evidence::{Evidence, InferenceError};
use crate::bn::jtree::{JunctionTree, MAX_ELIMINATION_ENTRIES, MAX_TREE_BYTES, check_evidence};
use rayon::prelude::*;

/// How a network's queries are answered.
#[derive(Clone, Debug)]
pub enum Engine {
    /// The compiled junction tree (every query, any evidence).
    Tree(Box<JunctionTree>),
    /// The network itself, each query eliminated on its own (hard and virtual evidence), with
    /// the sizes that made the tree too large.
    Elimination {
        net: Network,
        cards: Vec<usize>,
        tree_entries: f64,
        tree_largest: f64,
        tree_bytes: f64,
    },
}

impl Engine {
    /// The junction tree of `net` if it fits in [`MAX_TREE_BYTES`], else per-query
    /// elimination.
    pub fn new(net: &Network) -> Self {
        match JunctionTree::try_new(net) {
            Err(InferenceError::TreeTooLarge {
                entries,
                largest,
                bytes,
                ..
            }) => Engine::Elimination {
                net: net.clone(),
                cards: net.vars.iter().map(|v| v.card()).collect(),
                tree_entries: entries,
                tree_largest: largest,
                tree_bytes: bytes,
            },
            Ok(tree) => Engine::Tree(Box::new(tree)),
            Err(e) => unreachable!("compiling a junction tree fails only as too large: {e}"),
        }
    }

    /// The junction tree, for what only it answers (joints, P(evidence), fixed marginals), or
    /// why there is none.
    pub fn tree(&self) -> Result<&JunctionTree, InferenceError> {
        match self {
            Engine::Tree(tree) => Ok(tree),
            Engine::Elimination {
                tree_entries,
                tree_largest,
                tree_bytes,
                ..
            } => Err(InferenceError::TreeTooLarge {
                entries: *tree_entries,
                largest: *tree_largest,
                bytes: *tree_bytes,
                limit: MAX_TREE_BYTES,
            }),
        }
    }

    /// Whether queries go through a junction tree.
    pub fn is_tree(&self) -> bool {
        matches!(self, Engine::Tree(_))
    }

    /// The posterior marginal of `target` given `evidence` (at most one entry per variable).
    /// Fixed-marginal evidence needs the junction tree.
    pub fn posterior(
        &self,
        evidence: &[(usize, Evidence)],
        target: usize,
    ) -> Result<Vec<f64>, InferenceError> {
        let (net, cards) = match self {
            Engine::Tree(tree) => return tree.posterior(evidence, target),
            Engine::Elimination { net, cards, .. } => (net, cards),
        };
        for (v, ev) in evidence {
            check_evidence(net, *v, ev)?;
            if matches!(ev, Evidence::Marginal(_)) {
                return Err(InferenceError::BadEvidence {
                    var: net.vars[*v].name.clone(),
                    message: "fixed-marginal evidence needs a junction tree, and this \
                              network's is too large"
                        .into(),
                });
            }
        }
        let keep = ancestral_set(net, evidence.iter().map(|(v, _)| *v).chain([target]));
        let plan = Plan::new(net, cards, &keep, evidence, target);
        if plan.cost() > MAX_ELIMINATION_ENTRIES {
            return Err(InferenceError::TooLarge {
                entries: plan.cost(),
                largest: plan.largest(),
                limit: MAX_ELIMINATION_ENTRIES,
            });
        }
        plan.run()
    }

    /// The posterior marginal of each of `targets` given `evidence`: through the tree
    /// ([`JunctionTree::marginals`]: one pass, or one elimination per target where that is
    /// cheaper), or one elimination per target (in parallel).
    pub fn marginals(
        &self,
        evidence: &[(usize, Evidence)],
        targets: &[usize],
    ) -> Result<Vec<Vec<f64>>, InferenceError> {
        match self {
            Engine::Tree(tree) => tree.marginals(evidence, targets),
            Engine::Elimination { .. } => targets
                .par_iter()
                .map(|&t| self.posterior(evidence, t))
                .collect(),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::bn::Variable;

    /// Ten 12-state roots and ten binary children of three roots each, chained so that the
    /// moral graph joins every root: a junction tree needs a clique over all roots (12¹⁰
    /// entries), while a query on one child and its parents touches four variables.
    pub(crate) fn wide() -> Network {
        wide_with(10, 12)
    }

    /// [`wide`] with `roots` roots of `states` states (at least four roots).
    fn wide_with(roots: usize, states: usize) -> Network {
        let var = |name: String, r: usize| Variable {
            name,
            states: (0..r).map(|k| format!("s{k}")).collect(),
        };
        let mut vars: Vec<Variable> = (0..roots).map(|i| var(format!("r{i}"), states)).collect();
        let mut parents = vec![vec![]; roots];
        let mut cpts: Vec<Vec<f64>> = (0..roots)
            .map(|i| {
                let w: Vec<f64> = (0..states)
                    .map(|k| 1.0 + ((i * 7 + k * 3) % 5) as f64)
                    .collect();
                let z: f64 = w.iter().sum();
                w.iter().map(|x| x / z).collect()
            })
            .collect();
        for c in 0..roots {
            vars.push(var(format!("c{c}"), 2));
            parents.push(vec![c, (c + 1) % roots, (c + 3) % roots]);
            cpts.push(
                (0..states.pow(3))
                    .flat_map(|j| {
                        let p = 0.05 + 0.9 * (((j * 31 + c * 17) % 97) as f64 / 96.0);
                        [p, 1.0 - p]
                    })
                    .collect(),
            );
        }
        Network {
            name: "wide".into(),
            vars,
            parents,
            cpts,
        }
    }

    /// p(target | evidence) by brute force over `vars` only (the query's relevant part, closed
    /// under parents), from the network's own CPTs.
    fn brute(
        net: &Network,
        vars: &[usize],
        evidence: &[(usize, usize)],
        target: usize,
    ) -> Vec<f64> {
        let sub = Network {
            name: "part".into(),
            vars: vars.iter().map(|&v| net.vars[v].clone()).collect(),
            parents: vars
                .iter()
                .map(|&v| {
                    net.parents[v]
                        .iter()
                        .map(|p| vars.iter().position(|x| x == p).expect("closed"))
                        .collect()
                })
                .collect(),
            cpts: vars.iter().map(|&v| net.cpts[v].clone()).collect(),
        };
        let at = |v: usize| vars.iter().position(|&x| x == v).expect("in the part");
        let evidence: Vec<(usize, Evidence)> = evidence
            .iter()
            .map(|&(v, k)| (at(v), Evidence::Hard(k)))
            .collect();
        crate::bn::jtree::tests::brute_force(&sub, &evidence, at(target)).0
    }

    /// A tree that compiles but is large next to each query (one 6⁶-entry clique over the
    /// roots, four variables per query): its marginals go by elimination, target by target, and
    /// equal the tree's own pass and brute force; a query whose subtree is small stays on it.
    #[test]
    fn a_large_tree_answers_small_queries_by_elimination() {
        let net = wide_with(6, 6);
        let tree = JunctionTree::try_new(&net).unwrap();
        let c0 = 6;
        let ev = [(c0, Evidence::Hard(1))];
        let targets = [0, 1, 3, 2];
        assert!(tree.elimination_plans(&ev, &targets).unwrap().is_some());
        let got = tree.marginals(&ev, &targets).unwrap();
        let pass = tree.query(&ev).unwrap();
        for (&t, p) in targets.iter().zip(&got) {
            let want = pass.marginal(&tree, t);
            assert!(p.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12));
        }
        let want = brute(&net, &[0, 1, 3, c0], &[(c0, 1)], 0);
        assert!(got[0].iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12));
        let one = tree.posterior(&ev, 3).unwrap();
        assert!(one.iter().zip(&got[2]).all(|(a, b)| (a - b).abs() < 1e-12));
        // Fixed-marginal evidence is the tree's alone.
        let fixed = [(c0, Evidence::Marginal(vec![0.5, 0.5]))];
        assert!(tree.elimination_plans(&fixed, &targets).unwrap().is_none());
    }

    #[test]
    fn a_network_too_wide_for_a_tree_is_answered_query_by_query() {
        let net = wide();
        assert!(matches!(
            JunctionTree::try_new(&net),
            Err(InferenceError::TreeTooLarge { .. })
        ));
        let engine = Engine::new(&net);
        assert!(!engine.is_tree());
        // Evidence on c0 (parents r0, r1, r3); targets inside and outside its family.
        let c0 = 10;
        let ev = [(c0, Evidence::Hard(1))];
        let got = engine.marginals(&ev, &[0, 1, 3, 2]).unwrap();
        for (t, p) in [0, 1, 3].iter().zip(&got) {
            let want = brute(&net, &[0, 1, 3, c0], &[(c0, 1)], *t);
            for (a, b) in p.iter().zip(&want) {
                assert!((a - b).abs() < 1e-12, "r{t}: {p:?} vs {want:?}");
            }
        }
        // r2 is d-separated from c0: its prior.
        for (a, b) in got[3].iter().zip(&net.cpts[2]) {
            assert!((a - b).abs() < 1e-12);
        }
        // Virtual evidence is a likelihood on the child's states.
        let soft = engine
            .posterior(&[(c0, Evidence::Virtual(vec![0.0, 2.0]))], 0)
            .unwrap();
        assert!(soft.iter().zip(&got[0]).all(|(a, b)| (a - b).abs() < 1e-12));
        // A query whose own elimination is too large is refused with its sizes: every child
        // observed ties all roots together again.
        let all: Vec<(usize, Evidence)> = (10..20).map(|c| (c, Evidence::Hard(0))).collect();
        let e = engine.posterior(&all, 0).unwrap_err();
        assert!(
            matches!(e, InferenceError::TooLarge { entries, .. } if entries > MAX_ELIMINATION_ENTRIES)
        );
        // Bad evidence is refused as the tree refuses it; fixed marginals need the tree.
        let e = engine.posterior(&[(c0, Evidence::Hard(2))], 0).unwrap_err();
        assert_eq!(e.to_string(), "evidence on 'c0': state index 2 of 2");
        let fixed = [(c0, Evidence::Marginal(vec![0.5, 0.5]))];
        let e = engine.posterior(&fixed, 0).unwrap_err().to_string();
        assert!(
            e.contains("fixed-marginal evidence needs a junction tree"),
            "{e}"
        );
    }
}
