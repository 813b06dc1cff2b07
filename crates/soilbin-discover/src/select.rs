//! The forward selection: candidates scored on held-out conditions, the acceptance tests, the
//! confounding check, and every candidate's verdict.

use crate::cv::{self, Gap};
use crate::result::*;
use crate::structure::{self, Covariate, Quantity, RunResidual, Statement, StructureThresholds};
use crate::{
    Candidate, DiscoverError, Discovered, MIN_CONDITIONS, Options, RunData, Scales, SoilPrior,
    StateModels, Tick, WheelFit, stats,
};
use rayon::prelude::*;
use soilbin_fit::{FitError, FreeParam, Prior, WheelProblem, fit_wheel, predict_runs};
use soilbin_model::{Design, EffectId, Model, SoilState};
use std::collections::BTreeMap;

/// A model structure: the effects in it, those of them whose coefficients are per soil state,
/// and whether the soil nuisance is.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Structure {
    pub effects: Vec<EffectId>,
    /// Effects of `effects` fitted per soil state.
    pub split: Vec<EffectId>,
    pub soil: bool,
}

impl Structure {
    pub(crate) fn with(&self, c: Candidate) -> Structure {
        let mut s = self.clone();
        match c {
            Candidate::Effect(id) => s.effects.push(id),
            Candidate::Split(id) => s.split.push(id),
            Candidate::Soil => s.soil = true,
        }
        s
    }

    fn contains(&self, c: Candidate) -> bool {
        match c {
            Candidate::Effect(id) => self.effects.contains(&id),
            Candidate::Split(id) => self.split.contains(&id),
            Candidate::Soil => self.soil,
        }
    }

    /// Whether candidate `c` can be added to this structure: not in it yet, and for a split
    /// its effect in it.
    fn open_to(&self, c: Candidate) -> bool {
        !self.contains(c)
            && match c {
                Candidate::Split(id) => self.effects.contains(&id),
                _ => true,
            }
    }

    /// The ids in order of addition (per-state effects after the effects, `soil` last when
    /// present).
    pub(crate) fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .effects
            .iter()
            .map(|e| e.as_str().to_string())
            .collect();
        v.extend(
            self.split
                .iter()
                .map(|&e| Candidate::Split(e).as_str().into_owned()),
        );
        if self.soil {
            v.push("soil".into());
        }
        v
    }
}

/// A structure evaluated: its fit on all runs, its held-out residuals and every fold's values.
#[derive(Debug, Clone)]
pub(crate) struct Evaluated {
    pub structure: Structure,
    pub full: WheelFit,
    pub residuals: Vec<RunResidual>,
    pub fit_gap: Gap,
    pub cv_residuals: Vec<[Option<f64>; 3]>,
    pub gap: Gap,
    /// Per fold, the fit's values in `full.estimates` order (None where the fold's fit failed).
    pub folds: Vec<Option<Vec<f64>>>,
}

pub(crate) struct Ctx<'a> {
    pub runs: &'a [RunData],
    pub scales: Scales,
    pub fold: Vec<usize>,
    pub k: usize,
    /// The design of all runs: where candidates start ([`EffectId::start_effect`]).
    pub design: Design,
    pub opts: &'a Options,
    pub progress: &'a (dyn Fn(Tick) + Sync),
    /// The soil nuisance's prior of every state.
    pub priors: Vec<SoilPrior>,
    /// The baseline's noise level (RMS scaled residual): the weight of the priors.
    pub noise: f64,
}

/// The coefficient names of an effect in `model` (`<id>.<coefficient>`).
fn effect_params(model: &Model, id: EffectId) -> Vec<&'static str> {
    model
        .parameters()
        .into_iter()
        .map(|p| p.name)
        .filter(|n| {
            n.strip_prefix(id.as_str())
                .is_some_and(|r| r.starts_with('.'))
        })
        .collect()
}

/// Every state's model with one more candidate, started where the fit starts it
/// ([`EffectId::start_effect`] on the design of all runs), each coefficient scaled by
/// `strength` toward 0 inside its bounds (1: the fit's start; [`SOFT_START`]: the retry); the
/// soil nuisance starts at the current soil.
pub(crate) fn with_candidate(
    models: &StateModels,
    c: Candidate,
    design: &Design,
    strength: f64,
) -> Result<StateModels, FitError> {
    // A split starts each state at the shared value; the nuisance at the current soil.
    let Candidate::Effect(id) = c else {
        return Ok(models.clone());
    };
    let e = id.start_effect(design);
    let scaled: Vec<f64> = e
        .coefficients()
        .iter()
        .map(|k| (strength * k.value).clamp(k.min, k.max))
        .collect();
    let e = e.with_coefficients(&scaled)?;
    let mut out = BTreeMap::new();
    for (&s, m) in &models.0 {
        out.insert(s, m.with_effects(m.effects().with(e))?);
    }
    Ok(StateModels(out))
}

/// The start of the retry when the usual start cannot carry some run's load (given soil
/// parameters that make the soil too soft at high slip): a tenth as strong.
pub(crate) const SOFT_START: f64 = 0.1;

fn residuals_of(
    runs: &[RunData],
    models: &StateModels,
    scales: &Scales,
) -> (Vec<RunResidual>, Gap) {
    let solves = predict_runs(runs, models);
    let mut failed = 0;
    let mut raw = Vec::with_capacity(runs.len());
    let out = runs
        .iter()
        .zip(&solves)
        .map(|(r, s)| {
            let (res, pred, fail) = cv::run_residuals(r, s, scales);
            failed += usize::from(fail);
            raw.push(res);
            RunResidual {
                trial_id: r.trial_id.clone(),
                wheel: r.wheel_id.clone(),
                soil_state: r.state.as_str().to_string(),
                slip: r.point.slip(),
                load_n: r.point.load_n(),
                speed_mm_s: r.point.speed_m_s() * 1e3,
                sinkage: res[0],
                drawbar: res[1],
                torque: res[2],
                predicted: pred,
            }
        })
        .collect();
    (out, Gap::of(&raw, failed))
}

/// The held-out residuals of `test` runs predicted by `models`.
pub(crate) fn held_out(
    test: &[RunData],
    models: &StateModels,
    scales: &Scales,
) -> (Vec<[Option<f64>; 3]>, usize) {
    let solves = predict_runs(test, models);
    let mut failed = 0;
    let res = test
        .iter()
        .zip(&solves)
        .map(|(r, s)| {
            let (res, _, fail) = cv::run_residuals(r, s, scales);
            failed += usize::from(fail);
            res
        })
        .collect();
    (res, failed)
}

impl Ctx<'_> {
    /// The free parameters and priors of a structure on `models`.
    pub(crate) fn problem(&self, models: &StateModels, s: &Structure) -> WheelProblem {
        let mut free = vec![FreeParam::shared("a0"), FreeParam::shared("a1")];
        if let Some(m) = models.0.values().next() {
            for &id in &s.effects {
                if s.split.contains(&id) {
                    for &state in models.0.keys() {
                        free.extend(
                            effect_params(m, id)
                                .into_iter()
                                .map(|n| FreeParam::of_state(state, n)),
                        );
                    }
                } else {
                    free.extend(effect_params(m, id).into_iter().map(FreeParam::shared));
                }
            }
        }
        let mut priors = Vec::new();
        if s.soil {
            for &state in models.0.keys() {
                let Some(p) = self.priors.iter().find(|p| p.state == state) else {
                    continue;
                };
                let n_lo = (p.n - SoilPrior::N_RANGE).max(0.3);
                let mut n = FreeParam::of_state(state, "n");
                n.bounds = Some((n_lo, p.n + SoilPrior::N_RANGE));
                priors.push(Prior {
                    index: free.len(),
                    mean: p.n,
                    sd: p.n_sd,
                    log: false,
                });
                free.push(n);
                let mut k = FreeParam::of_state(state, p.kphi_name);
                k.bounds = Some((
                    p.kphi / SoilPrior::KPHI_FACTOR,
                    p.kphi * SoilPrior::KPHI_FACTOR,
                ));
                priors.push(Prior {
                    index: free.len(),
                    mean: p.kphi,
                    sd: p.kphi_log_sd,
                    log: true,
                });
                free.push(k);
                if self.opts.nuisance_phi {
                    let mut phi = FreeParam::of_state(state, "phi_deg");
                    phi.bounds = Some((
                        (p.phi_deg - SoilPrior::PHI_RANGE_DEG).max(1.0),
                        p.phi_deg + SoilPrior::PHI_RANGE_DEG,
                    ));
                    priors.push(Prior {
                        index: free.len(),
                        mean: p.phi_deg,
                        sd: p.phi_sd_deg,
                        log: false,
                    });
                    free.push(phi);
                }
            }
        }
        WheelProblem {
            free,
            priors,
            noise: self.noise,
        }
    }

    /// Fit a structure on all runs and in every fold; held-out residuals of every run.
    pub(crate) fn evaluate(
        &self,
        s: &Structure,
        start: &StateModels,
    ) -> Result<Evaluated, FitError> {
        let problem = self.problem(start, s);
        let fits: Vec<Result<WheelFit, FitError>> = (0..=self.k)
            .into_par_iter()
            .map(|f| {
                let out = if f == self.k {
                    fit_wheel(self.runs, start, &problem, &self.scales, &self.opts.lm)
                } else {
                    let train: Vec<RunData> = self
                        .runs
                        .iter()
                        .zip(&self.fold)
                        .filter(|(_, g)| **g != f)
                        .map(|(r, _)| r.clone())
                        .collect();
                    fit_wheel(&train, start, &problem, &self.scales, &self.opts.lm)
                };
                (self.progress)(Tick::Fit);
                out
            })
            .collect();
        let mut fits: Vec<Result<WheelFit, FitError>> = fits;
        let full = fits.pop().ok_or(FitError::NoRuns)??;
        let mut cv_residuals = vec![[None; 3]; self.runs.len()];
        let mut failed = 0;
        let mut folds = Vec::with_capacity(self.k);
        for (f, fit) in fits.iter().enumerate() {
            let fit = match fit {
                Ok(fit) => fit,
                Err(e) => return Err(e.clone()),
            };
            folds.push(Some(fit.estimates.iter().map(|e| e.value).collect()));
            let idx: Vec<usize> = (0..self.runs.len())
                .filter(|&i| self.fold[i] == f)
                .collect();
            let test: Vec<RunData> = idx.iter().map(|&i| self.runs[i].clone()).collect();
            let (res, fail) = held_out(&test, &fit.models, &self.scales);
            failed += fail;
            for (j, &i) in idx.iter().enumerate() {
                cv_residuals[i] = res[j];
            }
        }
        let (residuals, fit_gap) = residuals_of(self.runs, &full.models, &self.scales);
        let gap = if self.k > 0 {
            Gap::of(&cv_residuals, failed)
        } else {
            fit_gap
        };
        Ok(Evaluated {
            structure: s.clone(),
            full,
            residuals,
            fit_gap,
            cv_residuals,
            gap,
            folds,
        })
    }

    /// `current` with candidate `c` (structure `s`) evaluated, from where the fit starts `c`;
    /// when that start cannot carry some run's load, again from a start a tenth as strong.
    fn evaluate_candidate(
        &self,
        current: &Evaluated,
        s: &Structure,
        c: Candidate,
    ) -> Result<Evaluated, FitError> {
        let ev = with_candidate(&current.full.models, c, &self.design, 1.0)
            .and_then(|start| self.evaluate(s, &start));
        match ev {
            Err(FitError::StartNotConverged { .. }) => {
                with_candidate(&current.full.models, c, &self.design, SOFT_START)
                    .and_then(|start| self.evaluate(s, &start))
            }
            other => other,
        }
    }

    pub(crate) fn structure(&self, res: &[RunResidual]) -> Vec<Statement> {
        let th = StructureThresholds {
            t: self.opts.thresholds.structure_t,
            relative_error_pct: self.opts.thresholds.structure_min_error_pct,
        };
        structure::analyse_all(self.runs, res, th)
    }

    /// Scaled sensitivity columns of `free` over the measured (run, quantity) entries (a
    /// state's own parameter is 0 on the other states' runs).
    fn columns(
        &self,
        models: &StateModels,
        free: &[FreeParam],
    ) -> (Vec<Vec<f64>>, Vec<(usize, Quantity)>) {
        let per_run: Vec<Option<(Vec<usize>, soilbin_model::Sensitivity)>> = self
            .runs
            .par_iter()
            .map(|r| {
                let idx: Vec<usize> = (0..free.len())
                    .filter(|&j| free[j].state.is_none_or(|s| s == r.state))
                    .collect();
                let names: Vec<&str> = idx.iter().map(|&j| free[j].name.as_str()).collect();
                let m = models.get(r.state)?;
                m.sensitivities(&r.wheel, &r.point, &names)
                    .ok()
                    .map(|s| (idx, s))
            })
            .collect();
        let scale = [
            self.scales.sinkage_m,
            self.scales.drawbar_n,
            self.scales.torque_nm,
        ];
        let mut layout = Vec::new();
        for (i, r) in self.runs.iter().enumerate() {
            for q in Quantity::MEASURED {
                if r.measured(q).is_some() {
                    layout.push((i, q));
                }
            }
        }
        let cols = (0..free.len())
            .map(|j| {
                layout
                    .iter()
                    .map(|&(i, q)| {
                        let Some((idx, s)) = per_run[i].as_ref() else {
                            return 0.0;
                        };
                        let Some(k) = idx.iter().position(|&x| x == j) else {
                            return 0.0;
                        };
                        let d = match q {
                            Quantity::Sinkage => &s.d_sinkage_m,
                            Quantity::Drawbar => &s.d_drawbar_n,
                            Quantity::Torque => &s.d_torque_nm,
                            // The layout holds measured quantities only.
                            Quantity::RollingResistance => return 0.0,
                        };
                        d[k] / scale[q.index()]
                    })
                    .collect()
            })
            .collect();
        (cols, layout)
    }
}

fn coefficients(fit: &WheelFit) -> Vec<CoefficientOut> {
    fit.estimates
        .iter()
        .map(|e| CoefficientOut {
            name: e.name.clone(),
            value: e.value,
            std_err: e.std_err,
            ci95: e.ci95.map(|(a, b)| [a, b]),
            at_bound: e.at_bound,
            identifiable: e.identifiable,
            one_sided: e.one_sided.clone(),
        })
        .collect()
}

fn summary(fit: &WheelFit) -> FitSummary {
    let s = &fit.stats;
    FitSummary {
        points: s.points,
        parameters: s.parameters,
        aicc: s.aicc,
        bic: s.bic,
        r2: s.r2,
        reduced_chi2: s.reduced_chi2,
        status: s.status,
        iterations: s.iterations,
    }
}

/// Whether a fold's value keeps the all-runs fit's sign and stays inside its interval.
fn stable(value: f64, full: f64, ci: Option<(f64, f64)>) -> bool {
    let tiny = 1e-12 * full.abs().max(1e-12);
    let same_sign = if full.abs() <= tiny {
        value.abs() <= 1e-9
    } else {
        value * full > 0.0
    };
    same_sign && ci.is_none_or(|(lo, hi)| (lo..=hi).contains(&value))
}

/// Every coefficient's fold values and stable share. Stability is judged against the
/// two-sided interval value ± t·se (none at a bound: only the sign counts there), whatever
/// one-sided interval the estimate reports, so that a constraint or a bound does not make a
/// fold "unstable" for landing on the open side.
fn fold_coefficients(ev: &Evaluated) -> Vec<FoldCoefficients> {
    let st = &ev.full.stats;
    let t = soilbin_fit::stats::t975(st.points.saturating_sub(st.parameters));
    ev.full
        .estimates
        .iter()
        .enumerate()
        .map(|(j, e)| {
            let ci = if e.at_bound {
                None
            } else {
                e.std_err
                    .zip(ev.full.bounds.get(j))
                    .map(|(se, b)| soilbin_fit::stats::interval(e.value, se, t, b))
            };
            let values: Vec<Option<f64>> = ev
                .folds
                .iter()
                .map(|f| f.as_ref().and_then(|v| v.get(j).copied()))
                .collect();
            let (n, ok) = values
                .iter()
                .flatten()
                .fold((0usize, 0usize), |(n, ok), &v| {
                    (n + 1, ok + usize::from(stable(v, e.value, ci)))
                });
            FoldCoefficients {
                name: e.name.clone(),
                values,
                stable_share: if n > 0 { ok as f64 / n as f64 } else { 0.0 },
            }
        })
        .collect()
}

/// Effect `id` added to `models` where the fit starts it, and its coefficients' bounds and
/// start values (none when it cannot be added).
fn effect_bounds(
    models: &StateModels,
    id: EffectId,
    design: &Design,
) -> (Option<StateModels>, Vec<CoefficientBounds>) {
    let with = with_candidate(models, Candidate::Effect(id), design, 1.0).ok();
    let coefs = with
        .as_ref()
        .and_then(|m| m.0.values().next().map(|m| m.parameters()))
        .unwrap_or_default()
        .into_iter()
        .filter(|p| {
            p.name
                .strip_prefix(id.as_str())
                .is_some_and(|r| r.starts_with('.'))
        })
        .map(|p| CoefficientBounds {
            name: p.name.to_string(),
            min: p.min,
            max: p.max,
            start: p.value,
        })
        .collect();
    (with, coefs)
}

/// What a candidate stands for, in words, and the quantities it acts on.
fn explain(c: Candidate, measured: &[Quantity]) -> (String, Vec<Quantity>) {
    match c {
        Candidate::Effect(id) => (id.explanation().to_string(), id.acts_on().to_vec()),
        Candidate::Split(id) => (
            format!(
                "{id}'s coefficients differ between soil states: each state's own, fitted from its runs, instead of one for all (the same law; the soil state changes how strongly it acts)"
            ),
            id.acts_on().to_vec(),
        ),
        Candidate::Soil => (SOIL_EXPLANATION.to_string(), measured.to_vec()),
    }
}

/// Why "`id`'s coefficients differ between soil states" cannot be tested on these runs (None
/// when it can): the effect must act on a measured quantity, and every soil state must
/// identify it on its own runs with at least [`MIN_CONDITIONS`] test conditions.
fn split_why(
    runs: &[RunData],
    states: &[SoilState],
    id: EffectId,
    measured: &[Quantity],
) -> Option<String> {
    if !id.acts_on().iter().any(|q| measured.contains(q)) {
        return Some("it acts on quantities no run measures".into());
    }
    // (state, why) of every state that cannot carry its own coefficients.
    let mut why: Vec<(SoilState, String)> = Vec::new();
    for &st in states {
        let mine: Vec<&RunData> = runs.iter().filter(|r| r.state == st).collect();
        let conditions = soilbin_fit::condition_count(mine.iter().copied());
        if conditions < MIN_CONDITIONS {
            why.push((
                st,
                format!(
                    "{st} soil has {} test conditions, fewer than {MIN_CONDITIONS}: run at least {} more in {st} soil",
                    conditions,
                    MIN_CONDITIONS - conditions
                ),
            ));
        } else if let Err(w) =
            id.identifiable(&Design::of(mine.iter().map(|r| (&r.wheel, &r.point))))
        {
            why.push((st, format!("in {st} soil {w}")));
        }
    }
    if why.is_empty() {
        return None;
    }
    // The same design reason in every state is said once.
    let bare: Vec<String> = why
        .iter()
        .map(|(st, w)| w.replacen(&format!("in {st} soil "), "", 1))
        .collect();
    if why.len() == states.len()
        && why
            .iter()
            .all(|(st, w)| w.starts_with(&format!("in {st} soil ")))
        && bare.iter().all(|b| *b == bare[0])
    {
        return Some(format!("in each soil state alone {}", bare[0]));
    }
    Some(
        why.into_iter()
            .map(|(_, w)| w)
            .collect::<Vec<_>>()
            .join("; and "),
    )
}

/// The smallest stable share among `names`' coefficients (None when there are none).
fn stable_share(ev: &Evaluated, prefix: &str) -> Option<f64> {
    fold_coefficients(ev)
        .iter()
        .filter(|c| {
            c.name
                .strip_prefix(prefix)
                .is_some_and(|r| r.starts_with('.'))
        })
        .map(|c| c.stable_share)
        .min_by(f64::total_cmp)
}

fn stage(
    ev: &Evaluated,
    statements: &[Statement],
    runs: &[RunData],
    th: StructureThresholds,
) -> Stage {
    Stage {
        effects: ev.structure.names(),
        gap: ev.gap,
        fit_gap: ev.fit_gap,
        coefficients: coefficients(&ev.full),
        fit: summary(&ev.full),
        where_statements: structure::merge(statements)
            .into_iter()
            .filter(|s| s.significant)
            .collect(),
        efficiency_where: structure::efficiency_statements(runs, &ev.residuals, th)
            .into_iter()
            .filter(|s| s.significant)
            .collect(),
        residuals: ev.residuals.clone(),
        fold_coefficients: fold_coefficients(ev),
    }
}

/// The significant statement (before) whose test weakened most (after): where the effect showed.
fn exposure(before: &[Statement], after: &[Statement]) -> Option<(Statement, Exposure)> {
    before
        .iter()
        .filter(|s| s.significant)
        .map(|b| {
            let t_after = after
                .iter()
                .find(|a| a.quantity == b.quantity && a.covariate == b.covariate)
                .map_or(0.0, |a| a.t.abs());
            (b, t_after)
        })
        .max_by(|x, y| (x.0.t.abs() - x.1).total_cmp(&(y.0.t.abs() - y.1)))
        .map(|(b, t_after)| {
            // Say it with the most physical covariate that singles out the same runs.
            let merged = structure::merge(before);
            let said = merged
                .iter()
                .find(|m| m.quantity == b.quantity && m.members == b.members)
                .unwrap_or(b);
            (
                said.clone(),
                Exposure {
                    quantity: said.quantity,
                    covariate: said.covariate,
                    t_before: b.t.abs(),
                    t_after,
                },
            )
        })
}

/// The acceptance numbers of `to` against `from` on the same held-out conditions: the relative
/// drop of the combined gap, the drop of the squared gap in paired standard errors, ΔAICc. A
/// perfect `from` (gap 0) leaves nothing to drop; NaN fails every test.
fn compare(runs: &[RunData], from: &Evaluated, to: &Evaluated) -> (f64, f64, f64) {
    let rel = if from.gap.combined > 0.0 {
        1.0 - to.gap.combined / from.gap.combined
    } else {
        0.0
    };
    let (drop, se) = cv::paired_drop(runs, &from.cv_residuals, &to.cv_residuals);
    let in_se = if se > 0.0 {
        drop / se
    } else if drop > 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    (rel, in_se, to.full.stats.aicc - from.full.stats.aicc)
}

/// Whether every coefficient of effect `id` ends at a bound in `ev`'s fit on all runs (an effect
/// of two coefficients with one at a bound still has a value).
fn pinned(ev: &Evaluated, id: EffectId) -> bool {
    let mine: Vec<bool> = ev
        .full
        .estimates
        .iter()
        .filter(|e| {
            e.name
                .strip_prefix(id.as_str())
                .is_some_and(|r| r.starts_with('.'))
        })
        .map(|e| e.at_bound)
        .collect();
    !mine.is_empty() && mine.iter().all(|&a| a)
}

/// One candidate's numbers in a round.
#[derive(Debug, Clone)]
struct Score {
    rel: f64,
    in_se: f64,
    d_aicc: f64,
    stable_share: Option<f64>,
    at_bound: bool,
    /// The three acceptance tests pass.
    tests_pass: bool,
}

const SOIL_EXPLANATION: &str = "the wheel runs disagree with the soil tests' (or the given) pressure-sinkage parameters: parameter error, corrected inside the model by refitting n and kphi per soil state from the wheel runs, held to the soil tests by a prior; not a physical effect";

/// The conditions needed for a drop of `in_se` standard errors to reach `needed`, with `g`
/// conditions now: the standard error of a mean over conditions shrinks as 1/√G.
fn more_conditions(g: usize, in_se: f64, needed: f64) -> Option<usize> {
    (in_se > 0.0 && in_se.is_finite()).then(|| {
        ((g as f64) * ((needed / in_se).powi(2) - 1.0))
            .ceil()
            .max(1.0) as usize
    })
}

/// The verdict of a candidate that was scored but not added, from its last score.
fn verdict_of(sc: &Score, g: usize, th: &crate::Thresholds) -> (Outcome, String, Option<String>) {
    let numbers = format!(
        "held-out gap {:+.1} %, {:.1} standard errors, ΔAICc {:.1}",
        -100.0 * sc.rel,
        sc.in_se,
        sc.d_aicc
    );
    if sc.tests_pass && sc.at_bound {
        return (
            Outcome::AtBound,
            format!(
                "{numbers}, but a coefficient ends at a bound: the law fits as a limit, not as a value"
            ),
            None,
        );
    }
    if sc.tests_pass && sc.stable_share.is_some_and(|s| s < th.min_stable_share) {
        return (
            Outcome::InsufficientData,
            format!(
                "{numbers}, but its coefficient keeps its sign and interval in only {:.0} % of the folds (< {:.0} %): a few conditions carry it",
                100.0 * sc.stable_share.unwrap_or(0.0),
                100.0 * th.min_stable_share
            ),
            Some("more conditions that vary its covariate".into()),
        );
    }
    let favours = sc.rel > 0.0 && sc.d_aicc < 0.0;
    if favours && sc.in_se < th.min_drop_in_se {
        let more = more_conditions(g, sc.in_se, th.min_drop_in_se);
        return (
            Outcome::InsufficientData,
            format!(
                "{numbers}: the evidence points its way but the drop is within {} standard errors over {g} conditions",
                th.min_drop_in_se
            ),
            Some(match more {
                Some(n) => format!("about {n} more test conditions like these"),
                None => "more test conditions".into(),
            }),
        );
    }
    let mut fails = Vec::new();
    if sc.rel.is_nan() || sc.rel < th.min_relative_drop {
        // A negative drop is a rise: say so ("rises by 3.4 %", not "drops by -3.4 %").
        fails.push(if sc.rel < 0.0 {
            format!(
                "the held-out gap rises by {:.1} % (a drop of {:.0} % is needed)",
                -100.0 * sc.rel,
                100.0 * th.min_relative_drop
            )
        } else {
            format!(
                "the held-out gap drops by {:.1} % (< {:.0} %)",
                100.0 * sc.rel,
                100.0 * th.min_relative_drop
            )
        });
    }
    if sc.in_se.is_nan() || sc.in_se < th.min_drop_in_se {
        fails.push(if sc.in_se < 0.0 {
            format!(
                "the gap rises by {:.1} standard errors (a drop of {} is needed)",
                -sc.in_se, th.min_drop_in_se
            )
        } else {
            format!(
                "the drop is {:.1} standard errors (< {})",
                sc.in_se, th.min_drop_in_se
            )
        });
    }
    if sc.d_aicc.is_nan() || sc.d_aicc > th.max_delta_aicc {
        fails.push(format!(
            "ΔAICc = {:.1} (> {})",
            sc.d_aicc, th.max_delta_aicc
        ));
    }
    if fails.is_empty() {
        fails.push("another candidate explained the same structure first".into());
    }
    (
        Outcome::NotSupported,
        format!("enough data, no gain: {}", fails.join("; ")),
        None,
    )
}

/// A candidate's verdict so far.
#[derive(Debug, Clone)]
struct Verdict {
    outcome: Outcome,
    reason: String,
    with: Option<String>,
    decide: Option<String>,
}

/// The selection on `runs` (the nested loop and the leave-one-wheel-out gap are added by the
/// caller).
pub(crate) fn select(
    runs: &[RunData],
    start: &StateModels,
    opts: &Options,
    progress: &(dyn Fn(Tick) + Sync),
) -> Result<Discovered, DiscoverError> {
    let g = soilbin_fit::condition_count(runs);
    let classical = StateModels(
        start
            .0
            .iter()
            .map(|(&s, m)| (s, Model::classical(*m.soil(), *m.stress())))
            .collect(),
    );
    let scales = Scales::of(runs);
    let (cv_out, fold, k) = if g < MIN_CONDITIONS {
        (
            CvOut {
                method: "none".into(),
                folds: 0,
                conditions: g,
                why: format!(
                    "only {g} test conditions: at least {MIN_CONDITIONS} are needed to hold any out, so every gap is in-sample and nothing is named"
                ),
            },
            vec![0; runs.len()],
            0,
        )
    } else if g <= opts.loco_max_conditions {
        let (fold, k) = cv::folds(runs, g, opts.seed);
        (
            CvOut {
                method: "leave_one_condition_out".into(),
                folds: k,
                conditions: g,
                why: format!(
                    "{g} test conditions (at most {}): each held out in turn, so every fit keeps as many conditions as it can",
                    opts.loco_max_conditions
                ),
            },
            fold,
            k,
        )
    } else {
        let (fold, k) = cv::folds(runs, opts.folds, opts.seed);
        (
            CvOut {
                method: "grouped_k_fold".into(),
                folds: k,
                conditions: g,
                why: format!(
                    "{g} test conditions dealt into {k} folds, replicates of a condition always in one fold"
                ),
            },
            fold,
            k,
        )
    };
    let design = Design::of(runs.iter().map(|r| (&r.wheel, &r.point)));
    let measured: Vec<Quantity> = Quantity::MEASURED
        .into_iter()
        .filter(|&q| runs.iter().any(|r| r.measured(q).is_some()))
        .collect();
    let priors: Vec<SoilPrior> = start
        .0
        .iter()
        .map(|(&s, m)| {
            opts.soil
                .iter()
                .find(|p| p.state == s)
                .copied()
                .unwrap_or_else(|| SoilPrior::given_soil(s, m.soil()))
        })
        .collect();
    let mut ctx = Ctx {
        runs,
        scales,
        fold,
        k,
        design,
        opts,
        progress,
        priors,
        noise: 1.0,
    };
    let th = opts.thresholds;
    let tied = tied_covariates(runs);

    progress(Tick::Round {
        what: "baseline".into(),
        fits: k + 1,
    });
    let baseline = ctx
        .evaluate(&Structure::default(), &classical)
        .map_err(DiscoverError::Baseline)?;
    ctx.noise = baseline.full.stats.reduced_chi2.sqrt();
    if !(ctx.noise.is_finite() && ctx.noise > 0.0) {
        ctx.noise = baseline.fit_gap.combined.max(1e-6);
    }
    let baseline_statements = ctx.structure(&baseline.residuals);

    // The candidate library on these runs.
    let mut library: Vec<Candidate> = opts
        .candidates
        .iter()
        .map(|&id| Candidate::Effect(id))
        .collect();
    let states: Vec<SoilState> = {
        let mut v: Vec<SoilState> = runs.iter().map(|r| r.state).collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    if states.len() >= 2 {
        library.extend(opts.candidates.iter().map(|&id| Candidate::Split(id)));
    }
    if opts.nuisance {
        library.push(Candidate::Soil);
    }
    let mut verdicts: BTreeMap<Candidate, Verdict> = BTreeMap::new();
    let mut applicable: Vec<Candidate> = Vec::new();
    let mut candidates_info = Vec::new();
    for &c in &library {
        let (why, coefs, sig) = match c {
            Candidate::Effect(id) => {
                let acts: Vec<&Quantity> = id
                    .acts_on()
                    .iter()
                    .filter(|q| measured.contains(q))
                    .collect();
                let why = if acts.is_empty() {
                    Some(format!(
                        "it acts on {} only, which no run measures",
                        id.acts_on()
                            .iter()
                            .map(|q| q.label())
                            .collect::<Vec<_>>()
                            .join(" and ")
                    ))
                } else {
                    id.identifiable(&ctx.design).err().map(|w| w.to_string())
                };
                let (with, coefs) = effect_bounds(&baseline.full.models, id, &ctx.design);
                let sig = match (&why, &with) {
                    (None, Some(m)) if k > 0 => signature(&ctx, m, &coefs),
                    _ => Vec::new(),
                };
                (why, coefs, sig)
            }
            Candidate::Split(id) => {
                let why = split_why(runs, &states, id, &measured);
                let (_, shared) = effect_bounds(&baseline.full.models, id, &ctx.design);
                let coefs: Vec<CoefficientBounds> = shared
                    .iter()
                    .flat_map(|b| {
                        states.iter().map(move |st| CoefficientBounds {
                            name: format!("{}[{st}]", b.name),
                            ..b.clone()
                        })
                    })
                    .collect();
                (why, coefs, Vec::new())
            }
            Candidate::Soil => {
                let coefs = ctx
                    .priors
                    .iter()
                    .flat_map(|p| {
                        [
                            CoefficientBounds {
                                name: format!("n[{}]", p.state),
                                min: (p.n - SoilPrior::N_RANGE).max(0.3),
                                max: p.n + SoilPrior::N_RANGE,
                                start: p.n,
                            },
                            CoefficientBounds {
                                name: format!("{}[{}]", p.kphi_name, p.state),
                                min: p.kphi / SoilPrior::KPHI_FACTOR,
                                max: p.kphi * SoilPrior::KPHI_FACTOR,
                                start: p.kphi,
                            },
                        ]
                    })
                    .collect();
                (None, coefs, Vec::new())
            }
        };
        match &why {
            None => applicable.push(c),
            Some(w) => {
                verdicts.insert(
                    c,
                    Verdict {
                        outcome: Outcome::NotIdentifiable,
                        reason: format!(
                            "the design cannot identify it: {}",
                            w.split("; and ")
                                .map(|p| p.rsplit_once(": ").map_or(p, |(why, _)| why))
                                .collect::<Vec<_>>()
                                .join("; and ")
                        ),
                        with: None,
                        // What would decide: each covariate's advice (after its numbers).
                        decide: Some(
                            w.split("; and ")
                                .map(|p| p.rsplit_once(": ").map_or(p, |(_, what)| what))
                                .collect::<Vec<_>>()
                                .join("; or "),
                        ),
                    },
                );
            }
        }
        let (explanation, acts_on) = explain(c, &measured);
        candidates_info.push(CandidateInfo {
            effect: c.as_str().into(),
            explanation,
            acts_on,
            coefficients: coefs,
            applicable: why.is_none(),
            why_not: why,
            signature: sig,
            outcome: Outcome::NotSupported,
            reason: String::new(),
            confounded_with: None,
            decide: None,
        });
    }
    if k == 0 {
        for &c in &applicable {
            verdicts.insert(
                c,
                Verdict {
                    outcome: Outcome::InsufficientData,
                    reason: cv_out.why.clone(),
                    with: None,
                    decide: Some(format!(
                        "run at least {} more test conditions",
                        MIN_CONDITIONS - g
                    )),
                },
            );
        }
    }

    let mut current = baseline.clone();
    let mut current_statements = baseline_statements.clone();
    let mut steps = Vec::new();
    let mut rounds = Vec::new();
    let mut confounded_all: Vec<ConfoundedPair> = Vec::new();
    let mut excluded: Vec<Candidate> = Vec::new();
    let mut last_score: BTreeMap<Candidate, Result<Score, String>> = BTreeMap::new();
    let max_rounds = if k == 0 { 0 } else { applicable.len() };
    for round_index in 1..=max_rounds {
        let pool: Vec<Candidate> = applicable
            .iter()
            .copied()
            .filter(|c| current.structure.open_to(*c) && !excluded.contains(c))
            .collect();
        let mut not_tried: Vec<NotTried> = verdicts
            .iter()
            .filter(|(_, v)| v.outcome == Outcome::NotIdentifiable)
            .map(|(c, v)| NotTried {
                effect: c.as_str().into(),
                why: v.reason.clone(),
            })
            .collect();
        not_tried.extend(excluded.iter().map(|c| NotTried {
            effect: c.as_str().into(),
            why: "confounded with another candidate in an earlier round".into(),
        }));
        if pool.is_empty() {
            break;
        }
        // Flag confounded pairs at the current model.
        let pairs = confounded_pairs(&ctx, &current, &pool, th.confounded_cos, round_index);
        progress(Tick::Round {
            what: format!("round {round_index}: {} candidates", pool.len()),
            fits: pool.len() * (k + 1),
        });
        let scored: Vec<(Candidate, Result<Evaluated, FitError>)> = pool
            .par_iter()
            .map(|&c| {
                (
                    c,
                    ctx.evaluate_candidate(&current, &current.structure.with(c), c),
                )
            })
            .collect();
        let mut scores: Vec<CandidateScore> = Vec::new();
        let mut passing: Vec<(Candidate, f64)> = Vec::new();
        for (c, ev) in &scored {
            match ev {
                Err(e) => {
                    last_score.insert(*c, Err(e.to_string()));
                    scores.push(CandidateScore {
                        effect: c.as_str().into(),
                        gap: None,
                        relative_drop: None,
                        drop_in_se: None,
                        delta_aicc: None,
                        stable_share: None,
                        at_bound: false,
                        passes: false,
                        verdict: format!("a fit failed: {e}"),
                    });
                }
                Ok(ev) => {
                    let (rel, in_se, d_aicc) = compare(runs, &current, ev);
                    let tests_pass = th.pass(rel, in_se, d_aicc);
                    let (stable_share, at_bound) = match c {
                        Candidate::Effect(id) | Candidate::Split(id) => {
                            (stable_share(ev, id.as_str()), pinned(ev, *id))
                        }
                        Candidate::Soil => (None, false),
                    };
                    let sc = Score {
                        rel,
                        in_se,
                        d_aicc,
                        stable_share,
                        at_bound,
                        tests_pass,
                    };
                    let passes = tests_pass
                        && !at_bound
                        && stable_share.is_none_or(|s| s >= th.min_stable_share);
                    let verdict = if passes {
                        format!(
                            "passes: held-out gap −{:.1} %, {in_se:.1} standard errors, ΔAICc = {d_aicc:.1}",
                            100.0 * rel
                        )
                    } else {
                        let (_, why, _) = verdict_of(&sc, g, &th);
                        format!("fails: {why}")
                    };
                    if passes {
                        passing.push((*c, ev.gap.combined));
                    }
                    last_score.insert(*c, Ok(sc));
                    scores.push(CandidateScore {
                        effect: c.as_str().into(),
                        gap: Some(ev.gap),
                        relative_drop: Some(rel),
                        drop_in_se: Some(in_se.min(1e9)),
                        delta_aicc: Some(d_aicc),
                        stable_share,
                        at_bound,
                        passes,
                        verdict,
                    });
                }
            }
        }
        passing.sort_by(|a, b| a.1.total_cmp(&b.1));
        let passes = |c: Candidate| passing.iter().any(|p| p.0 == c);
        let mut round_pairs = pairs.clone();
        let mut added: Option<Candidate> = None;
        for &(c, _) in &passing {
            if excluded.contains(&c) {
                continue;
            }
            let partner = round_pairs.iter().find_map(|p| {
                let other = if p.a == c.as_str() {
                    &p.b
                } else if p.b == c.as_str() {
                    &p.a
                } else {
                    return None;
                };
                pool.iter()
                    .copied()
                    .find(|e| e.as_str() == other.as_str() && passes(*e) && !excluded.contains(e))
            });
            match partner {
                // A physical effect the design cannot tell from parameter error does not beat
                // the nuisance: it is left out and the nuisance stays eligible.
                Some(Candidate::Soil) | None if c == Candidate::Soil => {
                    added = Some(c);
                    break;
                }
                Some(Candidate::Soil) => {
                    for p in round_pairs.iter_mut() {
                        if p.a == c.as_str() || p.b == c.as_str() {
                            p.decision = format!(
                                "{} not named: the design cannot tell it from an error in the soil parameters (|cos| = {:.3})",
                                c.as_str(),
                                p.cos
                            );
                        }
                    }
                    verdicts.insert(
                        c,
                        Verdict {
                            outcome: Outcome::Confounded,
                            reason: "it improves the held-out gap, but the design cannot tell it from an error in the soil parameters".into(),
                            with: Some("soil".into()),
                            decide: Some(
                                tied.clone()
                                    .unwrap_or_else(|| "soil tests of this preparation, or runs that vary what separates them".into()),
                            ),
                        },
                    );
                    excluded.push(c);
                }
                Some(other) => {
                    for p in round_pairs.iter_mut() {
                        if (p.a == c.as_str() && p.b == other.as_str())
                            || (p.b == c.as_str() && p.a == other.as_str())
                        {
                            p.decision = format!(
                                "neither added: both {} and {} improve the held-out gap and the design cannot tell them apart (|cos| = {:.3}); {}",
                                c.as_str(),
                                other.as_str(),
                                p.cos,
                                tied.as_deref()
                                    .unwrap_or("runs that vary what separates them are needed")
                            );
                        }
                    }
                    for (x, y) in [(c, other), (other, c)] {
                        verdicts.insert(
                            x,
                            Verdict {
                                outcome: Outcome::Confounded,
                                reason: format!(
                                    "it and {} both improve the held-out gap, and the design cannot tell them apart",
                                    y.as_str()
                                ),
                                with: Some(y.as_str().into()),
                                decide: Some(tied.clone().unwrap_or_else(|| {
                                    "runs that vary what separates them".into()
                                })),
                            },
                        );
                    }
                    excluded.push(c);
                    excluded.push(other);
                }
                None => {
                    added = Some(c);
                    break;
                }
            }
        }
        for p in round_pairs.iter_mut() {
            if p.decision.is_empty() {
                let a_pass = pool.iter().any(|e| e.as_str() == p.a && passes(*e));
                let b_pass = pool.iter().any(|e| e.as_str() == p.b && passes(*e));
                p.decision = match (a_pass, b_pass) {
                    (false, false) => "neither passes the acceptance tests".into(),
                    (true, false) => format!("only {} passes the acceptance tests", p.a),
                    (false, true) => format!("only {} passes the acceptance tests", p.b),
                    (true, true) => "both pass; another candidate was added first".into(),
                };
            }
        }
        for p in &round_pairs {
            if !confounded_all.iter().any(|q| q.a == p.a && q.b == p.b) {
                confounded_all.push(p.clone());
            } else if p.decision.starts_with("neither added") || p.decision.contains("not named") {
                // A later round's decision about the same pair supersedes an earlier one.
                if let Some(q) = confounded_all.iter_mut().find(|q| q.a == p.a && q.b == p.b) {
                    *q = p.clone();
                }
            }
        }
        // No single candidate passes: a physical effect may still pass together with the soil
        // nuisance when neither does alone (given soil parameters off in the direction the
        // effect cannot correct). The pair must pass the tests against the current model and
        // the effect against the nuisance alone.
        let mut joint: Option<(Candidate, Evaluated, Evaluated)> = None;
        if added.is_none()
            && pool.contains(&Candidate::Soil)
            && let Some(soil_ev) = scored
                .iter()
                .find(|(c, _)| *c == Candidate::Soil)
                .and_then(|(_, e)| e.as_ref().ok())
        {
            let physical: Vec<Candidate> = pool
                .iter()
                .copied()
                .filter(|c| matches!(c, Candidate::Effect(_)) && !excluded.contains(c))
                .filter(|c| {
                    // Not when the design cannot tell it from the nuisance.
                    !round_pairs.iter().any(|p| {
                        (p.a == c.as_str() && p.b == "soil") || (p.b == c.as_str() && p.a == "soil")
                    })
                })
                .collect();
            progress(Tick::Round {
                what: format!(
                    "round {round_index}: {} candidates with the soil nuisance",
                    physical.len()
                ),
                fits: physical.len() * (k + 1),
            });
            let pairs: Vec<(Candidate, Result<Evaluated, FitError>)> = physical
                .par_iter()
                .map(|&c| {
                    let s = current.structure.with(c).with(Candidate::Soil);
                    (c, ctx.evaluate_candidate(&current, &s, c))
                })
                .collect();
            let passes = |(rel, in_se, d_aicc): (f64, f64, f64)| th.pass(rel, in_se, d_aicc);
            let mut best: Option<(Candidate, Evaluated)> = None;
            for (c, ev) in pairs {
                let Ok(ev) = ev else { continue };
                let Candidate::Effect(id) = c else { continue };
                let vs_current = compare(runs, &current, &ev);
                let vs_soil = compare(runs, soil_ev, &ev);
                let share = stable_share(&ev, id.as_str());
                let pinned = pinned(&ev, id);
                let ok = passes(vs_current)
                    && passes(vs_soil)
                    && !pinned
                    && share.is_none_or(|s| s >= th.min_stable_share);
                scores.push(CandidateScore {
                    effect: format!("{} + soil", c.as_str()),
                    gap: Some(ev.gap),
                    relative_drop: Some(vs_current.0),
                    drop_in_se: Some(vs_current.1.min(1e9)),
                    delta_aicc: Some(vs_current.2),
                    stable_share: share,
                    at_bound: pinned,
                    passes: ok,
                    verdict: format!(
                        "{}: against the current model held-out gap {:+.1} %, {:.1} standard errors, ΔAICc {:.1}; against the soil nuisance alone {:+.1} %, {:.1} standard errors, ΔAICc {:.1}",
                        if ok { "passes" } else { "fails" },
                        -100.0 * vs_current.0,
                        vs_current.1,
                        vs_current.2,
                        -100.0 * vs_soil.0,
                        vs_soil.1,
                        vs_soil.2
                    ),
                });
                if ok
                    && best
                        .as_ref()
                        .is_none_or(|b| ev.gap.combined < b.1.gap.combined)
                {
                    best = Some((c, ev));
                }
            }
            if let Some((c, ev)) = best {
                joint = Some((c, soil_ev.clone(), ev));
            }
        }
        rounds.push(Round {
            index: round_index,
            model: current.structure.names(),
            gap_before: current.gap,
            candidates: scores.clone(),
            not_tried,
            confounded: round_pairs,
            added: match (&added, &joint) {
                (Some(a), _) => Some(a.as_str().to_string()),
                (None, Some((c, _, _))) => Some(format!("soil + {}", c.as_str())),
                _ => None,
            },
        });
        // The evaluations to add, in order: one candidate, or the nuisance then the effect.
        let adds: Vec<(Candidate, Evaluated)> = match (added, joint) {
            (Some(c), _) => match scored
                .into_iter()
                .find(|(e, _)| *e == c)
                .and_then(|(_, ev)| ev.ok())
            {
                Some(ev) => vec![(c, ev)],
                None => break,
            },
            (None, Some((c, soil_ev, ev))) => vec![(Candidate::Soil, soil_ev), (c, ev)],
            (None, None) => break,
        };
        let together = adds.len() == 2;
        for (c, ev) in adds {
            let after_statements = ctx.structure(&ev.residuals);
            let (where_statement, exposed_by) =
                match exposure(&current_statements, &after_statements) {
                    Some((s, e)) => (Some(s), Some(e)),
                    None => (None, None),
                };
            let (drop, se) = cv::paired_drop(runs, &current.cv_residuals, &ev.cv_residuals);
            let (explanation, acts_on) = explain(c, &measured);
            let rel = 1.0 - ev.gap.combined / current.gap.combined;
            steps.push(Step {
                effect: c.as_str().into(),
                explanation,
                acts_on,
                where_statement,
                exposed_by,
                evidence: Evidence {
                    gap_before: current.gap,
                    gap_after: ev.gap,
                    relative_drop: rel,
                    drop_in_se: if se > 0.0 { drop / se } else { 1e9 },
                    criterion: "AICc".into(),
                    aicc_before: current.full.stats.aicc,
                    aicc_after: ev.full.stats.aicc,
                    delta_aicc: ev.full.stats.aicc - current.full.stats.aicc,
                },
                coefficients: coefficients(&ev.full),
                candidates: scores.clone(),
                residuals: ev.residuals.clone(),
            });
            let numbers = format!(
                "held-out gap −{:.1} %, {:.1} standard errors, ΔAICc {:.1}",
                100.0 * rel,
                if se > 0.0 { drop / se } else { f64::INFINITY },
                ev.full.stats.aicc - current.full.stats.aicc,
            );
            verdicts.insert(
                c,
                match c {
                    Candidate::Effect(_) => Verdict {
                        outcome: Outcome::Named,
                        reason: format!(
                            "{numbers}{}; stable in the folds",
                            if together {
                                " beyond the soil nuisance, adopted with it"
                            } else {
                                ""
                            }
                        ),
                        with: None,
                        decide: None,
                    },
                    Candidate::Split(id) => Verdict {
                        outcome: Outcome::Named,
                        reason: format!(
                            "{id}'s coefficients differ between soil states: each state's own give {numbers} against one for all; stable in the folds"
                        ),
                        with: None,
                        decide: None,
                    },
                    Candidate::Soil => Verdict {
                        outcome: Outcome::Adopted,
                        reason: if together {
                            format!(
                                "parameter error, adopted together with a physical effect that neither the effect nor the wheel runs' own n and kphi explain alone (alone it lowers the held-out gap by {:.1} %)",
                                100.0 * rel
                            )
                        } else {
                            format!(
                                "parameter error: the wheel runs' own n and kphi lower the held-out gap by {:.1} %",
                                100.0 * rel
                            )
                        },
                        with: None,
                        decide: None,
                    },
                },
            );
            current = ev;
            current_statements = after_statements;
        }
    }
    // Every candidate scored but not added gets its verdict from its last score.
    for &c in &applicable {
        if verdicts.contains_key(&c) {
            continue;
        }
        let v = match last_score.get(&c) {
            None if matches!(c, Candidate::Split(id) if !current.structure.effects.contains(&id)) => {
                Verdict {
                    outcome: Outcome::NotSupported,
                    reason: "not tried: the effect was not named, so it has no coefficient to split between soil states".into(),
                    with: None,
                    decide: None,
                }
            }
            Some(Ok(sc)) => {
                let (outcome, reason, decide) = verdict_of(sc, g, &th);
                Verdict {
                    outcome,
                    reason,
                    with: None,
                    decide,
                }
            }
            Some(Err(e)) => Verdict {
                outcome: Outcome::NotSupported,
                reason: format!("its fit failed: {e}"),
                with: None,
                decide: None,
            },
            None => Verdict {
                outcome: Outcome::NotSupported,
                reason: "not scored".into(),
                with: None,
                decide: None,
            },
        };
        verdicts.insert(c, v);
    }
    for (info, c) in candidates_info.iter_mut().zip(&library) {
        if let Some(v) = verdicts.get(c) {
            info.outcome = v.outcome;
            info.reason = v.reason.clone();
            info.confounded_with = v.with.clone();
            info.decide = v.decide.clone();
        }
    }

    let where_th = StructureThresholds {
        t: th.structure_t,
        relative_error_pct: th.structure_min_error_pct,
    };
    let final_stage = stage(&current, &current_statements, runs, where_th);
    let unexplained = final_stage.where_statements.clone();
    let soil = current
        .structure
        .soil
        .then(|| soil_adjustment(&ctx.priors, &current.full));
    let report = Discovery {
        soilbin_version: env!("CARGO_PKG_VERSION").into(),
        runs: runs.len(),
        conditions: g,
        folds: k,
        seed: opts.seed,
        scales: ScalesOut {
            sinkage_m: scales.sinkage_m,
            drawbar_n: scales.drawbar_n,
            torque_nm: scales.torque_nm,
        },
        thresholds: th.out(),
        design: DesignOut {
            lugged: ctx.design.lugged,
            drums: ctx.design.drums,
            smooth_or_cylinder_reference: ctx.design.smooth_or_cylinder_reference,
            loads: ctx.design.loads,
            slips: ctx.design.slips,
            speeds: ctx.design.speeds,
            lug_heights: ctx.design.lug_heights,
            lug_counts: ctx.design.lug_counts,
        },
        candidates: candidates_info,
        baseline: stage(&baseline, &baseline_statements, runs, where_th),
        named_effects: current
            .structure
            .effects
            .iter()
            .map(|e| e.as_str().to_string())
            .collect(),
        per_state_effects: current
            .structure
            .split
            .iter()
            .map(|e| e.as_str().to_string())
            .collect(),
        steps,
        rounds,
        confounded: confounded_all,
        final_stage,
        unexplained,
        measured,
        cv: cv_out,
        intervals: crate::result::intervals_basis(soil.is_some()),
        inputs: Vec::new(),
        soil,
        nested: None,
        leave_one_wheel_out: None,
    };
    Ok(Discovered {
        report,
        baseline: baseline.full.models,
        final_models: current.full.models,
    })
}

/// An estimate's 95 % interval as the soil sentence writes it (` [lo, hi]`, in exponent form
/// for kphi), with a one-sided interval (the value at a bound or on an active constraint)
/// saying so; empty without an interval.
fn interval_words(e: &soilbin_fit::Estimate, exponent: bool) -> String {
    let Some((a, b)) = e.ci95 else {
        return String::new();
    };
    let side = e
        .one_sided
        .as_ref()
        .map_or(String::new(), |o| format!(" ({})", o.describe()));
    if exponent {
        format!(" [{a:.4e}, {b:.4e}]{side}")
    } else {
        format!(" [{a:.4}, {b:.4}]{side}")
    }
}

/// What the wheel runs imply for each state's soil, in words.
fn soil_adjustment(priors: &[SoilPrior], fit: &WheelFit) -> SoilAdjustment {
    let est = |name: String| fit.estimates.iter().find(|e| e.name == name);
    let states = priors
        .iter()
        .filter_map(|p| {
            let n = est(format!("n[{}]", p.state))?;
            let kphi = est(format!("{}[{}]", p.kphi_name, p.state))?;
            let phi = est(format!("phi_deg[{}]", p.state));
            let src = if p.from_tests {
                "soil tests"
            } else {
                "given values"
            };
            let ci = |e: &soilbin_fit::Estimate| interval_words(e, false);
            let text = format!(
                "{} soil: the wheel runs imply n = {:.3}{} instead of the {src}' {:.3} (± {:.3}), and {} = {:.4e}{} instead of {:.4e}{}",
                p.state,
                n.value,
                ci(n),
                p.n,
                p.n_sd,
                p.kphi_name,
                kphi.value,
                interval_words(kphi, true),
                p.kphi,
                phi.map_or(String::new(), |phi| format!(
                    ", and φ = {:.1}° instead of {:.1}°",
                    phi.value, p.phi_deg
                ))
            );
            Some(SoilStateAdjustment {
                soil_state: p.state.as_str().into(),
                prior_source: src.into(),
                n_prior: p.n,
                n_prior_sd: p.n_sd,
                n: n.value,
                n_ci95: n.ci95.map(|(a, b)| [a, b]),
                kphi_prior: p.kphi,
                kphi_prior_log_sd: p.kphi_log_sd,
                kphi: kphi.value,
                kphi_ci95: kphi.ci95.map(|(a, b)| [a, b]),
                kphi_parameter: p.kphi_name.to_string(),
                phi_deg: phi.map(|e| e.value),
                phi_ci95_deg: phi.and_then(|e| e.ci95.map(|(a, b)| [a, b])),
                text,
            })
        })
        .collect();
    SoilAdjustment { states }
}

/// The candidate's sensitivity to each covariate: mean scaled ∂/∂coefficient per level.
fn signature(ctx: &Ctx<'_>, models: &StateModels, coefs: &[CoefficientBounds]) -> Vec<Signature> {
    let free: Vec<FreeParam> = coefs.iter().map(|c| FreeParam::shared(&c.name)).collect();
    let (cols, layout) = ctx.columns(models, &free);
    let mut out = Vec::new();
    for (j, c) in coefs.iter().enumerate() {
        for q in Quantity::MEASURED {
            for cov in Covariate::ALL {
                let mut levels: Vec<(String, f64, usize)> = Vec::new();
                for (row, &(i, qq)) in layout.iter().enumerate() {
                    if qq != q {
                        continue;
                    }
                    let label = level_label(cov, &ctx.runs[i]);
                    match levels.iter_mut().find(|l| l.0 == label) {
                        Some(l) => {
                            l.1 += cols[j][row];
                            l.2 += 1;
                        }
                        None => levels.push((label, cols[j][row], 1)),
                    }
                }
                if levels.len() < 2 {
                    continue;
                }
                levels.sort_by(|a, b| a.0.cmp(&b.0));
                out.push(Signature {
                    coefficient: c.name.clone(),
                    quantity: q,
                    covariate: cov,
                    levels: levels
                        .into_iter()
                        .map(|(l, s, n)| (l, s / n as f64))
                        .collect(),
                });
            }
        }
    }
    out
}

/// A level label of a covariate for the signature: commanded-like rounding of numbers.
fn level_label(cov: Covariate, r: &RunData) -> String {
    match cov {
        Covariate::Slip => format!("{:.1}", r.point.slip()),
        Covariate::Load => format!("{:.0} N", (r.point.load_n() / 5.0).round() * 5.0),
        Covariate::Speed => format!("{:.0} mm/s", r.point.speed_m_s() * 1e3),
        _ => match cov.value(r) {
            structure::Value::Cat(s) => s,
            structure::Value::Num(x) => format!("{x}"),
        },
    }
}

/// Continuous covariates that vary together on these runs (|rank correlation| > 0.9), in words:
/// the usual reason two candidates cannot be told apart.
fn tied_covariates(runs: &[RunData]) -> Option<String> {
    let covs = [Covariate::Slip, Covariate::Load, Covariate::Speed];
    let mut said = Vec::new();
    for i in 0..covs.len() {
        for j in i + 1..covs.len() {
            let x: Vec<f64> = runs.iter().filter_map(|r| covs[i].number(r)).collect();
            let y: Vec<f64> = runs.iter().filter_map(|r| covs[j].number(r)).collect();
            let rho = stats::spearman(&x, &y);
            if rho.abs() > 0.9 {
                said.push(format!(
                    "on these runs {} and {} vary together (rank correlation {rho:.2}): runs that vary one at a fixed other would separate them",
                    covs[i].label(),
                    covs[j].label()
                ));
            }
        }
    }
    (!said.is_empty()).then(|| said.join("; "))
}

/// Candidate pairs with near-collinear sensitivities on these runs at the current model, the
/// soil nuisance included. Two physical candidates are compared after removing the directions
/// of the parameters already free and of the soil nuisance (two effects that differ only by a
/// constant shift of the soil's n cannot be told apart when n itself is uncertain); a physical
/// candidate and the nuisance after removing the free parameters' only.
fn confounded_pairs(
    ctx: &Ctx<'_>,
    current: &Evaluated,
    pool: &[Candidate],
    threshold: f64,
    round: usize,
) -> Vec<ConfoundedPair> {
    let free = ctx.problem(&current.full.models, &current.structure).free;
    let (cur_cols, _) = ctx.columns(&current.full.models, &free);
    let basis = stats::orthonormal_basis(&cur_cols, 1e-8);
    // The free parameters' and the nuisance's directions, when the nuisance is a candidate.
    let with_soil = pool.contains(&Candidate::Soil).then(|| {
        let soil: Vec<FreeParam> = ctx
            .problem(
                &current.full.models,
                &current.structure.with(Candidate::Soil),
            )
            .free
            .into_iter()
            .filter(|f| !free.contains(f))
            .collect();
        let (soil_cols, _) = ctx.columns(&current.full.models, &soil);
        let mut all = cur_cols.clone();
        all.extend(soil_cols);
        stats::orthonormal_basis(&all, 1e-8)
    });
    // (candidate, its space without the free directions, without the free and soil directions)
    type Spaces = (Candidate, Vec<Vec<f64>>, Option<Vec<Vec<f64>>>);
    let spaces: Vec<Spaces> = pool
        .par_iter()
        .filter_map(|&c| {
            let models = with_candidate(&current.full.models, c, &ctx.design, 1.0).ok()?;
            let all = ctx.problem(&models, &current.structure.with(c)).free;
            let mine: Vec<FreeParam> = all.into_iter().filter(|f| !free.contains(f)).collect();
            let (cols, _) = ctx.columns(&models, &mine);
            let (proj, _) = stats::project_out(&cols, &basis);
            let beyond_soil = match (c, &with_soil) {
                (Candidate::Effect(_), Some(b)) => {
                    let (p, _) = stats::project_out(&cols, b);
                    Some(stats::orthonormal_basis(&p, 1e-6))
                }
                _ => None,
            };
            Some((c, stats::orthonormal_basis(&proj, 1e-6), beyond_soil))
        })
        .collect();
    let mut out = Vec::new();
    for i in 0..spaces.len() {
        for j in i + 1..spaces.len() {
            let (a, b) = (&spaces[i], &spaces[j]);
            let cos = match (a.0, b.0, &a.2, &b.2) {
                // The same wheels only: the design cannot tell them apart.
                (Candidate::Effect(x), Candidate::Effect(y), _, _)
                    if soilbin_fit::pipeline::same_wheels(ctx.runs, x, y) =>
                {
                    1.0
                }
                (_, _, Some(x), Some(y)) => stats::max_principal_cos(x, y),
                _ => stats::max_principal_cos(&a.1, &b.1),
            };
            if cos > threshold {
                out.push(ConfoundedPair {
                    a: a.0.as_str().into(),
                    b: b.0.as_str().into(),
                    cos,
                    round,
                    decision: String::new(),
                });
            }
        }
    }
    out
}

/// The evaluation of a fixed structure on `train` runs, for the outer loops: its fit's models.
pub(crate) fn fit_structure(
    ctx: &Ctx<'_>,
    train: &[RunData],
    structure: &Structure,
    start: &StateModels,
) -> Result<StateModels, FitError> {
    let problem = ctx.problem(start, structure);
    fit_wheel(train, start, &problem, &ctx.scales, &ctx.opts.lm).map(|f| f.models)
}

/// The soil priors and noise of a selection's context, for the outer loops.
pub(crate) fn outer_ctx<'a>(
    runs: &'a [RunData],
    start: &StateModels,
    opts: &'a Options,
    progress: &'a (dyn Fn(Tick) + Sync),
    noise: f64,
) -> Ctx<'a> {
    let priors = start
        .0
        .iter()
        .map(|(&s, m): (&SoilState, &Model)| {
            opts.soil
                .iter()
                .find(|p| p.state == s)
                .copied()
                .unwrap_or_else(|| SoilPrior::given_soil(s, m.soil()))
        })
        .collect();
    Ctx {
        runs,
        scales: Scales::of(runs),
        fold: vec![0; runs.len()],
        k: 0,
        design: Design::of(runs.iter().map(|r| (&r.wheel, &r.point))),
        opts,
        progress,
        priors,
        noise,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use soilbin_model::fit_record::OneSided;

    #[test]
    fn the_soil_sentence_marks_a_one_sided_interval() {
        let mut e = soilbin_fit::Estimate {
            name: "n[natural]".into(),
            value: 0.3,
            std_err: Some(0.02),
            ci95: Some((0.3, 0.3328)),
            at_bound: true,
            identifiable: true,
            one_sided: Some(OneSided::AtLowerBound),
        };
        assert_eq!(
            interval_words(&e, false),
            " [0.3000, 0.3328] (one-sided: at its lower bound)"
        );
        e.one_sided = None;
        e.ci95 = Some((820000.0, 910000.0));
        assert_eq!(interval_words(&e, true), " [8.2000e5, 9.1000e5]");
        e.ci95 = None;
        assert_eq!(interval_words(&e, false), "");
    }
}
