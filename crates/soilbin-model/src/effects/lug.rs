//! `lug`: lugs shear the soil at a radius beyond the rim and push on it like small retaining
//! walls: shearing radius r + λ·h and a lug thrust term.

use super::{Coefficient, EffectLaw, RIM_STRESS_QUANTITIES, value_at};
use crate::corrections::Quantity;
use crate::design::DesignCovariate;
use crate::error::{ModelError, check};
use crate::soil::Soil;
use crate::wheel::Wheel;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// `lug`: shearing radius r + λ·h, and a thrust from passive earth pressure on the lug faces.
///
/// The lug thrust is an extra tangential stress on the rim,
/// Δτ(θ) = κ · (N·h / (2π·r)) · (σ(θ)·(Nφ − 1) + 2c·√Nφ) · (1 − e^(−|j|/K)),
/// with Nφ = tan²(45° + φ/2) (Rankine passive coefficient), N lugs of height h, and κ the
/// fraction of the passive resistance that is mobilized (`thrust`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LugEffect {
    lambda: f64,
    thrust: f64,
}

impl LugEffect {
    /// Bounds of λ.
    pub const LAMBDA: (f64, f64) = (0.0, 1.0);
    /// Bounds of κ.
    pub const THRUST: (f64, f64) = (0.0, 1.0);
    /// Validate λ ∈ [0, 1] and κ ∈ [0, 1].
    pub fn new(lambda: f64, thrust: f64) -> Result<Self, ModelError> {
        let lambda = check(
            "lug.lambda",
            lambda,
            |v| (Self::LAMBDA.0..=Self::LAMBDA.1).contains(&v),
            "0 <= lambda <= 1",
        )?;
        let thrust = check(
            "lug.thrust",
            thrust,
            |v| (Self::THRUST.0..=Self::THRUST.1).contains(&v),
            "0 <= thrust <= 1",
        )?;
        Ok(LugEffect { lambda, thrust })
    }
    /// λ: fraction of the lug height added to the shearing radius.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }
    /// κ: mobilized fraction of the passive lug resistance.
    pub fn thrust(&self) -> f64 {
        self.thrust
    }
}

/// `lug` coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LugSpec {
    /// λ in r_s = r + λ·h, 0..1.
    pub lambda: f64,
    /// Mobilized fraction κ of the passive lug resistance, 0..1 (default 0: no lug thrust).
    #[serde(default)]
    pub thrust: f64,
}

impl EffectLaw for LugEffect {
    const ID: &'static str = "lug";
    const EXPLANATION: &'static str = "lugs shear the soil at a radius beyond the rim and push on it like small retaining walls, raising thrust and torque";
    const SUMMARY: &'static str = "Lugs: shearing radius r + λ·h and lug thrust.";
    const ACTS_ON: &'static [Quantity] = RIM_STRESS_QUANTITIES;
    const COVARIATES: &'static [DesignCovariate] = &[DesignCovariate::Lugs];
    const PARAMETERS: &'static [&'static str] = &["lug.lambda", "lug.thrust"];

    type Spec = LugSpec;

    /// Lugged wheels only.
    fn applies_to(wheel: &Wheel) -> bool {
        wheel.lugs().is_some()
    }

    fn coefficients(&self) -> Vec<Coefficient> {
        vec![
            Coefficient::bounded("lambda", self.lambda, Self::LAMBDA),
            Coefficient::bounded("thrust", self.thrust, Self::THRUST),
        ]
    }

    fn with_coefficients(&self, values: &[f64]) -> Result<Self, ModelError> {
        LugEffect::new(value_at(values, 0), value_at(values, 1))
    }

    fn default_effect() -> Self {
        LugEffect::new(0.5, 0.3).unwrap_or_else(|_| unreachable!("inside [0, 1]"))
    }

    fn from_spec(spec: &LugSpec) -> Result<Self, ModelError> {
        LugEffect::new(spec.lambda, spec.thrust)
    }

    fn to_spec(&self) -> LugSpec {
        LugSpec {
            lambda: self.lambda,
            thrust: self.thrust,
        }
    }

    /// λ·h on a lugged wheel, 0 on a smooth one.
    #[inline]
    fn shearing_radius_increase_m(&self, wheel: &Wheel) -> f64 {
        wheel
            .lugs()
            .map_or(0.0, |lugs| self.lambda * lugs.height_m())
    }

    /// Rankine passive pressure on the lug faces, spread over the lug pitch: with
    /// spread = κ·N·h/(2π·r), (spread·2c·√Nφ, spread·(Nφ − 1)), each × the shear factor; (0, 0)
    /// on a smooth wheel.
    #[inline]
    fn extra_shear_strength(
        &self,
        soil: &Soil,
        wheel: &Wheel,
        r_m: f64,
        shear_factor: f64,
    ) -> (f64, f64) {
        let Some(lugs) = wheel.lugs() else {
            return (0.0, 0.0);
        };
        let n_phi = (std::f64::consts::FRAC_PI_4 + 0.5 * soil.phi_rad())
            .tan()
            .powi(2);
        let spread =
            self.thrust * f64::from(lugs.count()) * lugs.height_m() / (std::f64::consts::TAU * r_m);
        (
            spread * 2.0 * soil.cohesion_pa() * n_phi.sqrt() * shear_factor,
            spread * (n_phi - 1.0) * shear_factor,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::soil::SoilParams;
    use crate::wheel::{Lugs, ShapeKind};

    /// On a lugged wheel the shearing radius grows by λ·h and the thrust terms are the Rankine
    /// passive pressure spread over the pitch (φ = 30°: Nφ = 3); a smooth wheel gets neither.
    #[test]
    fn lug_terms_follow_rankine_and_vanish_on_a_smooth_wheel() {
        let soil = Soil::new(SoilParams {
            kc: 1400.0,
            kphi: 820_000.0,
            n: 1.0,
            c: 170.0,
            phi_deg: 30.0,
            k: 0.018,
        })
        .unwrap();
        let lugs = Some(Lugs::new(16, 0.01, 0.003).unwrap());
        let lugged = Wheel::new(0.15, 0.11, ShapeKind::Cylinder, None, lugs).unwrap();
        let smooth = Wheel::cylinder(0.15, 0.11).unwrap();
        let e = LugEffect::new(0.5, 0.3).unwrap();
        assert!((e.shearing_radius_increase_m(&lugged) - 0.005).abs() < 1e-15);
        assert_eq!(e.shearing_radius_increase_m(&smooth), 0.0);
        let spread = 0.3 * 16.0 * 0.01 / (std::f64::consts::TAU * 0.15);
        let (dc, dt) = e.extra_shear_strength(&soil, &lugged, 0.15, 1.1);
        assert!((dc - spread * 2.0 * 170.0 * 3f64.sqrt() * 1.1).abs() < 1e-9 * dc);
        assert!((dt - spread * 2.0 * 1.1).abs() < 1e-12);
        assert_eq!(
            e.extra_shear_strength(&soil, &smooth, 0.15, 1.1),
            (0.0, 0.0)
        );
    }
}
