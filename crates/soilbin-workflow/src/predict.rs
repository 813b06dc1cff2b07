//! `soilbin predict`: the model file and the points (a points file, or a catalog's runs) into
//! validated model types, every point solved in parallel (`solve_batch`), the predictions written
//! next to the input columns, atomically. Every refusal in a points file names the file, line and
//! column; the row → wheel and operating point rule is `soilbin_model::PointSpec::resolve`, the
//! one ingest and the simulator use.

use crate::{OutputError, Result, WorkflowError, load_catalog, output};
use rayon::prelude::*;
use soilbin_model::fit_record::{FitRecord, IntervalMethod};
use soilbin_model::{
    Corrected, Job, Model, ModelFile, ModelSet, OperatingPoint, PointSpec, Prediction, Quantity,
    ShapeKind, SoilState, Solve, Wheel, WheelSpec, solve_batch,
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

/// The interval columns, present when the model file is a fit file (it has the fit's
/// covariance and scatter): the `level` prediction interval of each predicted quantity.
pub const INTERVAL_COLUMNS: [&str; 8] = [
    "sinkage_lo_m",
    "sinkage_hi_m",
    "drawbar_lo_N",
    "drawbar_hi_N",
    "torque_lo_Nm",
    "torque_hi_Nm",
    "rolling_resistance_lo_N",
    "rolling_resistance_hi_N",
];

/// The corrected interval columns, present with intervals and corrections.
pub const CORRECTED_INTERVAL_COLUMNS: [&str; 8] = [
    "sinkage_corrected_lo_m",
    "sinkage_corrected_hi_m",
    "torque_corrected_lo_Nm",
    "torque_corrected_hi_Nm",
    "rolling_resistance_corrected_lo_N",
    "rolling_resistance_corrected_hi_N",
    "drawbar_corrected_lo_N",
    "drawbar_corrected_hi_N",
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
    /// Level of the prediction intervals (with a fit file), in (0, 1); 0.95 by default.
    pub level: f64,
    /// Gravity to predict at, m/s² (None: the gravity the model file's soil was measured at).
    pub gravity_m_s2: Option<f64>,
}

/// Where a row is, for messages: `line 3` or `batch "x" trial "y"`.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Place {
    Line(usize),
    Run { batch: String, trial: String },
}

impl std::fmt::Display for Place {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Place::Line(line) => write!(f, "line {line}"),
            Place::Run { batch, trial } => write!(f, "batch {batch:?} trial {trial:?}"),
        }
    }
}

/// The point to solve of a row, or why there is none (a catalog run without a valid point).
type RowPoint = std::result::Result<(SoilState, Wheel, OperatingPoint), String>;

/// Rows to predict: a piece of the input, its cells stored back to back in one string (no
/// allocation per row), the rows of a points file in file order.
#[derive(Debug, Clone, Default)]
pub struct Rows {
    /// Every cell of every row, back to back.
    cells: String,
    /// The end of each cell in `cells`, `width` per row.
    ends: Vec<usize>,
    /// Cells per row.
    width: usize,
    places: Vec<Place>,
    points: Vec<RowPoint>,
}

impl Rows {
    fn new(width: usize) -> Rows {
        Rows {
            width,
            ..Rows::default()
        }
    }

    /// Rows held.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The resolved points, in row order (rows without one left out).
    pub fn points(&self) -> impl Iterator<Item = &(SoilState, Wheel, OperatingPoint)> {
        self.points.iter().filter_map(|p| p.as_ref().ok())
    }

    fn push<'a>(
        &mut self,
        cells: impl IntoIterator<Item = &'a str>,
        place: Place,
        point: RowPoint,
    ) {
        for c in cells {
            self.cells.push_str(c);
            self.ends.push(self.cells.len());
        }
        self.places.push(place);
        self.points.push(point);
    }

    /// The cells of row `i`.
    fn cells(&self, i: usize) -> impl Iterator<Item = &str> {
        let first = i * self.width;
        let mut start = if first == 0 { 0 } else { self.ends[first - 1] };
        self.ends[first..first + self.width]
            .iter()
            .map(move |&end| {
                let c = &self.cells[start..end];
                start = end;
                c
            })
    }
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
    /// What the intervals rest on, in words (None: the model file has no fit record, so no
    /// intervals were written).
    pub intervals: Option<String>,
    /// At which gravity the predictions were made and on what assumption, in words (None:
    /// the gravity the soil was measured at, no conversion).
    pub gravity: Option<String>,
    /// Rows outside the operating points the fit's runs covered (`<source>: <row>: load 120 N
    /// outside the fit's 20 to 80 N`), from the fit record's `ranges`; empty without them.
    pub extrapolated: Vec<String>,
}

/// The prediction intervals of a fit file: the parameter uncertainty of its final wheel-run
/// problem (`effects`, else `calibration`: a0, a1 and the effect coefficients, whose
/// covariance includes the soil tests' propagated through the fit) through the model's
/// sensitivities (delta method), plus the run-to-run scatter the fit measured per quantity
/// (`fit.scatter`, the model-discrepancy term): q ± z·√(gᵀΣg + sd²), z the normal quantile of
/// the level. A corrected quantity scales the parameter part by corrected/predicted and uses
/// the scatter around the corrected predictions; the correction factors' own uncertainty is
/// not in it.
#[derive(Debug, Clone)]
pub struct Intervals {
    names: Vec<String>,
    covariance: Vec<Vec<f64>>,
    level: f64,
    z: f64,
    /// By [`Quantity::index`].
    model_sd: [Option<f64>; 4],
    corrected_sd: [Option<f64>; 4],
    /// In words, for the printed output.
    pub basis: String,
    /// The covariance the parameter part comes from, in words: "the `effects` problem's
    /// covariance (...)", and that the soil's own error is not in it when it is not.
    pub covariance_source: String,
}

/// The intervals at one point, each (lo, hi) by [`Quantity::index`] (sinkage, drawbar pull,
/// torque, rolling resistance); None where a quantity has none (no scatter measured for it, or
/// the sensitivities failed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointIntervals {
    /// Around the model's prediction.
    pub model: [Option<(f64, f64)>; 4],
    /// Around the corrected values, when they were given.
    pub corrected: Option<[Option<(f64, f64)>; 4]>,
}

impl Intervals {
    /// The intervals a fit file supports at `level` (None without a fit record, a scatter
    /// record or a wheel-run problem).
    pub fn of(file: &ModelFile, level: f64) -> Option<Intervals> {
        let fit = file.fit.as_ref()?;
        if fit.scatter.is_empty() {
            return None;
        }
        let problem = fit
            .problems
            .iter()
            .find(|p| p.problem == "effects")
            .or_else(|| fit.problems.iter().find(|p| p.problem == "calibration"))?;
        let keep: Vec<usize> = (0..problem.estimates.len())
            .filter(|&i| problem.estimates[i].std_err.is_some())
            .collect();
        let mut model_sd = [None; 4];
        let mut corrected_sd = [None; 4];
        for s in &fit.scatter {
            model_sd[s.quantity.index()] = Some(s.model_sd);
            corrected_sd[s.quantity.index()] = s.corrected_sd;
        }
        let covariance = format!(
            "the `{}` problem's covariance ({})",
            problem.problem,
            problem.interval_method.describe()
        );
        let soil = if problem.interval_method == IntervalMethod::CurveFitWithSoil {
            ""
        } else {
            "; the soil parameters are held at their values, their own error is not in the intervals"
        };
        Some(Intervals {
            names: keep
                .iter()
                .map(|&i| problem.estimates[i].name.clone())
                .collect(),
            covariance: keep
                .iter()
                .map(|&i| keep.iter().map(|&j| problem.covariance[i][j]).collect())
                .collect(),
            level,
            z: soilbin_fit::stats::normal_quantile(0.5 + level / 2.0),
            model_sd,
            corrected_sd,
            basis: format!(
                "{:.0} % prediction intervals: {covariance} through the model's sensitivities, plus the run-to-run scatter the fit measured{soil}",
                100.0 * level,
            ),
            covariance_source: format!("{covariance}{soil}"),
        })
    }

    /// Why a model file has no intervals (for a model file [`Intervals::of`] gives None for).
    pub fn missing(file: &ModelFile) -> &'static str {
        match &file.fit {
            None => "the model file has no fit record (a fit file from soilbin fit has one)",
            Some(fit) if fit.scatter.is_empty() => {
                "the fit record has no run-to-run scatter (a fit file from this soilbin has it)"
            }
            Some(_) => "the fit record has no wheel-run problem (`effects` or `calibration`)",
        }
    }

    /// The level the intervals were made for, in (0, 1).
    pub fn level(&self) -> f64 {
        self.level
    }

    /// The intervals at a converged prediction `p` of `model` (the fit file's model of the
    /// point's soil state) at `wheel`, `point`: around the predicted values and, given
    /// `corrected` (the fit file's corrections applied to `p`), around the corrected ones.
    /// The corrected parameter part is the model's scaled by corrected/predicted (drawbar
    /// pull, a difference, keeps the model's), with the scatter around the corrected
    /// predictions. `soilbin predict` writes these; the report draws them.
    pub fn at(
        &self,
        model: &Model,
        state: SoilState,
        wheel: &Wheel,
        point: &OperatingPoint,
        p: &Prediction,
        corrected: Option<&Corrected>,
    ) -> PointIntervals {
        let var = self.parameter_variance(model, state, wheel, point, p);
        let value = [
            p.sinkage_m,
            p.drawbar_n,
            p.torque_nm,
            p.rolling_resistance_n,
        ];
        let mut out = PointIntervals {
            model: [None; 4],
            corrected: None,
        };
        for q in Quantity::ALL {
            let i = q.index();
            out.model[i] = var.and_then(|v| self.band(value[i], v[i], self.model_sd[i]));
        }
        if let Some(k) = corrected {
            let ratio = |c: f64, m: f64| if m != 0.0 { c / m } else { 1.0 };
            let mut c = [None; 4];
            for (q, kc, m) in [
                (Quantity::Sinkage, k.sinkage_m, p.sinkage_m),
                (Quantity::Torque, k.torque_nm, p.torque_nm),
                (
                    Quantity::RollingResistance,
                    k.rolling_resistance_n,
                    p.rolling_resistance_n,
                ),
                (Quantity::Drawbar, k.drawbar_n, k.drawbar_n),
            ] {
                let i = q.index();
                let f = ratio(kc, m);
                c[i] = var.and_then(|v| self.band(kc, f * f * v[i], self.corrected_sd[i]));
            }
            out.corrected = Some(c);
        }
        out
    }

    /// Variances of [sinkage, drawbar, torque, rolling resistance] from the parameters at a
    /// converged prediction `p` of `state`'s model (None when the sensitivities fail): the
    /// shared parameters and `state`'s own (`a0[natural]`); another state's have no effect.
    fn parameter_variance(
        &self,
        model: &Model,
        state: SoilState,
        wheel: &Wheel,
        point: &OperatingPoint,
        p: &Prediction,
    ) -> Option<[f64; 4]> {
        let present: Vec<&str> = model.parameters().iter().map(|q| q.name).collect();
        let (idx, names): (Vec<usize>, Vec<&str>) =
            soilbin_fit::labels_for_state(&self.names, state)
                .into_iter()
                .filter(|(_, n)| present.contains(n))
                .unzip();
        let s = model.sensitivities_at(wheel, point, p, &names).ok()?;
        let r = wheel.radius_m();
        let rr: Vec<f64> = s
            .d_torque_nm
            .iter()
            .zip(&s.d_drawbar_n)
            .map(|(t, d)| t / r - d)
            .collect();
        let quad = |g: &[f64]| -> f64 {
            let mut v = 0.0;
            for (a, &i) in idx.iter().enumerate() {
                for (b, &j) in idx.iter().enumerate() {
                    v += g[a] * self.covariance[i][j] * g[b];
                }
            }
            v.max(0.0)
        };
        Some([
            quad(&s.d_sinkage_m),
            quad(&s.d_drawbar_n),
            quad(&s.d_torque_nm),
            quad(&rr),
        ])
    }

    /// (lo, hi) of a value with its parameter variance and scatter (None without a scatter).
    fn band(&self, value: f64, param_var: f64, sd: Option<f64>) -> Option<(f64, f64)> {
        let half = self.z * (param_var + sd? * sd?).sqrt();
        half.is_finite().then_some((value - half, value + half))
    }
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
    if !(s.level > 0.0 && s.level < 1.0) {
        return Err(WorkflowError::Invalid {
            path: s.model.clone(),
            what: format!(
                "--level {}: expected a level between 0 and 1 (e.g. 0.95)",
                s.level
            ),
        });
    }
    let (file, mut models) = crate::model_file::read_model(&s.model)?;
    let gravity = match s.gravity_m_s2 {
        Some(g) => {
            models = file
                .build_at_gravity(Some(g))
                .map_err(|e| WorkflowError::Invalid {
                    path: s.model.clone(),
                    what: format!("--gravity {g}: {e}"),
                })?;
            Some(gravity_words(&file, g))
        }
        None => None,
    };
    // A soil that is valid but implausible (kphi in kN, K in mm, φ of 5°) is a mistake: every
    // point would come out infeasible or meaningless.
    for (state, soil) in &file.soils {
        if let Some(why) = soil.implausible() {
            return Err(WorkflowError::Invalid {
                path: s.model.clone(),
                what: format!("soils.{state}: {why}"),
            });
        }
    }
    let intervals = Intervals::of(&file, s.level);
    let (pieces, source) = match &s.points {
        PointsSource::File(p) => (Pieces::File(PointsFile::open(p, &models, CHUNK_BYTES)?), p),
        PointsSource::Catalog { dir, batches } => {
            let (headers, rows) = read_catalog(dir, batches, &models)?;
            (Pieces::Read { headers, rows }, dir)
        }
    };
    // Under another gravity a point's load is compared with the fit's loads as the load that
    // presses as hard at the gravity the fit was made at (W·g_measured/g).
    let load_factor = match s.gravity_m_s2 {
        Some(g) => {
            file.measured_gravity_m_s2()
                .unwrap_or(soilbin_model::EARTH_GRAVITY_M_S2)
                / g
        }
        None => 1.0,
    };
    let predictor = Predictor {
        models: &models,
        intervals: intervals.as_ref(),
        fit: file.fit.as_ref(),
        load_factor,
        source: source.display().to_string(),
    };
    let done = write_predictions(&s.out, &pieces, &predictor)?;
    Ok(PredictRun {
        rows: done.rows,
        failed: done.failed,
        catalog: matches!(s.points, PointsSource::Catalog { .. }),
        intervals: intervals.map(|i| match s.gravity_m_s2 {
            // The fit's covariance and scatter were measured at its own gravity.
            Some(_) => format!(
                "{} (the fit's, at the gravity its runs were taken at: not rescaled to --gravity)",
                i.basis
            ),
            None => i.basis,
        }),
        gravity,
        extrapolated: done.extrapolated,
    })
}

/// What predicting at gravity `g` rests on, per soil form.
pub(crate) fn gravity_words(file: &ModelFile, g: f64) -> String {
    let measured = file
        .measured_gravity_m_s2()
        .unwrap_or(soilbin_model::EARTH_GRAVITY_M_S2);
    let n = |x: f64| crate::table::short(x, 4);
    let mut parts = Vec::new();
    for (state, soil) in &file.soils {
        parts.push(match soil {
            soilbin_model::SoilSpec::Reece(r) => format!(
                "{state} soil (Reece's form): γ = ρ·g = {} N/m³",
                n(r.density_kg_m3 * g)
            ),
            soilbin_model::SoilSpec::Bekker(_) => format!(
                "{state} soil (Bekker's form) converted by assumption: kc held, kphi and bulldozing's unit weight scaled by g/g_measured = {}",
                n(g / measured)
            ),
        });
    }
    format!(
        "{} m/s² (the soil was measured at {} m/s²); {}; load_sinkage's reference load scaled by the same ratio; correction factors, if any, as fitted",
        n(g),
        n(measured),
        parts.join("; ")
    )
}

/// Where a point lies outside the operating points of the fit's runs in its soil state, in
/// words (None: inside, or the record has no ranges). A state the fit had no runs in is
/// outside by itself. A speed outside the data under a fitted speed effect says so: the rate
/// law is then extrapolated.
fn extrapolation(
    rec: &FitRecord,
    state: SoilState,
    p: &OperatingPoint,
    load_factor: f64,
) -> Option<String> {
    if rec.ranges.is_empty() {
        return None;
    }
    let Some(range) = rec.ranges.iter().find(|r| r.soil_state == state) else {
        return Some(format!("the fit has no runs in {state} soil"));
    };
    let out = range.outside(p.load_n() * load_factor, p.slip(), p.speed_m_s());
    if out.is_empty() {
        return None;
    }
    let speed_effect = rec.effects.iter().any(|e| e == "speed");
    let words: Vec<String> = out
        .iter()
        .map(|&(name, v, [lo, hi])| {
            let (what, f, unit) = match name {
                "load_N" if load_factor != 1.0 => ("load at the fit's gravity", 1.0, " N"),
                "load_N" => ("load", 1.0, " N"),
                "speed_m_s" => ("speed", 1e3, " mm/s"),
                _ => ("slip", 1.0, ""),
            };
            let n = |x: f64| crate::table::short(x * f, 3);
            let note = if name == "speed_m_s" && speed_effect {
                " (the speed effect is extrapolated)"
            } else {
                ""
            };
            if n(lo) == n(hi) {
                format!(
                    "{what} {}{unit} where the fit's runs all had {}{unit}{note}",
                    n(v),
                    n(lo)
                )
            } else {
                format!(
                    "{what} {}{unit} outside the fit's {} to {}{unit}{note}",
                    n(v),
                    n(lo),
                    n(hi)
                )
            }
        })
        .collect();
    Some(words.join(", "))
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

/// What every row of a points file is read against: the columns found in its header.
struct Columns<'a> {
    path: &'a Path,
    models: &'a ModelSet,
    /// The column of each of [`POINT_COLUMNS`].
    index: [usize; POINT_COLUMNS.len()],
    /// The column of `lug_thickness_m`, if any.
    thickness: Option<usize>,
    /// Cells per row (the header's).
    width: usize,
}

/// Bytes of a points file's body per piece read in parallel.
const CHUNK_BYTES: usize = 64 * 1024;

/// Read and validate a points file: the header first, then the rows in pieces of whole lines
/// in parallel (one piece when a quoted cell could hold a line break), each cell trimmed as
/// `csv::Trim::All` trims it; the first refusal in file order is the one returned.
pub fn read_points(path: &Path, models: &ModelSet) -> Result<(Vec<String>, Vec<Rows>)> {
    read_points_in(path, models, CHUNK_BYTES)
}

/// [`read_points`] in pieces of about `chunk_bytes` (0: the header's reader reads on, one piece).
fn read_points_in(
    path: &Path,
    models: &ModelSet,
    chunk_bytes: usize,
) -> Result<(Vec<String>, Vec<Rows>)> {
    let file = PointsFile::open(path, models, chunk_bytes)?;
    let parsed: Vec<Result<Rows>> = (0..file.len())
        .into_par_iter()
        .map(|i| file.parse(i))
        .collect();
    let rows = parsed.into_iter().collect::<Result<Vec<_>>>()?;
    if rows.iter().all(Rows::is_empty) {
        return Err(file.no_points());
    }
    Ok((file.headers, rows))
}

/// A points file read whole and its header checked, its body in pieces of whole lines that
/// each parse on their own ([`PointsFile::parse`]): all at once in parallel ([`read_points`]),
/// or each as the first step of its piece's prediction ([`run`]).
struct PointsFile<'a> {
    bytes: Vec<u8>,
    headers: Vec<String>,
    columns: Columns<'a>,
    /// Each piece's bytes and the lines before it; None: one piece, the whole file read on
    /// from the header (a quoted cell may hold a line break).
    pieces: Option<Vec<(std::ops::Range<usize>, usize)>>,
}

impl<'a> PointsFile<'a> {
    /// The file read and its header checked; pieces of about `chunk_bytes` (0: one piece).
    fn open(path: &'a Path, models: &'a ModelSet, chunk_bytes: usize) -> Result<PointsFile<'a>> {
        let mut file = std::fs::File::open(path).map_err(|source| WorkflowError::Read {
            path: path.into(),
            source,
        })?;
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut file, &mut bytes)
            .map_err(|e| csv_error(path, &csv::Error::from(e)))?;
        // Flexible, as the pieces' readers are: a row of the wrong width is refused by
        // `read_rows` with its own line, not by csv with csv's.
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(&bytes[..]);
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
            .chain(&INTERVAL_COLUMNS)
            .chain(&CORRECTED_INTERVAL_COLUMNS)
            .find(|p| headers.iter().any(|h| h == **p))
        {
            return Err(line_err(
                1,
                format!("column {p} is an output of predict; remove it from the points"),
            ));
        }
        let columns = Columns {
            path,
            models,
            index,
            thickness,
            width: headers.len(),
        };
        // Where the header's reader stands: where it would start reading the first row.
        let body_start = usize::try_from(reader.position().byte())
            .unwrap_or(bytes.len())
            .min(bytes.len());
        let body = &bytes[body_start..];
        let pieces = (chunk_bytes > 0)
            .then(|| body_chunks(body, chunk_bytes))
            .flatten()
            .map(|chunks| {
                let mut lines = newlines(&bytes[..body_start]);
                let mut start = body_start;
                chunks
                    .iter()
                    .map(|chunk| {
                        let piece = (start..start + chunk.len(), lines);
                        start += chunk.len();
                        lines += newlines(chunk);
                        piece
                    })
                    .collect()
            });
        let headers = headers.iter().map(String::from).collect();
        Ok(PointsFile {
            bytes,
            headers,
            columns,
            pieces,
        })
    }

    /// Pieces.
    fn len(&self) -> usize {
        self.pieces.as_ref().map_or(1, Vec::len)
    }

    /// The rows of piece `i`, each resolved into a point, or the first refusal among them.
    fn parse(&self, i: usize) -> Result<Rows> {
        let c = &self.columns;
        match self.pieces.as_ref().and_then(|p| p.get(i)) {
            Some((range, lines)) => {
                let chunk = &self.bytes[range.clone()];
                if let Some(rows) = read_plain_rows(chunk, *lines, c) {
                    return rows;
                }
                let mut r = csv::ReaderBuilder::new()
                    .has_headers(false)
                    .flexible(true)
                    .from_reader(chunk);
                read_rows(&mut r, chunk, *lines, c)
            }
            None => {
                let mut r = csv::ReaderBuilder::new()
                    .trim(csv::Trim::All)
                    .flexible(true)
                    .from_reader(&self.bytes[..]);
                r.headers().map_err(|e| csv_error(c.path, &e))?;
                read_rows(&mut r, &self.bytes, 0, c)
            }
        }
    }

    /// The refusal of a file whose pieces hold no row.
    fn no_points(&self) -> WorkflowError {
        WorkflowError::Invalid {
            path: self.columns.path.into(),
            what: "no points: expected at least one row after the header".into(),
        }
    }
}

/// Newlines in `bytes` (csv counts lines by them).
fn newlines(bytes: &[u8]) -> usize {
    soilbin_formats::count_newlines(bytes)
}

/// `body` in pieces of about `size` bytes, or None when a piece could not be read on its own
/// as it reads in the whole file: a quote (a quoted cell may hold a line break) or a piece
/// starting with a byte-order mark, which a CSV reader skips only at the start of its input.
///
/// Each piece ends where a CSV reader of the whole file stands after a row, so that a reader of
/// the piece after it reads the same records: after the LF of a non-blank line, or before it
/// when a CR precedes it (csv stops a CRLF row at its CR). Lines are counted from the bytes
/// ([`LineCounter`]).
fn body_chunks(body: &[u8], size: usize) -> Option<Vec<&[u8]>> {
    if body.contains(&b'"') {
        return None;
    }
    let blank = |b: u8| b == b'\r' || b == b'\n';
    let mut chunks = Vec::with_capacity(body.len() / size.max(1) + 1);
    let mut start = 0;
    let mut from = size.max(1);
    while from < body.len() {
        let Some(i) = body[from..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|i| from + i)
        else {
            break;
        };
        from = i + 1;
        let cut = match i.checked_sub(1).map(|j| body[j]) {
            Some(b'\r') if i >= 2 && !blank(body[i - 2]) => i,
            Some(b) if !blank(b) => i + 1,
            _ => continue,
        };
        if cut <= start {
            continue;
        }
        chunks.push(&body[start..cut]);
        start = cut;
        from = cut + size.max(1);
    }
    chunks.push(&body[start..]);
    if chunks
        .iter()
        .skip(1)
        .any(|c| c.starts_with(b"\xEF\xBB\xBF"))
        || body.starts_with(b"\xEF\xBB\xBF")
    {
        return None;
    }
    Some(chunks)
}

/// The line of each record, counted from the bytes: csv's own line number is where its read
/// starts, which is before the blank lines ahead of a record and, after a CRLF row, before its
/// LF, so it names the line above. `src` is the reader's input and `offset` the lines before
/// it; records come in increasing byte order, so the count runs on from the last one.
struct LineCounter<'a> {
    src: &'a [u8],
    offset: usize,
    at: usize,
    newlines: usize,
}

impl LineCounter<'_> {
    /// The 1-based line of the record whose read starts at byte `start` of `src`: the first
    /// byte at or after it that is not a line break.
    fn line(&mut self, start: usize) -> usize {
        let mut first = start.min(self.src.len());
        while first < self.src.len() && matches!(self.src[first], b'\r' | b'\n') {
            first += 1;
        }
        if first >= self.at {
            self.newlines += newlines(&self.src[self.at..first]);
        } else {
            self.newlines = newlines(&self.src[..first]);
        }
        self.at = first;
        self.offset + self.newlines + 1
    }
}

/// Every record `reader` gives, each resolved into a point; `src` is the reader's input (the
/// whole file, or one piece of its body) and `offset` the number of lines before it.
fn read_rows<R: std::io::Read>(
    reader: &mut csv::Reader<R>,
    src: &[u8],
    offset: usize,
    c: &Columns<'_>,
) -> Result<Rows> {
    let mut rows = rows_for(src, c);
    let mut bytes = csv::ByteRecord::new();
    let mut state_text = String::new();
    let mut lines = LineCounter {
        src,
        offset,
        at: 0,
        newlines: 0,
    };
    loop {
        let more = reader
            .read_byte_record(&mut bytes)
            .map_err(|e| csv_error(c.path, &e))?;
        if !more {
            break;
        }
        let start = bytes
            .position()
            .map_or(0, |p| usize::try_from(p.byte()).unwrap_or(usize::MAX));
        let line = lines.line(start);
        if bytes.len() != c.width {
            return Err(width_error(c, line, bytes.len()));
        }
        let record = match csv::StringRecord::from_byte_record(bytes) {
            Ok(r) => r,
            Err(e) => {
                return Err(WorkflowError::Line {
                    path: c.path.into(),
                    line,
                    what: format!("invalid UTF-8 in field {}", e.utf8_error().field() + 1),
                });
            }
        };
        push_row(&mut rows, line, record.iter(), c, &mut state_text)?;
        bytes = record.into_byte_record();
    }
    Ok(rows)
}

/// The rows of a piece with no quote and no CR, when it is UTF-8: its records are then its
/// non-empty lines split at each comma, exactly as csv reads them (csv skips empty lines, and
/// without quotes a comma always separates and a LF always ends a record), so they are read
/// without csv's per-byte state machine. None for any other piece: csv reads it
/// ([`read_rows`]), with its messages.
fn read_plain_rows(src: &[u8], offset: usize, c: &Columns<'_>) -> Option<Result<Rows>> {
    if src.contains(&b'\r') || src.contains(&b'"') {
        return None;
    }
    let text = std::str::from_utf8(src).ok()?;
    let mut rows = rows_for(src, c);
    let mut state_text = String::new();
    let mut line = offset;
    for record in text.split('\n') {
        line += 1;
        if record.is_empty() {
            continue;
        }
        let width = record.bytes().filter(|&b| b == b',').count() + 1;
        if width != c.width {
            return Some(Err(width_error(c, line, width)));
        }
        if let Err(e) = push_row(&mut rows, line, Commas(Some(record)), c, &mut state_text) {
            return Some(Err(e));
        }
    }
    Some(Ok(rows))
}

/// The cells of an unquoted record, split at each comma (a byte loop: `str::split` searches
/// for a char with memchr and a compare, slow on cells of a few bytes).
struct Commas<'a>(Option<&'a str>);

impl<'a> Iterator for Commas<'a> {
    type Item = &'a str;
    #[inline]
    fn next(&mut self) -> Option<&'a str> {
        let rest = self.0?;
        match rest.bytes().position(|b| b == b',') {
            Some(i) => {
                self.0 = rest.get(i + 1..);
                rest.get(..i)
            }
            None => {
                self.0 = None;
                Some(rest)
            }
        }
    }
}

/// Rows sized for every line of `src` at once: growing by doubling copied each piece's rows
/// several times. A record of `width` cells takes at least `width` bytes with its line end
/// (its commas), so blank lines (skipped) cannot make the reservation outgrow the bytes.
fn rows_for(src: &[u8], c: &Columns<'_>) -> Rows {
    let lines_here = (newlines(src) + 1).min(src.len() / c.width.max(1) + 1);
    Rows {
        cells: String::with_capacity(src.len()),
        ends: Vec::with_capacity(lines_here * c.width),
        width: c.width,
        places: Vec::with_capacity(lines_here),
        points: Vec::with_capacity(lines_here),
    }
}

/// The refusal of a record of `found` cells on `line`.
fn width_error(c: &Columns<'_>, line: usize, found: usize) -> WorkflowError {
    WorkflowError::Line {
        path: c.path.into(),
        line,
        what: format!(
            "expected {} cells as in the header, found {}",
            c.width, found
        ),
    }
}

/// One record's `cells` (as many as the header has) into `rows`: each cell trimmed once, the
/// point read from there.
#[inline]
fn push_row<'r>(
    rows: &mut Rows,
    line: usize,
    cells: impl Iterator<Item = &'r str>,
    c: &Columns<'_>,
    state_text: &mut String,
) -> Result<()> {
    let (base, first) = (rows.cells.len(), rows.ends.len());
    for cell in cells {
        // Most cells have nothing to trim: their first and last bytes are ASCII and not white
        // space as `str::trim` means it (`char::is_whitespace`, which, unlike
        // `u8::is_ascii_whitespace`, includes the vertical tab).
        let plain =
            |b: Option<&u8>| b.is_some_and(|&b| b.is_ascii() && !char::from(b).is_whitespace());
        let bytes = cell.as_bytes();
        let cell = if plain(bytes.first()) && plain(bytes.last()) {
            cell
        } else {
            cell.trim()
        };
        rows.cells.push_str(cell);
        rows.ends.push(rows.cells.len());
    }
    let (cells, ends) = (&rows.cells, &rows.ends[first..]);
    let raw = |i: usize| -> &str {
        let Some(&end) = ends.get(i) else {
            return "";
        };
        let start = i.checked_sub(1).map_or(base, |j| ends[j]);
        &cells[start..end]
    };
    let point = resolve_row(line, &raw, c, state_text)?;
    rows.places.push(Place::Line(line));
    rows.points.push(Ok(point));
    Ok(())
}

/// A cell's number, if it is a finite one.
fn finite(text: &str) -> Option<f64> {
    // A plain decimal reads to the double std's parse gives (soilbin_formats::plain_decimal);
    // anything else (an exponent, a sign, `inf`) goes through std.
    if let Some((v, used)) = soilbin_formats::plain_decimal(text.as_bytes())
        && used == text.len()
    {
        return Some(v);
    }
    text.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// One row of a points file to (SoilState, Wheel, OperatingPoint); `raw(i)` is the trimmed
/// cell of column `i` ("" past the row's end).
fn resolve_row<'r>(
    line: usize,
    raw: &dyn Fn(usize) -> &'r str,
    c: &Columns<'_>,
    state_text: &mut String,
) -> Result<(SoilState, Wheel, OperatingPoint)> {
    let cell = |k: usize| -> &str { raw(c.index[k]) };
    let at = |k: usize, what: String| WorkflowError::Cell {
        path: c.path.into(),
        line,
        column: c.index[k] + 1,
        name: POINT_COLUMNS[k].to_string(),
        what,
    };
    let number = |k: usize| -> Result<f64> {
        let text = cell(k);
        finite(text).ok_or_else(|| at(k, format!("expected a number, found {text:?}")))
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
        path: c.path.into(),
        line,
        column: c.thickness.unwrap_or(0) + 1,
        name: OPTIONAL_POINT_COLUMNS[0].to_string(),
        what,
    };
    let lug_thickness_m = match c.thickness.map(raw) {
        None | Some("") => 0.0,
        Some(text) => match finite(text) {
            Some(v) => v,
            None => return Err(thickness_cell(format!("expected a number, found {text:?}"))),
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
        // The caller's buffer, so a row costs no allocation.
        soil_state: {
            let mut t = std::mem::take(state_text);
            t.clear();
            t.push_str(cell(6));
            t
        },
        load_n,
        slip,
        speed_m_s: speed_mm_s / 1000.0,
    };
    let resolved = spec.resolve();
    *state_text = spec.soil_state;
    let (state, wheel, point) = resolved.map_err(|e| {
        if e.field == "lug_thickness_m" && c.thickness.is_some() {
            return thickness_cell(e.source.to_string());
        }
        at(column_of_field(e.field), e.source.to_string())
    })?;
    if c.models.get(state).is_none() {
        return Err(at(6, state_missing(c.models, state)));
    }
    Ok((state, wheel, point))
}

/// Every run of the selected batches, at its measured load, slip and speed.
pub fn read_catalog(
    catalog: &Path,
    batches: &[String],
    models: &ModelSet,
) -> Result<(Vec<String>, Vec<Rows>)> {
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
    let mut rows = Rows::new(CATALOG_COLUMNS.len());
    for t in &data.trials {
        let point = match t.point_spec() {
            None => Err("no measured slip or speed: no operating point".to_string()),
            Some(spec) => spec
                .resolve()
                .map_err(|e| format!("not an operating point of the model: {e}")),
        };
        let cells = [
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
        rows.push(
            cells.iter().map(String::as_str),
            Place::Run {
                batch: t.batch.clone(),
                trial: t.trial_id.clone(),
            },
            point,
        );
    }
    Ok((
        CATALOG_COLUMNS.iter().map(|c| c.to_string()).collect(),
        vec![rows],
    ))
}

/// The solves of `rows` in row order (`solve_batch` across cores): none for a row without a
/// point or without a model of its state.
fn solve_rows(rows: &Rows, models: &ModelSet) -> Vec<Option<Solve>> {
    let jobs: Vec<Job> = rows
        .points
        .iter()
        .filter_map(|p| p.as_ref().ok())
        .filter_map(|(state, wheel, point)| {
            models.get(*state).map(|model| Job {
                model,
                wheel: *wheel,
                point: *point,
            })
        })
        .collect();
    let mut solved = solve_batch(&jobs).into_iter();
    rows.points
        .iter()
        .map(|p| match p {
            Ok((state, _, _)) if models.get(*state).is_some() => solved.next(),
            _ => None,
        })
        .collect()
}

/// Where the rows to predict come from, in pieces.
enum Pieces<'a> {
    /// A points file, each piece parsed by the worker that predicts it.
    File(PointsFile<'a>),
    /// Rows read already (a catalog's runs).
    Read {
        headers: Vec<String>,
        rows: Vec<Rows>,
    },
}

impl Pieces<'_> {
    fn headers(&self) -> &[String] {
        match self {
            Pieces::File(f) => &f.headers,
            Pieces::Read { headers, .. } => headers,
        }
    }

    fn len(&self) -> usize {
        match self {
            Pieces::File(f) => f.len(),
            Pieces::Read { rows, .. } => rows.len(),
        }
    }

    /// Piece `i`'s rows, or the first refusal among them.
    fn rows(&self, i: usize) -> Result<std::borrow::Cow<'_, Rows>> {
        match self {
            Pieces::File(f) => f.parse(i).map(std::borrow::Cow::Owned),
            Pieces::Read { rows, .. } => Ok(std::borrow::Cow::Borrowed(&rows[i])),
        }
    }
}

/// What predicting a piece of rows needs beyond the rows.
struct Predictor<'a> {
    models: &'a ModelSet,
    intervals: Option<&'a Intervals>,
    fit: Option<&'a FitRecord>,
    /// The factor taking a point's load to the fit's gravity ([`extrapolation`]).
    load_factor: f64,
    /// The points' file or catalog, as messages name it.
    source: String,
}

/// A piece predicted: its PRED.csv records, its rows, and what is said of them.
#[derive(Debug, Default)]
struct Predicted {
    text: Vec<u8>,
    rows: usize,
    /// Rows without a converged prediction: where and why.
    failed: Vec<String>,
    /// Rows outside the fit's covariates: where and how.
    extrapolated: Vec<String>,
}

impl Predictor<'_> {
    /// `rows` solved (`solve_batch`) and formatted, and their failures and extrapolations named.
    fn piece(&self, rows: &Rows) -> Predicted {
        let solves = solve_rows(rows, self.models);
        let text = format_rows(rows, &solves, self.models, self.intervals);
        let mut failed = Vec::new();
        for ((place, point), solve) in rows.places.iter().zip(&rows.points).zip(&solves) {
            match (solve, point) {
                (Some(Solve::Converged(_)), _) => {}
                (Some(st), _) => failed.push(format!("{}: {place}: {st}", self.source)),
                (None, Err(why)) => failed.push(format!("{}: {place}: {why}", self.source)),
                (None, Ok(_)) => {}
            }
        }
        let extrapolated = match self.fit {
            Some(rec) => rows
                .places
                .iter()
                .zip(&rows.points)
                .filter_map(|(place, point)| {
                    let (state, _, p) = point.as_ref().ok()?;
                    let why = extrapolation(rec, *state, p, self.load_factor)?;
                    Some(format!("{}: {place}: {why}", self.source))
                })
                .collect(),
            None => Vec::new(),
        };
        Predicted {
            text,
            rows: rows.len(),
            failed,
            extrapolated,
        }
    }
}

/// PRED.csv, written once, atomically, as a pipeline: the header, then every piece in order as
/// soon as it and those before it are done, while the workers (one per core, each taking the
/// next piece in file order) parse, solve and format the pieces after it, and the file is
/// synced ahead ([`output::write_atomic`]). A refusal in the points (the first in file order)
/// writes nothing: the workers stop taking pieces past it and the temporary file is removed.
fn write_predictions(out: &Path, pieces: &Pieces<'_>, p: &Predictor<'_>) -> Result<Predicted> {
    let head = header_record(out, pieces.headers(), p)?;
    let mut refused: Option<WorkflowError> = None;
    let mut done = Predicted::default();
    let written = output::write_atomic(out, |w| {
        write_pieces(w, &head, pieces, p, &mut refused, &mut done)
    });
    match (refused, written) {
        (Some(e), _) => Err(e),
        (None, Err(e)) => Err(e.into()),
        (None, Ok(())) => Ok(done),
    }
}

/// The header `head`, then every piece predicted, in order, into `w`; what was predicted into
/// `done`. The points' first refusal (in file order) goes into `refused`, and the write then
/// fails, so that nothing is kept. A write that fails (a full disk) stops the writing, not
/// the reading: the points' first refusal, if there is one, is still what is reported, as when
/// they were read before anything was written.
fn write_pieces(
    w: &mut dyn std::io::Write,
    head: &[u8],
    pieces: &Pieces<'_>,
    p: &Predictor<'_>,
    refused: &mut Option<WorkflowError>,
    done: &mut Predicted,
) -> std::result::Result<(), output::WriteError> {
    use std::ops::ControlFlow;
    let n = pieces.len();
    w.write_all(head)?;
    let mut write_failed: Option<output::WriteError> = None;
    let sunk = soilbin_ingest::in_order(
        n,
        soilbin_ingest::Workers::Pool,
        |i| pieces.rows(i).map(|rows| p.piece(&rows)),
        |_, piece| match piece {
            Ok(piece) => {
                if write_failed.is_none()
                    && let Err(e) = w.write_all(&piece.text)
                {
                    write_failed = Some(e.into());
                }
                done.rows += piece.rows;
                done.failed.extend(piece.failed);
                done.extrapolated.extend(piece.extrapolated);
                ControlFlow::Continue(())
            }
            Err(e) => {
                *refused = Some(e);
                ControlFlow::Break(())
            }
        },
    );
    if refused.is_some() {
        return Err("the points were refused".into());
    }
    match sunk {
        Err(soilbin_ingest::WorkerPanicked) => {
            return Err("a worker panicked while predicting".into());
        }
        Ok(k) if k != n => return Err("a worker stopped before predicting its piece".into()),
        Ok(_) => {}
    }
    if let Some(e) = write_failed {
        return Err(e);
    }
    if let (Pieces::File(f), 0) = (pieces, done.rows) {
        *refused = Some(f.no_points());
        return Err("the points were refused".into());
    }
    Ok(())
}

/// PRED.csv's header record: the input's columns, then the predicted ones the model file
/// gives (corrections, intervals), `status` last.
fn header_record(out: &Path, headers: &[String], p: &Predictor<'_>) -> Result<Vec<u8>> {
    let corrections = p.models.corrections();
    let values = PREDICTION_COLUMNS.len() - 1;
    let mut header: Vec<&str> = headers.iter().map(String::as_str).collect();
    header.extend(&PREDICTION_COLUMNS[..values]);
    if corrections.is_some() {
        header.extend(CORRECTED_COLUMNS);
    }
    if p.intervals.is_some() {
        header.extend(INTERVAL_COLUMNS);
        if corrections.is_some() {
            header.extend(CORRECTED_INTERVAL_COLUMNS);
        }
    }
    header.push("status");
    let fail = |e: csv::Error| {
        WorkflowError::Output(OutputError::Write {
            path: out.to_path_buf(),
            source: Box::new(e),
        })
    };
    let mut head = csv::Writer::from_writer(Vec::new());
    head.write_record(&header).map_err(fail)?;
    head.into_inner()
        .map_err(|e| fail(csv::Error::from(e.into_error())))
}

/// The PRED.csv records of `rows` (with their `solves`), header excluded, quoted as one csv
/// writer of the whole file would quote them ([`crate::csv_record`]), into one buffer sized for
/// the whole piece: a row costs no allocation.
fn format_rows(
    rows: &Rows,
    solves: &[Option<Solve>],
    models: &ModelSet,
    intervals: Option<&Intervals>,
) -> Vec<u8> {
    use crate::csv_record::Record;
    let corrections = models.corrections();
    let values = PREDICTION_COLUMNS.len() - 1;
    // The number columns after the echoed cells (a row without a prediction leaves them
    // blank), as `header_record` lists them.
    let mut numbers = values + corrections.map_or(0, |_| CORRECTED_COLUMNS.len());
    if intervals.is_some() {
        numbers += INTERVAL_COLUMNS.len();
        if corrections.is_some() {
            numbers += CORRECTED_INTERVAL_COLUMNS.len();
        }
    }
    // Room for the whole piece at once: the echoed cells, then at most 25 bytes per number
    // column (the longest shortest f64, a sign and a comma) and the status. A guess too
    // small by a little (4× the cells was, by 4 % on plain points) made the buffer double
    // at the end: a copy of the whole piece and twice its memory touched.
    let capacity = rows.cells.len() + rows.len() * (rows.width + 2 + numbers * 25 + 16);
    let mut out = Vec::with_capacity(capacity);
    for (i, (point, solve)) in rows.points.iter().zip(solves).enumerate() {
        let mut w = Record::new(&mut out);
        for c in rows.cells(i) {
            w.field(c.as_bytes());
        }
        match (solve, point) {
            (Some(Solve::Converged(p)), Ok((state, wheel, point))) => {
                for v in [p.sinkage_m, p.drawbar_n, p.torque_nm] {
                    w.number(v);
                }
                match p.efficiency {
                    Some(e) => w.number(e),
                    None => w.field(b""),
                }
                for v in [p.rolling_resistance_n, p.entry_angle_rad, p.theta_v_rad] {
                    w.number(v);
                }
                let corrected = corrections.map(|c| c.apply(*state, wheel, point, p));
                if let Some(k) = &corrected {
                    for v in [
                        k.sinkage_m,
                        k.torque_nm,
                        k.rolling_resistance_n,
                        k.drawbar_n,
                    ] {
                        w.number(v);
                    }
                }
                if let Some(iv) = intervals {
                    let b = models
                        .get(*state)
                        .map(|m| iv.at(m, *state, wheel, point, p, corrected.as_ref()));
                    let cell = |w: &mut Record<'_>, b: Option<(f64, f64)>| match b {
                        Some((lo, hi)) => {
                            w.number(lo);
                            w.number(hi);
                        }
                        None => {
                            w.field(b"");
                            w.field(b"");
                        }
                    };
                    // Columns: the model's in index order, the corrected ones in the
                    // order of CORRECTED_COLUMNS.
                    for q in Quantity::ALL {
                        cell(&mut w, b.and_then(|b| b.model[q.index()]));
                    }
                    if corrected.is_some() {
                        for q in [
                            Quantity::Sinkage,
                            Quantity::Torque,
                            Quantity::RollingResistance,
                            Quantity::Drawbar,
                        ] {
                            let c = b.and_then(|b| b.corrected).and_then(|c| c[q.index()]);
                            cell(&mut w, c);
                        }
                    }
                }
            }
            _ => {
                for _ in 0..numbers {
                    w.field(b"");
                }
            }
        }
        w.field(solve.as_ref().map_or("no_point", Solve::status).as_bytes());
        w.end();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn models() -> ModelSet {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/predict/lunar-model.json");
        crate::model_file::read_model(&path).unwrap().1
    }

    /// Every row's cells, place and point, pieces joined.
    fn flat(rows: &[Rows]) -> Vec<(Vec<String>, Place, RowPoint)> {
        rows.iter()
            .flat_map(|r| {
                (0..r.len()).map(move |i| {
                    (
                        r.cells(i).map(String::from).collect(),
                        r.places[i].clone(),
                        r.points[i].clone(),
                    )
                })
            })
            .collect()
    }

    fn read(
        text: &str,
        chunk: usize,
    ) -> std::result::Result<Vec<(Vec<String>, Place, RowPoint)>, String> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("points.csv");
        std::fs::write(&path, text).unwrap();
        read_points_in(&path, &models(), chunk)
            .map(|(_, rows)| flat(&rows))
            .map_err(|e| e.to_string().replace(&path.display().to_string(), "P"))
    }

    const HEADER: &str = "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s,note";

    fn body(n: usize, eol: &str) -> String {
        let mut s = String::new();
        for i in 0..n {
            let state = if i % 2 == 0 { "natural" } else { " loose " };
            s.push_str(&format!(
                "0.15, 0.11,cylinder,,0,,{state},{},0.{},20,n{i}{eol}",
                20 + i,
                1 + i % 8
            ));
            if i % 7 == 3 {
                s.push_str(eol); // a blank line, which the reader skips but counts
            }
        }
        s
    }

    /// Blank lines are skipped, so they must not size the rows: a file of them and one quoted
    /// row (read as one piece, by csv) reserves no more cell ends than it has bytes.
    #[test]
    fn blank_lines_do_not_size_the_rows() {
        let text = format!(
            "{HEADER}\n{}0.15,0.11,cylinder,,0,,natural,50,0.2,20,\"a, note\"\n",
            "\n".repeat(200_000)
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("points.csv");
        std::fs::write(&path, &text).unwrap();
        let (_, rows) = read_points_in(&path, &models(), CHUNK_BYTES).unwrap();
        assert_eq!(rows.iter().map(Rows::len).sum::<usize>(), 1);
        let width = HEADER.split(',').count();
        for r in &rows {
            assert!(
                r.ends.capacity() <= text.len() + width
                    && r.points.capacity() <= text.len() / width + 1,
                "{} cell ends and {} points reserved for {} bytes",
                r.ends.capacity(),
                r.points.capacity(),
                text.len()
            );
        }
        let cells: Vec<&str> = rows.iter().flat_map(|r| r.cells(0)).collect();
        assert_eq!(cells.last(), Some(&"a, note"));
    }

    #[test]
    fn pieces_read_as_the_whole_file_reads() {
        for eol in ["\n", "\r\n"] {
            let text = format!("\u{feff}{HEADER}{eol}{}", body(300, eol));
            let whole = read(&text, 0).unwrap();
            assert_eq!(whole.len(), 300);
            for chunk in [1, 50, 333, 4096, usize::MAX] {
                let got = read(&text, chunk).unwrap();
                let diff = got.iter().zip(&whole).position(|(a, b)| a != b);
                assert!(
                    got.len() == whole.len() && diff.is_none(),
                    "chunk {chunk}, eol {eol:?}: {:?}",
                    diff.map(|i| (&got[i].1, &whole[i].1))
                );
            }
            // Each row's own line, with either line ending: the header is line 1, row 3 is
            // followed by a blank line (line 6), so row 4 is on line 7.
            assert_eq!(whole[0].1, Place::Line(2), "eol {eol:?}");
            assert_eq!(whole[3].1, Place::Line(5), "eol {eol:?}");
            assert_eq!(whole[4].1, Place::Line(7), "eol {eol:?}");
            assert_eq!(whole[5].1, Place::Line(8), "eol {eol:?}");
            assert_eq!(whole[299].1, Place::Line(2 + 299 + 43), "eol {eol:?}");
            assert_eq!(whole[0].0[1], "0.11", "cells trimmed");
        }
    }

    /// Pieces without a quote or a CR are read without csv ([`read_plain_rows`]): on rows with
    /// what csv and the trimming must agree on (spaces, tabs and a no-break space around cells,
    /// empty cells, blank and all-space lines, a trailing comma, non-ASCII text, a byte that is
    /// not UTF-8), every row and every refusal is what the whole-file csv reader gives.
    #[test]
    fn unquoted_pieces_read_without_csv_as_csv_reads_them() {
        let good = [
            "0.15,0.11,cylinder,,0,,natural,20,0.2,20,x",
            "\t0.15 ,\u{a0}0.11,cylinder,, 0 ,,\u{a0}loose\u{2003},20.5,0.25,20,überrollt",
            "0.15\u{b},\u{c}0.11,cylinder\u{b},,0,,natural\u{b},20,0.2,20,x\u{b}",
            "0.15,0.11,cylinder,0.15,0,,natural,1e2,.5,20,",
            "0.150000000000000001,0.11,drum,0.1,12,0.005,natural,+40,0.3,-0,é",
        ];
        let bad = [
            "0.15,0.11,cylinder,,0,,natural,20,0.2,20,x,",
            "   ",
            "0.15,0.11,cylinder,,0,,natural,20,0.2",
            "0.15,0.11,cylinder,,0,,natural,heavy,0.2,20,x",
            ",,,,,,,,,,",
        ];
        let mut texts: Vec<Vec<u8>> = Vec::new();
        let rows: String = good.iter().map(|r| format!("{r}\n")).collect();
        texts.push(format!("{HEADER}\n{}\n\n{}", body(30, "\n"), rows.repeat(20)).into_bytes());
        for b in bad {
            texts.push(format!("{HEADER}\n{}{b}\n{}", body(30, "\n"), rows).into_bytes());
        }
        let mut not_utf8 = format!("{HEADER}\n{}", body(30, "\n")).into_bytes();
        not_utf8.extend_from_slice(b"0.15,0.11,cylinder,,0,,natural,20,0.2,20,\xff\n");
        texts.push(not_utf8);
        for (k, text) in texts.into_iter().enumerate() {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("points.csv");
            std::fs::write(&path, &text).unwrap();
            let models = models();
            let read = |chunk| {
                read_points_in(&path, &models, chunk)
                    .map(|(_, rows)| flat(&rows))
                    .map_err(|e| e.to_string())
            };
            let whole = read(0);
            if k == 0 {
                // The good rows are read, each cell trimmed as `str::trim` trims (a vertical
                // tab and a no-break space too).
                let rows = whole.as_ref().expect("the good rows");
                assert_eq!(rows.len(), 30 + 20 * good.len());
                let vt = &rows[30 + 2].0;
                assert_eq!(&vt[..3], ["0.15", "0.11", "cylinder"]);
                assert_eq!((vt[6].as_str(), vt[10].as_str()), ("natural", "x"));
                assert_eq!(rows[30 + 1].0[6], "loose");
            }
            for chunk in [1, 64, 4096] {
                assert_eq!(read(chunk), whole, "{}", String::from_utf8_lossy(&text));
            }
            // The pieces of this file are ones the fast path takes (or refuses as csv would).
            let file = PointsFile::open(&path, &models, 64).unwrap();
            let (range, lines) = file.pieces.as_ref().unwrap()[0].clone();
            assert!(read_plain_rows(&file.bytes[range], lines, &file.columns).is_some());
        }
    }

    #[test]
    fn commas_split_as_str_split_does() {
        for s in ["", ",", ",,", "a", "a,", ",a", "a,b,,c", "ü,é,", " a , b "] {
            let ours: Vec<&str> = Commas(Some(s)).collect();
            let std: Vec<&str> = s.split(',').collect();
            assert_eq!(ours, std, "{s:?}");
        }
    }

    #[test]
    fn a_short_row_after_a_crlf_blank_line_is_named_on_its_line_in_every_path() {
        // Row 3 of the body (line 5, after a blank line 4) is one cell short; with a quote in
        // the file the whole-file reader reads the rows.
        for quote in ["", "\"n\""] {
            let text = format!(
                "{HEADER}\r\n0.15,0.11,cylinder,,0,,natural,20,0.2,20,{quote}\r\n0.15,0.11,cylinder,,0,,natural,20,0.2,20,x\r\n\r\n0.15,0.11,cylinder,,0,,natural,20,0.2,20\r\n"
            );
            for chunk in [0, 1, 4096] {
                let e = read(&text, chunk).unwrap_err();
                assert!(
                    e.starts_with("P:5: expected 11 cells as in the header, found 10"),
                    "quote {quote:?}, chunk {chunk}: {e}"
                );
            }
        }
    }

    #[test]
    fn the_first_refusal_in_file_order_wins_whatever_the_pieces() {
        let mut text = format!("{HEADER}\n{}", body(200, "\n"));
        // Two bad rows: a number and a row too short, the number first.
        text.push_str("0.15,0.11,cylinder,,0,,natural,heavy,0.2,20,x\n");
        text.push_str(&body(100, "\n"));
        text.push_str("0.15,0.11,cylinder\n");
        let whole = read(&text, usize::MAX).unwrap_err();
        assert!(
            whole.contains("load_N") && whole.contains("heavy"),
            "{whole}"
        );
        for chunk in [1, 64, 1000] {
            assert_eq!(read(&text, chunk).unwrap_err(), whole, "chunk {chunk}");
        }
        let short = format!("{HEADER}\n{}0.15,0.11,cylinder\n", body(50, "\n"));
        let whole = read(&short, 0).unwrap_err();
        assert!(
            whole.contains("expected 11 cells as in the header, found 3"),
            "{whole}"
        );
        assert_eq!(read(&short, 64).unwrap_err(), whole);
    }

    #[test]
    fn a_quoted_cell_with_a_line_break_is_read_in_one_piece() {
        let text = format!(
            "{HEADER}\n{}0.15,0.11,cylinder,,0,,natural,30,0.1,20,\"two\nlines\"\n{}",
            body(40, "\n"),
            body(40, "\n")
        );
        assert!(body_chunks(text.as_bytes(), 64).is_none());
        let rows = read(&text, 64).unwrap();
        assert_eq!(rows.len(), 81);
        assert_eq!(rows[40].0[10], "two\nlines");
        assert_eq!(rows[41].1, Place::Line(2 + 40 + 6 + 2), "{:?}", rows[41].1);
    }

    /// The pipeline on a file of many pieces: every row in file order, each prediction the
    /// model's own solve as std writes it; a refused row anywhere writes nothing, leaves the
    /// old output and no temporary file, and names the first refused line.
    /// A writer that takes `room` bytes, then fails as a full disk does.
    struct Full {
        room: usize,
    }

    impl std::io::Write for Full {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.room == 0 {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    "no space left on the test's disk",
                ));
            }
            let n = buf.len().min(self.room);
            self.room -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// The disk fills up in the first piece: the reading goes on, so a refusal in a later piece
    /// is still what is reported (the points are wrong whatever the disk), and without one the
    /// disk's error is, after every piece was predicted.
    #[test]
    fn a_full_disk_does_not_hide_a_later_refusal() {
        let dir = tempfile::tempdir().unwrap();
        let mut lines = vec![HEADER.to_string()];
        for i in 0..6000 {
            let state = ["natural", "loose"][i % 2];
            lines.push(format!(
                "0.15,0.11,cylinder,,0,,{state},{},0.{},20,n{i}",
                20 + i % 81,
                1 + i % 6
            ));
        }
        let points = dir.path().join("points.csv");
        let models = models();
        let predictor = Predictor {
            models: &models,
            intervals: None,
            fit: None,
            load_factor: 1.0,
            source: points.display().to_string(),
        };
        let predict = |lines: &[String]| {
            std::fs::write(&points, lines.join("\n")).unwrap();
            let pieces = Pieces::File(PointsFile::open(&points, &models, 4096).unwrap());
            assert!(pieces.len() > 20, "{} pieces", pieces.len());
            let (mut refused, mut done) = (None, Predicted::default());
            let mut disk = Full { room: 3000 };
            let written = write_pieces(
                &mut disk,
                b"header\n",
                &pieces,
                &predictor,
                &mut refused,
                &mut done,
            );
            (
                written.map_err(|e| e.to_string()),
                refused.map(|e| e.to_string()),
                done.rows,
            )
        };
        let (written, refused, rows) = predict(&lines);
        assert_eq!(written, Err("no space left on the test's disk".to_string()));
        assert_eq!((refused, rows), (None, 6000));
        lines[5201] = lines[5201].replacen(",20,n", ",fast,n", 1);
        let (written, refused, _) = predict(&lines);
        assert!(written.is_err());
        let refused = refused.unwrap_or_default();
        assert!(
            refused.contains("points.csv:5202:10") && refused.contains("\"fast\""),
            "{refused}"
        );
    }

    #[test]
    fn many_pieces_are_written_in_order_and_a_refusal_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let mut text = format!("{HEADER}\n");
        for i in 0..6000 {
            let state = ["natural", "loose"][i % 2];
            let (load, slip) = (20 + i % 81, 0.02 + (i % 59) as f64 / 100.0);
            text.push_str(&format!(
                "0.15,0.11,cylinder,,0,,{state},{load},{slip},20,n{i}\n"
            ));
        }
        assert!(text.len() > 4 * CHUNK_BYTES, "{} bytes", text.len());
        let points = dir.path().join("points.csv");
        std::fs::write(&points, &text).unwrap();
        let out = dir.path().join("PRED.csv");
        let model =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/predict/lunar-model.json");
        let settings = PredictSettings {
            model,
            points: PointsSource::File(points.clone()),
            out: out.clone(),
            level: 0.95,
            gravity_m_s2: None,
        };
        let done = run(&settings).unwrap();
        assert_eq!(done.rows, 6000);
        let models = models();
        let rows = flat(&read_points(&points, &models).unwrap().1);
        let mut pred = csv::Reader::from_path(&out).unwrap();
        let header = pred.headers().unwrap().clone();
        let column = |name: &str| header.iter().position(|h| h == name).unwrap();
        let (sinkage, status) = (column("sinkage_m"), column("status"));
        let mut converged = 0;
        let mut n = 0;
        for (record, (cells, _, point)) in pred.records().zip(&rows) {
            let record = record.unwrap();
            assert_eq!(record.iter().take(11).collect::<Vec<_>>(), *cells);
            let (state, wheel, point) = point.as_ref().unwrap();
            let solve = models.get(*state).unwrap().solve(wheel, point);
            assert_eq!(&record[status], solve.status().to_string(), "{cells:?}");
            if let Solve::Converged(p) = solve {
                assert_eq!(&record[sinkage], p.sinkage_m.to_string(), "{cells:?}");
                converged += 1;
            }
            n += 1;
        }
        assert_eq!(n, 6000);
        assert!(converged > 5000, "{converged} converged");
        // Two refused rows in later pieces: the first in file order is named, nothing written.
        let before = std::fs::read(&out).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        for (k, why) in [(5200, "fast"), (3100, "slow")] {
            lines[k] = lines[k].replacen(",20,n", &format!(",{why},n"), 1);
        }
        std::fs::write(&points, lines.join("\n")).unwrap();
        let e = run(&settings).unwrap_err().to_string();
        assert!(
            e.contains("points.csv:3101:10") && e.contains("\"slow\""),
            "{e}"
        );
        assert_eq!(std::fs::read(&out).unwrap(), before);
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }
}
