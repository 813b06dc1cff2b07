//! Wheel geometry and operating point, validated once.

use crate::error::{ModelError, check};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Rim shape across the width.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    /// Constant radius across the width.
    Cylinder,
    /// Crowned: largest radius at the centre plane, smaller at the edges.
    Drum,
}

impl ShapeKind {
    /// The exact string used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            ShapeKind::Cylinder => "cylinder",
            ShapeKind::Drum => "drum",
        }
    }
}

impl std::str::FromStr for ShapeKind {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "cylinder" => Ok(ShapeKind::Cylinder),
            "drum" => Ok(ShapeKind::Drum),
            other => Err(ModelError::UnknownShape(other.to_string())),
        }
    }
}

/// Grousers (lugs) on the rim.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lugs {
    count: u32,
    height_m: f64,
    thickness_m: f64,
}

impl Lugs {
    /// Validate: 1 ≤ count ≤ 256, 0 < height, 0 ≤ thickness.
    pub fn new(count: u32, height_m: f64, thickness_m: f64) -> Result<Self, ModelError> {
        check(
            "lug_count",
            f64::from(count),
            |v| (1.0..=256.0).contains(&v),
            "1 <= lug_count <= 256",
        )?;
        let height_m = check(
            "lug_height_m",
            height_m,
            |v| v > 0.0 && v < 1.0,
            "0 < lug_height_m < 1",
        )?;
        let thickness_m = check(
            "lug_thickness_m",
            thickness_m,
            |v| (0.0..1.0).contains(&v),
            "0 <= lug_thickness_m < 1",
        )?;
        Ok(Lugs {
            count,
            height_m,
            thickness_m,
        })
    }
    /// Number of lugs.
    pub fn count(&self) -> u32 {
        self.count
    }
    /// Lug height above the rim, m.
    pub fn height_m(&self) -> f64 {
        self.height_m
    }
    /// Lug thickness, m.
    pub fn thickness_m(&self) -> f64 {
        self.thickness_m
    }
    /// Wheel angle between two lugs, rad.
    pub fn pitch_rad(&self) -> f64 {
        std::f64::consts::TAU / f64::from(self.count)
    }
}

/// A rigid wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wheel {
    radius_m: f64,
    width_m: f64,
    shape: ShapeKind,
    edge_radius_m: f64,
    lugs: Option<Lugs>,
}

impl Wheel {
    /// A cylinder of rim radius `radius_m` and width `width_m`.
    pub fn cylinder(radius_m: f64, width_m: f64) -> Result<Self, ModelError> {
        Self::new(radius_m, width_m, ShapeKind::Cylinder, None, None)
    }

    /// Validate a wheel. `edge_radius_m` is the rim radius at the edges: for a drum it must be
    /// below `radius_m` (and above half of it); for a cylinder it must be absent or equal to `radius_m`.
    pub fn new(
        radius_m: f64,
        width_m: f64,
        shape: ShapeKind,
        edge_radius_m: Option<f64>,
        lugs: Option<Lugs>,
    ) -> Result<Self, ModelError> {
        let radius_m = check(
            "radius_m",
            radius_m,
            |v| v > 0.0 && v <= 2.0,
            "0 < radius_m <= 2",
        )?;
        let width_m = check(
            "width_m",
            width_m,
            |v| v > 0.0 && v <= 2.0,
            "0 < width_m <= 2",
        )?;
        let edge_radius_m = match shape {
            ShapeKind::Cylinder => match edge_radius_m {
                None => radius_m,
                Some(e) => check(
                    "edge_radius_m",
                    e,
                    |v| (v - radius_m).abs() <= 1e-9 * radius_m,
                    "equal to radius_m for a cylinder",
                )?,
            },
            ShapeKind::Drum => check(
                "edge_radius_m",
                edge_radius_m.unwrap_or(f64::NAN),
                |v| v < radius_m && v >= 0.5 * radius_m,
                "0.5·radius_m <= edge_radius_m < radius_m for a drum",
            )?,
        };
        Ok(Wheel {
            radius_m,
            width_m,
            shape,
            edge_radius_m,
            lugs,
        })
    }

    /// Rim radius at the centre plane (without lugs), m.
    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }
    /// Width, m.
    pub fn width_m(&self) -> f64 {
        self.width_m
    }
    /// Shape.
    pub fn shape(&self) -> ShapeKind {
        self.shape
    }
    /// Rim radius at the edges, m (equal to the radius for a cylinder).
    pub fn edge_radius_m(&self) -> f64 {
        self.edge_radius_m
    }
    /// Lugs, if any.
    pub fn lugs(&self) -> Option<&Lugs> {
        self.lugs.as_ref()
    }
}

/// Where the wheel is run: vertical load, slip and carriage speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPoint {
    load_n: f64,
    slip: f64,
    speed_m_s: f64,
}

impl OperatingPoint {
    /// A wheel standing still (zero slip and speed) under `load_n`, for the static strip
    /// geometry (the load sets only `load_sinkage`'s exponent).
    pub(crate) const fn still(load_n: f64) -> OperatingPoint {
        OperatingPoint {
            load_n,
            slip: 0.0,
            speed_m_s: 0.0,
        }
    }

    /// Validate: load > 0 N, 0 ≤ slip < 1, 0 ≤ speed (m/s).
    pub fn new(load_n: f64, slip: f64, speed_m_s: f64) -> Result<Self, ModelError> {
        let load_n = check("load_N", load_n, |v| v > 0.0, "load_N > 0")?;
        let slip = check("slip", slip, |v| (0.0..1.0).contains(&v), "0 <= slip < 1")?;
        let speed_m_s = check("speed_m_s", speed_m_s, |v| v >= 0.0, "speed >= 0")?;
        Ok(OperatingPoint {
            load_n,
            slip,
            speed_m_s,
        })
    }
    /// Vertical load, N.
    pub fn load_n(&self) -> f64 {
        self.load_n
    }
    /// Slip ratio s = 1 − v/(rω).
    pub fn slip(&self) -> f64 {
        self.slip
    }
    /// Carriage speed, m/s.
    pub fn speed_m_s(&self) -> f64 {
        self.speed_m_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_bad_geometry_naming_the_value() {
        let e = Wheel::cylinder(0.0, 0.1).unwrap_err();
        assert_eq!(
            e.to_string(),
            "radius_m = 0 is out of range: expected 0 < radius_m <= 2"
        );
        let e = Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.16), None).unwrap_err();
        assert!(e.to_string().starts_with("edge_radius_m = 0.16"), "{e}");
        let e = Wheel::new(0.15, 0.11, ShapeKind::Drum, None, None).unwrap_err();
        assert!(e.to_string().starts_with("edge_radius_m = NaN"), "{e}");
        assert!(Wheel::new(0.15, 0.11, ShapeKind::Cylinder, Some(0.15), None).is_ok());
        assert!(Lugs::new(0, 0.01, 0.003).is_err());
    }

    #[test]
    fn refuses_bad_operating_points() {
        assert!(OperatingPoint::new(-1.0, 0.1, 0.01).is_err());
        assert!(OperatingPoint::new(10.0, 1.0, 0.01).is_err());
        assert!(OperatingPoint::new(10.0, -0.01, 0.01).is_err());
        assert!(OperatingPoint::new(10.0, 0.0, 0.0).is_ok());
    }
}
