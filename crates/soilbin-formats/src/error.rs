//! Refusals of the parser: each names the file, the line (1-based, counting header lines) and,
//! for a cell, the column (1-based), what was found and what was expected.

/// Why a file breaks its format.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FormatError {
    /// A cell, a row or a column row that breaks the format.
    ///
    /// Display: `run-0002.csv:17:3 (column sinkage_m): expected a number, found "abc"`.
    #[error("{file}:{line}:{column} (column {column_name}): expected {expected}, found {found}")]
    Cell {
        file: String,
        line: usize,
        column: usize,
        /// Column name as the file (or its format) spells it.
        column_name: String,
        expected: String,
        /// What is there (quoted text, or a description).
        found: String,
    },
    /// A line-level problem that has no single column (a header key missing or given twice).
    #[error("{file}:{line}: expected {expected}, found {found}")]
    Line {
        file: String,
        line: usize,
        expected: String,
        found: String,
    },
    /// A file without a column row or without data rows.
    #[error("{file}:{line}: empty file: expected {expected}")]
    Empty {
        file: String,
        /// Line where the rows were expected.
        line: usize,
        expected: String,
    },
    /// Text that is not UTF-8 where the format needs text (header lines, the column row, text
    /// cells).
    #[error("{file}:{line}: expected UTF-8 text, found invalid bytes")]
    NotUtf8 { file: String, line: usize },
}

impl FormatError {
    /// The file the error is about.
    pub fn file(&self) -> &str {
        match self {
            FormatError::Cell { file, .. }
            | FormatError::Line { file, .. }
            | FormatError::Empty { file, .. }
            | FormatError::NotUtf8 { file, .. } => file,
        }
    }
}

/// Quote a cell for a message, shortened if long.
pub(crate) fn quote(cell: &[u8]) -> String {
    let s = String::from_utf8_lossy(cell);
    let mut out: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        out.push('…');
    }
    format!("{out:?}")
}
