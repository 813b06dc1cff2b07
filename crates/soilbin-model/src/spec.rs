//! The model file (MODEL.json): soils per state, stress distribution, effects (shared, or per
//! state in `states`), and the laboratory's correction factors.
//!
//! This is the form `soilbin predict` reads and the fit writes; its JSON Schema is generated
//! from these types (schemas/model.schema.json).

use crate::corrections::Corrections;
use crate::effects::Effects;
use crate::error::{ModelError, check};
use crate::soil::{Soil, SoilSpec, SoilState, Stress, StressParams};
use crate::solver::Model;
use crate::wheel::{Lugs, OperatingPoint, ShapeKind, Wheel};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The model file's `effects` object and each effect's section, defined with the effects
/// ([`crate::effects`], generated from its registry).
pub use crate::effects::{
    BulldozingSpec, EffectsSpec, LoadSinkageSpec, LugSpec, SlipSinkageSpec, SpeedSpec,
    WheelShapeSpec,
};

/// A model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Free text describing where the model comes from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Soil parameters per soil state (`natural`, `loose`), each state once, in Bekker's
    /// form (the default) or Reece's (`"form": "reece"`).
    #[serde(deserialize_with = "unique_soil_states")]
    pub soils: BTreeMap<String, SoilSpec>,
    /// The gravity the soil parameters were measured at, m/s² (absent: 9.81 for a Reece soil,
    /// unknown for a Bekker one). Reece soils act with γ = ρ·g at the gravity of the
    /// prediction, this one unless another is asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_m_s2: Option<f64>,
    /// Stress-distribution parameters.
    pub stress: StressParams,
    /// Effects switched on, by id, with their coefficients; `{}` for the classical model.
    #[serde(default)]
    pub effects: EffectsSpec,
    /// Per soil state: a stress distribution and/or effects that replace the shared `stress`
    /// and `effects` for that state (each replaces the shared value whole). Each key must also
    /// be in `soils`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub states: BTreeMap<String, StateSpec>,
    /// The laboratory's correction factors (from `soilbin fit`); when present, `predict` also
    /// writes the corrected quantities.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corrections: Option<Corrections>,
    /// Fit statistics and provenance written by `soilbin fit`; ignored by `predict`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<crate::fit_record::FitRecord>,
}

/// The stress distribution and effects of one soil state, where they differ from the shared ones.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StateSpec {
    /// Replaces the shared `stress` for this state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress: Option<StressParams>,
    /// Replaces the shared `effects` for this state (`{}`: no effects in this state).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effects: Option<EffectsSpec>,
}

/// A JSON object of soil states, refusing a state given twice (a plain map would silently keep
/// the last copy: a pasted block whose key was not renamed).
fn unique_soil_states<'de, D>(d: D) -> Result<BTreeMap<String, SoilSpec>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    struct Unique;
    impl<'de> serde::de::Visitor<'de> for Unique {
        type Value = BTreeMap<String, SoilSpec>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("an object of soil states to soil parameters")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut map: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some(key) = map.next_key::<String>()? {
                if out.contains_key(&key) {
                    return Err(serde::de::Error::custom(format!(
                        "soil state `{key}` is given twice: expected each soil state once"
                    )));
                }
                let params = map.next_value()?;
                out.insert(key, params);
            }
            Ok(out)
        }
    }
    d.deserialize_map(Unique)
}

/// A wheel as the laboratory writes it: the `[[wheel]]` table of batch.toml, also used by
/// simulator campaigns. Geometry in metres; [`WheelSpec::wheel`] validates it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WheelSpec {
    /// Short id that trials refer to, e.g. `LC`.
    pub id: String,
    /// Descriptive name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `cylinder` or `drum`.
    pub shape: ShapeKind,
    /// Rim radius at the centre plane, without lugs, m.
    pub radius_m: f64,
    /// Width, m.
    pub width_m: f64,
    /// Drum: rim radius at the edges (< radius_m); cylinder: equal to radius_m or omitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge_radius_m: Option<f64>,
    /// Number of lugs; 0 for a smooth wheel.
    #[serde(default)]
    pub lug_count: u32,
    /// Lug height, m (0 for a smooth wheel).
    #[serde(default)]
    pub lug_height_m: f64,
    /// Lug thickness, m (0 for a smooth wheel).
    #[serde(default)]
    pub lug_thickness_m: f64,
}

impl WheelSpec {
    /// Validate the geometry. A smooth wheel (`lug_count = 0`) must give no lug height or
    /// thickness: a lug size without lugs is a typo, not something to ignore.
    pub fn wheel(&self) -> Result<Wheel, ModelError> {
        let lugs = if self.lug_count > 0 {
            Some(Lugs::new(
                self.lug_count,
                self.lug_height_m,
                self.lug_thickness_m,
            )?)
        } else {
            let smooth = "0 on a smooth wheel (lug_count = 0)";
            check("lug_height_m", self.lug_height_m, |v| v == 0.0, smooth)?;
            check(
                "lug_thickness_m",
                self.lug_thickness_m,
                |v| v == 0.0,
                smooth,
            )?;
            None
        };
        Wheel::new(
            self.radius_m,
            self.width_m,
            self.shape,
            self.edge_radius_m,
            lugs,
        )
    }
}

/// One operating point as a table row (predict's points file, a catalog's trial row): the
/// wheel, the soil state and the operating point, in SI units. [`PointSpec::resolve`] applies
/// the same wheel rule as batch files and campaigns ([`WheelSpec::wheel`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PointSpec {
    /// The wheel (its `id` may be empty for a points file).
    pub wheel: WheelSpec,
    /// `natural` or `loose`.
    pub soil_state: String,
    /// Vertical load, N.
    pub load_n: f64,
    /// Slip s = 1 − v/(rω).
    pub slip: f64,
    /// Carriage speed, m/s.
    pub speed_m_s: f64,
}

/// A row that does not resolve: the field at fault (as the row's column names it:
/// `radius_m`, `width_m`, `edge_radius_m`, `lug_count`, `lug_height_m`, `lug_thickness_m`,
/// `soil_state`, `load_N`, `slip`, `speed_m_s`) and the model's refusal.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {source}")]
pub struct PointError {
    /// The field at fault.
    pub field: &'static str,
    /// The refusal, with the value.
    pub source: ModelError,
}

impl PointSpec {
    /// The fields a refusal can name, in row order.
    pub const FIELDS: [&'static str; 10] = [
        "radius_m",
        "width_m",
        "edge_radius_m",
        "lug_count",
        "lug_height_m",
        "lug_thickness_m",
        "soil_state",
        "load_N",
        "slip",
        "speed_m_s",
    ];

    /// Validate the row into a soil state, a wheel and an operating point.
    pub fn resolve(&self) -> Result<(SoilState, Wheel, OperatingPoint), PointError> {
        // The refusal's own name is the field wherever it is one of ours; `fallback` otherwise.
        let at = |fallback: &'static str| {
            move |source: ModelError| {
                let field = match &source {
                    ModelError::OutOfRange { name, .. } => Self::FIELDS
                        .into_iter()
                        .find(|f| f == name)
                        .unwrap_or(fallback),
                    _ => fallback,
                };
                PointError { field, source }
            }
        };
        let wheel = self.wheel.wheel().map_err(at("radius_m"))?;
        let state: SoilState = self.soil_state.parse().map_err(at("soil_state"))?;
        // OperatingPoint names its speed `speed_m_s` and its load `load_N`, as the fields are.
        let point =
            OperatingPoint::new(self.load_n, self.slip, self.speed_m_s).map_err(at("load_N"))?;
        Ok((state, wheel, point))
    }
}

/// A validated model file: one [`Model`] per soil state, and the correction factors if any.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSet {
    models: BTreeMap<SoilState, Model>,
    corrections: Option<Corrections>,
}

/// A refusal while building a model set: where in the file (if it is one place) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{source}", .place.as_ref().map(|p| format!("{p}: ")).unwrap_or_default())]
pub struct SpecError {
    /// The soil state key the error belongs to, if any.
    pub soil: Option<String>,
    /// The place in the file, e.g. `soils.natural` or `states.loose`; `None` for the shared
    /// parts (whose errors name their field) and the corrections (whose errors carry the path).
    pub place: Option<String>,
    /// The refusal.
    pub source: ModelError,
}

impl ModelFile {
    /// Validate every part into models per soil state, at the gravity the soil was measured
    /// at.
    pub fn build(&self) -> Result<ModelSet, SpecError> {
        self.build_at_gravity(None)
    }

    /// The gravity the file's soil was measured at: `gravity_m_s2`, else 9.81 when every soil
    /// is in Reece's form (whose moduli need one), else unknown.
    pub fn measured_gravity_m_s2(&self) -> Option<f64> {
        self.gravity_m_s2.or_else(|| {
            self.soils
                .values()
                .all(|s| matches!(s, SoilSpec::Reece(_)))
                .then_some(crate::soil::EARTH_GRAVITY_M_S2)
        })
    }

    /// [`ModelFile::build`], the models under gravity `to_m_s2` instead (None: as measured).
    /// Reece soils take γ = ρ·g at it; a Bekker soil is converted by [`Model::at_gravity`]'s
    /// stated assumption (kc held, kphi and bulldozing's unit weight scaled by g/g_measured),
    /// refused when the file does not say at which gravity it was measured.
    pub fn build_at_gravity(&self, to_m_s2: Option<f64>) -> Result<ModelSet, SpecError> {
        let mut set = self.build_measured()?;
        if let Some(to) = to_m_s2 {
            let from = self.gravity_m_s2.unwrap_or(crate::soil::EARTH_GRAVITY_M_S2);
            for (state, m) in set.models.iter_mut() {
                let key = state.as_str().to_string();
                if !m.soil().is_reece() && self.gravity_m_s2.is_none() {
                    return Err(SpecError {
                        soil: Some(key.clone()),
                        place: Some(format!("soils.{key}")),
                        source: ModelError::UnknownMeasuredGravity,
                    });
                }
                *m = m.at_gravity(to, from).map_err(|source| SpecError {
                    soil: Some(key.clone()),
                    place: Some(format!("soils.{key}")),
                    source,
                })?;
            }
        }
        Ok(set)
    }

    fn build_measured(&self) -> Result<ModelSet, SpecError> {
        if let Some(g) = self.gravity_m_s2 {
            check(
                "gravity_m_s2",
                g,
                |v| Soil::GRAVITY.contains(v),
                "0 < gravity_m_s2 < 100 m/s^2",
            )
            .map_err(|source| SpecError {
                soil: None,
                place: None,
                source,
            })?;
        }
        let general = |source| SpecError {
            soil: None,
            place: None,
            source,
        };
        let stress = Stress::new(self.stress).map_err(general)?;
        let effects = self.effects.build().map_err(general)?;
        if let Some(c) = &self.corrections {
            c.validate().map_err(general)?;
        }
        for key in self.states.keys() {
            let at = |source| SpecError {
                soil: Some(key.clone()),
                place: Some(format!("states.{key}")),
                source,
            };
            key.parse::<SoilState>().map_err(at)?;
            if !self.soils.contains_key(key) {
                return Err(at(ModelError::MissingSoil(key.clone())));
            }
        }
        let mut models = BTreeMap::new();
        for (key, params) in &self.soils {
            let at = |place: &'static str| {
                move |source| SpecError {
                    soil: Some(key.clone()),
                    place: Some(format!("{place}.{key}")),
                    source,
                }
            };
            let state: SoilState = key.parse().map_err(at("soils"))?;
            let gravity = self.gravity_m_s2.unwrap_or(crate::soil::EARTH_GRAVITY_M_S2);
            let soil = Soil::from_spec(*params, gravity).map_err(at("soils"))?;
            let own = self.states.get(key).copied().unwrap_or_default();
            let stress = match own.stress {
                Some(p) => Stress::new(p).map_err(at("states"))?,
                None => stress,
            };
            let effects = match own.effects {
                Some(e) => e.build().map_err(at("states"))?,
                None => effects,
            };
            let place = if own.stress.is_some() || own.effects.is_some() {
                "states"
            } else {
                "soils"
            };
            models.insert(state, Model::new(soil, stress, effects).map_err(at(place))?);
        }
        Ok(ModelSet {
            models,
            corrections: self.corrections.clone(),
        })
    }

    /// The file form of a set of models: the first model's stress and effects are written as
    /// the shared ones; when some state's stress (or effects) differ, every state gets its own
    /// in `states` (each state's per-state values side by side, none implied by the shared
    /// part), so nothing is lost. No corrections (set `corrections` afterwards).
    pub fn from_models<'a>(
        models: impl IntoIterator<Item = (SoilState, &'a Model)>,
    ) -> Option<Self> {
        let mut soils = BTreeMap::new();
        let mut gravity = None;
        let mut shared: Option<(Stress, Effects)> = None;
        let mut own: Vec<(SoilState, Stress, Effects)> = Vec::new();
        for (state, m) in models {
            soils.insert(state.as_str().to_string(), m.soil().spec());
            // A Reece soil away from Earth's gravity keeps it in the file.
            gravity = gravity.or(m
                .soil()
                .gravity_m_s2()
                .filter(|&g| g != crate::soil::EARTH_GRAVITY_M_S2));
            shared.get_or_insert((*m.stress(), *m.effects()));
            own.push((state, *m.stress(), *m.effects()));
        }
        let (stress, effects) = shared?;
        let stress_differs = own.iter().any(|o| o.1 != stress);
        let effects_differ = own.iter().any(|o| o.2 != effects);
        let states = own
            .iter()
            .filter(|_| stress_differs || effects_differ)
            .map(|(state, st, ef)| {
                (
                    state.as_str().to_string(),
                    StateSpec {
                        stress: stress_differs.then(|| st.params()),
                        effects: effects_differ.then(|| EffectsSpec::from_effects(ef)),
                    },
                )
            })
            .collect();
        let (stress, effects) = shared?;
        Some(ModelFile {
            description: None,
            soils,
            gravity_m_s2: gravity,
            stress: stress.params(),
            effects: EffectsSpec::from_effects(&effects),
            states,
            corrections: None,
            fit: None,
        })
    }
}

impl ModelSet {
    /// The model of a soil state, if the file has it.
    pub fn get(&self, state: SoilState) -> Option<&Model> {
        self.models.get(&state)
    }
    /// The soil states present.
    pub fn states(&self) -> impl Iterator<Item = SoilState> + '_ {
        self.models.keys().copied()
    }
    /// The correction factors, if the file has them.
    pub fn corrections(&self) -> Option<&Corrections> {
        self.corrections.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const README_EXAMPLE: &str = r#"{"soils": {"natural": {"kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}}, "stress": {"a0": 0.4, "a1": 0.3}, "effects": {"slip_sinkage": {"n1": 0.4}}}"#;

    #[test]
    fn reads_the_documented_form_and_round_trips() {
        let file: ModelFile = serde_json::from_str(README_EXAMPLE).unwrap();
        let set = file.build().unwrap();
        let m = set.get(SoilState::Natural).unwrap();
        assert_eq!(m.soil().kphi(), 820_000.0);
        assert!((m.sinkage_exponent(0.5) - 1.2).abs() < 1e-15);
        assert!(set.get(SoilState::Loose).is_none());
        let back = ModelFile::from_models(set.states().map(|s| (s, set.get(s).unwrap()))).unwrap();
        assert_eq!(back.build().unwrap(), set);
    }

    #[test]
    fn refusals_name_the_place() {
        let bad_key = README_EXAMPLE.replace("\"natural\"", "\"wet\"");
        let err = serde_json::from_str::<ModelFile>(&bad_key)
            .unwrap()
            .build()
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "soils.wet: unknown soil state `wet`: expected `natural` or `loose`"
        );
        let bad_n = README_EXAMPLE.replace("\"n\": 1.0", "\"n\": -1");
        let err = serde_json::from_str::<ModelFile>(&bad_n)
            .unwrap()
            .build()
            .unwrap_err();
        assert!(
            err.to_string().starts_with("soils.natural: n = -1"),
            "{err}"
        );
        let unknown = README_EXAMPLE.replace("slip_sinkage", "bulldozer");
        let err = serde_json::from_str::<ModelFile>(&unknown).unwrap_err();
        assert!(
            err.to_string().contains("unknown field `bulldozer`"),
            "{err}"
        );
        let twice = README_EXAMPLE.replace(
            r#""natural": {"kc": 1400"#,
            r#""natural": {"kc": 1, "kphi": 1, "n": 1, "c": 0, "phi_deg": 30, "K": 0.01}, "natural": {"kc": 1400"#,
        );
        let err = serde_json::from_str::<ModelFile>(&twice).unwrap_err();
        assert_eq!(
            err.to_string(),
            "soil state `natural` is given twice: expected each soil state once at line 1 column 95"
        );
        let slow_ref = README_EXAMPLE.replace(
            r#""effects": {"#,
            r#""effects": {"speed": {"alpha": 0.1, "v_ref_mm_s": 0.1}, "#,
        );
        let err = serde_json::from_str::<ModelFile>(&slow_ref)
            .unwrap()
            .build()
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "speed.v_ref_mm_s = 0.1 is out of range: expected 0.5 <= v_ref_mm_s <= 1000"
        );
        let empty = r#"{"soils": {}, "stress": {"a0": 0.4, "a1": 0.3}, "effects": {}}"#;
        assert!(
            serde_json::from_str::<ModelFile>(empty)
                .unwrap()
                .build()
                .is_ok()
        );
    }

    /// The effects' fixed settings come back exactly as written (file → models → file), at
    /// every tenth of a unit over their ranges: v_ref 0.5..1000 mm/s, γ 1000..30000 N/m³ and
    /// W_ref 1..10000 N. (v_ref once went through m/s: 63.7 came back 63.70000000000001.)
    #[test]
    fn effect_settings_round_trip_exactly() {
        let tenths = |lo: u32, hi: u32, step: usize| {
            (lo..=hi)
                .step_by(step)
                .map(|i| format!("{}.{}", i / 10, i % 10))
                .collect::<Vec<_>>()
        };
        let v_ref = tenths(5, 10_000, 1);
        let gamma = tenths(10_000, 300_000, 29);
        let w_ref = tenths(10, 100_000, 10);
        let mut checked = 0;
        for i in 0..v_ref.len().max(gamma.len()).max(w_ref.len()) {
            let (v, g, w) = (
                &v_ref[i % v_ref.len()],
                &gamma[i % gamma.len()],
                &w_ref[i % w_ref.len()],
            );
            let text = README_EXAMPLE.replace(
                r#""effects": {"#,
                &format!(
                    r#""effects": {{"speed": {{"alpha": 0.1, "v_ref_mm_s": {v}}}, "bulldozing": {{"coefficient": 0.5, "unit_weight_N_m3": {g}}}, "load_sinkage": {{"beta": 0.1, "load_ref_N": {w}}}, "#
                ),
            );
            let file: ModelFile = serde_json::from_str(&text).unwrap();
            let set = file.build().unwrap();
            let back =
                ModelFile::from_models(set.states().map(|s| (s, set.get(s).unwrap()))).unwrap();
            let e = back.effects;
            let num = |t: &str| t.parse::<f64>().unwrap();
            assert_eq!(e.speed.unwrap().v_ref_mm_s, num(v), "v_ref_mm_s {v}");
            assert_eq!(e.bulldozing.unwrap().unit_weight_n_m3, num(g), "γ {g}");
            assert_eq!(e.load_sinkage.unwrap().load_ref_n, num(w), "W_ref {w}");
            assert_eq!(back.effects, file.effects, "{text}");
            assert_eq!(
                serde_json::to_string(&back.effects).unwrap(),
                serde_json::to_string(&file.effects).unwrap()
            );
            checked += 1;
        }
        assert_eq!(
            checked,
            gamma.len(),
            "every γ, and every v_ref and W_ref at least once"
        );
    }

    fn wheel_spec(lug_count: u32, lug_height_m: f64, lug_thickness_m: f64) -> WheelSpec {
        WheelSpec {
            id: "LD".into(),
            name: None,
            shape: ShapeKind::Drum,
            radius_m: 0.15,
            width_m: 0.11,
            edge_radius_m: Some(0.13),
            lug_count,
            lug_height_m,
            lug_thickness_m,
        }
    }

    #[test]
    fn wheel_spec_validates_lugs_and_refuses_lug_sizes_on_smooth_wheels() {
        let lugged = wheel_spec(16, 0.01, 0.003).wheel().unwrap();
        assert_eq!(lugged.lugs().map(Lugs::count), Some(16));
        assert_eq!(lugged.edge_radius_m(), 0.13);
        assert!(wheel_spec(0, 0.0, 0.0).wheel().unwrap().lugs().is_none());
        assert_eq!(
            wheel_spec(0, 0.01, 0.0).wheel().unwrap_err().to_string(),
            "lug_height_m = 0.01 is out of range: expected 0 on a smooth wheel (lug_count = 0)"
        );
        assert_eq!(
            wheel_spec(0, 0.0, 0.002).wheel().unwrap_err().to_string(),
            "lug_thickness_m = 0.002 is out of range: expected 0 on a smooth wheel (lug_count = 0)"
        );
        let mut cylinder_with_edge = wheel_spec(0, 0.0, 0.0);
        cylinder_with_edge.shape = ShapeKind::Cylinder;
        assert!(
            cylinder_with_edge
                .wheel()
                .unwrap_err()
                .to_string()
                .starts_with("edge_radius_m = 0.13")
        );
    }
}

#[cfg(test)]
mod state_tests {
    use super::*;
    use crate::SoilParams;
    use crate::corrections::CorrectionFactor;
    use crate::effects::{Bulldozing, Effect, LoadSinkage, SlipSinkage};

    fn soil(phi_deg: f64, n: f64) -> Soil {
        Soil::new(SoilParams {
            kc: 1400.0,
            kphi: 820_000.0,
            n,
            c: 170.0,
            phi_deg,
            k: 0.018,
        })
        .unwrap()
    }

    fn stress(a0: f64, b0: Option<f64>) -> Stress {
        Stress::new(StressParams {
            a0,
            a1: 0.2,
            b0,
            b1: None,
        })
        .unwrap()
    }

    /// Two states with different stress and effects: written and read back, the models are
    /// equal, the first state's values are the shared ones and every state gets its own
    /// section (the per-state values side by side); φ = 30° comes back as exactly 30.0.
    #[test]
    fn differing_states_round_trip_through_the_file() {
        let natural = Model::new(
            soil(30.0, 1.0),
            stress(0.4, None),
            Effects::new([Effect::SlipSinkage(SlipSinkage::new(0.3).unwrap())]).unwrap(),
        )
        .unwrap();
        let loose = Model::new(
            soil(33.3, 1.2),
            stress(0.35, Some(-0.1)),
            Effects::new([
                Effect::Bulldozing(Bulldozing::new(0.7, 15_000.0).unwrap()),
                Effect::LoadSinkage(LoadSinkage::new(-0.1, 40.0).unwrap()),
            ])
            .unwrap(),
        )
        .unwrap();
        let file =
            ModelFile::from_models([(SoilState::Natural, &natural), (SoilState::Loose, &loose)])
                .unwrap();
        // The first model given (natural) holds the shared values; both states their own.
        assert_eq!(file.states.len(), 2);
        assert_eq!(file.stress, natural.stress().params());
        assert_eq!(
            file.states["natural"].stress,
            Some(natural.stress().params())
        );
        let own = file.states["loose"];
        assert_eq!(own.stress, Some(loose.stress().params()));
        assert!(own.effects.unwrap().bulldozing.is_some());
        let text = serde_json::to_string_pretty(&file).unwrap();
        let back: ModelFile = serde_json::from_str(&text).unwrap();
        assert_eq!(back, file);
        let set = back.build().unwrap();
        assert_eq!(set.get(SoilState::Natural), Some(&natural));
        assert_eq!(set.get(SoilState::Loose), Some(&loose));
        assert_eq!(
            set.get(SoilState::Natural).unwrap().soil().params().phi_deg,
            30.0
        );
        assert!(matches!(back.soils["natural"], SoilSpec::Bekker(p) if p.phi_deg == 30.0));
        // When all states agree nothing per-state is written.
        let same =
            ModelFile::from_models([(SoilState::Natural, &natural), (SoilState::Loose, &natural)])
                .unwrap();
        assert!(same.states.is_empty());
        assert!(!serde_json::to_string(&same).unwrap().contains("states"));
    }

    #[test]
    fn states_and_corrections_are_validated_naming_the_place() {
        let base = r#"{"soils": {"natural": {"kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}}, "stress": {"a0": 0.4, "a1": 0.3}"#;
        let build = |tail: &str| {
            serde_json::from_str::<ModelFile>(&format!("{base}{tail}}}"))
                .unwrap()
                .build()
        };
        assert_eq!(
            build(r#", "states": {"loose": {"stress": {"a0": 0.4, "a1": 0.3}}}"#)
                .unwrap_err()
                .to_string(),
            "states.loose: soil state `loose` has no soils.loose: give its soil parameters or drop the section"
        );
        assert_eq!(
            build(r#", "states": {"wet": {}}"#).unwrap_err().to_string(),
            "states.wet: unknown soil state `wet`: expected `natural` or `loose`"
        );
        assert_eq!(
            build(r#", "states": {"natural": {"stress": {"a0": 0.9, "a1": 0.3}}}"#)
                .unwrap_err()
                .to_string(),
            "states.natural: a1 = 0.3 is out of range: expected 0 <= a0 + a1 <= 1 (θm stays inside the contact at every slip)"
        );
        assert_eq!(
            build(r#", "states": {"natural": {"effects": {"load_sinkage": {"beta": 0.5}}}}"#)
                .unwrap_err()
                .to_string(),
            "states.natural: load_sinkage.beta = 0.5 is out of range: expected -0.3 <= beta <= 0.3"
        );
        // A per-state section replaces the shared effects whole.
        let set = build(
            r#", "effects": {"slip_sinkage": {"n1": 0.4}}, "states": {"natural": {"effects": {"bulldozing": {"coefficient": 1.0}}}}"#,
        )
        .unwrap();
        let m = set.get(SoilState::Natural).unwrap();
        assert_eq!(m.effect_list().len(), 1);
        assert_eq!(
            m.effects().bulldozing.unwrap().unit_weight_n_m3(),
            Bulldozing::JLU2A_UNIT_WEIGHT_N_M3
        );
        // Corrections: read, validated, exposed.
        let c = build(
            r#", "corrections": {"sinkage": {"level": {"natural": 0.1}, "slip": [0.2, -0.05]}, "torque": {"lug": [1.0]}}"#,
        )
        .unwrap();
        let corr = c.corrections().unwrap();
        assert_eq!(corr.sinkage.slip, vec![0.2, -0.05]);
        assert_eq!(corr.rolling_resistance, CorrectionFactor::default());
        assert_eq!(
            build(r#", "corrections": {"torque": {"level": {"lose": 0.1}}}"#)
                .unwrap_err()
                .to_string(),
            "corrections.torque.level.lose: unknown soil state `lose`: expected `natural` or `loose`"
        );
        assert!(build("").unwrap().corrections().is_none());
    }
}

#[cfg(test)]
mod point_tests {
    use super::*;

    fn row() -> PointSpec {
        PointSpec {
            wheel: WheelSpec {
                id: String::new(),
                name: None,
                shape: ShapeKind::Drum,
                radius_m: 0.15,
                width_m: 0.11,
                edge_radius_m: Some(0.135),
                lug_count: 16,
                lug_height_m: 0.01,
                lug_thickness_m: 0.003,
            },
            soil_state: "loose".into(),
            load_n: 60.0,
            slip: 0.3,
            speed_m_s: 0.02,
        }
    }

    #[test]
    fn a_row_resolves_through_the_wheel_rule() {
        let (state, wheel, point) = row().resolve().unwrap();
        assert_eq!(state, SoilState::Loose);
        assert_eq!(wheel, row().wheel.wheel().unwrap());
        // Lug thickness is kept (the points file used to drop it).
        assert_eq!(wheel.lugs().unwrap().thickness_m(), 0.003);
        assert_eq!(point, OperatingPoint::new(60.0, 0.3, 0.02).unwrap());
    }

    /// Each bad field is refused naming that field and carrying the value.
    #[test]
    fn refusals_name_the_field() {
        type Edit = fn(&mut PointSpec);
        let cases: [(Edit, &str, &str); 11] = [
            (|r| r.wheel.radius_m = 0.0, "radius_m", "radius_m = 0 is"),
            (|r| r.wheel.width_m = 3.0, "width_m", "width_m = 3 is"),
            (
                |r| r.wheel.edge_radius_m = Some(0.2),
                "edge_radius_m",
                "edge_radius_m = 0.2",
            ),
            (|r| r.wheel.lug_count = 300, "lug_count", "lug_count = 300"),
            (
                |r| r.wheel.lug_height_m = -0.01,
                "lug_height_m",
                "lug_height_m = -0.01",
            ),
            (
                |r| r.wheel.lug_thickness_m = 1.5,
                "lug_thickness_m",
                "lug_thickness_m = 1.5",
            ),
            (
                |r| {
                    r.wheel.lug_count = 0;
                    r.wheel.lug_thickness_m = 0.0;
                },
                "lug_height_m",
                "0 on a smooth wheel",
            ),
            (
                |r| r.soil_state = "wet".into(),
                "soil_state",
                "unknown soil state `wet`",
            ),
            (|r| r.load_n = -5.0, "load_N", "load_N = -5"),
            (|r| r.slip = 1.0, "slip", "slip = 1 is"),
            (|r| r.speed_m_s = f64::NAN, "speed_m_s", "speed_m_s = NaN"),
        ];
        for (edit, field, fragment) in cases {
            let mut r = row();
            edit(&mut r);
            let err = r.resolve().unwrap_err();
            assert_eq!(err.field, field, "{err}");
            let text = err.to_string();
            assert!(text.starts_with(&format!("{field}: ")), "{text}");
            assert!(text.contains(fragment), "{text} lacks {fragment}");
        }
    }
}

#[cfg(test)]
mod example_tests {
    use super::*;
    use crate::solver::Solve;

    /// The shipped example with every part of the file form builds, solves on all four wheel
    /// kinds, and its per-state and correction sections take effect.
    #[test]
    fn the_full_example_model_file_builds_and_solves() {
        let text = include_str!("../../../datasets/predict/lunar-model-full.json");
        let set = serde_json::from_str::<ModelFile>(text)
            .unwrap()
            .build()
            .unwrap();
        let natural = set.get(SoilState::Natural).unwrap();
        let loose = set.get(SoilState::Loose).unwrap();
        assert_eq!(natural.effect_list().len(), 6);
        assert_eq!(loose.stress().b0(), -0.1);
        assert_eq!(natural.stress().b0(), 0.0);
        let corrections = set.corrections().unwrap();
        let lugs = Some(Lugs::new(16, 0.01, 0.003).unwrap());
        for wheel in [
            Wheel::cylinder(0.15, 0.11).unwrap(),
            Wheel::new(0.15, 0.11, ShapeKind::Cylinder, None, lugs).unwrap(),
            Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), None).unwrap(),
            Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), lugs).unwrap(),
        ] {
            for (state, m) in [(SoilState::Natural, natural), (SoilState::Loose, loose)] {
                let pt = OperatingPoint::new(60.0, 0.3, 0.02).unwrap();
                let Solve::Converged(p) = m.solve(&wheel, &pt) else {
                    panic!("{state}: no convergence")
                };
                let c = corrections.apply(state, &wheel, &pt, &p);
                assert!(
                    c.sinkage_m > p.sinkage_m,
                    "{state}: every sinkage level is > 0 here"
                );
            }
        }
    }
}

#[cfg(test)]
mod reece_file_tests {
    use super::*;

    const REECE: &str = r#"{"soils": {"natural": {"form": "reece", "kc_prime": 9, "kphi_prime": 420, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018, "density_kg_m3": 1600}}, "stress": {"a0": 0.4, "a1": 0.3}}"#;

    #[test]
    fn a_reece_soil_reads_builds_and_round_trips() {
        let f: ModelFile = serde_json::from_str(REECE).unwrap();
        assert!(matches!(f.soils["natural"], SoilSpec::Reece(r) if r.kphi_prime == 420.0));
        assert_eq!(
            f.measured_gravity_m_s2(),
            Some(9.81),
            "Reece soils default to Earth"
        );
        let set = f.build().unwrap();
        let soil = set.get(SoilState::Natural).unwrap().soil();
        assert_eq!(soil.unit_weight_n_m3(), Some(1600.0 * 9.81));
        let moon = f.build_at_gravity(Some(1.62)).unwrap();
        let soil = moon.get(SoilState::Natural).unwrap().soil();
        assert_eq!(soil.unit_weight_n_m3(), Some(1600.0 * 1.62));
        let back = ModelFile::from_models(set.states().map(|s| (s, set.get(s).unwrap()))).unwrap();
        assert_eq!(back.soils, f.soils);
        let text = serde_json::to_string(&back).unwrap();
        assert!(text.contains(r#""form":"reece""#), "{text}");
        // A Bekker soil writes no `form` key: files from before Reece's form are unchanged.
        let bekker = r#"{"soils": {"natural": {"kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}}, "stress": {"a0": 0.4, "a1": 0.3}}"#;
        let b: ModelFile = serde_json::from_str(bekker).unwrap();
        assert!(!serde_json::to_string(&b).unwrap().contains("form"));
        let explicit = bekker.replace(r#"{"kc""#, r#"{"form": "bekker", "kc""#);
        let e: ModelFile = serde_json::from_str(&explicit).unwrap();
        assert_eq!(e.soils, b.soils);
    }

    #[test]
    fn mixed_or_missing_keys_and_an_unknown_gravity_are_refused_by_name() {
        let cases = [
            (
                REECE.replace(r#""kc_prime": 9, "#, ""),
                "a reece soil needs `kc_prime`",
            ),
            (
                REECE.replace(r#", "density_kg_m3": 1600"#, ""),
                "a reece soil needs `density_kg_m3`",
            ),
            (
                REECE.replace(r#""kc_prime": 9"#, r#""kc": 9, "kc_prime": 9"#),
                "`kc` belongs to the bekker form",
            ),
            (
                REECE.replace(r#""form": "reece", "#, ""),
                "`kc_prime` belongs to the reece",
            ),
            (REECE.replace("reece", "wong"), "unknown variant `wong`"),
        ];
        for (text, want) in cases {
            let e = serde_json::from_str::<ModelFile>(&text)
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{want}: {e}");
            assert!(e.contains("line 1 column"), "{e}");
        }
        // A Bekker soil whose measuring gravity the file does not give cannot be moved.
        let bekker: ModelFile = serde_json::from_str(r#"{"soils": {"loose": {"kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}}, "stress": {"a0": 0.4, "a1": 0.3}}"#).unwrap();
        let e = bekker.build_at_gravity(Some(1.62)).unwrap_err().to_string();
        assert!(
            e.starts_with("soils.loose: a Bekker soil's kphi carries the gravity"),
            "{e}"
        );
        let mut with_g = bekker.clone();
        with_g.gravity_m_s2 = Some(9.81);
        let moon = with_g.build_at_gravity(Some(1.62)).unwrap();
        let kphi = moon.get(SoilState::Loose).unwrap().soil().kphi();
        assert!((kphi - 820000.0 * 1.62 / 9.81).abs() < 1e-6, "{kphi}");
    }
}
