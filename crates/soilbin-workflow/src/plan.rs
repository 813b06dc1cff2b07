//! `soilbin plan`: the next trials to run, from a catalog's runs, a fit file and (optionally) a
//! discovery.
//!
//! The candidates are a grid over the rig's envelope (each wheel of the catalog, each soil state
//! of the fit, loads × slips × speeds); `soilbin_fit::plan` chooses among them (D-optimal for the
//! fitted coefficients and the effects the design cannot identify yet, T-optimal for pairs the
//! discovery found confounded). What is planned for:
//! - the fit's final wheel-run problem's parameters (`effects`, else `calibration`), except
//!   those at a bound (held there);
//! - the targets: with a discovery, its effects that ended `insufficient_data`, `confounded` or
//!   `not_identifiable`; without, the effects the runs' design cannot identify. Only those the
//!   envelope can decide (the rule of `EffectId::identifiable` on the runs plus the whole grid);
//!   the others are noted (another wheel would decide them, not another operating point).
//! - the pairs: the discovery's `confounded` effects with the effect each is confounded with.

use crate::output;
use crate::{Result, WorkflowError, load_catalog};
use soilbin_fit::plan::{Alternative, Candidate, Plan, PlanInput, Purpose};
use soilbin_fit::{LmOptions, RunData, StateModels};
use soilbin_model::{Design, EffectId, OperatingPoint, SoilState, Wheel};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The rig's envelope: the laboratory's light-load soil bin.
pub const RIG_LOADS_N: (f64, f64) = (0.0, 100.0);
pub const RIG_SLIPS: (f64, f64) = (0.0, 0.6);
pub const RIG_SPEEDS_MM_S: (f64, f64) = (0.0, 50.0);

/// The lowest slip planned (see `run`).
pub const MIN_SLIP: f64 = 0.05;

/// Levels of the candidate grid between each range's ends.
pub const LOAD_LEVELS: usize = 5;
pub const SLIP_LEVELS: usize = 7;
pub const SPEED_LEVELS: usize = 5;

/// The columns of PLAN.csv.
pub const PLAN_COLUMNS: [&str; 9] = [
    "wheel",
    "soil_state",
    "load_N",
    "slip",
    "speed_mm_s",
    "purpose",
    "expected_gain",
    "gain_unit",
    "why",
];

/// Resolved settings of `soilbin plan`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSettings {
    pub catalog: PathBuf,
    /// Batches whose runs count as made (empty: all).
    pub batches: Vec<String>,
    pub fit: PathBuf,
    /// A discovery folder (its discovery.json) or file.
    pub discovery: Option<PathBuf>,
    pub budget: usize,
    /// Wheel ids to plan on (empty: every wheel of the catalog's runs).
    pub wheels: Vec<String>,
    pub loads_n: (f64, f64),
    pub slips: (f64, f64),
    pub speeds_mm_s: (f64, f64),
    /// Parameters to pin, e.g. `slip_sinkage.n1` (Dₛ-optimal; the others are nuisances);
    /// empty: every planned parameter (D-optimal). An effect coefficient not in the fit adds
    /// its effect to the plan.
    pub focus: Vec<String>,
    pub out: PathBuf,
}

/// One row of PLAN.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRow {
    pub wheel: String,
    pub state: SoilState,
    pub load_n: f64,
    pub slip: f64,
    pub speed_mm_s: f64,
    /// `shrink <parameter>` or `separate <a> from <b>`.
    pub purpose: String,
    pub expected_gain: f64,
    /// `sd_ratio` (the parameter's planned sd after / before this trial) or `separation_se`.
    pub gain_unit: &'static str,
    pub why: String,
}

/// What `soilbin plan` found.
#[derive(Debug, Clone)]
pub struct PlanRun {
    pub rows: Vec<PlanRow>,
    pub plan: Plan,
    /// Candidates in the grid.
    pub candidates: usize,
    /// What was planned for and what could not be, in words.
    pub notes: Vec<String>,
    /// Runs of the catalog left out (with why).
    pub skipped: Vec<crate::Skipped>,
    /// The basis of the gains, in words.
    pub basis: String,
}

fn invalid(flag: &str, what: String) -> WorkflowError {
    WorkflowError::Invalid {
        path: PathBuf::from(flag),
        what,
    }
}

/// Checks the flags and the output before reading anything.
pub fn check(s: &PlanSettings) -> Result<()> {
    output::refuse_same("--out", &s.out, "--fit", &s.fit)?;
    output::refuse_inside("--out", &s.out, "--catalog", &s.catalog)?;
    output::check_output("--out", &s.out)?;
    if s.budget == 0 || s.budget > 1000 {
        return Err(invalid(
            "--budget",
            format!("{}: expected 1 to 1000 trials", s.budget),
        ));
    }
    let range = |flag: &str, (lo, hi): (f64, f64), ok: &dyn Fn(f64) -> bool, expected: &str| {
        if lo.is_finite() && hi.is_finite() && lo <= hi && ok(lo) && ok(hi) {
            Ok(())
        } else {
            Err(invalid(flag, format!("{lo}..{hi}: expected {expected}")))
        }
    };
    range(
        "--loads",
        s.loads_n,
        &|x| (0.0..=999.0).contains(&x),
        "MIN..MAX with 0 <= MIN <= MAX <= 999 N, MAX > 0",
    )?;
    if s.loads_n.1 <= 0.0 {
        return Err(invalid(
            "--loads",
            format!(
                "{}..{}: expected a largest load above 0 N",
                s.loads_n.0, s.loads_n.1
            ),
        ));
    }
    range(
        "--slips",
        s.slips,
        &|x| (0.0..0.99).contains(&x),
        "MIN..MAX with 0 <= MIN <= MAX < 0.99",
    )?;
    range(
        "--speeds",
        s.speeds_mm_s,
        &|x| (0.0..=1000.0).contains(&x),
        "MIN..MAX with 0 <= MIN <= MAX <= 1000 mm/s, MAX > 0",
    )?;
    if s.speeds_mm_s.1 <= 0.0 {
        return Err(invalid(
            "--speeds",
            format!(
                "{}..{}: expected a largest speed above 0 mm/s",
                s.speeds_mm_s.0, s.speeds_mm_s.1
            ),
        ));
    }
    Ok(())
}

/// Parse `MIN..MAX` (or one value, both ends).
pub fn parse_range(text: &str) -> std::result::Result<(f64, f64), String> {
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .map_err(|_| format!("{t:?} is not a number (expected MIN..MAX, e.g. 20..100)"))
    };
    match text.split_once("..") {
        Some((a, b)) => Ok((num(a)?, num(b)?)),
        None => {
            let v = num(text)?;
            Ok((v, v))
        }
    }
}

/// `k` levels from `lo` to `hi` (one when they are equal), the lowest at least `floor`, each
/// rounded to `step` (trial ids carry whole N, % and mm/s).
fn levels(lo: f64, hi: f64, k: usize, floor: f64, step: f64) -> Vec<f64> {
    let lo = lo.max(floor).min(hi);
    let mut out: Vec<f64> = if hi - lo < step / 2.0 || k < 2 {
        vec![hi]
    } else {
        (0..k)
            .map(|i| lo + (hi - lo) * i as f64 / (k - 1) as f64)
            .collect()
    };
    // Round to whole steps through the step's inverse, so that 0.7 prints as 0.7, not as
    // 0.7000000000000001.
    let per = (1.0 / step).round();
    for v in &mut out {
        *v = (*v * per).round() / per;
    }
    out.dedup_by(|a, b| (*a - *b).abs() < step / 2.0);
    out
}

/// `soilbin plan`.
pub fn run(s: &PlanSettings) -> Result<PlanRun> {
    check(s)?;
    let (file, set) = crate::model_file::read_model(&s.fit)?;
    // The planner's information is in the fit's parameters, Bekker's kc, kphi, n.
    if let Some((state, _)) = file
        .soils
        .iter()
        .find(|(_, soil)| matches!(soil, soilbin_model::SoilSpec::Reece(_)))
    {
        return Err(WorkflowError::Invalid {
            path: s.fit.clone(),
            what: format!(
                "soils.{state} is in Reece's form: plan works on Bekker soils (its information is in kc, kphi, n); give it a fit made without --soil-form reece"
            ),
        });
    }
    let Some(record) = file.fit.as_ref() else {
        return Err(WorkflowError::Invalid {
            path: s.fit.clone(),
            what: "no fit record: expected a fit file written by soilbin fit (it carries the run-to-run scatter and the fitted parameters the plan needs)".into(),
        });
    };
    let problem = record
        .problems
        .iter()
        .find(|p| p.problem == "effects")
        .or_else(|| record.problems.iter().find(|p| p.problem == "calibration"))
        .ok_or_else(|| WorkflowError::Invalid {
            path: s.fit.clone(),
            what: "the fit record has no wheel-run problem (`effects` or `calibration`)".into(),
        })?;
    let discovery = match &s.discovery {
        None => None,
        Some(p) => {
            let path = if p.is_dir() {
                p.join("discovery.json")
            } else {
                p.clone()
            };
            Some(crate::model_file::read_discovery(&path)?)
        }
    };
    let (_reader, data) = load_catalog(&s.catalog, &s.batches)?;
    let cat = crate::from_catalog(&data);
    let runs: Vec<RunData> = cat.input.runs;
    if runs.is_empty() {
        return Err(WorkflowError::NoRuns {
            catalog: s.catalog.clone(),
            what: "no trial with a measured slip and speed".into(),
            batches: s.batches.clone(),
        });
    }
    // The noise the fit's own intervals assume: each quantity's residual scale (the RMS of
    // its measured values, as the fit divides by) times √(reduced χ²) of the wheel-run problem.
    let Some(chi2) = problem
        .stats
        .reduced_chi2
        .filter(|c| *c > 0.0 && c.is_finite())
    else {
        return Err(WorkflowError::Invalid {
            path: s.fit.clone(),
            what: format!(
                "the `{}` problem has no reduced chi-square: no noise to plan against",
                problem.problem
            ),
        });
    };
    let scales = soilbin_fit::Scales::of(&runs);
    let measured = |f: fn(&RunData) -> Option<f64>| runs.iter().any(|r| f(r).is_some());
    let noise = [
        measured(|r| r.sinkage_m).then(|| scales.sinkage_m * chi2.sqrt()),
        measured(|r| r.drawbar_n).then(|| scales.drawbar_n * chi2.sqrt()),
        measured(|r| r.torque_nm).then(|| scales.torque_nm * chi2.sqrt()),
    ];
    let models = StateModels(
        set.states()
            .filter_map(|st| set.get(st).map(|m| (st, m.clone())))
            .collect(),
    );

    // Wheels: those of the runs, in order of first appearance, narrowed by --wheels.
    let mut wheels: Vec<(String, Wheel)> = Vec::new();
    for r in &runs {
        if !wheels.iter().any(|(id, _)| *id == r.wheel_id) {
            wheels.push((r.wheel_id.clone(), r.wheel));
        }
    }
    if !s.wheels.is_empty() {
        for w in &s.wheels {
            if !wheels.iter().any(|(id, _)| id == w) {
                return Err(invalid(
                    "--wheels",
                    format!(
                        "{w:?} is not a wheel of the catalog's runs (they have: {})",
                        wheels
                            .iter()
                            .map(|(id, _)| id.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
        wheels.retain(|(id, _)| s.wheels.contains(id));
    }
    let states: Vec<SoilState> = models.0.keys().copied().collect();
    let loads = levels(
        s.loads_n.0,
        s.loads_n.1,
        LOAD_LEVELS,
        s.loads_n.1 / 10.0,
        1.0,
    );
    // Not below MIN_SLIP: a commanded slip of 0 is measured on either side of 0, and a run
    // measured below 0 is a pushed wheel, left out of every fit.
    let slips = levels(s.slips.0, s.slips.1, SLIP_LEVELS, MIN_SLIP, 0.01);
    let speeds = levels(
        s.speeds_mm_s.0,
        s.speeds_mm_s.1,
        SPEED_LEVELS,
        s.speeds_mm_s.1 / 10.0,
        1.0,
    );
    let mut candidates = Vec::new();
    for (w, _) in wheels.iter().enumerate() {
        for &state in &states {
            for &load in &loads {
                for &slip in &slips {
                    for &speed in &speeds {
                        if let Ok(point) = OperatingPoint::new(load, slip, speed / 1000.0) {
                            candidates.push(Candidate {
                                wheel: w,
                                state,
                                point,
                            });
                        }
                    }
                }
            }
        }
    }
    let wheel_geom: Vec<Wheel> = wheels.iter().map(|(_, w)| *w).collect();

    // What to plan for.
    let in_model = |id: EffectId| models.0.values().any(|m| m.effects().contains(id));
    let design_now = Design::of(runs.iter().map(|r| (&r.wheel, &r.point)));
    let design_all = Design::of(
        runs.iter()
            .map(|r| (&r.wheel, &r.point))
            .chain(candidates.iter().map(|c| (&wheel_geom[c.wheel], &c.point))),
    );
    let mut notes = Vec::new();
    let mut wanted: Vec<(EffectId, String)> = Vec::new();
    let mut pairs: Vec<(Alternative, Alternative)> = Vec::new();
    let mut add_pair = |a: Alternative, b: Alternative| {
        if !pairs.iter().any(|&p| p == (a, b) || p == (b, a)) {
            pairs.push((a, b));
        }
    };
    match &discovery {
        Some(d) => {
            use soilbin_discover::Outcome;
            for c in &d.candidates {
                let Ok(id) = c.effect.parse::<EffectId>() else {
                    continue;
                };
                match c.outcome {
                    Outcome::InsufficientData | Outcome::NotIdentifiable => {
                        wanted.push((id, c.outcome.as_str().into()));
                    }
                    Outcome::Confounded => {
                        wanted.push((id, c.outcome.as_str().into()));
                        match c.confounded_with.as_deref() {
                            Some("soil") => add_pair(Alternative::Effect(id), Alternative::Soil),
                            Some(other) => match other.parse::<EffectId>() {
                                Ok(other)
                                    if soilbin_fit::pipeline::same_wheels(&runs, id, other) =>
                                {
                                    notes.push(format!(
                                        "{} and {other}: they act on the same wheels only; no operating point separates them, another wheel would",
                                        id.as_str()
                                    ));
                                }
                                Ok(other) => {
                                    add_pair(Alternative::Effect(id), Alternative::Effect(other))
                                }
                                Err(_) => notes.push(format!(
                                    "{} is confounded with {other:?}, which is not an alternative the plan knows",
                                    id.as_str()
                                )),
                            },
                            None => {}
                        }
                    }
                    _ => {}
                }
            }
        }
        None => {
            for id in EffectId::ALL {
                if !in_model(id) && id.identifiable(&design_now).is_err() {
                    wanted.push((id, "not identifiable from the runs".into()));
                }
            }
        }
    }
    let mut targets = Vec::new();
    for (id, why) in wanted {
        if in_model(id) {
            continue;
        }
        match id.identifiable(&design_all) {
            Ok(()) => targets.push(id),
            Err(no) => notes.push(format!(
                "{} ({why}): no trial within the envelope decides it: {no}",
                id.as_str()
            )),
        }
    }
    // A plain name of a coefficient the fit split per soil state (`slip_sinkage.n1` for
    // `slip_sinkage.n1[natural]`, `slip_sinkage.n1[loose]`) stands for every state's own.
    let focus: Vec<String> = s
        .focus
        .iter()
        .flat_map(|f| {
            let own: Vec<String> = problem
                .estimates
                .iter()
                .filter(
                    |e| matches!(soilbin_fit::split_label(&e.name), (Some(_), base) if base == f),
                )
                .map(|e| e.name.clone())
                .collect();
            if own.is_empty() { vec![f.clone()] } else { own }
        })
        .collect();
    for f in &focus {
        let id = f
            .split('.')
            .next()
            .and_then(|e| e.parse::<EffectId>().ok())
            .filter(|id| id.parameter_names().contains(&f.as_str()));
        let known = problem
            .estimates
            .iter()
            .any(|e| e.name == *f && !e.at_bound);
        match id {
            Some(id) if !in_model(id) => {
                if !targets.contains(&id) {
                    targets.push(id);
                }
            }
            _ if known => {}
            _ => {
                return Err(invalid(
                    "--for",
                    format!(
                        "{f:?} is neither a fitted parameter (not at a bound) of {} nor a coefficient of an effect outside it (e.g. {})",
                        s.fit.display(),
                        EffectId::ALL
                            .iter()
                            .filter(|id| !in_model(**id))
                            .flat_map(|id| id.parameter_names().iter().copied())
                            .chain(
                                problem
                                    .estimates
                                    .iter()
                                    .filter(|e| !e.at_bound)
                                    .map(|e| e.name.as_str())
                            )
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
    }
    for &(a, b) in &pairs {
        for alt in [a, b] {
            if let Alternative::Effect(id) = alt
                && !in_model(id)
                && !targets.contains(&id)
                && id.identifiable(&design_all).is_ok()
            {
                targets.push(id);
            }
        }
    }
    // A coefficient the fit left at a bound is held there (its information is one-sided and
    // the fit gives it no interval to shrink).
    let fitted: Vec<String> = problem
        .estimates
        .iter()
        .filter(|e| !e.at_bound)
        .map(|e| e.name.clone())
        .collect();
    for e in problem.estimates.iter().filter(|e| e.at_bound) {
        notes.push(format!(
            "{} = {} is at a bound in the fit: held there, not planned for",
            e.name,
            crate::table::sig(e.value, 3)
        ));
    }
    let input = PlanInput {
        runs: &runs,
        models: &models,
        fitted,
        targets: targets.clone(),
        pairs: pairs.clone(),
        noise,
        proportional: true,
        wheels: &wheel_geom,
        candidates: &candidates,
        budget: s.budget,
        focus: focus.clone(),
        lm: LmOptions::default(),
    };
    let plan = soilbin_fit::plan::plan(&input)?;
    let rows: Vec<PlanRow> = plan
        .planned
        .iter()
        .map(|p| {
            let c = &candidates[p.candidate];
            let (purpose, gain, unit, why) = match &p.purpose {
                Purpose::Shrink {
                    parameter,
                    sd_before,
                    sd_after,
                } => (
                    format!("shrink {parameter}"),
                    sd_after / sd_before,
                    "sd_ratio",
                    format!(
                        "{}: sd of {parameter} {} -> {} with this trial",
                        if focus.is_empty() { "D-optimal" } else { "Ds-optimal" },
                        crate::table::sig(*sd_before, 3),
                        crate::table::sig(*sd_after, 3)
                    ),
                ),
                Purpose::Separate {
                    a,
                    b,
                    separation_se,
                    cumulative_se,
                } => (
                    format!("separate {} from {}", a.as_str(), b.as_str()),
                    *separation_se,
                    "separation_se",
                    format!(
                        "T-optimal: the two alternatives' predictions (each fitted to the runs made) differ here by {separation_se:.1} standard errors of one run ({cumulative_se:.1} over this pair's trials so far)"
                    ),
                ),
            };
            PlanRow {
                wheel: wheels[c.wheel].0.clone(),
                state: c.state,
                load_n: c.point.load_n(),
                slip: c.point.slip(),
                speed_mm_s: c.point.speed_m_s() * 1000.0,
                purpose,
                expected_gain: gain,
                gain_unit: unit,
                why,
            }
        })
        .collect();
    if targets.is_empty() && pairs.is_empty() {
        notes.push("nothing undecided: the plan pins the fitted coefficients".into());
    } else if !targets.is_empty() {
        notes.push(format!(
            "planned for, beside the fitted coefficients: {} (added at their start values)",
            targets
                .iter()
                .map(|t| t.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    write_plan(&s.out, &rows)?;
    Ok(PlanRun {
        rows,
        plan,
        candidates: candidates.len(),
        notes,
        skipped: cat.skipped,
        basis: format!(
            "standard deviations under the model linearized at the fit (sensitivities through the solver), with the noise the fit's intervals assume (each quantity's residual scale times the `{}` problem's sqrt(reduced chi2)) at the runs' typical size, growing with a run's sinkage, torque and load; the soil tests' error is not in them (wheel runs do not reduce it)",
            problem.problem
        ),
    })
}

fn write_plan(out: &Path, rows: &[PlanRow]) -> Result<()> {
    output::write_atomic(out, |w: &mut dyn Write| {
        writeln!(w, "{}", PLAN_COLUMNS.join(","))?;
        for r in rows {
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{}",
                r.wheel,
                r.state.as_str(),
                r.load_n,
                r.slip,
                r.speed_mm_s,
                r.purpose,
                crate::table::sig(r.expected_gain, 3),
                r.gain_unit,
                r.why.replace(',', ";")
            )?;
        }
        Ok(())
    })?;
    Ok(())
}

/// The printed summary: the planned trials, the parameters' sd now / planned / replicates, the
/// pairs, the notes.
pub fn summary(run: &PlanRun) -> String {
    use crate::table::{Align, Table, sig};
    let mut out = String::new();
    let mut t = Table::new(&[
        ("wheel", Align::Left),
        ("soil", Align::Left),
        ("load_N", Align::Right),
        ("slip", Align::Right),
        ("speed_mm_s", Align::Right),
        ("purpose", Align::Left),
        ("gain", Align::Right),
    ]);
    for r in &run.rows {
        t.row(vec![
            r.wheel.clone(),
            r.state.as_str().into(),
            format!("{}", r.load_n),
            format!("{:.2}", r.slip),
            format!("{}", r.speed_mm_s),
            r.purpose.clone(),
            match r.gain_unit {
                "sd_ratio" => format!("sd x{}", sig(r.expected_gain, 2)),
                _ => format!("{} se", sig(r.expected_gain, 2)),
            },
        ]);
    }
    out.push_str(&t.render());
    let mut p = Table::new(&[
        ("parameter", Align::Left),
        ("sd now", Align::Right),
        ("sd planned", Align::Right),
        ("sd with replicates", Align::Right),
    ]);
    for g in &run.plan.parameters {
        p.row(vec![
            format!("{}{}", g.name, if g.target { " (target)" } else { "" }),
            sig(g.sd_now, 3),
            sig(g.sd_planned, 3),
            sig(g.sd_replicates, 3),
        ]);
    }
    out.push('\n');
    out.push_str(&format!(
        "standard deviations now, after the {} planned trials, and after as many replicates of conditions already run:\n",
        run.rows.len()
    ));
    out.push_str(&p.render());
    for pg in &run.plan.pairs {
        let note = match (&pg.note, pg.separation_se > 0.0) {
            (Some(n), _) => format!(" ({n})"),
            (None, false) => " (no trial went to this pair: raise --budget)".into(),
            (None, true) => String::new(),
        };
        out.push_str(&format!(
            "\n{} vs {}: the alternatives' predictions (each fitted to the runs made) differ by {:.1} standard errors over the runs made and by {:.1} over the planned trials{note}",
            pg.a.as_str(),
            pg.b.as_str(),
            pg.separation_now_se,
            pg.separation_se,
        ));
    }
    if run.plan.parameters.is_empty() && run.plan.pairs.is_empty() {
        out.push_str("\nnote: nothing to plan for: every fitted coefficient is at a bound and nothing is undecided");
    }
    for n in &run.notes {
        out.push_str(&format!("\nnote: {n}"));
    }
    if run.plan.unsolved > 0 {
        out.push_str(&format!(
            "\nnote: {} of {} candidates left out: the model does not converge there",
            run.plan.unsolved, run.candidates
        ));
    }
    out.push_str(&format!("\nbasis: {}\n", run.basis));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_span_the_range_in_whole_units() {
        assert_eq!(
            levels(0.0, 100.0, 5, 10.0, 1.0),
            vec![10.0, 33.0, 55.0, 78.0, 100.0]
        );
        assert_eq!(
            levels(0.0, 0.6, 7, MIN_SLIP, 0.01),
            vec![0.05, 0.14, 0.23, 0.32, 0.42, 0.51, 0.6]
        );
        assert_eq!(levels(40.0, 40.0, 5, 4.0, 1.0), vec![40.0]);
        let s = levels(0.1, 0.7, 7, MIN_SLIP, 0.01);
        assert_eq!(format!("{}", s[6]), "0.7");
        assert_eq!(format!("{}", s[1]), "0.2");
        assert_eq!(parse_range("20..100"), Ok((20.0, 100.0)));
        assert_eq!(parse_range("0.3"), Ok((0.3, 0.3)));
        assert!(parse_range("a..3").unwrap_err().contains("\"a\""));
    }
}
