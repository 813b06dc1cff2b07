//! `speed`: rate-dependent shear strength, × (1 + α·ln(v/v_ref)).

use super::{Coefficient, EffectLaw, RIM_STRESS_QUANTITIES, value_at};
use crate::corrections::Quantity;
use crate::design::{Design, DesignCovariate};
use crate::error::{ModelError, check};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// `speed`: shear strength × (1 + α·ln(v / v_ref)).
///
/// Speeds below [`SpeedEffect::V_FLOOR_M_S`] are taken at the floor (the logarithm has no
/// physical meaning at rest), and the factor is kept at or above 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedEffect {
    alpha: f64,
    v_ref_m_s: f64,
    /// v_ref in mm/s: as given to [`SpeedEffect::from_mm_s`] (the model file's unit), so the
    /// file round-trips exactly, else 1000·v_ref_m_s.
    v_ref_mm_s: f64,
}

impl SpeedEffect {
    /// Bounds of α.
    pub const ALPHA: (f64, f64) = (-0.5, 0.5);
    /// Lowest speed at which the rate law is evaluated, m/s (0.5 mm/s).
    pub const V_FLOOR_M_S: f64 = 0.0005;
    fn check_alpha(alpha: f64) -> Result<f64, ModelError> {
        check(
            "speed.alpha",
            alpha,
            |v| (Self::ALPHA.0..=Self::ALPHA.1).contains(&v),
            "-0.5 <= alpha <= 0.5",
        )
    }
    /// Validate −0.5 ≤ α ≤ 0.5 and 0.5 mm/s ≤ v_ref ≤ 1 m/s.
    pub fn new(alpha: f64, v_ref_m_s: f64) -> Result<Self, ModelError> {
        let alpha = Self::check_alpha(alpha)?;
        let v_ref_m_s = check(
            "speed.v_ref (m/s)",
            v_ref_m_s,
            |v| (Self::V_FLOOR_M_S..=1.0).contains(&v),
            "0.5 mm/s <= v_ref <= 1000 mm/s",
        )?;
        Ok(SpeedEffect {
            alpha,
            v_ref_m_s,
            v_ref_mm_s: v_ref_m_s * 1000.0,
        })
    }
    /// [`SpeedEffect::new`] with v_ref in mm/s (the model file's unit), kept as given so that
    /// [`SpeedEffect::v_ref_mm_s`] returns it exactly; validates 0.5 ≤ v_ref_mm_s ≤ 1000.
    pub fn from_mm_s(alpha: f64, v_ref_mm_s: f64) -> Result<Self, ModelError> {
        let alpha = Self::check_alpha(alpha)?;
        let v_ref_mm_s = check(
            "speed.v_ref_mm_s",
            v_ref_mm_s,
            |v| (0.5..=1000.0).contains(&v),
            "0.5 <= v_ref_mm_s <= 1000",
        )?;
        // 0.5/1000 and 1000/1000 are exactly V_FLOOR_M_S and 1 (division rounds correctly
        // and is monotone), so the m/s value is inside the bounds `new` checks.
        Ok(SpeedEffect {
            alpha,
            v_ref_m_s: v_ref_mm_s / 1000.0,
            v_ref_mm_s,
        })
    }
    /// The same effect with another α (v_ref kept in both units).
    fn with_alpha(&self, alpha: f64) -> Result<Self, ModelError> {
        Ok(SpeedEffect {
            alpha: Self::check_alpha(alpha)?,
            ..*self
        })
    }
    /// α.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// Reference speed, m/s.
    pub fn v_ref_m_s(&self) -> f64 {
        self.v_ref_m_s
    }
    /// Reference speed, mm/s, as given to [`SpeedEffect::from_mm_s`].
    pub fn v_ref_mm_s(&self) -> f64 {
        self.v_ref_mm_s
    }
    /// The factor on shear strength at carriage speed `v_m_s`.
    pub fn factor(&self, v_m_s: f64) -> f64 {
        let v = v_m_s.max(Self::V_FLOOR_M_S);
        (1.0 + self.alpha * (v / self.v_ref_m_s).ln()).max(0.0)
    }
}

/// `speed` coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpeedSpec {
    /// α, −0.5..0.5.
    pub alpha: f64,
    /// Reference carriage speed, mm/s.
    pub v_ref_mm_s: f64,
}

impl EffectLaw for SpeedEffect {
    const ID: &'static str = "speed";
    const EXPLANATION: &'static str = "shear strength of the granular simulant depends on the shearing rate, so thrust changes with carriage speed";
    const SUMMARY: &'static str = "Shear strength × (1 + α·ln(v/v_ref)).";
    const ACTS_ON: &'static [Quantity] = RIM_STRESS_QUANTITIES;
    const COVARIATES: &'static [DesignCovariate] = &[DesignCovariate::Speed];
    const PARAMETERS: &'static [&'static str] = &["speed.alpha"];

    type Spec = SpeedSpec;

    /// α only: v_ref is a fixed setting, not fitted.
    fn coefficients(&self) -> Vec<Coefficient> {
        vec![Coefficient::bounded("alpha", self.alpha, Self::ALPHA)]
    }

    fn with_coefficients(&self, values: &[f64]) -> Result<Self, ModelError> {
        self.with_alpha(value_at(values, 0))
    }

    /// α = 0.05 at v_ref = 10 mm/s, the middle of the rig's range.
    fn default_effect() -> Self {
        SpeedEffect::new(0.05, 0.01).unwrap_or_else(|_| unreachable!("inside bounds"))
    }

    /// The default's α, with the fixed reference v_ref at the median carriage speed of the
    /// runs (clamped into the constructor's range), so the factor is 1 at the data's centre and
    /// α is the log-slope there. A reference outside the data would also scale the shear
    /// strength at every run by a constant that the soil parameters (held at the soil tests')
    /// already fix, and that offset would bias the other coefficients or stay unexplained.
    /// Without runs the default's 10 mm/s is kept.
    fn start_effect(d: &Design) -> Self {
        let e = Self::default_effect();
        d.median_speed_m_s
            .and_then(|v| SpeedEffect::new(e.alpha, v.clamp(Self::V_FLOOR_M_S, 1.0)).ok())
            .unwrap_or(e)
    }

    /// In the file's unit, kept as written: the refusal quotes it and the file round-trips
    /// exactly.
    fn from_spec(spec: &SpeedSpec) -> Result<Self, ModelError> {
        SpeedEffect::from_mm_s(spec.alpha, spec.v_ref_mm_s)
    }

    fn to_spec(&self) -> SpeedSpec {
        SpeedSpec {
            alpha: self.alpha,
            v_ref_mm_s: self.v_ref_mm_s,
        }
    }

    /// [`SpeedEffect::factor`].
    #[inline]
    fn shear_factor(&self, speed_m_s: f64) -> f64 {
        self.factor(speed_m_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::{Effect, EffectId};
    use crate::wheel::{OperatingPoint, Wheel};

    #[test]
    fn speed_factor_is_one_at_reference_and_clamped_at_rest() {
        let s = SpeedEffect::new(0.1, 0.02).unwrap();
        assert!((s.factor(0.02) - 1.0).abs() < 1e-15);
        assert!((s.factor(0.02 * std::f64::consts::E) - 1.1).abs() < 1e-12);
        assert_eq!(s.factor(0.0), s.factor(SpeedEffect::V_FLOOR_M_S));
        assert!(s.factor(0.0) > 0.0);
    }

    #[test]
    fn start_effects_put_the_references_at_the_data_centre() {
        let w = Wheel::cylinder(0.15, 0.11).unwrap();
        // Speeds 30, 40, 60, 90 mm/s (median 50 mm/s, far from the default 10 mm/s); loads
        // 20, 20, 30, 90 N.
        let pts: Vec<OperatingPoint> = [(20.0, 0.03), (20.0, 0.04), (30.0, 0.06), (90.0, 0.09)]
            .iter()
            .map(|&(l, v)| OperatingPoint::new(l, 0.2, v).unwrap())
            .collect();
        let d = Design::of(pts.iter().map(|p| (&w, p)));
        assert_eq!(d.median_speed_m_s, Some(0.05));
        let Effect::Speed(sp) = EffectId::Speed.start_effect(&d) else {
            panic!("not speed")
        };
        assert_eq!(sp.v_ref_m_s(), 0.05);
        let Effect::Speed(dflt) = EffectId::Speed.default_effect() else {
            panic!("not speed")
        };
        assert_eq!(sp.alpha(), dflt.alpha());
        // load_sinkage takes its reference at the median load, 25 N (of 20, 20, 30, 90 N).
        let Effect::LoadSinkage(ls) = EffectId::LoadSinkage.start_effect(&d) else {
            panic!("not load_sinkage")
        };
        assert_eq!(ls.w_ref_n(), 25.0);
        // The speed at the floor: a standing run counts at 0.5 mm/s; an odd count's median is
        // the middle run.
        let slow: Vec<OperatingPoint> = [0.0, 0.0, 0.02]
            .iter()
            .map(|&v| OperatingPoint::new(40.0, 0.2, v).unwrap())
            .collect();
        let d = Design::of(slow.iter().map(|p| (&w, p)));
        assert_eq!(d.median_speed_m_s, Some(SpeedEffect::V_FLOOR_M_S));
        // Without runs the defaults' references are kept; other effects are their defaults.
        let none = Design::default();
        for id in EffectId::ALL {
            assert_eq!(id.start_effect(&none), id.default_effect(), "{id}");
        }
        assert_eq!(
            EffectId::Lug.start_effect(&d),
            EffectId::Lug.default_effect()
        );
    }
}
