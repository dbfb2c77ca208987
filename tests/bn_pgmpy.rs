//! Scores and BIF reading agree with pgmpy 1.1.2 (fixtures by tests/fixtures/bn/make_fixtures.py).

use crate::common::fixture;
use latentbn::bn::bif::{parse_bif, read_bif, to_bif};
use latentbn::bn::score::Score;
use latentbn::bn::{DiscreteData, Network};
use serde_json::Value;

fn net(name: &str) -> Network {
    read_bif(&fixture(&format!("bif/{name}.bif.gz"))).unwrap()
}

const NETS: [&str; 5] = ["asia", "sachs", "child", "insurance", "alarm"];

#[test]
fn scores_of_given_dags_match_pgmpy_to_1e_9() {
    for name in NETS {
        let net = net(name);
        let data = DiscreteData::read_csv_with_states(
            &fixture(&format!("bn/{name}_sample.csv")),
            &net.vars,
        )
        .unwrap();
        let fx: Value = serde_json::from_str(
            &std::fs::read_to_string(fixture(&format!("bn/{name}_scores.json"))).unwrap(),
        )
        .unwrap();
        for (tag, dag) in fx["dags"].as_object().unwrap() {
            let mut parents = vec![Vec::new(); net.vars.len()];
            for (child, ps) in dag["parents"].as_object().unwrap() {
                let c = net.index_of(child).unwrap();
                parents[c] = ps
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| net.index_of(p.as_str().unwrap()).unwrap())
                    .collect();
            }
            let s = &dag["scores"];
            // pgmpy's BDeu drops the lnΓ(α/(qr)) terms of child states that never occur in the
            // data (its count table has no row for them): q·lnΓ(α/(qr)) per such state.
            let bdeu_defect = |ess: f64| -> f64 {
                (0..net.vars.len())
                    .map(|v| {
                        let r = net.vars[v].card();
                        let q = parents[v]
                            .iter()
                            .map(|&p| net.vars[p].card())
                            .product::<usize>();
                        let unseen = (0..r as u32)
                            .filter(|k| !data.columns[v].contains(k))
                            .count();
                        (unseen * q) as f64 * libm::lgamma(ess / (q * r) as f64)
                    })
                    .sum()
            };
            let cases = [
                ("ll", Score::LogLikelihood, 0.0),
                ("bic", Score::Bic, 0.0),
                ("aic", Score::Aic, 0.0),
                ("bdeu10", Score::Bdeu(10.0), bdeu_defect(10.0)),
                ("bdeu3", Score::Bdeu(3.0), bdeu_defect(3.0)),
            ];
            for (key, score, defect) in cases {
                let ours = score.dag(&data, &parents);
                let theirs = s[key].as_f64().unwrap() + defect;
                let rel = (ours - theirs).abs() / theirs.abs();
                assert!(
                    rel < 1e-9,
                    "{name} {tag} {key}: ours {ours} pgmpy {theirs} (rel {rel:e})"
                );
            }
            // K2: pgmpy's carries lnΓ(r) for each unobserved parent configuration.
            let mut correction = 0.0;
            for (v, u) in s["k2_unobserved"].as_object().unwrap() {
                let r = net.vars[net.index_of(v).unwrap()].card() as f64;
                correction += u.as_f64().unwrap() * libm::lgamma(r);
            }
            let ours = Score::K2.dag(&data, &parents);
            let theirs = s["k2"].as_f64().unwrap() - correction;
            let rel = (ours - theirs).abs() / theirs.abs();
            assert!(
                rel < 1e-9,
                "{name} {tag} k2: ours {ours} pgmpy − correction {theirs}"
            );
        }
    }
}

#[test]
fn every_shipped_network_loads_and_round_trips() {
    let mut count = 0;
    for entry in std::fs::read_dir(fixture("bif")).unwrap() {
        let path = entry.unwrap().path();
        let net = read_bif(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!net.vars.is_empty());
        let text = to_bif(&net);
        let back = parse_bif(&text, "round-trip").unwrap();
        assert_eq!(back, net, "{}", path.display());
        assert_eq!(to_bif(&back), text);
        count += 1;
    }
    assert_eq!(count, 24, "pgmpy ships 24 BIF networks");
}
