//! Bootstrap arc strength (Friedman et al. 1999; bnlearn's `boot.strength`): learn the structure
//! on R resamples of the rows and report, for each pair of variables, how often an arc joins them
//! (strength) and how often it points from the first to the second when it does (direction).
//!
//! A resample is represented by row weights (how often each row was drawn), so no data are
//! copied; the scores then see exactly the resampled counts.

use super::data::DiscreteData;
use super::search::{SearchError, SearchOptions, hill_climb};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Strength of the arc between `from` and `to` (unordered pair, reported with from < to).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ArcStrength {
    pub from: usize,
    pub to: usize,
    /// Fraction of resamples with an arc between the two, either way.
    pub strength: f64,
    /// Among those, the fraction with from → to.
    pub direction: f64,
}

/// One bootstrap resample of `rows` rows as row weights: how often each row was drawn in
/// `rows` draws with replacement.
fn resample_weights(rows: usize, rng: &mut StdRng) -> Vec<f64> {
    let mut w = vec![0.0; rows];
    for _ in 0..rows {
        w[rng.random_range(0..rows)] += 1.0;
    }
    w
}

/// How often each arc u → v (`counts[u * n + v]`, n variables) appears among the structures
/// `learn(resampled, r)` finds on `resamples` bootstrap resamples of `data`, learned in
/// parallel: resample r's rows are drawn by `StdRng::seed_from_u64(seed_of(r))`, as row
/// weights times the data's own (rows a validation fold weights 0 stay out).
pub fn arc_counts<E: Send>(
    data: &DiscreteData,
    resamples: usize,
    seed_of: impl Fn(usize) -> u64 + Sync,
    learn: impl Fn(&DiscreteData, usize) -> Result<Vec<Vec<usize>>, E> + Sync,
) -> Result<Vec<usize>, E> {
    let n = data.vars.len();
    let dags: Vec<Vec<Vec<usize>>> = (0..resamples)
        .into_par_iter()
        .map(|r| {
            let mut w = resample_weights(data.n_rows(), &mut StdRng::seed_from_u64(seed_of(r)));
            if let Some(base) = &data.weights {
                w.iter_mut().zip(base).for_each(|(a, b)| *a *= b);
            }
            let resampled = DiscreteData {
                weights: Some(w),
                ..data.clone()
            };
            learn(&resampled, r)
        })
        .collect::<Result<_, _>>()?;
    let mut counts = vec![0usize; n * n];
    for parents in &dags {
        for (v, ps) in parents.iter().enumerate() {
            for &u in ps {
                counts[u * n + v] += 1;
            }
        }
    }
    Ok(counts)
}

/// Arc strengths from `resamples` bootstrap resamples, hill climbing with `opts` on each; pairs
/// never joined are left out. Deterministic for a given `seed`.
pub fn arc_strength(
    data: &DiscreteData,
    opts: &SearchOptions,
    resamples: usize,
    seed: u64,
) -> Result<Vec<ArcStrength>, SearchError> {
    let n = data.vars.len();
    let fwd = arc_counts(
        data,
        resamples,
        |r| seed ^ (r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        |resampled, r| {
            let mut o = opts.clone();
            o.seed = seed.wrapping_add(r as u64);
            hill_climb(resampled, &o).map(|res| res.parents)
        },
    )?;
    let mut out = Vec::new();
    for a in 0..n {
        for b in (a + 1)..n {
            let (ab, ba) = (fwd[a * n + b], fwd[b * n + a]);
            if ab + ba > 0 {
                out.push(ArcStrength {
                    from: a,
                    to: b,
                    strength: (ab + ba) as f64 / resamples as f64,
                    direction: ab as f64 / (ab + ba) as f64,
                });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bn::score::Score;

    #[test]
    fn strong_arcs_are_found_in_every_resample() {
        // b copies a 95 % of the time; c is independent noise.
        let mut text = String::from("a,b,c\n");
        let mut x: u64 = 7;
        let mut r = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) as f64 / (1u64 << 31) as f64
        };
        for _ in 0..500 {
            let a = (r() < 0.5) as u8;
            let b = if r() < 0.95 { a } else { 1 - a };
            let c = (r() < 0.5) as u8;
            text += &format!("{a},{b},{c}\n");
        }
        let d = DiscreteData::parse_csv(&text, "t.csv").unwrap();
        let arcs = arc_strength(&d, &SearchOptions::new(Score::Bic), 20, 1).unwrap();
        let ab = arcs.iter().find(|s| (s.from, s.to) == (0, 1)).unwrap();
        assert_eq!(ab.strength, 1.0);
        assert!(
            arcs.iter()
                .filter(|s| s.to == 2 || s.from == 2)
                .all(|s| s.strength < 0.5)
        );
        assert_eq!(
            arcs,
            arc_strength(&d, &SearchOptions::new(Score::Bic), 20, 1).unwrap()
        );
    }
}
