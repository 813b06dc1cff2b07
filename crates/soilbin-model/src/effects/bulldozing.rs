//! `bulldozing`: passive earth pressure on the soil wedge pushed ahead of the rim (Bekker,
//! Wong), a resistance to forward motion.

use super::{Coefficient, EffectLaw, value_at};
use crate::corrections::Quantity;
use crate::design::DesignCovariate;
use crate::error::{ModelError, check};
use crate::soil::Soil;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// `bulldozing`: a horizontal resistance from the soil wedge pushed ahead of the rim.
///
/// After Bekker (1956) and Wong (Theory of Ground Vehicles, ch. 2), with Rankine passive
/// coefficients on a vertical face of the sinkage depth: per unit width of rim,
/// R_b = κ·(c·z·K_c + ½·γ·z²·K_γ), K_γ = Nφ = tan²(45° + φ/2), K_c = 2·√Nφ,
/// with z the (strip) sinkage, c and φ the soil's cohesion and friction angle, γ the simulant's
/// unit weight, and κ (`coefficient`) the mobilized fraction of that resistance (κ = 1: the
/// full Rankine passive pressure on a vertical wall; up to 2 for the larger inclined-wedge
/// coefficients of Bekker's form). On a drum with `wheel_shape` it is summed strip by strip
/// over the contact width.
///
/// It reduces the drawbar pull only: R_b is taken as horizontal (Bekker's convention), so the
/// vertical balance and the sinkage are unchanged, and the passive pressure acts normal to the
/// rim, through the axle, so the driving torque is unchanged too (rolling resistance T/r − DP
/// rises by R_b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bulldozing {
    coefficient: f64,
    unit_weight_n_m3: f64,
}

impl Bulldozing {
    /// Bounds of κ.
    pub const COEFFICIENT: (f64, f64) = (0.0, 2.0);
    /// Bounds of the unit weight γ, N/m³ (a fixed setting, not fitted).
    pub const UNIT_WEIGHT: (f64, f64) = (1000.0, 30_000.0);
    /// JLU-2a in the soil bin: bulk density ≈ 1.6 g/cm³ under Earth gravity (the bin is on
    /// Earth, so the wedge's weight is terrestrial): 1600 kg/m³ × 9.81 m/s² = 15 696 N/m³.
    pub const JLU2A_UNIT_WEIGHT_N_M3: f64 = 1600.0 * 9.81;
    /// Validate 0 ≤ κ ≤ 2 and 1000 ≤ γ ≤ 30 000 N/m³.
    pub fn new(coefficient: f64, unit_weight_n_m3: f64) -> Result<Self, ModelError> {
        let coefficient = check(
            "bulldozing.coefficient",
            coefficient,
            |v| (Self::COEFFICIENT.0..=Self::COEFFICIENT.1).contains(&v),
            "0 <= coefficient <= 2",
        )?;
        let unit_weight_n_m3 = check(
            "bulldozing.unit_weight_N_m3",
            unit_weight_n_m3,
            |v| (Self::UNIT_WEIGHT.0..=Self::UNIT_WEIGHT.1).contains(&v),
            "1000 <= unit_weight_N_m3 <= 30000",
        )?;
        Ok(Bulldozing {
            coefficient,
            unit_weight_n_m3,
        })
    }
    /// The same effect with the unit weight `gamma_n_m3` derived from another gravity
    /// ([`crate::Model::at_gravity`]): the file-setting bounds of `unit_weight_N_m3` (a
    /// terrestrial simulant's) do not apply to it; it must be positive and finite.
    pub fn at_unit_weight(&self, gamma_n_m3: f64) -> Result<Self, ModelError> {
        let unit_weight_n_m3 = check(
            "bulldozing unit weight at the requested gravity (N/m^3)",
            gamma_n_m3,
            |v| v > 0.0,
            "a positive unit weight",
        )?;
        Ok(Bulldozing {
            unit_weight_n_m3,
            ..*self
        })
    }
    /// κ.
    pub fn coefficient(&self) -> f64 {
        self.coefficient
    }
    /// γ, N/m³.
    pub fn unit_weight_n_m3(&self) -> f64 {
        self.unit_weight_n_m3
    }
    /// (κ·c·K_c, κ·½·γ·K_γ): R_b per unit width = first·z + second·z², N/m.
    pub fn per_width(&self, cohesion_pa: f64, phi_rad: f64) -> (f64, f64) {
        let n_phi = (std::f64::consts::FRAC_PI_4 + 0.5 * phi_rad).tan().powi(2);
        (
            self.coefficient * cohesion_pa * 2.0 * n_phi.sqrt(),
            self.coefficient * 0.5 * self.unit_weight_n_m3 * n_phi,
        )
    }
    /// R_b of a rim of width `width_m` at sinkage `z_m`, N.
    pub fn resistance_n(&self, cohesion_pa: f64, phi_rad: f64, width_m: f64, z_m: f64) -> f64 {
        let (a, b) = self.per_width(cohesion_pa, phi_rad);
        let z = z_m.max(0.0);
        width_m * (a * z + b * z * z)
    }
}

/// `bulldozing` coefficients: R_b = κ·b·(c·z·K_c + ½·γ·z²·K_γ), Rankine passive K from φ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BulldozingSpec {
    /// κ, the mobilized fraction of the passive resistance, 0..2.
    pub coefficient: f64,
    /// Unit weight γ of the simulant, N/m³, 1000..30000 (default 15696: JLU-2a at 1.6 g/cm³
    /// under Earth gravity).
    #[serde(rename = "unit_weight_N_m3", default = "default_unit_weight")]
    pub unit_weight_n_m3: f64,
}

fn default_unit_weight() -> f64 {
    Bulldozing::JLU2A_UNIT_WEIGHT_N_M3
}

impl EffectLaw for Bulldozing {
    const ID: &'static str = "bulldozing";
    const EXPLANATION: &'static str = "the rim pushes a wedge of soil ahead of it, and the passive earth pressure on that wedge resists forward motion, lowering the drawbar pull";
    const SUMMARY: &'static str =
        "Passive earth pressure of the soil wedge ahead of the rim (drawbar pull only).";
    /// A horizontal resistance ahead of the rim: the drawbar pull only.
    const ACTS_ON: &'static [Quantity] = &[Quantity::Drawbar];
    /// The resistance grows with the sinkage, which varies with the load and with the slip.
    const COVARIATES: &'static [DesignCovariate] = &[DesignCovariate::Slip, DesignCovariate::Load];
    const PARAMETERS: &'static [&'static str] = &["bulldozing.coefficient"];

    type Spec = BulldozingSpec;

    /// κ only: γ is a fixed setting, not fitted.
    fn coefficients(&self) -> Vec<Coefficient> {
        vec![Coefficient::bounded(
            "coefficient",
            self.coefficient,
            Self::COEFFICIENT,
        )]
    }

    /// A new κ, checked; the unit weight is kept as it is, also one that
    /// [`Bulldozing::at_unit_weight`] set outside [`Bulldozing::UNIT_WEIGHT`] for another
    /// gravity (a model moved to the Moon can still be refitted and differentiated in κ).
    fn with_coefficients(&self, values: &[f64]) -> Result<Self, ModelError> {
        Bulldozing::new(value_at(values, 0), Bulldozing::JLU2A_UNIT_WEIGHT_N_M3)?
            .at_unit_weight(self.unit_weight_n_m3)
    }

    /// κ = 0.5 with JLU-2a's unit weight.
    fn default_effect() -> Self {
        Bulldozing::new(0.5, Bulldozing::JLU2A_UNIT_WEIGHT_N_M3)
            .unwrap_or_else(|_| unreachable!("inside bounds"))
    }

    fn from_spec(spec: &BulldozingSpec) -> Result<Self, ModelError> {
        Bulldozing::new(spec.coefficient, spec.unit_weight_n_m3)
    }

    fn to_spec(&self) -> BulldozingSpec {
        BulldozingSpec {
            coefficient: self.coefficient,
            unit_weight_n_m3: self.unit_weight_n_m3,
        }
    }

    /// [`Bulldozing::per_width`] with the soil's c and φ. A soil that knows its unit weight
    /// (Reece's form: ρ·g at the gravity of the prediction) gives γ; a Bekker soil's does not,
    /// and the effect's own `unit_weight_N_m3` is used.
    #[inline]
    fn resistance_per_width(&self, soil: &Soil) -> (f64, f64) {
        let b = match soil.unit_weight_n_m3() {
            Some(gamma) => Bulldozing {
                unit_weight_n_m3: gamma,
                ..*self
            },
            None => *self,
        };
        b.per_width(soil.cohesion_pa(), soil.phi_rad())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rankine at φ = 30° (Nφ = 3): R_b per width = κ·(2c·√3·z + ½·γ·3·z²); a file without γ
    /// gets JLU-2a's.
    #[test]
    fn resistance_is_rankine_passive_pressure() {
        let e = Bulldozing::new(0.8, 15_000.0).unwrap();
        let phi = 30f64.to_radians();
        let (a, b) = e.per_width(170.0, phi);
        assert!((a - 0.8 * 170.0 * 2.0 * 3f64.sqrt()).abs() < 1e-9 * a);
        assert!((b - 0.8 * 0.5 * 15_000.0 * 3.0).abs() < 1e-9 * b);
        let r = e.resistance_n(170.0, phi, 0.11, 0.02);
        assert!((r - 0.11 * (a * 0.02 + b * 0.0004)).abs() < 1e-12);
        assert_eq!(e.resistance_n(170.0, phi, 0.11, -0.01), 0.0);
        let spec: BulldozingSpec = serde_json::from_str(r#"{"coefficient": 1.0}"#).unwrap();
        assert_eq!(spec.unit_weight_n_m3, Bulldozing::JLU2A_UNIT_WEIGHT_N_M3);
    }
}
