//! Soil and stress-distribution parameters, validated once.

use crate::error::{ModelError, check};
use crate::params::Bounds;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Soil preparation state of the bin.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum SoilState {
    /// Prepared to its natural density.
    Natural,
    /// Loosened.
    Loose,
}

impl SoilState {
    /// Both states, in file order.
    pub const ALL: [SoilState; 2] = [SoilState::Natural, SoilState::Loose];

    /// The exact string used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            SoilState::Natural => "natural",
            SoilState::Loose => "loose",
        }
    }
}

impl std::fmt::Display for SoilState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for SoilState {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "natural" => Ok(SoilState::Natural),
            "loose" => Ok(SoilState::Loose),
            other => Err(ModelError::UnknownSoilState(other.to_string())),
        }
    }
}

/// Soil parameters as they appear in files (batch.toml, model and fit files).
///
/// Units: `kc` N/m^(n+1), `kphi` N/m^(n+2), `c` Pa, `phi_deg` degrees, `K` m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SoilParams {
    /// Cohesive modulus of deformation kc, N/m^(n+1).
    pub kc: f64,
    /// Frictional modulus of deformation kphi, N/m^(n+2).
    pub kphi: f64,
    /// Sinkage exponent n (dimensionless).
    pub n: f64,
    /// Cohesion c, Pa.
    pub c: f64,
    /// Internal friction angle, degrees.
    pub phi_deg: f64,
    /// Shear deformation modulus K, m.
    #[serde(rename = "K")]
    pub k: f64,
}

/// Standard gravity, m/s²: the gravity a soil's parameters were measured at when a file does
/// not say.
pub const EARTH_GRAVITY_M_S2: f64 = 9.81;

/// Soil parameters in Reece's dimensionless pressure–sinkage form, as in a model file
/// (`"form": "reece"`): p = (c·k′c + γ·b·k′φ)·(z/b)ⁿ with γ = ρ·g the soil's unit weight.
/// The shear parameters (c, φ, K) are as in [`SoilParams`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReeceParams {
    /// Cohesive modulus k′c (dimensionless).
    pub kc_prime: f64,
    /// Frictional modulus k′φ (dimensionless).
    pub kphi_prime: f64,
    /// Sinkage exponent n (dimensionless; of z/b).
    pub n: f64,
    /// Cohesion c, Pa.
    pub c: f64,
    /// Internal friction angle, degrees.
    pub phi_deg: f64,
    /// Shear deformation modulus K, m.
    #[serde(rename = "K")]
    pub k: f64,
    /// Bulk density ρ, kg/m³.
    pub density_kg_m3: f64,
}

/// A soil of a model file in either pressure–sinkage form: Bekker's (the default; no `form`
/// key, or `"form": "bekker"`) or Reece's (`"form": "reece"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SoilFile", into = "SoilFile")]
pub enum SoilSpec {
    Bekker(SoilParams),
    Reece(ReeceParams),
}

/// The schema is one of the two forms, each with its own required keys (what the reader
/// accepts), rather than [`SoilFile`]'s union of optional keys.
impl JsonSchema for SoilSpec {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "SoilSpec".into()
    }
    fn json_schema(g: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let bekker = g.subschema_for::<BekkerSoilSchema>();
        let reece = g.subschema_for::<ReeceSoilSchema>();
        schemars::json_schema!({ "oneOf": [bekker, reece] })
    }
}

/// `bekker`, the only value of a Bekker soil's optional `form`.
#[derive(JsonSchema)]
#[serde(rename_all = "lowercase")]
#[allow(dead_code)] // schema only
enum BekkerTag {
    Bekker,
}

/// `reece`, the required `form` of a Reece soil.
#[derive(JsonSchema)]
#[serde(rename_all = "lowercase")]
#[allow(dead_code)] // schema only
enum ReeceTag {
    Reece,
}

/// A soil in Bekker's form as a file writes it (schema only).
#[derive(JsonSchema)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // schema only
struct BekkerSoilSchema {
    /// Optional: `bekker` is the default form.
    #[serde(default)]
    form: Option<BekkerTag>,
    /// kc, N/m^(n+1).
    kc: f64,
    /// kphi, N/m^(n+2).
    kphi: f64,
    /// Sinkage exponent n.
    n: f64,
    /// Cohesion, Pa.
    c: f64,
    /// Friction angle, degrees.
    phi_deg: f64,
    /// Shear deformation modulus, m.
    #[serde(rename = "K")]
    k: f64,
}

/// A soil in Reece's form as a file writes it (schema only).
#[derive(JsonSchema)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)] // schema only
struct ReeceSoilSchema {
    /// `reece`.
    form: ReeceTag,
    /// k′c (dimensionless).
    kc_prime: f64,
    /// k′φ (dimensionless).
    kphi_prime: f64,
    /// Sinkage exponent n (of z/b).
    n: f64,
    /// Cohesion, Pa.
    c: f64,
    /// Friction angle, degrees.
    phi_deg: f64,
    /// Shear deformation modulus, m.
    #[serde(rename = "K")]
    k: f64,
    /// Bulk density ρ, kg/m³.
    density_kg_m3: f64,
}

/// Which pressure–sinkage law a soil of a file uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SoilForm {
    /// p = (kc/b + kphi)·zⁿ.
    #[default]
    Bekker,
    /// p = (c·k′c + ρ·g·b·k′φ)·(z/b)ⁿ.
    Reece,
}

/// The file form of a [`SoilSpec`]: the keys of both forms, each form's own required.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoilFile {
    /// `bekker` (default) or `reece`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub form: Option<SoilForm>,
    /// Bekker: kc, N/m^(n+1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kc: Option<f64>,
    /// Bekker: kphi, N/m^(n+2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kphi: Option<f64>,
    /// Reece: k′c (dimensionless).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kc_prime: Option<f64>,
    /// Reece: k′φ (dimensionless).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kphi_prime: Option<f64>,
    /// Sinkage exponent n.
    pub n: f64,
    /// Cohesion, Pa.
    pub c: f64,
    /// Friction angle, degrees.
    pub phi_deg: f64,
    /// Shear deformation modulus, m.
    #[serde(rename = "K")]
    pub k: f64,
    /// Reece: bulk density ρ, kg/m³ (the unit weight is ρ·g).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_kg_m3: Option<f64>,
}

impl SoilForm {
    /// `bekker` or `reece`, as files and flags write it.
    pub fn as_str(self) -> &'static str {
        match self {
            SoilForm::Bekker => "bekker",
            SoilForm::Reece => "reece",
        }
    }
}

impl std::fmt::Display for SoilForm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl SoilSpec {
    /// The spec's form.
    pub fn form(&self) -> SoilForm {
        match self {
            SoilSpec::Bekker(_) => SoilForm::Bekker,
            SoilSpec::Reece(_) => SoilForm::Reece,
        }
    }

    /// (c Pa, φ degrees, K m), the shear part either form shares.
    pub fn shear(&self) -> (f64, f64, f64) {
        match self {
            SoilSpec::Bekker(p) => (p.c, p.phi_deg, p.k),
            SoilSpec::Reece(p) => (p.c, p.phi_deg, p.k),
        }
    }

    /// The sinkage exponent n.
    pub fn n(&self) -> f64 {
        match self {
            SoilSpec::Bekker(p) => p.n,
            SoilSpec::Reece(p) => p.n,
        }
    }
}

impl TryFrom<SoilFile> for SoilSpec {
    type Error = String;
    fn try_from(f: SoilFile) -> Result<Self, String> {
        let need = |v: Option<f64>, key: &str, form: &str| {
            v.ok_or_else(|| format!("a {form} soil needs `{key}`"))
        };
        let refuse = |present: bool, key: &str, form: &str, other: &str| {
            if present {
                Err(format!(
                    "`{key}` belongs to the {other} form, not to a {form} soil"
                ))
            } else {
                Ok(())
            }
        };
        match f.form.unwrap_or(SoilForm::Bekker) {
            SoilForm::Bekker => {
                refuse(
                    f.kc_prime.is_some(),
                    "kc_prime",
                    "bekker",
                    "reece (\"form\": \"reece\")",
                )?;
                refuse(
                    f.kphi_prime.is_some(),
                    "kphi_prime",
                    "bekker",
                    "reece (\"form\": \"reece\")",
                )?;
                refuse(
                    f.density_kg_m3.is_some(),
                    "density_kg_m3",
                    "bekker",
                    "reece (\"form\": \"reece\")",
                )?;
                Ok(SoilSpec::Bekker(SoilParams {
                    kc: need(f.kc, "kc", "bekker")?,
                    kphi: need(f.kphi, "kphi", "bekker")?,
                    n: f.n,
                    c: f.c,
                    phi_deg: f.phi_deg,
                    k: f.k,
                }))
            }
            SoilForm::Reece => {
                refuse(f.kc.is_some(), "kc", "reece", "bekker")?;
                refuse(f.kphi.is_some(), "kphi", "reece", "bekker")?;
                Ok(SoilSpec::Reece(ReeceParams {
                    kc_prime: need(f.kc_prime, "kc_prime", "reece")?,
                    kphi_prime: need(f.kphi_prime, "kphi_prime", "reece")?,
                    n: f.n,
                    c: f.c,
                    phi_deg: f.phi_deg,
                    k: f.k,
                    density_kg_m3: need(f.density_kg_m3, "density_kg_m3", "reece")?,
                }))
            }
        }
    }
}

impl From<SoilSpec> for SoilFile {
    fn from(s: SoilSpec) -> SoilFile {
        match s {
            // No `form` key: a Bekker soil's file form is what it was before Reece's existed.
            SoilSpec::Bekker(p) => SoilFile {
                form: None,
                kc: Some(p.kc),
                kphi: Some(p.kphi),
                kc_prime: None,
                kphi_prime: None,
                n: p.n,
                c: p.c,
                phi_deg: p.phi_deg,
                k: p.k,
                density_kg_m3: None,
            },
            SoilSpec::Reece(p) => SoilFile {
                form: Some(SoilForm::Reece),
                kc: None,
                kphi: None,
                kc_prime: Some(p.kc_prime),
                kphi_prime: Some(p.kphi_prime),
                n: p.n,
                c: p.c,
                phi_deg: p.phi_deg,
                k: p.k,
                density_kg_m3: Some(p.density_kg_m3),
            },
        }
    }
}

impl From<SoilParams> for SoilSpec {
    fn from(p: SoilParams) -> SoilSpec {
        SoilSpec::Bekker(p)
    }
}

impl SoilSpec {
    /// Whether a valid value lies outside where a granular soil's lies (see
    /// [`SoilParams::implausible`]); for a Reece soil, n, c, φ, K as for Bekker's and ρ between
    /// 500 and 3000 kg/m³.
    pub fn implausible(&self) -> Option<String> {
        match self {
            SoilSpec::Bekker(p) => p.implausible(),
            SoilSpec::Reece(r) => {
                let as_bekker = SoilParams {
                    kc: 0.0,
                    kphi: 820_000.0,
                    n: r.n,
                    c: r.c,
                    phi_deg: r.phi_deg,
                    k: r.k,
                };
                as_bekker.implausible().or_else(|| {
                    if !(0.0..=1000.0).contains(&r.kc_prime) {
                        Some(format!(
                            "kc_prime = {}: expected 0 to 1000 (dimensionless) for a granular soil; was a Bekker kc given as kc_prime?",
                            r.kc_prime
                        ))
                    } else if !(1.0..=1.0e5).contains(&r.kphi_prime) {
                        Some(format!(
                            "kphi_prime = {}: expected 1 to 100000 (dimensionless) for a granular soil{}",
                            r.kphi_prime,
                            if r.kphi_prime > 1.0e5 {
                                "; was a Bekker kphi given as kphi_prime?"
                            } else {
                                ""
                            }
                        ))
                    } else if !(500.0..=3000.0).contains(&r.density_kg_m3) {
                        Some(format!(
                            "density_kg_m3 = {}: expected 500 to 3000 kg/m³ for a granular soil",
                            r.density_kg_m3
                        ))
                    } else {
                        None
                    }
                })
            }
        }
    }
}

/// Where the parameters of a granular soil (terrestrial sands and lunar simulants, natural or
/// loose) lie, beyond the hard validity of [`Soil::new`]: (name, lowest, highest, unit, the unit
/// a value outside is probably in and the factor from it). A value outside is valid for the
/// solver but almost always a unit or typing mistake.
pub const PLAUSIBLE: [(&str, f64, f64, &str, &str, f64); 5] = [
    ("kphi", 1.0e4, 1.0e9, "N/m^(n+2)", "kN/m^(n+2)", 1e3),
    ("n", 0.3, 2.5, "", "", 1.0),
    ("phi_deg", 10.0, 60.0, "°", "", 1.0),
    ("c", 0.0, 1.0e5, "Pa", "kPa", 1e3),
    ("K", 1.0e-4, 0.2, "m", "mm", 1e-3),
];

impl SoilParams {
    /// The first parameter outside [`PLAUSIBLE`], as "name = value: expected lo to hi unit"
    /// with the probable unit where its factor brings the value inside.
    pub fn implausible(&self) -> Option<String> {
        let value = |name: &str| match name {
            "kphi" => self.kphi,
            "n" => self.n,
            "phi_deg" => self.phi_deg,
            "c" => self.c,
            _ => self.k,
        };
        PLAUSIBLE
            .iter()
            .find_map(|&(name, lo, hi, unit, wrong, f)| {
                let v = value(name);
                if (lo..=hi).contains(&v) {
                    return None;
                }
                let hint = if f != 1.0 && (lo..=hi).contains(&(v * f)) {
                    format!("; was it given in {wrong}?")
                } else {
                    String::new()
                };
                Some(format!(
                    "{name} = {v}: expected {lo} to {hi}{} for a granular soil{hint}",
                    if unit.is_empty() {
                        String::new()
                    } else {
                        format!(" {unit}")
                    }
                ))
            })
    }
}

/// Reece's moduli and the unit weight they act with.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reece {
    kc_prime: f64,
    kphi_prime: f64,
    density_kg_m3: f64,
    gravity_m_s2: f64,
}

/// Validated soil: Bekker's or Reece's pressure-sinkage law and Mohr-Coulomb /
/// Janosi-Hanamoto shear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Soil {
    kc: f64,
    kphi: f64,
    /// Reece's form (None: Bekker's, kc and kphi above).
    reece: Option<Reece>,
    n: f64,
    c_pa: f64,
    /// φ as given, so that the file form round-trips exactly.
    phi_deg: f64,
    phi_rad: f64,
    tan_phi: f64,
    k_m: f64,
}

impl Soil {
    /// Largest sinkage exponent accepted (the Bekker closed forms need n < 3).
    pub const N_MAX: f64 = 2.5;
    /// Bounds of kc, N/m^(n+1): kc ≥ 0.
    pub const KC: Bounds = Bounds::at_least(0.0);
    /// Bounds of kphi, N/m^(n+2): kphi > 0.
    pub const KPHI: Bounds = Bounds::above(0.0);
    /// Bounds of n: 0 < n ≤ 2.5.
    pub const N: Bounds = Bounds::open_closed(0.0, Self::N_MAX);
    /// Bounds of c, Pa: c ≥ 0.
    pub const C: Bounds = Bounds::at_least(0.0);
    /// Bounds of φ, degrees: 0 ≤ φ < 70.
    pub const PHI_DEG: Bounds = Bounds::closed_open(0.0, 70.0);
    /// Bounds of K, m: 0 < K ≤ 1.
    pub const K: Bounds = Bounds::open_closed(0.0, 1.0);

    /// Validate soil parameters.
    ///
    /// Ranges ([`Soil::KC`] ... [`Soil::K`]): kc ≥ 0, kphi > 0, 0 < n ≤ 2.5, c ≥ 0,
    /// 0 ≤ φ < 70°, 0 < K ≤ 1 m.
    pub fn new(p: SoilParams) -> Result<Self, ModelError> {
        let kc = check("kc (N/m^(n+1))", p.kc, |v| Self::KC.contains(v), "kc >= 0")?;
        let kphi = check(
            "kphi (N/m^(n+2))",
            p.kphi,
            |v| Self::KPHI.contains(v),
            "kphi > 0",
        )?;
        let n = check("n", p.n, |v| Self::N.contains(v), "0 < n <= 2.5")?;
        let c_pa = check("c (Pa)", p.c, |v| Self::C.contains(v), "c >= 0 Pa")?;
        let phi_deg = check(
            "phi_deg",
            p.phi_deg,
            |v| Self::PHI_DEG.contains(v),
            "0 <= phi < 70 degrees",
        )?;
        let k_m = check("K (m)", p.k, |v| Self::K.contains(v), "0 < K <= 1 m")?;
        let phi_rad = phi_deg.to_radians();
        Ok(Soil {
            kc,
            kphi,
            reece: None,
            n,
            c_pa,
            phi_deg,
            phi_rad,
            tan_phi: phi_rad.tan(),
            k_m,
        })
    }

    /// Bounds of k′c (dimensionless): k′c ≥ 0.
    pub const KC_PRIME: Bounds = Bounds::at_least(0.0);
    /// Bounds of k′φ (dimensionless): k′φ > 0.
    pub const KPHI_PRIME: Bounds = Bounds::above(0.0);
    /// Bounds of ρ, kg/m³: 100 < ρ ≤ 5000.
    pub const DENSITY: Bounds = Bounds::open_closed(100.0, 5000.0);
    /// Bounds of a gravity, m/s²: 0 < g < 100 (ingest's range for batch.toml's
    /// `gravity_m_s2`, so that every fit's gravity can be predicted at).
    pub const GRAVITY: Bounds = Bounds::open_open(0.0, 100.0);

    /// Validate a soil in Reece's form under gravity `gravity_m_s2` (γ = ρ·g). The shear
    /// parameters and n have [`Soil::new`]'s ranges; k′c ≥ 0, k′φ > 0, 100 < ρ ≤ 5000 kg/m³,
    /// 0 < g < 100 m/s².
    pub fn reece(p: ReeceParams, gravity_m_s2: f64) -> Result<Self, ModelError> {
        let kc_prime = check(
            "kc_prime",
            p.kc_prime,
            |v| Self::KC_PRIME.contains(v),
            "kc_prime >= 0",
        )?;
        let kphi_prime = check(
            "kphi_prime",
            p.kphi_prime,
            |v| Self::KPHI_PRIME.contains(v),
            "kphi_prime > 0",
        )?;
        let density_kg_m3 = check(
            "density_kg_m3",
            p.density_kg_m3,
            |v| Self::DENSITY.contains(v),
            "100 < density_kg_m3 <= 5000 (kg/m^3, not g/cm^3)",
        )?;
        let gravity_m_s2 = check(
            "gravity_m_s2",
            gravity_m_s2,
            |v| Self::GRAVITY.contains(v),
            "0 < gravity < 100 m/s^2",
        )?;
        // The shear part and n through the one Bekker validation (kc, kphi are placeholders
        // that it accepts; a Reece soil never reads them).
        let mut soil = Soil::new(SoilParams {
            kc: 0.0,
            kphi: 1.0,
            n: p.n,
            c: p.c,
            phi_deg: p.phi_deg,
            k: p.k,
        })?;
        soil.reece = Some(Reece {
            kc_prime,
            kphi_prime,
            density_kg_m3,
            gravity_m_s2,
        });
        Ok(soil)
    }

    /// A soil from a file's spec; `gravity_m_s2` is the gravity a Reece soil acts under (a
    /// Bekker soil's moduli already carry the gravity they were measured at).
    pub fn from_spec(spec: SoilSpec, gravity_m_s2: f64) -> Result<Self, ModelError> {
        match spec {
            SoilSpec::Bekker(p) => Soil::new(p),
            SoilSpec::Reece(r) => Soil::reece(r, gravity_m_s2),
        }
    }

    /// Back to a file's spec.
    pub fn spec(&self) -> SoilSpec {
        match self.reece {
            None => SoilSpec::Bekker(self.params()),
            Some(r) => SoilSpec::Reece(ReeceParams {
                kc_prime: r.kc_prime,
                kphi_prime: r.kphi_prime,
                n: self.n,
                c: self.c_pa,
                phi_deg: self.phi_deg,
                k: self.k_m,
                density_kg_m3: r.density_kg_m3,
            }),
        }
    }

    /// Whether this soil is in Reece's form.
    pub fn is_reece(&self) -> bool {
        self.reece.is_some()
    }

    /// Reece's (k′c, k′φ, ρ kg/m³), None for a Bekker soil.
    pub fn reece_moduli(&self) -> Option<(f64, f64, f64)> {
        self.reece
            .map(|r| (r.kc_prime, r.kphi_prime, r.density_kg_m3))
    }

    /// The gravity a Reece soil acts under, m/s² (None for a Bekker soil).
    pub fn gravity_m_s2(&self) -> Option<f64> {
        self.reece.map(|r| r.gravity_m_s2)
    }

    /// The soil's unit weight γ = ρ·g, N/m³, when the soil knows its density (Reece's form).
    pub fn unit_weight_n_m3(&self) -> Option<f64> {
        self.reece.map(|r| r.density_kg_m3 * r.gravity_m_s2)
    }

    /// The same soil under gravity `to_m_s2`, its parameters measured under `measured_m_s2`.
    /// Reece's soil takes γ = ρ·g at the new gravity (its moduli are dimensionless). A Bekker
    /// soil is converted by the usual frictional-soil reading: kc (the cohesive part) held,
    /// kphi (the frictional part, which carries the soil's weight) scaled by
    /// `to_m_s2 / measured_m_s2`.
    pub fn at_gravity(&self, to_m_s2: f64, measured_m_s2: f64) -> Result<Soil, ModelError> {
        let to = check(
            "gravity_m_s2",
            to_m_s2,
            |v| Self::GRAVITY.contains(v),
            "0 < gravity < 100 m/s^2",
        )?;
        let from = check(
            "measured gravity_m_s2",
            measured_m_s2,
            |v| Self::GRAVITY.contains(v),
            "0 < gravity < 100 m/s^2",
        )?;
        match self.reece {
            Some(r) => {
                let mut s = *self;
                s.reece = Some(Reece {
                    gravity_m_s2: to,
                    ..r
                });
                Ok(s)
            }
            None => {
                let mut p = self.params();
                p.kphi *= to / from;
                Soil::new(p)
            }
        }
    }

    /// The pressure–sinkage modulus k such that p = k·zⁿ for a plate (or rim strip) of width
    /// `b_m` at exponent `n`: Bekker's kc/b + kphi (independent of n), or Reece's
    /// (c·k′c + γ·b·k′φ)·b⁻ⁿ, N/m^(n+2).
    pub fn modulus(&self, b_m: f64, n: f64) -> f64 {
        match self.reece {
            None => self.kc / b_m + self.kphi,
            Some(r) => {
                (self.c_pa * r.kc_prime + r.density_kg_m3 * r.gravity_m_s2 * b_m * r.kphi_prime)
                    * b_m.powf(-n)
            }
        }
    }

    /// Back to the Bekker file form. For a Reece soil kc and kphi are placeholders (0 and 1):
    /// use [`Soil::spec`] where a soil may be in either form.
    pub fn params(&self) -> SoilParams {
        SoilParams {
            kc: self.kc,
            kphi: self.kphi,
            n: self.n,
            c: self.c_pa,
            phi_deg: self.phi_deg,
            k: self.k_m,
        }
    }

    /// kc, N/m^(n+1).
    pub fn kc(&self) -> f64 {
        self.kc
    }
    /// kphi, N/m^(n+2).
    pub fn kphi(&self) -> f64 {
        self.kphi
    }
    /// Sinkage exponent n.
    pub fn n(&self) -> f64 {
        self.n
    }
    /// Cohesion, Pa.
    pub fn cohesion_pa(&self) -> f64 {
        self.c_pa
    }
    /// Friction angle as given, degrees.
    pub fn phi_deg(&self) -> f64 {
        self.phi_deg
    }
    /// Friction angle, rad.
    pub fn phi_rad(&self) -> f64 {
        self.phi_rad
    }
    /// tan φ.
    pub fn tan_phi(&self) -> f64 {
        self.tan_phi
    }
    /// Shear deformation modulus K, m.
    pub fn shear_modulus_m(&self) -> f64 {
        self.k_m
    }

    /// Plate pressure p = k·zⁿ, Pa, for a plate (or wheel) of width `b_m`, in the soil's form
    /// ([`Soil::modulus`]).
    pub fn bekker_pressure_pa(&self, b_m: f64, z_m: f64) -> f64 {
        self.modulus(b_m, self.n) * z_m.max(0.0).powf(self.n)
    }

    /// Janosi-Hanamoto shear stress at normal stress σ and shear displacement j, Pa.
    pub fn shear_stress_pa(&self, sigma_pa: f64, j_m: f64) -> f64 {
        (self.c_pa + sigma_pa * self.tan_phi) * (1.0 - (-j_m / self.k_m).exp())
    }
}

/// Stress-distribution parameters in file form.
///
/// θm = (a0 + a1·s)·θ1; the exit angle θ2 = 0 unless `b0`/`b1` are given, then θ2 = (b0 + b1·s)·θ1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StressParams {
    /// a0 of θm = (a0 + a1·s)·θ1.
    pub a0: f64,
    /// a1 of θm = (a0 + a1·s)·θ1.
    pub a1: f64,
    /// b0 of θ2 = (b0 + b1·s)·θ1 (optional, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b0: Option<f64>,
    /// b1 of θ2 = (b0 + b1·s)·θ1 (optional, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b1: Option<f64>,
}

/// Validated stress distribution (Wong-Reece).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stress {
    a0: f64,
    a1: f64,
    b0: f64,
    b1: f64,
}

impl Stress {
    /// Bounds of a0 (θm/θ1 at zero slip).
    pub const A0: Bounds = Bounds::closed(0.0, 1.0);
    /// Box bounds of a1; the binding rule is the constraint 0 ≤ a0 + a1 ≤ 1 (θm/θ1 at s = 1).
    pub const A1: Bounds = Bounds::closed(-1.0, 1.0);
    /// Bounds of a0 + a1.
    pub const A_SUM: Bounds = Bounds::closed(0.0, 1.0);
    /// Bounds of b0 (θ2/θ1 at zero slip).
    pub const B0: Bounds = Bounds::closed(-1.0, 0.0);
    /// Box bounds of b1; the binding rule is the constraint −1 ≤ b0 + b1 ≤ 0 (θ2/θ1 at s = 1).
    pub const B1: Bounds = Bounds::closed(-1.0, 1.0);
    /// Bounds of b0 + b1.
    pub const B_SUM: Bounds = Bounds::closed(-1.0, 0.0);

    /// Validate: 0 ≤ a0 + a1·s ≤ 1 and −1 ≤ b0 + b1·s ≤ 0 for every slip s in [0, 1] (linear in
    /// s, so at s = 0 and s = 1: [`Stress::A0`], [`Stress::A_SUM`], [`Stress::B0`], [`Stress::B_SUM`]).
    pub fn new(p: StressParams) -> Result<Self, ModelError> {
        let a0 = check("a0", p.a0, |v| Self::A0.contains(v), "0 <= a0 <= 1")?;
        let a1 = check(
            "a1",
            p.a1,
            |v| Self::A_SUM.contains(a0 + v),
            "0 <= a0 + a1 <= 1 (θm stays inside the contact at every slip)",
        )?;
        let b0 = check(
            "b0",
            p.b0.unwrap_or(0.0),
            |v| Self::B0.contains(v),
            "-1 <= b0 <= 0",
        )?;
        let b1 = check(
            "b1",
            p.b1.unwrap_or(0.0),
            |v| Self::B_SUM.contains(b0 + v),
            "-1 <= b0 + b1 <= 0 (θ2 stays behind the bottom dead centre)",
        )?;
        Ok(Stress { a0, a1, b0, b1 })
    }

    /// a0.
    pub fn a0(&self) -> f64 {
        self.a0
    }
    /// a1.
    pub fn a1(&self) -> f64 {
        self.a1
    }
    /// b0 (0 when the file gives no exit angle).
    pub fn b0(&self) -> f64 {
        self.b0
    }
    /// b1 (0 when the file gives no exit angle).
    pub fn b1(&self) -> f64 {
        self.b1
    }

    /// The classical values a0 = 0.4, a1 = 0.15 (Ishigami), exit angle 0.
    pub fn classical() -> Self {
        Stress {
            a0: 0.4,
            a1: 0.15,
            b0: 0.0,
            b1: 0.0,
        }
    }

    /// File form; `b0`/`b1` are written only when non-zero.
    pub fn params(&self) -> StressParams {
        let exit = self.b0 != 0.0 || self.b1 != 0.0;
        StressParams {
            a0: self.a0,
            a1: self.a1,
            b0: exit.then_some(self.b0),
            b1: exit.then_some(self.b1),
        }
    }

    /// θm / θ1 at slip s.
    pub fn max_stress_fraction(&self, slip: f64) -> f64 {
        (self.a0 + self.a1 * slip).clamp(0.0, 1.0)
    }

    /// θ2 / θ1 at slip s (≤ 0).
    pub fn exit_fraction(&self, slip: f64) -> f64 {
        (self.b0 + self.b1 * slip).clamp(-1.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lunar() -> SoilParams {
        SoilParams {
            kc: 1400.0,
            kphi: 820_000.0,
            n: 1.0,
            c: 170.0,
            phi_deg: 35.0,
            k: 0.018,
        }
    }

    #[test]
    fn the_laboratorys_soils_are_plausible_and_unit_mistakes_are_not() {
        let natural = SoilParams {
            kc: 1400.0,
            kphi: 820_000.0,
            n: 1.0,
            c: 170.0,
            phi_deg: 35.0,
            k: 0.018,
        };
        let loose = SoilParams {
            kc: 1000.0,
            kphi: 520_000.0,
            n: 1.1,
            c: 110.0,
            phi_deg: 32.0,
            k: 0.022,
        };
        assert_eq!(natural.implausible(), None);
        assert_eq!(loose.implausible(), None);
        let kn = SoilParams {
            kphi: 820.0,
            ..natural
        };
        assert!(
            kn.implausible()
                .unwrap()
                .ends_with("was it given in kN/m^(n+2)?")
        );
        let c_kpa = SoilParams {
            c: 170_000.0 * 1.0e3,
            ..natural
        };
        assert!(c_kpa.implausible().unwrap().starts_with("c = "));
        let n = SoilParams { n: 0.2, ..natural };
        assert_eq!(
            n.implausible().unwrap(),
            "n = 0.2: expected 0.3 to 2.5 for a granular soil"
        );
    }

    #[test]
    fn refuses_out_of_range_with_the_value() {
        type Case = (fn(&mut SoilParams), &'static str, f64);
        let cases: [Case; 5] = [
            (|p| p.kphi = -1.0, "kphi (N/m^(n+2))", -1.0),
            (|p| p.n = 0.0, "n", 0.0),
            (|p| p.c = f64::NAN, "c (Pa)", f64::NAN),
            (|p| p.phi_deg = 75.0, "phi_deg", 75.0),
            (|p| p.k = 0.0, "K (m)", 0.0),
        ];
        for (mutate, name, value) in cases {
            let mut p = lunar();
            mutate(&mut p);
            match Soil::new(p) {
                Err(ModelError::OutOfRange {
                    name: n, value: v, ..
                }) => {
                    assert_eq!(n, name);
                    assert!(v == value || (v.is_nan() && value.is_nan()));
                }
                other => panic!("expected refusal of {name}, got {other:?}"),
            }
        }
        assert!(Soil::new(lunar()).is_ok());
    }

    #[test]
    fn stress_refuses_theta_m_outside_contact() {
        let bad = StressParams {
            a0: 0.8,
            a1: 0.3,
            b0: None,
            b1: None,
        };
        let err = Stress::new(bad).unwrap_err();
        assert!(err.to_string().contains("a1 = 0.3"), "{err}");
        let ok = Stress::new(StressParams {
            a0: 0.4,
            a1: 0.3,
            b0: None,
            b1: None,
        })
        .unwrap();
        assert!((ok.max_stress_fraction(0.5) - 0.55).abs() < 1e-15);
        assert_eq!(ok.exit_fraction(0.5), 0.0);
    }

    #[test]
    fn soil_state_round_trips() {
        for s in SoilState::ALL {
            assert_eq!(s.as_str().parse::<SoilState>().unwrap(), s);
        }
        assert!("wet".parse::<SoilState>().is_err());
    }
}
