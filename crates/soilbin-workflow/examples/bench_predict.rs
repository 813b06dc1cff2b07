//! Benchmark: `predict::run` (the whole workflow `soilbin predict` calls: read and resolve the
//! points, solve, format, write PRED.csv atomically) beside pure `solve_batch` of the same
//! points, already resolved, in one process, alternating, median of `--reps`; once replacing
//! the last PRED.csv and once into a file that does not exist yet.
//!
//!   cargo build --release -p soilbin-cli -p soilbin-workflow --bins --example bench_predict
//!   python3 scripts/bench_predict.py        (writes the 20,000 points, runs this and the binary)
//!
//! or by hand: `target/release/examples/bench_predict --model M --points P [--reps 15]`.
#![allow(clippy::unwrap_used, clippy::print_stdout, clippy::expect_used)]

use soilbin_model::{Job, solve_batch};
use soilbin_workflow::predict::{self, PointsSource, PredictSettings};
use std::path::PathBuf;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut model = None;
    let mut points = None;
    let mut reps = 15usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--model" => model = args.next().map(PathBuf::from),
            "--points" => points = args.next().map(PathBuf::from),
            "--reps" => reps = args.next().and_then(|r| r.parse().ok()).expect("--reps N"),
            _ => panic!("usage: bench_predict --model M --points P [--reps N]"),
        }
    }
    let (model, points) = (model.expect("--model"), points.expect("--points"));
    let dir = tempfile::tempdir().unwrap();
    let settings = PredictSettings {
        model: model.clone(),
        points: PointsSource::File(points.clone()),
        out: dir.path().join("PRED.csv"),
        level: 0.95,
        gravity_m_s2: None,
    };
    let (_, models) = soilbin_workflow::model_file::read_model(&model).unwrap();
    let (_, rows) = predict::read_points(&points, &models).unwrap();
    let jobs: Vec<Job> = rows
        .iter()
        .flat_map(|r| r.points())
        .map(|(state, wheel, point)| Job {
            model: models.get(*state).unwrap(),
            wheel: *wheel,
            point: *point,
        })
        .collect();
    // Warm-up: page cache, thread pool.
    predict::run(&settings).unwrap();
    solve_batch(&jobs);
    let (mut whole, mut solve, mut read) = (Vec::new(), Vec::new(), Vec::new());
    let mut fresh = Vec::new();
    for rep in 0..reps {
        let t = Instant::now();
        let (_, r) = predict::read_points(&points, &models).unwrap();
        read.push(t.elapsed().as_secs_f64());
        assert_eq!(r.iter().map(|r| r.len()).sum::<usize>(), jobs.len());
        let t = Instant::now();
        let r = predict::run(&settings).unwrap();
        whole.push(t.elapsed().as_secs_f64());
        assert_eq!(r.rows, jobs.len());
        let t = Instant::now();
        let s = solve_batch(&jobs);
        solve.push(t.elapsed().as_secs_f64());
        assert_eq!(s.len(), jobs.len());
        // Into a file that does not exist yet: replacing PRED.csv above also frees the old
        // file's blocks, which on this machine's ext4 (mounted with `discard`) takes 2-3 ms
        // for 3.9 MB, inside the rename.
        let new = PredictSettings {
            out: dir.path().join(format!("PRED-{rep}.csv")),
            ..settings.clone()
        };
        let t = Instant::now();
        predict::run(&new).unwrap();
        fresh.push(t.elapsed().as_secs_f64());
        std::fs::remove_file(&new.out).unwrap();
    }
    // Each rep's run beside the solve right after it: the median of those ratios follows a
    // machine whose speed drifts during the benchmark better than the ratio of the medians.
    let paired = median(whole.iter().zip(&solve).map(|(w, s)| w / s).collect());
    let paired_fresh = median(fresh.iter().zip(&solve).map(|(w, s)| w / s).collect());
    let (w, s, rd, f) = (median(whole), median(solve), median(read), median(fresh));
    println!(
        "points: {}; threads: {}; median of {reps}, alternating",
        jobs.len(),
        rayon::current_num_threads()
    );
    println!("predict::run (read, resolve, solve, format, write): {w:.4} s");
    println!("solve_batch of the same points:                     {s:.4} s");
    println!("predict::read_points alone (read, resolve):         {rd:.4} s");
    println!("predict::run into a new file (no old file freed): {f:.4} s");
    println!(
        "ratio predict / solve_batch: {:.2} (median of the reps' ratios {paired:.2})",
        w / s
    );
    println!(
        "ratio into a new file:       {:.2} (median of the reps' ratios {paired_fresh:.2})",
        f / s
    );
}
