//! The ψ statistics of the ARD RBF kernel under q(X) = Π N(μ_n, diag S_n), and their reverse-mode
//! derivatives (Titsias & Lawrence 2010, eqs. 14–15; GPy's `rbf_psi_comp`).
//!
//! ψ0 = N σ_f²,
//! `ψ1[n,m]` = σ_f² Π_q (1 + S_nq/ℓ_q²)^-½ exp(−½ (μ_nq − z_mq)² / (S_nq + ℓ_q²)),
//! ψ2 = Σ_n ψ2_n, ψ2_n[m,m'] = σ_f⁴ Π_q (1 + 2S_nq/ℓ_q²)^-½
//!        exp(−(z_mq − z_m'q)²/(4ℓ_q²) − (μ_nq − z̄_q)²/(2S_nq + ℓ_q²)),  z̄ = (z_m + z_m')/2.
//!
//! Both ψ1 and ψ2_n have the same shape: `log ψ[n,p]` = a_n + b_p − κ Σ_q w_nq (μ_nq − c_pq)² with
//! w = 1/(αS + ℓ²), a_n = −½ Σ_q log(1 + αS_nq/ℓ_q²), centres c_p (the inducing points for ψ1,
//! the midpoints of pairs of inducing points for ψ2). Expanding the square turns the exponent and
//! every derivative into a handful of matrix products over (rows × centres), which is where the
//! time goes; `Expansion` implements that once for both statistics.
//!
//! Rows are processed in chunks in parallel, and ψ2 is accumulated over them without ever storing
//! an N×M×M array: per chunk only a (rows × M(M+1)/2) block exists, kept between the forward and
//! backward pass when the whole set fits `CACHE_ENTRIES` and recomputed otherwise.

use crate::linalg::{exp_shifted_in_place, gemm, sum};
use faer::{Accum, Mat, MatRef};
use rayon::prelude::*;
use std::sync::Mutex;

/// Rows per parallel work item.
const CHUNK: usize = 128;
/// Largest number of ψ2_n entries kept between the forward and backward pass (64 MiB).
const CACHE_ENTRIES: usize = 1 << 23;

/// Chunk blocks (rows × columns of ψ1 or ψ2_n) whose evaluation is over, kept for the next
/// evaluation's forward pass: a new block was zeroed before the product overwrote it, a pass
/// over 15 MB per evaluation of a 14 000-row stream that was an eighth of the fit. At most
/// [`CACHE_ENTRIES`] entries are kept.
static SPARE_BLOCKS: Mutex<Vec<Mat<f64>>> = Mutex::new(Vec::new());

/// An n×p block whose entries the caller overwrites: a spare one when there is one.
fn block(n: usize, p: usize) -> Mat<f64> {
    let spare = SPARE_BLOCKS.lock().ok().and_then(|mut s| {
        let i = s.iter().position(|b| b.nrows() == n && b.ncols() == p)?;
        Some(s.swap_remove(i))
    });
    spare.unwrap_or_else(|| Mat::zeros(n, p))
}

/// Hands a block back for [`block`] to reuse.
fn spare(b: Mat<f64>) {
    if let Ok(mut s) = SPARE_BLOCKS.lock() {
        let held: usize = s.iter().map(|b| b.nrows() * b.ncols()).sum();
        if held + b.nrows() * b.ncols() <= CACHE_ENTRIES {
            s.push(b);
        }
    }
}

/// The inputs the ψ statistics depend on.
#[derive(Clone, Copy)]
pub struct PsiInputs<'a> {
    /// Variational means μ (N×Q).
    pub mean: MatRef<'a, f64>,
    /// Variational variances S (N×Q).
    pub var: MatRef<'a, f64>,
    /// Inducing inputs Z (M×Q).
    pub z: MatRef<'a, f64>,
    /// Kernel variance σ_f².
    pub kernel_variance: f64,
    /// ARD lengthscales ℓ (Q).
    pub lengthscales: &'a [f64],
}

/// ψ0, ψ1 and ψ2 for a set of variational inputs.
pub struct PsiStats {
    pub psi0: f64,
    /// N×M.
    pub psi1: Mat<f64>,
    /// M×M, summed over rows.
    pub psi2: Mat<f64>,
    /// Per-chunk row terms and ψ2_n blocks (rows × pairs), when they fit the cache budget.
    cache: Option<Vec<ChunkCache>>,
}

/// What the forward pass of one chunk leaves for the backward pass.
struct ChunkCache {
    rows1: RowTerms,
    rows2: RowTerms,
    psi2n: Mat<f64>,
}

/// Derivatives of a scalar objective with respect to the ψ inputs.
pub struct PsiGrad {
    pub mean: Mat<f64>,
    pub var: Mat<f64>,
    pub z: Mat<f64>,
    pub kernel_variance: f64,
    pub lengthscales: Vec<f64>,
}

/// One of the two statistics in expanded form: centres c_p, offsets b_p, and the constants α, κ.
struct Expansion {
    alpha: f64,
    kappa: f64,
    /// Centres c (P×Q).
    c: Mat<f64>,
    /// [2κ c, −κ c², b] (P×(2Q+1)): right-hand side of the exponent product.
    rhs_fwd: Mat<f64>,
    /// [c, c², 1] (P×(2Q+1)): right-hand side of the backward product (the last column gives
    /// the row sums of G).
    rhs_bwd: Mat<f64>,
}

/// Per-row quantities of one chunk for one statistic.
struct RowTerms {
    /// w = 1/(αS + ℓ²) (n×Q).
    w: Mat<f64>,
    /// [w∘μ, w, 1] (n×(2Q+1)); the last column gives the column sums of G.
    lhs: Mat<f64>,
    /// a_n − κ Σ_q w μ² (n).
    off: Vec<f64>,
}

/// Reverse-mode result of one chunk for one statistic.
struct ChunkGrad {
    mean: Mat<f64>,
    var: Mat<f64>,
    /// ∂/∂c (P×Q).
    c: Mat<f64>,
    lengthscales: Vec<f64>,
    /// Σ_n G[n,p] (P).
    colsum: Vec<f64>,
}

impl Expansion {
    fn new(alpha: f64, kappa: f64, c: Mat<f64>, b: Vec<f64>) -> Self {
        let (p, q) = (c.nrows(), c.ncols());
        let rhs_fwd = Mat::from_fn(p, 2 * q + 1, |i, j| {
            if j < q {
                2.0 * kappa * c[(i, j)]
            } else if j < 2 * q {
                -kappa * c[(i, j - q)] * c[(i, j - q)]
            } else {
                b[i]
            }
        });
        let rhs_bwd = Mat::from_fn(p, 2 * q + 1, |i, j| {
            if j < q {
                c[(i, j)]
            } else if j < 2 * q {
                c[(i, j - q)] * c[(i, j - q)]
            } else {
                1.0
            }
        });
        Self {
            alpha,
            kappa,
            c,
            rhs_fwd,
            rhs_bwd,
        }
    }

    fn rows(&self, mean: MatRef<'_, f64>, var: MatRef<'_, f64>, ell: &[f64]) -> RowTerms {
        let (n, q) = (mean.nrows(), mean.ncols());
        let mut w = Mat::<f64>::zeros(n, q);
        let mut lhs = Mat::<f64>::zeros(n, 2 * q + 1);
        lhs.col_mut(2 * q).fill(1.0);
        let mut off = vec![0.0; n];
        // Π_q (1 + αS/ℓ²) per row, so that a_n = −½ log of it costs one log per row; the
        // product is folded into the log every 16 factors to stay far from overflow.
        let mut prod = vec![1.0; n];
        for k in 0..q {
            let l2 = ell[k] * ell[k];
            for i in 0..n {
                let s = var[(i, k)];
                let mu = mean[(i, k)];
                let wik = 1.0 / (self.alpha * s + l2);
                w[(i, k)] = wik;
                lhs[(i, k)] = wik * mu;
                lhs[(i, q + k)] = wik;
                prod[i] *= 1.0 + self.alpha * s / l2;
                off[i] -= self.kappa * wik * mu * mu;
            }
            if k % 16 == 15 || k + 1 == q {
                for (o, p) in off.iter_mut().zip(prod.iter_mut()) {
                    *o -= 0.5 * p.ln();
                    *p = 1.0;
                }
            }
        }
        RowTerms { w, lhs, off }
    }

    /// The exponent of ψ[n,p] without the row offsets a_n − κΣ_q wμ² (n×P).
    fn exponent(&self, rows: &RowTerms) -> Mat<f64> {
        let mut out = block(rows.lhs.nrows(), self.c.nrows());
        gemm(
            out.as_mut(),
            Accum::Replace,
            rows.lhs.as_ref(),
            self.rhs_fwd.transpose(),
            1.0,
        );
        out
    }

    /// log ψ[n,p] for the chunk's rows (n×P).
    fn log_eval(&self, rows: &RowTerms) -> Mat<f64> {
        let mut out = self.exponent(rows);
        for p in 0..out.ncols() {
            for (v, &a) in out.col_mut(p).iter_mut().zip(&rows.off) {
                *v += a;
            }
        }
        out
    }

    /// ψ[n,p] for the chunk's rows (n×P), and its column sums Σ_n ψ[n,p].
    fn eval(&self, rows: &RowTerms) -> (Mat<f64>, Vec<f64>) {
        let mut out = self.exponent(rows);
        let sums = (0..out.ncols())
            .map(|p| {
                let col = out
                    .col_mut(p)
                    .try_as_col_major_mut()
                    .expect("owned columns are contiguous");
                let xs = col.as_slice_mut();
                exp_shifted_in_place(xs, &rows.off);
                sum(xs)
            })
            .collect();
        (out, sums)
    }

    /// Reverse mode of Σ_{n,p} G[n,p] log ψ[n,p] through μ, S, the centres and ℓ, where
    /// G = H ∘ ψ with H[n,p] = `h` (n×P) times `col_weight[p]` when given: ∂objective/∂ψ.
    fn backward(
        &self,
        rows: &RowTerms,
        h: MatRef<'_, f64>,
        col_weight: Option<&[f64]>,
        mean: MatRef<'_, f64>,
        ell: &[f64],
    ) -> ChunkGrad {
        let (n, q) = (mean.nrows(), mean.ncols());
        let p = self.c.nrows();
        // R = G [c, c², 1] (n×(2Q+1)); T = Gᵀ [wμ, w, 1] (P×(2Q+1)). A column weight is applied
        // to the small right-hand side of R and to the rows of T, never to the n×P block.
        let mut r = Mat::<f64>::zeros(n, 2 * q + 1);
        let mut t = Mat::<f64>::zeros(p, 2 * q + 1);
        gemm(
            t.as_mut(),
            Accum::Replace,
            h.transpose(),
            rows.lhs.as_ref(),
            1.0,
        );
        match col_weight {
            Some(wp) => {
                let rhs = Mat::from_fn(p, 2 * q + 1, |j, k| wp[j] * self.rhs_bwd[(j, k)]);
                gemm(r.as_mut(), Accum::Replace, h, rhs.as_ref(), 1.0);
                for k in 0..t.ncols() {
                    t.col_mut(k).iter_mut().zip(wp).for_each(|(v, w)| *v *= w);
                }
            }
            None => gemm(r.as_mut(), Accum::Replace, h, self.rhs_bwd.as_ref(), 1.0),
        }
        let rowsum: Vec<f64> = r.col(2 * q).iter().copied().collect();
        let colsum: Vec<f64> = t.col(2 * q).iter().copied().collect();

        let (alpha, kappa) = (self.alpha, self.kappa);
        let mut dmean = Mat::<f64>::zeros(n, q);
        let mut dvar = Mat::<f64>::zeros(n, q);
        let mut dell = vec![0.0; q];
        for k in 0..q {
            let l = ell[k];
            let mut acc = 0.0;
            for i in 0..n {
                let (w, mu, gs) = (rows.w[(i, k)], mean[(i, k)], rowsum[i]);
                let (r1, r2) = (r[(i, k)], r[(i, q + k)]);
                // Σ_p G e and Σ_p G e², e = μ − c_p.
                let e1 = mu * gs - r1;
                let e2 = mu * mu * gs - 2.0 * mu * r1 + r2;
                dmean[(i, k)] = -2.0 * kappa * w * e1;
                dvar[(i, k)] = -0.5 * alpha * w * gs + kappa * alpha * w * w * e2;
                acc += gs * (1.0 / l - l * w) + 2.0 * kappa * l * w * w * e2;
            }
            dell[k] = acc;
        }
        let dc = Mat::from_fn(p, q, |j, k| {
            2.0 * kappa * (t[(j, k)] - self.c[(j, k)] * t[(j, q + k)])
        });
        ChunkGrad {
            mean: dmean,
            var: dvar,
            c: dc,
            lengthscales: dell,
            colsum,
        }
    }
}

/// The pairs (m ≤ m') of inducing points that index the packed ψ2 columns.
fn pairs(m: usize) -> Vec<(usize, usize)> {
    (0..m).flat_map(|i| (i..m).map(move |j| (i, j))).collect()
}

fn psi1_expansion(inp: &PsiInputs<'_>) -> Expansion {
    let m = inp.z.nrows();
    Expansion::new(
        1.0,
        0.5,
        inp.z.to_owned(),
        vec![inp.kernel_variance.ln(); m],
    )
}

fn psi2_expansion(inp: &PsiInputs<'_>, pairs: &[(usize, usize)]) -> Expansion {
    let q = inp.z.ncols();
    let zbar = Mat::from_fn(pairs.len(), q, |p, k| {
        let (i, j) = pairs[p];
        0.5 * (inp.z[(i, k)] + inp.z[(j, k)])
    });
    let logv2 = 2.0 * inp.kernel_variance.ln();
    let b = pairs
        .iter()
        .map(|&(i, j)| {
            logv2
                - (0..q)
                    .map(|k| {
                        let d = inp.z[(i, k)] - inp.z[(j, k)];
                        d * d / (4.0 * inp.lengthscales[k] * inp.lengthscales[k])
                    })
                    .sum::<f64>()
        })
        .collect();
    Expansion::new(2.0, 1.0, zbar, b)
}

fn chunk_ranges(n: usize) -> Vec<(usize, usize)> {
    (0..n.div_ceil(CHUNK))
        .map(|c| (c * CHUNK, CHUNK.min(n - c * CHUNK)))
        .collect()
}

/// log ψ1 (N×M), for soft assignments that must not underflow far from every inducing point.
pub fn log_psi1(inp: &PsiInputs<'_>) -> Mat<f64> {
    let e1 = psi1_expansion(inp);
    e1.log_eval(&e1.rows(inp.mean, inp.var, inp.lengthscales))
}

/// Computes ψ0, ψ1 and ψ2.
pub fn psi_stats(inp: &PsiInputs<'_>) -> PsiStats {
    let (n, m) = (inp.mean.nrows(), inp.z.nrows());
    let pairs = pairs(m);
    let e1 = psi1_expansion(inp);
    let e2 = psi2_expansion(inp, &pairs);
    let keep = n * pairs.len() <= CACHE_ENTRIES;
    let parts: Vec<(Mat<f64>, Vec<f64>, Option<ChunkCache>)> = chunk_ranges(n)
        .into_par_iter()
        .map(|(start, len)| {
            let mean = inp.mean.subrows(start, len);
            let var = inp.var.subrows(start, len);
            let rows1 = e1.rows(mean, var, inp.lengthscales);
            let (psi1, _) = e1.eval(&rows1);
            let rows2 = e2.rows(mean, var, inp.lengthscales);
            let (psi2n, sums) = e2.eval(&rows2);
            let cached = if keep {
                Some(ChunkCache {
                    rows1,
                    rows2,
                    psi2n,
                })
            } else {
                spare(psi2n);
                None
            };
            (psi1, sums, cached)
        })
        .collect();

    let mut psi1 = Mat::<f64>::zeros(n, m);
    let mut packed = vec![0.0; pairs.len()];
    let mut cache = keep.then(Vec::new);
    for ((start, len), (p1, sums, block)) in chunk_ranges(n).into_iter().zip(parts) {
        psi1.subrows_mut(start, len).copy_from(&p1);
        spare(p1);
        for (a, s) in packed.iter_mut().zip(sums) {
            *a += s;
        }
        if let (Some(c), Some(b)) = (cache.as_mut(), block) {
            c.push(b);
        }
    }
    let mut psi2 = Mat::<f64>::zeros(m, m);
    for (&(i, j), &v) in pairs.iter().zip(&packed) {
        psi2[(i, j)] = v;
        psi2[(j, i)] = v;
    }
    PsiStats {
        psi0: n as f64 * inp.kernel_variance,
        psi1,
        psi2,
        cache,
    }
}

/// ψ2_n of the given rows, one packed row each (len × M(M+1)/2, pairs m ≤ m' in row-major
/// order): what a row with missing cells takes out of ψ2 for the columns it lacks.
pub fn psi2_rows(inp: &PsiInputs<'_>, rows: &[usize]) -> Mat<f64> {
    let pairs = pairs(inp.z.nrows());
    let e2 = psi2_expansion(inp, &pairs);
    let q = inp.mean.ncols();
    let mut out = Mat::<f64>::zeros(rows.len(), pairs.len());
    let parts: Vec<Mat<f64>> = chunk_ranges(rows.len())
        .into_par_iter()
        .map(|(start, len)| {
            let at = &rows[start..start + len];
            let mean = Mat::from_fn(len, q, |i, k| inp.mean[(at[i], k)]);
            let var = Mat::from_fn(len, q, |i, k| inp.var[(at[i], k)]);
            e2.eval(&e2.rows(mean.as_ref(), var.as_ref(), inp.lengthscales))
                .0
        })
        .collect();
    for ((start, len), block) in chunk_ranges(rows.len()).into_iter().zip(parts) {
        out.subrows_mut(start, len).copy_from(&block);
        spare(block);
    }
    out
}

/// The sum of the packed ψ2_n rows `at` of `packed` (from [`psi2_rows`]) as a symmetric M×M.
pub fn unpack_sum(packed: MatRef<'_, f64>, at: &[usize], m: usize) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(m, m);
    for (p, (i, j)) in pairs(m).into_iter().enumerate() {
        let v: f64 = at.iter().map(|&r| packed[(r, p)]).sum();
        out[(i, j)] = v;
        out[(j, i)] = v;
    }
    out
}

/// ∂/∂ψ2 (M×M, symmetric) as weights on the packed pairs: an off-diagonal entry stands for
/// both (m,m') and (m',m).
pub fn pack_weights(dpsi2: MatRef<'_, f64>) -> Vec<f64> {
    pairs(dpsi2.nrows())
        .into_iter()
        .map(|(i, j)| {
            if i == j {
                dpsi2[(i, i)]
            } else {
                dpsi2[(i, j)] + dpsi2[(j, i)]
            }
        })
        .collect()
}

/// Rows whose ∂/∂ψ2_n differs from the shared ∂/∂ψ2: rows with missing cells, whose ψ2_n is
/// in the bound of their observed columns only.
pub struct RowWeights {
    /// Increasing row indices.
    pub rows: Vec<usize>,
    /// Per row, what is added to the shared weights ([`pack_weights`] layout).
    pub extra: Vec<Vec<f64>>,
}

/// Gradient of an objective through the ψ statistics, given ∂/∂ψ0 summed over the rows,
/// ∂/∂ψ1 (N×M), ∂/∂ψ2 (M×M, symmetric, shared by every row) and the rows where ∂/∂ψ2_n
/// differs. Consumes the cached ψ2_n blocks of `stats`.
pub fn psi_backward(
    inp: &PsiInputs<'_>,
    stats: &mut PsiStats,
    dpsi0_total: f64,
    dpsi1: MatRef<'_, f64>,
    dpsi2: MatRef<'_, f64>,
    per_row: Option<&RowWeights>,
) -> PsiGrad {
    let (n, q, m) = (inp.mean.nrows(), inp.mean.ncols(), inp.z.nrows());
    let pairs = pairs(m);
    let e1 = psi1_expansion(inp);
    let e2 = psi2_expansion(inp, &pairs);
    let w2 = pack_weights(dpsi2);
    let ranges = chunk_ranges(n);
    let blocks: Vec<Option<ChunkCache>> = match stats.cache.take() {
        Some(b) => b.into_iter().map(Some).collect(),
        None => ranges.iter().map(|_| None).collect(),
    };
    let stats = &*stats;
    let parts: Vec<(ChunkGrad, ChunkGrad)> = ranges
        .par_iter()
        .zip(blocks)
        .map(|(&(start, len), block)| {
            let mean = inp.mean.subrows(start, len);
            let var = inp.var.subrows(start, len);
            let (rows1, rows2, psi2n) = match block {
                Some(c) => (c.rows1, c.rows2, Some(c.psi2n)),
                None => (
                    e1.rows(mean, var, inp.lengthscales),
                    e2.rows(mean, var, inp.lengthscales),
                    None,
                ),
            };
            let p1 = stats.psi1.subrows(start, len);
            let g1 = Mat::from_fn(len, m, |i, j| dpsi1[(start + i, j)] * p1[(i, j)]);
            let grad1 = e1.backward(&rows1, g1.as_ref(), None, mean, inp.lengthscales);
            let mut psi2n = psi2n.unwrap_or_else(|| e2.eval(&rows2).0);
            let own: Vec<(usize, &[f64])> = per_row.map_or_else(Vec::new, |w| {
                let lo = w.rows.partition_point(|&r| r < start);
                let hi = w.rows.partition_point(|&r| r < start + len);
                (lo..hi)
                    .map(|t| (w.rows[t] - start, &w.extra[t][..]))
                    .collect()
            });
            let grad2 = if own.is_empty() {
                e2.backward(&rows2, psi2n.as_ref(), Some(&w2), mean, inp.lengthscales)
            } else {
                // Rows of their own: the weights go into the block, row by row.
                let mut extra_of: Vec<Option<&[f64]>> = vec![None; len];
                own.into_iter().for_each(|(i, e)| extra_of[i] = Some(e));
                for (p, &w) in w2.iter().enumerate() {
                    for (i, e) in extra_of.iter().enumerate() {
                        psi2n[(i, p)] *= w + e.map_or(0.0, |e| e[p]);
                    }
                }
                e2.backward(&rows2, psi2n.as_ref(), None, mean, inp.lengthscales)
            };
            spare(psi2n);
            (grad1, grad2)
        })
        .collect();

    let mut out = PsiGrad {
        mean: Mat::zeros(n, q),
        var: Mat::zeros(n, q),
        z: Mat::zeros(m, q),
        kernel_variance: dpsi0_total,
        lengthscales: vec![0.0; q],
    };
    let v = inp.kernel_variance;
    let mut dc2 = Mat::<f64>::zeros(pairs.len(), q);
    let mut colsum2 = vec![0.0; pairs.len()];
    for (&(start, len), (g1, g2)) in ranges.iter().zip(parts) {
        let mut dm = out.mean.subrows_mut(start, len);
        dm.copy_from(&g1.mean);
        dm += &g2.mean;
        let mut ds = out.var.subrows_mut(start, len);
        ds.copy_from(&g1.var);
        ds += &g2.var;
        out.z += &g1.c;
        for k in 0..q {
            out.lengthscales[k] += g1.lengthscales[k] + g2.lengthscales[k];
        }
        // log ψ1 has log σ_f², log ψ2 has 2 log σ_f².
        out.kernel_variance += g1.colsum.iter().sum::<f64>() / v;
        out.kernel_variance += 2.0 * g2.colsum.iter().sum::<f64>() / v;
        dc2 += &g2.c;
        colsum2
            .iter_mut()
            .zip(&g2.colsum)
            .for_each(|(a, b)| *a += b);
    }
    // Pair gradients, summed over all chunks, go back to the inducing points once.
    for (p, &(i, j)) in pairs.iter().enumerate() {
        let cs = colsum2[p];
        for k in 0..q {
            // The midpoint z̄ = (z_i + z_j)/2 shares its gradient between both ends.
            let half = 0.5 * dc2[(p, k)];
            out.z[(i, k)] += half;
            out.z[(j, k)] += half;
            if i != j {
                let l2 = inp.lengthscales[k] * inp.lengthscales[k];
                let d = inp.z[(i, k)] - inp.z[(j, k)];
                // −Σ_q Δ²/(4ℓ²) in log ψ2.
                out.z[(i, k)] -= cs * d / (2.0 * l2);
                out.z[(j, k)] += cs * d / (2.0 * l2);
                out.lengthscales[k] += cs * d * d / (2.0 * l2 * inp.lengthscales[k]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> (Mat<f64>, Mat<f64>, Mat<f64>, Vec<f64>) {
        let (n, q, m) = (7, 3, 4);
        let mean = Mat::from_fn(n, q, |i, k| ((i * 3 + k) as f64 * 0.37).sin());
        let var = Mat::from_fn(n, q, |i, k| 0.1 + 0.05 * ((i + 2 * k) % 5) as f64);
        let z = Mat::from_fn(m, q, |j, k| ((j * 5 + k) as f64 * 0.71).cos());
        (mean, var, z, vec![0.8, 1.3, 2.1])
    }

    /// ψ1 and ψ2 from their definitions, one entry at a time.
    #[test]
    fn expanded_products_equal_the_definitions() {
        let (mean, var, z, ell) = inputs();
        let v = 1.7;
        let inp = PsiInputs {
            mean: mean.as_ref(),
            var: var.as_ref(),
            z: z.as_ref(),
            kernel_variance: v,
            lengthscales: &ell,
        };
        let st = psi_stats(&inp);
        let (n, q, m) = (mean.nrows(), mean.ncols(), z.nrows());
        let mut psi2 = Mat::<f64>::zeros(m, m);
        for i in 0..n {
            for a in 0..m {
                let mut e1 = v.ln();
                for k in 0..q {
                    let (s, l2) = (var[(i, k)], ell[k] * ell[k]);
                    let d = mean[(i, k)] - z[(a, k)];
                    e1 += -0.5 * (1.0 + s / l2).ln() - 0.5 * d * d / (s + l2);
                }
                assert!((st.psi1[(i, a)] - e1.exp()).abs() < 1e-14);
                for b in 0..m {
                    let mut e2 = 2.0 * v.ln();
                    for k in 0..q {
                        let (s, l2) = (var[(i, k)], ell[k] * ell[k]);
                        let dz = z[(a, k)] - z[(b, k)];
                        let dm = mean[(i, k)] - 0.5 * (z[(a, k)] + z[(b, k)]);
                        e2 += -0.5 * (1.0 + 2.0 * s / l2).ln()
                            - dz * dz / (4.0 * l2)
                            - dm * dm / (2.0 * s + l2);
                    }
                    psi2[(a, b)] += e2.exp();
                }
            }
        }
        for a in 0..m {
            for b in 0..m {
                assert!((st.psi2[(a, b)] - psi2[(a, b)]).abs() < 1e-13);
            }
        }
        assert!((st.psi0 - n as f64 * v).abs() < 1e-14);
    }
}
