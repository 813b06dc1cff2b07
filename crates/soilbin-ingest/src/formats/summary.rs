//! `summary-v1` rows: the table ([`SUMMARY_V1`]) is read by the one parser; this is the row
//! view the batch reader checks.

use super::{SUMMARY_V1, parse_table, summary_slot as s};
use crate::error::IngestError;

/// One row of a summary table, in the file's units (speed in mm/s).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SummaryRow {
    /// 1-based line.
    pub line: usize,
    /// 1-based column in the file of each [`SUMMARY_V1`] column, in [`SUMMARY_V1`] order (the
    /// file may order its columns differently).
    pub columns: [usize; s::COUNT],
    pub trial_id: String,
    pub wheel: String,
    pub soil_state: String,
    pub load_n: Option<f64>,
    pub slip: Option<f64>,
    pub speed_mm_s: Option<f64>,
    pub sinkage_m: Option<f64>,
    pub torque_nm: Option<f64>,
    pub drawbar_n: Option<f64>,
}

impl SummaryRow {
    /// 1-based column in the file of the summary-v1 column `name` (0 if `name` is not one).
    pub fn column(&self, name: &str) -> usize {
        SUMMARY_V1
            .columns
            .iter()
            .find(|c| c.name == name)
            .map_or(0, |c| self.columns[c.slot])
    }
}

/// Parse a summary-v1 table.
pub fn parse_summary(file: &str, bytes: &[u8]) -> Result<Vec<SummaryRow>, IngestError> {
    let mut p = parse_table(file, bytes, &SUMMARY_V1)?;
    let mut columns = [0; s::COUNT];
    for (c, &at) in columns.iter_mut().zip(&p.columns) {
        *c = at;
    }
    let mut text = |slot: usize| std::mem::take(&mut p.text[slot]).into_iter();
    let (mut ids, mut wheels, mut states) =
        (text(s::TRIAL_ID), text(s::WHEEL), text(s::SOIL_STATE));
    let p = p;
    let rows = (0..p.rows())
        .map(|k| SummaryRow {
            line: p.row_lines[k],
            columns,
            trial_id: ids.next().unwrap_or_default(),
            wheel: wheels.next().unwrap_or_default(),
            soil_state: states.next().unwrap_or_default(),
            load_n: p.number(s::LOAD, k),
            slip: p.number(s::SLIP, k),
            speed_mm_s: p.number(s::SPEED, k),
            sinkage_m: p.number(s::SINKAGE, k),
            torque_nm: p.number(s::TORQUE, k),
            drawbar_n: p.number(s::DRAWBAR, k),
        })
        .collect();
    Ok(rows)
}
