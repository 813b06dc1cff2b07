//! [`read_batch`]: a batch folder → a validated, normalized [`IngestedBatch`] (batch.toml's
//! form is `batch_toml`, the batch-name rule `batch_name`).

use crate::error::{IngestError, line_col};
use crate::formats::{
    self, FormatError, HeaderValue, LogFormat, MetaField, PLATE_V1, ParsedTable, SHEAR_V1,
    SummaryRow, run_samples,
};
use crate::steady;
use crate::{IngestedBatch, PlateTest, RawFile, RunSamples, ShearTest, SourceFormat, TrialSummary};
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use soilbin_formats::is_calendar_date;
use soilbin_model::{ModelError, ShapeKind, Soil, SoilParams, SoilState, Wheel, WheelSpec};
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

pub use crate::batch_name::partition_dir_name;
pub use crate::batch_toml::{
    MANIFEST, Manifest, PlateEntry, ShearEntry, SummaryEntry, TrialEntry, parse_manifest,
};

/// batch.toml's text and where its lines start, to turn the byte spans of its values into
/// line:column (every entry's positions are taken, so scanning the text from its start for
/// each made a batch of many runs quadratic).
#[derive(Debug, Clone, Copy)]
struct Source<'a> {
    text: &'a str,
    line_starts: &'a [usize],
}

impl Source<'_> {
    /// Where each line of `text` starts.
    fn line_starts(text: &str) -> Vec<usize> {
        std::iter::once(0)
            .chain(
                text.bytes()
                    .enumerate()
                    .filter(|(_, b)| *b == b'\n')
                    .map(|(i, _)| i + 1),
            )
            .collect()
    }

    /// 1-based (line, column) of the start of `span`, as [`line_col`] counts them.
    fn pos(self, span: Range<usize>) -> (usize, usize) {
        let at = span.start.min(self.text.len());
        let line = self.line_starts.partition_point(|&s| s <= at).max(1);
        let start = self.line_starts[line - 1];
        if start == 0 {
            return line_col(self.text, at);
        }
        let on_line = self.text.get(start..at).unwrap_or("");
        (line, on_line.chars().count() + 1)
    }
}

/// Where a value was written, for messages: a batch.toml entry or a log header line.
#[derive(Debug, Clone)]
struct At {
    file: String,
    line: usize,
    column: usize,
    /// The entry (`[[trial]] #1 (file = "run.csv")`) or the header line (`header "…: …"`).
    entry: String,
}

impl At {
    /// A value of batch.toml.
    fn manifest(src: Source<'_>, span: Range<usize>, entry: &str) -> At {
        let (line, column) = src.pos(span);
        At {
            file: MANIFEST.to_string(),
            line,
            column,
            entry: entry.to_string(),
        }
    }

    /// A header value of the log `file` in `fmt`.
    fn header(file: &str, h: &HeaderValue, fmt: &LogFormat) -> At {
        let key = fmt
            .header_keys
            .iter()
            .find(|k| k.field == h.field)
            .map_or(h.field.manifest_name(), |k| k.key);
        At {
            file: file.to_string(),
            line: h.line,
            column: h.column,
            entry: format!("header {:?}", format!("{key}: {}", h.text)),
        }
    }

    fn out_of_range(self, name: &'static str, value: f64, expected: &'static str) -> IngestError {
        IngestError::OutOfRange {
            file: self.file,
            line: self.line,
            column: self.column,
            entry: self.entry,
            name,
            value,
            expected,
        }
    }
}

fn manifest_err(
    (line, column): (usize, usize),
    entry: impl Into<String>,
    message: impl Into<String>,
) -> IngestError {
    IngestError::Manifest {
        file: MANIFEST.to_string(),
        line,
        column,
        entry: entry.into(),
        message: message.into(),
    }
}

fn model_err((line, column): (usize, usize), entry: &str, source: ModelError) -> IngestError {
    IngestError::Model {
        file: MANIFEST.to_string(),
        line,
        column,
        entry: entry.to_string(),
        source,
    }
}

fn soil_state(src: Source<'_>, entry: &str, s: &Spanned<String>) -> Result<SoilState, IngestError> {
    s.get_ref()
        .parse::<SoilState>()
        .map_err(|e| model_err(src.pos(s.span()), entry, e))
}

/// A wheel of the manifest, validated.
#[derive(Debug, Clone)]
struct WheelInfo {
    id: String,
    wheel: Wheel,
    lug_count: u32,
    lug_height_m: f64,
    lug_thickness_m: f64,
}

fn validate_wheel(
    src: Source<'_>,
    i: usize,
    w: &Spanned<WheelSpec>,
) -> Result<WheelInfo, IngestError> {
    let spec = w.get_ref();
    let entry = format!("[[wheel]] #{} (id = {:?})", i + 1, spec.id);
    // A value left out is said as such, not as the NaN or 0 it defaults to.
    if spec.shape == ShapeKind::Drum && spec.edge_radius_m.is_none() {
        return Err(manifest_err(
            src.pos(w.span()),
            entry,
            "missing `edge_radius_m`: expected the rim radius at the edges of a drum (0.5·radius_m <= edge_radius_m < radius_m)",
        ));
    }
    if spec.lug_count > 0 && spec.lug_height_m == 0.0 {
        return Err(manifest_err(
            src.pos(w.span()),
            entry,
            format!(
                "lug_height_m is 0 or missing on a wheel with lug_count = {}: expected the lug height (m, > 0)",
                spec.lug_count
            ),
        ));
    }
    let wheel = spec
        .wheel()
        .map_err(|source| model_err(src.pos(w.span()), &entry, source))?;
    Ok(WheelInfo {
        id: spec.id.clone(),
        wheel,
        lug_count: spec.lug_count,
        lug_height_m: spec.lug_height_m,
        lug_thickness_m: spec.lug_thickness_m,
    })
}

/// Read a whole file and hash it (once); `listed_in` says where a missing file is listed.
fn read_raw(dir: &Path, rel: &str, listed_in: String) -> Result<(Vec<u8>, RawFile), IngestError> {
    let bytes = std::fs::read(dir.join(rel)).map_err(|source| IngestError::Io {
        file: rel.to_string(),
        listed_in,
        source,
    })?;
    if let Some(encoding) = utf16_guess(&bytes) {
        return Err(IngestError::NotUtf8Like {
            file: rel.to_string(),
            encoding,
        });
    }
    let raw = RawFile {
        path: rel.replace('\\', "/"),
        size_bytes: bytes.len() as u64,
        sha256: sha256_hex(&bytes),
    };
    Ok((bytes, raw))
}

/// The SHA-256 of `bytes`, lowercase hex (as the manifest records it).
pub(crate) fn sha256_hex(bytes: &[u8]) -> String {
    let sha = Sha256::digest(bytes);
    let mut hex = String::with_capacity(64);
    for b in sha.iter() {
        use std::fmt::Write;
        let _ = write!(hex, "{b:02x}");
    }
    hex
}

/// `Some("UTF-16LE")` (or BE) when `bytes` look like UTF-16 text: a UTF-16 byte-order mark, or
/// a NUL in every other byte of the first line, which ASCII in UTF-16 gives.
fn utf16_guess(bytes: &[u8]) -> Option<&'static str> {
    match bytes {
        [0xFF, 0xFE, ..] => return Some("UTF-16LE"),
        [0xFE, 0xFF, ..] => return Some("UTF-16BE"),
        _ => {}
    }
    let head = &bytes[..bytes.len().min(200)];
    if head.len() < 8 {
        return None;
    }
    let nul_at = |parity: usize| {
        head.iter()
            .enumerate()
            .filter(|(i, b)| i % 2 == parity && **b == 0)
            .count()
    };
    let half = head.len() / 2;
    if nul_at(1) * 10 >= half * 9 {
        Some("UTF-16LE")
    } else if nul_at(0) * 10 >= half * 9 {
        Some("UTF-16BE")
    } else {
        None
    }
}

/// Read a file that batch.toml lists at `file` (a path inside the batch folder).
fn read_listed(
    dir: &Path,
    src: Source<'_>,
    file: &Spanned<String>,
) -> Result<(Vec<u8>, RawFile), IngestError> {
    let rel = file.get_ref();
    let (line, column) = src.pos(file.span());
    if rel.is_empty() || Path::new(rel).is_absolute() || rel.split(['/', '\\']).any(|c| c == "..") {
        return Err(manifest_err(
            (line, column),
            format!("file = {rel:?}"),
            "expected a path inside the batch folder (relative, without `..`)",
        ));
    }
    read_raw(dir, rel, format!("{MANIFEST}:{line}:{column}"))
}

/// Metadata of one logged run after header and manifest are reconciled.
#[derive(Debug, Clone)]
struct RunMeta {
    trial_id: String,
    /// Where the trial id was written.
    trial_id_at: At,
    wheel: String,
    /// Where the wheel id was written.
    wheel_at: At,
    soil_state: SoilState,
    load_n: f64,
    slip_set: f64,
    speed_set_mm_s: f64,
    date: Option<String>,
}

fn fmt_num(v: f64) -> String {
    format!("{v}")
}

/// Reconcile header metadata (jlu-daq-v1) with the manifest entry; header wins only where the
/// manifest is silent; both given and different → error naming both. A value out of range is
/// blamed on where it was written: batch.toml when the entry gives it, else the log header.
fn reconcile(
    src: Source<'_>,
    file: &str,
    entry_name: &str,
    t: &Spanned<TrialEntry>,
    fmt: &LogFormat,
    header: &[HeaderValue],
    soil: &Spanned<String>,
) -> Result<RunMeta, IngestError> {
    let entry = t.get_ref();
    let get = |f: MetaField| header.iter().find(|h| h.field == f);
    let in_manifest = |span: Range<usize>| At::manifest(src, span, entry_name);
    let in_header = |h: &HeaderValue| At::header(file, h, fmt);
    let disagree = |h: &HeaderValue, header: String, span: Range<usize>, manifest: String| {
        let (manifest_line, manifest_column) = src.pos(span);
        IngestError::Disagree {
            file: file.to_string(),
            line: h.line,
            column: h.column,
            field: h.field.manifest_name(),
            header,
            manifest_line,
            manifest_column,
            manifest,
        }
    };
    let text =
        |f: MetaField, m: &Option<Spanned<String>>| -> Result<Option<(String, At)>, IngestError> {
            match (get(f), m) {
                (Some(h), Some(m)) if h.text != *m.get_ref() => Err(disagree(
                    h,
                    format!("{:?}", h.text),
                    m.span(),
                    format!("{:?}", m.get_ref()),
                )),
                (_, Some(m)) => Ok(Some((m.get_ref().clone(), in_manifest(m.span())))),
                (Some(h), None) => Ok(Some((h.text.clone(), in_header(h)))),
                (None, None) => Ok(None),
            }
        };
    let num = |f: MetaField, m: &Option<Spanned<f64>>| -> Result<Option<(f64, At)>, IngestError> {
        match (get(f).and_then(|h| h.number.map(|v| (h, v))), m) {
            (Some((h, v)), Some(m))
                if (v - *m.get_ref()).abs() > 1e-9 * v.abs().max(m.get_ref().abs()).max(1.0) =>
            {
                Err(disagree(h, fmt_num(v), m.span(), fmt_num(*m.get_ref())))
            }
            (_, Some(m)) => Ok(Some((*m.get_ref(), in_manifest(m.span())))),
            (Some((h, v)), None) => Ok(Some((v, in_header(h)))),
            (None, None) => Ok(None),
        }
    };
    let missing = |name: &str| {
        manifest_err(
            src.pos(t.span()),
            entry_name,
            format!("missing `{name}`: expected it in the entry (or in the file header)"),
        )
    };
    let (trial_id, trial_id_at) =
        text(MetaField::TrialId, &entry.id)?.ok_or_else(|| missing("id"))?;
    let (wheel, wheel_at) =
        text(MetaField::Wheel, &entry.wheel)?.ok_or_else(|| missing("wheel"))?;
    let date = match text(MetaField::Date, &entry.date)? {
        Some((d, at)) if !is_calendar_date(&d) => {
            return Err(IngestError::BadDate {
                file: at.file,
                line: at.line,
                column: at.column,
                entry: at.entry,
                value: d,
            });
        }
        d => d.map(|(d, _)| d),
    };
    if let Some(h) = get(MetaField::Simulant)
        && h.text != *soil.get_ref()
    {
        return Err(disagree(
            h,
            format!("{:?}", h.text),
            soil.span(),
            format!("soil = {:?}", soil.get_ref()),
        ));
    }
    let manifest_state = match &entry.soil_state {
        Some(s) => Some((soil_state(src, entry_name, s)?, s.span())),
        None => None,
    };
    let soil_state = match (get(MetaField::SoilState), manifest_state) {
        (Some(h), Some((m, span))) if h.soil_state != Some(m) => {
            return Err(disagree(
                h,
                format!("{} ({})", h.text, h.soil_state.map_or("?", |s| s.as_str())),
                span,
                m.to_string(),
            ));
        }
        (_, Some((m, _))) => m,
        (Some(h), None) => h.soil_state.ok_or_else(|| missing("soil_state"))?,
        (None, None) => return Err(missing("soil_state")),
    };
    let (load_n, load_at) =
        num(MetaField::LoadN, &entry.load_n)?.ok_or_else(|| missing("load_N"))?;
    let (slip_set, slip_at) =
        num(MetaField::SlipSet, &entry.slip_set)?.ok_or_else(|| missing("slip_set"))?;
    let (speed_set_mm_s, speed_at) = num(MetaField::SpeedSetMmS, &entry.speed_set_mm_s)?
        .ok_or_else(|| missing("speed_set_mm_s"))?;
    let rate = num(MetaField::SampleRateHz, &entry.sample_rate_hz)?;
    check_range(load_at, "load_N", load_n, |v| v > 0.0, "load_N > 0")?;
    check_range(
        slip_at,
        "slip_set",
        slip_set,
        |v| (0.0..1.0).contains(&v),
        "0 <= slip_set < 1",
    )?;
    check_range(
        speed_at,
        "speed_set_mm_s",
        speed_set_mm_s,
        |v| v > 0.0,
        "speed_set_mm_s > 0",
    )?;
    if let Some((hz, at)) = rate {
        check_range(at, "sample_rate_Hz", hz, |v| v > 0.0, "sample_rate_Hz > 0")?;
    }
    Ok(RunMeta {
        trial_id,
        trial_id_at,
        wheel,
        wheel_at,
        soil_state,
        load_n,
        slip_set,
        speed_set_mm_s,
        date,
    })
}

/// `v` must be finite and `ok`; else the refusal names where `v` was written.
fn check_range(
    at: At,
    name: &'static str,
    v: f64,
    ok: impl Fn(f64) -> bool,
    expected: &'static str,
) -> Result<(), IngestError> {
    if v.is_finite() && ok(v) {
        Ok(())
    } else {
        Err(at.out_of_range(name, v, expected))
    }
}

/// One logged trial, read and summarized.
struct LoggedRun {
    summary: TrialSummary,
    samples: RunSamples,
    raw: RawFile,
    /// Where the trial id was written.
    trial_id_at: At,
}

fn read_trial(
    dir: &Path,
    src: Source<'_>,
    index: usize,
    t: &Spanned<TrialEntry>,
    format: SourceFormat,
    manifest: &Manifest,
    wheels: &HashMap<String, WheelInfo>,
) -> Result<LoggedRun, IngestError> {
    let fmt = format.table();
    let file = t.get_ref().file.get_ref();
    let entry_name = format!("[[trial]] #{} (file = {:?})", index + 1, file);
    let (bytes, raw) = read_listed(dir, src, &t.get_ref().file)?;
    let parsed: ParsedTable = formats::parse_table(file, &bytes, fmt)?;
    drop(bytes);
    let meta = reconcile(
        src,
        file,
        &entry_name,
        t,
        fmt,
        &parsed.header,
        &manifest.soil,
    )?;
    let Some(w) = wheels.get(&meta.wheel) else {
        let at = meta.wheel_at;
        return Err(IngestError::UnknownWheel {
            file: at.file,
            line: at.line,
            column: at.column,
            entry: at.entry,
            wheel: meta.wheel,
            known: manifest
                .wheel
                .iter()
                .map(|w| w.get_ref().id.clone())
                .collect(),
        });
    };
    let r = w.wheel.radius_m();
    crate::plausible::check_log(
        file,
        fmt,
        &parsed,
        &crate::plausible::RunLimits {
            radius_m: r,
            load_n: meta.load_n,
            speed_set_m_s: meta.speed_set_mm_s * 1e-3,
        },
    )?;
    let ParsedTable {
        mut slots,
        dropped_rows,
        columns,
        column_line,
        ..
    } = parsed;
    // A refusal of the steady values names the channel's column header cell.
    let values_err = |source: crate::run_check::RunCheckError| {
        let slot = source.slot();
        IngestError::RunValues {
            file: file.clone(),
            line: column_line,
            column: columns.get(slot).copied().unwrap_or(0),
            column_name: (fmt.columns.iter().find(|c| c.slot == slot))
                .map_or_else(String::new, |c| c.name.to_string()),
            source: Box::new(source),
        }
    };
    let (angle_unit, angle_name) = crate::run_check::angle_column(fmt);
    let mut samples = run_samples(meta.trial_id.clone(), &mut slots);
    let st = match steady::extract(&mut samples, r, w.lug_count) {
        Ok(st) => st,
        Err(source) => {
            // A wheel angle in the wrong unit can stop the extraction itself (radians under
            // degrees give a lugged wheel less than one lug period): blame the unit when the
            // run's rough slip says so.
            if let Some(s) = crate::run_check::rough_slip(&samples, r)
                && let Err(e @ crate::run_check::RunCheckError::AngleUnit { .. }) =
                    crate::run_check::check_slip(s, meta.slip_set, angle_unit, angle_name)
            {
                return Err(values_err(e));
            }
            return Err(IngestError::Run {
                file: file.clone(),
                source,
            });
        }
    };
    crate::run_check::check_slip(st.slip, meta.slip_set, angle_unit, angle_name)
        .map_err(values_err)?;
    crate::run_check::check_signs(&samples, &st, r, meta.load_n).map_err(values_err)?;
    let efficiency = soilbin_model::tractive_efficiency(st.drawbar_n, st.torque_nm, r, st.slip);
    let summary = TrialSummary {
        trial_id: meta.trial_id,
        batch: manifest.batch.get_ref().clone(),
        wheel: w.id.clone(),
        shape: w.wheel.shape(),
        radius_m: r,
        width_m: w.wheel.width_m(),
        edge_radius_m: w.wheel.edge_radius_m(),
        lug_count: w.lug_count,
        lug_height_m: w.lug_height_m,
        lug_thickness_m: w.lug_thickness_m,
        soil_state: meta.soil_state,
        load_n: meta.load_n,
        slip_set: Some(meta.slip_set),
        speed_set_m_s: Some(meta.speed_set_mm_s * 1e-3),
        slip: Some(st.slip),
        speed_m_s: Some(st.speed_m_s),
        sinkage_m: Some(st.sinkage_m),
        torque_nm: Some(st.torque_nm),
        drawbar_n: Some(st.drawbar_n),
        rolling_resistance_n: Some(soilbin_model::rolling_resistance_n(
            st.torque_nm,
            r,
            st.drawbar_n,
        )),
        efficiency,
        slip_std: Some(st.slip_std),
        speed_std_m_s: Some(st.speed_std_m_s),
        sinkage_std_m: Some(st.sinkage_std_m),
        torque_std_nm: Some(st.torque_std_nm),
        drawbar_std_n: Some(st.drawbar_std_n),
        static_sinkage_m: Some(st.static_sinkage_m),
        lug_amplitude_sinkage_m: st.lug_amplitude_sinkage_m,
        lug_amplitude_torque_nm: st.lug_amplitude_torque_nm,
        lug_amplitude_drawbar_n: st.lug_amplitude_drawbar_n,
        samples: samples.time_s.len() as u64,
        dropped_rows,
        spikes_removed: st.spikes_removed,
        steady_start_s: Some(st.start_s),
        steady_end_s: Some(st.end_s),
        format,
        file: raw.path.clone(),
        date: meta.date,
        gravity_m_s2: *manifest.gravity_m_s2.get_ref(),
    };
    Ok(LoggedRun {
        summary,
        samples,
        raw,
        trial_id_at: meta.trial_id_at,
    })
}

/// The runs of one summary table. `ids` maps the trial ids already used to where they are
/// (file, or file:line for summary rows); a row whose id is there is refused.
fn summary_trials(
    file: &str,
    rows: Vec<SummaryRow>,
    manifest: &Manifest,
    wheels: &HashMap<String, WheelInfo>,
    ids: &mut HashMap<String, String>,
) -> Result<Vec<TrialSummary>, IngestError> {
    // Every refusal names the cell by the column's position in this file.
    let cell_err = |row: &SummaryRow, name: &str, expected: String, found: String| {
        IngestError::Format(FormatError::Cell {
            file: file.to_string(),
            line: row.line,
            column: row.column(name),
            column_name: name.to_string(),
            expected,
            found,
            hint: None,
        })
    };
    let check = |row: &SummaryRow,
                 name: &str,
                 v: Option<f64>,
                 ok: &dyn Fn(f64) -> bool,
                 expected: &dyn Fn() -> String|
     -> Result<(), IngestError> {
        match v {
            Some(v) if !(v.is_finite() && ok(v)) => {
                Err(cell_err(row, name, expected(), fmt_num(v)))
            }
            _ => Ok(()),
        }
    };
    let mut out = Vec::with_capacity(rows.len());
    for row in rows {
        let Some(w) = wheels.get(&row.wheel) else {
            let known: Vec<&str> = manifest
                .wheel
                .iter()
                .map(|w| w.get_ref().id.as_str())
                .collect();
            return Err(cell_err(
                &row,
                "wheel",
                format!("a [[wheel]] id of batch.toml ({})", known.join(", ")),
                format!("{:?}", row.wheel),
            ));
        };
        let soil_state: SoilState = row.soil_state.parse().map_err(|_| {
            cell_err(
                &row,
                "soil_state",
                "natural or loose".into(),
                format!("{:?}", row.soil_state),
            )
        })?;
        let Some(load_n) = row.load_n else {
            return Err(cell_err(
                &row,
                "load_N",
                "a load".into(),
                "an empty cell".into(),
            ));
        };
        let r = w.wheel.radius_m();
        check(&row, "load_N", Some(load_n), &|v| v > 0.0, &|| {
            "load_N > 0".into()
        })?;
        check(
            &row,
            "slip",
            row.slip,
            &|v| (0.0..1.0).contains(&v),
            &|| "0 <= slip < 1".into(),
        )?;
        check(&row, "speed_mm_s", row.speed_mm_s, &|v| v > 0.0, &|| {
            "speed_mm_s > 0".into()
        })?;
        check(
            &row,
            "sinkage_m",
            row.sinkage_m,
            &|v| (0.0..2.0 * r).contains(&v),
            &|| {
                format!(
                    "0 <= sinkage_m < {} (the diameter of wheel {:?})",
                    fmt_num(2.0 * r),
                    w.id
                )
            },
        )?;
        // torque_Nm and drawbar_N take either sign (a braked wheel, a wheel that is pulled),
        // within the limits every format's runs are held to; the parser has already refused
        // non-finite cells.
        crate::plausible::check_summary_forces(r, load_n, row.torque_nm, row.drawbar_n)
            .map_err(|(name, expected, found)| cell_err(&row, name, expected, found))?;
        if let Some(first) = ids.get(&row.trial_id) {
            return Err(IngestError::DuplicateTrialId {
                file: file.to_string(),
                line: row.line,
                column: row.column("trial_id"),
                entry: "column trial_id".to_string(),
                id: row.trial_id,
                first: first.clone(),
            });
        }
        ids.insert(row.trial_id.clone(), format!("{file}:{}", row.line));
        let rr = row
            .torque_nm
            .zip(row.drawbar_n)
            .map(|(t, d)| soilbin_model::rolling_resistance_n(t, r, d));
        let eff = match (row.torque_nm, row.drawbar_n, row.slip) {
            (Some(t), Some(d), Some(s)) => soilbin_model::tractive_efficiency(d, t, r, s),
            _ => None,
        };
        out.push(TrialSummary {
            trial_id: row.trial_id,
            batch: manifest.batch.get_ref().clone(),
            wheel: w.id.clone(),
            shape: w.wheel.shape(),
            radius_m: r,
            width_m: w.wheel.width_m(),
            edge_radius_m: w.wheel.edge_radius_m(),
            lug_count: w.lug_count,
            lug_height_m: w.lug_height_m,
            lug_thickness_m: w.lug_thickness_m,
            soil_state,
            load_n,
            slip_set: None,
            speed_set_m_s: None,
            slip: row.slip,
            speed_m_s: row.speed_mm_s.map(|v| v * 1e-3),
            sinkage_m: row.sinkage_m,
            torque_nm: row.torque_nm,
            drawbar_n: row.drawbar_n,
            rolling_resistance_n: rr,
            efficiency: eff,
            slip_std: None,
            speed_std_m_s: None,
            sinkage_std_m: None,
            torque_std_nm: None,
            drawbar_std_n: None,
            static_sinkage_m: None,
            lug_amplitude_sinkage_m: None,
            lug_amplitude_torque_nm: None,
            lug_amplitude_drawbar_n: None,
            samples: 0,
            dropped_rows: 0,
            spikes_removed: 0,
            steady_start_s: None,
            steady_end_s: None,
            format: SourceFormat::SummaryV1,
            file: file.to_string(),
            date: None,
            gravity_m_s2: *manifest.gravity_m_s2.get_ref(),
        });
    }
    Ok(out)
}

fn xy(parsed: ParsedTable) -> (Vec<f64>, Vec<f64>) {
    let mut it = parsed.slots.into_iter();
    (it.next().unwrap_or_default(), it.next().unwrap_or_default())
}

/// Read, validate and normalize the batch in `dir`.
///
/// Every listed file is read and hashed once; logs are parsed in parallel. The first
/// refusal (in manifest order) is returned. Refusals in batch.toml name its line and column.
///
/// The phases, one function each: the folder and batch.toml ([`read_batch_toml`]); the batch's
/// own values ([`check_batch_values`]); wheels and soil parameters; the entries' formats and
/// files before any file is read ([`check_entries`]); plate and shear tests; the logged trials
/// in parallel ([`read_logged_trials`]); the summary tables.
pub fn read_batch(dir: &Path) -> Result<IngestedBatch, IngestError> {
    let (text, mraw) = read_batch_toml(dir)?;
    let line_starts = Source::line_starts(&text);
    let src = Source {
        text: &text,
        line_starts: &line_starts,
    };
    let manifest = parse_manifest(MANIFEST, &text)?;
    check_batch_values(src, &manifest)?;
    let wheels = validate_wheels(src, &manifest)?;
    let soil_parameters = validate_soil_parameters(src, &manifest)?;
    let soil_densities = validate_soil_states(src, &manifest)?;
    let trial_formats = check_entries(src, &manifest)?;
    let mut files = vec![mraw];
    let plate_tests = read_plate_tests(dir, src, &manifest, &mut files)?;
    let shear_tests = read_shear_tests(dir, src, &manifest, &mut files)?;
    let mut ids: HashMap<String, String> = HashMap::new();
    let (mut trials, samples) = read_logged_trials(
        dir,
        src,
        &manifest,
        &trial_formats,
        &wheels,
        &mut ids,
        &mut files,
    )?;
    trials.extend(read_summaries(
        dir, src, &manifest, &wheels, &mut ids, &mut files,
    )?);
    // Files in manifest order: batch.toml, plate, shear, trials, summaries (as read).
    Ok(IngestedBatch {
        name: manifest.batch.get_ref().clone(),
        source_dir: dir.to_path_buf(),
        soil: manifest.soil.get_ref().clone(),
        gravity_m_s2: *manifest.gravity_m_s2.get_ref(),
        files,
        trials,
        samples,
        plate_tests,
        shear_tests,
        soil_parameters,
        soil_densities,
    })
}

/// The batch folder (it must be one) and its batch.toml as UTF-8 text, hashed.
fn read_batch_toml(dir: &Path) -> Result<(String, RawFile), IngestError> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => {
            return Err(IngestError::NoBatchFolder {
                path: dir.to_path_buf(),
                reason: "it is a file, not a folder",
            });
        }
        Err(_) => {
            return Err(IngestError::NoBatchFolder {
                path: dir.to_path_buf(),
                reason: "it does not exist",
            });
        }
    }
    if !dir.join(MANIFEST).exists() {
        return Err(IngestError::NoBatchFolder {
            path: dir.to_path_buf(),
            reason: "it has no batch.toml (a batch folder holds a batch.toml that lists its logs and tests)",
        });
    }
    let (mbytes, mraw) = read_raw(dir, MANIFEST, format!("the batch folder {}", dir.display()))?;
    let text = String::from_utf8(mbytes).map_err(|e| {
        let bytes = e.as_bytes();
        let valid = e.utf8_error().valid_up_to();
        FormatError::NotUtf8 {
            file: MANIFEST.to_string(),
            line: line_col(&String::from_utf8_lossy(&bytes[..valid]), valid).0,
        }
    })?;
    Ok((text, mraw))
}

/// The batch name (the catalog's rule, checked here so a refused name never reaches it) and
/// gravity.
fn check_batch_values(src: Source<'_>, manifest: &Manifest) -> Result<(), IngestError> {
    let name = manifest.batch.get_ref();
    let name_at = src.pos(manifest.batch.span());
    if name.trim().is_empty() {
        return Err(manifest_err(
            name_at,
            "batch",
            "expected a non-empty batch name",
        ));
    }
    partition_dir_name(name).map_err(|reason| IngestError::BatchName {
        file: MANIFEST.to_string(),
        line: name_at.0,
        column: name_at.1,
        name: name.clone(),
        reason,
    })?;
    check_range(
        At::manifest(src, manifest.gravity_m_s2.span(), "gravity_m_s2"),
        "gravity_m_s2",
        *manifest.gravity_m_s2.get_ref(),
        |v| v > 0.0 && v < 100.0,
        "0 < gravity_m_s2 < 100",
    )
}

/// Every `[[wheel]]`, validated, by id (each id once).
fn validate_wheels(
    src: Source<'_>,
    manifest: &Manifest,
) -> Result<HashMap<String, WheelInfo>, IngestError> {
    let mut wheels = HashMap::new();
    for (i, w) in manifest.wheel.iter().enumerate() {
        let info = validate_wheel(src, i, w)?;
        if wheels.insert(info.id.clone(), info).is_some() {
            return Err(manifest_err(
                src.pos(w.span()),
                format!("[[wheel]] #{} (id = {:?})", i + 1, w.get_ref().id),
                "duplicate wheel id: expected each id once",
            ));
        }
    }
    Ok(wheels)
}

/// `[soil_parameters.<state>]`, validated by the model.
fn validate_soil_parameters(
    src: Source<'_>,
    manifest: &Manifest,
) -> Result<Vec<(SoilState, SoilParams)>, IngestError> {
    let mut soil_parameters = Vec::new();
    for (state, p) in &manifest.soil_parameters {
        let entry = format!("[soil_parameters.{state}]");
        let at = src.pos(p.span());
        let s = state
            .parse::<SoilState>()
            .map_err(|e| model_err(at, &entry, e))?;
        Soil::new(*p.get_ref()).map_err(|e| model_err(at, &entry, e))?;
        soil_parameters.push((s, *p.get_ref()));
    }
    Ok(soil_parameters)
}

/// `[soil_state.<state>]`: a known state, and its density (when given) within the model's
/// bounds ([`Soil::DENSITY`]): the (state, ρ kg/m³) pairs.
fn validate_soil_states(
    src: Source<'_>,
    manifest: &Manifest,
) -> Result<Vec<(SoilState, f64)>, IngestError> {
    let mut out = Vec::new();
    for (state, entry) in &manifest.soil_state {
        let name = format!("[soil_state.{state}]");
        let s = state
            .parse::<SoilState>()
            .map_err(|e| model_err(src.pos(entry.span()), &name, e))?;
        if let Some(rho) = &entry.get_ref().density_kg_m3 {
            let v = *rho.get_ref();
            if !Soil::DENSITY.contains(v) {
                return Err(manifest_err(
                    src.pos(rho.span()),
                    format!("{name} density_kg_m3 = {v}"),
                    "expected a bulk density in kg/m^3 above 100 and at most 5000 (1.6 g/cm^3 is 1600 kg/m^3)",
                ));
            }
            out.push((s, v));
        }
    }
    Ok(out)
}

/// The formats of every entry and each file listed once, before any file is read; the log
/// format of each `[[trial]]`.
fn check_entries(src: Source<'_>, manifest: &Manifest) -> Result<Vec<SourceFormat>, IngestError> {
    let mut trial_formats = Vec::with_capacity(manifest.trial.len());
    for (i, t) in manifest.trial.iter().enumerate() {
        let t = t.get_ref();
        let Some(fmt) = SourceFormat::from_name(t.format.get_ref()).filter(|f| f.is_run_log())
        else {
            return Err(manifest_err(
                src.pos(t.format.span()),
                format!("[[trial]] #{} (file = {:?})", i + 1, t.file.get_ref()),
                format!(
                    "unknown format {:?}: expected one of {}",
                    t.format.get_ref(),
                    (SourceFormat::run_logs().map(SourceFormat::as_str))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        };
        trial_formats.push(fmt);
    }
    for (i, s) in manifest.summary.iter().enumerate() {
        let s = s.get_ref();
        if s.format.get_ref() != SourceFormat::SummaryV1.as_str() {
            return Err(manifest_err(
                src.pos(s.format.span()),
                format!("[[summary]] #{} (file = {:?})", i + 1, s.file.get_ref()),
                format!(
                    "unknown format {:?}: expected {}",
                    s.format.get_ref(),
                    SourceFormat::SummaryV1
                ),
            ));
        }
    }
    let mut seen_files: HashMap<&str, &str> = HashMap::new();
    let listed = (manifest.plate_test.iter())
        .map(|p| (&p.get_ref().file, "[[plate_test]]"))
        .chain((manifest.shear_test.iter()).map(|p| (&p.get_ref().file, "[[shear_test]]")))
        .chain((manifest.trial.iter()).map(|p| (&p.get_ref().file, "[[trial]]")))
        .chain((manifest.summary.iter()).map(|p| (&p.get_ref().file, "[[summary]]")));
    for (f, kind) in listed {
        if let Some(first) = seen_files.insert(f.get_ref().as_str(), kind) {
            return Err(manifest_err(
                src.pos(f.span()),
                format!("{kind} (file = {:?})", f.get_ref()),
                format!("the file is already listed by a {first} entry: expected each file once"),
            ));
        }
    }
    Ok(trial_formats)
}

/// Every `[[plate_test]]`, read; its raw file appended to `files`.
fn read_plate_tests(
    dir: &Path,
    src: Source<'_>,
    manifest: &Manifest,
    files: &mut Vec<RawFile>,
) -> Result<Vec<PlateTest>, IngestError> {
    let mut plate_tests = Vec::new();
    let mut levels = Vec::new();
    for (i, p) in manifest.plate_test.iter().enumerate() {
        let p = p.get_ref();
        let file = p.file.get_ref();
        let entry = format!("[[plate_test]] #{} (file = {file:?})", i + 1);
        let state = soil_state(src, &entry, &p.soil_state)?;
        check_range(
            At::manifest(src, p.plate_width_m.span(), &entry),
            "plate_width_m",
            *p.plate_width_m.get_ref(),
            |v| v > 0.0 && v < 2.0,
            "0 < plate_width_m < 2",
        )?;
        let (bytes, raw) = read_listed(dir, src, &p.file)?;
        let parsed = formats::parse_table(file, &bytes, &PLATE_V1)?;
        crate::plausible::check_plate(file, &PLATE_V1, &parsed)?;
        levels.push(crate::plausible::PlateLevel {
            file: file.clone(),
            soil_state: state,
            sinkage_m: parsed.slots.first().cloned().unwrap_or_default(),
            pressure_pa: parsed.slots.get(1).cloned().unwrap_or_default(),
            lines: parsed.row_lines.clone(),
            column: parsed.columns.get(1).copied().unwrap_or(0),
        });
        let (sinkage_m, pressure_pa) = xy(parsed);
        files.push(raw);
        plate_tests.push(PlateTest {
            file: file.clone(),
            soil_state: state,
            plate_width_m: *p.plate_width_m.get_ref(),
            sinkage_m,
            pressure_pa,
        });
    }
    crate::plausible::check_plate_siblings(&levels)?;
    Ok(plate_tests)
}

/// Every `[[shear_test]]`, read; its raw file appended to `files`.
fn read_shear_tests(
    dir: &Path,
    src: Source<'_>,
    manifest: &Manifest,
    files: &mut Vec<RawFile>,
) -> Result<Vec<ShearTest>, IngestError> {
    let mut shear_tests = Vec::new();
    for (i, s) in manifest.shear_test.iter().enumerate() {
        let s = s.get_ref();
        let file = s.file.get_ref();
        let entry = format!("[[shear_test]] #{} (file = {file:?})", i + 1);
        let state = soil_state(src, &entry, &s.soil_state)?;
        check_range(
            At::manifest(src, s.normal_stress_pa.span(), &entry),
            "normal_stress_Pa",
            *s.normal_stress_pa.get_ref(),
            |v| v > 0.0,
            "normal_stress_Pa > 0",
        )?;
        let (bytes, raw) = read_listed(dir, src, &s.file)?;
        let parsed = formats::parse_table(file, &bytes, &SHEAR_V1)?;
        crate::plausible::check_shear(file, &SHEAR_V1, &parsed, *s.normal_stress_pa.get_ref())?;
        let (shear_disp_m, shear_stress_pa) = xy(parsed);
        files.push(raw);
        shear_tests.push(ShearTest {
            file: file.clone(),
            soil_state: state,
            normal_stress_pa: *s.normal_stress_pa.get_ref(),
            shear_disp_m,
            shear_stress_pa,
        });
    }
    Ok(shear_tests)
}

/// Every `[[trial]]`, read in parallel; the first error in manifest order wins. Trial ids go
/// into `ids` (each once), raw files into `files`.
fn read_logged_trials(
    dir: &Path,
    src: Source<'_>,
    manifest: &Manifest,
    trial_formats: &[SourceFormat],
    wheels: &HashMap<String, WheelInfo>,
    ids: &mut HashMap<String, String>,
    files: &mut Vec<RawFile>,
) -> Result<(Vec<TrialSummary>, Vec<RunSamples>), IngestError> {
    let results: Vec<Result<LoggedRun, IngestError>> = manifest
        .trial
        .par_iter()
        .zip(trial_formats.par_iter())
        .enumerate()
        .map(|(i, (t, fmt))| read_trial(dir, src, i, t, *fmt, manifest, wheels))
        .collect();
    let mut trials = Vec::new();
    let mut samples = Vec::new();
    for r in results {
        let run = r?;
        if let Some(first) = ids.get(&run.summary.trial_id) {
            let at = run.trial_id_at;
            return Err(IngestError::DuplicateTrialId {
                file: at.file,
                line: at.line,
                column: at.column,
                entry: at.entry,
                id: run.summary.trial_id,
                first: first.clone(),
            });
        }
        ids.insert(run.summary.trial_id.clone(), run.raw.path.clone());
        files.push(run.raw);
        trials.push(run.summary);
        samples.push(run.samples);
    }
    Ok((trials, samples))
}

/// Every `[[summary]]` table's runs.
fn read_summaries(
    dir: &Path,
    src: Source<'_>,
    manifest: &Manifest,
    wheels: &HashMap<String, WheelInfo>,
    ids: &mut HashMap<String, String>,
    files: &mut Vec<RawFile>,
) -> Result<Vec<TrialSummary>, IngestError> {
    let mut trials = Vec::new();
    for s in &manifest.summary {
        let s = s.get_ref();
        let (bytes, raw) = read_listed(dir, src, &s.file)?;
        let rows = formats::parse_summary(s.file.get_ref(), &bytes)?;
        trials.extend(summary_trials(
            s.file.get_ref(),
            rows,
            manifest,
            wheels,
            ids,
        )?);
        files.push(raw);
    }
    Ok(trials)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The line index against `line_col` (the independent value: a scan from the start) at
    /// every character of a text with a byte-order mark, CRLF and LF lines, blank lines and
    /// characters of several bytes.
    #[test]
    fn positions_from_the_line_index_are_line_col() {
        let text = "\u{feff}[batch]\r\nname = \"é-1\"\n\n[[trial]]\nfile = \"ü.txt\" # ∆\nx = 1";
        let starts = Source::line_starts(text);
        let src = Source {
            text,
            line_starts: &starts,
        };
        // (A span starts on a character, so only those positions are asked for.)
        for at in (0..=text.len() + 2).filter(|&at| at > text.len() || text.is_char_boundary(at)) {
            assert_eq!(src.pos(at..at + 1), line_col(text, at), "byte {at}");
        }
    }
}
