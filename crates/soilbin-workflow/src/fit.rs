//! `soilbin fit`: the catalog's runs through the one conversion, `soilbin_fit::fit_all`, the
//! fit file written atomically, and what the command prints.

use crate::runs::{CatalogRuns, from_catalog};
use crate::table::{Align, Table, pct, sig, sig_se, stats_cells, stats_columns};
use crate::{Result, WorkflowError, load_catalog, output, to_json};
use soilbin_fit::pipeline::{FitOptions, FitOutcome, fit_all};
use soilbin_ingest::catalog::CatalogData;
use soilbin_model::ModelFile;
use soilbin_model::fit_record::{FitRecord, SoilTestError};
use std::path::{Path, PathBuf};

/// What `soilbin fit` runs on.
#[derive(Debug, Clone)]
pub struct FitSettings {
    /// Catalog folder (only read).
    pub catalog: PathBuf,
    /// Batches to use (empty: all).
    pub batches: Vec<String>,
    /// The fit's options.
    pub options: FitOptions,
    /// The laboratory's stated soil-test error (`soilbin schema soil-test-error`), read into
    /// `options.soil_test_error` by [`run`].
    pub soil_test_error: Option<PathBuf>,
    /// Fit file to write.
    pub out: PathBuf,
}

/// A fit and what it ran on.
#[derive(Debug, Clone)]
pub struct FitRun {
    pub outcome: FitOutcome,
    pub runs: CatalogRuns,
}

impl FitRun {
    /// The fit file (a model file with corrections and the fit record).
    pub fn model_file(&self) -> &ModelFile {
        &self.outcome.model_file
    }
}

/// The options `soilbin fit` uses by default, with this soilbin's version in the record.
pub fn default_options() -> FitOptions {
    FitOptions {
        version: Some(crate::VERSION.to_string()),
        ..FitOptions::default()
    }
}

/// Checks the output before the slow part: a bad --out must not cost the user the fit's time.
pub fn check(s: &FitSettings) -> Result<()> {
    output::check_output("--out", &s.out)?;
    output::refuse_inside("--out", &s.out, "--catalog", &s.catalog)?;
    Ok(())
}

/// Fit loaded catalog data (the one conversion, then `fit_all`); the fitted model file is
/// checked to build.
pub fn fit_data(
    catalog: &Path,
    batches: &[String],
    data: &CatalogData,
    options: &FitOptions,
) -> Result<FitRun> {
    let runs = from_catalog(data);
    if runs.input.runs.is_empty() {
        return Err(WorkflowError::NoRuns {
            catalog: catalog.to_path_buf(),
            what: "no trial with a measured slip and speed".into(),
            batches: batches.to_vec(),
        });
    }
    let mut outcome = fit_all(&runs.input, options)?;
    if let Some(rec) = outcome.model_file.fit.as_mut() {
        rec.inputs = crate::runs::inputs_of(data);
    }
    // The gravity the soil was measured at, so that `predict --gravity` can convert it.
    outcome.model_file.gravity_m_s2 = crate::runs::measured_gravity(data);
    if outcome.model_file.gravity_m_s2.is_none()
        && let Some(rec) = outcome.model_file.fit.as_mut()
    {
        rec.warnings.push(
            "the batches were taken at different gravities (gravity_m_s2 in batch.toml): the fit file gives none, and predict --gravity refuses its Bekker soils".into(),
        );
    }
    outcome
        .model_file
        .build()
        .map_err(|source| WorkflowError::Spec {
            what: "the fitted model file does not validate".into(),
            source,
        })?;
    Ok(FitRun { outcome, runs })
}

/// `soilbin fit`: check, load, fit, write the fit file.
pub fn run(s: &FitSettings) -> Result<FitRun> {
    check(s)?;
    let mut options = s.options.clone();
    if let Some(path) = &s.soil_test_error {
        options.soil_test_error = Some(read_soil_test_error(path)?);
    }
    let (_reader, data) = load_catalog(&s.catalog, &s.batches)?;
    let run = fit_data(&s.catalog, &s.batches, &data, &options)?;
    write_fit(&s.out, run.model_file())?;
    Ok(run)
}

/// Read and check a soil-test error statement.
pub fn read_soil_test_error(path: &Path) -> Result<SoilTestError> {
    let st: SoilTestError = crate::model_file::read_json(
        path,
        "a soil-test error statement (`soilbin schema soil-test-error`): {\"level\": 0.9, \"errors\": [{\"parameter\": \"n\", \"absolute\": 0.05}]}",
    )?;
    st.check().map_err(|what| WorkflowError::Invalid {
        path: path.to_path_buf(),
        what,
    })?;
    Ok(st)
}

/// Write a fit file atomically.
pub fn write_fit(out: &Path, file: &ModelFile) -> Result<()> {
    let text = to_json("the fit", file)?;
    output::write_bytes(out, text.as_bytes())?;
    Ok(())
}

/// The tractive-efficiency table of a fit record as text (efficiency points).
pub fn efficiency_table_text(rec: &FitRecord) -> String {
    let mut t = Table::new(&[
        ("wheel", Align::Left),
        ("state", Align::Left),
        ("runs", Align::Right),
        ("classical", Align::Right),
        ("model", Align::Right),
        ("corrected", Align::Right),
    ]);
    let cell = |m: Option<f64>, w: Option<f64>| match (m, w) {
        (Some(m), Some(w)) => format!("{:.1} / {:.1}", 100.0 * m, 100.0 * w),
        _ => "-".to_string(),
    };
    for r in &rec.efficiency_errors {
        t.row(vec![
            r.wheel.clone(),
            r.soil_state.to_string(),
            r.runs.to_string(),
            cell(r.classical_mean, r.classical_worst),
            cell(r.model_mean, r.model_worst),
            cell(r.corrected_mean, r.corrected_worst),
        ]);
    }
    t.render()
}

/// The error table of a fit record as text (the one table `fit` prints and the report shows).
pub fn error_table_text(rec: &FitRecord) -> String {
    let mut t = Table::new(&[
        ("wheel", Align::Left),
        ("state", Align::Left),
        ("quantity", Align::Left),
        ("runs", Align::Right),
        ("classical", Align::Right),
        ("model", Align::Right),
        ("corrected", Align::Right),
    ]);
    let cell = |m: Option<f64>, w: Option<f64>| match (m, w) {
        (Some(_), Some(_)) => format!("{} / {}", pct(m), pct(w)),
        _ => "-".to_string(),
    };
    for r in &rec.error_tables {
        t.row(vec![
            r.wheel.clone(),
            r.soil_state.to_string(),
            r.quantity.to_string(),
            r.runs.to_string(),
            cell(Some(r.classical_mean), Some(r.classical_worst)),
            cell(r.model_mean, r.model_worst),
            cell(r.corrected_mean, r.corrected_worst),
        ]);
    }
    t.render()
}

/// One line: which groups the fit fitted per soil state and, in short, why the others are
/// shared (the whole reasons are in the record's `per_state`); nothing with one soil state.
pub(crate) fn per_state_text(groups: &[soilbin_model::fit_record::PerStateGroup]) -> String {
    if groups.is_empty() {
        return String::new();
    }
    let p = |g: &soilbin_model::fit_record::PerStateGroup| {
        g.p_value.map(|p| {
            if p < 1e-6 {
                "p < 1e-6".to_string()
            } else {
                format!("p = {}", sig(p, 2))
            }
        })
    };
    let split: Vec<String> = groups
        .iter()
        .filter(|g| g.per_state)
        .map(|g| format!("{} ({})", g.group, p(g).unwrap_or_default()))
        .collect();
    let shared: Vec<String> = groups
        .iter()
        .filter(|g| !g.per_state)
        .map(|g| {
            let why = p(g).unwrap_or_else(|| {
                if g.reason.contains("at a bound") {
                    "a coefficient at a bound per state".into()
                } else if g.reason.contains("no standard error") {
                    "not determined by one state alone".into()
                } else if g.reason.contains("does not identify") {
                    "not identified by one state alone".into()
                } else if g.reason.contains("test conditions, fewer") {
                    "too few conditions per state".into()
                } else if g.reason.contains("--per-state shared") {
                    "--per-state shared".into()
                } else {
                    "the fit per state failed".into()
                }
            });
            format!("{} ({why})", g.group)
        })
        .collect();
    format!(
        "per soil state (Wald's test of equal values, per state below p = {}; reasons in the record's per_state): {}; shared: {}\n",
        soilbin_fit::per_state::P_SPLIT,
        if split.is_empty() {
            "none".to_string()
        } else {
            split.join(", ")
        },
        if shared.is_empty() {
            "none".to_string()
        } else {
            shared.join(", ")
        }
    )
}

/// What `soilbin fit` prints: the inputs, where each soil state's parameters come from, what
/// "classical" is, every problem's statistics and estimates, the error table, the sensitivity
/// to soil-test error, the runs left out and the warnings.
pub fn summary(run: &FitRun) -> String {
    let file = run.model_file();
    let input = &run.runs.input;
    let Some(rec) = file.fit.as_ref() else {
        return String::new();
    };
    let mut out = format!(
        "fit of {} runs, {} plate and {} shear tests from {}; effects: {}\n",
        input.runs.len(),
        input.plate_tests.len(),
        input.shear_tests.len(),
        rec.batches.join(", "),
        if rec.effects.is_empty() {
            "none".to_string()
        } else {
            rec.effects.join(", ")
        }
    );
    for so in &rec.soils {
        out.push_str(&format!(
            "soil state {}: parameters {}: {}\n",
            so.soil_state, so.source, so.description
        ));
    }
    if let Some(c) = &rec.classical {
        out.push_str(&format!("{}\n", c.description));
    }
    out.push_str(&per_state_text(&rec.per_state));
    let mut stats = Table::new(&stats_columns());
    for p in &rec.problems {
        stats.row(stats_cells(&p.problem, &p.stats));
    }
    out.push_str("\nproblems:\n");
    out.push_str(&stats.render());
    for p in &rec.problems {
        out.push_str(&format!(
            "\n[{}]{} intervals: {}\n",
            p.problem,
            if p.left_out > 0 {
                format!(" ({} points left out)", p.left_out)
            } else {
                String::new()
            },
            p.interval_method.describe()
        ));
        let mut t = Table::new(&[
            ("parameter", Align::Left),
            ("value", Align::Right),
            ("std_err", Align::Right),
            ("ci95", Align::Left),
            ("unit", Align::Left),
            ("note", Align::Left),
        ]);
        for e in &p.estimates {
            let mut note = Vec::new();
            if let Some([lo, hi]) = e.bootstrap_ci95 {
                note.push(format!("bootstrap [{}, {}]", sig(lo, 4), sig(hi, 4)));
            }
            if let Some(g) = e.given {
                note.push(format!("given {}", sig(g, 4)));
            }
            if let Some(o) = &e.one_sided {
                note.push(o.describe());
            } else if e.at_bound {
                note.push("AT BOUND".into());
            } else if !e.identifiable {
                note.push("NOT IDENTIFIABLE".into());
            }
            t.row(vec![
                e.name.clone(),
                sig_se(e.value, e.std_err),
                e.std_err.map_or_else(|| "-".into(), |v| sig(v, 2)),
                e.ci95.map_or_else(
                    || "-".into(),
                    |[lo, hi]| format!("[{}, {}]", sig_se(lo, e.std_err), sig_se(hi, e.std_err)),
                ),
                soilbin_model::unit_of(&e.name).to_string(),
                note.join("; "),
            ]);
        }
        out.push_str(&t.render());
    }
    out.push_str(
        "\nerror table: mean / worst relative error (|pred - meas| / |meas|; drawbar pull and rolling resistance relative to the load where |meas| < 5 % of the load)\n",
    );
    out.push_str(&error_table_text(rec));
    if !rec.efficiency_errors.is_empty() {
        out.push_str(
            "\ntractive efficiency: mean / worst absolute error in efficiency points (|eta_pred - eta_meas| x 100, eta = DP r (1 - s) / T; absolute, since eta is near zero at low slip)\n",
        );
        out.push_str(&efficiency_table_text(rec));
    }
    if !rec.sensitivity.is_empty() {
        let reece = rec
            .soils
            .iter()
            .any(|s| s.used.form() == soilbin_model::SoilForm::Reece);
        out.push_str(&format!(
            "\nsensitivity to soil-test error ({}, n; 90 % relative change):\n",
            if reece {
                "kc_prime, kphi_prime"
            } else {
                "kc, kphi"
            }
        ));
        let mut t = Table::new(&[
            ("state", Align::Left),
            ("quantity", Align::Left),
            ("mean", Align::Right),
            ("worst", Align::Right),
            ("dominant", Align::Left),
        ]);
        for x in &rec.sensitivity {
            t.row(vec![
                x.soil_state.to_string(),
                x.quantity.to_string(),
                pct(Some(x.rel_error_90)),
                pct(Some(x.worst_rel_error_90)),
                x.dominant.clone(),
            ]);
        }
        out.push_str(&t.render());
        let mut sources: Vec<String> = Vec::new();
        for x in &rec.sensitivity {
            let line = format!("  {}: {}", x.soil_state, x.error_source);
            if !x.error_source.is_empty() && !sources.contains(&line) {
                sources.push(line);
            }
        }
        if !sources.is_empty() {
            out.push_str("drawn from:\n");
            for l in sources {
                out.push_str(&l);
                out.push('\n');
            }
        }
    }
    for s in &run.runs.skipped {
        out.push_str(&format!("warning: {s}\n"));
    }
    for w in &rec.warnings {
        out.push_str(&format!("warning: {w}\n"));
    }
    out
}
