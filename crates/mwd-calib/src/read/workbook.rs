//! Workbooks (`.xlsx`, `.ods`) read with calamine wherever a stand file or a
//! schedule is read: one worksheet becomes the same [`Table`] a CSV file does, so
//! the stand and schedule readers check it the same way and its errors name the
//! cell as `sheet!A1` with its row and column.
//!
//! A worksheet is read like a CSV file: blank rows are skipped, a row whose first
//! value starts with `#` is a comment (`# key = value` is metadata), the first other
//! row is the header (from its first to its last non-empty cell). Numbers are read
//! as numbers (a formula's cached value, as the workbook saved it); a text cell
//! holding a number is accepted; a date/time, boolean or error cell where a number
//! is needed is an error naming the cell. Merged cells below the header are refused
//! (an `.xlsx` records them; an `.ods` covered cell reads as empty, so a required
//! number there is an "empty cell" error).
//!
//! Bounds, so a hostile workbook cannot exhaust memory: the file is read to at most
//! [`MAX_TABLE_BYTES`]; every member of the zip archive is decompressed once (and
//! dropped) before calamine opens it, at most [`MAX_UNPACKED_BYTES`] in all; an
//! `.xlsx` sheet is streamed cell by cell, refusing a cell right of
//! [`MAX_SHEET_COLUMNS`] or more than [`MAX_SHEET_CELLS`] cells (calamine's own
//! dense range would allocate the whole rectangle a far cell spans). An `.ods`
//! sheet is read by calamine whole; its repeated-cell expansion is capped by
//! calamine at 100 million cells.

use crate::read::csv::{CsvError, CsvErrorKind, SheetOrigin, Table, MAX_TABLE_BYTES};
use crate::read::input::{column_letters, Location};
use calamine::{Data, DataRef, Ods, Reader, Xlsx};
use std::collections::BTreeMap;
use std::io::{Cursor, Read};
use std::path::Path;

/// Most bytes all members of a workbook's zip archive may decompress to.
pub const MAX_UNPACKED_BYTES: u64 = MAX_TABLE_BYTES;
/// Most columns a worksheet may use (a stand log has about fifteen).
pub const MAX_SHEET_COLUMNS: u32 = 256;
/// Most non-empty cells a worksheet may have.
pub const MAX_SHEET_CELLS: usize = 16_000_000;

/// What a file is, by its name's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated text (any other extension).
    Csv,
    /// Office Open XML workbook (`.xlsx`, `.xlsm`).
    Xlsx,
    /// OpenDocument spreadsheet (`.ods`).
    Ods,
}

impl Format {
    /// The format `path`'s extension names; `.xls` and `.xlsb` (binary workbooks,
    /// not read) are an error saying what to save instead.
    pub fn of(path: &Path) -> Result<Self, CsvError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "xlsx" | "xlsm" => Ok(Format::Xlsx),
            "ods" => Ok(Format::Ods),
            "xls" | "xlsb" => Err(CsvError::new(
                Location::file(path),
                CsvErrorKind::UnsupportedFormat(format!(".{ext}")),
            )),
            _ => Ok(Format::Csv),
        }
    }

    /// True for a workbook format.
    pub fn is_workbook(self) -> bool {
        self != Format::Csv
    }
}

/// Reads at most [`MAX_TABLE_BYTES`] of `path` (an endless input stops at the
/// bound): the bytes a table is parsed from and a certificate hashes.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, CsvError> {
    let at = || Location::file(path);
    let f = std::fs::File::open(path).map_err(|e| CsvError::new(at(), CsvErrorKind::Read(e)))?;
    let mut bytes = Vec::new();
    f.take(MAX_TABLE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| CsvError::new(at(), CsvErrorKind::Read(e)))?;
    if bytes.len() as u64 > MAX_TABLE_BYTES {
        return Err(CsvError::new(
            at(),
            CsvErrorKind::TooLarge {
                max_rows: crate::read::csv::MAX_TABLE_ROWS,
                max_bytes: MAX_TABLE_BYTES,
            },
        ));
    }
    Ok(bytes)
}

/// Parses `bytes` (read from `path`) as a table with every column in `required`:
/// a CSV file, or the worksheet `sheet` (default: the first) of a workbook.
/// `sheet` is ignored for a CSV file.
pub fn parse_table(
    path: &Path,
    bytes: &[u8],
    sheet: Option<&str>,
    required: &[&str],
) -> Result<Table, CsvError> {
    match Format::of(path)? {
        Format::Csv => Table::parse(path, bytes, required),
        f => {
            let (name, cells) = read_sheet(path, bytes, f, sheet)?;
            assemble(path, &name, cells, required)
        }
    }
}

/// Reads `path` (bounded) and parses it as [`parse_table`] does; the bytes too.
pub fn read_table(
    path: &Path,
    sheet: Option<&str>,
    required: &[&str],
) -> Result<(Vec<u8>, Table), CsvError> {
    let bytes = read_bytes(path)?;
    let table = parse_table(path, &bytes, sheet, required)?;
    Ok((bytes, table))
}

/// A worksheet's non-empty cells as text, by 0-based (row, column), and its
/// merged ranges.
#[derive(Debug, Default)]
struct SheetCells {
    cells: BTreeMap<u32, Vec<(u32, String)>>,
    count: usize,
    merged: Vec<((u32, u32), (u32, u32))>,
    /// Every sheet of the workbook.
    sheets: Vec<String>,
    /// The sheet was asked for.
    chosen: bool,
}

impl SheetCells {
    fn push(
        &mut self,
        at: impl Fn() -> Location,
        row: u32,
        col: u32,
        text: String,
    ) -> Result<(), CsvError> {
        if col >= MAX_SHEET_COLUMNS || self.count >= MAX_SHEET_CELLS {
            return Err(CsvError::new(
                at(),
                CsvErrorKind::SheetTooLarge {
                    max_column: column_letters(MAX_SHEET_COLUMNS - 1),
                    max_cells: MAX_SHEET_CELLS,
                },
            ));
        }
        self.count += 1;
        self.cells.entry(row).or_default().push((col, text));
        Ok(())
    }
}

fn format_name(f: Format) -> &'static str {
    match f {
        Format::Xlsx => ".xlsx",
        _ => ".ods",
    }
}

/// Decompresses every member of the zip archive once, to a sink, refusing more
/// than [`MAX_UNPACKED_BYTES`] in all (a zip bomb stops at the bound).
fn check_unpacked(path: &Path, bytes: &[u8], f: Format) -> Result<(), CsvError> {
    let bad = |m: String| {
        CsvError::new(
            Location::file(path),
            CsvErrorKind::NotAWorkbook {
                format: format_name(f),
                message: m,
            },
        )
    };
    let mut z = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| bad(e.to_string()))?;
    let mut total = 0_u64;
    for i in 0..z.len() {
        let member = z.by_index(i).map_err(|e| bad(e.to_string()))?;
        let left = MAX_UNPACKED_BYTES.saturating_sub(total);
        let n = std::io::copy(&mut member.take(left + 1), &mut std::io::sink())
            .map_err(|e| bad(e.to_string()))?;
        total = total.saturating_add(n);
        if total > MAX_UNPACKED_BYTES {
            return Err(CsvError::new(
                Location::file(path),
                CsvErrorKind::Unpacked {
                    max_bytes: MAX_UNPACKED_BYTES,
                },
            ));
        }
    }
    Ok(())
}

/// The sheet `want` names among `names`: an exact name, else the one name equal
/// ignoring case, else a 1-based index; the first sheet when `want` is `None`.
pub fn choose_sheet(path: &Path, names: &[String], want: Option<&str>) -> Result<String, CsvError> {
    let missing = |name: &str| {
        CsvError::new(
            Location::file(path),
            CsvErrorKind::NoSuchSheet {
                name: crate::read::csv::clip(name),
                sheets: names.iter().map(|n| crate::read::csv::clip(n)).collect(),
            },
        )
    };
    let Some(want) = want else {
        return names.first().cloned().ok_or_else(|| missing("1"));
    };
    if let Some(n) = names.iter().find(|n| *n == want) {
        return Ok(n.clone());
    }
    let folded: Vec<&String> = names
        .iter()
        .filter(|n| n.to_lowercase() == want.to_lowercase())
        .collect();
    if let [one] = folded.as_slice() {
        return Ok((*one).clone());
    }
    if let Ok(i) = want.trim().parse::<usize>() {
        if let Some(n) = i.checked_sub(1).and_then(|i| names.get(i)) {
            return Ok(n.clone());
        }
    }
    Err(missing(want))
}

/// A cell's text as the table holds it: numbers in Rust's shortest round-trip
/// form (so parsing it back gives the same `f64`), text trimmed, anything else
/// as words that say what it is (and are not a number).
fn text_of(v: &DataRef<'_>) -> Option<String> {
    Some(match v {
        DataRef::Empty => return None,
        DataRef::Int(i) => i.to_string(),
        DataRef::Float(f) => format!("{f}"),
        DataRef::String(s) => s.trim().to_string(),
        DataRef::SharedString(s) => s.trim().to_string(),
        DataRef::Bool(b) => if *b { "TRUE" } else { "FALSE" }.to_string(),
        DataRef::DateTime(d) => format!("date/time {}", d.as_f64()),
        DataRef::DateTimeIso(s) => format!("date/time {s}"),
        DataRef::DurationIso(s) => format!("duration {s}"),
        DataRef::Error(e) => format!("formula error {e}"),
    })
}

fn data_ref(d: &Data) -> DataRef<'_> {
    match d {
        Data::Int(i) => DataRef::Int(*i),
        Data::Float(f) => DataRef::Float(*f),
        Data::String(s) => DataRef::SharedString(s),
        Data::Bool(b) => DataRef::Bool(*b),
        Data::DateTime(d) => DataRef::DateTime(*d),
        Data::DateTimeIso(s) => DataRef::DateTimeIso(s.clone()),
        Data::DurationIso(s) => DataRef::DurationIso(s.clone()),
        Data::Error(e) => DataRef::Error(e.clone()),
        Data::Empty => DataRef::Empty,
    }
}

/// The chosen sheet's name and cells.
fn read_sheet(
    path: &Path,
    bytes: &[u8],
    f: Format,
    want: Option<&str>,
) -> Result<(String, SheetCells), CsvError> {
    check_unpacked(path, bytes, f)?;
    let bad = |m: String| {
        CsvError::new(
            Location::file(path),
            CsvErrorKind::NotAWorkbook {
                format: format_name(f),
                message: m,
            },
        )
    };
    let mut out = SheetCells::default();
    match f {
        Format::Xlsx => {
            let mut wb: Xlsx<_> = Xlsx::new(Cursor::new(bytes)).map_err(|e| bad(e.to_string()))?;
            let name = choose_sheet(path, &wb.sheet_names(), want)?;
            out.sheets = wb.sheet_names();
            out.chosen = want.is_some();
            let bad_sheet = |m: String| {
                CsvError::new(
                    Location::sheet(path, &name),
                    CsvErrorKind::NotAWorkbook {
                        format: ".xlsx",
                        message: m,
                    },
                )
            };
            out.merged = wb
                .merge_cells_by_sheet_name(&name)
                .map_err(|e| bad_sheet(e.to_string()))?
                .into_iter()
                .map(|d| (d.start, d.end))
                .collect();
            let mut cells = wb
                .worksheet_cells_reader(&name)
                .map_err(|e| bad_sheet(e.to_string()))?;
            while let Some(cell) = cells.next_cell().map_err(|e| bad_sheet(e.to_string()))? {
                let (r, c) = cell.get_position();
                if let Some(t) = text_of(cell.get_value()) {
                    let at = || Location::sheet_cell(path, &name, u64::from(r) + 1, c, None);
                    out.push(at, r, c, t)?;
                }
            }
            Ok((name, out))
        }
        _ => {
            let mut wb: Ods<_> = Ods::new(Cursor::new(bytes)).map_err(|e| bad(e.to_string()))?;
            let name = choose_sheet(path, &wb.sheet_names(), want)?;
            out.sheets = wb.sheet_names();
            out.chosen = want.is_some();
            let range = wb.worksheet_range(&name).map_err(|e| {
                CsvError::new(
                    Location::sheet(path, &name),
                    CsvErrorKind::NotAWorkbook {
                        format: ".ods",
                        message: e.to_string(),
                    },
                )
            })?;
            let (r0, c0) = range.start().unwrap_or((0, 0));
            for (dr, dc, v) in range.used_cells() {
                let (Ok(dr), Ok(dc)) = (u32::try_from(dr), u32::try_from(dc)) else {
                    continue;
                };
                let (r, c) = (r0.saturating_add(dr), c0.saturating_add(dc));
                if let Some(t) = text_of(&data_ref(v)) {
                    let at = || Location::sheet_cell(path, &name, u64::from(r) + 1, c, None);
                    out.push(at, r, c, t)?;
                }
            }
            Ok((name, out))
        }
    }
}

/// `A1:B3` for 0-based corners.
fn range_text(start: (u32, u32), end: (u32, u32)) -> String {
    format!(
        "{}{}:{}{}",
        column_letters(start.1),
        u64::from(start.0) + 1,
        column_letters(end.1),
        u64::from(end.0) + 1
    )
}

/// The table of a sheet's cells: comments and metadata, the header, the data rows.
fn assemble(
    path: &Path,
    sheet: &str,
    mut s: SheetCells,
    required: &[&str],
) -> Result<Table, CsvError> {
    let mut metadata: BTreeMap<String, (String, u64)> = BTreeMap::new();
    let mut header: Option<(u64, u32, u32, Vec<String>)> = None;
    let mut rows = Vec::new();
    for (r, mut cells) in std::mem::take(&mut s.cells) {
        cells.sort_by_key(|c| c.0);
        cells.retain(|c| !c.1.is_empty());
        let line = u64::from(r) + 1;
        let Some((first_col, first)) = cells.first() else {
            continue;
        };
        let first_col = *first_col;
        if let Some(rest) = first.strip_prefix('#') {
            if let Some((k, v)) = rest.split_once('=') {
                let key = k.trim().to_ascii_lowercase();
                if !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                    if let Some((_, first_line)) = metadata.get(&key) {
                        return Err(CsvError::new(
                            Location::sheet_cell(path, sheet, line, first_col, None),
                            CsvErrorKind::DuplicateMetadata {
                                key,
                                first_line: *first_line,
                            },
                        ));
                    }
                    metadata.insert(key, (v.trim().to_string(), line));
                }
            }
            continue;
        }
        match &header {
            None => {
                let last = cells.last().map_or(first_col, |c| c.0);
                let mut names = vec![String::new(); (last - first_col + 1) as usize];
                for (c, t) in cells {
                    if let Some(slot) = names.get_mut((c - first_col) as usize) {
                        *slot = t;
                    }
                }
                header = Some((line, first_col, last, names));
            }
            Some((_, c0, c1, _)) => {
                let mut record = vec![String::new(); (c1 - c0 + 1) as usize];
                for (c, t) in cells {
                    match record.get_mut(c.wrapping_sub(*c0) as usize) {
                        Some(slot) if c >= *c0 => *slot = t,
                        _ => {
                            return Err(CsvError::new(
                                Location::sheet_cell(path, sheet, line, c, None),
                                CsvErrorKind::BeyondHeader {
                                    last: column_letters(*c1),
                                },
                            ))
                        }
                    }
                }
                rows.push((line, record));
            }
        }
    }
    let Some((line, c0, c1, names)) = header else {
        return Err(CsvError::new(
            Location::sheet(path, sheet),
            CsvErrorKind::Empty {
                expected: required.iter().map(|c| c.to_string()).collect(),
            },
        ));
    };
    let header_row = u32::try_from(line - 1).unwrap_or(u32::MAX);
    for &(start, end) in &s.merged {
        // A merge below the header, over the table's columns, hides values.
        if end.0 > header_row && start.1 <= c1 && end.1 >= c0 {
            return Err(CsvError::new(
                Location::sheet_cell(path, sheet, u64::from(start.0) + 1, start.1, None),
                CsvErrorKind::MergedCells {
                    range: range_text(start, end),
                },
            ));
        }
    }
    Table::from_sheet(
        path,
        SheetOrigin {
            name: sheet.to_string(),
            first_column: c0,
            sheets: std::mem::take(&mut s.sheets),
            chosen: s.chosen,
        },
        (line, names),
        rows,
        metadata,
        required,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(rows: &[(u32, &[(u32, &str)])]) -> SheetCells {
        let mut s = SheetCells::default();
        for (r, cs) in rows {
            for (c, t) in *cs {
                s.push(|| Location::file(Path::new("x")), *r, *c, t.to_string())
                    .unwrap();
            }
        }
        s
    }

    #[test]
    fn a_sheet_reads_like_a_csv_file_with_cells_located_as_a1() {
        let s = cells(&[
            (0, &[(1, "# dip_deg = 57.16")]),
            (2, &[(1, "a"), (2, "B")]),
            (3, &[(1, "1"), (2, "2.5")]),
            (5, &[(1, "x")]),
        ]);
        let t = assemble(Path::new("w.xlsx"), "Log", s, &["a", "b"]).unwrap();
        assert_eq!(t.columns(), ["a", "b"]);
        assert_eq!(t.metadata_number("dip_deg").unwrap(), Some(57.16));
        let rows: Vec<_> = t.rows().collect();
        assert_eq!(rows[0].number("b").unwrap(), 2.5);
        assert_eq!(
            rows[1].number("a").unwrap_err().to_string(),
            "w.xlsx: Log!B6 (row 6, column B 'a'): 'x' is not a number"
        );
        assert_eq!(
            rows[1].number("b").unwrap_err().to_string(),
            "w.xlsx: Log!C6 (row 6, column C 'b'): empty cell, expected a number"
        );
    }

    #[test]
    fn a_value_beyond_the_header_and_a_merge_below_it_are_refused() {
        let s = cells(&[(0, &[(0, "a"), (1, "b")]), (1, &[(0, "1"), (3, "9")])]);
        let e = assemble(Path::new("w.ods"), "S", s, &["a"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "w.ods: S!D2 (row 2, column D): a value beyond the header's last column (B): each value needs a named column"
        );
        let mut s = cells(&[(0, &[(0, "a"), (1, "b")]), (1, &[(0, "1"), (1, "2")])]);
        s.merged.push(((1, 1), (3, 1)));
        let e = assemble(Path::new("w.xlsx"), "S", s, &["a"]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("w.xlsx: S!B2 (row 2, column B): cells B2:B4 are merged"),
            "{e}"
        );
    }

    #[test]
    fn sheets_are_chosen_by_name_then_case_then_index() {
        let names: Vec<String> = ["Log", "Positions"].map(String::from).to_vec();
        let p = Path::new("w.xlsx");
        assert_eq!(choose_sheet(p, &names, None).unwrap(), "Log");
        assert_eq!(
            choose_sheet(p, &names, Some("positions")).unwrap(),
            "Positions"
        );
        assert_eq!(choose_sheet(p, &names, Some("2")).unwrap(), "Positions");
        assert_eq!(
            choose_sheet(p, &names, Some("Data"))
                .unwrap_err()
                .to_string(),
            "w.xlsx: no sheet 'Data' (the workbook has: Log, Positions)"
        );
    }

    #[test]
    fn numbers_keep_every_bit_through_their_text() {
        for v in [0.1, 1.0 / 3.0, -32768.0, 1e-300, 6.02214076e23, 53650.0] {
            let t = text_of(&DataRef::Float(v)).unwrap();
            assert_eq!(t.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{t}");
        }
    }
}
