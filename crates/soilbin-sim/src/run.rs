//! One run: its draws (soil, rig error), its steady state from the model, and its log.

use crate::Domain;
use crate::campaign::{Campaign, Plan, PlannedRun, SpikeChannel};
use crate::error::{RunFailure, SimError};
use crate::truth::RunTruth;
use crate::write::{log_header, log_row};
use soilbin_model::rng::Rng;
use soilbin_model::{Model, OperatingPoint, Soil, SoilParams, StaticSinkage};

/// A simulated run: its truth and the bytes of its log.
#[derive(Debug, Clone)]
pub(crate) struct SimulatedRun {
    pub truth: RunTruth,
    pub bytes: Vec<u8>,
}

/// The run's soil: the nominal parameters with run-to-run variability.
fn vary_soil(c: &Campaign, nominal: SoilParams, rng: &mut Rng) -> SoilParams {
    c.variability.soil().draw(nominal, rng)
}

/// Simulate one run.
pub(crate) fn simulate_run(
    c: &Campaign,
    plan: &Plan,
    run: &PlannedRun,
    seed: u64,
) -> Result<SimulatedRun, SimError> {
    let fail = |failure: RunFailure| SimError::Run {
        trial_id: run.trial_id.clone(),
        failure: Box::new(failure),
    };
    let pw = &plan.wheels[run.wheel];
    let wheel = &pw.wheel;
    let nominal = plan
        .soils
        .get(&run.state)
        .ok_or_else(|| fail(RunFailure::NoSoilState(run.state)))?
        .params();
    let effects = plan
        .effects
        .get(&run.state)
        .copied()
        .ok_or_else(|| fail(RunFailure::NoSoilState(run.state)))?;
    let stress = plan
        .stress
        .get(&run.state)
        .copied()
        .ok_or_else(|| fail(RunFailure::NoSoilState(run.state)))?;

    // Draws of the set-up: soil, actual slip and speed.
    let mut setup = Domain::RunSetup.stream(seed, run.index);
    let soil_params = vary_soil(c, nominal, &mut setup);
    let v = &c.variability;
    let slip = (run.slip_set + v.slip_sd * setup.normal_unpaired()).clamp(0.0, 0.98);
    let speed_mm_s =
        (run.speed_set_mm_s * (1.0 + v.speed_rel_sd * setup.normal_unpaired())).max(0.1);
    // Drawn only when the load scatters, so a campaign with a set load keeps its streams.
    let load_set_n = run.load_n;
    let actual;
    let run = if v.load_rel_sd > 0.0 {
        let load =
            (load_set_n * (1.0 + v.load_rel_sd * setup.normal_unpaired())).max(0.05 * load_set_n);
        actual = PlannedRun {
            load_n: load,
            ..run.clone()
        };
        &actual
    } else {
        run
    };

    // Steady state: one physics, the model crate's, for this run's model after the truth forms.
    let formed = crate::forms::apply(
        &c.truth_forms,
        soil_params,
        effects,
        wheel,
        slip,
        speed_mm_s / 1000.0,
    )
    .map_err(|e| fail(RunFailure::TruthForms(e)))?;
    let soil = Soil::new(formed.soil).map_err(|e| fail(RunFailure::Soil(e)))?;
    let model = Model::new(soil, stress, formed.effects).map_err(|e| fail(RunFailure::Model(e)))?;
    let point = OperatingPoint::new(run.load_n, slip, speed_mm_s / 1000.0)
        .map_err(|e| fail(RunFailure::OperatingPoint(e)))?;
    let solve = model.solve(&formed.wheel, &point);
    let p = *solve
        .converged()
        .ok_or_else(|| fail(RunFailure::NoSteadyState(solve)))?;
    // The pre-roll: the wheel standing still under its load, from the same model (a drum's
    // crown is integrated when the truth has wheel_shape on).
    // Standing still the slip is zero: the forms' laws at s = 0.
    let still = crate::forms::apply(
        &c.truth_forms,
        soil_params,
        effects,
        wheel,
        0.0,
        speed_mm_s / 1000.0,
    )
    .map_err(|e| fail(RunFailure::TruthForms(e)))?;
    let still_model = Soil::new(still.soil)
        .and_then(|soil| Model::new(soil, stress, still.effects))
        .map_err(|e| fail(RunFailure::ModelAtRest(e)))?;
    let z0 = match still_model.static_sinkage(&still.wheel, &point) {
        StaticSinkage::Converged { sinkage_m } => sinkage_m,
        other => return Err(fail(RunFailure::NoStaticSinkage(other))),
    };

    // The log.
    let d = &c.design;
    let s = &c.signal;
    let fs = f64::from(d.sample_rate_hz);
    let v_m_s = speed_mm_s / 1000.0;
    let omega = v_m_s / (wheel.radius_m() * (1.0 - slip));
    let t_end = d.pre_roll_s + d.travel_m / v_m_s;
    let rows = ((t_end * fs) - 1e-9).ceil().max(1.0) as u64;
    let ms_per_sample = 1000 / u64::from(d.sample_rate_hz);

    let mut noise = Domain::RunNoise.stream(seed, run.index);
    let mut defects = Domain::RunDefects.stream(seed, run.index);
    // Drawn for every run, so the stream does not depend on the format.
    let bom = defects.chance(d.bom_fraction) && run.format.table().bom;

    let lug = wheel.lugs().map(|l| {
        let o = &s.lug_oscillation;
        (
            f64::from(l.count()),
            o.sinkage_per_lug_height * l.height_m(),
            o.torque_rel * p.torque_nm.abs(),
            o.drawbar_rel * p.drawbar_n.abs() + o.drawbar_abs_n,
        )
    });
    let osc = &s.lug_oscillation;
    let sign = |x: f64| if x < 0.0 { -1.0 } else { 1.0 };
    let spike_sign = [1.0, sign(p.torque_nm), sign(p.drawbar_n)];
    let spike_floor = [
        s.spikes.floor.sinkage_m,
        s.spikes.floor.torque_nm,
        s.spikes.floor.drawbar_n,
    ];
    let spiking: Vec<usize> = s
        .spikes
        .channels
        .iter()
        .map(|ch| match ch {
            SpikeChannel::Sinkage => 0,
            SpikeChannel::Torque => 1,
            SpikeChannel::Drawbar => 2,
        })
        .collect();
    let [rel_lo, rel_hi] = s.spikes.relative;

    let mut text = String::with_capacity(rows as usize * 48 + 1024);
    if bom {
        text.push('\u{feff}');
    }
    log_header(&mut text, c, run, &pw.spec.id);
    let (mut n_spikes, mut n_dropped) = (0u64, 0u64);
    for k in 0..rows {
        let t = k as f64 / fs;
        let tau = t - d.pre_roll_s;
        let (x, theta) = if tau > 0.0 {
            (v_m_s * tau, omega * tau)
        } else {
            (0.0, 0.0)
        };
        let f = 1.0 - (-x / s.transient_m).exp();
        let mut z = z0 + (p.sinkage_m - z0) * f;
        let mut tq = p.torque_nm * f;
        let mut dp = p.drawbar_n * f;
        if let Some((n_lugs, a_z, a_t, a_d)) = lug {
            let phase = n_lugs * theta;
            z += f * a_z * (phase - osc.sinkage_phase_rad).cos();
            tq += f * a_t * (phase - osc.torque_phase_rad).cos();
            dp += f * a_d * (phase - osc.drawbar_phase_rad).cos();
        }
        let clean_vals = [z, tq, dp];
        let mut xv = x;
        let mut th = theta;
        let nz = &s.noise;
        if nz.carriage_x_m > 0.0 {
            xv += nz.carriage_x_m * noise.normal_unpaired();
        }
        if nz.sinkage_m > 0.0 {
            z += nz.sinkage_m * noise.normal_unpaired();
        }
        if nz.wheel_angle_rad > 0.0 {
            th += nz.wheel_angle_rad * noise.normal_unpaired();
        }
        if nz.torque_nm > 0.0 {
            tq += nz.torque_nm * noise.normal_unpaired();
        }
        if nz.drawbar_n > 0.0 {
            dp += nz.drawbar_n * noise.normal_unpaired();
        }
        let mut vals = [z, tq, dp];
        if s.spikes.rate_per_sample > 0.0 {
            for &ch in &spiking {
                if defects.chance(s.spikes.rate_per_sample) {
                    let jump = spike_floor[ch] * defects.range(0.7, 1.3)
                        + defects.range(rel_lo, rel_hi) * clean_vals[ch].abs();
                    vals[ch] += spike_sign[ch] * jump;
                    n_spikes += 1;
                }
            }
        }
        let dropped = if s.dropouts.rate_per_row > 0.0 && defects.chance(s.dropouts.rate_per_row) {
            n_dropped += 1;
            Some(defects.below(5) as usize)
        } else {
            None
        };
        let [z, tq, dp] = vals;
        // The dropped channel is one of the five after time (slots 1..=5).
        let t_s = (k * ms_per_sample) as f64 / 1000.0;
        let row = [t_s, xv, z, th, tq, dp];
        log_row(&mut text, run.format, row, dropped.map(|i| i + 1));
    }

    let truth = RunTruth {
        trial_id: run.trial_id.clone(),
        file: run.file.clone(),
        format: run.format,
        wheel: pw.spec.id.clone(),
        soil_state: run.state.as_str().to_string(),
        load_n: run.load_n,
        load_set_n,
        slip_set: run.slip_set,
        speed_set_mm_s: run.speed_set_mm_s,
        slip,
        speed_mm_s,
        sinkage_m: p.sinkage_m,
        torque_nm: p.torque_nm,
        drawbar_n: p.drawbar_n,
        static_sinkage_m: z0,
        soil: soil_params,
        efficiency: p.efficiency,
        omega_rad_s: omega,
        start_s: d.pre_roll_s,
        transient_m: s.transient_m,
        sample_rate_hz: d.sample_rate_hz,
        rows,
        rows_with_dropout: n_dropped,
        spikes: n_spikes,
        bom,
        truth_form: formed.record,
    };
    Ok(SimulatedRun {
        truth,
        bytes: text.into_bytes(),
    })
}
