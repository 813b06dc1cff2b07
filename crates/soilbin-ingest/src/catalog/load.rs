//! Reading a catalog back into the types of the reading half: [`CatalogData`] (trials as
//! [`TrialSummary`], plate and shear points grouped back into tests, soil parameters and the
//! manifest entries) and the samples of chosen runs as [`RunSamples`].

use super::error::CatalogError;
use super::manifest::BatchEntry;
use super::query::CatalogReader;
use super::tables::from_mm;
use crate::{PlateTest, RunSamples, ShearTest, SourceFormat, TrialSummary};
use polars_core::prelude::{Column, DataFrame};
use polars_io::SerReader;
use polars_io::parquet::read::ParquetReader;
use soilbin_model::{ShapeKind, SoilParams, SoilState};
use std::path::{Path, PathBuf};

/// What a fit, a discrepancy search or a report needs of a catalog, in the reading half's types.
#[derive(Debug, Clone, PartialEq)]
pub struct CatalogData {
    /// Every run of the selected batches (batches in name order, runs in file order).
    pub trials: Vec<TrialSummary>,
    /// Plate tests, one per plate file, points in file order.
    pub plate_tests: Vec<PlateTest>,
    /// Shear tests, one per shear file.
    pub shear_tests: Vec<ShearTest>,
    /// `[soil_parameters.<state>]` of each selected batch: (batch name, state, parameters).
    pub soil_parameters: Vec<(String, SoilState, SoilParams)>,
    /// `[soil_state.<state>] density_kg_m3` of each selected batch: (batch name, state, bulk
    /// density kg/m³).
    pub densities: Vec<(String, SoilState, f64)>,
    /// The manifest entries of the selected batches, in name order.
    pub batches: Vec<BatchEntry>,
}

/// The cells of one column, with the file it came from for messages.
struct Cells<'a> {
    df: &'a DataFrame,
    path: &'a Path,
}

impl Cells<'_> {
    fn col(&self, name: &str) -> Result<&Column, CatalogError> {
        self.df
            .column(name)
            .map_err(CatalogError::table("read", self.path))
    }

    fn f64s(&self, name: &str) -> Result<Vec<Option<f64>>, CatalogError> {
        let c = self.col(name)?;
        let ca = c.f64().map_err(CatalogError::table("read", self.path))?;
        Ok(ca.iter().collect())
    }

    fn f64s_required(&self, name: &str) -> Result<Vec<f64>, CatalogError> {
        self.f64s(name)?
            .into_iter()
            .enumerate()
            .map(|(row, v)| v.ok_or_else(|| self.bad(name, row, "null", "a number")))
            .collect()
    }

    fn strs(&self, name: &str) -> Result<Vec<Option<String>>, CatalogError> {
        let c = self.col(name)?;
        let ca = c.str().map_err(CatalogError::table("read", self.path))?;
        Ok(ca.iter().map(|v| v.map(String::from)).collect())
    }

    fn strs_required(&self, name: &str) -> Result<Vec<String>, CatalogError> {
        self.strs(name)?
            .into_iter()
            .enumerate()
            .map(|(row, v)| v.ok_or_else(|| self.bad(name, row, "null", "a string")))
            .collect()
    }

    fn counts(&self, name: &str) -> Result<Vec<u64>, CatalogError> {
        let c = self.col(name)?;
        let ca = c.i64().map_err(CatalogError::table("read", self.path))?;
        ca.iter()
            .enumerate()
            .map(|(row, v)| {
                v.and_then(|v| u64::try_from(v).ok())
                    .ok_or_else(|| self.bad(name, row, &format!("{v:?}"), "a count >= 0"))
            })
            .collect()
    }

    fn bools(&self, name: &str) -> Result<Vec<bool>, CatalogError> {
        let c = self.col(name)?;
        let ca = c.bool().map_err(CatalogError::table("read", self.path))?;
        Ok(ca.iter().map(|v| v.unwrap_or(false)).collect())
    }

    fn bad(&self, column: &str, row: usize, found: &str, expected: &str) -> CatalogError {
        CatalogError::BadCell {
            path: self.path.to_path_buf(),
            column: column.to_string(),
            row,
            found: found.to_string(),
            expected: expected.to_string(),
        }
    }
}

fn parse_state(
    cells: &Cells<'_>,
    column: &str,
    row: usize,
    s: &str,
) -> Result<SoilState, CatalogError> {
    s.parse()
        .map_err(|_| cells.bad(column, row, &format!("{s:?}"), "natural or loose"))
}

/// The trials of one batch's part, as the reading half produced them.
pub(crate) fn trials_from_frame(
    df: &DataFrame,
    batch: &str,
    path: &Path,
) -> Result<Vec<TrialSummary>, CatalogError> {
    let c = Cells { df, path };
    let trial_id = c.strs_required("trial_id")?;
    let wheel = c.strs_required("wheel")?;
    let shape = c.strs_required("shape")?;
    let radius = c.f64s_required("radius_m")?;
    let width = c.f64s_required("width_m")?;
    let edge = c.f64s_required("edge_radius_m")?;
    let lug_count: Vec<Option<i32>> = c
        .col("lug_count")?
        .i32()
        .map_err(CatalogError::table("read", path))?
        .iter()
        .collect();
    let lug_height = c.f64s_required("lug_height_m")?;
    let lug_thickness = c.f64s_required("lug_thickness_m")?;
    let state = c.strs_required("soil_state")?;
    let load = c.f64s_required("load_N")?;
    let opt = |n: &str| c.f64s(n);
    let (slip_set, speed_set, slip, speed) = (
        opt("slip_set")?,
        opt("speed_set_mm_s")?,
        opt("slip")?,
        opt("speed_mm_s")?,
    );
    let (sinkage, torque, drawbar, rr, eff) = (
        opt("sinkage_m")?,
        opt("torque_Nm")?,
        opt("drawbar_N")?,
        opt("rolling_resistance_N")?,
        opt("efficiency")?,
    );
    let (slip_std, speed_std, sinkage_std, torque_std, drawbar_std) = (
        opt("slip_std")?,
        opt("speed_std_mm_s")?,
        opt("sinkage_std_m")?,
        opt("torque_std_Nm")?,
        opt("drawbar_std_N")?,
    );
    let (static_sinkage, amp_z, amp_t, amp_d) = (
        opt("static_sinkage_m")?,
        opt("lug_amplitude_sinkage_m")?,
        opt("lug_amplitude_torque_Nm")?,
        opt("lug_amplitude_drawbar_N")?,
    );
    let (samples, dropped, spikes) = (
        c.counts("samples")?,
        c.counts("dropped_rows")?,
        c.counts("spikes_removed")?,
    );
    let (start, end) = (opt("steady_start_s")?, opt("steady_end_s")?);
    let format = c.strs_required("format")?;
    let file = c.strs_required("file")?;
    let date = c.strs("date")?;
    let gravity = c.f64s_required("gravity_m_s2")?;

    let mut out = Vec::with_capacity(df.height());
    for i in 0..df.height() {
        let shape_kind: ShapeKind = shape[i]
            .parse()
            .map_err(|_| c.bad("shape", i, &format!("{:?}", shape[i]), "cylinder or drum"))?;
        let fmt = SourceFormat::from_name(&format[i]).ok_or_else(|| {
            c.bad(
                "format",
                i,
                &format!("{:?}", format[i]),
                &soilbin_formats::names_in_words(SourceFormat::ALL),
            )
        })?;
        let lugs = lug_count[i]
            .and_then(|v| u32::try_from(v).ok())
            .ok_or_else(|| {
                c.bad(
                    "lug_count",
                    i,
                    &format!("{:?}", lug_count[i]),
                    "a count >= 0",
                )
            })?;
        out.push(TrialSummary {
            trial_id: trial_id[i].clone(),
            batch: batch.to_string(),
            wheel: wheel[i].clone(),
            shape: shape_kind,
            radius_m: radius[i],
            width_m: width[i],
            edge_radius_m: edge[i],
            lug_count: lugs,
            lug_height_m: lug_height[i],
            lug_thickness_m: lug_thickness[i],
            soil_state: parse_state(&c, "soil_state", i, &state[i])?,
            load_n: load[i],
            slip_set: slip_set[i],
            speed_set_m_s: speed_set[i].map(from_mm),
            slip: slip[i],
            speed_m_s: speed[i].map(from_mm),
            sinkage_m: sinkage[i],
            torque_nm: torque[i],
            drawbar_n: drawbar[i],
            rolling_resistance_n: rr[i],
            efficiency: eff[i],
            slip_std: slip_std[i],
            speed_std_m_s: speed_std[i].map(from_mm),
            sinkage_std_m: sinkage_std[i],
            torque_std_nm: torque_std[i],
            drawbar_std_n: drawbar_std[i],
            static_sinkage_m: static_sinkage[i],
            lug_amplitude_sinkage_m: amp_z[i],
            lug_amplitude_torque_nm: amp_t[i],
            lug_amplitude_drawbar_n: amp_d[i],
            samples: samples[i],
            dropped_rows: dropped[i],
            spikes_removed: spikes[i],
            steady_start_s: start[i],
            steady_end_s: end[i],
            format: fmt,
            file: file[i].clone(),
            date: date[i].clone(),
            gravity_m_s2: gravity[i],
        });
    }
    Ok(out)
}

/// Plate points grouped back into tests: consecutive rows of one file are one test.
fn plates_from_frame(df: &DataFrame, path: &Path) -> Result<Vec<PlateTest>, CatalogError> {
    let c = Cells { df, path };
    let file = c.strs_required("file")?;
    let state = c.strs_required("soil_state")?;
    let width = c.f64s_required("plate_width_m")?;
    let z = c.f64s_required("sinkage_m")?;
    let p = c.f64s_required("pressure_Pa")?;
    let mut out: Vec<PlateTest> = Vec::new();
    for i in 0..df.height() {
        match out.last_mut() {
            Some(t) if t.file == file[i] => {
                t.sinkage_m.push(z[i]);
                t.pressure_pa.push(p[i]);
            }
            _ => out.push(PlateTest {
                file: file[i].clone(),
                soil_state: parse_state(&c, "soil_state", i, &state[i])?,
                plate_width_m: width[i],
                sinkage_m: vec![z[i]],
                pressure_pa: vec![p[i]],
            }),
        }
    }
    Ok(out)
}

/// Shear points grouped back into tests: consecutive rows of one file are one test.
fn shears_from_frame(df: &DataFrame, path: &Path) -> Result<Vec<ShearTest>, CatalogError> {
    let c = Cells { df, path };
    let file = c.strs_required("file")?;
    let state = c.strs_required("soil_state")?;
    let sigma = c.f64s_required("normal_stress_Pa")?;
    let j = c.f64s_required("shear_disp_m")?;
    let tau = c.f64s_required("shear_stress_Pa")?;
    let mut out: Vec<ShearTest> = Vec::new();
    for i in 0..df.height() {
        match out.last_mut() {
            Some(t) if t.file == file[i] => {
                t.shear_disp_m.push(j[i]);
                t.shear_stress_pa.push(tau[i]);
            }
            _ => out.push(ShearTest {
                file: file[i].clone(),
                soil_state: parse_state(&c, "soil_state", i, &state[i])?,
                normal_stress_pa: sigma[i],
                shear_disp_m: vec![j[i]],
                shear_stress_pa: vec![tau[i]],
            }),
        }
    }
    Ok(out)
}

/// The samples part of one batch, split by run (rows of a run are consecutive).
fn samples_from_frame(
    df: &DataFrame,
    path: &Path,
    keep: &dyn Fn(&str) -> bool,
) -> Result<Vec<RunSamples>, CatalogError> {
    let c = Cells { df, path };
    let id = c.strs_required("trial_id")?;
    // The number columns that are never null: time_s .. wheel_speed_rad_s.
    let cols = &super::tables::SAMPLES_COLUMNS[1..9];
    let mut v: Vec<Vec<f64>> = Vec::with_capacity(cols.len());
    for name in cols {
        v.push(c.f64s_required(name)?);
    }
    // Slip is NaN where the wheel does not turn; a null there reads as NaN too.
    let slip: Vec<f64> = c
        .f64s("slip")?
        .into_iter()
        .map(|s| s.unwrap_or(f64::NAN))
        .collect();
    let spike = c.bools("spike")?;
    let mut out: Vec<RunSamples> = Vec::new();
    for i in 0..df.height() {
        if !keep(&id[i]) {
            continue;
        }
        if out.last().is_none_or(|r| r.trial_id != id[i]) {
            out.push(RunSamples {
                trial_id: id[i].clone(),
                ..RunSamples::default()
            });
        }
        if let Some(r) = out.last_mut() {
            r.time_s.push(v[0][i]);
            r.carriage_x_m.push(v[1][i]);
            r.sinkage_m.push(v[2][i]);
            r.wheel_angle_rad.push(v[3][i]);
            r.torque_nm.push(v[4][i]);
            r.drawbar_n.push(v[5][i]);
            r.carriage_speed_m_s.push(v[6][i]);
            r.wheel_speed_rad_s.push(v[7][i]);
            r.slip.push(slip[i]);
            r.spike.push(spike[i]);
        }
    }
    Ok(out)
}

impl CatalogReader {
    /// Reads one Parquet part listed by the manifest.
    pub(super) fn read_part(&self, rel: &str) -> Result<(DataFrame, PathBuf), CatalogError> {
        let path = self.root().join(rel);
        let file = std::fs::File::open(&path).map_err(CatalogError::io("open", &path))?;
        let df = ParquetReader::new(file)
            .finish()
            .map_err(CatalogError::table("read", &path))?;
        Ok((df, path))
    }

    /// The manifest entries of `batches` (all when empty), in name order; an unknown name is
    /// [`CatalogError::UnknownBatch`] listing the names the catalog holds.
    pub fn select(&self, batches: &[String]) -> Result<Vec<&BatchEntry>, CatalogError> {
        let m = self.manifest();
        if batches.is_empty() {
            return Ok(m.batches.iter().collect());
        }
        if let Some(unknown) = batches.iter().find(|b| m.batch(b).is_none()) {
            return Err(CatalogError::UnknownBatch {
                name: unknown.clone(),
                known: m.batches.iter().map(|b| b.name.clone()).collect(),
            });
        }
        Ok(m.batches
            .iter()
            .filter(|b| batches.contains(&b.name))
            .collect())
    }

    /// Trials, plate and shear tests, soil parameters and manifest entries of `batches` (all
    /// when empty). The samples stay on disk: see [`CatalogReader::samples`].
    pub fn load(&self, batches: &[String]) -> Result<CatalogData, CatalogError> {
        let mut data = CatalogData {
            trials: Vec::new(),
            plate_tests: Vec::new(),
            shear_tests: Vec::new(),
            soil_parameters: Vec::new(),
            densities: Vec::new(),
            batches: Vec::new(),
        };
        for b in self.select(batches)? {
            let (df, path) = self.read_part(&b.tables.trials.path)?;
            data.trials.extend(trials_from_frame(&df, &b.name, &path)?);
            let (df, path) = self.read_part(&b.tables.plate.path)?;
            data.plate_tests.extend(plates_from_frame(&df, &path)?);
            let (df, path) = self.read_part(&b.tables.shear.path)?;
            data.shear_tests.extend(shears_from_frame(&df, &path)?);
            for (state, p) in &b.soil_parameters {
                let s: SoilState = state.parse().map_err(|_| CatalogError::ManifestInvalid {
                    path: self.root().join(super::MANIFEST_FILE),
                    reason: format!(
                        "batch {:?}: soil_parameters key {state:?} is not natural or loose",
                        b.name
                    ),
                })?;
                data.soil_parameters.push((b.name.clone(), s, *p));
            }
            for (state, rho) in &b.density_kg_m3 {
                let s: SoilState = state.parse().map_err(|_| CatalogError::ManifestInvalid {
                    path: self.root().join(super::MANIFEST_FILE),
                    reason: format!(
                        "batch {:?}: density_kg_m3 key {state:?} is not natural or loose",
                        b.name
                    ),
                })?;
                data.densities.push((b.name.clone(), s, *rho));
            }
            data.batches.push(b.clone());
        }
        Ok(data)
    }

    /// The normalized samples of the runs `trial_ids`, in that order. Only the samples files of
    /// the batches holding them are read. An id no batch holds is
    /// [`CatalogError::UnknownTrial`]; an id several batches hold is
    /// [`CatalogError::AmbiguousTrial`]; a summary-table run has no samples
    /// ([`CatalogError::NoSamples`]).
    pub fn samples(&self, trial_ids: &[String]) -> Result<Vec<RunSamples>, CatalogError> {
        // Which batch holds each id: the trials parts are small.
        let mut holder: Vec<Option<(&BatchEntry, bool)>> = vec![None; trial_ids.len()];
        for b in &self.manifest().batches {
            let (df, path) = self.read_part(&b.tables.trials.path)?;
            let c = Cells {
                df: &df,
                path: &path,
            };
            let ids = c.strs_required("trial_id")?;
            let formats = c.strs_required("format")?;
            for (k, want) in trial_ids.iter().enumerate() {
                let Some(i) = ids.iter().position(|id| id == want) else {
                    continue;
                };
                if let Some((first, _)) = holder[k] {
                    return Err(CatalogError::AmbiguousTrial {
                        id: want.clone(),
                        batches: vec![first.name.clone(), b.name.clone()],
                    });
                }
                holder[k] = Some((b, formats[i] != SourceFormat::SummaryV1.as_str()));
            }
        }
        let mut needed: Vec<&BatchEntry> = Vec::new();
        for (k, h) in holder.iter().enumerate() {
            match h {
                None => {
                    return Err(CatalogError::UnknownTrial {
                        id: trial_ids[k].clone(),
                    });
                }
                Some((b, false)) => {
                    return Err(CatalogError::NoSamples {
                        id: trial_ids[k].clone(),
                        batch: b.name.clone(),
                    });
                }
                Some((b, true)) => {
                    if !needed.iter().any(|n| n.name == b.name) {
                        needed.push(b);
                    }
                }
            }
        }
        let mut found: Vec<(String, RunSamples)> = Vec::new();
        for b in needed {
            let (df, path) = self.read_part(&b.tables.samples.path)?;
            let keep = |id: &str| {
                trial_ids
                    .iter()
                    .zip(&holder)
                    .any(|(t, h)| t == id && h.is_some_and(|(hb, _)| hb.name == b.name))
            };
            for r in samples_from_frame(&df, &path, &keep)? {
                found.push((b.name.clone(), r));
            }
        }
        let mut out = Vec::with_capacity(trial_ids.len());
        for (k, id) in trial_ids.iter().enumerate() {
            let batch = holder[k].map(|(b, _)| b.name.as_str()).unwrap_or_default();
            let i = found
                .iter()
                .position(|(bn, r)| bn == batch && r.trial_id == *id)
                .ok_or_else(|| CatalogError::NoSamples {
                    id: id.clone(),
                    batch: batch.to_string(),
                })?;
            // An id asked for twice gets its samples twice.
            out.push(found[i].1.clone());
        }
        Ok(out)
    }
}

/// The trial ids of one trials part (`rel`, relative to the catalog `root`), in row order.
pub(crate) fn trial_ids_of_part(root: &Path, rel: &str) -> Result<Vec<String>, CatalogError> {
    let path = root.join(rel);
    let file = std::fs::File::open(&path).map_err(CatalogError::io("open", &path))?;
    let df = ParquetReader::new(file)
        .finish()
        .map_err(CatalogError::table("read", &path))?;
    Cells {
        df: &df,
        path: &path,
    }
    .strs_required("trial_id")
}
