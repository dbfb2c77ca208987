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

/// What the first line says of a file: its separator and column names, and whether the first
/// line was data (a whitespace-separated file without a header).
struct Layout {
    comma: bool,
    names: Vec<String>,
    first_is_data: bool,
}

impl Layout {
    fn of(first: &str, file: &str, header: Header) -> Result<Self, GridError> {
        let comma = first.contains(',');
        let head = split(comma, first, 0);
        let has_header =
            comma || header == Header::Required || head.iter().any(|c| c.parse::<f64>().is_err());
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
            (1..=head.len()).map(|i| format!("x{i}")).collect()
        };
        Ok(Self {
            comma,
            names,
            first_is_data: !has_header,
        })
    }

    /// The cells of data line `no`, as many as the header's.
    fn cells<'a>(&self, no: usize, l: &'a str, file: &str) -> Result<Vec<&'a str>, GridError> {
        let cells = split(self.comma, l, self.names.len());
        if cells.len() != self.names.len() {
            return Err(GridError::Ragged {
                file: file.into(),
                line: no,
                found: cells.len(),
                expected: self.names.len(),
            });
        }
        Ok(cells)
    }
}

/// A line's cells, the vector sized for `width` up front (growing it cell by cell was two
/// fifths of reading 5 000 ALARM rows).
fn split(comma: bool, l: &str, width: usize) -> Vec<&str> {
    let mut cells = Vec::with_capacity(width);
    if comma {
        cells.extend(l.split(',').map(|c| c.trim().trim_matches('"')));
    } else {
        cells.extend(l.split_whitespace());
    }
    cells
}

/// A line without its line ending, or `None` for a blank line.
fn content(l: &str) -> Option<&str> {
    let l = l.trim_end_matches(['\n', '\r']);
    (!l.trim().is_empty()).then_some(l)
}

/// Splits `text` into a header and rows; `file` names the source in errors.
pub fn parse_grid<'a>(text: &'a str, file: &str, header: Header) -> Result<Grid<'a>, GridError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter_map(|(i, l)| content(l).map(|l| (i + 1, l)));
    let Some((first_no, first)) = lines.next() else {
        return Err(GridError::Empty { file: file.into() });
    };
    let layout = Layout::of(first, file, header)?;
    let mut rows = Vec::new();
    if layout.first_is_data {
        rows.push((first_no, layout.cells(first_no, first, file)?));
    }
    for (no, l) in lines {
        rows.push((no, layout.cells(no, l, file)?));
    }
    if rows.is_empty() {
        return Err(GridError::Empty { file: file.into() });
    }
    Ok(Grid {
        header: layout.names,
        rows,
    })
}

/// [`parse_grid`] of the file at `path`, streamed: `start` gets the header, then `row` each
/// data row's line number and cells in turn, so that neither the text nor the cells of a
/// million-row file are ever held whole.
pub fn read_rows<E: From<GridError>>(
    path: &Path,
    header: Header,
    start: impl FnOnce(&[String]) -> Result<(), E>,
    mut row: impl FnMut(usize, &[&str]) -> Result<(), E>,
) -> Result<(), E> {
    use std::io::BufRead;
    let file = path.display().to_string();
    let io = |source| GridError::Io {
        file: file.clone(),
        source,
    };
    let mut reader =
        std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(path).map_err(io)?);
    let mut buf = String::new();
    let mut read = 0;
    // The next non-blank line into `buf`, and its number.
    let mut next = |buf: &mut String| -> Result<Option<usize>, GridError> {
        loop {
            buf.clear();
            if reader.read_line(buf).map_err(io)? == 0 {
                return Ok(None);
            }
            read += 1;
            if content(buf).is_some() {
                return Ok(Some(read));
            }
        }
    };
    let Some(first_no) = next(&mut buf)? else {
        return Err(GridError::Empty { file }.into());
    };
    let layout = Layout::of(content(&buf).unwrap_or_default(), &file, header)?;
    start(&layout.names)?;
    let mut rows = 0;
    if layout.first_is_data {
        row(
            first_no,
            &layout.cells(first_no, content(&buf).unwrap_or_default(), &file)?,
        )?;
        rows += 1;
    }
    while let Some(no) = next(&mut buf)? {
        row(
            no,
            &layout.cells(no, content(&buf).unwrap_or_default(), &file)?,
        )?;
        rows += 1;
    }
    if rows == 0 {
        return Err(GridError::Empty { file }.into());
    }
    Ok(())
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

    /// Streamed rows are the parsed grid's rows, line numbers and errors included.
    #[test]
    fn read_rows_streams_the_grid() {
        let path = std::env::temp_dir().join(format!("grid-{}.txt", std::process::id()));
        for (text, header) in [
            ("a, \"b\"\r\n1,2\n\n3,4\n", Header::Required),
            ("\n1 2\n3 4\n", Header::Auto),
            ("a,b\n1\n", Header::Required),
            ("a,b\n", Header::Required),
        ] {
            std::fs::write(&path, text).unwrap();
            let file = path.display().to_string();
            let want = parse_grid(text, &file, header).map(|g| {
                let rows: Vec<(usize, Vec<String>)> = g
                    .rows
                    .iter()
                    .map(|(n, c)| (*n, c.iter().map(|s| s.to_string()).collect()))
                    .collect();
                (g.header, rows)
            });
            let (mut names, mut rows) = (Vec::new(), Vec::new());
            let got = read_rows::<GridError>(
                &path,
                header,
                |h| {
                    names = h.to_vec();
                    Ok(())
                },
                |n, c| {
                    rows.push((n, c.iter().map(|s| s.to_string()).collect()));
                    Ok(())
                },
            )
            .map(|()| (names, rows));
            match (want, got) {
                (Ok(w), Ok(g)) => assert_eq!(w, g),
                (Err(w), Err(g)) => assert_eq!(w.to_string(), g.to_string()),
                (w, g) => panic!("{text:?}: {w:?} against {g:?}"),
            }
        }
        std::fs::remove_file(&path).unwrap();
    }
}
