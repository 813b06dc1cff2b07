//! soilbin-sim: synthetic soil-bin batches in the laboratory's formats.
//!
//! [`Campaign`] (CAMPAIGN.toml) gives the truth (soils per state, stress, effects by id), the
//! wheels, the design and the signal; [`simulate`] turns it into a [`SimulatedBatch`]: batch.toml,
//! trial logs in `jlu-daq-v1` and `generic-v1`, plate and shear tests, exactly as FORMATS.md
//! describes them, plus the hidden [`Truth`]. Every steady value comes from
//! [`soilbin_model::Model::solve`]; plate and shear curves from [`soilbin_model::Soil`].
//!
//! Determinism: every run and soil test draws from its own stream of a self-contained
//! xoshiro256** generator ([`soilbin_model::rng`]), keyed by the seed and the position in the batch, so the same
//! campaign and seed give byte-identical files whatever the number of threads.
//!
//! ## The signal of a run
//! With t the time, t0 the pre-roll, v the carriage speed, s the actual slip and r the rim radius:
//! - pre-roll (t ≤ t0): nothing moves; the sinkage is the model's static sinkage z0 of the run's soil
//!   (`Model::static_sinkage`: the wheel standing still, symmetric contact, no shear);
//! - then x = v·(t − t0), θ = ω·(t − t0) with ω = v / (r(1 − s));
//! - transient: q(x) = q0 + (q∞ − q0)·(1 − e^(−x/L)) for sinkage (q0 = z0), torque and drawbar
//!   pull (q0 = 0), with q∞ the model's steady value;
//! - lugged wheels add A·(1 − e^(−x/L))·cos(N·θ − φ) per channel (period 2π/N of wheel angle);
//! - then Gaussian noise per channel, isolated spikes, and dropped cells written empty.

mod campaign;
mod error;
mod folder;
mod forms;
mod plan;
mod run;
mod truth;
mod write;

pub use campaign::{
    Campaign, ChannelNoise, Design, DesignTrial, Dropouts, LugOscillation, PlateTests, ShearTests,
    SignalSpec, SoilStateSpec, SpeedPlan, SpikeChannel, SpikeFloor, Spikes, Variability,
};
pub use error::{FormError, RunFailure, SimError, TruthModelError};
pub use forms::{LugForm, SlipSinkageForm, SpeedForm, TruthForms, WheelShapeForm};
pub use truth::{PlateTruth, RunTruth, RunTruthForm, ShearTruth, Truth};

use campaign::{plate_file, replicate_file, shear_file};
use rayon::prelude::*;
use soilbin_model::Soil;
use soilbin_model::rng::Rng;
use std::path::Path;

/// Stream domains: which kind of draw a stream of [`Rng::stream`] is for.
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub(crate) enum Domain {
    /// Run-to-run soil variability and rig error (actual slip and speed) of one run.
    RunSetup = 1,
    /// Sensor noise of one run.
    RunNoise = 2,
    /// Spikes, dropouts and the BOM of one run.
    RunDefects = 3,
    /// One plate test.
    Plate = 4,
    /// One shear test.
    Shear = 5,
    /// The soil one plate or shear test sees (`test_variability`).
    TestSoil = 6,
}

impl Domain {
    /// The stream of this domain for item `index` (a run, plate or shear test) under `seed`.
    pub(crate) fn stream(self, seed: u64, index: u64) -> Rng {
        Rng::stream(seed, self as u64, index)
    }
}

/// One file of a batch: its path relative to the batch folder (`/`-separated) and its bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BatchFile {
    /// Path inside the batch folder, e.g. `batch.toml`, `plate/natural-b30.csv`.
    pub path: String,
    /// The file's bytes.
    pub contents: Vec<u8>,
}

/// A simulated batch in memory: the files a laboratory would deliver, and the hidden truth.
#[derive(Debug, Clone)]
pub struct SimulatedBatch {
    files: Vec<BatchFile>,
    truth: Truth,
}

impl SimulatedBatch {
    /// The batch's files: batch.toml first, then the trial logs in run order, then plate and
    /// shear tests.
    pub fn files(&self) -> &[BatchFile] {
        &self.files
    }

    /// The file at `path` (relative to the batch folder), if the batch has it.
    pub fn file(&self, path: &str) -> Option<&BatchFile> {
        self.files.iter().find(|f| f.path == path)
    }

    /// The hidden truth.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// The truth as pretty JSON (TRUTH.json), with a final newline.
    pub fn truth_json(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string_pretty(&self.truth).map(|s| s + "\n")
    }

    /// Total size of the batch's files, bytes.
    pub fn size_bytes(&self) -> usize {
        self.files.iter().map(|f| f.contents.len()).sum()
    }

    /// Write the batch into `dir`, which must not exist or be empty (a batch is delivered as a
    /// whole: nothing is mixed with an earlier batch). The files are written into a fresh hidden
    /// folder beside `dir` first, batch.toml last, and synced to disk with their folders. A `dir`
    /// that does not exist is then that folder, renamed into place as the last step; into an
    /// existing empty one (`.`, say, or a link to a folder) its entries are moved, batch.toml
    /// last, or, on a failure, not at all. So an interrupted write never leaves a folder that
    /// reads as a delivered batch.
    pub fn write(&self, dir: &Path) -> Result<(), SimError> {
        folder::write_batch_folder(&self.files, dir)
    }
}

/// Simulate a campaign with a seed.
///
/// Runs are simulated in parallel (rayon); each draws from its own random stream, so the result
/// does not depend on the number of threads.
pub fn simulate(campaign: &Campaign, seed: u64) -> Result<SimulatedBatch, SimError> {
    let plan = campaign.plan()?;
    let runs: Vec<run::SimulatedRun> = plan
        .runs
        .par_iter()
        .map(|r| run::simulate_run(campaign, &plan, r, seed))
        .collect::<Result<_, _>>()?;

    let mut plate_files = Vec::new();
    let mut plate_truth = Vec::new();
    let mut shear_files = Vec::new();
    let mut shear_truth = Vec::new();
    let mut test_index = 0u64;
    for (&state, soil) in &plan.soils {
        let Some(spec) = campaign.soil_states.get(state.as_str()) else {
            continue;
        };
        // Each test's soil: its own draw of the test-to-test spread (a stream of its own, so
        // the readings' noise streams do not move when the spread is switched on).
        let test_soil = |index: u64| -> Result<Soil, SimError> {
            let params = campaign
                .test_variability
                .draw(soil.params(), &mut Domain::TestSoil.stream(seed, index));
            Soil::new(params).map_err(|source| SimError::Model {
                key: format!("soil_states.{state}.parameters with test_variability"),
                source,
            })
        };
        if let Some(pt) = &spec.plate_tests {
            for &b in &pt.widths_m {
                for k in 1..=pt.replicates.max(1) {
                    test_index += 1;
                    let soil = test_soil(test_index)?;
                    let mut rng = Domain::Plate.stream(seed, test_index);
                    let n = pt.points as usize;
                    let points: Vec<(f64, f64)> = (0..n)
                        .map(|i| {
                            let z = pt.sinkage_min_m
                                + (pt.sinkage_max_m - pt.sinkage_min_m) * i as f64 / (n - 1) as f64;
                            let p = soil.bekker_pressure_pa(b, z)
                                * (1.0 + pt.noise_rel * rng.normal_unpaired());
                            (z, p)
                        })
                        .collect();
                    let file = replicate_file(&plate_file(state, b), k);
                    plate_files.push(BatchFile {
                        path: file.clone(),
                        contents: write::plate_csv(&points).into_bytes(),
                    });
                    plate_truth.push(PlateTruth {
                        file,
                        soil_state: state.as_str().into(),
                        plate_width_m: b,
                        soil: soil.params(),
                    });
                }
            }
        }
        if let Some(st) = &spec.shear_tests {
            for &sigma in &st.normal_stresses_pa {
                for k in 1..=st.replicates.max(1) {
                    test_index += 1;
                    let soil = test_soil(test_index)?;
                    let mut rng = Domain::Shear.stream(seed, test_index);
                    let n = st.points as usize;
                    // Mohr-Coulomb strength: the Janosi-Hanamoto curve at full displacement.
                    let strength = soil.shear_stress_pa(sigma, f64::INFINITY);
                    let points: Vec<(f64, f64)> = (0..n)
                        .map(|i| {
                            let j = st.disp_max_m * i as f64 / (n - 1) as f64;
                            let tau = soil.shear_stress_pa(sigma, j)
                                + st.noise_rel * strength * rng.normal_unpaired();
                            (j, tau)
                        })
                        .collect();
                    let file = replicate_file(&shear_file(state, sigma), k);
                    shear_files.push(BatchFile {
                        path: file.clone(),
                        contents: write::shear_csv(&points).into_bytes(),
                    });
                    shear_truth.push(ShearTruth {
                        file,
                        soil_state: state.as_str().into(),
                        normal_stress_pa: sigma,
                        soil: soil.params(),
                    });
                }
            }
        }
    }

    let run_truth: Vec<RunTruth> = runs.iter().map(|r| r.truth.clone()).collect();
    let manifest = write::batch_toml(campaign, &run_truth, &plate_truth, &shear_truth);
    let mut files = Vec::with_capacity(runs.len() + plate_files.len() + shear_files.len() + 1);
    files.push(BatchFile {
        path: "batch.toml".into(),
        contents: manifest.into_bytes(),
    });
    files.extend(runs.into_iter().map(|r| BatchFile {
        path: r.truth.file,
        contents: r.bytes,
    }));
    files.extend(plate_files);
    files.extend(shear_files);
    Ok(SimulatedBatch {
        files,
        truth: Truth {
            campaign: campaign.campaign.clone(),
            seed,
            model: plan.model_file,
            truth_forms: campaign.truth_forms,
            runs: run_truth,
            plate_tests: plate_truth,
            shear_tests: shear_truth,
        },
    })
}

/// JSON Schemas of the files this crate reads or writes: (file name in schemas/, schema).
pub fn json_schemas() -> Vec<(&'static str, schemars::Schema)> {
    vec![
        ("campaign.schema.json", schemars::schema_for!(Campaign)),
        ("truth.schema.json", schemars::schema_for!(Truth)),
    ]
}
