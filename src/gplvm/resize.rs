//! Changing M of a fitted model for a warm start (the explorer's retrain after the M slider
//! moved): the inducing points are kept, new ones go where the latent density is highest away
//! from them, and surplus ones go in order of how few rows they hold.
//!
//! Both rules work in lengthscale units (the ARD kernel's own metric, so a dimension the kernel
//! switched off does not count), and both are deterministic.

use super::assign::assign;
use super::params::Params;
use faer::Mat;

/// At most this many rows' latent means stand for the latent density (a deterministic, evenly
/// strided sample: the density is a smooth sum, and the cost is quadratic in the sample).
pub const DENSITY_ROWS: usize = 1500;

/// The inducing inputs of `p` changed to `m` (M×Q): the first min(M, M′) are `p`'s own, in
/// their order, less the dropped ones.
///
/// - **Adding** (m > M′): greedily, each new point is the latent mean x_i of a sampled row
///   maximising density(x_i) · (1 − max_k k(x_i, z_k)/σ_f²), the kernel density of the rows
///   (unit bandwidth in lengthscales) times how far x_i is from every inducing point — where
///   the rows are many and no inducing point covers them yet. A new point counts as covering
///   from the next pick on.
/// - **Removing** (m < M′): one at a time, the inducing point that is the hard state (ψ1) of the
///   fewest rows, then the states are assigned again over the rest (its rows move to their
///   next-best point); ties go to the later point.
pub fn resize_inducing(p: &Params, m: usize) -> Mat<f64> {
    let current = p.m();
    if m >= current {
        add(p, m - current)
    } else {
        remove(p, current - m)
    }
}

/// Squared distance in lengthscale units.
fn dist2(a: &[f64], b: &[f64], inv_l2: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .zip(inv_l2)
        .map(|((x, y), w)| (x - y) * (x - y) * w)
        .sum()
}

fn rows(m: &Mat<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

fn add(p: &Params, extra: usize) -> Mat<f64> {
    let inv_l2: Vec<f64> = p.lengthscales.iter().map(|l| 1.0 / (l * l)).collect();
    let mut z = rows(&p.z);
    let n = p.n();
    let stride = n.div_ceil(DENSITY_ROWS).max(1);
    let sample: Vec<Vec<f64>> = (0..n)
        .step_by(stride)
        .map(|i| p.x_mean.row(i).iter().copied().collect())
        .collect();
    let density: Vec<f64> = sample
        .iter()
        .map(|a| {
            sample
                .iter()
                .map(|b| (-0.5 * dist2(a, b, &inv_l2)).exp())
                .sum()
        })
        .collect();
    // The largest kernel correlation of each sampled row with an inducing point.
    let mut covered: Vec<f64> = sample
        .iter()
        .map(|a| {
            z.iter()
                .map(|u| (-0.5 * dist2(a, u, &inv_l2)).exp())
                .fold(0.0, f64::max)
        })
        .collect();
    for _ in 0..extra {
        let best = (0..sample.len())
            .map(|i| (i, density[i] * (1.0 - covered[i])))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
            .0;
        let new = sample[best].clone();
        for (c, a) in covered.iter_mut().zip(&sample) {
            *c = c.max((-0.5 * dist2(a, &new, &inv_l2)).exp());
        }
        z.push(new);
    }
    Mat::from_fn(z.len(), p.q(), |i, k| z[i][k])
}

fn remove(p: &Params, drop: usize) -> Mat<f64> {
    let mut z = p.z.clone();
    for _ in 0..drop {
        let hard = assign(&Params {
            z: z.clone(),
            ..p.clone()
        })
        .hard;
        let mut held = vec![0usize; z.nrows()];
        hard.iter().for_each(|&k| held[k] += 1);
        let least = (0..held.len())
            .rev()
            .min_by_key(|&k| held[k])
            .expect("at least one inducing point");
        z = Mat::from_fn(z.nrows() - 1, z.ncols(), |i, k| {
            z[(if i < least { i } else { i + 1 }, k)]
        });
    }
    z
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two tight clusters of rows at x = ±3 (one of 40 rows, one of 10) in a plane whose second
    /// dimension the kernel switched off, with inducing points at −3 and at 10 (empty).
    fn two_clusters() -> Params {
        let n = 50;
        let x_mean = Mat::from_fn(n, 2, |i, k| match k {
            0 if i < 40 => -3.0 + 0.01 * i as f64,
            0 => 3.0 + 0.01 * i as f64,
            _ => (i as f64 * 0.37).sin() * 50.0,
        });
        Params {
            x_mean,
            x_var: Mat::from_fn(n, 2, |_, _| 0.01),
            z: Mat::from_fn(2, 2, |i, _| if i == 0 { -3.0 } else { 10.0 }),
            kernel_variance: 1.0,
            lengthscales: vec![1.0, 1e6],
            noise_variance: 0.1,
        }
    }

    #[test]
    fn an_added_point_goes_to_the_dense_uncovered_cluster_and_the_old_ones_stay() {
        let p = two_clusters();
        let z = resize_inducing(&p, 3);
        assert_eq!(z.nrows(), 3);
        for i in 0..2 {
            for k in 0..2 {
                assert_eq!(z[(i, k)], p.z[(i, k)]);
            }
        }
        // The covered cluster at −3 is denser, but the one at +3 is not covered.
        assert!((z[(2, 0)] - 3.2).abs() < 0.3, "{:?}", z[(2, 0)]);
        // A fourth point: the clusters are both covered, so it goes into the denser one
        // rather than between them.
        let z = resize_inducing(&p, 4);
        assert!(z[(3, 0)] < -2.0 || z[(3, 0)] > 2.0, "{:?}", z[(3, 0)]);
    }

    #[test]
    fn a_removed_point_is_the_one_holding_fewest_rows() {
        let mut p = two_clusters();
        // Inducing points at −3 (40 rows), +3 (10 rows) and 10 (none).
        p.z = Mat::from_fn(3, 2, |i, _| [-3.0, 3.2, 10.0][i]);
        let z = resize_inducing(&p, 2);
        assert_eq!(z.nrows(), 2);
        assert_eq!((z[(0, 0)], z[(1, 0)]), (-3.0, 3.2));
        let z = resize_inducing(&p, 1);
        assert_eq!(z[(0, 0)], -3.0);
        assert_eq!(resize_inducing(&p, 3), p.z);
    }
}
