//! Naive discretisers of a continuous stream — equal-frequency bins and k-means — the
//! baselines the GP-LVM's states are measured against (`pipeline::discretisers`), and the
//! per-state Gaussian emission that puts every discretiser's states on one continuous scale.
//!
//! Both work on the stream's columns standardised on the training rows (a column constant
//! there keeps scale 1, as scikit-learn's `StandardScaler` does). Equal-frequency bins cut the
//! stream's first principal component (the column itself for a one-column stream) at its
//! empirical quantiles i/K; ties at a cut fall on one side, so a stream with few distinct
//! values may get fewer than K states. k-means is Lloyd's algorithm from k-means++ seeds
//! (Arthur & Vassilvitskii 2007), the best of a few restarts by inertia, as scikit-learn's
//! `KMeans` does.
//!
//! A missing cell (NaN) is left out, never filled in: the standardisation's moments, k-means'
//! distances (over a row's observed columns, scaled to all D) and its centres' means, and the
//! states' Gaussians are over the observed cells; a partly observed row's position along the
//! principal component is the least-squares score of its observed columns,
//! Σ_obs z_j d_j / Σ_obs d_j². A complete row is binned exactly as without the rule.

use faer::{Mat, MatRef};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// Which naive discretiser.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NaiveRule {
    /// Equal-frequency bins of the first principal component.
    Quantile,
    /// k-means on the standardised columns.
    Kmeans,
}

impl NaiveRule {
    pub fn name(self) -> &'static str {
        match self {
            NaiveRule::Quantile => "equal-frequency bins",
            NaiveRule::Kmeans => "k-means",
        }
    }
}

/// Lloyd iterations of one k-means restart, and restarts.
const KMEANS_ITERS: usize = 100;
const KMEANS_RESTARTS: usize = 4;

/// A fitted naive discretiser of one stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NaiveBins {
    mean: Vec<f64>,
    scale: Vec<f64>,
    cut: Cut,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Cut {
    /// Upper edges of the bins but the last, along `direction`.
    Quantile {
        direction: Vec<f64>,
        edges: Vec<f64>,
    },
    /// Cluster centres (K×D, standardised).
    Kmeans {
        #[serde(with = "crate::serde_mat")]
        centres: Mat<f64>,
    },
}

impl NaiveBins {
    /// Fits `rule` with (at most) `k` states to the rows `y` (N×D, raw units).
    pub fn fit(rule: NaiveRule, y: MatRef<'_, f64>, k: usize, seed: u64) -> Self {
        let (mean, scale) = standardisation(y);
        let z = standardise(y, &mean, &scale);
        let k = k.clamp(1, z.nrows().max(1));
        let cut = match rule {
            NaiveRule::Quantile => {
                let direction = principal_direction(z.as_ref());
                let mut t = project(z.as_ref(), &direction);
                t.sort_by(f64::total_cmp);
                let n = t.len();
                let mut edges: Vec<f64> = (1..k).map(|i| t[(i * n / k).min(n - 1)]).collect();
                edges.dedup();
                // A bin whose edge is the largest value would stay empty.
                edges.retain(|&e| e < t[n - 1]);
                Cut::Quantile { direction, edges }
            }
            NaiveRule::Kmeans => Cut::Kmeans {
                centres: kmeans(z.as_ref(), k, seed),
            },
        };
        NaiveBins { mean, scale, cut }
    }

    /// `rule`'s bins of the rows `y` at each of the numbers of states `ks`, one per distinct
    /// K they give (ties can give fewer states than asked), by increasing K.
    pub fn candidates(rule: NaiveRule, y: MatRef<'_, f64>, ks: &[usize], seed: u64) -> Vec<Self> {
        let mut out: Vec<NaiveBins> = Vec::new();
        for &k in ks {
            let b = NaiveBins::fit(rule, y, k, seed);
            if out.iter().all(|o| o.k() != b.k()) {
                out.push(b);
            }
        }
        out.sort_by_key(NaiveBins::k);
        out
    }

    pub fn rule(&self) -> NaiveRule {
        match self.cut {
            Cut::Quantile { .. } => NaiveRule::Quantile,
            Cut::Kmeans { .. } => NaiveRule::Kmeans,
        }
    }

    /// The number of states.
    pub fn k(&self) -> usize {
        match &self.cut {
            Cut::Quantile { edges, .. } => edges.len() + 1,
            Cut::Kmeans { centres } => centres.nrows(),
        }
    }

    /// The state of each row of `y` (raw units, the fitted stream's columns).
    pub fn assign(&self, y: MatRef<'_, f64>) -> Vec<u32> {
        let z = standardise(y, &self.mean, &self.scale);
        match &self.cut {
            Cut::Quantile { direction, edges } => project(z.as_ref(), direction)
                .into_iter()
                .map(|t| edges.partition_point(|&e| e < t) as u32)
                .collect(),
            Cut::Kmeans { centres } => (0..z.nrows())
                .map(|i| nearest(z.as_ref(), i, centres.as_ref()).0 as u32)
                .collect(),
        }
    }
}

/// Each column's training mean and scale (its standard deviation, 1 where it is 0), over
/// its observed cells.
pub fn standardisation(y: MatRef<'_, f64>) -> (Vec<f64>, Vec<f64>) {
    (0..y.ncols())
        .map(|j| {
            let seen = || y.col(j).iter().copied().filter(|x| !x.is_nan());
            let n = seen().count().max(1) as f64;
            let m = seen().sum::<f64>() / n;
            let v = seen().map(|x| (x - m).powi(2)).sum::<f64>() / n;
            (m, if v > 0.0 { v.sqrt() } else { 1.0 })
        })
        .unzip()
}

/// (y − mean) / scale, column by column.
pub fn standardise(y: MatRef<'_, f64>, mean: &[f64], scale: &[f64]) -> Mat<f64> {
    Mat::from_fn(y.nrows(), y.ncols(), |i, j| {
        (y[(i, j)] - mean[j]) / scale[j]
    })
}

/// Each row's score along the unit `direction`: Σ z_j d_j, over a partly observed row's
/// observed columns Σ_obs z_j d_j / Σ_obs d_j² (least squares; 0 where they do not see it).
fn project(z: MatRef<'_, f64>, direction: &[f64]) -> Vec<f64> {
    (0..z.nrows())
        .map(|i| {
            let (mut t, mut seen, mut all) = (0.0, 0.0, 0.0);
            for (j, &d) in direction.iter().enumerate() {
                all += d * d;
                if !z[(i, j)].is_nan() {
                    t += z[(i, j)] * d;
                    seen += d * d;
                }
            }
            if seen == all {
                t
            } else if seen > 0.0 {
                t * all / seen
            } else {
                0.0
            }
        })
        .collect()
}

/// The leading eigenvector of the (centred) rows' covariance, by power iteration; its sign
/// makes the largest component positive.
fn principal_direction(z: MatRef<'_, f64>) -> Vec<f64> {
    let d = z.ncols();
    if d == 1 {
        return vec![1.0];
    }
    // Over the observed cells (a missing one adds nothing to its column's products).
    let filled = Mat::from_fn(z.nrows(), d, |i, j| {
        if z[(i, j)].is_nan() { 0.0 } else { z[(i, j)] }
    });
    let cov = filled.transpose() * &filled;
    let mut v: Vec<f64> = (0..d).map(|j| 1.0 + j as f64 * 1e-3).collect();
    for _ in 0..500 {
        let mut w: Vec<f64> = (0..d)
            .map(|i| (0..d).map(|j| cov[(i, j)] * v[j]).sum())
            .collect();
        let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 {
            break;
        }
        w.iter_mut().for_each(|x| *x /= norm);
        let change: f64 = w.iter().zip(&v).map(|(a, b)| (a - b).abs()).sum();
        v = w;
        if change < 1e-12 {
            break;
        }
    }
    let top = v
        .iter()
        .copied()
        .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
    if top < 0.0 {
        v.iter_mut().for_each(|x| *x = -*x);
    }
    v
}

/// The nearest centre of row `i` and its squared distance (over the row's observed columns,
/// scaled to all of them; 0 for a row with none).
fn nearest(z: MatRef<'_, f64>, i: usize, centres: MatRef<'_, f64>) -> (usize, f64) {
    let d = z.ncols();
    let seen = (0..d).filter(|&j| !z[(i, j)].is_nan()).count();
    let scale = if seen == 0 {
        0.0
    } else {
        d as f64 / seen as f64
    };
    (0..centres.nrows())
        .map(|c| {
            let d2: f64 = (0..d)
                .filter(|&j| !z[(i, j)].is_nan())
                .map(|j| (z[(i, j)] - centres[(c, j)]).powi(2))
                .sum();
            (c, d2 * scale)
        })
        .fold((0, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b })
}

/// Row `i` as a centre: its missing cells at the column's mean, 0 in standardised units.
fn as_centre(z: MatRef<'_, f64>, i: usize, centres: &mut Mat<f64>, c: usize) {
    for j in 0..z.ncols() {
        centres[(c, j)] = if z[(i, j)].is_nan() { 0.0 } else { z[(i, j)] };
    }
}

/// k-means: the best of [`KMEANS_RESTARTS`] runs from k-means++ seeds.
fn kmeans(z: MatRef<'_, f64>, k: usize, seed: u64) -> Mat<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut best: Option<(f64, Mat<f64>)> = None;
    for _ in 0..KMEANS_RESTARTS {
        let (inertia, centres) = lloyd(z, plus_plus(z, k, &mut rng));
        if best.as_ref().is_none_or(|b| inertia < b.0) {
            best = Some((inertia, centres));
        }
    }
    best.expect("one restart").1
}

/// k-means++ seeding: each next centre a row drawn with probability ∝ its squared distance to
/// the nearest centre so far.
fn plus_plus(z: MatRef<'_, f64>, k: usize, rng: &mut StdRng) -> Mat<f64> {
    let (n, d) = (z.nrows(), z.ncols());
    let mut centres = Mat::zeros(k, d);
    let first = rng.random_range(0..n);
    as_centre(z, first, &mut centres, 0);
    let mut d2: Vec<f64> = (0..n)
        .map(|i| nearest(z, i, centres.as_ref().subrows(0, 1)).1)
        .collect();
    for c in 1..k {
        let total: f64 = d2.iter().sum();
        let pick = if total > 0.0 {
            let mut u = rng.random::<f64>() * total;
            d2.iter()
                .position(|&w| {
                    u -= w;
                    u < 0.0
                })
                .unwrap_or(n - 1)
        } else {
            rng.random_range(0..n)
        };
        as_centre(z, pick, &mut centres, c);
        for (i, v) in d2.iter_mut().enumerate() {
            *v = v.min(nearest(z, i, centres.as_ref().subrows(c, 1)).1);
        }
    }
    centres
}

/// Lloyd's iterations from `centres`; a centre left without rows stays where it was. Returns
/// the inertia (Σ squared distances to the nearest centre) and the centres.
fn lloyd(z: MatRef<'_, f64>, mut centres: Mat<f64>) -> (f64, Mat<f64>) {
    let (n, d, k) = (z.nrows(), z.ncols(), centres.nrows());
    let mut label = vec![usize::MAX; n];
    let mut inertia = f64::INFINITY;
    for _ in 0..KMEANS_ITERS {
        let mut changed = false;
        inertia = 0.0;
        for (i, l) in label.iter_mut().enumerate() {
            let (c, e) = nearest(z, i, centres.as_ref());
            changed |= *l != c;
            *l = c;
            inertia += e;
        }
        if !changed {
            break;
        }
        // Each centre's cell: the mean of its rows' observed values there.
        let mut sum = Mat::<f64>::zeros(k, d);
        let mut count = Mat::<f64>::zeros(k, d);
        for (i, &c) in label.iter().enumerate() {
            for j in (0..d).filter(|&j| !z[(i, j)].is_nan()) {
                count[(c, j)] += 1.0;
                sum[(c, j)] += z[(i, j)];
            }
        }
        for c in 0..k {
            for j in (0..d).filter(|&j| count[(c, j)] > 0.0) {
                centres[(c, j)] = sum[(c, j)] / count[(c, j)];
            }
        }
    }
    (inertia, centres)
}

/// Per state, a diagonal Gaussian over a stream's standardised columns, fitted to the rows
/// given each state: the emission p(y | s) that scores any discretiser's states in the
/// continuous space, and a naive state's likelihood for virtual evidence. Variances are
/// floored at [`VARIANCE_FLOOR`] (standardised units) so that a state of tied values does not
/// make the density infinite; a state without rows (in a column) takes the stream's overall
/// moments there. Missing cells are left out of the moments and of the density (a row's
/// density is over its observed columns: the diagonal Gaussian's marginal).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateGaussians {
    mean: Vec<f64>,
    scale: Vec<f64>,
    /// K×D means and variances.
    #[serde(with = "crate::serde_mat")]
    mu: Mat<f64>,
    #[serde(with = "crate::serde_mat")]
    var: Mat<f64>,
}

/// The smallest variance of a state's Gaussian, in standardised units.
pub const VARIANCE_FLOOR: f64 = 1e-3;

impl StateGaussians {
    /// Fits the states `hard` (one of `k` per row) of the rows `y` (raw units).
    pub fn fit(y: MatRef<'_, f64>, hard: &[u32], k: usize) -> Self {
        let (mean, scale) = standardisation(y);
        let z = standardise(y, &mean, &scale);
        let d = z.ncols();
        let mut count = Mat::<f64>::zeros(k, d);
        let mut mu = Mat::<f64>::zeros(k, d);
        let zr = z.as_ref();
        let cells = |i: usize| (0..d).filter(move |&j| !zr[(i, j)].is_nan());
        for (i, &s) in hard.iter().enumerate() {
            for j in cells(i) {
                count[(s as usize, j)] += 1.0;
                mu[(s as usize, j)] += z[(i, j)];
            }
        }
        for s in 0..k {
            (0..d).for_each(|j| mu[(s, j)] /= count[(s, j)].max(1.0));
        }
        let mut var = Mat::<f64>::zeros(k, d);
        for (i, &s) in hard.iter().enumerate() {
            let s = s as usize;
            cells(i).for_each(|j| var[(s, j)] += (z[(i, j)] - mu[(s, j)]).powi(2));
        }
        for s in 0..k {
            for j in 0..d {
                var[(s, j)] = if count[(s, j)] == 0.0 {
                    1.0
                } else {
                    (var[(s, j)] / count[(s, j)]).max(VARIANCE_FLOOR)
                };
            }
        }
        StateGaussians {
            mean,
            scale,
            mu,
            var,
        }
    }

    /// The number of states.
    pub fn k(&self) -> usize {
        self.mu.nrows()
    }

    /// ln p(y_i | s_i) of each row of `y` (raw units) at its state `hard[i]`, in standardised
    /// units (the same Jacobian for every discretiser of the stream).
    pub fn log_density(&self, y: MatRef<'_, f64>, hard: &[u32]) -> Vec<f64> {
        let z = standardise(y, &self.mean, &self.scale);
        hard.iter()
            .enumerate()
            .map(|(i, &s)| self.log_at(z.as_ref(), i, s as usize))
            .collect()
    }

    /// ln p(y_i | s) of each row of `y` (raw units) and every state s (N×K).
    pub fn log_likelihoods(&self, y: MatRef<'_, f64>) -> Mat<f64> {
        let z = standardise(y, &self.mean, &self.scale);
        Mat::from_fn(z.nrows(), self.k(), |i, s| self.log_at(z.as_ref(), i, s))
    }

    /// ln N(z_i | μ_s, diag σ²_s) over row i's observed (standardised) columns.
    fn log_at(&self, z: MatRef<'_, f64>, i: usize, s: usize) -> f64 {
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        -0.5 * (0..z.ncols())
            .filter(|&j| !z[(i, j)].is_nan())
            .map(|j| {
                let v = self.var[(s, j)];
                ln2pi + v.ln() + (z[(i, j)] - self.mu[(s, j)]).powi(2) / v
            })
            .sum::<f64>()
    }

    /// Free parameters: a mean and a variance per state and column.
    pub fn parameters(&self) -> usize {
        2 * self.mu.nrows() * self.mu.ncols()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Equal-frequency bins of one column: the cuts are the quantiles, each bin holds N/K
    /// rows, new values fall in the bin of their interval, and ties at a cut stay together.
    #[test]
    fn quantile_bins_hold_equal_shares() {
        let y = Mat::from_fn(300, 1, |i, _| ((i * 37) % 300) as f64);
        let b = NaiveBins::fit(NaiveRule::Quantile, y.as_ref(), 3, 0);
        assert_eq!(b.k(), 3);
        let s = b.assign(y.as_ref());
        let counts: Vec<usize> = (0..3)
            .map(|k| s.iter().filter(|&&x| x == k).count())
            .collect();
        assert_eq!(counts, vec![101, 100, 99]);
        let fresh = Mat::from_fn(4, 1, |i, _| [-5.0, 100.0, 150.0, 1e9][i]);
        assert_eq!(b.assign(fresh.as_ref()), vec![0, 0, 1, 2]);
        // Two distinct values: two states, whatever K asks.
        let ties = Mat::from_fn(100, 1, |i, _| (i % 2) as f64);
        let b = NaiveBins::fit(NaiveRule::Quantile, ties.as_ref(), 5, 0);
        assert_eq!(b.k(), 2);
        assert_eq!(b.assign(ties.as_ref())[..4], [0, 1, 0, 1]);
    }

    /// Two columns that move together: the bins cut their common direction.
    #[test]
    fn quantile_bins_of_several_columns_cut_the_principal_component() {
        let y = Mat::from_fn(200, 2, |i, j| i as f64 * [1.0, -3.0][j] + (i % 3) as f64);
        let b = NaiveBins::fit(NaiveRule::Quantile, y.as_ref(), 2, 0);
        let s = b.assign(y.as_ref());
        assert!(s[..99].iter().all(|&x| x == s[0]) && s[101..].iter().all(|&x| x != s[0]));
    }

    /// Three well-separated blobs: k-means with K = 3 finds them (as a partition), whatever
    /// the seed, and a new point goes to its blob.
    #[test]
    fn kmeans_finds_separated_clusters() {
        let centres = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
        let y = Mat::from_fn(90, 2, |i, j| {
            centres[i % 3][j] + ((i * 7 + j * 13) % 11) as f64 / 11.0
        });
        for seed in 0..3 {
            let b = NaiveBins::fit(NaiveRule::Kmeans, y.as_ref(), 3, seed);
            let s = b.assign(y.as_ref());
            for i in 0..90 {
                assert_eq!(s[i], s[i % 3], "seed {seed}, row {i}");
            }
            assert!(s[0] != s[1] && s[1] != s[2] && s[0] != s[2]);
            let fresh = Mat::from_fn(1, 2, |_, j| [9.0, 1.0][j]);
            assert_eq!(b.assign(fresh.as_ref()), vec![s[1]]);
        }
    }

    /// Missing cells are left out, not filled in: the moments skip them, a partly observed
    /// row goes to the blob of its observed column, a partly observed row's quantile score is
    /// its observed columns' least-squares one (two copies of one column: the complete row's),
    /// and a state's density is over the observed columns.
    #[test]
    fn missing_cells_are_left_out() {
        let nan = f64::NAN;
        let col = Mat::from_fn(3, 1, |i, _| [1.0, nan, 3.0][i]);
        assert_eq!(standardisation(col.as_ref()), (vec![2.0], vec![1.0]));
        let centres = [[0.0, 0.0], [10.0, 10.0]];
        let mut y = Mat::from_fn(40, 2, |i, j| {
            centres[i % 2][j] + ((i * 7 + j) % 5) as f64 / 5.0
        });
        y[(2, 1)] = nan;
        y[(3, 0)] = nan;
        for seed in 0..3 {
            let b = NaiveBins::fit(NaiveRule::Kmeans, y.as_ref(), 2, seed);
            let s = b.assign(y.as_ref());
            assert!(
                (0..40).all(|i| s[i] == s[i % 2]) && s[0] != s[1],
                "seed {seed}"
            );
            let fresh = Mat::from_fn(1, 2, |_, j| [nan, 9.0][j]);
            assert_eq!(b.assign(fresh.as_ref()), vec![s[1]]);
        }
        let twin = Mat::from_fn(100, 2, |i, _| i as f64);
        let b = NaiveBins::fit(NaiveRule::Quantile, twin.as_ref(), 4, 0);
        for v in [5.0, 30.0, 60.0, 90.0] {
            let whole = Mat::from_fn(1, 2, |_, _| v);
            let half = Mat::from_fn(1, 2, |_, j| if j == 0 { nan } else { v });
            assert_eq!(b.assign(half.as_ref()), b.assign(whole.as_ref()), "{v}");
        }
        let g = StateGaussians::fit(y.as_ref(), &b_states(&y), 2);
        let row = Mat::from_fn(1, 2, |_, j| [nan, 9.0][j]);
        let only = Mat::from_fn(1, 1, |_, _| 9.0);
        let g1 = StateGaussians::fit(y.as_ref().subcols(1, 1), &b_states(&y), 2);
        let (a, b1) = (
            g.log_likelihoods(row.as_ref()),
            g1.log_likelihoods(only.as_ref()),
        );
        for s in 0..2 {
            assert!((a[(0, s)] - b1[(0, s)]).abs() < 1e-12, "{a:?} {b1:?}");
        }
    }

    /// The blob of each row of the two-blob stream above, by its first observed value.
    fn b_states(y: &Mat<f64>) -> Vec<u32> {
        (0..y.nrows()).map(|i| (i % 2) as u32).collect()
    }

    /// The emission of one state over one column is the normal density of the standardised
    /// values at their moments, by hand.
    #[test]
    fn state_gaussians_are_the_states_moments() {
        let y = Mat::from_fn(4, 1, |i, _| [1.0, 3.0, 5.0, 7.0][i]);
        let g = StateGaussians::fit(y.as_ref(), &[0, 0, 1, 1], 2);
        // Standardised: mean 4, sd √5; state 0 holds −3/√5 and −1/√5: mean −2/√5, var 1/5.
        let lp = g.log_density(y.as_ref(), &[0, 0, 1, 1]);
        let by_hand = -0.5 * ((2.0 * std::f64::consts::PI).ln() + 0.2f64.ln() + 1.0);
        for v in lp {
            assert!((v - by_hand).abs() < 1e-12, "{v} {by_hand}");
        }
        assert_eq!(g.parameters(), 4);
    }
}
