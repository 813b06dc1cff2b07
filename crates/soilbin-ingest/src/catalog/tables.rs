//! An [`IngestedBatch`] as the four catalog tables (the `batch` column is the hive partition
//! key, so it is not stored in the files).

use crate::{IngestedBatch, PlateTest, RunSamples, ShearTest, TrialSummary};
use polars_core::prelude::*;

/// Column names of the trials table as stored in a partition file (no `batch`), in order.
pub const TRIAL_FILE_COLUMNS: [&str; 38] = [
    "trial_id",
    "wheel",
    "shape",
    "radius_m",
    "width_m",
    "edge_radius_m",
    "lug_count",
    "lug_height_m",
    "soil_state",
    "load_N",
    "slip_set",
    "speed_set_mm_s",
    "slip",
    "speed_mm_s",
    "sinkage_m",
    "torque_Nm",
    "drawbar_N",
    "rolling_resistance_N",
    "efficiency",
    "samples",
    "dropped_rows",
    "slip_std",
    "speed_std_mm_s",
    "sinkage_std_m",
    "torque_std_Nm",
    "drawbar_std_N",
    "static_sinkage_m",
    "lug_amplitude_sinkage_m",
    "lug_amplitude_torque_Nm",
    "lug_amplitude_drawbar_N",
    "spikes_removed",
    "steady_start_s",
    "steady_end_s",
    "format",
    "file",
    "date",
    "gravity_m_s2",
    "lug_thickness_m",
];

/// Column order of the trials table as `soilbin trials` gives it: `batch` second.
pub fn trial_columns() -> Vec<&'static str> {
    let mut v = TRIAL_FILE_COLUMNS.to_vec();
    v.insert(1, "batch");
    v
}

/// m/s → mm/s for a column that leaves the code in mm/s, rounded to 15 significant digits so
/// that a speed written in mm/s (20 → 0.02 m/s) reads back as written (20, not
/// 20.000000000000004): the rounding is far below any measurement's resolution.
pub(crate) fn to_mm(v_m_s: f64) -> f64 {
    round15(v_m_s * 1e3)
}

/// mm/s → m/s at the table edge (the inverse of [`to_mm`], to 15 significant digits).
pub(crate) fn from_mm(v_mm_s: f64) -> f64 {
    v_mm_s * 1e-3
}

fn round15(v: f64) -> f64 {
    if !v.is_finite() || v == 0.0 {
        return v;
    }
    format!("{v:.14e}").parse().unwrap_or(v)
}

fn f64s<'a, T: 'a>(name: &str, rows: &'a [T], f: impl Fn(&'a T) -> f64) -> Column {
    Column::new(name.into(), rows.iter().map(f).collect::<Vec<f64>>())
}

fn opt_f64s<'a, T: 'a>(name: &str, rows: &'a [T], f: impl Fn(&'a T) -> Option<f64>) -> Column {
    Column::new(
        name.into(),
        rows.iter().map(f).collect::<Vec<Option<f64>>>(),
    )
}

fn i64s<'a, T: 'a>(name: &str, rows: &'a [T], f: impl Fn(&'a T) -> u64) -> Column {
    // Counts are stored as signed 64-bit: Spark and others read UINT64 poorly.
    Column::new(
        name.into(),
        rows.iter()
            .map(|r| i64::try_from(f(r)).unwrap_or(i64::MAX))
            .collect::<Vec<i64>>(),
    )
}

fn strs<'a, T: 'a>(name: &str, rows: &'a [T], f: impl Fn(&'a T) -> &'a str) -> Column {
    Column::new(name.into(), rows.iter().map(f).collect::<Vec<&str>>())
}

/// The trials table of a batch, without the `batch` column.
pub fn trials_frame(trials: &[TrialSummary]) -> PolarsResult<DataFrame> {
    let t = trials;
    let columns = vec![
        strs("trial_id", t, |r| &r.trial_id),
        strs("wheel", t, |r| &r.wheel),
        strs("shape", t, |r| r.shape.as_str()),
        f64s("radius_m", t, |r| r.radius_m),
        f64s("width_m", t, |r| r.width_m),
        f64s("edge_radius_m", t, |r| r.edge_radius_m),
        Column::new(
            "lug_count".into(),
            t.iter()
                .map(|r| i32::try_from(r.lug_count).unwrap_or(i32::MAX))
                .collect::<Vec<i32>>(),
        ),
        f64s("lug_height_m", t, |r| r.lug_height_m),
        strs("soil_state", t, |r| r.soil_state.as_str()),
        f64s("load_N", t, |r| r.load_n),
        opt_f64s("slip_set", t, |r| r.slip_set),
        opt_f64s("speed_set_mm_s", t, |r| r.speed_set_m_s.map(to_mm)),
        opt_f64s("slip", t, |r| r.slip),
        opt_f64s("speed_mm_s", t, |r| r.speed_m_s.map(to_mm)),
        opt_f64s("sinkage_m", t, |r| r.sinkage_m),
        opt_f64s("torque_Nm", t, |r| r.torque_nm),
        opt_f64s("drawbar_N", t, |r| r.drawbar_n),
        opt_f64s("rolling_resistance_N", t, |r| r.rolling_resistance_n),
        opt_f64s("efficiency", t, |r| r.efficiency),
        i64s("samples", t, |r| r.samples),
        i64s("dropped_rows", t, |r| r.dropped_rows),
        opt_f64s("slip_std", t, |r| r.slip_std),
        opt_f64s("speed_std_mm_s", t, |r| r.speed_std_m_s.map(to_mm)),
        opt_f64s("sinkage_std_m", t, |r| r.sinkage_std_m),
        opt_f64s("torque_std_Nm", t, |r| r.torque_std_nm),
        opt_f64s("drawbar_std_N", t, |r| r.drawbar_std_n),
        opt_f64s("static_sinkage_m", t, |r| r.static_sinkage_m),
        opt_f64s("lug_amplitude_sinkage_m", t, |r| r.lug_amplitude_sinkage_m),
        opt_f64s("lug_amplitude_torque_Nm", t, |r| r.lug_amplitude_torque_nm),
        opt_f64s("lug_amplitude_drawbar_N", t, |r| r.lug_amplitude_drawbar_n),
        i64s("spikes_removed", t, |r| r.spikes_removed),
        opt_f64s("steady_start_s", t, |r| r.steady_start_s),
        opt_f64s("steady_end_s", t, |r| r.steady_end_s),
        strs("format", t, |r| r.format.as_str()),
        strs("file", t, |r| &r.file),
        Column::new(
            "date".into(),
            t.iter()
                .map(|r| r.date.as_deref())
                .collect::<Vec<Option<&str>>>(),
        ),
        f64s("gravity_m_s2", t, |r| r.gravity_m_s2),
        f64s("lug_thickness_m", t, |r| r.lug_thickness_m),
    ];
    DataFrame::new(t.len(), columns)
}

/// JSON Schema of `soilbin trials --out FILE.json`: an array of row objects, one property per
/// column of [`trial_columns`], in that order.
///
/// It is generated from [`trials_frame`] itself, not written by hand: each column's JSON type
/// comes from its polars dtype, and a column may be null exactly when a row whose optional
/// fields are all `None` gives a null there. A change to the table therefore changes this schema
/// and the committed copy in schemas/ fails its drift test.
pub fn trials_json_schema() -> schemars::Schema {
    use serde_json::{Map, Value, json};
    let empty = TrialSummary {
        trial_id: String::new(),
        batch: String::new(),
        wheel: String::new(),
        shape: soilbin_model::ShapeKind::Cylinder,
        radius_m: 0.0,
        width_m: 0.0,
        edge_radius_m: 0.0,
        lug_count: 0,
        lug_height_m: 0.0,
        lug_thickness_m: 0.0,
        soil_state: soilbin_model::SoilState::Natural,
        load_n: 0.0,
        slip_set: None,
        speed_set_m_s: None,
        slip: None,
        speed_m_s: None,
        sinkage_m: None,
        torque_nm: None,
        drawbar_n: None,
        rolling_resistance_n: None,
        efficiency: None,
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
        format: crate::SourceFormat::GenericV1,
        file: String::new(),
        date: None,
        gravity_m_s2: 0.0,
    };
    let mut properties = Map::new();
    // `batch` is the hive partition key, a string never null; the reader puts it second.
    properties.insert("batch".into(), json!({"type": "string"}));
    if let Ok(df) = trials_frame(std::slice::from_ref(&empty)) {
        for c in df.columns() {
            let ty = match c.dtype() {
                DataType::String => "string",
                DataType::Float64 | DataType::Float32 => "number",
                _ => "integer",
            };
            let ty = if c.null_count() > 0 {
                json!([ty, "null"])
            } else {
                json!(ty)
            };
            properties.insert(c.name().to_string(), json!({ "type": ty }));
        }
    }
    let required: Vec<Value> = trial_columns().into_iter().map(Value::from).collect();
    let schema = json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "trials",
        "description": "`soilbin trials --out FILE.json`: one object per trial, one property per column of the trials table (SI units; names carry the unit).",
        "type": "array",
        "items": {
            "type": "object",
            "properties": properties,
            "required": required,
            "additionalProperties": false
        }
    });
    schemars::Schema::try_from(schema).unwrap_or_default()
}

/// The samples table: every logged run's normalized rows, one after the other.
pub fn samples_frame(runs: &[RunSamples]) -> PolarsResult<DataFrame> {
    let all: Vec<Segment> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| (i, 0..r.time_s.len()))
        .collect();
    samples_rows(runs, &all)
}

/// Rows `range` of run `.0`'s samples.
pub type Segment = (usize, std::ops::Range<usize>);

/// The samples table in pieces of at most `rows` rows, in order: the segments of runs each
/// piece holds (a part's row groups, each column built by the worker encoding it,
/// [`samples_column`], so the whole table is never copied into fresh memory at once).
pub fn samples_groups(runs: &[RunSamples], rows: usize) -> Vec<Vec<Segment>> {
    let rows = rows.max(1);
    let mut groups = Vec::new();
    let mut group: Vec<Segment> = Vec::new();
    let mut room = rows;
    for (i, r) in runs.iter().enumerate() {
        let mut start = 0;
        let n = r.time_s.len();
        while start < n {
            let take = room.min(n - start);
            group.push((i, start..start + take));
            start += take;
            room -= take;
            if room == 0 {
                groups.push(std::mem::take(&mut group));
                room = rows;
            }
        }
    }
    if !group.is_empty() {
        groups.push(group);
    }
    groups
}

/// Column names of the samples table, in order.
pub const SAMPLES_COLUMNS: [&str; 11] = [
    "trial_id",
    "time_s",
    "carriage_x_m",
    "sinkage_m",
    "wheel_angle_rad",
    "torque_Nm",
    "drawbar_N",
    "carriage_speed_m_s",
    "wheel_speed_rad_s",
    "slip",
    "spike",
];

/// The samples table's rows of `segments`, in order.
pub fn samples_rows(runs: &[RunSamples], segments: &[Segment]) -> PolarsResult<DataFrame> {
    let n: usize = segments.iter().map(|(_, r)| r.len()).sum();
    let columns = (0..SAMPLES_COLUMNS.len())
        .map(|c| samples_column(runs, segments, c))
        .collect();
    DataFrame::new(n, columns)
}

/// Column `c` (of [`SAMPLES_COLUMNS`]) of the samples table's rows of `segments`, in one chunk:
/// a part's row groups are encoded one column at a time, each built by the thread encoding it.
pub fn samples_column(runs: &[RunSamples], segments: &[Segment], c: usize) -> Column {
    let n: usize = segments.iter().map(|(_, r)| r.len()).sum();
    let name = SAMPLES_COLUMNS[c.min(SAMPLES_COLUMNS.len() - 1)];
    let floats = |f: fn(&RunSamples) -> &[f64]| -> Column {
        let mut v: Vec<f64> = Vec::with_capacity(n);
        for (i, rows) in segments {
            v.extend_from_slice(&f(&runs[*i])[rows.clone()]);
        }
        // Moved in, not copied (`Column::new` of a Vec copies it as a slice).
        Column::from(Series::from_vec(name.into(), v))
    };
    match c {
        0 => {
            let mut trial_id: Vec<&str> = Vec::with_capacity(n);
            for (i, rows) in segments {
                trial_id.extend(std::iter::repeat_n(runs[*i].trial_id.as_str(), rows.len()));
            }
            Column::new(name.into(), trial_id)
        }
        1 => floats(|r| &r.time_s),
        2 => floats(|r| &r.carriage_x_m),
        3 => floats(|r| &r.sinkage_m),
        4 => floats(|r| &r.wheel_angle_rad),
        5 => floats(|r| &r.torque_nm),
        6 => floats(|r| &r.drawbar_n),
        7 => floats(|r| &r.carriage_speed_m_s),
        8 => floats(|r| &r.wheel_speed_rad_s),
        9 => floats(|r| &r.slip),
        _ => {
            let mut spike: Vec<bool> = Vec::with_capacity(n);
            for (i, rows) in segments {
                spike.extend_from_slice(&runs[*i].spike[rows.clone()]);
            }
            Column::new(name.into(), spike)
        }
    }
}

/// The `trial_id` column of the samples table's rows of `segments` as the dictionary array
/// polars-parquet writes for it: the distinct ids in the order they first appear, one key per
/// row. polars-parquet builds the same array itself from the strings, estimating their
/// cardinality and hashing every row (about 5 % of an ingest); here a segment is one run, so
/// the keys are runs of one value. Written as [`samples_column`]'s `trial_id` would be, byte for
/// byte (tests). None when more than half the rows could be distinct (runs of a row or two):
/// polars-parquet may then write the strings plain, so it is left to decide.
pub fn samples_trial_ids(
    runs: &[RunSamples],
    segments: &[Segment],
) -> PolarsResult<Option<polars_arrow::array::DictionaryArray<u32>>> {
    use polars_arrow::array::{Array, DictionaryArray, PrimitiveArray, Utf8ViewArray};
    use polars_arrow::datatypes::{ArrowDataType, IntegerType};
    let n: usize = segments.iter().map(|(_, r)| r.len()).sum();
    if segments.len() * 2 > n {
        return Ok(None);
    }
    // The ids in order of first appearance (polars' dictionary order), found by hashing: a
    // row group of short runs has as many ids as segments.
    let mut ids: Vec<&str> = Vec::new();
    let mut key_of: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    let mut keys: Vec<u32> = Vec::with_capacity(n);
    for (i, rows) in segments {
        let id = runs[*i].trial_id.as_str();
        let key = *key_of.entry(id).or_insert_with(|| {
            ids.push(id);
            ids.len() - 1
        });
        let key = u32::try_from(key).map_err(|_| {
            polars_core::prelude::PolarsError::ComputeError("more than 2³² trial ids".into())
        })?;
        keys.extend(std::iter::repeat_n(key, rows.len()));
    }
    let values = Utf8ViewArray::from_slice_values(&ids);
    let dtype =
        ArrowDataType::Dictionary(IntegerType::UInt32, Box::new(values.dtype().clone()), false);
    DictionaryArray::try_new(dtype, PrimitiveArray::from_vec(keys), values.boxed()).map(Some)
}

/// The `spike` column of the samples table's rows of `segments` as the Arrow array polars
/// makes of it, its bits packed here a byte at a time (polars collects a `Vec<bool>` bit by
/// bit through an iterator, 2 % of an ingest). Written as [`samples_column`]'s `spike` would
/// be, byte for byte (tests).
pub fn samples_spikes(
    runs: &[RunSamples],
    segments: &[Segment],
) -> PolarsResult<polars_arrow::array::BooleanArray> {
    use polars_arrow::array::BooleanArray;
    use polars_arrow::bitmap::Bitmap;
    use polars_arrow::datatypes::ArrowDataType;
    let n: usize = segments.iter().map(|(_, r)| r.len()).sum();
    let mut bytes = vec![0u8; n.div_ceil(8)];
    let mut k = 0;
    for (i, rows) in segments {
        for &spike in &runs[*i].spike[rows.clone()] {
            bytes[k >> 3] |= u8::from(spike) << (k & 7);
            k += 1;
        }
    }
    let values = Bitmap::try_new(bytes, n)?;
    BooleanArray::try_new(ArrowDataType::Boolean, values, None)
}

/// The plate table: one row per point of every plate test.
pub fn plate_frame(tests: &[PlateTest]) -> PolarsResult<DataFrame> {
    let n: usize = tests.iter().map(|t| t.sinkage_m.len()).sum();
    let (mut file, mut state, mut width) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut z, mut p) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for t in tests {
        let k = t.sinkage_m.len();
        file.extend(std::iter::repeat_n(t.file.as_str(), k));
        state.extend(std::iter::repeat_n(t.soil_state.as_str(), k));
        width.extend(std::iter::repeat_n(t.plate_width_m, k));
        z.extend_from_slice(&t.sinkage_m);
        p.extend_from_slice(&t.pressure_pa);
    }
    DataFrame::new(
        n,
        vec![
            Column::new("file".into(), file),
            Column::new("soil_state".into(), state),
            Column::new("plate_width_m".into(), width),
            Column::new("sinkage_m".into(), z),
            Column::new("pressure_Pa".into(), p),
        ],
    )
}

/// The shear table: one row per point of every shear test.
pub fn shear_frame(tests: &[ShearTest]) -> PolarsResult<DataFrame> {
    let n: usize = tests.iter().map(|t| t.shear_disp_m.len()).sum();
    let (mut file, mut state, mut sigma) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut j, mut tau) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for t in tests {
        let k = t.shear_disp_m.len();
        file.extend(std::iter::repeat_n(t.file.as_str(), k));
        state.extend(std::iter::repeat_n(t.soil_state.as_str(), k));
        sigma.extend(std::iter::repeat_n(t.normal_stress_pa, k));
        j.extend_from_slice(&t.shear_disp_m);
        tau.extend_from_slice(&t.shear_stress_pa);
    }
    DataFrame::new(
        n,
        vec![
            Column::new("file".into(), file),
            Column::new("soil_state".into(), state),
            Column::new("normal_stress_Pa".into(), sigma),
            Column::new("shear_disp_m".into(), j),
            Column::new("shear_stress_Pa".into(), tau),
        ],
    )
}

/// Table `i` of a batch, in the order of [`crate::catalog::TABLES`] (trials, samples, plate,
/// shear).
pub fn batch_frame(batch: &IngestedBatch, i: usize) -> PolarsResult<DataFrame> {
    match i {
        0 => trials_frame(&batch.trials),
        1 => samples_frame(&batch.samples),
        2 => plate_frame(&batch.plate_tests),
        _ => shear_frame(&batch.shear_tests),
    }
}
