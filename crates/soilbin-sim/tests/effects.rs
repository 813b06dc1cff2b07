//! Each effect id changes the simulated data the way its physics says: batches simulated with
//! and without the effect on the same seed (same soil draws, same noise) are compared, reading
//! the steady values back from the logs.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use soilbin_model::spec::{EffectsSpec, LugSpec, SlipSinkageSpec, SpeedSpec, WheelShapeSpec};
use soilbin_sim::{Campaign, SimulatedBatch, simulate};

/// The smoke campaign with SC, LC, SD, LD wheels (same centre radius and width), natural soil,
/// no effects.
fn base() -> Campaign {
    let mut c = campaign("smoke.toml");
    let sc = c.wheels[0].clone();
    let ld = c.wheels[1].clone();
    let mut lc = ld.clone();
    lc.id = "LC".into();
    lc.name = Some("lugged cylinder".into());
    lc.shape = soilbin_model::ShapeKind::Cylinder;
    lc.edge_radius_m = None;
    let mut sd = ld.clone();
    sd.id = "SD".into();
    sd.name = Some("smooth drum".into());
    sd.lug_count = 0;
    sd.lug_height_m = 0.0;
    sd.lug_thickness_m = 0.0;
    c.wheels = vec![sc, lc, sd, ld];
    c.design.soil_states = Some(vec!["natural".into()]);
    c.design.slips = vec![0.0, 0.6];
    c.design.speeds_mm_s = vec![25.0];
    c.variability.slip_sd = 0.0;
    c.variability.kphi_log_sd = 0.0;
    c.effects = EffectsSpec::default();
    c
}

fn steady(b: &SimulatedBatch, id: &str, col: usize) -> f64 {
    log_of(b, id).steady(col)
}

fn same_log(a: &SimulatedBatch, b: &SimulatedBatch, id: &str) -> bool {
    let ra = a.truth().runs.iter().find(|r| r.trial_id == id).unwrap();
    a.file(&ra.file) == b.file(&ra.file)
}

const SEED: u64 = 77;

#[test]
fn slip_sinkage_raises_sinkage_at_high_slip_only() {
    let off = base();
    let mut on = base();
    on.effects.slip_sinkage = Some(SlipSinkageSpec { n1: 0.4 });
    let (a, b) = (simulate(&off, SEED).unwrap(), simulate(&on, SEED).unwrap());
    // At zero slip the exponent is n0: the logs are byte-identical.
    assert!(same_log(&a, &b, "N-SC-040-00-25-r1"));
    // At 60 % slip the exponent grows to n0 + 0.6·n1 and the wheel sinks deeper, far beyond noise.
    let (z_off, z_on) = (
        steady(&a, "N-SC-040-60-25-r1", 2),
        steady(&b, "N-SC-040-60-25-r1", 2),
    );
    assert!(z_on > z_off + 2e-3, "sinkage {z_on} vs {z_off}");
}

#[test]
fn lugs_raise_drawbar_pull_of_lugged_wheels_only() {
    let off = base();
    let mut on = base();
    on.effects.lug = Some(LugSpec {
        lambda: 0.5,
        thrust: 0.3,
    });
    let (a, b) = (simulate(&off, SEED).unwrap(), simulate(&on, SEED).unwrap());
    for id in [
        "N-SC-040-60-25-r1",
        "N-SD-040-60-25-r1",
        "N-SC-040-00-25-r1",
    ] {
        assert!(same_log(&a, &b, id), "{id}: a smooth wheel is unaffected");
    }
    for id in ["N-LC-040-60-25-r1", "N-LD-040-60-25-r1"] {
        let (d_off, d_on) = (steady(&a, id, 5), steady(&b, id, 5));
        assert!(d_on > d_off + 1.0, "{id}: drawbar {d_on} vs {d_off}");
    }
    // Without the effect a lugged cylinder pulls like the smooth one (the lugs only oscillate).
    let (lc, sc) = (
        steady(&a, "N-LC-040-60-25-r1", 5),
        steady(&a, "N-SC-040-60-25-r1", 5),
    );
    assert!((lc - sc).abs() < 0.3, "{lc} vs {sc}");
}

#[test]
fn a_drum_sinks_deeper_than_a_cylinder_with_wheel_shape() {
    let off = base();
    let mut on = base();
    on.effects.wheel_shape = Some(WheelShapeSpec {
        crown_exponent: 2.0,
        crown_depth: 1.0,
    });
    let (a, b) = (simulate(&off, SEED).unwrap(), simulate(&on, SEED).unwrap());
    for slip in ["00", "60"] {
        let sd = format!("N-SD-040-{slip}-25-r1");
        let sc = format!("N-SC-040-{slip}-25-r1");
        assert!(same_log(&a, &b, &sc), "a cylinder is unaffected");
        let (drum_on, cyl_on) = (steady(&b, &sd, 2), steady(&b, &sc, 2));
        assert!(
            drum_on > cyl_on + 1e-3,
            "slip {slip}: drum {drum_on} vs cylinder {cyl_on}"
        );
        // Without the effect the drum is treated as a cylinder of its centre radius.
        let (drum_off, cyl_off) = (steady(&a, &sd, 2), steady(&a, &sc, 2));
        assert!((drum_off - cyl_off).abs() < 3e-4, "{drum_off} vs {cyl_off}");
    }
}

#[test]
fn speed_changes_thrust_with_the_carriage_speed() {
    let mut off = base();
    off.design.speeds_mm_s = vec![10.0, 40.0];
    off.design.slips = vec![0.3];
    off.design.wheels = Some(vec!["SC".into()]);
    let mut on = off.clone();
    on.effects.speed = Some(SpeedSpec {
        alpha: 0.1,
        v_ref_mm_s: 20.0,
    });
    let (a, b) = (simulate(&off, SEED).unwrap(), simulate(&on, SEED).unwrap());
    // Faster than v_ref: stronger soil, more drawbar pull and torque; slower: less.
    let fast = "N-SC-040-30-40-r1";
    let slow = "N-SC-040-30-10-r1";
    assert!(steady(&b, fast, 5) > steady(&a, fast, 5) + 0.5);
    assert!(steady(&b, fast, 4) > steady(&a, fast, 4) + 0.05);
    assert!(steady(&b, slow, 5) < steady(&a, slow, 5) - 0.5);
    // Without the effect speed hardly matters; with it the fast run pulls clearly more.
    let gap_off = steady(&a, fast, 5) - steady(&a, slow, 5);
    let gap_on = steady(&b, fast, 5) - steady(&b, slow, 5);
    assert!(gap_off.abs() < 0.3 && gap_on > 1.0, "{gap_off} {gap_on}");
}

#[test]
fn truth_records_the_effects_and_each_runs_steady_values() {
    let mut on = base();
    on.effects.slip_sinkage = Some(SlipSinkageSpec { n1: 0.4 });
    let b = simulate(&on, SEED).unwrap();
    let t = b.truth();
    assert_eq!(t.model.effects, on.effects);
    assert_eq!(t.seed, SEED);
    // The truth's steady values are the model's: re-solve one run.
    let r = &t.runs[1];
    let set = t.model.build().unwrap();
    let m = set.get(soilbin_model::SoilState::Natural).unwrap();
    let wheel = soilbin_model::Wheel::cylinder(0.15, 0.11).unwrap();
    let p = soilbin_model::OperatingPoint::new(r.load_n, r.slip, r.speed_mm_s / 1000.0).unwrap();
    let pred = *m.solve(&wheel, &p).converged().unwrap();
    assert_eq!(r.wheel, "SC");
    assert_eq!((pred.sinkage_m, pred.drawbar_n), (r.sinkage_m, r.drawbar_n));
}

/// A soil state's own `effects` replace the campaign's for that state's runs only: its runs are
/// those of a campaign with the state's effects everywhere, the other state's runs those of the
/// campaign's own; the truth model file says so in `states.<state>.effects`, and simulating
/// from that file (`--model`) gives the same batch.
#[test]
fn a_soil_states_own_effects_apply_to_its_runs_only() {
    let mut both = base();
    both.design.soil_states = None;
    let mut off = both.clone();
    off.effects = EffectsSpec::default();
    let mut on = both.clone();
    on.effects.slip_sinkage = Some(SlipSinkageSpec { n1: 0.6 });
    // The campaign's effects: none; loose soil's own: n1 = 0.6.
    let mut split = off.clone();
    split.soil_states.get_mut("loose").unwrap().effects = Some(on.effects);
    let [a, b, s] = [&off, &on, &split].map(|c| simulate(c, SEED).unwrap());
    for id in ["N-SC-040-60-25-r1", "N-LD-040-60-25-r1"] {
        assert!(
            same_log(&s, &a, id),
            "{id}: natural keeps the campaign's effects"
        );
        assert!(!same_log(&s, &b, id), "{id}");
    }
    for id in ["L-SC-040-60-25-r1", "L-LD-040-60-25-r1"] {
        assert!(same_log(&s, &b, id), "{id}: loose takes its own effects");
        assert!(!same_log(&s, &a, id), "{id}");
    }
    let truth = &s.truth().model;
    assert!(truth.effects.slip_sinkage.is_none());
    assert_eq!(
        truth.states["loose"].effects.unwrap().slip_sinkage,
        Some(SlipSinkageSpec { n1: 0.6 })
    );
    assert!(!truth.states.contains_key("natural"));
    round_trips(&s, &off);
}

/// A soil state's own `stress` replaces the campaign's for its runs only, and comes back
/// through the truth model file (`states.<state>.stress`) and `--model`.
#[test]
fn a_soil_states_own_stress_applies_to_its_runs_only() {
    let mut both = base();
    both.design.soil_states = None;
    let mut moved = both.clone();
    moved.stress.a0 = 0.2;
    let mut split = both.clone();
    split.soil_states.get_mut("loose").unwrap().stress = Some(moved.stress);
    let [a, b, s] = [&both, &moved, &split].map(|c| simulate(c, SEED).unwrap());
    for id in ["N-SC-040-60-25-r1", "N-LD-040-60-25-r1"] {
        assert!(
            same_log(&s, &a, id),
            "{id}: natural keeps the campaign's stress"
        );
    }
    for id in ["L-SC-040-60-25-r1", "L-LD-040-60-25-r1"] {
        assert!(same_log(&s, &b, id), "{id}: loose takes its own");
        assert!(!same_log(&s, &a, id), "{id}");
    }
    let truth = &s.truth().model;
    assert_eq!(truth.states["loose"].stress, Some(moved.stress));
    round_trips(&s, &both);
}

/// `campaign` simulated from `batch`'s truth model file (`--model`) gives `batch`'s logs,
/// byte for byte.
fn round_trips(batch: &SimulatedBatch, campaign: &Campaign) {
    let again = simulate(&campaign.with_model(&batch.truth().model).unwrap(), SEED).unwrap();
    for r in &batch.truth().runs {
        assert_eq!(again.file(&r.file), batch.file(&r.file), "{}", r.trial_id);
    }
}
