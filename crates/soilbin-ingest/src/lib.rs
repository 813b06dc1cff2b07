//! soilbin-ingest: the laboratory's batches into a catalog.
//!
//! Two halves meet at [`IngestedBatch`]:
//! - reading (`batch`, `formats`, `steady`): a batch folder → validated, normalized, SI tables,
//!   one [`TrialSummary`] per run, with every raw file hashed;
//! - the catalog (`catalog`): an [`IngestedBatch`] → hive-partitioned Parquet, committed whole.

pub mod batch;
pub mod batch_name;
pub mod batch_toml;
#[cfg(feature = "catalog")]
pub mod catalog;
pub mod duplicates;
mod error;
pub mod formats;
pub mod fuzz;
mod in_order;
pub mod plausible;
pub mod run_check;
pub mod steady;
mod sync_ahead;

pub use batch::read_batch;
pub use error::IngestError;
pub use in_order::{WorkerPanicked, Workers, in_order};
pub use sync_ahead::{SyncAhead, Unsynced};

#[cfg(test)]
mod read_tests;

use soilbin_model::spec::PointSpec;
use soilbin_model::{ShapeKind, SoilParams, SoilState, WheelSpec};
use std::path::PathBuf;

/// One raw file of a batch as delivered (provenance).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawFile {
    /// Path relative to the batch folder, with `/` separators (e.g. `plate/natural-b30.csv`).
    pub path: String,
    /// Size in bytes.
    pub size_bytes: u64,
    /// SHA-256 of the content, lowercase hex.
    pub sha256: String,
}

/// The source format of a run: the formats and their tables are soilbin-formats'.
pub use soilbin_formats::SourceFormat;

/// One run's steady values and the covariates a fit or a discrepancy search needs.
///
/// Logged runs have every measured field; summary-table runs carry what the table gives
/// (`None` where a quantity was not reported) and no sample statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSummary {
    pub trial_id: String,
    pub batch: String,
    pub wheel: String,
    pub shape: ShapeKind,
    pub radius_m: f64,
    pub width_m: f64,
    pub edge_radius_m: f64,
    pub lug_count: u32,
    pub lug_height_m: f64,
    pub lug_thickness_m: f64,
    pub soil_state: SoilState,
    pub load_n: f64,
    /// Commanded slip (None for summary rows, which give only the measured slip).
    pub slip_set: Option<f64>,
    /// Commanded carriage speed, m/s (None for summary rows). The catalog column is
    /// `speed_set_mm_s`: mm/s only at the table edge.
    pub speed_set_m_s: Option<f64>,
    /// Measured slip over the steady window, s = 1 − v/(rω).
    pub slip: Option<f64>,
    /// Measured carriage speed over the steady window, m/s (catalog column `speed_mm_s`).
    pub speed_m_s: Option<f64>,
    pub sinkage_m: Option<f64>,
    pub torque_nm: Option<f64>,
    pub drawbar_n: Option<f64>,
    /// T/r − DP, N.
    pub rolling_resistance_n: Option<f64>,
    /// DP·r(1 − s)/T.
    pub efficiency: Option<f64>,
    /// Standard deviations over the steady window.
    pub slip_std: Option<f64>,
    /// m/s (catalog column `speed_std_mm_s`).
    pub speed_std_m_s: Option<f64>,
    pub sinkage_std_m: Option<f64>,
    pub torque_std_nm: Option<f64>,
    pub drawbar_std_n: Option<f64>,
    /// Mean sinkage over the stationary pre-roll, m.
    pub static_sinkage_m: Option<f64>,
    /// Amplitude of the lug-passing oscillation (lugged wheels), per channel.
    pub lug_amplitude_sinkage_m: Option<f64>,
    pub lug_amplitude_torque_nm: Option<f64>,
    pub lug_amplitude_drawbar_n: Option<f64>,
    /// Rows kept after dropping rows with empty cells.
    pub samples: u64,
    /// Rows with an empty cell (data loss), left out.
    pub dropped_rows: u64,
    /// Isolated spikes removed by the robust filter.
    pub spikes_removed: u64,
    /// Steady window, s from the start of logging.
    pub steady_start_s: Option<f64>,
    pub steady_end_s: Option<f64>,
    pub format: SourceFormat,
    /// File the run came from, relative to the batch folder.
    pub file: String,
    /// Test date (YYYY-MM-DD) where the source gives it.
    pub date: Option<String>,
    pub gravity_m_s2: f64,
}

impl TrialSummary {
    /// The run as an operating point of the model: its wheel, soil state, load, and its
    /// measured slip and carriage speed (what the wheel really ran at). `None` when the run has
    /// no measured slip or speed (summary rows may omit them).
    pub fn point_spec(&self) -> Option<PointSpec> {
        Some(PointSpec {
            wheel: WheelSpec {
                id: self.wheel.clone(),
                name: None,
                shape: self.shape,
                radius_m: self.radius_m,
                width_m: self.width_m,
                edge_radius_m: Some(self.edge_radius_m),
                lug_count: self.lug_count,
                lug_height_m: self.lug_height_m,
                lug_thickness_m: self.lug_thickness_m,
            },
            soil_state: self.soil_state.as_str().to_string(),
            load_n: self.load_n,
            slip: self.slip?,
            speed_m_s: self.speed_m_s?,
        })
    }

    /// The condition key for grouped cross-validation and bootstrap: the same wheel, soil
    /// state, load, commanded slip and commanded speed. Replicates share it; runs of summary
    /// tables, which give no commanded values, are keyed by their measured slip and speed.
    ///
    /// Form: `LC|natural|load_N=60|slip=0.1|speed_mm_s=15` (numbers to 6 significant digits).
    pub fn condition(&self) -> String {
        let g = |v: Option<f64>| v.map_or_else(|| String::from("-"), sig6);
        format!(
            "{}|{}|load_N={}|slip={}|speed_mm_s={}",
            self.wheel,
            self.soil_state,
            sig6(self.load_n),
            g(self.slip_set.or(self.slip)),
            g(self.speed_set_m_s.or(self.speed_m_s).map(|v| v * 1e3)),
        )
    }
}

/// `v` to 6 significant digits, without trailing zeros (60 → "60", 0.1 → "0.1").
fn sig6(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let r: f64 = format!("{v:.5e}").parse().unwrap_or(v);
    format!("{r}")
}

/// One logged run normalized to SI, rows with empty cells removed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunSamples {
    pub trial_id: String,
    pub time_s: Vec<f64>,
    pub carriage_x_m: Vec<f64>,
    pub sinkage_m: Vec<f64>,
    pub wheel_angle_rad: Vec<f64>,
    pub torque_nm: Vec<f64>,
    pub drawbar_n: Vec<f64>,
    /// Derived: carriage speed, m/s.
    pub carriage_speed_m_s: Vec<f64>,
    /// Derived: wheel angular speed, rad/s.
    pub wheel_speed_rad_s: Vec<f64>,
    /// Derived: instantaneous slip 1 − v/(rω) (NaN where the wheel does not turn).
    pub slip: Vec<f64>,
    /// Whether the robust filter replaced a spike in any channel of this row.
    pub spike: Vec<bool>,
}

/// One plate (pressure-sinkage) test.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateTest {
    pub file: String,
    pub soil_state: SoilState,
    pub plate_width_m: f64,
    pub sinkage_m: Vec<f64>,
    pub pressure_pa: Vec<f64>,
}

/// One shear test at one normal stress.
#[derive(Debug, Clone, PartialEq)]
pub struct ShearTest {
    pub file: String,
    pub soil_state: SoilState,
    pub normal_stress_pa: f64,
    pub shear_disp_m: Vec<f64>,
    pub shear_stress_pa: Vec<f64>,
}

/// A batch read, validated and normalized: everything the catalog stores.
#[derive(Debug, Clone, PartialEq)]
pub struct IngestedBatch {
    /// `batch` of batch.toml.
    pub name: String,
    /// The folder it was read from.
    pub source_dir: PathBuf,
    /// `soil` of batch.toml (simulant name).
    pub soil: String,
    pub gravity_m_s2: f64,
    /// batch.toml and every file it lists, in manifest order.
    pub files: Vec<RawFile>,
    pub trials: Vec<TrialSummary>,
    pub samples: Vec<RunSamples>,
    pub plate_tests: Vec<PlateTest>,
    pub shear_tests: Vec<ShearTest>,
    /// `[soil_parameters.*]` of batch.toml.
    pub soil_parameters: Vec<(SoilState, SoilParams)>,
    /// `[soil_state.<state>] density_kg_m3` of batch.toml: (state, bulk density kg/m³).
    pub soil_densities: Vec<(SoilState, f64)>,
}

/// The rated vertical load of the laboratory's rig, N. A run above it is accepted (other rigs
/// exist) with an [`IngestWarning`].
pub const RATED_LOAD_N: f64 = 100.0;

/// Something about an accepted batch worth telling its user.
#[derive(Debug, Clone, PartialEq)]
pub enum IngestWarning {
    /// A run's load is above [`RATED_LOAD_N`].
    LoadAboveRated {
        trial_id: String,
        file: String,
        load_n: f64,
    },
    /// A run's measured slip is below 0 (the wheel was pushed): stored as measured, but it is
    /// no operating point (0 ≤ s < 1), so fit, discover and report leave it out.
    NegativeSlip {
        trial_id: String,
        file: String,
        slip: f64,
    },
    /// A run's measured slip is more than [`run_check::SLIP_TOLERANCE`] from the commanded one
    /// and no wheel-angle unit explains it (that would refuse the run): stored as measured.
    SlipFarFromCommanded {
        trial_id: String,
        file: String,
        slip: f64,
        slip_set: f64,
    },
}

impl std::fmt::Display for IngestWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IngestWarning::LoadAboveRated {
                trial_id,
                file,
                load_n,
            } => write!(
                f,
                "{file}: trial {trial_id:?}: load_N = {load_n} is above the rig's rated {RATED_LOAD_N} N (accepted; check the load if this batch is from the light-load rig)"
            ),
            IngestWarning::NegativeSlip {
                trial_id,
                file,
                slip,
            } => write!(
                f,
                "{file}: trial {trial_id:?}: measured slip {slip:.4} < 0: the wheel was pushed; fit, discover and report leave it out"
            ),
            IngestWarning::SlipFarFromCommanded {
                trial_id,
                file,
                slip,
                slip_set,
            } => write!(
                f,
                "{file}: trial {trial_id:?}: measured slip {slip:.3} is {:.3} from the commanded {slip_set:.3} (more than {}; no wheel-angle unit explains it): stored as measured; check the rig's slip control",
                (slip - slip_set).abs(),
                run_check::SLIP_TOLERANCE
            ),
        }
    }
}

impl IngestedBatch {
    /// What is worth a warning in this accepted batch, in run order.
    pub fn warnings(&self) -> Vec<IngestWarning> {
        let mut out = Vec::new();
        for t in &self.trials {
            if t.load_n > RATED_LOAD_N {
                out.push(IngestWarning::LoadAboveRated {
                    trial_id: t.trial_id.clone(),
                    file: t.file.clone(),
                    load_n: t.load_n,
                });
            }
            if let Some(slip) = t.slip.filter(|&s| s < 0.0) {
                out.push(IngestWarning::NegativeSlip {
                    trial_id: t.trial_id.clone(),
                    file: t.file.clone(),
                    slip,
                });
            }
            if let (Some(slip), Some(slip_set)) = (t.slip, t.slip_set)
                && (slip - slip_set).abs() > run_check::SLIP_TOLERANCE
            {
                out.push(IngestWarning::SlipFarFromCommanded {
                    trial_id: t.trial_id.clone(),
                    file: t.file.clone(),
                    slip,
                    slip_set,
                });
            }
        }
        out
    }
}

/// JSON Schemas of the files this crate reads or writes: (file name in schemas/, schema).
pub fn json_schemas() -> Vec<(&'static str, schemars::Schema)> {
    #[cfg(feature = "catalog")]
    return vec![
        ("catalog-manifest.schema.json", catalog::manifest_schema()),
        ("trials.schema.json", catalog::tables::trials_json_schema()),
    ];
    #[cfg(not(feature = "catalog"))]
    return Vec::new();
}
