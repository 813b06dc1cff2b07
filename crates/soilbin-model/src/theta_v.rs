//! The θv analysis: θv = acos(1 − s), the rim point whose absolute velocity points straight
//! down, against the contact. Above θv the rim moves forward relative to the soil and bulldozes
//! it, below it the rim moves backward and adds traction; [`Model::drawbar_split`] splits the
//! drawbar pull there ([`DrawbarSplit`], in the solver, with its stresses and arc rule). Here:
//! the slip at which the contact margin θ1 − θv is smallest along a model curve
//! ([`Model::min_contact_margin`]).

use crate::error::ModelError;
use crate::solver::{DrawbarSplit, Model};
use crate::wheel::{OperatingPoint, Wheel};

/// The width of the slip bracket at which the refinement of [`Model::min_contact_margin`]
/// stops (golden-section search): the minimum's slip is known to about this.
pub const MARGIN_SLIP_TOLERANCE: f64 = 1e-6;

/// Where the contact margin θ1 − θv is smallest along a model curve at one load and speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginMinimum {
    /// Slip at the smallest margin.
    pub slip: f64,
    /// The smallest margin θ1 − θv, rad (negative: θv lies beyond the entry angle).
    pub margin_rad: f64,
    /// θv at that slip, rad.
    pub theta_v_rad: f64,
    /// θ1 of the solved sinkage at that slip, rad.
    pub entry_angle_rad: f64,
    /// The smallest margin of the grid was at its first or last converged slip: the margin
    /// still falls toward that end of the range, and the curve's minimum may lie beyond it.
    /// Not refined.
    pub at_range_end: bool,
    /// The slip at which θv leaves the contact over the entry angle: where the margin first
    /// crosses from ≥ 0 to < 0 along the grid, refined by bisection to
    /// [`MARGIN_SLIP_TOLERANCE`]. None when it never crosses that way over the range (the
    /// slips are taken in increasing order, whatever order they are given in).
    pub exit_slip: Option<f64>,
    /// Slips of the grid whose solve did not converge (left out).
    pub unsolved: usize,
    /// Solves taken, grid and refinement.
    pub solves: usize,
}

/// Why [`Model::min_contact_margin`] has no minimum.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MarginError {
    /// No slips were given.
    #[error("no slips to search the contact margin over")]
    NoSlips,
    /// The load or speed is not an operating point.
    #[error("not an operating point: {0}")]
    Point(#[from] ModelError),
    /// No slip of the grid gave a converged solve.
    #[error("none of the {slips} slips gave a converged solve")]
    NoneConverged {
        /// Slips tried.
        slips: usize,
    },
}

impl Model {
    /// The contact at a solved operating point: [`Model::solve`], then
    /// [`Model::drawbar_split`] at the solved sinkage. None when the solve did not converge.
    pub fn theta_v_at(&self, wheel: &Wheel, point: &OperatingPoint) -> Option<DrawbarSplit> {
        let p = self.solve(wheel, point).converged().copied()?;
        Some(self.drawbar_split(wheel, point, p.sinkage_m))
    }

    /// The slip at which the contact margin θ1 − θv of the model curve at `load_n` and
    /// `speed_m_s` is smallest, over the range of `slips`.
    ///
    /// Method: the margin at every slip of `slips` (solved; a slip whose solve does not
    /// converge, or that is not a valid slip, is left out and counted); at the grid's smallest
    /// margin, when it has a converged neighbour on each side, a golden-section search
    /// between those neighbours down to a bracket of [`MARGIN_SLIP_TOLERANCE`] (the margin is
    /// smooth in slip, and the grid minimum brackets the curve's minimum when the grid resolves
    /// it: with 101 slips over the measured range, a bracket of 2 % of the range). The smallest
    /// margin evaluated is returned. A grid minimum at the first or last converged slip is
    /// returned as it is, with [`MarginMinimum::at_range_end`].
    pub fn min_contact_margin(
        &self,
        wheel: &Wheel,
        load_n: f64,
        speed_m_s: f64,
        slips: &[f64],
    ) -> Result<MarginMinimum, MarginError> {
        if slips.is_empty() {
            return Err(MarginError::NoSlips);
        }
        // The load and speed are checked once; a slip outside [0, 1) is left out below.
        OperatingPoint::new(load_n, 0.0, speed_m_s)?;
        let mut solves = 0usize;
        let mut at = |s: f64| -> Option<DrawbarSplit> {
            let point = OperatingPoint::new(load_n, s, speed_m_s).ok()?;
            solves += 1;
            self.theta_v_at(wheel, &point)
        };
        // In increasing slip (the bracket and the exit search walk the grid in order), NaNs
        // left out like any slip that is not one.
        let mut ordered: Vec<f64> = slips.iter().copied().filter(|s| !s.is_nan()).collect();
        ordered.sort_by(f64::total_cmp);
        let grid: Vec<(f64, DrawbarSplit)> = ordered
            .iter()
            .filter_map(|&s| at(s).map(|c| (s, c)))
            .collect();
        let unsolved = slips.len() - grid.len();
        let k = (0..grid.len())
            .min_by(|&a, &b| grid[a].1.margin_rad().total_cmp(&grid[b].1.margin_rad()))
            .ok_or(MarginError::NoneConverged { slips: slips.len() })?;
        let at_range_end = k == 0 || k + 1 == grid.len();
        let mut best = grid[k];
        if !at_range_end {
            // Golden-section search on [a, b] around the grid minimum.
            let margin = |c: &Option<DrawbarSplit>| c.map_or(f64::INFINITY, |c| c.margin_rad());
            let inv_phi = (5f64.sqrt() - 1.0) / 2.0;
            let (mut a, mut b) = (grid[k - 1].0, grid[k + 1].0);
            let mut x1 = b - inv_phi * (b - a);
            let mut x2 = a + inv_phi * (b - a);
            let (mut c1, mut c2) = (at(x1), at(x2));
            while b - a > MARGIN_SLIP_TOLERANCE {
                for (x, c) in [(x1, c1), (x2, c2)] {
                    if let Some(c) = c
                        && c.margin_rad() < best.1.margin_rad()
                    {
                        best = (x, c);
                    }
                }
                if margin(&c1) <= margin(&c2) {
                    b = x2;
                    (x2, c2) = (x1, c1);
                    x1 = b - inv_phi * (b - a);
                    c1 = at(x1);
                } else {
                    a = x1;
                    (x1, c1) = (x2, c2);
                    x2 = a + inv_phi * (b - a);
                    c2 = at(x2);
                }
            }
            for (x, c) in [(x1, c1), (x2, c2)] {
                if let Some(c) = c
                    && c.margin_rad() < best.1.margin_rad()
                {
                    best = (x, c);
                }
            }
        }
        // Where θv leaves the contact: the first sign change of the margin along the grid,
        // bisected (the margin is continuous in slip).
        let exit_slip = grid
            .windows(2)
            .find(|w| w[0].1.margin_rad() >= 0.0 && w[1].1.margin_rad() < 0.0)
            .map(|w| {
                let (mut a, mut b) = (w[0].0, w[1].0);
                while b - a > MARGIN_SLIP_TOLERANCE {
                    let mid = 0.5 * (a + b);
                    match at(mid) {
                        Some(c) if c.margin_rad() >= 0.0 => a = mid,
                        Some(_) => b = mid,
                        None => break,
                    }
                }
                0.5 * (a + b)
            });
        let (slip, c) = best;
        Ok(MarginMinimum {
            exit_slip,
            slip,
            margin_rad: c.margin_rad(),
            theta_v_rad: c.theta_v_rad,
            entry_angle_rad: c.entry_angle_rad,
            at_range_end,
            unsolved,
            solves,
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use crate::*;

    fn soil(c: f64, phi_deg: f64, n: f64, kphi: f64) -> Soil {
        Soil::new(SoilParams {
            kc: 1400.0,
            kphi,
            n,
            c,
            phi_deg,
            k: 0.018,
        })
        .unwrap()
    }

    fn lunar() -> Soil {
        soil(170.0, 35.0, 1.0, 820_000.0)
    }

    fn stress(a0: f64, a1: f64, b: Option<(f64, f64)>) -> Stress {
        Stress::new(StressParams {
            a0,
            a1,
            b0: b.map(|b| b.0),
            b1: b.map(|b| b.1),
        })
        .unwrap()
    }

    fn point(w: f64, s: f64) -> OperatingPoint {
        OperatingPoint::new(w, s, 0.015).unwrap()
    }

    fn smooth() -> Wheel {
        Wheel::cylinder(0.15, 0.11).unwrap()
    }

    fn lugged_drum() -> Wheel {
        Wheel::new(
            0.15,
            0.11,
            ShapeKind::Drum,
            Some(0.135),
            Some(Lugs::new(16, 0.01, 0.003).unwrap()),
        )
        .unwrap()
    }

    /// The models and wheels the split is checked on: classical on a smooth cylinder, with an
    /// exit angle behind the bottom dead centre, on a soft soil of n = 0.7, and every effect at
    /// its default on a lugged drum (crown strips, lug thrust, bulldozing wedge, ...).
    fn cases() -> Vec<(&'static str, Model, Wheel)> {
        let all = Effects::new(EffectId::ALL.iter().map(|id| id.default_effect())).unwrap();
        vec![
            (
                "classical",
                Model::classical(lunar(), stress(0.4, 0.3, None)),
                smooth(),
            ),
            (
                "exit angle",
                Model::classical(lunar(), stress(0.35, 0.4, Some((-0.3, 0.1)))),
                smooth(),
            ),
            (
                "n = 0.7",
                Model::classical(soil(300.0, 30.0, 0.7, 1.5e5), stress(0.4, 0.3, None)),
                smooth(),
            ),
            (
                "all effects",
                Model::new(lunar(), stress(0.4, 0.3, Some((-0.2, 0.0))), all).unwrap(),
                lugged_drum(),
            ),
        ]
    }

    /// Above + below is the solver's drawbar pull at the same sinkage and the solved
    /// prediction's, to 1e-6 of the load: the accuracy the solver's 8-node clustered rule is
    /// held to (`arc_quadrature_converges_to_1e_6`; the pieces are integrated by the same rule,
    /// so the two differ by the rule's error on each: about 1e-12 at n = 1, 1e-8 at n = 0.7).
    #[test]
    fn the_two_parts_add_up_to_the_solvers_drawbar_pull() {
        let mut inside = 0;
        for (name, model, wheel) in cases() {
            for w in [30.0, 90.0] {
                for s in [0.0, 0.02, 0.05, 0.1, 0.2, 0.4, 0.7] {
                    let p = point(w, s);
                    let pred = *model.solve(&wheel, &p).converged().unwrap();
                    let split = model.drawbar_split(&wheel, &p, pred.sinkage_m);
                    let f = model.forces(&wheel, &p, pred.sinkage_m);
                    let sum = split.drawbar_above_n + split.drawbar_below_n;
                    assert!(
                        (sum - f.drawbar_n).abs() < 1e-6 * w,
                        "{name} W {w} s {s}: {split:?} sums to {sum}, forces {}",
                        f.drawbar_n
                    );
                    assert!(
                        (sum - pred.drawbar_n).abs() < 1e-6 * w,
                        "{name} W {w} s {s}"
                    );
                    assert_eq!(split.drawbar_n(), sum);
                    assert_eq!(split.entry_angle_rad, f.entry_angle_rad);
                    assert_eq!(split.exit_angle_rad, f.exit_angle_rad);
                    assert_eq!(split.theta_v_rad, pred.theta_v_rad);
                    assert_eq!(split.theta_v_in_contact, pred.theta_v_in_contact);
                    if split.theta_v_in_contact && s > 0.0 {
                        inside += 1;
                        // θv strictly inside: both parts carry some of the integral.
                        assert!(split.drawbar_above_n != 0.0 && split.drawbar_below_n != 0.0);
                    }
                }
            }
        }
        assert!(
            inside >= 8,
            "θv was inside the contact in only {inside} cases"
        );
    }

    /// c = 0, φ = 0, n = 1, θm = θ2 = 0: no shear, σ = k·r·(cos θ − cos θ1) over the whole
    /// contact, so DP = −b·r·∫σ sin θ dθ integrates by hand:
    /// above = −b·k·r²·(cos θv − cos θ1)²/2, below = −b·k·r²·[(1 − cos θ1)² − (cos θv − cos θ1)²]/2.
    #[test]
    fn the_split_of_the_frictionless_case_is_the_hand_integral() {
        let s = soil(0.0, 0.0, 1.0, 820_000.0);
        let model = Model::classical(s, stress(0.0, 0.0, None));
        let wheel = smooth();
        let (r, b) = (0.15, 0.11);
        let k = s.modulus(b, 1.0);
        for (slip, z) in [(0.02, 0.01), (0.05, 0.02), (0.1, 0.03)] {
            let split = model.drawbar_split(&wheel, &point(60.0, slip), z);
            let (cv, c1) = (1.0 - slip, 1.0 - z / r);
            assert!(split.theta_v_in_contact, "{slip} {z}");
            let above = -b * k * r * r * (cv - c1).powi(2) / 2.0;
            let below = -b * k * r * r * ((1.0 - c1).powi(2) - (cv - c1).powi(2)) / 2.0;
            assert!(
                (split.drawbar_above_n - above).abs() < 1e-10 * above.abs(),
                "{} vs {above}",
                split.drawbar_above_n
            );
            assert!(
                (split.drawbar_below_n - below).abs() < 1e-10 * below.abs(),
                "{} vs {below}",
                split.drawbar_below_n
            );
        }
    }

    /// An independent quadrature of the same stresses: the trapezoid rule on 40,001 evenly
    /// spaced samples of [`Model::profile`] over [θ2, θ1], the cell holding θv cut there by
    /// linear interpolation. On a smooth cylinder r_s = r, so DP = b·r·∫(τ cos θ − σ sin θ) dθ.
    /// The trapezoid's error is about h² (h ≈ 1e-5 rad) times the integrand's curvature: 1e-6
    /// of the load holds it.
    #[test]
    fn the_split_matches_a_fine_trapezoid_of_the_profile() {
        let wheel = smooth();
        let (r, b) = (0.15, 0.11);
        for (name, model, _) in cases().into_iter().take(3) {
            for (w, s) in [(60.0, 0.03), (90.0, 0.08), (30.0, 0.015), (60.0, 0.5)] {
                let p = point(w, s);
                let z = model.solve(&wheel, &p).converged().unwrap().sinkage_m;
                let split = model.drawbar_split(&wheel, &p, z);
                let prof = model.profile(&wheel, &p, z, 40_001);
                let f: Vec<f64> = (0..prof.theta_rad.len())
                    .map(|i| {
                        let t = prof.theta_rad[i];
                        b * r * (prof.tau_pa[i] * t.cos() - prof.sigma_pa[i] * t.sin())
                    })
                    .collect();
                let tv = split.theta_v_rad;
                let (mut above, mut below) = (0.0, 0.0);
                for i in 1..f.len() {
                    let (t0, t1) = (prof.theta_rad[i - 1], prof.theta_rad[i]);
                    let cell = 0.5 * (f[i - 1] + f[i]) * (t1 - t0);
                    if t1 <= tv {
                        below += cell;
                    } else if t0 >= tv {
                        above += cell;
                    } else {
                        let fv = f[i - 1] + (f[i] - f[i - 1]) * (tv - t0) / (t1 - t0);
                        below += 0.5 * (f[i - 1] + fv) * (tv - t0);
                        above += 0.5 * (fv + f[i]) * (t1 - tv);
                    }
                }
                for (got, want, part) in [
                    (split.drawbar_above_n, above, "above"),
                    (split.drawbar_below_n, below, "below"),
                ] {
                    assert!(
                        (got - want).abs() < 1e-6 * w,
                        "{name} W {w} s {s} {part}: {got} vs trapezoid {want}"
                    );
                }
            }
        }
    }

    /// θv beyond the entry angle (high slip, shallow contact): the whole contact is below θv,
    /// the part above is exactly zero (or exactly the bulldozing wedge with that effect), the
    /// part below is all of the solver's drawbar pull, and the margin is negative. At zero
    /// slip with θ2 = 0, θv is the bottom dead centre: the whole contact is above it.
    #[test]
    fn theta_v_outside_the_contact_puts_the_whole_contact_on_one_side() {
        let wheel = smooth();
        let model = Model::classical(lunar(), stress(0.4, 0.3, None));
        let p = point(60.0, 0.6);
        let z = model.solve(&wheel, &p).converged().unwrap().sinkage_m;
        let split = model.drawbar_split(&wheel, &p, z);
        let f = model.forces(&wheel, &p, z);
        assert!(
            !split.theta_v_in_contact && split.margin_rad() < 0.0,
            "{split:?}"
        );
        assert_eq!(split.drawbar_above_n, 0.0);
        assert_eq!(split.wedge_drawbar_n, 0.0);
        assert!((split.drawbar_below_n - f.drawbar_n).abs() < 1e-12 * 60.0);

        let bull = model
            .with_effects(Effects::new([EffectId::Bulldozing.default_effect()]).unwrap())
            .unwrap();
        let split = bull.drawbar_split(&wheel, &p, z);
        assert!(split.wedge_drawbar_n < 0.0, "{split:?}");
        assert_eq!(split.drawbar_above_n, split.wedge_drawbar_n);
        let f = bull.forces(&wheel, &p, z);
        assert!((split.drawbar_n() - f.drawbar_n).abs() < 1e-12 * 60.0);

        let p0 = point(60.0, 0.0);
        let z0 = model.solve(&wheel, &p0).converged().unwrap().sinkage_m;
        let split = model.drawbar_split(&wheel, &p0, z0);
        assert_eq!((split.theta_v_rad, split.exit_angle_rad), (0.0, 0.0));
        assert_eq!(split.drawbar_below_n, 0.0);
        let f = model.forces(&wheel, &p0, z0);
        assert!((split.drawbar_above_n - f.drawbar_n).abs() < 1e-12 * 60.0);
    }

    /// θv = acos(1 − s) rises with slip; at a given sinkage θ1 = acos(1 − z/r) of the centre
    /// plane, for a cylinder and for a drum (whose centre plane has the full radius), whatever
    /// the slip: a run's θ1 at its measured sinkage is the solver's geometry.
    #[test]
    fn theta_v_grows_with_slip_and_theta_1_is_the_measured_sinkages() {
        let (_, model, drum) = cases().pop().unwrap();
        let mut last = -1.0;
        for i in 0..50 {
            let s = i as f64 * 0.02;
            for wheel in [smooth(), drum] {
                let split = model.drawbar_split(&wheel, &point(60.0, s), 0.02);
                assert_eq!(split.theta_v_rad, (1.0 - s).acos());
                assert!((split.entry_angle_rad - (1.0 - 0.02f64 / 0.15).acos()).abs() < 1e-15);
                assert_eq!(split.sinkage_m, 0.02);
                assert!(split.theta_v_rad > last);
            }
            last = (1.0 - s).acos();
        }
    }

    /// A model whose sinkage rises steeply with slip, so the margin θ1 − θv first falls (θv
    /// rises as √(2s)) and then rises again (θ1 catches up).
    fn steep_slip_sinkage() -> Model {
        let effects = Effects::new([Effect::SlipSinkage(SlipSinkage::new(1.2).unwrap())]).unwrap();
        Model::new(
            soil(170.0, 35.0, 0.5, 3.0e5),
            stress(0.4, 0.3, None),
            effects,
        )
        .unwrap()
    }

    fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// The minimum found on 101 slips and refined agrees with a brute-force scan of 20,001
    /// slips over the same range: its slip to the scan's spacing, its margin to no more than the
    /// scan's smallest (and less than 1e-7 rad below it); an interior minimum is not at a
    /// range end. With the margin falling over the whole range, the minimum is the last slip,
    /// flagged.
    #[test]
    fn the_smallest_margin_matches_a_dense_scan() {
        let wheel = smooth();
        let (mut interior, mut exits) = (0, 0);
        for (model, lo, hi) in [
            (steep_slip_sinkage(), 0.02, 0.7),
            (Model::classical(lunar(), stress(0.4, 0.3, None)), 0.05, 0.6),
        ] {
            for w in [30.0, 90.0] {
                let m = model
                    .min_contact_margin(&wheel, w, 0.015, &grid(lo, hi, 101))
                    .unwrap();
                // The order the slips are given in does not matter.
                let mut reversed = grid(lo, hi, 101);
                reversed.reverse();
                assert_eq!(model.min_contact_margin(&wheel, w, 0.015, &reversed), Ok(m));
                let scan = grid(lo, hi, 20_001);
                let (s_best, m_best) = scan
                    .iter()
                    .map(|&s| {
                        (
                            s,
                            model.theta_v_at(&wheel, &point(w, s)).unwrap().margin_rad(),
                        )
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap();
                let step = (hi - lo) / 20_000.0;
                assert!(
                    (m.slip - s_best).abs() <= step,
                    "W {w}: {m:?} vs scan {s_best}"
                );
                assert!(
                    m.margin_rad <= m_best + 1e-15 && m.margin_rad > m_best - 1e-7,
                    "W {w}: {} vs scan {m_best}",
                    m.margin_rad
                );
                assert_eq!(m.unsolved, 0);
                // θv leaves the contact where the scan's margin first turns negative.
                let exit = scan.windows(2).find_map(|p| {
                    let at = |s: f64| model.theta_v_at(&wheel, &point(w, s)).unwrap().margin_rad();
                    (at(p[0]) >= 0.0 && at(p[1]) < 0.0).then_some(p[0])
                });
                match (m.exit_slip, exit) {
                    (Some(a), Some(b)) => assert!((a - b).abs() <= step, "W {w}: {a} vs {b}"),
                    (None, None) => {}
                    other => panic!("W {w}: exit slip {other:?}"),
                }
                if let Some(x) = m.exit_slip {
                    exits += 1;
                    let c = model.theta_v_at(&wheel, &point(w, x)).unwrap();
                    assert!(c.margin_rad().abs() < 1e-5, "{c:?}");
                }
                let end = s_best == lo || s_best == hi;
                assert_eq!(m.at_range_end, end, "W {w}: {m:?}");
                if !end {
                    interior += 1;
                    assert!(m.solves > 101, "refined: {}", m.solves);
                }
                // The reported angles are the split's at that slip.
                let at = model.theta_v_at(&wheel, &point(w, m.slip)).unwrap();
                assert_eq!(
                    (m.theta_v_rad, m.entry_angle_rad),
                    (at.theta_v_rad, at.entry_angle_rad)
                );
            }
        }
        assert_eq!(interior, 2, "the steep model's minima are interior");
        assert!(exits >= 2, "θv left the contact on {exits} curves");
    }

    #[test]
    fn a_search_without_slips_or_solves_is_an_error_not_a_panic() {
        let model = Model::classical(lunar(), stress(0.4, 0.3, None));
        let wheel = smooth();
        assert_eq!(
            model.min_contact_margin(&wheel, 60.0, 0.015, &[]),
            Err(MarginError::NoSlips)
        );
        assert!(matches!(
            model.min_contact_margin(&wheel, -1.0, 0.015, &[0.1]),
            Err(MarginError::Point(_))
        ));
        // Slips outside [0, 1) are left out; with none left there is no minimum.
        assert_eq!(
            model.min_contact_margin(&wheel, 60.0, 0.015, &[1.2, f64::NAN]),
            Err(MarginError::NoneConverged { slips: 2 })
        );
        // A load the soil cannot carry converges nowhere.
        assert_eq!(
            model.min_contact_margin(&wheel, 1e9, 0.015, &[0.1, 0.2]),
            Err(MarginError::NoneConverged { slips: 2 })
        );
    }
}
