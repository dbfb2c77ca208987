//! Numeric tables from text files: the input format of a continuous stream.
//!
//! Two layouts are read: comma-separated with a header row of column names (the documented CSV
//! format; a first line that contains a comma selects it), and whitespace-separated columns (the
//! layout of classic data sets such as the oil flow data), whose first line is a header when any
//! of its fields is not a number and whose columns are otherwise named `x1`, `x2`, …. Every value
//! must be a finite number; errors name the file, the line and the column.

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
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: no data rows")]
    Empty { file: String },
    #[error("{file}:{line}: {found} values where the header has {expected}")]
    Ragged {
        file: String,
        line: usize,
        found: usize,
        expected: usize,
    },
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
    #[error("{file}:1: the header has an empty column name (column {index})")]
    EmptyName { file: String, index: usize },
}

/// Reads a numeric table from a file.
pub fn read_numeric(path: &Path) -> Result<NumericTable, TableError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| TableError::Io {
        file: file.clone(),
        source,
    })?;
    parse_numeric(&text, &file)
}

/// Parses a numeric table; `file` names the source in errors.
pub fn parse_numeric(text: &str, file: &str) -> Result<NumericTable, TableError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((first_no, first)) = lines.next() else {
        return Err(TableError::Empty { file: file.into() });
    };
    let csv = first.contains(',');
    let split = |l: &str| -> Vec<String> {
        if csv {
            l.split(',')
                .map(|c| c.trim().trim_matches('"').to_string())
                .collect()
        } else {
            l.split_whitespace().map(str::to_string).collect()
        }
    };
    let head = split(first);
    let header = csv || head.iter().any(|c| c.parse::<f64>().is_err());
    let (columns, mut pending) = if header {
        if let Some(index) = head.iter().position(String::is_empty) {
            return Err(TableError::EmptyName {
                file: file.into(),
                index: index + 1,
            });
        }
        (head, None)
    } else {
        let names = (1..=head.len()).map(|i| format!("x{i}")).collect();
        (names, Some((first_no, first)))
    };
    let width = columns.len();
    let mut data = Vec::new();
    let mut rows = 0;
    let mut push = |line: usize, l: &str| -> Result<(), TableError> {
        let cells = split(l);
        if cells.len() != width {
            return Err(TableError::Ragged {
                file: file.into(),
                line,
                found: cells.len(),
                expected: width,
            });
        }
        for (j, cell) in cells.iter().enumerate() {
            let v: f64 = cell.parse().map_err(|_| TableError::NotNumeric {
                file: file.into(),
                line,
                column: columns[j].clone(),
                cell: cell.clone(),
            })?;
            if !v.is_finite() {
                return Err(TableError::NotFinite {
                    file: file.into(),
                    line,
                    column: columns[j].clone(),
                    cell: cell.clone(),
                });
            }
            data.push(v);
        }
        rows += 1;
        Ok(())
    };
    if let Some((no, l)) = pending.take() {
        push(no, l)?;
    }
    for (no, l) in lines {
        push(no, l)?;
    }
    if rows == 0 {
        return Err(TableError::Empty { file: file.into() });
    }
    Ok(NumericTable {
        columns,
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
