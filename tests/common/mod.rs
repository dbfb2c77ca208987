//! Helpers shared by the integration tests.

use latentbn::bn::Network;

/// Unnormalised joint mass of every full assignment of `net` that is consistent with `weight`
/// (a per-assignment factor, e.g. evidence likelihoods), handed to `visit` with the assignment.
/// Enumerates Π cards states: for small networks only.
pub fn enumerate(net: &Network, mut visit: impl FnMut(&[usize], f64)) {
    let n = net.vars.len();
    let cards: Vec<usize> = net.vars.iter().map(|v| v.card()).collect();
    let total: usize = cards.iter().product();
    let mut x = vec![0usize; n];
    for idx in 0..total {
        let mut rem = idx;
        for v in (0..n).rev() {
            x[v] = rem % cards[v];
            rem /= cards[v];
        }
        let mut p = 1.0;
        for v in 0..n {
            let j = net.parents[v].iter().fold(0, |j, &q| j * cards[q] + x[q]);
            p *= net.cpts[v][j * cards[v] + x[v]];
        }
        visit(&x, p);
    }
}
