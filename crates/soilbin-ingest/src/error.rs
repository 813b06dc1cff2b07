//! Typed refusals of the reading half: each names the file and, where it applies, the line
//! and column (both 1-based; lines count header lines), what was found and what was expected.

use soilbin_formats::FormatError;
use soilbin_model::ModelError;

/// Why a batch (or one of its files) is refused.
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    /// A file that breaks its format: a cell, a row, the column row, a header line, no rows,
    /// text that is not UTF-8 (the parser's refusal, with file, line and column).
    ///
    /// Display: `run-0002.csv:17:3 (column sinkage_m): expected a number, found "abc"`.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// batch.toml is not valid TOML, or does not have the manifest's shape.
    #[error("{file}:{line}:{column}: {message}")]
    Toml {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    /// A file that the manifest lists (or batch.toml itself) is not there or cannot be read.
    #[error("{file}: cannot read ({source}); listed in {listed_in}")]
    Io {
        file: String,
        listed_in: String,
        #[source]
        source: std::io::Error,
    },
    /// An entry of batch.toml that is refused: unknown format, missing field, bad path, a file
    /// listed twice...
    ///
    /// Display: `batch.toml:12:10: [[trial]] #1 (file = "run.csv"): unknown format "generic-v2": …`.
    #[error("{file}:{line}:{column}: {entry}: {message}")]
    Manifest {
        /// Always batch.toml (relative to the batch folder).
        file: String,
        /// 1-based line of the offending value (or of its table's header).
        line: usize,
        /// 1-based column.
        column: usize,
        /// Which entry, e.g. `[[trial]] #3 (file = "run-0002.csv")`.
        entry: String,
        message: String,
    },
    /// A number outside its physical range, in batch.toml or in a log header.
    ///
    /// Display: `batch.toml:17:12: [[trial]] #1 (file = "run.csv"): slip_set = 1 is out of
    /// range: expected 0 <= slip_set < 1`, or `j.txt:8:13: header "设定滑转率(%): 160":
    /// slip_set = 1.6 is out of range: expected 0 <= slip_set < 1`.
    #[error(
        "{file}:{line}:{column}: {entry}: {name} = {value} is out of range: expected {expected}"
    )]
    OutOfRange {
        /// batch.toml, or the log whose header holds the value.
        file: String,
        /// 1-based line of the value.
        line: usize,
        /// 1-based column of the value.
        column: usize,
        /// Where in the file: a batch.toml entry, or the header line as written.
        entry: String,
        /// The quantity, as batch.toml names it.
        name: &'static str,
        /// The value, in batch.toml's unit (a header's percent slip as a ratio).
        value: f64,
        /// The admissible range.
        expected: &'static str,
    },
    /// A trial whose wheel id is not a `[[wheel]]` of batch.toml.
    #[error(
        "{file}:{line}:{column}: {entry}: wheel {wheel:?} is not a [[wheel]] of batch.toml: expected one of {}",
        known.join(", ")
    )]
    UnknownWheel {
        /// batch.toml, or the log whose header names the wheel.
        file: String,
        line: usize,
        column: usize,
        entry: String,
        wheel: String,
        /// The wheel ids of batch.toml.
        known: Vec<String>,
    },
    /// A trial id that a run of the batch already uses.
    #[error(
        "{file}:{line}:{column}: {entry}: duplicate trial id {id:?}: already used by {first}; expected each trial id once"
    )]
    DuplicateTrialId {
        /// batch.toml, the log whose header holds the id, or the summary table.
        file: String,
        line: usize,
        column: usize,
        entry: String,
        id: String,
        /// The file of the run that has the id first.
        first: String,
    },
    /// A batch name that cannot be a catalog partition.
    #[error(
        "{file}:{line}:{column}: batch = {name:?} is not a valid batch name: {reason}; expected a name without control characters, at most 249 bytes once percent-encoded"
    )]
    BatchName {
        /// Always batch.toml.
        file: String,
        line: usize,
        column: usize,
        name: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A value that the model refuses (wheel geometry, soil parameters, soil state), with the
    /// model's message.
    #[error("{file}:{line}:{column}: {entry}: {source}")]
    Model {
        file: String,
        /// 1-based line of the value (or of its table's header).
        line: usize,
        /// 1-based column.
        column: usize,
        entry: String,
        #[source]
        source: ModelError,
    },
    /// Metadata given both in a log header and in batch.toml that disagrees.
    #[error(
        "{file}:{line}:{column}: {field} disagrees: the file header says {header}, batch.toml:{manifest_line}:{manifest_column} says {manifest}"
    )]
    Disagree {
        file: String,
        /// Line of the header value in the log.
        line: usize,
        /// Column of the header value in the log.
        column: usize,
        /// The field, as batch.toml names it.
        field: &'static str,
        header: String,
        /// Line of the value in batch.toml.
        manifest_line: usize,
        /// Column of the value in batch.toml.
        manifest_column: usize,
        manifest: String,
    },
    /// A well-formed value no rig can produce (see `plausible`): the cell, what is wrong
    /// and, where a factor of 10ⁿ explains it, the unit it was probably logged in.
    ///
    /// Display: `run.csv:57:3 (column sinkage_m): sinkage 17 m exceeds the wheel diameter
    /// 0.3 m; was it logged in mm?`.
    #[error("{file}:{line}:{column} (column {column_name}): {message}")]
    Implausible {
        file: String,
        line: usize,
        column: usize,
        column_name: String,
        message: String,
    },
    /// A file that is text in another encoding than UTF-8.
    #[error(
        "{file}: not UTF-8 (looks like {encoding}): expected UTF-8 text; save the file as UTF-8"
    )]
    NotUtf8Like {
        file: String,
        /// The encoding it looks like, e.g. `UTF-16LE`.
        encoding: &'static str,
    },
    /// A date that is not a calendar date.
    #[error(
        "{file}:{line}:{column}: {entry}: date {value:?} is not a calendar date: expected YYYY-MM-DD (e.g. 2011-05-14)"
    )]
    BadDate {
        /// batch.toml or the log whose header holds the date.
        file: String,
        line: usize,
        column: usize,
        entry: String,
        /// The date as written.
        value: String,
    },
    /// The batch folder given is not there (or is a file).
    #[error("batch folder {}: {reason}", path.display())]
    NoBatchFolder {
        path: std::path::PathBuf,
        reason: &'static str,
    },
    /// A run whose data do not allow steady-state extraction (e.g. the carriage never moves),
    /// with the values that show it.
    #[error("{file}: {source}")]
    Run {
        file: String,
        #[source]
        source: crate::steady::SteadyError,
    },
    /// A run whose steady values contradict its command or its own channels (see `run_check`):
    /// a slip another wheel-angle unit explains, a slip outside the physical range, a driven
    /// wheel's torque or drawbar pull of the wrong sign. Line and column are the channel's
    /// column header cell.
    ///
    /// Display: `run.csv:1:4 (column wheel_angle_rad): measured slip 0.988 against the
    /// commanded 0.300 (expected within 0.15); with the wheel angle in degrees it would be
    /// 0.300: was wheel_angle_rad logged in degrees?`.
    #[error("{file}:{line}:{column} (column {column_name}): {source}")]
    RunValues {
        file: String,
        line: usize,
        column: usize,
        column_name: String,
        #[source]
        source: Box<crate::run_check::RunCheckError>,
    },
}

impl IngestError {
    /// The file the error is about (relative to the batch folder; empty when the batch folder
    /// itself is missing).
    pub fn file(&self) -> &str {
        match self {
            IngestError::Format(e) => e.file(),
            IngestError::Toml { file, .. }
            | IngestError::Io { file, .. }
            | IngestError::Manifest { file, .. }
            | IngestError::OutOfRange { file, .. }
            | IngestError::UnknownWheel { file, .. }
            | IngestError::DuplicateTrialId { file, .. }
            | IngestError::BatchName { file, .. }
            | IngestError::Model { file, .. }
            | IngestError::Disagree { file, .. }
            | IngestError::Implausible { file, .. }
            | IngestError::NotUtf8Like { file, .. }
            | IngestError::BadDate { file, .. }
            | IngestError::Run { file, .. }
            | IngestError::RunValues { file, .. } => file,
            IngestError::NoBatchFolder { .. } => "",
        }
    }
}

/// 1-based (line, column) of byte offset `pos` in `text` (column in characters).
pub(crate) fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(text.len());
    let before = text.get(..pos).unwrap_or(text);
    let line = before.bytes().filter(|&b| b == b'\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let on_line = before.get(line_start..).unwrap_or("");
    // A byte-order mark opening the file is no column of its first line.
    let on_line = if line_start == 0 {
        on_line.strip_prefix('\u{feff}').unwrap_or(on_line)
    } else {
        on_line
    };
    (line, on_line.chars().count() + 1)
}
