//! Rows of text cells from a data file, with their line numbers: the layer under both the
//! numeric tables of continuous streams and the discrete data of networks.
//!
//! The separator is read from the first non-blank line: a comma there makes the file
//! comma-separated, else a semicolon semicolon-separated (as spreadsheets write CSV where the
//! comma is the decimal mark) — both read by the `csv` crate as RFC 4180 has it (a quoted
//! cell may hold the separator, a doubled quote or a line break), with a header row of column
//! names and every cell trimmed. Otherwise the columns are separated by whitespace (spaces or
//! tabs), and — where the caller allows it — the first line is a header only when one of its
//! fields is not a number; without one the columns are named `x1`, `x2`, ….
//!
//! A header whose first name alone is empty is pandas' `to_csv()` with its index: that column
//! holds row labels, not data, and is left out ([`Grid::index_column`] says so). Blank lines
//! are skipped. Errors name the file and line.

use csv::StringRecord;
use std::path::Path;

/// Whether the first line must be a header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Header {
    /// Always a header.
    Required,
    /// A header in delimited files; in whitespace-separated ones only when a field of the
    /// first line is not a number.
    Auto,
}

/// A header and the data rows as (line number, cells), each row's cells in one buffer (a
/// 20 000-row file is a few million cells: one allocation each cost more than the parse).
#[derive(Clone, Debug)]
pub struct Grid {
    pub header: Vec<String>,
    pub rows: Vec<(usize, StringRecord)>,
    /// Whether a first column without a name (pandas' index) was left out.
    pub index_column: bool,
}

/// Why a file gives no grid; one line naming the place.
#[derive(Debug, thiserror::Error)]
pub enum GridError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}: {message}")]
    Csv {
        file: String,
        line: usize,
        message: String,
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

/// How a file's columns are separated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Separator {
    /// A delimiter byte, the cells read by the `csv` crate.
    Delimited(u8),
    /// Runs of spaces or tabs.
    Whitespace,
}

impl Separator {
    /// The separator a file's first non-blank line shows: a comma, else a semicolon, else
    /// single tabs (pandas' `to_csv(sep="\t")`: two tabs in a row are an empty cell), else runs
    /// of whitespace — which a first line holding spaces or two tabs in a row (columns
    /// aligned by hand) is read as.
    fn of(first: &str) -> Self {
        let line = first.trim_end_matches(['\r', '\n']);
        let aligned = line.contains(' ') || line.contains("\t\t");
        if line.contains(',') {
            Separator::Delimited(b',')
        } else if line.contains(';') {
            Separator::Delimited(b';')
        } else if line.contains('\t') && !aligned {
            Separator::Delimited(b'\t')
        } else {
            Separator::Whitespace
        }
    }

    /// Whether the first line must be a header: a comma- or semicolon-separated file has
    /// one; a file of whitespace or tabs may be numbers alone (NumPy's `savetxt`).
    fn header_required(self) -> bool {
        matches!(self, Separator::Delimited(d) if d != b'\t')
    }
}

/// What the first record says of a file: its column names, whether it was data (a
/// whitespace-separated file without a header) and whether its first column is pandas' index.
struct Layout {
    names: Vec<String>,
    first_is_data: bool,
    index_column: bool,
}

impl Layout {
    fn of(sep: Separator, head: &[&str], file: &str, header: Header) -> Result<Self, GridError> {
        let has_header = sep.header_required()
            || header == Header::Required
            || head.iter().any(|c| c.parse::<f64>().is_err());
        if !has_header {
            return Ok(Self {
                names: (1..=head.len()).map(|i| format!("x{i}")).collect(),
                first_is_data: true,
                index_column: false,
            });
        }
        let mut head: Vec<&str> = head.to_vec();
        let index_column = head.len() > 1 && head[0].is_empty();
        if index_column {
            head.remove(0);
        }
        if let Some(i) = head.iter().position(|c| c.is_empty()) {
            return Err(GridError::EmptyName {
                file: file.into(),
                index: i + 1 + index_column as usize,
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
        Ok(Self {
            names: head.into_iter().map(str::to_string).collect(),
            first_is_data: false,
            index_column,
        })
    }

    /// The cells of a data row (from line `no`), as many as the header's, the index column
    /// left out.
    fn cells<'c>(
        &self,
        no: usize,
        row: &'c [&'c str],
        file: &str,
    ) -> Result<&'c [&'c str], GridError> {
        let cells = &row[(self.index_column as usize).min(row.len())..];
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

/// A delimited cell as the grid holds it: trimmed of spaces, and of one pair of surrounding
/// double quotes (a header written `a, "b"`: the space before the quote makes the quote the
/// cell's text to RFC 4180).
fn clean(c: &str) -> &str {
    let c = c.trim();
    c.strip_prefix('"')
        .and_then(|c| c.strip_suffix('"'))
        .unwrap_or(c)
}

/// The line breaks a reader has passed and not yet been asked about: where each begins (the
/// `\r` of a `\r\n`) and the byte after it.
#[derive(Default)]
struct Breaks {
    ahead: std::collections::VecDeque<(u64, u64)>,
    /// Line breaks before the first of `ahead`.
    behind: usize,
    read: u64,
    /// Whether the last byte read was a `\r`.
    cr: bool,
}

impl Breaks {
    /// The 1-based line where a record said to start at byte `byte` begins (asked in
    /// increasing order). The csv crate starts a record right after the last one's line
    /// break, so the blank lines it skipped lie at that start: they are stepped over.
    fn line_at(&mut self, mut byte: u64) -> usize {
        while let Some(&(start, end)) = self.ahead.front() {
            if start > byte {
                break;
            }
            if start == byte {
                byte = end;
            }
            self.ahead.pop_front();
            self.behind += 1;
        }
        self.behind + 1
    }
}

/// A reader noting every line break that passes through it.
struct Counted<R> {
    inner: R,
    breaks: std::rc::Rc<std::cell::RefCell<Breaks>>,
}

impl<R: std::io::Read> std::io::Read for Counted<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let mut b = self.breaks.borrow_mut();
        let at = b.read;
        for (i, &c) in buf[..n].iter().enumerate() {
            if c == b'\n' {
                let cr = if i > 0 { buf[i - 1] == b'\r' } else { b.cr };
                let here = at + i as u64;
                b.ahead.push_back((here - cr as u64, here + 1));
            }
        }
        if n > 0 {
            b.cr = buf[n - 1] == b'\r';
        }
        b.read += n as u64;
        Ok(n)
    }
}

/// Whether a row is a blank line (no cells, or one empty cell after trimming).
fn blank(row: &[&str]) -> bool {
    row.len() <= 1 && row.iter().all(|c| c.is_empty())
}

/// The records of `reader` (the file `file`) with their line numbers, blank lines left out,
/// each passed to `each`; the separator is sniffed from the first non-blank line.
fn records<R: std::io::BufRead, E: From<GridError>>(
    mut reader: R,
    file: &str,
    mut each: impl FnMut(usize, &[&str], Separator) -> Result<(), E>,
) -> Result<(), E> {
    let io = |source| GridError::Io {
        file: file.to_string(),
        source,
    };
    // The first non-blank line decides the separator; it is read again as a record.
    let mut skipped = 0;
    let mut first = String::new();
    loop {
        first.clear();
        if reader.read_line(&mut first).map_err(io)? == 0 {
            return Ok(());
        }
        if !first.trim().is_empty() {
            break;
        }
        skipped += 1;
    }
    let sep = Separator::of(&first);
    let chained = std::io::Read::chain(std::io::Cursor::new(first.into_bytes()), reader);
    match sep {
        Separator::Delimited(delimiter) => {
            // The csv crate's line numbers leave blank lines out: a record's line is counted
            // from its first byte instead, by the line breaks passed before it.
            let breaks = std::rc::Rc::new(std::cell::RefCell::new(Breaks::default()));
            let counted = Counted {
                inner: chained,
                breaks: breaks.clone(),
            };
            let line_at = |byte: u64| breaks.borrow_mut().line_at(byte) + skipped;
            let mut csv = csv::ReaderBuilder::new()
                .delimiter(delimiter)
                .has_headers(false)
                .flexible(true)
                .from_reader(counted);
            let mut record = StringRecord::new();
            loop {
                let more = csv.read_record(&mut record).map_err(|e| {
                    let line = e.position().map_or(0, |p| line_at(p.byte()));
                    GridError::Csv {
                        file: file.to_string(),
                        line,
                        message: match e.kind() {
                            csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".to_string(),
                            _ => e.to_string(),
                        },
                    }
                })?;
                if !more {
                    return Ok(());
                }
                let row: Vec<&str> = record.iter().map(clean).collect();
                if blank(&row) {
                    continue;
                }
                let line = record.position().map_or(0, |p| line_at(p.byte()));
                each(line, &row, sep)?;
            }
        }
        Separator::Whitespace => {
            let mut no = skipped;
            for line in std::io::BufRead::lines(chained) {
                let line = line.map_err(io)?;
                no += 1;
                if line.trim().is_empty() {
                    continue;
                }
                each(no, &line.split_whitespace().collect::<Vec<_>>(), sep)?;
            }
            Ok(())
        }
    }
}

/// Splits `text` into a header and rows; `file` names the source in errors.
pub fn parse_grid(text: &str, file: &str, header: Header) -> Result<Grid, GridError> {
    let mut layout: Option<Layout> = None;
    let mut rows = Vec::new();
    let owned = |cells: &[&str]| cells.iter().copied().collect::<StringRecord>();
    records(text.as_bytes(), file, |no, row, sep| {
        match &layout {
            None => {
                let l = Layout::of(sep, row, file, header)?;
                if l.first_is_data {
                    rows.push((no, owned(l.cells(no, row, file)?)));
                }
                layout = Some(l);
            }
            Some(l) => rows.push((no, owned(l.cells(no, row, file)?))),
        }
        Ok::<(), GridError>(())
    })?;
    let Some(layout) = layout.filter(|_| !rows.is_empty()) else {
        return Err(GridError::Empty { file: file.into() });
    };
    Ok(Grid {
        header: layout.names,
        rows,
        index_column: layout.index_column,
    })
}

/// [`parse_grid`] of the file at `path`, streamed: `start` gets the header and whether an
/// index column was left out, then `row` each data row's line number and cells in turn, so
/// that neither the text nor the cells of a million-row file are ever held whole.
pub fn read_rows<E: From<GridError>>(
    path: &Path,
    header: Header,
    start: impl FnOnce(&[String], bool) -> Result<(), E>,
    mut row: impl FnMut(usize, &[&str]) -> Result<(), E>,
) -> Result<(), E> {
    let file = path.display().to_string();
    let reader = std::io::BufReader::with_capacity(
        1 << 20,
        std::fs::File::open(path).map_err(|source| GridError::Io {
            file: file.clone(),
            source,
        })?,
    );
    let mut layout: Option<Layout> = None;
    let mut start = Some(start);
    let mut rows = 0;
    let mut pass = |no: usize, cells: &[&str], l: &Layout| -> Result<(), E> {
        row(no, l.cells(no, cells, &file)?)?;
        rows += 1;
        Ok(())
    };
    records(reader, &file, |no, cells, sep| match &layout {
        None => {
            let l = Layout::of(sep, cells, &file, header)?;
            (start.take().expect("one header"))(&l.names, l.index_column)?;
            if l.first_is_data {
                pass(no, cells, &l)?;
            }
            layout = Some(l);
            Ok(())
        }
        Some(l) => pass(no, cells, l),
    })?;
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
        assert_eq!(g.rows[1].0, 4);
        assert_eq!(g.rows[1].1.iter().collect::<Vec<_>>(), vec!["3", "4"]);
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

    /// Files that pandas and spreadsheets write: quoted cells holding the separator, a
    /// doubled quote or a line break; pandas' unnamed index column; `;` as the separator.
    #[test]
    fn quoted_cells_a_pandas_index_and_semicolons() {
        let cells = |g: &Grid, r: usize| -> Vec<String> {
            g.rows[r].1.iter().map(str::to_string).collect()
        };
        let g = parse_grid(
            "name,note\n\"Smith, J\",\"said \"\"hi\"\"\"\n\"two\nlines\",x\nlast,y\n",
            "q.csv",
            Header::Required,
        )
        .unwrap();
        assert_eq!(g.header, vec!["name", "note"]);
        assert_eq!(cells(&g, 0), vec!["Smith, J", "said \"hi\""]);
        assert_eq!(cells(&g, 1), vec!["two\nlines", "x"]);
        // Line numbers are where each row starts: the third row follows a two-line cell.
        assert_eq!(
            g.rows.iter().map(|r| r.0).collect::<Vec<_>>(),
            vec![2, 3, 5]
        );
        assert!(!g.index_column);
        // pandas' `df.to_csv("f.csv")`: an index column with an empty header cell.
        let g = parse_grid(",a,b\n0,1.5,x\n1,2.5,y\n", "p.csv", Header::Required).unwrap();
        assert_eq!(
            (g.header.clone(), g.index_column),
            (vec!["a".into(), "b".into()], true)
        );
        assert_eq!(cells(&g, 1), vec!["2.5", "y"]);
        // An empty name elsewhere is still refused, naming its column.
        let e = parse_grid(",a,\n0,1,2\n", "p.csv", Header::Required).unwrap_err();
        assert_eq!(
            e.to_string(),
            "p.csv:1: the header has an empty column name (column 3)"
        );
        // Semicolons (a spreadsheet where the comma is the decimal mark), an empty cell kept.
        let g = parse_grid("a;b\n1;\n\n3;4\n", "s.csv", Header::Auto).unwrap();
        assert_eq!(g.header, vec!["a", "b"]);
        assert_eq!(
            (cells(&g, 0), g.rows[1].0),
            (vec!["1".into(), "".into()], 4)
        );
    }

    /// Tab-separated files: pandas' `to_csv(sep="\t")` with its index and an empty cell,
    /// NumPy's `savetxt(delimiter="\t")` without a header; columns aligned with tabs and
    /// spaces are still read as runs of whitespace.
    #[test]
    fn tabs_keep_their_empty_cells() {
        let cells = |g: &Grid, r: usize| -> Vec<String> {
            g.rows[r].1.iter().map(str::to_string).collect()
        };
        let g = parse_grid("\ta\tb\n0\t1.5\t\n1\t\tx\n", "p.tsv", Header::Required).unwrap();
        assert_eq!(
            (g.header.clone(), g.index_column),
            (vec!["a".into(), "b".into()], true)
        );
        assert_eq!(cells(&g, 0), vec!["1.5", ""]);
        assert_eq!(cells(&g, 1), vec!["", "x"]);
        let g = parse_grid("1\t2\n3\t4\n", "n.tsv", Header::Auto).unwrap();
        assert_eq!(
            (g.header.clone(), g.rows.len()),
            (vec!["x1".into(), "x2".into()], 2)
        );
        let g = parse_grid("p \tq\n3\t\t4\n", "a.txt", Header::Auto).unwrap();
        assert_eq!(
            (g.header.clone(), cells(&g, 0)),
            (vec!["p".into(), "q".into()], vec!["3".into(), "4".into()])
        );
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
                |h, _| {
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
