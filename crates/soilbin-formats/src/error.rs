//! Refusals of the parser: each names the file, the line (1-based, counting header lines) and,
//! for a cell, the column (1-based), what was found and what was expected.

use std::fmt;

/// Why a file breaks its format.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FormatError {
    /// A cell, a row or a column row that breaks the format.
    ///
    /// Display: `run-0002.csv:17:3 (column sinkage_m): expected a number, found "abc"`, and
    /// where the bytes show what the file probably is, `; ` and the [`Hint`].
    #[error(
        "{file}:{line}:{column} (column {column_name}): expected {expected}, found {found}{}",
        hint.map_or_else(String::new, |h| format!("; {h}"))
    )]
    Cell {
        file: String,
        line: usize,
        column: usize,
        /// Column name as the file (or its format) spells it.
        column_name: String,
        expected: String,
        /// What is there (quoted text, or a description).
        found: String,
        /// What the file probably is, and what to do about it.
        hint: Option<Hint>,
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

/// What a refused file (or cell) probably is, added to a [`FormatError::Cell`] where the
/// bytes show it: a spreadsheet saved in another locale's CSV dialect, or a dropped sample
/// written as `NaN`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hint {
    /// The column row or the first data row is separated by semicolons (a spreadsheet's CSV in
    /// a locale whose decimal separator is the comma); `decimal_comma`: its numbers are written
    /// `0,123`.
    Semicolons { decimal_comma: bool },
    /// The column row or the first data row is separated by tabs.
    Tabs { decimal_comma: bool },
    /// `NaN`, `NA`, `n/a`, `#N/A` or `null` in a log's number cell: FORMATS.md's dropped sample
    /// is an empty cell (the row is left out and counted).
    NanInLog,
    /// The same in a summary table, where an empty cell is a value that was not reported.
    NanInSummary,
    /// The same in a plate or shear test, which takes no empty cells: the row goes.
    NanInSoilTest,
}

impl fmt::Display for Hint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let export = |f: &mut fmt::Formatter<'_>, sep: &str, decimal_comma: bool| {
            if decimal_comma {
                write!(
                    f,
                    "the file looks like a {sep}-separated export with decimal commas: save it comma-separated with decimal points (0.123, not 0,123)"
                )
            } else {
                write!(
                    f,
                    "the file looks like a {sep}-separated export: save it comma-separated"
                )
            }
        };
        match *self {
            Hint::Semicolons { decimal_comma } => export(f, "semicolon", decimal_comma),
            Hint::Tabs { decimal_comma } => export(f, "tab", decimal_comma),
            Hint::NanInLog => f.write_str(
                "leave a dropped sample empty (a row with an empty cell is left out and counted as dropped)",
            ),
            Hint::NanInSummary => f.write_str("leave a value that was not reported empty"),
            Hint::NanInSoilTest => f.write_str(
                "delete the row of a dropped sample (a plate or shear test takes no empty cells)",
            ),
        }
    }
}

/// Whether a cell is a spreadsheet's or a DAQ's word for a missing number: `NaN` (any case,
/// signed, `nan(ind)`), `NA`, `N/A`, `#N/A`, `null`.
pub(crate) fn is_nan_word(cell: &[u8]) -> bool {
    let s = String::from_utf8_lossy(cell).to_ascii_lowercase();
    let s = s.trim_start_matches(['+', '-']);
    matches!(s, "nan" | "na" | "n/a" | "#n/a" | "null") || s.starts_with("nan(")
}

/// The separator hint of a file whose parse failed: its column row (the first non-blank line
/// that is not a header line) and first data row, split by semicolons or tabs into two or more
/// cells where commas do not split them so, or holding numbers with decimal commas.
pub(crate) fn separator_hint(bytes: &[u8], header_prefix: Option<&str>) -> Option<Hint> {
    let text = String::from_utf8_lossy(bytes);
    let mut lines = text
        .lines()
        .map(|l| l.trim_start_matches('\u{feff}').trim())
        .filter(|l| !l.is_empty())
        .filter(|l| header_prefix.is_none_or(|p| !l.starts_with(p)));
    let column_row = lines.next()?;
    let data_row = lines.next().unwrap_or("");
    let decimal_comma_number = |c: &str| {
        let c = c.trim().trim_start_matches(['+', '-']);
        c.split_once(',').is_some_and(|(i, d)| {
            !d.is_empty()
                && i.bytes().all(|b| b.is_ascii_digit())
                && d.bytes().all(|b| b.is_ascii_digit())
        })
    };
    let split_by = |sep: char| {
        let rows = [column_row, data_row];
        let separated = rows.iter().any(|l| {
            let cells = l.split(sep).count();
            cells >= 2
                && (!l.contains(',')
                    || l.split(sep)
                        .all(|c| !c.contains(',') || decimal_comma_number(c)))
        });
        separated.then(|| data_row.split(sep).any(decimal_comma_number))
    };
    if let Some(decimal_comma) = split_by(';') {
        return Some(Hint::Semicolons { decimal_comma });
    }
    split_by('\t').map(|decimal_comma| Hint::Tabs { decimal_comma })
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
