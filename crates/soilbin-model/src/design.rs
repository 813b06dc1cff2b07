//! What a set of runs can identify: the design (wheels, loads, slips, speeds) and, per effect,
//! whether its coefficients can be told from the data at all.

use crate::corrections::Quantity;
use crate::effects::{
    Bulldozing, Effect, EffectId, LoadSinkage, LugEffect, SlipSinkage, SpeedEffect, WheelShape,
};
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
    /// ([`EffectId::start_effect`]).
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

impl EffectId {
    /// The quantities (of sinkage, drawbar pull and torque) the effect changes at a point
    /// where it applies. Rolling resistance T/r − DP follows from torque and drawbar pull.
    ///
    /// Every effect that changes the stresses on the rim moves all three, since the shear
    /// stress carries part of the load; `bulldozing` is a horizontal resistance ahead of the
    /// rim and changes only the drawbar pull.
    pub fn acts_on(self) -> &'static [Quantity] {
        const ALL3: &[Quantity] = &[Quantity::Sinkage, Quantity::Drawbar, Quantity::Torque];
        match self {
            EffectId::Bulldozing => &[Quantity::Drawbar],
            EffectId::SlipSinkage
            | EffectId::Lug
            | EffectId::WheelShape
            | EffectId::Speed
            | EffectId::LoadSinkage => ALL3,
        }
    }

    /// Whether runs of this design can identify the effect's coefficients; `Err` says why not.
    pub fn identifiable(self, d: &Design) -> Result<(), &'static str> {
        let need = |ok: bool, why: &'static str| if ok { Ok(()) } else { Err(why) };
        match self {
            EffectId::SlipSinkage => need(d.slips >= 2, "every run is at one slip"),
            EffectId::Lug => need(d.lugged, "no lugged wheel in the data"),
            EffectId::WheelShape => need(d.drums, "no drum wheel in the data"),
            EffectId::Speed => need(d.speeds >= 2, "every run is at one carriage speed"),
            EffectId::LoadSinkage => need(d.loads >= 2, "every run is at one load"),
            EffectId::Bulldozing => need(
                d.slips >= 2 || d.loads >= 2,
                "every run is at one load and one slip, so the sinkage takes one value",
            ),
        }
    }

    /// Where the fit and the discovery start this effect on runs of design `d`: the one rule.
    ///
    /// The coefficients are those of [`EffectId::default_effect`]; `speed`'s fixed reference
    /// v_ref is put at the median carriage speed of the runs (clamped into the constructor's
    /// range), so the factor is 1 at the data's centre and α is the log-slope there. A
    /// reference outside the data would also scale the shear strength at every run by a
    /// constant that the soil parameters (held at the soil tests') already fix, and that offset
    /// would bias the other coefficients or stay unexplained. Without runs the default's
    /// 10 mm/s is kept.
    ///
    /// `load_sinkage` keeps W_ref = [`LoadSinkage::W_REF_N`], the middle of the rig's 0–100 N
    /// range, which the rig's designs bracket: at a median reference, on runs whose load grows
    /// with slip as ln W = ln W_ref + c·s, its exponent shift would differ from
    /// `slip_sinkage`'s by a constant in n alone, and a pair the design cannot tell apart would
    /// be told apart by the soil's own exponent instead of being reported as confounded.
    pub fn start_effect(self, d: &Design) -> Effect {
        let e = self.default_effect();
        match e {
            Effect::Speed(sp) => d
                .median_speed_m_s
                .and_then(|v| {
                    SpeedEffect::new(sp.alpha(), v.clamp(SpeedEffect::V_FLOOR_M_S, 1.0)).ok()
                })
                .map_or(e, Effect::Speed),
            _ => e,
        }
    }

    /// A starting value inside the bounds for a fit: a moderate, physically plausible size of
    /// the effect (never exactly zero, so every coefficient moves the prediction). `speed` takes
    /// its reference speed at 10 mm/s, the middle of the rig's range (on data,
    /// [`EffectId::start_effect`] puts it at the runs' median speed), and `load_sinkage` its
    /// reference load at 50 N.
    pub fn default_effect(self) -> Effect {
        // Each value lies inside its constructor's bounds; the fallbacks are never taken.
        match self {
            EffectId::SlipSinkage => Effect::SlipSinkage(
                SlipSinkage::new(0.2).unwrap_or_else(|_| unreachable!("0.2 is in [0, 2]")),
            ),
            EffectId::Lug => Effect::Lug(
                LugEffect::new(0.5, 0.3).unwrap_or_else(|_| unreachable!("inside [0, 1]")),
            ),
            EffectId::WheelShape => Effect::WheelShape(WheelShape::default()),
            EffectId::Speed => Effect::Speed(
                SpeedEffect::new(0.05, 0.01).unwrap_or_else(|_| unreachable!("inside bounds")),
            ),
            EffectId::Bulldozing => Effect::Bulldozing(
                Bulldozing::new(0.5, Bulldozing::JLU2A_UNIT_WEIGHT_N_M3)
                    .unwrap_or_else(|_| unreachable!("inside bounds")),
            ),
            EffectId::LoadSinkage => Effect::LoadSinkage(
                LoadSinkage::new(0.05, LoadSinkage::W_REF_N)
                    .unwrap_or_else(|_| unreachable!("inside bounds")),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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

    #[test]
    fn start_effects_put_the_references_at_the_data_centre() {
        let w = Wheel::cylinder(0.15, 0.11).unwrap();
        // Speeds 30, 40, 60, 90 mm/s (median 50 mm/s, far from the default 10 mm/s); loads
        // 20, 20, 30, 90 N.
        let pts: Vec<OperatingPoint> = [(20.0, 0.03), (20.0, 0.04), (30.0, 0.06), (90.0, 0.09)]
            .iter()
            .map(|&(l, v)| OperatingPoint::new(l, 0.2, v).unwrap())
            .collect();
        let d = Design::of(pts.iter().map(|p| (&w, p)));
        assert_eq!(d.median_speed_m_s, Some(0.05));
        let Effect::Speed(sp) = EffectId::Speed.start_effect(&d) else {
            panic!("not speed")
        };
        assert_eq!(sp.v_ref_m_s(), 0.05);
        let Effect::Speed(dflt) = EffectId::Speed.default_effect() else {
            panic!("not speed")
        };
        assert_eq!(sp.alpha(), dflt.alpha());
        // load_sinkage keeps the rig's 50 N reference.
        assert_eq!(
            EffectId::LoadSinkage.start_effect(&d),
            EffectId::LoadSinkage.default_effect()
        );
        // The speed at the floor: a standing run counts at 0.5 mm/s; an odd count's median is
        // the middle run.
        let slow: Vec<OperatingPoint> = [0.0, 0.0, 0.02]
            .iter()
            .map(|&v| OperatingPoint::new(40.0, 0.2, v).unwrap())
            .collect();
        let d = Design::of(slow.iter().map(|p| (&w, p)));
        assert_eq!(d.median_speed_m_s, Some(SpeedEffect::V_FLOOR_M_S));
        // Without runs the defaults' references are kept; other effects are their defaults.
        let none = Design::default();
        for id in EffectId::ALL {
            assert_eq!(id.start_effect(&none), id.default_effect(), "{id}");
        }
        assert_eq!(
            EffectId::Lug.start_effect(&d),
            EffectId::Lug.default_effect()
        );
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
}
