//! Property tests on random small networks (issue 8): junction-tree answers equal brute-force
//! enumeration of the full joint, BIF write → read is the identity, and structure search keeps
//! its promises (acyclic, constraints respected, exact ≥ hill climbing).

use latentbn::bn::bif::{parse_bif, to_bif};
use latentbn::bn::evidence::Evidence;
use latentbn::bn::exact::{ExactOptions, exact_search};
use latentbn::bn::jtree::JunctionTree;
use latentbn::bn::network::topological_order;
use latentbn::bn::score::Score;
use latentbn::bn::search::{SearchOptions, hill_climb};
use latentbn::bn::{DiscreteData, Network, Variable};
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A random DAG over n variables (2–3 states each, edges along a random order, at most 3
/// parents) with random positive CPTs; some rows get exact zeros.
fn random_network(n: usize, seed: u64) -> Network {
    let mut rng = StdRng::seed_from_u64(seed);
    let vars: Vec<Variable> = (0..n)
        .map(|i| Variable {
            name: format!("v{i}"),
            states: (0..rng.random_range(2..=3))
                .map(|k| format!("s{k}"))
                .collect(),
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let mut parents = vec![Vec::new(); n];
    for (i, &v) in order.iter().enumerate() {
        for &u in &order[..i] {
            if parents[v].len() < 3 && rng.random_bool(0.4) {
                parents[v].push(u);
            }
        }
    }
    let cpts = (0..n)
        .map(|v| {
            let r = vars[v].card();
            let q: usize = parents[v].iter().map(|&p| vars[p].card()).product();
            let mut t = Vec::with_capacity(q * r);
            for _ in 0..q {
                let mut row: Vec<f64> = (0..r)
                    .map(|_| {
                        if rng.random_bool(0.1) {
                            0.0
                        } else {
                            rng.random_range(0.05..1.0)
                        }
                    })
                    .collect();
                if row.iter().all(|&x| x == 0.0) {
                    row[0] = 1.0;
                }
                let s: f64 = row.iter().sum();
                t.extend(row.iter().map(|x| x / s));
            }
            t
        })
        .collect();
    Network {
        name: "random".into(),
        vars,
        parents,
        cpts,
    }
}

/// Random hard and virtual evidence on some variables.
fn random_evidence(net: &Network, seed: u64) -> Vec<(usize, Evidence)> {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed);
    (0..net.vars.len())
        .filter_map(|v| match rng.random_range(0..4) {
            0 => Some((v, Evidence::Hard(rng.random_range(0..net.vars[v].card())))),
            1 => Some((
                v,
                Evidence::Virtual(
                    (0..net.vars[v].card())
                        .map(|_| rng.random_range(0.0..1.0))
                        .collect(),
                ),
            )),
            _ => None,
        })
        .collect()
}

fn likelihood(ev: &[(usize, Evidence)], x: &[usize]) -> f64 {
    ev.iter()
        .map(|(v, e)| match e {
            Evidence::Hard(k) => (x[*v] == *k) as u8 as f64,
            Evidence::Virtual(l) => l[x[*v]],
            Evidence::Marginal(_) => unreachable!("not enumerated"),
        })
        .product()
}

/// 300 rows forward-sampled from `net`, as CSV of state names.
fn sample_csv(net: &Network, seed: u64) -> String {
    let n = net.vars.len();
    let mut rng = StdRng::seed_from_u64(seed ^ 0xda7a);
    let order = topological_order(&net.parents).unwrap();
    let header: Vec<String> = net.vars.iter().map(|v| v.name.clone()).collect();
    let mut text = header.join(",") + "\n";
    for _ in 0..300 {
        let mut x = vec![0usize; n];
        for &v in &order {
            let j = net.parents[v]
                .iter()
                .fold(0, |j, &q| j * net.vars[q].card() + x[q]);
            let r = net.vars[v].card();
            let row = &net.cpts[v][j * r..(j + 1) * r];
            let (mut u, mut k) = (rng.random_range(0.0..1.0), 0);
            while k + 1 < r && u >= row[k] {
                u -= row[k];
                k += 1;
            }
            x[v] = k;
        }
        let cells: Vec<&str> = (0..n).map(|v| net.vars[v].states[x[v]].as_str()).collect();
        text += &(cells.join(",") + "\n");
    }
    text
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn junction_tree_equals_enumeration(n in 2usize..=8, seed in any::<u64>()) {
        let net = random_network(n, seed);
        let jt = JunctionTree::new(&net);
        let ev = random_evidence(&net, seed);
        // Brute force: marginals, a pairwise joint and P(e).
        let mut marg: Vec<Vec<f64>> = net.vars.iter().map(|v| vec![0.0; v.card()]).collect();
        let (a, b) = (0, n - 1);
        let mut pair = vec![0.0; net.vars[a].card() * net.vars[b].card()];
        let mut z = 0.0;
        net.for_each_joint(|x, p| {
            let w = p * likelihood(&ev, x);
            z += w;
            for v in 0..n {
                marg[v][x[v]] += w;
            }
            pair[x[a] * net.vars[b].card() + x[b]] += w;
        });
        match jt.query(&ev) {
            Err(_) => prop_assert!(z == 0.0, "the tree found impossible evidence of mass {z}"),
            Ok(beliefs) => {
                prop_assert!(z > 0.0);
                prop_assert!((beliefs.log_evidence().exp() - z).abs() <= 1e-12 * z.max(1e-300) + 1e-300);
                for (v, expect) in marg.iter().enumerate() {
                    let got = beliefs.marginal(&jt, v);
                    for k in 0..got.len() {
                        prop_assert!((got[k] - expect[k] / z).abs() < 1e-12, "v{v}: {got:?}");
                    }
                    let t = jt.query_targets(&ev, &[v]).unwrap().marginal(&jt, v);
                    let e = jt.posterior(&ev, v).unwrap();
                    for k in 0..t.len() {
                        prop_assert!((t[k] - got[k]).abs() < 1e-12);
                        prop_assert!((e[k] - got[k]).abs() < 1e-12, "posterior v{v}: {e:?}");
                    }
                }
                let ev_ab: Vec<_> = ev.iter().filter(|(v, _)| *v != a && *v != b).cloned().collect();
                if ev_ab.len() == ev.len() {
                    let joint = jt.joint(&[a, b], &ev).unwrap();
                    for (j, p) in joint.iter().enumerate() {
                        prop_assert!((p - pair[j] / z).abs() < 1e-12);
                    }
                }
            }
        }
    }

    #[test]
    fn fixed_marginal_evidence_follows_jeffreys_rule(n in 2usize..=6, seed in any::<u64>()) {
        let net = random_network(n, seed);
        let jt = JunctionTree::new(&net);
        let v = (seed % n as u64) as usize;
        let r = net.vars[v].card();
        // Target posterior q on the states the prior can reach.
        let prior = jt.query(&[]).unwrap().marginal(&jt, v);
        let mut rng = StdRng::seed_from_u64(seed);
        let mut q: Vec<f64> = prior.iter().map(|&p| if p > 0.0 { rng.random_range(0.1..1.0) } else { 0.0 }).collect();
        let s: f64 = q.iter().sum();
        q.iter_mut().for_each(|x| *x /= s);
        let b = jt.query(&[(v, Evidence::Marginal(q.clone()))]).unwrap();
        let got = b.marginal(&jt, v);
        for k in 0..r {
            prop_assert!((got[k] - q[k]).abs() < 1e-12);
        }
        // Jeffrey's rule: p'(x_u) = Σ_k q_k p(x_u | v = k).
        for u in (0..n).filter(|&u| u != v) {
            let mut expect = vec![0.0; net.vars[u].card()];
            for k in (0..r).filter(|&k| q[k] > 0.0) {
                let cond = jt.query(&[(v, Evidence::Hard(k))]).unwrap().marginal(&jt, u);
                for (e, c) in expect.iter_mut().zip(cond) {
                    *e += q[k] * c;
                }
            }
            let m = b.marginal(&jt, u);
            for k in 0..m.len() {
                prop_assert!((m[k] - expect[k]).abs() < 1e-11, "u{u}: {m:?} vs {expect:?}");
            }
        }
    }

    #[test]
    fn bif_write_then_read_is_the_identity(n in 1usize..=8, seed in any::<u64>()) {
        let net = random_network(n, seed);
        let back = parse_bif(&to_bif(&net), "random.bif").unwrap();
        prop_assert_eq!(back, net);
    }

    #[test]
    fn structure_search_is_acyclic_constrained_and_exact_dominates(n in 2usize..=5, seed in any::<u64>()) {
        let net = random_network(n, seed);
        let text = sample_csv(&net, seed);
        let data = DiscreteData::parse_csv(&text, "sample.csv").unwrap();
        let m = data.vars.len();
        let black = vec![(0, m - 1)];
        let white = if m > 2 { vec![(1, 2)] } else { vec![] };
        let mut opts = SearchOptions::new(Score::Bic);
        opts.max_parents = Some(2);
        opts.blacklist = black.clone();
        opts.whitelist = white.clone();
        opts.restarts = 1;
        opts.seed = seed;
        let hc = hill_climb(&data, &opts).unwrap();
        prop_assert!(topological_order(&hc.parents).is_ok());
        prop_assert!(hc.parents.iter().all(|p| p.len() <= 2));
        prop_assert!(!hc.parents[m - 1].contains(&0));
        for &(u, v) in &white {
            prop_assert!(hc.parents[v].contains(&u));
        }
        prop_assert!((hc.score - Score::Bic.dag(&data, &hc.parents)).abs() <= 1e-9 * hc.score.abs().max(1.0));
        let (ex, s) = exact_search(&data, &ExactOptions { score: Score::Bic, max_parents: 2, blacklist: black, whitelist: white.clone() }).unwrap();
        prop_assert!(topological_order(&ex).is_ok());
        prop_assert!(s >= hc.score - 1e-9 * s.abs());
        for &(u, v) in &white {
            prop_assert!(ex[v].contains(&u));
        }
    }
}
