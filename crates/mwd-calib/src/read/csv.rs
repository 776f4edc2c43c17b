//! CSV input with located errors: a header row, `#` comment lines (`# key = value`
//! lines carry metadata), every data row checked against the header.
//!
//! Used for the stand CSV, stand designs, and (by the CLI) the raw survey CSV
//! (`gx,gy,gz,bx,by,bz`, optional `t`, `temp`, `id`). A worksheet of a workbook
//! ([`crate::read::workbook`]) becomes the same [`Table`], its rows and cells located
//! as `sheet!A1`.

use crate::read::input::Location;
use std::collections::BTreeMap;
use std::fmt;
use std::io::BufRead;
use std::path::{Path, PathBuf};

/// Longest line accepted, bytes (a longer one is refused, not read to its end).
pub const MAX_LINE_BYTES: usize = 64 * 1024;
/// Most data rows a [`Table`] (a file held in memory whole) may have.
pub const MAX_TABLE_ROWS: usize = 1_000_000;
/// Most bytes a [`Table`] may read.
pub const MAX_TABLE_BYTES: u64 = 256 * 1024 * 1024;
/// Longest cell text echoed in a message, characters (longer ones end in `…`).
pub const ECHO_CHARS: usize = 40;

/// `s`, cut to [`ECHO_CHARS`] characters with `…` when longer: what a message
/// quotes of an input.
pub fn clip(s: &str) -> String {
    if s.chars().count() <= ECHO_CHARS {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(ECHO_CHARS).collect();
        out.push('…');
        out
    }
}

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

/// What is wrong with a CSV file (or a worksheet read as one).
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
        "missing column{} {} (header has: {}){}",
        if .missing.len() > 1 { "s" } else { "" },
        .missing.join(", "),
        .header.join(","),
        .sheet.as_ref().map(|n| n.to_string()).unwrap_or_default()
    )]
    MissingColumns {
        /// The missing columns.
        missing: Vec<String>,
        /// The header as read (lower-cased; a boxed slice keeps the error small).
        header: Box<[String]>,
        /// For a workbook: the sheet read, and the columns expected.
        sheet: Option<Box<SheetNote>>,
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
    /// A line longer than [`MAX_LINE_BYTES`].
    #[error("line longer than {max} bytes")]
    LineTooLong {
        /// The limit.
        max: usize,
    },
    /// More rows or bytes than a file held in memory may have.
    #[error("too large: more than {max_rows} data rows or {max_bytes} bytes")]
    TooLarge {
        /// Row limit.
        max_rows: usize,
        /// Byte limit.
        max_bytes: u64,
    },
    /// A `# key = value` metadata key given twice.
    #[error("metadata '{key}' is given twice (first on line {first_line}); remove one")]
    DuplicateMetadata {
        /// The key.
        key: String,
        /// The line of its first occurrence.
        first_line: u64,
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
    /// A worksheet cell right of the header's last column holds a value.
    #[error("a value beyond the header's last column ({last}): each value needs a named column")]
    BeyondHeader {
        /// The header's last column, as letters.
        last: String,
    },
    /// A workbook that cannot be opened (not a zip archive, a damaged one, not
    /// the format its name says).
    #[error("not a readable {format} workbook: {message}")]
    NotAWorkbook {
        /// `.xlsx` or `.ods`.
        format: &'static str,
        /// The reader's message.
        message: String,
    },
    /// A file whose name says a workbook format that is not read.
    #[error("{0} workbooks are not read: save the sheet as .xlsx, .ods or CSV")]
    UnsupportedFormat(String),
    /// The sheet asked for is not in the workbook.
    #[error("no sheet '{name}' (the workbook has: {})", .sheets.join(", "))]
    NoSuchSheet {
        /// The name asked for.
        name: String,
        /// The workbook's sheets, in order.
        sheets: Vec<String>,
    },
    /// Merged cells where each row needs its own values.
    #[error("cells {range} are merged: a merged cell holds one value for several rows or columns; unmerge them and give each cell its value")]
    MergedCells {
        /// The merged range, `C5:C7`.
        range: String,
    },
    /// A workbook that decompresses to more than the bound.
    #[error("too large: the workbook decompresses to more than {max_bytes} bytes")]
    Unpacked {
        /// The bound.
        max_bytes: u64,
    },
    /// A worksheet with cells beyond the bounds a stand log needs.
    #[error("sheet too large: a cell beyond column {max_column} or more than {max_cells} cells")]
    SheetTooLarge {
        /// The last column allowed, as letters.
        max_column: String,
        /// Most cells.
        max_cells: usize,
    },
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
    sheet: Option<SheetOrigin>,
    columns: Vec<String>,
    /// The header's line (a sheet's row).
    header_line: u64,
    rows: Vec<(u64, csv::StringRecord)>,
    /// `# key = value` comment lines: key → (value, line).
    pub metadata: BTreeMap<String, (String, u64)>,
}

/// Where a [`Table`] read from a workbook sits: its sheet and the header's first
/// column (0-based), so a cell's location is its `sheet!A1` address.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SheetOrigin {
    /// The worksheet's name.
    pub name: String,
    /// The 0-based column of the header's first cell.
    pub first_column: u32,
    /// Every sheet of the workbook, in order (so a message can say which others
    /// there are).
    pub sheets: Vec<String>,
    /// True when the sheet was asked for by name or number (not the first by default).
    pub chosen: bool,
}

impl SheetOrigin {
    /// What a missing-columns message says about the sheet it read.
    pub fn note(&self, expected: &[String]) -> SheetNote {
        SheetNote {
            sheet: self.name.clone(),
            sheets: self.sheets.clone(),
            chosen: self.chosen,
            expected: expected.to_vec(),
        }
    }
}

/// The sheet a table lacking columns was read from, and the columns expected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SheetNote {
    /// The sheet read.
    pub sheet: String,
    /// Every sheet of the workbook.
    pub sheets: Vec<String>,
    /// True when the sheet was asked for.
    pub chosen: bool,
    /// The columns the reader expected.
    pub expected: Vec<String>,
}

impl fmt::Display for SheetNote {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "; read sheet '{}'", self.sheet)?;
        if !self.chosen {
            write!(f, " (the first")?;
            if self.sheets.len() > 1 {
                write!(
                    f,
                    " of {}: choose another with --sheet or the profile's sheet key",
                    self.sheets
                        .iter()
                        .map(|n| format!("'{}'", clip(n)))
                        .collect::<Vec<_>>()
                        .join(", ")
                )?;
            }
            write!(f, ")")?;
        }
        write!(f, ", expected columns {}", self.expected.join(","))
    }
}

/// One data row of a [`Table`] or a [`RowReader`].
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    path: &'a Path,
    sheet: Option<&'a SheetOrigin>,
    columns: &'a [String],
    line: u64,
    record: &'a csv::StringRecord,
}

/// A CSV file read one line at a time, in bounded memory: a line is at most
/// [`MAX_LINE_BYTES`]; a UTF-8 byte-order mark at the start is skipped; `#` lines
/// are comments (`# key = value` ones are metadata, each key once); blank lines
/// are skipped; the first other line is the header.
#[derive(Debug)]
pub struct RowReader<R> {
    path: PathBuf,
    input: R,
    line: u64,
    bytes: u64,
    buf: Vec<u8>,
    /// One CSV parser for every line (building one costs more than parsing a
    /// line: its DFA), with its field buffers.
    core: csv_core::Reader,
    fields: Vec<u8>,
    ends: Vec<usize>,
    columns: Vec<String>,
    header_line: u64,
    metadata: BTreeMap<String, (String, u64)>,
    data_rows: u64,
}

impl RowReader<std::io::BufReader<std::fs::File>> {
    /// Opens `path` and reads up to its header, requiring every column in
    /// `required`.
    pub fn open(path: &Path, required: &[&str]) -> Result<Self, CsvError> {
        let file = std::fs::File::open(path)
            .map_err(|e| CsvError::new(Location::file(path), CsvErrorKind::Read(e)))?;
        Self::new(
            path,
            std::io::BufReader::with_capacity(64 * 1024, file),
            required,
        )
    }
}

impl<R: BufRead> RowReader<R> {
    /// Reads `input` (named `path` in messages) up to its header.
    pub fn new(path: &Path, input: R, required: &[&str]) -> Result<Self, CsvError> {
        let mut r = Self {
            path: path.to_path_buf(),
            input,
            line: 0,
            bytes: 0,
            buf: Vec::new(),
            core: csv_core::Reader::new(),
            fields: Vec::new(),
            ends: Vec::new(),
            columns: Vec::new(),
            header_line: 0,
            metadata: BTreeMap::new(),
            data_rows: 0,
        };
        let mut header = csv::StringRecord::new();
        let Some(line) = r.next_data_line(&mut header)? else {
            return Err(CsvError::new(
                Location::file(path),
                CsvErrorKind::Empty {
                    expected: required.iter().map(|c| c.to_string()).collect(),
                },
            ));
        };
        let at = |l: Option<u64>| match l {
            Some(l) => Location::line(path, l),
            None => Location::file(path),
        };
        r.columns = check_header(&at, &header, line, required)?;
        r.header_line = line;
        Ok(r)
    }

    /// The header's column names (lower-cased), in file order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// True when the header has `column`.
    pub fn has(&self, column: &str) -> bool {
        self.columns.iter().any(|c| c == column)
    }

    /// The file's name.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes read so far.
    pub fn bytes_read(&self) -> u64 {
        self.bytes
    }

    /// Metadata lines read so far: key → (value, line).
    pub fn metadata(&self) -> &BTreeMap<String, (String, u64)> {
        &self.metadata
    }

    /// Reads the next data row into `record`, checked against the header; its
    /// line number, or `None` at the end of the file.
    pub fn next_record(&mut self, record: &mut csv::StringRecord) -> Result<Option<u64>, CsvError> {
        let Some(line) = self.next_data_line(record)? else {
            return Ok(None);
        };
        if record.len() != self.columns.len() {
            return Err(CsvError::new(
                Location::line(&self.path, line),
                CsvErrorKind::FieldCount {
                    fields: record.len(),
                    header: self.columns.clone(),
                },
            ));
        }
        self.data_rows += 1;
        Ok(Some(line))
    }

    /// Data rows read so far.
    pub fn data_rows(&self) -> u64 {
        self.data_rows
    }

    /// The row `record` read from `line`, for its typed cells.
    pub fn row<'a>(&'a self, line: u64, record: &'a csv::StringRecord) -> Row<'a> {
        Row {
            path: &self.path,
            sheet: None,
            columns: &self.columns,
            line,
            record,
        }
    }

    /// Reads one line (at most [`MAX_LINE_BYTES`]) into `self.buf`, without its
    /// `\n`; false at the end of the input.
    fn read_line(&mut self) -> Result<bool, CsvError> {
        self.buf.clear();
        self.line += 1;
        let at = Location::line(&self.path, self.line);
        let mut any = false;
        loop {
            let chunk = match self.input.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(CsvError::new(at, CsvErrorKind::Read(e))),
            };
            if chunk.is_empty() {
                return Ok(any);
            }
            any = true;
            let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i, true),
                None => (chunk.len(), false),
            };
            if self.buf.len() + take > MAX_LINE_BYTES {
                return Err(CsvError::new(
                    at,
                    CsvErrorKind::LineTooLong {
                        max: MAX_LINE_BYTES,
                    },
                ));
            }
            self.buf
                .extend_from_slice(chunk.get(..take).unwrap_or_default());
            let consumed = if done { take + 1 } else { take };
            self.input.consume(consumed);
            self.bytes += consumed as u64;
            if done {
                return Ok(true);
            }
        }
    }

    /// The next line that is not a comment or blank, parsed into `record`.
    fn next_data_line(&mut self, record: &mut csv::StringRecord) -> Result<Option<u64>, CsvError> {
        while self.read_line()? {
            let n = self.line;
            if self.buf.last() == Some(&b'\r') {
                self.buf.pop();
            }
            if n == 1 && self.buf.starts_with(b"\xEF\xBB\xBF") {
                self.buf.drain(..3);
            }
            if let Some(rest) = self.buf.strip_prefix(b"#") {
                let Ok(text) = std::str::from_utf8(rest) else {
                    return Err(CsvError::new(
                        Location::line(&self.path, n),
                        CsvErrorKind::CommentNotUtf8,
                    ));
                };
                if let Some((k, v)) = text.split_once('=') {
                    let key = k.trim().to_ascii_lowercase();
                    if !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                    {
                        if let Some((_, first_line)) = self.metadata.get(&key) {
                            return Err(CsvError::new(
                                Location::line(&self.path, n),
                                CsvErrorKind::DuplicateMetadata {
                                    key,
                                    first_line: *first_line,
                                },
                            ));
                        }
                        self.metadata.insert(key, (v.trim().to_string(), n));
                    }
                }
                continue;
            }
            if self.buf.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            self.parse_line(record)
                .map_err(|kind| CsvError::new(Location::line(&self.path, n), kind))?;
            return Ok(Some(n));
        }
        Ok(None)
    }

    /// Splits the line in `self.buf` into `record`'s fields (RFC 4180 quoting,
    /// each field trimmed), as `csv` would.
    fn parse_line(&mut self, record: &mut csv::StringRecord) -> Result<(), CsvErrorKind> {
        use csv_core::ReadRecordResult as R;
        self.core.reset();
        // A line of n bytes has at most n bytes of fields and n + 1 fields.
        self.fields.resize(self.buf.len() + 1, 0);
        self.ends.resize(self.buf.len() + 2, 0);
        let (mut input, mut nout, mut nend) = (self.buf.as_slice(), 0, 0);
        loop {
            let (Some(out), Some(ends)) = (self.fields.get_mut(nout..), self.ends.get_mut(nend..))
            else {
                return Err(CsvErrorKind::LineTooLong {
                    max: MAX_LINE_BYTES,
                });
            };
            // Field ends count from the record's start, across calls.
            let (res, i, o, e) = self.core.read_record(input, out, ends);
            input = input.get(i..).unwrap_or_default();
            nout += o;
            nend += e;
            match res {
                R::InputEmpty => continue,
                R::Record | R::End => break,
                R::OutputFull | R::OutputEndsFull => {
                    let (f, e) = (self.fields.len(), self.ends.len());
                    self.fields.resize(f * 2 + 1, 0);
                    self.ends.resize(e * 2 + 1, 0);
                }
            }
        }
        record.clear();
        let mut start = 0;
        for &end in self.ends.get(..nend).unwrap_or_default() {
            let field = self.fields.get(start..end).unwrap_or_default();
            let text = std::str::from_utf8(field).map_err(|_| CsvErrorKind::NotUtf8)?;
            record.push_field(text.trim());
            start = end;
        }
        Ok(())
    }
}

impl Table {
    /// Reads `path`, requiring every column in `required` (at most
    /// [`MAX_TABLE_ROWS`] rows and [`MAX_TABLE_BYTES`] bytes).
    pub fn read(path: &Path, required: &[&str]) -> Result<Self, CsvError> {
        let r = RowReader::open(path, required)?;
        Self::collect(r)
    }

    /// Parses CSV `bytes` as if read from `path`.
    pub fn parse(path: &Path, bytes: &[u8], required: &[&str]) -> Result<Self, CsvError> {
        Self::collect(RowReader::new(path, bytes, required)?)
    }

    fn collect<R: BufRead>(mut r: RowReader<R>) -> Result<Self, CsvError> {
        let mut rows = Vec::new();
        let mut rec = csv::StringRecord::new();
        while let Some(line) = r.next_record(&mut rec)? {
            if rows.len() >= MAX_TABLE_ROWS || r.bytes_read() > MAX_TABLE_BYTES {
                return Err(CsvError::new(
                    Location::line(&r.path, line),
                    CsvErrorKind::TooLarge {
                        max_rows: MAX_TABLE_ROWS,
                        max_bytes: MAX_TABLE_BYTES,
                    },
                ));
            }
            rows.push((line, rec.clone()));
        }
        if rows.is_empty() {
            return Err(CsvError::new(
                Location::file(&r.path),
                CsvErrorKind::NoDataRows,
            ));
        }
        Ok(Self {
            path: r.path,
            sheet: None,
            columns: r.columns,
            header_line: r.header_line,
            rows,
            metadata: r.metadata,
        })
    }

    /// A worksheet's table: the header (its row and cells, from the origin's
    /// first column), the data rows (sheet row, cells), the `# key = value`
    /// metadata; checked as a CSV file's header is.
    pub fn from_sheet(
        path: &Path,
        sheet: SheetOrigin,
        header: (u64, Vec<String>),
        rows: Vec<(u64, Vec<String>)>,
        metadata: BTreeMap<String, (String, u64)>,
        required: &[&str],
    ) -> Result<Self, CsvError> {
        let at = |l: Option<u64>| match l {
            Some(l) => Location::sheet_row(path, &sheet.name, l),
            None => Location::sheet(path, &sheet.name),
        };
        let (line, cells) = header;
        let expected: Vec<String> = required.iter().map(|c| c.to_string()).collect();
        let columns = check_header(&at, &csv::StringRecord::from(cells), line, required).map_err(
            |mut e| {
                if let CsvErrorKind::MissingColumns { sheet: note, .. } = &mut e.kind {
                    *note = Some(Box::new(sheet.note(&expected)));
                }
                e
            },
        )?;
        if rows.len() > MAX_TABLE_ROWS {
            return Err(CsvError::new(
                at(None),
                CsvErrorKind::TooLarge {
                    max_rows: MAX_TABLE_ROWS,
                    max_bytes: MAX_TABLE_BYTES,
                },
            ));
        }
        if rows.is_empty() {
            return Err(CsvError::new(at(None), CsvErrorKind::NoDataRows));
        }
        let rows = rows
            .into_iter()
            .map(|(l, cells)| (l, csv::StringRecord::from(cells)))
            .collect();
        Ok(Self {
            path: path.to_path_buf(),
            sheet: Some(sheet),
            columns,
            header_line: line,
            rows,
            metadata,
        })
    }

    /// The worksheet this table came from, for a workbook.
    pub fn sheet(&self) -> Option<&SheetOrigin> {
        self.sheet.as_ref()
    }

    /// Where the whole input is, for messages (the file, or the file's sheet).
    pub fn file_location(&self) -> Location {
        match &self.sheet {
            Some(s) => Location::sheet(&self.path, &s.name),
            None => Location::file(&self.path),
        }
    }

    /// Where the header is (its line, or its sheet row), for messages.
    pub fn header_location(&self) -> Location {
        self.line_location(self.header_line)
    }

    /// Where a row (a CSV line, a sheet row) is, for messages.
    pub fn line_location(&self, line: u64) -> Location {
        match &self.sheet {
            Some(s) => Location::sheet_row(&self.path, &s.name, line),
            None => Location::line(&self.path, line),
        }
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
            path: &self.path,
            sheet: self.sheet.as_ref(),
            columns: &self.columns,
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
                    self.line_location(*line),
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
    /// The file this row came from.
    pub fn path(&self) -> &'a Path {
        self.path
    }

    /// The 1-based line number of this row.
    pub fn line(&self) -> u64 {
        self.line
    }

    fn cell(&self, column: &str) -> Option<&'a str> {
        let i = self.columns.iter().position(|c| c == column)?;
        self.record.get(i)
    }

    /// Whether the file has `column` (so an empty cell is missing data, not an
    /// absent optional column).
    pub fn has_column(&self, column: &str) -> bool {
        self.columns.iter().any(|c| c == column)
    }

    /// Where a cell of this row is, for error messages (`f.csv:14: column 'gy'`,
    /// or `f.xlsx: Log!C14 (row 14, column C 'gy')`).
    pub fn location(&self, column: &str) -> Location {
        match self.sheet {
            Some(s) => {
                let i = self.columns.iter().position(|c| c == column);
                match i.and_then(|i| u32::try_from(i).ok()) {
                    Some(i) => Location::sheet_cell(
                        self.path,
                        &s.name,
                        self.line,
                        s.first_column.saturating_add(i),
                        Some(column),
                    ),
                    None => {
                        Location::in_sheet(self.path, &s.name, Some(self.line), None, Some(column))
                    }
                }
            }
            None => Location::cell(self.path, self.line, column),
        }
    }

    /// Where this row is, for error messages.
    pub fn row_location(&self) -> Location {
        match self.sheet {
            Some(s) => Location::sheet_row(self.path, &s.name, self.line),
            None => Location::line(self.path, self.line),
        }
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

/// The header's column names (lower-cased), checked: present, named, unique, with
/// every required column.
fn check_header(
    at: &dyn Fn(Option<u64>) -> Location,
    header: &csv::StringRecord,
    line: u64,
    required: &[&str],
) -> Result<Vec<String>, CsvError> {
    if header.iter().all(str::is_empty) {
        return Err(CsvError::new(
            at(None),
            CsvErrorKind::Empty {
                expected: required.iter().map(|c| c.to_string()).collect(),
            },
        ));
    }
    let columns: Vec<String> = header.iter().map(str::to_ascii_lowercase).collect();
    for (i, c) in columns.iter().enumerate() {
        if c.is_empty() {
            return Err(CsvError::new(
                at(Some(line)),
                CsvErrorKind::UnnamedColumn { index: i + 1 },
            ));
        }
        if columns.iter().take(i).any(|d| d == c) {
            return Err(CsvError::new(
                at(Some(line)),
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
            at(Some(line)),
            CsvErrorKind::MissingColumns {
                missing,
                header: columns.into(),
                sheet: None,
            },
        ));
    }
    Ok(columns)
}

/// `s` as a finite number (the one parse of every numeric cell).
pub fn parse_finite(s: &str) -> Result<f64, NumberError> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(NumberError::NotFinite(clip(s))),
        Err(_) => Err(NumberError::NotANumber(clip(s))),
    }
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
    fn lines_split_as_the_csv_crate_splits_them() {
        // The reused csv-core parser against a fresh `csv` reader per line (what
        // this reader did before), on quoting, trimming and empty-field cases.
        let lines = [
            "a,b",
            " a , b ",
            "\"x, y\",z",
            "\" x \",\"q\"\"r\"",
            "  \"q\"\"r\" ,3",
            ",,",
            "a,",
            "\"unterminated,b",
            "\"\"",
            "é,ü ,\t1\t",
        ];
        for line in lines {
            let mut theirs = csv::StringRecord::new();
            csv::ReaderBuilder::new()
                .has_headers(false)
                .flexible(true)
                .trim(csv::Trim::All)
                .from_reader(line.as_bytes())
                .read_record(&mut theirs)
                .unwrap();
            let text = format!("h\n{line}\n");
            let mut r = RowReader::new(Path::new("f.csv"), text.as_bytes(), &[]).unwrap();
            let mut ours = csv::StringRecord::new();
            // Compare cells, not the row (its field count need not match the header).
            let _ = r.next_data_line(&mut ours).unwrap();
            assert_eq!(
                ours.iter().collect::<Vec<_>>(),
                theirs.iter().collect::<Vec<_>>(),
                "{line}"
            );
        }
        let bad = RowReader::new(Path::new("f.csv"), &b"h\na,\xff\n"[..], &[]);
        let mut rec = csv::StringRecord::new();
        let e = bad.unwrap().next_data_line(&mut rec).unwrap_err();
        assert_eq!(e.to_string(), "f.csv:2: not valid UTF-8 text");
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
