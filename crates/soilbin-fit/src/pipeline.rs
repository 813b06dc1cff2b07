//! The whole fit of `soilbin fit`: soil parameters per state from the soil tests (or given),
//! stress calibration, effect coefficients, correction factors, statistics, error tables,
//! sensitivity to soil-test error and the bootstrap; the result is a model file with a typed
//! `fit` section.

use crate::classical::{Classical, check_wheel_status};
use crate::corrections::{CorrectionFit, CorrectionOptions, fit_corrections};
use crate::error::FitError;
use crate::lm::{LmOptions, VarBound};
use crate::sensitivity::{SensitivityOptions, soil_sensitivity};
use crate::soiltests::{PlateData, ProblemFit, ShearData};
use crate::stats::{Analysis, Estimate, FitStats};
use crate::tables;
use crate::wheel::{RunData, Scales, StateModels, WheelFit, fit_wheel_runs, predict_runs};
use rayon::prelude::*;
use soilbin_model::fit_record::OneSided;
use soilbin_model::fit_record::{
    ConfoundedRecord, ErrorRow, EstimateRecord, FitRecord, IntervalMethod, NotFitted,
    ProblemRecord, SoilSource, SolverStatus, StatsRecord,
};
use soilbin_model::rng::Rng;
use soilbin_model::{
    Corrections, Design, EffectId, Effects, Model, ModelFile, Quantity, SoilForm, SoilParams,
    SoilState, Solve,
};
use std::collections::BTreeMap;

/// Everything the fit reads (the CLI builds it from the catalog).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitInput {
    pub runs: Vec<RunData>,
    pub plate_tests: Vec<PlateData>,
    pub shear_tests: Vec<ShearData>,
    /// `[soil_parameters.<state>]` of the batches.
    pub given: Vec<(SoilState, SoilParams)>,
    /// Batch names (for the record).
    pub batches: Vec<String>,
    /// `[soil_state.<state>] density_kg_m3` of the batches: (state, bulk density kg/m³).
    pub densities: Vec<(SoilState, f64)>,
    /// The gravity the runs and soil tests were taken at, m/s², when the batches share one.
    pub gravity_m_s2: Option<f64>,
}

/// Which effects to fit.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum EffectsChoice {
    None,
    /// Every effect the design can identify (`EffectId::identifiable`).
    #[default]
    All,
    /// These effects; one the design cannot identify is refused.
    List(Vec<EffectId>),
}

impl std::str::FromStr for EffectsChoice {
    type Err = FitError;
    fn from_str(s: &str) -> Result<Self, FitError> {
        match s.trim() {
            "none" => Ok(EffectsChoice::None),
            "all" => Ok(EffectsChoice::All),
            list => list
                .split(',')
                .map(|id| {
                    id.trim()
                        .parse::<EffectId>()
                        .map_err(|_| FitError::UnknownEffect(id.trim().to_string()))
                })
                .collect::<Result<Vec<_>, _>>()
                .map(EffectsChoice::List),
        }
    }
}

/// Settings of the whole fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    pub effects: EffectsChoice,
    pub corrections: bool,
    /// Bootstrap resamples (0: none).
    pub bootstrap: u32,
    pub seed: u64,
    pub lm: LmOptions,
    pub correction: CorrectionOptions,
    pub sensitivity_samples: usize,
    /// The laboratory's stated soil-test error, for the sensitivity (None: the plate fit's
    /// covariance).
    pub soil_test_error: Option<soilbin_model::fit_record::SoilTestError>,
    /// soilbin version for the record.
    pub version: Option<String>,
    /// The pressure–sinkage form the plate tests are fitted in (Bekker's by default).
    pub soil_form: SoilForm,
    /// Whether a0, a1 and the effects' coefficients may be fitted per soil state
    /// ([`crate::per_state`]: the rule).
    pub per_state: crate::per_state::PerStateChoice,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            effects: EffectsChoice::All,
            corrections: true,
            bootstrap: 0,
            seed: 1,
            lm: LmOptions::default(),
            correction: CorrectionOptions::default(),
            sensitivity_samples: 200,
            soil_test_error: None,
            version: None,
            soil_form: SoilForm::Bekker,
            per_state: crate::per_state::PerStateChoice::Auto,
        }
    }
}

/// The result: the model file (with corrections and the fit record) and the pieces.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOutcome {
    pub model_file: ModelFile,
    /// The classical model: the soil by the one rule, a0 and a1 calibrated, no effects (its
    /// calibration's covariance without the soil-test propagation; `calibration` has it).
    pub classical: Classical,
    /// The model of the file (effects fitted).
    pub fitted: StateModels,
    pub calibration: WheelFit,
    pub effects_fit: Option<WheelFit>,
    pub effects: Vec<EffectId>,
    pub corrections: Option<(Corrections, Vec<CorrectionFit>)>,
    /// Soil-test problems per state (absent where the state's parameters were given).
    pub soil_fits: Vec<ProblemFit>,
}

impl FitOutcome {
    pub fn record(&self) -> Option<&FitRecord> {
        self.model_file.fit.as_ref()
    }
}

fn opt(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn stats_record(s: &FitStats) -> StatsRecord {
    StatsRecord {
        points: s.points,
        parameters: s.parameters,
        residual_norm: s.residual_norm,
        reduced_chi2: opt(s.reduced_chi2),
        aic: opt(s.aic),
        aicc: opt(s.aicc),
        bic: opt(s.bic),
        r2: opt(s.r2),
        status: s.status,
        iterations: s.iterations,
    }
}

fn estimate_record(e: &Estimate, b: Option<&VarBound>) -> EstimateRecord {
    EstimateRecord {
        name: e.name.clone(),
        value: e.value,
        std_err: e.std_err.and_then(opt),
        ci95: e
            .ci95
            .and_then(|(a, b)| (a.is_finite() && b.is_finite()).then_some([a, b])),
        bootstrap_ci95: None,
        at_bound: e.at_bound,
        identifiable: e.identifiable,
        lower: b.and_then(|b| opt(b.lower)),
        upper: b.and_then(|b| opt(b.upper)),
        given: None,
        one_sided: e.one_sided.clone(),
    }
}

/// A problem's record from its estimates, covariance and correlation.
#[allow(clippy::too_many_arguments)]
pub fn problem_record(
    problem: &str,
    residual: &str,
    estimates: &[Estimate],
    bounds: &[VarBound],
    covariance: &[Vec<f64>],
    correlation: &[Vec<f64>],
    stats: &FitStats,
    left_out: usize,
) -> ProblemRecord {
    let has: Vec<bool> = estimates.iter().map(|e| e.std_err.is_some()).collect();
    ProblemRecord {
        problem: problem.to_string(),
        residual: residual.to_string(),
        stats: stats_record(stats),
        left_out,
        active_constraints: Vec::new(),
        interval_method: IntervalMethod::CurveFit,
        estimates: estimates
            .iter()
            .enumerate()
            .map(|(i, e)| estimate_record(e, bounds.get(i)))
            .collect(),
        correlation: correlation
            .iter()
            .enumerate()
            .map(|(a, row)| {
                row.iter()
                    .enumerate()
                    .map(|(b, v)| (has[a] && has[b] && v.is_finite()).then_some(*v))
                    .collect()
            })
            .collect(),
        covariance: covariance
            .iter()
            .map(|row| {
                row.iter()
                    .map(|v| if v.is_finite() { *v } else { 0.0 })
                    .collect()
            })
            .collect(),
    }
}

fn analysis_record(
    problem: &str,
    residual: &str,
    a: &Analysis,
    b: &[VarBound],
    left_out: usize,
) -> ProblemRecord {
    problem_record(
        problem,
        residual,
        &a.estimates,
        b,
        &a.covariance,
        &a.correlation,
        &a.stats,
        left_out,
    )
}

fn wheel_record(problem: &str, w: &WheelFit, soil_propagated: bool) -> ProblemRecord {
    let residual = if soil_propagated {
        "(predicted - measured) / RMS(measured), per quantity (sinkage, drawbar pull, torque); standard errors include the soil-test covariance propagated through the fit"
    } else {
        "(predicted - measured) / RMS(measured), per quantity (sinkage, drawbar pull, torque)"
    };
    let mut rec = problem_record(
        problem,
        residual,
        &w.estimates,
        &w.bounds,
        &w.covariance,
        &w.correlation,
        &w.stats,
        0,
    );
    rec.active_constraints = w.active_constraints.clone();
    if soil_propagated {
        rec.interval_method = IntervalMethod::CurveFitWithSoil;
    }
    rec
}

/// Add the soil-test uncertainty to a wheel-run fit's covariance: the wheel-run estimates β̂
/// depend on the soil parameters θ held at their soil-test values through
/// ∂β̂/∂θ = −(JᵀJ)⁻¹ JᵀJ_θ, so Cov(β̂) = s²(JᵀJ)⁻¹ + G Σ_θ Gᵀ with Σ_θ the soil fits'
/// covariance (plate and shear fits independent, states independent). Returns whether
/// anything was added.
fn propagate_soil(
    fit: &mut WheelFit,
    runs: &[RunData],
    soil_fits: &[ProblemFit],
    scales: &Scales,
) -> Result<bool, FitError> {
    let s2 = fit.stats.reduced_chi2;
    if !(s2.is_finite() && s2 > 0.0) || soil_fits.is_empty() {
        return Ok(false);
    }
    let mut cols: Vec<(Option<SoilState>, &str)> = Vec::new();
    let mut sigma_idx: Vec<(usize, usize)> = Vec::new(); // (soil fit, estimate index)
    for (fi, f) in soil_fits.iter().enumerate() {
        let Some(state) = f
            .problem
            .split('.')
            .nth(1)
            .and_then(|s| s.parse::<SoilState>().ok())
        else {
            continue;
        };
        for (ei, e) in f.analysis.estimates.iter().enumerate() {
            if e.std_err.is_some() {
                cols.push((Some(state), e.name.as_str()));
                sigma_idx.push((fi, ei));
            }
        }
    }
    if cols.is_empty() {
        return Ok(false);
    }
    let q = cols.len();
    let k = fit.estimates.len();
    let free: Vec<(Option<SoilState>, &str)> = fit
        .estimates
        .iter()
        .map(|e| crate::wheel::split_label(&e.name))
        .collect();
    let j = crate::wheel::residual_jacobian(runs, &fit.models, &free, scales)?;
    let js = crate::wheel::residual_jacobian(runs, &fit.models, &cols, scales)?;
    // A = JᵀJ_θ (k × q); G = −(cov/s²)·A.
    let mut a = vec![vec![0.0; q]; k];
    for (rj, rs) in j.iter().zip(&js) {
        for x in 0..k {
            if rj[x] == 0.0 {
                continue;
            }
            for y in 0..q {
                a[x][y] += rj[x] * rs[y];
            }
        }
    }
    let mut g = vec![vec![0.0; q]; k];
    for x in 0..k {
        for y in 0..q {
            g[x][y] = -(0..k).map(|z| fit.covariance[x][z] * a[z][y]).sum::<f64>() / s2;
        }
    }
    // Different soil-test problems are independent, but for Reece's k′c = A/c, which carries
    // its state's c and with it c's covariances with φ and K (`soiltests::reece_c_covariance`).
    let reece_link = |(fa, ea): (usize, usize), (fb, eb): (usize, usize)| -> f64 {
        let (pa, pb) = (&soil_fits[fa], &soil_fits[fb]);
        let (Some(sa), Some(sb)) = (
            pa.problem.strip_prefix("plate."),
            pb.problem.strip_prefix("shear."),
        ) else {
            return 0.0;
        };
        let a = &pa.analysis.estimates[ea];
        let Some(ci) = pb.analysis.estimates.iter().position(|e| e.name == "c") else {
            return 0.0;
        };
        if sa != sb || a.name != "kc_prime" {
            return 0.0;
        }
        let c = pb.analysis.estimates[ci].value;
        crate::soiltests::reece_c_covariance(a.value, c, pb.analysis.covariance[ci][eb])
    };
    let sigma = |u: usize, v: usize| -> f64 {
        let (fu, eu) = sigma_idx[u];
        let (fv, ev) = sigma_idx[v];
        if fu == fv {
            soil_fits[fu].analysis.covariance[eu][ev]
        } else {
            reece_link((fu, eu), (fv, ev)) + reece_link((fv, ev), (fu, eu))
        }
    };
    let mut gs = vec![vec![0.0; q]; k];
    for x in 0..k {
        for v in 0..q {
            gs[x][v] = (0..q).map(|u| g[x][u] * sigma(u, v)).sum();
        }
    }
    for x in 0..k {
        for z in 0..k {
            let add: f64 = (0..q).map(|v| gs[x][v] * g[z][v]).sum();
            fit.covariance[x][z] += add;
        }
    }
    let dof = fit.stats.points.saturating_sub(fit.stats.parameters);
    let t = crate::stats::t975(dof);
    for (x, e) in fit.estimates.iter_mut().enumerate() {
        if let Some(old) = e.std_err {
            let se = fit.covariance[x][x].max(0.0).sqrt();
            let b = &fit.bounds[x];
            e.std_err = Some(se);
            let (lo, hi) = crate::stats::interval(e.value, se, t, b);
            // An interval an active constraint shortened stays shortened on that side, its
            // along-the-constraint half-width scaled as the standard error grew.
            let grow = if old > 0.0 { se / old } else { 1.0 };
            e.ci95 = Some(match (&e.one_sided, e.ci95) {
                (Some(OneSided::BlockedAbove(_)), Some((_, h))) => {
                    (lo, (e.value + (h - e.value) * grow).min(hi))
                }
                (Some(OneSided::BlockedBelow(_)), Some((l, _))) => {
                    ((e.value - (e.value - l) * grow).max(lo), hi)
                }
                _ => (lo, hi),
            });
        }
    }
    for x in 0..k {
        for z in 0..k {
            if fit.estimates[x].std_err.is_some() && fit.estimates[z].std_err.is_some() {
                fit.correlation[x][z] =
                    fit.covariance[x][z] / (fit.covariance[x][x] * fit.covariance[z][z]).sqrt();
            }
        }
    }
    Ok(true)
}

/// The effect ids to fit.
pub fn choose_effects(choice: &EffectsChoice, runs: &[RunData]) -> Result<Vec<EffectId>, FitError> {
    let design = Design::of(runs.iter().map(|r| (&r.wheel, &r.point)));
    match choice {
        EffectsChoice::None => Ok(Vec::new()),
        EffectsChoice::All => Ok(EffectId::ALL
            .into_iter()
            .filter(|id| id.identifiable(&design).is_ok())
            .collect()),
        EffectsChoice::List(ids) => {
            for id in ids {
                id.identifiable(&design)
                    .map_err(|why| FitError::EffectNotIdentifiable {
                        id: id.as_str().to_string(),
                        why: why.to_string(),
                    })?;
            }
            let mut v = ids.clone();
            v.sort();
            v.dedup();
            Ok(v)
        }
    }
}

/// The free parameter names of the effects in `model`.
fn effect_params(model: &Model, ids: &[EffectId]) -> Vec<&'static str> {
    model
        .parameters()
        .into_iter()
        .map(|p| p.name)
        .filter(|n| {
            ids.iter()
                .any(|id| n.split('.').next() == Some(id.as_str()))
        })
        .collect()
}

fn warn_estimates(problem: &str, est: &[Estimate], warnings: &mut Vec<String>) {
    for e in est {
        if e.at_bound {
            warnings.push(format!(
                "{problem}: {} = {:.4e} is at a bound",
                e.name, e.value
            ));
        }
        if !e.identifiable {
            warnings.push(format!(
                "{problem}: {} is not identifiable from this design (a near-singular direction of the Jacobian)",
                e.name
            ));
        }
    }
}

/// A fit with as many free parameters as independent pieces of data can pass through every one
/// of them (R² near 1) and its values then say nothing.
fn warn_dof(problem: &str, parameters: usize, data: usize, what: &str, warnings: &mut Vec<String>) {
    if parameters >= data {
        warnings.push(format!(
            "{problem}: {parameters} free parameters from {data} {what}: the fit can pass through every one of them (R² near 1) and its values are not determined by the data; use more {what} or fewer parameters"
        ));
    }
}

/// The cells (wheel × soil state × quantity) whose mean error the correction factors make worse
/// than the model's own (the classical model's when no effect was fitted).
fn warn_worse_cells(rows: &[ErrorRow], warnings: &mut Vec<String>) {
    let worse: Vec<String> = rows
        .iter()
        .filter_map(|r| {
            let before = r.model_mean.unwrap_or(r.classical_mean);
            let after = r.corrected_mean?;
            // Worse by at least 0.1 percentage point or 1 % of the error: factors of 1 (not
            // fitted) leave the model's own value, to rounding.
            (after > before + (0.001f64).max(0.01 * before)).then(|| {
                format!(
                    "{} {} {} {:.1} % -> {:.1} %",
                    r.wheel,
                    r.soil_state,
                    r.quantity,
                    100.0 * before,
                    100.0 * after
                )
            })
        })
        .collect();
    if !worse.is_empty() {
        warnings.push(format!(
            "corrections: the correction factors make the mean error worse in {} of {} wheel × state × quantity cells ({}): the factors are shared across wheels and states and do not fit every cell",
            worse.len(),
            rows.len(),
            worse.join(", ")
        ));
    }
}

/// Pairs of fitted effects whose scaled sensitivity columns, after removing a0's and a1's,
/// span nearly the same directions (the smallest principal angle's cosine above 0.95, the
/// discovery's threshold).
fn confounded_effects(
    runs: &[RunData],
    models: &StateModels,
    effects: &[EffectId],
    scales: &Scales,
) -> Vec<ConfoundedRecord> {
    use crate::linalg::{max_principal_cos, orthonormal_basis, project_out};
    let transpose = |m: Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        let k = m.first().map_or(0, Vec::len);
        (0..k)
            .map(|j| m.iter().map(|row| row[j]).collect())
            .collect()
    };
    let cols = |names: &[&str]| -> Option<Vec<Vec<f64>>> {
        let c: Vec<(Option<SoilState>, &str)> = names.iter().map(|n| (None, *n)).collect();
        crate::wheel::residual_jacobian(runs, models, &c, scales)
            .ok()
            .map(transpose)
    };
    let Some(base) = cols(&["a0", "a1"]) else {
        return Vec::new();
    };
    let basis = orthonormal_basis(&base, 1e-8);
    let spaces: Vec<(EffectId, Vec<Vec<f64>>)> = effects
        .iter()
        .filter_map(|&id| {
            let c = cols(id.parameter_names())?;
            let (proj, _) = project_out(&c, &basis);
            Some((id, orthonormal_basis(&proj, 1e-6)))
        })
        .collect();
    let mut out = Vec::new();
    for i in 0..spaces.len() {
        for j in i + 1..spaces.len() {
            let (a, b) = (spaces[i].0, spaces[j].0);
            let cos = if same_wheels(runs, a, b) {
                1.0
            } else {
                max_principal_cos(&spaces[i].1, &spaces[j].1)
            };
            if cos > 0.95 {
                out.push(ConfoundedRecord {
                    a: a.as_str().into(),
                    b: b.as_str().into(),
                    cos,
                });
            }
        }
    }
    out
}

/// Whether two effects act on exactly the same wheels of these runs, and not on every wheel
/// (every lugged wheel is a drum and every drum lugged): the design cannot tell them apart
/// whatever their sensitivities (reported as |cos| = 1).
pub fn same_wheels(runs: &[RunData], a: EffectId, b: EffectId) -> bool {
    let set = |id: EffectId| {
        let mut v: Vec<&str> = runs
            .iter()
            .filter(|r| id.applies_to(&r.wheel))
            .map(|r| r.wheel_id.as_str())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    let mut all: Vec<&str> = runs.iter().map(|r| r.wheel_id.as_str()).collect();
    all.sort_unstable();
    all.dedup();
    let (sa, sb) = (set(a), set(b));
    !sa.is_empty() && sa == sb && sa.len() < all.len()
}

/// Percentile interval.
fn percentile_ci(mut v: Vec<f64>) -> Option<[f64; 2]> {
    v.retain(|x| x.is_finite());
    if v.len() < 2 {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let pos = p * (v.len() - 1) as f64;
        let lo = pos.floor() as usize;
        let hi = pos.ceil() as usize;
        v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
    };
    Some([q(0.025), q(0.975)])
}

/// The whole fit.
pub fn fit_all(input: &FitInput, opts: &FitOptions) -> Result<FitOutcome, FitError> {
    if input.runs.is_empty() {
        return Err(FitError::NoRuns);
    }
    let mut warnings = Vec::new();
    let mut problems = Vec::new();
    // 1. Soil parameters per state (the one rule), 2. the stress calibration with the soil
    // held: together the one definition of "classical".
    let classical_fit =
        crate::classical::classical(input, opts.soil_form, &opts.lm, &mut warnings)?;
    let conditions = crate::wheel::condition_count(&input.runs);
    let mut confounded = Vec::new();
    let not_measured: Vec<Quantity> = Quantity::ALL
        .into_iter()
        .filter(|&q| input.runs.iter().all(|r| r.measured(q).is_none()))
        .collect();
    for q in &not_measured {
        warnings.push(format!(
            "no run measures {}: it is left out of the residuals, the correction factors and the error table",
            q.label()
        ));
    }
    let states: Vec<SoilState> = classical_fit.soils.iter().map(|s| s.state).collect();
    let mut soils = Vec::new();
    let mut soil_fits = Vec::new();
    for s in &classical_fit.soils {
        for (fit, residual) in [
            (&s.plate_fit, "ln p_model - ln p_measured"),
            (
                &s.shear_fit,
                "(tau_model - tau_measured) / shear strength of the test",
            ),
        ] {
            if let Some(f) = fit {
                let mut rec =
                    analysis_record(&f.problem, residual, &f.analysis, &f.bounds, f.left_out);
                rec.interval_method = f.interval_method;
                if f.interval_method == IntervalMethod::CurveFit {
                    warnings.push(format!(
                        "{}: the intervals are the curve fit's alone; the error from one test to the next, which the soil parameters carry, needs replicate tests (two or more at one {}, four or more in all)",
                        f.problem,
                        if f.problem.starts_with("plate") {
                            "plate width"
                        } else {
                            "normal stress"
                        }
                    ));
                }
                if let Some(g) = s.given {
                    for e in &mut rec.estimates {
                        e.given = match e.name.as_str() {
                            "kc" => Some(g.kc),
                            "kphi" => Some(g.kphi),
                            "n" => Some(g.n),
                            "c" => Some(g.c),
                            "phi_deg" => Some(g.phi_deg),
                            "K" => Some(g.k),
                            _ => None,
                        };
                    }
                }
                warn_estimates(&f.problem, &f.analysis.estimates, &mut warnings);
                if f.analysis.stats.status == SolverStatus::IterationLimit {
                    warnings.push(format!(
                        "{}: the iteration stopped at its limit; the values are the best point found",
                        f.problem
                    ));
                }
                if f.left_out > 0 {
                    warnings.push(format!(
                        "{}: {} points left out (not positive)",
                        f.problem, f.left_out
                    ));
                }
                problems.push(rec);
                soil_fits.push(f.clone());
            }
        }
        soils.push(SoilSource {
            soil_state: s.state,
            source: s.origin(),
            description: s.describe(),
            used: s.spec,
            given: s.given,
        });
    }
    let scales = Scales::of(&input.runs);
    let mut calibration = classical_fit.calibration.clone();
    warn_dof(
        "calibration",
        2,
        conditions,
        "test conditions",
        &mut warnings,
    );
    let prop = propagate_soil(&mut calibration, &input.runs, &soil_fits, &scales)?;
    warn_estimates("calibration", &calibration.estimates, &mut warnings);
    problems.push(wheel_record("calibration", &calibration, prop));
    let classical = calibration.models.clone();

    // 3. Effect coefficients (a0, a1 free too), per soil state where the rule says so.
    let effects = choose_effects(&opts.effects, &input.runs)?;
    let mut per_state = Vec::new();
    let (fitted, effects_fit) = if effects.is_empty() {
        (classical.clone(), None)
    } else {
        // Where each effect starts (and its fixed references): the model crate's one rule,
        // which the discovery uses too.
        let design = Design::of(input.runs.iter().map(|r| (&r.wheel, &r.point)));
        let mut start = BTreeMap::new();
        for (&s, m) in &classical.0 {
            let mut e = Effects::none();
            for id in &effects {
                e = e.with(id.start_effect(&design));
            }
            start.insert(s, m.with_effects(e)?);
        }
        let start = StateModels(start);
        let first = start.0.values().next().ok_or(FitError::NoRuns)?;
        let mut free: Vec<&str> = vec!["a0", "a1"];
        free.extend(effect_params(first, &effects));
        let fit = fit_wheel_runs(&input.runs, &start, &free, &scales, &opts.lm)?;
        check_wheel_status("effects", &fit, &mut warnings)?;
        let propagate = |f: &mut WheelFit| propagate_soil(f, &input.runs, &soil_fits, &scales);
        let decision = crate::per_state::decide(
            opts.per_state,
            &input.runs,
            fit,
            &free,
            &effects,
            &scales,
            &opts.lm,
            &propagate,
        )?;
        per_state = decision.groups;
        let mut fit = decision.fit;
        if decision.changed {
            check_wheel_status("effects", &fit, &mut warnings)?;
        }
        warn_dof(
            "effects",
            fit.estimates.len(),
            conditions,
            "test conditions",
            &mut warnings,
        );
        confounded = confounded_effects(&input.runs, &fit.models, &effects, &scales);
        for c in &confounded {
            warnings.push(format!(
                "effects: {} and {} cannot be told apart on these runs (|cos| = {:.3} between their sensitivities; 1 when they act on the same wheels only): their values trade off and neither is determined alone; runs that vary one without the other would separate them",
                c.a, c.b, c.cos
            ));
        }
        let prop = propagate_soil(&mut fit, &input.runs, &soil_fits, &scales)?;
        warn_estimates("effects", &fit.estimates, &mut warnings);
        problems.push(wheel_record("effects", &fit, prop));
        (fit.models.clone(), Some(fit))
    };

    // 4. Correction factors against the file's model.
    let classical_solves = predict_runs(&input.runs, &classical);
    let model_solves: Vec<Solve> = if effects_fit.is_some() {
        predict_runs(&input.runs, &fitted)
    } else {
        classical_solves.clone()
    };
    let mut not_fitted = Vec::new();
    let corrections = if opts.corrections {
        let (c, fits, skipped) = fit_corrections(&input.runs, &model_solves, &opts.correction)?;
        for (q, why) in skipped {
            warnings.push(format!(
                "corrections.{q}: not fitted ({why}); its factor is 1"
            ));
            not_fitted.push(NotFitted {
                quantity: q,
                reason: why,
            });
        }
        for f in &fits {
            let mut rec = analysis_record(
                &f.fit.problem,
                "ln measured - ln predicted - ln factor",
                &f.fit.analysis,
                &f.fit.bounds,
                f.fit.left_out,
            );
            rec.active_constraints = f.fit.active_constraints.clone();
            problems.push(rec);
            if f.fit.left_out > 0 {
                warnings.push(format!(
                    "{}: {} runs left out (measured or predicted value not positive)",
                    f.fit.problem, f.fit.left_out
                ));
            }
            warn_estimates(&f.fit.problem, &f.fit.analysis.estimates, &mut warnings);
            warn_dof(
                &f.fit.problem,
                f.fit.analysis.estimates.len(),
                f.fit.analysis.stats.points,
                "points",
                &mut warnings,
            );
        }
        Some((c, fits))
    } else {
        None
    };
    for p in &problems {
        for c in &p.active_constraints {
            warnings.push(format!(
                "{}: the constraint {c} is active at the solution: the parameters in it sit on it, like a parameter at a bound, and their intervals are not symmetric",
                p.problem
            ));
        }
    }

    // 5. Error tables.
    let corr = corrections
        .as_ref()
        .map(|(c, _)| tables::corrected(&input.runs, &model_solves, c));
    let error_tables = tables::error_table(
        &input.runs,
        &classical_solves,
        effects_fit.as_ref().map(|_| model_solves.as_slice()),
        corr.as_deref(),
    );
    warn_worse_cells(&error_tables, &mut warnings);
    let efficiency_errors = tables::efficiency_table(
        &input.runs,
        &classical_solves,
        effects_fit.as_ref().map(|_| model_solves.as_slice()),
        corr.as_deref(),
    );
    let free_parameters = effects_fit
        .as_ref()
        .map_or(calibration.estimates.len(), |f| f.estimates.len())
        + corrections.as_ref().map_or(0, |(_, fits)| {
            fits.iter()
                .map(|f| f.fit.analysis.estimates.len())
                .sum::<usize>()
        });
    let scatter = tables::scatter(&input.runs, &model_solves, corr.as_deref(), free_parameters);
    let failed = model_solves
        .iter()
        .filter(|s| s.converged().is_none())
        .count();
    if failed > 0 {
        warnings.push(format!(
            "{failed} runs do not converge with the fitted model and are left out of the error table"
        ));
    }

    // 6. Sensitivity to soil-test error.
    let mut sensitivity = Vec::new();
    for &state in &states {
        let plate = soil_fits
            .iter()
            .find(|f| f.problem == format!("plate.{state}"));
        let (Some(plate), Some(model)) = (plate, fitted.get(state)) else {
            continue;
        };
        let so = SensitivityOptions {
            samples: opts.sensitivity_samples,
            seed: opts.seed,
            ..SensitivityOptions::default()
        };
        match soil_sensitivity(
            state,
            model,
            plate,
            &input.runs,
            &so,
            opts.soil_test_error.as_ref(),
        ) {
            Some(v) => sensitivity.extend(v),
            None => warnings.push(format!(
                "soil state '{state}': no sensitivity to soil-test error (kc, kphi or n has no standard error)"
            )),
        }
    }

    // 7. Bootstrap over test conditions.
    if opts.bootstrap > 0 {
        bootstrap(
            input,
            opts,
            &classical,
            effects_fit.as_ref(),
            &fitted,
            &scales,
            &mut problems,
            &mut warnings,
        );
    }

    let mut model_file =
        ModelFile::from_models(fitted.0.iter().map(|(s, m)| (*s, m))).ok_or(FitError::NoRuns)?;
    model_file.description = Some(format!(
        "soilbin fit of {} runs ({}); effects: {}",
        input.runs.len(),
        if input.batches.is_empty() {
            "no batch names".to_string()
        } else {
            input.batches.join(", ")
        },
        if effects.is_empty() {
            "none".to_string()
        } else {
            effects
                .iter()
                .map(|e| e.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        }
    ));
    model_file.corrections = corrections.as_ref().map(|(c, _)| c.clone());
    model_file.fit = Some(FitRecord {
        soilbin_version: opts.version.clone(),
        batches: input.batches.clone(),
        effects: effects.iter().map(|e| e.as_str().to_string()).collect(),
        seed: Some(opts.seed),
        bootstrap_samples: (opts.bootstrap > 0).then_some(opts.bootstrap),
        soils,
        classical: Some(classical_fit.record()),
        problems,
        error_tables,
        sensitivity,
        warnings,
        not_measured,
        corrections_not_fitted: not_fitted,
        confounded,
        scatter,
        ranges: soilbin_model::fit_record::RangeRecord::of(input.runs.iter().map(|r| {
            (
                r.state,
                r.point.load_n(),
                r.point.slip(),
                r.point.speed_m_s(),
            )
        })),
        efficiency_errors,
        per_state,
        inputs: Vec::new(),
    });
    Ok(FitOutcome {
        model_file,
        classical: classical_fit,
        fitted,
        calibration,
        effects_fit,
        effects,
        corrections,
        soil_fits,
    })
}

/// Resample whole test conditions with replacement, refit the wheel-run problems (from the
/// fitted values) and the corrections, and attach percentile intervals to the records.
#[allow(clippy::too_many_arguments)]
fn bootstrap(
    input: &FitInput,
    opts: &FitOptions,
    classical: &StateModels,
    effects_fit: Option<&WheelFit>,
    fitted: &StateModels,
    scales: &Scales,
    problems: &mut [ProblemRecord],
    warnings: &mut Vec<String>,
) {
    let mut conditions: Vec<&str> = input.runs.iter().map(|r| r.condition.as_str()).collect();
    conditions.sort();
    conditions.dedup();
    let by_cond: BTreeMap<&str, Vec<&RunData>> =
        conditions.iter().map(|c| (*c, Vec::new())).collect();
    let mut by_cond = by_cond;
    for r in &input.runs {
        if let Some(v) = by_cond.get_mut(r.condition.as_str()) {
            v.push(r);
        }
    }
    let mut rng = Rng::new(opts.seed.wrapping_add(0xB007));
    let mut samples: BTreeMap<(String, String), Vec<f64>> = BTreeMap::new();
    let mut failures = 0;
    let lm = LmOptions {
        max_iterations: opts.lm.max_iterations.min(30),
        ..opts.lm
    };
    let free_calib = ["a0", "a1"];
    // The effects problem as fitted: shared and per-state parameters by their estimates' names.
    let free_eff = crate::wheel::WheelProblem {
        free: effects_fit
            .map(|f| {
                f.estimates
                    .iter()
                    .map(|e| crate::FreeParam::from_label(&e.name))
                    .collect()
            })
            .unwrap_or_default(),
        priors: Vec::new(),
        noise: 1.0,
    };
    // The resamples are drawn in order from the one generator, then refitted in parallel
    // (each from the same fitted values), their estimates gathered in resample order: the
    // same samples, in the same order, as one resample after another.
    let resamples: Vec<Vec<RunData>> = (0..opts.bootstrap)
        .map(|_| {
            (0..conditions.len())
                .flat_map(|_| {
                    let c = conditions[rng.index(conditions.len())];
                    by_cond[c].iter().map(|r| (*r).clone()).collect::<Vec<_>>()
                })
                .collect()
        })
        .collect();
    type Refit = (Vec<(String, Vec<Estimate>)>, usize);
    let refits: Vec<Refit> = resamples
        .par_iter()
        .map(|runs| {
            let mut found: Vec<(String, Vec<Estimate>)> = Vec::new();
            let mut failed = 0;
            match fit_wheel_runs(runs, classical, &free_calib, scales, &lm) {
                Ok(f) => found.push(("calibration".to_string(), f.estimates)),
                Err(_) => failed += 1,
            }
            if effects_fit.is_some() {
                match crate::wheel::fit_wheel(runs, fitted, &free_eff, scales, &lm) {
                    Ok(f) => found.push(("effects".to_string(), f.estimates)),
                    Err(_) => failed += 1,
                }
            }
            if opts.corrections {
                let solves = predict_runs(runs, fitted);
                if let Ok((_, fits, _)) = fit_corrections(runs, &solves, &opts.correction) {
                    for f in fits {
                        found.push((f.fit.problem.clone(), f.fit.analysis.estimates.clone()));
                    }
                } else {
                    failed += 1;
                }
            }
            (found, failed)
        })
        .collect();
    drop(resamples);
    for (found, failed) in refits {
        failures += failed;
        for (problem, est) in found {
            for e in est {
                samples
                    .entry((problem.clone(), e.name.clone()))
                    .or_default()
                    .push(e.value);
            }
        }
    }
    if failures > 0 {
        warnings.push(format!(
            "bootstrap: {failures} refits failed and were skipped"
        ));
    }
    for p in problems.iter_mut() {
        for e in &mut p.estimates {
            if let Some(v) = samples.remove(&(p.problem.clone(), e.name.clone())) {
                e.bootstrap_ci95 = percentile_ci(v);
            }
        }
    }
}
