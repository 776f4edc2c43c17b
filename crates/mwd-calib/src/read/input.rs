//! Where in an input file something is wrong (file, line, column; in a workbook the
//! sheet and its `A1`-style cell), so every error read from a file can send a
//! technician straight to the bad cell.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input file something is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<u64>,
    /// The column, when known; for a workbook, the sheet (and `line` is the
    /// sheet's 1-based row).
    pub column: Option<Column>,
}

/// A column of a text file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Column {
    /// A CSV column, by its header name.
    Named(String),
    /// A 1-based character column (JSON).
    Number(u64),
    /// A worksheet and, when known, its column (boxed: an error stays small).
    Sheet(Box<SheetColumn>),
}

/// Where in a workbook: the worksheet and, when known, the column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SheetColumn {
    /// The worksheet's name.
    pub sheet: String,
    /// The 0-based column index (`A` is 0).
    pub index: Option<u32>,
    /// The header's name for the column (lower-cased).
    pub name: Option<String>,
}

/// A 0-based column index as a spreadsheet's letters (`0` → `A`, `26` → `AA`).
pub fn column_letters(index: u32) -> String {
    let mut n = u64::from(index) + 1;
    let mut out = Vec::new();
    while n > 0 {
        let r = ((n - 1) % 26) as u8;
        out.push(char::from(b'A' + r));
        n = (n - 1) / 26;
    }
    out.iter().rev().collect()
}

/// A sheet name as a cell reference writes it: quoted (`'Run 1'!A1`) unless it is
/// letters, digits and `_`.
fn sheet_ref(name: &str) -> String {
    if !name.is_empty() && name.chars().all(|c| c.is_alphanumeric() || c == '_') {
        name.to_string()
    } else {
        format!("'{}'", name.replace('\'', "''"))
    }
}

impl Location {
    /// The whole file.
    pub fn file(file: &Path) -> Self {
        Self {
            file: file.to_path_buf(),
            line: None,
            column: None,
        }
    }
    /// A line of the file.
    pub fn line(file: &Path, line: u64) -> Self {
        Self {
            file: file.to_path_buf(),
            line: Some(line),
            column: None,
        }
    }
    /// A named column on a line.
    pub fn cell(file: &Path, line: u64, column: impl Into<String>) -> Self {
        Self {
            file: file.to_path_buf(),
            line: Some(line),
            column: Some(Column::Named(column.into())),
        }
    }
    /// A worksheet, a row of it, a column of that row: the general form of
    /// [`Location::sheet`], [`Location::sheet_row`] and [`Location::sheet_cell`].
    pub fn in_sheet(
        file: &Path,
        sheet: &str,
        row: Option<u64>,
        index: Option<u32>,
        name: Option<&str>,
    ) -> Self {
        Self {
            file: file.to_path_buf(),
            line: row,
            column: Some(Column::Sheet(Box::new(SheetColumn {
                sheet: sheet.to_string(),
                index,
                name: name.map(str::to_string),
            }))),
        }
    }
    /// A worksheet of a workbook.
    pub fn sheet(file: &Path, sheet: &str) -> Self {
        Self::in_sheet(file, sheet, None, None, None)
    }
    /// A row (1-based) of a worksheet.
    pub fn sheet_row(file: &Path, sheet: &str, row: u64) -> Self {
        Self::in_sheet(file, sheet, Some(row), None, None)
    }
    /// A cell of a worksheet: 1-based row, 0-based column, the header's name.
    pub fn sheet_cell(file: &Path, sheet: &str, row: u64, index: u32, name: Option<&str>) -> Self {
        Self::in_sheet(file, sheet, Some(row), Some(index), name)
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(Column::Sheet(c)) = &self.column {
            // `log.xlsx: Log!F7 (row 7, column F 'accx')`, `log.xlsx: Log row 7`,
            // `log.xlsx: sheet 'Log'`.
            let sheet = sheet_ref(&c.sheet);
            return match (self.line, c.index, &c.name) {
                (Some(r), Some(i), name) => {
                    let l = column_letters(i);
                    write!(f, ": {sheet}!{l}{r} (row {r}, column {l}")?;
                    if let Some(n) = name {
                        write!(f, " '{n}'")?;
                    }
                    f.write_str(")")
                }
                (Some(r), None, Some(n)) => write!(f, ": {sheet} row {r}: column '{n}'"),
                (Some(r), None, None) => write!(f, ": {sheet} row {r}"),
                (None, _, _) => write!(f, ": sheet '{}'", c.sheet),
            };
        }
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        match &self.column {
            Some(Column::Named(c)) => write!(f, ": column '{c}'")?,
            Some(Column::Number(n)) => write!(f, ":{n}")?,
            Some(Column::Sheet(_)) => {}
            None => {}
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_letters_are_bijective_base_26() {
        // A…Z, then AA: no zero digit (ECMA-376 Part 1, §18.17.2.2 cell reference).
        let cases = [
            (0, "A"),
            (25, "Z"),
            (26, "AA"),
            (51, "AZ"),
            (52, "BA"),
            (701, "ZZ"),
        ];
        for (i, l) in cases {
            assert_eq!(column_letters(i), l);
        }
        assert_eq!(column_letters(702), "AAA");
        assert_eq!(column_letters(16_383), "XFD");
    }

    #[test]
    fn a_sheet_cell_reads_as_sheet_bang_a1_with_row_and_column() {
        let p = Path::new("log.xlsx");
        assert_eq!(
            Location::sheet_cell(p, "Log", 7, 5, Some("accx")).to_string(),
            "log.xlsx: Log!F7 (row 7, column F 'accx')"
        );
        assert_eq!(
            Location::sheet_cell(p, "Run 1", 2, 0, None).to_string(),
            "log.xlsx: 'Run 1'!A2 (row 2, column A)"
        );
        assert_eq!(
            Location::sheet_row(p, "Log", 3).to_string(),
            "log.xlsx: Log row 3"
        );
    }
}
