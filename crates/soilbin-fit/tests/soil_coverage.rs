//! The soil test is the unit of error: on simulated batches whose plate and shear tests each see
//! their own soil (the campaign's `test_variability`, as each preparation of a real soil bin
//! differs a little), the 95 % intervals of the soil parameters must contain the nominal soil in
//! 90–98 % of the cases: neither too narrow (the curve fit's precision, which counts every
//! reading of one loading curve as independent) nor vacuous.
#![allow(clippy::unwrap_used)]

use soilbin_fit::LmOptions;
use soilbin_fit::soiltests::{ProblemFit, fit_plate, fit_shear};
use soilbin_model::SoilState;
use soilbin_model::fit_record::IntervalMethod;
use soilbin_sim::{Campaign, simulate};

mod common;
use common::soil_tests;

/// Test-to-test spreads of the order the laboratory's repeated plate and shear tests show
/// (kphi about 8 %, n 0.03, cohesion 15 %, φ one degree, K 10 %).
const SPREAD: &str = r#"
[test_variability]
kphi_log_sd = 0.08
n_sd = 0.03
c_log_sd = 0.15
phi_sd_deg = 1.0
K_log_sd = 0.10
"#;

fn campaign(plate_replicates: u32, shear_replicates: u32) -> Campaign {
    let state = |name: &str, kphi: f64, n: f64, c: f64, phi: f64, k: f64| {
        format!(
            "[soil_states.{name}.parameters]\nkc = 1400.0\nkphi = {kphi}\nn = {n}\nc = {c}\nphi_deg = {phi}\nK = {k}\n\n\
             [soil_states.{name}.plate_tests]\nwidths_m = [0.03, 0.05]\nreplicates = {plate_replicates}\n\n\
             [soil_states.{name}.shear_tests]\nnormal_stresses_Pa = [1000.0, 2000.0, 4000.0, 8000.0]\nreplicates = {shear_replicates}\n\n"
        )
    };
    let text = format!(
        "campaign = \"soil-coverage\"\nsoil = \"JLU-2a\"\ndate = \"2011-05-14\"\n\n[stress]\na0 = 0.4\na1 = 0.3\n\n\
         [[wheel]]\nid = \"SC\"\nname = \"smooth cylinder\"\nshape = \"cylinder\"\nradius_m = 0.15\nwidth_m = 0.11\n\n{}{}\
         [design]\nwheels = [\"SC\"]\nloads_N = [40.0]\nslips = [0.2]\nspeeds_mm_s = [20.0]\ntravel_m = 0.1\npre_roll_s = 0.5\nsample_rate_Hz = 20\n\n\
         [variability]\nkphi_log_sd = 0.0\nslip_sd = 0.0\n{SPREAD}",
        state("natural", 820_000.0, 1.0, 170.0, 35.0, 0.018),
        state("loose", 520_000.0, 1.1, 110.0, 32.0, 0.022),
    );
    Campaign::from_toml_str(&text).unwrap()
}

/// (covered, intervals, parameters at a bound) of kphi, n (plate) and c, φ, K (shear) against
/// the nominal soil, over `seeds` batches and both states; kc is left out (its kc/b term is a
/// few per cent of the pressure at these widths, so its pooled value often rests on kc = 0).
fn coverage(c: &Campaign, seeds: u64, check: impl Fn(&ProblemFit)) -> (usize, usize, usize) {
    let (mut covered, mut total, mut at_bound) = (0, 0, 0);
    let mut per: std::collections::BTreeMap<&str, (usize, usize)> = Default::default();
    for seed in 0..seeds {
        let batch = simulate(c, 7_000 + seed).unwrap();
        let (plates, shears) = soil_tests(&batch);
        for state in SoilState::ALL {
            let truth = c.soil_states[state.as_str()].parameters;
            let plate = fit_plate(state, &plates, &LmOptions::default()).unwrap();
            let shear = fit_shear(state, &shears, &LmOptions::default()).unwrap();
            check(&plate);
            check(&shear);
            for (fit, name, value) in [
                (&plate, "kphi", truth.kphi),
                (&plate, "n", truth.n),
                (&shear, "c", truth.c),
                (&shear, "phi_deg", truth.phi_deg),
                (&shear, "K", truth.k),
            ] {
                let e = fit
                    .analysis
                    .estimates
                    .iter()
                    .find(|e| e.name == name)
                    .unwrap();
                match e.ci95 {
                    Some((lo, hi)) => {
                        total += 1;
                        let p = per.entry(name).or_default();
                        p.1 += 1;
                        if lo <= value && value <= hi {
                            covered += 1;
                            p.0 += 1;
                        }
                    }
                    None => at_bound += 1,
                }
            }
        }
    }
    eprintln!("per parameter (covered, intervals): {per:?}");
    (covered, total, at_bound)
}

#[test]
fn between_test_intervals_cover_the_nominal_soil_in_90_to_98_percent() {
    // Three plate tests per width, two shear tests per normal stress: 6 and 8 tests a state.
    let c = campaign(3, 2);
    let (covered, total, at_bound) = coverage(&c, 40, |f| {
        let tests = if f.problem.starts_with("plate") { 6 } else { 8 };
        // tests − 2 degrees of freedom for the line, one more when kc (or c) rests on 0.
        let held = f.analysis.estimates.iter().filter(|e| e.at_bound).count();
        assert_eq!(
            f.interval_method,
            IntervalMethod::BetweenTests {
                tests,
                dof: tests - 2 + held
            },
            "{}",
            f.problem
        );
    });
    let rate = covered as f64 / total as f64;
    eprintln!("between tests: {covered}/{total} = {rate:.3} ({at_bound} at a bound)");
    assert!(total >= 380, "{total} intervals ({at_bound} at a bound)");
    assert!(
        (0.90..=0.98).contains(&rate),
        "coverage {covered}/{total} = {rate:.3}"
    );
}

#[test]
fn without_replicates_the_curve_fit_interval_is_stated_and_does_not_cover() {
    // The same spreads, one test per width and stress: the intervals are the curve fit's, the
    // fit says so, and they are far too narrow for a soil that changes from test to test (the
    // failure the method above repairs).
    let c = campaign(1, 1);
    let (covered, total, _) = coverage(&c, 40, |f| {
        assert_eq!(f.interval_method, IntervalMethod::CurveFit, "{}", f.problem);
    });
    let rate = covered as f64 / total as f64;
    eprintln!("curve fit: {covered}/{total} = {rate:.3}");
    assert!(rate < 0.8, "coverage {covered}/{total} = {rate:.3}");
}
