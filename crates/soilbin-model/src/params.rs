//! A parameter-vector view of a [`Model`]: names, values and bounds, the linear constraints
//! that tie parameters together, and values in → validated model out.
//!
//! The bounds exported here are the constants the constructors check ([`Soil::KC`],
//! [`Stress::A0`], [`crate::LugEffect::LAMBDA`], ...), so a fit that keeps every parameter inside
//! [`Param::min`, `Param::max`] and every [`LinearConstraint`] satisfied builds a model the
//! constructors accept. Names: soil `kc`, `kphi`, `n`, `c`, `phi_deg`, `K`; stress `a0`, `a1`,
//! `b0`, `b1`; effects `<effect id>.<coefficient>` (only for effects present in the model).

use crate::effects::Effect;
use crate::error::ModelError;
use crate::soil::{Soil, SoilParams, SoilSpec, Stress, StressParams};
use crate::solver::Model;

/// The unit of a parameter's value as [`Model::parameters`] names it and the model file
/// writes it: Bekker's moduli in N/m^(n+1) and N/m^(n+2) (their unit depends on n), c in Pa,
/// φ in degrees, K in m; the stress and effect coefficients are dimensionless (empty string).
/// A per-state name (`kphi[natural]`) has its parameter's unit.
pub fn unit_of(name: &str) -> &'static str {
    match name.split('[').next().unwrap_or(name) {
        "kc" => "N/m^(n+1)",
        "kphi" => "N/m^(n+2)",
        "c" => "Pa",
        "phi_deg" => "deg",
        "K" => "m",
        _ => "",
    }
}

/// An interval of admissible values; either end may be open (excluded) or infinite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower end (`-inf` when unbounded).
    pub min: f64,
    /// Upper end (`inf` when unbounded).
    pub max: f64,
    /// Whether `min` itself is excluded.
    pub min_open: bool,
    /// Whether `max` itself is excluded.
    pub max_open: bool,
}

impl Bounds {
    /// [min, max].
    pub const fn closed(min: f64, max: f64) -> Self {
        Bounds {
            min,
            max,
            min_open: false,
            max_open: false,
        }
    }
    /// (min, max).
    pub const fn open_open(min: f64, max: f64) -> Self {
        Bounds {
            min,
            max,
            min_open: true,
            max_open: true,
        }
    }
    /// (min, max].
    pub const fn open_closed(min: f64, max: f64) -> Self {
        Bounds {
            min,
            max,
            min_open: true,
            max_open: false,
        }
    }
    /// [min, max).
    pub const fn closed_open(min: f64, max: f64) -> Self {
        Bounds {
            min,
            max,
            min_open: false,
            max_open: true,
        }
    }
    /// [min, ∞).
    pub const fn at_least(min: f64) -> Self {
        Bounds::closed(min, f64::INFINITY)
    }
    /// (min, ∞).
    pub const fn above(min: f64) -> Self {
        Bounds {
            min,
            max: f64::INFINITY,
            min_open: true,
            max_open: false,
        }
    }
    /// Whether `v` is finite and inside.
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && (if self.min_open {
                v > self.min
            } else {
                v >= self.min
            })
            && (if self.max_open {
                v < self.max
            } else {
                v <= self.max
            })
    }
}

/// One named model parameter with its value and the bounds its constructor enforces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// Name (see the module documentation).
    pub name: &'static str,
    /// Current value (in the file's unit: φ in degrees).
    pub value: f64,
    /// Lower bound (`-inf` when unbounded).
    pub min: f64,
    /// Upper bound (`inf` when unbounded).
    pub max: f64,
    /// Whether `min` is excluded (e.g. kphi > 0): a solver should keep a margin.
    pub min_open: bool,
    /// Whether `max` is excluded (e.g. φ < 70°).
    pub max_open: bool,
}

impl Param {
    fn new(name: &'static str, value: f64, b: Bounds) -> Self {
        Param {
            name,
            value,
            min: b.min,
            max: b.max,
            min_open: b.min_open,
            max_open: b.max_open,
        }
    }
    /// The bounds as an interval.
    pub fn bounds(&self) -> Bounds {
        Bounds {
            min: self.min,
            max: self.max,
            min_open: self.min_open,
            max_open: self.max_open,
        }
    }
}

/// lower ≤ Σ coef·param ≤ upper, with ±∞ where a side is absent.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearConstraint {
    /// The constraint in words, e.g. `0 <= a0 + a1 <= 1`.
    pub name: &'static str,
    /// (parameter name, coefficient).
    pub terms: Vec<(&'static str, f64)>,
    /// Lower side (`-inf` when absent).
    pub lower: f64,
    /// Upper side (`inf` when absent).
    pub upper: f64,
}

impl LinearConstraint {
    /// Σ coef·param at `values`, or `None` if a term's parameter is not among `values` (a
    /// missing parameter is never taken as 0).
    pub fn evaluate(&self, values: &[Param]) -> Option<f64> {
        self.terms.iter().try_fold(0.0, |acc, &(name, coef)| {
            values
                .iter()
                .find(|p| p.name == name)
                .map(|p| acc + coef * p.value)
        })
    }
}

impl Model {
    /// Every parameter of this model with its value and bounds: soil, stress, then the
    /// coefficients of the effects present, in [`crate::EffectId::ALL`] order.
    pub fn parameters(&self) -> Vec<Param> {
        let soil = self.soil();
        let st = self.stress();
        // Reece's soil exports its dimensionless moduli in place of Bekker's (ρ and g are
        // measured, not fitted).
        let moduli = match soil.reece_moduli() {
            None => [
                Param::new("kc", soil.kc(), Soil::KC),
                Param::new("kphi", soil.kphi(), Soil::KPHI),
            ],
            Some((kc_prime, kphi_prime, _)) => [
                Param::new("kc_prime", kc_prime, Soil::KC_PRIME),
                Param::new("kphi_prime", kphi_prime, Soil::KPHI_PRIME),
            ],
        };
        let mut v = moduli.to_vec();
        v.extend([
            Param::new("n", soil.n(), Soil::N),
            Param::new("c", soil.cohesion_pa(), Soil::C),
            Param::new("phi_deg", soil.phi_deg(), Soil::PHI_DEG),
            Param::new("K", soil.shear_modulus_m(), Soil::K),
            Param::new("a0", st.a0(), Stress::A0),
            Param::new("a1", st.a1(), Stress::A1),
            Param::new("b0", st.b0(), Stress::B0),
            Param::new("b1", st.b1(), Stress::B1),
        ]);
        for e in self.effects().iter() {
            for (c, &name) in e.coefficients().iter().zip(e.parameter_names()) {
                v.push(Param::new(name, c.value, Bounds::closed(c.min, c.max)));
            }
        }
        v
    }

    /// The linear constraints between parameters that the constructors enforce:
    /// `0 <= a0 + a1 <= 1`, `-1 <= b0 + b1 <= 0`, and those of the effects present, in
    /// [`crate::EffectId::ALL`] order ([`crate::effects::EffectLaw::constraints`]: with `slip_sinkage`
    /// `n + slip_sinkage.n1 <= 2.5`).
    pub fn constraints(&self) -> Vec<LinearConstraint> {
        let mut v = vec![
            LinearConstraint {
                name: "0 <= a0 + a1 <= 1",
                terms: vec![("a0", 1.0), ("a1", 1.0)],
                lower: Stress::A_SUM.min,
                upper: Stress::A_SUM.max,
            },
            LinearConstraint {
                name: "-1 <= b0 + b1 <= 0",
                terms: vec![("b0", 1.0), ("b1", 1.0)],
                lower: Stress::B_SUM.min,
                upper: Stress::B_SUM.max,
            },
        ];
        for e in self.effects().iter() {
            v.extend(e.id().constraints());
        }
        v
    }

    /// This model with the named parameters set to new values, validated by the constructors.
    ///
    /// Names not in [`Model::parameters`] (including coefficients of effects the model does
    /// not have) are refused with [`ModelError::UnknownParameter`].
    pub fn with_parameters(&self, values: &[(&str, f64)]) -> Result<Model, ModelError> {
        // Only what the names touch is rebuilt (the sensitivities build two models per
        // parameter per point): the soil, the stress distribution, each effect named.
        let mut soil: SoilParams = self.soil().params();
        let mut reece = match self.soil().spec() {
            SoilSpec::Reece(r) => Some(r),
            SoilSpec::Bekker(_) => None,
        };
        let st = self.stress();
        let mut stress = StressParams {
            a0: st.a0(),
            a1: st.a1(),
            b0: Some(st.b0()),
            b1: Some(st.b1()),
        };
        let (mut soil_changed, mut stress_changed) = (false, false);
        // The effects named, each with its coefficient values (all changes to one effect go
        // to its constructor together).
        let mut touched: Vec<(Effect, Vec<f64>)> = Vec::new();
        for &(name, value) in values {
            match (name, reece.as_mut()) {
                ("kc_prime", Some(r)) => r.kc_prime = value,
                ("kphi_prime", Some(r)) => r.kphi_prime = value,
                ("n", Some(r)) => r.n = value,
                ("c", Some(r)) => r.c = value,
                ("phi_deg", Some(r)) => r.phi_deg = value,
                ("K", Some(r)) => r.k = value,
                ("kc", None) => soil.kc = value,
                ("kphi", None) => soil.kphi = value,
                ("n", None) => soil.n = value,
                ("c", None) => soil.c = value,
                ("phi_deg", None) => soil.phi_deg = value,
                ("K", None) => soil.k = value,
                ("kc" | "kphi", Some(_)) | ("kc_prime" | "kphi_prime", None) => {
                    return Err(ModelError::UnknownParameter(name.to_string()));
                }
                ("a0", _) => stress.a0 = value,
                ("a1", _) => stress.a1 = value,
                ("b0", _) => stress.b0 = Some(value),
                ("b1", _) => stress.b1 = Some(value),
                (other, _) => {
                    let Some((e, i)) = self.effects().iter().find_map(|e| {
                        e.parameter_names()
                            .iter()
                            .position(|&name| name == other)
                            .map(|i| (e, i))
                    }) else {
                        return Err(ModelError::UnknownParameter(other.to_string()));
                    };
                    let at = match touched.iter().position(|(t, _)| t.id() == e.id()) {
                        Some(at) => at,
                        None => {
                            touched.push((e, e.coefficients().iter().map(|c| c.value).collect()));
                            touched.len() - 1
                        }
                    };
                    touched[at].1[i] = value;
                    continue;
                }
            }
            match name {
                "a0" | "a1" | "b0" | "b1" => stress_changed = true,
                _ => soil_changed = true,
            }
        }
        let mut effects = *self.effects();
        for (e, vals) in &touched {
            effects = effects.with(e.with_coefficients(vals)?);
        }
        let soil = if soil_changed {
            match (reece, self.soil().gravity_m_s2()) {
                (Some(r), Some(g)) => Soil::reece(r, g)?,
                _ => Soil::new(soil)?,
            }
        } else {
            *self.soil()
        };
        let stress = if stress_changed {
            Stress::new(stress)?
        } else {
            *st
        };
        Model::new(soil, stress, effects)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::{
        Bulldozing, Effects, LoadSinkage, LugEffect, SlipSinkage, SpeedEffect, WheelShape,
    };

    fn model(n: f64, a0: f64, a1: f64, b0: f64, b1: f64, n1: f64) -> Model {
        let soil = Soil::new(SoilParams {
            kc: 1400.0,
            kphi: 820_000.0,
            n,
            c: 170.0,
            phi_deg: 30.0,
            k: 0.018,
        })
        .unwrap();
        let stress = Stress::new(StressParams {
            a0,
            a1,
            b0: Some(b0),
            b1: Some(b1),
        })
        .unwrap();
        let effects = Effects::new([
            Effect::SlipSinkage(SlipSinkage::new(n1).unwrap()),
            Effect::Lug(LugEffect::new(0.5, 0.3).unwrap()),
            Effect::WheelShape(WheelShape::new(2.0).unwrap()),
            Effect::Speed(SpeedEffect::new(0.1, 0.015).unwrap()),
            Effect::Bulldozing(Bulldozing::new(0.5, Bulldozing::JLU2A_UNIT_WEIGHT_N_M3).unwrap()),
            Effect::LoadSinkage(LoadSinkage::new(0.1, LoadSinkage::W_REF_N).unwrap()),
        ])
        .unwrap();
        Model::new(soil, stress, effects).unwrap()
    }

    /// Values at, just inside and just outside each end of `b` (finite ends only), with
    /// whether `b` admits them.
    fn probes(b: Bounds) -> Vec<(f64, bool)> {
        let mut v = Vec::new();
        let eps = |x: f64| 1e-9 * x.abs().max(1.0);
        if b.min.is_finite() {
            v.push((b.min, !b.min_open));
            v.push((b.min + eps(b.min), true));
            v.push((b.min - eps(b.min), false));
        }
        if b.max.is_finite() {
            v.push((b.max, !b.max_open));
            v.push((b.max - eps(b.max), true));
            v.push((b.max + eps(b.max), false));
        } else {
            v.push((1e12, true));
        }
        v.push((f64::NAN, false));
        v.push((f64::INFINITY, false));
        v
    }

    #[test]
    fn every_parameter_has_its_unit_and_per_state_names_share_it() {
        let m = model(1.0, 0.4, 0.2, -0.5, 0.2, 0.3);
        for p in m.parameters() {
            let unit = unit_of(p.name);
            match p.name {
                "kc" | "kphi" => assert!(unit.starts_with("N/m^(n+"), "{}", p.name),
                "c" => assert_eq!(unit, "Pa"),
                "phi_deg" => assert_eq!(unit, "deg"),
                "K" => assert_eq!(unit, "m"),
                _ => assert_eq!(unit, "", "{} is dimensionless", p.name),
            }
        }
        // A Reece soil's moduli are dimensionless.
        let reece = crate::Soil::reece(
            crate::ReeceParams {
                kc_prime: 8.0,
                kphi_prime: 50.0,
                n: 1.0,
                c: 170.0,
                phi_deg: 35.0,
                k: 0.018,
                density_kg_m3: 1600.0,
            },
            9.81,
        )
        .unwrap();
        let r = Model::new(reece, *m.stress(), *m.effects()).unwrap();
        let names: Vec<&str> = r.parameters().iter().map(|p| p.name).collect();
        assert!(names.contains(&"kc_prime") && names.contains(&"kphi_prime"));
        assert_eq!(unit_of("kc_prime"), "");
        assert_eq!(unit_of("kphi_prime"), "");
        assert_eq!(unit_of("kphi[natural]"), unit_of("kphi"));
        assert_eq!(unit_of("n[loose]"), "");
    }

    /// Every exported parameter, at, inside and just outside its bounds: the constructor
    /// accepts exactly the values inside the bounds that also satisfy every exported linear
    /// constraint. Run at several base models, so each constraint is both slack and tight.
    #[test]
    fn exported_bounds_are_what_the_constructors_enforce() {
        let bases = [
            model(1.0, 0.4, 0.15, -0.1, -0.05, 0.4),
            model(0.3, 0.0, 0.0, 0.0, 0.0, 0.0),
            model(0.6, 1.0, -1.0, -1.0, 1.0, 1.9),
            model(1.5, 0.5, 0.5, -0.5, -0.5, 1.0),
            model(2.5, 0.2, 0.0, 0.0, -1.0, 0.0),
        ];
        let mut checked = 0;
        for base in &bases {
            let params = base.parameters();
            assert_eq!(params.len(), 18, "10 soil/stress + 8 effect coefficients");
            let constraints = base.constraints();
            for p in &params {
                assert!(p.bounds().contains(p.value), "{p:?} starts inside");
                for (value, in_box) in probes(p.bounds()) {
                    let mut moved = params.clone();
                    moved.iter_mut().find(|q| q.name == p.name).unwrap().value = value;
                    let feasible = in_box
                        && constraints.iter().all(|c| {
                            let s = c.evaluate(&moved).unwrap();
                            s >= c.lower && s <= c.upper
                        });
                    let got = base.with_parameters(&[(p.name, value)]);
                    assert_eq!(
                        got.is_ok(),
                        feasible,
                        "{} = {value}: constructor says {got:?}, exported bounds say {feasible}",
                        p.name
                    );
                    if let Ok(m) = got {
                        let back = m.parameters();
                        let q = back.iter().find(|q| q.name == p.name).unwrap();
                        assert_eq!(q.value, value, "{} round-trips exactly", p.name);
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 300, "{checked} probes");
    }

    /// `evaluate` is Σ coef·value over the terms, and `None` (never a 0 in its place) when a
    /// term's parameter is missing, as its documentation says.
    #[test]
    fn constraint_evaluate_refuses_a_missing_parameter() {
        let base = model(1.0, 0.4, 0.15, -0.1, -0.05, 0.4);
        let params = base.parameters();
        let sum = base
            .constraints()
            .into_iter()
            .find(|c| c.name == "0 <= a0 + a1 <= 1")
            .unwrap();
        assert_eq!(sum.evaluate(&params), Some(0.4 + 0.15));
        let without_a1: Vec<Param> = params.iter().copied().filter(|p| p.name != "a1").collect();
        assert_eq!(sum.evaluate(&without_a1), None, "not 0.4 (a1 taken as 0)");
    }

    /// The effect constructors themselves accept exactly their exported coefficient bounds.
    #[test]
    fn effect_constructors_enforce_their_constants() {
        type Ctor = fn(f64) -> Result<Effect, ModelError>;
        let table: [(Ctor, (f64, f64)); 10] = [
            (
                |v| SlipSinkage::new(v).map(Effect::SlipSinkage),
                SlipSinkage::N1,
            ),
            (
                |v| LugEffect::new(v, 0.5).map(Effect::Lug),
                LugEffect::LAMBDA,
            ),
            (
                |v| LugEffect::new(0.5, v).map(Effect::Lug),
                LugEffect::THRUST,
            ),
            (
                |v| WheelShape::new(v).map(Effect::WheelShape),
                WheelShape::EXPONENT,
            ),
            (
                |v| WheelShape::with_depth(2.0, v).map(Effect::WheelShape),
                WheelShape::DEPTH,
            ),
            (
                |v| SpeedEffect::new(v, 0.015).map(Effect::Speed),
                SpeedEffect::ALPHA,
            ),
            (
                |v| Bulldozing::new(v, 15_000.0).map(Effect::Bulldozing),
                Bulldozing::COEFFICIENT,
            ),
            (
                |v| Bulldozing::new(1.0, v).map(Effect::Bulldozing),
                Bulldozing::UNIT_WEIGHT,
            ),
            (
                |v| LoadSinkage::new(v, 50.0).map(Effect::LoadSinkage),
                LoadSinkage::BETA,
            ),
            (
                |v| LoadSinkage::new(0.1, v).map(Effect::LoadSinkage),
                LoadSinkage::W_REF,
            ),
        ];
        for (ctor, (min, max)) in table {
            for (v, ok) in probes(Bounds::closed(min, max)) {
                assert_eq!(ctor(v).is_ok(), ok, "value {v} of bounds [{min}, {max}]");
            }
        }
    }

    #[test]
    fn unknown_and_absent_parameters_are_refused_by_name() {
        let m = model(1.0, 0.4, 0.15, 0.0, 0.0, 0.4);
        assert_eq!(
            m.with_parameters(&[("kphy", 1.0)]).unwrap_err(),
            ModelError::UnknownParameter("kphy".into())
        );
        let classical = Model::classical(*m.soil(), *m.stress());
        assert_eq!(
            classical
                .with_parameters(&[("lug.lambda", 0.2)])
                .unwrap_err(),
            ModelError::UnknownParameter("lug.lambda".into())
        );
        assert_eq!(classical.parameters().len(), 10);
        assert_eq!(classical.constraints().len(), 2);
        // Unchanged values give back the same model.
        assert_eq!(m.with_parameters(&[]).unwrap(), m);
        let moved = m
            .with_parameters(&[("a0", 0.3), ("lug.thrust", 0.7), ("phi_deg", 30.0)])
            .unwrap();
        assert_eq!(moved.stress().a0(), 0.3);
        assert_eq!(moved.soil().phi_deg(), 30.0);
        assert_eq!(moved.effects().lug.unwrap().thrust(), 0.7);
    }
}
