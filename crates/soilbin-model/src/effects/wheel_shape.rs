//! `wheel_shape`: a drum wheel's contact integrated across the width over its crown profile.

use super::{Coefficient, EffectLaw, RIM_STRESS_QUANTITIES, value_at};
use crate::corrections::Quantity;
use crate::design::DesignCovariate;
use crate::error::{ModelError, check};
use crate::wheel::{ShapeKind, Wheel};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// `wheel_shape`: integrate across the width over the crown profile.
///
/// Assumed profile: r(y) = R − (R − r_e)·|2y/b|^p for −b/2 ≤ y ≤ b/2, with R the radius at the
/// centre plane, r_e the edge radius and p the crown exponent (p = 2: a parabolic crown; p = 1:
/// straight chamfers; large p: a flat crown with rounded edges). Each strip dy of the rim is a
/// narrow wheel of radius r(y), sinking z − (R − r(y)), turning at the wheel's ω, so its own slip
/// is 1 − (1 − s)·R / r(y). Without this effect a drum is treated as a cylinder of radius R.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelShape {
    crown_exponent: f64,
}

impl WheelShape {
    /// Bounds of the crown exponent.
    pub const EXPONENT: (f64, f64) = (1.0, 8.0);
    /// Validate 1 ≤ p ≤ 8.
    pub fn new(crown_exponent: f64) -> Result<Self, ModelError> {
        let crown_exponent = check(
            "wheel_shape.crown_exponent",
            crown_exponent,
            |v| (Self::EXPONENT.0..=Self::EXPONENT.1).contains(&v),
            "1 <= crown_exponent <= 8",
        )?;
        Ok(WheelShape { crown_exponent })
    }
    /// Crown exponent p.
    pub fn crown_exponent(&self) -> f64 {
        self.crown_exponent
    }
}

impl Default for WheelShape {
    fn default() -> Self {
        WheelShape {
            crown_exponent: 2.0,
        }
    }
}

/// `wheel_shape` coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WheelShapeSpec {
    /// Crown exponent p of r(y) = R − (R − r_e)|2y/b|^p, 1..8 (default 2, parabolic).
    #[serde(default = "default_crown")]
    pub crown_exponent: f64,
}

fn default_crown() -> f64 {
    2.0
}

impl EffectLaw for WheelShape {
    const ID: &'static str = "wheel_shape";
    const EXPLANATION: &'static str = "a drum wheel's rim radius falls towards its edges, so less width touches the soil at a given sinkage and the wheel sinks deeper";
    const SUMMARY: &'static str = "Drum wheels integrated across the width.";
    const ACTS_ON: &'static [Quantity] = RIM_STRESS_QUANTITIES;
    const COVARIATES: &'static [DesignCovariate] = &[DesignCovariate::Shape];
    const PARAMETERS: &'static [&'static str] = &["wheel_shape.crown_exponent"];

    type Spec = WheelShapeSpec;

    fn coefficients(&self) -> Vec<Coefficient> {
        vec![Coefficient::bounded(
            "crown_exponent",
            self.crown_exponent,
            Self::EXPONENT,
        )]
    }

    fn with_coefficients(&self, values: &[f64]) -> Result<Self, ModelError> {
        WheelShape::new(value_at(values, 0))
    }

    fn default_effect() -> Self {
        WheelShape::default()
    }

    fn from_spec(spec: &WheelShapeSpec) -> Result<Self, ModelError> {
        WheelShape::new(spec.crown_exponent)
    }

    fn to_spec(&self) -> WheelShapeSpec {
        WheelShapeSpec {
            crown_exponent: self.crown_exponent,
        }
    }

    /// p on a drum; a cylinder stays one strip.
    #[inline]
    fn crown_profile(&self, wheel: &Wheel) -> Option<f64> {
        (wheel.shape() == ShapeKind::Drum).then_some(self.crown_exponent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_drums_are_integrated_across_the_width() {
        let e = WheelShape::new(3.0).unwrap();
        let drum = Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.13), None).unwrap();
        let cylinder = Wheel::cylinder(0.15, 0.11).unwrap();
        assert_eq!(e.crown_profile(&drum), Some(3.0));
        assert_eq!(e.crown_profile(&cylinder), None);
        // A file that gives no exponent gets the parabolic crown.
        let spec: WheelShapeSpec = serde_json::from_str("{}").unwrap();
        assert_eq!(WheelShape::from_spec(&spec), Ok(WheelShape::default()));
    }
}
