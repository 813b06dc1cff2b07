//! Cross-checks of the solver against independent values: an independent adaptive-quadrature
//! implementation of the Wong-Reece equations as README.md's "The model, in brief" states them, Bekker's closed
//! forms, and physical limits. Every tolerance is stated where it is asserted.

use crate::quad::ClusteredRule;
use crate::*;

fn lunar() -> Soil {
    Soil::new(SoilParams {
        kc: 1400.0,
        kphi: 820_000.0,
        n: 1.0,
        c: 170.0,
        phi_deg: 35.0,
        k: 0.018,
    })
    .unwrap()
}

fn stress(a0: f64, a1: f64) -> Stress {
    Stress::new(StressParams {
        a0,
        a1,
        b0: None,
        b1: None,
    })
    .unwrap()
}

fn smooth() -> Wheel {
    Wheel::cylinder(0.15, 0.11).unwrap()
}

fn point(w: f64, s: f64) -> OperatingPoint {
    OperatingPoint::new(w, s, 0.015).unwrap()
}

fn solved(m: &Model, wheel: &Wheel, p: &OperatingPoint) -> Prediction {
    match m.solve(wheel, p) {
        Solve::Converged(pred) => pred,
        other => panic!("expected convergence, got {other}"),
    }
}

/// An independent implementation of the equations: plain adaptive Simpson in θ,
/// the rear stress written as in the issue, bisection for the sinkage.
mod reference {
    pub struct Case {
        pub r: f64,
        pub b: f64,
        pub kc: f64,
        pub kphi: f64,
        pub n: f64,
        pub c: f64,
        pub phi_deg: f64,
        pub k: f64,
        pub a0: f64,
        pub a1: f64,
        pub s: f64,
    }

    /// Tanh-sinh (double-exponential) quadrature: insensitive to the endpoint power laws of the
    /// Wong-Reece integrands, and unrelated to the solver's Gauss rule.
    fn integrate<F: Fn(f64) -> f64>(f: F, a: f64, b: f64) -> f64 {
        if b <= a {
            return 0.0;
        }
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        let h = 1.0 / 64.0;
        let mut sum = 0.0;
        for k in -320..=320 {
            let t = k as f64 * h;
            let u = std::f64::consts::FRAC_PI_2 * t.sinh();
            let x = u.tanh();
            let w = std::f64::consts::FRAC_PI_2 * t.cosh() / u.cosh().powi(2);
            if w < 1e-300 {
                continue;
            }
            sum += w * f(mid + half * x);
        }
        sum * h * half
    }

    /// (W, DP, T) at sinkage z.
    pub fn forces(c: &Case, z: f64) -> (f64, f64, f64) {
        let th1 = (1.0 - z / c.r).acos();
        let thm = (c.a0 + c.a1 * c.s) * th1;
        let th2 = 0.0;
        let k = c.kc / c.b + c.kphi;
        let sigma = |th: f64| {
            let ce = if th >= thm {
                th.cos()
            } else {
                (th1 - (th - th2) / (thm - th2) * (th1 - thm)).cos()
            };
            k * c.r.powf(c.n) * (ce - th1.cos()).max(0.0).powf(c.n)
        };
        let tau = |th: f64| {
            let j = c.r * ((th1 - th) - (1.0 - c.s) * (th1.sin() - th.sin()));
            (c.c + sigma(th) * c.phi_deg.to_radians().tan()) * (1.0 - (-j / c.k).exp())
        };
        let both = |f: &dyn Fn(f64) -> f64| integrate(f, th2, thm) + integrate(f, thm, th1);
        let w = c.r * c.b * both(&|t| sigma(t) * t.cos() + tau(t) * t.sin());
        let dp = c.r * c.b * both(&|t| tau(t) * t.cos() - sigma(t) * t.sin());
        let tq = c.r * c.r * c.b * both(&|t| tau(t));
        (w, dp, tq)
    }

    /// Sinkage balancing `load` by bisection.
    pub fn sinkage(c: &Case, load: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, 0.5 * c.r);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if forces(c, mid).0 < load {
                lo = mid
            } else {
                hi = mid
            }
            if hi - lo < 1e-15 {
                break;
            }
        }
        0.5 * (lo + hi)
    }
}

fn case_model(c: &reference::Case) -> (Model, Wheel) {
    let soil = Soil::new(SoilParams {
        kc: c.kc,
        kphi: c.kphi,
        n: c.n,
        c: c.c,
        phi_deg: c.phi_deg,
        k: c.k,
    })
    .unwrap();
    (
        Model::classical(soil, stress(c.a0, c.a1)),
        Wheel::cylinder(c.r, c.b).unwrap(),
    )
}

fn lunar_case(s: f64) -> reference::Case {
    reference::Case {
        r: 0.15,
        b: 0.11,
        kc: 1400.0,
        kphi: 820_000.0,
        n: 1.0,
        c: 170.0,
        phi_deg: 35.0,
        k: 0.018,
        a0: 0.4,
        a1: 0.3,
        s,
    }
}

#[test]
fn converged_means_balanced_to_load_tolerance_even_on_hard_points() {
    // `Converged` promises |W(z*) − W| / W <= LOAD_TOLERANCE, including after the final
    // unevaluated secant step. Checked far outside the rig's range, where W(z) is most curved in
    // log-log: n up to 2.5, a small K, θm at either end, loads down to 0.1 N, slip 0.9, a 2 m
    // wheel and every effect on. Two of these points once reported Converged at 5.8e-9 and 2.7e-8.
    let all_effects = |n: f64| {
        Effects::new([
            Effect::SlipSinkage(SlipSinkage::new((2.5 - n).min(0.4)).unwrap()),
            Effect::Lug(LugEffect::new(0.5, 0.5).unwrap()),
            Effect::WheelShape(WheelShape::new(2.0).unwrap()),
        ])
        .unwrap()
    };
    let lugged_drum = |r: f64| {
        Wheel::new(
            r,
            0.11,
            ShapeKind::Drum,
            Some(0.9 * r),
            Some(Lugs::new(16, 0.01, 0.003).unwrap()),
        )
        .unwrap()
    };
    let (mut converged, mut other) = (0, Vec::new());
    for n in [0.6, 1.0, 1.7, 2.5] {
        for (kphi, k) in [(820_000.0, 0.001), (1_000.0, 0.001), (820_000.0, 0.018)] {
            let soil = Soil::new(SoilParams {
                kc: 1400.0,
                kphi,
                n,
                c: 170.0,
                phi_deg: 35.0,
                k,
            })
            .unwrap();
            for (a0, a1) in [(0.0, 0.0), (0.4, 0.3), (1.0, 0.0)] {
                for (effects, wheels) in [
                    (
                        Effects::default(),
                        [smooth(), Wheel::cylinder(2.0, 0.11).unwrap()],
                    ),
                    (all_effects(n), [lugged_drum(0.15), lugged_drum(2.0)]),
                ] {
                    let model = Model::new(soil, stress(a0, a1), effects).unwrap();
                    for wheel in wheels {
                        for w in [0.1, 5.0, 100.0] {
                            for s in [0.0, 0.3, 0.9] {
                                let p = point(w, s);
                                match model.solve(&wheel, &p) {
                                    Solve::Converged(pred) => {
                                        converged += 1;
                                        let at = model.forces(&wheel, &p, pred.sinkage_m).load_n;
                                        let residual = ((at - w) / w).abs();
                                        assert!(
                                            residual <= LOAD_TOLERANCE,
                                            "n={n} kphi={kphi} K={k} a0={a0} a1={a1} r={} W={w} s={s}: residual {residual:e}",
                                            wheel.radius_m()
                                        );
                                    }
                                    Solve::Infeasible { .. } => {}
                                    o => other.push(format!("n={n} W={w} s={s}: {o}")),
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    assert!(converged > 950, "only {converged} of 1296 converged");
    assert!(other.is_empty(), "not converged: {other:#?}");
}

#[test]
fn vertical_balance_residual_below_1e_9() {
    // Tolerance: |W(z*) − W| / W < 1e-9 over the rig's range (the solver's own tolerance,
    // LOAD_TOLERANCE, is 1e-10; the test above holds it to that).
    for model in [
        Model::classical(lunar(), stress(0.4, 0.3)),
        Model::new(
            lunar(),
            stress(0.4, 0.3),
            Effects::new([Effect::SlipSinkage(SlipSinkage::new(0.4).unwrap())]).unwrap(),
        )
        .unwrap(),
    ] {
        for w in [5.0, 20.0, 45.0, 70.0, 100.0] {
            for s in [0.0, 0.02, 0.1, 0.3, 0.5, 0.7, 0.9] {
                let (wheel, p) = (smooth(), point(w, s));
                let pred = solved(&model, &wheel, &p);
                let check = model.forces(&wheel, &p, pred.sinkage_m).load_n;
                assert!(
                    ((check - w) / w).abs() < 1e-9,
                    "W={w} s={s}: carries {check}"
                );
                assert!(
                    pred.evaluations <= 12,
                    "W={w} s={s}: {} evaluations",
                    pred.evaluations
                );
            }
        }
    }
}

#[test]
fn agrees_with_independent_adaptive_reference_to_1e_6() {
    // Tolerance 1e-6 relative: sinkage and torque relative to themselves, drawbar pull relative
    // to the load (DP crosses zero at low slip, so its own size is no scale).
    for (w, s) in [(20.0, 0.02), (60.0, 0.2), (100.0, 0.7), (45.0, 0.4)] {
        let case = lunar_case(s);
        let z_ref = reference::sinkage(&case, w);
        let (_, dp_ref, t_ref) = reference::forces(&case, z_ref);
        let (model, wheel) = case_model(&case);
        let pred = solved(&model, &wheel, &point(w, s));
        assert!(
            ((pred.sinkage_m - z_ref) / z_ref).abs() < 1e-6,
            "W={w} s={s}: z {} vs {z_ref}",
            pred.sinkage_m
        );
        assert!(
            ((pred.torque_nm - t_ref) / t_ref).abs() < 1e-6,
            "W={w} s={s}: T {} vs {t_ref}",
            pred.torque_nm
        );
        assert!(
            ((pred.drawbar_n - dp_ref) / w).abs() < 1e-6,
            "W={w} s={s}: DP {} vs {dp_ref}",
            pred.drawbar_n
        );
    }
}

#[test]
fn arc_quadrature_converges_to_1e_6() {
    // Error of (W, DP, T) at fixed sinkage against the independent reference, as the node count
    // grows; ARC_NODES must reach 1e-6 relative (DP relative to W) on every case, including a
    // non-integer exponents (n = 0.6, 1.3, 1.8: soft soils and the slip-sinkage range) where the
    // stress has an endpoint singularity.
    let mut cases: Vec<(reference::Case, f64)> = Vec::new();
    for &(w, s) in &[(20.0, 0.02), (100.0, 0.02), (60.0, 0.3), (100.0, 0.7)] {
        cases.push((lunar_case(s), w));
        for (n, kphi) in [(0.6, 1.5e5), (1.3, 2.0e6), (1.8, 2.0e7)] {
            let mut c = lunar_case(s);
            c.n = n;
            c.kphi = kphi;
            cases.push((c, w));
        }
    }
    let mut errors = Vec::new();
    for nodes in [3, 4, 6, ARC_NODES, 12, 20] {
        let rule = ClusteredRule::new(nodes);
        let mut worst: f64 = 0.0;
        for (case, w) in &cases {
            let z = reference::sinkage(case, *w);
            let (w_ref, dp_ref, t_ref) = reference::forces(case, z);
            let (model, wheel) = case_model(case);
            let f = model.forces_with_rule(&wheel, &point(*w, case.s), z, &rule);
            worst = worst
                .max(((f.load_n - w_ref) / w_ref).abs())
                .max(((f.drawbar_n - dp_ref) / w_ref).abs())
                .max(((f.torque_nm - t_ref) / t_ref).abs());
        }
        errors.push((nodes, worst));
    }
    let at = |n| errors.iter().find(|e| e.0 == n).unwrap().1;
    assert!(at(ARC_NODES) < 1e-6, "{errors:?}");
    assert!(
        at(3) > at(4) && at(4) > at(6) && at(6) > at(ARC_NODES) && at(ARC_NODES) > at(20),
        "not converging: {errors:?}"
    );
}

#[test]
fn frictionless_limit_matches_bekker_closed_forms() {
    // c = 0, φ = 0 (no shear at all), θm = θ2 = 0: the whole arc carries plate pressure.
    // Then DP = −Rc(z) holds exactly for the solved sinkage (tolerance 1e-9 relative), T = 0,
    // and the sinkage approaches Bekker's static sinkage as z/r → 0 (Bekker replaces the rim by
    // a parabola: the relative gap must stay below z/r and shrink with the load).
    let soil = Soil::new(SoilParams {
        kc: 1400.0,
        kphi: 820_000.0,
        n: 1.0,
        c: 0.0,
        phi_deg: 0.0,
        k: 0.018,
    })
    .unwrap();
    let model = Model::classical(soil, stress(0.0, 0.0));
    let wheel = smooth();
    let mut gaps = Vec::new();
    for w in [1.0, 10.0, 100.0] {
        let pred = solved(&model, &wheel, &point(w, 0.0));
        let rc = bekker::compaction_resistance_at_sinkage_n(
            1400.0,
            820_000.0,
            1.0,
            0.11,
            pred.sinkage_m,
        );
        assert!(
            ((pred.drawbar_n + rc) / rc).abs() < 1e-9,
            "W={w}: DP {} vs −Rc {}",
            pred.drawbar_n,
            -rc
        );
        assert!(pred.torque_nm.abs() < 1e-12);
        assert_eq!(pred.efficiency, None);
        let z0 = bekker::static_sinkage_m(1400.0, 820_000.0, 1.0, 0.11, 0.3, w);
        let gap = ((pred.sinkage_m - z0) / z0).abs();
        assert!(
            gap < pred.sinkage_m / 0.15,
            "W={w}: z {} vs Bekker {z0}",
            pred.sinkage_m
        );
        gaps.push(gap);
    }
    assert!(gaps[0] < gaps[1] && gaps[1] < gaps[2], "{gaps:?}");
}

#[test]
fn theta_v_is_acos_of_one_minus_slip_and_contact_flag_is_right() {
    let model = Model::classical(lunar(), stress(0.4, 0.3));
    for s in [0.0, 0.02, 0.1, 0.3, 0.6] {
        let pred = solved(&model, &smooth(), &point(60.0, s));
        assert!((pred.theta_v_rad - (1.0 - s).acos()).abs() < 1e-15);
        assert_eq!(
            pred.theta_v_in_contact,
            pred.theta_v_rad <= pred.entry_angle_rad
        );
    }
    // At 2 % slip θv ≈ 0.2 rad lies inside the ≈ 0.26 rad arc; at 60 % (≈ 1.16 rad) it does not.
    assert!(solved(&model, &smooth(), &point(60.0, 0.02)).theta_v_in_contact);
    assert!(!solved(&model, &smooth(), &point(60.0, 0.6)).theta_v_in_contact);
}

#[test]
fn drawbar_pull_rises_with_slip_on_lunar_soil() {
    let model = Model::classical(lunar(), stress(0.4, 0.3));
    for w in [20.0, 60.0, 100.0] {
        let dps: Vec<f64> = (1..=14)
            .map(|i| solved(&model, &smooth(), &point(w, 0.05 * i as f64)).drawbar_n)
            .collect();
        assert!(dps.windows(2).all(|d| d[1] > d[0]), "W={w}: {dps:?}");
        assert!(dps[13] > 0.0, "W={w}: DP at 70 % slip {}", dps[13]);
    }
}

#[test]
fn ishigami_cases_match_the_independent_reference() {
    // Ishigami et al. (JFR 2007) lunar regolith simulant: r = 0.09 m, b = 0.11 m, W = 64.68 N,
    // c = 800 Pa, φ = 37.2°, kc = 1.37e3, kphi = 8.14e5, n = 1, a0 = 0.40, a1 = 0.15 (K from the
    // paper's kx at zero slip angle, 0.036 m). And Toyoura sand as in Ishigami's laboratory code:
    // c = 0, φ = 38°, n = 1.703, Reece kphi' = 122.73 with γ = 1490·9.80665 N/m³, so Bekker
    // kphi = γ·kphi'·b^(1−n) on b = 0.100 m, r = 0.102 m, K = 0.0283 m. No published numeric table
    // of this case was reachable, so both are checked against the independent reference (1e-6)
    // and against the published qualitative behaviour: DP rises with slip and turns positive.
    let toyoura_kphi = 1490.0 * 9.80665 * (1203.54 / 9.80665) * 0.1f64.powf(1.0 - 1.703);
    let cases = [
        (
            reference::Case {
                r: 0.09,
                b: 0.11,
                kc: 1370.0,
                kphi: 814_000.0,
                n: 1.0,
                c: 800.0,
                phi_deg: 37.2,
                k: 0.036,
                a0: 0.4,
                a1: 0.15,
                s: 0.0,
            },
            64.68,
        ),
        (
            reference::Case {
                r: 0.102,
                b: 0.100,
                kc: 0.0,
                kphi: toyoura_kphi,
                n: 1.703,
                c: 0.0,
                phi_deg: 38.0,
                k: 0.028329167,
                a0: 0.4,
                a1: 0.15,
                s: 0.0,
            },
            40.0,
        ),
    ];
    for (base, w) in cases {
        let mut last_dp = f64::NEG_INFINITY;
        for s in [0.05, 0.1, 0.2, 0.4, 0.6, 0.8] {
            let case = reference::Case { s, ..base };
            let z_ref = reference::sinkage(&case, w);
            let (_, dp_ref, t_ref) = reference::forces(&case, z_ref);
            let (model, wheel) = case_model(&case);
            let pred = solved(&model, &wheel, &point(w, s));
            assert!(((pred.sinkage_m - z_ref) / z_ref).abs() < 1e-6, "s={s}");
            assert!(((pred.torque_nm - t_ref) / t_ref).abs() < 1e-6, "s={s}");
            assert!(((pred.drawbar_n - dp_ref) / w).abs() < 1e-6, "s={s}");
            assert!(pred.drawbar_n > last_dp, "s={s}");
            last_dp = pred.drawbar_n;
        }
        assert!(last_dp > 0.0, "DP at 80 % slip {last_dp} N for W = {w} N");
    }
}

#[test]
fn infeasible_load_is_a_status_not_a_panic() {
    let model = Model::classical(lunar(), stress(0.4, 0.3));
    match model.solve(&Wheel::cylinder(0.02, 0.01).unwrap(), &point(1.0e5, 0.2)) {
        Solve::Infeasible {
            load_n,
            max_load_n,
            max_sinkage_m,
        } => {
            assert_eq!(load_n, 1.0e5);
            assert!(max_load_n > 0.0 && max_load_n < 1.0e5);
            assert_eq!(max_sinkage_m, 0.02);
        }
        other => panic!("expected infeasible, got {other:?}"),
    }
}

#[test]
fn batch_equals_one_by_one() {
    let model = Model::classical(lunar(), stress(0.4, 0.3));
    let jobs: Vec<Job> = (0..300)
        .map(|i| Job {
            model: &model,
            wheel: smooth(),
            point: point(20.0 + (i % 9) as f64 * 10.0, 0.02 + 0.002 * i as f64),
        })
        .collect();
    let batch = solve_batch(&jobs);
    for (j, b) in jobs.iter().zip(&batch) {
        assert_eq!(*b, j.model.solve(&j.wheel, &j.point));
    }
}

#[test]
fn profile_peaks_at_theta_m_and_vanishes_at_the_ends() {
    let model = Model::classical(lunar(), stress(0.4, 0.3));
    let p = point(60.0, 0.3);
    let pred = solved(&model, &smooth(), &p);
    let prof = model.profile(&smooth(), &p, pred.sinkage_m, 401);
    let (imax, _) = prof
        .sigma_pa
        .iter()
        .enumerate()
        .fold((0, 0.0), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
    let spacing = (pred.entry_angle_rad - pred.exit_angle_rad) / 400.0;
    assert!((prof.theta_rad[imax] - pred.max_stress_angle_rad).abs() <= spacing);
    assert!(prof.sigma_pa[0].abs() < 1e-9 && prof.sigma_pa[400].abs() < 1e-9);
    assert!(prof.tau_pa[1..400].iter().all(|t| *t > 0.0));
}

mod effects {
    use super::*;

    fn with(effects: &[Effect]) -> Model {
        Model::new(
            lunar(),
            stress(0.4, 0.3),
            Effects::new(effects.iter().copied()).unwrap(),
        )
        .unwrap()
    }

    fn lugged() -> Wheel {
        Wheel::new(
            0.15,
            0.11,
            ShapeKind::Cylinder,
            None,
            Some(Lugs::new(16, 0.01, 0.003).unwrap()),
        )
        .unwrap()
    }

    fn drum(edge: f64) -> Wheel {
        Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(edge), None).unwrap()
    }

    #[test]
    fn slip_sinkage_raises_sinkage_more_at_high_slip() {
        let base = Model::classical(lunar(), stress(0.4, 0.3));
        let ss = with(&[Effect::SlipSinkage(SlipSinkage::new(0.5).unwrap())]);
        let ratio = |s| {
            solved(&ss, &smooth(), &point(60.0, s)).sinkage_m
                / solved(&base, &smooth(), &point(60.0, s)).sinkage_m
        };
        assert!((ratio(0.0) - 1.0).abs() < 1e-9, "no change at zero slip");
        // Sinkage is below 1 m, so a larger exponent lowers p(z) = k z^n and the wheel goes deeper.
        assert!(ratio(0.6) > ratio(0.2) && ratio(0.2) > 1.0);
    }

    #[test]
    fn lugs_raise_drawbar_pull_and_only_on_lugged_wheels() {
        let lug = with(&[Effect::Lug(LugEffect::new(0.6, 0.3).unwrap())]);
        let base = Model::classical(lunar(), stress(0.4, 0.3));
        for s in [0.1, 0.3, 0.6] {
            let a = solved(&base, &lugged(), &point(60.0, s));
            let b = solved(&lug, &lugged(), &point(60.0, s));
            assert!(
                b.drawbar_n > a.drawbar_n + 1.0,
                "s={s}: {} vs {}",
                b.drawbar_n,
                a.drawbar_n
            );
            assert!(b.torque_nm > a.torque_nm);
            // A smooth wheel is untouched by the lug effect.
            assert_eq!(
                lug.solve(&smooth(), &point(60.0, s)),
                base.solve(&smooth(), &point(60.0, s))
            );
        }
        // λ alone (no thrust term) still raises the torque: a longer lever arm.
        let lambda_only = with(&[Effect::Lug(LugEffect::new(1.0, 0.0).unwrap())]);
        let p = point(60.0, 0.3);
        assert!(
            solved(&lambda_only, &lugged(), &p).torque_nm > solved(&base, &lugged(), &p).torque_nm
        );
    }

    #[test]
    fn drum_sinks_deeper_than_cylinder_and_tends_to_it() {
        let shape = with(&[Effect::WheelShape(WheelShape::default())]);
        for s in [0.1, 0.4] {
            let cyl = solved(&shape, &smooth(), &point(60.0, s)).sinkage_m;
            let d = solved(&shape, &drum(0.135), &point(60.0, s)).sinkage_m;
            assert!(d > 1.1 * cyl, "s={s}: drum {d} vs cylinder {cyl}");
            // A drum whose edge radius approaches the centre radius approaches the cylinder
            // (0.1 % crown drop: within 0.5 % in sinkage).
            let nearly = solved(&shape, &drum(0.15 * (1.0 - 1e-5)), &point(60.0, s)).sinkage_m;
            assert!(
                ((nearly - cyl) / cyl).abs() < 5e-3,
                "s={s}: {nearly} vs {cyl}"
            );
        }
        // Without the effect a drum is the classical cylinder of its centre radius.
        let base = Model::classical(lunar(), stress(0.4, 0.3));
        assert_eq!(
            base.solve(&drum(0.135), &point(60.0, 0.2)),
            base.solve(&smooth(), &point(60.0, 0.2))
        );
    }

    #[test]
    fn speed_scales_shear() {
        let fast_stronger = with(&[Effect::Speed(SpeedEffect::new(0.1, 0.015).unwrap())]);
        let base = Model::classical(lunar(), stress(0.4, 0.3));
        let at =
            |m: &Model, v: f64| solved(m, &smooth(), &OperatingPoint::new(60.0, 0.3, v).unwrap());
        // At the reference speed nothing changes; faster raises thrust and torque, slower lowers them.
        assert!((at(&fast_stronger, 0.015).drawbar_n - at(&base, 0.015).drawbar_n).abs() < 1e-9);
        assert!(at(&fast_stronger, 0.045).drawbar_n > at(&base, 0.045).drawbar_n + 0.5);
        assert!(at(&fast_stronger, 0.005).torque_nm < at(&base, 0.005).torque_nm);
    }

    #[test]
    fn effects_compose_in_one_model() {
        let all = with(&[
            Effect::SlipSinkage(SlipSinkage::new(0.4).unwrap()),
            Effect::Lug(LugEffect::new(0.5, 0.3).unwrap()),
            Effect::WheelShape(WheelShape::default()),
            Effect::Speed(SpeedEffect::new(0.05, 0.015).unwrap()),
        ]);
        let wheel = Wheel::new(
            0.15,
            0.11,
            ShapeKind::Drum,
            Some(0.135),
            Some(Lugs::new(16, 0.01, 0.003).unwrap()),
        )
        .unwrap();
        for w in [20.0, 100.0] {
            for s in [0.02, 0.3, 0.7] {
                let p = point(w, s);
                let pred = solved(&all, &wheel, &p);
                assert!(((all.forces(&wheel, &p, pred.sinkage_m).load_n - w) / w).abs() < 1e-9);
            }
        }
        assert!(
            Model::new(
                lunar(),
                stress(0.4, 0.3),
                Effects::new([Effect::SlipSinkage(SlipSinkage::new(1.8).unwrap())]).unwrap()
            )
            .is_err()
        );
    }
}

mod static_sinkage {
    use super::*;

    fn soil(kphi: f64, n: f64) -> Soil {
        Soil::new(SoilParams {
            kc: 1400.0,
            kphi,
            n,
            c: 170.0,
            phi_deg: 35.0,
            k: 0.018,
        })
        .unwrap()
    }

    fn sinkage(m: &Model, wheel: &Wheel, w: f64) -> f64 {
        match m.static_sinkage(wheel, &point(w, 0.0)) {
            StaticSinkage::Converged { sinkage_m } => sinkage_m,
            other => panic!("W={w}: {other:?}"),
        }
    }

    #[test]
    fn small_sinkage_limit_is_the_closed_form_of_the_symmetric_contact() {
        // At z/r → 0 the rim is the parabola z − x²/D and W = 2·b·k·√D·z^(n+½)·B(n) with
        // B(n) = ∫₀¹ (1 − u²)^n du: π/4, 2/3, 3π/16 for n = ½, 1, 3/2. For n = 1 that is Bekker's
        // closed form at half the load (his (3 − n)/3 is exact there). A stiff soil keeps
        // z/r near 1e-4, so the geometric error is of that order: tolerance 1e-3 relative.
        use std::f64::consts::PI;
        let wheel = smooth();
        let (b, d) = (wheel.width_m(), 2.0 * wheel.radius_m());
        for (n, beta, kphi) in [
            (0.5, PI / 4.0, 8.2e6),
            (1.0, 2.0 / 3.0, 8.2e8),
            (1.5, 3.0 * PI / 16.0, 8.2e10),
        ] {
            let m = Model::classical(soil(kphi, n), stress(0.4, 0.3));
            let w = 20.0;
            let z = sinkage(&m, &wheel, w);
            let k = 1400.0 / b + kphi;
            let expected = (w / (2.0 * b * k * d.sqrt() * beta)).powf(1.0 / (n + 0.5));
            assert!(
                z / wheel.radius_m() < 2e-3,
                "n={n}: z/r = {}",
                z / wheel.radius_m()
            );
            assert!(
                ((z - expected) / expected).abs() < 1e-3,
                "n={n}: {z} vs {expected}"
            );
            if n == 1.0 {
                let bekker = bekker::static_sinkage_m(1400.0, kphi, n, b, d, w / 2.0);
                assert!(
                    ((z - bekker) / bekker).abs() < 1e-3,
                    "{z} vs Bekker {bekker}"
                );
            }
            // And the solve balances the load.
            let carried = m.static_load_n(&wheel, z);
            assert!(((carried - w) / w).abs() < 1e-9, "n={n}: carries {carried}");
        }
    }

    #[test]
    fn standing_still_sinks_less_than_rolling_and_a_crowned_drum_sinks_more() {
        let classical = Model::classical(lunar(), stress(0.4, 0.3));
        let shaped = Model::new(
            lunar(),
            stress(0.4, 0.3),
            Effects::new([Effect::WheelShape(WheelShape::new(2.0).unwrap())]).unwrap(),
        )
        .unwrap();
        let drum = Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), None).unwrap();
        for w in [10.0, 40.0, 100.0] {
            let still = sinkage(&classical, &smooth(), w);
            let rolling = solved(&classical, &smooth(), &point(w, 0.0)).sinkage_m;
            // The whole symmetric contact carries the load, not mostly its front half.
            assert!(still < rolling, "W={w}: still {still} vs rolling {rolling}");
            // Without wheel_shape a drum is its centre-plane cylinder; with it, less rim touches.
            assert_eq!(sinkage(&classical, &drum, w), still);
            let crowned = sinkage(&shaped, &drum, w);
            assert!(
                crowned > 1.02 * still,
                "W={w}: drum {crowned} vs cylinder {still}"
            );
        }
    }

    #[test]
    fn a_load_the_soil_cannot_carry_is_infeasible() {
        let soft = Model::classical(soil(50.0, 1.0), stress(0.4, 0.3));
        match soft.static_sinkage(&smooth(), &point(100.0, 0.0)) {
            StaticSinkage::Infeasible {
                load_n, max_load_n, ..
            } => {
                assert_eq!(load_n, 100.0);
                assert!(max_load_n < 100.0 && max_load_n > 0.0, "{max_load_n}");
                let at_rim = soft.static_load_n(&smooth(), 0.15);
                assert_eq!(max_load_n, at_rim);
            }
            other => panic!("expected Infeasible, got {other:?}"),
        }
    }
}

mod sensitivities {
    use super::*;
    use crate::sensitivity::param_scale;

    fn full_model(n: f64) -> Model {
        let soil = Soil::new(SoilParams {
            kc: 1400.0,
            kphi: 820_000.0,
            n,
            c: 170.0,
            phi_deg: 35.0,
            k: 0.018,
        })
        .unwrap();
        let stress = Stress::new(StressParams {
            a0: 0.4,
            a1: 0.2,
            b0: Some(-0.1),
            b1: Some(-0.05),
        })
        .unwrap();
        let effects = Effects::new([
            Effect::SlipSinkage(SlipSinkage::new(0.4).unwrap()),
            Effect::Lug(LugEffect::new(0.5, 0.3).unwrap()),
            Effect::WheelShape(WheelShape::with_depth(2.5, 1.4).unwrap()),
            Effect::Speed(SpeedEffect::new(0.1, 0.01).unwrap()),
            Effect::Bulldozing(Bulldozing::new(0.6, Bulldozing::JLU2A_UNIT_WEIGHT_N_M3).unwrap()),
            Effect::LoadSinkage(LoadSinkage::new(0.1, LoadSinkage::W_REF_N).unwrap()),
        ])
        .unwrap();
        Model::new(soil, stress, effects).unwrap()
    }

    pub(super) fn wheels() -> Vec<(&'static str, Wheel)> {
        let lugs = Some(Lugs::new(16, 0.01, 0.003).unwrap());
        vec![
            ("smooth cylinder", Wheel::cylinder(0.15, 0.11).unwrap()),
            (
                "lugged cylinder",
                Wheel::new(0.15, 0.11, ShapeKind::Cylinder, None, lugs).unwrap(),
            ),
            (
                "smooth drum",
                Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), None).unwrap(),
            ),
            (
                "lugged drum",
                Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), lugs).unwrap(),
            ),
        ]
    }

    /// Implicit derivatives against central finite differences of full solves (relative step
    /// 1e-4 of the parameter's scale), for every parameter of a model with every effect, on
    /// smooth/lugged × cylinder/drum wheels, at three slips and two loads. Compared per unit
    /// relative change of the parameter: |implicit − FD|·scale ≤ 1e-5·|FD|·scale + 1e-8·Q, where
    /// Q is the quantity's own magnitude (z, the load for drawbar pull, load·r for torque). The
    /// FD's own error is up to about 1e-6 relative (solve tolerance 1e-10 over the step 1e-4);
    /// the worst case seen is 1e-2 of this tolerance.
    #[test]
    fn implicit_derivatives_match_finite_differences_of_full_solves() {
        let mut compared = 0;
        for n in [1.0, 1.3] {
            let model = full_model(n);
            let params = model.parameters();
            let names: Vec<&str> = params.iter().map(|p| p.name).collect();
            for (label, wheel) in wheels() {
                for (w, s) in [(30.0, 0.1), (80.0, 0.3), (60.0, 0.6)] {
                    let pt = OperatingPoint::new(w, s, 0.02).unwrap();
                    let sens = model.sensitivities(&wheel, &pt, &names).unwrap();
                    assert_eq!(sens.base, solved(&model, &wheel, &pt));
                    let mags = [sens.base.sinkage_m, w, w * wheel.radius_m()];
                    for (i, p) in params.iter().enumerate() {
                        let h = 1e-4 * param_scale(p);
                        let at = |v: f64| {
                            let m = model.with_parameters(&[(p.name, v)]).unwrap();
                            solved(&m, &wheel, &pt)
                        };
                        let (hi, lo) = (at(p.value + h), at(p.value - h));
                        let fd = [
                            (hi.sinkage_m - lo.sinkage_m) / (2.0 * h),
                            (hi.drawbar_n - lo.drawbar_n) / (2.0 * h),
                            (hi.torque_nm - lo.torque_nm) / (2.0 * h),
                        ];
                        let got = [
                            sens.d_sinkage_m[i],
                            sens.d_drawbar_n[i],
                            sens.d_torque_nm[i],
                        ];
                        let scale = param_scale(p);
                        for q in 0..3 {
                            let err = (got[q] - fd[q]).abs() * scale;
                            let tol = 1e-5 * fd[q].abs() * scale + 1e-8 * mags[q];
                            assert!(
                                err <= tol,
                                "{label}, n={n}, W={w}, s={s}, d(quantity {q})/d{}: implicit {} vs FD {} (err {err:e} > tol {tol:e})",
                                p.name,
                                got[q],
                                fd[q]
                            );
                            compared += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(compared, 2 * 4 * 3 * 18 * 3);
    }

    /// The partial derivatives through the strips' constants (one forward-mode pass of the
    /// quadrature, ∂/∂z in the same pass but on a crowned drum) against differences of whole
    /// force evaluations, for every parameter of a model with every effect (and with every
    /// effect but `wheel_shape`, and also without the exponent's effects, so that n = 1 takes
    /// the power's shortcut), Bekker and Reece soils at n = 0.8, 1 and 1.3, on the four
    /// wheels, at a bound (b0 = 0: one-sided) and away from it, at three slips and loads. Both
    /// take the same parameter steps, so they differ only by the second-order error of the
    /// force differences (step 1e-5 of the scale): |tangent − difference| is at most
    /// 1e-6·|difference| plus 1e-9·Q per unit scale, Q as in the test above. A sign or a missing term in the
    /// tangent (a node weight, the shear's exponent, the bulldozing wedge) is off by far more.
    #[test]
    fn tangent_partials_match_force_differences() {
        use crate::sensitivity::Partials;
        let reece = |n: f64| {
            let r = ReeceParams {
                kc_prime: 9.0,
                kphi_prime: 420.0,
                n,
                c: 170.0,
                phi_deg: 35.0,
                k: 0.018,
                density_kg_m3: 1600.0,
            };
            let m = full_model(n);
            Model::new(Soil::reece(r, 9.80665).unwrap(), *m.stress(), *m.effects()).unwrap()
        };
        let mut compared = 0;
        let mut tangents_used = 0;
        for n in [0.8, 1.0, 1.3] {
            let flat = full_model(n);
            let flat = flat
                .with_effects(flat.effects().without(EffectId::WheelShape))
                .unwrap();
            // Without the two effects that move n with slip and load, n stays the soil's (at
            // n = 1 the power's shortcut).
            let constant_n = flat
                .with_effects(
                    flat.effects()
                        .without(EffectId::SlipSinkage)
                        .without(EffectId::LoadSinkage),
                )
                .unwrap();
            for model in [
                full_model(n),
                full_model(n).with_parameters(&[("b0", 0.0)]).unwrap(),
                reece(n),
                // Drums without a crown: one strip whose ∂/∂z is in the tangent pass too.
                flat,
                constant_n,
            ] {
                let params = model.parameters();
                let names: Vec<&str> = params.iter().map(|p| p.name).collect();
                for (label, wheel) in wheels() {
                    for (w, s) in [(30.0, 0.1), (80.0, 0.3), (60.0, 0.6)] {
                        let pt = OperatingPoint::new(w, s, 0.02).unwrap();
                        let base = solved(&model, &wheel, &pt);
                        let by = |partials| {
                            model
                                .sensitivities_with(&wheel, &pt, &base, &names, partials)
                                .unwrap()
                        };
                        let ((t, taken), (d, by_differences)) =
                            (by(Partials::Tangents), by(Partials::Differences));
                        assert_eq!(by_differences.parameters_by_tangents, 0);
                        assert!(!by_differences.sinkage_by_tangents);
                        let crowned = wheel.shape() == ShapeKind::Drum
                            && model.effects().contains(EffectId::WheelShape);
                        // Every parameter but the crown's two on a crowned drum goes through
                        // the tangents, and ∂/∂z too unless the drum is crowned.
                        assert_eq!(
                            taken.parameters_by_tangents,
                            params.len() - if crowned { 2 } else { 0 },
                            "{label}"
                        );
                        assert_eq!(taken.sinkage_by_tangents, !crowned, "{label}");
                        tangents_used += taken.parameters_by_tangents;
                        let mags = [base.sinkage_m, w, w * wheel.radius_m()];
                        for (i, p) in params.iter().enumerate() {
                            let scale = param_scale(p);
                            let pairs = [
                                (t.d_sinkage_m[i], d.d_sinkage_m[i]),
                                (t.d_drawbar_n[i], d.d_drawbar_n[i]),
                                (t.d_torque_nm[i], d.d_torque_nm[i]),
                            ];
                            for (q, (a, b)) in pairs.into_iter().enumerate() {
                                let err = (a - b).abs() * scale;
                                let tol = 1e-6 * b.abs() * scale + 1e-9 * mags[q];
                                assert!(
                                    err <= tol,
                                    "{label}, n={n}, W={w}, s={s}, d(quantity {q})/d{}: tangent {a} vs difference {b} (err {err:e} > tol {tol:e})",
                                    p.name
                                );
                                compared += 1;
                            }
                        }
                    }
                }
            }
        }
        assert_eq!(compared, 3 * (3 * 18 + 16 + 14) * 4 * 3 * 3);
        // Per n: three models with every effect (two cylinders of 18 and two crowned drums of
        // 16 by the tangents), one without the crown (four wheels of 16) and one without the
        // crown and the exponent's effects (four of 14), three points each.
        assert_eq!(
            tangents_used,
            3 * 3 * (3 * (2 * 18 + 2 * 16) + 4 * 16 + 4 * 14)
        );
    }

    /// At the rim radius (the deepest sinkage the solver takes) ∂/∂z in the tangent pass is
    /// the slope from below, as the one-sided force difference takes it; a base with no
    /// sinkage (0, negative, NaN) is refused, not differentiated into NaN.
    #[test]
    fn tangent_partials_at_the_rim_radius_and_bad_bases() {
        use crate::sensitivity::Partials;
        let model = full_model(1.0);
        let params = model.parameters();
        let names: Vec<&str> = params.iter().map(|p| p.name).collect();
        let wheel = wheels()[0].1;
        let pt = OperatingPoint::new(60.0, 0.3, 0.02).unwrap();
        let mut base = solved(&model, &wheel, &pt);
        base.sinkage_m = wheel.radius_m();
        let by = |base: &Prediction, partials| {
            model.sensitivities_with(&wheel, &pt, base, &names, partials)
        };
        let (t, taken) = by(&base, Partials::Tangents).unwrap();
        let (d, _) = by(&base, Partials::Differences).unwrap();
        assert!(taken.sinkage_by_tangents);
        for (i, name) in names.iter().enumerate() {
            for (a, b) in [
                (t.d_sinkage_m[i], d.d_sinkage_m[i]),
                (t.d_drawbar_n[i], d.d_drawbar_n[i]),
            ] {
                assert!(a.is_finite(), "{name}: {a}");
                assert!(
                    (a - b).abs() <= 1e-4 * b.abs() + 1e-12,
                    "{name}: tangent {a} vs difference {b}"
                );
            }
        }
        for z in [0.0, -1e-3, f64::NAN] {
            let mut bad = base;
            bad.sinkage_m = z;
            assert!(matches!(
                model.sensitivities_at(&wheel, &pt, &bad, &names),
                Err(SensitivityError::NotConverged(_))
            ));
        }
    }

    /// At a bound (b0 = 0, kc = 0, lug thrust 0) the derivative is one-sided and still agrees
    /// with a one-sided difference of full solves; an unknown name and a diverging base solve
    /// are refused.
    #[test]
    fn one_sided_at_bounds_and_refusals() {
        let model = full_model(1.0)
            .with_parameters(&[("b0", 0.0), ("b1", 0.0), ("kc", 0.0), ("lug.thrust", 0.0)])
            .unwrap();
        let wheel = wheels()[1].1;
        let pt = OperatingPoint::new(60.0, 0.3, 0.02).unwrap();
        let names = ["b0", "kc", "lug.thrust"];
        let sens = model.sensitivities(&wheel, &pt, &names).unwrap();
        for (i, (name, dir)) in [("b0", -1.0), ("kc", 1.0), ("lug.thrust", 1.0)]
            .into_iter()
            .enumerate()
        {
            let h = 1e-4 * dir;
            let m1 = model.with_parameters(&[(name, h)]).unwrap();
            let m2 = model.with_parameters(&[(name, 2.0 * h)]).unwrap();
            let (p0, p1, p2) = (
                solved(&model, &wheel, &pt),
                solved(&m1, &wheel, &pt),
                solved(&m2, &wheel, &pt),
            );
            let fd = |a: f64, b: f64, c: f64| (-3.0 * a + 4.0 * b - c) / (2.0 * h);
            let want = fd(p0.drawbar_n, p1.drawbar_n, p2.drawbar_n);
            let got = sens.d_drawbar_n[i];
            assert!(
                (got - want).abs() <= 1e-4 * want.abs() + 1e-9,
                "{name}: {got} vs {want}"
            );
            let want_z = fd(p0.sinkage_m, p1.sinkage_m, p2.sinkage_m);
            assert!(
                (sens.d_sinkage_m[i] - want_z).abs() <= 1e-4 * want_z.abs() + 1e-12,
                "{name}: {} vs {want_z}",
                sens.d_sinkage_m[i]
            );
        }
        assert!(matches!(
            model.sensitivities(&wheel, &pt, &["a2"]),
            Err(SensitivityError::UnknownParameter(ModelError::UnknownParameter(n))) if n == "a2"
        ));
        let heavy = OperatingPoint::new(1e7, 0.3, 0.02).unwrap();
        assert!(matches!(
            model.sensitivities(&wheel, &heavy, &["a0"]),
            Err(SensitivityError::NotConverged(Solve::Infeasible { .. }))
        ));
    }

    /// At tiny non-zero values (1e-9 of the bound width, or of a typical kc / c where the
    /// range is unbounded; a1 = 1e-13, thrust = 1e-12 as a reviewer found them) the step must
    /// not shrink with the value: a step of 1e-5·|value| left kc + h equal to kc in the
    /// pressure kc/b + kphi (∂z/∂kc came out 0, true −1.35e-7 m per unit kc on a smooth
    /// cylinder at 60 N, s = 0.3) and a1's derivative 40 % wrong. Compared with second-order
    /// forward differences of full solves with a step of 1e-4 of the range (1 for kc, 0.1 Pa
    /// for c; 1e-3 was too coarse for the torque's curvature in a1):
    /// |implicit − FD| ≤ 1e-4·|FD| + 1e-8·Q/range, Q as in the test above.
    #[test]
    fn tiny_nonzero_values_get_a_usable_step() {
        let cases: [(&str, f64, f64); 11] = [
            ("kc", 1e-9, 1.0),
            ("c", 1e-9, 0.1),
            ("a0", 1e-9, 1e-4),
            ("a1", 1e-13, 2e-4),
            ("a1", 2e-9, 2e-4),
            ("b1", 2e-9, 2e-4),
            ("lug.thrust", 1e-12, 1e-4),
            ("slip_sinkage.n1", 2e-9, 2e-4),
            ("speed.alpha", 1e-9, 1e-4),
            ("bulldozing.coefficient", 2e-9, 2e-4),
            ("load_sinkage.beta", 6e-10, 6e-5),
        ];
        let pt = OperatingPoint::new(60.0, 0.3, 0.02).unwrap();
        let mut nonzero = 0;
        for (label, wheel) in wheels().into_iter().take(2) {
            for (name, value, h) in cases {
                let model = full_model(1.0).with_parameters(&[(name, value)]).unwrap();
                let sens = model.sensitivities(&wheel, &pt, &[name]).unwrap();
                let at = |v: f64| {
                    let m = model.with_parameters(&[(name, v)]).unwrap();
                    solved(&m, &wheel, &pt)
                };
                let (p0, p1, p2) = (at(value), at(value + h), at(value + 2.0 * h));
                let fd = |a: f64, b: f64, c: f64| (-3.0 * a + 4.0 * b - c) / (2.0 * h);
                let want = [
                    fd(p0.sinkage_m, p1.sinkage_m, p2.sinkage_m),
                    fd(p0.drawbar_n, p1.drawbar_n, p2.drawbar_n),
                    fd(p0.torque_nm, p1.torque_nm, p2.torque_nm),
                ];
                let got = [
                    sens.d_sinkage_m[0],
                    sens.d_drawbar_n[0],
                    sens.d_torque_nm[0],
                ];
                let mags = [p0.sinkage_m, 60.0, 60.0 * wheel.radius_m()];
                for q in 0..3 {
                    let range = h * 1e4;
                    let tol = 1e-4 * want[q].abs() + 1e-8 * mags[q] / range;
                    assert!(
                        (got[q] - want[q]).abs() <= tol,
                        "{label}, d(quantity {q})/d{name} at {value:e}: implicit {:e} vs FD {:e} (tol {tol:e})",
                        got[q],
                        want[q]
                    );
                    if want[q].abs() > 1e3 * tol {
                        nonzero += 1;
                    }
                }
            }
        }
        // Most of these derivatives are far from 0, so a 0 would not pass.
        assert!(nonzero >= 40, "{nonzero} clearly non-zero derivatives");
    }

    /// A warm start from the solution (or near it) converges to the same sinkage in fewer
    /// evaluations; a nonsense guess falls back to the cold start.
    #[test]
    fn solve_from_warm_start() {
        let model = full_model(1.0);
        let wheel = wheels()[3].1;
        let pt = OperatingPoint::new(60.0, 0.3, 0.02).unwrap();
        let cold = solved(&model, &wheel, &pt);
        let warm = match model.solve_from(&wheel, &pt, cold.sinkage_m * 1.01) {
            Solve::Converged(p) => p,
            other => panic!("{other}"),
        };
        assert!((warm.sinkage_m - cold.sinkage_m).abs() < 1e-9 * cold.sinkage_m);
        assert!(
            warm.evaluations < cold.evaluations,
            "{} vs {}",
            warm.evaluations,
            cold.evaluations
        );
        // Sensitivities at the warm prediction equal those of a cold solve to the solve's
        // tolerance.
        let names = ["a0", "n", "lug.thrust"];
        let a = model.sensitivities(&wheel, &pt, &names).unwrap();
        let b = model.sensitivities_at(&wheel, &pt, &warm, &names).unwrap();
        for i in 0..names.len() {
            assert!((a.d_drawbar_n[i] - b.d_drawbar_n[i]).abs() < 1e-6 * a.d_drawbar_n[i].abs());
        }
        assert_eq!(
            model.solve_from(&wheel, &pt, f64::NAN),
            model.solve(&wheel, &pt)
        );
        assert_eq!(
            model.solve_from(&wheel, &pt, -1.0),
            model.solve(&wheel, &pt)
        );
    }
}

/// The two effects added for the discovery, and `acts_on` of every effect.
mod new_effects {
    use super::*;

    fn lugged_drum() -> Wheel {
        Wheel::new(
            0.15,
            0.11,
            ShapeKind::Drum,
            Some(0.135),
            Some(Lugs::new(16, 0.01, 0.003).unwrap()),
        )
        .unwrap()
    }

    fn bulldozing(k: f64) -> Effect {
        Effect::Bulldozing(Bulldozing::new(k, Bulldozing::JLU2A_UNIT_WEIGHT_N_M3).unwrap())
    }

    /// R_b by hand at a fixed sinkage: φ = 35°, c = 170 Pa, γ = 15 696 N/m³, b = 0.11 m,
    /// z = 0.02 m, κ = 0.8. Nφ = tan²(62.5°) = 3.690172; R_b = κ·b·(2c·z·√Nφ + ½γz²Nφ)
    /// = 0.8·0.11·(13.062 + 11.584) = 2.16887 N. The forces at that sinkage lose exactly R_b in
    /// drawbar pull and nothing in load or torque.
    #[test]
    fn bulldozing_force_by_hand_at_a_fixed_sinkage() {
        let n_phi = 62.5f64.to_radians().tan().powi(2);
        assert!((n_phi - 3.690172).abs() < 1e-6);
        let hand = 0.8 * 0.11 * (2.0 * 170.0 * 0.02 * n_phi.sqrt() + 0.5 * 15_696.0 * 4e-4 * n_phi);
        assert!((hand - 2.16887).abs() < 1e-4, "{hand}");
        let base = Model::classical(lunar(), stress(0.4, 0.3));
        let bull = base
            .with_effects(Effects::new([bulldozing(0.8)]).unwrap())
            .unwrap();
        let wheel = smooth();
        let p = point(60.0, 0.3);
        let (a, b) = (base.forces(&wheel, &p, 0.02), bull.forces(&wheel, &p, 0.02));
        assert!(((a.drawbar_n - b.drawbar_n) - hand).abs() < 1e-12 * hand.max(1.0));
        assert_eq!(a.load_n, b.load_n);
        assert_eq!(a.torque_nm, b.torque_nm);
        let Effect::Bulldozing(e) = bulldozing(0.8) else {
            unreachable!()
        };
        let direct = e.resistance_n(170.0, 35f64.to_radians(), 0.11, 0.02);
        assert!((direct - hand).abs() < 1e-12);
        // On a drum with wheel_shape it is summed over the strips that touch: less than the
        // full-width value of the centre-plane sinkage, more than nothing.
        let shape = Effect::WheelShape(WheelShape::default());
        let drum = Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), None).unwrap();
        let with_shape = base.with_effects(Effects::new([shape]).unwrap()).unwrap();
        let both = base
            .with_effects(Effects::new([shape, bulldozing(0.8)]).unwrap())
            .unwrap();
        let loss =
            with_shape.forces(&drum, &p, 0.02).drawbar_n - both.forces(&drum, &p, 0.02).drawbar_n;
        assert!(loss > 0.2 * hand && loss < hand, "{loss} vs {hand}");
    }

    /// load_sinkage: n_eff = n + β·ln(W/W_ref), nothing at W_ref, deeper above it for β > 0,
    /// and clipped into (0, 2.5].
    #[test]
    fn load_sinkage_exponent_and_its_effect() {
        let ls = |beta| {
            Model::new(
                lunar(),
                stress(0.4, 0.3),
                Effects::new([Effect::LoadSinkage(LoadSinkage::new(beta, 50.0).unwrap())]).unwrap(),
            )
            .unwrap()
        };
        let base = Model::classical(lunar(), stress(0.4, 0.3));
        let m = ls(0.2);
        let at = |w| OperatingPoint::new(w, 0.2, 0.01).unwrap();
        assert!((m.sinkage_exponent_at(&at(100.0)) - (1.0 + 0.2 * 2f64.ln())).abs() < 1e-15);
        assert_eq!(m.sinkage_exponent_at(&at(50.0)), 1.0);
        assert_eq!(
            m.solve(&smooth(), &at(50.0)),
            base.solve(&smooth(), &at(50.0))
        );
        // β > 0: heavier than W_ref, larger exponent, deeper (z < 1 m); lighter, shallower.
        let z = |m: &Model, w| solved(m, &smooth(), &at(w)).sinkage_m;
        assert!(z(&m, 90.0) > z(&base, 90.0));
        assert!(z(&m, 20.0) < z(&base, 20.0));
        // Clipping: a tiny n with a light load stays above N_EFF_MIN.
        let soft = Model::new(
            Soil::new(SoilParams {
                n: 0.1,
                ..lunar().params()
            })
            .unwrap(),
            stress(0.4, 0.3),
            Effects::new([Effect::LoadSinkage(LoadSinkage::new(0.3, 50.0).unwrap())]).unwrap(),
        )
        .unwrap();
        assert_eq!(soft.sinkage_exponent_at(&at(1.0)), LoadSinkage::N_EFF_MIN);
        // Standing still, the exponent is taken at the wheel's own load.
        let still = |m: &Model, w| match m.static_sinkage(&smooth(), &at(w)) {
            StaticSinkage::Converged { sinkage_m } => sinkage_m,
            other => panic!("{other:?}"),
        };
        assert!(still(&m, 90.0) > still(&base, 90.0));
        assert_eq!(still(&m, 50.0), still(&base, 50.0));
    }

    /// Each effect, added to the classical model at a point where it applies, changes exactly
    /// the quantities `acts_on` names (by more than 1e-6 relative) and leaves the others equal.
    #[test]
    fn each_effect_changes_exactly_what_acts_on_says() {
        let base = Model::classical(lunar(), stress(0.4, 0.3));
        let wheel = lugged_drum();
        // Away from every effect's neutral point: slip ≠ 0, speed ≠ v_ref, load ≠ W_ref.
        let p = OperatingPoint::new(80.0, 0.4, 0.03).unwrap();
        let b = solved(&base, &wheel, &p);
        for id in EffectId::ALL {
            let m = base
                .with_effects(Effects::new([id.default_effect()]).unwrap())
                .unwrap();
            let e = solved(&m, &wheel, &p);
            let moved = |a: f64, c: f64| ((a - c) / a).abs() > 1e-6;
            let changed = [
                (Quantity::Sinkage, moved(b.sinkage_m, e.sinkage_m)),
                (Quantity::Drawbar, moved(b.drawbar_n, e.drawbar_n)),
                (Quantity::Torque, moved(b.torque_nm, e.torque_nm)),
            ];
            for (q, c) in changed {
                assert_eq!(
                    c,
                    id.acts_on().contains(&q),
                    "{id} on {q}: base {b:?} vs with effect {e:?}"
                );
            }
            // Unchanged means equal to rounding, not merely small.
            for q in [Quantity::Sinkage, Quantity::Torque] {
                if !id.acts_on().contains(&q) {
                    let (x, y) = match q {
                        Quantity::Sinkage => (b.sinkage_m, e.sinkage_m),
                        _ => (b.torque_nm, e.torque_nm),
                    };
                    assert!(((x - y) / x).abs() < 1e-12, "{id} on {q}: {x} vs {y}");
                }
            }
        }
    }
}

/// The exit-angle branch (θ2 = (b0 + b1·s)·θ1 < 0) against an independent computation: the
/// Wong-Reece integrals written out directly and integrated by composite 5-point
/// Gauss-Legendre (nodes typed in, not computed) on panels graded as t⁴ towards both ends of
/// each branch, where σ behaves like a power of the distance to θ1 or θ2.
mod exit_angle {
    use super::*;

    const GL5: [(f64, f64); 5] = [
        (0.0, 0.568_888_888_888_888_9),
        (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
        (0.906_179_845_938_664, 0.236_926_885_056_189_1),
    ];

    /// ∫_a^b f on 2·64 panels graded as t⁴ from both ends towards the middle.
    fn integrate(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        let half = 0.5 * (b - a);
        let m = 64;
        let edge = |k: usize| half * (k as f64 / m as f64).powi(4);
        let mut sum = 0.0;
        for k in 0..m {
            let (u0, u1) = (edge(k), edge(k + 1));
            for (lo, hi) in [(a + u0, a + u1), (b - u1, b - u0)] {
                let (c, h) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                sum += GL5.iter().map(|&(x, w)| w * h * f(c + h * x)).sum::<f64>();
            }
        }
        sum
    }

    struct Case {
        n: f64,
        s: f64,
        b0: f64,
        b1: f64,
        z: f64,
    }

    /// (W, DP, T) of a smooth cylinder r = 0.15 m, b = 0.11 m on lunar soil, a0 = 0.4, a1 = 0.3.
    fn reference(c: &Case) -> (f64, f64, f64) {
        let (r, b, kc, kphi, coh, phi, k) = (0.15, 0.11, 1400.0, 820_000.0, 170.0, 35f64, 0.018);
        let th1 = (1.0 - c.z / r).acos();
        let thm = (0.4 + 0.3 * c.s) * th1;
        let th2 = (c.b0 + c.b1 * c.s) * th1;
        let keq = kc / b + kphi;
        let front = |t: f64| keq * (r * (t.cos() - th1.cos())).max(0.0).powf(c.n);
        let rear = |t: f64| {
            let eq = th1 - (t - th2) / (thm - th2) * (th1 - thm);
            keq * (r * (eq.cos() - th1.cos())).max(0.0).powf(c.n)
        };
        let tau = |t: f64, sigma: f64| {
            let j = r * ((th1 - t) - (1.0 - c.s) * (th1.sin() - t.sin()));
            (coh + sigma * phi.to_radians().tan()) * (1.0 - (-j / k).exp())
        };
        let sum = |g: &dyn Fn(f64, f64) -> f64| {
            integrate(&|t| g(t, front(t)), thm, th1) + integrate(&|t| g(t, rear(t)), th2, thm)
        };
        let w = r * b * sum(&|t, sg| sg * t.cos() + tau(t, sg) * t.sin());
        let dp = r * b * sum(&|t, sg| tau(t, sg) * t.cos() - sg * t.sin());
        let tq = r * r * b * sum(&|t, sg| tau(t, sg));
        (w, dp, tq)
    }

    /// Forces at fixed sinkage to 1e-6 of the load (torque: of load × radius) over n = 0.8,
    /// 1.0, 1.3, slips 0.1–0.7 and exit angles from −0.05·θ1 to −0.6·θ1 (seen: 1e-13 for
    /// n = 1, 1e-7 for n = 0.8, the solver's 8-node arc rule being least accurate there); the
    /// reference integrator itself agrees with the θ2 = 0 tanh-sinh reference of this file to
    /// 1e-12 (seen: 2e-16).
    #[test]
    fn exit_branch_matches_an_independent_quadrature() {
        let cases = [
            Case {
                n: 1.0,
                s: 0.1,
                b0: -0.05,
                b1: 0.0,
                z: 0.01,
            },
            Case {
                n: 1.0,
                s: 0.4,
                b0: -0.2,
                b1: -0.1,
                z: 0.02,
            },
            Case {
                n: 0.8,
                s: 0.7,
                b0: -0.1,
                b1: -0.5,
                z: 0.03,
            },
            Case {
                n: 1.3,
                s: 0.3,
                b0: -0.3,
                b1: 0.2,
                z: 0.015,
            },
            Case {
                n: 1.0,
                s: 0.6,
                b0: -0.6,
                b1: 0.0,
                z: 0.025,
            },
        ];
        for c in &cases {
            let model = Model::classical(
                lunar_n(c.n),
                Stress::new(StressParams {
                    a0: 0.4,
                    a1: 0.3,
                    b0: Some(c.b0),
                    b1: Some(c.b1),
                })
                .unwrap(),
            );
            let p = point(60.0, c.s);
            let f = model.forces(&smooth(), &p, c.z);
            let (w, dp, tq) = reference(c);
            assert!(f.exit_angle_rad < 0.0);
            let tol = 1e-6 * w;
            assert!(
                (f.load_n - w).abs() < tol,
                "n={} s={}: W {} vs {w}",
                c.n,
                c.s,
                f.load_n
            );
            assert!(
                (f.drawbar_n - dp).abs() < tol,
                "n={} s={}: DP {} vs {dp}",
                c.n,
                c.s,
                f.drawbar_n
            );
            assert!(
                (f.torque_nm - tq).abs() < tol * 0.15,
                "n={} s={}: T {} vs {tq}",
                c.n,
                c.s,
                f.torque_nm
            );
            // The exit branch matters: the same point without it differs by far more.
            let no_exit =
                Model::classical(lunar_n(c.n), stress(0.4, 0.3)).forces(&smooth(), &p, c.z);
            assert!((no_exit.load_n - w).abs() > 100.0 * tol);
        }
        // Cross-check of the integrator against the tanh-sinh reference at θ2 = 0.
        let z = 0.02;
        let mine = reference(&Case {
            n: 1.0,
            s: 0.3,
            b0: 0.0,
            b1: 0.0,
            z,
        });
        let theirs = reference::forces(&lunar_case(0.3), z);
        assert!((mine.0 - theirs.0).abs() < 1e-12 * theirs.0);
        assert!((mine.1 - theirs.1).abs() < 1e-12 * theirs.0);
    }

    fn lunar_n(n: f64) -> Soil {
        Soil::new(SoilParams {
            n,
            ..lunar().params()
        })
        .unwrap()
    }
}

#[test]
fn a_drum_s_pressure_sinkage_term_uses_the_width_in_contact() {
    // A drum integrated across its crown: at sinkage z the crown is below the surface out to
    // reach = (b/2)·(z/(R − r_e))^(1/p), and Bekker's kc/b takes the contact width 2·reach.
    // Independent check: a soil with kc moved into kphi as kc/(2·reach) gives the same forces.
    let (r, b, r_e, p) = (0.15, 0.11, 0.135, 2.0);
    let drum = Wheel::new(r, b, ShapeKind::Drum, Some(r_e), None).unwrap();
    let shape = Effects::new([Effect::WheelShape(WheelShape::new(p).unwrap())]).unwrap();
    let soil = |kc: f64, kphi: f64| {
        Soil::new(SoilParams {
            kc,
            kphi,
            n: 1.0,
            c: 170.0,
            phi_deg: 35.0,
            k: 0.018,
        })
        .unwrap()
    };
    let pt = point(60.0, 0.2);
    for (z, kc) in [(0.004, 40_000.0), (0.008, 25_000.0), (0.012, 5_000.0)] {
        let reach = 0.5 * b * (z / (r - r_e)).powf(1.0 / p);
        assert!(
            2.0 * reach < b,
            "the crown is partly out of the soil at z = {z}"
        );
        let with_kc = Model::new(soil(kc, 820_000.0), stress(0.4, 0.15), shape).unwrap();
        let folded = Model::new(
            soil(0.0, 820_000.0 + kc / (2.0 * reach)),
            stress(0.4, 0.15),
            shape,
        )
        .unwrap();
        let (a, f) = (with_kc.forces(&drum, &pt, z), folded.forces(&drum, &pt, z));
        for (x, y, what) in [
            (a.load_n, f.load_n, "load"),
            (a.drawbar_n, f.drawbar_n, "drawbar"),
            (a.torque_nm, f.torque_nm, "torque"),
        ] {
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1e-9),
                "z = {z}, kc = {kc}: {what} {x} vs {y}"
            );
        }
        // With the full width the forces differ (the old rule): the test can fail.
        let full = Model::new(soil(0.0, 820_000.0 + kc / b), stress(0.4, 0.15), shape).unwrap();
        assert!((full.forces(&drum, &pt, z).load_n - a.load_n).abs() > 1e-6 * a.load_n);
    }
}

/// Reece's dimensionless pressure–sinkage form and gravity: two identities the physics
/// implies, checked through the one solver over wheels, slips and effects.
mod reece {
    use super::*;

    const G0: f64 = EARTH_GRAVITY_M_S2;

    /// The four wheel kinds of the sensitivity checks.
    fn wheels() -> Vec<(&'static str, Wheel)> {
        super::sensitivities::wheels()
    }

    /// Every effect (bulldozing's own unit weight set to the soil's ρ·g0, so that the Bekker
    /// twin, which has no density, sees the same wedge).
    fn all_effects(rho: f64) -> Effects {
        Effects::new([
            Effect::SlipSinkage(SlipSinkage::new(0.3).unwrap()),
            Effect::Lug(LugEffect::new(0.5, 0.3).unwrap()),
            Effect::WheelShape(WheelShape::with_depth(2.5, 1.4).unwrap()),
            Effect::Speed(SpeedEffect::new(0.1, 0.01).unwrap()),
            Effect::Bulldozing(Bulldozing::new(0.6, rho * G0).unwrap()),
            Effect::LoadSinkage(LoadSinkage::new(0.1, 40.0).unwrap()),
        ])
        .unwrap()
    }

    fn reece_params(kc_prime: f64, c: f64, n: f64) -> ReeceParams {
        ReeceParams {
            kc_prime,
            kphi_prime: 420.0,
            n,
            c,
            phi_deg: 35.0,
            k: 0.018,
            density_kg_m3: 1600.0,
        }
    }

    fn close(a: f64, b: f64, rel: f64, what: &str) {
        assert!(
            (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-12),
            "{what}: {a} vs {b}"
        );
    }

    /// With n = 1, p = (c·k′c + γ·b·k′φ)·z/b = (kc/b + kphi)·z for kc = c·k′c,
    /// kphi = ρ·g·k′φ: the Reece soil and its Bekker twin predict the same.
    #[test]
    fn with_n_1_reece_equals_the_bekker_soil_kc_c_kc_prime_kphi_rho_g_kphi_prime() {
        let r = reece_params(9.0, 170.0, 1.0);
        let reece = Soil::reece(r, G0).unwrap();
        let bekker = Soil::new(SoilParams {
            kc: r.c * r.kc_prime,
            kphi: r.density_kg_m3 * G0 * r.kphi_prime,
            n: 1.0,
            c: r.c,
            phi_deg: r.phi_deg,
            k: r.k,
        })
        .unwrap();
        for b in [0.05, 0.11, 0.3] {
            close(
                reece.modulus(b, 1.0),
                bekker.modulus(b, 1.0),
                1e-12,
                "modulus",
            );
        }
        // The identity needs the exponent at 1: the effects that move it (slip_sinkage,
        // load_sinkage) are left out; every other effect composes with both forms.
        let keep_n = Effects::new(
            all_effects(r.density_kg_m3)
                .iter()
                .filter(|e| !matches!(e, Effect::SlipSinkage(_) | Effect::LoadSinkage(_))),
        )
        .unwrap();
        for effects in [Effects::none(), keep_n] {
            let mr = Model::new(reece, stress(0.4, 0.2), effects).unwrap();
            let mb = Model::new(bekker, stress(0.4, 0.2), effects).unwrap();
            for (name, wheel) in wheels() {
                for s in [0.0, 0.1, 0.3, 0.6] {
                    let p = point(60.0, s);
                    let (a, b) = (solved(&mr, &wheel, &p), solved(&mb, &wheel, &p));
                    let what = format!("{name} s = {s}");
                    close(a.sinkage_m, b.sinkage_m, 1e-9, &format!("{what} sinkage"));
                    close(a.drawbar_n, b.drawbar_n, 1e-7, &format!("{what} drawbar"));
                    close(a.torque_nm, b.torque_nm, 1e-7, &format!("{what} torque"));
                }
            }
        }
    }

    /// A purely frictional Reece soil (c = 0, k′c = 0): every stress scales with γ = ρ·g, so
    /// the sinkage at load W under gravity G equals the sinkage at W·g0/G under g0, and
    /// drawbar pull and torque scale by G/g0. Checked for the Moon's gravity and twice Earth's.
    #[test]
    fn a_frictional_reece_soil_scales_with_gravity() {
        let r = reece_params(0.0, 0.0, 0.9);
        let earth = Model::new(
            Soil::reece(r, G0).unwrap(),
            stress(0.4, 0.2),
            all_effects(r.density_kg_m3),
        )
        .unwrap();
        for g in [1.62, 2.0 * G0] {
            let there = earth.at_gravity(g, G0).unwrap();
            close(
                there.soil().unit_weight_n_m3().unwrap(),
                r.density_kg_m3 * g,
                1e-12,
                "γ = ρ·g",
            );
            for (name, wheel) in wheels() {
                for s in [0.05, 0.2, 0.5] {
                    let w = 30.0;
                    let a = solved(&there, &wheel, &point(w, s));
                    let b = solved(&earth, &wheel, &point(w * G0 / g, s));
                    let what = format!("g = {g} {name} s = {s}");
                    close(a.sinkage_m, b.sinkage_m, 1e-8, &format!("{what} sinkage"));
                    close(
                        a.drawbar_n,
                        b.drawbar_n * g / G0,
                        1e-6,
                        &format!("{what} drawbar"),
                    );
                    close(
                        a.torque_nm,
                        b.torque_nm * g / G0,
                        1e-6,
                        &format!("{what} torque"),
                    );
                }
            }
        }
    }

    /// A Bekker soil under another gravity: kc held, kphi and bulldozing's unit weight scaled.
    #[test]
    fn a_bekker_soil_at_another_gravity_scales_kphi_and_keeps_kc() {
        let m = Model::new(lunar(), stress(0.4, 0.2), all_effects(1600.0)).unwrap();
        let moon = m.at_gravity(1.62, G0).unwrap();
        assert_eq!(moon.soil().kc(), lunar().kc());
        close(
            moon.soil().kphi(),
            lunar().kphi() * 1.62 / G0,
            1e-12,
            "kphi",
        );
        let bull = moon.effects().bulldozing.unwrap();
        close(
            bull.unit_weight_n_m3(),
            1600.0 * 1.62,
            1e-12,
            "bulldozing γ",
        );
        let ls = moon.effects().load_sinkage.unwrap();
        close(ls.w_ref_n(), 40.0 * 1.62 / G0, 1e-12, "load_sinkage W_ref");
        // Back to Earth is the identity.
        let back = moon.at_gravity(G0, 1.62).unwrap();
        close(back.soil().kphi(), lunar().kphi(), 1e-12, "round trip");
        assert!(m.at_gravity(0.0, G0).is_err(), "no gravity is refused");
    }

    /// The plate pressure of a Reece soil at exponents other than 1, against Reece's formula
    /// written out here: p = (c·k′c + ρ·g·b·k′φ)·(z/b)ⁿ.
    #[test]
    fn reece_pressure_is_reeces_formula_at_any_exponent() {
        for n in [0.6, 1.0, 1.3, 2.0] {
            let r = reece_params(9.0, 170.0, n);
            for g in [1.62, G0] {
                let soil = Soil::reece(r, g).unwrap();
                for (b, z) in [(0.05, 0.01), (0.11, 0.03), (0.3, 0.002)] {
                    let direct = (r.c * r.kc_prime + r.density_kg_m3 * g * b * r.kphi_prime)
                        * (z / b).powf(n);
                    close(soil.bekker_pressure_pa(b, z), direct, 1e-12, "p(z)");
                }
            }
        }
    }

    /// A Bekker soil with bulldozing goes to any gravity the soil allows: the wedge's derived
    /// unit weight is not held to the file setting's terrestrial range.
    #[test]
    fn a_bekker_model_with_bulldozing_goes_to_a_small_gravity() {
        let m = Model::new(lunar(), stress(0.4, 0.2), all_effects(1600.0)).unwrap();
        let there = m.at_gravity(0.4, G0).unwrap();
        let b = there.effects().bulldozing.unwrap();
        close(b.unit_weight_n_m3(), 1600.0 * 0.4, 1e-12, "γ at 0.4 m/s²");
        // Its κ can still be moved (a fit or the sensitivities at that gravity), keeping γ;
        // a κ out of bounds is still refused.
        let moved = there
            .with_parameters(&[("bulldozing.coefficient", 0.9)])
            .unwrap();
        let b2 = moved.effects().bulldozing.unwrap();
        assert_eq!(b2.coefficient(), 0.9);
        close(b2.unit_weight_n_m3(), 1600.0 * 0.4, 1e-12, "γ kept");
        assert!(
            there
                .with_parameters(&[("bulldozing.coefficient", 3.0)])
                .is_err()
        );
    }

    /// Reece soils validate their moduli and density, and a parameter vector names k′c, k′φ.
    #[test]
    fn reece_soils_are_validated_and_export_their_moduli() {
        assert!(Soil::reece(reece_params(-1.0, 170.0, 1.0), G0).is_err());
        let mut r = reece_params(9.0, 170.0, 1.0);
        r.density_kg_m3 = 1.6;
        let e = Soil::reece(r, G0).unwrap_err().to_string();
        assert!(e.contains("density_kg_m3 = 1.6"), "{e}");
        let soil = Soil::reece(reece_params(9.0, 170.0, 1.0), G0).unwrap();
        let m = Model::classical(soil, stress(0.4, 0.2));
        let names: Vec<&str> = m.parameters().iter().map(|p| p.name).collect();
        assert_eq!(&names[..3], ["kc_prime", "kphi_prime", "n"]);
        let m2 = m.with_parameters(&[("kphi_prime", 500.0)]).unwrap();
        assert_eq!(m2.soil().reece_moduli(), Some((9.0, 500.0, 1600.0)));
        assert!(m.with_parameters(&[("kphi", 1.0)]).is_err());
        assert_eq!(
            m2.soil().spec(),
            SoilSpec::Reece(ReeceParams {
                kphi_prime: 500.0,
                ..reece_params(9.0, 170.0, 1.0)
            })
        );
    }
}
