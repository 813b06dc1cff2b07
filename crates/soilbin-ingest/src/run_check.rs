//! A run's steady values against what it was commanded and against its own channels: the
//! wheel angle's unit, the measured slip's physical range, and the signs of torque and drawbar
//! pull. These run after the steady-state extraction (`steady`), on every logged run whatever
//! its format; `plausible` checks the raw channels before it.
//!
//! # The rules
//! With s the measured slip, s₀ the commanded one, T the torque, DP the drawbar pull, r the
//! wheel radius and W the load:
//! - **Angle unit.** When |s − s₀| > [`SLIP_TOLERANCE`] and the slip recomputed with the wheel
//!   angle in the other unit (×π/180 for a `rad` column logged in degrees, ×180/π for a `°`
//!   column holding radians: 1 − s' = (1 − s)/k) lies within [`SLIP_TOLERANCE`] of s₀, the run
//!   is refused naming the angle column and the probable unit. The example batches and the
//!   simulated campaigns miss their set slip by at most 0.03 (the simulator's spread is 0.01):
//!   0.15 is five times that, and a unit mistake moves the slip far more (0.3 → 0.988 in
//!   degrees, 0.05 → −53 in radians).
//! - **Physical range.** A slip outside [`SLIP_MIN`] ≤ s ≤ [`SLIP_MAX`] that no unit explains
//!   is refused: s > 1 is a carriage moving backwards under a wheel turning forward, s < −1 a
//!   carriage faster than twice the rim speed.
//! - A slip more than [`SLIP_TOLERANCE`] from the commanded one that no unit explains is
//!   accepted (rigs do miss their set slip) with a warning naming the run
//!   ([`crate::IngestWarning::SlipFarFromCommanded`]).
//! - **Torque sign.** Every run of the rig is a driven wheel. At a measured slip s ≥ 0 its
//!   torque is positive (the shear displacement, and so the shear stress, is ≥ 0 over the
//!   whole contact). A steady window whose median torque is below 0 with at least
//!   [`TORQUE_NEGATIVE_FRACTION`] of its samples below 0 is refused: the torque was logged
//!   with the opposite sign.
//! - **Drawbar pull against the run's own torque** (at s ≥ 0, T > 0). DP = T/r − RR, RR the
//!   rolling resistance. A wheel at low slip legitimately has DP < 0, even DP < −T/r (the
//!   example batches and the campaigns have DP·r/T down to −1.22 at T/(rW) < 0.15), and the
//!   regions of genuine and flipped drawbar pulls overlap for most runs (genuine DP·r/T from
//!   −0.27 to 0.47 at T/(rW) 0.3–0.4, a flipped one −0.47 to 0), so only the two unambiguous
//!   cases are refused:
//!   1. RR = T/r − DP < −[`NEGATIVE_RR_FRACTION`]·W: a negative rolling resistance, which no
//!      driven wheel at s ≥ 0 has (the soil cannot push the wheel forward harder than its
//!      torque does); it is what a flipped DP of a wheel at low slip looks like (the genuine
//!      runs have RR ≥ 0.19·W);
//!   2. DP·r/T < −[`DP_AGAINST_TORQUE`] while T/r ≥ [`HIGH_TORQUE_FRACTION`]·W: DP ≈ −T/r with
//!      a torque well above the rolling-resistance level of a wheel at low slip, which is what a
//!      flipped DP of an efficient pulling wheel looks like (the genuine runs with
//!      T/(rW) ≥ 0.2 have DP·r/T ≥ −0.67).

use crate::steady::Steady;
use crate::{RunSamples, formats::LogFormat};
use std::f64::consts::PI;

/// Largest |measured − commanded slip| accepted without a warning, and the band in which a
/// slip recomputed in another angle unit must land to blame that unit.
pub const SLIP_TOLERANCE: f64 = 0.15;
/// Smallest physical slip: the carriage at twice the rim speed.
pub const SLIP_MIN: f64 = -1.0;
/// Largest physical slip: the carriage standing still under a turning wheel.
pub const SLIP_MAX: f64 = 1.0;
/// Fraction of the steady window's torque samples below 0 (with the median below 0) that
/// refuses a driven wheel's torque.
pub const TORQUE_NEGATIVE_FRACTION: f64 = 0.9;
/// A rolling resistance T/r − DP below −this × load refuses the drawbar pull's sign.
pub const NEGATIVE_RR_FRACTION: f64 = 0.05;
/// DP·r/T below −this, at a torque of at least [`HIGH_TORQUE_FRACTION`] × load × radius,
/// refuses the drawbar pull's sign.
pub const DP_AGAINST_TORQUE: f64 = 0.9;
/// T/r at least this × load: a torque well above a low-slip wheel's rolling resistance.
pub const HIGH_TORQUE_FRACTION: f64 = 0.2;

/// Angle units a wheel-angle column may have been logged in by mistake: (the column's unit,
/// the factor that turns the parsed wheel speed into the true one, the unit it was logged in).
const ANGLE_MISTAKES: &[(&str, f64, &str)] =
    &[("rad", PI / 180.0, "degrees"), ("°", 180.0 / PI, "radians")];

/// Why a run's steady values are refused, with the values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunCheckError {
    /// The measured slip is far from the commanded one and another angle unit explains it.
    #[error(
        "measured slip {slip:.3} against the commanded {slip_set:.3} (expected within {SLIP_TOLERANCE}); with the wheel angle in {probable_unit} it would be {slip_in_unit:.3}: was {column} logged in {probable_unit}?"
    )]
    AngleUnit {
        slip: f64,
        slip_set: f64,
        /// The slip recomputed with the angle in `probable_unit`.
        slip_in_unit: f64,
        column: String,
        probable_unit: &'static str,
    },
    /// The measured slip is outside [`SLIP_MIN`]..=[`SLIP_MAX`] and no unit explains it.
    #[error(
        "measured slip {slip:.3} (commanded {slip_set:.3}) is outside the physical range {SLIP_MIN} <= slip <= {SLIP_MAX}: {}",
        if *slip > SLIP_MAX { "the carriage moved backwards while the wheel turned forward; was carriage travel logged with the opposite sign?" } else { "the carriage moved faster than twice the rim speed" }
    )]
    SlipOutOfRange { slip: f64, slip_set: f64 },
    /// A driven wheel's torque below 0 over the steady window.
    #[error(
        "torque of a driven wheel below 0 over the steady window (median {median_nm:.4} N·m, {:.0} % of {samples} samples below 0) at measured slip {slip:.3}: torque logged with the opposite sign?",
        100.0 * negative_fraction
    )]
    TorqueSign {
        median_nm: f64,
        negative_fraction: f64,
        samples: usize,
        slip: f64,
    },
    /// Drawbar pull whose sign contradicts the run's own torque.
    #[error(
        "drawbar pull {drawbar_n:.3} N against the run's torque {torque_nm:.4} N·m (T/r = {:.3} N, rolling resistance T/r − DP = {:.3} N, load {load_n} N) at measured slip {slip:.3}: {}; drawbar pull logged with the opposite sign?",
        torque_nm / radius_m,
        torque_nm / radius_m - drawbar_n,
        if torque_nm / radius_m - drawbar_n < 0.0 { "a negative rolling resistance, which a driven wheel does not have" } else { "DP ≈ −T/r at a torque well above a rolling wheel's resistance" }
    )]
    DrawbarSign {
        drawbar_n: f64,
        torque_nm: f64,
        radius_m: f64,
        load_n: f64,
        slip: f64,
    },
}

impl RunCheckError {
    /// The channel slot the refusal is about (its column header cell is named).
    pub fn slot(&self) -> usize {
        use crate::formats::slot;
        match self {
            RunCheckError::AngleUnit { .. } => slot::WHEEL_ANGLE,
            RunCheckError::SlipOutOfRange { slip, .. } if *slip > SLIP_MAX => slot::CARRIAGE_X,
            RunCheckError::SlipOutOfRange { .. } => slot::WHEEL_ANGLE,
            RunCheckError::TorqueSign { .. } => slot::TORQUE,
            RunCheckError::DrawbarSign { .. } => slot::DRAWBAR,
        }
    }
}

/// The slip with the wheel speed multiplied by `k`: 1 − s' = (1 − s)/k.
fn slip_with_angle_factor(slip: f64, k: f64) -> f64 {
    1.0 - (1.0 - slip) / k
}

/// The angle-unit and range rules for a measured `slip` (commanded `slip_set`), the wheel
/// angle column in `angle_unit` named `column`.
pub fn check_slip(
    slip: f64,
    slip_set: f64,
    angle_unit: &str,
    column: &str,
) -> Result<(), RunCheckError> {
    if (slip - slip_set).abs() > SLIP_TOLERANCE || !slip.is_finite() {
        for (unit, k, wrong) in ANGLE_MISTAKES {
            if *unit != angle_unit {
                continue;
            }
            let s = slip_with_angle_factor(slip, *k);
            if (s - slip_set).abs() <= SLIP_TOLERANCE {
                return Err(RunCheckError::AngleUnit {
                    slip,
                    slip_set,
                    slip_in_unit: s,
                    column: column.to_string(),
                    probable_unit: wrong,
                });
            }
        }
    }
    if !(SLIP_MIN..=SLIP_MAX).contains(&slip) {
        return Err(RunCheckError::SlipOutOfRange { slip, slip_set });
    }
    Ok(())
}

/// The torque and drawbar-pull sign rules over the steady window of `run`.
pub fn check_signs(
    run: &RunSamples,
    st: &Steady,
    radius_m: f64,
    load_n: f64,
) -> Result<(), RunCheckError> {
    if st.slip < 0.0 {
        // A pushed wheel is braked: either sign is physical.
        return Ok(());
    }
    let n = run.torque_nm.len();
    let from = n.saturating_sub(st.window_samples);
    let window = &run.torque_nm[from..];
    let finite: Vec<f64> = window.iter().copied().filter(|t| t.is_finite()).collect();
    if !finite.is_empty() {
        let mut sorted = finite.clone();
        let mid = sorted.len() / 2;
        let median = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
        let negative = finite.iter().filter(|t| **t < 0.0).count() as f64 / finite.len() as f64;
        if median < 0.0 && negative >= TORQUE_NEGATIVE_FRACTION {
            return Err(RunCheckError::TorqueSign {
                median_nm: median,
                negative_fraction: negative,
                samples: finite.len(),
                slip: st.slip,
            });
        }
    }
    let (t, dp) = (st.torque_nm, st.drawbar_n);
    if !(t > 0.0 && dp.is_finite() && radius_m > 0.0) {
        return Ok(());
    }
    let thrust = t / radius_m;
    let negative_rr = thrust - dp < -NEGATIVE_RR_FRACTION * load_n;
    let against = dp / thrust < -DP_AGAINST_TORQUE && thrust >= HIGH_TORQUE_FRACTION * load_n;
    if negative_rr || against {
        return Err(RunCheckError::DrawbarSign {
            drawbar_n: dp,
            torque_nm: t,
            radius_m,
            load_n,
            slip: st.slip,
        });
    }
    Ok(())
}

/// The wheel angle column's unit and name in `fmt`.
pub fn angle_column(fmt: &LogFormat) -> (&'static str, &'static str) {
    fmt.columns
        .iter()
        .find(|c| c.slot == crate::formats::slot::WHEEL_ANGLE)
        .map_or(("", "wheel angle"), |c| (c.unit, c.name))
}

/// A rough slip of a run whose steady state could not be found: slopes of travel and angle
/// over the last half of the samples (None when the wheel does not turn forward there).
pub fn rough_slip(run: &RunSamples, radius_m: f64) -> Option<f64> {
    let n = run.time_s.len();
    if n < 4 || run.carriage_x_m.len() != n || run.wheel_angle_rad.len() != n {
        return None;
    }
    let from = n / 2;
    let slope = |y: &[f64]| {
        let t = &run.time_s[from..];
        let y = &y[from..];
        let m = t.len() as f64;
        let (mt, my) = (t.iter().sum::<f64>() / m, y.iter().sum::<f64>() / m);
        let (mut num, mut den) = (0.0, 0.0);
        for (a, b) in t.iter().zip(y) {
            num += (a - mt) * (b - my);
            den += (a - mt) * (a - mt);
        }
        (den > 0.0).then(|| num / den)
    };
    let v = slope(&run.carriage_x_m)?;
    let om = slope(&run.wheel_angle_rad)?;
    let s = 1.0 - v / (radius_m * om);
    (om > 0.0 && s.is_finite()).then_some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degrees_in_a_rad_column_are_blamed_on_the_unit() {
        // 0.3 logged in degrees: 1 − s = 0.7·π/180.
        let s = 1.0 - 0.7 * PI / 180.0;
        let e = check_slip(s, 0.3, "rad", "wheel_angle_rad").unwrap_err();
        let RunCheckError::AngleUnit {
            slip_in_unit,
            probable_unit,
            ..
        } = &e
        else {
            panic!("{e:?}");
        };
        assert!((slip_in_unit - 0.3).abs() < 1e-9);
        assert_eq!(*probable_unit, "degrees");
        assert_eq!(
            e.to_string(),
            "measured slip 0.988 against the commanded 0.300 (expected within 0.15); with the wheel angle in degrees it would be 0.300: was wheel_angle_rad logged in degrees?"
        );
    }

    #[test]
    fn radians_in_a_degree_column_are_blamed_on_the_unit() {
        // 0.05 logged in radians under °: 1 − s = 0.95·180/π, s ≈ −53.4.
        let s = 1.0 - 0.95 * 180.0 / PI;
        let e = check_slip(s, 0.05, "°", "轮转角(°)").unwrap_err();
        assert!(
            e.to_string()
                .ends_with("it would be 0.050: was 轮转角(°) logged in radians?"),
            "{e}"
        );
        // The same slip in a rad column: no unit explains it, out of range.
        let e = check_slip(s, 0.05, "rad", "wheel_angle_rad").unwrap_err();
        assert_eq!(
            e,
            RunCheckError::SlipOutOfRange {
                slip: s,
                slip_set: 0.05
            }
        );
    }

    #[test]
    fn a_far_slip_no_unit_explains_passes_here_and_out_of_range_is_refused() {
        // 0.3 commanded, 0.6 measured: neither unit gives 0.3 (it would be 0.993 or −21.9).
        assert_eq!(check_slip(0.6, 0.3, "rad", "wheel_angle_rad"), Ok(()));
        assert_eq!(check_slip(0.6, 0.3, "°", "a"), Ok(()));
        assert_eq!(check_slip(0.31, 0.3, "rad", "a"), Ok(()));
        assert_eq!(check_slip(-0.01, 0.0, "rad", "a"), Ok(()));
        for s in [1.2, -1.5] {
            let e = check_slip(s, 0.3, "rad", "a").unwrap_err();
            assert_eq!(
                e,
                RunCheckError::SlipOutOfRange {
                    slip: s,
                    slip_set: 0.3
                }
            );
        }
        assert!(
            check_slip(1.2, 0.3, "rad", "a")
                .unwrap_err()
                .to_string()
                .contains("was carriage travel logged with the opposite sign?")
        );
    }

    fn steady(slip: f64, torque_nm: f64, drawbar_n: f64, window_samples: usize) -> Steady {
        Steady {
            motion_start_s: 0.5,
            static_sinkage_m: 0.01,
            start_s: 1.0,
            end_s: 3.0,
            window_samples,
            slip,
            speed_m_s: 0.02,
            wheel_speed_rad_s: 0.2,
            sinkage_m: 0.02,
            torque_nm,
            drawbar_n,
            slip_std: 0.0,
            speed_std_m_s: 0.0,
            sinkage_std_m: 0.0,
            torque_std_nm: 0.0,
            drawbar_std_n: 0.0,
            lug_amplitude_sinkage_m: None,
            lug_amplitude_torque_nm: None,
            lug_amplitude_drawbar_n: None,
            spikes_removed: 0,
        }
    }

    fn run_with_torque(t: &[f64]) -> RunSamples {
        RunSamples {
            torque_nm: t.to_vec(),
            ..RunSamples::default()
        }
    }

    #[test]
    fn a_negative_torque_over_the_window_is_refused_a_noisy_small_one_is_not() {
        // 100 samples of −1 N·m, 5 of +0.1: 95 % below 0.
        let mut t = vec![-1.0; 100];
        t.extend([0.1; 5]);
        let run = run_with_torque(&t);
        let e = check_signs(&run, &steady(0.3, -0.95, 2.0, 105), 0.15, 30.0).unwrap_err();
        assert!(
            matches!(e, RunCheckError::TorqueSign { samples: 105, .. }),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .ends_with("torque logged with the opposite sign?"),
            "{e}"
        );
        // Only the window counts: a negative pre-roll before a positive window is fine.
        let mut t = vec![-1.0; 100];
        t.extend([1.0; 50]);
        let run = run_with_torque(&t);
        assert_eq!(
            check_signs(&run, &steady(0.3, 1.0, 2.0, 50), 0.15, 30.0),
            Ok(())
        );
        // Noise around a small positive torque: half the samples below 0 is no flipped sign.
        let t: Vec<f64> = (0..100)
            .map(|i| if i % 2 == 0 { -0.01 } else { 0.03 })
            .collect();
        let run = run_with_torque(&t);
        assert_eq!(
            check_signs(&run, &steady(0.0, 0.01, -0.5, 100), 0.15, 30.0),
            Ok(())
        );
        // A pushed wheel is braked: a negative torque is physical.
        let run = run_with_torque(&[-1.0; 100]);
        assert_eq!(
            check_signs(&run, &steady(-0.05, -1.0, -3.0, 100), 0.15, 30.0),
            Ok(())
        );
    }

    #[test]
    fn drawbar_pull_against_the_torque_is_refused_only_where_unambiguous() {
        let ok = |t: f64, dp: f64| {
            let run = run_with_torque(&vec![t; 50]);
            check_signs(&run, &steady(0.3, t, dp, 50), 0.15, 30.0)
        };
        // T/r = 10 N (a third of the load): DP −9.5 N is −0.95·T/r.
        let e = ok(1.5, -9.5).unwrap_err();
        assert!(e.to_string().contains("DP ≈ −T/r"), "{e}");
        // The same torque, DP −6 N (−0.6·T/r): a plausible heavy rolling resistance.
        assert_eq!(ok(1.5, -6.0), Ok(()));
        // Low slip: T/r = 3 N (0.1·W), DP −3.6 N (−1.2·T/r) is genuine (RR 6.6 N).
        assert_eq!(ok(0.45, -3.6), Ok(()));
        // DP above T/r by more than 0.05·W = 1.5 N: a negative rolling resistance.
        let e = ok(0.45, 5.0).unwrap_err();
        assert!(
            e.to_string().contains("a negative rolling resistance"),
            "{e}"
        );
        assert!(
            matches!(e, RunCheckError::DrawbarSign { drawbar_n, .. } if drawbar_n == 5.0),
            "{e:?}"
        );
        assert_eq!(ok(0.45, 3.5), Ok(()));
    }
}
