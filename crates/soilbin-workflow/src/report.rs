//! `soilbin report`: the report's input from the catalog, the fit file and discovery.json, read
//! through their Rust types; every prediction from `soilbin_model`'s one solver; "classical" the
//! one definition (`soilbin_fit::classical`, calibrated on the report's runs); the error table
//! the fit's one rule (`soilbin_fit::tables::error_table`), so for the same runs it equals the
//! fit file's; the discovery figures the one conversion ([`crate::figures`]).

use crate::figures::discovery_figures;
use crate::model_file::{read_discovery, read_model};
use crate::predict::Intervals;
use crate::runs::{CatalogRuns, from_catalog};
use crate::{Result, WorkflowError, load_catalog, output};
use soilbin_discover::Discovery;
use soilbin_fit::tables::{self, Quad};
use soilbin_fit::{Classical, RunData, StateModels, classical, predict_runs};
use soilbin_ingest::TrialSummary;
use soilbin_ingest::catalog::{CatalogData, CatalogReader};
use soilbin_model::fit_record::{FitRecord, SolverStatus};
use soilbin_model::{
    Corrections, Job, Model, ModelFile, ModelSet, OperatingPoint, Prediction, Quantity, ShapeKind,
    SoilForm, SoilState, Solve, Wheel, solve_batch, tractive_efficiency,
};
use soilbin_report::{
    BandInfo, BatchProvenance, ClassicalInfo, CoefficientRow, ErrorRow, FileRow, FitStatus,
    FitSummary, ModelKind, Quantities, Report, ReportInput, RunRow, SensitivityRow, SlipBand,
    SlipCurve, StressProfile, StressStudy, StressVariation, TimeSeries, WheelRow,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What `soilbin report` runs on.
#[derive(Debug, Clone)]
pub struct ReportSettings {
    pub catalog: PathBuf,
    /// Batches to use (empty: all).
    pub batches: Vec<String>,
    /// A fit file; without it the report fits first, as `soilbin fit` with its defaults.
    pub fit: Option<PathBuf>,
    /// A discovery folder holding discovery.json.
    pub discovery: Option<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// Also draw the fitted model's curves at this gravity, m/s², beside those at the gravity
    /// the runs were taken at (`--gravity`).
    pub gravity_m_s2: Option<f64>,
}

/// The fitted model file a report shows and where it came from.
#[derive(Debug, Clone)]
pub struct FitSource {
    pub file: ModelFile,
    pub models: ModelSet,
    /// In words, e.g. "the fitted model fit.json".
    pub from: String,
}

/// What a report is made from, resolved and validated.
#[derive(Debug)]
pub struct Sources {
    /// The catalog folder.
    pub catalog: PathBuf,
    pub reader: CatalogReader,
    pub data: CatalogData,
    pub runs: CatalogRuns,
    pub fit: Option<FitSource>,
    pub discovery: Option<Discovery>,
    pub notes: Vec<String>,
    /// The gravity asked for, with the fit's models under it (`--gravity`).
    pub gravity: Option<(f64, ModelSet)>,
}

/// Checks before anything slow: writing inside the catalog could replace its files.
pub fn check(s: &ReportSettings) -> Result<()> {
    output::refuse_inside("--out", &s.out, "--catalog", &s.catalog)?;
    Ok(())
}

/// Read every input; without `--fit`, fit as `soilbin fit` does with its defaults.
pub fn resolve(s: &ReportSettings) -> Result<Sources> {
    check(s)?;
    let (reader, data) = load_catalog(&s.catalog, &s.batches)?;
    if data.trials.is_empty() {
        return Err(WorkflowError::NoRuns {
            catalog: s.catalog.clone(),
            what: "no runs".into(),
            batches: s.batches.clone(),
        });
    }
    let runs = from_catalog(&data);
    let mut notes = Vec::new();
    let discovery = match &s.discovery {
        Some(dir) => {
            let path = dir.join("discovery.json");
            let d = read_discovery(&path)?;
            same_runs_as_discovery(&path, &d, &runs)?;
            crate::runs::same_inputs(&path, "the discovery", &d.inputs, &data)?;
            Some(d)
        }
        None => {
            notes.push("No --discovery given: the discovery section is left out.".to_string());
            None
        }
    };
    let fit = match &s.fit {
        Some(p) => {
            let (file, models) = read_model(p)?;
            same_batches_as_fit(p, &file, &data)?;
            if let Some(rec) = &file.fit {
                crate::runs::same_inputs(p, "the fit", &rec.inputs, &data)?;
            }
            Some(FitSource {
                file,
                models,
                from: format!("the fitted model {}", p.display()),
            })
        }
        None => {
            let run = crate::fit::fit_data(
                &s.catalog,
                &s.batches,
                &data,
                &crate::fit::default_options(),
            )?;
            let file = run.outcome.model_file;
            let models = file.build().map_err(|source| WorkflowError::Spec {
                what: "the fitted model file".into(),
                source,
            })?;
            Some(FitSource {
                file,
                models,
                from: "a fit made for this report (as `soilbin fit` with its defaults)".into(),
            })
        }
    };
    // --gravity: the fit's models under it, refused here (before the slow part) when the fit's
    // soils cannot be converted.
    let gravity = match (s.gravity_m_s2, &fit) {
        (Some(g), Some(f)) => {
            let set = f
                .file
                .build_at_gravity(Some(g))
                .map_err(|source| WorkflowError::Spec {
                    what: format!("--gravity {g}: {}", f.from),
                    source,
                })?;
            Some((g, set))
        }
        _ => None,
    };
    Ok(Sources {
        catalog: s.catalog.clone(),
        reader,
        data,
        runs,
        fit,
        discovery,
        notes,
        gravity,
    })
}

/// A fit file made from other batches than the report's selection describes other runs:
/// refused, naming both. A model file without a fit record (or one without batch names) is
/// not checked.
fn same_batches_as_fit(path: &Path, file: &ModelFile, data: &CatalogData) -> Result<()> {
    let Some(rec) = file.fit.as_ref().filter(|r| !r.batches.is_empty()) else {
        return Ok(());
    };
    let mut fitted: Vec<&str> = rec.batches.iter().map(String::as_str).collect();
    let mut selected: Vec<&str> = data.batches.iter().map(|b| b.name.as_str()).collect();
    fitted.sort_unstable();
    selected.sort_unstable();
    fitted.dedup();
    selected.dedup();
    if fitted != selected {
        return Err(WorkflowError::Invalid {
            path: path.to_path_buf(),
            what: format!(
                "fitted on batches {} but the report's selection is {}: select the same batches (--batch) or refit",
                fitted.join(", "),
                selected.join(", ")
            ),
        });
    }
    Ok(())
}

/// A discovery made from other runs than the report's selection: refused, naming how many and
/// one of them.
fn same_runs_as_discovery(
    path: &Path,
    d: &soilbin_discover::Discovery,
    runs: &crate::CatalogRuns,
) -> Result<()> {
    let ours: std::collections::BTreeSet<&str> = runs
        .input
        .runs
        .iter()
        .map(|r| r.trial_id.as_str())
        .collect();
    let theirs: std::collections::BTreeSet<&str> = d
        .final_stage
        .residuals
        .iter()
        .map(|r| r.trial_id.as_str())
        .collect();
    if theirs.is_empty() || (ours == theirs && d.runs == runs.input.runs.len()) {
        return Ok(());
    }
    let missing: Vec<&&str> = theirs.difference(&ours).collect();
    let extra: Vec<&&str> = ours.difference(&theirs).collect();
    let example = missing
        .first()
        .map(|t| format!("its run {t} is not in the selection"))
        .or_else(|| {
            extra
                .first()
                .map(|t| format!("the selection's run {t} is not in it"))
        })
        .unwrap_or_else(|| "the run counts differ".into());
    Err(WorkflowError::Invalid {
        path: path.to_path_buf(),
        what: format!(
            "made from {} runs, the report's selection has {} ({example}): run discover on the same catalog and batches",
            d.runs,
            runs.input.runs.len()
        ),
    })
}

/// `soilbin report`: resolve, build, render, write.
pub fn run(s: &ReportSettings) -> Result<Report> {
    let sources = resolve(s)?;
    let input = build_input(&sources, &title_of(&sources.data))?;
    let report = soilbin_report::render(&input)?;
    write_report(&s.out, &report)?;
    Ok(report)
}

/// "soilbin report: <batches>".
pub fn title_of(data: &CatalogData) -> String {
    let names: Vec<&str> = data.batches.iter().map(|b| b.name.as_str()).collect();
    format!("soilbin report: {}", names.join(", "))
}

/// What `soilbin report` prints.
pub fn summary(out: &Path, report: &Report, elapsed: std::time::Duration) -> String {
    let mut s = format!(
        "report: {} runs, {} figures, {} pages in {:.1} s -> {}\n",
        report.summary.runs,
        report.figures.len(),
        report.summary.pages,
        elapsed.as_secs_f64(),
        out.join("report.pdf").display()
    );
    if let Some(t) = &report.summary.theta_v {
        s.push_str(&format!("  {}\n", theta_v_line(t)));
    }
    for n in &report.summary.notes {
        s.push_str(&format!("  note: {n}\n"));
    }
    s
}

/// The θv analysis in one line: how many runs have θv in the contact, where the smallest
/// margins are and where θv leaves the contact.
fn theta_v_line(t: &soilbin_report::summary::ThetaVSummary) -> String {
    let inside = t.runs.iter().filter(|r| r.theta_v_in_contact).count();
    let range = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if hi - lo < 5e-4 {
            format!("{lo:.3}")
        } else {
            format!("{lo:.3}–{hi:.3}")
        }
    };
    let mut line = format!(
        "θv: in the contact in {inside} of {} runs at their measured sinkage",
        t.runs.len()
    );
    let slips: Vec<f64> = t.minima.iter().filter_map(|m| m.slip).collect();
    if slips.is_empty() {
        return line;
    }
    let exits: Vec<f64> = t.minima.iter().filter_map(|m| m.exit_slip).collect();
    let at_end = t.minima.iter().filter(|m| m.at_range_end).count();
    line.push_str(&format!(
        "; the margin θ1 − θv is smallest at slip {} ({at_end} of {} wheel × soil × load × speed \
         at the end of the measured range); ",
        range(&slips),
        t.minima.len(),
    ));
    if exits.is_empty() {
        line.push_str("θv stays on one side of θ1 over every range");
    } else {
        line.push_str(&format!(
            "θv leaves the contact in {} of them, at slip {}",
            exits.len(),
            range(&exits)
        ));
    }
    line
}

pub(crate) fn quantities(p: &Prediction) -> Quantities {
    Quantities {
        sinkage_m: Some(p.sinkage_m),
        drawbar_n: Some(p.drawbar_n),
        torque_nm: Some(p.torque_nm),
        rolling_resistance_n: Some(p.rolling_resistance_n),
        efficiency: p.efficiency,
    }
}

pub(crate) fn corrected_quantities(
    c: &Corrections,
    state: SoilState,
    wheel: &Wheel,
    point: &OperatingPoint,
    p: &Prediction,
) -> Quantities {
    let k = c.apply(state, wheel, point, p);
    Quantities {
        sinkage_m: Some(k.sinkage_m),
        drawbar_n: Some(k.drawbar_n),
        torque_nm: Some(k.torque_nm),
        rolling_resistance_n: Some(k.rolling_resistance_n),
        efficiency: tractive_efficiency(k.drawbar_n, k.torque_nm, wheel.radius_m(), point.slip()),
    }
}

/// The fit file's models as the fit crate's per-state models.
fn state_models(set: &ModelSet) -> StateModels {
    StateModels(
        set.states()
            .filter_map(|s| set.get(s).map(|m| (s, m.clone())))
            .collect(),
    )
}

/// The report's status of a fit record's status (the same variants).
fn status(s: SolverStatus) -> FitStatus {
    match s {
        SolverStatus::Converged => FitStatus::Converged,
        SolverStatus::IterationLimit => FitStatus::IterationLimit,
        SolverStatus::StepFailed => FitStatus::StepFailed,
        SolverStatus::Solved => FitStatus::Solved,
        SolverStatus::AlmostSolved => FitStatus::AlmostSolved,
        SolverStatus::PrimalInfeasible => FitStatus::PrimalInfeasible,
        SolverStatus::DualInfeasible => FitStatus::DualInfeasible,
        SolverStatus::MaxIterations => FitStatus::MaxIterations,
        SolverStatus::NumericalError => FitStatus::NumericalError,
    }
}

/// The error table rows for the report (the fit's one rule), quantities named in words, with
/// how many of each row's runs each model predicted (a model whose predictions all failed is
/// stated, not shown as a dash).
fn error_rows(
    rows: &[soilbin_model::fit_record::ErrorRow],
    runs: &[RunData],
    classical: &[Solve],
    model: Option<&[Solve]>,
    corrected: Option<&[Option<Quad>]>,
) -> Vec<ErrorRow> {
    rows.iter()
        .map(|r| {
            let solved = |ok: &dyn Fn(usize) -> bool| {
                runs.iter()
                    .enumerate()
                    .filter(|(i, x)| {
                        x.wheel_id == r.wheel
                            && x.state == r.soil_state
                            && x.measured(r.quantity).is_some()
                            && ok(*i)
                    })
                    .count()
            };
            ErrorRow {
                wheel: r.wheel.clone(),
                soil_state: r.soil_state.to_string(),
                quantity: r.quantity.label().to_string(),
                runs: r.runs,
                relative_to_load: r.relative_to_load,
                classical_mean: Some(r.classical_mean).filter(|v| v.is_finite()),
                classical_worst: Some(r.classical_worst).filter(|v| v.is_finite()),
                model_mean: r.model_mean,
                model_worst: r.model_worst,
                corrected_mean: r.corrected_mean,
                corrected_worst: r.corrected_worst,
                classical_solved: solved(&|i| classical[i].converged().is_some()),
                model_solved: model.map(|m| solved(&|i| m[i].converged().is_some())),
                corrected_solved: corrected.map(|c| solved(&|i| c[i].is_some())),
            }
        })
        .collect()
}

/// The report's form of a fit record's one-sided interval.
fn one_sided(o: &soilbin_model::fit_record::OneSided) -> soilbin_report::OneSided {
    use soilbin_model::fit_record::OneSided as F;
    match o {
        F::AtLowerBound => soilbin_report::OneSided::AtLowerBound,
        F::AtUpperBound => soilbin_report::OneSided::AtUpperBound,
        F::BlockedAbove(c) => soilbin_report::OneSided::BlockedAbove(c.clone()),
        F::BlockedBelow(c) => soilbin_report::OneSided::BlockedBelow(c.clone()),
    }
}

/// Fill the report's input from the sources. Every prediction comes from `Model::solve`.
pub fn build_input(s: &Sources, title: &str) -> Result<ReportInput> {
    let data = &s.data;
    let runs = &s.runs.input.runs;
    let mut notes = s.notes.clone();
    notes.push(match crate::runs::measured_gravity(&s.data) {
        Some(g) => format!(
            "Predictions at {} m/s², the gravity the runs were taken at (batch.toml's gravity_m_s2); soilbin predict --gravity predicts at another.",
            crate::table::short(g, 4)
        ),
        None => "Predictions at each run's own gravity: the batches were taken at different gravities (batch.toml's gravity_m_s2).".to_string(),
    });
    for k in &s.runs.skipped {
        notes.push(format!("Run {k}."));
    }
    let mut warnings = Vec::new();
    // The classical model's soil in the form the fit was made in.
    let form = match &s.fit {
        Some(f) if f.file.soils.values().any(|p| p.form() == SoilForm::Reece) => SoilForm::Reece,
        _ => SoilForm::Bekker,
    };
    let classical: Classical = classical(
        &s.runs.input,
        form,
        &soilbin_fit::LmOptions::default(),
        &mut warnings,
    )?;
    notes.extend(warnings.iter().map(|w| format!("Classical model: {w}.")));
    let classical_solves = predict_runs(runs, classical.models());
    let fitted = s.fit.as_ref().map(|f| state_models(&f.models));
    let model_solves: Option<Vec<Solve>> = fitted.as_ref().map(|m| predict_runs(runs, m));
    let corrections = s.fit.as_ref().and_then(|f| f.models.corrections().cloned());
    let corrected_quads: Option<Vec<Option<Quad>>> = match (&model_solves, &corrections) {
        (Some(m), Some(c)) => Some(tables::corrected(runs, m, c)),
        _ => None,
    };
    let has_effects = s
        .fit
        .as_ref()
        .is_some_and(|f| f.file.fit.as_ref().is_some_and(|r| !r.effects.is_empty()));
    let error_table = error_rows(
        &tables::error_table(
            runs,
            &classical_solves,
            model_solves.as_deref().filter(|_| has_effects),
            corrected_quads.as_deref(),
        ),
        runs,
        &classical_solves,
        model_solves.as_deref().filter(|_| has_effects),
        corrected_quads.as_deref(),
    );
    let efficiency_table = tables::efficiency_table(
        runs,
        &classical_solves,
        model_solves.as_deref().filter(|_| has_effects),
        corrected_quads.as_deref(),
    )
    .into_iter()
    .map(|e| soilbin_report::EfficiencyError {
        wheel: e.wheel,
        soil_state: e.soil_state.to_string(),
        runs: e.runs,
        classical_mean: e.classical_mean,
        classical_worst: e.classical_worst,
        model_mean: e.model_mean,
        model_worst: e.model_worst,
        corrected_mean: e.corrected_mean,
        corrected_worst: e.corrected_worst,
    })
    .collect();
    if let (Some(m), Some(f)) = (&model_solves, &s.fit)
        && !runs.is_empty()
        && m.iter().all(|x| x.converged().is_none())
    {
        notes.push(format!(
            "The fitted model's predictions all failed: its load balance converged for none of \
             the {} runs ({}), so the error table says \"none solved\" where its errors would be \
             and the corrected figures are empty.",
            runs.len(),
            f.from
        ));
    }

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
                edge_radius_m: (t.shape == ShapeKind::Drum).then_some(t.edge_radius_m),
            });
        }
    }
    // Smooth before lugged, cylinders before drums: SC, LC, SD, LD.
    wheels.sort_by_key(|w| (w.shape != "cylinder", w.lug_count > 0, w.id.clone()));

    let mut rows = Vec::with_capacity(runs.len());
    for (i, r) in runs.iter().enumerate() {
        let Some(t) = s.runs.trial(data, i) else {
            continue;
        };
        let corrected = match (&model_solves, &corrections) {
            (Some(m), Some(c)) => m[i]
                .converged()
                .map(|p| corrected_quantities(c, r.state, &r.wheel, &r.point, p)),
            (Some(m), None) => m[i].converged().map(quantities),
            _ => None,
        };
        rows.push(RunRow {
            trial_id: t.trial_id.clone(),
            batch: t.batch.clone(),
            condition: r.condition.clone(),
            wheel: r.wheel_id.clone(),
            soil_state: r.state.as_str().to_string(),
            load_n: r.point.load_n(),
            slip: r.point.slip(),
            speed_m_s: r.point.speed_m_s(),
            measured: Quantities {
                sinkage_m: t.sinkage_m,
                drawbar_n: t.drawbar_n,
                torque_nm: t.torque_nm,
                rolling_resistance_n: t.rolling_resistance_n,
                efficiency: t.efficiency,
            },
            measured_std: Quantities {
                sinkage_m: t.sinkage_std_m,
                drawbar_n: t.drawbar_std_n,
                torque_nm: t.torque_std_nm,
                rolling_resistance_n: None,
                efficiency: None,
            },
            classical: classical_solves[i].converged().map(quantities),
            corrected,
        });
    }

    // The prediction bands: the fit file's intervals, as `soilbin predict` writes them.
    let intervals = s
        .fit
        .as_ref()
        .and_then(|f| Intervals::of(&f.file, BAND_LEVEL));
    let slip_band = match (&s.fit, &intervals) {
        (_, Some(iv)) => BandInfo {
            level: Some(iv.level()),
            basis: if corrections.is_some() {
                format!(
                    "{}; around the corrected curves the parameter part is scaled by \
                     corrected/predicted and sd is the scatter around the corrected predictions \
                     (the correction factors' own uncertainty is not in the band)",
                    iv.covariance_source
                )
            } else {
                iv.covariance_source.clone()
            },
        },
        (Some(f), None) => BandInfo {
            level: None,
            basis: Intervals::missing(&f.file).to_string(),
        },
        (None, None) => BandInfo {
            level: None,
            basis: "no fitted model".to_string(),
        },
    };
    if slip_band.level.is_none() {
        notes.push(format!(
            "No prediction bands on the curves against slip: {}.",
            slip_band.basis
        ));
    }
    let curves = slip_curves(
        runs,
        &classical.models().0,
        fitted.as_ref().map(|m| &m.0),
        corrections.as_ref(),
        intervals.as_ref(),
    );
    let info = ClassicalInfo {
        a0: classical.a0(),
        a1: classical.a1(),
        runs: classical.runs,
        description: classical.describe(),
    };
    let (stress, sensitivity, sensitivity_point) =
        stress_and_sensitivity(runs, &classical.models().0, &info, &mut notes);
    // The θv analysis splits the model's stresses: the fitted model's (its effects; the
    // correction factors scale totals and split nothing), or the classical one without a fit.
    let theta_v = match (&fitted, &s.fit) {
        (Some(m), Some(f)) => crate::theta_v::study(
            runs,
            &m.0,
            format!(
                "{}: its soil, stress distribution and effects, without the correction factors \
                 (they scale the totals and split nothing)",
                f.from
            ),
        ),
        _ => crate::theta_v::study(runs, &classical.models().0, info.short()),
    };
    let gravity = match (&s.gravity, &s.fit) {
        (Some((g, set)), Some(f)) => Some(crate::gravity::study(
            runs, &f.file, &f.models, set, *g, &f.from,
        )),
        _ => None,
    };
    let time_series = lug_time_series(&s.catalog, &s.reader, data)?;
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
                    .map(|f| {
                        // A file's runs: the trials read from it (none for batch.toml and the
                        // soil tests).
                        let of: Vec<&&TrialSummary> =
                            trials.iter().filter(|t| t.file == f.path).collect();
                        let sum = |g: fn(&TrialSummary) -> u64| {
                            (!of.is_empty()).then(|| of.iter().map(|t| g(t)).sum())
                        };
                        FileRow {
                            path: f.path.clone(),
                            size_bytes: f.size_bytes,
                            sha256: f.sha256.clone(),
                            runs: (!of.is_empty()).then_some(of.len() as u64),
                            dropped_rows: sum(|t| t.dropped_rows),
                            spikes_removed: sum(|t| t.spikes_removed),
                        }
                    })
                    .collect(),
                trials: trials.len() as u64,
                dropped_rows: trials.iter().map(|t| t.dropped_rows).sum(),
                spikes_removed: trials.iter().map(|t| t.spikes_removed).sum(),
            }
        })
        .collect();
    let (mut coefficients, mut fits) = match s.fit.as_ref().and_then(|f| f.file.fit.as_ref()) {
        Some(rec) => fit_tables(rec),
        None => (Vec::new(), Vec::new()),
    };
    let discovery = s.discovery.as_ref().map(|d| {
        let group = "discovered model".to_string();
        coefficients.extend(d.final_stage.coefficients.iter().map(|c| CoefficientRow {
            group: group.clone(),
            name: c.name.clone(),
            value: c.value,
            std_err: c.std_err,
            ci95: c.ci95.map(|[a, b]| (a, b)),
            at_bound: c.at_bound,
            identifiable: c.identifiable,
            one_sided: c.one_sided.as_ref().map(one_sided),
        }));
        let f = &d.final_stage.fit;
        fits.push(FitSummary {
            group,
            points: f.points,
            parameters: f.parameters,
            reduced_chi2: f.reduced_chi2,
            aicc: f.aicc,
            bic: f.bic,
            r2: f.r2,
            status: status(f.status),
        });
        discovery_figures(d, runs)
    });
    if let Some(rec) = s.fit.as_ref().and_then(|f| f.file.fit.as_ref()) {
        notes.extend(rec.warnings.iter().map(|w| format!("Fit: {w}")));
        let per_state = crate::fit::per_state_text(&rec.per_state);
        if !per_state.is_empty() {
            notes.push(format!("Fit: {}", per_state.trim_end()));
        }
    }
    if let Some(f) = &s.fit {
        notes.push(format!("Corrected predictions: {}.", f.from));
    }
    Ok(ReportInput {
        title: title.to_string(),
        notes,
        soilbin_version: crate::VERSION.to_string(),
        classical: info,
        wheels,
        batches,
        runs: rows,
        error_table,
        efficiency_table,
        curves,
        slip_band,
        stress,
        theta_v,
        gravity,
        sensitivity,
        sensitivity_point,
        time_series,
        coefficients,
        fits,
        discovery,
    })
}

/// The fit record's problems as the report's tables: statistics per problem, every estimate
/// with its interval.
fn fit_tables(rec: &FitRecord) -> (Vec<CoefficientRow>, Vec<FitSummary>) {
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
            status: status(p.stats.status),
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
                one_sided: e.one_sided.as_ref().map(one_sided),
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

/// Slips per curve against slip: enough that a curve is smooth at the figures' size.
pub(crate) const CURVE_SLIPS: usize = 101;

/// The level of the prediction bands around the corrected curves against slip.
pub const BAND_LEVEL: f64 = 0.95;

/// The slips a wheel × soil state's curves are drawn at: `CURVE_SLIPS` from the smallest to
/// the largest measured slip of its runs (±0.05 around a single slip).
pub(crate) fn curve_slips(runs: &[&RunData]) -> Vec<f64> {
    let (mut lo, mut hi) = runs
        .iter()
        .map(|r| r.point.slip())
        .filter(|s| s.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
            (a.min(s), b.max(s))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (0.02, 0.7);
    }
    if hi - lo < 0.02 {
        (lo, hi) = ((lo - 0.05).max(0.0), hi + 0.05);
    }
    (0..CURVE_SLIPS)
        .map(|i| lo + (hi - lo) * i as f64 / (CURVE_SLIPS - 1) as f64)
        .collect()
}

/// The runs of one wheel × soil state by nominal load (`soilbin_report::load_levels`, the
/// figures' one rule), each level with the median measured speed of its runs: (level, speed
/// m/s, runs), the levels in increasing load.
pub(crate) fn load_groups<'a>(
    rs: &[&'a RunData],
) -> Vec<(soilbin_report::LoadLevel, f64, Vec<&'a RunData>)> {
    let levels = soilbin_report::load_levels(rs.iter().map(|r| r.point.load_n()));
    levels
        .iter()
        .enumerate()
        .filter_map(|(li, level)| {
            let members: Vec<&RunData> = rs
                .iter()
                .copied()
                .filter(|r| soilbin_report::level_of(&levels, r.point.load_n()) == Some(li))
                .collect();
            let mut speeds: Vec<f64> = members.iter().map(|r| r.point.speed_m_s()).collect();
            speeds.sort_by(f64::total_cmp);
            let speed = *speeds.get(speeds.len() / 2)?;
            Some((*level, speed, members))
        })
        .collect()
}

/// The curves against slip: per wheel × soil state × nominal load (`soilbin_report::load_levels`,
/// the figures' one rule, so a dead weight that scatters is one curve), at the level's median
/// load and the median measured speed of its runs, over the measured slip range of the wheel
/// × state ([`curve_slips`]); the classical model and the fitted one (corrected when the fit
/// file has corrections); the fitted curves with the fit's prediction band when `intervals`
/// are given ([`Intervals::at`], the intervals `soilbin predict` writes for the same point).
fn slip_curves(
    runs: &[RunData],
    classical: &BTreeMap<SoilState, Model>,
    fitted: Option<&BTreeMap<SoilState, Model>>,
    corrections: Option<&Corrections>,
    intervals: Option<&Intervals>,
) -> Vec<SlipCurve> {
    let mut groups: BTreeMap<(String, SoilState), Vec<&RunData>> = BTreeMap::new();
    for r in runs {
        groups
            .entry((r.wheel_id.clone(), r.state))
            .or_default()
            .push(r);
    }
    type Spec<'a> = (
        String,
        &'a RunData,
        f64,
        f64,
        ModelKind,
        &'a Model,
        Vec<f64>,
    );
    let mut specs: Vec<Spec> = Vec::new();
    for ((wheel, state), rs) in &groups {
        let slips = curve_slips(rs);
        for (level, speed, members) in load_groups(rs) {
            let Some(r0) = members.first().copied() else {
                continue;
            };
            for kind in [ModelKind::Classical, ModelKind::Corrected] {
                let model = match kind {
                    ModelKind::Classical => classical.get(state),
                    ModelKind::Corrected => fitted.and_then(|m| m.get(state)),
                };
                if let Some(model) = model {
                    specs.push((
                        wheel.clone(),
                        r0,
                        level.nominal_n,
                        speed,
                        kind,
                        model,
                        slips.clone(),
                    ));
                }
            }
        }
    }
    let mut jobs = Vec::new();
    let mut points = Vec::new();
    for (_, r0, load, speed, _, model, slips) in &specs {
        for &s in slips {
            let point = OperatingPoint::new(*load, s, *speed).ok();
            points.push(point);
            if let Some(point) = point {
                jobs.push(Job {
                    model,
                    wheel: r0.wheel,
                    point,
                });
            }
        }
    }
    let mut solves = solve_batch(&jobs).into_iter();
    let solved: Vec<Option<Solve>> = points
        .iter()
        .map(|p| p.and_then(|_| solves.next()))
        .collect();
    specs
        .iter()
        .enumerate()
        .map(|(k, (wheel, r0, load, speed, kind, model, slips))| {
            let at = |i: usize| {
                let at = k * CURVE_SLIPS + i;
                let p = solved
                    .get(at)
                    .and_then(|s| s.as_ref()?.converged().copied());
                p.zip(points.get(at).copied().flatten())
            };
            let values = (0..slips.len())
                .map(|i| match at(i) {
                    Some((p, point)) => match (kind, corrections) {
                        (ModelKind::Corrected, Some(c)) => {
                            corrected_quantities(c, r0.state, &r0.wheel, &point, &p)
                        }
                        _ => quantities(&p),
                    },
                    None => Quantities::default(),
                })
                .collect();
            let band = intervals
                .filter(|_| *kind == ModelKind::Corrected)
                .map(|iv| {
                    let (lo, hi) = (0..slips.len())
                        .map(|i| match at(i) {
                            Some((p, point)) => {
                                let corrected =
                                    corrections.map(|c| c.apply(r0.state, &r0.wheel, &point, &p));
                                let b = iv.at(
                                    model,
                                    r0.state,
                                    &r0.wheel,
                                    &point,
                                    &p,
                                    corrected.as_ref(),
                                );
                                band_quantities(b.corrected.unwrap_or(b.model))
                            }
                            None => (Quantities::default(), Quantities::default()),
                        })
                        .unzip();
                    SlipBand { lo, hi }
                });
            SlipCurve {
                wheel: wheel.clone(),
                soil_state: r0.state.as_str().to_string(),
                load_n: *load,
                speed_m_s: *speed,
                model: *kind,
                slip: slips.clone(),
                values,
                band,
            }
        })
        .collect()
}

/// The lower and the upper bounds of a point's intervals as the report's quantities (no
/// efficiency: it has no interval).
fn band_quantities(b: [Option<(f64, f64)>; 4]) -> (Quantities, Quantities) {
    let side = |f: fn((f64, f64)) -> f64| Quantities {
        sinkage_m: b[Quantity::Sinkage.index()].map(f),
        drawbar_n: b[Quantity::Drawbar.index()].map(f),
        torque_nm: b[Quantity::Torque.index()].map(f),
        rolling_resistance_n: b[Quantity::RollingResistance.index()].map(f),
        efficiency: None,
    };
    (side(|(lo, _)| lo), side(|(_, hi)| hi))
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
/// (or a 150 mm × 110 mm one) in natural soil (or the first state) at 60 N and slip 0.2, with
/// the classical model (its a0, a1 calibrated on the runs, stated in the description).
fn stress_and_sensitivity(
    runs: &[RunData],
    classical: &BTreeMap<SoilState, Model>,
    info: &ClassicalInfo,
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
        .map(|r| (r.wheel_id.clone(), r.wheel));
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
        "wheel {wheel_id}, {} soil, classical model (a0 = {:.4}, a1 = {:.4} calibrated on {} runs), {load:.0} N, slip {slip}",
        state.as_str(),
        info.a0,
        info.a1,
        info.runs
    );
    let params = model.parameters();
    let value = |name: &str| params.iter().find(|p| p.name == name).map(|p| p.value);
    let mut variations = Vec::new();
    // The frictional modulus in the soil's form: Bekker's kphi or Reece's k′φ.
    let reece = model.soil().is_reece();
    let soil_study: [(&str, &str, f64, [f64; 3]); 4] = [
        ("n", "n", 1.0, [0.8, 1.0, 1.2]),
        if reece {
            ("kphi_prime", "k′φ (-)", 1.0, [0.6, 1.0, 1.4])
        } else {
            ("kphi", "kphi (kN/m^(n+2))", 1e-3, [0.6, 1.0, 1.4])
        },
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
            // The legend gives r in mm: so does the title.
            parameter: "r (mm)".into(),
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
    let names = if reece {
        ["n", "kc_prime", "kphi_prime"]
    } else {
        ["n", "kc", "kphi"]
    };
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
fn lug_time_series(
    catalog: &Path,
    reader: &CatalogReader,
    data: &CatalogData,
) -> Result<Option<TimeSeries>> {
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
        .map_err(|source| WorkflowError::Catalog {
            action: "read the samples from",
            path: catalog.to_path_buf(),
            source: Box::new(source),
        })?;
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

/// Write the report folder: each file through the one atomic write; figures of an earlier
/// report that this one does not have are removed.
pub fn write_report(out: &Path, report: &Report) -> Result<()> {
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures).map_err(|e| output::OutputError::Refused {
        flag: "--out".into(),
        path: figures.clone(),
        why: format!(": cannot create the folder: {e}"),
    })?;
    for f in &report.figures {
        output::write_bytes(&figures.join(format!("{}.svg", f.id)), f.svg.as_bytes())?;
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
                std::fs::remove_file(e.path()).map_err(|source| output::OutputError::Write {
                    path: e.path(),
                    source: Box::new(source),
                })?;
            }
        }
    }
    output::write_bytes(&out.join("report.pdf"), &report.pdf)?;
    output::write_bytes(&out.join("report.html"), report.html.as_bytes())?;
    let summary = crate::to_json("summary.json", &report.summary)?;
    output::write_bytes(&out.join("summary.json"), summary.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::predict::{PointsSource, PredictSettings};
    use soilbin_ingest::catalog::{CatalogWriter, IngestSettings};

    /// The two example batches in a fresh catalog, and `soilbin fit`'s fit file of them.
    fn example_fit(dir: &Path) -> (PathBuf, PathBuf) {
        let catalog = dir.join("catalog");
        let mut w = CatalogWriter::open(&catalog).unwrap();
        for b in ["2011-05-natural", "2011-06-loose"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../datasets")
                .join(b);
            let batch = soilbin_ingest::read_batch(&path).unwrap();
            w.ingest(&batch, &IngestSettings::default()).unwrap();
        }
        drop(w);
        let fit = dir.join("fit.json");
        crate::fit::run(&crate::fit::FitSettings {
            catalog: catalog.clone(),
            batches: Vec::new(),
            options: crate::fit::default_options(),
            soil_test_error: None,
            out: fit.clone(),
        })
        .unwrap();
        (catalog, fit)
    }

    fn input_with(catalog: &Path, fit: &Path) -> ReportInput {
        let sources = resolve(&ReportSettings {
            catalog: catalog.to_path_buf(),
            batches: Vec::new(),
            fit: Some(fit.to_path_buf()),
            discovery: None,
            out: catalog.with_file_name("report"),
            gravity_m_s2: None,
        })
        .unwrap();
        build_input(&sources, "t").unwrap()
    }

    /// The line `soilbin report` prints about the θv analysis counts and ranges what the
    /// summary holds, and says so when θv never leaves the contact or nothing was searched.
    #[test]
    fn the_theta_v_line_counts_what_the_summary_holds() {
        use soilbin_report::summary::ThetaVSummary;
        use soilbin_report::{MarginMinimumRow, ThetaVRun};
        let run = |inside: bool| ThetaVRun {
            theta_v_in_contact: inside,
            ..Default::default()
        };
        let min = |slip: f64, end: bool, exit: Option<f64>| MarginMinimumRow {
            slip: Some(slip),
            at_range_end: end,
            exit_slip: exit,
            ..Default::default()
        };
        let mut t = ThetaVSummary {
            model: String::new(),
            method: String::new(),
            runs: vec![run(true), run(false), run(false)],
            minima: vec![
                min(0.25, false, Some(0.1)),
                min(0.6, true, None),
                min(0.6, true, Some(0.31)),
            ],
        };
        assert_eq!(
            theta_v_line(&t),
            "θv: in the contact in 1 of 3 runs at their measured sinkage; the margin θ1 − θv is \
             smallest at slip 0.250–0.600 (2 of 3 wheel × soil × load × speed at the end of the \
             measured range); θv leaves the contact in 2 of them, at slip 0.100–0.310"
        );
        t.minima.iter_mut().for_each(|m| m.exit_slip = None);
        assert!(
            theta_v_line(&t).ends_with("θv stays on one side of θ1 over every range"),
            "{}",
            theta_v_line(&t)
        );
        t.minima.clear();
        assert_eq!(
            theta_v_line(&t),
            "θv: in the contact in 1 of 3 runs at their measured sinkage"
        );
    }

    /// The θv analysis of the example fit, held against the fitted model through other paths:
    /// every run's row is the split at its measured sinkage (θ1 = acos(1 − z/r) of the centre
    /// plane); along every curve the parts add up to the drawbar pull `Model::solve` predicts;
    /// and every minimum, one per wheel × soil state × load × speed of the runs, agrees with a
    /// brute-force scan of 2,001 slips of `Model::solve`'s θ1 − θv over its range (slip to the
    /// scan's spacing, margin no larger than the scan's smallest; at a range end exactly when
    /// the scan's minimum is; θv leaving the contact where the scan's margin changes sign).
    #[test]
    fn theta_v_minima_agree_with_a_brute_force_scan_of_the_fitted_model() {
        let tmp = tempfile::tempdir().unwrap();
        let (catalog, fit) = example_fit(tmp.path());
        let input = input_with(&catalog, &fit);
        let t = input.theta_v.as_ref().unwrap();
        let (_, models) = read_model(&fit).unwrap();
        let (_, data) = load_catalog(&catalog, &[]).unwrap();
        let runs = from_catalog(&data).input.runs;
        assert!(
            t.model.contains("without the correction factors"),
            "{}",
            t.model
        );

        let measured = runs.iter().filter(|r| r.sinkage_m.is_some()).count();
        assert_eq!(t.runs.len(), measured);
        for row in &t.runs {
            let r = runs.iter().find(|r| r.trial_id == row.trial_id).unwrap();
            let z = r.sinkage_m.unwrap();
            let theta1 = (1.0 - z / r.wheel.radius_m()).acos();
            assert!(
                (row.entry_angle_rad - theta1).abs() < 1e-12,
                "{}",
                row.trial_id
            );
            assert_eq!(row.theta_v_rad, (1.0 - r.point.slip()).acos());
            assert_eq!(row.theta_v_in_contact, row.theta_v_rad <= theta1);
            let m = models.get(r.state).unwrap();
            let f = m.forces(&r.wheel, &r.point, z);
            let sum = row.drawbar_above_n + row.drawbar_below_n;
            assert!(
                (sum - f.drawbar_n).abs() < 1e-6 * r.point.load_n(),
                "{}",
                row.trial_id
            );
        }
        assert!(t.runs.iter().any(|r| r.theta_v_in_contact));
        assert!(t.runs.iter().any(|r| !r.theta_v_in_contact));

        let wheel_of = |id: &str| runs.iter().find(|r| r.wheel_id == id).unwrap().wheel;
        let state_of = |s: &str| s.parse::<SoilState>().unwrap();
        for c in &t.curves {
            let m = models.get(state_of(&c.soil_state)).unwrap();
            for (i, &s) in c.slip.iter().enumerate() {
                let p = OperatingPoint::new(c.load_n, s, c.speed_m_s).unwrap();
                let pred = *m.solve(&wheel_of(&c.wheel), &p).converged().unwrap();
                assert_eq!(c.theta_v_rad[i], (1.0 - s).acos());
                // The prediction's angle may come from its last, extrapolated secant step.
                let theta1 = c.entry_angle_rad[i].unwrap();
                assert!(
                    (theta1 - pred.entry_angle_rad).abs() < 1e-9,
                    "{theta1} vs {pred:?}"
                );
                let dp = c.drawbar_n[i].unwrap();
                assert!(
                    (dp - pred.drawbar_n).abs() < 1e-6 * c.load_n,
                    "{dp} vs {pred:?}"
                );
            }
        }

        // One minimum per wheel × state × load level × speed level of the runs: the runs add up.
        assert_eq!(t.minima.iter().map(|m| m.runs).sum::<usize>(), runs.len());
        let mut ends = 0;
        for row in &t.minima {
            let m = models.get(state_of(&row.soil_state)).unwrap();
            let wheel = wheel_of(&row.wheel);
            let n = 2001;
            let scan: Vec<(f64, f64)> = (0..n)
                .map(|i| {
                    let s = row.slip_lo + (row.slip_hi - row.slip_lo) * i as f64 / (n - 1) as f64;
                    let p = OperatingPoint::new(row.load_n, s, row.speed_m_s).unwrap();
                    let pred = *m.solve(&wheel, &p).converged().unwrap();
                    (s, pred.entry_angle_rad - pred.theta_v_rad)
                })
                .collect();
            let (s_min, m_min) = scan
                .iter()
                .copied()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            let step = (row.slip_hi - row.slip_lo) / (n - 1) as f64;
            let (slip, margin) = (row.slip.unwrap(), row.margin_rad.unwrap());
            assert!((slip - s_min).abs() <= step, "{row:?}: scan {s_min}");
            assert!(margin <= m_min + 1e-9, "{row:?}: scan {m_min}");
            let at_end = s_min == scan[0].0 || s_min == scan[n - 1].0;
            assert_eq!(row.at_range_end, at_end, "{row:?}");
            ends += usize::from(at_end);
            let exit = scan
                .windows(2)
                .find(|w| w[0].1 >= 0.0 && w[1].1 < 0.0)
                .map(|w| w[0].0);
            match (row.exit_slip, exit) {
                (Some(a), Some(b)) => assert!((a - b).abs() <= step, "{row:?}: scan {b}"),
                (None, None) => {}
                other => panic!("{row:?}: exit {other:?}"),
            }
        }
        assert!(ends > 0 && !t.minima.is_empty());
    }

    /// The band of every corrected curve lies around it and is what `soilbin predict` writes
    /// for the same wheel, state, load, slip and speed; without a fit record there is none.
    #[test]
    fn slip_curves_carry_predicts_intervals_and_none_without_a_fit_record() {
        let tmp = tempfile::tempdir().unwrap();
        let (catalog, fit) = example_fit(tmp.path());
        let input = input_with(&catalog, &fit);
        // Every curve: at least 100 slips, from the least to the largest measured slip of its
        // wheel × soil state, one per nominal load.
        for c in &input.curves {
            let slips: Vec<f64> = input
                .runs
                .iter()
                .filter(|r| r.wheel == c.wheel && r.soil_state == c.soil_state)
                .map(|r| r.slip)
                .collect();
            let lo = slips.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = slips.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert!(c.slip.len() >= 100, "{}", c.slip.len());
            assert!(
                (c.slip[0] - lo).abs() < 1e-12 && (c.slip[c.slip.len() - 1] - hi).abs() < 1e-12
            );
        }
        assert_eq!(input.slip_band.level, Some(BAND_LEVEL));
        assert!(
            input.slip_band.basis.contains("problem's covariance"),
            "{}",
            input.slip_band.basis
        );
        let (file, _) = read_model(&fit).unwrap();
        assert!(
            file.corrections.is_some(),
            "the default fit has corrections"
        );
        type Column = (&'static str, fn(&Quantities) -> Option<f64>);
        let quantities: [Column; 4] = [
            ("sinkage_corrected_{}_m", |q| q.sinkage_m),
            ("drawbar_corrected_{}_N", |q| q.drawbar_n),
            ("torque_corrected_{}_Nm", |q| q.torque_nm),
            ("rolling_resistance_corrected_{}_N", |q| {
                q.rolling_resistance_n
            }),
        ];

        // Every corrected curve has a band holding the curve strictly inside, at every slip
        // with a prediction, for the four quantities; the classical curves have none.
        let mut points = String::from(
            "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,lug_thickness_m,soil_state,load_N,slip,speed_mm_s\n",
        );
        let mut expected: Vec<(Quantities, Quantities, Quantities)> = Vec::new();
        let mut banded = 0;
        let (_, data) = load_catalog(&catalog, &[]).unwrap();
        for c in &input.curves {
            let Some(b) = &c.band else {
                assert_eq!(
                    c.model,
                    ModelKind::Classical,
                    "{} {}",
                    c.wheel,
                    c.soil_state
                );
                continue;
            };
            assert_eq!(c.model, ModelKind::Corrected);
            banded += 1;
            assert_eq!((b.lo.len(), b.hi.len()), (c.slip.len(), c.slip.len()));
            // The wheel's geometry, for the points file.
            let t = data.trials.iter().find(|t| t.wheel == c.wheel).unwrap();
            for (i, v) in c.values.iter().enumerate() {
                for (name, get) in quantities {
                    match (get(v), get(&b.lo[i]), get(&b.hi[i])) {
                        (Some(v), Some(lo), Some(hi)) => assert!(
                            lo < v && v < hi,
                            "{name} {} {} slip {}: {lo} < {v} < {hi}",
                            c.wheel,
                            c.soil_state,
                            c.slip[i]
                        ),
                        (None, None, None) => {}
                        other => panic!("{name} at slip {}: {other:?}", c.slip[i]),
                    }
                }
                assert_eq!(b.lo[i].efficiency, None);
                if v.sinkage_m.is_none() {
                    continue;
                }
                points.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{},{}\n",
                    t.radius_m,
                    t.width_m,
                    t.shape.as_str(),
                    t.edge_radius_m,
                    t.lug_count,
                    t.lug_height_m,
                    t.lug_thickness_m,
                    c.soil_state,
                    c.load_n,
                    c.slip[i],
                    c.speed_m_s * 1000.0
                ));
                expected.push((*v, b.lo[i], b.hi[i]));
            }
        }
        let corrected_curves = input
            .curves
            .iter()
            .filter(|c| c.model == ModelKind::Corrected)
            .count();
        assert!(
            banded > 0 && banded == corrected_curves,
            "{banded} of {corrected_curves}"
        );

        // `soilbin predict` of the same points with the same fit file: the band is its
        // corrected intervals, to 1e-6 of the band's half-width (the speed goes through mm/s
        // and back, which may move the solve in its last digits).
        let csv_in = tmp.path().join("points.csv");
        std::fs::write(&csv_in, points).unwrap();
        let pred = tmp.path().join("pred.csv");
        crate::predict::run(&PredictSettings {
            model: fit.clone(),
            points: PointsSource::File(csv_in),
            out: pred.clone(),
            level: BAND_LEVEL,
            gravity_m_s2: None,
        })
        .unwrap();
        let mut r = csv::Reader::from_path(&pred).unwrap();
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        assert_eq!(rows.len(), expected.len());
        for (row, (v, lo, hi)) in rows.iter().zip(&expected) {
            for (name, get) in quantities {
                let cell =
                    |side: &str| -> f64 { row[col(&name.replace("{}", side))].parse().unwrap() };
                let (lo, hi) = (get(lo).unwrap(), get(hi).unwrap());
                let tol = 1e-6 * (hi - lo) / 2.0 + 1e-12;
                assert!(
                    (cell("lo") - lo).abs() <= tol && (cell("hi") - hi).abs() <= tol,
                    "{name}: report [{lo}, {hi}] around {:?}, predict [{}, {}]",
                    get(v),
                    cell("lo"),
                    cell("hi")
                );
            }
        }

        // The same fit file without its fit record: no band, and the input says why.
        let mut bare = file.clone();
        bare.fit = None;
        let bare_path = tmp.path().join("model.json");
        std::fs::write(&bare_path, crate::to_json("model", &bare).unwrap()).unwrap();
        let input = input_with(&catalog, &bare_path);
        assert_eq!(input.slip_band.level, None);
        assert!(
            input.slip_band.basis.contains("no fit record"),
            "{}",
            input.slip_band.basis
        );
        assert!(input.curves.iter().all(|c| c.band.is_none()));
        assert!(
            input.curves.iter().any(|c| c.model == ModelKind::Corrected),
            "the corrected curves are still drawn"
        );
        assert!(
            input
                .notes
                .iter()
                .any(|n| n.starts_with("No prediction bands")),
            "{:?}",
            input.notes
        );
    }
}
