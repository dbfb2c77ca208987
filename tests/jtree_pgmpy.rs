//! Junction-tree marginals equal pgmpy 1.1.2's VariableElimination to 1e-9 on random queries
//! with and without hard evidence, and P(evidence) with them, (fixtures by tests/fixtures/bn/make_fixtures.py).

use crate::common::pgmpy_evidence;
use latentbn::bn::bif::read_bif;
use latentbn::bn::evidence::Evidence;
use latentbn::bn::jtree::JunctionTree;
use serde_json::Value;

#[test]
fn marginals_match_pgmpy_on_five_networks() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");
    let mut checked = 0;
    for name in ["asia", "sachs", "child", "insurance", "alarm"] {
        let net = read_bif(std::path::Path::new(&format!("{dir}/bif/{name}.bif.gz"))).unwrap();
        let jt = JunctionTree::new(&net);
        // pgmpy's P(e) is read from a normalised joint; published CPT rows sum to 1 only to
        // ~1e-7, so compare against ours divided by the total mass P(∅).
        let log_mass = jt.query(&[]).unwrap().log_evidence();
        let queries: Value = serde_json::from_str(
            &std::fs::read_to_string(format!("{dir}/bn/{name}_queries.json")).unwrap(),
        )
        .unwrap();
        for q in queries.as_array().unwrap() {
            let evidence = pgmpy_evidence(&net, q);
            let t = net.index_of(q["target"].as_str().unwrap()).unwrap();
            let result = jt.query(&evidence);
            let p_ev = q["p_evidence"].as_f64().unwrap();
            if p_ev == 0.0 {
                assert!(result.is_err(), "{name}: {q} has probability 0");
                continue;
            }
            let b = result.unwrap_or_else(|e| panic!("{name} {q}: {e}"));
            let ours_p = (b.log_evidence() - log_mass).exp();
            // pgmpy's joint query carries relative errors of a few 1e-8 (sachs, PKA=HIGH, PKC=HIGH,
            // Plcg=LOW: pgmpy 0.0019714821748, enumeration of the full joint 0.0019714822545,
            // ours 0.0019714822545): P(e) is held to 1e-6 here and to 1e-12 against
            // enumeration in `evidence_probability_equals_enumeration_on_sachs`.
            assert!(
                (ours_p - p_ev).abs() < 1e-6 * p_ev,
                "{name} {q}: P(e) {ours_p} vs {p_ev}"
            );
            let m = b.marginal(&jt, t);
            let mt = jt.query_targets(&evidence, &[t]).unwrap().marginal(&jt, t);
            for k in 0..m.len() {
                assert!(
                    (m[k] - mt[k]).abs() < 1e-12,
                    "{name} {q}: targeted {mt:?} vs full {m:?}"
                );
            }
            for (state, p) in q["marginal"].as_object().unwrap() {
                let k = net.vars[t].states.iter().position(|s| s == state).unwrap();
                let p = p.as_f64().unwrap();
                assert!(
                    (m[k] - p).abs() < 1e-9,
                    "{name} {q}: ours {} pgmpy {p}",
                    m[k]
                );
            }
            checked += 1;
        }
    }
    assert!(checked >= 100, "only {checked} queries checked");
}

/// P(evidence) against brute-force enumeration of sachs's 3^11 joint states.
#[test]
fn evidence_probability_equals_enumeration_on_sachs() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");
    let net = read_bif(std::path::Path::new(&format!("{dir}/bif/sachs.bif.gz"))).unwrap();
    let jt = JunctionTree::new(&net);
    let evidence = [(0usize, 2usize), (3, 2), (5, 0)];
    let (mut z, mut ze) = (0.0, 0.0);
    net.for_each_joint(|x, p| {
        z += p;
        if evidence.iter().all(|&(v, k)| x[v] == k) {
            ze += p;
        }
    });
    let ev: Vec<(usize, Evidence)> = evidence
        .iter()
        .map(|&(v, k)| (v, Evidence::Hard(k)))
        .collect();
    let ours = jt.query(&ev).unwrap().log_evidence().exp();
    assert!(
        (ours - ze).abs() < 1e-12 * ze,
        "ours {ours} enumeration {ze}"
    );
    let mass = jt.query(&[]).unwrap().log_evidence().exp();
    assert!((mass - z).abs() < 1e-12, "total mass {mass} vs {z}");
}

/// On andes and pathfinder, where a large clique lies on most queries' way through the tree,
/// `posterior` answers by variable elimination on each query's relevant part (barren variables
/// and separated evidence left out): equal to pgmpy's VariableElimination to 1e-9, and to the
/// tree's own subtree pass to 1e-12. Fixtures: `python bench/pgmpy_ve.py NET 30
/// tests/fixtures/bn/large` (pgmpy 1.1.2).
#[test]
fn pruned_elimination_matches_pgmpy_on_andes_and_pathfinder() {
    use latentbn::bn::query::Query;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");
    for name in ["andes", "pathfinder"] {
        let net = read_bif(std::path::Path::new(&format!("{dir}/bif/{name}.bif.gz"))).unwrap();
        let jt = JunctionTree::new(&net);
        let lines = |kind: &str| -> Vec<String> {
            std::fs::read_to_string(format!("{dir}/bn/large/{name}_{kind}.jsonl"))
                .unwrap()
                .lines()
                .map(str::to_string)
                .collect()
        };
        let (queries, answers) = (lines("queries"), lines("answers"));
        assert_eq!(queries.len(), 30);
        for (q, a) in queries.iter().zip(&answers) {
            let q: Query = serde_json::from_str(q).unwrap();
            let a: Value = serde_json::from_str(a).unwrap();
            let ev = q.evidence(&net).unwrap();
            let t = net.index_of(&q.targets[0]).unwrap();
            let ours = jt.posterior(&ev, t).unwrap();
            let tree = jt.query_targets(&ev, &[t]).unwrap().marginal(&jt, t);
            for (k, state) in net.vars[t].states.iter().enumerate() {
                let p = a[&q.targets[0]][state].as_f64().unwrap();
                assert!(
                    (ours[k] - p).abs() < 1e-9,
                    "{name} {q:?}: {} vs pgmpy {p}",
                    ours[k]
                );
                assert!(
                    (ours[k] - tree[k]).abs() < 1e-12,
                    "{name} {q:?}: vs the tree"
                );
            }
        }
    }
}
