//! `soilbin predict`: the model file and the points (a points file, or a catalog's runs) into
//! validated model types, every point solved in parallel (`solve_batch`), the predictions written
//! next to the input columns, atomically. Every refusal in a points file names the file, line and
//! column; the row → wheel and operating point rule is `soilbin_model::PointSpec::resolve`, the
//! one ingest and the simulator use.

use crate::{Result, WorkflowError, load_catalog, output};
use soilbin_model::{
    Job, ModelSet, OperatingPoint, PointSpec, ShapeKind, SoilState, Solve, Wheel, WheelSpec,
    solve_batch,
};
use std::path::{Path, PathBuf};

/// The columns POINTS.csv must have (any order; further columns are passed through).
pub const POINT_COLUMNS: [&str; 10] = [
    "radius_m",
    "width_m",
    "shape",
    "edge_radius_m",
    "lug_count",
    "lug_height_m",
    "soil_state",
    "load_N",
    "slip",
    "speed_mm_s",
];

/// A column POINTS.csv may have (0 when absent).
pub const OPTIONAL_POINT_COLUMNS: [&str; 1] = ["lug_thickness_m"];

/// The predicted columns of each row of PRED.csv, `status` last.
pub const PREDICTION_COLUMNS: [&str; 8] = [
    "sinkage_m",
    "drawbar_N",
    "torque_Nm",
    "efficiency",
    "rolling_resistance_N",
    "entry_angle_rad",
    "theta_v_rad",
    "status",
];

/// The corrected columns, present when the model file has `corrections` (before `status`).
pub const CORRECTED_COLUMNS: [&str; 4] = [
    "sinkage_corrected_m",
    "torque_corrected_Nm",
    "rolling_resistance_corrected_N",
    "drawbar_corrected_N",
];

/// The leading columns of PRED.csv in catalog mode: the run, its covariates, what was measured.
pub const CATALOG_COLUMNS: [&str; 19] = [
    "trial_id",
    "batch",
    "wheel",
    "shape",
    "radius_m",
    "width_m",
    "edge_radius_m",
    "lug_count",
    "lug_height_m",
    "lug_thickness_m",
    "soil_state",
    "load_N",
    "slip",
    "speed_mm_s",
    "measured_sinkage_m",
    "measured_drawbar_N",
    "measured_torque_Nm",
    "measured_rolling_resistance_N",
    "file",
];

/// Where the points come from.
#[derive(Debug, Clone)]
pub enum PointsSource {
    /// A points file (CSV).
    File(PathBuf),
    /// Every run of these batches of a catalog (empty: all), at its measured load, slip, speed.
    Catalog { dir: PathBuf, batches: Vec<String> },
}

/// What `soilbin predict` runs on.
#[derive(Debug, Clone)]
pub struct PredictSettings {
    pub model: PathBuf,
    pub points: PointsSource,
    pub out: PathBuf,
}

/// One row to predict.
#[derive(Debug, Clone)]
pub struct Row {
    /// Where the row is, for warnings: `line 3` or `batch "x" trial "y"`.
    pub label: String,
    pub cells: Vec<String>,
    /// The point to solve, or why there is none (a catalog run without a valid point).
    pub point: std::result::Result<(SoilState, Wheel, OperatingPoint), String>,
}

/// What a prediction did.
#[derive(Debug, Clone)]
pub struct PredictRun {
    /// Rows predicted.
    pub rows: usize,
    /// Rows without a converged prediction, with why (`<source>: <row>: <status>`).
    pub failed: Vec<String>,
    /// Whether the rows were a catalog's runs.
    pub catalog: bool,
}

/// Checks every path before reading anything: an output that is an input would overwrite it.
pub fn check(s: &PredictSettings) -> Result<()> {
    if let PointsSource::File(points) = &s.points {
        output::refuse_same("--out", &s.out, "--points", points)?;
    }
    output::refuse_same("--out", &s.out, "--model", &s.model)?;
    if let PointsSource::Catalog { dir, .. } = &s.points {
        output::refuse_inside("--out", &s.out, "--catalog", dir)?;
    }
    output::check_output("--out", &s.out)?;
    Ok(())
}

/// `soilbin predict`.
pub fn run(s: &PredictSettings) -> Result<PredictRun> {
    check(s)?;
    let (_, models) = crate::model_file::read_model(&s.model)?;
    let (headers, rows, source) = match &s.points {
        PointsSource::File(p) => {
            let (h, r) = read_points(p, &models)?;
            (h, r, p.clone())
        }
        PointsSource::Catalog { dir, batches } => {
            let (h, r) = read_catalog(dir, batches, &models)?;
            (h, r, dir.clone())
        }
    };
    let jobs: Vec<Job> = rows
        .iter()
        .filter_map(|r| r.point.as_ref().ok())
        .filter_map(|(state, wheel, point)| {
            models.get(*state).map(|model| Job {
                model,
                wheel: *wheel,
                point: *point,
            })
        })
        .collect();
    let mut solved = solve_batch(&jobs).into_iter();
    let solves: Vec<Option<Solve>> = rows
        .iter()
        .map(|r| {
            r.point
                .as_ref()
                .ok()
                .filter(|(state, _, _)| models.get(*state).is_some())
                .and_then(|_| solved.next())
        })
        .collect();
    write_predictions(&s.out, &models, &headers, &rows, &solves)?;
    let mut failed = Vec::new();
    for (r, solve) in rows.iter().zip(&solves) {
        match (solve, &r.point) {
            (Some(Solve::Converged(_)), _) => {}
            (Some(st), _) => failed.push(format!("{}: {}: {st}", source.display(), r.label)),
            (None, Err(why)) => failed.push(format!("{}: {}: {why}", source.display(), r.label)),
            (None, Ok(_)) => {}
        }
    }
    Ok(PredictRun {
        rows: rows.len(),
        failed,
        catalog: matches!(s.points, PointsSource::Catalog { .. }),
    })
}

/// The soil-state refusal shared by both modes.
fn state_missing(models: &ModelSet, state: SoilState) -> String {
    format!(
        "soil state {state} has no parameters in the model file (it has: {})",
        models
            .states()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// Index in [`POINT_COLUMNS`] of the column a [`soilbin_model::PointError`] field names.
fn column_of_field(field: &str) -> usize {
    match field {
        "width_m" => 1,
        "edge_radius_m" => 3,
        "lug_count" => 4,
        "lug_height_m" | "lug_thickness_m" => 5,
        "soil_state" => 6,
        "load_N" => 7,
        "slip" => 8,
        "speed_m_s" => 9,
        _ => 0,
    }
}

fn csv_error(path: &Path, e: &csv::Error) -> WorkflowError {
    let line = |pos: &Option<csv::Position>| pos.as_ref().map_or(0, |p| p.line() as usize);
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            pos,
            expected_len,
            len,
        } => WorkflowError::Line {
            path: path.into(),
            line: line(pos),
            what: format!("expected {expected_len} cells as in the header, found {len}"),
        },
        csv::ErrorKind::Utf8 { pos, err } => WorkflowError::Line {
            path: path.into(),
            line: line(pos),
            what: format!("invalid UTF-8 in field {}", err.field() + 1),
        },
        _ => WorkflowError::Invalid {
            path: path.into(),
            what: e.to_string(),
        },
    }
}

/// Read and validate a points file.
pub fn read_points(path: &Path, models: &ModelSet) -> Result<(Vec<String>, Vec<Row>)> {
    let file = std::fs::File::open(path).map_err(|source| WorkflowError::Read {
        path: path.into(),
        source,
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(file);
    let headers = reader.headers().map_err(|e| csv_error(path, &e))?.clone();
    let line_err = |line: usize, what: String| WorkflowError::Line {
        path: path.into(),
        line,
        what,
    };
    if headers.is_empty() || (headers.len() == 1 && headers[0].is_empty()) {
        return Err(line_err(
            1,
            format!(
                "empty file: expected a header row with columns {}",
                POINT_COLUMNS.join(",")
            ),
        ));
    }
    let mut index = [0usize; POINT_COLUMNS.len()];
    let mut missing = Vec::new();
    for (k, name) in POINT_COLUMNS.iter().enumerate() {
        match headers.iter().position(|h| h == *name) {
            Some(i) => index[k] = i,
            None => missing.push(*name),
        }
    }
    let thickness = headers.iter().position(|h| h == OPTIONAL_POINT_COLUMNS[0]);
    // A column soilbin reads, given twice, is ambiguous; other columns pass through as they are.
    for (i, h) in headers.iter().enumerate() {
        if !POINT_COLUMNS.contains(&h) && !OPTIONAL_POINT_COLUMNS.contains(&h) {
            continue;
        }
        if let Some(j) = headers.iter().skip(i + 1).position(|g| g == h) {
            return Err(WorkflowError::Cell {
                path: path.into(),
                line: 1,
                column: i + j + 2,
                name: h.to_string(),
                what: format!(
                    "column {h} appears twice (columns {} and {}): expected each column once",
                    i + 1,
                    i + j + 2
                ),
            });
        }
    }
    if !missing.is_empty() {
        return Err(line_err(
            1,
            format!(
                "missing column(s) {}: expected the columns {}",
                missing.join(", "),
                POINT_COLUMNS.join(",")
            ),
        ));
    }
    if let Some(p) = PREDICTION_COLUMNS
        .iter()
        .chain(&CORRECTED_COLUMNS)
        .find(|p| headers.iter().any(|h| h == **p))
    {
        return Err(line_err(
            1,
            format!("column {p} is an output of predict; remove it from the points"),
        ));
    }
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| csv_error(path, &e))?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        let cell = |k: usize| -> &str { record.get(index[k]).unwrap_or("") };
        let at = |k: usize, what: String| WorkflowError::Cell {
            path: path.into(),
            line,
            column: index[k] + 1,
            name: POINT_COLUMNS[k].to_string(),
            what,
        };
        let number = |k: usize| -> Result<f64> {
            let text = cell(k);
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(at(k, format!("expected a number, found {text:?}"))),
            }
        };
        let optional = |k: usize| -> Result<Option<f64>> {
            if cell(k).is_empty() {
                Ok(None)
            } else {
                number(k).map(Some)
            }
        };
        let shape: ShapeKind = cell(2).parse().map_err(|e| at(2, format!("{e}")))?;
        let lug_count_text = cell(4);
        let lug_count: u32 = if lug_count_text.is_empty() {
            0
        } else {
            lug_count_text.parse().map_err(|_| {
                at(
                    4,
                    format!(
                        "expected a whole number of lugs (0 for a smooth wheel), found {lug_count_text:?}"
                    ),
                )
            })?
        };
        // Empty cells mean "none" only where none is valid: a drum needs its edge radius, a
        // lugged wheel its lug height.
        let edge = optional(3)?;
        if shape == ShapeKind::Drum && edge.is_none() {
            return Err(at(
                3,
                "expected the edge radius of a drum (m, less than radius_m), found an empty cell"
                    .into(),
            ));
        }
        let lug_height = optional(5)?;
        if lug_count > 0 && lug_height.is_none() {
            return Err(at(
                5,
                format!(
                    "expected the lug height of a wheel with lug_count {lug_count} (m), found an empty cell"
                ),
            ));
        }
        let thickness_cell = |what: String| WorkflowError::Cell {
            path: path.into(),
            line,
            column: thickness.unwrap_or(0) + 1,
            name: OPTIONAL_POINT_COLUMNS[0].to_string(),
            what,
        };
        let lug_thickness_m = match thickness.map(|i| record.get(i).unwrap_or("")) {
            None | Some("") => 0.0,
            Some(text) => match text.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                _ => return Err(thickness_cell(format!("expected a number, found {text:?}"))),
            },
        };
        let radius_m = number(0)?;
        let width_m = number(1)?;
        let (load_n, slip, speed_mm_s) = (number(7)?, number(8)?, number(9)?);
        if speed_mm_s < 0.0 {
            return Err(at(
                9,
                format!("speed_mm_s = {speed_mm_s} is out of range: expected speed_mm_s >= 0"),
            ));
        }
        let spec = PointSpec {
            wheel: WheelSpec {
                id: String::new(),
                name: None,
                shape,
                radius_m,
                width_m,
                edge_radius_m: edge,
                lug_count,
                lug_height_m: lug_height.unwrap_or(0.0),
                lug_thickness_m,
            },
            soil_state: cell(6).to_string(),
            load_n,
            slip,
            speed_m_s: speed_mm_s / 1000.0,
        };
        let (state, wheel, point) = spec.resolve().map_err(|e| {
            if e.field == "lug_thickness_m" && thickness.is_some() {
                return thickness_cell(e.source.to_string());
            }
            at(column_of_field(e.field), e.source.to_string())
        })?;
        if models.get(state).is_none() {
            return Err(at(6, state_missing(models, state)));
        }
        rows.push(Row {
            label: format!("line {line}"),
            cells: record.iter().map(String::from).collect(),
            point: Ok((state, wheel, point)),
        });
    }
    if rows.is_empty() {
        return Err(WorkflowError::Invalid {
            path: path.into(),
            what: "no points: expected at least one row after the header".into(),
        });
    }
    Ok((headers.iter().map(String::from).collect(), rows))
}

/// Every run of the selected batches, at its measured load, slip and speed.
pub fn read_catalog(
    catalog: &Path,
    batches: &[String],
    models: &ModelSet,
) -> Result<(Vec<String>, Vec<Row>)> {
    let (reader, data) = load_catalog(catalog, batches)?;
    drop(reader);
    if data.trials.is_empty() {
        return Err(WorkflowError::NoRuns {
            catalog: catalog.into(),
            what: "no runs".into(),
            batches: batches.to_vec(),
        });
    }
    let mut missing: Vec<SoilState> = data
        .trials
        .iter()
        .map(|t| t.soil_state)
        .filter(|s| models.get(*s).is_none())
        .collect();
    missing.dedup();
    if let Some(state) = missing.first() {
        return Err(WorkflowError::Invalid {
            path: catalog.into(),
            what: format!(
                "runs on {state} soil, but {}",
                state_missing(models, *state)
            ),
        });
    }
    let num = |v: f64| v.to_string();
    let opt = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
    let rows = data
        .trials
        .iter()
        .map(|t| {
            let point = match t.point_spec() {
                None => Err("no measured slip or speed: no operating point".to_string()),
                Some(spec) => spec
                    .resolve()
                    .map_err(|e| format!("not an operating point of the model: {e}")),
            };
            let cells = vec![
                t.trial_id.clone(),
                t.batch.clone(),
                t.wheel.clone(),
                t.shape.as_str().to_string(),
                num(t.radius_m),
                num(t.width_m),
                num(t.edge_radius_m),
                t.lug_count.to_string(),
                num(t.lug_height_m),
                num(t.lug_thickness_m),
                t.soil_state.as_str().to_string(),
                num(t.load_n),
                opt(t.slip),
                opt(t.speed_m_s.map(|v| v * 1e3)),
                opt(t.sinkage_m),
                opt(t.drawbar_n),
                opt(t.torque_nm),
                opt(t.rolling_resistance_n),
                t.file.clone(),
            ];
            Row {
                label: format!("batch {:?} trial {:?}", t.batch, t.trial_id),
                cells,
                point,
            }
        })
        .collect();
    Ok((
        CATALOG_COLUMNS.iter().map(|c| c.to_string()).collect(),
        rows,
    ))
}

fn write_predictions(
    out: &Path,
    models: &ModelSet,
    headers: &[String],
    rows: &[Row],
    solves: &[Option<Solve>],
) -> Result<()> {
    let corrections = models.corrections();
    let values = PREDICTION_COLUMNS.len() - 1;
    output::write_atomic(out, |w| {
        let mut w = csv::Writer::from_writer(w);
        let mut header: Vec<&str> = headers.iter().map(String::as_str).collect();
        header.extend(&PREDICTION_COLUMNS[..values]);
        if corrections.is_some() {
            header.extend(CORRECTED_COLUMNS);
        }
        header.push("status");
        w.write_record(&header)?;
        for (row, solve) in rows.iter().zip(solves) {
            let mut rec = row.cells.clone();
            let status = match solve {
                Some(s) => s.status().to_string(),
                None => String::from("no_point"),
            };
            match (solve, &row.point) {
                (Some(Solve::Converged(p)), Ok((state, wheel, point))) => {
                    for v in [p.sinkage_m, p.drawbar_n, p.torque_nm] {
                        rec.push(v.to_string());
                    }
                    rec.push(p.efficiency.map(|e| e.to_string()).unwrap_or_default());
                    for v in [p.rolling_resistance_n, p.entry_angle_rad, p.theta_v_rad] {
                        rec.push(v.to_string());
                    }
                    if let Some(c) = corrections {
                        let k = c.apply(*state, wheel, point, p);
                        for v in [
                            k.sinkage_m,
                            k.torque_nm,
                            k.rolling_resistance_n,
                            k.drawbar_n,
                        ] {
                            rec.push(v.to_string());
                        }
                    }
                }
                _ => {
                    let n = values + corrections.map_or(0, |_| CORRECTED_COLUMNS.len());
                    rec.extend(std::iter::repeat_n(String::new(), n));
                }
            }
            rec.push(status);
            w.write_record(&rec)?;
        }
        w.flush()?;
        Ok(())
    })?;
    Ok(())
}
