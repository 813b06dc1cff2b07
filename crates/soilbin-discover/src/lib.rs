//! soilbin-discover: where the classical model and the measurements disagree, which physical
//! effect is missing, and how much adding it closes the gap on runs the fit never saw.
//!
//! The workflow ([`discover`]), on plain data (the fit crate's [`RunData`]):
//! 1. **Baseline**: the classical model (no effects) with the soil parameters given per state,
//!    a0 and a1 calibrated by [`soilbin_fit::fit_wheel_runs`].
//! 2. **Where**: residuals of sinkage, drawbar pull and torque, each divided by the RMS of the
//!    measured quantity, tested against every covariate ([`structure`]): plain-words statements
//!    with numbers.
//! 3. **Name**: the candidate library is the model crate's [`EffectId::ALL`] (`slip_sinkage`,
//!    `lug`, `wheel_shape`, `speed`, `bulldozing`, `load_sinkage`): each with its explanation,
//!    the quantities it acts on, coefficient bounds from [`soilbin_model::Model::parameters`]
//!    and applicability from [`EffectId::identifiable`]. Every applicable candidate not yet in
//!    the model is refitted (free: a0, a1 and the coefficients of every effect in the model plus
//!    the candidate's) and scored on held-out runs.
//! 4. **Add**: the candidate with the lowest held-out gap is added only if it passes every test
//!    of [`Thresholds`]; repeat until none passes. Before each round, pairs of candidates whose
//!    sensitivities are near-collinear on these runs are flagged ([`Thresholds::confounded_cos`]);
//!    when the best candidate's partner passes as well, neither is added and the pair is
//!    reported instead of one being picked at random.
//! 5. **Show**: held-out gaps per step, per quantity and combined, coefficients with intervals,
//!    the covariate that exposed each effect, what remains unexplained ([`Discovery`]).
//!
//! The gap: the root-mean-square, over held-out runs and over the three quantities, of
//! (prediction − measurement)/scale, with scale the RMS of the measured quantity over all runs;
//! cross-validation is grouped by [`RunData::condition`] ([`cv`]).

mod cv;
mod result;
pub mod stats;
pub mod structure;

pub use cv::{FAILED_PREDICTION_RESIDUAL, Gap, folds};
pub use result::*;
pub use soilbin_fit::{LmOptions, RunData, Scales, StateModels, WheelFit};
pub use structure::{Covariate, Quantity, RunResidual, Statement, StructureThresholds};

use rayon::prelude::*;
use soilbin_fit::{FitError, fit_wheel_runs, predict_runs};
use soilbin_model::Design;
use soilbin_model::{EffectId, Model, SoilState};
use std::collections::BTreeMap;

/// The thresholds of the selection and of the where-statements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// A candidate must lower the held-out combined gap by at least this fraction (5 %).
    ///
    /// Why: with the rig's run-to-run scatter (soil preparation, slip control) the best
    /// spurious candidate fitted on four fifths of the runs lowered the held-out gap by at most
    /// about 4 % on simulated batches without hidden effects (typically under 2 %); an effect
    /// worth naming removes structure, not noise. With the other two tests no candidate was
    /// named on 84 such batches (24 of them in the test suite).
    pub min_relative_drop: f64,
    /// ... and by at least this many standard errors of the drop of the squared gap, paired over
    /// held-out conditions (2: the one-standard-error rule, prefer the simpler model unless the
    /// richer one is better by more than the uncertainty of the comparison, made twice as strict
    /// because after the first effect the comparison is made at the noise floor, where a
    /// wheel-specific candidate such as `lug` fits one wheel's random offset: on simulated
    /// batches such spurious second steps reached 1.7 standard errors, true effects 3 or more).
    pub min_drop_in_se: f64,
    /// ... and the full-data fit must lower AICc by more than this (ΔAICc ≤ −10).
    ///
    /// Why AICc: the runs are few for the parameters (n/k < 40 on most catalogs), where AIC
    /// under-penalizes and AICc does not. Why 10: Burnham & Anderson's "essentially no support"
    /// for the model that is worse by more than 10; residuals of one run's three quantities are
    /// correlated (one soil preparation), so the nominal likelihood overstates the evidence and
    /// a weaker level (2 or 4) would pass noise.
    pub max_delta_aicc: f64,
    /// Two candidates are confounded when the cosine of the smallest principal angle between
    /// their scaled sensitivity columns, after projecting out the parameters already free,
    /// exceeds this (0.95: what distinguishes one from the other is under √(1 − 0.95²) ≈ 31 % of
    /// its signature, below what the run-to-run scatter of these designs lets a fit resolve).
    pub confounded_cos: f64,
    /// Where-statements: smallest |t| (3).
    pub structure_t: f64,
    /// Where-statements: smallest relative error, % (2).
    pub structure_min_error_pct: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            min_relative_drop: 0.05,
            min_drop_in_se: 2.0,
            max_delta_aicc: -10.0,
            confounded_cos: 0.95,
            structure_t: 3.0,
            structure_min_error_pct: 2.0,
        }
    }
}

impl Thresholds {
    fn out(&self) -> ThresholdsOut {
        ThresholdsOut {
            min_relative_drop: self.min_relative_drop,
            min_drop_in_se: self.min_drop_in_se,
            max_delta_aicc: self.max_delta_aicc,
            confounded_cos: self.confounded_cos,
            structure_t: self.structure_t,
            structure_min_error_pct: self.structure_min_error_pct,
            why: vec![
                format!(
                    "min_relative_drop {}: on simulated batches without hidden effects the best spurious candidate lowered the held-out gap by at most about 4 % (typically under 2 %); with the other two tests nothing was named on 84 such batches",
                    self.min_relative_drop
                ),
                format!(
                    "min_drop_in_se {}: the one-standard-error rule made twice as strict (standard error of the drop paired over held-out test conditions): after the first effect the comparison is at the noise floor, where spurious wheel-specific steps reached 1.7 standard errors on simulated batches and true effects 3 or more",
                    self.min_drop_in_se
                ),
                format!(
                    "max_delta_aicc {}: AICc because runs are few for the parameters (n/k < 40); 10 is 'essentially no support' for the worse model (Burnham & Anderson), needed because one run's three residuals share a soil preparation",
                    self.max_delta_aicc
                ),
                format!(
                    "confounded_cos {}: the part of one candidate's signature the other cannot mimic is below 31 %, less than these designs resolve",
                    self.confounded_cos
                ),
                format!(
                    "structure_t {} and structure_min_error_pct {}: p of about 0.003 per test, family-wise below about 10 % over the 27 tests; errors under 2 % are not worth a statement",
                    self.structure_t, self.structure_min_error_pct
                ),
            ],
        }
    }
}

/// Settings of a discovery.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Folds of the grouped cross-validation (lowered to the number of conditions).
    pub folds: usize,
    /// Seed of the fold assignment.
    pub seed: u64,
    /// Acceptance and reporting thresholds.
    pub thresholds: Thresholds,
    /// Candidates to consider (default: every effect of the model crate).
    pub candidates: Vec<EffectId>,
    /// Settings of every fit.
    pub lm: LmOptions,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            folds: 5,
            seed: 0,
            thresholds: Thresholds::default(),
            candidates: EffectId::ALL.to_vec(),
            lm: LmOptions {
                max_iterations: 60,
                ftol: 1e-9,
                xtol: 1e-8,
                ..LmOptions::default()
            },
        }
    }
}

/// Fewest test conditions for a grouped cross-validation.
pub const MIN_CONDITIONS: usize = 4;

/// Why a discovery could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiscoverError {
    /// No runs.
    #[error("no wheel runs to discover from")]
    NoRuns,
    /// Too few conditions to hold any out.
    #[error(
        "only {conditions} distinct test conditions: grouped cross-validation needs at least {needed}"
    )]
    TooFewConditions {
        /// Conditions found.
        conditions: usize,
        /// Needed.
        needed: usize,
    },
    /// A run's soil state has no start model.
    #[error("run {trial_id}: no soil parameters for soil state '{state}'")]
    NoModelForState {
        /// The run.
        trial_id: String,
        /// Its state.
        state: SoilState,
    },
    /// The baseline fit failed.
    #[error("the baseline fit (classical model, a0 and a1 free) failed: {0}")]
    Baseline(FitError),
    /// A fit of the final structure failed.
    #[error("the fit with effects [{effects}] failed: {source}")]
    Fit {
        /// The effects of the structure.
        effects: String,
        /// The fit's error.
        source: FitError,
    },
}

/// Progress of the slow part: one call per finished fit.
#[derive(Debug, Clone, PartialEq)]
pub enum Tick {
    /// A round (or the baseline) starts with this many fits.
    Round {
        /// What runs.
        what: String,
        /// Fits in it.
        fits: usize,
    },
    /// One fit finished.
    Fit,
}

/// What [`discover`] returns: the report and the models.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// discovery.json.
    pub report: Discovery,
    /// The baseline models (classical, a0 and a1 calibrated).
    pub baseline: StateModels,
    /// The final models (baseline plus the named effects, refitted on all runs).
    pub final_models: StateModels,
}

/// A structure evaluated: its fit on all runs and its held-out residuals.
#[derive(Debug, Clone)]
struct Evaluated {
    effects: Vec<EffectId>,
    full: WheelFit,
    residuals: Vec<RunResidual>,
    fit_gap: Gap,
    cv_residuals: Vec<[Option<f64>; 3]>,
    gap: Gap,
}

/// Names of the free parameters of a structure: a0, a1 and every coefficient of its effects.
fn free_names(models: &StateModels, effects: &[EffectId]) -> Vec<&'static str> {
    let mut out = vec!["a0", "a1"];
    if let Some(m) = models.0.values().next() {
        for p in m.parameters() {
            if effects.iter().any(|id| {
                p.name
                    .strip_prefix(id.as_str())
                    .is_some_and(|r| r.starts_with('.'))
            }) {
                out.push(p.name);
            }
        }
    }
    out
}

/// Every state's model with one more effect, started where the fit starts it
/// ([`EffectId::start_effect`] on the design of all runs: `speed`'s and `load_sinkage`'s
/// references at the data's centre).
fn with_effect(
    models: &StateModels,
    id: EffectId,
    design: &Design,
) -> Result<StateModels, FitError> {
    let mut out = BTreeMap::new();
    for (&s, m) in &models.0 {
        let effects = m.effects().with(id.start_effect(design));
        out.insert(s, m.with_effects(effects)?);
    }
    Ok(StateModels(out))
}

fn effect_names(effects: &[EffectId]) -> Vec<String> {
    effects.iter().map(|e| e.as_str().to_string()).collect()
}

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

struct Ctx<'a> {
    runs: &'a [RunData],
    scales: Scales,
    fold: Vec<usize>,
    k: usize,
    /// The design of all runs: where candidates start ([`EffectId::start_effect`]).
    design: Design,
    opts: &'a Options,
    progress: &'a (dyn Fn(Tick) + Sync),
}

impl Ctx<'_> {
    /// Fit a structure on all runs and in every fold; held-out residuals of every run.
    fn evaluate(&self, effects: &[EffectId], start: &StateModels) -> Result<Evaluated, FitError> {
        let free = free_names(start, effects);
        let fits: Vec<Result<WheelFit, FitError>> = (0..=self.k)
            .into_par_iter()
            .map(|f| {
                let out = if f == self.k {
                    fit_wheel_runs(self.runs, start, &free, &self.scales, &self.opts.lm)
                } else {
                    let train: Vec<RunData> = self
                        .runs
                        .iter()
                        .zip(&self.fold)
                        .filter(|(_, g)| **g != f)
                        .map(|(r, _)| r.clone())
                        .collect();
                    fit_wheel_runs(&train, start, &free, &self.scales, &self.opts.lm)
                };
                (self.progress)(Tick::Fit);
                out
            })
            .collect();
        let mut fits = fits.into_iter().collect::<Result<Vec<_>, _>>()?;
        let full = fits.pop().ok_or(FitError::NoRuns)?;
        let mut cv_residuals = vec![[None; 3]; self.runs.len()];
        let mut failed = 0;
        for (f, fit) in fits.iter().enumerate() {
            let idx: Vec<usize> = (0..self.runs.len())
                .filter(|&i| self.fold[i] == f)
                .collect();
            let test: Vec<RunData> = idx.iter().map(|&i| self.runs[i].clone()).collect();
            let solves = predict_runs(&test, &fit.models);
            for (j, &i) in idx.iter().enumerate() {
                let (res, _, fail) = cv::run_residuals(&test[j], &solves[j], &self.scales);
                failed += usize::from(fail);
                cv_residuals[i] = res;
            }
        }
        let gap = Gap::of(&cv_residuals, failed);
        let (residuals, fit_gap) = residuals_of(self.runs, &full.models, &self.scales);
        Ok(Evaluated {
            effects: effects.to_vec(),
            full,
            residuals,
            fit_gap,
            cv_residuals,
            gap,
        })
    }

    fn structure(&self, res: &[RunResidual]) -> Vec<Statement> {
        let th = StructureThresholds {
            t: self.opts.thresholds.structure_t,
            relative_error_pct: self.opts.thresholds.structure_min_error_pct,
        };
        structure::analyse_all(self.runs, res, th)
    }

    /// Scaled sensitivity columns of `names` over the measured (run, quantity) entries.
    fn columns(
        &self,
        models: &StateModels,
        names: &[&str],
    ) -> (Vec<Vec<f64>>, Vec<(usize, Quantity)>) {
        let per_run: Vec<Option<soilbin_model::Sensitivity>> = self
            .runs
            .par_iter()
            .map(|r| {
                models
                    .get(r.state)
                    .and_then(|m| m.sensitivities(&r.wheel, &r.point, names).ok())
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
        let cols = (0..names.len())
            .map(|j| {
                layout
                    .iter()
                    .map(|&(i, q)| {
                        per_run[i].as_ref().map_or(0.0, |s| {
                            let d = match q {
                                Quantity::Sinkage => &s.d_sinkage_m,
                                Quantity::Drawbar => &s.d_drawbar_n,
                                Quantity::Torque => &s.d_torque_nm,
                                // The layout holds measured quantities only.
                                Quantity::RollingResistance => return 0.0,
                            };
                            d[j] / scale[q.index()]
                        })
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

fn stage(ev: &Evaluated, statements: &[Statement]) -> Stage {
    Stage {
        effects: effect_names(&ev.effects),
        gap: ev.gap,
        fit_gap: ev.fit_gap,
        coefficients: coefficients(&ev.full),
        fit: summary(&ev.full),
        where_statements: structure::merge(statements)
            .into_iter()
            .filter(|s| s.significant)
            .collect(),
        residuals: ev.residuals.clone(),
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

/// Run the discovery on `runs`, starting from `start` (one model per soil state with the soil
/// parameters to use; its stress parameters are the starting values of a0 and a1; any effects
/// in it are dropped: the baseline is classical).
pub fn discover(
    runs: &[RunData],
    start: &StateModels,
    opts: &Options,
    progress: &(dyn Fn(Tick) + Sync),
) -> Result<Outcome, DiscoverError> {
    if runs.is_empty() {
        return Err(DiscoverError::NoRuns);
    }
    for r in runs {
        if start.get(r.state).is_none() {
            return Err(DiscoverError::NoModelForState {
                trial_id: r.trial_id.clone(),
                state: r.state,
            });
        }
    }
    let mut conditions: Vec<&str> = runs.iter().map(|r| r.condition.as_str()).collect();
    conditions.sort_unstable();
    conditions.dedup();
    if conditions.len() < MIN_CONDITIONS {
        return Err(DiscoverError::TooFewConditions {
            conditions: conditions.len(),
            needed: MIN_CONDITIONS,
        });
    }
    let classical = StateModels(
        start
            .0
            .iter()
            .map(|(&s, m)| (s, Model::classical(*m.soil(), *m.stress())))
            .collect(),
    );
    let scales = Scales::of(runs);
    let (fold, k) = cv::folds(runs, opts.folds, opts.seed);
    let design = Design::of(runs.iter().map(|r| (&r.wheel, &r.point)));
    let ctx = Ctx {
        runs,
        scales,
        fold,
        k,
        design,
        opts,
        progress,
    };
    let th = opts.thresholds;
    let tied = tied_covariates(runs);

    progress(Tick::Round {
        what: "baseline".into(),
        fits: k + 1,
    });
    let baseline = ctx
        .evaluate(&[], &classical)
        .map_err(DiscoverError::Baseline)?;
    let baseline_statements = ctx.structure(&baseline.residuals);

    // The candidate library on these runs.
    let mut not_applicable: Vec<NotTried> = Vec::new();
    let mut applicable: Vec<EffectId> = Vec::new();
    let mut candidates_info = Vec::new();
    for &id in &opts.candidates {
        let why = id.identifiable(&design).err();
        let with = with_effect(&baseline.full.models, id, &ctx.design).ok();
        let coefs: Vec<CoefficientBounds> = with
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
        let signature = match (&why, &with) {
            (None, Some(m)) => signature(&ctx, m, &coefs),
            _ => Vec::new(),
        };
        match why {
            None => applicable.push(id),
            Some(w) => not_applicable.push(NotTried {
                effect: id.as_str().into(),
                why: w.into(),
            }),
        }
        candidates_info.push(CandidateInfo {
            effect: id.as_str().into(),
            explanation: id.explanation().into(),
            acts_on: id.acts_on().to_vec(),
            coefficients: coefs,
            applicable: why.is_none(),
            why_not: why.map(str::to_string),
            signature,
        });
    }

    let mut current = baseline.clone();
    let mut current_statements = baseline_statements.clone();
    let mut steps = Vec::new();
    let mut rounds = Vec::new();
    let mut confounded_all: Vec<ConfoundedPair> = Vec::new();
    let mut excluded: Vec<EffectId> = Vec::new();
    for round_index in 1..=applicable.len() {
        let pool: Vec<EffectId> = applicable
            .iter()
            .copied()
            .filter(|id| !current.effects.contains(id) && !excluded.contains(id))
            .collect();
        let mut not_tried = not_applicable.clone();
        not_tried.extend(excluded.iter().map(|id| NotTried {
            effect: id.as_str().into(),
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
        let scored: Vec<(EffectId, Result<Evaluated, String>)> = pool
            .par_iter()
            .map(|&id| {
                let mut effects = current.effects.clone();
                effects.push(id);
                let ev = with_effect(&current.full.models, id, &ctx.design)
                    .and_then(|start| ctx.evaluate(&effects, &start))
                    .map_err(|e| e.to_string());
                (id, ev)
            })
            .collect();
        let mut scores: Vec<CandidateScore> = Vec::new();
        let mut passing: Vec<(EffectId, f64)> = Vec::new();
        for (id, ev) in &scored {
            match ev {
                Err(e) => scores.push(CandidateScore {
                    effect: id.as_str().into(),
                    gap: None,
                    relative_drop: None,
                    drop_in_se: None,
                    delta_aicc: None,
                    passes: false,
                    verdict: format!("a fit failed: {e}"),
                }),
                Ok(ev) => {
                    // A perfect current model (gap 0) leaves nothing to drop; NaN fails every test.
                    let rel = if current.gap.combined > 0.0 {
                        1.0 - ev.gap.combined / current.gap.combined
                    } else {
                        0.0
                    };
                    let (drop, se) = cv::paired_drop(runs, &current.cv_residuals, &ev.cv_residuals);
                    let in_se = if se > 0.0 {
                        drop / se
                    } else if drop > 0.0 {
                        f64::INFINITY
                    } else {
                        0.0
                    };
                    let d_aicc = ev.full.stats.aicc - current.full.stats.aicc;
                    let mut fails = Vec::new();
                    if rel.is_nan() || rel < th.min_relative_drop {
                        fails.push(format!(
                            "held-out gap drops by {:.1} % (< {:.0} %)",
                            100.0 * rel,
                            100.0 * th.min_relative_drop
                        ));
                    }
                    if in_se.is_nan() || in_se < th.min_drop_in_se {
                        fails.push(format!(
                            "the drop is {in_se:.1} standard errors (< {})",
                            th.min_drop_in_se
                        ));
                    }
                    if d_aicc.is_nan() || d_aicc > th.max_delta_aicc {
                        fails.push(format!("ΔAICc = {d_aicc:.1} (> {})", th.max_delta_aicc));
                    }
                    let passes = fails.is_empty();
                    let verdict = if passes {
                        format!(
                            "passes: held-out gap −{:.1} %, {in_se:.1} standard errors, ΔAICc = {d_aicc:.1}",
                            100.0 * rel
                        )
                    } else {
                        format!("fails: {}", fails.join("; "))
                    };
                    if passes {
                        passing.push((*id, ev.gap.combined));
                    }
                    scores.push(CandidateScore {
                        effect: id.as_str().into(),
                        gap: Some(ev.gap),
                        relative_drop: Some(rel),
                        drop_in_se: Some(in_se.min(1e9)),
                        delta_aicc: Some(d_aicc),
                        passes,
                        verdict,
                    });
                }
            }
        }
        passing.sort_by(|a, b| a.1.total_cmp(&b.1));
        let passes = |id: EffectId| passing.iter().any(|p| p.0 == id);
        let mut round_pairs = pairs.clone();
        let mut added: Option<EffectId> = None;
        for &(id, _) in &passing {
            if excluded.contains(&id) {
                continue;
            }
            let partner = round_pairs.iter().find_map(|p| {
                let other = if p.a == id.as_str() {
                    &p.b
                } else if p.b == id.as_str() {
                    &p.a
                } else {
                    return None;
                };
                pool.iter()
                    .copied()
                    .find(|e| e.as_str() == other && passes(*e) && !excluded.contains(e))
            });
            match partner {
                Some(other) => {
                    for p in round_pairs.iter_mut() {
                        if (p.a == id.as_str() && p.b == other.as_str())
                            || (p.b == id.as_str() && p.a == other.as_str())
                        {
                            p.decision = format!(
                                "neither added: both {} and {} improve the held-out gap and the design cannot tell them apart (|cos| = {:.3}); {}",
                                id.as_str(),
                                other.as_str(),
                                p.cos,
                                tied.as_deref()
                                    .unwrap_or("runs that vary what separates them are needed")
                            );
                        }
                    }
                    excluded.push(id);
                    excluded.push(other);
                }
                None => {
                    added = Some(id);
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
            } else if p.decision.starts_with("neither added") {
                // A later round's decision about the same pair supersedes an earlier one.
                if let Some(q) = confounded_all.iter_mut().find(|q| q.a == p.a && q.b == p.b) {
                    *q = p.clone();
                }
            }
        }
        rounds.push(Round {
            index: round_index,
            model: effect_names(&current.effects),
            gap_before: current.gap,
            candidates: scores.clone(),
            not_tried,
            confounded: round_pairs,
            added: added.map(|a| a.as_str().to_string()),
        });
        let Some(id) = added else {
            break;
        };
        let Some(ev) = scored
            .into_iter()
            .find(|(e, _)| *e == id)
            .and_then(|(_, ev)| ev.ok())
        else {
            break;
        };
        let after_statements = ctx.structure(&ev.residuals);
        let (where_statement, exposed_by) = match exposure(&current_statements, &after_statements) {
            Some((s, e)) => (Some(s), Some(e)),
            None => (None, None),
        };
        let (drop, se) = cv::paired_drop(runs, &current.cv_residuals, &ev.cv_residuals);
        steps.push(Step {
            effect: id.as_str().into(),
            explanation: id.explanation().into(),
            acts_on: id.acts_on().to_vec(),
            where_statement,
            exposed_by,
            evidence: Evidence {
                gap_before: current.gap,
                gap_after: ev.gap,
                relative_drop: 1.0 - ev.gap.combined / current.gap.combined,
                drop_in_se: if se > 0.0 { drop / se } else { 1e9 },
                criterion: "AICc".into(),
                aicc_before: current.full.stats.aicc,
                aicc_after: ev.full.stats.aicc,
                delta_aicc: ev.full.stats.aicc - current.full.stats.aicc,
            },
            coefficients: coefficients(&ev.full),
            candidates: scores,
            residuals: ev.residuals.clone(),
        });
        current = ev;
        current_statements = after_statements;
    }

    let final_stage = stage(&current, &current_statements);
    let unexplained = final_stage.where_statements.clone();
    let report = Discovery {
        soilbin_version: env!("CARGO_PKG_VERSION").into(),
        runs: runs.len(),
        conditions: conditions.len(),
        folds: k,
        seed: opts.seed,
        scales: ScalesOut {
            sinkage_m: scales.sinkage_m,
            drawbar_n: scales.drawbar_n,
            torque_nm: scales.torque_nm,
        },
        thresholds: th.out(),
        design: DesignOut {
            lugged: design.lugged,
            drums: design.drums,
            smooth_or_cylinder_reference: design.smooth_or_cylinder_reference,
            loads: design.loads,
            slips: design.slips,
            speeds: design.speeds,
            lug_heights: design.lug_heights,
            lug_counts: design.lug_counts,
        },
        candidates: candidates_info,
        baseline: stage(&baseline, &baseline_statements),
        named_effects: effect_names(&current.effects),
        steps,
        rounds,
        confounded: confounded_all,
        final_stage,
        unexplained,
    };
    Ok(Outcome {
        report,
        baseline: baseline.full.models,
        final_models: current.full.models,
    })
}

/// The candidate's sensitivity to each covariate: mean scaled ∂/∂coefficient per level.
fn signature(ctx: &Ctx<'_>, models: &StateModels, coefs: &[CoefficientBounds]) -> Vec<Signature> {
    let names: Vec<&str> = coefs.iter().map(|c| c.name.as_str()).collect();
    let (cols, layout) = ctx.columns(models, &names);
    let mut out = Vec::new();
    for (j, name) in names.iter().enumerate() {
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
                    coefficient: name.to_string(),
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

/// Candidate pairs with near-collinear sensitivities on these runs at the current model.
fn confounded_pairs(
    ctx: &Ctx<'_>,
    current: &Evaluated,
    pool: &[EffectId],
    threshold: f64,
    round: usize,
) -> Vec<ConfoundedPair> {
    let free = free_names(&current.full.models, &current.effects);
    let (cur_cols, _) = ctx.columns(&current.full.models, &free);
    let basis = stats::orthonormal_basis(&cur_cols, 1e-8);
    let spaces: Vec<(EffectId, Vec<Vec<f64>>)> = pool
        .par_iter()
        .filter_map(|&id| {
            let models = with_effect(&current.full.models, id, &ctx.design).ok()?;
            let mut effects = current.effects.clone();
            effects.push(id);
            let names: Vec<&str> = free_names(&models, &effects)
                .into_iter()
                .filter(|n| !free.contains(n))
                .collect();
            let (cols, _) = ctx.columns(&models, &names);
            let (proj, _) = stats::project_out(&cols, &basis);
            Some((id, stats::orthonormal_basis(&proj, 1e-6)))
        })
        .collect();
    let mut out = Vec::new();
    for i in 0..spaces.len() {
        for j in i + 1..spaces.len() {
            let cos = stats::max_principal_cos(&spaces[i].1, &spaces[j].1);
            if cos > threshold {
                out.push(ConfoundedPair {
                    a: spaces[i].0.as_str().into(),
                    b: spaces[j].0.as_str().into(),
                    cos,
                    round,
                    decision: String::new(),
                });
            }
        }
    }
    out
}

/// JSON Schemas of the files this crate defines: (file name in schemas/, schema).
pub fn json_schemas() -> Vec<(&'static str, schemars::Schema)> {
    vec![("discovery.schema.json", schemars::schema_for!(Discovery))]
}
