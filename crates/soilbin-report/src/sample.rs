//! A hand-made report input with every section filled in, for this crate's tests and
//! benchmark (not data: the numbers follow simple made-up laws).

use crate::input::*;

/// Two wheels × two soil states × two loads × three slips × two replicates (48 runs), curves,
/// a stress study, sensitivities, a time series, a fit and a discovery.
pub fn sample_input() -> ReportInput {
    let wheels = vec![
        WheelRow {
            id: "SC".into(),
            shape: "cylinder".into(),
            radius_m: 0.15,
            width_m: 0.1,
            lug_count: 0,
            lug_height_m: 0.0,
            edge_radius_m: None,
        },
        WheelRow {
            id: "LC".into(),
            shape: "cylinder".into(),
            radius_m: 0.15,
            width_m: 0.1,
            lug_count: 12,
            lug_height_m: 0.01,
            edge_radius_m: None,
        },
    ];
    let mut runs = Vec::new();
    let mut curves = Vec::new();
    for w in ["SC", "LC"] {
        for state in ["natural", "loose"] {
            let k = if state == "loose" { 1.5 } else { 1.0 };
            for load in [30.0, 60.0] {
                for (j, slip) in [0.1, 0.2, 0.4].iter().enumerate() {
                    for rep in 0..2 {
                        let z = 0.01 * k * load / 60.0 * (1.0 + slip);
                        let t = 0.05 * load * (0.5 + slip);
                        let dp = load * (slip - 0.15) * 0.5;
                        let q = |f: f64| Quantities {
                            sinkage_m: Some(z * f),
                            drawbar_n: Some(dp * f),
                            torque_nm: Some(t * f),
                            rolling_resistance_n: Some(t * f / 0.15 - dp * f),
                            efficiency: Some(dp * 0.15 * (1.0 - slip) / t),
                        };
                        runs.push(RunRow {
                            trial_id: format!("{w}-{state}-{load}-{j}-{rep}"),
                            batch: "b".into(),
                            condition: format!("{w}-{state}-{load}-{j}"),
                            wheel: w.into(),
                            soil_state: state.into(),
                            load_n: load,
                            slip: *slip + 0.003 * rep as f64,
                            speed_m_s: 0.01 + 0.02 * j as f64,
                            measured: q(1.0 + 0.02 * rep as f64),
                            measured_std: Quantities {
                                sinkage_m: Some(z * 0.02),
                                ..Default::default()
                            },
                            classical: Some(q(0.8)),
                            corrected: Some(q(0.98)),
                        });
                    }
                }
                for model in [ModelKind::Classical, ModelKind::Corrected] {
                    let f = if model == ModelKind::Classical {
                        0.8
                    } else {
                        0.98
                    };
                    let slip: Vec<f64> = (0..20).map(|i| 0.05 + i as f64 * 0.03).collect();
                    let values = slip
                        .iter()
                        .map(|s| Quantities {
                            sinkage_m: Some(0.01 * k * load / 60.0 * (1.0 + s) * f),
                            drawbar_n: Some(load * (s - 0.15) * 0.5 * f),
                            torque_nm: Some(0.05 * load * (0.5 + s) * f),
                            rolling_resistance_n: None,
                            efficiency: Some(
                                (s - 0.15) * 0.5 * 0.15 * (1.0 - s) / (0.05 * (0.5 + s)),
                            ),
                        })
                        .collect::<Vec<_>>();
                    // The corrected curves carry a band of ±8 % (none on efficiency).
                    let bound = |f: f64| -> Vec<Quantities> {
                        values
                            .iter()
                            .map(|v: &Quantities| Quantities {
                                sinkage_m: v.sinkage_m.map(|x| x * f),
                                drawbar_n: v.drawbar_n.map(|x| x + (f - 1.0) * x.abs()),
                                torque_nm: v.torque_nm.map(|x| x * f),
                                rolling_resistance_n: None,
                                efficiency: None,
                            })
                            .collect()
                    };
                    let band = (model == ModelKind::Corrected).then(|| SlipBand {
                        lo: bound(0.92),
                        hi: bound(1.08),
                    });
                    curves.push(SlipCurve {
                        wheel: w.into(),
                        soil_state: state.into(),
                        load_n: load,
                        speed_m_s: 0.01,
                        model,
                        slip,
                        values,
                        band,
                    });
                }
            }
        }
    }
    let profile = |label: &str, scale: f64| {
        let theta: Vec<f64> = (0..50).map(|i| -0.05 + i as f64 * 0.01).collect();
        let sigma = theta
            .iter()
            .map(|t| scale * 2e4 * (1.0 - ((t - 0.15) / 0.3).powi(2)).max(0.0))
            .collect();
        let tau = theta
            .iter()
            .map(|t| scale * 8e3 * (t - 0.02) / 0.4)
            .collect();
        StressProfile {
            label: label.into(),
            theta_rad: theta,
            sigma_pa: sigma,
            tau_pa: tau,
            theta_m_rad: 0.15,
            theta_v_rad: 0.02,
            theta_v_in_contact: true,
            theta_1_rad: 0.44,
            theta_2_rad: -0.05,
        }
    };
    let variations = [
        "n",
        "kphi (kPa/m^n)",
        "r (m)",
        "c (kPa)",
        "φ (deg)",
        "slip (-)",
    ]
    .iter()
    .map(|p| StressVariation {
        parameter: p.to_string(),
        profiles: vec![
            profile(&format!("{p} low"), 0.8),
            profile(&format!("{p} base"), 1.0),
            profile(&format!("{p} high"), 1.2),
        ],
    })
    .collect();
    let time_s: Vec<f64> = (0..400).map(|i| i as f64 * 0.05).collect();
    let theta_v = theta_v_study(&runs, &curves);
    ReportInput {
        title: "Unit-test report".into(),
        notes: vec!["A hand-made input.".into()],
        soilbin_version: "0.1.0".into(),
        classical: ClassicalInfo {
            a0: 0.4123,
            a1: 0.1532,
            runs: 48,
            description: "classical: the Wong-Reece stress distribution with a0 = 0.4123, a1 = 0.1532 calibrated on 48 runs, no effects".into(),
        },
        error_table: vec![ErrorRow {
            wheel: "SC".into(),
            soil_state: "natural".into(),
            quantity: "sinkage".into(),
            runs: 12,
            relative_to_load: 0,
            classical_mean: Some(0.2012),
            classical_worst: Some(0.2157),
            model_mean: Some(0.0511),
            model_worst: None,
            corrected_mean: Some(0.0196),
            corrected_worst: Some(0.0392),
            classical_solved: 12,
            model_solved: Some(12),
            corrected_solved: Some(12),
        }],
        wheels,
        efficiency_table: vec![EfficiencyError {
            wheel: "SC".into(),
            soil_state: "natural".into(),
            runs: 12,
            classical_mean: Some(0.0412),
            classical_worst: Some(0.0987),
            model_mean: None,
            model_worst: None,
            corrected_mean: Some(0.0123),
            corrected_worst: Some(0.0301),
        }],
        batches: vec![BatchProvenance {
            name: "b".into(),
            source_dir: "datasets/b".into(),
            soil: "JLU-2a".into(),
            files: vec![FileRow {
                path: "run-0001.csv".into(),
                size_bytes: 1234,
                sha256: "ab".repeat(32),
                runs: Some(48),
                dropped_rows: Some(3),
                spikes_removed: Some(7),
            }],
            trials: 48,
            dropped_rows: 3,
            spikes_removed: 7,
        }],
        runs,
        curves,
        slip_band: BandInfo {
            level: Some(0.95),
            basis: "the `effects` problem's covariance".into(),
        },
        theta_v: Some(theta_v),
        gravity: None,
        stress: Some(StressStudy {
            description: "SC, natural, 60 N, slip 0.2".into(),
            base: profile("base", 1.0),
            variations,
        }),
        sensitivity: vec![
            SensitivityRow {
                parameter: "n".into(),
                sinkage_elasticity: 1.2,
                rolling_resistance_elasticity: 0.9,
            },
            SensitivityRow {
                parameter: "kc".into(),
                sinkage_elasticity: -0.1,
                rolling_resistance_elasticity: -0.05,
            },
            SensitivityRow {
                parameter: "kphi".into(),
                sinkage_elasticity: -0.7,
                rolling_resistance_elasticity: -0.6,
            },
        ],
        sensitivity_point: "wheel SC, natural soil, 60 N, slip 0.2".into(),
        time_series: Some(TimeSeries {
            trial_id: "LC-natural-60-1-0".into(),
            wheel: "LC".into(),
            lug_count: 12,
            sinkage_m: time_s
                .iter()
                .map(|t| 0.01 * (1.0 - (-t).exp()) + 0.0005 * (t * 6.0).sin())
                .collect(),
            torque_nm: time_s
                .iter()
                .map(|t| 2.0 * (1.0 - (-t).exp()) + 0.1 * (t * 6.0).sin())
                .collect(),
            drawbar_n: time_s
                .iter()
                .map(|t| 5.0 * (1.0 - (-t).exp()) + 0.4 * (t * 6.0).sin())
                .collect(),
            time_s,
            steady_start_s: Some(6.0),
            steady_end_s: Some(18.0),
        }),
        coefficients: vec![CoefficientRow {
            group: "SC".into(),
            name: "a0".into(),
            value: 0.42,
            std_err: Some(0.02),
            ci95: Some((0.38, 0.46)),
            at_bound: false,
            identifiable: true,
            one_sided: None,
        }],
        fits: vec![FitSummary {
            group: "SC".into(),
            points: 48,
            parameters: 3,
            reduced_chi2: 1.1,
            aicc: -20.0,
            bic: -15.0,
            r2: 0.97,
            status: FitStatus::Converged,
        }],
        discovery: Some(Discovery {
            steps: vec![
                DiscoveryStep {
                    label: "classical".into(),
                    gap: 0.4,
                    accepted: true,
                },
                DiscoveryStep {
                    label: "+ slip_sinkage".into(),
                    gap: 0.2,
                    accepted: true,
                },
                DiscoveryStep {
                    label: "+ speed".into(),
                    gap: 0.19,
                    accepted: false,
                },
            ],
            residuals: vec![EffectResiduals {
                effect: "slip_sinkage".into(),
                covariate: "slip (-)".into(),
                quantity: "sinkage residual (mm)".into(),
                x: vec![0.1, 0.2, 0.4],
                before: vec![-1.0, 0.0, 1.5],
                after: vec![0.1, -0.1, 0.05],
            }],
        }),
    }
}

/// A θv study over the sample's runs and curves: θ1 = acos(1 − z/r) of their sinkage (r =
/// 0.15 m), θ2 = −0.1·θ1, the parts of the drawbar pull by a made-up share, one minimum per
/// wheel × state × load × speed (the last at the end of its range, with no exit).
fn theta_v_study(runs: &[RunRow], curves: &[SlipCurve]) -> ThetaVStudy {
    let theta1 = |z: f64| (1.0 - z / 0.15).acos();
    let share = |s: f64| (0.5 - s).max(0.0);
    let runs_out = runs
        .iter()
        .map(|r| {
            let z = r.measured.sinkage_m.unwrap_or(0.01);
            let dp = r.measured.drawbar_n.unwrap_or(0.0);
            ThetaVRun {
                trial_id: r.trial_id.clone(),
                wheel: r.wheel.clone(),
                soil_state: r.soil_state.clone(),
                load_n: r.load_n,
                speed_m_s: r.speed_m_s,
                slip: r.slip,
                sinkage_m: z,
                theta_v_rad: (1.0 - r.slip).acos(),
                entry_angle_rad: theta1(z),
                exit_angle_rad: -0.1 * theta1(z),
                theta_v_in_contact: (1.0 - r.slip).acos() <= theta1(z),
                drawbar_above_n: -share(r.slip) * r.load_n * 0.1,
                drawbar_below_n: dp + share(r.slip) * r.load_n * 0.1,
            }
        })
        .collect();
    let out_curves = curves
        .iter()
        .filter(|c| c.model == ModelKind::Corrected)
        .map(|c| {
            let z: Vec<Option<f64>> = c.values.iter().map(|v| v.sinkage_m).collect();
            let above: Vec<Option<f64>> = c
                .slip
                .iter()
                .map(|&s| Some(-share(s) * c.load_n * 0.1))
                .collect();
            let total: Vec<Option<f64>> = c.values.iter().map(|v| v.drawbar_n).collect();
            ThetaVCurve {
                wheel: c.wheel.clone(),
                soil_state: c.soil_state.clone(),
                load_n: c.load_n,
                speed_m_s: c.speed_m_s,
                slip: c.slip.clone(),
                theta_v_rad: c.slip.iter().map(|s| (1.0 - s).acos()).collect(),
                entry_angle_rad: z.iter().map(|z| z.map(theta1)).collect(),
                exit_angle_rad: z.iter().map(|z| z.map(|z| -0.1 * theta1(z))).collect(),
                drawbar_below_n: total
                    .iter()
                    .zip(&above)
                    .map(|(t, a)| Some((*t)? - (*a)?))
                    .collect(),
                drawbar_above_n: above,
                drawbar_n: total,
            }
        })
        .collect();
    let mut minima = Vec::new();
    for w in ["SC", "LC"] {
        for state in ["natural", "loose"] {
            for load in [30.0, 60.0] {
                for (j, speed) in [0.01, 0.03, 0.05].iter().enumerate() {
                    let end = j == 2;
                    let slip = if end { 0.62 } else { 0.2 + 0.0005 * load };
                    minima.push(MarginMinimumRow {
                        wheel: w.into(),
                        soil_state: state.into(),
                        load_n: load,
                        speed_m_s: *speed,
                        runs: 2,
                        slip_lo: 0.05,
                        slip_hi: 0.62,
                        slip: Some(slip),
                        margin_rad: Some(-0.2 - 0.001 * load),
                        theta_v_rad: Some((1.0 - slip).acos()),
                        entry_angle_rad: Some((1.0 - slip).acos() - 0.2 - 0.001 * load),
                        at_range_end: end,
                        exit_slip: (!end).then_some(0.1 + 0.001 * load),
                    });
                }
            }
        }
    }
    ThetaVStudy {
        model: "the sample's made-up model".into(),
        method: "a made-up search".into(),
        runs: runs_out,
        curves: out_curves,
        minima,
    }
}

/// A `--gravity 1.62` study on the sample's corrected curves: at the target the sinkage is
/// 1.1 times and the forces 0.2 times the measured gravity's (made-up factors).
pub fn gravity_study(input: &ReportInput) -> GravityStudy {
    let scale = |q: &Quantities, z: f64, f: f64| Quantities {
        sinkage_m: q.sinkage_m.map(|v| v * z),
        drawbar_n: q.drawbar_n.map(|v| v * f),
        torque_nm: q.torque_nm.map(|v| v * f),
        rolling_resistance_n: q.rolling_resistance_n.map(|v| v * f),
        efficiency: q.efficiency,
    };
    GravityStudy {
        measured_m_s2: 9.81,
        target_m_s2: 1.62,
        basis: "Prediction at 1.62 m/s² (made up).".into(),
        model: "corrected predictions of the sample fit".into(),
        curves: input
            .curves
            .iter()
            .filter(|c| c.model == ModelKind::Corrected)
            .map(|c| GravityCurve {
                wheel: c.wheel.clone(),
                soil_state: c.soil_state.clone(),
                load_n: c.load_n,
                load_at_target_n: c.load_n * 1.62 / 9.81,
                speed_m_s: c.speed_m_s,
                slip: c.slip.clone(),
                measured: c.values.clone(),
                target: c.values.iter().map(|q| scale(q, 1.1, 0.2)).collect(),
            })
            .collect(),
    }
}
