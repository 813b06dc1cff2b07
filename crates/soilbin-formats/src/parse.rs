//! The one table parser of every format: header lines, the column row, then the rows, straight
//! over the bytes.
//!
//! No per-cell allocation for numbers: cells are byte slices, numbers go through `fast-float2`;
//! only text cells (summary tables) become strings. A row of plain decimals only (nearly every
//! row of a log) is read in one pass over its bytes by [`plain_row`], to the same doubles; any
//! other row, and every refusal, goes through the general parser.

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

/// The line feeds in `bytes`, 64 bytes at a time: a sum the compiler vectorizes, where
/// `filter(..).count()` it does not (18× slower on a 1 MB points file, 0.38 ms against 0.02).
pub fn count_newlines(bytes: &[u8]) -> usize {
    let mut blocks = bytes.chunks_exact(64);
    let mut n = 0;
    for block in &mut blocks {
        // At most 64 a block: the sum fits a u8.
        n += usize::from(block.iter().map(|&b| u8::from(b == b'\n')).sum::<u8>());
    }
    n + blocks.remainder().iter().filter(|&&b| b == b'\n').count()
}

/// Exact powers of ten (every one up to 10²² is a double).
const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// A plain decimal at the start of `s` — `-`, digits, then `.` and digits or nothing, at most
/// 15 digits in all — as the double nearest to it, and the bytes it takes; `None` for anything
/// else (the general parser then reads the cell).
///
/// The digits make an integer below 10¹⁵ < 2⁵³ and the divisor is an exact power of ten, so the
/// one division is correctly rounded (Clinger's fast path): the same double `fast_float2::parse`
/// gives, which rounds correctly too (and std's `f64::from_str`). A log's cells are nearly all
/// of this form, and so are the numbers of a predict points file.
#[inline]
pub fn plain_decimal(s: &[u8]) -> Option<(f64, usize)> {
    let negative = s.first() == Some(&b'-');
    let mut i = usize::from(negative);
    let mut m: u64 = 0;
    let int_start = i;
    while let Some(&d) = s.get(i).filter(|d| d.is_ascii_digit()) {
        m = m.wrapping_mul(10).wrapping_add(u64::from(d - b'0'));
        i += 1;
    }
    let int_digits = i - int_start;
    let mut frac_digits = 0;
    if s.get(i) == Some(&b'.') {
        i += 1;
        let frac_start = i;
        while let Some(&d) = s.get(i).filter(|d| d.is_ascii_digit()) {
            m = m.wrapping_mul(10).wrapping_add(u64::from(d - b'0'));
            i += 1;
        }
        frac_digits = i - frac_start;
        if frac_digits == 0 {
            return None;
        }
    }
    if int_digits == 0 || int_digits + frac_digits > 15 {
        return None;
    }
    // m < 10^15 is exact as a double; so is POW10[frac_digits] (frac_digits ≤ 15).
    let v = m as f64 / POW10[frac_digits];
    Some((if negative { -v } else { v }, i))
}

/// One data row at the start of `rest` when every cell is a [`plain_decimal`] and there are
/// exactly `map.len()` of them, all of number columns: the numbers go into `row` (scaled), and
/// the bytes of the row and its line ending are returned. `None` for any other line (blank,
/// spaces, empty or text cells, exponents, too many or too few cells, an error): the general
/// parser then reads it from the start, with its messages.
#[inline]
fn plain_row(
    rest: &[u8],
    map: &[(usize, crate::Scale, CellKind)],
    row: &mut [f64],
) -> Option<usize> {
    let mut at = 0;
    for (col, &(slot, scale, _)) in map.iter().enumerate() {
        let (v, used) = plain_decimal(&rest[at..])?;
        row[slot] = scale.read(v);
        at += used;
        if col + 1 < map.len() {
            if rest.get(at) != Some(&b',') {
                return None;
            }
            at += 1;
        }
    }
    match &rest[at..] {
        [] | [b'\r'] => Some(rest.len()),
        [b'\n', ..] => Some(at + 1),
        [b'\r', b'\n', ..] => Some(at + 2),
        _ => None,
    }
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
    parse_rows(file, bytes, fmt, true)
}

/// [`parse`], with (`fast`) or without the fast path for rows of plain decimals (tests compare
/// the two).
fn parse_rows(
    file: &str,
    bytes: &[u8],
    fmt: &LogFormat,
    fast: bool,
) -> Result<ParsedTable, FormatError> {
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
    // Room for every row at once: at most one per line, and at most one per 2 bytes a cell
    // (a number and its comma or line ending), so a file of empty lines reserves nothing
    // much. A guess from 6 bytes a cell fell short by a few rows on the laboratory's logs,
    // and the doubling then copied every slot once more.
    let expected_rows =
        (count_newlines(lines.rest) + 1).min(lines.rest.len() / (2 * ncols).max(1) + 1);
    for &s in &number_slots {
        out.slots[s].reserve(expected_rows);
    }
    out.row_lines.reserve(expected_rows);

    let mut row = vec![0.0_f64; nslots];
    let mut row_text = vec![String::new(); nslots];
    let mut prev_increasing: Option<(f64, usize)> = None;
    let mut rows_seen = 0usize;
    // Every column a number: rows of plain decimals take the fast path ([`plain_row`]).
    let all_numbers = fast && map.iter().all(|&(_, _, kind)| kind != CellKind::Text);
    loop {
        if all_numbers && let Some(used) = plain_row(lines.rest, &map, &mut row) {
            let n = lines.line + 1;
            // A time not increasing is left to the general parser's message.
            let increasing = match fmt.increasing {
                Some(slot) => match prev_increasing {
                    Some((p, _)) if row[slot] <= p => None,
                    _ => Some(Some((row[slot], n))),
                },
                None => Some(None),
            };
            if let Some(now) = increasing {
                lines.rest = &lines.rest[used..];
                lines.line = n;
                rows_seen += 1;
                if now.is_some() {
                    prev_increasing = now;
                }
                for &s in &number_slots {
                    out.slots[s].push(row[s]);
                }
                out.row_lines.push(n);
                continue;
            }
        }
        let Some((n, line)) = lines.next() else { break };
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::{GENERIC_V1, JLU_DAQ_V1, PLATE_V1, SHEAR_V1};

    /// A deterministic stream of numbers (xorshift), for generated cells.
    struct Bits(u64);
    impl Bits {
        fn next(&mut self, below: u64) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0 % below
        }
    }

    #[test]
    fn newlines_are_counted_as_a_filter_counts_them() {
        let mut bits = Bits(0x2545_F491_4F6C_DD1D);
        for len in [0, 1, 63, 64, 65, 127, 128, 129, 1000, 4099] {
            for density in [0, 1, 2, 8, 64] {
                let bytes: Vec<u8> = (0..len)
                    .map(|_| {
                        if density > 0 && bits.next(density) == 0 {
                            b'\n'
                        } else {
                            b'a'
                        }
                    })
                    .collect();
                let want = bytes.iter().filter(|&&b| b == b'\n').count();
                assert_eq!(count_newlines(&bytes), want, "len {len}, density {density}");
            }
        }
        assert_eq!(count_newlines(&[b'\n'; 1000]), 1000);
    }

    #[test]
    fn plain_decimals_read_as_fast_float_reads_them() {
        let mut bits = Bits(0x9E37_79B9_7F4A_7C15);
        let mut taken = 0;
        for _ in 0..300_000 {
            let mut cell = String::new();
            if bits.next(3) == 0 {
                cell.push('-');
            }
            for _ in 0..bits.next(10) {
                cell.push(char::from(b'0' + bits.next(10) as u8));
            }
            if bits.next(4) != 0 {
                cell.push('.');
                for _ in 0..bits.next(12) {
                    cell.push(char::from(b'0' + bits.next(10) as u8));
                }
            }
            // What may follow a cell.
            cell.push_str(["", ",", "\n", " ", "e3"][bits.next(5) as usize]);
            if let Some((v, used)) = plain_decimal(cell.as_bytes()) {
                let want: f64 = fast_float2::parse(&cell.as_bytes()[..used]).unwrap();
                assert_eq!(v.to_bits(), want.to_bits(), "{cell:?}");
                // And std's parse (predict reads its points' numbers through it).
                let std: f64 = cell[..used].parse().unwrap();
                assert_eq!(v.to_bits(), std.to_bits(), "{cell:?}");
                taken += 1;
            }
        }
        // Most of the generated cells are plain decimals: the comparison is not vacuous.
        assert!(taken > 150_000, "{taken}");
        // And the forms it must leave to the general parser (16 digits among them).
        for cell in [
            "",
            "-",
            ".5",
            "5.",
            "+1",
            "1234567890123456",
            "1.234567890123456",
            " 1",
            "-.5",
        ] {
            assert_eq!(plain_decimal(cell.as_bytes()), None, "{cell:?}");
        }
        assert_eq!(plain_decimal(b"-0.000"), Some((-0.0, 6)));
        assert!(plain_decimal(b"-0.000").unwrap().0.is_sign_negative());
        assert_eq!(
            plain_decimal(b"123456789012.345,"),
            Some((123456789012.345, 16))
        );
    }

    /// Variants of one file's text, each touching its data rows: what the fast path must either
    /// read as the general parser does or leave to it.
    fn variants(text: &str) -> Vec<(String, String)> {
        let lines: Vec<&str> = text.lines().collect();
        // The first data row: after the column row (the first line with a comma that is not a
        // header line).
        let first = lines
            .iter()
            .position(|l| l.contains(',') && !l.starts_with('#'))
            .unwrap()
            + 1;
        let row = first + 3;
        let with = |f: &dyn Fn(&str) -> String| -> String {
            let mut v: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            v[row] = f(&v[row]);
            v.join("\n") + "\n"
        };
        let cell = |l: &str, k: usize, new: &str| -> String {
            let mut c: Vec<String> = l.split(',').map(str::to_string).collect();
            let k = k.min(c.len() - 1);
            c[k] = new.to_string();
            c.join(",")
        };
        let mut out = vec![
            ("as written".to_string(), text.to_string()),
            ("CRLF".into(), text.replace('\n', "\r\n")),
            ("no final newline".into(), text.trim_end().to_string()),
            ("final CR".into(), text.trim_end().to_string() + "\r"),
            ("CR CR LF".into(), with(&|l| format!("{l}\r\r"))),
            ("blank row".into(), with(&|l| format!("{l}\n\n  \n"))),
            (
                "space after a comma".into(),
                with(&|l| l.replacen(',', ", ", 1)),
            ),
            (
                "space before a comma".into(),
                with(&|l| l.replacen(',', " ,", 1)),
            ),
            ("tab at the end".into(), with(&|l| format!("{l}\t"))),
            ("exponent".into(), with(&|l| cell(l, 1, "1.5e-3"))),
            ("plus sign".into(), with(&|l| cell(l, 1, "+1.5"))),
            ("leading dot".into(), with(&|l| cell(l, 1, ".5"))),
            ("trailing dot".into(), with(&|l| cell(l, 1, "5."))),
            (
                "sixteen digits".into(),
                with(&|l| cell(l, 1, "1.234567890123456")),
            ),
            ("empty cell".into(), with(&|l| cell(l, 2, ""))),
            ("empty last cell".into(), with(&|l| cell(l, 9, ""))),
            ("trailing comma".into(), with(&|l| format!("{l},"))),
            ("extra cell".into(), with(&|l| format!("{l},1.0"))),
            (
                "truncated row".into(),
                with(&|l| l.rsplit_once(',').unwrap().0.to_string()),
            ),
            ("text cell".into(), with(&|l| cell(l, 1, "abc"))),
            ("nan".into(), with(&|l| cell(l, 1, "nan"))),
            ("time not increasing".into(), with(&|l| cell(l, 0, "0"))),
            ("time repeated".into(), {
                let mut v: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                v[row] = v[row - 1].clone();
                v.join("\n") + "\n"
            }),
            ("header only".into(), lines[..first].join("\n") + "\n"),
        ];
        out.push(("semicolons".into(), with(&|l| l.replace(',', ";"))));
        out
    }

    /// The fast path for rows of plain decimals changes nothing: on every example file of each
    /// table and on variants of them (every kind of row it must leave to the general parser),
    /// the parse with it is the parse without it, values bit for bit and refusals word for word.
    #[test]
    fn the_fast_path_reads_what_the_general_parser_reads() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets");
        let files = [
            (&JLU_DAQ_V1, "2011-05-natural/N-SC-030-10-15-r1.txt"),
            (&GENERIC_V1, "2011-05-natural/run-0002.csv"),
            (&PLATE_V1, "2011-05-natural/plate/natural-b30.csv"),
            (&SHEAR_V1, "2011-05-natural/shear/natural-s1000.csv"),
        ];
        let bits = |t: &ParsedTable| -> Vec<Vec<u64>> {
            (t.slots.iter())
                .map(|s| s.iter().map(|v| v.to_bits()).collect())
                .collect()
        };
        for (fmt, rel) in files {
            let text = std::fs::read_to_string(root.join(rel)).unwrap();
            let mut fast_rows = 0;
            for (what, bytes) in variants(&text) {
                let fast = parse_rows(rel, bytes.as_bytes(), fmt, true);
                let slow = parse_rows(rel, bytes.as_bytes(), fmt, false);
                match (&fast, &slow) {
                    (Ok(f), Ok(s)) => {
                        assert_eq!(bits(f), bits(s), "{rel}, {what}");
                        assert_eq!(f, s, "{rel}, {what}");
                    }
                    _ => assert_eq!(fast, slow, "{rel}, {what}"),
                }
                if what == "as written" {
                    let t = slow.unwrap();
                    assert!(t.rows() > 10, "{rel}");
                    // Every data row of the file as written is one the fast path takes.
                    let body: Vec<&str> = text.lines().skip(t.column_line).collect();
                    let map: Vec<_> = fmt
                        .columns
                        .iter()
                        .map(|c| (c.slot, c.scale, c.kind))
                        .collect();
                    let mut row = vec![0.0; fmt.slots];
                    for line in &body {
                        let mut l = line.to_string();
                        l.push('\n');
                        if plain_row(l.as_bytes(), &map, &mut row) == Some(l.len()) {
                            fast_rows += 1;
                        } else {
                            // The example logs have rows with a gap; only those are not taken.
                            let gap = line.split(',').any(|c| c.trim().is_empty());
                            assert!(gap, "{rel}: {line:?} not taken");
                        }
                    }
                    assert!(fast_rows * 10 > body.len() * 9, "{rel}: {fast_rows}");
                }
            }
        }
    }
}
