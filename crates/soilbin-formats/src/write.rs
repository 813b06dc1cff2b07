//! Writing a format from its table, byte for byte as the laboratory does: header lines, the
//! column row, rows with each column's decimals. The reader ([`crate::parse_table`]) reads back
//! what these write.

use crate::{CellKind, LogFormat, MetaField, MetaKind, SoilState};
use std::fmt::Write as _;

/// The value of a header field, in the manifest's unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldValue<'a> {
    Text(&'a str),
    Number(f64),
    SoilState(SoilState),
}

/// One cell of a row to write, in the delivered unit (SI for logs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell<'a> {
    Number(f64),
    Text(&'a str),
    /// Left empty (a dropped channel, a quantity not reported).
    Empty,
}

/// A header number as the laboratory writes it: rounded to 6 decimals, then the shortest text
/// (`30.000000000000004` → `30`, `12.5` → `12.5`).
pub fn number_text(x: f64) -> String {
    let r = (x * 1e6).round() / 1e6;
    format!("{r}")
}

impl LogFormat {
    /// The title line and one line per header key, in table order: `# 试验编号: …`. `value`
    /// gives each field in the manifest's unit; numbers are written in the file's unit by
    /// [`number_text`], soil states as the format's word. Nothing for formats without header
    /// lines.
    pub fn write_header<'a>(&self, out: &mut String, value: impl Fn(MetaField) -> FieldValue<'a>) {
        let Some(prefix) = self.header_prefix else {
            return;
        };
        if let Some(title) = self.title {
            let _ = writeln!(out, "{prefix} {title}");
        }
        let sep = self.header_separators.first().copied().unwrap_or(':');
        for key in self.header_keys {
            let text = match (value(key.field), key.kind) {
                (FieldValue::Number(v), MetaKind::Number(scale)) => number_text(scale.write(v)),
                (FieldValue::Number(v), _) => number_text(v),
                (FieldValue::SoilState(s), _) => {
                    self.soil_state_word(s).unwrap_or(s.as_str()).to_string()
                }
                (FieldValue::Text(t), _) => t.to_string(),
            };
            let _ = writeln!(out, "{prefix} {}{sep} {text}", key.key);
        }
    }

    /// The column row: every column name in table order.
    pub fn write_column_row(&self, out: &mut String) {
        for (i, c) in self.columns.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            out.push_str(c.name);
        }
        out.push('\n');
    }

    /// One row: `cells[slot]` for each column in table order, numbers written in the file's
    /// unit with the column's decimals. A slot without a cell is left empty.
    pub fn write_row(&self, out: &mut String, cells: &[Cell<'_>]) {
        for (i, c) in self.columns.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            match cells.get(c.slot).copied().unwrap_or(Cell::Empty) {
                Cell::Number(v) if c.kind != CellKind::Text => {
                    let v = c.scale.write(v);
                    let _ = match c.decimals {
                        Some(d) => write!(out, "{v:.d$}"),
                        None => write!(out, "{v}"),
                    };
                }
                Cell::Number(v) => {
                    let _ = write!(out, "{v}");
                }
                Cell::Text(t) => out.push_str(t),
                Cell::Empty => {}
            }
        }
        out.push('\n');
    }
}
