//! Evidence strings and JSON query lines against a small network: an answer or an error, and
//! every answered marginal a distribution.
#![no_main]
use latentbn::bn::bif::parse_bif;
use latentbn::jtree::JunctionTree;
use latentbn::query::{Query, parse_hard, parse_values};
use libfuzzer_sys::fuzz_target;

const NET: &str = "variable a { type discrete [ 2 ] { yes, no }; }\nvariable b { type discrete [ 3 ] { x, y, z }; }\n\
    variable c { type discrete [ 2 ] { u, v }; }\n\
    probability ( a ) { table 0.3, 0.7; }\nprobability ( b | a ) { (yes) 0.2, 0.5, 0.3; (no) 0.6, 0.1, 0.3; }\n\
    probability ( c | b ) { (x) 1.0, 0.0; (y) 0.4, 0.6; (z) 0.5, 0.5; }\n";

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let net = parse_bif(NET, "net.bif").unwrap();
    let jt = JunctionTree::new(&net);
    let (line, rest) = text.split_once('\n').unwrap_or((text, ""));
    let query = match serde_json::from_str::<Query>(line) {
        Ok(q) => Some(q),
        Err(_) => {
            let mut parts = rest.splitn(3, '\n');
            let (ev, soft, marg) = (line, parts.next().unwrap_or(""), parts.next().unwrap_or(""));
            match (parse_hard(ev), parse_values(soft), parse_values(marg)) {
                (Ok(evidence), Ok(soft), Ok(marginal)) => Some(Query {
                    targets: vec!["a".into(), "c".into()],
                    evidence,
                    soft,
                    marginal,
                    ..Default::default()
                }),
                _ => None,
            }
        }
    };
    if let Some(q) = query {
        if let Ok(answer) = q.answer(&net, &jt) {
            if let Some(obj) = answer.as_object() {
                for table in obj.values().filter_map(|v| v.as_object()) {
                    let s: f64 = table.values().filter_map(|p| p.as_f64()).sum();
                    assert!(table.is_empty() || (s - 1.0).abs() < 1e-9 || !q.marginal.is_empty() && s.is_finite());
                }
            }
        }
    }
});
