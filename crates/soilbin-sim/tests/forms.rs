//! Truth forms generate a hidden effect by another law than the model's candidate: each one
//! changes the steady values the way its law says (checked against a model solved here from the
//! law's own formula, not from the simulator's record), leaves unaffected runs byte-identical, and
//! is recorded in the truth file.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use soilbin_model::spec::{EffectsSpec, LugSpec};
use soilbin_model::{
    Effect, Effects, LugEffect, Model, OperatingPoint, ShapeKind, Soil, SoilParams, SpeedEffect,
    Stress, Wheel,
};
use soilbin_sim::{
    Campaign, LugForm, RunTruth, SimulatedBatch, SlipSinkageForm, SpeedForm, WheelShapeForm,
    simulate,
};

/// The smoke campaign with SC, LC, SD, LD wheels, natural soil, no effects.
fn base() -> Campaign {
    let mut c = campaign("smoke.toml");
    let sc = c.wheels[0].clone();
    let ld = c.wheels[1].clone();
    let mut lc = ld.clone();
    lc.id = "LC".into();
    lc.shape = ShapeKind::Cylinder;
    lc.edge_radius_m = None;
    let mut sd = ld.clone();
    sd.id = "SD".into();
    sd.lug_count = 0;
    sd.lug_height_m = 0.0;
    sd.lug_thickness_m = 0.0;
    c.wheels = vec![sc, lc, sd, ld];
    c.design.soil_states = Some(vec!["natural".into()]);
    c.design.slips = vec![0.0, 0.3, 0.6];
    c.design.speeds_mm_s = vec![25.0];
    c.variability.slip_sd = 0.0;
    c.variability.kphi_log_sd = 0.0;
    c.effects = EffectsSpec::default();
    c
}

const SEED: u64 = 91;

fn run<'a>(b: &'a SimulatedBatch, id: &str) -> &'a RunTruth {
    b.truth().runs.iter().find(|r| r.trial_id == id).unwrap()
}

fn same_log(a: &SimulatedBatch, b: &SimulatedBatch, id: &str) -> bool {
    let ra = run(a, id);
    a.file(&ra.file) == b.file(&ra.file)
}

fn wheel_of(c: &Campaign, id: &str) -> Wheel {
    c.wheels
        .iter()
        .find(|w| w.id == id)
        .unwrap()
        .wheel()
        .unwrap()
}

/// Solve the classical model with `soil` and `effects` at the run's operating point.
fn solve(c: &Campaign, r: &RunTruth, soil: SoilParams, effects: Effects, wheel: &Wheel) -> f64x3 {
    let m = Model::new(
        Soil::new(soil).unwrap(),
        Stress::new(c.stress).unwrap(),
        effects,
    )
    .unwrap();
    let p = OperatingPoint::new(r.load_n, r.slip, r.speed_mm_s / 1000.0).unwrap();
    let s = *m.solve(wheel, &p).converged().unwrap();
    (s.sinkage_m, s.drawbar_n, s.torque_nm)
}

#[allow(non_camel_case_types)]
type f64x3 = (f64, f64, f64);

fn truth_values(r: &RunTruth) -> f64x3 {
    (r.sinkage_m, r.drawbar_n, r.torque_nm)
}

#[test]
fn slip_sinkage_power_law_deepens_sinkage_as_s_squared() {
    let off = base();
    let mut on = base();
    on.truth_forms.slip_sinkage = Some(SlipSinkageForm::Power {
        coefficient: 0.8,
        exponent: 2.0,
    });
    let (a, b) = (simulate(&off, SEED).unwrap(), simulate(&on, SEED).unwrap());
    // At zero slip the law adds nothing: byte-identical logs.
    assert!(same_log(&a, &b, "N-SC-040-00-25-r1"));
    let soil = on.soil_states["natural"].parameters;
    let sc = wheel_of(&on, "SC");
    for (id, s) in [("N-SC-040-30-25-r1", 0.3), ("N-SC-040-60-25-r1", 0.6)] {
        let r = run(&b, id);
        // The steady values are those of n = n0 + 0.8·s², solved here.
        let expected = solve(
            &on,
            r,
            SoilParams {
                n: soil.n + 0.8 * s * s,
                ..soil
            },
            Effects::none(),
            &sc,
        );
        assert_eq!(truth_values(r), expected, "{id}");
        assert!(
            r.sinkage_m > run(&a, id).sinkage_m + 1e-3,
            "{id} sinks deeper"
        );
        assert_eq!(r.truth_form.as_ref().unwrap().n, soil.n + 0.8 * s * s);
    }
    // Not the candidate's law: a linear n1 matched at s = 0.6 overshoots at s = 0.3.
    let r = run(&b, "N-SC-040-30-25-r1");
    let linear = solve(
        &on,
        r,
        SoilParams {
            n: soil.n + 0.8 * 0.6 * 0.3,
            ..soil
        },
        Effects::none(),
        &sc,
    );
    assert!(
        linear.0 > r.sinkage_m + 5e-4,
        "{} vs {}",
        linear.0,
        r.sinkage_m
    );
    // The log carries it, far beyond the noise.
    let z_off = log_of(&a, "N-SC-040-60-25-r1").steady(2);
    let z_on = log_of(&b, "N-SC-040-60-25-r1").steady(2);
    assert!(z_on > z_off + 2e-3, "{z_on} vs {z_off}");
    // Recorded in the truth, and round-trips through TRUTH.json.
    assert_eq!(b.truth().truth_forms, on.truth_forms);
    assert!(b.truth().model.effects.slip_sinkage.is_none());
    let back: soilbin_sim::Truth = serde_json::from_str(&b.truth_json().unwrap()).unwrap();
    assert_eq!(&back, b.truth());
    assert!(b.truth_json().unwrap().contains("\"law\": \"power\""));
    assert!(a.truth().runs.iter().all(|r| r.truth_form.is_none()));
    assert!(!a.truth_json().unwrap().contains("truth_form"));
}

#[test]
fn saturating_lug_law_mobilizes_thrust_with_slip_on_lugged_wheels_only() {
    let off = base();
    let mut on = base();
    on.truth_forms.lug = Some(LugForm::Saturating {
        gain: 0.9,
        height_scale_m: 0.005,
        thrust: 0.6,
        slip_scale: 0.2,
    });
    let (a, b) = (simulate(&off, SEED).unwrap(), simulate(&on, SEED).unwrap());
    for id in ["N-SC-040-60-25-r1", "N-SD-040-30-25-r1"] {
        assert!(same_log(&a, &b, id), "{id}: smooth wheels are unaffected");
    }
    let soil = on.soil_states["natural"].parameters;
    let lc = wheel_of(&on, "LC");
    let h: f64 = 0.01;
    let lambda = 0.9 * 0.005 * (1.0 - (-h / 0.005).exp()) / h;
    let mut gains = Vec::new();
    for (id, s) in [("N-LC-040-30-25-r1", 0.3), ("N-LC-040-60-25-r1", 0.6)] {
        let r = run(&b, id);
        let kappa = 0.6 * (1.0 - (-s / 0.2f64).exp());
        let lug = Effect::Lug(LugEffect::new(lambda, kappa).unwrap());
        let expected = solve(&on, r, soil, Effects::new([lug]).unwrap(), &lc);
        let got = truth_values(r);
        assert!((got.1 - expected.1).abs() < 1e-9 && (got.0 - expected.0).abs() < 1e-12);
        let rec = r.truth_form.as_ref().unwrap().effects.lug.unwrap();
        assert!((rec.thrust - kappa).abs() < 1e-15 && (rec.lambda - lambda).abs() < 1e-15);
        gains.push(r.drawbar_n - run(&a, id).drawbar_n);
    }
    // More thrust at higher slip, well above the drawbar noise.
    assert!(gains[0] > 1.0 && gains[1] > gains[0], "{gains:?}");
    // At zero slip no thrust is mobilized (only the radius grows).
    let r0 = run(&b, "N-LC-040-00-25-r1");
    assert_eq!(
        r0.truth_form.as_ref().unwrap().effects.lug.unwrap().thrust,
        0.0
    );
}

#[test]
fn effective_width_law_makes_drums_sink_deeper_and_leaves_cylinders() {
    let off = base();
    let mut on = base();
    on.truth_forms.wheel_shape = Some(WheelShapeForm::EffectiveWidth {
        width_fraction: 0.7,
    });
    let (a, b) = (simulate(&off, SEED).unwrap(), simulate(&on, SEED).unwrap());
    assert!(same_log(&a, &b, "N-SC-040-30-25-r1"));
    assert!(same_log(&a, &b, "N-LC-040-60-25-r1"));
    let soil = on.soil_states["natural"].parameters;
    let narrow = Wheel::cylinder(0.15, 0.11 * 0.7).unwrap();
    let r = run(&b, "N-SD-040-30-25-r1");
    assert_eq!(
        truth_values(r),
        solve(&on, r, soil, Effects::none(), &narrow)
    );
    assert!(r.sinkage_m > run(&a, "N-SD-040-30-25-r1").sinkage_m + 1e-3);
    let rec = r.truth_form.as_ref().unwrap();
    assert_eq!((rec.width_m, rec.shape), (0.11 * 0.7, ShapeKind::Cylinder));
    // The pre-roll of the narrower contact is deeper too.
    assert!(r.static_sinkage_m > run(&a, "N-SD-040-30-25-r1").static_sinkage_m);
}

#[test]
fn speed_power_law_scales_shear_strength_as_a_power_of_speed() {
    let mut off = base();
    off.design.speeds_mm_s = vec![10.0, 40.0];
    off.design.slips = vec![0.3];
    off.design.wheels = Some(vec!["SC".into()]);
    let mut on = off.clone();
    on.truth_forms.speed = Some(SpeedForm::Power {
        exponent: 0.15,
        v_ref_mm_s: 20.0,
    });
    let (a, b) = (simulate(&off, SEED).unwrap(), simulate(&on, SEED).unwrap());
    let soil = on.soil_states["natural"].parameters;
    let sc = wheel_of(&on, "SC");
    for (id, v) in [("N-SC-040-30-10-r1", 0.010), ("N-SC-040-30-40-r1", 0.040)] {
        let r = run(&b, id);
        let rec = r.truth_form.as_ref().unwrap().effects.speed.unwrap();
        let e = SpeedEffect::new(rec.alpha, rec.v_ref_mm_s / 1000.0).unwrap();
        // The run's rate factor is the power law's, not a logarithm with one α.
        assert!((e.factor(v) - (v / 0.020f64).powf(0.15)).abs() < 1e-12);
        let expected = solve(&on, r, soil, Effects::new([Effect::Speed(e)]).unwrap(), &sc);
        assert_eq!(truth_values(r), expected);
    }
    let fast = "N-SC-040-30-40-r1";
    let slow = "N-SC-040-30-10-r1";
    assert!(run(&b, fast).drawbar_n > run(&a, fast).drawbar_n + 0.5);
    assert!(run(&b, slow).drawbar_n < run(&a, slow).drawbar_n - 0.5);
}

#[test]
fn truth_forms_are_read_from_toml_and_refused_with_the_key() {
    let text = std::fs::read_to_string(campaign_path("smoke.toml")).unwrap();
    let with = |extra: &str| Campaign::from_toml_str(&format!("{text}\n{extra}\n"));
    let c = with(
        "[truth_forms.wheel_shape]\nlaw = \"effective_width\"\nwidth_fraction = 0.8\n[truth_forms.speed]\nlaw = \"power\"\nexponent = 0.05\nv_ref_mm_s = 25.0",
    )
    .unwrap();
    assert_eq!(
        c.truth_forms.speed,
        Some(SpeedForm::Power {
            exponent: 0.05,
            v_ref_mm_s: 25.0
        })
    );
    // smoke.toml has [effects.slip_sinkage] and [effects.lug]: one law per effect.
    let e = with("[truth_forms.slip_sinkage]\nlaw = \"power\"\ncoefficient = 0.5\nexponent = 2.0")
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "campaign: truth_forms.slip_sinkage = given is out of range: expected no [effects.slip_sinkage] beside it: one law per effect"
    );
    let mut no_effects = base();
    no_effects.effects.lug = Some(LugSpec {
        lambda: 0.5,
        thrust: 0.3,
    });
    no_effects.truth_forms.lug = Some(LugForm::Saturating {
        gain: 0.5,
        height_scale_m: 0.01,
        thrust: 0.3,
        slip_scale: 0.2,
    });
    assert_eq!(
        no_effects.validate().unwrap_err().to_string(),
        "campaign: truth_forms.lug = given is out of range: expected no [effects.lug] beside it: one law per effect"
    );
    // A soil state's own effects are one law too, and the refusal names them.
    let mut own = no_effects.clone();
    own.effects.lug = None;
    own.soil_states.get_mut("natural").unwrap().effects = Some(soilbin_model::spec::EffectsSpec {
        lug: Some(LugSpec {
            lambda: 0.5,
            thrust: 0.3,
        }),
        ..Default::default()
    });
    assert_eq!(
        own.validate().unwrap_err().to_string(),
        "campaign: truth_forms.lug = given is out of range: expected no [soil_states.natural.effects.lug] beside it: one law per effect"
    );
    let mut steep = base();
    steep.truth_forms.slip_sinkage = Some(SlipSinkageForm::Power {
        coefficient: 1.8,
        exponent: 2.0,
    });
    assert_eq!(
        steep.validate().unwrap_err().to_string(),
        "campaign: truth_forms.slip_sinkage.coefficient = 1.8 is out of range: expected 0 <= coefficient and n0 + coefficient <= 2.5 for every soil state"
    );
    let e = with("[truth_forms.lug]\nlaw = \"cubic\"\ngain = 0.5").unwrap_err();
    assert!(e.to_string().contains("unknown variant `cubic`"), "{e}");
    let e = with(
        "[truth_forms.wheel_shape]\nlaw = \"effective_width\"\nwidth_fraction = 0.7\nextra = 1",
    )
    .unwrap_err();
    assert!(e.to_string().contains("unknown field `extra`"), "{e}");
}
