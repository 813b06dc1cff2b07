//! Fits on the wheel runs: shared parameters (stress calibration a0, a1 and effect
//! coefficients) of one model per soil state, by the constrained Levenberg-Marquardt of [`lm`]
//! with residuals of sinkage, drawbar pull and torque each divided by its [`Scales`] entry.
//!
//! Every prediction comes from `soilbin_model` (`Model::solve_from`, `Model::sensitivities`);
//! parameter names, values, bounds and linear constraints come from `Model::parameters` /
//! `Model::constraints`, so the fit has no copy of the model's parameter mapping.

use crate::error::FitError;
use crate::linalg::Mat;
use crate::lm::{self, LmOptions, LmStatus, VarBound};
use crate::qp::Row;
use crate::stats::{self, Estimate, FitStats};
use rayon::prelude::*;
use soilbin_model::{Model, OperatingPoint, SoilState, Solve, Wheel};
use std::collections::BTreeMap;
use std::sync::Mutex;

/// One wheel run as the fit sees it: the operating point and the measured steady values.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    pub trial_id: String,
    /// Test-condition key (replicates share it): the unit of the bootstrap and of grouped
    /// cross-validation.
    pub condition: String,
    pub wheel_id: String,
    pub wheel: Wheel,
    pub state: SoilState,
    pub point: OperatingPoint,
    pub sinkage_m: Option<f64>,
    pub drawbar_n: Option<f64>,
    pub torque_nm: Option<f64>,
}

/// The number of distinct test conditions among `runs` (replicates of a condition count once):
/// the unit of cross-validation and of the fit's degrees-of-freedom warnings.
pub fn condition_count<'a>(runs: impl IntoIterator<Item = &'a RunData>) -> usize {
    let mut conditions: Vec<&str> = runs.into_iter().map(|r| r.condition.as_str()).collect();
    conditions.sort_unstable();
    conditions.dedup();
    conditions.len()
}

impl RunData {
    /// The measured value of a quantity (rolling resistance from torque and drawbar pull).
    pub fn measured(&self, q: soilbin_model::Quantity) -> Option<f64> {
        match q {
            soilbin_model::Quantity::Sinkage => self.sinkage_m,
            soilbin_model::Quantity::Drawbar => self.drawbar_n,
            soilbin_model::Quantity::Torque => self.torque_nm,
            soilbin_model::Quantity::RollingResistance => self.rolling_resistance_n(),
        }
    }

    /// Measured rolling resistance T/r − DP, N, when both are measured.
    pub fn rolling_resistance_n(&self) -> Option<f64> {
        Some(soilbin_model::rolling_resistance_n(
            self.torque_nm?,
            self.wheel.radius_m(),
            self.drawbar_n?,
        ))
    }
}

/// One model per soil state; the fitted shared parameters are the same in each.
#[derive(Debug, Clone, PartialEq)]
pub struct StateModels(pub BTreeMap<SoilState, Model>);

impl StateModels {
    pub fn get(&self, state: SoilState) -> Option<&Model> {
        self.0.get(&state)
    }

    /// Every state's model with the named parameters set (validated by the model).
    pub fn with_parameters(&self, values: &[(&str, f64)]) -> Result<StateModels, FitError> {
        let mut out = BTreeMap::new();
        for (&s, m) in &self.0 {
            out.insert(s, m.with_parameters(values)?);
        }
        Ok(StateModels(out))
    }
}

/// Residual scales: the RMS of each measured quantity over the runs (1 where nothing is
/// measured, so a quantity without data never divides by zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    pub sinkage_m: f64,
    pub drawbar_n: f64,
    pub torque_nm: f64,
}

impl Scales {
    pub fn of(runs: &[RunData]) -> Scales {
        fn rms(v: impl Iterator<Item = f64>) -> f64 {
            let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
            let r = if n > 0 { (s / n as f64).sqrt() } else { 0.0 };
            if r > 0.0 && r.is_finite() { r } else { 1.0 }
        }
        Scales {
            sinkage_m: rms(runs.iter().filter_map(|r| r.sinkage_m)),
            drawbar_n: rms(runs.iter().filter_map(|r| r.drawbar_n)),
            torque_nm: rms(runs.iter().filter_map(|r| r.torque_nm)),
        }
    }
}

/// The result of a wheel-run fit.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelFit {
    /// The start models with the fitted values.
    pub models: StateModels,
    /// One per free parameter, in the order asked for.
    pub estimates: Vec<Estimate>,
    pub stats: FitStats,
    pub correlation: Vec<Vec<f64>>,
    /// Covariance of the free parameters (0 rows where no standard error exists).
    pub covariance: Vec<Vec<f64>>,
    pub scales: Scales,
    /// Bounds used for each free parameter (the model's, narrowed by [`fit_bounds`]).
    pub bounds: Vec<VarBound>,
    /// The models' linear constraints active at the solution (by name, e.g. `a0 + a1 <= 1`).
    pub active_constraints: Vec<String>,
}

/// Predictions of every run by its state's model (`Model::solve`); a run whose state has no
/// model gets `Solve::Infeasible` with a zero `max_load_n` (nothing carries it).
pub fn predict_runs(runs: &[RunData], models: &StateModels) -> Vec<Solve> {
    runs.par_iter()
        .map(|r| match models.get(r.state) {
            Some(m) => m.solve(&r.wheel, &r.point),
            None => Solve::Infeasible {
                load_n: r.point.load_n(),
                max_load_n: 0.0,
                max_sinkage_m: 0.0,
            },
        })
        .collect()
}

/// The fit's bounds for a parameter: the model's bounds narrowed by the ranges the laboratory's
/// identification uses (README.md, "Fit"): 0.3 ≤ n ≤ 2.5, φ ≤ 60°, 0 ≤ a1 ≤ 1.
pub fn fit_bounds(p: &soilbin_model::Param) -> VarBound {
    bounds_of(p.name, p.bounds())
}

/// [`fit_bounds`] from a name and the model's [`soilbin_model::Bounds`].
pub fn bounds_of(name: &str, m: soilbin_model::Bounds) -> VarBound {
    let mut b = VarBound {
        lower: m.min,
        upper: m.max,
        lower_open: m.min_open,
        upper_open: m.max_open,
    };
    let narrow = |b: &mut VarBound, lo: f64, hi: f64| {
        if lo > b.lower {
            b.lower = lo;
            b.lower_open = false;
        }
        if hi < b.upper {
            b.upper = hi;
            b.upper_open = false;
        }
    };
    match name {
        "n" => narrow(&mut b, 0.3, 2.5),
        "phi_deg" => narrow(&mut b, 0.0, 60.0),
        "a1" => narrow(&mut b, 0.0, 1.0),
        _ => {}
    }
    b
}

/// Start values, bounds and rows of the free parameters.
type FreeSet = (Vec<f64>, Vec<VarBound>, Vec<Row>);

/// One run's prediction and derivatives, or (trial id, why not).
type RunEval = Result<([f64; 3], Option<[Vec<f64>; 3]>), (String, String)>;

/// A free parameter of a wheel-run fit: shared by every state's model (`state: None`, e.g.
/// `a0`, `slip_sinkage.n1`) or one state's own (`state: Some(s)`, e.g. that state's `n`).
#[derive(Debug, Clone, PartialEq)]
pub struct FreeParam {
    pub state: Option<SoilState>,
    /// The model's parameter name (`Model::parameters`).
    pub name: String,
    /// Bounds narrower than the model's (intersected with them), e.g. a soil parameter held
    /// within a factor of its given value.
    pub bounds: Option<(f64, f64)>,
}

/// An estimate's name split into its soil state and the model's parameter name:
/// `a0[natural]` is (natural, `a0`), `a0` is (None, `a0`).
pub fn split_label(label: &str) -> (Option<SoilState>, &str) {
    label
        .strip_suffix(']')
        .and_then(|l| l.rsplit_once('['))
        .and_then(|(name, st)| st.parse::<SoilState>().ok().map(|s| (Some(s), name)))
        .unwrap_or((None, label))
}

/// The model's parameter names of `labels` that apply to a run in `state` (shared ones and
/// `state`'s own), each with its index in `labels`.
pub fn labels_for_state(labels: &[String], state: SoilState) -> Vec<(usize, &str)> {
    labels
        .iter()
        .enumerate()
        .filter_map(|(i, l)| match split_label(l) {
            (Some(s), name) if s == state => Some((i, name)),
            (None, name) => Some((i, name)),
            _ => None,
        })
        .collect()
}

impl FreeParam {
    /// A parameter shared by every state's model.
    pub fn shared(name: &str) -> FreeParam {
        FreeParam {
            state: None,
            name: name.to_string(),
            bounds: None,
        }
    }

    /// One state's own parameter.
    pub fn of_state(state: SoilState, name: &str) -> FreeParam {
        FreeParam {
            state: Some(state),
            name: name.to_string(),
            bounds: None,
        }
    }

    /// The name estimates carry: `name`, or `name[state]` for a state's own parameter.
    pub fn label(&self) -> String {
        match self.state {
            None => self.name.clone(),
            Some(s) => format!("{}[{s}]", self.name),
        }
    }

    /// The parameter an estimate's name stands for: `name[state]` is that state's own,
    /// anything else shared (the inverse of [`FreeParam::label`]).
    pub fn from_label(label: &str) -> FreeParam {
        match split_label(label) {
            (Some(s), name) => FreeParam::of_state(s, name),
            (None, name) => FreeParam::shared(name),
        }
    }

    fn applies(&self, state: SoilState) -> bool {
        self.state.is_none_or(|s| s == state)
    }
}

/// A Gaussian prior on a free parameter, added to the least squares as a pseudo-observation
/// (x − mean)/sd, or (ln x − ln mean)/sd with `log`, scaled by the fit's noise level so that it
/// weighs as an observation of that precision would.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// Index into the free parameters.
    pub index: usize,
    pub mean: f64,
    /// Standard deviation (of ln x with `log`).
    pub sd: f64,
    pub log: bool,
}

/// The free parameters and priors of a wheel-run fit.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WheelProblem {
    pub free: Vec<FreeParam>,
    pub priors: Vec<Prior>,
    /// The data's noise level in scaled residual units (the RMS residual of a fit without the
    /// priors); a prior's row is multiplied by it. 1 when there are no priors.
    pub noise: f64,
}

impl WheelProblem {
    /// Shared parameters only, no priors: what [`fit_wheel_runs`] fits.
    pub fn shared(names: &[&str]) -> WheelProblem {
        WheelProblem {
            free: names.iter().map(|n| FreeParam::shared(n)).collect(),
            priors: Vec::new(),
            noise: 1.0,
        }
    }
}

/// Bounds of `free` (intersection over the states' models it applies to) and the models'
/// linear constraints restricted to the free parameters (fixed terms moved to the bounds of the
/// row; one row per state where fixed values differ).
fn free_bounds_and_rows(start: &StateModels, free: &[FreeParam]) -> Result<FreeSet, FitError> {
    let mut x0 = vec![f64::NAN; free.len()];
    let mut bounds: Vec<Option<VarBound>> = vec![None; free.len()];
    let mut rows: Vec<Row> = Vec::new();
    for (&state, model) in &start.0 {
        let params = model.parameters();
        for (i, fp) in free.iter().enumerate() {
            if !fp.applies(state) {
                continue;
            }
            let p = params
                .iter()
                .find(|p| p.name == fp.name)
                .ok_or_else(|| FitError::UnknownParameter(fp.name.clone()))?;
            if x0[i].is_nan() {
                x0[i] = p.value;
            }
            let mut b = fit_bounds(p);
            if let Some((lo, hi)) = fp.bounds {
                if lo > b.lower {
                    b.lower = lo;
                    b.lower_open = false;
                }
                if hi < b.upper {
                    b.upper = hi;
                    b.upper_open = false;
                }
            }
            bounds[i] = Some(match bounds[i] {
                None => b,
                Some(o) => VarBound {
                    lower: o.lower.max(b.lower),
                    upper: o.upper.min(b.upper),
                    lower_open: o.lower_open || b.lower_open,
                    upper_open: o.upper_open || b.upper_open,
                },
            });
        }
        for c in model.constraints() {
            let mut coefs = vec![0.0; free.len()];
            let mut shift = 0.0;
            let mut any = false;
            for &(name, coef) in &c.terms {
                if let Some(i) = free.iter().position(|f| f.name == name && f.applies(state)) {
                    coefs[i] += coef;
                    any = true;
                } else if let Some(p) = params.iter().find(|p| p.name == name) {
                    shift += coef * p.value;
                }
            }
            if !any {
                continue;
            }
            let row = Row {
                name: c.name.to_string(),
                coefs,
                lower: c.lower - shift,
                upper: c.upper - shift,
            };
            if !rows.contains(&row) {
                rows.push(row);
            }
        }
    }
    if let Some(i) = x0.iter().position(|v| v.is_nan()) {
        return Err(FitError::UnknownParameter(free[i].label()));
    }
    let bounds = bounds
        .into_iter()
        .map(|b| b.unwrap_or(VarBound::closed(f64::NEG_INFINITY, f64::INFINITY)))
        .collect();
    Ok((x0, bounds, rows))
}

/// Every state's model with the free values that apply to it.
fn models_at(
    start: &StateModels,
    free: &[FreeParam],
    x: &[f64],
) -> Result<StateModels, soilbin_model::ModelError> {
    let mut out = BTreeMap::new();
    for (&s, m) in &start.0 {
        let values: Vec<(&str, f64)> = free
            .iter()
            .zip(x)
            .filter(|(f, _)| f.applies(s))
            .map(|(f, v)| (f.name.as_str(), *v))
            .collect();
        out.insert(s, m.with_parameters(&values)?);
    }
    Ok(StateModels(out))
}

/// The residual vector layout: for each run, sinkage, drawbar pull, torque where measured.
fn residual_layout(runs: &[RunData]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        if r.sinkage_m.is_some() {
            out.push((i, 0));
        }
        if r.drawbar_n.is_some() {
            out.push((i, 1));
        }
        if r.torque_nm.is_some() {
            out.push((i, 2));
        }
    }
    out
}

fn measured(r: &RunData, q: usize) -> f64 {
    match q {
        0 => r.sinkage_m,
        1 => r.drawbar_n,
        _ => r.torque_nm,
    }
    .unwrap_or(f64::NAN)
}

fn scale_of(s: &Scales, q: usize) -> f64 {
    match q {
        0 => s.sinkage_m,
        1 => s.drawbar_n,
        _ => s.torque_nm,
    }
}

/// The Jacobian of the scaled residuals of [`fit_wheel_runs`] (same rows) with respect to
/// `cols`: `(None, name)` is a parameter shared by every state's model, `(Some(state), name)`
/// one of that state's model only (zero on the other states' runs).
pub fn residual_jacobian(
    runs: &[RunData],
    models: &StateModels,
    cols: &[(Option<SoilState>, &str)],
    scales: &Scales,
) -> Result<Mat, FitError> {
    let layout = residual_layout(runs);
    let per_run: Vec<Result<[Vec<f64>; 3], FitError>> = runs
        .par_iter()
        .map(|r| {
            let model = models
                .get(r.state)
                .ok_or(FitError::NoModelForState(r.state))?;
            let mine: Vec<usize> = (0..cols.len())
                .filter(|&j| cols[j].0.is_none_or(|s| s == r.state))
                .collect();
            let names: Vec<&str> = mine.iter().map(|&j| cols[j].1).collect();
            let sens = model
                .sensitivities(&r.wheel, &r.point, &names)
                .map_err(|e| FitError::StartNotConverged {
                    trial_id: r.trial_id.clone(),
                    status: e.to_string(),
                })?;
            let mut out = [
                vec![0.0; cols.len()],
                vec![0.0; cols.len()],
                vec![0.0; cols.len()],
            ];
            for (k, &j) in mine.iter().enumerate() {
                out[0][j] = sens.d_sinkage_m[k];
                out[1][j] = sens.d_drawbar_n[k];
                out[2][j] = sens.d_torque_nm[k];
            }
            Ok(out)
        })
        .collect();
    let per_run: Vec<[Vec<f64>; 3]> = per_run.into_iter().collect::<Result<_, _>>()?;
    Ok(layout
        .iter()
        .map(|&(i, q)| {
            let sc = scale_of(scales, q);
            per_run[i][q].iter().map(|v| v / sc).collect()
        })
        .collect())
}

/// Constrained Levenberg-Marquardt over the named shared parameters (e.g.
/// `["a0", "a1", "slip_sinkage.n1"]`); residuals of sinkage, drawbar pull and torque each divided
/// by its scale; each step a Clarabel QP carrying the bounds and the models' linear constraints.
pub fn fit_wheel_runs(
    runs: &[RunData],
    start: &StateModels,
    free: &[&str],
    scales: &Scales,
    opts: &LmOptions,
) -> Result<WheelFit, FitError> {
    fit_wheel(runs, start, &WheelProblem::shared(free), scales, opts)
}

/// [`fit_wheel_runs`] of any [`WheelProblem`]: shared and per-state parameters, with priors.
/// Estimates are named by [`FreeParam::label`]; the statistics are the data rows' (see
/// [`stats::analyze_with_priors`]).
pub fn fit_wheel(
    runs: &[RunData],
    start: &StateModels,
    problem: &WheelProblem,
    scales: &Scales,
    opts: &LmOptions,
) -> Result<WheelFit, FitError> {
    if runs.is_empty() {
        return Err(FitError::NoRuns);
    }
    for r in runs {
        if start.get(r.state).is_none() {
            return Err(FitError::NoModelForState(r.state));
        }
    }
    let free = &problem.free;
    let (x0, bounds, rows) = free_bounds_and_rows(start, free)?;
    let layout = residual_layout(runs);
    if layout.is_empty() {
        return Err(FitError::Design {
            problem: "wheel runs".into(),
            what: "no run has a measured sinkage, drawbar pull or torque".into(),
        });
    }
    // Per state: the free parameters that apply and their names for the sensitivities.
    let mine: BTreeMap<SoilState, (Vec<usize>, Vec<&str>)> = start
        .0
        .keys()
        .map(|&s| {
            let idx: Vec<usize> = (0..free.len()).filter(|&j| free[j].applies(s)).collect();
            let names = idx.iter().map(|&j| free[j].name.as_str()).collect();
            (s, (idx, names))
        })
        .collect();
    let guesses: Mutex<Vec<f64>> = Mutex::new(vec![f64::NAN; runs.len()]);
    let first_error: Mutex<Option<FitError>> = Mutex::new(None);
    let noise = if problem.noise.is_finite() && problem.noise > 0.0 {
        problem.noise
    } else {
        1.0
    };

    let mut eval = |x: &[f64], want_jac: bool| -> lm::Eval {
        let models = models_at(start, free, x).map_err(|e| e.to_string())?;
        let g: Vec<f64> = guesses.lock().map(|g| g.clone()).unwrap_or_default();
        // Per run: (sinkage, drawbar, torque) and derivatives.
        let per_run: Vec<RunEval> = runs
            .par_iter()
            .enumerate()
            .map(|(i, r)| {
                let Some(model) = models.get(r.state) else {
                    return Err((r.trial_id.clone(), "no model".to_string()));
                };
                if want_jac {
                    let names = mine.get(&r.state).map(|m| m.1.as_slice()).unwrap_or(&[]);
                    let s = model
                        .sensitivities(&r.wheel, &r.point, names)
                        .map_err(|e| (r.trial_id.clone(), e.to_string()))?;
                    let b = s.base;
                    Ok((
                        [b.sinkage_m, b.drawbar_n, b.torque_nm],
                        Some([s.d_sinkage_m, s.d_drawbar_n, s.d_torque_nm]),
                    ))
                } else {
                    let guess = g.get(i).copied().unwrap_or(f64::NAN);
                    let solve = if guess.is_finite() && guess > 0.0 {
                        model.solve_from(&r.wheel, &r.point, guess)
                    } else {
                        model.solve(&r.wheel, &r.point)
                    };
                    match solve.converged() {
                        Some(p) => Ok(([p.sinkage_m, p.drawbar_n, p.torque_nm], None)),
                        None => Err((r.trial_id.clone(), solve.to_string())),
                    }
                }
            })
            .collect();
        let mut preds = Vec::with_capacity(runs.len());
        let mut jacs = Vec::with_capacity(runs.len());
        for p in per_run {
            match p {
                Ok((v, j)) => {
                    preds.push(v);
                    jacs.push(j);
                }
                Err((trial_id, status)) => {
                    if let Ok(mut fe) = first_error.lock()
                        && fe.is_none()
                    {
                        *fe = Some(FitError::StartNotConverged {
                            trial_id: trial_id.clone(),
                            status: status.clone(),
                        });
                    }
                    return Err(format!("run {trial_id}: {status}"));
                }
            }
        }
        if let Ok(mut g) = guesses.lock() {
            for (gi, p) in g.iter_mut().zip(&preds) {
                *gi = p[0];
            }
        }
        let mut r: Vec<f64> = layout
            .iter()
            .map(|&(i, q)| (preds[i][q] - measured(&runs[i], q)) / scale_of(scales, q))
            .collect();
        for p in &problem.priors {
            let v = x[p.index];
            r.push(if p.log {
                noise * (v.max(f64::MIN_POSITIVE).ln() - p.mean.ln()) / p.sd
            } else {
                noise * (v - p.mean) / p.sd
            });
        }
        let j: Option<Mat> = want_jac.then(|| {
            let mut j: Mat = layout
                .iter()
                .map(|&(i, q)| {
                    let s = scale_of(scales, q);
                    let mut row = vec![0.0; free.len()];
                    if let (Some(d), Some((idx, _))) = (&jacs[i], mine.get(&runs[i].state)) {
                        for (k, &col) in idx.iter().enumerate() {
                            row[col] = d[q][k] / s;
                        }
                    }
                    row
                })
                .collect();
            for p in &problem.priors {
                let mut row = vec![0.0; free.len()];
                row[p.index] = if p.log {
                    noise / (p.sd * x[p.index].max(f64::MIN_POSITIVE))
                } else {
                    noise / p.sd
                };
                j.push(row);
            }
            j
        });
        Ok((r, j))
    };
    let out = match lm::minimize(&mut eval, &x0, &bounds, &rows, opts) {
        Ok(o) => o,
        Err(lm::LmError::Start(msg)) => {
            let fe = first_error.lock().ok().and_then(|mut f| f.take());
            return Err(fe.unwrap_or(FitError::Lm(lm::LmError::Start(msg))));
        }
        Err(e) => return Err(e.into()),
    };
    if out.status == LmStatus::Infeasible {
        return Err(FitError::Infeasible(
            rows.iter()
                .map(|r| r.name.clone())
                .collect::<Vec<_>>()
                .join(", "),
        ));
    }
    let models = models_at(start, free, &out.x)?;
    // R²: observations scaled like the residuals, centred per quantity.
    let obs: Vec<f64> = layout
        .iter()
        .map(|&(i, q)| measured(&runs[i], q) / scale_of(scales, q))
        .collect();
    let groups: Vec<usize> = layout.iter().map(|&(_, q)| q).collect();
    let sst = stats::grouped_sst(&obs, &groups);
    let names: Vec<String> = free.iter().map(FreeParam::label).collect();
    let mut an = stats::analyze_with_priors(
        &names,
        &out.x,
        &bounds,
        &out.jacobian,
        &out.residuals,
        layout.len(),
        sst,
        out.status.record(),
        out.iterations,
    );
    let dof = an.stats.points.saturating_sub(an.stats.parameters);
    stats::constrain_intervals(&mut an.estimates, &rows, &out.x, dof, &an.covariance);
    Ok(WheelFit {
        models,
        estimates: an.estimates,
        stats: an.stats,
        correlation: an.correlation,
        covariance: an.covariance,
        scales: *scales,
        bounds,
        active_constraints: crate::qp::active_rows(&rows, &out.x),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use soilbin_model::{Effects, Soil, SoilParams, Stress, StressParams};

    pub(crate) fn soil(state: SoilState) -> Soil {
        let p = match state {
            SoilState::Natural => SoilParams {
                kc: 1400.0,
                kphi: 820_000.0,
                n: 1.0,
                c: 170.0,
                phi_deg: 35.0,
                k: 0.018,
            },
            SoilState::Loose => SoilParams {
                kc: 900.0,
                kphi: 450_000.0,
                n: 1.1,
                c: 120.0,
                phi_deg: 31.0,
                k: 0.022,
            },
        };
        Soil::new(p).unwrap()
    }

    fn truth_models(a0: f64, a1: f64) -> StateModels {
        let stress = Stress::new(StressParams {
            a0,
            a1,
            b0: None,
            b1: None,
        })
        .unwrap();
        StateModels(
            SoilState::ALL
                .iter()
                .map(|&s| (s, Model::new(soil(s), stress, Effects::none()).unwrap()))
                .collect(),
        )
    }

    fn runs(models: &StateModels, slips: &[f64]) -> Vec<RunData> {
        let wheel = Wheel::cylinder(0.15, 0.11).unwrap();
        let mut out = Vec::new();
        let mut k = 0;
        let mut rng = soilbin_model::rng::Rng::new(11);
        for &state in &SoilState::ALL {
            for &load in &[30.0, 60.0, 90.0] {
                for &s in slips {
                    let point = OperatingPoint::new(load, s, 0.025).unwrap();
                    let p = *models
                        .get(state)
                        .unwrap()
                        .solve(&wheel, &point)
                        .converged()
                        .unwrap();
                    k += 1;
                    let e = [
                        0.01 * rng.normal(),
                        0.01 * rng.normal(),
                        0.01 * rng.normal(),
                    ];
                    out.push(RunData {
                        trial_id: format!("t{k}"),
                        condition: format!("{state}/{load}/{s}"),
                        wheel_id: "SC".into(),
                        wheel,
                        state,
                        point,
                        sinkage_m: Some(p.sinkage_m * (1.0 + e[0])),
                        drawbar_n: Some(p.drawbar_n + 0.3 * e[1] * load),
                        torque_nm: Some(p.torque_nm * (1.0 + e[2])),
                    });
                }
            }
        }
        out
    }

    #[test]
    fn recovers_stress_calibration_within_its_interval() {
        let truth = truth_models(0.4, 0.3);
        let data = runs(&truth, &[0.05, 0.1, 0.2, 0.3, 0.45, 0.6]);
        let start = truth_models(0.3, 0.1);
        let fit = fit_wheel_runs(
            &data,
            &start,
            &["a0", "a1"],
            &Scales::of(&data),
            &LmOptions::default(),
        )
        .unwrap();
        assert_eq!(
            fit.stats.status,
            soilbin_model::fit_record::SolverStatus::Converged
        );
        for (e, t) in fit.estimates.iter().zip([0.4, 0.3]) {
            // One draw: within four standard errors (coverage over seeds is checked in the
            // integration tests).
            let se = e.std_err.unwrap();
            assert!(
                (e.value - t).abs() < 4.0 * se,
                "{}: {} ± {se} vs {t}",
                e.name,
                e.value
            );
            assert!((e.value - t).abs() < 0.05, "{e:?}");
            assert!(e.identifiable && !e.at_bound);
        }
        assert!(fit.stats.r2 > 0.9);
        // The models carry the fitted values.
        let st = fit.models.get(SoilState::Loose).unwrap().stress();
        assert_eq!(st.a0(), fit.estimates[0].value);
    }

    #[test]
    fn one_slip_makes_a0_and_a1_not_identifiable() {
        let truth = truth_models(0.4, 0.3);
        let data = runs(&truth, &[0.2]);
        let fit = fit_wheel_runs(
            &data,
            &truth_models(0.35, 0.2),
            &["a0", "a1"],
            &Scales::of(&data),
            &LmOptions::default(),
        )
        .unwrap();
        assert!(
            fit.estimates.iter().any(|e| !e.identifiable),
            "{:?}",
            fit.estimates
        );
    }

    #[test]
    fn a_state_s_own_parameter_is_recovered_and_a_prior_holds_it() {
        // Truth: natural n = 1.0; the start says n = 1.2 for both states.
        let truth = truth_models(0.4, 0.3);
        let data = runs(&truth, &[0.05, 0.2, 0.4, 0.6]);
        let mut start = truth.clone();
        for m in start.0.values_mut() {
            *m = m.with_parameters(&[("n", m.soil().n() + 0.2)]).unwrap();
        }
        let free = vec![
            FreeParam::shared("a0"),
            FreeParam::shared("a1"),
            FreeParam::of_state(SoilState::Natural, "n"),
        ];
        let scales = Scales::of(&data);
        let open = WheelProblem {
            free: free.clone(),
            priors: Vec::new(),
            noise: 1.0,
        };
        let fit = fit_wheel(&data, &start, &open, &scales, &LmOptions::default()).unwrap();
        let n = &fit.estimates[2];
        assert_eq!(n.name, "n[natural]");
        assert!((n.value - 1.0).abs() < 0.03, "{n:?}");
        // Only the natural model moved; the loose one keeps the start's n.
        assert_eq!(
            fit.models.get(SoilState::Natural).unwrap().soil().n(),
            n.value
        );
        assert_eq!(
            fit.models.get(SoilState::Loose).unwrap().soil().n(),
            start.get(SoilState::Loose).unwrap().soil().n()
        );
        // A prior at the start value ten times tighter than the data's own precision holds n
        // near 1.2; its statistics count the data rows only.
        let se = n.std_err.unwrap();
        let held = WheelProblem {
            free,
            priors: vec![Prior {
                index: 2,
                mean: 1.2,
                sd: se / 10.0,
                log: false,
            }],
            noise: fit.stats.reduced_chi2.sqrt(),
        };
        let fit2 = fit_wheel(&data, &start, &held, &scales, &LmOptions::default()).unwrap();
        let n2 = &fit2.estimates[2];
        assert!((n2.value - 1.2).abs() < 0.2 * 0.2, "{n2:?}");
        assert_eq!(fit2.stats.points, fit.stats.points);
        assert!(n2.std_err.unwrap() < se / 5.0);
    }

    #[test]
    fn unknown_parameter_is_refused_by_name() {
        let truth = truth_models(0.4, 0.3);
        let data = runs(&truth, &[0.2]);
        let e = fit_wheel_runs(
            &data,
            &truth,
            &["lug.lambda"],
            &Scales::of(&data),
            &LmOptions::default(),
        )
        .unwrap_err();
        assert_eq!(e, FitError::UnknownParameter("lug.lambda".into()));
    }

    #[test]
    fn predict_runs_is_the_models_solve() {
        let truth = truth_models(0.4, 0.3);
        let data = runs(&truth, &[0.1, 0.3]);
        let solves = predict_runs(&data, &truth);
        for (r, s) in data.iter().zip(&solves) {
            let direct = truth.get(r.state).unwrap().solve(&r.wheel, &r.point);
            assert_eq!(*s, direct);
        }
    }
}
