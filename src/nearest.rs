//! Exact nearest rows: the k rows of a table closest to a query, by the mean squared difference
//! over the columns both observe ([`mean_square_gap`]). The warm start of a new row's q(x*)
//! (GPy's `infer_newX` starts from the nearest training row) and the 5-NN baseline both ask
//! it for every test row; a scan of every training row made both quadratic in the rows.
//!
//! The complete rows sit in a vantage-point tree (Yianilos 1993): each node splits its rows at
//! the median Euclidean distance from one of them, and a query descends the side it falls on,
//! visiting the other only when the ball of its k-th best distance crosses the split. The tree
//! works in any number of columns and its cost follows the data's intrinsic dimension — low
//! for the streams here, which lie near a GP-LVM's 2-D latent manifold — where a k-d tree's
//! follows the columns'. Rows with a missing value (NaN) break the triangle inequality the
//! pruning rests on; they, and queries with one, are scanned, so the answer is the scan's
//! exactly (ties to the lower row index) whatever is missing.

use rayon::prelude::*;

/// The mean of (a − b)² over the entries both have (not NaN), ∞ when they share none.
pub fn mean_square_gap(a: &[f64], b: &[f64]) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for (x, y) in a.iter().zip(b) {
        let d = x - y;
        if !d.is_nan() {
            sum += d * d;
            count += 1;
        }
    }
    if count == 0 {
        f64::INFINITY
    } else {
        sum / count as f64
    }
}

const NONE: u32 = u32::MAX;

/// One vantage point: its row, the median distance of its subtree's other rows from it, and
/// the subtrees within (distance < radius) and beyond it.
#[derive(Clone, Copy)]
struct Node {
    row: u32,
    radius: f64,
    inside: u32,
    outside: u32,
}

/// An index of the rows of an N×D table (row-major) for k-nearest queries.
pub struct NearestRows {
    /// The rows with a missing value, in the order of `incomplete` (the complete rows live in
    /// `node_values`).
    incomplete_values: Vec<f64>,
    d: usize,
    nodes: Vec<Node>,
    /// Each node's row values, in node order (the tree's depth-first order): a query walks
    /// down contiguous memory instead of jumping about the table, which at 700 000 rows of a
    /// stream no longer fits in cache (the lookup cost 20 times more a query than at 70 000).
    node_values: Vec<f64>,
    root: u32,
    /// Rows with a missing value, scanned by every query.
    incomplete: Vec<usize>,
}

/// A candidate: its mean squared gap and row, ordered by gap then row (the scan's tie rule).
type Hit = (f64, usize);

fn before(a: &Hit, b: &Hit) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

/// The k best hits so far, best first (k is small: an insertion keeps them sorted).
struct Best {
    hits: Vec<Hit>,
    k: usize,
}

impl Best {
    fn offer(&mut self, hit: Hit) {
        if self.hits.len() == self.k && !before(&hit, &self.hits[self.k - 1]) {
            return;
        }
        let at = self.hits.partition_point(|h| before(h, &hit));
        self.hits.insert(at, hit);
        self.hits.truncate(self.k);
    }

    /// The k-th best gap, ∞ until there are k.
    fn worst(&self) -> f64 {
        if self.hits.len() < self.k {
            f64::INFINITY
        } else {
            self.hits[self.k - 1].0
        }
    }
}

impl NearestRows {
    /// Indexes the `values.len() / d` rows of the row-major table `values`.
    pub fn new(values: Vec<f64>, d: usize) -> NearestRows {
        let n = values.len().checked_div(d).unwrap_or(0);
        let (mut complete, mut incomplete) = (Vec::with_capacity(n), Vec::new());
        for r in 0..n {
            if values[r * d..(r + 1) * d].iter().any(|v| v.is_nan()) {
                incomplete.push(r);
            } else {
                complete.push(r);
            }
        }
        let incomplete_values = (incomplete.iter())
            .flat_map(|&r| values[r * d..(r + 1) * d].iter().copied())
            .collect();
        let mut index = NearestRows {
            incomplete_values,
            d,
            nodes: Vec::with_capacity(complete.len()),
            node_values: Vec::with_capacity(complete.len() * d),
            root: NONE,
            incomplete,
        };
        index.root = index.build(&values, &mut complete);
        index
    }

    /// The rows of an N×D matrix, indexed.
    pub fn of_matrix(m: faer::MatRef<'_, f64>) -> NearestRows {
        let d = m.ncols();
        let mut values = Vec::with_capacity(m.nrows() * d);
        for i in 0..m.nrows() {
            values.extend((0..d).map(|j| m[(i, j)]));
        }
        NearestRows::new(values, d)
    }

    /// Every row with its values: the tree's (complete) rows, then the incomplete ones.
    fn all_rows(&self) -> impl Iterator<Item = (usize, &[f64])> {
        let d = self.d.max(1);
        let complete = self.nodes.iter().map(|n| n.row as usize);
        let incomplete = self.incomplete.iter().copied();
        complete
            .zip(self.node_values.chunks_exact(d))
            .chain(incomplete.zip(self.incomplete_values.chunks_exact(d)))
    }

    /// Σ (a − b)² of two complete rows.
    fn sum_sq(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
    }

    /// Builds the subtree of `rows` (complete rows of the row-major `table`), returning its
    /// node; the first row is the vantage point (the rows come in table order, and each split
    /// reorders them by distance, so vantage points spread over the data).
    fn build(&mut self, table: &[f64], rows: &mut [usize]) -> u32 {
        let Some((&mut vp, rest)) = rows.split_first_mut() else {
            return NONE;
        };
        let d = self.d;
        let row = |r: usize| &table[r * d..(r + 1) * d];
        let mut by: Vec<(f64, usize)> = rest
            .iter()
            .map(|&r| (Self::sum_sq(row(vp), row(r)).sqrt(), r))
            .collect();
        let mid = by.len() / 2;
        let radius = if by.is_empty() {
            0.0
        } else {
            by.select_nth_unstable_by(mid, |a, b| a.0.total_cmp(&b.0));
            by[mid].0
        };
        for (slot, &(_, r)) in rest.iter_mut().zip(&by) {
            *slot = r;
        }
        let at = self.nodes.len();
        self.node_values.extend_from_slice(row(vp));
        self.nodes.push(Node {
            row: vp as u32,
            radius,
            inside: NONE,
            outside: NONE,
        });
        let (inside, outside) = rest.split_at_mut(mid);
        let inside = self.build(table, inside);
        let outside = self.build(table, outside);
        self.nodes[at].inside = inside;
        self.nodes[at].outside = outside;
        at as u32
    }

    /// The `k` rows nearest `query` by [`mean_square_gap`], nearest first (ties to the lower
    /// row), with their gaps; fewer when the table has fewer rows.
    pub fn nearest(&self, query: &[f64], k: usize) -> Vec<(f64, usize)> {
        assert_eq!(query.len(), self.d, "a query of the table's width");
        let mut best = Best {
            hits: Vec::with_capacity(k + 1),
            k,
        };
        if k == 0 {
            return best.hits;
        }
        if query.iter().any(|v| v.is_nan()) {
            self.all_rows()
                .for_each(|(r, v)| best.offer((mean_square_gap(query, v), r)));
            return best.hits;
        }
        let incomplete = self.incomplete_values.chunks_exact(self.d.max(1));
        for (&r, v) in self.incomplete.iter().zip(incomplete) {
            best.offer((mean_square_gap(query, v), r));
        }
        self.search(self.root, query, &mut best);
        best.hits
    }

    /// [`Self::nearest`] for every row of the row-major `queries`, in parallel.
    pub fn nearest_all(&self, queries: &[f64], k: usize) -> Vec<Vec<(f64, usize)>> {
        queries
            .par_chunks(self.d.max(1))
            .map(|q| self.nearest(q, k))
            .collect()
    }

    fn search(&self, node: u32, query: &[f64], best: &mut Best) {
        if node == NONE {
            return;
        }
        let Node {
            row,
            radius,
            inside,
            outside,
        } = self.nodes[node as usize];
        let at = node as usize * self.d;
        let sum = Self::sum_sq(query, &self.node_values[at..at + self.d]);
        best.offer((sum / self.d as f64, row as usize));
        let dist = sum.sqrt();
        // The k-th best as a Euclidean distance, widened by a rounding margin so that a row at
        // exactly that distance (a tie the scan would break by index) is never pruned.
        let d = self.d as f64;
        let tau = |best: &Best| (best.worst() * d).sqrt() * (1.0 + 1e-12) + 1e-300;
        if dist < radius {
            self.search(inside, query, best);
            if dist + tau(best) >= radius {
                self.search(outside, query, best);
            }
        } else {
            self.search(outside, query, best);
            if dist - tau(best) <= radius {
                self.search(inside, query, best);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn scan(values: &[f64], d: usize, q: &[f64], k: usize) -> Vec<(f64, usize)> {
        let mut all: Vec<(f64, usize)> = values
            .chunks(d)
            .enumerate()
            .map(|(r, row)| (mean_square_gap(q, row), r))
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.truncate(k);
        all
    }

    /// The tree answers as the scan does — the same rows in the same order, ties included —
    /// on clustered rows, duplicated rows, rows and queries with missing values, and k past N.
    #[test]
    fn the_tree_answers_as_the_scan() {
        let mut rng = StdRng::seed_from_u64(7);
        for (n, d) in [(1, 3), (2, 1), (40, 1), (500, 2), (700, 9)] {
            let mut values: Vec<f64> = (0..n * d)
                .map(|t| {
                    let cluster = ((t / d) % 4) as f64;
                    3.0 * cluster + rng.random::<f64>()
                })
                .collect();
            // Exact duplicates (ties) and a few missing cells.
            if n > 10 {
                let (a, b) = values.split_at_mut(5 * d);
                b[..d].copy_from_slice(&a[..d]);
                values[7 * d] = f64::NAN;
                values[(n - 1) * d + d - 1] = f64::NAN;
            }
            let index = NearestRows::new(values.clone(), d);
            for t in 0..60 {
                let mut q: Vec<f64> = (0..d).map(|_| 12.0 * rng.random::<f64>() - 1.0).collect();
                if t % 3 == 0 && n > 10 {
                    q.copy_from_slice(&values[..d]);
                }
                if t % 7 == 0 && d > 1 {
                    q[0] = f64::NAN;
                }
                for k in [1, 5, n + 2] {
                    let got = index.nearest(&q, k);
                    let want = scan(&values, d, &q, k);
                    assert_eq!(
                        got.iter().map(|h| h.1).collect::<Vec<_>>(),
                        want.iter().map(|h| h.1).collect::<Vec<_>>(),
                        "n {n} d {d} query {t} k {k}"
                    );
                    for (g, w) in got.iter().zip(&want) {
                        assert!(
                            g.0 == w.0 || (g.0 - w.0).abs() <= 1e-12 * w.0,
                            "{g:?} {w:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn gaps_are_means_over_the_shared_columns() {
        assert_eq!(mean_square_gap(&[1.0, 2.0], &[3.0, 2.0]), 2.0);
        assert_eq!(mean_square_gap(&[1.0, f64::NAN], &[3.0, 2.0]), 4.0);
        assert_eq!(mean_square_gap(&[f64::NAN], &[3.0]), f64::INFINITY);
    }
}
