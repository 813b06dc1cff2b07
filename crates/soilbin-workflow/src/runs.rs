//! The catalog's data as the fit's plain data: one conversion, used by `fit`, `discover`,
//! `report`, `predict --catalog` and the demo, so they cannot disagree on which runs they use or
//! why one was left out.
//!
//! Every run goes through `TrialSummary::point_spec` → `PointSpec::resolve`, the model's one
//! rule from a table row to a wheel and an operating point. A run is left out, with its reason
//! ([`Skipped`]), when it has no measured slip or speed, no steady value at all, or an
//! operating point the model cannot take (a measured slip below 0: the wheel was pushed, not
//! driven); it is never silently dropped and never stops the command.

use soilbin_fit::{FitInput, PlateData, RunData, ShearData};
use soilbin_ingest::TrialSummary;
use soilbin_ingest::catalog::CatalogData;
use soilbin_model::fit_record::InputFile;

/// A run left out, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Skipped {
    pub trial_id: String,
    pub batch: String,
    /// Why, in words (e.g. "no measured slip or speed").
    pub reason: String,
}

impl std::fmt::Display for Skipped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "trial {} (batch {}): {}; left out",
            self.trial_id, self.batch, self.reason
        )
    }
}

/// The fit's input from a catalog, the runs left out with why, and which trial each run is.
#[derive(Debug, Clone)]
pub struct CatalogRuns {
    pub input: FitInput,
    pub skipped: Vec<Skipped>,
    /// For each run of `input.runs`, its index in the catalog data's `trials`.
    pub trial_index: Vec<usize>,
}

impl CatalogRuns {
    /// The catalog row of run `i` of `input.runs`.
    pub fn trial<'d>(&self, data: &'d CatalogData, i: usize) -> Option<&'d TrialSummary> {
        self.trial_index.get(i).and_then(|&k| data.trials.get(k))
    }
}

/// Convert what `CatalogReader::load` gave.
pub fn from_catalog(data: &CatalogData) -> CatalogRuns {
    let mut runs = Vec::new();
    let mut skipped = Vec::new();
    let mut trial_index = Vec::new();
    for (k, t) in data.trials.iter().enumerate() {
        let skip = |reason: String| Skipped {
            trial_id: t.trial_id.clone(),
            batch: t.batch.clone(),
            reason,
        };
        let Some(spec) = t.point_spec() else {
            skipped.push(skip("no measured slip or speed".into()));
            continue;
        };
        if t.sinkage_m.is_none() && t.drawbar_n.is_none() && t.torque_nm.is_none() {
            skipped.push(skip("no steady value".into()));
            continue;
        }
        let (state, wheel, point) = match spec.resolve() {
            Ok(v) => v,
            Err(e) => {
                skipped.push(skip(e.to_string()));
                continue;
            }
        };
        runs.push(RunData {
            trial_id: t.trial_id.clone(),
            // Replicates of one condition in different batches are still replicates: the key
            // has no batch in it, so grouped cross-validation and the bootstrap keep them together.
            condition: t.condition(),
            wheel_id: t.wheel.clone(),
            wheel,
            state,
            point,
            sinkage_m: t.sinkage_m,
            drawbar_n: t.drawbar_n,
            torque_nm: t.torque_nm,
        });
        trial_index.push(k);
    }
    let plate_tests = data
        .plate_tests
        .iter()
        .map(|p| PlateData {
            file: p.file.clone(),
            state: p.soil_state,
            plate_width_m: p.plate_width_m,
            sinkage_m: p.sinkage_m.clone(),
            pressure_pa: p.pressure_pa.clone(),
        })
        .collect();
    let shear_tests = data
        .shear_tests
        .iter()
        .map(|s| ShearData {
            file: s.file.clone(),
            state: s.soil_state,
            normal_stress_pa: s.normal_stress_pa,
            shear_disp_m: s.shear_disp_m.clone(),
            shear_stress_pa: s.shear_stress_pa.clone(),
        })
        .collect();
    CatalogRuns {
        input: FitInput {
            runs,
            plate_tests,
            shear_tests,
            given: data
                .soil_parameters
                .iter()
                .map(|(_, s, p)| (*s, *p))
                .collect(),
            batches: data.batches.iter().map(|b| b.name.clone()).collect(),
            densities: data
                .densities
                .iter()
                .map(|(_, s, rho)| (*s, *rho))
                .collect(),
            gravity_m_s2: measured_gravity(data),
        },
        skipped,
        trial_index,
    }
}

/// The gravity the selected runs were taken at (batch.toml's `gravity_m_s2`), when they all
/// share one: what a fit or discovery file records as the gravity its soil was measured at.
pub fn measured_gravity(data: &CatalogData) -> Option<f64> {
    let first = data.trials.first()?.gravity_m_s2;
    data.trials
        .iter()
        .all(|t| (t.gravity_m_s2 - first).abs() <= 1e-9 * first.abs())
        .then_some(first)
}

/// Every file of the selected batches, with its SHA-256 (sorted): what a fit or a discovery
/// records it was made from.
pub fn inputs_of(data: &CatalogData) -> Vec<InputFile> {
    let mut v: Vec<InputFile> = data
        .batches
        .iter()
        .flat_map(|b| {
            b.files.iter().map(|f| InputFile {
                batch: b.name.clone(),
                path: f.path.clone(),
                sha256: f.sha256.clone(),
            })
        })
        .collect();
    v.sort();
    v
}

/// Refuse a fit or discovery file (`path`, `what` = "the fit" or "the discovery") whose
/// recorded inputs are not the selection's files, naming the first file that differs. A file
/// without a record (written before soilbin recorded its inputs) is not checked.
pub fn same_inputs(
    path: &std::path::Path,
    what: &str,
    recorded: &[InputFile],
    data: &CatalogData,
) -> crate::Result<()> {
    if recorded.is_empty() {
        return Ok(());
    }
    let ours = inputs_of(data);
    let key = |f: &InputFile| (f.batch.clone(), f.path.clone());
    let theirs: std::collections::BTreeMap<_, _> =
        recorded.iter().map(|f| (key(f), &f.sha256)).collect();
    let mine: std::collections::BTreeMap<_, _> = ours.iter().map(|f| (key(f), &f.sha256)).collect();
    let first = |m: &std::collections::BTreeMap<(String, String), &String>,
                 o: &std::collections::BTreeMap<(String, String), &String>| {
        m.iter()
            .find(|(k, sha)| o.get(*k) != Some(*sha))
            .map(|(k, sha)| (k.clone(), (*sha).clone(), o.get(k).map(|s| (*s).clone())))
    };
    let why = if let Some(((batch, file), then, now)) = first(&theirs, &mine) {
        match now {
            Some(now) => format!(
                "{what} was made from {file} of batch {batch} with sha256 {then}; the catalog now holds sha256 {now}"
            ),
            None => format!(
                "{what} was made from {file} of batch {batch} (sha256 {then}), which the selection does not hold"
            ),
        }
    } else if let Some(((batch, file), now, _)) = first(&mine, &theirs) {
        format!(
            "the selection holds {file} of batch {batch} (sha256 {now}), which {what} was not made from"
        )
    } else {
        return Ok(());
    };
    Err(crate::WorkflowError::Invalid {
        path: path.to_path_buf(),
        what: format!("{why}: select the same batches (--batch) or run it again on this catalog"),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use std::path::Path;

    fn example() -> CatalogData {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/2011-06-loose");
        let batch = soilbin_ingest::read_batch(&dir).unwrap();
        CatalogData {
            trials: batch.trials,
            plate_tests: batch.plate_tests,
            shear_tests: batch.shear_tests,
            soil_parameters: Vec::new(),
            densities: Vec::new(),
            batches: Vec::new(),
        }
    }

    #[test]
    fn every_run_and_soil_test_is_converted() {
        let data = example();
        let out = from_catalog(&data);
        assert!(out.skipped.is_empty(), "{:?}", out.skipped);
        assert_eq!(out.input.runs.len(), data.trials.len());
        assert_eq!(out.input.plate_tests.len(), data.plate_tests.len());
        assert_eq!(out.input.shear_tests.len(), data.shear_tests.len());
        for (i, (r, t)) in out.input.runs.iter().zip(&data.trials).enumerate() {
            assert_eq!(r.trial_id, t.trial_id);
            assert_eq!(out.trial(&data, i).unwrap().trial_id, t.trial_id);
            assert_eq!(r.condition, t.condition());
            assert_eq!(Some(r.point.slip()), t.slip);
            assert_eq!(r.point.load_n(), t.load_n);
            assert_eq!(r.wheel.radius_m(), t.radius_m);
        }
    }

    #[test]
    fn a_pushed_wheel_and_a_run_without_values_are_left_out_with_the_reason() {
        let mut data = example();
        // A wheel at commanded slip 0 that the carriage pushes measures a slip below 0: the
        // model (0 <= s < 1) cannot take it, and the command must go on without it.
        data.trials[0].slip = Some(-0.01);
        let pushed = data.trials[0].trial_id.clone();
        data.trials[1].sinkage_m = None;
        data.trials[1].drawbar_n = None;
        data.trials[1].torque_nm = None;
        let empty = data.trials[1].trial_id.clone();
        let out = from_catalog(&data);
        assert_eq!(out.input.runs.len(), data.trials.len() - 2);
        assert!(
            out.input
                .runs
                .iter()
                .all(|r| r.trial_id != pushed && r.trial_id != empty)
        );
        // The index maps each kept run to its own row, past the two left out.
        for (i, r) in out.input.runs.iter().enumerate() {
            assert_eq!(out.trial(&data, i).unwrap().trial_id, r.trial_id);
        }
        assert_eq!(out.skipped.len(), 2, "{:?}", out.skipped);
        let (a, b) = (out.skipped[0].to_string(), out.skipped[1].to_string());
        assert!(a.contains(&pushed) && a.contains("slip"), "{a}");
        assert!(b.contains(&empty) && b.contains("no steady value"), "{b}");
    }
}
