//! `soilbin report --gravity G`: the fitted model's curves against slip at the gravity the runs
//! were taken at and at G, for the same mass, per wheel × soil state × nominal load (the curves'
//! one grouping, `report::load_groups`, over the measured slip range, `report::curve_slips`).
//! The models at G are `ModelFile::build_at_gravity`'s, the one conversion `soilbin predict
//! --gravity` uses; the correction factors, when the fit has them, are applied as predict
//! applies them.

use crate::report::{corrected_quantities, curve_slips, load_groups, quantities};
use soilbin_fit::RunData;
use soilbin_model::{Job, ModelFile, ModelSet, OperatingPoint, SoilState, solve_batch};
use soilbin_report::Quantities;
use soilbin_report::input::{GravityCurve, GravityStudy};
use std::collections::BTreeMap;

/// The study at gravity `target_m_s2`: `measured` and `target` are the fit file's models as
/// measured and at the target (`ModelFile::build_at_gravity`).
pub(crate) fn study(
    runs: &[RunData],
    file: &ModelFile,
    measured: &ModelSet,
    target: &ModelSet,
    target_m_s2: f64,
    from: &str,
) -> GravityStudy {
    let measured_m_s2 = file
        .measured_gravity_m_s2()
        .unwrap_or(soilbin_model::EARTH_GRAVITY_M_S2);
    let ratio = target_m_s2 / measured_m_s2;
    let mut groups: BTreeMap<(String, SoilState), Vec<&RunData>> = BTreeMap::new();
    for r in runs {
        groups
            .entry((r.wheel_id.clone(), r.state))
            .or_default()
            .push(r);
    }
    // (curve, the two gravities' points per slip), then one batch of solves.
    let mut curves: Vec<(GravityCurve, &RunData)> = Vec::new();
    let mut jobs = Vec::new();
    let mut slots: Vec<Option<usize>> = Vec::new();
    for ((wheel, state), rs) in &groups {
        let (Some(m_here), Some(m_there)) = (measured.get(*state), target.get(*state)) else {
            continue;
        };
        let slips = curve_slips(rs);
        for (level, speed, members) in load_groups(rs) {
            let Some(r0) = members.first().copied() else {
                continue;
            };
            let load_there = level.nominal_n * ratio;
            for (model, load) in [(m_here, level.nominal_n), (m_there, load_there)] {
                for &s in &slips {
                    match OperatingPoint::new(load, s, speed) {
                        Ok(point) => {
                            slots.push(Some(jobs.len()));
                            jobs.push(Job {
                                model,
                                wheel: r0.wheel,
                                point,
                            });
                        }
                        Err(_) => slots.push(None),
                    }
                }
            }
            curves.push((
                GravityCurve {
                    wheel: wheel.clone(),
                    soil_state: state.as_str().to_string(),
                    load_n: level.nominal_n,
                    load_at_target_n: load_there,
                    speed_m_s: speed,
                    slip: slips.clone(),
                    measured: Vec::new(),
                    target: Vec::new(),
                },
                r0,
            ));
        }
    }
    let solves = solve_batch(&jobs);
    let mut slot = slots.into_iter();
    let mut out = Vec::new();
    for (mut c, r0) in curves {
        for side in 0..2 {
            let values: Vec<Quantities> = (0..c.slip.len())
                .map(|_| {
                    let Some(Some(k)) = slot.next() else {
                        return Quantities::default();
                    };
                    let (Some(p), job) = (solves[k].converged(), &jobs[k]) else {
                        return Quantities::default();
                    };
                    match &file.corrections {
                        Some(cor) => corrected_quantities(cor, r0.state, &r0.wheel, &job.point, p),
                        None => quantities(p),
                    }
                })
                .collect();
            if side == 0 {
                c.measured = values;
            } else {
                c.target = values;
            }
        }
        out.push(c);
    }
    GravityStudy {
        measured_m_s2,
        target_m_s2,
        basis: format!(
            "Prediction at {}.",
            crate::predict::gravity_words(file, target_m_s2)
        ),
        model: match file.corrections {
            Some(_) => format!("corrected predictions of {from}"),
            None => format!("predictions of {from}"),
        },
        curves: out,
    }
}
