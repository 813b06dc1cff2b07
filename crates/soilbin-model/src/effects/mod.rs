//! Named, composable modifiers of the classical Wong-Reece model: `slip_sinkage`, `lug`,
//! `wheel_shape`, `speed`, `bulldozing`, `load_sinkage`.
//!
//! Each effect lives in one module of this folder, as one struct implementing [`EffectLaw`]:
//! its id (the exact string used in files) and plain-words explanation, its coefficients with
//! physical bounds and parameter names, its model-file form, the covariates its identifiability
//! needs, where a fit starts it, and its hooks into the one solver. The registry at the end of
//! this file (`effects!`) lists the effects once and generates from that list [`EffectId`],
//! [`Effect`], [`Effects`] and the model file's [`EffectsSpec`]: no other code matches over the
//! effects. A [`crate::Model`] holds any subset of them, each at most once; the solver applies
//! them all in one pass, through the hooks, in registry order.

use crate::corrections::Quantity;
use crate::design::{Design, DesignCovariate};
use crate::error::ModelError;
use crate::params::LinearConstraint;
use crate::soil::Soil;
use crate::wheel::Wheel;
use schemars::JsonSchema;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

mod bulldozing;
mod load_sinkage;
mod lug;
mod slip_sinkage;
mod speed;
mod wheel_shape;

pub use wheel_shape::CrownProfile;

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

impl Coefficient {
    /// A coefficient named `name` at `value` inside the bounds `(min, max)` (an effect's
    /// constant, e.g. [`SlipSinkage::N1`]).
    pub(crate) const fn bounded(name: &'static str, value: f64, (min, max): (f64, f64)) -> Self {
        Coefficient {
            name,
            value,
            min,
            max,
        }
    }
}

/// Value `i` of a coefficient vector given to [`EffectLaw::with_coefficients`]; NaN (which every
/// constructor refuses) when the vector is too short.
pub(crate) fn value_at(values: &[f64], i: usize) -> f64 {
    values.get(i).copied().unwrap_or(f64::NAN)
}

/// What an effect that changes the stresses on the rim acts on: all three quantities, since the
/// shear stress carries part of the load.
pub(crate) const RIM_STRESS_QUANTITIES: &[Quantity] =
    &[Quantity::Sinkage, Quantity::Drawbar, Quantity::Torque];

/// Everything about one effect. Implemented by one struct per module of this folder (the
/// struct holds the validated coefficients and any fixed setting) and listed once in the
/// registry (`effects!` at the end of this file).
///
/// The solver hooks have neutral defaults (the effect does not act there); the solver composes
/// them over the effects of a model in registry order, as each hook's documentation says.
pub trait EffectLaw: Copy + std::fmt::Debug + PartialEq + Sized + 'static {
    /// The id: the exact string used in files (the key under `effects` in a model file, the
    /// prefix of the parameter names).
    const ID: &'static str;
    /// The physical mechanism behind the effect, in one sentence (what `soilbin discover`
    /// prints).
    const EXPLANATION: &'static str;
    /// The effect's law in one line: the description of `effects.<id>` in the model file's
    /// schema.
    const SUMMARY: &'static str;
    /// The quantities (of sinkage, drawbar pull and torque) the effect changes at a point where
    /// it applies. Rolling resistance T/r − DP follows from torque and drawbar pull.
    const ACTS_ON: &'static [Quantity];
    /// The covariates of a design along which the effect shows: runs identify its coefficients
    /// when their design informs at least one of them ([`EffectLaw::identifiable`]).
    const COVARIATES: &'static [DesignCovariate];
    /// The parameter names of the coefficients, `<id>.<coefficient>`, in the order of
    /// [`EffectLaw::coefficients`] (as [`crate::Model::parameters`] lists them).
    const PARAMETERS: &'static [&'static str];

    /// The model-file form: the object under `effects.<id>`.
    type Spec: Copy + PartialEq + std::fmt::Debug + Serialize + DeserializeOwned + JsonSchema;

    /// The coefficients with their physical bounds (what a fit may vary).
    fn coefficients(&self) -> Vec<Coefficient>;

    /// The same effect with new coefficient values, in the order of
    /// [`EffectLaw::coefficients`], validated by the effect's constructor (fixed settings such
    /// as `speed`'s v_ref are kept).
    fn with_coefficients(&self, values: &[f64]) -> Result<Self, ModelError>;

    /// A starting value inside the bounds for a fit: a moderate, physically plausible size of
    /// the effect (never exactly zero, so every coefficient moves the prediction).
    fn default_effect() -> Self;

    /// Where the fit and the discovery start this effect on runs of design `d`: the one rule.
    /// By default [`EffectLaw::default_effect`].
    fn start_effect(d: &Design) -> Self {
        let _ = d;
        Self::default_effect()
    }

    /// Whether runs of design `d` can identify the coefficients; `Err` says why not, with the
    /// design's numbers and what would decide. By default when `d` informs one of
    /// [`EffectLaw::COVARIATES`] ([`DesignCovariate::informs`]).
    fn identifiable(d: &Design) -> Result<(), String> {
        if Self::COVARIATES.iter().any(|c| c.informs(d)) {
            Ok(())
        } else {
            Err(Self::COVARIATES
                .iter()
                .map(|c| c.why_not(d))
                .collect::<Vec<_>>()
                .join("; and "))
        }
    }

    /// Validate the model-file form.
    fn from_spec(spec: &Self::Spec) -> Result<Self, ModelError>;

    /// The model-file form, lossless: [`EffectLaw::from_spec`] gives the same effect back.
    fn to_spec(&self) -> Self::Spec;

    /// The linear constraints between this effect's parameters and the soil's or stress's that
    /// the constructors enforce ([`crate::Model::constraints`]). None by default.
    fn constraints() -> Vec<LinearConstraint> {
        Vec::new()
    }

    /// The check against the soil that [`crate::Model::new`] makes (the one the
    /// [`EffectLaw::constraints`] export). None by default.
    fn check_soil(&self, soil: &Soil) -> Result<(), ModelError> {
        let _ = soil;
        Ok(())
    }

    /// Solver hook: the sinkage exponent at slip `slip`, given the exponent `n` so far (the
    /// soil's n, then each effect's in turn). Default: `n`.
    fn exponent_at_slip(&self, n: f64, slip: f64) -> f64 {
        let _ = slip;
        n
    }

    /// Solver hook: the sinkage exponent at wheel load `load_n`, N, given the exponent `n` after
    /// every effect's [`EffectLaw::exponent_at_slip`] and the earlier effects' load terms.
    /// Default: `n`.
    fn exponent_at_load(&self, n: f64, load_n: f64) -> f64 {
        let _ = load_n;
        n
    }

    /// Solver hook: the load, N, at which this effect's load term vanishes, used for the static
    /// load taken without a load term ([`crate::Model::static_load_n`]); the first effect with
    /// one sets it. Default: none.
    fn reference_load_n(&self) -> Option<f64> {
        None
    }

    /// Solver hook: the factor on the shear strength (cohesion and friction) at carriage speed
    /// `speed_m_s`; the effects' factors multiply. Default: 1.
    fn shear_factor(&self, speed_m_s: f64) -> f64 {
        let _ = speed_m_s;
        1.0
    }

    /// Solver hook: what this effect adds to the shearing radius of `wheel`, m (the rim radius
    /// plus the effects' increases). Default: 0.
    fn shearing_radius_increase_m(&self, wheel: &Wheel) -> f64 {
        let _ = wheel;
        0.0
    }

    /// Solver hook: the extra shear strength of a rim strip of radius `r_m` of `wheel` on
    /// `soil`, as (cohesion, Pa; friction, per Pa of normal stress), with the shear factor of
    /// the effects ([`EffectLaw::shear_factor`]) already applied; added to the soil's own
    /// c·factor and tan φ·factor. Default: (0, 0).
    fn extra_shear_strength(
        &self,
        soil: &Soil,
        wheel: &Wheel,
        r_m: f64,
        shear_factor: f64,
    ) -> (f64, f64) {
        let _ = (soil, wheel, r_m, shear_factor);
        (0.0, 0.0)
    }

    /// Solver hook: a horizontal resistance per unit width of rim, (first, second) with
    /// R = first·z + second·z², N/m, at strip sinkage z; subtracted from the drawbar pull only
    /// (the effects' coefficients add). Default: (0, 0).
    fn resistance_per_width(&self, soil: &Soil) -> (f64, f64) {
        let _ = soil;
        (0.0, 0.0)
    }

    /// Whether the effect acts on `wheel` at all (lugs on lugged wheels, a crown on drums).
    /// Two effects that act on the same wheels only, and not on every wheel of a design, cannot
    /// be told apart by that design. Default: every wheel.
    fn applies_to(wheel: &Wheel) -> bool {
        let _ = wheel;
        true
    }

    /// Solver hook: the crown exponent p when `wheel` is integrated strip by strip across its
    /// width over the crown profile r(y) = R − (R − r_e)·|2y/b|^p (see [`WheelShape`]); the
    /// first effect with one sets it. Default: none (one strip of radius R).
    fn crown_profile(&self, wheel: &Wheel) -> Option<CrownProfile> {
        let _ = wheel;
        None
    }
}

/// The registry: one line per effect, `Variant => module::{Law, Spec}`, in the order of
/// [`EffectId::ALL`]. `module` is also the effect's field in [`Effects`] and [`EffectsSpec`]
/// (the key in files, so it must equal the law's [`EffectLaw::ID`]; a test checks).
macro_rules! effects {
    ($($variant:ident => $module:ident::{$law:ident, $spec:ident}),+ $(,)?) => {
        $(pub use self::$module::{$law, $spec};)+

        /// The ids of the effects, as written in files.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum EffectId {
            $(
                #[doc = concat!("`", stringify!($module), "`: see [`", stringify!($law), "`].")]
                $variant,
            )+
        }

        impl EffectId {
            /// Every effect id, in registry order.
            pub const ALL: [EffectId; [$(stringify!($variant)),+].len()] =
                [$(EffectId::$variant),+];

            /// The exact string used in files.
            pub fn as_str(self) -> &'static str {
                match self {
                    $(EffectId::$variant => <$law as EffectLaw>::ID,)+
                }
            }

            /// The physical mechanism behind the effect, in one sentence.
            pub fn explanation(self) -> &'static str {
                match self {
                    $(EffectId::$variant => <$law as EffectLaw>::EXPLANATION,)+
                }
            }

            /// The quantities (of sinkage, drawbar pull and torque) the effect changes at a
            /// point where it applies ([`EffectLaw::ACTS_ON`]).
            pub fn acts_on(self) -> &'static [Quantity] {
                match self {
                    $(EffectId::$variant => <$law as EffectLaw>::ACTS_ON,)+
                }
            }

            /// Whether the effect acts on `wheel` at all ([`EffectLaw::applies_to`]).
            pub fn applies_to(self, wheel: &Wheel) -> bool {
                match self {
                    $(EffectId::$variant => <$law as EffectLaw>::applies_to(wheel),)+
                }
            }

            /// The covariates of a design along which the effect shows
            /// ([`EffectLaw::COVARIATES`]).
            pub fn covariates(self) -> &'static [DesignCovariate] {
                match self {
                    $(EffectId::$variant => <$law as EffectLaw>::COVARIATES,)+
                }
            }

            /// Whether runs of this design can identify the effect's coefficients; `Err` says
            /// why not ([`EffectLaw::identifiable`]).
            pub fn identifiable(self, d: &Design) -> Result<(), String> {
                match self {
                    $(EffectId::$variant => <$law as EffectLaw>::identifiable(d),)+
                }
            }

            /// The parameter names of the coefficients, `<id>.<coefficient>`
            /// ([`EffectLaw::PARAMETERS`]).
            pub fn parameter_names(self) -> &'static [&'static str] {
                match self {
                    $(EffectId::$variant => <$law as EffectLaw>::PARAMETERS,)+
                }
            }

            /// The linear constraints the effect adds to a model ([`EffectLaw::constraints`]).
            pub fn constraints(self) -> Vec<LinearConstraint> {
                match self {
                    $(EffectId::$variant => <$law as EffectLaw>::constraints(),)+
                }
            }

            /// A starting value inside the bounds for a fit ([`EffectLaw::default_effect`]):
            /// a moderate, physically plausible size of the effect (never exactly zero, so
            /// every coefficient moves the prediction). `speed` takes its reference speed at
            /// 10 mm/s, the middle of the rig's range (on data, [`EffectId::start_effect`] puts
            /// it at the runs' median speed), and `load_sinkage` its reference load at 50 N.
            pub fn default_effect(self) -> Effect {
                match self {
                    $(EffectId::$variant => Effect::$variant(<$law as EffectLaw>::default_effect()),)+
                }
            }

            /// Where the fit and the discovery start this effect on runs of design `d`: the one
            /// rule ([`EffectLaw::start_effect`]; `speed` takes v_ref at the runs' median
            /// speed, see [`SpeedEffect`]).
            pub fn start_effect(self, d: &Design) -> Effect {
                match self {
                    $(EffectId::$variant => Effect::$variant(<$law as EffectLaw>::start_effect(d)),)+
                }
            }
        }

        /// One effect with its coefficients.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum Effect {
            $(
                #[doc = concat!("See [`", stringify!($law), "`].")]
                $variant($law),
            )+
        }

        $(
            impl From<$law> for Effect {
                fn from(e: $law) -> Effect {
                    Effect::$variant(e)
                }
            }
        )+

        impl Effect {
            /// The id of this effect.
            pub fn id(&self) -> EffectId {
                match self {
                    $(Effect::$variant(_) => EffectId::$variant,)+
                }
            }

            /// The coefficients with their physical bounds (what a fit may vary).
            pub fn coefficients(&self) -> Vec<Coefficient> {
                match self {
                    $(Effect::$variant(e) => e.coefficients(),)+
                }
            }

            /// The same effect with new coefficient values, in the order of
            /// [`Effect::coefficients`], validated by the effect's constructor (fixed settings
            /// such as `speed`'s v_ref are kept).
            pub fn with_coefficients(&self, values: &[f64]) -> Result<Effect, ModelError> {
                Ok(match self {
                    $(Effect::$variant(e) => Effect::$variant(e.with_coefficients(values)?),)+
                })
            }

            /// [`EffectLaw::check_soil`].
            pub(crate) fn check_soil(&self, soil: &Soil) -> Result<(), ModelError> {
                match self {
                    $(Effect::$variant(e) => e.check_soil(soil),)+
                }
            }

            /// [`EffectLaw::exponent_at_slip`].
            #[inline]
            pub(crate) fn exponent_at_slip(&self, n: f64, slip: f64) -> f64 {
                match self {
                    $(Effect::$variant(e) => e.exponent_at_slip(n, slip),)+
                }
            }

            /// [`EffectLaw::exponent_at_load`].
            #[inline]
            pub(crate) fn exponent_at_load(&self, n: f64, load_n: f64) -> f64 {
                match self {
                    $(Effect::$variant(e) => e.exponent_at_load(n, load_n),)+
                }
            }

            /// [`EffectLaw::reference_load_n`].
            pub(crate) fn reference_load_n(&self) -> Option<f64> {
                match self {
                    $(Effect::$variant(e) => e.reference_load_n(),)+
                }
            }

            /// [`EffectLaw::shear_factor`].
            #[inline]
            pub(crate) fn shear_factor(&self, speed_m_s: f64) -> f64 {
                match self {
                    $(Effect::$variant(e) => e.shear_factor(speed_m_s),)+
                }
            }

            /// [`EffectLaw::shearing_radius_increase_m`].
            #[inline]
            pub(crate) fn shearing_radius_increase_m(&self, wheel: &Wheel) -> f64 {
                match self {
                    $(Effect::$variant(e) => e.shearing_radius_increase_m(wheel),)+
                }
            }

            /// [`EffectLaw::extra_shear_strength`].
            #[inline]
            pub(crate) fn extra_shear_strength(
                &self,
                soil: &Soil,
                wheel: &Wheel,
                r_m: f64,
                shear_factor: f64,
            ) -> (f64, f64) {
                match self {
                    $(Effect::$variant(e) => e.extra_shear_strength(soil, wheel, r_m, shear_factor),)+
                }
            }

            /// [`EffectLaw::resistance_per_width`].
            #[inline]
            pub(crate) fn resistance_per_width(&self, soil: &Soil) -> (f64, f64) {
                match self {
                    $(Effect::$variant(e) => e.resistance_per_width(soil),)+
                }
            }

            /// [`EffectLaw::crown_profile`].
            #[inline]
            pub(crate) fn crown_profile(&self, wheel: &Wheel) -> Option<CrownProfile> {
                match self {
                    $(Effect::$variant(e) => e.crown_profile(wheel),)+
                }
            }
        }

        /// The set of effects of one model, each id at most once, looked up without search in
        /// the solver.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct Effects {
            $(pub(crate) $module: Option<$law>,)+
        }

        impl Effects {
            /// Collect effects, refusing an id given twice.
            pub fn new(list: impl IntoIterator<Item = Effect>) -> Result<Self, ModelError> {
                let mut out = Effects::default();
                for e in list {
                    let taken = match e {
                        $(Effect::$variant(x) => out.$module.replace(x).is_some(),)+
                    };
                    if taken {
                        return Err(ModelError::DuplicateEffect(e.id().as_str()));
                    }
                }
                Ok(out)
            }

            /// The effects present, in the order of [`EffectId::ALL`], without allocating.
            pub fn iter(&self) -> impl Iterator<Item = Effect> + use<> {
                [$(self.$module.map(Effect::$variant)),+].into_iter().flatten()
            }

            /// Whether the effect with this id is present.
            pub fn contains(&self, id: EffectId) -> bool {
                match id {
                    $(EffectId::$variant => self.$module.is_some(),)+
                }
            }

            /// This set with one more effect (or with `e` replacing the effect of the same id).
            pub fn with(mut self, e: Effect) -> Self {
                match e {
                    $(Effect::$variant(x) => self.$module = Some(x),)+
                }
                self
            }

            /// This set without the effect of this id.
            pub fn without(mut self, id: EffectId) -> Self {
                match id {
                    $(EffectId::$variant => self.$module = None,)+
                }
                self
            }
        }

        /// Effects by id.
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
        #[serde(deny_unknown_fields)]
        pub struct EffectsSpec {
            $(
                #[serde(default, skip_serializing_if = "Option::is_none")]
                #[schemars(description = <$law as EffectLaw>::SUMMARY)]
                pub $module: Option<$spec>,
            )+
        }

        impl EffectsSpec {
            /// Validate into an effect set (each effect by its [`EffectLaw::from_spec`], in
            /// registry order).
            pub fn build(&self) -> Result<Effects, ModelError> {
                let mut list = Vec::new();
                $(
                    if let Some(e) = &self.$module {
                        list.push(Effect::$variant(<$law as EffectLaw>::from_spec(e)?));
                    }
                )+
                Effects::new(list)
            }

            /// The file form of an effect set.
            pub fn from_effects(effects: &Effects) -> Self {
                EffectsSpec {
                    $($module: effects.$module.map(|e| e.to_spec()),)+
                }
            }
        }
    };
}

effects! {
    SlipSinkage => slip_sinkage::{SlipSinkage, SlipSinkageSpec},
    Lug => lug::{LugEffect, LugSpec},
    WheelShape => wheel_shape::{WheelShape, WheelShapeSpec},
    Speed => speed::{SpeedEffect, SpeedSpec},
    Bulldozing => bulldozing::{Bulldozing, BulldozingSpec},
    LoadSinkage => load_sinkage::{LoadSinkage, LoadSinkageSpec},
}

impl EffectId {
    /// The ids as a list in words, `slip_sinkage, lug, ...` (for messages that name them all).
    pub fn all_ids() -> String {
        EffectId::ALL.map(EffectId::as_str).join(", ")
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

impl Effect {
    /// The parameter names of the coefficients, `<id>.<coefficient>`, in the order of
    /// [`Effect::coefficients`].
    pub fn parameter_names(&self) -> &'static [&'static str] {
        self.id().parameter_names()
    }
}

impl Effects {
    /// No effects: the classical model.
    pub fn none() -> Self {
        Effects::default()
    }

    /// The effects present, in the order of [`EffectId::ALL`].
    pub fn list(&self) -> Vec<Effect> {
        self.iter().collect()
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
    fn default_effects_carry_their_id_and_lie_inside_their_bounds() {
        for id in EffectId::ALL {
            let e = id.default_effect();
            assert_eq!(e.id(), id);
            for c in e.coefficients() {
                assert!(c.min < c.value && c.value < c.max, "{id}: {c:?}");
            }
            assert!(!id.acts_on().is_empty());
        }
    }

    /// The registry is consistent for every effect: the id round-trips through `as_str` and
    /// `FromStr` and is the effect's key in the model file; its default effect carries the id,
    /// lies strictly inside its bounds, round-trips through the file form (JSON) exactly and
    /// through `with_coefficients`; its parameter names are `<id>.<coefficient>`, one per
    /// coefficient; the set operations find it in its own slot.
    #[test]
    fn every_registered_effect_is_consistent() {
        let mut all = Effects::none();
        for (i, id) in EffectId::ALL.into_iter().enumerate() {
            assert_eq!(id.as_str().parse::<EffectId>(), Ok(id));
            assert_eq!(id.to_string(), id.as_str());
            assert!(
                !id.explanation().is_empty() && !id.acts_on().is_empty(),
                "{id}"
            );
            assert!(!id.covariates().is_empty(), "{id}");
            let e = id.default_effect();
            assert_eq!(e.id(), id);
            let coefficients = e.coefficients();
            assert!(!coefficients.is_empty(), "{id}");
            for c in &coefficients {
                assert!(c.min < c.value && c.value < c.max, "{id}: {c:?}");
            }
            let names: Vec<String> = coefficients
                .iter()
                .map(|c| format!("{id}.{}", c.name))
                .collect();
            assert_eq!(e.parameter_names(), names, "{id}");
            let values: Vec<f64> = coefficients.iter().map(|c| c.value).collect();
            assert_eq!(e.with_coefficients(&values), Ok(e), "{id}");
            // The file form: the id is the only key, and JSON gives the same effect back.
            let one = Effects::new([e]).unwrap();
            let spec = EffectsSpec::from_effects(&one);
            let json = serde_json::to_value(spec).unwrap();
            let keys: Vec<&String> = json.as_object().unwrap().keys().collect();
            assert_eq!(keys, [id.as_str()], "{id}");
            let back: EffectsSpec = serde_json::from_value(json).unwrap();
            assert_eq!(back, spec, "{id}");
            assert_eq!(back.build(), Ok(one), "{id}");
            // The set's slots.
            assert_eq!(one.list(), vec![e]);
            assert!(one.contains(id) && one.without(id) == Effects::none());
            all = all.with(e);
            assert_eq!(all.list().len(), i + 1);
            assert_eq!(all.list()[i], e, "registry order is EffectId::ALL order");
        }
        // The schema lists exactly the ids under `effects`.
        let schema = serde_json::to_value(schemars::schema_for!(EffectsSpec)).unwrap();
        let mut keys: Vec<&str> = schema["properties"]
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        let mut ids = EffectId::ALL.map(EffectId::as_str);
        keys.sort_unstable();
        ids.sort_unstable();
        assert_eq!(keys, ids);
        assert_eq!(
            EffectId::all_ids(),
            "slip_sinkage, lug, wheel_shape, speed, bulldozing, load_sinkage"
        );
    }

    /// The default hooks are neutral: an effect that does not act on a part of the solver
    /// leaves it exactly as it was.
    #[test]
    fn default_hooks_are_neutral() {
        let soil = Soil::new(crate::soil::SoilParams {
            kc: 1400.0,
            kphi: 820_000.0,
            n: 1.0,
            c: 170.0,
            phi_deg: 30.0,
            k: 0.018,
        })
        .unwrap();
        let lugs = Some(crate::wheel::Lugs::new(16, 0.01, 0.003).unwrap());
        let drum = Wheel::new(0.15, 0.11, crate::wheel::ShapeKind::Drum, Some(0.13), lugs).unwrap();
        let e = Effect::Bulldozing(Bulldozing::new(0.5, 15_000.0).unwrap());
        assert_eq!(e.exponent_at_slip(0.7, 0.3), 0.7);
        assert_eq!(e.exponent_at_load(0.7, 80.0), 0.7);
        assert_eq!(e.reference_load_n(), None);
        assert_eq!(e.shear_factor(0.05), 1.0);
        assert_eq!(e.shearing_radius_increase_m(&drum), 0.0);
        assert_eq!(e.extra_shear_strength(&soil, &drum, 0.15, 1.2), (0.0, 0.0));
        assert_eq!(e.crown_profile(&drum), None);
        assert_eq!(e.check_soil(&soil), Ok(()));
        assert!(EffectId::Bulldozing.constraints().is_empty());
        let s = Effect::SlipSinkage(SlipSinkage::new(0.4).unwrap());
        assert_eq!(s.resistance_per_width(&soil), (0.0, 0.0));
    }
}
