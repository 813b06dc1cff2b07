#!/usr/bin/env python3
"""Whole-command predict benchmark, beside pure `solve_batch` of the same points.

Usage: python3 scripts/bench_predict.py [--runs 15] [--points 20000] [--keep DIR]

Builds nothing: run `cargo build --release -p soilbin-cli -p soilbin-workflow --bins --example bench_predict`
first. Writes a points file of smooth cylinders (r 0.15 m, b 0.11 m) on both soil states of
datasets/predict/lunar-model.json, loads 20-100 N x slips 0.02-0.7 (the solver benchmark's grid,
finer), then in one run of this script on one machine:
  - `soilbin predict --model M --points P --out PRED.csv`, the whole command, wall time and peak
    RSS (from wait4), median of --runs;
  - target/release/examples/bench_predict (or $SOILBIN_BENCH_PREDICT; $SOILBIN_BIN for the
    command): `predict::run` (the workflow function the command
    calls) and `solve_batch` of the same points, already resolved, in one process, alternating.
--keep DIR keeps the points file and PRED.csv there (to diff the output of two builds).
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchlib import timed

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(os.environ.get("SOILBIN_BIN", ROOT / "target" / "release" / "soilbin"))
EXAMPLE = Path(os.environ.get("SOILBIN_BENCH_PREDICT", ROOT / "target" / "release" / "examples" / "bench_predict"))
MODEL = ROOT / "datasets" / "predict" / "lunar-model.json"
HEADER = "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s"


def write_points(path, n):
    loads, slips = 200, max(1, n // 200)
    with open(path, "w") as f:
        f.write(HEADER + "\n")
        k = 0
        for i in range(loads):
            for j in range(slips):
                if k == n:
                    return
                state = "natural" if (i + j) % 2 == 0 else "loose"
                load = 20.0 + 80.0 * i / (loads - 1)
                slip = 0.02 + 0.68 * j / max(1, slips - 1)
                f.write(f"0.15,0.11,cylinder,0.15,0,0,{state},{load:.4f},{slip:.4f},20\n")
                k += 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--points", type=int, default=20000)
    ap.add_argument("--keep", default=None)
    args = ap.parse_args()
    for p in (BIN, EXAMPLE):
        if not p.exists():
            sys.exit(f"{p} missing: cargo build --release -p soilbin-cli -p soilbin-workflow --bins --example bench_predict")
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="soilbin-bench-predict-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        points = work / "points.csv"
        out = work / "PRED.csv"
        write_points(points, args.points)
        wall, cpu, rss = [], [], []
        for _ in range(args.runs):
            t, c, m = timed([str(BIN), "predict", "--model", str(MODEL), "--points", str(points), "--out", str(out)])
            wall.append(t)
            cpu.append(c)
            rss.append(m)
        # Peak RSS of the same command on a tenth of the points: what grows with the points.
        small = work / "points-small.csv"
        write_points(small, max(1, args.points // 10))
        _, _, rss_small = timed([str(BIN), "predict", "--model", str(MODEL), "--points", str(small),
                                 "--out", str(work / "PRED-small.csv")])
        inproc = subprocess.run([str(EXAMPLE), "--model", str(MODEL), "--points", str(points),
                                 "--reps", str(args.runs)], check=True, capture_output=True, text=True)
        mb = points.stat().st_size / 1e6
        print(f"machine: {os.cpu_count()} cores; points: {args.points} ({mb:.2f} MB), PRED.csv {out.stat().st_size / 1e6:.2f} MB")
        print(f"soilbin predict (whole command, median of {args.runs}): {statistics.median(wall):.4f} s wall, "
              f"{statistics.median(cpu):.4f} s CPU, peak RSS {max(rss):.1f} MB "
              f"({rss_small:.1f} MB with {max(1, args.points // 10)} points)")
        print(inproc.stdout, end="")
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
