//! soilbin-formats: the laboratory's file formats (FORMATS.md), declared once for reading and
//! writing.
//!
//! Each format is one [`LogFormat`] table: its column names as the file spells them, the unit
//! of each and its factor to SI, the canonical slot each column fills, the header keys and the
//! soil-state words of the header. soilbin-ingest reads every format through [`parse_table`],
//! the simulator writes through [`LogFormat::write_header`], [`LogFormat::write_column_row`] and
//! [`LogFormat::write_row`]; neither has a copy of a name, a key or a unit. Every list of formats
//! iterates the registry ([`SourceFormat::ALL`]): a new DAQ export is one new table plus one
//! registry line.
//!
//! Nothing here touches the file system: the parser reads a byte slice, the writer appends to a
//! `String`.

mod date;
mod error;
mod parse;
mod tables;
#[cfg(test)]
mod tests;
mod write;

pub use date::is_calendar_date;
pub use error::{FormatError, Hint};
pub use parse::{HeaderValue, ParsedTable, count_newlines, parse_table, plain_decimal};
pub use tables::{
    CANONICAL_LOG_COLUMNS, GENERIC_V1, JLU_DAQ_V1, PLATE_V1, SHEAR_V1, SUMMARY_V1, log_format,
    slot, summary_slot,
};
pub use write::{Cell, FieldValue, number_text};

use soilbin_model::SoilState;

/// The registry of the formats a batch.toml entry may name: one line per format, its
/// `SourceFormat` variant, its batch.toml name and its table. Everything that lists formats
/// iterates [`SourceFormat::ALL`] (and [`SOIL_TEST_FORMATS`] for the soil tests): batch.toml's
/// format names and their messages, the catalog reading a `format` cell back, the fuzz harness,
/// the simulator's run logs. A new DAQ export is its table in `tables.rs` plus one line here.
macro_rules! registry {
    ($($(#[$doc:meta])* $variant:ident => $name:literal, $table:ident;)+) => {
        /// A format a batch.toml entry may name (see the registry above).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum SourceFormat {
            $($(#[$doc])* $variant,)+
        }

        impl SourceFormat {
            /// Every format, in registry order (FORMATS.md order).
            pub const ALL: [SourceFormat; [$($name),+].len()] = [$(SourceFormat::$variant),+];

            /// The exact format name used in batch.toml.
            pub const fn as_str(self) -> &'static str {
                match self {
                    $(SourceFormat::$variant => $name,)+
                }
            }

            /// The table of the format.
            pub const fn table(self) -> &'static LogFormat {
                match self {
                    $(SourceFormat::$variant => &$table,)+
                }
            }
        }
    };
}

registry! {
    /// Chinese header keys and column names, mm / ° / ms.
    JluDaqV1 => "jlu-daq-v1", JLU_DAQ_V1;
    /// Plain CSV in SI units, metadata in batch.toml.
    GenericV1 => "generic-v1", GENERIC_V1;
    /// Steady values only, one row per run.
    SummaryV1 => "summary-v1", SUMMARY_V1;
}

/// The soil-test formats (plate and shear tests), which batch.toml lists by section, not by a
/// format name.
pub const SOIL_TEST_FORMATS: [&LogFormat; 2] = [&PLATE_V1, &SHEAR_V1];

impl SourceFormat {
    /// The format of a batch.toml format name (the inverse of [`SourceFormat::as_str`]).
    pub fn from_name(name: &str) -> Option<Self> {
        SourceFormat::ALL.into_iter().find(|f| f.as_str() == name)
    }

    /// What a file of the format holds.
    pub const fn kind(self) -> FileKind {
        self.table().kind
    }

    /// Whether the format is a run log (the six channels of one run over time): the formats a
    /// `[[trial]]` entry names, and the ones the simulator writes.
    pub const fn is_run_log(self) -> bool {
        matches!(self.kind(), FileKind::RunLog)
    }

    /// The registry's formats of `kind`, in registry order.
    pub fn of_kind(kind: FileKind) -> impl Iterator<Item = SourceFormat> {
        SourceFormat::ALL
            .into_iter()
            .filter(move |f| f.kind() == kind)
    }

    /// The run-log formats, in registry order.
    pub fn run_logs() -> impl Iterator<Item = SourceFormat> {
        SourceFormat::of_kind(FileKind::RunLog)
    }
}

/// Every table: the registry's formats, then the soil tests.
pub fn every_table() -> impl Iterator<Item = &'static LogFormat> {
    (SourceFormat::ALL.into_iter().map(SourceFormat::table)).chain(SOIL_TEST_FORMATS)
}

/// Format names for a message, `a, b or c` (`a` alone for one).
pub fn names_in_words(formats: impl IntoIterator<Item = SourceFormat>) -> String {
    let names: Vec<&str> = formats.into_iter().map(SourceFormat::as_str).collect();
    match names.split_last() {
        None => String::new(),
        Some((last, [])) => (*last).to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// What a file of a format holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FileKind {
    /// One run's channels over time (the canonical log slots).
    RunLog,
    /// Steady values of many runs, one row each.
    Summary,
    /// A plate (pressure-sinkage) test.
    PlateTest,
    /// A shear test.
    ShearTest,
}

impl std::fmt::Display for SourceFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How a number in a file relates to the number the reader delivers (SI for log columns; the
/// batch.toml unit for header values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// The same number.
    One,
    /// Thousandths: mm → m, ms → s.
    Milli,
    /// Degrees → radians.
    Degree,
    /// Percent → ratio.
    Percent,
}

impl Scale {
    /// The factor from the file's unit to the delivered unit.
    pub const fn factor(self) -> f64 {
        match self {
            Scale::One => 1.0,
            Scale::Milli => 1e-3,
            Scale::Degree => std::f64::consts::PI / 180.0,
            Scale::Percent => 0.01,
        }
    }

    /// A number as read from a file → the delivered number.
    #[inline]
    pub fn read(self, v: f64) -> f64 {
        v * self.factor()
    }

    /// A delivered number → the number written into a file.
    #[inline]
    pub fn write(self, v: f64) -> f64 {
        match self {
            Scale::One => v,
            Scale::Milli => v * 1000.0,
            Scale::Degree => v.to_degrees(),
            Scale::Percent => v * 100.0,
        }
    }
}

/// What a cell of a column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// A finite number. An empty cell drops the row ([`LogFormat::drop_empty_rows`]) or is
    /// refused.
    Number,
    /// A finite number, or an empty cell where a quantity was not reported (NaN in the slot).
    NumberOrEmpty,
    /// Non-empty text, trimmed.
    Text,
}

/// One column of a file: its name in the file, the canonical slot it fills, its unit and how
/// its numbers reach the delivered unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColumnSpec {
    /// Exact column name in the column row.
    pub name: &'static str,
    /// Canonical slot (see [`slot`] for logs, [`summary_slot`] for summary-v1).
    pub slot: usize,
    /// The unit of the file's numbers, as FORMATS.md writes it (`""` for text and ratios).
    pub unit: &'static str,
    /// From the file's unit to the delivered one.
    pub scale: Scale,
    pub kind: CellKind,
    /// Decimals the laboratory writes (the reader takes any); `None`: the shortest text that
    /// reads back as the same number.
    pub decimals: Option<usize>,
}

impl ColumnSpec {
    /// A number column.
    pub const fn number(
        name: &'static str,
        slot: usize,
        unit: &'static str,
        scale: Scale,
        decimals: usize,
    ) -> Self {
        Self::with(name, slot, unit, scale, CellKind::Number, Some(decimals))
    }

    /// A number column whose cells may be empty (summary tables).
    pub const fn number_or_empty(
        name: &'static str,
        slot: usize,
        unit: &'static str,
        scale: Scale,
    ) -> Self {
        Self::with(name, slot, unit, scale, CellKind::NumberOrEmpty, None)
    }

    /// A text column.
    pub const fn text(name: &'static str, slot: usize) -> Self {
        Self::with(name, slot, "", Scale::One, CellKind::Text, None)
    }

    const fn with(
        name: &'static str,
        slot: usize,
        unit: &'static str,
        scale: Scale,
        kind: CellKind,
        decimals: Option<usize>,
    ) -> Self {
        ColumnSpec {
            name,
            slot,
            unit,
            scale,
            kind,
            decimals,
        }
    }
}

/// A metadata field a log header may carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MetaField {
    TrialId,
    Date,
    Wheel,
    Simulant,
    SoilState,
    LoadN,
    SlipSet,
    SpeedSetMmS,
    SampleRateHz,
}

impl MetaField {
    /// The batch.toml name of the field.
    pub fn manifest_name(self) -> &'static str {
        match self {
            MetaField::TrialId => "id",
            MetaField::Date => "date",
            MetaField::Wheel => "wheel",
            MetaField::Simulant => "soil",
            MetaField::SoilState => "soil_state",
            MetaField::LoadN => "load_N",
            MetaField::SlipSet => "slip_set",
            MetaField::SpeedSetMmS => "speed_set_mm_s",
            MetaField::SampleRateHz => "sample_rate_Hz",
        }
    }
}

/// How a header value is read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MetaKind {
    /// Free text (trimmed).
    Text,
    /// A number; the scale takes it to the manifest's unit.
    Number(Scale),
    /// A soil state word, looked up in the format's `soil_states`.
    SoilState,
}

/// One header key of a format.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeaderKeySpec {
    /// Exact key text before the separator.
    pub key: &'static str,
    pub field: MetaField,
    pub kind: MetaKind,
    /// Whether a file of this format must carry the key.
    pub required: bool,
}

/// A file format (trial log, summary table, plate or shear test), declaratively.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogFormat {
    /// The batch.toml format name; `None` for plate and shear tests, which have none.
    pub format: Option<SourceFormat>,
    /// What a file of the format holds.
    pub kind: FileKind,
    /// The extension the laboratory's files of this format have (without the dot).
    pub extension: &'static str,
    /// Whether the laboratory's exporter sometimes starts a file with a UTF-8 byte-order mark
    /// (the parser accepts one in every format; the simulator writes one only where this is
    /// true).
    pub bom: bool,
    /// Header lines start with this; `None`: no header lines, the first line is the column row.
    pub header_prefix: Option<&'static str>,
    /// The title line the laboratory writes first (after the prefix); the reader skips it like
    /// any header line without a separator.
    pub title: Option<&'static str>,
    /// Separators between key and value in a header line (first found wins; the writer uses
    /// the first).
    pub header_separators: &'static [char],
    /// The header keys, in the order the laboratory writes them.
    pub header_keys: &'static [HeaderKeySpec],
    /// Soil state words of the header.
    pub soil_states: &'static [(&'static str, SoilState)],
    /// The columns, in the order the laboratory writes them; a file may order them otherwise,
    /// but every one must be there, and no other.
    pub columns: &'static [ColumnSpec],
    /// Number of canonical slots filled.
    pub slots: usize,
    /// Slot that must strictly increase from row to row.
    pub increasing: Option<usize>,
    /// Rows with an empty [`CellKind::Number`] cell are counted and left out (true) or refused
    /// (false).
    pub drop_empty_rows: bool,
}

impl LogFormat {
    /// The column names in table order, comma-separated (for messages and the column row).
    pub fn column_names(&self) -> String {
        self.columns
            .iter()
            .map(|c| c.name)
            .collect::<Vec<_>>()
            .join(",")
    }

    /// The column that fills `slot`.
    pub fn column_of(&self, slot: usize) -> Option<&'static ColumnSpec> {
        self.columns.iter().find(|c| c.slot == slot)
    }

    /// The header word of a soil state.
    pub fn soil_state_word(&self, state: SoilState) -> Option<&'static str> {
        self.soil_states
            .iter()
            .find(|(_, s)| *s == state)
            .map(|(w, _)| *w)
    }
}
