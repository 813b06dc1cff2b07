//! Spike removal, derived channels and steady-state extraction of one normalized run.
//!
//! # The rule
//! 1. **Spikes.** For every channel but time, the noise σ is estimated over the whole run from
//!    the second difference d = x[i] − (x[i−1] + x[i+1])/2, in which ramps, the start transient
//!    and the lug oscillation (many samples per period) cancel and white noise of σ has a
//!    standard deviation of σ·√1.5: σ = 1.4826·median|d| / √1.5 (where median|d| is 0 because
//!    the channel is noise-free, 1.2533·mean|d| / √1.5). A sample is a spike where it lies more
//!    than `SPIKE_K`·σ both from the median of the 5 samples centred on it and from its
//!    detrended reference: the median of those 5 samples after removing the local slope (the
//!    median of the first differences over the 9 samples centred on it). It is replaced by that
//!    reference and counted. Both references follow ramps and the slow lug oscillation, the
//!    detrended one also beside a spike on a steep ramp, so only isolated (1–2 sample) outliers
//!    go. The first and last two samples of a channel are not tested.
//! 2. **Pre-roll.** Carriage travel and wheel angle are levelled on their first 0.2 s; motion
//!    starts at the first of three consecutive samples where either leaves its level by more
//!    than max(8σ, a floor of 0.01 mm / 0.03°). The static sinkage is the mean sinkage over the
//!    samples before that.
//! 3. **Settling.** From the motion start, each of sinkage, torque, drawbar pull, carriage speed
//!    and wheel speed is smoothed by a trailing moving average over one lug period of wheel angle
//!    (lugged wheels) or over 1 s (smooth wheels); carriage and wheel speed are the travel and
//!    angle differences over that window. The run is steady from the last sample at which any
//!    smoothed channel is still outside its band around the value at the end of the run:
//!    0.1 mm of sinkage, 1.5 % + 0.01 N·m of torque, 0.2 N of drawbar pull, 0.5 % of either
//!    speed. The window is never shorter than a quarter of the moving part (nor than one lug
//!    period): if settling comes later, the window is the last quarter.
//! 4. **Whole lug periods.** On a lugged wheel the window start is moved forward so that the
//!    window spans a whole number of lug periods (2π/lug_count of wheel angle) ending at the
//!    last sample.
//! 5. **Values.** Means and standard deviations over the window; carriage speed v and wheel speed
//!    ω are least-squares slopes of travel and angle against time over the window; slip
//!    s = 1 − v/(rω). The lug amplitude of a channel is the amplitude of its first harmonic in
//!    lug_count·θ over the window (after removing the linear trend).

use crate::RunSamples;

/// Threshold of the spike filter, in robust standard deviations σ of the channel's noise.
pub const SPIKE_K: f64 = 7.0;
/// Moving-average window of smooth wheels, s.
pub const SMOOTH_WINDOW_S: f64 = 1.0;
/// Half-span (samples) of the central differences behind the derived speed channels.
pub const SPEED_HALF_SPAN: usize = 5;

/// Steady values of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Steady {
    pub motion_start_s: f64,
    pub static_sinkage_m: f64,
    pub start_s: f64,
    pub end_s: f64,
    pub window_samples: usize,
    pub slip: f64,
    pub speed_m_s: f64,
    pub wheel_speed_rad_s: f64,
    pub sinkage_m: f64,
    pub torque_nm: f64,
    pub drawbar_n: f64,
    pub slip_std: f64,
    pub speed_std_m_s: f64,
    pub sinkage_std_m: f64,
    pub torque_std_nm: f64,
    pub drawbar_std_n: f64,
    pub lug_amplitude_sinkage_m: Option<f64>,
    pub lug_amplitude_torque_nm: Option<f64>,
    pub lug_amplitude_drawbar_n: Option<f64>,
    pub spikes_removed: u64,
}

fn median5(w: &[f64]) -> f64 {
    let mut a = [0.0; 5];
    a.copy_from_slice(&w[..5]);
    // Sorting network for 5 elements is overkill; insertion sort of 5 is fast enough.
    for i in 1..5 {
        let mut j = i;
        while j > 0 && a[j - 1] > a[j] {
            a.swap(j - 1, j);
            j -= 1;
        }
    }
    a[2]
}

/// [`median5`] of a window without NaN, without branches: with f = max(min(a, b), min(c, d))
/// and g = min(max(a, b), max(c, d)) (the middle two of the four, bounding the median), the
/// median is the median of e, f and g. On noisy data the insertion sort's branches mispredict
/// (the screen of every channel's every sample was a tenth of an ingest's parse). Equal in
/// value; of -0 and +0 it may give the other one, which the screen, comparing |x - median|
/// with a threshold, cannot tell apart.
fn median5_finite(w: &[f64]) -> f64 {
    let (a, b, c, d, e) = (w[0], w[1], w[2], w[3], w[4]);
    let f = a.min(b).max(c.min(d));
    let g = a.max(b).min(c.max(d));
    e.min(f).max(e.max(f).min(g))
}

fn median_in_place(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Robust standard deviation of the white noise on `x`, blind to smooth trends.
///
/// The second difference d[i] = x[i] − (x[i−1] + x[i+1])/2 cancels any locally linear trend:
/// a ramp, the start transient and an oscillation lasting many samples leave only their
/// curvature, ≈ 0. White noise of standard deviation σ gives d of standard deviation σ·√1.5, so
/// σ = 1.4826·median|d| / √1.5; a spike touches only three d, which the median ignores. Where
/// median|d| is 0 (a noise-free channel), σ = 1.2533·mean|d| / √1.5. O(n); `scratch` is
/// overwritten.
pub fn noise_sigma(x: &[f64], scratch: &mut Vec<f64>) -> f64 {
    if x.len() < 3 {
        return 0.0;
    }
    scratch.clear();
    scratch.extend(x.windows(3).map(|w| (w[1] - 0.5 * (w[0] + w[2])).abs()));
    let mean_abs = scratch.iter().sum::<f64>() / scratch.len() as f64;
    let mad = median_in_place(scratch);
    let scale = if mad > 0.0 {
        1.4826 * mad
    } else {
        1.2533 * mean_abs
    };
    scale / 1.5_f64.sqrt()
}

/// Spike-robust local reference of `x[i]` (2 ≤ i < len − 2): the median of the 5 samples
/// centred on it after removing the local slope, itself the median of the first differences
/// over the 9 samples centred on it (fewer at the ends). Exact on a straight line, steep or not,
/// even beside one or two spikes, which a plain median of 5 is not: there a spike shifts the
/// median of each neighbouring window by one step of the line.
fn detrended_reference(x: &[f64], i: usize) -> f64 {
    let lo = i.saturating_sub(4);
    let hi = (i + 4).min(x.len() - 1);
    let mut d = [0.0; 8];
    let m = hi - lo;
    for (dk, w) in d.iter_mut().zip(x[lo..=hi].windows(2)) {
        *dk = w[1] - w[0];
    }
    let s = median_in_place(&mut d[..m]);
    let mut v = [0.0; 5];
    for (k, vk) in v.iter_mut().enumerate() {
        *vk = x[i + k - 2] - (k as f64 - 2.0) * s;
    }
    median5(&v)
}

/// Remove isolated spikes from `x` in place; sets `flags[i]` where a value was replaced.
/// Returns the number of replaced values.
///
/// A sample is a spike where it lies more than `SPIKE_K`·σ, σ the channel's noise scale from
/// [`noise_sigma`], both from the median of the 5 samples centred on it (a cheap screen) and
/// from its detrended reference (see `detrended_reference`); it is replaced by that reference.
/// The first and last two samples are kept as they are. O(n).
pub fn despike(x: &mut [f64], flags: &mut [bool], scratch: &mut Vec<f64>) -> u64 {
    let n = x.len();
    if n < 7 {
        return 0;
    }
    let sigma = noise_sigma(x, scratch);
    if sigma.is_nan() || sigma <= 0.0 {
        return 0;
    }
    let thr = SPIKE_K * sigma;
    // Medians of the original samples: scratch[i - 2] is centred on i, for i in 2..n-2.
    scratch.clear();
    // (A NaN orders as the insertion sort leaves it; min and max would pass over it.)
    if x.iter().any(|v| v.is_nan()) {
        scratch.extend(x.windows(5).map(median5));
    } else {
        scratch.extend(x.windows(5).map(median5_finite));
    }
    let mut count = 0;
    for i in 2..n - 2 {
        if (x[i] - scratch[i - 2]).abs() <= thr {
            continue;
        }
        // Samples before i are already cleaned, which only helps the second of a pair.
        let r = detrended_reference(x, i);
        if (x[i] - r).abs() > thr {
            x[i] = r;
            flags[i] = true;
            count += 1;
        }
    }
    count
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

fn std(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// Least-squares slope of y against t.
fn slope(t: &[f64], y: &[f64]) -> f64 {
    let mt = mean(t);
    let my = mean(y);
    let mut num = 0.0;
    let mut den = 0.0;
    for (a, b) in t.iter().zip(y) {
        num += (a - mt) * (b - my);
        den += (a - mt) * (a - mt);
    }
    if den > 0.0 { num / den } else { f64::NAN }
}

/// First-harmonic amplitude of y in phase `k·θ`, after removing the linear trend in t.
fn harmonic_amplitude(t: &[f64], theta: &[f64], y: &[f64], k: f64) -> f64 {
    let b = slope(t, y);
    let mt = mean(t);
    let my = mean(y);
    let (mut c, mut s, mut cc, mut ss, mut cs) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ((ti, th), yi) in t.iter().zip(theta).zip(y) {
        let r = yi - my - b * (ti - mt);
        let (sn, cn) = (k * th).sin_cos();
        c += r * cn;
        s += r * sn;
        cc += cn * cn;
        ss += sn * sn;
        cs += cn * sn;
    }
    // Solve the 2×2 normal equations (exact for any window, whole periods or not).
    let det = cc * ss - cs * cs;
    if det.abs() < 1e-12 {
        return 0.0;
    }
    let a = (c * ss - s * cs) / det;
    let bb = (s * cc - c * cs) / det;
    (a * a + bb * bb).sqrt()
}

/// Why a run has no steady state, with the values that show it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SteadyError {
    /// Too few complete rows.
    #[error("expected at least {needed} complete rows to find a steady state, found {found}")]
    TooFewRows { found: usize, needed: usize },
    /// Neither the carriage nor the wheel ever leaves its initial level.
    #[error("expected the carriage or the wheel to start moving, found no motion")]
    NoMotion,
    /// Motion from the first samples: no stationary pre-roll for the static sinkage.
    #[error(
        "expected a stationary pre-roll before the carriage and wheel move, found motion from t = {motion_start_s:.3} s"
    )]
    NoPreRoll { motion_start_s: f64 },
    /// Less than one smoothing window (a lug period, or a second) of motion.
    #[error(
        "expected the run to last at least one {} after the motion start, found {motion_s:.3} s of motion",
        if *.lugged { "lug period" } else { "second" }
    )]
    TooShort { lugged: bool, motion_s: f64 },
    /// The wheel does not turn forward over the steady window.
    #[error(
        "expected the wheel to turn forward over the steady window, found wheel speed {wheel_speed_rad_s:.4} rad/s"
    )]
    WheelNotTurning { wheel_speed_rad_s: f64 },
}

/// Fewest complete rows a steady state is looked for in.
pub const MIN_ROWS: usize = 20;

/// Fill derived channels and spike flags of `run`, and extract its steady values: the five
/// steps of the module documentation, one function each.
pub fn extract(run: &mut RunSamples, radius_m: f64, lug_count: u32) -> Result<Steady, SteadyError> {
    let n = run.time_s.len();
    if n < MIN_ROWS {
        return Err(SteadyError::TooFewRows {
            found: n,
            needed: MIN_ROWS,
        });
    }
    let spikes = remove_spikes(run);
    derive_channels(run, radius_m);
    let pre = pre_roll(run)?;
    let settle = settling(run, pre.i_move, lug_count)?;
    let start = window_start(run, pre.i_move, settle, lug_count);
    values(run, radius_m, lug_count, &pre, start, spikes)
}

/// Step 1: spikes removed from every channel but time; returns how many.
fn remove_spikes(run: &mut RunSamples) -> u64 {
    let n = run.time_s.len();
    run.spike = vec![false; n];
    let mut scratch = Vec::with_capacity(n);
    let mut spikes = 0;
    for ch in [
        &mut run.carriage_x_m,
        &mut run.sinkage_m,
        &mut run.wheel_angle_rad,
        &mut run.torque_nm,
        &mut run.drawbar_n,
    ] {
        spikes += despike(ch, &mut run.spike, &mut scratch);
    }
    spikes
}

/// The derived channels: carriage speed, wheel speed (central differences over
/// ±[`SPEED_HALF_SPAN`] samples) and instantaneous slip.
fn derive_channels(run: &mut RunSamples, radius_m: f64) {
    let n = run.time_s.len();
    let (t, x, th) = (&run.time_s, &run.carriage_x_m, &run.wheel_angle_rad);
    let k = SPEED_HALF_SPAN;
    run.carriage_speed_m_s = Vec::with_capacity(n);
    run.wheel_speed_rad_s = Vec::with_capacity(n);
    run.slip = Vec::with_capacity(n);
    for i in 0..n {
        let a = i.saturating_sub(k);
        let b = (i + k).min(n - 1);
        let dt = t[b] - t[a];
        let v = (x[b] - x[a]) / dt;
        let w = (th[b] - th[a]) / dt;
        run.carriage_speed_m_s.push(v);
        run.wheel_speed_rad_s.push(w);
        run.slip.push(if w > 1e-3 {
            1.0 - v / (radius_m * w)
        } else {
            f64::NAN
        });
    }
}

/// The stationary start of a run.
#[derive(Debug, Clone, Copy)]
struct PreRoll {
    /// First sample of motion.
    i_move: usize,
    /// Mean sinkage before it, m.
    static_sinkage_m: f64,
}

/// Step 2: the motion start and the static sinkage over the pre-roll.
fn pre_roll(run: &RunSamples) -> Result<PreRoll, SteadyError> {
    let (t, x, th) = (&run.time_s, &run.carriage_x_m, &run.wheel_angle_rad);
    let n = t.len();
    let t0 = t[0];
    let n_level = t.iter().take_while(|&&ti| ti - t0 <= 0.2).count().max(5);
    let level = |v: &[f64]| {
        let mut head: Vec<f64> = v[..n_level].to_vec();
        let med = median_in_place(&mut head);
        let mut dev: Vec<f64> = v[..n_level].iter().map(|a| (a - med).abs()).collect();
        (med, 1.4826 * median_in_place(&mut dev))
    };
    let (x0, sx) = level(x);
    let (a0, sa) = level(th);
    let thr_x = (8.0 * sx).max(1e-5);
    let thr_a = (8.0 * sa).max(0.03_f64.to_radians());
    let moved = |i: usize| (x[i] - x0).abs() > thr_x || (th[i] - a0).abs() > thr_a;
    let i_move = (0..n.saturating_sub(2))
        .find(|&i| moved(i) && moved(i + 1) && moved(i + 2))
        .ok_or(SteadyError::NoMotion)?;
    if i_move < 3 {
        return Err(SteadyError::NoPreRoll {
            motion_start_s: t[i_move],
        });
    }
    Ok(PreRoll {
        i_move,
        static_sinkage_m: mean(&run.sinkage_m[..i_move]),
    })
}

/// Step 3: the last sample at which a smoothed channel is still outside its band around its
/// value at the end of the run.
fn settling(run: &RunSamples, i_move: usize, lug_count: u32) -> Result<usize, SteadyError> {
    let (t, x, th) = (&run.time_s, &run.carriage_x_m, &run.wheel_angle_rad);
    let n = t.len();
    let lugged = lug_count > 0;
    let key: &[f64] = if lugged { th } else { t };
    let width = if lugged {
        std::f64::consts::TAU / f64::from(lug_count)
    } else {
        SMOOTH_WINDOW_S
    };
    let chans: [&[f64]; 3] = [&run.sinkage_m, &run.torque_nm, &run.drawbar_n];
    let mut prefix: [Vec<f64>; 3] = Default::default();
    for (p, c) in prefix.iter_mut().zip(chans) {
        p.reserve(n - i_move + 1);
        p.push(0.0);
        let mut acc = 0.0;
        for v in &c[i_move..] {
            acc += v;
            p.push(acc);
        }
    }
    // smoothed[i - first] = [z, T, DP, v, w] for the window ending at i.
    let mut smoothed: Vec<[f64; 5]> = Vec::with_capacity(n - i_move);
    let mut first = None;
    let mut j = i_move;
    for i in i_move..n {
        while j < i && key[j] < key[i] - width {
            j += 1;
        }
        if key[i] - key[i_move] < width || j + 1 >= i {
            continue;
        }
        let (a, b) = (j - i_move, i + 1 - i_move);
        let cnt = (b - a) as f64;
        let dt = t[i] - t[j];
        if first.is_none() {
            first = Some(i);
        }
        smoothed.push([
            (prefix[0][b] - prefix[0][a]) / cnt,
            (prefix[1][b] - prefix[1][a]) / cnt,
            (prefix[2][b] - prefix[2][a]) / cnt,
            (x[i] - x[j]) / dt,
            (th[i] - th[j]) / dt,
        ]);
    }
    let too_short = SteadyError::TooShort {
        lugged,
        motion_s: t[n - 1] - t[i_move],
    };
    let (Some(first), Some(&last)) = (first, smoothed.last()) else {
        return Err(too_short);
    };
    let band = [
        1e-4,
        0.015 * last[1].abs() + 0.01,
        0.2,
        0.005 * last[3].abs().max(1e-6),
        0.005 * last[4].abs().max(1e-6),
    ];
    let mut settle = first;
    for (off, m) in smoothed.iter().enumerate().rev() {
        if m.iter()
            .zip(&last)
            .zip(&band)
            .any(|((a, b), w)| (a - b).abs() > *w)
        {
            settle = first + off;
            break;
        }
    }
    Ok(settle)
}

/// The window start: the settling point, no later than the last quarter of the moving part;
/// step 4, on a lugged wheel, moved so that the window spans whole lug periods ending at the
/// last sample.
fn window_start(run: &RunSamples, i_move: usize, settle: usize, lug_count: u32) -> usize {
    let (t, th) = (&run.time_s, &run.wheel_angle_rad);
    let end = t.len() - 1;
    let t_end = t[end];
    let latest_start_t = t_end - 0.25 * (t_end - t[i_move]);
    let mut start = settle;
    if t[start] > latest_start_t {
        start = t.partition_point(|&ti| ti < latest_start_t).min(end);
    }
    if lug_count > 0 {
        let pitch = std::f64::consts::TAU / f64::from(lug_count);
        // Whole lug periods ending at the last sample (at least one, reaching back if needed).
        let periods = ((th[end] - th[start]) / pitch).floor().max(1.0);
        let from = th[end] - periods * pitch;
        start = th[..=end].partition_point(|&a| a < from).max(i_move);
    }
    start
}

/// Step 5: means, standard deviations, slopes, slip and lug amplitudes over the window.
fn values(
    run: &RunSamples,
    radius_m: f64,
    lug_count: u32,
    pre: &PreRoll,
    start: usize,
    spikes: u64,
) -> Result<Steady, SteadyError> {
    let (t, x, th) = (&run.time_s, &run.carriage_x_m, &run.wheel_angle_rad);
    let end = t.len() - 1;
    let lugged = lug_count > 0;
    let w = start..=end;
    let (tw, xw, aw) = (&t[w.clone()], &x[w.clone()], &th[w.clone()]);
    let (zw, tqw, dpw) = (
        &run.sinkage_m[w.clone()],
        &run.torque_nm[w.clone()],
        &run.drawbar_n[w.clone()],
    );
    let v = slope(tw, xw);
    let om = slope(tw, aw);
    if !(om.is_finite() && om > 0.0) {
        return Err(SteadyError::WheelNotTurning {
            wheel_speed_rad_s: om,
        });
    }
    let slip = 1.0 - v / (radius_m * om);
    let slips: Vec<f64> = run.slip[w.clone()]
        .iter()
        .copied()
        .filter(|s| s.is_finite())
        .collect();
    let amp = |y: &[f64]| lugged.then(|| harmonic_amplitude(tw, aw, y, f64::from(lug_count)));
    Ok(Steady {
        motion_start_s: t[pre.i_move],
        static_sinkage_m: pre.static_sinkage_m,
        start_s: t[start],
        end_s: t[end],
        window_samples: end + 1 - start,
        slip,
        speed_m_s: v,
        wheel_speed_rad_s: om,
        sinkage_m: mean(zw),
        torque_nm: mean(tqw),
        drawbar_n: mean(dpw),
        slip_std: std(&slips),
        speed_std_m_s: std(&run.carriage_speed_m_s[w.clone()]),
        sinkage_std_m: std(zw),
        torque_std_nm: std(tqw),
        drawbar_std_n: std(dpw),
        lug_amplitude_sinkage_m: amp(zw),
        lug_amplitude_torque_nm: amp(tqw),
        lug_amplitude_drawbar_n: amp(dpw),
        spikes_removed: spikes,
    })
}

#[cfg(test)]
mod tests {
    //! The spike filter on signals shaped like the rig's channels: white noise of the torque
    //! channel's σ on a steep ramp, a lug-like oscillation and a start transient, with a known set
    //! of injected spikes.
    //!
    //! Tolerances, stated once: every injected spike is removed, and at most 0.1 % of the samples
    //! (6 of 6000) are removed besides; on noise without spikes at most 1 sample (0.02 %) is. The
    //! noise estimate is within 10 % of the true σ. White noise passes `SPIKE_K` = 7 σ from
    //! its local reference far less often than once in 10⁶ samples (in 10⁶ Gaussian samples none
    //! is even 5.5 σ from its median of 5), and the seeded draws below flag nothing at all; the
    //! slack is there so that another draw cannot fail on a single noise sample.

    use super::*;
    use std::f64::consts::TAU;

    /// The project's one generator ([`soilbin_model::rng::Rng`]) with a draw below `n`.
    struct Rng(soilbin_model::rng::Rng);

    impl Rng {
        fn new(seed: u64) -> Self {
            Rng(soilbin_model::rng::Rng::new(seed))
        }
        fn uniform(&mut self) -> f64 {
            self.0.uniform()
        }
        fn normal(&mut self) -> f64 {
            self.0.normal_unpaired()
        }
        fn below(&mut self, n: usize) -> usize {
            (self.0.next_u64() % n as u64) as usize
        }
    }

    /// The branchless median against the insertion sort (the independent value): every order
    /// of five distinct values, and windows with ties, signed zeros and magnitudes far apart.
    #[test]
    fn branchless_median_of_five_is_the_sorted_median() {
        let mut windows: Vec<[f64; 5]> = Vec::new();
        let mut perm = [0usize, 1, 2, 3, 4];
        // Heap's algorithm: all 120 orders.
        fn heap(k: usize, p: &mut [usize; 5], out: &mut Vec<[f64; 5]>) {
            if k == 1 {
                out.push(p.map(|i| i as f64 - 1.5));
                return;
            }
            for i in 0..k {
                heap(k - 1, p, out);
                let j = if k.is_multiple_of(2) { i } else { 0 };
                p.swap(j, k - 1);
            }
        }
        heap(5, &mut perm, &mut windows);
        assert_eq!(windows.len(), 120);
        let mut rng = Rng::new(5);
        let values = [-0.0, 0.0, 1.0, -1.0, 1e-300, 1e300, 2.5];
        for _ in 0..100_000 {
            let mut w = [0.0; 5];
            for v in &mut w {
                *v = if rng.below(2) == 0 {
                    values[rng.below(values.len())]
                } else {
                    rng.normal()
                };
            }
            windows.push(w);
        }
        for w in &windows {
            assert_eq!(median5_finite(w), median5(w), "{w:?}");
        }
    }

    /// A clean signal as a function of the sample index.
    type Signal = fn(usize) -> f64;

    /// Samples per signal (60 s at 100 Hz).
    const N: usize = 6000;
    /// Noise standard deviation, N·m (the simulator's and the example batches' torque noise).
    const SIGMA: f64 = 0.02;
    /// Injected spikes per signal.
    const SPIKES: usize = 30;
    /// Most samples removed besides the injected spikes (0.1 % of N).
    const MAX_FALSE: usize = N / 1000;

    /// A steep ramp: 2σ per sample, steep enough that a sample is mostly the median of its 5
    /// (where the residuals from that median say nothing about the noise).
    fn ramp(i: usize) -> f64 {
        0.5 + 2.0 * SIGMA * i as f64
    }

    /// Lug-like oscillation: amplitude 15σ, period 100 samples (about that of the 16-lug wheels
    /// at 25 mm/s and 60 % slip), about one σ per sample at its steepest.
    fn lug(i: usize) -> f64 {
        1.5 + 15.0 * SIGMA * (TAU * i as f64 / 100.0 - 0.9).cos()
    }

    /// A heavily loaded run: 1 s of pre-roll at 0, then a start transient to 4 N·m (time
    /// constant 1 s) with the lug oscillation (8.5 %, period 80 samples) growing with it.
    fn run(i: usize) -> f64 {
        if i < 100 {
            return 0.0;
        }
        let f = 1.0 - (-((i - 100) as f64) / 100.0).exp();
        f * 4.0 * (1.0 + 0.085 * (TAU * i as f64 / 80.0).cos())
    }

    fn noisy(clean: Signal, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = Rng::new(seed);
        let clean: Vec<f64> = (0..N).map(clean).collect();
        let x = clean.iter().map(|c| c + SIGMA * rng.normal()).collect();
        (clean, x)
    }

    /// Add `SPIKES` spikes of 12σ to 60σ with random signs at distinct positions, at least 3
    /// samples apart and 2 from either end; returns the positions, sorted.
    fn inject(x: &mut [f64], seed: u64) -> Vec<usize> {
        let mut rng = Rng::new(seed ^ 0x5EED);
        let mut at: Vec<usize> = Vec::new();
        while at.len() < SPIKES {
            let i = 2 + rng.below(x.len() - 4);
            if at.iter().all(|&j| i.abs_diff(j) >= 3) {
                at.push(i);
            }
        }
        for &i in &at {
            let size = SIGMA * (12.0 + 48.0 * rng.uniform());
            x[i] += if rng.below(2) == 0 { size } else { -size };
        }
        at.sort_unstable();
        at
    }

    fn check_spiked(name: &str, clean: Signal, seed: u64) {
        let (clean, mut x) = noisy(clean, seed);
        let at = inject(&mut x, seed);
        let before = x.clone();
        let mut flags = vec![false; N];
        let removed = despike(&mut x, &mut flags, &mut Vec::new()) as usize;
        let missed: Vec<usize> = at.iter().copied().filter(|&i| !flags[i]).collect();
        assert!(
            missed.is_empty(),
            "{name}: spikes at {missed:?} not removed"
        );
        let false_pos: Vec<usize> = (0..N).filter(|&i| flags[i] && !at.contains(&i)).collect();
        assert_eq!(removed, flags.iter().filter(|&&f| f).count());
        assert!(
            removed >= SPIKES && removed - SPIKES <= MAX_FALSE,
            "{name}: {removed} removed for {SPIKES} injected; noise taken for spikes at {false_pos:?}"
        );
        for i in 0..N {
            if flags[i] {
                // The replacement (the detrended reference) is back on the signal.
                assert!(
                    (x[i] - clean[i]).abs() < 5.0 * SIGMA,
                    "{name}: sample {i} replaced by {}, clean {}",
                    x[i],
                    clean[i]
                );
            } else {
                assert_eq!(
                    x[i], before[i],
                    "{name}: sample {i} changed but not flagged"
                );
            }
        }
    }

    fn check_clean(name: &str, clean: Signal, seed: u64) {
        let (_, mut x) = noisy(clean, seed);
        let before = x.clone();
        let mut flags = vec![false; N];
        let removed = despike(&mut x, &mut flags, &mut Vec::new());
        assert!(
            removed <= 1,
            "{name}: {removed} samples of noise without spikes taken for spikes"
        );
        if removed == 0 {
            assert_eq!(x, before);
        }
    }

    #[test]
    fn removes_the_injected_spikes_from_a_noisy_ramp() {
        for seed in 1..=4 {
            check_spiked("ramp", ramp, seed);
        }
    }

    #[test]
    fn removes_the_injected_spikes_from_a_noisy_lug_oscillation() {
        for seed in 1..=4 {
            check_spiked("lug oscillation", lug, seed);
        }
    }

    #[test]
    fn removes_the_injected_spikes_from_a_noisy_start_transient() {
        for seed in 1..=4 {
            check_spiked("start transient", run, seed);
        }
    }

    #[test]
    fn noise_alone_flags_almost_nothing() {
        for seed in 11..=14 {
            check_clean("white noise", |_| 0.7, seed);
            check_clean("ramp", ramp, seed);
            check_clean("lug oscillation", lug, seed);
            check_clean("start transient", run, seed);
        }
    }

    #[test]
    fn noise_scale_ignores_trends_and_spikes() {
        let signals: [(&str, Signal); 4] = [
            ("white noise", |_| 0.7),
            ("ramp", ramp),
            ("lug oscillation", lug),
            ("start transient", run),
        ];
        for (name, clean) in signals {
            let (_, mut x) = noisy(clean, 21);
            let s = noise_sigma(&x, &mut Vec::new());
            assert!((s / SIGMA - 1.0).abs() < 0.1, "{name}: σ {s}, true {SIGMA}");
            inject(&mut x, 21);
            let s = noise_sigma(&x, &mut Vec::new());
            assert!(
                (s / SIGMA - 1.0).abs() < 0.1,
                "{name} with spikes: σ {s}, true {SIGMA}"
            );
        }
    }

    #[test]
    fn removes_both_samples_of_a_two_sample_spike_on_a_steep_ramp() {
        // An encoder-like channel: 0.1037 mm per sample logged to 1 µm, no noise.
        let clean: Vec<f64> = (0..N).map(|i| (i as f64 * 103.7).round() * 1e-6).collect();
        let mut x = clean.clone();
        x[3000] += 0.02;
        x[3001] += 0.05;
        x[5000] -= 0.03;
        let mut flags = vec![false; N];
        let removed = despike(&mut x, &mut flags, &mut Vec::new());
        let flagged: Vec<usize> = (0..N).filter(|&i| flags[i]).collect();
        assert_eq!(flagged, [3000, 3001, 5000]);
        assert_eq!(removed, 3);
        for i in flagged {
            assert!(
                (x[i] - clean[i]).abs() < 2e-6,
                "{i}: {} for {}",
                x[i],
                clean[i]
            );
        }
    }

    #[test]
    fn noise_free_oscillation_keeps_its_peaks_and_loses_its_spikes() {
        // Quantized to the log's 0.1 mN·m, no noise: the noise estimate falls back to the mean
        // second difference (curvature and rounding) and must still spare the peaks.
        let mut x: Vec<f64> = (0..N).map(|i| (lug(i) * 1e4).round() * 1e-4).collect();
        let clean = x.clone();
        let mut flags = vec![false; N];
        assert_eq!(despike(&mut x, &mut flags, &mut Vec::new()), 0);
        assert_eq!(x, clean);
        x[1234] += 0.05;
        x[4321] -= 0.05;
        let removed = despike(&mut x, &mut flags, &mut Vec::new());
        assert_eq!(removed, 2);
        assert!(flags[1234] && flags[4321]);
        // Back on the curve to within twice its second difference (1.2 mN·m here), the most a
        // reference from a straight line through the neighbours can be off.
        for i in [1234, 4321] {
            assert!(
                (x[i] - clean[i]).abs() < 2.5e-3,
                "{i}: {} for {}",
                x[i],
                clean[i]
            );
        }
    }

    /// A run of `n` samples at 100 Hz: still until `move_at` s, then carriage and wheel at
    /// 20 mm/s and 20 % slip on a 0.15 m wheel.
    fn simple_run(n: usize, move_at: f64) -> RunSamples {
        let time_s: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let m: Vec<f64> = time_s.iter().map(|t| (t - move_at).max(0.0)).collect();
        RunSamples {
            trial_id: "r".into(),
            carriage_x_m: m.iter().map(|m| 0.02 * m).collect(),
            wheel_angle_rad: m.iter().map(|m| 0.02 * m / 0.15 / 0.8).collect(),
            sinkage_m: vec![0.01; n],
            torque_nm: vec![1.0; n],
            drawbar_n: vec![0.5; n],
            time_s,
            ..RunSamples::default()
        }
    }

    #[test]
    fn refusals_are_typed_and_carry_their_values() {
        let e = extract(&mut simple_run(12, 0.02), 0.15, 0).unwrap_err();
        assert_eq!(
            e,
            SteadyError::TooFewRows {
                found: 12,
                needed: 20
            }
        );
        let mut still = simple_run(300, 0.0);
        still.carriage_x_m = vec![0.0; 300];
        still.wheel_angle_rad = vec![0.0; 300];
        assert_eq!(
            extract(&mut still, 0.15, 0).unwrap_err(),
            SteadyError::NoMotion
        );
        // 0.5 s of motion is less than the 1 s smoothing window of a smooth wheel.
        let e = extract(&mut simple_run(150, 0.99), 0.15, 0).unwrap_err();
        let SteadyError::TooShort {
            lugged: false,
            motion_s,
        } = e
        else {
            panic!("{e:?}");
        };
        assert!((motion_s - 0.5).abs() < 0.02, "{motion_s}");
        assert_eq!(
            e.to_string(),
            format!(
                "expected the run to last at least one second after the motion start, found {motion_s:.3} s of motion"
            )
        );
        // The same run long enough: a steady state at the slip it was made with.
        let st = extract(&mut simple_run(600, 0.5), 0.15, 0).unwrap();
        assert!((st.slip - 0.2).abs() < 1e-9, "{}", st.slip);
        assert!((st.speed_m_s - 0.02).abs() < 1e-12);
    }
}
