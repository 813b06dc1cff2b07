//! Ingest's accuracy requirement (README.md, "Ingest batches into a catalog") on simulated data whose truth is known: on the 168-run campaign
//! (all four effects on, sensor noise, spikes, dropouts, pre-roll, transient and lug oscillation as
//! the simulator's defaults, fitted on the laboratory's example files), the steady values that
//! ingest extracts must match the truth for at least 95 % of runs within 0.3 mm of sinkage, 3 % of
//! torque, 0.6 N of drawbar pull and 0.01 of slip. Two seeds, so one lucky draw cannot pass it.
//!
//! The spike filter must also remove what the simulator spiked and nothing else: per batch, the
//! spikes removed are within 5 % of the spiked samples in the truth, and no run has more than one
//! removed beyond its own spiked count. A few spikes cannot be seen, mostly those on a row that a
//! dropout removes whole (0.8 % of rows): 7 of 626 are missed with seed 1, 7 of 637 with seed 2.
//! A filter that takes sensor noise on ramps and lug oscillation for spikes overshoots fivefold
//! (3,345 removed for 626 with seed 1).

#![allow(clippy::unwrap_used)] // test helpers outside #[test] fns

use std::path::Path;

fn check_seed(seed: u64) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let campaign =
        soilbin_sim::Campaign::from_path(&root.join("datasets/campaigns/full-168.toml")).unwrap();
    let sim = soilbin_sim::simulate(&campaign, seed).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let batch_dir = dir.path().join("batch");
    sim.write(&batch_dir).unwrap();
    let batch = soilbin_ingest::read_batch(&batch_dir).unwrap();
    let truth = sim.truth();
    assert_eq!(batch.trials.len(), 168);
    assert_eq!(truth.runs.len(), 168);

    let mut within = 0;
    let mut misses = Vec::new();
    for t in &truth.runs {
        let row = batch
            .trials
            .iter()
            .find(|r| r.trial_id == t.trial_id)
            .unwrap();
        let dz = (row.sinkage_m.unwrap() - t.sinkage_m).abs();
        let dt = (row.torque_nm.unwrap() - t.torque_nm).abs() / t.torque_nm.abs();
        let dp = (row.drawbar_n.unwrap() - t.drawbar_n).abs();
        let ds = (row.slip.unwrap() - t.slip).abs();
        if dz <= 0.3e-3 && dt <= 0.03 && dp <= 0.6 && ds <= 0.01 {
            within += 1;
        } else {
            misses.push(format!(
                "{}: dz {dz:.2e} m, dT {:.1} %, dDP {dp:.2} N, ds {ds:.4}",
                t.trial_id,
                100.0 * dt
            ));
        }
    }
    assert!(
        within * 100 >= 95 * 168,
        "seed {seed}: only {within}/168 within tolerance: {misses:#?}"
    );

    // Spikes: truth counts spiked samples per channel, `spikes_removed` replaced samples per
    // channel, so the two count the same thing.
    let spiked: u64 = truth.runs.iter().map(|t| t.spikes).sum();
    let removed: u64 = batch.trials.iter().map(|r| r.spikes_removed).sum();
    assert!(spiked > 0, "seed {seed}: the campaign must spike");
    assert!(
        removed.abs_diff(spiked) * 100 <= 5 * spiked,
        "seed {seed}: {removed} spikes removed, {spiked} spiked (tolerance 5 %)"
    );
    let over: Vec<String> = truth
        .runs
        .iter()
        .filter_map(|t| {
            let row = batch.trials.iter().find(|r| r.trial_id == t.trial_id)?;
            (row.spikes_removed > t.spikes + 1).then(|| {
                format!(
                    "{}: {} removed, {} spiked",
                    t.trial_id, row.spikes_removed, t.spikes
                )
            })
        })
        .collect();
    assert!(
        over.is_empty(),
        "seed {seed}: noise removed as spikes: {over:#?}"
    );

    // Lug oscillation: the simulator adds A·cos(N·θ − φ) with A = 0.03·h in sinkage and
    // 0.085·T in torque (the campaign's defaults, read from it here), once the transient has
    // settled; ingest measures the first harmonic at N·θ over its steady window, so the two are
    // the same quantity. Sensor noise (σ 0.02 mm, 0.01 N·m) and the window's length leave the
    // median ratio within 15 % of 1; a check that only asked for a positive amplitude would pass
    // a filter that measured noise.
    let osc = &campaign.signal.lug_oscillation;
    let mut ratios_z = Vec::new();
    let mut ratios_t = Vec::new();
    for t in &truth.runs {
        let wheel = campaign.wheels.iter().find(|w| w.id == t.wheel).unwrap();
        let row = batch
            .trials
            .iter()
            .find(|r| r.trial_id == t.trial_id)
            .unwrap();
        if wheel.lug_count == 0 {
            assert!(row.lug_amplitude_sinkage_m.is_none(), "{}", t.trial_id);
            continue;
        }
        let a_z = osc.sinkage_per_lug_height * wheel.lug_height_m;
        let a_t = osc.torque_rel * t.torque_nm.abs();
        ratios_z.push(row.lug_amplitude_sinkage_m.unwrap() / a_z);
        ratios_t.push(row.lug_amplitude_torque_nm.unwrap() / a_t);
    }
    assert!(
        !ratios_z.is_empty(),
        "seed {seed}: the campaign must have lugged wheels"
    );
    for (what, mut r) in [("sinkage", ratios_z), ("torque", ratios_t)] {
        r.sort_by(f64::total_cmp);
        let median = r[r.len() / 2];
        assert!(
            (median - 1.0).abs() <= 0.15,
            "seed {seed}: median measured/true lug amplitude of {what} is {median:.3}"
        );
    }
}

#[test]
fn steady_values_match_the_truth_for_95_percent_of_runs() {
    for seed in [1, 2] {
        check_seed(seed);
    }
}
