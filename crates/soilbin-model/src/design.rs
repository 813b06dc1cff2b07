//! What a set of runs can identify: the design (wheels, loads, slips, speeds) and the
//! covariates it informs ([`DesignCovariate`]), from which each effect says whether its
//! coefficients can be told from the data at all ([`crate::EffectId::identifiable`]).

use crate::effects::SpeedEffect;
use crate::wheel::{OperatingPoint, ShapeKind, Wheel};

/// Two loads closer than this fraction of the larger are one load level (replicates, load-cell
/// noise).
pub const LOAD_LEVEL_REL: f64 = 0.05;
/// Two slips closer than this (absolute) are one slip level.
pub const SLIP_LEVEL_ABS: f64 = 0.02;
/// Two carriage speeds closer than this fraction of the larger are one speed level.
pub const SPEED_LEVEL_REL: f64 = 0.05;
/// Two lug heights closer than this fraction of the larger are one height.
pub const LUG_HEIGHT_REL: f64 = 0.02;

/// The design of a set of runs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Design {
    /// Some wheel has lugs.
    pub lugged: bool,
    /// Some wheel is a drum.
    pub drums: bool,
    /// Some wheel is smooth or a cylinder: a reference against which lug or crown effects show.
    pub smooth_or_cylinder_reference: bool,
    /// Distinct load levels (within [`LOAD_LEVEL_REL`]).
    pub loads: usize,
    /// Distinct slip levels (within [`SLIP_LEVEL_ABS`]).
    pub slips: usize,
    /// Distinct carriage-speed levels (within [`SPEED_LEVEL_REL`]).
    pub speeds: usize,
    /// Distinct lug heights among lugged wheels (within [`LUG_HEIGHT_REL`]).
    pub lug_heights: usize,
    /// Distinct lug counts among lugged wheels.
    pub lug_counts: usize,
    /// Median carriage speed of the runs, m/s, each speed taken at or above
    /// [`SpeedEffect::V_FLOOR_M_S`] (`None` without runs): `speed`'s reference
    /// ([`crate::EffectId::start_effect`]).
    pub median_speed_m_s: Option<f64>,
}

/// The median of the finite `values` (the mean of the two middle ones for an even count).
fn median(mut values: Vec<f64>) -> Option<f64> {
    values.retain(|v| v.is_finite());
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(values[n / 2]),
        _ => Some(0.5 * (values[n / 2 - 1] + values[n / 2])),
    }
}

/// Number of clusters of `values` when neighbours closer than `close(a, b)` are merged.
fn levels(mut values: Vec<f64>, close: impl Fn(f64, f64) -> bool) -> usize {
    values.retain(|v| v.is_finite());
    values.sort_by(f64::total_cmp);
    let mut count = 0;
    let mut last: Option<f64> = None;
    for v in values {
        if last.is_none_or(|l| !close(l, v)) {
            count += 1;
        }
        last = Some(v);
    }
    count
}

fn rel_close(tol: f64) -> impl Fn(f64, f64) -> bool {
    move |a: f64, b: f64| (b - a).abs() <= tol * a.abs().max(b.abs())
}

impl Design {
    /// The design of these runs (wheel and operating point of each).
    pub fn of<'a>(runs: impl IntoIterator<Item = (&'a Wheel, &'a OperatingPoint)>) -> Design {
        let (mut loads, mut slips, mut speeds, mut heights) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut counts = Vec::new();
        let mut d = Design::default();
        for (w, p) in runs {
            d.lugged |= w.lugs().is_some();
            d.drums |= w.shape() == ShapeKind::Drum;
            d.smooth_or_cylinder_reference |=
                w.lugs().is_none() || w.shape() == ShapeKind::Cylinder;
            loads.push(p.load_n());
            slips.push(p.slip());
            speeds.push(p.speed_m_s().max(SpeedEffect::V_FLOOR_M_S));
            if let Some(l) = w.lugs() {
                heights.push(l.height_m());
                counts.push(l.count());
            }
        }
        d.median_speed_m_s = median(speeds.clone());
        d.loads = levels(loads, rel_close(LOAD_LEVEL_REL));
        d.slips = levels(slips, |a, b| (b - a).abs() <= SLIP_LEVEL_ABS);
        d.speeds = levels(speeds, rel_close(SPEED_LEVEL_REL));
        d.lug_heights = levels(heights, rel_close(LUG_HEIGHT_REL));
        counts.sort_unstable();
        counts.dedup();
        d.lug_counts = counts.len();
        d
    }
}

/// A covariate of a design along which an effect shows
/// ([`crate::effects::EffectLaw::COVARIATES`]): an effect is identifiable from runs whose
/// design informs one of its covariates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DesignCovariate {
    /// The slip (two or more slip levels).
    Slip,
    /// The load (two or more load levels).
    Load,
    /// The carriage speed (two or more speed levels).
    Speed,
    /// Lugs (some wheel has lugs).
    Lugs,
    /// The wheel shape (some wheel is a drum).
    Shape,
}

impl DesignCovariate {
    /// Whether runs of design `d` inform this covariate: two or more levels of slip, load or
    /// speed; some lugged wheel for [`DesignCovariate::Lugs`]; some drum for
    /// [`DesignCovariate::Shape`].
    pub fn informs(self, d: &Design) -> bool {
        match self {
            DesignCovariate::Slip => d.slips >= 2,
            DesignCovariate::Load => d.loads >= 2,
            DesignCovariate::Speed => d.speeds >= 2,
            DesignCovariate::Lugs => d.lugged,
            DesignCovariate::Shape => d.drums,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::EffectId;
    use crate::wheel::Lugs;

    #[test]
    fn design_counts_levels_and_says_what_cannot_be_identified() {
        let smooth = Wheel::cylinder(0.15, 0.11).unwrap();
        let lugs = Some(Lugs::new(16, 0.01, 0.003).unwrap());
        let lugged_drum = Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.13), lugs).unwrap();
        // Loads 30 and 30.9 N are one level (3 %), 60 N another; slips 0.1/0.11 one level.
        let pts: Vec<OperatingPoint> = [(30.0, 0.1), (30.9, 0.11), (60.0, 0.1)]
            .iter()
            .map(|&(w, s)| OperatingPoint::new(w, s, 0.01).unwrap())
            .collect();
        let d = Design::of(pts.iter().map(|p| (&smooth, p)));
        assert_eq!((d.loads, d.slips, d.speeds), (2, 1, 1));
        assert!(!d.lugged && !d.drums && d.smooth_or_cylinder_reference);
        assert_eq!(
            EffectId::SlipSinkage.identifiable(&d),
            Err("every run is at one slip")
        );
        assert_eq!(
            EffectId::Lug.identifiable(&d),
            Err("no lugged wheel in the data")
        );
        assert_eq!(
            EffectId::WheelShape.identifiable(&d),
            Err("no drum wheel in the data")
        );
        assert!(EffectId::Speed.identifiable(&d).is_err());
        assert_eq!(EffectId::LoadSinkage.identifiable(&d), Ok(()));
        assert_eq!(EffectId::Bulldozing.identifiable(&d), Ok(()));
        let one = Design::of([(&lugged_drum, &pts[0])]);
        assert!(one.lugged && one.drums && !one.smooth_or_cylinder_reference);
        assert_eq!((one.lug_heights, one.lug_counts), (1, 1));
        assert!(EffectId::Bulldozing.identifiable(&one).is_err());
        assert!(EffectId::LoadSinkage.identifiable(&one).is_err());
        assert_eq!(EffectId::Lug.identifiable(&one), Ok(()));
        assert_eq!(EffectId::WheelShape.identifiable(&one), Ok(()));
    }
}
