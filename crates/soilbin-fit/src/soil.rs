//! The one rule for a soil state's parameters, used by `soilbin fit`, `soilbin discover` and
//! `soilbin report`: the soil tests first (kc, kphi, n from the plate tests; c, φ, K from the
//! shear tests), the batches' given `[soil_parameters.<state>]` for a part without tests, and
//! both reported when both exist. The callers pass their solver options, by default
//! [`LmOptions::default`], the one set of defaults.

use crate::error::FitError;
use crate::lm::LmOptions;
use crate::pipeline::FitInput;
use crate::soiltests::{ProblemFit, ReeceFixed, fit_plate, fit_plate_reece, fit_shear};
use soilbin_model::fit_record::SoilOrigin;
use soilbin_model::{
    EARTH_GRAVITY_M_S2, ReeceParams, Soil, SoilForm, SoilParams, SoilSpec, SoilState,
};

/// Where one part of a state's soil parameters comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PartSource {
    /// Fitted to the soil tests of the state.
    Tests,
    /// The batches' `[soil_parameters]`.
    Given,
}

/// The soil parameters of one state and where each part comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSoil {
    pub state: SoilState,
    /// The values the model uses, in the form fitted (Bekker's or Reece's).
    pub spec: SoilSpec,
    /// The gravity a Reece soil acts under (the soil tests' own), m/s².
    pub gravity_m_s2: f64,
    /// Where kc, kphi and n (k′c, k′φ, n in Reece's form) come from.
    pub pressure_sinkage: PartSource,
    /// Where c, φ and K come from.
    pub shear: PartSource,
    /// The given values, when a batch has them (reported beside fitted ones).
    pub given: Option<SoilParams>,
    /// The plate-test fit (when the pressure–sinkage part comes from tests).
    pub plate_fit: Option<ProblemFit>,
    /// The shear-test fit (when c, φ, K come from tests).
    pub shear_fit: Option<ProblemFit>,
}

impl StateSoil {
    /// `fitted`, `given` or `fitted_beside_given`, as the fit record writes it.
    pub fn origin(&self) -> SoilOrigin {
        let fitted = self.pressure_sinkage == PartSource::Tests || self.shear == PartSource::Tests;
        match (fitted, self.given.is_some()) {
            (true, true) => SoilOrigin::FittedBesideGiven,
            (true, false) => SoilOrigin::Fitted,
            (false, _) => SoilOrigin::Given,
        }
    }

    /// The validated soil.
    pub fn soil(&self) -> Result<Soil, soilbin_model::ModelError> {
        Soil::from_spec(self.spec, self.gravity_m_s2)
    }

    /// In words: "kc, kphi, n from the plate tests; c, phi, K from the shear tests (the
    /// batches also give [soil_parameters.natural]: n = 1.00, kphi = ...; not used)".
    pub fn describe(&self) -> String {
        let part = |p: PartSource, tests: &str| match p {
            PartSource::Tests => format!("the {tests} tests"),
            PartSource::Given => format!("[soil_parameters.{}] in batch.toml", self.state),
        };
        let moduli = match self.spec {
            SoilSpec::Bekker(_) => "kc, kphi, n".to_string(),
            SoilSpec::Reece(r) => format!(
                "Reece's k'c, k'phi, n (rho = {} kg/m^3 from [soil_state.{}], g = {} m/s^2)",
                sig(r.density_kg_m3),
                self.state,
                sig(self.gravity_m_s2)
            ),
        };
        let mut out = format!(
            "{moduli} from {}; c, phi, K from {}",
            part(self.pressure_sinkage, "plate"),
            part(self.shear, "shear")
        );
        if let Some(g) = self.given
            && (self.pressure_sinkage == PartSource::Tests || self.shear == PartSource::Tests)
        {
            out.push_str(&format!(
                " (the batches also give [soil_parameters.{}]: kc = {} N/m^(n+1), kphi = {} N/m^(n+2), n = {}, c = {} Pa, phi = {} deg, K = {} mm; used only for a part without tests)",
                self.state,
                sig(g.kc),
                sig(g.kphi),
                sig(g.n),
                sig(g.c),
                sig(g.phi_deg),
                sig(g.k * 1e3)
            ));
        }
        out
    }

    /// One line with the values used, e.g. for captions.
    pub fn values(&self) -> String {
        let (c, phi_deg, k) = self.spec.shear();
        let moduli = match self.spec {
            SoilSpec::Bekker(p) => format!(
                "kc = {} N/m^(n+1), kphi = {} N/m^(n+2)",
                sig(p.kc),
                sig(p.kphi)
            ),
            SoilSpec::Reece(r) => format!(
                "k'c = {}, k'phi = {}, rho = {} kg/m^3",
                sig(r.kc_prime),
                sig(r.kphi_prime),
                sig(r.density_kg_m3)
            ),
        };
        format!(
            "{moduli}, n = {}, c = {} Pa, phi = {} deg, K = {} mm",
            sig(self.spec.n()),
            sig(c),
            sig(phi_deg),
            sig(k * 1e3)
        )
    }
}

/// `v` rounded to 4 significant digits (for captions; printed with `{}`, so no trailing zeros).
fn sig(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let d = 3 - v.abs().log10().floor() as i32;
    let f = 10f64.powi(d);
    (v * f).round() / f
}

/// The one density of `state` among the batches' (None when none gives one).
fn density_of(state: SoilState, densities: &[(SoilState, f64)]) -> Result<Option<f64>, FitError> {
    let mut of_state = densities.iter().filter(|(s, _)| *s == state).map(|d| d.1);
    let Some(first) = of_state.next() else {
        return Ok(None);
    };
    match of_state.find(|rho| (rho - first).abs() > 1e-9 * first) {
        Some(other) => Err(FitError::DensitiesDiffer {
            state,
            first,
            other,
        }),
        None => Ok(Some(first)),
    }
}

/// The soil of one state by the one rule, its plate tests fitted in `form`. Warnings (different
/// given values in two batches, a part taken from the given values) are pushed onto
/// `warnings`.
///
/// Reece's form needs plate tests (the given values are Bekker's), the state's density
/// (`[soil_state.<state>] density_kg_m3`) and one gravity of the batches; c comes first (the
/// plate fit holds it).
pub fn state_soil(
    state: SoilState,
    input: &FitInput,
    form: SoilForm,
    lm: &LmOptions,
    warnings: &mut Vec<String>,
) -> Result<StateSoil, FitError> {
    let (plates, shears) = (&input.plate_tests, &input.shear_tests);
    let given_all: Vec<SoilParams> = input
        .given
        .iter()
        .filter(|(s, _)| *s == state)
        .map(|(_, p)| *p)
        .collect();
    let given = given_all.first().copied();
    if given_all.iter().any(|g| Some(*g) != given) {
        warnings.push(format!(
            "soil state '{state}': the batches give different [soil_parameters.{state}]; the first is used where soil tests are missing"
        ));
    }
    let shear_fit = if shears.iter().any(|t| t.state == state) {
        Some(fit_shear(state, shears, lm)?)
    } else {
        None
    };
    let value = |f: &ProblemFit, name: &str| {
        f.value(name).ok_or_else(|| FitError::SoilTest {
            state,
            what: format!("the {} fit gave no {name}", f.problem),
        })
    };
    let (c, phi_deg, k, shear) = match (&shear_fit, given) {
        (Some(f), _) => (
            value(f, "c")?,
            value(f, "phi_deg")?,
            value(f, "K")?,
            PartSource::Tests,
        ),
        (None, Some(g)) => (g.c, g.phi_deg, g.k, PartSource::Given),
        (None, None) => return Err(FitError::NoShearData { state }),
    };
    let has_plates = plates.iter().any(|t| t.state == state);
    let gravity = input.gravity_m_s2.unwrap_or(EARTH_GRAVITY_M_S2);
    let (spec, plate_fit, pressure_sinkage) = match form {
        SoilForm::Bekker => {
            let plate_fit = if has_plates {
                Some(fit_plate(state, plates, lm)?)
            } else {
                None
            };
            let (kc, kphi, n, source) = match (&plate_fit, given) {
                (Some(f), _) => (
                    value(f, "kc")?,
                    value(f, "kphi")?,
                    value(f, "n")?,
                    PartSource::Tests,
                ),
                (None, Some(g)) => (g.kc, g.kphi, g.n, PartSource::Given),
                (None, None) => return Err(FitError::NoPlateData { state }),
            };
            let spec = SoilSpec::Bekker(SoilParams {
                kc,
                kphi,
                n,
                c,
                phi_deg,
                k,
            });
            (spec, plate_fit, source)
        }
        SoilForm::Reece => {
            if !has_plates {
                return Err(FitError::ReeceNeedsPlates { state });
            }
            let density_kg_m3 =
                density_of(state, &input.densities)?.ok_or(FitError::NoDensity { state })?;
            let Some(gravity_m_s2) = input.gravity_m_s2 else {
                return Err(FitError::ReeceGravity);
            };
            let c_std_err_pa = shear_fit
                .as_ref()
                .and_then(|f| f.analysis.estimates.iter().find(|e| e.name == "c"))
                .and_then(|e| e.std_err)
                .unwrap_or(0.0);
            let fixed = ReeceFixed {
                c_pa: c,
                c_std_err_pa,
                density_kg_m3,
                gravity_m_s2,
            };
            let f = fit_plate_reece(state, plates, fixed, lm)?;
            let spec = SoilSpec::Reece(ReeceParams {
                kc_prime: value(&f, "kc_prime")?,
                kphi_prime: value(&f, "kphi_prime")?,
                n: value(&f, "n")?,
                c,
                phi_deg,
                k,
                density_kg_m3,
            });
            (spec, Some(f), PartSource::Tests)
        }
    };
    if pressure_sinkage == PartSource::Given {
        warnings.push(format!(
            "soil state '{state}': no plate tests; kc, kphi, n are the given values (not fitted)"
        ));
    }
    if shear == PartSource::Given {
        warnings.push(format!(
            "soil state '{state}': no shear tests; c, phi, K are the given values (not fitted)"
        ));
    }
    Ok(StateSoil {
        state,
        spec,
        gravity_m_s2: gravity,
        pressure_sinkage,
        shear,
        given,
        plate_fit,
        shear_fit,
    })
}

/// The soil of every state the runs are in, by [`state_soil`] in `form`, in state order.
pub fn soils_of(
    input: &FitInput,
    form: SoilForm,
    lm: &LmOptions,
    warnings: &mut Vec<String>,
) -> Result<Vec<StateSoil>, FitError> {
    let mut states: Vec<SoilState> = input.runs.iter().map(|r| r.state).collect();
    states.sort();
    states.dedup();
    states
        .into_iter()
        .map(|s| state_soil(s, input, form, lm, warnings))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_four_significant_digits_with_their_units() {
        let s = StateSoil {
            state: SoilState::Natural,
            spec: SoilSpec::Bekker(SoilParams {
                kc: 1469.0,
                kphi: 837_202.478092,
                n: 1.00412,
                c: 170.8,
                phi_deg: 35.0312,
                k: 0.0181017,
            }),
            gravity_m_s2: 9.81,
            pressure_sinkage: PartSource::Tests,
            shear: PartSource::Tests,
            given: None,
            plate_fit: None,
            shear_fit: None,
        };
        assert_eq!(
            s.values(),
            "kc = 1469 N/m^(n+1), kphi = 837200 N/m^(n+2), n = 1.004, c = 170.8 Pa, phi = 35.03 deg, K = 18.1 mm"
        );
    }
}
