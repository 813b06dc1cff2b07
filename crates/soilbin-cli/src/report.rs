//! `soilbin report --catalog DIR [--batch NAME...] [--fit FIT.json] [--discovery DIR] --out DIR`.
//!
//! Resolve the flags (open the catalog, load the runs, read the fit and the discovery), fill a
//! `soilbin_report::ReportInput` from them — every prediction through `soilbin_model`'s one
//! solver — render it, and write the report folder, each file through a temporary file renamed
//! into place.

use anyhow::{Context, Result, bail};
use soilbin_fit::pipeline::{FitOptions, fit_all};
use soilbin_fit::{LmOptions, PlateData, ShearData, fit_plate, fit_shear};
use soilbin_ingest::TrialSummary;
use soilbin_ingest::catalog::{CatalogData, CatalogReader};
use soilbin_model::{
    Corrections, Job, Lugs, Model, ModelFile, ModelSet, OperatingPoint, Prediction, ShapeKind,
    Soil, SoilParams, SoilState, Solve, Stress, Wheel, solve_batch, tractive_efficiency,
};
use soilbin_report::{
    BatchProvenance, CoefficientRow, Discovery, DiscoveryStep, EffectResiduals, FileRow,
    FitSummary, ModelKind, Quantities, Report, ReportInput, RunRow, SensitivityRow, SlipCurve,
    StressProfile, StressStudy, StressVariation, TimeSeries, WheelRow,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Flags of `soilbin report`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Inputs: the catalog's trials (load in N, measured slip, carriage speed in mm/s, \
steady sinkage in m, drawbar pull in N, torque in N·m, logged samples of one lugged run), plate \
tests (sinkage in m, pressure in Pa) and shear tests (stresses in Pa, displacement in m); FIT.json \
from `soilbin fit` (without it the report fits first, as `soilbin fit` with its defaults); \
DIR/discovery.json from `soilbin discover`.\n\n\
Writes into --out: report.pdf, report.html (figures inline, no network), summary.json \
(schemas/report-summary.schema.json) and figures/*.svg.\n\n\
Example:\n  soilbin ingest datasets/2011-05-natural datasets/2011-06-loose --catalog cat\n  \
soilbin discover --catalog cat --out disc\n  \
soilbin report --catalog cat --discovery disc --out reports/cat"
)]
pub struct Args {
    /// Catalog folder (from `soilbin ingest`).
    #[arg(long)]
    pub catalog: PathBuf,
    /// Only these batches (repeatable; default: every batch of the catalog).
    #[arg(long = "batch")]
    pub batches: Vec<String>,
    /// Fitted model file (JSON, schemas/model.schema.json) for the corrected predictions.
    #[arg(long)]
    pub fit: Option<PathBuf>,
    /// Discovery folder holding discovery.json (from `soilbin discover`).
    #[arg(long)]
    pub discovery: Option<PathBuf>,
    /// Output folder: report.pdf, report.html, summary.json, figures/*.svg.
    #[arg(long)]
    pub out: PathBuf,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
}

/// What a report is made from, resolved and validated.
pub struct Sources {
    pub reader: CatalogReader,
    pub data: CatalogData,
    /// The fitted model file (models per soil state, corrections, fit record) and where it
    /// came from.
    pub fit: Option<(ModelFile, String)>,
    /// The discovery steps, and the coefficients and statistics of its final model.
    pub discovery: Option<(Discovery, Vec<CoefficientRow>, Vec<FitSummary>)>,
    pub notes: Vec<String>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let sources = resolve(&args)?;
    let input = build_input(&sources, &title_of(&sources.data))?;
    let report = soilbin_report::render(&input).context("cannot render the report")?;
    write_report(&args.out, &report)?;
    if !args.quiet {
        print_summary(&args.out, &report, t0.elapsed());
    }
    Ok(ExitCode::SUCCESS)
}

pub fn title_of(data: &CatalogData) -> String {
    let names: Vec<&str> = data.batches.iter().map(|b| b.name.as_str()).collect();
    format!("soilbin report: {}", names.join(", "))
}

pub fn print_summary(out: &Path, report: &Report, elapsed: std::time::Duration) {
    println!(
        "report: {} runs, {} figures, {} pages in {:.1} s -> {}",
        report.summary.runs,
        report.figures.len(),
        report.summary.pages,
        elapsed.as_secs_f64(),
        out.join("report.pdf").display()
    );
    for n in &report.summary.notes {
        println!("  note: {n}");
    }
}

fn resolve(args: &Args) -> Result<Sources> {
    // Before the fit the report may run: writing inside the catalog could replace its files.
    crate::output::refuse_inside("--out", &args.out, "--catalog", &args.catalog)?;
    let reader = CatalogReader::open(&args.catalog)
        .with_context(|| format!("cannot open catalog {}", args.catalog.display()))?;
    let data = reader
        .load(&args.batches)
        .with_context(|| format!("cannot read catalog {}", args.catalog.display()))?;
    if data.trials.is_empty() {
        bail!(
            "catalog {} holds no runs for the selected batches",
            args.catalog.display()
        );
    }
    let mut notes = Vec::new();
    let fit = match &args.fit {
        Some(p) => Some((read_fit(p)?, format!("the fitted model {}", p.display()))),
        None => {
            if !args.quiet {
                println!("fitting (no --fit given; as `soilbin fit` with its defaults) ...");
            }
            Some(fit_catalog(&data)?)
        }
    };
    let discovery = match &args.discovery {
        Some(dir) => Some(read_discovery(&dir.join("discovery.json"), &data)?),
        None => {
            notes.push("No --discovery given: the discovery section is left out.".to_string());
            None
        }
    };
    Ok(Sources {
        reader,
        data,
        fit,
        discovery,
        notes,
    })
}

/// Read a fit file (a model file, schemas/model.schema.json) and check that it builds.
fn read_fit(path: &Path) -> Result<ModelFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let file: ModelFile =
        serde_json::from_str(&text).with_context(|| format!("{}", path.display()))?;
    file.build()
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(file)
}

/// Fit the catalog's runs as `soilbin fit` does with its defaults (every identifiable effect,
/// correction factors, no bootstrap): one `soilbin_fit::fit_all`.
pub fn fit_catalog(data: &CatalogData) -> Result<(ModelFile, String)> {
    // The one conversion from catalog runs to the fit's data (runs.rs), as `soilbin fit`.
    let input = crate::runs::from_catalog(data).input;
    let options = FitOptions {
        version: Some(env!("CARGO_PKG_VERSION").to_string()),
        ..FitOptions::default()
    };
    let outcome = fit_all(&input, &options).context("the fit failed")?;
    Ok((
        outcome.model_file,
        "a fit made for this report (as `soilbin fit` with its defaults)".to_string(),
    ))
}

fn plates_of(data: &CatalogData) -> Vec<PlateData> {
    data.plate_tests
        .iter()
        .map(|p| PlateData {
            file: p.file.clone(),
            state: p.soil_state,
            plate_width_m: p.plate_width_m,
            sinkage_m: p.sinkage_m.clone(),
            pressure_pa: p.pressure_pa.clone(),
        })
        .collect()
}

fn shears_of(data: &CatalogData) -> Vec<ShearData> {
    data.shear_tests
        .iter()
        .map(|s| ShearData {
            file: s.file.clone(),
            state: s.soil_state,
            normal_stress_pa: s.normal_stress_pa,
            shear_disp_m: s.shear_disp_m.clone(),
            shear_stress_pa: s.shear_stress_pa.clone(),
        })
        .collect()
}

/// The fitted model with its correction factors: what "corrected" means in the report.
pub struct CorrectedModel {
    pub models: ModelSet,
    pub corrections: Option<Corrections>,
}

impl CorrectedModel {
    fn quantities(
        &self,
        state: SoilState,
        wheel: &Wheel,
        point: &OperatingPoint,
        p: &Prediction,
    ) -> Quantities {
        match &self.corrections {
            Some(c) => {
                let k = c.apply(state, wheel, point, p);
                Quantities {
                    sinkage_m: Some(k.sinkage_m),
                    drawbar_n: Some(k.drawbar_n),
                    torque_nm: Some(k.torque_nm),
                    rolling_resistance_n: Some(k.rolling_resistance_n),
                    efficiency: tractive_efficiency(
                        k.drawbar_n,
                        k.torque_nm,
                        wheel.radius_m(),
                        point.slip(),
                    ),
                }
            }
            None => quantities(p),
        }
    }
}

/// A run resolved into the model's types.
struct Resolved<'a> {
    t: &'a TrialSummary,
    state: SoilState,
    wheel: Wheel,
    point: OperatingPoint,
}

fn wheel_of(t: &TrialSummary) -> Result<Wheel> {
    let lugs = if t.lug_count > 0 {
        Some(Lugs::new(t.lug_count, t.lug_height_m, t.lug_thickness_m)?)
    } else {
        None
    };
    let edge = (t.shape == ShapeKind::Drum).then_some(t.edge_radius_m);
    Ok(Wheel::new(t.radius_m, t.width_m, t.shape, edge, lugs)?)
}

fn resolve_run(t: &TrialSummary) -> Option<Resolved<'_>> {
    let wheel = wheel_of(t).ok()?;
    let point = OperatingPoint::new(t.load_n, t.slip?, t.speed_m_s?).ok()?;
    Some(Resolved {
        t,
        state: t.soil_state,
        wheel,
        point,
    })
}

fn quantities(p: &Prediction) -> Quantities {
    Quantities {
        sinkage_m: Some(p.sinkage_m),
        drawbar_n: Some(p.drawbar_n),
        torque_nm: Some(p.torque_nm),
        rolling_resistance_n: Some(p.rolling_resistance_n),
        efficiency: p.efficiency,
    }
}

fn solved(s: &Solve) -> Option<Quantities> {
    s.converged().map(quantities)
}

/// The classical model of each soil state: the batch's `[soil_parameters]` where given,
/// otherwise the parameters fitted to its plate and shear tests (soilbin-fit), with the
/// classical stress distribution and no effects.
fn classical_models(
    data: &CatalogData,
    notes: &mut Vec<String>,
) -> Result<BTreeMap<SoilState, Model>> {
    let mut out = BTreeMap::new();
    for (batch, state, params) in &data.soil_parameters {
        if out.contains_key(state) {
            continue;
        }
        let soil = Soil::new(*params)
            .with_context(|| format!("batch {batch}: soil parameters of {}", state.as_str()))?;
        out.insert(*state, Model::classical(soil, Stress::classical()));
    }
    let plates = plates_of(data);
    let shears = shears_of(data);
    let mut states: Vec<SoilState> = data.trials.iter().map(|t| t.soil_state).collect();
    states.sort();
    states.dedup();
    let opts = LmOptions::default();
    for state in states {
        if out.contains_key(&state) {
            continue;
        }
        let fitted = fit_plate(state, &plates, &opts)
            .and_then(|p| Ok((p, fit_shear(state, &shears, &opts)?)));
        match fitted {
            Ok((plate, shear)) => {
                let v = |f: &soilbin_fit::ProblemFit, n: &str| f.value(n).with_context(|| format!("the {} fit gave no {n}", f.problem));
                let params = SoilParams {
                    kc: v(&plate, "kc")?,
                    kphi: v(&plate, "kphi")?,
                    n: v(&plate, "n")?,
                    c: v(&shear, "c")?,
                    phi_deg: v(&shear, "phi_deg")?,
                    k: v(&shear, "K")?,
                };
                let soil = Soil::new(params)
                    .with_context(|| format!("soil parameters fitted to the {} plate and shear tests", state.as_str()))?;
                notes.push(format!(
                    "Classical {} soil from its plate and shear tests: kc = {:.0}, kphi = {:.0}, n = {:.3}, c = {:.0} Pa, φ = {:.1}°, K = {:.2} mm.",
                    state.as_str(),
                    params.kc,
                    params.kphi,
                    params.n,
                    params.c,
                    params.phi_deg,
                    params.k * 1000.0
                ));
                out.insert(state, Model::classical(soil, Stress::classical()));
            }
            Err(e) => notes.push(format!(
                "No classical model for {} soil (no soil parameters, and the soil tests do not fit: {e}).",
                state.as_str()
            )),
        }
    }
    Ok(out)
}

/// Predict every run with the model of its soil state (None where there is none or the
/// solve did not converge), across cores.
fn predict_runs<'m>(
    runs: &[Resolved],
    model_of: impl Fn(SoilState) -> Option<&'m Model>,
) -> Vec<Option<Prediction>> {
    let idx: Vec<usize> = (0..runs.len())
        .filter(|&i| model_of(runs[i].state).is_some())
        .collect();
    let jobs: Vec<Job> = idx
        .iter()
        .filter_map(|&i| {
            let r = &runs[i];
            model_of(r.state).map(|model| Job {
                model,
                wheel: r.wheel,
                point: r.point,
            })
        })
        .collect();
    let solves = solve_batch(&jobs);
    let mut out = vec![None; runs.len()];
    for (k, &i) in idx.iter().enumerate() {
        out[i] = solves.get(k).and_then(|s| s.converged().copied());
    }
    out
}

/// Fill the report's input from the sources. Every prediction comes from `Model::solve`.
pub fn build_input(s: &Sources, title: &str) -> Result<ReportInput> {
    let data = &s.data;
    let mut notes = s.notes.clone();
    let classical = classical_models(data, &mut notes)?;
    let runs: Vec<Resolved> = data.trials.iter().filter_map(resolve_run).collect();
    if runs.len() < data.trials.len() {
        notes.push(format!(
            "{} of {} runs have no measured slip or speed and are left out of the predictions.",
            data.trials.len() - runs.len(),
            data.trials.len()
        ));
    }
    let corrected = match &s.fit {
        Some((file, _)) => Some(CorrectedModel {
            models: file
                .build()
                .map_err(|e| anyhow::anyhow!("the fitted model: {e}"))?,
            corrections: file.corrections.clone(),
        }),
        None => None,
    };
    let classical_pred: Vec<Option<Quantities>> = predict_runs(&runs, |st| classical.get(&st))
        .iter()
        .map(|p| p.as_ref().map(quantities))
        .collect();
    let corrected_pred: Vec<Option<Quantities>> = match &corrected {
        Some(c) => predict_runs(&runs, |st| c.models.get(st))
            .iter()
            .zip(&runs)
            .map(|(p, r)| {
                p.as_ref()
                    .map(|p| c.quantities(r.state, &r.wheel, &r.point, p))
            })
            .collect(),
        None => vec![None; runs.len()],
    };

    let mut wheels: Vec<WheelRow> = Vec::new();
    for t in &data.trials {
        if !wheels.iter().any(|w| w.id == t.wheel) {
            wheels.push(WheelRow {
                id: t.wheel.clone(),
                shape: t.shape.as_str().to_string(),
                radius_m: t.radius_m,
                width_m: t.width_m,
                lug_count: t.lug_count,
                lug_height_m: t.lug_height_m,
            });
        }
    }
    // Smooth before lugged, cylinders before drums: SC, LC, SD, LD.
    wheels.sort_by_key(|w| (w.shape != "cylinder", w.lug_count > 0, w.id.clone()));

    let rows: Vec<RunRow> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| RunRow {
            trial_id: r.t.trial_id.clone(),
            batch: r.t.batch.clone(),
            condition: r.t.condition(),
            wheel: r.t.wheel.clone(),
            soil_state: r.state.as_str().to_string(),
            load_n: r.t.load_n,
            slip: r.point.slip(),
            speed_m_s: r.point.speed_m_s(),
            measured: Quantities {
                sinkage_m: r.t.sinkage_m,
                drawbar_n: r.t.drawbar_n,
                torque_nm: r.t.torque_nm,
                rolling_resistance_n: r.t.rolling_resistance_n,
                efficiency: r.t.efficiency,
            },
            measured_std: Quantities {
                sinkage_m: r.t.sinkage_std_m,
                drawbar_n: r.t.drawbar_std_n,
                torque_nm: r.t.torque_std_nm,
                rolling_resistance_n: None,
                efficiency: None,
            },
            classical: classical_pred[i],
            corrected: corrected_pred[i],
        })
        .collect();

    let curves = slip_curves(&runs, &classical, corrected.as_ref());
    let (stress, sensitivity, sensitivity_point) =
        stress_and_sensitivity(&runs, &classical, &mut notes);
    let time_series = lug_time_series(&s.reader, data)?;
    if time_series.is_none() {
        notes.push(
            "No logged lugged run with a steady window: the time-series figure is left out.".into(),
        );
    }
    let batches = data
        .batches
        .iter()
        .map(|b| {
            let trials: Vec<&TrialSummary> =
                data.trials.iter().filter(|t| t.batch == b.name).collect();
            BatchProvenance {
                name: b.name.clone(),
                source_dir: display_dir(&b.source_dir),
                soil: b.soil.clone(),
                files: b
                    .files
                    .iter()
                    .map(|f| FileRow {
                        path: f.path.clone(),
                        size_bytes: f.size_bytes,
                        sha256: f.sha256.clone(),
                    })
                    .collect(),
                trials: trials.len() as u64,
                dropped_rows: trials.iter().map(|t| t.dropped_rows).sum(),
                spikes_removed: trials.iter().map(|t| t.spikes_removed).sum(),
            }
        })
        .collect();
    let (mut coefficients, mut fits) = match &s.fit {
        Some((file, _)) => fit_tables(file),
        None => (Vec::new(), Vec::new()),
    };
    if let Some((_, c, f)) = &s.discovery {
        coefficients.extend(c.iter().cloned());
        fits.extend(f.iter().cloned());
    }
    if let Some(w) = s
        .fit
        .as_ref()
        .and_then(|(f, _)| f.fit.as_ref())
        .map(|r| &r.warnings)
    {
        notes.extend(w.iter().map(|w| format!("Fit: {w}")));
    }
    if let Some((_, from)) = &s.fit {
        notes.push(format!("Corrected predictions: {from}."));
    }
    Ok(ReportInput {
        title: title.to_string(),
        notes,
        soilbin_version: env!("CARGO_PKG_VERSION").to_string(),
        wheels,
        batches,
        runs: rows,
        curves,
        stress,
        sensitivity,
        sensitivity_point,
        time_series,
        coefficients,
        fits,
        discovery: s.discovery.as_ref().map(|d| d.0.clone()),
    })
}

/// The fit record's problems as the report's tables: statistics per problem, every estimate
/// with its interval.
fn fit_tables(file: &ModelFile) -> (Vec<CoefficientRow>, Vec<FitSummary>) {
    let Some(rec) = &file.fit else {
        return (Vec::new(), Vec::new());
    };
    let mut coefficients = Vec::new();
    let mut fits = Vec::new();
    for p in &rec.problems {
        fits.push(FitSummary {
            group: p.problem.clone(),
            points: p.stats.points,
            parameters: p.stats.parameters,
            reduced_chi2: p.stats.reduced_chi2.unwrap_or(f64::NAN),
            aicc: p.stats.aicc.unwrap_or(f64::NAN),
            bic: p.stats.bic.unwrap_or(f64::NAN),
            r2: p.stats.r2.unwrap_or(f64::NAN),
            status: p.stats.status.clone(),
        });
        for e in &p.estimates {
            coefficients.push(CoefficientRow {
                group: p.problem.clone(),
                name: e.name.clone(),
                value: e.value,
                std_err: e.std_err,
                ci95: e.bootstrap_ci95.or(e.ci95).map(|[a, b]| (a, b)),
                at_bound: e.at_bound,
                identifiable: e.identifiable,
            });
        }
    }
    (coefficients, fits)
}

/// A batch's source folder as shown: relative to the working directory when under it, so the
/// committed example does not carry the machine's paths.
fn display_dir(dir: &str) -> String {
    let p = Path::new(dir);
    std::env::current_dir()
        .ok()
        .and_then(|cwd| p.strip_prefix(&cwd).ok().map(|r| r.display().to_string()))
        .unwrap_or_else(|| dir.to_string())
}

const CURVE_SLIPS: usize = 28;

fn slip_curves(
    runs: &[Resolved],
    classical: &BTreeMap<SoilState, Model>,
    corrected: Option<&CorrectedModel>,
) -> Vec<SlipCurve> {
    // One curve per wheel × state × load, at the median measured speed of those runs.
    let mut groups: BTreeMap<(String, &str, i64), Vec<&Resolved>> = BTreeMap::new();
    for r in runs {
        groups
            .entry((
                r.t.wheel.clone(),
                r.state.as_str(),
                r.t.load_n.round() as i64,
            ))
            .or_default()
            .push(r);
    }
    let slips: Vec<f64> = (0..CURVE_SLIPS)
        .map(|i| 0.02 + 0.68 * i as f64 / (CURVE_SLIPS - 1) as f64)
        .collect();
    let mut specs = Vec::new();
    for ((wheel, _, _), rs) in &groups {
        let mut speeds: Vec<f64> = rs.iter().map(|r| r.point.speed_m_s()).collect();
        speeds.sort_by(f64::total_cmp);
        let speed = speeds[speeds.len() / 2];
        let r0 = rs[0];
        for kind in [ModelKind::Classical, ModelKind::Corrected] {
            let model = match kind {
                ModelKind::Classical => classical.get(&r0.state),
                ModelKind::Corrected => corrected.and_then(|m| m.models.get(r0.state)),
            };
            if let Some(model) = model {
                specs.push((wheel.clone(), r0, speed, kind, model));
            }
        }
    }
    let mut jobs = Vec::new();
    for (_, r0, speed, _, model) in &specs {
        for &s in &slips {
            if let Ok(point) = OperatingPoint::new(r0.t.load_n, s, *speed) {
                jobs.push(Job {
                    model,
                    wheel: r0.wheel,
                    point,
                });
            }
        }
    }
    let solves = solve_batch(&jobs);
    specs
        .iter()
        .enumerate()
        .map(|(k, (wheel, r0, speed, kind, _))| SlipCurve {
            wheel: wheel.clone(),
            soil_state: r0.state.as_str().to_string(),
            load_n: r0.t.load_n,
            speed_m_s: *speed,
            model: *kind,
            slip: slips.clone(),
            values: (0..slips.len())
                .map(|i| {
                    solves
                        .get(k * slips.len() + i)
                        .and_then(solved)
                        .unwrap_or_default()
                })
                .collect(),
        })
        .collect()
}

fn profile_of(
    model: &Model,
    wheel: &Wheel,
    point: &OperatingPoint,
    label: String,
) -> Option<StressProfile> {
    let p = *model.solve(wheel, point).converged()?;
    let prof = model.profile(wheel, point, p.sinkage_m, 90);
    Some(StressProfile {
        label,
        theta_rad: prof.theta_rad,
        sigma_pa: prof.sigma_pa,
        tau_pa: prof.tau_pa,
        theta_m_rad: p.max_stress_angle_rad,
        theta_v_rad: p.theta_v_rad,
        theta_v_in_contact: p.theta_v_in_contact,
        theta_1_rad: p.entry_angle_rad,
        theta_2_rad: p.exit_angle_rad,
    })
}

type StressParts = (Option<StressStudy>, Vec<SensitivityRow>, String);

/// The stress-distribution study and the sensitivities, under a smooth cylinder of the data
/// (or a 150 mm × 110 mm one) in natural soil (or the first state) at 60 N and slip 0.2.
fn stress_and_sensitivity(
    runs: &[Resolved],
    classical: &BTreeMap<SoilState, Model>,
    notes: &mut Vec<String>,
) -> StressParts {
    let state = if classical.contains_key(&SoilState::Natural) {
        SoilState::Natural
    } else if let Some(s) = classical.keys().next() {
        *s
    } else {
        notes.push(
            "No soil parameters in the catalog: no stress study and no sensitivities.".into(),
        );
        return (None, Vec::new(), String::new());
    };
    let Some(model) = classical.get(&state) else {
        return (None, Vec::new(), String::new());
    };
    let smooth = runs
        .iter()
        .find(|r| r.wheel.shape() == ShapeKind::Cylinder && r.wheel.lugs().is_none())
        .map(|r| (r.t.wheel.clone(), r.wheel));
    let (wheel_id, wheel) = match smooth {
        Some(w) => w,
        None => match Wheel::cylinder(0.15, 0.11) {
            Ok(w) => ("r = 150 mm, b = 110 mm".to_string(), w),
            Err(_) => return (None, Vec::new(), String::new()),
        },
    };
    let (load, slip, speed) = (60.0, 0.2, 0.01);
    let Ok(point) = OperatingPoint::new(load, slip, speed) else {
        return (None, Vec::new(), String::new());
    };
    let where_ = format!(
        "wheel {wheel_id}, {} soil (classical parameters), {load:.0} N, slip {slip}",
        state.as_str()
    );
    let params = model.parameters();
    let value = |name: &str| params.iter().find(|p| p.name == name).map(|p| p.value);
    let mut variations = Vec::new();
    let soil_study: [(&str, &str, f64, [f64; 3]); 4] = [
        ("n", "n", 1.0, [0.8, 1.0, 1.2]),
        ("kphi", "kphi (kN/m^(n+2))", 1e-3, [0.6, 1.0, 1.4]),
        ("c", "c (kPa)", 1e-3, [0.0, 1.0, 2.0]),
        ("phi_deg", "φ (deg)", 1.0, [0.85, 1.0, 1.15]),
    ];
    for (name, label, show, factors) in soil_study {
        let Some(v0) = value(name) else { continue };
        let profiles: Vec<StressProfile> = factors
            .iter()
            .filter_map(|f| {
                let v = v0 * f;
                let m = model.with_parameters(&[(name, v)]).ok()?;
                profile_of(
                    &m,
                    &wheel,
                    &point,
                    format!(
                        "{} = {}",
                        label.split(' ').next().unwrap_or(label),
                        short(v * show)
                    ),
                )
            })
            .collect();
        variations.push(StressVariation {
            parameter: label.to_string(),
            profiles,
        });
    }
    let radii: Vec<StressProfile> = [0.1, 0.15, 0.2]
        .iter()
        .filter_map(|&r| {
            let w = Wheel::new(r, wheel.width_m(), ShapeKind::Cylinder, None, None).ok()?;
            profile_of(model, &w, &point, format!("r = {:.0} mm", r * 1000.0))
        })
        .collect();
    variations.insert(
        2,
        StressVariation {
            parameter: "r (m)".into(),
            profiles: radii,
        },
    );
    let slips: Vec<StressProfile> = [0.1, 0.3, 0.6]
        .iter()
        .filter_map(|&s| {
            let p = OperatingPoint::new(load, s, speed).ok()?;
            profile_of(model, &wheel, &p, format!("s = {s}"))
        })
        .collect();
    variations.push(StressVariation {
        parameter: "slip (-)".into(),
        profiles: slips,
    });
    let stress = profile_of(model, &wheel, &point, "base".into()).map(|base| StressStudy {
        description: where_.clone(),
        base,
        variations,
    });
    if stress.is_none() {
        notes.push(format!(
            "The stress-study base case ({where_}) did not converge."
        ));
    }
    let names = ["n", "kc", "kphi"];
    let sensitivity = match model.sensitivities(&wheel, &point, &names) {
        Ok(sens) => {
            let b = sens.base;
            names
                .iter()
                .enumerate()
                .filter_map(|(i, name)| {
                    let p = value(name)?;
                    let dz = sens.d_sinkage_m.get(i)?;
                    let ddp = sens.d_drawbar_n.get(i)?;
                    let dt = sens.d_torque_nm.get(i)?;
                    let drr = dt / wheel.radius_m() - ddp;
                    Some(SensitivityRow {
                        parameter: name.to_string(),
                        sinkage_elasticity: dz * p / b.sinkage_m,
                        rolling_resistance_elasticity: drr * p / b.rolling_resistance_n,
                    })
                })
                .collect()
        }
        Err(e) => {
            notes.push(format!("Sensitivities at {where_} failed: {e}"));
            Vec::new()
        }
    };
    (stress, sensitivity, where_)
}

fn short(v: f64) -> String {
    let a = v.abs();
    if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// A lugged run's samples: the logged lugged run with a steady window whose slip is nearest 0.2.
fn lug_time_series(reader: &CatalogReader, data: &CatalogData) -> Result<Option<TimeSeries>> {
    let pick = data
        .trials
        .iter()
        .filter(|t| {
            t.lug_count > 0
                && t.samples > 0
                && t.steady_start_s.is_some()
                && t.steady_end_s.is_some()
        })
        .min_by(|a, b| {
            let d = |t: &TrialSummary| {
                (t.slip.unwrap_or(1.0) - 0.2).abs() + (t.load_n - 60.0).abs() / 1000.0
            };
            d(a).total_cmp(&d(b))
        });
    let Some(t) = pick else { return Ok(None) };
    let samples = reader
        .samples(std::slice::from_ref(&t.trial_id))
        .with_context(|| format!("cannot read the samples of run {}", t.trial_id))?;
    let Some(s) = samples.into_iter().next() else {
        return Ok(None);
    };
    Ok(Some(TimeSeries {
        trial_id: t.trial_id.clone(),
        wheel: t.wheel.clone(),
        lug_count: t.lug_count,
        time_s: s.time_s,
        sinkage_m: s.sinkage_m,
        torque_nm: s.torque_nm,
        drawbar_n: s.drawbar_n,
        steady_start_s: t.steady_start_s,
        steady_end_s: t.steady_end_s,
    }))
}

/// Read discovery.json (schemas/discovery.schema.json) into the report's discovery section:
/// the held-out gap of the baseline and after each added effect, and for each effect the
/// scaled residuals before and after it against the covariate that exposed it.
pub fn read_discovery(
    path: &Path,
    data: &CatalogData,
) -> Result<(Discovery, Vec<CoefficientRow>, Vec<FitSummary>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    // Per-wheel covariates the residual rows do not carry.
    let mut wheels: BTreeMap<String, [f64; 3]> = BTreeMap::new();
    for t in &data.trials {
        let crown = if t.shape == ShapeKind::Drum {
            t.edge_radius_m / t.radius_m
        } else {
            1.0
        };
        wheels.insert(
            t.wheel.clone(),
            [crown, f64::from(t.lug_count), t.lug_height_m * 1000.0],
        );
    }
    let d = discovery_from_json(&v, &wheels)
        .with_context(|| format!("{}: not a discovery file", path.display()))?;
    let stage = v.get("final");
    let group = "discovered model".to_string();
    let coefficients = stage
        .and_then(|f| f.get("coefficients"))
        .and_then(|c| c.as_array())
        .map(|cs| {
            cs.iter()
                .filter_map(|c| {
                    let ci = c.get("ci95").and_then(|v| v.as_array());
                    Some(CoefficientRow {
                        group: group.clone(),
                        name: c.get("name")?.as_str()?.to_string(),
                        value: c.get("value")?.as_f64()?,
                        std_err: c.get("std_err").and_then(|v| v.as_f64()),
                        ci95: ci.and_then(|a| Some((a.first()?.as_f64()?, a.get(1)?.as_f64()?))),
                        at_bound: c.get("at_bound").and_then(|v| v.as_bool()).unwrap_or(false),
                        identifiable: c
                            .get("identifiable")
                            .and_then(|v| v.as_bool())
                            .unwrap_or(true),
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    let fits = stage
        .and_then(|f| f.get("fit"))
        .and_then(|f| {
            Some(FitSummary {
                group,
                points: f.get("points")?.as_u64()? as usize,
                parameters: f.get("parameters")?.as_u64()? as usize,
                reduced_chi2: f.get("reduced_chi2")?.as_f64()?,
                aicc: f.get("aicc")?.as_f64()?,
                bic: f.get("bic")?.as_f64()?,
                r2: f.get("r2")?.as_f64()?,
                status: f.get("status")?.as_str()?.to_string(),
            })
        })
        .into_iter()
        .collect();
    Ok((d, coefficients, fits))
}

fn discovery_from_json(
    v: &serde_json::Value,
    wheels: &BTreeMap<String, [f64; 3]>,
) -> Result<Discovery> {
    let gap = |g: &serde_json::Value| g.get("combined").and_then(|c| c.as_f64());
    let baseline = v.get("baseline").context("no `baseline`")?;
    let mut steps = vec![DiscoveryStep {
        label: "classical (no effects)".into(),
        gap: baseline
            .get("gap")
            .and_then(gap)
            .context("no `baseline.gap.combined`")?,
        accepted: true,
    }];
    let mut residuals = Vec::new();
    let mut before = baseline
        .get("residuals")
        .and_then(|r| r.as_array())
        .cloned()
        .unwrap_or_default();
    for s in v
        .get("steps")
        .and_then(|s| s.as_array())
        .context("no `steps`")?
    {
        let effect = s
            .get("effect")
            .and_then(|e| e.as_str())
            .context("a step without `effect`")?
            .to_string();
        let g = s
            .get("evidence")
            .and_then(|e| e.get("gap_after"))
            .and_then(gap)
            .with_context(|| format!("step {effect}: no `evidence.gap_after.combined`"))?;
        steps.push(DiscoveryStep {
            label: format!("+ {effect}"),
            gap: g,
            accepted: true,
        });
        let after = s
            .get("residuals")
            .and_then(|r| r.as_array())
            .cloned()
            .unwrap_or_default();
        let exposed = s.get("exposed_by");
        let quantity = exposed
            .and_then(|e| e.get("quantity"))
            .and_then(|q| q.as_str())
            .unwrap_or("sinkage")
            .to_string();
        let covariate = exposed
            .and_then(|e| e.get("covariate"))
            .and_then(|c| c.as_str())
            .unwrap_or("slip")
            .to_string();
        // x of a residual row: a numeric covariate, or slip for a categorical one.
        let (label, wheel_col): (String, Option<usize>) = match covariate.as_str() {
            "load" => ("load (N)".into(), None),
            "speed" => ("speed (mm/s)".into(), None),
            "slip" => ("slip (-)".into(), None),
            "crown" => ("crown r_edge/r (-)".into(), Some(0)),
            "lug_count" => ("lug count (-)".into(), Some(1)),
            "lug_height" => ("lug height (mm)".into(), Some(2)),
            other => (format!("slip (-); exposed by {other}"), None),
        };
        let key = match covariate.as_str() {
            "load" => "load_N",
            "speed" => "speed_mm_s",
            _ => "slip",
        };
        let by_id = |rows: &[serde_json::Value]| -> BTreeMap<String, (f64, f64)> {
            rows.iter()
                .filter_map(|r| {
                    let id = r.get("trial_id")?.as_str()?.to_string();
                    let x = match wheel_col {
                        Some(c) => wheels.get(r.get("wheel")?.as_str()?)?[c],
                        None => r.get(key)?.as_f64()?,
                    };
                    let y = r.get(quantity.as_str())?.as_f64()?;
                    Some((id, (x, y)))
                })
                .collect()
        };
        let b = by_id(&before);
        let a = by_id(&after);
        let mut e = EffectResiduals {
            effect: effect.clone(),
            covariate: label,
            quantity: format!("scaled {quantity} residual (-)"),
            ..Default::default()
        };
        for (id, (x, yb)) in &b {
            if let Some((_, ya)) = a.get(id) {
                e.x.push(*x);
                e.before.push(*yb);
                e.after.push(*ya);
            }
        }
        residuals.push(e);
        before = after;
    }
    Ok(Discovery { steps, residuals })
}

/// Write the report folder: each file to a temporary file in its folder, then renamed into
/// place; figures of an earlier report that this one does not have are removed.
pub fn write_report(out: &Path, report: &Report) -> Result<()> {
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures)
        .with_context(|| format!("cannot create {}", figures.display()))?;
    for f in &report.figures {
        write_atomic(&figures.join(format!("{}.svg", f.id)), f.svg.as_bytes())?;
    }
    let keep: Vec<String> = report
        .figures
        .iter()
        .map(|f| format!("{}.svg", f.id))
        .collect();
    if let Ok(entries) = std::fs::read_dir(&figures) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.ends_with(".svg") && !keep.contains(&name) {
                std::fs::remove_file(e.path())
                    .with_context(|| format!("cannot remove stale {}", e.path().display()))?;
            }
        }
    }
    write_atomic(&out.join("report.pdf"), &report.pdf)?;
    write_atomic(&out.join("report.html"), report.html.as_bytes())?;
    write_atomic(&out.join("summary.json"), report.summary_json().as_bytes())?;
    Ok(())
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::output::write_atomic(path, |w| Ok(w.write_all(bytes)?))
}
