//! `soilbin discover`: the catalog's runs through the one conversion, the soil of each state by
//! the one rule (`soilbin_fit::soil`), the discovery (soilbin-discover), and its outputs
//! (discovery.json, model.json, the SVG figures) written atomically after every path is checked.

use crate::figures::discovery_figures;
use crate::runs::{CatalogRuns, from_catalog};
use crate::table::{Align, Table, sig_se};
use crate::{Result, WorkflowError, load_catalog, output, to_json};
use soilbin_discover::{Discovered, Discovery, Gap, Options, SoilPrior, StateModels, Tick};
use soilbin_fit::{StateSoil, soils_of};
use soilbin_model::{Model, ModelFile, SoilForm, SoilSpec, Stress};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What `soilbin discover` runs on.
#[derive(Debug, Clone)]
pub struct DiscoverSettings {
    pub catalog: PathBuf,
    /// Batches to use (empty: all).
    pub batches: Vec<String>,
    /// Seed of the cross-validation folds.
    pub seed: u64,
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// The pressure–sinkage form the plate tests are fitted in (as `soilbin fit --soil-form`).
    pub soil_form: SoilForm,
    /// Outer folds of the nested cross-validation (0: none, the inner figure only).
    pub outer_folds: usize,
}

/// A discovery and what it ran on.
#[derive(Debug, Clone)]
pub struct DiscoverRun {
    pub outcome: Discovered,
    pub runs: CatalogRuns,
    /// The soil of each state, with where it came from.
    pub soils: Vec<StateSoil>,
    /// Warnings of the soil rule.
    pub warnings: Vec<String>,
    /// Batch names.
    pub batches: Vec<String>,
    pub seed: u64,
    /// The gravity the runs were taken at, when they share one (written into model.json).
    pub gravity_m_s2: Option<f64>,
    /// Files written.
    pub written: Vec<PathBuf>,
}

/// The outputs whose names do not depend on the discovery.
const FIXED_OUTPUTS: [&str; 3] = ["discovery.json", "model.json", "discovery-gap.svg"];

/// Checks the output folder before the slow part.
pub fn check(s: &DiscoverSettings) -> Result<()> {
    output::refuse_inside("--out", &s.out, "--catalog", &s.catalog)?;
    output::check_output_folder("--out", &s.out, &FIXED_OUTPUTS)?;
    Ok(())
}

/// `soilbin discover`: check, load, discover, write. `progress` is called as fits finish.
pub fn run(s: &DiscoverSettings, progress: &(dyn Fn(Tick) + Sync)) -> Result<DiscoverRun> {
    let (_reader, data) = load_catalog(&s.catalog, &s.batches)?;
    if data.trials.is_empty() {
        return Err(WorkflowError::NoRuns {
            catalog: s.catalog.clone(),
            what: "no trials".into(),
            batches: s.batches.clone(),
        });
    }
    check(s)?;
    let runs = from_catalog(&data);
    let mut warnings = Vec::new();
    let soils = soils_of(
        &runs.input,
        s.soil_form,
        &soilbin_fit::LmOptions::default(),
        &mut warnings,
    )?;
    let mut models = BTreeMap::new();
    for so in &soils {
        let soil = so.soil().map_err(|source| WorkflowError::Model {
            what: format!("soil state '{}': soil parameters {:?}", so.state, so.spec),
            source,
        })?;
        models.insert(so.state, Model::classical(soil, Stress::classical()));
    }
    let opts = Options {
        seed: s.seed,
        soil: soils.iter().map(soil_prior).collect(),
        outer_folds: s.outer_folds,
        ..Options::default()
    };
    let mut outcome =
        soilbin_discover::discover(&runs.input.runs, &StateModels(models), &opts, progress)?;
    outcome.report.inputs = crate::runs::inputs_of(&data);
    let mut run = DiscoverRun {
        outcome,
        runs,
        soils,
        warnings,
        batches: data.batches.iter().map(|b| b.name.clone()).collect(),
        seed: s.seed,
        gravity_m_s2: crate::runs::measured_gravity(&data),
        written: Vec::new(),
    };
    run.written = write_outputs(&s.out, &run)?;
    Ok(run)
}

/// The soil nuisance's prior of a state: the plate tests' n and kphi with their standard errors
/// (floored by soilbin-discover), or the given values.
pub fn soil_prior(s: &StateSoil) -> SoilPrior {
    let est = |fit: &Option<soilbin_fit::ProblemFit>, name: &str| {
        fit.as_ref().and_then(|f| {
            f.analysis
                .estimates
                .iter()
                .find(|e| e.name == name)
                .map(|e| (e.value, e.std_err.unwrap_or(0.0)))
        })
    };
    let (kphi_name, kphi_value) = match s.spec {
        SoilSpec::Bekker(p) => ("kphi", p.kphi),
        SoilSpec::Reece(r) => ("kphi_prime", r.kphi_prime),
    };
    let (_, phi_deg, _) = s.spec.shear();
    let prior = match (
        est(&s.plate_fit, "n"),
        est(&s.plate_fit, kphi_name),
        est(&s.shear_fit, "phi_deg"),
    ) {
        (Some(n), Some(kphi), phi) => SoilPrior::tests(
            s.state,
            n,
            kphi,
            phi.unwrap_or((phi_deg, SoilPrior::GIVEN_PHI_SD_DEG)),
        ),
        _ => SoilPrior::given(s.state, s.spec.n(), kphi_value, phi_deg),
    };
    match s.spec {
        SoilSpec::Bekker(_) => prior,
        SoilSpec::Reece(_) => prior.in_reece_form(),
    }
}

/// The final model as a model file, described.
pub fn model_file(run: &DiscoverRun) -> Result<ModelFile> {
    let d = &run.outcome.report;
    let mut file = ModelFile::from_models(run.outcome.final_models.0.iter().map(|(s, m)| (*s, m)))
        .ok_or_else(|| WorkflowError::NoRuns {
            catalog: PathBuf::from("."),
            what: "the final model has no soil state".into(),
            batches: run.batches.clone(),
        })?;
    file.description = Some(format!(
        "soilbin discover on {}: classical model{}{} refitted on all {} runs (seed {})",
        run.batches.join(", "),
        if d.named_effects.is_empty() {
            String::new()
        } else {
            format!(" + {}", d.named_effects.join(" + "))
        },
        if d.per_state_effects.is_empty() {
            String::new()
        } else {
            format!(
                " ({} per soil state, in `states`)",
                d.per_state_effects.join(", ")
            )
        },
        d.runs,
        run.seed
    ));
    file.gravity_m_s2 = run.gravity_m_s2;
    Ok(file)
}

/// Renders every output, checks every path (the per-step figures' names are known only now),
/// then writes each through the one atomic write.
fn write_outputs(out: &Path, run: &DiscoverRun) -> Result<Vec<PathBuf>> {
    let d = &run.outcome.report;
    let mut outputs: Vec<(PathBuf, String)> = Vec::new();
    outputs.push((out.join("discovery.json"), to_json("discovery.json", d)?));
    outputs.push((
        out.join("model.json"),
        to_json("model.json", &model_file(run)?)?,
    ));
    let input = soilbin_report::ReportInput {
        discovery: Some(discovery_figures(d, &run.runs.input.runs)),
        ..Default::default()
    };
    let figures = soilbin_report::figures(&input)?;
    for f in figures
        .iter()
        .filter(|f| f.section == soilbin_report::Section::Discovery)
    {
        outputs.push((out.join(format!("{}.svg", f.id)), f.svg.clone()));
    }
    std::fs::create_dir_all(out).map_err(|e| output::OutputError::Refused {
        flag: "--out".into(),
        path: out.to_path_buf(),
        why: format!(": cannot create the folder: {e}"),
    })?;
    for (path, _) in &outputs {
        output::check_output("--out", path)?;
    }
    let mut written = Vec::new();
    for (path, text) in outputs {
        output::write_bytes(&path, text.as_bytes())?;
        written.push(path);
    }
    remove_stale_figures(out, &written)?;
    Ok(written)
}

/// Removes the discovery figures (`discovery-*.svg`) an earlier run left in `out` that this run
/// did not write: a figure of an effect this run did not name must not survive beside its
/// results. Only those names are touched; any other file in the folder is the user's.
fn remove_stale_figures(out: &Path, written: &[PathBuf]) -> Result<()> {
    let entries = std::fs::read_dir(out).map_err(|source| WorkflowError::Read {
        path: out.to_path_buf(),
        source,
    })?;
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        let ours = name.starts_with("discovery-") && name.ends_with(".svg");
        if ours && path.is_file() && !written.iter().any(|w| w.file_name() == path.file_name()) {
            std::fs::remove_file(&path).map_err(|e| output::OutputError::Refused {
                flag: "--out".into(),
                path: path.clone(),
                why: format!(": cannot remove this earlier run's figure: {e}"),
            })?;
        }
    }
    Ok(())
}

fn gap_text(g: &Gap) -> String {
    let q = |v: Option<f64>| v.map_or_else(|| "not measured".to_string(), |v| format!("{v:.3}"));
    format!(
        "{:.3} (sinkage {}, drawbar {}, torque {})",
        g.combined,
        q(g.sinkage),
        q(g.drawbar),
        q(g.torque)
    )
}

/// The per-soil-state lines of the summary: each split effect's coefficients per state, or
/// that no split is supported (nothing when no split was a candidate: one soil state).
fn per_state_text(d: &Discovery) -> String {
    let splits: Vec<&soilbin_discover::CandidateInfo> = d
        .candidates
        .iter()
        .filter(|c| c.effect.ends_with(soilbin_discover::PER_STATE))
        .collect();
    if splits.is_empty() {
        return String::new();
    }
    if d.cv.folds == 0 {
        return "per soil state: not tested: too few test conditions to hold any out\n".into();
    }
    if d.per_state_effects.is_empty() {
        let tried: Vec<String> = splits
            .iter()
            .filter(|c| c.applicable && !c.reason.starts_with("not tried"))
            .map(|c| format!("{} ({})", c.effect, c.outcome.as_str().replace('_', " ")))
            .collect();
        return if tried.is_empty() {
            "per soil state: no split tested (no named effect that every soil state identifies)\n"
                .into()
        } else {
            format!(
                "per soil state: no split is supported: one coefficient for all soil states ({})\n",
                tried.join(", ")
            )
        };
    }
    let mut out = String::new();
    for id in &d.per_state_effects {
        let values: Vec<String> = d
            .final_stage
            .coefficients
            .iter()
            .filter(|c| {
                c.name
                    .strip_prefix(id.as_str())
                    .is_some_and(|r| r.starts_with('.') && r.ends_with(']'))
            })
            .map(|c| format!("{} = {:.3}", c.name, c.value))
            .collect();
        out.push_str(&format!(
            "per soil state: {id}'s coefficients differ between soil states: {}\n",
            values.join(", ")
        ));
    }
    out
}

/// What `soilbin discover` prints.
pub fn summary(run: &DiscoverRun) -> String {
    let d: &Discovery = &run.outcome.report;
    let mut out = format!(
        "discover: {} runs of {} ({} conditions, {} folds, seed {})\n",
        d.runs,
        run.batches.join(", "),
        d.conditions,
        d.folds,
        run.seed
    );
    for so in &run.soils {
        out.push_str(&format!("  soil {}: {}\n", so.state, so.describe()));
    }
    for w in &run.warnings {
        out.push_str(&format!("  warning: {w}\n"));
    }
    if !run.runs.skipped.is_empty() {
        out.push_str(&format!(
            "  skipped {} runs: {}\n",
            run.runs.skipped.len(),
            run.runs
                .skipped
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join("; ")
        ));
    }
    out.push_str(&format!(
        "baseline (classical, a0 and a1 calibrated): held-out gap {}\n",
        gap_text(&d.baseline.gap)
    ));
    for w in d.baseline.where_statements.iter().take(5) {
        out.push_str(&format!("  where: {}\n", w.text));
    }
    for st in &d.steps {
        let e = &st.evidence;
        out.push_str(&format!(
            "+ {}: held-out gap {:.3} -> {:.3} (-{:.0} %, {:.1} standard errors, dAICc {:.1})\n",
            st.effect,
            e.gap_before.combined,
            e.gap_after.combined,
            100.0 * e.relative_drop,
            e.drop_in_se,
            e.delta_aicc
        ));
        if let Some(w) = &st.where_statement {
            out.push_str(&format!(
                "  exposed by {}: {}\n",
                w.covariate.label(),
                w.text
            ));
        }
    }
    for p in &d.confounded {
        out.push_str(&format!(
            "confounded: {} and {} (|cos| = {:.3}): {}\n",
            p.a, p.b, p.cos, p.decision
        ));
    }
    out.push_str(&format!(
        "final [{}]: held-out gap {} ({} over {} conditions)\n",
        d.named_effects.join(", "),
        gap_text(&d.final_stage.gap),
        d.cv.method.replace('_', " "),
        d.cv.conditions
    ));
    out.push_str(&per_state_text(d));
    if let Some(n) = &d.nested {
        out.push_str(&format!(
            "nested cross-validation ({} outer folds, the whole selection redone without each): classical {:.3} -> final {:.3} (-{:.0} %); the inner figure that selected the effects: -{:.0} %\n",
            n.outer_folds,
            n.baseline_gap.combined,
            n.final_gap.combined,
            100.0 * n.relative_drop,
            100.0 * n.inner_relative_drop
        ));
    }
    if let Some(w) = &d.leave_one_wheel_out {
        out.push_str(&format!(
            "leave one wheel out (fitted without the wheel, scored on it): classical {:.3} -> final {:.3} (-{:.0} %)\n",
            w.baseline_gap.combined,
            w.final_gap.combined,
            100.0 * w.relative_drop
        ));
    }
    if let Some(soil) = &d.soil {
        for st in &soil.states {
            out.push_str(&format!("soil: {}\n", st.text));
        }
    }
    out.push_str("candidates:\n");
    let mut v = Table::new(&[
        ("candidate", Align::Left),
        ("outcome", Align::Left),
        ("reason", Align::Left),
    ]);
    for c in &d.candidates {
        let mut reason = c.reason.clone();
        if let Some(w) = &c.confounded_with {
            reason = format!("with {w}: {reason}");
        }
        if let Some(x) = &c.decide {
            reason = format!("{reason}; would decide: {x}");
        }
        v.row(vec![c.effect.clone(), c.outcome.to_string(), reason]);
    }
    out.push_str(&v.render());
    let mut t = Table::new(&[
        ("coefficient", Align::Left),
        ("value", Align::Right),
        ("ci95", Align::Left),
        ("unit", Align::Left),
        ("note", Align::Left),
    ]);
    for c in &d.final_stage.coefficients {
        t.row(vec![
            c.name.clone(),
            sig_se(c.value, c.std_err),
            c.ci95.map_or_else(
                || "-".into(),
                |[lo, hi]| format!("[{}, {}]", sig_se(lo, c.std_err), sig_se(hi, c.std_err)),
            ),
            soilbin_model::unit_of(&c.name).to_string(),
            if let Some(o) = &c.one_sided {
                o.describe()
            } else if c.at_bound {
                "AT BOUND".into()
            } else if !c.identifiable {
                "NOT IDENTIFIABLE".into()
            } else {
                String::new()
            },
        ]);
    }
    out.push_str("final model's coefficients (fit on all runs, the values in model.json):\n");
    out.push_str(&t.render());
    if !d.intervals.is_empty() {
        out.push_str(&format!("intervals: {}\n", d.intervals));
    }
    if d.unexplained.is_empty() {
        out.push_str("unexplained: no structure left above the thresholds\n");
    }
    for u in &d.unexplained {
        out.push_str(&format!("unexplained: {}\n", u.text));
    }
    for e in &d.baseline.efficiency_where {
        out.push_str(&format!("efficiency, classical model: {}\n", e.text));
    }
    let judged = [
        soilbin_discover::Quantity::Drawbar,
        soilbin_discover::Quantity::Torque,
    ]
    .iter()
    .all(|q| d.measured.contains(q));
    if !judged {
        out.push_str("efficiency: not judged: no run measures both drawbar pull and torque\n");
    } else if d.final_stage.efficiency_where.is_empty() {
        out.push_str(&format!(
            "efficiency: no region where the final model's tractive efficiency is off by {} points or more (|t| >= {})\n",
            soilbin_discover::structure::EFFICIENCY_POINTS,
            d.thresholds.structure_t
        ));
    }
    for e in &d.final_stage.efficiency_where {
        out.push_str(&format!("efficiency: {}\n", e.text));
    }
    for p in &run.written {
        out.push_str(&format!("wrote {}\n", p.display()));
    }
    out
}
