//! Where in an input file something is wrong (file, line, column), so every error
//! read from a file can send a technician straight to the bad cell.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input file something is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<u64>,
    /// The column, when known.
    pub column: Option<Column>,
}

/// A column of a text file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Column {
    /// A CSV column, by its header name.
    Named(String),
    /// A 1-based character column (JSON).
    Number(u64),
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
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        match &self.column {
            Some(Column::Named(c)) => write!(f, ": column '{c}'")?,
            Some(Column::Number(n)) => write!(f, ":{n}")?,
            None => {}
        }
        Ok(())
    }
}
