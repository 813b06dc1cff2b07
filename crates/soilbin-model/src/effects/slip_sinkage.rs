//! `slip_sinkage`: the sinkage exponent grows with slip, n = n0 + n1·s (Ding et al.).

use super::{Coefficient, EffectLaw, RIM_STRESS_QUANTITIES, value_at};
use crate::corrections::Quantity;
use crate::design::DesignCovariate;
use crate::error::{ModelError, check};
use crate::params::LinearConstraint;
use crate::soil::Soil;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// `slip_sinkage`: n = n0 + n1·s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipSinkage {
    n1: f64,
}

impl SlipSinkage {
    /// Bounds of n1.
    pub const N1: (f64, f64) = (0.0, 2.0);
    /// Validate 0 ≤ n1 ≤ 2.
    pub fn new(n1: f64) -> Result<Self, ModelError> {
        let n1 = check(
            "slip_sinkage.n1",
            n1,
            |v| (Self::N1.0..=Self::N1.1).contains(&v),
            "0 <= n1 <= 2",
        )?;
        Ok(SlipSinkage { n1 })
    }
    /// n1.
    pub fn n1(&self) -> f64 {
        self.n1
    }
}

/// `slip_sinkage` coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SlipSinkageSpec {
    /// n1 in n = n0 + n1·s, 0..2.
    pub n1: f64,
}

impl EffectLaw for SlipSinkage {
    const ID: &'static str = "slip_sinkage";
    const EXPLANATION: &'static str = "slipping wheels excavate soil backwards and sink deeper than static pressure-sinkage predicts; modelled by a sinkage exponent that grows with slip";
    const SUMMARY: &'static str = "n = n0 + n1·s.";
    const ACTS_ON: &'static [Quantity] = RIM_STRESS_QUANTITIES;
    const COVARIATES: &'static [DesignCovariate] = &[DesignCovariate::Slip];
    const PARAMETERS: &'static [&'static str] = &["slip_sinkage.n1"];

    type Spec = SlipSinkageSpec;

    fn coefficients(&self) -> Vec<Coefficient> {
        vec![Coefficient::bounded("n1", self.n1, Self::N1)]
    }

    fn with_coefficients(&self, values: &[f64]) -> Result<Self, ModelError> {
        SlipSinkage::new(value_at(values, 0))
    }

    fn default_effect() -> Self {
        SlipSinkage::new(0.2).unwrap_or_else(|_| unreachable!("0.2 is in [0, 2]"))
    }

    fn from_spec(spec: &SlipSinkageSpec) -> Result<Self, ModelError> {
        SlipSinkage::new(spec.n1)
    }

    fn to_spec(&self) -> SlipSinkageSpec {
        SlipSinkageSpec { n1: self.n1 }
    }

    /// `n + slip_sinkage.n1 <= 2.5`: the exponent stays in range at every slip.
    fn constraints() -> Vec<LinearConstraint> {
        vec![LinearConstraint {
            name: "n + slip_sinkage.n1 <= 2.5",
            terms: vec![("n", 1.0), ("slip_sinkage.n1", 1.0)],
            lower: f64::NEG_INFINITY,
            upper: Soil::N_MAX,
        }]
    }

    /// Refuses an n1 that would take the exponent past [`Soil::N_MAX`] at some slip.
    fn check_soil(&self, soil: &Soil) -> Result<(), ModelError> {
        check(
            "slip_sinkage.n1",
            self.n1,
            |n1| soil.n() + n1 <= Soil::N_MAX,
            "n + n1 <= 2.5 (the sinkage exponent stays in range at every slip)",
        )?;
        Ok(())
    }

    /// n + n1·s.
    #[inline]
    fn exponent_at_slip(&self, n: f64, slip: f64) -> f64 {
        n + self.n1 * slip
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::soil::SoilParams;

    fn soil(n: f64) -> Soil {
        Soil::new(SoilParams {
            kc: 1400.0,
            kphi: 820_000.0,
            n,
            c: 170.0,
            phi_deg: 30.0,
            k: 0.018,
        })
        .unwrap()
    }

    /// The exponent is n + n1·s, and the soil check is the exported constraint: n + n1 = 2.5
    /// passes, a hair more is refused naming n1.
    #[test]
    fn exponent_grows_with_slip_and_the_soil_check_is_the_constraint() {
        let e = SlipSinkage::new(0.5).unwrap();
        assert_eq!(e.exponent_at_slip(1.0, 0.4), 1.2);
        assert_eq!(e.exponent_at_slip(1.0, 0.0), 1.0);
        assert_eq!(e.check_soil(&soil(2.0)), Ok(()));
        let err = e.check_soil(&soil(2.0 + 1e-9)).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("slip_sinkage.n1 = 0.5 is out of range")
        );
        let c = &SlipSinkage::constraints()[0];
        assert_eq!((c.lower, c.upper), (f64::NEG_INFINITY, 2.5));
    }
}
