//! The honest gain: the nested cross-validation (the whole selection redone without each outer
//! fold's conditions) and the leave-one-wheel-out gap (the final structure fitted without a
//! wheel, scored on it).

use crate::cv::{self, Gap};
use crate::result::{NestedOut, WheelGap, WheelOut};
use crate::select::{Structure, fit_structure, held_out, outer_ctx, select, with_candidate};
use crate::{Candidate, Discovered, Options, RunData, StateModels, Tick};
use rayon::prelude::*;
use soilbin_model::{Design, EffectId, Model};

/// The structure a discovery ended with, from its report.
fn final_structure(d: &Discovered) -> Structure {
    Structure {
        effects: d
            .report
            .named_effects
            .iter()
            .filter_map(|e| e.parse::<EffectId>().ok())
            .collect(),
        split: d
            .report
            .per_state_effects
            .iter()
            .filter_map(|e| e.parse::<EffectId>().ok())
            .collect(),
        soil: d.report.soil.is_some(),
    }
}

/// The classical start of every state (the baseline's structure) from `start`.
fn classical(start: &StateModels) -> StateModels {
    StateModels(
        start
            .0
            .iter()
            .map(|(&s, m)| (s, Model::classical(*m.soil(), *m.stress())))
            .collect(),
    )
}

/// The noise level a prior is weighed with: the baseline's RMS scaled residual.
fn noise_of(d: &Discovered) -> f64 {
    let s = d.report.baseline.fit.reduced_chi2.sqrt();
    if s.is_finite() && s > 0.0 { s } else { 1.0 }
}

/// The outer loop: for each outer fold, the whole selection (inner cross-validation, every
/// test, the nuisance) on the other folds' runs, its final model scored on the held-out runs;
/// beside it the classical model calibrated on the same runs. Scales are the full data's, so
/// the gaps compare with the inner ones.
pub(crate) fn nested(
    runs: &[RunData],
    start: &StateModels,
    opts: &Options,
    inner: &Discovered,
    progress: &(dyn Fn(Tick) + Sync),
) -> Option<NestedOut> {
    // Outer folds are dealt with another seed than the inner ones.
    let (fold, k) = cv::folds(runs, opts.outer_folds, opts.seed.wrapping_add(0x0A7E_5EED));
    if k < 2 {
        return None;
    }
    progress(Tick::Round {
        what: format!("nested cross-validation: {k} outer folds"),
        fits: 0,
    });
    let inner_opts = Options {
        outer_folds: 0,
        leave_one_wheel_out: false,
        ..opts.clone()
    };
    let quiet = |_: Tick| {};
    let scales = soilbin_fit::Scales::of(runs);
    type FoldResult = (
        Vec<usize>,
        Vec<[Option<f64>; 3]>,
        usize,
        Vec<[Option<f64>; 3]>,
        usize,
        Vec<String>,
    );
    let per_fold: Vec<Option<FoldResult>> = (0..k)
        .into_par_iter()
        .map(|f| {
            let idx: Vec<usize> = (0..runs.len()).filter(|&i| fold[i] == f).collect();
            let train: Vec<RunData> = (0..runs.len())
                .filter(|&i| fold[i] != f)
                .map(|i| runs[i].clone())
                .collect();
            let test: Vec<RunData> = idx.iter().map(|&i| runs[i].clone()).collect();
            let d = select(&train, start, &inner_opts, &quiet).ok()?;
            let (b, fb) = held_out(&test, &d.baseline, &scales);
            let (a, fa) = held_out(&test, &d.final_models, &scales);
            Some((idx, b, fb, a, fa, final_structure(&d).names()))
        })
        .collect();
    let mut before = vec![[None; 3]; runs.len()];
    let mut after = vec![[None; 3]; runs.len()];
    let (mut failed_b, mut failed_a) = (0, 0);
    let mut selections = Vec::new();
    for fold in per_fold {
        let (idx, b, fb, a, fa, names) = fold?;
        for (j, &i) in idx.iter().enumerate() {
            before[i] = b[j];
            after[i] = a[j];
        }
        failed_b += fb;
        failed_a += fa;
        selections.push(names);
    }
    let baseline_gap = Gap::of(&before, failed_b);
    let final_gap = Gap::of(&after, failed_a);
    let inner_gap = inner.report.final_stage.gap.combined;
    let inner_base = inner.report.baseline.gap.combined;
    Some(NestedOut {
        outer_folds: k,
        baseline_gap,
        final_gap,
        relative_drop: if baseline_gap.combined > 0.0 {
            1.0 - final_gap.combined / baseline_gap.combined
        } else {
            0.0
        },
        inner_gap,
        inner_relative_drop: if inner_base > 0.0 {
            1.0 - inner_gap / inner_base
        } else {
            0.0
        },
        selections,
    })
}

/// Leave one wheel out: the classical model and the final structure, each fitted on the other
/// wheels' runs (from the same starts as the selection), scored on the wheel left out.
pub(crate) fn leave_one_wheel_out(
    runs: &[RunData],
    start: &StateModels,
    opts: &Options,
    d: &Discovered,
) -> Option<WheelOut> {
    let mut wheels: Vec<&str> = runs.iter().map(|r| r.wheel_id.as_str()).collect();
    wheels.sort_unstable();
    wheels.dedup();
    if wheels.len() < 2 {
        return None;
    }
    let quiet = |_: Tick| {};
    let structure = final_structure(d);
    let noise = noise_of(d);
    let scales = soilbin_fit::Scales::of(runs);
    let base = classical(start);
    type WheelResult = (
        WheelGap,
        Vec<[Option<f64>; 3]>,
        usize,
        Vec<[Option<f64>; 3]>,
        usize,
    );
    let design = Design::of(runs.iter().map(|r| (&r.wheel, &r.point)));
    let per_wheel: Vec<Option<WheelResult>> = wheels
        .par_iter()
        .map(|&w| {
            let train: Vec<RunData> = runs.iter().filter(|r| r.wheel_id != w).cloned().collect();
            let test: Vec<RunData> = runs.iter().filter(|r| r.wheel_id == w).cloned().collect();
            let ctx = outer_ctx(&train, &base, opts, &quiet, noise);
            let b = fit_structure(&ctx, &train, &Structure::default(), &base).ok()?;
            let mut s = base.clone();
            for &id in &structure.effects {
                s = with_candidate(&s, Candidate::Effect(id), &design, 1.0).ok()?;
            }
            let a = fit_structure(&ctx, &train, &structure, &s).ok()?;
            let (rb, fb) = held_out(&test, &b, &scales);
            let (ra, fa) = held_out(&test, &a, &scales);
            Some((
                WheelGap {
                    wheel: w.to_string(),
                    baseline_gap: Gap::of(&rb, fb),
                    final_gap: Gap::of(&ra, fa),
                },
                rb,
                fb,
                ra,
                fa,
            ))
        })
        .collect();
    let per_wheel: Vec<WheelResult> = per_wheel.into_iter().collect::<Option<_>>()?;
    let (mut all_b, mut all_a, mut fb, mut fa) = (Vec::new(), Vec::new(), 0, 0);
    for (_, rb, b, ra, a) in &per_wheel {
        all_b.extend_from_slice(rb);
        all_a.extend_from_slice(ra);
        fb += b;
        fa += a;
    }
    let baseline_gap = Gap::of(&all_b, fb);
    let final_gap = Gap::of(&all_a, fa);
    let per_wheel: Vec<WheelGap> = per_wheel.into_iter().map(|w| w.0).collect();
    Some(WheelOut {
        relative_drop: if baseline_gap.combined > 0.0 {
            1.0 - final_gap.combined / baseline_gap.combined
        } else {
            0.0
        },
        wheels: per_wheel,
        baseline_gap,
        final_gap,
    })
}
