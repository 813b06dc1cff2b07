//! The laboratory's multiplicative correction factors: file form and evaluation.
//!
//! The laboratory corrects its classical model as
//! corrected quantity = classical prediction × parameter-error factor × slip factor ×
//! wheel-shape factor × lug factor, for sinkage, torque and rolling resistance. In log space
//! each quantity's factor is linear in its coefficients:
//!
//! `ln(factor) = level[state] + Σ slip_i·s^i + Σ shape_i·κ^i + Σ lug_i·ℓ_i`,
//!
//! with s the slip (so the slip factor is 1 at s = 0: the level carries the constant),
//! κ = (r − r_edge)/r the crown of a drum (0 on a cylinder), and ℓ the lug terms
//! [`lug_terms`] (0 on a smooth wheel). Drawbar pull changes sign, so it is not corrected on
//! its own: the corrected drawbar pull is T_c/r − RR_c, which keeps the definition of rolling
//! resistance. The coefficients are fitted by soilbin-fit; this module only evaluates them.

use crate::error::ModelError;
use crate::soil::SoilState;
use crate::solver::Prediction;
use crate::wheel::{OperatingPoint, ShapeKind, Wheel};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A predicted or measured quantity of a run.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Sinkage, m.
    Sinkage,
    /// Drawbar pull, N.
    Drawbar,
    /// Driving torque, N·m.
    Torque,
    /// Rolling resistance T/r − DP, N.
    RollingResistance,
}

impl Quantity {
    /// Every quantity.
    pub const ALL: [Quantity; 4] = [
        Quantity::Sinkage,
        Quantity::Drawbar,
        Quantity::Torque,
        Quantity::RollingResistance,
    ];

    /// The three quantities a run measures (rolling resistance follows from torque and drawbar
    /// pull), in residual order: [`Quantity::index`] is the position here.
    pub const MEASURED: [Quantity; 3] = [Quantity::Sinkage, Quantity::Drawbar, Quantity::Torque];

    /// Position in residual arrays `[sinkage, drawbar, torque, rolling resistance]`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// In words, for sentences and table captions.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::Sinkage => "sinkage",
            Quantity::Drawbar => "drawbar pull",
            Quantity::Torque => "torque",
            Quantity::RollingResistance => "rolling resistance",
        }
    }

    /// The name used in files and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Quantity::Sinkage => "sinkage",
            Quantity::Drawbar => "drawbar",
            Quantity::Torque => "torque",
            Quantity::RollingResistance => "rolling_resistance",
        }
    }
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One quantity's correction factor: `ln(factor) = level[state] + slip·[s, s², ...] +
/// shape·[κ, κ², ...] + lug·lug_terms` (see [`lug_terms`]). Empty lists (the default) contribute nothing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CorrectionFactor {
    /// ln of the parameter-error factor per soil state (`natural`, `loose`); a state not
    /// listed has level 0 (factor 1).
    #[serde(default)]
    pub level: BTreeMap<String, f64>,
    /// Coefficients of s, s², ... (the factor is 1 at s = 0).
    #[serde(default)]
    pub slip: Vec<f64>,
    /// Coefficients of κ, κ², ... with κ = (r − r_edge)/r (drums only: κ = 0 on a cylinder).
    #[serde(default)]
    pub shape: Vec<f64>,
    /// Coefficients of the lug terms [h/r, N·h/(2πr), (h/r)², (N·h/(2πr))², ...] (lugged
    /// wheels only).
    #[serde(default)]
    pub lug: Vec<f64>,
}

/// The correction factors of sinkage, torque and rolling resistance.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Corrections {
    /// Factor on the predicted sinkage.
    #[serde(default)]
    pub sinkage: CorrectionFactor,
    /// Factor on the predicted torque.
    #[serde(default)]
    pub torque: CorrectionFactor,
    /// Factor on the predicted rolling resistance.
    #[serde(default)]
    pub rolling_resistance: CorrectionFactor,
}

/// Corrected predictions of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corrected {
    /// Corrected sinkage, m.
    pub sinkage_m: f64,
    /// Corrected torque, N·m.
    pub torque_nm: f64,
    /// Corrected rolling resistance, N.
    pub rolling_resistance_n: f64,
    /// Corrected drawbar pull T_c/r − RR_c, N.
    pub drawbar_n: f64,
}

/// [s, s², ..., s^degree].
pub fn slip_terms(slip: f64, degree: usize) -> Vec<f64> {
    powers(slip, degree)
}

/// [κ, κ², ..., κ^degree] with κ = (r − r_edge)/r: all zeros for a cylinder.
pub fn shape_terms(wheel: &Wheel, degree: usize) -> Vec<f64> {
    let kappa = match wheel.shape() {
        ShapeKind::Cylinder => 0.0,
        ShapeKind::Drum => (wheel.radius_m() - wheel.edge_radius_m()) / wheel.radius_m(),
    };
    powers(kappa, degree)
}

/// The first `count` lug terms [h/r, N·h/(2πr), (h/r)², (N·h/(2πr))², ...]: relative lug
/// height and lug height per rim pitch length (the fraction of the rim circumference "covered"
/// by lug faces), then their squares, cubes, ...; all zeros for a smooth wheel.
pub fn lug_terms(wheel: &Wheel, count: usize) -> Vec<f64> {
    let Some(lugs) = wheel.lugs() else {
        return vec![0.0; count];
    };
    let r = wheel.radius_m();
    let rel_height = lugs.height_m() / r;
    let coverage = f64::from(lugs.count()) * lugs.height_m() / (std::f64::consts::TAU * r);
    (0..count)
        .map(|i| {
            let base = if i % 2 == 0 { rel_height } else { coverage };
            base.powi(i as i32 / 2 + 1)
        })
        .collect()
}

fn powers(x: f64, degree: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(degree);
    let mut p = 1.0;
    for _ in 0..degree {
        p *= x;
        v.push(p);
    }
    v
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl CorrectionFactor {
    /// ln(factor) for a run of `wheel` in soil `state` at slip `slip`.
    pub fn ln_factor(&self, state: SoilState, wheel: &Wheel, slip: f64) -> f64 {
        let level = self.level.get(state.as_str()).copied().unwrap_or(0.0);
        level
            + dot(&self.slip, &slip_terms(slip, self.slip.len()))
            + dot(&self.shape, &shape_terms(wheel, self.shape.len()))
            + dot(&self.lug, &lug_terms(wheel, self.lug.len()))
    }

    /// The factor itself, e^(ln factor).
    pub fn factor(&self, state: SoilState, wheel: &Wheel, slip: f64) -> f64 {
        self.ln_factor(state, wheel, slip).exp()
    }

    /// Refuse a coefficient that is not finite or a level of an unknown soil state; `at` is
    /// the factor's place in the file (e.g. `corrections.sinkage`).
    pub fn validate(&self, at: &str) -> Result<(), ModelError> {
        for (key, &value) in &self.level {
            let field = format!("{at}.level.{key}");
            if key.parse::<SoilState>().is_err() {
                return Err(ModelError::UnknownStateKey {
                    field,
                    key: key.clone(),
                });
            }
            finite(field, value)?;
        }
        for (name, list) in [
            ("slip", &self.slip),
            ("shape", &self.shape),
            ("lug", &self.lug),
        ] {
            for (i, &value) in list.iter().enumerate() {
                finite(format!("{at}.{name}[{i}]"), value)?;
            }
        }
        Ok(())
    }
}

fn finite(field: String, value: f64) -> Result<(), ModelError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::NotFinite { field, value })
    }
}

impl Corrections {
    /// Refuse a non-finite coefficient or an unknown soil state, naming the field
    /// (`corrections.torque.slip[1]`).
    pub fn validate(&self) -> Result<(), ModelError> {
        self.sinkage.validate("corrections.sinkage")?;
        self.torque.validate("corrections.torque")?;
        self.rolling_resistance
            .validate("corrections.rolling_resistance")
    }

    /// The corrected predictions of a run: sinkage, torque and rolling resistance each times
    /// its factor, and drawbar pull T_c/r − RR_c.
    pub fn apply(
        &self,
        state: SoilState,
        wheel: &Wheel,
        point: &OperatingPoint,
        p: &Prediction,
    ) -> Corrected {
        let s = point.slip();
        let torque_nm = p.torque_nm * self.torque.factor(state, wheel, s);
        let rolling_resistance_n =
            p.rolling_resistance_n * self.rolling_resistance.factor(state, wheel, s);
        Corrected {
            sinkage_m: p.sinkage_m * self.sinkage.factor(state, wheel, s),
            torque_nm,
            rolling_resistance_n,
            drawbar_n: torque_nm / wheel.radius_m() - rolling_resistance_n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wheel::Lugs;
    use crate::{Model, Soil, SoilParams, Solve, Stress};

    fn wheels() -> [Wheel; 4] {
        let lugs = Some(Lugs::new(16, 0.01, 0.003).unwrap());
        [
            Wheel::cylinder(0.15, 0.11).unwrap(),
            Wheel::new(0.15, 0.11, ShapeKind::Cylinder, None, lugs).unwrap(),
            Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.12), None).unwrap(),
            Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.12), lugs).unwrap(),
        ]
    }

    fn factor(level: f64) -> CorrectionFactor {
        CorrectionFactor {
            level: [("natural".to_string(), level)].into(),
            slip: vec![0.7, -0.2, 0.05],
            shape: vec![1.5, -3.0],
            lug: vec![2.0, 0.4, -1.0],
        }
    }

    #[test]
    fn slip_factor_is_one_at_zero_slip_and_terms_vanish_where_they_do_not_apply() {
        let [smooth_cyl, lugged_cyl, smooth_drum, lugged_drum] = wheels();
        // Zero level, cylinder, smooth wheel, s = 0: exactly 1.
        let f = factor(0.0);
        assert_eq!(f.factor(SoilState::Natural, &smooth_cyl, 0.0), 1.0);
        // At s = 0 on any wheel only the shape and lug terms remain.
        assert_eq!(slip_terms(0.0, 3), vec![0.0; 3]);
        // Shape terms are zero on cylinders, lug terms on smooth wheels.
        assert_eq!(shape_terms(&smooth_cyl, 2), vec![0.0; 2]);
        assert_eq!(shape_terms(&lugged_cyl, 2), vec![0.0; 2]);
        assert_eq!(lug_terms(&smooth_cyl, 3), vec![0.0; 3]);
        assert_eq!(lug_terms(&smooth_drum, 3), vec![0.0; 3]);
        // Hand values: κ = 0.03/0.15 = 0.2; h/r = 1/15, N·h/(2πr) = 0.16/(0.3π).
        let k = shape_terms(&lugged_drum, 2);
        assert!((k[0] - 0.2).abs() < 1e-15 && (k[1] - 0.04).abs() < 1e-15);
        let l = lug_terms(&lugged_drum, 3);
        let cover = 16.0 * 0.01 / (std::f64::consts::TAU * 0.15);
        assert!((l[0] - 0.01 / 0.15).abs() < 1e-15);
        assert!((l[1] - cover).abs() < 1e-15);
        assert!((l[2] - (0.01f64 / 0.15).powi(2)).abs() < 1e-15);
        // The full log factor by hand at s = 0.4 on the lugged drum, loose soil (level absent → 0).
        let s: f64 = 0.4;
        let want = 0.7 * s - 0.2 * s * s + 0.05 * s.powi(3) + 1.5 * 0.2 - 3.0 * 0.04
            + 2.0 * l[0]
            + 0.4 * l[1]
            - 1.0 * l[2];
        assert!((f.ln_factor(SoilState::Loose, &lugged_drum, s) - want).abs() < 1e-14);
        let g = factor(0.3);
        assert!((g.ln_factor(SoilState::Natural, &lugged_drum, s) - want - 0.3).abs() < 1e-14);
    }

    #[test]
    fn corrected_drawbar_is_corrected_torque_over_radius_minus_corrected_rolling_resistance() {
        let soil = Soil::new(SoilParams {
            kc: 1400.0,
            kphi: 820_000.0,
            n: 1.0,
            c: 170.0,
            phi_deg: 35.0,
            k: 0.018,
        })
        .unwrap();
        let model = Model::classical(soil, Stress::classical());
        let c = Corrections {
            sinkage: factor(0.1),
            torque: factor(-0.05),
            rolling_resistance: factor(0.2),
        };
        for wheel in wheels() {
            for s in [0.0, 0.2, 0.6] {
                let pt = OperatingPoint::new(60.0, s, 0.01).unwrap();
                let Solve::Converged(p) = model.solve(&wheel, &pt) else {
                    panic!("no convergence")
                };
                let out = c.apply(SoilState::Natural, &wheel, &pt, &p);
                let r = wheel.radius_m();
                assert!(
                    (out.drawbar_n - (out.torque_nm / r - out.rolling_resistance_n)).abs() < 1e-12
                );
                let fs = c.sinkage.factor(SoilState::Natural, &wheel, s);
                assert!((out.sinkage_m - p.sinkage_m * fs).abs() < 1e-15);
                // Identity corrections give back the classical values, drawbar included.
                let id = Corrections::default().apply(SoilState::Loose, &wheel, &pt, &p);
                assert_eq!(id.sinkage_m, p.sinkage_m);
                assert_eq!(id.torque_nm, p.torque_nm);
                assert!((id.drawbar_n - p.drawbar_n).abs() < 1e-12 * p.load_n);
            }
        }
    }

    #[test]
    fn validation_names_the_field() {
        let mut c = Corrections::default();
        c.torque.slip = vec![0.1, f64::NAN];
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "corrections.torque.slip[1] = NaN is out of range: expected a finite number"
        );
        let mut c = Corrections::default();
        c.rolling_resistance.level.insert("wet".into(), 0.1);
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "corrections.rolling_resistance.level.wet: unknown soil state `wet`: expected `natural` or `loose`"
        );
        let text =
            r#"{"sinkage": {"level": {"natural": 0.1}, "slip": [0.2]}, "torque": {"slope": [1]}}"#;
        let err = serde_json::from_str::<Corrections>(text).unwrap_err();
        assert!(err.to_string().contains("unknown field `slope`"), "{err}");
    }
}
