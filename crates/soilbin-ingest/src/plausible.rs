//! Physical plausibility of a run's channels, the same rules for every format.
//!
//! A log can be well formed and still wrong by a unit: sinkage written in mm under `sinkage_m`,
//! a DAQ export scaled ×1000, time in ms under `time_s`. These checks run on the parsed channels
//! (SI, before any filtering) and on summary rows, and refuse a value no rig can produce,
//! naming the cell and, where a factor of 10ⁿ explains it, the unit it was probably logged in.
//!
//! The rules (W the load, r the wheel radius, v the commanded carriage speed), each refused when
//! more than [`TOLERATED_FRACTION`] of a channel's samples break it, so that spikes do not:
//! - sinkage z: −[`HEAVE_FRACTION`]·r < z < 2r (a little heave ahead of the wheel, never more
//!   than the wheel's diameter);
//! - torque T: |T| ≤ [`FORCE_MULTIPLE`]·W·r;
//! - drawbar pull DP: |DP| ≤ [`FORCE_MULTIPLE`]·W;
//! - carriage travel over the whole log divided by its duration: between 1/[`SPEED_FACTOR`] and
//!   [`SPEED_FACTOR`] times v (the stationary pre-roll lowers the average a little; a unit
//!   mistake in time or travel changes it a thousandfold).

use crate::IngestError;
use crate::formats::{LogFormat, ParsedTable, slot};

/// Largest heave (negative sinkage), as a fraction of the wheel radius.
pub const HEAVE_FRACTION: f64 = 0.2;
/// Torque at most this many times load × radius, drawbar pull this many times the load: the
/// soil's shear strength cannot give a wheel more than about its load in thrust.
pub const FORCE_MULTIPLE: f64 = 3.0;
/// The log's average carriage speed within this factor of the commanded speed.
pub const SPEED_FACTOR: f64 = 10.0;

/// What a run's channels are checked against.
#[derive(Debug, Clone, Copy)]
pub struct RunLimits {
    pub radius_m: f64,
    pub load_n: f64,
    /// Commanded carriage speed, m/s.
    pub speed_set_m_s: f64,
}

impl RunLimits {
    fn sinkage_ok(&self, z: f64) -> bool {
        z > -HEAVE_FRACTION * self.radius_m && z < 2.0 * self.radius_m
    }
    fn torque_ok(&self, t: f64) -> bool {
        t.abs() <= FORCE_MULTIPLE * self.load_n * self.radius_m
    }
    fn drawbar_ok(&self, d: f64) -> bool {
        d.abs() <= FORCE_MULTIPLE * self.load_n
    }
}

/// Shortest text of a number to 3 significant digits.
fn num(v: f64) -> String {
    let r: f64 = format!("{v:.2e}").parse().unwrap_or(v);
    format!("{r}")
}

/// Units a number in `unit` may have been logged in by mistake, with the factor from the unit
/// it was logged in to `unit` (the value as stored is `factor` times too large).
const MISTAKES: &[(&str, f64, &str)] = &[
    ("m", 1e3, "mm"),
    ("m", 1e2, "cm"),
    ("m", 1e6, "µm"),
    ("mm", 1e3, "µm"),
    ("mm", 1e-3, "m"),
    ("N·m", 1e3, "N·mm"),
    ("Nm", 1e3, "N·mm"),
    ("N", 1e3, "mN"),
    ("N", 1e-3, "kN"),
    ("s", 1e3, "ms"),
    ("s", 1e6, "µs"),
    ("ms", 1e3, "µs"),
    ("ms", 1e-3, "s"),
];

/// Whether `ok` holds at `v / f` but not at half (or twice) `v`: a unit mistake moves a
/// value by 10ⁿ, so a value just outside its limit gets no hint.
fn explained(v: f64, f: f64, ok: &dyn Fn(f64) -> bool) -> bool {
    let step = if f > 1.0 { 2.0 } else { 0.5 };
    ok(v / f) && !ok(v / step)
}

/// "; was it logged in mm?" when dividing `v` by a mistake's factor makes it plausible.
fn unit_hint(unit: &str, v: f64, ok: impl Fn(f64) -> bool) -> String {
    MISTAKES
        .iter()
        .find(|(u, f, _)| *u == unit && explained(v, *f, &ok))
        .map(|(_, _, wrong)| format!("; was it logged in {wrong}?"))
        .unwrap_or_default()
}

/// The unit of `slot` as the format writes it, for messages.
fn unit_of(fmt: &LogFormat, slot: usize) -> &'static str {
    fmt.columns
        .iter()
        .find(|c| c.slot == slot)
        .map_or("", |c| c.unit)
}

/// The refusal of one cell of a parsed log.
fn cell_err(
    file: &str,
    fmt: &LogFormat,
    parsed: &ParsedTable,
    slot: usize,
    row: usize,
    message: String,
) -> IngestError {
    let spec = fmt.columns.iter().find(|c| c.slot == slot);
    IngestError::Implausible {
        file: file.to_string(),
        line: parsed.row_lines.get(row).copied().unwrap_or(0),
        column: parsed.columns.get(slot).copied().unwrap_or(0),
        column_name: spec.map_or_else(String::new, |c| c.name.to_string()),
        message,
    }
}

/// Fraction of a channel's samples that may fail a rule (spikes, a transient) before the run
/// is refused: a unit mistake moves every sample.
pub const TOLERATED_FRACTION: f64 = 0.1;

/// The first sample of `slot` that fails `ok`, when more than [`TOLERATED_FRACTION`] of the
/// samples fail (NaN cells are empty, not checked).
fn first_bad(parsed: &ParsedTable, slot: usize, ok: impl Fn(f64) -> bool) -> Option<(usize, f64)> {
    let v = parsed.slots.get(slot)?;
    let mut first = None;
    let (mut bad, mut n) = (0usize, 0usize);
    for (i, x) in v.iter().enumerate() {
        if x.is_nan() {
            continue;
        }
        n += 1;
        if !ok(*x) {
            bad += 1;
            first.get_or_insert((i, *x));
        }
    }
    (bad as f64 > TOLERATED_FRACTION * n as f64)
        .then_some(first)
        .flatten()
}

/// Checks the channels of a parsed log against the rules of the module documentation.
pub fn check_log(
    file: &str,
    fmt: &LogFormat,
    parsed: &ParsedTable,
    limits: &RunLimits,
) -> Result<(), IngestError> {
    let l = limits;
    // The value in the file's unit, for the hint: SI value / the column's scale.
    let file_value = |slot: usize, v: f64| -> f64 {
        fmt.columns
            .iter()
            .find(|c| c.slot == slot)
            .map_or(v, |c| c.scale.write(v))
    };
    let scale_of = |slot: usize| {
        fmt.columns
            .iter()
            .find(|c| c.slot == slot)
            .map_or(1.0, |c| c.scale.factor())
    };
    let check = |slot: usize,
                 ok: &dyn Fn(f64) -> bool,
                 what: &dyn Fn(f64) -> String|
     -> Result<(), IngestError> {
        if let Some((row, v)) = first_bad(parsed, slot, ok) {
            let scale = scale_of(slot);
            let hint = unit_hint(unit_of(fmt, slot), file_value(slot, v), |x| ok(x * scale));
            return Err(cell_err(
                file,
                fmt,
                parsed,
                slot,
                row,
                format!("{}{hint}", what(v)),
            ));
        }
        Ok(())
    };
    let d = 2.0 * l.radius_m;
    check(slot::SINKAGE, &|z| l.sinkage_ok(z), &|z| {
        if z >= d {
            format!(
                "sinkage {} m exceeds the wheel diameter {} m",
                num(z),
                num(d)
            )
        } else {
            format!(
                "sinkage {} m is more heave than {} m ({} of the wheel radius)",
                num(z),
                num(-HEAVE_FRACTION * l.radius_m),
                HEAVE_FRACTION
            )
        }
    })?;
    check(slot::TORQUE, &|t| l.torque_ok(t), &|t| {
        format!(
            "torque {} N·m exceeds {FORCE_MULTIPLE} × load × radius = {} N·m",
            num(t),
            num(FORCE_MULTIPLE * l.load_n * l.radius_m)
        )
    })?;
    check(slot::DRAWBAR, &|p| l.drawbar_ok(p), &|p| {
        format!(
            "drawbar pull {} N exceeds {FORCE_MULTIPLE} × load = {} N",
            num(p),
            num(FORCE_MULTIPLE * l.load_n)
        )
    })?;
    check_speed(file, fmt, parsed, l)
}

/// Carriage travel over the log's duration against the commanded speed.
fn check_speed(
    file: &str,
    fmt: &LogFormat,
    parsed: &ParsedTable,
    l: &RunLimits,
) -> Result<(), IngestError> {
    let (Some(t), Some(x)) = (
        parsed.slots.get(slot::TIME),
        parsed.slots.get(slot::CARRIAGE_X),
    ) else {
        return Ok(());
    };
    let (Some(&t0), Some(&t1), Some(&x0), Some(&x1)) = (t.first(), t.last(), x.first(), x.last())
    else {
        return Ok(());
    };
    let (duration, travel) = (t1 - t0, x1 - x0);
    // No travel (a wheel turning in place, a carriage that never moves) is the steady-state
    // extraction's to report; a non-positive duration the parser's.
    if duration <= 0.0 || travel.abs() < 1e-9 || l.speed_set_m_s <= 0.0 {
        return Ok(());
    }
    let q = travel.abs() / duration / l.speed_set_m_s;
    if (1.0 / SPEED_FACTOR..=SPEED_FACTOR).contains(&q) {
        return Ok(());
    }
    let band = |q: f64| (1.0 / SPEED_FACTOR..=SPEED_FACTOR).contains(&q);
    let (time_unit, x_unit) = (unit_of(fmt, slot::TIME), unit_of(fmt, slot::CARRIAGE_X));
    let time_name = fmt
        .columns
        .iter()
        .find(|c| c.slot == slot::TIME)
        .map_or("time", |c| c.name);
    let x_name = fmt
        .columns
        .iter()
        .find(|c| c.slot == slot::CARRIAGE_X)
        .map_or("carriage travel", |c| c.name);
    // A time in a unit 10ⁿ too small makes the speed 10ⁿ too small; travel the other way round.
    // The refusal points at the last row's cell of the channel the hint blames (time if none).
    let (slot, hint) = MISTAKES
        .iter()
        .find(|(u, f, _)| *u == time_unit && explained(q, 1.0 / f, &band))
        .map(|(_, _, wrong)| (slot::TIME, format!("; was {time_name} logged in {wrong}?")))
        .or_else(|| {
            MISTAKES
                .iter()
                .find(|(u, f, _)| *u == x_unit && explained(q, *f, &band))
                .map(|(_, _, wrong)| {
                    (
                        slot::CARRIAGE_X,
                        format!("; was {x_name} logged in {wrong}?"),
                    )
                })
        })
        .unwrap_or((slot::TIME, String::new()));
    let row = t.len() - 1;
    Err(cell_err(
        file,
        fmt,
        parsed,
        slot,
        row,
        format!(
            "carriage travel {} {} in {} {} is {} m/s, {} times the commanded {} m/s (expected within a factor of {SPEED_FACTOR}){hint}",
            num(fmt_value(fmt, slot::CARRIAGE_X, travel)),
            x_unit,
            num(fmt_value(fmt, slot::TIME, duration)),
            time_unit,
            num(travel / duration),
            num(q),
            num(l.speed_set_m_s),
        ),
    ))
}

/// An SI value in the file's unit of `slot`.
fn fmt_value(fmt: &LogFormat, slot: usize, v: f64) -> f64 {
    fmt.columns
        .iter()
        .find(|c| c.slot == slot)
        .map_or(v, |c| c.scale.write(v))
}

/// A summary row's torque and drawbar pull against the same limits (its sinkage is checked
/// where the row is read). `Err` carries (column name, expected, found with a unit hint).
pub fn check_summary_forces(
    radius_m: f64,
    load_n: f64,
    torque_nm: Option<f64>,
    drawbar_n: Option<f64>,
) -> Result<(), (&'static str, String, String)> {
    let l = RunLimits {
        radius_m,
        load_n,
        speed_set_m_s: 0.0,
    };
    if let Some(t) = torque_nm.filter(|t| !l.torque_ok(*t)) {
        let hint = unit_hint("N·m", t, |v| l.torque_ok(v));
        return Err((
            "torque_Nm",
            format!(
                "|torque_Nm| <= {FORCE_MULTIPLE} × load_N × radius = {} N·m",
                num(FORCE_MULTIPLE * load_n * radius_m)
            ),
            format!("{}{hint}", num(t)),
        ));
    }
    if let Some(d) = drawbar_n.filter(|d| !l.drawbar_ok(*d)) {
        let hint = unit_hint("N", d, |v| l.drawbar_ok(v));
        return Err((
            "drawbar_N",
            format!(
                "|drawbar_N| <= {FORCE_MULTIPLE} × load_N = {} N",
                num(FORCE_MULTIPLE * load_n)
            ),
            format!("{}{hint}", num(d)),
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Soil tests: plate (pressure–sinkage) and shear (stress–displacement) files.
//
// A plate or shear file in the wrong unit parses cleanly and fits to nonsense far away (c =
// 0.12 Pa and φ = 0.04° from a shear stress in kPa; a fit that cannot carry the first run from a
// pressure in kPa). The rules, each refused at the cell that breaks it, with the unit a factor of
// 10ⁿ explains:
// - plate sinkage: every sample within −[`PLATE_HEAVE_M`] and [`PLATE_MAX_SINKAGE_M`] (a plate
//   sinks a few centimetres in a soil bin; in mm the values are a thousand times that);
// - plate pressure: the largest between [`PLATE_MIN_PEAK_PA`] and [`PLATE_MAX_PEAK_PA`] (a plate
//   pressed a few centimetres into lunar simulant carries kPa to MPa; in kPa the values are a
//   thousand times too small);
// - one plate test whose pressure at a common sinkage (at least [`SIBLING_MIN_SINKAGE_M`], past
//   the seating) is 10³ or 10⁶ times off (within a factor of 3) the median of its state's other
//   tests, which agree with each other within [`SIBLING_FACTOR`];
// - shear displacement: every sample within −[`PLATE_HEAVE_M`] and [`SHEAR_MAX_DISP_M`];
// - shear stress: the peak over the normal stress between [`SHEAR_MIN_RATIO`] and
//   [`SHEAR_MAX_RATIO`] (tan φ + c/σ: tan φ of a granular soil is about 0.3–1, cohesion adds
//   c/σ at low normal stress; a stress in kPa gives a ratio a thousand times too small).
// ---------------------------------------------------------------------------------------------

/// Deepest plate sinkage, m.
pub const PLATE_MAX_SINKAGE_M: f64 = 0.3;
/// Most negative sinkage or displacement tolerated (an offset of the zero), m.
pub const PLATE_HEAVE_M: f64 = 0.005;
/// Smallest plausible peak plate pressure, Pa.
pub const PLATE_MIN_PEAK_PA: f64 = 100.0;
/// Largest plausible peak plate pressure, Pa.
pub const PLATE_MAX_PEAK_PA: f64 = 2.0e7;
/// The other plate tests of a state agree within this factor for one to be judged against them.
pub const SIBLING_FACTOR: f64 = 30.0;
/// The sibling comparison is made at this sinkage or deeper (shallower is the plate's seating,
/// where pressures near 0 give any ratio).
pub const SIBLING_MIN_SINKAGE_M: f64 = 0.005;
/// Largest shear displacement, m.
pub const SHEAR_MAX_DISP_M: f64 = 0.5;
/// Peak shear stress over normal stress: at least this (tan φ of 0.6° — a stress in kPa reads
/// about a thousandth of tan φ) ...
pub const SHEAR_MIN_RATIO: f64 = 0.01;
/// ... and at most this: tan φ + c/σ, so a compacted or cohesive simulant at a low normal
/// stress (c = 20 kPa at σ = 1 kPa) is still accepted, while a normal stress given in kPa (a
/// ratio near a thousand) is not.
pub const SHEAR_MAX_RATIO: f64 = 30.0;

/// Units a stress in Pa may have been logged in by mistake, with the factor from that unit to
/// Pa (a stress logged in kPa reads 1000 times too small).
const STRESS_MISTAKES: &[(f64, &str)] = &[(1e3, "kPa"), (1e6, "MPa")];

/// "; was it logged in kPa?" when multiplying `v` by a stress unit's factor makes `ok` hold.
fn stress_hint(column: &str, v: f64, ok: impl Fn(f64) -> bool) -> String {
    STRESS_MISTAKES
        .iter()
        .find(|(f, _)| ok(v * f) && !ok(v * 2.0))
        .map(|(_, u)| format!("; was {column} logged in {u}?"))
        .unwrap_or_default()
}

/// The index and value of the largest sample of a slot (NaN left out).
fn peak(parsed: &ParsedTable, slot: usize) -> Option<(usize, f64)> {
    parsed
        .slots
        .get(slot)?
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// A length channel of a soil test (plate sinkage, shear displacement) within
/// (−[`PLATE_HEAVE_M`], `max_m`).
fn check_length(
    file: &str,
    fmt: &LogFormat,
    parsed: &ParsedTable,
    slot: usize,
    what: &str,
    max_m: f64,
) -> Result<(), IngestError> {
    let ok = |z: f64| z > -PLATE_HEAVE_M && z < max_m;
    let Some(v) = parsed.slots.get(slot) else {
        return Ok(());
    };
    // The worst sample: a unit mistake is plainest at the deepest one.
    let worst = v
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, z)| !ok(*z))
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
    if let Some((row, z)) = worst {
        let hint = unit_hint("m", z, ok);
        return Err(cell_err(
            file,
            fmt,
            parsed,
            slot,
            row,
            format!(
                "{what} {} m is outside the plausible {} to {} m{hint}",
                num(z),
                num(-PLATE_HEAVE_M),
                num(max_m)
            ),
        ));
    }
    Ok(())
}

/// A plate test's sinkage and pressure (see the section's rules).
pub fn check_plate(file: &str, fmt: &LogFormat, parsed: &ParsedTable) -> Result<(), IngestError> {
    check_length(file, fmt, parsed, 0, "plate sinkage", PLATE_MAX_SINKAGE_M)?;
    let Some((row, p)) = peak(parsed, 1) else {
        return Ok(());
    };
    let ok = |p: f64| (PLATE_MIN_PEAK_PA..=PLATE_MAX_PEAK_PA).contains(&p);
    if !ok(p) {
        let hint = stress_hint("pressure_Pa", p, ok);
        return Err(cell_err(
            file,
            fmt,
            parsed,
            1,
            row,
            format!(
                "the largest plate pressure is {} Pa: expected {} to {} Pa for a plate pressed into a soil bin{hint}",
                num(p),
                num(PLATE_MIN_PEAK_PA),
                num(PLATE_MAX_PEAK_PA)
            ),
        ));
    }
    Ok(())
}

/// A shear test's displacement and stress at `normal_stress_pa` (see the section's rules).
pub fn check_shear(
    file: &str,
    fmt: &LogFormat,
    parsed: &ParsedTable,
    normal_stress_pa: f64,
) -> Result<(), IngestError> {
    check_length(file, fmt, parsed, 0, "shear displacement", SHEAR_MAX_DISP_M)?;
    let Some((row, tau)) = peak(parsed, 1) else {
        return Ok(());
    };
    let ok = |t: f64| (SHEAR_MIN_RATIO..=SHEAR_MAX_RATIO).contains(&(t / normal_stress_pa));
    if !ok(tau) {
        let mut hint = stress_hint("shear_stress_Pa", tau, ok);
        if hint.is_empty() && ok(tau / 1e3) {
            hint = "; was normal_stress_Pa given in kPa in batch.toml?".into();
        }
        return Err(cell_err(
            file,
            fmt,
            parsed,
            1,
            row,
            format!(
                "peak shear stress {} Pa at normal stress {} Pa is {} times it: expected {SHEAR_MIN_RATIO} to {SHEAR_MAX_RATIO} (tan φ + c/σ of a soil){hint}",
                num(tau),
                num(normal_stress_pa),
                num(tau / normal_stress_pa)
            ),
        ));
    }
    Ok(())
}

/// One plate test as its siblings see it: its pressure at a common sinkage.
#[derive(Debug, Clone)]
pub struct PlateLevel {
    pub file: String,
    pub soil_state: soilbin_model::SoilState,
    pub sinkage_m: Vec<f64>,
    pub pressure_pa: Vec<f64>,
    /// 1-based line of each sample, and the pressure column.
    pub lines: Vec<usize>,
    pub column: usize,
}

/// The pressure at `z` by linear interpolation over sorted sinkage (None outside the range).
fn pressure_at(t: &PlateLevel, z: f64) -> Option<(f64, usize)> {
    let mut idx: Vec<usize> = (0..t.sinkage_m.len())
        .filter(|&i| t.sinkage_m[i].is_finite() && t.pressure_pa[i].is_finite())
        .collect();
    idx.sort_by(|&a, &b| t.sinkage_m[a].total_cmp(&t.sinkage_m[b]));
    for w in idx.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (za, zb) = (t.sinkage_m[a], t.sinkage_m[b]);
        if za <= z && z <= zb && zb > za {
            let f = (z - za) / (zb - za);
            return Some((
                t.pressure_pa[a] + f * (t.pressure_pa[b] - t.pressure_pa[a]),
                b,
            ));
        }
    }
    None
}

/// Plate tests of one soil state against each other: at the deepest sinkage every test reaches
/// (half of it), a test whose pressure is more than [`SIBLING_FACTOR`] times off the median of
/// the others is refused, with the unit a factor of 10ⁿ explains (at least three tests in the
/// state; wider plates carry a little less pressure, never a factor of 30).
pub fn check_plate_siblings(tests: &[PlateLevel]) -> Result<(), IngestError> {
    for state in soilbin_model::SoilState::ALL {
        let mine: Vec<&PlateLevel> = tests.iter().filter(|t| t.soil_state == state).collect();
        if mine.len() < 3 {
            continue;
        }
        let reach = mine
            .iter()
            .map(|t| {
                t.sinkage_m
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .fold(f64::INFINITY, f64::min);
        if !(reach.is_finite() && reach >= SIBLING_MIN_SINKAGE_M) {
            continue;
        }
        let z = (reach / 2.0).max(SIBLING_MIN_SINKAGE_M);
        let at: Vec<Option<(f64, usize)>> = mine.iter().map(|t| pressure_at(t, z)).collect();
        for (i, t) in mine.iter().enumerate() {
            let Some((p, k)) = at[i] else { continue };
            let mut others: Vec<f64> = at
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .filter_map(|(_, v)| v.map(|v| v.0))
                .filter(|v| *v > 0.0)
                .collect();
            if others.len() < 2 || p <= 0.0 {
                continue;
            }
            others.sort_by(f64::total_cmp);
            // The others must agree among themselves: two tests in kPa and one in Pa is
            // ambiguous, and the absolute range above catches most such files anyway.
            if others[others.len() - 1] / others[0] > SIBLING_FACTOR {
                continue;
            }
            let median = others[others.len() / 2];
            let ratio = p / median;
            // Only a unit's factor (10³, 10⁶ either way, within a factor of 3) is refused: any
            // other ratio is a soil, not a unit.
            let off = ratio.log10();
            let Some(decades) = [-6i32, -3, 3, 6]
                .into_iter()
                .find(|d| (off - f64::from(*d)).abs() < 3f64.log10())
            else {
                continue;
            };
            let hint = match decades {
                -3 => "; was pressure_Pa logged in kPa?",
                -6 => "; was pressure_Pa logged in MPa?",
                _ => "; are the other tests' pressures in kPa?",
            };
            return Err(IngestError::Implausible {
                file: t.file.clone(),
                line: t.lines.get(k).copied().unwrap_or(0),
                column: t.column,
                column_name: "pressure_Pa".into(),
                message: format!(
                    "pressure {} Pa at sinkage {} m is {} times the median of the other {} plate tests of {state} soil ({} Pa): one test in another unit{hint}",
                    num(p),
                    num(z),
                    num(ratio),
                    others.len(),
                    num(median)
                ),
            });
        }
    }
    Ok(())
}
