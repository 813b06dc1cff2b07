//! [`Campaign::plan`]: a campaign checked value by value and its runs named, one step per
//! function, in the order the first refusal is looked for.

use crate::campaign::{
    Campaign, Plan, PlannedRun, PlannedWheel, SpeedPlan, log_file, plate_file, replicate_file,
    shear_file,
};
use crate::error::SimError;
use soilbin_formats::{SourceFormat, is_calendar_date};
use soilbin_model::{Effects, ModelFile, Soil, SoilState, Stress};
use std::collections::BTreeMap;

impl Campaign {
    /// Check every value and name every run. Each step is a function below, in the order the
    /// first refusal is looked for.
    pub(crate) fn plan(&self) -> Result<Plan, SimError> {
        let (stress, effects) = self.check_header()?;
        let wheels = self.plan_wheels()?;
        let (soils, stress, effects) = self.plan_soils(stress, effects)?;
        let states = self.design_states(&soils)?;
        let wheel_order = self.design_wheels(&wheels)?;
        self.check_design()?;
        self.check_variability()?;
        self.check_signal()?;
        let runs = self.plan_runs(&states, &wheel_order, &wheels)?;
        self.check_truth_forms(&soils)?;
        if runs.len() > 100_000 {
            return Err(SimError::invalid(
                "design",
                format!("{} runs: at most 100000", runs.len()),
            ));
        }
        let model_file = self.model_file(&soils);
        Ok(Plan {
            wheels,
            soils,
            stress,
            effects,
            runs,
            model_file,
        })
    }

    /// The names, gravity, date, stress and effects.
    fn check_header(&self) -> Result<(Stress, Effects), SimError> {
        one_line("campaign", &self.campaign)?;
        one_line("soil", &self.soil)?;
        finite_in("gravity_m_s2", self.gravity_m_s2, |g| g > 0.0, "> 0")?;
        // The rule ingest applies to the header the date is written into.
        if !is_calendar_date(&self.date) {
            return Err(SimError::range(
                "date",
                format!("{:?}", self.date),
                "a calendar date YYYY-MM-DD (e.g. 2011-05-14)",
            ));
        }
        let stress = Stress::new(self.stress).map_err(|source| SimError::Model {
            key: "stress".into(),
            source,
        })?;
        let effects = self.effects.build().map_err(|source| SimError::Model {
            key: "effects".into(),
            source,
        })?;
        Ok((stress, effects))
    }

    /// Every wheel validated (through `WheelSpec::wheel`), ids unique and fit for trial ids.
    fn plan_wheels(&self) -> Result<Vec<PlannedWheel>, SimError> {
        if self.wheels.is_empty() {
            return Err(SimError::invalid(
                "wheel",
                "at least one [[wheel]] is needed",
            ));
        }
        let mut wheels = Vec::new();
        for (i, w) in self.wheels.iter().enumerate() {
            let key = format!("wheel[{i}]");
            if w.id.is_empty() || !w.id.chars().all(|c| c.is_ascii_alphanumeric()) {
                return Err(SimError::invalid(
                    format!("{key}.id"),
                    format!(
                        "{:?} must be letters and digits only (it goes into trial ids)",
                        w.id
                    ),
                ));
            }
            if let Some(name) = &w.name {
                one_line(&format!("{key}.name"), name)?;
            }
            if wheels.iter().any(|p: &PlannedWheel| p.spec.id == w.id) {
                return Err(SimError::invalid(
                    format!("{key}.id"),
                    format!("wheel id {:?} is given twice", w.id),
                ));
            }
            let wheel = w.wheel().map_err(|source| SimError::Model {
                key: key.clone(),
                source,
            })?;
            wheels.push(PlannedWheel {
                spec: w.clone(),
                wheel,
            });
        }
        Ok(wheels)
    }

    /// The nominal soil of every state, with its plate and shear test designs checked.
    /// Every soil state's soil, stress and effects (the campaign's, or the state's own).
    #[allow(clippy::type_complexity)]
    fn plan_soils(
        &self,
        shared_stress: Stress,
        shared: Effects,
    ) -> Result<
        (
            BTreeMap<SoilState, Soil>,
            BTreeMap<SoilState, Stress>,
            BTreeMap<SoilState, Effects>,
        ),
        SimError,
    > {
        let mut soils = BTreeMap::new();
        let mut state_stress = BTreeMap::new();
        let mut state_effects = BTreeMap::new();
        for (name, spec) in &self.soil_states {
            let key = format!("soil_states.{name}");
            let state: SoilState = name.parse().map_err(|source| SimError::Model {
                key: key.clone(),
                source,
            })?;
            let soil = Soil::new(spec.parameters).map_err(|source| SimError::Model {
                key: format!("{key}.parameters"),
                source,
            })?;
            let effects = match &spec.effects {
                None => shared,
                Some(own) => own.build().map_err(|source| SimError::Model {
                    key: format!("{key}.effects"),
                    source,
                })?,
            };
            let stress = match spec.stress {
                None => shared_stress,
                Some(own) => Stress::new(own).map_err(|source| SimError::Model {
                    key: format!("{key}.stress"),
                    source,
                })?,
            };
            state_stress.insert(state, stress);
            soilbin_model::Model::new(soil, stress, effects).map_err(|source| SimError::Model {
                key: format!("{key}.parameters"),
                source,
            })?;
            state_effects.insert(state, effects);
            if let Some(p) = &spec.plate_tests {
                let k = format!("{key}.plate_tests");
                for (i, b) in p.widths_m.iter().enumerate() {
                    finite_in(
                        &format!("{k}.widths_m[{i}]"),
                        *b,
                        |x| x > 0.0 && x <= 1.0,
                        "0 < width <= 1 m",
                    )?;
                }
                finite_in(
                    &format!("{k}.sinkage_min_m"),
                    p.sinkage_min_m,
                    |x| x >= 0.0,
                    ">= 0",
                )?;
                finite_in(
                    &format!("{k}.sinkage_max_m"),
                    p.sinkage_max_m,
                    |x| x > p.sinkage_min_m && x <= 0.5,
                    "sinkage_min_m < sinkage_max_m <= 0.5",
                )?;
                if p.points < 2 {
                    return Err(SimError::range(format!("{k}.points"), p.points, ">= 2"));
                }
                finite_in(
                    &format!("{k}.noise_rel"),
                    p.noise_rel,
                    |x| (0.0..=0.5).contains(&x),
                    "0 <= noise_rel <= 0.5",
                )?;
                if p.replicates < 1 {
                    return Err(SimError::range(
                        format!("{k}.replicates"),
                        p.replicates,
                        ">= 1",
                    ));
                }
                unique_names(
                    &k,
                    p.widths_m.iter().flat_map(|b| {
                        (1..=p.replicates).map(move |r| replicate_file(&plate_file(state, *b), r))
                    }),
                )?;
            }
            if let Some(s) = &spec.shear_tests {
                let k = format!("{key}.shear_tests");
                for (i, sigma) in s.normal_stresses_pa.iter().enumerate() {
                    finite_in(
                        &format!("{k}.normal_stresses_Pa[{i}]"),
                        *sigma,
                        |x| x > 0.0,
                        "> 0 Pa",
                    )?;
                }
                finite_in(
                    &format!("{k}.disp_max_m"),
                    s.disp_max_m,
                    |x| x > 0.0 && x <= 1.0,
                    "0 < disp_max_m <= 1",
                )?;
                if s.points < 2 {
                    return Err(SimError::range(format!("{k}.points"), s.points, ">= 2"));
                }
                finite_in(
                    &format!("{k}.noise_rel"),
                    s.noise_rel,
                    |x| (0.0..=0.5).contains(&x),
                    "0 <= noise_rel <= 0.5",
                )?;
                if s.replicates < 1 {
                    return Err(SimError::range(
                        format!("{k}.replicates"),
                        s.replicates,
                        ">= 1",
                    ));
                }
                unique_names(
                    &k,
                    s.normal_stresses_pa.iter().flat_map(|x| {
                        (1..=s.replicates).map(move |r| replicate_file(&shear_file(state, *x), r))
                    }),
                )?;
            }
            soils.insert(state, soil);
        }
        if soils.is_empty() {
            return Err(SimError::invalid(
                "soil_states",
                "at least one soil state is needed",
            ));
        }
        Ok((soils, state_stress, state_effects))
    }

    /// The soil states the design runs, in order (all of them by default).
    fn design_states(&self, soils: &BTreeMap<SoilState, Soil>) -> Result<Vec<SoilState>, SimError> {
        let d = &self.design;
        let states: Vec<SoilState> = match &d.soil_states {
            None => soils.keys().copied().collect(),
            Some(list) => {
                let mut out = Vec::new();
                for (i, s) in list.iter().enumerate() {
                    let key = format!("design.soil_states[{i}]");
                    let st: SoilState = s.parse().map_err(|source| SimError::Model {
                        key: key.clone(),
                        source,
                    })?;
                    if !soils.contains_key(&st) {
                        return Err(SimError::invalid(
                            key,
                            format!("soil state {s:?} has no [soil_states.{s}]"),
                        ));
                    }
                    if out.contains(&st) {
                        return Err(SimError::invalid(
                            key,
                            format!("soil state {s:?} is given twice"),
                        ));
                    }
                    out.push(st);
                }
                out
            }
        };
        Ok(states)
    }

    /// The wheels the design runs, as indices into `wheels`, in order (all by default).
    fn design_wheels(&self, wheels: &[PlannedWheel]) -> Result<Vec<usize>, SimError> {
        let d = &self.design;
        let wheel_order: Vec<usize> = match &d.wheels {
            None => (0..wheels.len()).collect(),
            Some(list) => {
                let mut out = Vec::new();
                for (i, id) in list.iter().enumerate() {
                    let key = format!("design.wheels[{i}]");
                    let w = wheels
                        .iter()
                        .position(|w| &w.spec.id == id)
                        .ok_or_else(|| {
                            SimError::invalid(&key, format!("no [[wheel]] has id {id:?}"))
                        })?;
                    if out.contains(&w) {
                        return Err(SimError::invalid(
                            key,
                            format!("wheel {id:?} is given twice"),
                        ));
                    }
                    out.push(w);
                }
                out
            }
        };
        Ok(wheel_order)
    }

    /// Loads, slips, speeds, replicates, travel, pre-roll, sample rate, fractions, log length.
    fn check_design(&self) -> Result<(), SimError> {
        let d = &self.design;
        let grid = [
            ("design.loads_N", &d.loads_n),
            ("design.slips", &d.slips),
            ("design.speeds_mm_s", &d.speeds_mm_s),
        ];
        let no_grid = grid.iter().all(|(_, l)| l.is_empty());
        if no_grid && d.trials.is_empty() {
            return Err(SimError::invalid(
                "design",
                "no runs: give loads_N, slips and speeds_mm_s, or [[design.trial]] entries",
            ));
        }
        if !no_grid {
            for (key, list) in grid {
                if list.is_empty() {
                    return Err(SimError::invalid(key, "needs at least one value"));
                }
            }
        }
        for (i, t) in d.trials.iter().enumerate() {
            let key = |k: &str| format!("design.trial[{i}].{k}");
            finite_in(
                &key("load_N"),
                t.load_n,
                |x| (0.5..=999.5).contains(&x),
                "0.5 <= load_N < 999.5 (three digits in trial ids)",
            )?;
            finite_in(
                &key("slip"),
                t.slip,
                |x| (0.0..0.995).contains(&x),
                "0 <= slip < 0.995",
            )?;
            finite_in(
                &key("speed_mm_s"),
                t.speed_mm_s,
                |x| (0.5..=1000.0).contains(&x),
                "0.5 <= speed <= 1000 mm/s",
            )?;
        }
        for (i, w) in d.loads_n.iter().enumerate() {
            finite_in(
                &format!("design.loads_N[{i}]"),
                *w,
                |x| (0.5..=999.5).contains(&x),
                "0.5 <= load_N < 999.5 (three digits in trial ids)",
            )?;
        }
        for (i, s) in d.slips.iter().enumerate() {
            finite_in(
                &format!("design.slips[{i}]"),
                *s,
                |x| (0.0..0.995).contains(&x),
                "0 <= slip < 0.995",
            )?;
        }
        for (i, v) in d.speeds_mm_s.iter().enumerate() {
            finite_in(
                &format!("design.speeds_mm_s[{i}]"),
                *v,
                |x| (0.5..=1000.0).contains(&x),
                "0.5 <= speed <= 1000 mm/s",
            )?;
        }
        if !(1..=99).contains(&d.replicates) {
            return Err(SimError::range(
                "design.replicates",
                d.replicates,
                "1 <= replicates <= 99",
            ));
        }
        finite_in(
            "design.travel_m",
            d.travel_m,
            |x| x > 0.0 && x <= 20.0,
            "0 < travel_m <= 20",
        )?;
        finite_in(
            "design.pre_roll_s",
            d.pre_roll_s,
            |x| (0.5..=60.0).contains(&x),
            "0.5 <= pre_roll_s <= 60",
        )?;
        if d.sample_rate_hz == 0 || 1000 % d.sample_rate_hz != 0 {
            return Err(SimError::range(
                "design.sample_rate_Hz",
                d.sample_rate_hz,
                "a divisor of 1000 (the logs have 1 ms resolution), e.g. 100, 200, 500, 1000",
            ));
        }
        probability("design.generic_fraction", d.generic_fraction)?;
        probability("design.bom_fraction", d.bom_fraction)?;
        let longest_s = d.pre_roll_s
            + d.travel_m / (self.all_speeds_mm_s().fold(f64::INFINITY, f64::min) / 1000.0);
        if longest_s * f64::from(d.sample_rate_hz) > 5e6 {
            return Err(SimError::invalid(
                "design",
                format!(
                    "the slowest run would last {longest_s:.0} s: more than 5 million samples per log"
                ),
            ));
        }
        Ok(())
    }

    /// Run-to-run spreads.
    fn check_variability(&self) -> Result<(), SimError> {
        let v = &self.variability;
        for (k, x) in [
            ("variability.kphi_log_sd", v.kphi_log_sd),
            ("variability.kc_log_sd", v.kc_log_sd),
            ("variability.n_sd", v.n_sd),
            ("variability.c_log_sd", v.c_log_sd),
            ("variability.phi_sd_deg", v.phi_sd_deg),
            ("variability.K_log_sd", v.k_log_sd),
            ("variability.slip_sd", v.slip_sd),
            ("variability.speed_rel_sd", v.speed_rel_sd),
            ("variability.load_rel_sd", v.load_rel_sd),
        ] {
            finite_in(k, x, |x| (0.0..=1.0).contains(&x), "0 <= sd <= 1")?;
        }
        let t = &self.test_variability;
        for (k, x) in [
            ("test_variability.kphi_log_sd", t.kphi_log_sd),
            ("test_variability.kc_log_sd", t.kc_log_sd),
            ("test_variability.n_sd", t.n_sd),
            ("test_variability.c_log_sd", t.c_log_sd),
            ("test_variability.phi_sd_deg", t.phi_sd_deg),
            ("test_variability.K_log_sd", t.k_log_sd),
        ] {
            finite_in(k, x, |x| (0.0..=1.0).contains(&x), "0 <= sd <= 1")?;
        }
        Ok(())
    }

    /// Transient, noise, spikes, dropouts and lug oscillation.
    fn check_signal(&self) -> Result<(), SimError> {
        let s = &self.signal;
        finite_in("signal.transient_m", s.transient_m, |x| x > 0.0, "> 0")?;
        for (k, x) in [
            ("signal.noise.carriage_x_m", s.noise.carriage_x_m),
            ("signal.noise.sinkage_m", s.noise.sinkage_m),
            ("signal.noise.wheel_angle_rad", s.noise.wheel_angle_rad),
            ("signal.noise.torque_Nm", s.noise.torque_nm),
            ("signal.noise.drawbar_N", s.noise.drawbar_n),
            ("signal.spikes.floor.sinkage_m", s.spikes.floor.sinkage_m),
            ("signal.spikes.floor.torque_Nm", s.spikes.floor.torque_nm),
            ("signal.spikes.floor.drawbar_N", s.spikes.floor.drawbar_n),
            (
                "signal.lug_oscillation.sinkage_per_lug_height",
                s.lug_oscillation.sinkage_per_lug_height,
            ),
            (
                "signal.lug_oscillation.torque_rel",
                s.lug_oscillation.torque_rel,
            ),
            (
                "signal.lug_oscillation.drawbar_rel",
                s.lug_oscillation.drawbar_rel,
            ),
            (
                "signal.lug_oscillation.drawbar_abs_N",
                s.lug_oscillation.drawbar_abs_n,
            ),
        ] {
            non_negative(k, x)?;
        }
        for (k, x) in [
            (
                "signal.lug_oscillation.sinkage_phase_rad",
                s.lug_oscillation.sinkage_phase_rad,
            ),
            (
                "signal.lug_oscillation.torque_phase_rad",
                s.lug_oscillation.torque_phase_rad,
            ),
            (
                "signal.lug_oscillation.drawbar_phase_rad",
                s.lug_oscillation.drawbar_phase_rad,
            ),
        ] {
            finite_in(k, x, |_| true, "a finite angle")?;
        }
        probability("signal.spikes.rate_per_sample", s.spikes.rate_per_sample)?;
        probability("signal.dropouts.rate_per_row", s.dropouts.rate_per_row)?;
        let [lo, hi] = s.spikes.relative;
        non_negative("signal.spikes.relative[0]", lo)?;
        finite_in(
            "signal.spikes.relative[1]",
            hi,
            |x| x >= lo,
            ">= relative[0]",
        )?;
        Ok(())
    }

    /// Every run, named: states × wheels × loads × slips × speeds × replicates, generic-v1
    /// runs spread evenly by `generic_fraction`.
    fn plan_runs(
        &self,
        states: &[SoilState],
        wheel_order: &[usize],
        wheels: &[PlannedWheel],
    ) -> Result<Vec<PlannedRun>, SimError> {
        let d = &self.design;
        let n_speeds = d.speeds_mm_s.len();
        // (state, wheel, load, slip, speed): the grid, then the listed trials.
        let mut conditions: Vec<(SoilState, usize, f64, f64, f64)> = Vec::new();
        for &state in states {
            for &w in wheel_order {
                for (li, &load) in d.loads_n.iter().enumerate() {
                    for (si, &slip) in d.slips.iter().enumerate() {
                        let speeds: Vec<f64> = match d.speed_plan {
                            SpeedPlan::Crossed => d.speeds_mm_s.clone(),
                            SpeedPlan::Cycled => vec![d.speeds_mm_s[(li + si) % n_speeds]],
                        };
                        for speed in speeds {
                            conditions.push((state, w, load, slip, speed));
                        }
                    }
                }
            }
        }
        for (i, t) in d.trials.iter().enumerate() {
            let key = |k: &str| format!("design.trial[{i}].{k}");
            let state: SoilState = t.soil_state.parse().map_err(|source| SimError::Model {
                key: key("soil_state"),
                source,
            })?;
            if !states.contains(&state) {
                return Err(SimError::invalid(
                    key("soil_state"),
                    format!(
                        "soil state {:?} is not among the design's soil states",
                        t.soil_state
                    ),
                ));
            }
            let w = wheels
                .iter()
                .position(|w| w.spec.id == t.wheel)
                .ok_or_else(|| {
                    SimError::invalid(key("wheel"), format!("no [[wheel]] has id {:?}", t.wheel))
                })?;
            conditions.push((state, w, t.load_n, t.slip, t.speed_mm_s));
        }
        let mut runs = Vec::new();
        let mut index = 0u64;
        let mut generic_so_far = 0u64;
        let mut ids = std::collections::HashSet::new();
        for (state, w, load, slip, speed) in conditions {
            for rep in 1..=d.replicates {
                index += 1;
                let letter = match state {
                    SoilState::Natural => 'N',
                    SoilState::Loose => 'L',
                };
                let trial_id = format!(
                    "{letter}-{}-{:03}-{:02}-{:02}-r{rep}",
                    wheels[w].spec.id,
                    load.round() as u32,
                    (slip * 100.0).round() as u32,
                    speed.round() as u32,
                );
                if !ids.insert(trial_id.clone()) {
                    return Err(SimError::invalid(
                        "design",
                        format!(
                            "two runs get the trial id {trial_id}: loads, slips (in %) and speeds must differ after rounding to whole N, % and mm/s"
                        ),
                    ));
                }
                // Spread generic runs evenly: run k is generic when floor(k·f) grows at k.
                let target = ((index as f64) * d.generic_fraction + 1e-9).floor() as u64;
                let format = if target > generic_so_far {
                    generic_so_far = target;
                    SourceFormat::GenericV1
                } else {
                    SourceFormat::JluDaqV1
                };
                let file = log_file(format, &trial_id, index);
                runs.push(PlannedRun {
                    index,
                    trial_id,
                    file,
                    format,
                    wheel: w,
                    state,
                    load_n: load,
                    slip_set: slip,
                    speed_set_mm_s: speed,
                });
            }
        }
        Ok(runs)
    }

    /// Every commanded speed of the design: the grid's and the listed trials'.
    fn all_speeds_mm_s(&self) -> impl Iterator<Item = f64> + '_ {
        let d = &self.design;
        d.speeds_mm_s
            .iter()
            .copied()
            .chain(d.trials.iter().map(|t| t.speed_mm_s))
    }

    /// The truth forms against the campaign's effects, soils and speeds.
    fn check_truth_forms(&self, soils: &BTreeMap<SoilState, Soil>) -> Result<(), SimError> {
        let n0: Vec<f64> = soils.values().map(Soil::n).collect();
        let speeds_m_s: Vec<f64> = self.all_speeds_mm_s().map(|v| v / 1000.0).collect();
        // A truth form applies to every state, so it is checked against every state's n0, and
        // beside the campaign's effects and each state's own.
        let own = self.soil_states.iter().filter_map(|(name, s)| {
            s.effects
                .as_ref()
                .map(|e| (e, format!("soil_states.{name}.effects")))
        });
        for (effects, key) in std::iter::once((&self.effects, "effects".to_string())).chain(own) {
            self.truth_forms
                .check(effects, &key, &n0, &speeds_m_s)
                .map_err(|(key, value, expected)| SimError::OutOfRange {
                    key,
                    value,
                    expected,
                })?;
        }
        Ok(())
    }

    /// The truth model file: the nominal soils of the states in the campaign.
    fn model_file(&self, soils: &BTreeMap<SoilState, Soil>) -> ModelFile {
        ModelFile {
            description: self.description.clone(),
            soils: soils
                .iter()
                .map(|(st, soil)| (st.as_str().to_string(), soil.spec()))
                .collect(),
            gravity_m_s2: Some(self.gravity_m_s2),
            stress: self.stress,
            effects: self.effects,
            states: self
                .soil_states
                .iter()
                .filter(|(name, _)| soils.keys().any(|s| s.as_str() == name.as_str()))
                .filter_map(|(name, spec)| {
                    let own = soilbin_model::spec::StateSpec {
                        stress: spec.stress.filter(|s| *s != self.stress),
                        effects: spec.effects.filter(|e| *e != self.effects),
                    };
                    (own != Default::default()).then(|| (name.clone(), own))
                })
                .collect(),
            corrections: None,
            fit: None,
        }
    }
}

fn finite_in(key: &str, v: f64, ok: impl Fn(f64) -> bool, expected: &str) -> Result<f64, SimError> {
    if v.is_finite() && ok(v) {
        Ok(v)
    } else {
        Err(SimError::range(key, v, expected))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, SimError> {
    finite_in(key, v, |x| x >= 0.0, ">= 0")
}

fn probability(key: &str, v: f64) -> Result<f64, SimError> {
    finite_in(key, v, |x| (0.0..=1.0).contains(&x), "0 <= value <= 1")
}

/// A name that is safe on one line of a header and in a TOML basic string.
fn one_line(key: &str, s: &str) -> Result<(), SimError> {
    if s.trim().is_empty() || s.chars().any(char::is_control) {
        return Err(SimError::invalid(
            key,
            format!("{s:?} must be non-empty text on one line"),
        ));
    }
    Ok(())
}

fn unique_names(key: &str, names: impl Iterator<Item = String>) -> Result<(), SimError> {
    let mut seen = std::collections::HashSet::new();
    for n in names {
        if !seen.insert(n.clone()) {
            return Err(SimError::invalid(
                key,
                format!("two tests would both be written to {n}"),
            ));
        }
    }
    Ok(())
}
