//! Dense linear-algebra helpers on top of `faer` shared by the numeric engines.
//!
//! The one piece of policy here is [`jitchol`]: a Cholesky factorisation that retries with a
//! growing diagonal jitter exactly as GPy's `GPy.util.linalg.jitchol` does, so that matrices that
//! are positive definite only up to round-off (duplicated inducing points, huge lengthscales) are
//! handled the way users of GPy expect, and a clear error is raised when even that fails.

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Accum, Mat, MatMut, MatRef, Par, Side};

/// Leaves the upper halves of the vector registers clean after faer's AVX/AVX-512 kernels.
///
/// faer returns with the upper register state dirty; on x86-64 every later legacy-SSE
/// instruction (all of our scalar code, and glibc's `exp`) then pays a transition penalty,
/// measured here at 35× on `exp`. This is the `vzeroupper` a compiler puts at an AVX → SSE
/// boundary; every faer call on a hot path goes through a wrapper below that issues it.
#[inline]
pub fn clean_simd_state() {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx")]
        fn zero_upper() {
            std::arch::x86_64::_mm256_zeroupper();
        }
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: AVX support was just detected at run time.
            unsafe { zero_upper() }
        }
    }
}

/// dst = α a b (`Accum::Replace`) or dst += α a b (`Accum::Add`), sequential, followed by
/// [`clean_simd_state`].
pub fn gemm(
    dst: MatMut<'_, f64>,
    accum: Accum,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    alpha: f64,
) {
    matmul(dst, accum, a, b, alpha, Par::Seq);
    clean_simd_state();
}

/// The product a b as a new matrix.
pub fn mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    gemm(out.as_mut(), Accum::Replace, a, b, 1.0);
    out
}

/// Solves L X = B in place for lower-triangular L.
pub fn solve_lower(l: MatRef<'_, f64>, b: MatMut<'_, f64>) {
    solve_lower_triangular_in_place(l, b, Par::Seq);
    clean_simd_state();
}

/// Cholesky factor, or None when `a` is not numerically positive definite.
fn try_llt(a: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let out = a.llt(Side::Lower).ok().map(|l| l.L().to_owned());
    clean_simd_state();
    out
}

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
    if let Some(l) = try_llt(a) {
        return Ok((l, 0.0));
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
        if let Some(l) = try_llt(b.as_ref()) {
            return Ok((l, jitter));
        }
        jitter *= 10.0;
    }
    Err(CholeskyError::NotPositiveDefinite {
        what,
        jitter: jitter / 10.0,
    })
}

/// eˣ for x ≤ 0 with a relative error of a few ulp, 0 below −700, written so that loops over
/// slices vectorise (glibc's `exp` is a call per element and dominated the ψ statistics).
///
/// Cody–Waite reduction x = k ln 2 + r, |r| ≤ ½ ln 2, a degree-13 Taylor polynomial for eʳ
/// (truncation error below 1e-17), and 2ᵏ assembled from the bits of the rounding constant.
/// Inputs above 700 are clamped (the ψ exponents are never positive beyond round-off).
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    exp_poly::<false>(x)
}

/// [`exp_nonpositive`] with the polynomial evaluated by fused multiply-adds when `FMA` (only in
/// functions compiled for a processor that has them).
#[inline(always)]
fn exp_poly<const FMA: bool>(x: f64) -> f64 {
    let madd = |a: f64, b: f64, c: f64| if FMA { a.mul_add(b, c) } else { a * b + c };
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // 1.5 · 2⁵²: adding it rounds to an integer held in the low mantissa bits.
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    let xc = x.clamp(-700.0, 700.0);
    let t = xc * LOG2E + MAGIC;
    let k = t - MAGIC;
    let r = (xc - k * LN2_HI) - k * LN2_LO;
    let mut p = 1.0 / 6_227_020_800.0;
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = madd(p, r, c);
    }
    let ki = t.to_bits().wrapping_sub(MAGIC.to_bits());
    let scale = f64::from_bits(ki.wrapping_add(1023) << 52);
    if x < -700.0 { 0.0 } else { p * scale }
}

/// `xs[i] ← exp_nonpositive(xs[i] + shift[i])` ([`exp_nonpositive`]), with AVX-512 or AVX2 where the processor has
/// them.
pub fn exp_shifted_in_place(xs: &mut [f64], shift: &[f64]) {
    exp_slice(xs, Some(shift))
}

/// `xs[i] ← exp_nonpositive(xs[i])`, vectorised as [`exp_shifted_in_place`].
pub fn exp_in_place(xs: &mut [f64]) {
    exp_slice(xs, None)
}

/// The one run-time dispatch of the slice exponentials: `xs[i] + shift[i]`, or `xs[i]`.
fn exp_slice(xs: &mut [f64], shift: Option<&[f64]>) {
    #[inline(always)]
    fn each<const FMA: bool>(xs: &mut [f64], shift: Option<&[f64]>) {
        match shift {
            Some(shift) => xs
                .iter_mut()
                .zip(shift)
                .for_each(|(v, s)| *v = exp_poly::<FMA>(*v + s)),
            None => xs.iter_mut().for_each(|v| *v = exp_poly::<FMA>(*v)),
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx512f,fma")]
        fn widest(xs: &mut [f64], shift: Option<&[f64]>) {
            each::<true>(xs, shift)
        }
        #[target_feature(enable = "avx2,fma")]
        fn wide(xs: &mut [f64], shift: Option<&[f64]>) {
            each::<true>(xs, shift)
        }
        let fma = std::arch::is_x86_feature_detected!("fma");
        if fma && std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F and FMA support were just detected at run time.
            unsafe { widest(xs, shift) };
            clean_simd_state();
            return;
        }
        if fma && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 and FMA support were just detected at run time.
            unsafe { wide(xs, shift) };
            clean_simd_state();
            return;
        }
    }
    each::<false>(xs, shift)
}

/// Σ xs with eight independent partial sums, so the loop vectorises and is not bound by the
/// latency of one chain of additions (the rounding differs from a left-to-right sum only in
/// the last bits).
pub fn sum(xs: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let chunks = xs.chunks_exact(8);
    let rest: f64 = chunks.remainder().iter().sum();
    for c in chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x;
        }
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + rest
}

/// Σ a_i b_i with eight independent partial sums, as [`sum`]: the optimiser's vectors hold
/// every latent coordinate, and one chain of additions made their dot products a tenth of a
/// GP-LVM iteration on 14 000 rows.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let rest: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + rest
}

/// Cholesky factor of a small dense symmetric matrix in place (`a` is Q×Q row-major; its lower
/// triangle becomes L, the upper is left as it was), for the Q×Q covariances of the latent
/// mixture that are factored per row and per component, where a faer matrix per call would
/// cost more than the factorisation. `false` when `a` is not positive definite (no jitter:
/// callers decide what that means).
pub fn cholesky_small_in_place(a: &mut [f64], q: usize) -> bool {
    for j in 0..q {
        let mut s = a[j * q + j];
        for k in 0..j {
            s -= a[j * q + k] * a[j * q + k];
        }
        if s <= 0.0 || !s.is_finite() {
            return false;
        }
        let d = s.sqrt();
        a[j * q + j] = d;
        for i in (j + 1)..q {
            let mut t = a[i * q + j];
            for k in 0..j {
                t -= a[i * q + k] * a[j * q + k];
            }
            a[i * q + j] = t / d;
        }
    }
    true
}

/// Inverse of a lower-triangular matrix, `L⁻¹` (itself lower triangular).
pub fn lower_inverse(l: MatRef<'_, f64>) -> Mat<f64> {
    let mut inv = Mat::<f64>::identity(l.nrows(), l.nrows());
    solve_lower(l, inv.as_mut());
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
        assert!((1e-6..=1e-1).contains(&jitter), "jitter {jitter}");
        let back = &l * l.transpose();
        assert!((back[(0, 1)] - 1.0).abs() < 1e-12);
        assert!((back[(0, 0)] - 1.0 - jitter).abs() < 1e-12);
    }

    #[test]
    fn the_small_in_place_factor_is_jitchols() {
        let a = Mat::from_fn(3, 3, |i, j| if i == j { 2.0 } else { 0.5 });
        let (l, jitter) = jitchol(a.as_ref(), "test").unwrap();
        assert_eq!(jitter, 0.0);
        let mut flat: Vec<f64> = (0..9).map(|t| a[(t / 3, t % 3)]).collect();
        assert!(cholesky_small_in_place(&mut flat, 3));
        for i in 0..3 {
            for j in 0..=i {
                assert!((flat[i * 3 + j] - l[(i, j)]).abs() < 1e-14, "{i} {j}");
            }
        }
        let mut indefinite = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_small_in_place(&mut indefinite, 2));
    }

    #[test]
    fn jitchol_reports_an_indefinite_matrix() {
        let a = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 3.0 });
        let err = jitchol(a.as_ref(), "B").unwrap_err();
        assert!(matches!(
            err,
            CholeskyError::NotPositiveDefinite { what: "B", .. }
        ));
        let neg = Mat::from_fn(2, 2, |i, j| if i == j { -1.0 } else { 0.0 });
        let err = jitchol(neg.as_ref(), "B").unwrap_err();
        assert!(err.to_string().contains("diagonal entry 0"));
    }

    #[test]
    fn exp_nonpositive_is_accurate_to_a_few_ulp() {
        let mut worst = 0.0_f64;
        for i in 0..200_000 {
            let x = -700.0 * (i as f64 / 200_000.0).powi(3) + 1e-3 * ((i % 7) as f64 - 3.0);
            let (a, b) = (exp_nonpositive(x), x.exp());
            worst = worst.max((a - b).abs() / b);
        }
        assert!(worst < 4.0 * f64::EPSILON, "worst relative error {worst:e}");
        assert_eq!(exp_nonpositive(-701.0), 0.0);
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }

    #[test]
    fn the_vectorised_slice_path_agrees_with_the_scalar_one() {
        let mut xs: Vec<f64> = (0..1001).map(|i| -0.7 * i as f64).collect();
        let shift: Vec<f64> = (0..1001).map(|i| 0.25 * (i % 3) as f64).collect();
        let expect: Vec<f64> = xs
            .iter()
            .zip(&shift)
            .map(|(x, s)| exp_nonpositive(x + s))
            .collect();
        exp_shifted_in_place(&mut xs, &shift);
        // The vector paths use fused multiply-adds: equal to a few ulp, not bit for bit.
        for (a, b) in xs.iter().zip(&expect) {
            assert!((a - b).abs() <= 4.0 * f64::EPSILON * b.abs(), "{a} vs {b}");
        }
        let mut worst = 0.0_f64;
        let mut ys: Vec<f64> = (0..100_000)
            .map(|i| -700.0 * (i as f64 / 100_000.0).powi(3))
            .collect();
        let exact: Vec<f64> = ys.iter().map(|y| y.exp()).collect();
        let mut shifted = ys.clone();
        exp_shifted_in_place(&mut shifted, &vec![0.0; ys.len()]);
        exp_in_place(&mut ys);
        // Unshifted is the shift by zero, bit for bit.
        assert_eq!(ys, shifted);
        for (a, b) in ys.iter().zip(&exact) {
            worst = worst.max((a - b).abs() / b);
        }
        assert!(
            worst < 4.0 * f64::EPSILON,
            "vector path worst relative error {worst:e}"
        );
    }

    #[test]
    fn partial_sums_and_dot_products_add_up() {
        let xs: Vec<f64> = (0..1003).map(|i| (i as f64 * 0.37).sin()).collect();
        let plain: f64 = xs.iter().sum();
        assert!((sum(&xs) - plain).abs() < 1e-12);
        assert_eq!(sum(&[]), 0.0);
        assert_eq!(sum(&[2.5]), 2.5);
        let ys: Vec<f64> = (0..1003).map(|i| (i as f64 * 0.11).cos()).collect();
        let plain: f64 = xs.iter().zip(&ys).map(|(x, y)| x * y).sum();
        assert!((dot(&xs, &ys) - plain).abs() < 1e-12);
        assert_eq!(dot(&[3.0], &[0.5]), 1.5);
    }

    #[test]
    fn lower_inverse_inverts() {
        let l = Mat::from_fn(3, 3, |i, j| {
            if j <= i {
                1.0 + (i + 2 * j) as f64
            } else {
                0.0
            }
        });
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
