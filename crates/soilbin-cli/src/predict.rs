//! `soilbin predict --model MODEL.json (--points POINTS.csv | --catalog DIR [--batch NAME...])
//! --out PRED.csv`.
//!
//! Parse the flags, resolve the model file and the points into validated model types (every
//! refusal in a points file names the file, line and column; the row → wheel and operating
//! point rule is `soilbin_model::PointSpec::resolve`, the one ingest and the simulator use),
//! solve all points in parallel, and write the predictions next to the input columns (or next
//! to each catalog run's covariates and measured values), atomically.

use anyhow::{Context, Result, bail};
use soilbin_ingest::catalog::CatalogReader;
use soilbin_model::{
    Job, ModelFile, ModelSet, OperatingPoint, PointSpec, ShapeKind, SoilState, Solve, Wheel,
    WheelSpec, solve_batch,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Flags of `soilbin predict`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    soilbin predict --model datasets/predict/lunar-model.json --points datasets/predict/points.csv --out pred.csv\n  \
    soilbin predict --model fit.json --catalog catalog/ --batch 2011-05-natural --out pred.csv")]
pub struct Args {
    /// Model file (JSON): soils per state, stress distribution, effects, optional corrections
    /// (schemas/model.schema.json); a fit file is a model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Operating points (CSV): radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s
    /// (lengths in m, load in N, speed in mm/s; optional lug_thickness_m).
    #[arg(long, required_unless_present = "catalog", conflicts_with = "catalog")]
    pub points: Option<PathBuf>,
    /// Catalog folder: predict every run at its measured load, slip and speed, measured beside
    /// predicted.
    #[arg(long)]
    pub catalog: Option<PathBuf>,
    /// Only the runs of these batches (with --catalog; default all).
    #[arg(long, requires = "catalog")]
    pub batch: Vec<String>,
    /// Predictions (CSV) to write: the input columns (or the run's covariates and measured
    /// values) plus the predicted quantities. Must not be an input file.
    #[arg(long)]
    pub out: PathBuf,
}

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

/// The predicted columns of each row of PRED.csv, before `status`.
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

/// Resolved settings: the validated model and the rows to predict.
struct Settings {
    models: ModelSet,
    /// The leading columns, written as they are.
    headers: Vec<String>,
    rows: Vec<Row>,
    out: PathBuf,
    /// Where the rows come from, for messages.
    source: PathBuf,
}

struct Row {
    /// Where the row is, for warnings: `line 3` or `trial N-LC-1`.
    label: String,
    cells: Vec<String>,
    /// The point to solve, or why there is none (a catalog run without a valid point).
    point: Result<(SoilState, Wheel, OperatingPoint), String>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let settings = resolve(&args)?;
    let jobs: Vec<Job> = settings
        .rows
        .iter()
        .filter_map(|r| r.point.as_ref().ok())
        .map(|(state, wheel, point)| {
            settings.models.get(*state).map(|model| Job {
                model,
                wheel: *wheel,
                point: *point,
            })
        })
        .collect::<Option<_>>()
        .context("a point's soil state is missing from the model")?;
    let mut solved = solve_batch(&jobs).into_iter();
    let solves: Vec<Option<Solve>> = settings
        .rows
        .iter()
        .map(|r| r.point.as_ref().ok().and_then(|_| solved.next()))
        .collect();
    write_predictions(&settings, &solves)?;
    let mut failed: Vec<String> = Vec::new();
    for (r, s) in settings.rows.iter().zip(&solves) {
        match (s, &r.point) {
            (Some(Solve::Converged(_)), _) => {}
            (Some(s), _) => failed.push(format!("{}: {s}", r.label)),
            (None, Err(why)) => failed.push(format!("{}: {why}", r.label)),
            (None, Ok(_)) => {}
        }
    }
    let n = solves.len();
    eprintln!(
        "predicted {} of {} {} into {}",
        n - failed.len(),
        n,
        if args.catalog.is_some() {
            "runs"
        } else {
            "points"
        },
        settings.out.display()
    );
    if !failed.is_empty() {
        eprintln!(
            "warning: {} could not be predicted (their status column says why; their predicted cells are empty):",
            failed.len()
        );
        for f in &failed {
            eprintln!("  {}: {f}", settings.source.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn resolve(args: &Args) -> Result<Settings> {
    // An output that is an input would overwrite it: refuse before reading anything.
    let out = crate::output::resolved(&args.out)?;
    for (flag, input) in [
        ("--points", args.points.as_ref()),
        ("--model", Some(&args.model)),
    ] {
        if let Some(input) = input
            && crate::output::resolved(input)? == out
        {
            bail!(
                "--out {} is the {flag} file: expected another file (the input would be overwritten)",
                args.out.display()
            );
        }
    }
    if let Some(catalog) = &args.catalog {
        crate::output::refuse_inside("--out", &args.out, "--catalog", catalog)?;
    }
    crate::output::check_output("--out", &args.out)?;
    let models = read_model(&args.model)?;
    let (headers, rows, source) = match (&args.points, &args.catalog) {
        (Some(points), _) => {
            let (h, r) = read_points(points, &models)?;
            (h, r, points.clone())
        }
        (None, Some(catalog)) => {
            let (h, r) = read_catalog(catalog, &args.batch, &models)?;
            (h, r, catalog.clone())
        }
        (None, None) => bail!("expected --points or --catalog"),
    };
    Ok(Settings {
        models,
        headers,
        rows,
        out: args.out.clone(),
        source,
    })
}

/// Read and validate a model file (also used for fit files, which are model files).
pub fn read_model(path: &Path) -> Result<ModelSet> {
    read_model_file(path)?
        .build()
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// Read a model file as written (not yet built; parse errors name file:line:column).
pub fn read_model_file(path: &Path) -> Result<ModelFile> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read model file {}", path.display()))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + good.iter().filter(|&&b| b == b'\n').count();
        let column = 1 + good.iter().rev().take_while(|&&b| b != b'\n').count();
        anyhow::anyhow!(
            "{}:{line}:{column}: invalid UTF-8: expected a UTF-8 JSON file",
            path.display()
        )
    })?;
    let file: ModelFile = serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}:{}:{}: {}",
            path.display(),
            e.line(),
            e.column(),
            strip_position(&e.to_string())
        )
    })?;
    Ok(file)
}

/// serde_json appends " at line L column C"; we put the position in front instead.
fn strip_position(msg: &str) -> &str {
    msg.rfind(" at line ").map_or(msg, |i| &msg[..i])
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

fn read_points(path: &Path, models: &ModelSet) -> Result<(Vec<String>, Vec<Row>)> {
    let file = std::fs::File::open(path)
        .with_context(|| format!("cannot read points file {}", path.display()))?;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(file);
    let headers = reader.headers().map_err(|e| csv_error(path, &e))?.clone();
    if headers.is_empty() || (headers.len() == 1 && headers[0].is_empty()) {
        bail!(
            "{}:1: empty file: expected a header row with columns {}",
            path.display(),
            POINT_COLUMNS.join(",")
        );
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
            bail!(
                "{}:1:{} (column {h}): column {h} appears twice (columns {} and {}): expected each column once",
                path.display(),
                i + j + 2,
                i + 1,
                i + j + 2
            );
        }
    }
    if !missing.is_empty() {
        bail!(
            "{}:1: missing column(s) {}: expected the columns {}",
            path.display(),
            missing.join(", "),
            POINT_COLUMNS.join(",")
        );
    }
    if let Some(p) = PREDICTION_COLUMNS
        .iter()
        .chain(&CORRECTED_COLUMNS)
        .find(|p| headers.iter().any(|h| h == **p))
    {
        bail!(
            "{}:1: column {p} is an output of predict; remove it from the points",
            path.display()
        );
    }
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| csv_error(path, &e))?;
        let line = record.position().map_or(0, |p| p.line());
        let cell = |k: usize| -> &str { record.get(index[k]).unwrap_or("") };
        let at = |k: usize| {
            format!(
                "{}:{}:{} (column {})",
                path.display(),
                line,
                index[k] + 1,
                POINT_COLUMNS[k]
            )
        };
        let number = |k: usize| -> Result<f64> {
            let text = cell(k);
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => bail!("{}: expected a number, found {text:?}", at(k)),
            }
        };
        let optional = |k: usize| -> Result<Option<f64>> {
            if cell(k).is_empty() {
                Ok(None)
            } else {
                number(k).map(Some)
            }
        };

        let shape: ShapeKind = cell(2)
            .parse()
            .map_err(|e| anyhow::anyhow!("{}: {e}", at(2)))?;
        let lug_count_text = cell(4);
        let lug_count: u32 = if lug_count_text.is_empty() {
            0
        } else {
            match lug_count_text.parse() {
                Ok(n) => n,
                Err(_) => bail!(
                    "{}: expected a whole number of lugs (0 for a smooth wheel), found {lug_count_text:?}",
                    at(4)
                ),
            }
        };
        // Empty cells mean "none" only where none is valid: a drum needs its edge radius, a
        // lugged wheel its lug height.
        let edge = optional(3)?;
        if shape == ShapeKind::Drum && edge.is_none() {
            bail!(
                "{}: expected the edge radius of a drum (m, less than radius_m), found an empty cell",
                at(3)
            );
        }
        let lug_height = optional(5)?;
        if lug_count > 0 && lug_height.is_none() {
            bail!(
                "{}: expected the lug height of a wheel with lug_count {lug_count} (m), found an empty cell",
                at(5)
            );
        }
        let lug_thickness_m = match thickness.map(|i| record.get(i).unwrap_or("")) {
            None | Some("") => 0.0,
            Some(text) => match text.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                _ => bail!(
                    "{}:{}:{} (column lug_thickness_m): expected a number, found {text:?}",
                    path.display(),
                    line,
                    thickness.unwrap_or(0) + 1
                ),
            },
        };
        let radius_m = number(0)?;
        let width_m = number(1)?;
        let (load_n, slip, speed_mm_s) = (number(7)?, number(8)?, number(9)?);
        if speed_mm_s < 0.0 {
            bail!(
                "{}: speed_mm_s = {speed_mm_s} is out of range: expected speed_mm_s >= 0",
                at(9)
            );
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
            if e.field == "lug_thickness_m"
                && let Some(i) = thickness
            {
                return anyhow::anyhow!(
                    "{}:{}:{} (column lug_thickness_m): {}",
                    path.display(),
                    line,
                    i + 1,
                    e.source
                );
            }
            anyhow::anyhow!("{}: {}", at(column_of_field(e.field)), e.source)
        })?;
        if models.get(state).is_none() {
            bail!("{}: {}", at(6), state_missing(models, state));
        }
        rows.push(Row {
            label: format!("line {line}"),
            cells: record.iter().map(String::from).collect(),
            point: Ok((state, wheel, point)),
        });
    }
    if rows.is_empty() {
        bail!(
            "{}: no points: expected at least one row after the header",
            path.display()
        );
    }
    Ok((headers.iter().map(String::from).collect(), rows))
}

/// Every run of the selected batches, at its measured load, slip and speed.
fn read_catalog(
    catalog: &Path,
    batches: &[String],
    models: &ModelSet,
) -> Result<(Vec<String>, Vec<Row>)> {
    let reader =
        CatalogReader::open(catalog).with_context(|| format!("catalog {}", catalog.display()))?;
    let data = reader
        .load(batches)
        .with_context(|| format!("catalog {}", catalog.display()))?;
    drop(reader);
    if data.trials.is_empty() {
        bail!(
            "catalog {}: no runs in the selected batches",
            catalog.display()
        );
    }
    let mut missing: Vec<SoilState> = data
        .trials
        .iter()
        .map(|t| t.soil_state)
        .filter(|s| models.get(*s).is_none())
        .collect();
    missing.dedup();
    if let Some(state) = missing.first() {
        bail!(
            "catalog {}: runs on {state} soil, but {}",
            catalog.display(),
            state_missing(models, *state)
        );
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

fn csv_error(path: &Path, e: &csv::Error) -> anyhow::Error {
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            pos,
            expected_len,
            len,
        } => anyhow::anyhow!(
            "{}:{}: expected {expected_len} cells as in the header, found {len}",
            path.display(),
            pos.as_ref().map_or(0, |p| p.line())
        ),
        csv::ErrorKind::Utf8 { pos, err } => anyhow::anyhow!(
            "{}:{}: invalid UTF-8 in field {}",
            path.display(),
            pos.as_ref().map_or(0, |p| p.line()),
            err.field() + 1
        ),
        _ => anyhow::anyhow!("{}: {e}", path.display()),
    }
}

fn write_predictions(settings: &Settings, solves: &[Option<Solve>]) -> Result<()> {
    let corrections = settings.models.corrections();
    let values = PREDICTION_COLUMNS.len() - 1;
    crate::output::write_atomic(&settings.out, |w| {
        let mut w = csv::Writer::from_writer(w);
        let mut header: Vec<&str> = settings.headers.iter().map(String::as_str).collect();
        header.extend(&PREDICTION_COLUMNS[..values]);
        if corrections.is_some() {
            header.extend(CORRECTED_COLUMNS);
        }
        header.push("status");
        w.write_record(&header)?;
        for (row, solve) in settings.rows.iter().zip(solves) {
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
    })
}
