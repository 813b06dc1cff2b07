//! Which parameters of the wheel-run fit are fitted per soil state: the rule of `soilbin fit`.
//!
//! The parameter groups are the stress distribution (a0, a1) and each fitted effect (all of
//! its coefficients). With two or more soil states, a group is fitted per state when
//! 1. **the data carry it**: every state has, on its own runs, at least
//!    [`MIN_STATE_CONDITIONS`] test conditions and [`CONDITIONS_PER_PARAMETER`] per
//!    coefficient of the group (what that state's copy of the group must be determined from;
//!    the other parameters stay shared, determined by every state's runs), and the state's own
//!    design identifies the effect ([`EffectId::identifiable`] on that state's runs); and
//! 2. **the states differ**: in the fit with every such group per state, Wald's χ² of "the same
//!    values in every state" (the differences from the first state against their covariance,
//!    with the soil tests' covariance propagated when there are soil tests) has
//!    p < [`P_SPLIT`]. A coefficient at a bound in the per-state fit has no covariance to test
//!    with, and its group stays shared.
//!
//! The rule is the `effects` problem's: with no effect fitted (`--effects none`) the wheel runs
//! give only the classical calibration, whose a0 and a1 are one for every state by definition.
//!
//! The groups that pass both are fitted per state, the others once for all, in one refit
//! (the per-state fit itself when every eligible group passes). Without a second soil state,
//! or with `--per-state shared`, every group is shared. The discovery tests the same question
//! on held-out conditions (`<effect> per soil state`); the fit's test is in-sample, at a level
//! strict enough for the half-dozen groups a fit has.

use crate::wheel::{
    FreeParam, RunData, Scales, WheelFit, WheelProblem, condition_count, fit_wheel, split_label,
};
use crate::{FitError, LmOptions, StateModels};
use soilbin_model::fit_record::{PerStateGroup, SolverStatus};
use soilbin_model::{Design, EffectId, SoilState};

/// Fewest test conditions per coefficient of a group, in every soil state, for the group to be
/// fitted per state (3: each state's copy of k coefficients then rests on at least 3k
/// conditions, 9k measured values with sinkage, drawbar pull and torque).
pub const CONDITIONS_PER_PARAMETER: usize = 3;

/// Fewest test conditions of every soil state for any group to be fitted per state.
pub const MIN_STATE_CONDITIONS: usize = 6;

/// Largest p-value of Wald's test for a group to be fitted per state (0.001: over the up to
/// seven groups of a fit, a group whose values are the same in every state is split by chance
/// in under 1 % of fits).
pub const P_SPLIT: f64 = 0.001;

/// Whether `soilbin fit` may fit groups per soil state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PerStateChoice {
    /// By the rule of this module.
    #[default]
    Auto,
    /// Every group once for all soil states.
    Shared,
}

impl std::str::FromStr for PerStateChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "auto" => Ok(PerStateChoice::Auto),
            "shared" => Ok(PerStateChoice::Shared),
            other => Err(format!("{other:?}: expected auto or shared")),
        }
    }
}

/// A parameter group: the stress distribution or one effect.
#[derive(Debug, Clone, PartialEq)]
struct Group {
    name: String,
    effect: Option<EffectId>,
    params: Vec<String>,
}

fn groups(free: &[&str], effects: &[EffectId]) -> Vec<Group> {
    let mut out = vec![Group {
        name: "stress".into(),
        effect: None,
        params: free
            .iter()
            .filter(|n| **n == "a0" || **n == "a1")
            .map(|n| n.to_string())
            .collect(),
    }];
    for &id in effects {
        out.push(Group {
            name: id.as_str().into(),
            effect: Some(id),
            params: free
                .iter()
                .filter(|n| {
                    n.strip_prefix(id.as_str())
                        .is_some_and(|r| r.starts_with('.'))
                })
                .map(|n| n.to_string())
                .collect(),
        });
    }
    out
}

/// The problem with the groups marked `split` per state.
fn problem(groups: &[Group], split: &[bool], states: &[SoilState]) -> WheelProblem {
    let mut free = Vec::new();
    for (g, &s) in groups.iter().zip(split) {
        for p in &g.params {
            if s {
                free.extend(states.iter().map(|&st| FreeParam::of_state(st, p)));
            } else {
                free.push(FreeParam::shared(p));
            }
        }
    }
    WheelProblem {
        free,
        priors: Vec::new(),
        noise: 1.0,
    }
}

/// Why group `g` cannot be fitted per state on these runs (None when it can).
fn not_eligible(runs: &[RunData], states: &[SoilState], g: &Group) -> Option<String> {
    let k = g.params.len();
    let mut why = Vec::new();
    for &st in states {
        let mine: Vec<&RunData> = runs.iter().filter(|r| r.state == st).collect();
        let conditions = condition_count(mine.iter().copied());
        let need = (CONDITIONS_PER_PARAMETER * k).max(MIN_STATE_CONDITIONS);
        if conditions < need {
            why.push(format!(
                "{st} soil has {conditions} test conditions, fewer than {need} (at least {MIN_STATE_CONDITIONS}, and {CONDITIONS_PER_PARAMETER} per coefficient of the group, {k})"
            ));
            continue;
        }
        if let Some(id) = g.effect {
            let design = Design::of(mine.iter().map(|r| (&r.wheel, &r.point)));
            if let Err(w) = id.identifiable(&design) {
                why.push(format!("{st} soil alone does not identify it ({w})"));
            }
        }
    }
    (!why.is_empty()).then(|| why.join("; "))
}

/// Wald's χ² and its degrees of freedom (the rank of the differences' covariance) for "group
/// `g` has the same values in every state" in a fit whose estimates are named
/// `<parameter>[<state>]`: the differences from the first state against their covariance (a
/// pseudo-inverse over the directions with variance). Why not, when a coefficient has no
/// standard error (at a bound, or not identifiable in the fit per state) or the differences
/// have no variance.
fn wald(
    estimates: &[crate::Estimate],
    covariance: &[Vec<f64>],
    g: &Group,
    states: &[SoilState],
) -> Result<(f64, usize), &'static str> {
    const MISSING: &str = "a coefficient of the group is missing from the fit per soil state";
    let index = |p: &str, st: SoilState| {
        estimates
            .iter()
            .position(|e| split_label(&e.name) == (Some(st), p))
    };
    // Each difference as (+index, −index).
    let mut pairs = Vec::new();
    for p in &g.params {
        let first = index(p, states[0]).ok_or(MISSING)?;
        for &st in &states[1..] {
            pairs.push((index(p, st).ok_or(MISSING)?, first));
        }
    }
    for &(a, b) in &pairs {
        let (ea, eb) = (&estimates[a], &estimates[b]);
        if ea.at_bound || eb.at_bound {
            return Err(
                "a coefficient ends at a bound in the fit per soil state, which leaves no interval to test the difference with",
            );
        }
        if ea.std_err.is_none() || eb.std_err.is_none() {
            return Err(
                "a coefficient has no standard error in the fit per soil state (one state's runs do not determine it)",
            );
        }
    }
    let c = covariance;
    let d: Vec<f64> = pairs
        .iter()
        .map(|&(a, b)| estimates[a].value - estimates[b].value)
        .collect();
    let sigma: Vec<Vec<f64>> = pairs
        .iter()
        .map(|&(a, b)| {
            pairs
                .iter()
                .map(|&(u, v)| c[a][u] - c[a][v] - c[b][u] + c[b][v])
                .collect()
        })
        .collect();
    let (values, vectors) = crate::linalg::sym_eigen(&sigma);
    let top = values.first().copied().unwrap_or(0.0);
    if top.is_nan() || top <= 0.0 {
        return Err(
            "the differences between the states have no variance in the fit per soil state",
        );
    }
    let mut chi2 = 0.0;
    let mut dof = 0;
    for (k, &l) in values.iter().enumerate() {
        if l > 1e-10 * top {
            let proj: f64 = (0..d.len()).map(|i| vectors[i][k] * d[i]).sum();
            chi2 += proj * proj / l;
            dof += 1;
        }
    }
    if !chi2.is_finite() {
        return Err("the differences' covariance is not finite in the fit per soil state");
    }
    Ok((chi2, dof))
}

/// The decision and the fit it leads to.
pub(crate) struct Decision {
    /// The fit to use: the shared one, or one with some groups per state (not yet with the
    /// soil tests' covariance propagated).
    pub fit: WheelFit,
    /// Every group with its decision (empty with one soil state).
    pub groups: Vec<PerStateGroup>,
    /// Whether `fit` is another fit than the shared one given.
    pub changed: bool,
}

/// Apply the rule to the effects problem fitted shared (`shared`, with parameters `free`):
/// `propagate` adds the soil tests' covariance to a fit (the pipeline's), used for the test.
#[allow(clippy::too_many_arguments)]
pub(crate) fn decide(
    choice: PerStateChoice,
    runs: &[RunData],
    shared: WheelFit,
    free: &[&str],
    effects: &[EffectId],
    scales: &Scales,
    lm: &LmOptions,
    propagate: &dyn Fn(&mut WheelFit) -> Result<bool, FitError>,
) -> Result<Decision, FitError> {
    let mut states: Vec<SoilState> = runs.iter().map(|r| r.state).collect();
    states.sort_unstable();
    states.dedup();
    if states.len() < 2 {
        return Ok(Decision {
            fit: shared,
            groups: Vec::new(),
            changed: false,
        });
    }
    let groups = groups(free, effects);
    let record =
        |g: &Group, per_state: bool, test: Option<(f64, usize)>, reason: String| PerStateGroup {
            group: g.name.clone(),
            parameters: g.params.clone(),
            per_state,
            chi2: test.map(|t| t.0),
            dof: test.map(|t| t.1),
            p_value: test.map(|(x, k)| crate::stats::chi2_sf(x, k)),
            reason,
        };
    if choice == PerStateChoice::Shared {
        let groups = groups
            .iter()
            .map(|g| record(g, false, None, "shared: --per-state shared".into()))
            .collect();
        return Ok(Decision {
            fit: shared,
            groups,
            changed: false,
        });
    }
    let why_not: Vec<Option<String>> = groups
        .iter()
        .map(|g| not_eligible(runs, &states, g))
        .collect();
    let eligible: Vec<bool> = why_not.iter().map(Option::is_none).collect();
    let mut out: Vec<Option<PerStateGroup>> = groups
        .iter()
        .zip(&why_not)
        .map(|(g, w)| {
            w.as_ref()
                .map(|w| record(g, false, None, format!("shared: {w}")))
        })
        .collect();
    if !eligible.iter().any(|&e| e) {
        return Ok(Decision {
            fit: shared,
            groups: out.into_iter().flatten().collect(),
            changed: false,
        });
    }
    let start: &StateModels = &shared.models;
    // A fit per state that fails, or stops other than converged or at the iteration limit,
    // leaves every group shared: the shared fit is good and is kept.
    let usable = |f: Result<WheelFit, FitError>| -> Result<WheelFit, String> {
        let f = f.map_err(|e| e.to_string())?;
        match f.stats.status {
            SolverStatus::Converged | SolverStatus::IterationLimit => Ok(f),
            other => Err(format!("its solver stopped with status {other}")),
        }
    };
    let fall_back = |out: &mut Vec<Option<PerStateGroup>>, why: &str| {
        for (o, g) in out.iter_mut().zip(&groups) {
            if o.as_ref().is_none_or(|r| r.per_state) {
                *o = Some(record(
                    g,
                    false,
                    None,
                    format!("shared: the fit with it per soil state failed ({why})"),
                ));
            }
        }
    };
    let split_fit = match usable(fit_wheel(
        runs,
        start,
        &problem(&groups, &eligible, &states),
        scales,
        lm,
    )) {
        Ok(f) => f,
        Err(why) => {
            fall_back(&mut out, &why);
            return Ok(Decision {
                fit: shared,
                groups: out.into_iter().flatten().collect(),
                changed: false,
            });
        }
    };
    // The test with the soil tests' covariance propagated; the curve fit's alone when the
    // propagation cannot be computed.
    let mut tested = split_fit.clone();
    let with_soil = match propagate(&mut tested) {
        Ok(true) => ", the soil tests' covariance included",
        Ok(false) => "",
        Err(_) => {
            tested = split_fit.clone();
            ", the curve fit's covariance alone: the soil tests' could not be propagated"
        }
    };
    let mut split = vec![false; groups.len()];
    for (i, g) in groups.iter().enumerate() {
        if !eligible[i] {
            continue;
        }
        let test = wald(&tested.estimates, &tested.covariance, g, &states);
        let reason = match test {
            Err(why) => format!("shared: {why}"),
            Ok((x, k)) => {
                let p = crate::stats::chi2_sf(x, k);
                split[i] = p < P_SPLIT;
                let dof = if k == 1 {
                    "1 degree of freedom".to_string()
                } else {
                    format!("{k} degrees of freedom")
                };
                if split[i] {
                    format!(
                        "per soil state: the states' values differ beyond their errors (Wald's chi2 = {x:.1} on {dof}, p = {} < {P_SPLIT}{with_soil})",
                        p_text(p)
                    )
                } else {
                    format!(
                        "shared: the states' values do not differ beyond their errors (Wald's chi2 = {x:.1} on {dof}, p = {}, per state only below {P_SPLIT}{with_soil})",
                        p_text(p)
                    )
                }
            }
        };
        out[i] = Some(record(g, split[i], test.ok(), reason));
    }
    let (fit, changed) = if split == eligible {
        (split_fit, true)
    } else if split.iter().any(|&s| s) {
        match usable(fit_wheel(
            runs,
            start,
            &problem(&groups, &split, &states),
            scales,
            lm,
        )) {
            Ok(f) => (f, true),
            Err(why) => {
                fall_back(
                    &mut out,
                    &format!("the refit with the differing groups per state: {why}"),
                );
                (shared, false)
            }
        }
    } else {
        (shared, false)
    };
    Ok(Decision {
        fit,
        groups: out.into_iter().flatten().collect(),
        changed,
    })
}

fn p_text(p: f64) -> String {
    if p < 1e-6 {
        "< 1e-6".into()
    } else if p < 0.01 {
        format!("{p:.1e}")
    } else {
        format!("{p:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::Estimate;

    fn est(name: &str, value: f64, se: f64) -> Estimate {
        Estimate {
            name: name.into(),
            value,
            std_err: Some(se),
            ci95: None,
            at_bound: false,
            identifiable: true,
            one_sided: None,
        }
    }

    /// Wald's χ² of two independent estimates is (a − b)²/(σa² + σb²); with a covariance
    /// between them it is (a − b)²/(σa² + σb² − 2σab); two coefficients add when independent.
    #[test]
    fn wald_matches_the_hand_computation() {
        let g = Group {
            name: "slip_sinkage".into(),
            effect: Some(EffectId::SlipSinkage),
            params: vec!["slip_sinkage.n1".into()],
        };
        let states = [SoilState::Natural, SoilState::Loose];
        let mut estimates = vec![
            est("a0", 0.4, 0.01),
            est("slip_sinkage.n1[natural]", 0.2, 0.05),
            est("slip_sinkage.n1[loose]", 0.5, 0.1),
        ];
        let covariance = vec![
            vec![1e-4, 0.0, 0.0],
            vec![0.0, 0.0025, 0.001],
            vec![0.0, 0.001, 0.01],
        ];
        let (x, k) = wald(&estimates, &covariance, &g, &states).unwrap();
        assert_eq!(k, 1);
        let want = 0.3f64.powi(2) / (0.0025 + 0.01 - 2.0 * 0.001);
        assert!((x - want).abs() < 1e-9 * want, "{x} vs {want}");
        // A coefficient at a bound: no test.
        estimates[2].std_err = None;
        let why = wald(&estimates, &covariance, &g, &states).unwrap_err();
        assert!(why.contains("no standard error"), "{why}");
        estimates[2].at_bound = true;
        let why = wald(&estimates, &covariance, &g, &states).unwrap_err();
        assert!(why.contains("at a bound"), "{why}");
    }

    #[test]
    fn groups_split_the_free_parameters_by_effect() {
        let free = ["a0", "a1", "lug.lambda", "lug.thrust", "slip_sinkage.n1"];
        let g = groups(&free, &[EffectId::Lug, EffectId::SlipSinkage]);
        let names: Vec<(&str, usize)> = g
            .iter()
            .map(|g| (g.name.as_str(), g.params.len()))
            .collect();
        assert_eq!(names, [("stress", 2), ("lug", 2), ("slip_sinkage", 1)]);
        let p = problem(
            &g,
            &[false, true, false],
            &[SoilState::Natural, SoilState::Loose],
        );
        let labels: Vec<String> = p.free.iter().map(FreeParam::label).collect();
        assert_eq!(
            labels,
            [
                "a0",
                "a1",
                "lug.lambda[natural]",
                "lug.lambda[loose]",
                "lug.thrust[natural]",
                "lug.thrust[loose]",
                "slip_sinkage.n1"
            ]
        );
        assert_eq!(
            crate::wheel::split_label("lug.thrust[loose]"),
            (Some(SoilState::Loose), "lug.thrust")
        );
        assert_eq!(crate::wheel::split_label("a0"), (None, "a0"));
        assert_eq!(crate::wheel::split_label("x[moon]"), (None, "x[moon]"));
    }
}
