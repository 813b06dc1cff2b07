//! Named, composable modifiers of the classical Wong-Reece model: `slip_sinkage`, `lug`,
//! `wheel_shape`, `speed`, `bulldozing`, `load_sinkage`.
//!
//! Each effect has an id (the exact string used in files), coefficients with physical
//! bounds, and a one-line physical explanation. A [`crate::Model`] holds any subset of
//! them, each at most once; the solver applies them all in one pass.

use crate::error::{ModelError, check};

/// The ids of the effects, as written in files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum EffectId {
    /// Sinkage exponent grows with slip: n = n0 + n1·s (Ding et al.).
    SlipSinkage,
    /// Lugs: shearing radius r + λ·h and a lug thrust term.
    Lug,
    /// Drum wheel: contact integrated across the width over the crown profile.
    WheelShape,
    /// Rate-dependent shear strength: × (1 + α·ln(v/v_ref)).
    Speed,
    /// Passive earth pressure on the soil wedge pushed ahead of the rim (Bekker, Wong).
    Bulldozing,
    /// Load-dependent sinkage exponent: n + β·ln(W/W_ref).
    LoadSinkage,
}

impl EffectId {
    /// Every effect id.
    pub const ALL: [EffectId; 6] = [
        EffectId::SlipSinkage,
        EffectId::Lug,
        EffectId::WheelShape,
        EffectId::Speed,
        EffectId::Bulldozing,
        EffectId::LoadSinkage,
    ];

    /// The exact string used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            EffectId::SlipSinkage => "slip_sinkage",
            EffectId::Lug => "lug",
            EffectId::WheelShape => "wheel_shape",
            EffectId::Speed => "speed",
            EffectId::Bulldozing => "bulldozing",
            EffectId::LoadSinkage => "load_sinkage",
        }
    }

    /// The physical mechanism behind the effect, in one sentence.
    pub fn explanation(self) -> &'static str {
        match self {
            EffectId::SlipSinkage => {
                "slipping wheels excavate soil backwards and sink deeper than static pressure-sinkage predicts; modelled by a sinkage exponent that grows with slip"
            }
            EffectId::Lug => {
                "lugs shear the soil at a radius beyond the rim and push on it like small retaining walls, raising thrust and torque"
            }
            EffectId::WheelShape => {
                "a drum wheel's rim radius falls towards its edges, so less width touches the soil at a given sinkage and the wheel sinks deeper"
            }
            EffectId::Speed => {
                "shear strength of the granular simulant depends on the shearing rate, so thrust changes with carriage speed"
            }
            EffectId::Bulldozing => {
                "the rim pushes a wedge of soil ahead of it, and the passive earth pressure on that wedge resists forward motion, lowering the drawbar pull"
            }
            EffectId::LoadSinkage => {
                "light wheels load the soil at pressures below those of the plate tests, where the simulant responds stiffer, so the pressure-sinkage exponent depends on the load"
            }
        }
    }
}

impl std::fmt::Display for EffectId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for EffectId {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        EffectId::ALL
            .into_iter()
            .find(|id| id.as_str() == s)
            .ok_or_else(|| ModelError::UnknownEffect(s.to_string()))
    }
}

/// One coefficient of an effect, with its physical bounds (inclusive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficient {
    /// Name as written in files.
    pub name: &'static str,
    /// Current value.
    pub value: f64,
    /// Lower physical bound.
    pub min: f64,
    /// Upper physical bound.
    pub max: f64,
}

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

/// One effect with its coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Effect {
    /// See [`SlipSinkage`].
    SlipSinkage(SlipSinkage),
    /// See [`LugEffect`].
    Lug(LugEffect),
    /// See [`WheelShape`].
    WheelShape(WheelShape),
    /// See [`SpeedEffect`].
    Speed(SpeedEffect),
    /// See [`Bulldozing`].
    Bulldozing(Bulldozing),
    /// See [`LoadSinkage`].
    LoadSinkage(LoadSinkage),
}

impl Effect {
    /// The id of this effect.
    pub fn id(&self) -> EffectId {
        match self {
            Effect::SlipSinkage(_) => EffectId::SlipSinkage,
            Effect::Lug(_) => EffectId::Lug,
            Effect::WheelShape(_) => EffectId::WheelShape,
            Effect::Speed(_) => EffectId::Speed,
            Effect::Bulldozing(_) => EffectId::Bulldozing,
            Effect::LoadSinkage(_) => EffectId::LoadSinkage,
        }
    }

    /// The coefficients with their physical bounds (what a fit may vary).
    pub fn coefficients(&self) -> Vec<Coefficient> {
        let c = |name, value, (min, max): (f64, f64)| Coefficient {
            name,
            value,
            min,
            max,
        };
        match self {
            Effect::SlipSinkage(e) => vec![c("n1", e.n1, SlipSinkage::N1)],
            Effect::Lug(e) => vec![
                c("lambda", e.lambda, LugEffect::LAMBDA),
                c("thrust", e.thrust, LugEffect::THRUST),
            ],
            Effect::WheelShape(e) => {
                vec![c("crown_exponent", e.crown_exponent, WheelShape::EXPONENT)]
            }
            Effect::Speed(e) => vec![c("alpha", e.alpha, SpeedEffect::ALPHA)],
            Effect::Bulldozing(e) => {
                vec![c("coefficient", e.coefficient, Bulldozing::COEFFICIENT)]
            }
            Effect::LoadSinkage(e) => vec![c("beta", e.beta, LoadSinkage::BETA)],
        }
    }

    /// The same effect with new coefficient values, in the order of [`Effect::coefficients`],
    /// validated by the effect's constructor (fixed settings such as `speed`'s v_ref are kept).
    pub fn with_coefficients(&self, values: &[f64]) -> Result<Effect, ModelError> {
        let at = |i: usize| values.get(i).copied().unwrap_or(f64::NAN);
        Ok(match self {
            Effect::SlipSinkage(_) => Effect::SlipSinkage(SlipSinkage::new(at(0))?),
            Effect::Lug(_) => Effect::Lug(LugEffect::new(at(0), at(1))?),
            Effect::WheelShape(_) => Effect::WheelShape(WheelShape::new(at(0))?),
            Effect::Speed(e) => Effect::Speed(e.with_alpha(at(0))?),
            Effect::Bulldozing(e) => {
                Effect::Bulldozing(Bulldozing::new(at(0), e.unit_weight_n_m3)?)
            }
            Effect::LoadSinkage(e) => Effect::LoadSinkage(LoadSinkage::new(at(0), e.w_ref_n)?),
        })
    }
}

/// The set of effects of one model, each id at most once, looked up without search in the solver.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Effects {
    pub(crate) slip_sinkage: Option<SlipSinkage>,
    pub(crate) lug: Option<LugEffect>,
    pub(crate) wheel_shape: Option<WheelShape>,
    pub(crate) speed: Option<SpeedEffect>,
    pub(crate) bulldozing: Option<Bulldozing>,
    pub(crate) load_sinkage: Option<LoadSinkage>,
}

impl Effects {
    /// No effects: the classical model.
    pub fn none() -> Self {
        Effects::default()
    }

    /// Collect effects, refusing an id given twice.
    pub fn new(list: impl IntoIterator<Item = Effect>) -> Result<Self, ModelError> {
        let mut out = Effects::default();
        for e in list {
            let taken = match e {
                Effect::SlipSinkage(x) => out.slip_sinkage.replace(x).is_some(),
                Effect::Lug(x) => out.lug.replace(x).is_some(),
                Effect::WheelShape(x) => out.wheel_shape.replace(x).is_some(),
                Effect::Speed(x) => out.speed.replace(x).is_some(),
                Effect::Bulldozing(x) => out.bulldozing.replace(x).is_some(),
                Effect::LoadSinkage(x) => out.load_sinkage.replace(x).is_some(),
            };
            if taken {
                return Err(ModelError::DuplicateEffect(e.id().as_str()));
            }
        }
        Ok(out)
    }

    /// The effects present, in the order of [`EffectId::ALL`].
    pub fn list(&self) -> Vec<Effect> {
        let mut v = Vec::new();
        v.extend(self.slip_sinkage.map(Effect::SlipSinkage));
        v.extend(self.lug.map(Effect::Lug));
        v.extend(self.wheel_shape.map(Effect::WheelShape));
        v.extend(self.speed.map(Effect::Speed));
        v.extend(self.bulldozing.map(Effect::Bulldozing));
        v.extend(self.load_sinkage.map(Effect::LoadSinkage));
        v
    }

    /// Whether the effect with this id is present.
    pub fn contains(&self, id: EffectId) -> bool {
        match id {
            EffectId::SlipSinkage => self.slip_sinkage.is_some(),
            EffectId::Lug => self.lug.is_some(),
            EffectId::WheelShape => self.wheel_shape.is_some(),
            EffectId::Speed => self.speed.is_some(),
            EffectId::Bulldozing => self.bulldozing.is_some(),
            EffectId::LoadSinkage => self.load_sinkage.is_some(),
        }
    }

    /// This set with one more effect (or with `e` replacing the effect of the same id).
    pub fn with(mut self, e: Effect) -> Self {
        match e {
            Effect::SlipSinkage(x) => self.slip_sinkage = Some(x),
            Effect::Lug(x) => self.lug = Some(x),
            Effect::WheelShape(x) => self.wheel_shape = Some(x),
            Effect::Speed(x) => self.speed = Some(x),
            Effect::Bulldozing(x) => self.bulldozing = Some(x),
            Effect::LoadSinkage(x) => self.load_sinkage = Some(x),
        }
        self
    }

    /// This set without the effect of this id.
    pub fn without(mut self, id: EffectId) -> Self {
        match id {
            EffectId::SlipSinkage => self.slip_sinkage = None,
            EffectId::Lug => self.lug = None,
            EffectId::WheelShape => self.wheel_shape = None,
            EffectId::Speed => self.speed = None,
            EffectId::Bulldozing => self.bulldozing = None,
            EffectId::LoadSinkage => self.load_sinkage = None,
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_unknown_is_refused() {
        for id in EffectId::ALL {
            assert_eq!(id.as_str().parse::<EffectId>().unwrap(), id);
        }
        let e = "bulldozer".parse::<EffectId>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown effect `bulldozer`: expected one of slip_sinkage, lug, wheel_shape, speed, bulldozing, load_sinkage"
        );
    }

    #[test]
    fn duplicate_effect_is_refused() {
        let a = Effect::SlipSinkage(SlipSinkage::new(0.3).unwrap());
        let b = Effect::SlipSinkage(SlipSinkage::new(0.5).unwrap());
        assert_eq!(
            Effects::new([a, b]).unwrap_err(),
            ModelError::DuplicateEffect("slip_sinkage")
        );
        let set = Effects::new([a]).unwrap();
        assert!(set.contains(EffectId::SlipSinkage) && !set.contains(EffectId::Lug));
        assert_eq!(set.with(b).list(), vec![b]);
        assert!(set.without(EffectId::SlipSinkage).list().is_empty());
    }

    #[test]
    fn coefficients_are_inside_their_bounds_and_bounds_are_enforced() {
        assert!(LugEffect::new(1.2, 0.5).is_err());
        assert!(SpeedEffect::new(0.1, 0.0).is_err());
        assert!(WheelShape::new(0.5).is_err());
        let e = Effect::Lug(LugEffect::new(0.5, 0.3).unwrap());
        for c in e.coefficients() {
            assert!(c.min <= c.value && c.value <= c.max, "{c:?}");
        }
    }

    #[test]
    fn speed_factor_is_one_at_reference_and_clamped_at_rest() {
        let s = SpeedEffect::new(0.1, 0.02).unwrap();
        assert!((s.factor(0.02) - 1.0).abs() < 1e-15);
        assert!((s.factor(0.02 * std::f64::consts::E) - 1.1).abs() < 1e-12);
        assert_eq!(s.factor(0.0), s.factor(SpeedEffect::V_FLOOR_M_S));
        assert!(s.factor(0.0) > 0.0);
    }
}
