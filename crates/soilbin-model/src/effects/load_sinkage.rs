//! `load_sinkage`: a load-dependent sinkage exponent, n + β·ln(W/W_ref).

use super::{Coefficient, EffectLaw, RIM_STRESS_QUANTITIES, value_at};
use crate::corrections::Quantity;
use crate::design::{Design, DesignCovariate};
use crate::error::{ModelError, check};
use crate::soil::Soil;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// `load_sinkage`: the sinkage exponent depends on the wheel load,
/// n_eff = n + β·ln(W / W_ref) (plus `slip_sinkage`'s n1·s), clipped to
/// [[`LoadSinkage::N_EFF_MIN`], 2.5].
///
/// Plate tests press the simulant to pressures above those under a light wheel; at low
/// pressure the granular skeleton is stiffer than the plate law extrapolated. With β > 0 the
/// light loads get a lower exponent than the heavy ones (for z < 1 m, a lower n means a
/// stiffer soil at a given sinkage). At W = W_ref the effect vanishes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadSinkage {
    beta: f64,
    w_ref_n: f64,
}

impl LoadSinkage {
    /// Bounds of β.
    pub const BETA: (f64, f64) = (-0.3, 0.3);
    /// Reference load, N: the middle of the rig's 0–100 N range.
    pub const W_REF_N: f64 = 50.0;
    /// Bounds of the reference load (a fixed setting, not fitted), N.
    pub const W_REF: (f64, f64) = (1.0, 10_000.0);
    /// Lowest effective exponent the clipping allows.
    pub const N_EFF_MIN: f64 = 0.05;
    /// Validate −0.3 ≤ β ≤ 0.3 and 1 ≤ W_ref ≤ 10 000 N.
    pub fn new(beta: f64, w_ref_n: f64) -> Result<Self, ModelError> {
        let beta = check(
            "load_sinkage.beta",
            beta,
            |v| (Self::BETA.0..=Self::BETA.1).contains(&v),
            "-0.3 <= beta <= 0.3",
        )?;
        let w_ref_n = check(
            "load_sinkage.load_ref_N",
            w_ref_n,
            |v| (Self::W_REF.0..=Self::W_REF.1).contains(&v),
            "1 <= load_ref_N <= 10000",
        )?;
        Ok(LoadSinkage { beta, w_ref_n })
    }
    /// β.
    pub fn beta(&self) -> f64 {
        self.beta
    }
    /// Reference load, N.
    pub fn w_ref_n(&self) -> f64 {
        self.w_ref_n
    }
    /// The exponent shift β·ln(W/W_ref) at load `load_n` (before clipping).
    pub fn shift(&self, load_n: f64) -> f64 {
        self.beta * (load_n / self.w_ref_n).ln()
    }
}

/// `load_sinkage` coefficients: n_eff = n + β·ln(W/W_ref), clipped to [0.05, 2.5].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LoadSinkageSpec {
    /// β, −0.3..0.3.
    pub beta: f64,
    /// Reference load W_ref, N, 1..10000 (default 50).
    #[serde(rename = "load_ref_N", default = "default_load_ref")]
    pub load_ref_n: f64,
}

fn default_load_ref() -> f64 {
    LoadSinkage::W_REF_N
}

impl EffectLaw for LoadSinkage {
    const ID: &'static str = "load_sinkage";
    const EXPLANATION: &'static str = "light wheels load the soil at pressures below those of the plate tests, where the simulant responds stiffer, so the pressure-sinkage exponent depends on the load";
    const SUMMARY: &'static str = "Sinkage exponent n + β·ln(W/W_ref).";
    const ACTS_ON: &'static [Quantity] = RIM_STRESS_QUANTITIES;
    const COVARIATES: &'static [DesignCovariate] = &[DesignCovariate::Load];
    const PARAMETERS: &'static [&'static str] = &["load_sinkage.beta"];

    type Spec = LoadSinkageSpec;

    /// β only: W_ref is a fixed setting, not fitted.
    fn coefficients(&self) -> Vec<Coefficient> {
        vec![Coefficient::bounded("beta", self.beta, Self::BETA)]
    }

    fn with_coefficients(&self, values: &[f64]) -> Result<Self, ModelError> {
        LoadSinkage::new(value_at(values, 0), self.w_ref_n)
    }

    /// β = 0.05 at W_ref = [`LoadSinkage::W_REF_N`], the middle of the rig's 0–100 N range
    /// (on data, [`EffectLaw::start_effect`] puts W_ref at the runs' median load).
    fn default_effect() -> Self {
        LoadSinkage::new(0.05, LoadSinkage::W_REF_N)
            .unwrap_or_else(|_| unreachable!("inside bounds"))
    }

    /// W_ref at the median load of the runs (clamped into the constructor's range), never
    /// outside the data: a reference outside would make the effect shift every run's exponent
    /// by about the same amount, a correction of the soil's n that the soil parameters (or the
    /// discovery's soil nuisance) own; at the median, β is the exponent's log-slope in load at
    /// the data's centre. Without runs the default's 50 N is kept.
    fn start_effect(d: &Design) -> Self {
        let e = Self::default_effect();
        d.median_load_n
            .and_then(|w| LoadSinkage::new(e.beta, w.clamp(Self::W_REF.0, Self::W_REF.1)).ok())
            .unwrap_or(e)
    }

    fn from_spec(spec: &LoadSinkageSpec) -> Result<Self, ModelError> {
        LoadSinkage::new(spec.beta, spec.load_ref_n)
    }

    fn to_spec(&self) -> LoadSinkageSpec {
        LoadSinkageSpec {
            beta: self.beta,
            load_ref_n: self.w_ref_n,
        }
    }

    /// (n + β·ln(W/W_ref)) clipped to [[`LoadSinkage::N_EFF_MIN`], [`Soil::N_MAX`]].
    #[inline]
    fn exponent_at_load(&self, n: f64, load_n: f64) -> f64 {
        (n + self.shift(load_n)).clamp(Self::N_EFF_MIN, Soil::N_MAX)
    }

    /// W_ref.
    fn reference_load_n(&self) -> Option<f64> {
        Some(self.w_ref_n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shift vanishes at W_ref, is β·ln 2 at twice W_ref, and the exponent is clipped at
    /// both ends.
    #[test]
    fn exponent_shift_vanishes_at_the_reference_and_is_clipped() {
        let e = LoadSinkage::new(0.2, 40.0).unwrap();
        assert_eq!(e.exponent_at_load(1.0, 40.0), 1.0);
        assert!((e.exponent_at_load(1.0, 80.0) - (1.0 + 0.2 * 2f64.ln())).abs() < 1e-15);
        assert_eq!(e.exponent_at_load(0.06, 1e-3), LoadSinkage::N_EFF_MIN);
        assert_eq!(e.exponent_at_load(2.45, 1e6), Soil::N_MAX);
        assert_eq!(e.reference_load_n(), Some(40.0));
    }
}
