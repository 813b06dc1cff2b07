//! Where `speed` starts: the fit and the discovery use the model crate's one rule
//! (`EffectId::start_effect`, v_ref at the runs' median carriage speed), so on a design whose
//! speeds are far from 10 mm/s they agree, and a hidden speed law whose reference is at the
//! data's centre (40 mm/s) leaves no shear-strength offset unexplained.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use soilbin_discover::{Options, Quantity, discover};
use soilbin_fit::{EffectsChoice, FitInput, FitOptions, fit_all};
use soilbin_model::spec::SpeedSpec;
use soilbin_model::{Design, Effect, EffectId, Model, SoilState};

fn speed_of(m: &Model) -> Option<(f64, f64)> {
    m.effects().list().into_iter().find_map(|e| match e {
        Effect::Speed(s) => Some((s.alpha(), s.v_ref_m_s())),
        _ => None,
    })
}

#[test]
fn a_hidden_speed_law_at_40_mm_s_is_named_with_nothing_left_and_fit_and_discovery_agree() {
    let alpha = 0.15;
    // Speeds 20, 40, 80 mm/s: the slowest is twice the old fixed 10 mm/s reference.
    let mut c = small(&["SC", "LC"], &[20.0, 40.0, 80.0]);
    c.effects.speed = Some(SpeedSpec {
        alpha,
        v_ref_mm_s: 40.0,
    });
    let seed = 47;
    let runs = data(&c, seed);
    let design = Design::of(runs.iter().map(|r| (&r.wheel, &r.point)));
    let median = design.median_speed_m_s.unwrap();
    // The median of the measured speeds is the 40 mm/s level (within the rig's speed scatter).
    assert!((median - 0.04).abs() < 0.002, "median {median} m/s");

    let out = discover(
        &runs,
        &start_models(&c),
        &Options {
            seed,
            ..Options::default()
        },
        &|_| {},
    )
    .unwrap();
    let d = &out.report;
    assert_eq!(d.named_effects, ["speed"], "{:?}", d.rounds);
    assert!(
        d.final_stage.gap.combined <= 0.5 * d.baseline.gap.combined,
        "gap {} -> {}",
        d.baseline.gap.combined,
        d.final_stage.gap.combined
    );
    // No torque structure above the where-statement thresholds remains.
    let torque: Vec<&str> = d
        .unexplained
        .iter()
        .chain(&d.final_stage.where_statements)
        .filter(|s| s.quantity == Quantity::Torque && s.significant)
        .map(|s| s.text.as_str())
        .collect();
    assert!(torque.is_empty(), "torque structure left: {torque:?}");

    // The fit of the same runs with `speed` starts (and keeps) the same reference.
    let given = c
        .soil_states
        .iter()
        .map(|(k, s)| (k.parse::<SoilState>().unwrap(), s.parameters))
        .collect();
    let fit = fit_all(
        &FitInput {
            runs: runs.clone(),
            plate_tests: Vec::new(),
            shear_tests: Vec::new(),
            given,
            batches: vec![c.campaign.clone()],
            densities: Vec::new(),
            gravity_m_s2: None,
        },
        &FitOptions {
            effects: EffectsChoice::List(vec![EffectId::Speed]),
            corrections: false,
            ..FitOptions::default()
        },
    )
    .unwrap();
    for (state, m) in &out.final_models.0 {
        let (a_d, v_d) = speed_of(m).unwrap();
        let (a_f, v_f) = speed_of(fit.fitted.get(*state).unwrap()).unwrap();
        assert_eq!(v_d, median, "{state}: discovery v_ref");
        assert_eq!(v_f, v_d, "{state}: fit and discovery v_ref");
        // With the reference where the truth has it, both recover α (within 25 %).
        for a in [a_d, a_f] {
            assert!((a - alpha).abs() < 0.25 * alpha, "{state}: alpha {a}");
        }
    }
}
