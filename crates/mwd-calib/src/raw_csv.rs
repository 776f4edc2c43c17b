//! CSV input with located errors: a header row, `#` comment lines (`# key = value`
//! lines carry metadata), every data row checked against the header.
//!
//! Used for the stand CSV, stand designs, and (by the CLI) the raw survey CSV
//! (`gx,gy,gz,bx,by,bz`, optional `t`, `temp`, `id`).

use crate::input::Location;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A CSV file that cannot be used, and where.
#[derive(Debug, thiserror::Error)]
#[error("{location}: {kind}")]
pub struct CsvError {
    /// Where in the file.
    pub location: Location,
    /// What is wrong.
    pub kind: CsvErrorKind,
}

impl CsvError {
    /// Builds an error at `location`.
    pub fn new(location: Location, kind: CsvErrorKind) -> Self {
        Self { location, kind }
    }
}

/// What is wrong with a CSV file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CsvErrorKind {
    /// The file cannot be read.
    #[error("cannot read: {0}")]
    Read(#[source] std::io::Error),
    /// The data is not UTF-8.
    #[error("not valid UTF-8 text")]
    NotUtf8,
    /// A `#` comment line is not UTF-8.
    #[error("comment is not valid UTF-8")]
    CommentNotUtf8,
    /// The CSV reader refused the text.
    #[error("{0}")]
    Malformed(#[source] csv::Error),
    /// No header row.
    #[error("empty: expected a header row with columns {}", .expected.join(","))]
    Empty {
        /// The columns the reader needs.
        expected: Vec<String>,
    },
    /// A header cell is empty.
    #[error("header column {index} has no name")]
    UnnamedColumn {
        /// 1-based column number.
        index: usize,
    },
    /// Two header cells have the same name.
    #[error("column '{0}' appears twice in the header")]
    DuplicateColumn(String),
    /// Required columns are missing from the header.
    #[error(
        "missing column{} {} (header has: {})",
        if .missing.len() > 1 { "s" } else { "" },
        .missing.join(", "),
        .header.join(",")
    )]
    MissingColumns {
        /// The missing columns.
        missing: Vec<String>,
        /// The header as read (lower-cased).
        header: Vec<String>,
    },
    /// A row has a different number of fields than the header.
    #[error(
        "row has {fields} fields but the header has {} columns ({})",
        .header.len(),
        .header.join(",")
    )]
    FieldCount {
        /// Fields in the row.
        fields: usize,
        /// The header.
        header: Vec<String>,
    },
    /// A header and nothing else.
    #[error("no data rows after the header")]
    NoDataRows,
    /// A cell of a column the header does not have.
    #[error("no such column")]
    NoSuchColumn,
    /// A required number is missing.
    #[error("empty cell, expected a number")]
    EmptyCell,
    /// A cell is not a finite number.
    #[error("{0}")]
    Number(NumberError),
    /// A `# key = value` metadata value is not a finite number.
    #[error("metadata '{key}': {error}")]
    Metadata {
        /// The key.
        key: String,
        /// What is wrong with the value.
        error: NumberError,
    },
}

/// Why a text is not a usable number.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum NumberError {
    /// Not a number at all.
    #[error("'{0}' is not a number")]
    NotANumber(String),
    /// A number, but NaN or infinite.
    #[error("'{0}' is not a finite number")]
    NotFinite(String),
}

/// A parsed CSV file: header, rows with their line numbers, metadata comments.
#[derive(Debug, Clone)]
pub struct Table {
    path: PathBuf,
    columns: Vec<String>,
    rows: Vec<(u64, csv::StringRecord)>,
    /// `# key = value` comment lines: key → (value, line).
    pub metadata: BTreeMap<String, (String, u64)>,
}

/// One data row of a [`Table`].
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    table: &'a Table,
    line: u64,
    record: &'a csv::StringRecord,
}

impl Table {
    /// Reads `path`, requiring every column in `required`.
    pub fn read(path: &Path, required: &[&str]) -> Result<Self, CsvError> {
        let bytes = std::fs::read(path)
            .map_err(|e| CsvError::new(Location::file(path), CsvErrorKind::Read(e)))?;
        Self::parse(path, &bytes, required)
    }

    /// Parses CSV `bytes` as if read from `path`.
    pub fn parse(path: &Path, bytes: &[u8], required: &[&str]) -> Result<Self, CsvError> {
        let metadata = metadata(path, bytes)?;
        let (kept, line_of) = data_lines(bytes);
        let original = |filtered: u64| {
            usize::try_from(filtered)
                .ok()
                .and_then(|l| l.checked_sub(1))
                .and_then(|i| line_of.get(i).copied())
                .unwrap_or(filtered)
        };
        let csv_error = |e: csv::Error| csv_error(path, e, &original);
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(kept.as_slice());
        let header = rdr.headers().map_err(&csv_error)?.clone();
        let header_line = original(header.position().map_or(1, csv::Position::line));
        let columns = check_header(path, &header, header_line, required)?;
        let mut rows = Vec::new();
        for rec in rdr.records() {
            let rec = rec.map_err(csv_error)?;
            let line = original(rec.position().map_or(0, csv::Position::line));
            if rec.len() != columns.len() {
                return Err(CsvError::new(
                    Location::line(path, line),
                    CsvErrorKind::FieldCount {
                        fields: rec.len(),
                        header: columns,
                    },
                ));
            }
            rows.push((line, rec));
        }
        if rows.is_empty() {
            return Err(CsvError::new(
                Location::file(path),
                CsvErrorKind::NoDataRows,
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            columns,
            rows,
            metadata,
        })
    }

    /// The file this table came from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The header's column names (lower-cased), in file order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// True when the header has `column`.
    pub fn has(&self, column: &str) -> bool {
        self.columns.iter().any(|c| c == column)
    }

    /// The data rows, in file order.
    pub fn rows(&self) -> impl Iterator<Item = Row<'_>> {
        self.rows.iter().map(|(line, record)| Row {
            table: self,
            line: *line,
            record,
        })
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True when there are no data rows (never, for a parsed table).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// A metadata value parsed as a finite number, if present.
    pub fn metadata_number(&self, key: &str) -> Result<Option<f64>, CsvError> {
        match self.metadata.get(key) {
            None => Ok(None),
            Some((v, line)) => parse_finite(v).map(Some).map_err(|error| {
                CsvError::new(
                    Location::line(&self.path, *line),
                    CsvErrorKind::Metadata {
                        key: key.to_string(),
                        error,
                    },
                )
            }),
        }
    }

    /// A metadata value as written, if present.
    pub fn metadata_text(&self, key: &str) -> Option<&str> {
        self.metadata.get(key).map(|(v, _)| v.as_str())
    }
}

impl<'a> Row<'a> {
    /// The 1-based line number of this row.
    pub fn line(&self) -> u64 {
        self.line
    }

    fn cell(&self, column: &str) -> Option<&'a str> {
        let i = self.table.columns.iter().position(|c| c == column)?;
        self.record.get(i)
    }

    /// Where a cell of this row is, for error messages.
    pub fn location(&self, column: &str) -> Location {
        Location::cell(&self.table.path, self.line, column)
    }

    fn located(&self, column: &str, kind: CsvErrorKind) -> CsvError {
        CsvError::new(self.location(column), kind)
    }

    /// A required finite number.
    pub fn number(&self, column: &str) -> Result<f64, CsvError> {
        match self.cell(column) {
            None => Err(self.located(column, CsvErrorKind::NoSuchColumn)),
            Some("") => Err(self.located(column, CsvErrorKind::EmptyCell)),
            Some(s) => parse_finite(s).map_err(|e| self.located(column, CsvErrorKind::Number(e))),
        }
    }

    /// An optional finite number: `None` when the column is absent or the cell empty.
    pub fn optional_number(&self, column: &str) -> Result<Option<f64>, CsvError> {
        match self.cell(column) {
            None | Some("") => Ok(None),
            Some(s) => parse_finite(s)
                .map(Some)
                .map_err(|e| self.located(column, CsvErrorKind::Number(e))),
        }
    }

    /// The cells as written, in header order.
    pub fn cells(&self) -> impl Iterator<Item = &'a str> {
        self.record.iter()
    }

    /// An optional text cell.
    pub fn text(&self, column: &str) -> Option<&'a str> {
        self.cell(column).filter(|s| !s.is_empty())
    }
}

/// The data lines (without comments and blank lines) and each one's line number in
/// the file: the csv crate does not count the lines it skips.
fn data_lines(bytes: &[u8]) -> (Vec<u8>, Vec<u64>) {
    let mut kept = Vec::with_capacity(bytes.len());
    let mut line_of = Vec::new();
    for (i, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let content = line.strip_suffix(b"\r").unwrap_or(line);
        if content.starts_with(b"#") || content.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        kept.extend_from_slice(content);
        kept.push(b'\n');
        line_of.push(i as u64 + 1);
    }
    (kept, line_of)
}

/// The header's column names (lower-cased), checked: present, named, unique, with
/// every required column.
fn check_header(
    path: &Path,
    header: &csv::StringRecord,
    line: u64,
    required: &[&str],
) -> Result<Vec<String>, CsvError> {
    if header.iter().all(str::is_empty) {
        return Err(CsvError::new(
            Location::file(path),
            CsvErrorKind::Empty {
                expected: required.iter().map(|c| c.to_string()).collect(),
            },
        ));
    }
    let columns: Vec<String> = header.iter().map(str::to_ascii_lowercase).collect();
    for (i, c) in columns.iter().enumerate() {
        if c.is_empty() {
            return Err(CsvError::new(
                Location::line(path, line),
                CsvErrorKind::UnnamedColumn { index: i + 1 },
            ));
        }
        if columns.iter().take(i).any(|d| d == c) {
            return Err(CsvError::new(
                Location::line(path, line),
                CsvErrorKind::DuplicateColumn(c.clone()),
            ));
        }
    }
    let missing: Vec<String> = required
        .iter()
        .filter(|r| !columns.iter().any(|c| c == *r))
        .map(|r| r.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(CsvError::new(
            Location::line(path, line),
            CsvErrorKind::MissingColumns {
                missing,
                header: columns,
            },
        ));
    }
    Ok(columns)
}

fn parse_finite(s: &str) -> Result<f64, NumberError> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(NumberError::NotFinite(s.to_string())),
        Err(_) => Err(NumberError::NotANumber(s.to_string())),
    }
}

fn csv_error(path: &Path, e: csv::Error, original: &dyn Fn(u64) -> u64) -> CsvError {
    let loc = match e.position() {
        Some(p) => Location::line(path, original(p.line())),
        None => Location::file(path),
    };
    let io = match e.kind() {
        csv::ErrorKind::Io(io) => Some(std::io::Error::new(io.kind(), io.to_string())),
        _ => None,
    };
    let kind = if matches!(e.kind(), csv::ErrorKind::Utf8 { .. }) {
        CsvErrorKind::NotUtf8
    } else if let Some(io) = io {
        CsvErrorKind::Read(io)
    } else {
        CsvErrorKind::Malformed(e)
    };
    CsvError::new(loc, kind)
}

/// `# key = value` lines, anywhere in the file.
fn metadata(path: &Path, bytes: &[u8]) -> Result<BTreeMap<String, (String, u64)>, CsvError> {
    let mut out = BTreeMap::new();
    for (i, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let n = i as u64 + 1;
        let Some(rest) = line.strip_prefix(b"#") else {
            continue;
        };
        let Ok(text) = std::str::from_utf8(rest) else {
            return Err(CsvError::new(
                Location::line(path, n),
                CsvErrorKind::CommentNotUtf8,
            ));
        };
        if let Some((k, v)) = text.split_once('=') {
            let key = k.trim().to_ascii_lowercase();
            if !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                out.insert(key, (v.trim().to_string(), n));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Table, CsvError> {
        Table::parse(Path::new("f.csv"), s.as_bytes(), &["a", "b"])
    }

    #[test]
    fn line_numbers_count_comments_and_blank_lines() {
        let t = parse("# probe = X1\n# dip_deg = 57.16\na,b\n1,2\n\n# note\n3,4\n").unwrap();
        let lines: Vec<u64> = t.rows().map(|r| r.line()).collect();
        assert_eq!(lines, vec![4, 7]);
        assert_eq!(t.metadata_number("dip_deg").unwrap(), Some(57.16));
        assert_eq!(t.metadata.get("probe").map(|v| v.0.as_str()), Some("X1"));
        let bad = parse("a,b\n1,2\n# comment\n3,x\n").unwrap();
        let e = bad.rows().nth(1).unwrap().number("b").unwrap_err();
        assert_eq!(e.to_string(), "f.csv:4: column 'b': 'x' is not a number");
    }

    #[test]
    fn each_malformation_has_its_message() {
        let msg = |s: &str| parse(s).unwrap_err().to_string();
        assert!(msg("").contains("empty"), "{}", msg(""));
        assert!(msg("a,b\n").contains("no data rows"));
        assert!(msg("a,c\n1,2\n").contains("f.csv:1: missing column b"));
        assert!(msg("a,b\n1,2,3\n").contains("f.csv:2: row has 3 fields"));
        assert!(msg("a,b\n1\n").contains("f.csv:2: row has 1 fields"));
        assert!(msg("a,b,a\n1,2,3\n").contains("'a' appears twice"));
        let t = parse("a,b\nNaN,inf\n").unwrap();
        let r = t.rows().next().unwrap();
        assert_eq!(
            r.number("a").unwrap_err().to_string(),
            "f.csv:2: column 'a': 'NaN' is not a finite number"
        );
        assert!(r.number("b").is_err());
        let t = parse("a,b,t\n1,,\n").unwrap();
        let r = t.rows().next().unwrap();
        assert!(r
            .number("b")
            .unwrap_err()
            .to_string()
            .contains("empty cell"));
        assert_eq!(r.optional_number("t").unwrap(), None);
    }
}
