//! Questions to a network in the terms users write them: variable and state names, evidence
//! strings such as `A=a,B=b` and `C=0.2:0.8`, and JSON query lines; answered with the junction
//! tree, or marginals by per-query elimination where the tree is too large ([`Engine`]), as
//! JSON objects `{"X": {"state": p, …}, …}`.

use crate::bn::Network;
use crate::bn::evidence::{Evidence, InferenceError};
use crate::bn::inference::Engine;
use serde::Deserialize;
use serde_json::{Map, Value, json};
use std::collections::BTreeMap;

/// A query that cannot be asked or answered; one line naming the value.
#[derive(Debug, thiserror::Error)]
pub enum QueryError {
    #[error("unknown variable '{0}'")]
    UnknownVariable(String),
    #[error("'{state}' is not a state of '{var}' (states: {known})")]
    UnknownState {
        var: String,
        state: String,
        known: String,
    },
    #[error("'{0}': expected VARIABLE=VALUE")]
    Syntax(String),
    #[error("'{var}': {message}")]
    BadValues { var: String, message: String },
    #[error("'{0}' has evidence twice")]
    Duplicate(String),
    #[error("'{0}' is both a target and observed")]
    TargetObserved(String),
    #[error("no target variables")]
    NoTargets,
    #[error(transparent)]
    Inference(#[from] InferenceError),
}

/// One query: targets and the three kinds of evidence, by name.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Query {
    pub targets: Vec<String>,
    #[serde(default)]
    pub evidence: BTreeMap<String, String>,
    /// Virtual (likelihood) evidence.
    #[serde(default)]
    pub soft: BTreeMap<String, Vec<f64>>,
    /// Fixed-marginal (Jeffrey) evidence.
    #[serde(default)]
    pub marginal: BTreeMap<String, Vec<f64>>,
    /// Answer the joint of the targets instead of their marginals.
    #[serde(default)]
    pub joint: bool,
    /// Answer the most probable joint state of the targets.
    #[serde(default)]
    pub most_probable: bool,
    /// Answer P(evidence) (hard and virtual evidence; targets may be empty).
    #[serde(default)]
    pub p_evidence: bool,
}

fn var(net: &Network, name: &str) -> Result<usize, QueryError> {
    net.index_of(name)
        .ok_or_else(|| QueryError::UnknownVariable(name.into()))
}

fn split_pairs(spec: &str) -> Result<Vec<(String, String)>, QueryError> {
    spec.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|item| match item.split_once('=') {
            Some((a, b)) if !a.trim().is_empty() && !b.trim().is_empty() => {
                Ok((a.trim().to_string(), b.trim().to_string()))
            }
            _ => Err(QueryError::Syntax(item.into())),
        })
        .collect()
}

/// `A=a,B=b` as a name → state map.
pub fn parse_hard(spec: &str) -> Result<BTreeMap<String, String>, QueryError> {
    let mut out = BTreeMap::new();
    for (k, v) in split_pairs(spec)? {
        if out.insert(k.clone(), v).is_some() {
            return Err(QueryError::Duplicate(k));
        }
    }
    Ok(out)
}

/// `C=0.2:0.8,D=…` as a name → values map.
pub fn parse_values(spec: &str) -> Result<BTreeMap<String, Vec<f64>>, QueryError> {
    let mut out = BTreeMap::new();
    for (k, v) in split_pairs(spec)? {
        let values: Result<Vec<f64>, _> = v.split(':').map(|x| x.trim().parse::<f64>()).collect();
        let values = values.map_err(|_| QueryError::BadValues {
            var: k.clone(),
            message: format!("'{v}' is not a list of numbers separated by ':'"),
        })?;
        if out.insert(k.clone(), values).is_some() {
            return Err(QueryError::Duplicate(k));
        }
    }
    Ok(out)
}

/// Variable `name`'s soft evidence of `values`, one per state of `net`'s variable, checked:
/// virtual evidence (a likelihood per state) when `virtual_`, else Jeffrey evidence (the
/// posterior fixed). Values must be finite, ≥ 0 and not all 0.
pub fn likelihoods(
    net: &Network,
    name: &str,
    values: &[f64],
    virtual_: bool,
) -> Result<(usize, Evidence), QueryError> {
    let v = var(net, name)?;
    let r = net.vars[v].card();
    let bad = |message: String| QueryError::BadValues {
        var: name.to_string(),
        message,
    };
    if values.len() != r {
        return Err(bad(format!("{} values for {r} states", values.len())));
    }
    if values.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(bad("values must be finite and ≥ 0".into()));
    }
    if values.iter().all(|x| *x == 0.0) {
        return Err(bad("all values are 0".into()));
    }
    let e = if virtual_ {
        Evidence::Virtual(values.to_vec())
    } else {
        Evidence::Marginal(values.to_vec())
    };
    Ok((v, e))
}

impl Query {
    /// The evidence as junction-tree input, checked against the network.
    pub fn evidence(&self, net: &Network) -> Result<Vec<(usize, Evidence)>, QueryError> {
        let mut out: Vec<(usize, Evidence)> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for (name, state) in &self.evidence {
            let v = var(net, name)?;
            let k = net.vars[v]
                .states
                .iter()
                .position(|s| s == state)
                .ok_or_else(|| QueryError::UnknownState {
                    var: name.clone(),
                    state: state.clone(),
                    known: net.vars[v].states.join(", "),
                })?;
            seen.insert(v);
            out.push((v, Evidence::Hard(k)));
        }
        let lists = [(&self.soft, true), (&self.marginal, false)];
        for (map, virtual_) in lists {
            for (name, values) in map {
                let (v, e) = likelihoods(net, name, values, virtual_)?;
                if !seen.insert(v) {
                    return Err(QueryError::Duplicate(name.clone()));
                }
                out.push((v, e));
            }
        }
        Ok(out)
    }

    /// The answer as `{"X": {"state": p, …}, …}`, or `{"X,Y": {"x,y": p, …}}` for a joint,
    /// `{"most_probable": {"X": "x", …}, "probability": p}` for the most probable state, and
    /// `{"p_evidence": p}` for the probability of the evidence. Joints, the most probable
    /// state and P(evidence) need the junction tree; marginals do not.
    pub fn answer(&self, net: &Network, engine: &Engine) -> Result<Value, QueryError> {
        let evidence = self.evidence(net)?;
        if self.p_evidence {
            if !self.marginal.is_empty() {
                return Err(QueryError::BadValues {
                    var: self.marginal.keys().next().cloned().unwrap_or_default(),
                    message: "P(evidence) is defined for hard and virtual evidence only".into(),
                });
            }
            let b = engine.tree()?.query(&evidence)?;
            return Ok(json!({"p_evidence": b.log_evidence().exp()}));
        }
        if self.targets.is_empty() {
            return Err(QueryError::NoTargets);
        }
        let targets: Vec<usize> = self
            .targets
            .iter()
            .map(|t| var(net, t))
            .collect::<Result<_, _>>()?;
        if let Some(&t) = targets
            .iter()
            .find(|t| evidence.iter().any(|(v, _)| v == *t))
        {
            return Err(QueryError::TargetObserved(net.vars[t].name.clone()));
        }
        let mut out = Map::new();
        if self.most_probable {
            let table = engine.tree()?.joint(&targets, &evidence)?;
            let (best, p) = table
                .iter()
                .enumerate()
                .fold(
                    (0, f64::NEG_INFINITY),
                    |b, (i, &p)| if p > b.1 { (i, p) } else { b },
                );
            let mut rem = best;
            let mut state = Map::new();
            for (d, &t) in targets.iter().enumerate().rev() {
                let card = net.vars[t].card();
                state.insert(
                    self.targets[d].clone(),
                    json!(net.vars[t].states[rem % card]),
                );
                rem /= card;
            }
            return Ok(json!({"most_probable": Value::Object(state), "probability": p}));
        }
        if self.joint {
            let table = engine.tree()?.joint(&targets, &evidence)?;
            let cards: Vec<usize> = targets.iter().map(|&t| net.vars[t].card()).collect();
            let mut cells = Map::new();
            for (i, p) in table.iter().enumerate() {
                let mut rem = i;
                let mut states = vec![""; targets.len()];
                for d in (0..targets.len()).rev() {
                    states[d] = net.vars[targets[d]].states[rem % cards[d]].as_str();
                    rem /= cards[d];
                }
                cells.insert(states.join(","), json!(p));
            }
            out.insert(self.targets.join(","), Value::Object(cells));
        } else {
            // The cheaper of one tree pass and pruned elimination per target, for the set.
            let marginals = engine.marginals(&evidence, &targets)?;
            for ((&t, name), m) in targets.iter().zip(&self.targets).zip(marginals) {
                let cells: Map<String, Value> = net.vars[t]
                    .states
                    .iter()
                    .zip(m)
                    .map(|(s, p)| (s.clone(), json!(p)))
                    .collect();
                out.insert(name.clone(), Value::Object(cells));
            }
        }
        Ok(Value::Object(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bn::bif::parse_bif;

    const NET: &str = "variable a { type discrete [ 2 ] { yes, no }; }\nvariable b { type discrete [ 2 ] { x, y }; }\n\
        probability ( a ) { table 0.3, 0.7; }\nprobability ( b | a ) { (yes) 0.9, 0.1; (no) 0.2, 0.8; }\n";

    #[test]
    fn parses_and_answers_named_queries() {
        let net = parse_bif(NET, "t.bif").unwrap();
        let engine = Engine::new(&net);
        let q = Query {
            targets: vec!["a".into()],
            evidence: parse_hard("b=x").unwrap(),
            ..Default::default()
        };
        let ans = q.answer(&net, &engine).unwrap();
        let p = 0.3 * 0.9 / (0.3 * 0.9 + 0.7 * 0.2);
        assert!((ans["a"]["yes"].as_f64().unwrap() - p).abs() < 1e-15);
        let q = Query {
            targets: vec!["a".into(), "b".into()],
            joint: true,
            ..Default::default()
        };
        let ans = q.answer(&net, &engine).unwrap();
        assert!((ans["a,b"]["no,y"].as_f64().unwrap() - 0.56).abs() < 1e-15);
        let q = Query {
            targets: vec!["a".into(), "b".into()],
            most_probable: true,
            ..Default::default()
        };
        let ans = q.answer(&net, &engine).unwrap();
        assert_eq!(ans["most_probable"], json!({"a": "no", "b": "y"}));
        assert!((ans["probability"].as_f64().unwrap() - 0.56).abs() < 1e-15);
        let q = Query {
            evidence: parse_hard("b=x").unwrap(),
            p_evidence: true,
            ..Default::default()
        };
        let ans = q.answer(&net, &engine).unwrap();
        assert!((ans["p_evidence"].as_f64().unwrap() - (0.3 * 0.9 + 0.7 * 0.2)).abs() < 1e-15);
    }

    #[test]
    fn bad_queries_name_the_value() {
        let net = parse_bif(NET, "t.bif").unwrap();
        let engine = Engine::new(&net);
        let ask = |ev: &str, soft: &str, t: &str| {
            let q = Query {
                targets: vec![t.into()],
                evidence: parse_hard(ev)?,
                soft: parse_values(soft)?,
                ..Default::default()
            };
            q.answer(&net, &engine)
        };
        let e = |r: Result<Value, QueryError>| r.unwrap_err().to_string();
        assert_eq!(e(ask("q=x", "", "a")), "unknown variable 'q'");
        assert_eq!(
            e(ask("b=z", "", "a")),
            "'z' is not a state of 'b' (states: x, y)"
        );
        assert_eq!(e(ask("b", "", "a")), "'b': expected VARIABLE=VALUE");
        assert_eq!(
            e(ask("", "b=0.2:x", "a")),
            "'b': '0.2:x' is not a list of numbers separated by ':'"
        );
        assert_eq!(e(ask("", "b=0.2", "a")), "'b': 1 values for 2 states");
        assert_eq!(e(ask("b=x", "b=0.2:0.8", "a")), "'b' has evidence twice");
        assert_eq!(
            e(ask("a=yes", "", "a")),
            "'a' is both a target and observed"
        );
        assert_eq!(e(ask("", "", "zz")), "unknown variable 'zz'");
    }

    #[test]
    fn a_network_too_wide_for_a_tree_answers_marginals_and_refuses_joints() {
        let net = crate::bn::inference::tests::wide();
        let engine = Engine::new(&net);
        let q = Query {
            targets: vec!["r0".into()],
            evidence: [("c0".to_string(), "s1".to_string())].into(),
            ..Default::default()
        };
        let ans = q.answer(&net, &engine).unwrap();
        let total: f64 = ans["r0"]
            .as_object()
            .unwrap()
            .values()
            .map(|p| p.as_f64().unwrap())
            .sum();
        assert!((total - 1.0).abs() < 1e-12, "{ans}");
        let joint = Query {
            targets: vec!["r0".into(), "r1".into()],
            joint: true,
            ..q
        };
        let e = joint.answer(&net, &engine).unwrap_err().to_string();
        assert!(e.contains("junction tree needs"), "{e}");
    }
}
