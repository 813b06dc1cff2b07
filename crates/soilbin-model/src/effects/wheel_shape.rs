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
/// Assumed profile: r(y) = R − d·(R − r_e)·|2y/b|^p for −b/2 ≤ y ≤ b/2, with R the radius at the
/// centre plane, r_e the edge radius, p the crown exponent (p = 2: a parabolic crown; p = 1:
/// straight chamfers; large p: a flat crown with rounded edges) and d the crown depth: the
/// effective edge drop over the geometric one (d = 1: the rim's own profile; d > 1: soil flows
/// off the curved rim sideways, so the crown carries as if it fell away faster). Each strip dy of
/// the rim is a narrow wheel of radius r(y), sinking z − (R − r(y)), turning at the wheel's ω, so
/// its own slip is 1 − (1 − s)·R / r(y); the pressure-sinkage term kc/b takes the width in
/// contact. Without this effect a drum is treated as a cylinder of radius R.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelShape {
    crown_exponent: f64,
    crown_depth: f64,
}

impl WheelShape {
    /// Bounds of the crown exponent.
    pub const EXPONENT: (f64, f64) = (1.0, 8.0);
    /// Bounds of the crown depth.
    pub const DEPTH: (f64, f64) = (1.0, 8.0);
    /// Validate 1 ≤ p ≤ 8 (the geometric crown depth d = 1).
    pub fn new(crown_exponent: f64) -> Result<Self, ModelError> {
        Self::with_depth(crown_exponent, 1.0)
    }
    /// Validate 1 ≤ p ≤ 8 and 1 ≤ d ≤ 8.
    pub fn with_depth(crown_exponent: f64, crown_depth: f64) -> Result<Self, ModelError> {
        let crown_exponent = check(
            "wheel_shape.crown_exponent",
            crown_exponent,
            |v| (Self::EXPONENT.0..=Self::EXPONENT.1).contains(&v),
            "1 <= crown_exponent <= 8",
        )?;
        let crown_depth = check(
            "wheel_shape.crown_depth",
            crown_depth,
            |v| (Self::DEPTH.0..=Self::DEPTH.1).contains(&v),
            "1 <= crown_depth <= 8",
        )?;
        Ok(WheelShape {
            crown_exponent,
            crown_depth,
        })
    }
    /// Crown exponent p.
    pub fn crown_exponent(&self) -> f64 {
        self.crown_exponent
    }
    /// Crown depth d.
    pub fn crown_depth(&self) -> f64 {
        self.crown_depth
    }
}

impl Default for WheelShape {
    fn default() -> Self {
        WheelShape {
            crown_exponent: 2.0,
            crown_depth: 1.0,
        }
    }
}

/// `wheel_shape` coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WheelShapeSpec {
    /// Crown exponent p of r(y) = R − d·(R − r_e)|2y/b|^p, 1..8 (default 2, parabolic).
    #[serde(default = "default_crown")]
    pub crown_exponent: f64,
    /// Crown depth d, the effective edge drop over the geometric one, 1..8 (default 1: the
    /// rim's own profile).
    #[serde(default = "default_depth")]
    pub crown_depth: f64,
}

fn default_crown() -> f64 {
    2.0
}

fn default_depth() -> f64 {
    1.0
}

/// The crown a drum is integrated over (what [`EffectLaw::crown_profile`] gives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrownProfile {
    /// p.
    pub exponent: f64,
    /// d.
    pub depth: f64,
}

impl EffectLaw for WheelShape {
    const ID: &'static str = "wheel_shape";
    const EXPLANATION: &'static str = "a drum wheel's rim radius falls towards its edges, so less width touches the soil at a given sinkage and the wheel sinks deeper";
    const SUMMARY: &'static str = "Drum wheels integrated across the width.";
    const ACTS_ON: &'static [Quantity] = RIM_STRESS_QUANTITIES;
    const COVARIATES: &'static [DesignCovariate] = &[DesignCovariate::Shape];
    const PARAMETERS: &'static [&'static str] =
        &["wheel_shape.crown_exponent", "wheel_shape.crown_depth"];

    type Spec = WheelShapeSpec;

    /// Drums only.
    fn applies_to(wheel: &Wheel) -> bool {
        wheel.shape() == ShapeKind::Drum
    }

    fn coefficients(&self) -> Vec<Coefficient> {
        vec![
            Coefficient::bounded("crown_exponent", self.crown_exponent, Self::EXPONENT),
            Coefficient::bounded("crown_depth", self.crown_depth, Self::DEPTH),
        ]
    }

    fn with_coefficients(&self, values: &[f64]) -> Result<Self, ModelError> {
        WheelShape::with_depth(value_at(values, 0), value_at(values, 1))
    }

    /// p = 2 and d = 1.5: inside both bounds, so a fit can move the depth either way.
    fn default_effect() -> Self {
        WheelShape {
            crown_exponent: 2.0,
            crown_depth: 1.5,
        }
    }

    fn from_spec(spec: &WheelShapeSpec) -> Result<Self, ModelError> {
        WheelShape::with_depth(spec.crown_exponent, spec.crown_depth)
    }

    fn to_spec(&self) -> WheelShapeSpec {
        WheelShapeSpec {
            crown_exponent: self.crown_exponent,
            crown_depth: self.crown_depth,
        }
    }

    /// p and d on a drum; a cylinder stays one strip.
    #[inline]
    fn crown_profile(&self, wheel: &Wheel) -> Option<CrownProfile> {
        (wheel.shape() == ShapeKind::Drum).then_some(CrownProfile {
            exponent: self.crown_exponent,
            depth: self.crown_depth,
        })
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
        assert_eq!(
            e.crown_profile(&drum),
            Some(CrownProfile {
                exponent: 3.0,
                depth: 1.0
            })
        );
        assert_eq!(e.crown_profile(&cylinder), None);
        // A file that gives no exponent gets the parabolic crown, and the rim's own depth.
        let spec: WheelShapeSpec = serde_json::from_str("{}").unwrap();
        assert_eq!(WheelShape::from_spec(&spec), Ok(WheelShape::default()));
    }
}
