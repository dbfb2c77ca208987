//! Rows of text cells from a data file, with their line numbers: the layer under both the
//! numeric tables of continuous streams and the discrete data of networks.
//!
//! A first line that contains a comma makes the file comma-separated with a header row of column
//! names (cells are trimmed, surrounding double quotes dropped). Otherwise the columns are
//! separated by whitespace, and — where the caller allows it — the first line is a header only
//! when one of its fields is not a number; without one the columns are named `x1`, `x2`, ….
//! Blank lines are skipped. Errors name the file and line.

use std::path::Path;

/// Whether the first line must be a header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Header {
    /// Always a header.
    Required,
    /// A header in comma-separated files; in whitespace-separated ones only when a field of
    /// the first line is not a number.
    Auto,
}

/// A header and the data rows as (line number, cells), the cells borrowed from the text (a
/// 20 000-row file is a few million cells: one allocation each cost more than the parse).
#[derive(Clone, Debug)]
pub struct Grid<'a> {
    pub header: Vec<String>,
    pub rows: Vec<(usize, Vec<&'a str>)>,
}

/// Why a file gives no grid; one line naming the place.
#[derive(Debug, thiserror::Error)]
pub enum GridError {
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
    #[error("{file}:1: the header has an empty column name (column {index})")]
    EmptyName { file: String, index: usize },
    #[error("{file}:1: column name '{name}' appears twice")]
    DuplicateName { file: String, name: String },
}

/// Reads a file as text; the error names it.
pub fn read_text(path: &Path) -> Result<String, GridError> {
    std::fs::read_to_string(path).map_err(|source| GridError::Io {
        file: path.display().to_string(),
        source,
    })
}

/// Splits `text` into a header and rows; `file` names the source in errors.
pub fn parse_grid<'a>(text: &'a str, file: &str, header: Header) -> Result<Grid<'a>, GridError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((first_no, first)) = lines.next() else {
        return Err(GridError::Empty { file: file.into() });
    };
    let comma = first.contains(',');
    // Each row sized for the header up front (growing it cell by cell was two fifths of
    // reading 5 000 ALARM rows).
    let split = |l: &'a str, width: usize| -> Vec<&'a str> {
        let mut cells = Vec::with_capacity(width);
        if comma {
            cells.extend(l.split(',').map(|c| c.trim().trim_matches('"')));
        } else {
            cells.extend(l.split_whitespace());
        }
        cells
    };
    let head = split(first, 0);
    let has_header =
        comma || header == Header::Required || head.iter().any(|c| c.parse::<f64>().is_err());
    let mut rows = Vec::new();
    let names = if has_header {
        if let Some(i) = head.iter().position(|c| c.is_empty()) {
            return Err(GridError::EmptyName {
                file: file.into(),
                index: i + 1,
            });
        }
        if let Some((i, _)) = head
            .iter()
            .enumerate()
            .find(|(i, n)| head[..*i].contains(n))
        {
            return Err(GridError::DuplicateName {
                file: file.into(),
                name: head[i].to_string(),
            });
        }
        head.into_iter().map(str::to_string).collect()
    } else {
        let names: Vec<String> = (1..=head.len()).map(|i| format!("x{i}")).collect();
        rows.push((first_no, head));
        names
    };
    for (no, l) in lines {
        let cells = split(l, names.len());
        if cells.len() != names.len() {
            return Err(GridError::Ragged {
                file: file.into(),
                line: no,
                found: cells.len(),
                expected: names.len(),
            });
        }
        rows.push((no, cells));
    }
    if rows.is_empty() {
        return Err(GridError::Empty { file: file.into() });
    }
    Ok(Grid {
        header: names,
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_and_errors() {
        let g = parse_grid("a, \"b\"\n1,2\n\n3,4\n", "t.csv", Header::Auto).unwrap();
        assert_eq!(g.header, vec!["a", "b"]);
        assert_eq!(g.rows[1], (4, vec!["3", "4"]));
        let g = parse_grid("1 2\n3 4\n", "t.txt", Header::Auto).unwrap();
        assert_eq!((g.header.len(), g.rows.len()), (2, 2));
        let g = parse_grid("p q\n3 4\n", "t.txt", Header::Auto).unwrap();
        assert_eq!((g.header[0].as_str(), g.rows.len()), ("p", 1));
        let g = parse_grid("10\n3\n", "t.txt", Header::Required).unwrap();
        assert_eq!((g.header[0].as_str(), g.rows.len()), ("10", 1));
        let e = |t: &str| {
            parse_grid(t, "d.csv", Header::Required)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(e(""), "d.csv: no data rows");
        assert_eq!(e("a,b\n"), "d.csv: no data rows");
        assert_eq!(e("a,b\n1\n"), "d.csv:2: 1 values where the header has 2");
        assert_eq!(
            e("a,,c\n1,2,3\n"),
            "d.csv:1: the header has an empty column name (column 2)"
        );
        assert_eq!(e("a,a\n1,2\n"), "d.csv:1: column name 'a' appears twice");
    }
}
