//! The network's states of a continuous stream: groups of the latent mixture's components.
//!
//! The GP-LVM's M inducing points set the resolution of the GP, and the latent mixture of
//! eq. 8 puts one full-covariance Gaussian at each of them. The network's states need not be
//! as many: a state here is a group of components, and a row's weight on a state is the sum
//! of its components' responsibilities (`Mixture::responsibilities`, with the row's q(x_n)).
//!
//! The groups come from merging components two at a time, the pair whose merge into one
//! moment-matched Gaussian loses least ([`Merge`]): for a latent space of two or more
//! dimensions by default Runnalls' (2007, *Kullback–Leibler approach to Gaussian mixture
//! reduction*) bound on the KL divergence of the merge, B(a, b) = ½ [(w_a + w_b) ln det Σ_ab − w_a ln det Σ_a − w_b ln det Σ_b], with Σ_ab
//! the covariance of the merged pair (their own covariances plus the spread of their means).
//! Two inducing points on one cluster merge first; an inducing point the data left empty
//! merges into its nearest neighbour at almost no cost; heavy, well-separated clusters stay
//! apart to the end, so every level is a partition into compact groups of comparable weight.
//! Ward's (1963) cost, the rise of the within-group scatter (the trace where Runnalls has the
//! log-determinant), makes the partitions k-means would make of the components: the default
//! for a one-dimensional latent space (a one-column stream), whose components are intervals
//! along the value and whose tails Runnalls' weight-led cost would merge first. Every number of
//! states from M down to 1 is a level of the one hierarchy, so choosing K
//! (`pipeline::state_count`) costs no refit. Eq. 9 goes back through the groups: a distribution μ
//! over the states is the mixture weight μ_s λ_j / Λ_s on each component j of state s (Λ_s the
//! state's total λ), so the conditional mixture keeps the shapes eq. 8 learned.

use crate::mixture::Mixture;
use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

/// Which state each mixture component belongs to.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Grouping {
    /// State of component j, in 0..k; states are numbered by their smallest component.
    pub of_component: Vec<usize>,
    pub k: usize,
}

impl Grouping {
    /// Every component its own state (the paper's discretisation: states = inducing points).
    pub fn identity(m: usize) -> Self {
        Grouping {
            of_component: (0..m).collect(),
            k: m,
        }
    }

    /// The rows' weights on the states (N×K) from their component responsibilities (N×M).
    pub fn weights(&self, resp: MatRef<'_, f64>) -> Mat<f64> {
        let mut w = Mat::<f64>::zeros(resp.nrows(), self.k);
        for i in 0..resp.nrows() {
            for (j, &s) in self.of_component.iter().enumerate() {
                w[(i, s)] += resp[(i, j)];
            }
        }
        w
    }

    /// Mixture weights over the components for a distribution `mu` over the states (eq. 9):
    /// μ_s λ_j / Λ_s; a state whose components all have zero weight spreads μ_s evenly.
    pub fn component_weights(&self, mu: &[f64], lambda: &[f64]) -> Vec<f64> {
        let mut total = vec![0.0; self.k];
        let mut size = vec![0usize; self.k];
        for (j, &s) in self.of_component.iter().enumerate() {
            total[s] += lambda[j];
            size[s] += 1;
        }
        self.of_component
            .iter()
            .enumerate()
            .map(|(j, &s)| {
                if total[s] > 0.0 {
                    mu[s] * lambda[j] / total[s]
                } else {
                    mu[s] / size[s] as f64
                }
            })
            .collect()
    }
}

/// Which merge of two groups of components costs least.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Merge {
    /// Ward's for a one-dimensional latent space (a one-column stream: its components are
    /// intervals, and Ward's scatter is the k-means criterion), Runnalls' otherwise.
    #[default]
    Auto,
    /// Runnalls' bound on the KL divergence of the merge (weight-led: heavy groups stay apart).
    Runnalls,
    /// Ward's rise of the within-group scatter, (w_a w_b / (w_a + w_b)) ‖μ_a − μ_b‖²: the
    /// k-means objective over the components.
    Ward,
}

/// The merge hierarchy: `levels[k - 1]` groups the components into k states, k = 1..=M.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Hierarchy {
    pub levels: Vec<Grouping>,
}

impl Hierarchy {
    /// Merges the components of a Gaussian mixture (weights, means M×Q, covariances Q×Q
    /// row-major) by the cost `merge`, down to one state. Runnalls' cost does not change when
    /// the coordinates are rescaled; Ward's is measured in the coordinates given.
    pub fn build(
        weights: &[f64],
        means: MatRef<'_, f64>,
        covariances: &[Vec<f64>],
        merge: Merge,
    ) -> Self {
        let (m, q) = (means.nrows(), means.ncols());
        let ward = matches!((merge, q), (Merge::Ward, _) | (Merge::Auto, 1));
        // Current groups as lists of components, with their moment-matched Gaussian.
        let mut groups: Vec<Vec<usize>> = (0..m).map(|j| vec![j]).collect();
        let mut moments: Vec<Moment> = (0..m)
            .map(|j| Moment {
                w: weights[j].max(MIN_WEIGHT),
                mean: (0..q).map(|a| means[(j, a)]).collect(),
                cov: covariances[j].clone(),
            })
            .collect();
        let mut levels = vec![Self::grouping(&groups, m)];
        while groups.len() > 1 {
            let g = groups.len();
            let mut best = (0, 1, f64::INFINITY);
            for a in 0..g {
                for b in (a + 1)..g {
                    let cost = if ward {
                        moments[a].scatter_cost(&moments[b])
                    } else {
                        moments[a].merge_cost(&moments[b])
                    };
                    if cost < best.2 {
                        best = (a, b, cost);
                    }
                }
            }
            let (a, b, _) = best;
            let mb = moments.remove(b);
            moments[a] = moments[a].merged(&mb);
            let merged = groups.remove(b);
            groups[a].extend(merged);
            levels.push(Self::grouping(&groups, m));
        }
        levels.reverse();
        Hierarchy { levels }
    }

    /// The hierarchy of a stream's latent mixture, in its latent coordinates (where q(x) has
    /// the prior N(0, I), the same scale in every dimension).
    pub fn of_mixture(mixture: &Mixture, merge: Merge) -> Self {
        Self::build(
            &mixture.weights,
            mixture.means.as_ref(),
            &mixture.covariances,
            merge,
        )
    }

    /// The grouping into `k` states (1 ≤ k ≤ M).
    pub fn level(&self, k: usize) -> &Grouping {
        &self.levels[k - 1]
    }

    /// M, the number of components.
    pub fn components(&self) -> usize {
        self.levels.len()
    }

    fn grouping(groups: &[Vec<usize>], m: usize) -> Grouping {
        let mut order: Vec<&Vec<usize>> = groups.iter().collect();
        order.sort_by_key(|g| g.iter().min().copied());
        let mut of_component = vec![0; m];
        for (s, g) in order.iter().enumerate() {
            for &j in g.iter() {
                of_component[j] = s;
            }
        }
        Grouping {
            of_component,
            k: groups.len(),
        }
    }
}

/// The smallest weight a component counts with: as w_b → 0 the merge cost tends to
/// w_b · KL(b ‖ a), so an empty component still merges into its nearest neighbour (in KL)
/// rather than anywhere at a cost of exactly 0.
const MIN_WEIGHT: f64 = 1e-9;

/// A weighted Gaussian: a group's total weight, mean and covariance (Q×Q row-major).
#[derive(Clone, Debug)]
struct Moment {
    w: f64,
    mean: Vec<f64>,
    cov: Vec<f64>,
}

impl Moment {
    /// The moment-matched Gaussian of two (Runnalls' eq. 2–4).
    fn merged(&self, o: &Moment) -> Moment {
        let q = self.mean.len();
        let w = self.w + o.w;
        let (fa, fb) = if w > 0.0 {
            (self.w / w, o.w / w)
        } else {
            (0.5, 0.5)
        };
        let mean: Vec<f64> = (0..q).map(|i| fa * self.mean[i] + fb * o.mean[i]).collect();
        let d: Vec<f64> = (0..q).map(|i| self.mean[i] - o.mean[i]).collect();
        let cov = (0..q * q)
            .map(|t| {
                let (i, j) = (t / q, t % q);
                fa * self.cov[t] + fb * o.cov[t] + fa * fb * d[i] * d[j]
            })
            .collect();
        Moment { w, mean, cov }
    }

    /// Runnalls' upper bound on the KL divergence caused by merging two components.
    fn merge_cost(&self, o: &Moment) -> f64 {
        let m = self.merged(o);
        0.5 * (m.w * log_det(&m.cov) - self.w * log_det(&self.cov) - o.w * log_det(&o.cov))
    }

    /// Ward's cost: the rise of the total within-group scatter, (w_a w_b / w) ‖μ_a − μ_b‖².
    fn scatter_cost(&self, o: &Moment) -> f64 {
        let w = self.w + o.w;
        let d2: f64 = self
            .mean
            .iter()
            .zip(&o.mean)
            .map(|(a, b)| (a - b) * (a - b))
            .sum();
        self.w * o.w / w * d2
    }
}

/// ln det of a small symmetric positive-definite matrix (row-major) by Cholesky; a matrix
/// that is not positive definite counts as det = 1e-300.
fn log_det(a: &[f64]) -> f64 {
    let q = (a.len() as f64).sqrt() as usize;
    let mut l = a.to_vec();
    if !crate::linalg::cholesky_small_in_place(&mut l, q) {
        return -690.0;
    }
    (0..q).map(|i| 2.0 * l[i * q + i].ln()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn close_components_merge_first_and_weights_follow_the_groups() {
        // 1-D: two components on one cluster at 0 and 0.1, one at 5, an empty one at 5.5, and
        // a heavy one at 20.
        let means = Mat::from_fn(5, 1, |j, _| [0.0, 0.1, 5.0, 5.5, 20.0][j]);
        let weights = [0.2, 0.2, 0.2, 0.0, 0.4];
        let cov = vec![vec![1.0]; 5];
        let h = Hierarchy::build(&weights, means.as_ref(), &cov, Merge::Runnalls);
        assert_eq!(h.components(), 5);
        assert_eq!(h.level(5), &Grouping::identity(5));
        // The empty component costs nothing to merge (into its neighbour at 5), then the pair
        // on one cluster, then 5 joins the cluster at 0, and the heavy far one stays alone.
        assert_eq!(h.level(4).of_component, vec![0, 1, 2, 2, 3]);
        assert_eq!(h.level(3).of_component, vec![0, 0, 1, 1, 2]);
        assert_eq!(h.level(2).of_component, vec![0, 0, 0, 0, 1]);
        assert_eq!(h.level(1).of_component, vec![0; 5]);
        // Runnalls' cost by hand for the first pair: merged variance 1 + ¼·0.1².
        let a = Moment {
            w: 0.2,
            mean: vec![0.0],
            cov: vec![1.0],
        };
        let b = Moment {
            w: 0.2,
            mean: vec![0.1],
            cov: vec![1.0],
        };
        let want = 0.5 * 0.4 * (1.0f64 + 0.25 * 0.01).ln();
        assert!((a.merge_cost(&b) - want).abs() < 1e-15);
        // Row weights are the groups' summed responsibilities.
        let resp = Mat::from_fn(2, 5, |i, j| {
            [[0.5, 0.3, 0.2, 0.0, 0.0], [0.0, 0.0, 0.1, 0.0, 0.9]][i][j]
        });
        let w = h.level(3).weights(resp.as_ref());
        assert!((w[(0, 0)] - 0.8).abs() < 1e-15 && (w[(1, 2)] - 0.9).abs() < 1e-15);
        // Eq. 9 through the groups: μ on state 0 goes to components 0 and 1 as λ_0 : λ_1.
        let cw = h
            .level(3)
            .component_weights(&[0.6, 0.4, 0.0], &[0.1, 0.3, 0.2, 0.0, 0.4]);
        let want = [0.15, 0.45, 0.4, 0.0, 0.0];
        assert!(
            cw.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
            "{cw:?}"
        );
        // A state of zero-weight components spreads its mass evenly.
        let cw = Grouping::identity(2).component_weights(&[0.3, 0.7], &[0.0, 1.0]);
        assert_eq!(cw, vec![0.3, 0.7]);
    }

    #[test]
    fn ward_merges_by_scatter_and_runnalls_ignores_the_scale() {
        // Equal weights at 0, 1, 10, 11 and 30: the two close pairs first, then the pair of
        // pairs (cost 0.2 · 10² = 20) before the far point joins (0.4·0.2/0.6 · 19.5² ≈ 50.7).
        let means = Mat::from_fn(5, 1, |j, _| [0.0, 1.0, 10.0, 11.0, 30.0][j]);
        let cov = vec![vec![1.0]; 5];
        let h = Hierarchy::build(&[0.2; 5], means.as_ref(), &cov, Merge::Ward);
        assert_eq!(h.level(3).of_component, vec![0, 0, 1, 1, 2]);
        assert_eq!(h.level(2).of_component, vec![0, 0, 0, 0, 1]);
        let (a, b) = (
            Moment {
                w: 0.4,
                mean: vec![0.5],
                cov: vec![1.0],
            },
            Moment {
                w: 0.4,
                mean: vec![10.5],
                cov: vec![1.0],
            },
        );
        assert!((a.scatter_cost(&b) - 20.0).abs() < 1e-12);
        // Runnalls' cost is the same in any linear rescaling of the coordinates (the
        // log-determinants shift by one constant, weighted by w_a + w_b − w_a − w_b = 0).
        let weights = [0.1, 0.3, 0.2, 0.15, 0.25];
        let covs: Vec<Vec<f64>> = (0..5).map(|j| vec![0.5 + 0.3 * j as f64]).collect();
        let scaled_means = Mat::from_fn(5, 1, |j, _| means[(j, 0)] / 7.0);
        let scaled_covs: Vec<Vec<f64>> = covs.iter().map(|c| vec![c[0] / 49.0]).collect();
        let plain = Hierarchy::build(&weights, means.as_ref(), &covs, Merge::Runnalls);
        let scaled = Hierarchy::build(
            &weights,
            scaled_means.as_ref(),
            &scaled_covs,
            Merge::Runnalls,
        );
        assert_eq!(plain, scaled);
        // The default: Ward's merge in one latent dimension, Runnalls' in more (the two
        // hierarchies of these components differ).
        assert_eq!(
            Hierarchy::build(&weights, means.as_ref(), &covs, Merge::Auto),
            Hierarchy::build(&weights, means.as_ref(), &covs, Merge::Ward)
        );
        assert_ne!(
            plain,
            Hierarchy::build(&weights, means.as_ref(), &covs, Merge::Ward)
        );
        let means2 = Mat::from_fn(5, 2, |j, a| means[(j, 0)] * (1.0 + a as f64));
        let covs2: Vec<Vec<f64>> = covs.iter().map(|c| vec![c[0], 0.0, 0.0, c[0]]).collect();
        assert_eq!(
            Hierarchy::build(&weights, means2.as_ref(), &covs2, Merge::Auto),
            Hierarchy::build(&weights, means2.as_ref(), &covs2, Merge::Runnalls)
        );
    }
}
