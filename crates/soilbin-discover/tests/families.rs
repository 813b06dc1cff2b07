//! The discovery on designs like real laboratories', simulated with truth forms unlike the
//! candidates' laws (the simulator's `truth_forms`): small batches with replicates, dead-weight
//! loads that scatter ±10 % from run to run, no torque column, slips up to 0.9, given soil
//! parameters off by a stated amount (n ± 0.2, kphi × 0.5 or × 2), a lug count that is a
//! placeholder. Each family runs over 20 seeds and holds these rates, stated here and checked:
//!
//! - the hidden effect is named in at least 18 of 20 seeds (in a family too small to decide,
//!   named or `insufficient_data` in at least 18 of 20);
//! - a physical effect that is not hidden is named in at most 1 of 20 seeds;
//! - an effect whose covariate the design does not vary is never named, and its outcome is
//!   `not_identifiable`.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use rayon::prelude::*;
use soilbin_discover::{Discovery, Options, Outcome, RunData, StateModels, discover};
use soilbin_model::{
    Lugs, Model, ShapeKind, Soil, SoilParams, SoilState, Stress, StressParams, Wheel,
};
use soilbin_sim::{Campaign, LugForm, SlipSinkageForm, WheelShapeForm, simulate};

const SEEDS: std::ops::Range<u64> = 1..21;

/// How a family's batch departs from a designed experiment.
struct Family {
    name: &'static str,
    campaign: Campaign,
    /// Whether torque was kept.
    torque: bool,
    /// Given soil parameters off the truth (else the soil tests' nominal values).
    soil_off: bool,
    /// The lug count the batch states for lugged wheels (the truth has 16).
    lug_count: Option<u32>,
    /// The hidden effect whose rate is checked, if any.
    hidden: Option<&'static str>,
    /// Other effects hidden too (naming them is not spurious).
    also: &'static [&'static str],
    /// Whether `insufficient_data` counts as holding for the hidden effect.
    small: bool,
    /// Effects whose covariate the design does not vary.
    unvaried: &'static [&'static str],
}

fn base(wheels: &[&str], slips: &[f64], loads: &[f64], replicates: u32) -> Campaign {
    let mut c = small(wheels, &[10.0]);
    c.campaign = "family".into();
    c.soil_states.remove("loose");
    c.design.loads_n = loads.to_vec();
    c.design.slips = slips.to_vec();
    c.design.replicates = replicates;
    c
}

fn families() -> Vec<Family> {
    let lug = LugForm::Saturating {
        gain: 0.8,
        height_scale_m: 0.006,
        thrust: 0.5,
        slip_scale: 0.15,
    };
    // 12 runs, a smooth and a lugged wheel, three slips twice: too few to be sure of anything.
    let mut twelve = base(&["SC", "LC"], &[0.1, 0.3, 0.5], &[60.0], 2);
    twelve.truth_forms.lug = Some(lug);
    // A published grousered-wheel set: a dead weight, slip to 0.9, no torque, given soil
    // parameters off, the lug count a placeholder; its grousered wheel's sinkage more than
    // doubles with slip.
    let published = |hidden: bool| {
        let mut c = base(&["SC", "LC"], &[0.1, 0.25, 0.4, 0.55, 0.7, 0.9], &[60.0], 2);
        // About ±10 % between the lightest and the heaviest run.
        c.variability.load_rel_sd = 0.05;
        if hidden {
            c.truth_forms.slip_sinkage = Some(SlipSinkageForm::Power {
                coefficient: 0.6,
                exponent: 1.5,
            });
            c.truth_forms.lug = Some(lug);
        }
        c
    };
    // Drums beside cylinders, carrying like narrower cylinders.
    let mut drums = base(&["SC", "SD"], &[0.1, 0.3, 0.5], &[40.0, 80.0], 2);
    drums.truth_forms.wheel_shape = Some(WheelShapeForm::EffectiveWidth {
        width_fraction: 0.6,
    });
    vec![
        Family {
            name: "12 runs, lugs by a saturating law",
            campaign: twelve,
            torque: true,
            soil_off: false,
            lug_count: None,
            hidden: Some("lug"),
            also: &[],
            small: true,
            unvaried: &["load_sinkage", "speed", "wheel_shape"],
        },
        Family {
            name: "published set, power-law slip sinkage",
            campaign: published(true),
            torque: false,
            soil_off: true,
            lug_count: Some(12),
            hidden: Some("slip_sinkage"),
            also: &["lug"],
            small: false,
            unvaried: &["load_sinkage", "speed", "wheel_shape"],
        },
        Family {
            name: "published set, nothing hidden",
            campaign: published(false),
            torque: false,
            soil_off: true,
            lug_count: Some(12),
            hidden: None,
            also: &[],
            small: false,
            unvaried: &["load_sinkage", "speed", "wheel_shape"],
        },
        Family {
            name: "drums and cylinders, an effective width",
            campaign: drums,
            torque: true,
            soil_off: false,
            lug_count: None,
            hidden: Some("wheel_shape"),
            also: &[],
            // 24 runs in 12 conditions, half of them on the drum: a drop consistent over seeds
            // but within two standard errors on most (see the drum batch test below).
            small: true,
            unvaried: &["speed", "lug", "load_sinkage"],
        },
    ]
}

/// The runs as the batch states them and the start models (given or nominal soil).
fn batch(f: &Family, seed: u64) -> (Vec<RunData>, StateModels) {
    let b = simulate(&f.campaign, seed).unwrap();
    let mut runs = runs_of(&f.campaign, &b, seed);
    for r in &mut runs {
        if !f.torque {
            r.torque_nm = None;
        }
        if let (Some(n), Some(l)) = (f.lug_count, r.wheel.lugs()) {
            let lugs = Lugs::new(n, l.height_m(), l.thickness_m()).unwrap();
            let edge = (r.wheel.shape() == ShapeKind::Drum).then(|| r.wheel.edge_radius_m());
            r.wheel = Wheel::new(
                r.wheel.radius_m(),
                r.wheel.width_m(),
                r.wheel.shape(),
                edge,
                Some(lugs),
            )
            .unwrap();
        }
    }
    let stress = Stress::new(StressParams {
        a0: 0.3,
        a1: 0.2,
        b0: None,
        b1: None,
    })
    .unwrap();
    let start = StateModels(
        f.campaign
            .soil_states
            .iter()
            .map(|(k, s)| {
                let mut p: SoilParams = s.parameters;
                if f.soil_off {
                    // Off by the stated amounts, the direction by seed.
                    p.n += if seed.is_multiple_of(2) { 0.2 } else { -0.2 };
                    p.kphi *= if seed % 4 < 2 { 2.0 } else { 0.5 };
                }
                (
                    k.parse::<SoilState>().unwrap(),
                    Model::classical(Soil::new(p).unwrap(), stress),
                )
            })
            .collect(),
    );
    (runs, start)
}

fn run(f: &Family, seed: u64) -> Discovery {
    let (runs, start) = batch(f, seed);
    let opts = Options {
        seed,
        outer_folds: 0,
        leave_one_wheel_out: false,
        ..Options::default()
    };
    discover(&runs, &start, &opts, &|_| {}).unwrap().report
}

fn outcome(d: &Discovery, id: &str) -> Outcome {
    d.candidates
        .iter()
        .find(|c| c.effect == id)
        .map(|c| c.outcome)
        .unwrap_or_else(|| panic!("{id} is not a candidate"))
}

fn check(f: &Family) {
    let results: Vec<(u64, Discovery)> = SEEDS.into_par_iter().map(|s| (s, run(f, s))).collect();
    let mut held = 0;
    let mut spurious = Vec::new();
    for (seed, d) in &results {
        if let Some(h) = f.hidden {
            let o = outcome(d, h);
            if o == Outcome::Named || (f.small && o == Outcome::InsufficientData) {
                held += 1;
            } else if std::env::var_os("SOILBIN_FAMILY_DEBUG").is_some() {
                eprintln!(
                    "{} seed {seed}: baseline gap {:?}\n{}",
                    f.name,
                    d.baseline.gap,
                    d.rounds
                        .iter()
                        .flat_map(|r| r.candidates.iter().map(move |c| format!(
                            "  round {} {}: {}",
                            r.index, c.effect, c.verdict
                        )))
                        .collect::<Vec<_>>()
                        .join("\n")
                );
            }
        }
        let others: Vec<&String> = d
            .named_effects
            .iter()
            .filter(|e| Some(e.as_str()) != f.hidden && !f.also.contains(&e.as_str()))
            .collect();
        if !others.is_empty() {
            spurious.push((*seed, others.clone()));
        }
        for u in f.unvaried {
            assert_eq!(
                outcome(d, u),
                Outcome::NotIdentifiable,
                "{}: seed {seed}: {u} has a covariate the design does not vary",
                f.name
            );
        }
    }
    let outcomes: Vec<String> = results
        .iter()
        .map(|(s, d)| {
            format!(
                "seed {s}: named {:?}{}",
                d.named_effects,
                f.hidden
                    .map(|h| {
                        let c = d.candidates.iter().find(|c| c.effect == h).unwrap();
                        format!(", {h} {}: {}", c.outcome, c.reason)
                    })
                    .unwrap_or_default()
            )
        })
        .collect();
    eprintln!(
        "{}: hidden {} of {}, spurious {} of {}\n  {}",
        f.name,
        held,
        results.len(),
        spurious.len(),
        results.len(),
        outcomes.join("\n  ")
    );
    if f.hidden.is_some() {
        assert!(held >= 18, "{}: hidden effect held in {held} of 20", f.name);
    }
    assert!(
        spurious.len() <= 1,
        "{}: spurious effects in {} of 20 seeds: {spurious:?}",
        f.name,
        spurious.len()
    );
}

#[test]
fn twelve_runs_name_the_lug_effect_or_say_they_are_too_few() {
    check(&families()[0]);
}

#[test]
fn a_published_grousered_set_names_slip_sinkage_without_torque_and_with_the_soil_off() {
    check(&families()[1]);
}

#[test]
fn a_published_set_with_nothing_hidden_names_nothing() {
    check(&families()[2]);
}

#[test]
fn drums_beside_cylinders_name_the_wheel_shape() {
    check(&families()[3]);
}

/// RMS of the scaled residuals of the runs of `wheel` in a stage.
fn wheel_gap(stage: &soilbin_discover::Stage, wheel: &str) -> f64 {
    let (mut ss, mut n) = (0.0, 0usize);
    for r in stage.residuals.iter().filter(|r| r.wheel == wheel) {
        for v in [r.sinkage, r.drawbar, r.torque].into_iter().flatten() {
            ss += v * v;
            n += 1;
        }
    }
    (ss / n as f64).sqrt()
}

#[test]
fn a_drum_batch_closes_at_least_half_of_its_gap_with_wheel_shape_named() {
    // Drums beside cylinders in both soil states, carrying like cylinders 0.6 of their width
    // (not the candidate's strips across the crown): 48 runs.
    let mut c = small(&["SC", "SD"], &[10.0]);
    c.design.loads_n = vec![40.0, 80.0];
    c.design.slips = vec![0.1, 0.3, 0.5];
    c.design.replicates = 2;
    c.truth_forms.wheel_shape = Some(WheelShapeForm::EffectiveWidth {
        width_fraction: 0.6,
    });
    for seed in [3u64, 4] {
        let runs = data(&c, seed);
        let d = discover(
            &runs,
            &start_models(&c),
            &Options {
                seed,
                ..Options::default()
            },
            &|_| {},
        )
        .unwrap()
        .report;
        let ws = d
            .candidates
            .iter()
            .find(|c| c.effect == "wheel_shape")
            .unwrap();
        assert_eq!(ws.outcome, Outcome::Named, "seed {seed}: {}", ws.reason);
        // The drum's own gap (its runs' residuals, fit on all runs) at least halves ...
        let (before, after) = (
            wheel_gap(&d.baseline, "SD"),
            wheel_gap(&d.final_stage, "SD"),
        );
        assert!(
            after <= 0.5 * before,
            "seed {seed}: drum gap {before:.3} -> {after:.3}"
        );
        // ... and the honest held-out gain, from the outer loop, is a gain too.
        let nested = d.nested.as_ref().unwrap();
        assert!(
            nested.final_gap.combined < nested.baseline_gap.combined,
            "seed {seed}: {nested:?}"
        );
        eprintln!(
            "drum batch seed {seed}: drum gap {before:.3} -> {after:.3}; nested {:.3} -> {:.3}, inner {:.3} -> {:.3}",
            nested.baseline_gap.combined,
            nested.final_gap.combined,
            d.baseline.gap.combined,
            d.final_stage.gap.combined
        );
    }
}
