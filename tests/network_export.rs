//! The network `latentbn run` writes, as other tools read it: `network.bif` read by pgmpy
//! 1.1.2's BIFReader answers 100 random queries (VariableElimination) as our junction tree
//! does on the same file, to 1e-9; `network.graphml` read by networkx 3.6 has our nodes,
//! states, groups and edges (fixtures by tests/fixtures/bn/make_export_fixtures.py, from the
//! default run on the built-in grasp world).

use crate::common::pgmpy_evidence;
use latentbn::bn::bif::{read_bif, to_bif};
use latentbn::bn::graphml::{NodeFacts, to_graphml};
use latentbn::bn::jtree::JunctionTree;
use serde_json::Value;
use std::path::Path;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/bn");

fn json(name: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(format!("{DIR}/{name}")).unwrap()).unwrap()
}

#[test]
fn pgmpy_reads_the_written_bif_to_the_answers_of_our_junction_tree() {
    let path = format!("{DIR}/grasp_network.bif");
    let net = read_bif(Path::new(&path)).unwrap();
    // The fixture is what our writer writes for the network it holds.
    assert_eq!(to_bif(&net), std::fs::read_to_string(&path).unwrap());
    let jt = JunctionTree::new(&net);
    let (mut checked, mut impossible) = (0, 0);
    for q in json("grasp_network_queries.json").as_array().unwrap() {
        let evidence = pgmpy_evidence(&net, q);
        let t = net.index_of(q["target"].as_str().unwrap()).unwrap();
        let p_ev = q["p_evidence"].as_f64().unwrap();
        let result = jt.query(&evidence);
        if p_ev == 0.0 {
            assert!(result.is_err(), "{q}: impossible evidence");
            impossible += 1;
            continue;
        }
        let b = result.unwrap_or_else(|e| panic!("{q}: {e}"));
        let ours_p = b.log_evidence().exp();
        // pgmpy's P(e) comes from a joint query with errors of a few 1e-8 (jtree_pgmpy.rs).
        assert!((ours_p - p_ev).abs() < 1e-6 * p_ev, "{q}: P(e) {ours_p}");
        let m = b.marginal(&jt, t);
        let theirs = q["marginal"].as_object().unwrap();
        assert_eq!(theirs.len(), m.len());
        for (s, p) in theirs {
            let k = net.vars[t].states.iter().position(|x| x == s).unwrap();
            let p = p.as_f64().unwrap();
            assert!((m[k] - p).abs() < 1e-9, "{q}: ours {} pgmpy {p}", m[k]);
        }
        checked += 1;
    }
    assert_eq!(checked + impossible, 100);
    assert!(checked >= 90, "only {checked} possible queries");
}

#[test]
fn networkx_reads_the_written_graphml_to_our_nodes_and_edges() {
    let net = read_bif(Path::new(&format!("{DIR}/grasp_network.bif"))).unwrap();
    let read = json("grasp_network_graphml.json");
    let nodes = read["nodes"].as_object().unwrap();
    assert_eq!(nodes.len(), net.vars.len());
    let mut facts = Vec::new();
    for v in &net.vars {
        let n = &nodes[&v.name];
        assert_eq!(n["states"].as_str().unwrap(), v.states.join(","));
        assert_eq!(n["cardinality"].as_u64().unwrap() as usize, v.card());
        facts.push((
            n["group"].as_str().unwrap().to_string(),
            n["kind"].as_str().unwrap().to_string(),
        ));
    }
    // The task label is discrete and in group T; the object's features continuous, in O.
    assert_eq!(facts[net.index_of("task").unwrap()].1, "discrete");
    assert_eq!(
        facts[net.index_of("size").unwrap()],
        ("O".into(), "continuous".into())
    );
    let mut ours: Vec<[String; 2]> = Vec::new();
    for (c, ps) in net.parents.iter().enumerate() {
        for &p in ps {
            ours.push([net.vars[p].name.clone(), net.vars[c].name.clone()]);
        }
    }
    ours.sort();
    let theirs: Vec<[String; 2]> = serde_json::from_value(read["edges"].clone()).unwrap();
    assert_eq!(ours, theirs);
    // And the fixture is what our writer writes for this network and these groups.
    let facts: Vec<NodeFacts> = facts
        .iter()
        .map(|(group, kind)| NodeFacts { group, kind })
        .collect();
    assert_eq!(
        to_graphml(&net, &facts),
        std::fs::read_to_string(format!("{DIR}/grasp_network.graphml")).unwrap()
    );
}
