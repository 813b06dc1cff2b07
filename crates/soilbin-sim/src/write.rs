//! The laboratory's text formats (FORMATS.md), written byte for byte like the example batches.

use crate::campaign::{Campaign, PlannedRun};
use crate::truth::{PlateTruth, RunTruth, ShearTruth};
use soilbin_formats::{Cell, FieldValue, MetaField, PLATE_V1, SHEAR_V1, SourceFormat};
use std::fmt::Write as _;

/// The header lines (formats that have them) and the column row of a run's log.
pub(crate) fn log_header(out: &mut String, c: &Campaign, run: &PlannedRun, wheel_id: &str) {
    let table = run.format.table();
    table.write_header(out, |field| match field {
        MetaField::TrialId => FieldValue::Text(&run.trial_id),
        MetaField::Date => FieldValue::Text(&c.date),
        MetaField::Wheel => FieldValue::Text(wheel_id),
        MetaField::Simulant => FieldValue::Text(&c.soil),
        MetaField::SoilState => FieldValue::SoilState(run.state),
        MetaField::LoadN => FieldValue::Number(run.load_n),
        MetaField::SlipSet => FieldValue::Number(run.slip_set),
        MetaField::SpeedSetMmS => FieldValue::Number(run.speed_set_mm_s),
        MetaField::SampleRateHz => FieldValue::Number(f64::from(c.design.sample_rate_hz)),
    });
    table.write_column_row(out);
}

/// One row of a run's log, in SI: time, carriage travel, sinkage, wheel angle, torque, drawbar
/// pull; `dropped` is the slot written empty (a channel that dropped out).
pub(crate) fn log_row(
    out: &mut String,
    format: SourceFormat,
    si: [f64; 6],
    dropped: Option<usize>,
) {
    let mut cells = si.map(Cell::Number);
    if let Some(cell) = dropped.and_then(|s| cells.get_mut(s)) {
        *cell = Cell::Empty;
    }
    format.table().write_row(out, &cells);
}

/// A TOML basic string.
fn toml_str(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A TOML float: always with a decimal point or exponent (`30.0`, `0.15`, `820000.0`).
fn toml_f64(x: f64) -> String {
    format!("{x:?}")
}

/// batch.toml, in the layout of the example batches.
pub(crate) fn batch_toml(
    c: &Campaign,
    runs: &[RunTruth],
    plates: &[PlateTruth],
    shears: &[ShearTruth],
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "batch = {}", toml_str(&c.campaign));
    let _ = writeln!(s, "soil = {}", toml_str(&c.soil));
    let _ = writeln!(s, "gravity_m_s2 = {}", toml_f64(c.gravity_m_s2));
    s.push('\n');
    for w in &c.wheels {
        let _ = writeln!(s, "[[wheel]]");
        let _ = writeln!(s, "id = {}", toml_str(&w.id));
        if let Some(name) = &w.name {
            let _ = writeln!(s, "name = {}", toml_str(name));
        }
        let _ = writeln!(s, "shape = {}", toml_str(w.shape.as_str()));
        let _ = writeln!(s, "radius_m = {}", toml_f64(w.radius_m));
        let _ = writeln!(s, "width_m = {}", toml_f64(w.width_m));
        let edge = w.edge_radius_m.unwrap_or(w.radius_m);
        let _ = writeln!(s, "edge_radius_m = {}", toml_f64(edge));
        let _ = writeln!(s, "lug_count = {}", w.lug_count);
        let _ = writeln!(s, "lug_height_m = {}", toml_f64(w.lug_height_m));
        let _ = writeln!(s, "lug_thickness_m = {}", toml_f64(w.lug_thickness_m));
        s.push('\n');
    }
    for p in plates {
        let _ = writeln!(s, "[[plate_test]]");
        let _ = writeln!(s, "file = {}", toml_str(&p.file));
        let _ = writeln!(s, "soil_state = {}", toml_str(&p.soil_state));
        let _ = writeln!(s, "plate_width_m = {}", toml_f64(p.plate_width_m));
        s.push('\n');
    }
    for sh in shears {
        let _ = writeln!(s, "[[shear_test]]");
        let _ = writeln!(s, "file = {}", toml_str(&sh.file));
        let _ = writeln!(s, "soil_state = {}", toml_str(&sh.soil_state));
        // Whole pascals are written as integers, like the examples.
        let sigma = sh.normal_stress_pa;
        if sigma.fract() == 0.0 && sigma.abs() < 1e15 {
            let _ = writeln!(s, "normal_stress_Pa = {}", sigma as i64);
        } else {
            let _ = writeln!(s, "normal_stress_Pa = {}", toml_f64(sigma));
        }
        s.push('\n');
    }
    for r in runs {
        let _ = writeln!(s, "[[trial]]");
        let _ = writeln!(s, "file = {}", toml_str(&r.file));
        let _ = writeln!(s, "format = {}", toml_str(r.format.as_str()));
        // A log without header lines has its metadata here, under batch.toml's names.
        if r.format.table().header_keys.is_empty() {
            let text = |f: MetaField, v: &str| (f.manifest_name(), toml_str(v));
            let number = |f: MetaField, v: f64| (f.manifest_name(), toml_f64(v));
            for (key, value) in [
                text(MetaField::TrialId, &r.trial_id),
                text(MetaField::Wheel, &r.wheel),
                text(MetaField::SoilState, &r.soil_state),
                number(MetaField::LoadN, r.load_n),
                number(MetaField::SlipSet, r.slip_set),
                number(MetaField::SpeedSetMmS, r.speed_set_mm_s),
                // An integer, like the examples.
                (
                    MetaField::SampleRateHz.manifest_name(),
                    r.sample_rate_hz.to_string(),
                ),
            ] {
                let _ = writeln!(s, "{key} = {value}");
            }
        }
        s.push('\n');
    }
    s
}

/// A plate test file (`sinkage_m,pressure_Pa`): points (sinkage, pressure) in SI.
pub(crate) fn plate_csv(points: &[(f64, f64)]) -> String {
    xy_csv(&PLATE_V1, points)
}

/// A shear test file (`shear_disp_m,shear_stress_Pa`): points (displacement, stress) in SI.
pub(crate) fn shear_csv(points: &[(f64, f64)]) -> String {
    xy_csv(&SHEAR_V1, points)
}

fn xy_csv(table: &soilbin_formats::LogFormat, points: &[(f64, f64)]) -> String {
    let mut s = String::new();
    table.write_column_row(&mut s);
    for &(x, y) in points {
        table.write_row(&mut s, &[Cell::Number(x), Cell::Number(y)]);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_values_are_written_like_the_examples() {
        assert_eq!(toml_f64(30.0), "30.0");
        assert_eq!(toml_f64(0.15), "0.15");
        assert_eq!(toml_f64(0.0), "0.0");
        assert_eq!(toml_str("a \"b\" \\ c"), r#""a \"b\" \\ c""#);
        let parsed: toml::Table =
            toml::from_str(&format!("k = {}", toml_str("x\"\\\u{1}"))).unwrap();
        assert_eq!(parsed["k"].as_str(), Some("x\"\\\u{1}"));
    }
}
