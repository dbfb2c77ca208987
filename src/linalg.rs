//! Dense linear-algebra helpers on top of `faer` shared by the numeric engines.
//!
//! The one piece of policy here is [`jitchol`]: a Cholesky factorisation that retries with a
//! growing diagonal jitter exactly as GPy's `GPy.util.linalg.jitchol` does, so that matrices that
//! are positive definite only up to round-off (duplicated inducing points, huge lengthscales) are
//! handled the way users of GPy expect, and a clear error is raised when even that fails.

use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Mat, MatRef, Par, Side};

/// Why a Cholesky factorisation failed after all jitter retries.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CholeskyError {
    /// A diagonal entry is zero, negative or not finite: no jitter can help.
    #[error("{what} is not positive definite: diagonal entry {index} is {value}")]
    NonPositiveDiagonal {
        what: &'static str,
        index: usize,
        value: f64,
    },
    /// The factorisation failed even with the largest jitter tried.
    #[error("{what} is not positive definite, even with jitter {jitter:.3e} added to the diagonal")]
    NotPositiveDefinite { what: &'static str, jitter: f64 },
}

/// Number of jitter retries after the first failed attempt (GPy's `maxtries=5`).
pub const JITTER_TRIES: usize = 5;

/// Lower Cholesky factor of the symmetric matrix `a`, with GPy's jitter policy: on failure add
/// `mean(diag(a)) * 1e-6` to the diagonal, and multiply that jitter by 10 for each of up to
/// [`JITTER_TRIES`] retries. `what` names the matrix in the error message.
///
/// Returns the factor and the jitter that was finally added (0 when none was needed).
pub fn jitchol(a: MatRef<'_, f64>, what: &'static str) -> Result<(Mat<f64>, f64), CholeskyError> {
    let n = a.nrows();
    if let Ok(llt) = a.llt(Side::Lower) {
        return Ok((llt.L().to_owned(), 0.0));
    }
    let mut mean_diag = 0.0;
    for i in 0..n {
        let d = a[(i, i)];
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return Err(CholeskyError::NonPositiveDiagonal {
                what,
                index: i,
                value: d,
            });
        }
        mean_diag += d / n as f64;
    }
    let mut jitter = mean_diag * 1e-6;
    for _ in 0..JITTER_TRIES {
        let mut b = a.to_owned();
        for i in 0..n {
            b[(i, i)] += jitter;
        }
        if let Ok(llt) = b.llt(Side::Lower) {
            return Ok((llt.L().to_owned(), jitter));
        }
        jitter *= 10.0;
    }
    Err(CholeskyError::NotPositiveDefinite {
        what,
        jitter: jitter / 10.0,
    })
}

/// Inverse of a lower-triangular matrix, `L⁻¹` (itself lower triangular).
pub fn lower_inverse(l: MatRef<'_, f64>) -> Mat<f64> {
    let mut inv = Mat::<f64>::identity(l.nrows(), l.nrows());
    solve_lower_triangular_in_place(l, inv.as_mut(), Par::Seq);
    inv
}

/// Sum of the logarithms of the diagonal of a triangular factor: ½ log det(L Lᵀ).
pub fn log_diag_sum(l: MatRef<'_, f64>) -> f64 {
    (0..l.nrows()).map(|i| l[(i, i)].ln()).sum()
}

/// Trace of the product `a b` of two square matrices without forming it.
pub fn trace_product(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut t = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            t += a[(i, j)] * b[(j, i)];
        }
    }
    t
}

/// Frobenius inner product Σ a ∘ b.
pub fn frobenius_dot(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut t = 0.0;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            t += a[(i, j)] * b[(i, j)];
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitchol_factors_a_positive_definite_matrix_without_jitter() {
        let a = Mat::from_fn(3, 3, |i, j| if i == j { 2.0 } else { 0.5 });
        let (l, jitter) = jitchol(a.as_ref(), "A").unwrap();
        assert_eq!(jitter, 0.0);
        let back = &l * l.transpose();
        for i in 0..3 {
            for j in 0..3 {
                assert!((back[(i, j)] - a[(i, j)]).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn jitchol_rescues_a_singular_matrix_with_jitter() {
        // Two identical rows: rank one, PSD but singular.
        let a = Mat::from_fn(2, 2, |_, _| 1.0);
        let (l, jitter) = jitchol(a.as_ref(), "Kmm").unwrap();
        assert!(jitter >= 1e-6 && jitter <= 1e-1, "jitter {jitter}");
        let back = &l * l.transpose();
        assert!((back[(0, 1)] - 1.0).abs() < 1e-12);
        assert!((back[(0, 0)] - 1.0 - jitter).abs() < 1e-12);
    }

    #[test]
    fn jitchol_reports_an_indefinite_matrix() {
        let a = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 3.0 });
        let err = jitchol(a.as_ref(), "B").unwrap_err();
        assert!(matches!(err, CholeskyError::NotPositiveDefinite { what: "B", .. }));
        let neg = Mat::from_fn(2, 2, |i, j| if i == j { -1.0 } else { 0.0 });
        let err = jitchol(neg.as_ref(), "B").unwrap_err();
        assert!(err.to_string().contains("diagonal entry 0"));
    }

    #[test]
    fn lower_inverse_inverts() {
        let l = Mat::from_fn(3, 3, |i, j| if j <= i { 1.0 + (i + 2 * j) as f64 } else { 0.0 });
        let inv = lower_inverse(l.as_ref());
        let id = &l * &inv;
        for i in 0..3 {
            for j in 0..3 {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((id[(i, j)] - e).abs() < 1e-13);
            }
        }
    }
}
