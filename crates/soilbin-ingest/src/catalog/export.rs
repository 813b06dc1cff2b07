//! A table out as CSV, JSON or Parquet (`soilbin trials --out`).
//!
//! CSV and JSON go through the `csv` and `serde_json` crates rather than polars' writers, so the
//! catalog needs no more of polars than Parquet (ARCHITECTURE.md, "Which polars"). The text is
//! the one polars wrote before: columns in table order; numbers as the shortest text that reads
//! back as the same value (serde_json's formatting, which is the one polars used: `30.0`,
//! `0.00009813201256131103`, `4.27890468120375e-13`); CSV with one header row, an empty cell for
//! a null, `""` for an empty text and quotes only where a cell holds a comma, a quote or a line
//! break; JSON one compact array of row objects whose keys are in column order, `null` for a
//! null, no final newline.

use super::error::CatalogError;
use polars_core::prelude::{Column, DataFrame, DataType};
use polars_io::parquet::write::{ParquetCompression, ParquetWriter};
use std::io::Write;
use std::path::Path;

/// Output format of a table, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableFormat {
    /// Comma-separated, one header row, empty cells for nulls.
    Csv,
    /// One JSON array of row objects, `null` for nulls.
    Json,
    /// Parquet (Snappy).
    Parquet,
}

impl TableFormat {
    /// The format named by `path`'s extension (`.csv`, `.json`, `.parquet`, any case).
    pub fn from_path(path: &Path) -> Result<Self, CatalogError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "csv" => Ok(TableFormat::Csv),
            "json" => Ok(TableFormat::Json),
            "parquet" => Ok(TableFormat::Parquet),
            _ => Err(CatalogError::UnknownOutputFormat {
                path: path.to_path_buf(),
                ext: if ext.is_empty() {
                    String::from("(none)")
                } else {
                    format!(".{ext}")
                },
            }),
        }
    }
}

/// Writes `df` to `out` in `format` (`what` names the destination in errors). The library
/// writes to any `Write`; replacing a file atomically is the CLI's one helper.
pub fn write_table(
    df: &mut DataFrame,
    format: TableFormat,
    out: &mut dyn Write,
    what: &Path,
) -> Result<(), CatalogError> {
    match format {
        TableFormat::Csv => write_csv(df, out, what),
        TableFormat::Json => write_json(df, out, what),
        TableFormat::Parquet => ParquetWriter::new(out)
            .with_compression(ParquetCompression::Snappy)
            .finish(df)
            .map(|_| ())
            .map_err(CatalogError::table("write", what)),
    }
}

/// One column's cells, typed once (the tables hold text, 64-bit floats, 32- and 64-bit
/// integers and booleans).
enum Cells<'a> {
    Str(Vec<Option<&'a str>>),
    F64(Vec<Option<f64>>),
    Int(Vec<Option<i64>>),
    Bool(Vec<Option<bool>>),
}

/// One cell, borrowed.
#[derive(Clone, Copy)]
enum Cell<'a> {
    Null,
    Str(&'a str),
    F64(f64),
    Int(i64),
    Bool(bool),
}

impl<'a> Cells<'a> {
    fn of(c: &'a Column, what: &Path) -> Result<Self, CatalogError> {
        let err = CatalogError::table("write", what);
        Ok(match c.dtype() {
            DataType::String => Cells::Str(c.str().map_err(err)?.iter().collect()),
            DataType::Float64 => Cells::F64(c.f64().map_err(err)?.iter().collect()),
            DataType::Int32 => Cells::Int(
                (c.i32().map_err(err)?.iter())
                    .map(|v| v.map(i64::from))
                    .collect(),
            ),
            DataType::Int64 => Cells::Int(c.i64().map_err(err)?.iter().collect()),
            DataType::Boolean => Cells::Bool(c.bool().map_err(err)?.iter().collect()),
            other => {
                return Err(CatalogError::UnsupportedColumn {
                    path: what.to_path_buf(),
                    column: c.name().to_string(),
                    dtype: other.to_string(),
                });
            }
        })
    }

    fn get(&self, row: usize) -> Cell<'a> {
        let cell = match self {
            Cells::Str(v) => v.get(row).copied().flatten().map(Cell::Str),
            Cells::F64(v) => v.get(row).copied().flatten().map(Cell::F64),
            Cells::Int(v) => v.get(row).copied().flatten().map(Cell::Int),
            Cells::Bool(v) => v.get(row).copied().flatten().map(Cell::Bool),
        };
        cell.unwrap_or(Cell::Null)
    }
}

/// Every column of `df`, typed, with its name.
fn columns<'a>(df: &'a DataFrame, what: &Path) -> Result<Vec<(&'a str, Cells<'a>)>, CatalogError> {
    df.columns()
        .iter()
        .map(|c| Ok((c.name().as_str(), Cells::of(c, what)?)))
        .collect()
}

/// A float as the shortest text that reads back as the same value (serde_json's formatting);
/// non-finite values as polars' CSV writer spelt them.
fn float_text(v: f64) -> String {
    if v.is_nan() {
        String::from("NaN")
    } else if v.is_infinite() {
        String::from(if v > 0.0 { "inf" } else { "-inf" })
    } else {
        serde_json::Number::from_f64(v).map_or_else(|| v.to_string(), |n| n.to_string())
    }
}

/// A text cell as CSV: the csv crate's quoting (quotes where the text holds a comma, a quote or
/// a line break, quotes doubled), applied to the cell alone. Alone, an empty text is written
/// `""`, as polars wrote it, so that it reads back as text and not as a null (an empty cell).
fn csv_text(s: &str) -> Result<Vec<u8>, std::io::Error> {
    let mut w = csv::WriterBuilder::new()
        .buffer_capacity(s.len() + 8)
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record([s])?;
    let mut bytes = w.into_inner().map_err(|e| e.into_error())?;
    bytes.pop(); // the record's terminator
    Ok(bytes)
}

fn write_csv(df: &DataFrame, out: &mut dyn Write, what: &Path) -> Result<(), CatalogError> {
    let cols = columns(df, what)?;
    let err = CatalogError::io("write", what);
    let mut buf: Vec<u8> = Vec::with_capacity(16 * cols.len() * (df.height() + 1));
    let write = |buf: &mut Vec<u8>| -> Result<(), std::io::Error> {
        for (i, (name, _)) in cols.iter().enumerate() {
            if i > 0 {
                buf.push(b',');
            }
            buf.extend(csv_text(name)?);
        }
        buf.push(b'\n');
        for row in 0..df.height() {
            for (i, (_, c)) in cols.iter().enumerate() {
                if i > 0 {
                    buf.push(b',');
                }
                match c.get(row) {
                    Cell::Null => {}
                    Cell::Str(s) => buf.extend(csv_text(s)?),
                    Cell::F64(v) => buf.extend_from_slice(float_text(v).as_bytes()),
                    Cell::Int(v) => buf.extend_from_slice(v.to_string().as_bytes()),
                    Cell::Bool(v) => buf.extend_from_slice(v.to_string().as_bytes()),
                }
            }
            buf.push(b'\n');
        }
        Ok(())
    };
    write(&mut buf)
        .and_then(|()| out.write_all(&buf))
        .and_then(|()| out.flush())
        .map_err(err)
}

fn write_json(df: &DataFrame, out: &mut dyn Write, what: &Path) -> Result<(), CatalogError> {
    let cols = columns(df, what)?;
    let mut buf: Vec<u8> = Vec::with_capacity(64 * cols.len() * df.height() + 2);
    buf.push(b'[');
    for row in 0..df.height() {
        if row > 0 {
            buf.push(b',');
        }
        buf.push(b'{');
        for (i, (name, c)) in cols.iter().enumerate() {
            if i > 0 {
                buf.push(b',');
            }
            json(&mut buf, name);
            buf.push(b':');
            match c.get(row) {
                Cell::Null => buf.extend_from_slice(b"null"),
                Cell::Str(s) => json(&mut buf, s),
                Cell::F64(v) => json(&mut buf, &v),
                Cell::Int(v) => json(&mut buf, &v),
                Cell::Bool(v) => json(&mut buf, &v),
            }
        }
        buf.push(b'}');
    }
    buf.push(b']');
    out.write_all(&buf)
        .and_then(|()| out.flush())
        .map_err(CatalogError::io("write", what))
}

/// Appends the JSON text of `v` through serde_json (escaping, number formatting).
fn json<T: serde::Serialize + ?Sized>(buf: &mut Vec<u8>, v: &T) {
    // A string or a finite number into a Vec cannot fail, and a non-finite float is written
    // `null` (serde_json's rule).
    let _ = serde_json::to_writer(buf, v);
}
