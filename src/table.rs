//! Numeric tables from text files: the input format of a continuous stream.
//!
//! Two layouts are read ([`crate::grid`]): comma-separated with a header row of column names
//! (the documented CSV format), and whitespace-separated columns (the layout of classic data sets
//! such as the oil flow data), whose first line is a header when any of its fields is not a
//! number and whose columns are otherwise named `x1`, `x2`, …. Every value must be a finite
//! number; errors name the file, the line and the column.

use crate::grid::{GridError, Header, parse_grid, read_text};
use faer::Mat;
use std::path::Path;

/// Named numeric columns, one row per sample.
#[derive(Clone, Debug)]
pub struct NumericTable {
    pub columns: Vec<String>,
    pub values: Mat<f64>,
}

/// Why a table could not be read; the message is one line naming the place.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error(transparent)]
    Grid(#[from] GridError),
    #[error("{file}:{line}: column '{column}': '{cell}' is not a number")]
    NotNumeric {
        file: String,
        line: usize,
        column: String,
        cell: String,
    },
    #[error("{file}:{line}: column '{column}': {cell} is not a finite number")]
    NotFinite {
        file: String,
        line: usize,
        column: String,
        cell: String,
    },
}

/// Reads a numeric table from a file.
pub fn read_numeric(path: &Path) -> Result<NumericTable, TableError> {
    parse_numeric(&read_text(path)?, &path.display().to_string())
}

/// Parses a numeric table; `file` names the source in errors.
pub fn parse_numeric(text: &str, file: &str) -> Result<NumericTable, TableError> {
    let grid = parse_grid(text, file, Header::Auto)?;
    let width = grid.header.len();
    let mut data = Vec::with_capacity(grid.rows.len() * width);
    for (line, cells) in &grid.rows {
        for (j, cell) in cells.iter().enumerate() {
            let place = |cell: &str| {
                (
                    file.to_string(),
                    *line,
                    grid.header[j].clone(),
                    cell.to_string(),
                )
            };
            let v: f64 = cell.parse().map_err(|_| {
                let (file, line, column, cell) = place(cell);
                TableError::NotNumeric {
                    file,
                    line,
                    column,
                    cell,
                }
            })?;
            if !v.is_finite() {
                let (file, line, column, cell) = place(cell);
                return Err(TableError::NotFinite {
                    file,
                    line,
                    column,
                    cell,
                });
            }
            data.push(v);
        }
    }
    let rows = grid.rows.len();
    Ok(NumericTable {
        columns: grid.header,
        values: Mat::from_fn(rows, width, |i, j| data[i * width + j]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_csv_with_header_and_whitespace_without() {
        let t = parse_numeric("a,b\n1,2\n3.5,-4e-1\n", "t.csv").unwrap();
        assert_eq!(t.columns, vec!["a", "b"]);
        assert_eq!(t.values[(1, 1)], -0.4);
        let t = parse_numeric("  1.0\t2.0 \n3 4\n\n", "t.txt").unwrap();
        assert_eq!(t.columns, vec!["x1", "x2"]);
        assert_eq!((t.values.nrows(), t.values[(1, 0)]), (2, 3.0));
        let t = parse_numeric("a\n1\n2\n", "one.csv").unwrap();
        assert_eq!((t.columns, t.values.nrows()), (vec!["a".to_string()], 2));
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = |s: &str| parse_numeric(s, "d.csv").unwrap_err().to_string();
        assert_eq!(
            e("a,b\n1,2\n3\n"),
            "d.csv:3: 1 values where the header has 2"
        );
        assert_eq!(e("a,b\n1,x\n"), "d.csv:2: column 'b': 'x' is not a number");
        assert_eq!(
            e("a,b\n1,NaN\n"),
            "d.csv:2: column 'b': NaN is not a finite number"
        );
        assert_eq!(
            e("a,b\n1,inf\n"),
            "d.csv:2: column 'b': inf is not a finite number"
        );
        assert_eq!(e(""), "d.csv: no data rows");
        assert_eq!(e("a,b\n"), "d.csv: no data rows");
        assert_eq!(
            e("a,,c\n1,2,3\n"),
            "d.csv:1: the header has an empty column name (column 2)"
        );
        assert_eq!(e("a,b\n1,\n"), "d.csv:2: column 'b': '' is not a number");
    }
}
