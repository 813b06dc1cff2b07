//! The one table parser of every format: header lines, the column row, then the rows, straight
//! over the bytes.
//!
//! No per-cell allocation for numbers: cells are byte slices, numbers go through `fast-float2`;
//! only text cells (summary tables) become strings.

use crate::error::{FormatError, Hint, is_nan_word, quote, separator_hint};
use crate::{CellKind, LogFormat, MetaField, MetaKind};
use soilbin_model::SoilState;

/// One header value read from a log.
#[derive(Debug, Clone, PartialEq)]
pub struct HeaderValue {
    pub field: MetaField,
    /// The value as written (trimmed).
    pub text: String,
    /// Numeric value in the manifest's unit (numbers only).
    pub number: Option<f64>,
    /// Soil state (soil-state keys only).
    pub soil_state: Option<SoilState>,
    /// 1-based line of the key.
    pub line: usize,
    /// 1-based column (in characters) of the value on that line.
    pub column: usize,
}

/// A parsed file: header values and the slots, numbers delivered by each column's scale (SI for
/// logs), rows with an empty [`CellKind::Number`] cell left out.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParsedTable {
    pub header: Vec<HeaderValue>,
    /// One vector per slot of the format: the numbers of number columns (NaN for an empty
    /// [`CellKind::NumberOrEmpty`] cell); empty for text columns.
    pub slots: Vec<Vec<f64>>,
    /// One vector per slot: the trimmed text of text columns; empty for number columns.
    pub text: Vec<Vec<String>>,
    /// 1-based line of each kept row.
    pub row_lines: Vec<usize>,
    /// 1-based column in the file of each slot (the file may order its columns differently).
    pub columns: Vec<usize>,
    /// Rows with an empty cell, left out.
    pub dropped_rows: u64,
    /// 1-based line of the column row.
    pub column_line: usize,
}

impl ParsedTable {
    /// The header value of `field`, if the file has it.
    pub fn header_value(&self, field: MetaField) -> Option<&HeaderValue> {
        self.header.iter().find(|h| h.field == field)
    }
    /// Number of rows kept.
    pub fn rows(&self) -> usize {
        self.row_lines.len()
    }
    /// The number in `slot` of kept row `row`, `None` for an empty cell (or no such number).
    pub fn number(&self, slot: usize, row: usize) -> Option<f64> {
        self.slots
            .get(slot)
            .and_then(|s| s.get(row))
            .copied()
            .filter(|v| !v.is_nan())
    }
}

const BOM: &[u8] = b"\xEF\xBB\xBF";

fn trim(mut s: &[u8]) -> &[u8] {
    while let [first, rest @ ..] = s {
        if first.is_ascii_whitespace() {
            s = rest;
        } else {
            break;
        }
    }
    while let [rest @ .., last] = s {
        if last.is_ascii_whitespace() {
            s = rest;
        } else {
            break;
        }
    }
    s
}

/// Iterator over lines: (1-based line number, content without `\n` / `\r\n`).
struct Lines<'a> {
    rest: &'a [u8],
    line: usize,
}

impl<'a> Iterator for Lines<'a> {
    type Item = (usize, &'a [u8]);
    #[inline]
    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            return None;
        }
        self.line += 1;
        let (mut line, rest) = match self.rest.iter().position(|&b| b == b'\n') {
            Some(i) => (&self.rest[..i], &self.rest[i + 1..]),
            None => (self.rest, &self.rest[self.rest.len()..]),
        };
        self.rest = rest;
        if let [head @ .., b'\r'] = line {
            line = head;
        }
        Some((self.line, line))
    }
}

/// Parse `bytes` (the whole file) as `fmt`. `file` names the file in errors.
///
/// A refused cell of a file that looks like a semicolon- or tab-separated export (see
/// [`crate::Hint`]) carries that hint, unless the cell has one of its own.
pub fn parse_table(file: &str, bytes: &[u8], fmt: &LogFormat) -> Result<ParsedTable, FormatError> {
    parse(file, bytes, fmt).map_err(|mut e| {
        if let FormatError::Cell {
            hint: hint @ None, ..
        } = &mut e
        {
            *hint = separator_hint(bytes, fmt.header_prefix);
        }
        e
    })
}

fn parse(file: &str, bytes: &[u8], fmt: &LogFormat) -> Result<ParsedTable, FormatError> {
    let bytes = bytes.strip_prefix(BOM).unwrap_or(bytes);
    let mut lines = Lines {
        rest: bytes,
        line: 0,
    };
    let mut out = ParsedTable {
        slots: vec![Vec::new(); fmt.slots],
        ..ParsedTable::default()
    };

    // Header lines, then the column row.
    let (column_line, column_row) = loop {
        let Some((n, line)) = lines.next() else {
            return Err(FormatError::Empty {
                file: file.to_string(),
                line: lines.line + 1,
                expected: format!("a row of column names ({})", fmt.column_names()),
            });
        };
        let t = trim(line);
        if t.is_empty() {
            continue;
        }
        if let Some(prefix) = fmt.header_prefix
            && let Some(body) = t.strip_prefix(prefix.as_bytes())
        {
            read_header_line(file, n, body, fmt, &mut out.header)?;
            continue;
        }
        break (n, line);
    };
    out.column_line = column_line;
    for key in fmt.header_keys.iter().filter(|k| k.required) {
        if out.header_value(key.field).is_none() {
            return Err(FormatError::Line {
                file: file.to_string(),
                line: column_line,
                expected: format!(
                    "header line `{} {}: …` before the column row",
                    fmt.header_prefix.unwrap_or(""),
                    key.key
                ),
                found: "no such header line".to_string(),
            });
        }
    }

    // Column row: map each file column to its spec.
    let text = std::str::from_utf8(column_row).map_err(|_| FormatError::NotUtf8 {
        file: file.to_string(),
        line: column_line,
    })?;
    let mut map: Vec<(usize, crate::Scale, CellKind)> = Vec::with_capacity(fmt.columns.len());
    let mut names: Vec<&'static str> = Vec::with_capacity(fmt.columns.len());
    out.columns = vec![0; fmt.slots];
    for (i, name) in text.split(',').enumerate() {
        let name = name.trim();
        let Some(spec) = fmt.columns.iter().find(|c| c.name == name) else {
            return Err(FormatError::Cell {
                file: file.to_string(),
                line: column_line,
                column: i + 1,
                column_name: name.to_string(),
                expected: format!("one of the columns {}", fmt.column_names()),
                found: format!("{name:?} (an extra or unknown column)"),
                hint: None,
            });
        };
        if names.contains(&spec.name) {
            return Err(FormatError::Cell {
                file: file.to_string(),
                line: column_line,
                column: i + 1,
                column_name: name.to_string(),
                expected: "each column once".to_string(),
                found: format!("{name:?} a second time"),
                hint: None,
            });
        }
        names.push(spec.name);
        map.push((spec.slot, spec.scale, spec.kind));
        if let Some(c) = out.columns.get_mut(spec.slot) {
            *c = i + 1;
        }
    }
    if let Some(missing) = fmt.columns.iter().find(|c| !names.contains(&c.name)) {
        return Err(FormatError::Cell {
            file: file.to_string(),
            line: column_line,
            column: names.len() + 1,
            column_name: missing.name.to_string(),
            expected: format!("column {:?} (columns {})", missing.name, fmt.column_names()),
            found: "no such column (a missing column)".to_string(),
            hint: None,
        });
    }
    let ncols = map.len();
    let nslots = fmt.slots;
    let number_slots: Vec<usize> = (fmt.columns.iter())
        .filter(|c| c.kind != CellKind::Text)
        .map(|c| c.slot)
        .collect();
    let text_slots: Vec<usize> = (fmt.columns.iter())
        .filter(|c| c.kind == CellKind::Text)
        .map(|c| c.slot)
        .collect();
    out.text = vec![Vec::new(); nslots];
    let expected_rows = lines.rest.len() / (ncols * 6).max(1) + 1;
    for &s in &number_slots {
        out.slots[s].reserve(expected_rows);
    }
    out.row_lines.reserve(expected_rows);

    let mut row = vec![0.0_f64; nslots];
    let mut row_text = vec![String::new(); nslots];
    let mut prev_increasing: Option<(f64, usize)> = None;
    let mut rows_seen = 0usize;
    for (n, line) in lines {
        if trim(line).is_empty() {
            continue;
        }
        rows_seen += 1;
        let mut empty = false;
        let mut col = 0usize;
        for cell in line.split(|&b| b == b',') {
            if col >= ncols {
                return Err(FormatError::Cell {
                    file: file.to_string(),
                    line: n,
                    column: col + 1,
                    column_name: "(none)".to_string(),
                    expected: format!("{ncols} cells ({})", column_names_in_order(&names)),
                    found: format!("an extra cell {}", quote(cell)),
                    hint: None,
                });
            }
            let c = trim(cell);
            let (slot, scale, kind) = map[col];
            match kind {
                CellKind::Text => {
                    let t = std::str::from_utf8(c)
                        .map_err(|_| FormatError::NotUtf8 {
                            file: file.to_string(),
                            line: n,
                        })?
                        .trim();
                    if t.is_empty() {
                        return Err(cell_error(file, n, col, &names, "a value", quote(cell)));
                    }
                    row_text[slot].clear();
                    row_text[slot].push_str(t);
                }
                CellKind::NumberOrEmpty if c.is_empty() => row[slot] = f64::NAN,
                CellKind::Number if c.is_empty() => {
                    if !fmt.drop_empty_rows {
                        return Err(cell_error(
                            file,
                            n,
                            col,
                            &names,
                            "a number",
                            "an empty cell".into(),
                        ));
                    }
                    empty = true;
                }
                CellKind::Number | CellKind::NumberOrEmpty => {
                    match fast_float2::parse::<f64, _>(c) {
                        Ok(v) if v.is_finite() => row[slot] = scale.read(v),
                        _ => {
                            let expected = if kind == CellKind::Number {
                                "a number"
                            } else {
                                "a number or an empty cell"
                            };
                            let mut e = cell_error(file, n, col, &names, expected, quote(cell));
                            if is_nan_word(c)
                                && let FormatError::Cell { hint, .. } = &mut e
                            {
                                *hint = Some(match (kind, fmt.drop_empty_rows) {
                                    (CellKind::NumberOrEmpty, _) => Hint::NanInSummary,
                                    (_, true) => Hint::NanInLog,
                                    (_, false) => Hint::NanInSoilTest,
                                });
                            }
                            return Err(e);
                        }
                    }
                    if fmt.increasing == Some(slot) {
                        let v = row[slot];
                        if let Some((p, pline)) = prev_increasing
                            && v <= p
                        {
                            return Err(cell_error(
                                file,
                                n,
                                col,
                                &names,
                                &format!(
                                    "a value greater than the previous row's (line {pline}, {})",
                                    String::from_utf8_lossy(trim(previous_cell(bytes, pline, col)))
                                ),
                                format!("{} (time not increasing)", quote(cell)),
                            ));
                        }
                        prev_increasing = Some((v, n));
                    }
                }
            }
            col += 1;
        }
        if col < ncols {
            return Err(cell_error(
                file,
                n,
                col,
                &names,
                &format!("{ncols} cells"),
                format!("only {col} (a truncated row)"),
            ));
        }
        if empty {
            out.dropped_rows += 1;
        } else {
            for &s in &number_slots {
                out.slots[s].push(row[s]);
            }
            for &s in &text_slots {
                out.text[s].push(std::mem::take(&mut row_text[s]));
            }
            out.row_lines.push(n);
        }
    }
    if rows_seen == 0 {
        return Err(FormatError::Empty {
            file: file.to_string(),
            line: column_line + 1,
            expected: "data rows after the column row".to_string(),
        });
    }
    Ok(out)
}

fn column_names_in_order(names: &[&str]) -> String {
    names.join(",")
}

fn cell_error(
    file: &str,
    line: usize,
    col: usize,
    names: &[&str],
    expected: &str,
    found: String,
) -> FormatError {
    FormatError::Cell {
        file: file.to_string(),
        line,
        column: col + 1,
        column_name: names.get(col).copied().unwrap_or("(none)").to_string(),
        expected: expected.to_string(),
        found,
        hint: None,
    }
}

/// The cell `col` of line `line` (1-based, BOM stripped input), for messages only.
fn previous_cell(bytes: &[u8], line: usize, col: usize) -> &[u8] {
    let l = Lines {
        rest: bytes,
        line: 0,
    }
    .nth(line.saturating_sub(1))
    .map_or(&[][..], |(_, l)| l);
    l.split(|&b| b == b',').nth(col).unwrap_or(&[])
}

fn read_header_line(
    file: &str,
    n: usize,
    body: &[u8],
    fmt: &LogFormat,
    header: &mut Vec<HeaderValue>,
) -> Result<(), FormatError> {
    let body = std::str::from_utf8(body).map_err(|_| FormatError::NotUtf8 {
        file: file.to_string(),
        line: n,
    })?;
    // Lines without a separator are titles; keys the format does not know are ignored.
    let Some(pos) = body.find(fmt.header_separators) else {
        return Ok(());
    };
    let key = body[..pos].trim();
    let sep_len = body[pos..].chars().next().map_or(1, char::len_utf8);
    let value = body[pos + sep_len..].trim();
    let Some(spec) = fmt.header_keys.iter().find(|k| k.key == key) else {
        return Ok(());
    };
    if let Some(first) = header.iter().find(|h| h.field == spec.field) {
        return Err(FormatError::Line {
            file: file.to_string(),
            line: n,
            expected: format!("header key {key:?} once"),
            found: format!("it again (first on line {})", first.line),
        });
    }
    let after_sep = &body[pos + sep_len..];
    let lead = after_sep.len() - after_sep.trim_start().len();
    let prefix_chars = fmt.header_prefix.map_or(0, |p| p.chars().count());
    let column = prefix_chars + body[..pos + sep_len + lead].chars().count() + 1;
    let mut hv = HeaderValue {
        field: spec.field,
        text: value.to_string(),
        number: None,
        soil_state: None,
        line: n,
        column,
    };
    match spec.kind {
        MetaKind::Text => {
            if value.is_empty() {
                return Err(FormatError::Cell {
                    file: file.to_string(),
                    line: n,
                    column,
                    column_name: key.to_string(),
                    expected: "a value".to_string(),
                    found: "nothing".to_string(),
                    hint: None,
                });
            }
        }
        MetaKind::Number(scale) => match fast_float2::parse::<f64, _>(value) {
            Ok(v) if v.is_finite() => hv.number = Some(scale.read(v)),
            _ => {
                return Err(FormatError::Cell {
                    file: file.to_string(),
                    line: n,
                    column,
                    column_name: key.to_string(),
                    expected: "a number".to_string(),
                    found: format!("{value:?}"),
                    hint: None,
                });
            }
        },
        MetaKind::SoilState => match fmt.soil_states.iter().find(|(w, _)| *w == value) {
            Some((_, s)) => hv.soil_state = Some(*s),
            None => {
                return Err(FormatError::Cell {
                    file: file.to_string(),
                    line: n,
                    column,
                    column_name: key.to_string(),
                    expected: format!(
                        "one of {}",
                        fmt.soil_states
                            .iter()
                            .map(|(w, s)| format!("{w} ({s})"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    found: format!("{value:?}"),
                    hint: None,
                });
            }
        },
    }
    header.push(hv);
    Ok(())
}
