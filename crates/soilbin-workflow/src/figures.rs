//! The one conversion from a discovery to the report crate's figure input, used by `soilbin
//! discover` (its SVGs) and by `soilbin report` (its discovery section), so that a figure of one
//! name is one figure: residuals in the quantity's own unit (mm, N, N·m), against the covariate
//! that exposed the effect, matched to the catalog's runs by trial id.

use soilbin_discover::{Covariate, Discovery, Quantity, RunData, RunResidual};
use soilbin_model::{ShapeKind, SoilState};
use std::collections::BTreeMap;

fn covariate_axis(c: Covariate) -> &'static str {
    match c {
        Covariate::Slip => "slip (-)",
        Covariate::Load => "load (N)",
        Covariate::Speed => "carriage speed (mm/s)",
        Covariate::SoilState => "soil state (0 natural, 1 loose)",
        Covariate::Wheel => "wheel (index)",
        Covariate::Shape => "shape (0 cylinder, 1 drum)",
        Covariate::Crown => "edge radius / radius (-)",
        Covariate::LugCount => "lug count (-)",
        Covariate::LugHeight => "lug height (mm)",
    }
}

/// (axis label, factor from the scaled residual to the quantity's unit).
fn residual_axis(q: Quantity, d: &Discovery) -> (&'static str, f64) {
    match q {
        Quantity::Sinkage => ("sinkage residual (mm)", d.scales.sinkage_m * 1e3),
        Quantity::Drawbar => ("drawbar-pull residual (N)", d.scales.drawbar_n),
        Quantity::Torque | Quantity::RollingResistance => {
            ("torque residual (N·m)", d.scales.torque_nm)
        }
    }
}

/// The number a covariate has on a run, for the residual figures.
fn covariate_number(c: Covariate, r: &RunData, wheels: &[String]) -> f64 {
    match c {
        Covariate::SoilState => f64::from(u8::from(r.state == SoilState::Loose)),
        Covariate::Wheel => wheels.iter().position(|w| *w == r.wheel_id).unwrap_or(0) as f64,
        Covariate::Shape => f64::from(u8::from(r.wheel.shape() == ShapeKind::Drum)),
        _ => c.number(r).unwrap_or(f64::NAN),
    }
}

/// The report crate's discovery figures: the held-out gap per step and, per step, the
/// residuals against the covariate that exposed the effect, before and after. `runs` are the
/// catalog's runs (matched to the residual rows by trial id; rows without a run are left out).
pub fn discovery_figures(d: &Discovery, runs: &[RunData]) -> soilbin_report::Discovery {
    let mut steps = vec![soilbin_report::DiscoveryStep {
        label: "classical".into(),
        gap: d.baseline.gap.combined,
        accepted: true,
    }];
    for st in &d.steps {
        steps.push(soilbin_report::DiscoveryStep {
            label: format!("+ {}", st.effect),
            gap: st.evidence.gap_after.combined,
            accepted: true,
        });
    }
    let mut wheels: Vec<String> = runs.iter().map(|r| r.wheel_id.clone()).collect();
    wheels.sort();
    wheels.dedup();
    let by_id: BTreeMap<&str, &RunData> = runs.iter().map(|r| (r.trial_id.as_str(), r)).collect();
    let index = |rows: &[RunResidual]| -> BTreeMap<String, RunResidual> {
        rows.iter()
            .map(|r| (r.trial_id.clone(), r.clone()))
            .collect()
    };
    let mut residuals = Vec::new();
    let mut before = index(&d.baseline.residuals);
    for st in &d.steps {
        let after = index(&st.residuals);
        if let Some(e) = &st.exposed_by {
            let (label, factor) = residual_axis(e.quantity, d);
            let (mut x, mut b, mut a) = (Vec::new(), Vec::new(), Vec::new());
            for (id, rb) in &before {
                let (Some(run), Some(ra)) = (by_id.get(id.as_str()), after.get(id)) else {
                    continue;
                };
                if let (Some(vb), Some(va)) = (rb.get(e.quantity), ra.get(e.quantity)) {
                    x.push(covariate_number(e.covariate, run, &wheels));
                    b.push(vb * factor);
                    a.push(va * factor);
                }
            }
            residuals.push(soilbin_report::EffectResiduals {
                effect: st.effect.clone(),
                covariate: covariate_axis(e.covariate).into(),
                quantity: label.into(),
                x,
                before: b,
                after: a,
            });
        }
        before = after;
    }
    soilbin_report::Discovery { steps, residuals }
}
