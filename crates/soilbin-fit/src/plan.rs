//! The next trials to run: greedy optimal design over the model's sensitivities.
//!
//! **Information.** A run at operating point x adds, for each quantity q it measures, the row
//! g_q(x)/σ_q to the Jacobian of the fit, g_q the derivative of the predicted q with respect to
//! the planned parameters ([`Model::sensitivities`]) and σ_q the noise of q (the workflow passes
//! the noise the fit's own intervals assume, so that a planned sd is the interval the fit
//! repeated would report). The information of the runs already made is I₀ = Σ gᵀg/σ² over them plus a weak
//! prior on each parameter (sd a quarter of its bounds' width, or ten times its scale when a
//! bound is open), so that an effect the runs cannot identify yet has a finite, wide sd instead
//! of none. The soil tests' error is not in it: wheel runs do not reduce it.
//!
//! **D-optimal trials** shrink the intervals of the fitted coefficients and of the target
//! effects (those the design cannot identify yet): greedily, the candidate that most increases
//! log det I, Σ updated by the Woodbury identity after each pick. Each pick is labelled with the
//! parameter whose standard deviation it shrinks most, relatively.
//!
//! **T-optimal trials** separate two effects the runs cannot tell apart: each alternative
//! (the model with one of them, fitted to the runs) predicts every candidate; the trials are
//! those where the two predictions differ most relative to σ, distinct from each other, and the
//! expected separation of a trial is √Σ_q((y_A − y_B)/σ_q)² standard errors.
//!
//! The same budget spent on replicates of conditions already run (the greedy D-optimal choice
//! among them) is computed beside it, as the baseline the plan has to beat.

use crate::error::FitError;
use crate::linalg::{Mat, sym_eigen};
use crate::lm::LmOptions;
use crate::wheel::{FreeParam, RunData, Scales, StateModels, WheelProblem, fit_wheel};
use rayon::prelude::*;
use soilbin_model::{Design, EffectId, Model, OperatingPoint, SoilState, Wheel};
use std::collections::BTreeMap;

/// A trial the plan may choose: a wheel (an index into [`PlanInput::wheels`]), a soil state and
/// an operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub wheel: usize,
    pub state: SoilState,
    pub point: OperatingPoint,
}

/// What the planner works from.
#[derive(Debug, Clone)]
pub struct PlanInput<'a> {
    /// The runs already made (their information, their design, the alternatives' fits).
    pub runs: &'a [RunData],
    /// The fitted models per soil state.
    pub models: &'a StateModels,
    /// The fitted parameters to pin (e.g. a0, a1, the effects' coefficients).
    pub fitted: Vec<String>,
    /// Effects not in the model whose coefficients the plan should pin (the design cannot
    /// identify them yet); added at [`EffectId::start_effect`] of the runs' design.
    pub targets: Vec<EffectId>,
    /// Pairs of alternatives to separate.
    pub pairs: Vec<(Alternative, Alternative)>,
    /// Noise of one run's sinkage (m), drawbar pull (N), torque (N·m) at the typical size of
    /// the runs made; `None`: not measured (no information from it).
    pub noise: [Option<f64>; 3],
    /// Whether the noise grows with the run's size: sinkage's with the sinkage, torque's with
    /// the torque, drawbar pull's with the load, x relative to its RMS over the runs made:
    /// σ(x) = σ·√(½ + ½x²), half the variance constant (the rig's sensors), half proportional
    /// (a soil bin's run-to-run variation is multiplicative: each preparation a few per cent
    /// stiffer or softer). With constant noise the plan runs to the envelope's heavy corners,
    /// where a deep run is measured least precisely; with proportional noise alone, to the
    /// lightest load.
    pub proportional: bool,
    pub wheels: &'a [Wheel],
    pub candidates: &'a [Candidate],
    pub budget: usize,
    /// Parameters to pin (Dₛ-optimal: the determinant of their covariance only, the others
    /// nuisances); empty: all planned parameters (D-optimal).
    pub focus: Vec<String>,
    pub lm: LmOptions,
}

/// One explanation of a discrepancy that a pair's trials should tell from the other.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Alternative {
    /// A physical effect, added to the model (its coefficients fitted).
    Effect(EffectId),
    /// Parameter error in the soil: each state's n and kphi refitted from the wheel runs
    /// (within n ± 0.4 and kphi × [1/4, 4], as discover's soil nuisance), no effect added.
    Soil,
}

impl Alternative {
    pub fn as_str(self) -> &'static str {
        match self {
            Alternative::Effect(id) => id.as_str(),
            Alternative::Soil => "soil",
        }
    }
}

/// Why a trial was chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum Purpose {
    /// D-optimal: it shrinks this parameter's standard deviation most (from, to: the planned
    /// sd before and after this trial).
    Shrink {
        parameter: String,
        sd_before: f64,
        sd_after: f64,
    },
    /// T-optimal: the two effects' predictions differ here by `separation_se` standard errors
    /// (of one run's noise); `cumulative_se` over this pair's planned trials so far.
    Separate {
        a: Alternative,
        b: Alternative,
        separation_se: f64,
        cumulative_se: f64,
    },
}

/// One planned trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// Index into [`PlanInput::candidates`].
    pub candidate: usize,
    pub purpose: Purpose,
}

/// A planned parameter's standard deviation now, after the plan, and after the same number of
/// replicates of conditions already run (all under the linearized model).
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterGain {
    pub name: String,
    /// Whether it is one of [`PlanInput::targets`]' coefficients (not in the fitted model).
    pub target: bool,
    pub sd_now: f64,
    pub sd_planned: f64,
    pub sd_replicates: f64,
}

/// A pair's expected separation after the plan, in standard errors.
#[derive(Debug, Clone, PartialEq)]
pub struct PairGain {
    pub a: Alternative,
    pub b: Alternative,
    /// √Σ over the planned trials of the squared separation (0 when no trial went to it or the
    /// alternatives could not be fitted: `note` says why).
    pub separation_se: f64,
    /// The same over the runs already made: how well they separate the pair (small on a
    /// confounded design).
    pub separation_now_se: f64,
    pub note: Option<String>,
}

/// The plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub planned: Vec<Planned>,
    pub parameters: Vec<ParameterGain>,
    pub pairs: Vec<PairGain>,
    /// Candidates whose model does not converge (left out of the choice).
    pub unsolved: usize,
}

/// A pair, its separation per candidate (or why the alternatives could not be fitted), and
/// its separation over the runs made.
type PairSeparation = (Alternative, Alternative, Result<Vec<f64>, String>, f64);

/// Plan at most `budget` trials among the candidates (see the module documentation).
pub fn plan(input: &PlanInput<'_>) -> Result<Plan, FitError> {
    let design = Design::of(input.runs.iter().map(|r| (&r.wheel, &r.point)));
    let planning = with_effects(input.models, &input.targets, &design)?;
    let names = planned_names(&planning, &input.fitted, &input.targets);
    let refs: Vec<&str> = names.iter().map(|(n, _)| n.as_str()).collect();
    let p = refs.len();
    if p == 0 && input.pairs.is_empty() {
        // Nothing to pin (every fitted coefficient at a bound, no target): no trial gains.
        return Ok(Plan {
            planned: Vec::new(),
            parameters: Vec::new(),
            pairs: Vec::new(),
            unsolved: 0,
        });
    }

    // Sensitivities of the runs made and of the candidates, and the noise at each.
    let raw_runs: Vec<Option<Raw>> = input
        .runs
        .par_iter()
        .map(|r| raw(&planning, r.state, &r.wheel, &r.point, &refs))
        .collect();
    let raw_cands: Vec<Option<Raw>> = input
        .candidates
        .par_iter()
        .map(|c| raw(&planning, c.state, &input.wheels[c.wheel], &c.point, &refs))
        .collect();
    let noise = Noise::of(input, &raw_runs);
    let existing: Vec<Option<Vec<Vec<f64>>>> = raw_runs
        .iter()
        .map(|r| r.as_ref().map(|r| r.rows(&noise)))
        .collect();
    let cand_rows: Vec<Option<Vec<Vec<f64>>>> = raw_cands
        .iter()
        .map(|r| r.as_ref().map(|r| r.rows(&noise)))
        .collect();

    // Information of the runs made, with the prior.
    let mut info = prior(&planning, &refs);
    for rs in existing.iter().flatten() {
        add_rows(&mut info, rs);
    }
    let cov_now = inverse(&info);
    let sd = |c: &Mat| (0..p).map(|j| c[j][j].max(0.0).sqrt()).collect::<Vec<_>>();
    let sd_now = sd(&cov_now);

    let unsolved = cand_rows.iter().filter(|r| r.is_none()).count();

    // T-optimal trials first (half the budget, round-robin over the pairs), then D-optimal.
    let mut planned: Vec<Planned> = Vec::new();
    let mut pairs_out = Vec::new();
    let mut taken = vec![false; input.candidates.len()];
    let n_pairs = if input.pairs.is_empty() || input.budget == 0 {
        0
    } else {
        (input.budget / 2).max(1)
    };
    let mut separations: Vec<PairSeparation> = Vec::new();
    for &(a, b) in &input.pairs {
        let sep = separation(input, &design, &noise, a, b);
        let (per_cand, now) = match sep {
            Ok((c, now)) => (Ok(c), now),
            Err(e) => (Err(e), 0.0),
        };
        separations.push((a, b, per_cand, now));
    }
    let mut cumulative = vec![0.0f64; separations.len()];
    let mut cov = cov_now.clone();
    for k in 0..n_pairs {
        let which = k % separations.len();
        let (a, b, Ok(per), _) = &separations[which] else {
            continue;
        };
        // Distinct conditions: a second trial at the same wheel, state, load and slip (another
        // speed) separates little more than a replicate would.
        let same = |i: usize, j: usize| {
            let (x, y) = (&input.candidates[i], &input.candidates[j]);
            x.wheel == y.wheel
                && x.state == y.state
                && x.point.load_n() == y.point.load_n()
                && x.point.slip() == y.point.slip()
        };
        let best = (0..per.len())
            .filter(|&i| !taken[i] && cand_rows[i].is_some() && per[i].is_finite())
            .filter(|&i| {
                !planned.iter().any(|p: &Planned| {
                    matches!(p.purpose, Purpose::Separate { .. }) && same(i, p.candidate)
                })
            })
            .max_by(|&i, &j| per[i].total_cmp(&per[j]));
        let Some(i) = best else { continue };
        taken[i] = true;
        cumulative[which] += per[i] * per[i];
        if let Some(r) = &cand_rows[i] {
            cov = woodbury(&cov, r);
        }
        planned.push(Planned {
            candidate: i,
            purpose: Purpose::Separate {
                a: *a,
                b: *b,
                separation_se: per[i],
                cumulative_se: cumulative[which].sqrt(),
            },
        });
    }
    for (k, (a, b, per, now)) in separations.iter().enumerate() {
        pairs_out.push(PairGain {
            a: *a,
            b: *b,
            separation_se: cumulative[k].sqrt(),
            separation_now_se: *now,
            note: per.as_ref().err().cloned(),
        });
    }

    // D-optimal (Dₛ with a focus) for the rest, over the candidates not taken.
    let focus: Vec<usize> = (0..p)
        .filter(|&j| input.focus.iter().any(|f| *f == names[j].0))
        .collect();
    while planned.len() < input.budget {
        let Some((i, next)) = best_d(&cov, &cand_rows, &taken, &focus) else {
            break;
        };
        taken[i] = true;
        let (j, before, after) = most_shrunk(&cov, &next, &names, &focus);
        planned.push(Planned {
            candidate: i,
            purpose: Purpose::Shrink {
                parameter: names[j].0.clone(),
                sd_before: before,
                sd_after: after,
            },
        });
        cov = next;
    }

    // The baseline: as many replicates of conditions already run, chosen the same way.
    // A condition may be replicated more than once: nothing is marked taken.
    let mut rep_cov = cov_now.clone();
    let none = vec![false; existing.len()];
    for _ in 0..planned.len() {
        match best_d(&rep_cov, &existing, &none, &focus) {
            Some((_, next)) => rep_cov = next,
            None => break,
        }
    }
    let sd_planned = sd(&cov);
    let sd_rep = sd(&rep_cov);
    let parameters = names
        .iter()
        .enumerate()
        .map(|(j, (n, target))| ParameterGain {
            name: n.clone(),
            target: *target,
            sd_now: sd_now[j],
            sd_planned: sd_planned[j],
            sd_replicates: sd_rep[j],
        })
        .collect();
    Ok(Plan {
        planned,
        parameters,
        pairs: pairs_out,
        unsolved,
    })
}

/// Every state's model with these effects added at their start on the runs' design (an effect
/// already in a model is left as it is).
fn with_effects(
    models: &StateModels,
    ids: &[EffectId],
    design: &Design,
) -> Result<StateModels, FitError> {
    let mut out = BTreeMap::new();
    for (&s, m) in &models.0 {
        let mut effects = *m.effects();
        for &id in ids {
            if !effects.contains(id) {
                effects = effects.with(id.start_effect(design));
            }
        }
        out.insert(s, m.with_effects(effects)?);
    }
    Ok(StateModels(out))
}

/// The planned parameters present in the models: the fitted ones, then the targets'
/// coefficients, each with whether it is a target's.
fn planned_names(
    models: &StateModels,
    fitted: &[String],
    targets: &[EffectId],
) -> Vec<(String, bool)> {
    let present: Vec<&'static str> = models
        .0
        .values()
        .flat_map(|m| m.parameters().into_iter().map(|p| p.name))
        .collect();
    let mut out: Vec<(String, bool)> = Vec::new();
    for f in fitted {
        let base = crate::wheel::split_label(f).1;
        if present.contains(&base) && !out.iter().any(|(n, _)| n == f) {
            out.push((f.clone(), false));
        }
    }
    for id in targets {
        for &n in id.parameter_names() {
            if present.contains(&n) && !out.iter().any(|(m, _)| m == n) {
                out.push((n.to_string(), true));
            }
        }
    }
    out
}

/// The prior's precision: a diagonal of 1/sd², sd a quarter of the bounds' width (ten times
/// the parameter's scale where a bound is open-ended).
fn prior(models: &StateModels, names: &[&str]) -> Mat {
    let mut m = vec![vec![0.0; names.len()]; names.len()];
    let Some(model) = models.0.values().next() else {
        return m;
    };
    let params = model.parameters();
    for (j, n) in names.iter().enumerate() {
        let sd = params
            .iter()
            .find(|p| p.name == crate::wheel::split_label(n).1)
            .map(|p| {
                let b = crate::wheel::fit_bounds(p);
                let w = b.upper - b.lower;
                if w.is_finite() && w > 0.0 {
                    w / 4.0
                } else {
                    10.0 * soilbin_model::sensitivity::param_scale(p)
                }
            })
            .unwrap_or(1.0);
        m[j][j] = 1.0 / (sd * sd);
    }
    m
}

/// One run's derivatives of sinkage, drawbar pull and torque (per planned parameter) and its
/// size (sinkage, load, |torque|) at the planning model's prediction.
struct Raw {
    d: [Vec<f64>; 3],
    size: [f64; 3],
}

impl Raw {
    /// The information rows g_q/σ_q of each measured quantity.
    fn rows(&self, noise: &Noise) -> Vec<Vec<f64>> {
        let sigma = noise.at(self.size);
        let mut out = Vec::new();
        if self.d[0].is_empty() {
            return out;
        }
        for q in 0..3 {
            let Some(sg) = sigma[q] else { continue };
            let row: Vec<f64> = self.d[q].iter().map(|v| v / sg).collect();
            if row.iter().all(|v| v.is_finite()) {
                out.push(row);
            }
        }
        out
    }
}

/// The noise of a run of a given size (see [`PlanInput::proportional`]).
struct Noise {
    sd: [Option<f64>; 3],
    /// RMS size over the runs made (None: constant noise).
    reference: Option<[f64; 3]>,
}

impl Noise {
    fn of(input: &PlanInput<'_>, runs: &[Option<Raw>]) -> Noise {
        let sd = input.noise.map(|s| s.filter(|s| *s > 0.0 && s.is_finite()));
        let reference = input.proportional.then(|| {
            let mut r = [0.0; 3];
            let n = runs.iter().flatten().count().max(1) as f64;
            for raw in runs.iter().flatten() {
                for q in 0..3 {
                    r[q] += raw.size[q] * raw.size[q];
                }
            }
            r.map(|v| (v / n).sqrt())
        });
        Noise { sd, reference }
    }

    fn at(&self, size: [f64; 3]) -> [Option<f64>; 3] {
        let mut out = self.sd;
        if let Some(r) = self.reference {
            for q in 0..3 {
                if r[q] > 0.0 && r[q].is_finite() {
                    let rel = size[q] / r[q];
                    out[q] = out[q].map(|s| s * (0.5 + 0.5 * rel * rel).sqrt());
                }
            }
        }
        out
    }
}

/// [`Raw`] of one run (None when the model does not converge there).
fn raw(
    models: &StateModels,
    state: SoilState,
    wheel: &Wheel,
    point: &OperatingPoint,
    names: &[&str],
) -> Option<Raw> {
    let model: &Model = models.get(state)?;
    // A parameter a state's model does not have (none today: every state has the same
    // parameters), or another state's own (`a0[loose]` on a natural run), has zero
    // sensitivity there.
    let have: Vec<&'static str> = model.parameters().into_iter().map(|p| p.name).collect();
    let (idx, mine): (Vec<usize>, Vec<&str>) = names
        .iter()
        .enumerate()
        .filter_map(|(j, n)| match crate::wheel::split_label(n) {
            (Some(s), base) if s == state => Some((j, base)),
            (None, base) => Some((j, base)),
            _ => None,
        })
        .filter(|(_, base)| have.contains(base))
        .unzip();
    let s = model.sensitivities(wheel, point, &mine).ok()?;
    let spread = |d: &[f64]| {
        let mut row = vec![0.0; names.len()];
        for (k, &j) in idx.iter().enumerate() {
            row[j] = d[k];
        }
        row
    };
    Some(Raw {
        d: [
            spread(&s.d_sinkage_m),
            spread(&s.d_drawbar_n),
            spread(&s.d_torque_nm),
        ],
        size: [
            s.base.sinkage_m.abs(),
            s.base.load_n.abs(),
            s.base.torque_nm.abs(),
        ],
    })
}

fn add_rows(info: &mut Mat, rows: &[Vec<f64>]) {
    for r in rows {
        for i in 0..r.len() {
            for j in 0..r.len() {
                info[i][j] += r[i] * r[j];
            }
        }
    }
}

/// Inverse of a symmetric positive definite matrix through its eigen-decomposition
/// (eigenvalues below 1e-14 of the largest are dropped: a pseudo-inverse).
pub fn inverse(a: &Mat) -> Mat {
    let n = a.len();
    let (vals, vecs) = sym_eigen(a);
    let top = vals.first().copied().unwrap_or(0.0).max(0.0);
    let mut out = vec![vec![0.0; n]; n];
    for k in 0..n {
        if vals[k] > 1e-14 * top && vals[k] > 0.0 {
            for i in 0..n {
                for j in 0..n {
                    out[i][j] += vecs[i][k] * vecs[j][k] / vals[k];
                }
            }
        }
    }
    out
}

/// Σ after adding the rows G: Σ − ΣGᵀ(I + GΣGᵀ)⁻¹GΣ.
fn woodbury(cov: &Mat, g: &[Vec<f64>]) -> Mat {
    if g.is_empty() {
        return cov.clone();
    }
    let p = cov.len();
    let m = g.len();
    // ΣGᵀ: p × m.
    let sg: Vec<Vec<f64>> = (0..p)
        .map(|i| {
            (0..m)
                .map(|k| (0..p).map(|j| cov[i][j] * g[k][j]).sum())
                .collect()
        })
        .collect();
    let mut s = vec![vec![0.0; m]; m];
    for a in 0..m {
        for b in 0..m {
            s[a][b] = (0..p).map(|i| g[a][i] * sg[i][b]).sum::<f64>() + f64::from(a == b);
        }
    }
    let si = inverse(&s);
    let mut out = cov.clone();
    for i in 0..p {
        for j in 0..p {
            let mut v = 0.0;
            for a in 0..m {
                for b in 0..m {
                    v += sg[i][a] * si[a][b] * sg[j][b];
                }
            }
            out[i][j] -= v;
        }
    }
    out
}

/// log det(I + GΣGᵀ): the increase of log det I from adding rows G.
fn log_det_gain(cov: &Mat, g: &[Vec<f64>]) -> f64 {
    let m = g.len();
    let p = cov.len();
    let mut s = vec![vec![0.0; m]; m];
    for a in 0..m {
        for b in 0..m {
            let mut v = 0.0;
            for i in 0..p {
                for j in 0..p {
                    v += g[a][i] * cov[i][j] * g[b][j];
                }
            }
            s[a][b] = v + f64::from(a == b);
        }
    }
    let (vals, _) = sym_eigen(&s);
    vals.iter().map(|v| v.max(1e-300).ln()).sum()
}

/// log det of the `focus` rows and columns of a covariance.
fn log_det_sub(cov: &Mat, focus: &[usize]) -> f64 {
    let sub: Mat = focus
        .iter()
        .map(|&i| focus.iter().map(|&j| cov[i][j]).collect())
        .collect();
    sym_eigen(&sub).0.iter().map(|v| v.max(1e-300).ln()).sum()
}

/// The candidate (not taken) with the largest gain, and Σ after it: log det of the information
/// (D-optimal), or with a `focus` the decrease of log det of its covariance block (Dₛ).
fn best_d(
    cov: &Mat,
    rows: &[Option<Vec<Vec<f64>>>],
    taken: &[bool],
    focus: &[usize],
) -> Option<(usize, Mat)> {
    let now = (!focus.is_empty()).then(|| log_det_sub(cov, focus));
    let gain = |r: &[Vec<f64>]| match now {
        None => log_det_gain(cov, r),
        Some(now) => now - log_det_sub(&woodbury(cov, r), focus),
    };
    let best = rows
        .par_iter()
        .enumerate()
        .filter(|(i, r)| !taken[*i] && r.as_ref().is_some_and(|r| !r.is_empty()))
        .map(|(i, r)| (i, gain(r.as_ref().expect("filtered"))))
        .filter(|(_, g)| g.is_finite())
        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))?;
    let next = woodbury(cov, rows[best.0].as_ref().expect("filtered"));
    Some((best.0, next))
}

/// The parameter (of the focus, when there is one) whose sd shrinks most relatively from
/// `before` to `after`: (index, sd before, sd after).
fn most_shrunk(
    before: &Mat,
    after: &Mat,
    names: &[(String, bool)],
    focus: &[usize],
) -> (usize, f64, f64) {
    let mut best = (0, f64::NAN, f64::NAN, f64::NEG_INFINITY);
    for j in 0..names.len() {
        if !focus.is_empty() && !focus.contains(&j) {
            continue;
        }
        let b = before[j][j].max(0.0).sqrt();
        let a = after[j][j].max(0.0).sqrt();
        let shrink = if b > 0.0 {
            1.0 - a / b
        } else {
            f64::NEG_INFINITY
        };
        if shrink > best.3 {
            best = (j, b, a, shrink);
        }
    }
    (best.0, best.1, best.2)
}

/// Per candidate, the separation of the pair's two fitted alternatives in standard errors, and
/// the same over the runs made; Err says why the alternatives could not be fitted.
fn separation(
    input: &PlanInput<'_>,
    design: &Design,
    noise: &Noise,
    a: Alternative,
    b: Alternative,
) -> Result<(Vec<f64>, f64), String> {
    let alt = |keep: Alternative, drop: Alternative| -> Result<StateModels, String> {
        let why = |e: &dyn std::fmt::Display| {
            format!("the alternative {} could not be fitted: {e}", keep.as_str())
        };
        let mut out = BTreeMap::new();
        for (&s, m) in &input.models.0 {
            let mut e = *m.effects();
            if let Alternative::Effect(d) = drop {
                e = e.without(d);
            }
            if let Alternative::Effect(k) = keep
                && !e.contains(k)
            {
                e = e.with(k.start_effect(design));
            }
            out.insert(s, m.with_effects(e).map_err(|e| why(&e))?);
        }
        let start = StateModels(out);
        let present: Vec<&'static str> = start
            .0
            .values()
            .flat_map(|m| m.parameters().into_iter().map(|p| p.name))
            .collect();
        let dropped = |n: &str| matches!(drop, Alternative::Effect(d) if n.split('.').next() == Some(d.as_str()));
        let mut free: Vec<FreeParam> = input
            .fitted
            .iter()
            .filter(|n| present.contains(&crate::wheel::split_label(n).1) && !dropped(n))
            .map(|n| FreeParam::from_label(n))
            .collect();
        match keep {
            Alternative::Effect(k) => {
                for &n in k.parameter_names() {
                    if present.contains(&n) && !free.iter().any(|f| f.name == n) {
                        free.push(FreeParam::shared(n));
                    }
                }
            }
            Alternative::Soil => {
                for (&s, m) in &start.0 {
                    let (n, kphi) = (m.soil().n(), m.soil().kphi());
                    free.push(FreeParam {
                        bounds: Some((n - 0.4, n + 0.4)),
                        ..FreeParam::of_state(s, "n")
                    });
                    free.push(FreeParam {
                        bounds: Some((kphi / 4.0, kphi * 4.0)),
                        ..FreeParam::of_state(s, "kphi")
                    });
                }
            }
        }
        let problem = WheelProblem {
            free,
            priors: Vec::new(),
            noise: 1.0,
        };
        fit_wheel(
            input.runs,
            &start,
            &problem,
            &Scales::of(input.runs),
            &input.lm,
        )
        .map(|f| f.models)
        .map_err(|e| why(&e))
    };
    let ma = alt(a, b)?;
    let mb = alt(b, a)?;
    let sep = |state: SoilState, wheel: &Wheel, point: &OperatingPoint| -> f64 {
        let (Some(x), Some(y)) = (ma.get(state), mb.get(state)) else {
            return f64::NAN;
        };
        let (sx, sy) = (x.solve(wheel, point), y.solve(wheel, point));
        let (Some(px), Some(py)) = (sx.converged(), sy.converged()) else {
            return f64::NAN;
        };
        let d = [
            px.sinkage_m - py.sinkage_m,
            px.drawbar_n - py.drawbar_n,
            px.torque_nm - py.torque_nm,
        ];
        let sigma = noise.at([px.sinkage_m.abs(), px.load_n.abs(), px.torque_nm.abs()]);
        let mut s = 0.0;
        for q in 0..3 {
            if let Some(sg) = sigma[q] {
                s += (d[q] / sg).powi(2);
            }
        }
        s.sqrt()
    };
    let per: Vec<f64> = input
        .candidates
        .par_iter()
        .map(|c| sep(c.state, &input.wheels[c.wheel], &c.point))
        .collect();
    let now: f64 = input
        .runs
        .par_iter()
        .map(|r| sep(r.state, &r.wheel, &r.point))
        .filter(|v| v.is_finite())
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
    Ok((per, now))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn woodbury_matches_the_inverse_of_the_updated_information() {
        let info: Mat = vec![
            vec![4.0, 1.0, 0.5],
            vec![1.0, 3.0, 0.2],
            vec![0.5, 0.2, 2.0],
        ];
        let g = vec![vec![1.0, -2.0, 0.5], vec![0.3, 0.1, 1.5]];
        let mut updated = info.clone();
        add_rows(&mut updated, &g);
        let direct = inverse(&updated);
        let fast = woodbury(&inverse(&info), &g);
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (direct[i][j] - fast[i][j]).abs() < 1e-12,
                    "{i},{j}: {} vs {}",
                    direct[i][j],
                    fast[i][j]
                );
            }
        }
        // log det(I + GΣGᵀ) = log det(I₀ + GᵀG) − log det I₀.
        let ld = |m: &Mat| sym_eigen(m).0.iter().map(|v| v.ln()).sum::<f64>();
        let gain = log_det_gain(&inverse(&info), &g);
        assert!((gain - (ld(&updated) - ld(&info))).abs() < 1e-10);
    }

    #[test]
    fn the_greedy_pick_is_the_row_along_the_least_known_direction() {
        // Information strong in x, weak in y: a row along y gains more than one along x.
        let cov = inverse(&vec![vec![100.0, 0.0], vec![0.0, 1.0]]);
        let rows = vec![Some(vec![vec![1.0, 0.0]]), Some(vec![vec![0.0, 1.0]]), None];
        let (i, next) = best_d(&cov, &rows, &[false, false, false], &[]).expect("a pick");
        assert_eq!(i, 1);
        assert!((next[1][1] - 0.5).abs() < 1e-12, "{}", next[1][1]);
        let names = vec![("x".to_string(), false), ("y".to_string(), false)];
        let (j, before, after) = most_shrunk(&cov, &next, &names, &[]);
        assert_eq!(j, 1);
        assert!((before - 1.0).abs() < 1e-12 && (after - 0.5f64.sqrt()).abs() < 1e-12);
        // Taken rows are not picked again.
        let (i2, _) = best_d(&cov, &rows, &[false, true, false], &[]).expect("a pick");
        assert_eq!(i2, 0);
        // With a focus on x, the row along x wins although y is the less known.
        let (i3, _) = best_d(&cov, &rows, &[false, false, false], &[0]).expect("a pick");
        assert_eq!(i3, 0);
    }
}
