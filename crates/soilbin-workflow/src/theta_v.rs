//! The report's θv analysis: every run at its measured sinkage, the model curves against slip
//! and the slip of the smallest contact margin θ1 − θv per wheel × soil state × load × speed,
//! all from `soilbin_model`'s one solver ([`Model::drawbar_split`],
//! [`Model::min_contact_margin`]).

use crate::report::{curve_slips, load_groups};
use soilbin_fit::RunData;
use soilbin_model::{MARGIN_SLIP_TOLERANCE, Model, OperatingPoint, SoilState};
use soilbin_report::{MarginMinimumRow, ThetaVCurve, ThetaVRun, ThetaVStudy};
use std::collections::BTreeMap;

/// The speed levels of a load level's runs: the load levels' rule (`soilbin_report::load_levels`:
/// a new level where a speed exceeds the one below it by more than 10 %) applied to the speeds
/// in mm/s, so 15, 25 and 35 mm/s are three levels and a carriage that wanders by a few
/// percent is one. (nominal speed m/s, runs), in increasing speed.
fn speed_groups<'a>(rs: &[&'a RunData]) -> Vec<(f64, Vec<&'a RunData>)> {
    let mm_s = |r: &RunData| r.point.speed_m_s() * 1000.0;
    let levels = soilbin_report::load_levels(rs.iter().map(|r| mm_s(r)));
    levels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let members = rs
                .iter()
                .copied()
                .filter(|r| soilbin_report::level_of(&levels, mm_s(r)) == Some(i))
                .collect();
            (l.nominal_n / 1000.0, members)
        })
        .collect()
}

/// The θv analysis with `models` (one per soil state; `model` says which in words): runs
/// without a measured sinkage have no row; a wheel × soil state whose state has no model has
/// no curves and no minima. None when no run has a model.
pub(crate) fn study(
    runs: &[RunData],
    models: &BTreeMap<SoilState, Model>,
    model: String,
) -> Option<ThetaVStudy> {
    let rows: Vec<ThetaVRun> = runs
        .iter()
        .filter_map(|r| {
            let z = r.sinkage_m.filter(|z| z.is_finite() && *z > 0.0)?;
            let m = models.get(&r.state)?;
            let split = m.drawbar_split(&r.wheel, &r.point, z);
            Some(ThetaVRun {
                trial_id: r.trial_id.clone(),
                wheel: r.wheel_id.clone(),
                soil_state: r.state.as_str().to_string(),
                load_n: r.point.load_n(),
                speed_m_s: r.point.speed_m_s(),
                slip: r.point.slip(),
                sinkage_m: z,
                theta_v_rad: split.theta_v_rad,
                entry_angle_rad: split.entry_angle_rad,
                exit_angle_rad: split.exit_angle_rad,
                theta_v_in_contact: split.theta_v_in_contact,
                drawbar_above_n: split.drawbar_above_n,
                drawbar_below_n: split.drawbar_below_n,
            })
        })
        .collect();
    let mut groups: BTreeMap<(String, SoilState), Vec<&RunData>> = BTreeMap::new();
    for r in runs {
        groups
            .entry((r.wheel_id.clone(), r.state))
            .or_default()
            .push(r);
    }
    let mut curves = Vec::new();
    let mut minima = Vec::new();
    for ((wheel_id, state), rs) in &groups {
        let Some(m) = models.get(state) else {
            continue;
        };
        let slips = curve_slips(rs);
        let (lo, hi) = (slips[0], slips[slips.len() - 1]);
        for (level, speed, members) in load_groups(rs) {
            let Some(r0) = members.first() else { continue };
            let load = level.nominal_n;
            let at: Vec<_> = slips
                .iter()
                .map(|&s| {
                    OperatingPoint::new(load, s, speed)
                        .ok()
                        .and_then(|p| m.theta_v_at(&r0.wheel, &p))
                })
                .collect();
            curves.push(ThetaVCurve {
                wheel: wheel_id.clone(),
                soil_state: state.as_str().to_string(),
                load_n: load,
                speed_m_s: speed,
                slip: slips.clone(),
                theta_v_rad: slips
                    .iter()
                    .map(|&s| soilbin_model::bekker::theta_v_rad(s))
                    .collect(),
                entry_angle_rad: at.iter().map(|c| c.map(|c| c.entry_angle_rad)).collect(),
                exit_angle_rad: at.iter().map(|c| c.map(|c| c.exit_angle_rad)).collect(),
                drawbar_above_n: at.iter().map(|c| c.map(|c| c.drawbar_above_n)).collect(),
                drawbar_below_n: at.iter().map(|c| c.map(|c| c.drawbar_below_n)).collect(),
                drawbar_n: at.iter().map(|c| c.map(|c| c.drawbar_n())).collect(),
            });
            for (speed, at_speed) in speed_groups(&members) {
                let found = m.min_contact_margin(&r0.wheel, load, speed, &slips).ok();
                minima.push(MarginMinimumRow {
                    wheel: wheel_id.clone(),
                    soil_state: state.as_str().to_string(),
                    load_n: load,
                    speed_m_s: speed,
                    runs: at_speed.len(),
                    slip_lo: lo,
                    slip_hi: hi,
                    slip: found.map(|f| f.slip),
                    margin_rad: found.map(|f| f.margin_rad),
                    theta_v_rad: found.map(|f| f.theta_v_rad),
                    entry_angle_rad: found.map(|f| f.entry_angle_rad),
                    at_range_end: found.is_some_and(|f| f.at_range_end),
                    exit_slip: found.and_then(|f| f.exit_slip),
                });
            }
        }
    }
    if rows.is_empty() && curves.is_empty() {
        return None;
    }
    Some(ThetaVStudy {
        model,
        method: format!(
            "the margin θ1 − θv of the solved sinkage at the curves' {} slips over the measured \
             slip range of each wheel × soil state, the smallest refined by golden-section search \
             between its two neighbours to {MARGIN_SLIP_TOLERANCE:e} in slip; a smallest margin \
             at the first or last slip is reported there, flagged as at the end of the range \
             (the curve's minimum may lie beyond the measured slips)",
            crate::report::CURVE_SLIPS
        ),
        runs: rows,
        curves,
        minima,
    })
}
