//! The ARD RBF kernel k(x, x') = σ_f² exp(−½ Σ_q (x_q − x'_q)²/ℓ_q²) on point sets.

use faer::{Mat, MatRef};

/// Kernel matrix K(A, B) (rows of A × rows of B).
pub fn rbf(a: MatRef<'_, f64>, b: MatRef<'_, f64>, variance: f64, ell: &[f64]) -> Mat<f64> {
    Mat::from_fn(a.nrows(), b.nrows(), |i, j| {
        variance * (-0.5 * scaled_sq_dist(a, i, b, j, ell)).exp()
    })
}

/// Σ_q (a_iq − b_jq)²/ℓ_q².
fn scaled_sq_dist(a: MatRef<'_, f64>, i: usize, b: MatRef<'_, f64>, j: usize, ell: &[f64]) -> f64 {
    ell.iter()
        .enumerate()
        .map(|(k, l)| {
            let d = (a[(i, k)] - b[(j, k)]) / l;
            d * d
        })
        .sum()
}

/// Gradient of Σ_{m,m'} G[m,m'] K(Z,Z)[m,m'] with respect to Z, σ_f² and ℓ, given the kernel
/// matrix `k` = K(Z,Z) without jitter.
pub fn rbf_self_backward(
    z: MatRef<'_, f64>,
    k: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    variance: f64,
    ell: &[f64],
) -> (Mat<f64>, f64, Vec<f64>) {
    let (m, q) = (z.nrows(), z.ncols());
    let mut dz = Mat::<f64>::zeros(m, q);
    let mut dell = vec![0.0; q];
    let mut dv = 0.0;
    for j in 0..m {
        for i in 0..m {
            let gk = g[(i, j)] * k[(i, j)];
            dv += gk / variance;
            if i == j {
                continue;
            }
            for kq in 0..q {
                let l = ell[kq];
                let d = z[(i, kq)] - z[(j, kq)];
                // ∂K_ij/∂z_i = −K_ij d/ℓ², ∂K_ij/∂z_j = +K_ij d/ℓ².
                dz[(i, kq)] -= gk * d / (l * l);
                dz[(j, kq)] += gk * d / (l * l);
                dell[kq] += gk * d * d / (l * l * l);
            }
        }
    }
    (dz, dv, dell)
}
