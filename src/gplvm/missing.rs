//! Missing cells of a stream's data, as GPy's `missing_data`: NaN marks a cell not observed,
//! and the bound of each output column is over the rows where it is observed (Titsias &
//! Lawrence 2010 with the sum of eq. 13 over columns taken per column's observed rows).
//!
//! Columns missing on the same rows share every matrix of their bound, so they are grouped:
//! complete columns form one group (the whole bound when nothing is missing), and a column's
//! ψ statistics are the complete ones less its missing rows' ψ0_n and ψ2_n. The rows' q(x) are
//! shared by all columns; a row with nothing observed keeps only its KL term, so its q(x) is
//! the prior.

use faer::{Mat, MatRef};
use std::collections::BTreeMap;

/// Columns missing on the same rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnGroup {
    /// The columns, increasing.
    pub cols: Vec<usize>,
    /// Rows where these columns are missing, increasing.
    pub missing_rows: Vec<usize>,
    /// Positions of `missing_rows` in [`Missing::rows`].
    pub missing_at: Vec<usize>,
}

/// The pattern of missing cells of an N×D matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Missing {
    n: usize,
    /// The column groups, the complete columns first when there are any.
    pub groups: Vec<ColumnGroup>,
    /// Rows with at least one missing cell, increasing.
    pub rows: Vec<usize>,
    /// Per entry of `rows`, its missing columns (increasing).
    pub row_cols: Vec<Vec<usize>>,
}

impl Missing {
    /// The pattern of the NaN cells of `y`.
    pub fn of(y: MatRef<'_, f64>) -> Self {
        let (n, d) = (y.nrows(), y.ncols());
        let mut by_rows: BTreeMap<Vec<usize>, Vec<usize>> = BTreeMap::new();
        let mut per_row: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for j in 0..d {
            let rows: Vec<usize> = (0..n).filter(|&i| y[(i, j)].is_nan()).collect();
            for &i in &rows {
                per_row.entry(i).or_default().push(j);
            }
            by_rows.entry(rows).or_default().push(j);
        }
        let (rows, row_cols): (Vec<usize>, Vec<Vec<usize>>) = per_row.into_iter().unzip();
        // The BTreeMap orders the empty set (complete columns) first.
        let groups = by_rows
            .into_iter()
            .map(|(missing_rows, cols)| ColumnGroup {
                missing_at: missing_rows
                    .iter()
                    .map(|r| rows.binary_search(r).expect("a missing row is listed"))
                    .collect(),
                cols,
                missing_rows,
            })
            .collect();
        Self {
            n,
            groups,
            rows,
            row_cols,
        }
    }

    /// Whether any cell is missing.
    pub fn any(&self) -> bool {
        !self.rows.is_empty()
    }

    /// The number of missing cells.
    pub fn cells(&self) -> usize {
        self.row_cols.iter().map(Vec::len).sum()
    }

    /// The number of observed cells.
    pub fn observed_cells(&self) -> usize {
        let d: usize = self.groups.iter().map(|g| g.cols.len()).sum();
        self.n * d - self.cells()
    }
}

/// `y` with its missing cells set to 0: they then drop out of every product with Y in the
/// bound (ψ1ᵀY, tr YᵀY), leaving the observed cells' terms.
pub fn zero_filled(y: MatRef<'_, f64>) -> Mat<f64> {
    Mat::from_fn(y.nrows(), y.ncols(), |i, j| {
        let v = y[(i, j)];
        if v.is_nan() { 0.0 } else { v }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_missing_on_the_same_rows_share_a_group() {
        let nan = f64::NAN;
        let y = faer::mat![
            [1.0, nan, 2.0, nan],
            [3.0, 4.0, 5.0, 6.0],
            [nan, 7.0, 8.0, 9.0],
        ];
        let m = Missing::of(y.as_ref());
        assert_eq!(m.rows, vec![0, 2]);
        assert_eq!(m.row_cols, vec![vec![1, 3], vec![0]]);
        assert_eq!(m.cells(), 3);
        assert_eq!(m.observed_cells(), 9);
        let groups: Vec<(Vec<usize>, Vec<usize>)> = m
            .groups
            .iter()
            .map(|g| (g.cols.clone(), g.missing_rows.clone()))
            .collect();
        assert_eq!(
            groups,
            vec![(vec![2], vec![]), (vec![1, 3], vec![0]), (vec![0], vec![2])]
        );
        assert_eq!(m.groups[2].missing_at, vec![1]);
        assert_eq!(zero_filled(y.as_ref())[(0, 1)], 0.0);
    }
}
