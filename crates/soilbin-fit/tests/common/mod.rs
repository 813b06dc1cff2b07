//! Helpers shared by the fit crate's integration tests.
#![allow(clippy::unwrap_used, dead_code)]

use soilbin_fit::soiltests::{PlateData, ShearData};
use soilbin_sim::SimulatedBatch;

/// The two columns of a simulated soil-test CSV file.
pub fn csv(batch: &SimulatedBatch, path: &str) -> (Vec<f64>, Vec<f64>) {
    let text = String::from_utf8(batch.file(path).unwrap().contents.clone()).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let (a, b) = l.split_once(',').unwrap();
            (a.parse::<f64>().unwrap(), b.parse::<f64>().unwrap())
        })
        .unzip()
}

/// The batch's plate and shear tests as the fit reads them, from the batch's files.
pub fn soil_tests(batch: &SimulatedBatch) -> (Vec<PlateData>, Vec<ShearData>) {
    let t = batch.truth();
    let plates = t
        .plate_tests
        .iter()
        .map(|p| {
            let (z, pr) = csv(batch, &p.file);
            PlateData {
                file: p.file.clone(),
                state: p.soil_state.parse().unwrap(),
                plate_width_m: p.plate_width_m,
                sinkage_m: z,
                pressure_pa: pr,
            }
        })
        .collect();
    let shears = t
        .shear_tests
        .iter()
        .map(|s| {
            let (j, tau) = csv(batch, &s.file);
            ShearData {
                file: s.file.clone(),
                state: s.soil_state.parse().unwrap(),
                normal_stress_pa: s.normal_stress_pa,
                shear_disp_m: j,
                shear_stress_pa: tau,
            }
        })
        .collect();
    (plates, shears)
}
