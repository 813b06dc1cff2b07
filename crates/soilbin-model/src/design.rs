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
    /// Median load of the runs, N (`None` without runs): `load_sinkage`'s reference.
    pub median_load_n: Option<f64>,
    /// The median load of the highest third of the runs over that of the lowest third (1
    /// without runs).
    pub load_ratio: f64,
    /// The same ratio of the carriage speeds, each at or above the floor (1 without runs).
    pub speed_ratio: f64,
    /// Largest minus smallest slip (0 without runs).
    pub slip_range: f64,
    /// Some wheel has no lugs.
    pub smooth: bool,
    /// Some wheel is a cylinder.
    pub cylinders: bool,
}

/// The rules of [`DesignCovariate::informs`], stated once: slip at least
/// [`MIN_SLIP_LEVELS`] levels spanning [`MIN_SLIP_RANGE`]; load at least [`MIN_LOAD_LEVELS`]
/// levels with the ratio of the highest third's median to the lowest third's at least
/// [`MIN_LOAD_RATIO`]; speed at least two levels with that ratio at least [`MIN_SPEED_RATIO`]; lugs a lugged and a smooth wheel, or two lug
/// heights or counts; shape a drum and a cylinder.
///
/// Why: an effect's coefficient is told from the soil's and the stress distribution's (which
/// every fit frees or holds) only along a covariate the design moves by more than its run-to-run
/// scatter. A dead-weight load scatters ±10 % from run to run (a ratio of about 1.25): 1.5 and
/// three levels keep such accidental variation out; slip is set by the rig to ±0.01, so three
/// levels 0.15 apart carry a trend; a rate effect grows with ln v, which a factor of 2 moves by
/// 0.7; a lug or crown effect shows only against a wheel without it.
pub const MIN_SLIP_LEVELS: usize = 3;
/// See [`MIN_SLIP_LEVELS`].
pub const MIN_SLIP_RANGE: f64 = 0.15;
/// See [`MIN_SLIP_LEVELS`].
pub const MIN_LOAD_LEVELS: usize = 3;
/// See [`MIN_SLIP_LEVELS`].
pub const MIN_LOAD_RATIO: f64 = 1.5;
/// See [`MIN_SLIP_LEVELS`].
pub const MIN_SPEED_RATIO: f64 = 2.0;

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

/// The medians of the lowest and of the highest third of the finite `values` (each third at
/// least one value).
fn tercile_medians(values: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let k = (v.len() / 3).max(1);
    let lo = median(v[..k].to_vec())?;
    let hi = median(v[v.len() - k..].to_vec())?;
    Some((lo, hi))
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
        let mut d = Design {
            load_ratio: 1.0,
            speed_ratio: 1.0,
            ..Design::default()
        };
        for (w, p) in runs {
            d.lugged |= w.lugs().is_some();
            d.smooth |= w.lugs().is_none();
            d.drums |= w.shape() == ShapeKind::Drum;
            d.cylinders |= w.shape() == ShapeKind::Cylinder;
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
        d.median_load_n = median(loads.clone());
        // The median of the highest third of the runs over that of the lowest third: a designed
        // set of levels keeps its extreme levels' ratio, while a few runs of a scattering dead
        // weight cannot make the load "varied" by accident.
        let ratio = |v: &[f64]| match tercile_medians(v) {
            Some((lo, hi)) if lo > 0.0 => hi / lo,
            _ => 1.0,
        };
        d.load_ratio = ratio(&loads);
        d.speed_ratio = ratio(&speeds);
        d.slip_range = {
            let (lo, hi) = slips
                .iter()
                .filter(|x| x.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            if hi >= lo { hi - lo } else { 0.0 }
        };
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
    /// The slip ([`MIN_SLIP_LEVELS`] levels spanning [`MIN_SLIP_RANGE`]).
    Slip,
    /// The load ([`MIN_LOAD_LEVELS`] levels, a ratio of [`MIN_LOAD_RATIO`] between the highest
    /// and the lowest third).
    Load,
    /// The carriage speed (two levels, a ratio of [`MIN_SPEED_RATIO`]).
    Speed,
    /// Lugs (a lugged and a smooth wheel, or two lug heights or counts).
    Lugs,
    /// The wheel shape (a drum and a cylinder).
    Shape,
}

impl DesignCovariate {
    /// Whether runs of design `d` vary this covariate enough to identify an effect along it,
    /// by the rules stated at [`MIN_SLIP_LEVELS`].
    pub fn informs(self, d: &Design) -> bool {
        match self {
            DesignCovariate::Slip => d.slips >= MIN_SLIP_LEVELS && d.slip_range >= MIN_SLIP_RANGE,
            DesignCovariate::Load => d.loads >= MIN_LOAD_LEVELS && d.load_ratio >= MIN_LOAD_RATIO,
            DesignCovariate::Speed => d.speeds >= 2 && d.speed_ratio >= MIN_SPEED_RATIO,
            DesignCovariate::Lugs => {
                d.lugged && (d.smooth || d.lug_heights >= 2 || d.lug_counts >= 2)
            }
            DesignCovariate::Shape => d.drums && d.cylinders,
        }
    }

    /// Why `d` does not inform this covariate, with its numbers, and what would.
    pub fn why_not(self, d: &Design) -> String {
        let levels = |n: usize| format!("{n} level{}", if n == 1 { "" } else { "s" });
        match self {
            DesignCovariate::Slip => format!(
                "the slip takes {} spanning {:.2}: run at least {MIN_SLIP_LEVELS} slips spanning {MIN_SLIP_RANGE}",
                levels(d.slips),
                d.slip_range
            ),
            DesignCovariate::Load => format!(
                "the load takes {} spanning a factor of {:.2} (a dead weight varies only by accident): vary the load over at least {MIN_LOAD_LEVELS} levels spanning a factor of {MIN_LOAD_RATIO}",
                levels(d.loads),
                d.load_ratio
            ),
            DesignCovariate::Speed => format!(
                "the carriage speed takes {} spanning a factor of {:.2}: vary it by at least a factor of {MIN_SPEED_RATIO}",
                levels(d.speeds),
                d.speed_ratio
            ),
            DesignCovariate::Lugs => {
                if d.lugged {
                    "every wheel is lugged, at one lug height and count: add a smooth wheel, or a second lug height".into()
                } else {
                    "no lugged wheel in the data: add a lugged wheel beside a smooth one".into()
                }
            }
            DesignCovariate::Shape => {
                if d.drums {
                    "every wheel is a drum: add a cylinder of the same radius".into()
                } else {
                    "no drum wheel in the data: add a drum beside a cylinder".into()
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::EffectId;
    use crate::wheel::Lugs;

    fn points(specs: &[(f64, f64, f64)]) -> Vec<OperatingPoint> {
        specs
            .iter()
            .map(|&(w, s, v)| OperatingPoint::new(w, s, v).unwrap())
            .collect()
    }

    /// The design of `pts` on `wheels` (each point on each wheel).
    fn design(wheels: &[Wheel], pts: &[OperatingPoint]) -> Design {
        let pairs: Vec<(&Wheel, &OperatingPoint)> = wheels
            .iter()
            .flat_map(|w| pts.iter().map(move |p| (w, p)))
            .collect();
        Design::of(pairs)
    }

    /// One case: the effect, whether the design identifies it, and a phrase its refusal must
    /// contain.
    fn check(case: &str, d: &Design, id: EffectId, ok: bool, says: &str) {
        match id.identifiable(d) {
            Ok(()) => assert!(ok, "{case}: {id} identified, expected not"),
            Err(why) => {
                assert!(!ok, "{case}: {id} refused: {why}");
                assert!(why.contains(says), "{case}: {id}: {why:?} lacks {says:?}");
            }
        }
    }

    #[test]
    fn design_counts_levels_and_says_what_cannot_be_identified() {
        let smooth = Wheel::cylinder(0.15, 0.11).unwrap();
        let lugs = Some(Lugs::new(16, 0.01, 0.003).unwrap());
        let lugged = Wheel::new(0.15, 0.11, ShapeKind::Cylinder, None, lugs).unwrap();
        let lugged_drum = Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.13), lugs).unwrap();
        let drum = Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.13), None).unwrap();
        let taller = Wheel::new(
            0.15,
            0.11,
            ShapeKind::Cylinder,
            None,
            Some(Lugs::new(16, 0.02, 0.003).unwrap()),
        )
        .unwrap();
        // Loads 30 and 30.9 N are one level (3 %), 60 N another; slips 0.1/0.11 one level.
        let d = design(
            &[smooth],
            &points(&[(30.0, 0.1, 0.01), (30.9, 0.11, 0.01), (60.0, 0.1, 0.01)]),
        );
        assert_eq!((d.loads, d.slips, d.speeds), (2, 1, 1));
        assert!(!d.lugged && !d.drums && d.smooth && d.cylinders);
        assert_eq!(d.median_load_n, Some(30.9));
        assert!((d.load_ratio - 2.0).abs() < 1e-12);
        // A dead weight: ±12 % around 50 N chains into one level.
        let dead: Vec<(f64, f64, f64)> = [44.0, 46.0, 48.0, 50.0, 52.0, 54.0, 56.0]
            .iter()
            .enumerate()
            .map(|(i, &w)| (w, 0.1 + 0.1 * i as f64, 0.01))
            .collect();
        let dead = design(&[smooth], &points(&dead));
        assert_eq!(dead.loads, 1);
        // Slip: three levels spanning 0.15 (at), 0.14 (just outside), two levels (outside).
        let slips = |s: &[f64]| {
            let p: Vec<(f64, f64, f64)> = s.iter().map(|&s| (50.0, s, 0.01)).collect();
            design(&[smooth], &points(&p))
        };
        // Loads: three levels spanning 1.5 (at), 1.45 (just outside), two levels spanning 3.
        let loads = |w: &[f64]| {
            let p: Vec<(f64, f64, f64)> = w.iter().map(|&w| (w, 0.2, 0.01)).collect();
            design(&[smooth], &points(&p))
        };
        let speeds = |v: &[f64]| {
            let p: Vec<(f64, f64, f64)> = v.iter().map(|&v| (50.0, 0.2, v)).collect();
            design(&[smooth], &points(&p))
        };
        let one = points(&[(50.0, 0.2, 0.01)]);
        use EffectId::*;
        let cases: Vec<(&str, Design, EffectId, bool, &str)> = vec![
            (
                "3 slips over 0.15",
                slips(&[0.1, 0.175, 0.25]),
                SlipSinkage,
                true,
                "",
            ),
            (
                "3 slips over 0.3",
                slips(&[0.1, 0.25, 0.4]),
                SlipSinkage,
                true,
                "",
            ),
            (
                "3 slips over 0.14",
                slips(&[0.1, 0.17, 0.24]),
                SlipSinkage,
                false,
                "spanning 0.14",
            ),
            (
                "2 slips",
                slips(&[0.1, 0.5]),
                SlipSinkage,
                false,
                "takes 2 levels",
            ),
            (
                "one slip",
                d,
                SlipSinkage,
                false,
                "takes 1 level spanning 0.01",
            ),
            (
                "3 loads x1.5",
                loads(&[40.0, 50.0, 60.0]),
                LoadSinkage,
                true,
                "",
            ),
            (
                "3 loads x2",
                loads(&[30.0, 45.0, 60.0]),
                LoadSinkage,
                true,
                "",
            ),
            (
                "3 loads x1.45",
                loads(&[40.0, 48.0, 58.0]),
                LoadSinkage,
                false,
                "factor of 1.45",
            ),
            (
                "2 loads x3",
                loads(&[30.0, 90.0]),
                LoadSinkage,
                false,
                "takes 2 levels",
            ),
            ("dead weight", dead, LoadSinkage, false, "dead weight"),
            ("dead weight, slips vary", dead, Bulldozing, true, ""),
            ("speeds x2", speeds(&[0.01, 0.02]), Speed, true, ""),
            (
                "speeds x1.9",
                speeds(&[0.01, 0.019]),
                Speed,
                false,
                "factor of 1.90",
            ),
            (
                "lugged and smooth",
                design(&[smooth, lugged], &one),
                Lug,
                true,
                "",
            ),
            (
                "two lug heights",
                design(&[lugged, taller], &one),
                Lug,
                true,
                "",
            ),
            (
                "lugged only",
                design(&[lugged], &one),
                Lug,
                false,
                "add a smooth wheel",
            ),
            (
                "smooth only",
                design(&[smooth], &one),
                Lug,
                false,
                "no lugged wheel",
            ),
            (
                "drum and cylinder",
                design(&[smooth, drum], &one),
                WheelShape,
                true,
                "",
            ),
            (
                "drums only",
                design(&[drum, lugged_drum], &one),
                WheelShape,
                false,
                "add a cylinder",
            ),
            (
                "cylinders only",
                design(&[smooth], &one),
                WheelShape,
                false,
                "no drum",
            ),
            (
                "one point",
                design(&[smooth], &one),
                Bulldozing,
                false,
                "slip takes 1 level",
            ),
        ];
        for (case, d, id, ok, says) in &cases {
            check(case, d, *id, *ok, says);
        }
    }
}
