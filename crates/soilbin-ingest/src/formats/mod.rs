//! The laboratory's formats, read: the tables and the one byte-level parser are
//! `soilbin-formats` (shared with the simulator, which writes them); this module turns what the
//! parser gives into ingest's types (its refusals are [`IngestError::Format`]).
//!
//! A new DAQ export is a new [`LogFormat`] table in soilbin-formats plus its line in the
//! registry there (`SourceFormat`), not new parsing code.

mod summary;

pub use soilbin_formats::{
    CANONICAL_LOG_COLUMNS, CellKind, ColumnSpec, FileKind, FormatError, GENERIC_V1, HeaderKeySpec,
    HeaderValue, JLU_DAQ_V1, LogFormat, MetaField, MetaKind, PLATE_V1, ParsedTable, SHEAR_V1,
    SOIL_TEST_FORMATS, SUMMARY_V1, Scale, every_table, log_format, slot, summary_slot,
};
pub use summary::{SummaryRow, parse_summary};

use crate::IngestError;

/// Parse `bytes` (the whole file) as `fmt`; `file` names the file in refusals.
pub fn parse_table(file: &str, bytes: &[u8], fmt: &LogFormat) -> Result<ParsedTable, IngestError> {
    Ok(soilbin_formats::parse_table(file, bytes, fmt)?)
}

/// A parsed log's channels as the run's samples (the slots are taken, leaving them empty); the
/// derived channels are left for `steady::extract`.
pub(crate) fn run_samples(trial_id: String, slots: &mut [Vec<f64>]) -> crate::RunSamples {
    let mut take = |i: usize| slots.get_mut(i).map(std::mem::take).unwrap_or_default();
    crate::RunSamples {
        trial_id,
        time_s: take(slot::TIME),
        carriage_x_m: take(slot::CARRIAGE_X),
        sinkage_m: take(slot::SINKAGE),
        wheel_angle_rad: take(slot::WHEEL_ANGLE),
        torque_nm: take(slot::TORQUE),
        drawbar_n: take(slot::DRAWBAR),
        ..crate::RunSamples::default()
    }
}
