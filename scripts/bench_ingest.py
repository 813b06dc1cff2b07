#!/usr/bin/env python3
"""Whole-command ingest benchmark, side by side with pandas merely reading the same logs.

Usage: python3 scripts/bench_ingest.py [--runs 7] [--campaign datasets/campaigns/full-168.toml]

Builds nothing: run `cargo build --release` first. Simulates the campaign into a temporary folder,
then, in one run of this script on one machine, alternating one of each per repetition:
  - `soilbin ingest BATCH --catalog NEW` (parse, normalize, steady state, hashing, catalog commit),
    each repetition into a fresh catalog, wall time and peak RSS (from wait4);
  - pandas' C parser reading every trial log of the same batch (read_csv, nothing else).
pandas is installed into a private virtualenv under target/ if it is not importable (not in CI).
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchlib import timed

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(os.environ.get("SOILBIN_BIN", ROOT / "target" / "release" / "soilbin"))


def pandas_python():
    try:
        import pandas  # noqa: F401
        return sys.executable
    except ImportError:
        venv = ROOT / "target" / "bench-venv"
        py = venv / "bin" / "python"
        if not py.exists():
            subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
            subprocess.run([str(py), "-m", "pip", "install", "-q", "pandas"], check=True)
        return str(py)


PANDAS_READ = r"""
import sys, time, glob, os
import pandas as pd
batch = sys.argv[1]
files = [f for f in sorted(os.listdir(batch)) if f.endswith('.txt') or f.endswith('.csv')]
t = time.perf_counter()
rows = 0
for f in files:
    p = os.path.join(batch, f)
    if f.endswith('.txt'):
        df = pd.read_csv(p, comment='#', encoding='utf-8-sig')
    else:
        df = pd.read_csv(p)
    rows += len(df)
print(time.perf_counter() - t, rows)
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--campaign", default=str(ROOT / "datasets" / "campaigns" / "full-168.toml"))
    args = ap.parse_args()
    if not BIN.exists():
        sys.exit("build first: cargo build --release")
    work = Path(tempfile.mkdtemp(prefix="soilbin-bench-"))
    try:
        batch = work / "batch"
        subprocess.run([str(BIN), "simulate", "--config", args.campaign, "--out", str(batch), "--seed", "1"],
                       check=True, stdout=subprocess.DEVNULL)
        logs = [p for p in batch.iterdir() if p.suffix in (".txt", ".csv")]
        mb = sum(p.stat().st_size for p in logs) / 1e6
        py = pandas_python()
        # Alternating, so that both see the same machine: on a shared host its speed drifts
        # by 30 % within minutes, and seven of one then seven of the other measured the drift.
        ingest, rss, pandas = [], [], []
        for i in range(args.runs):
            cat = work / f"catalog-{i}"
            t, _, m = timed([str(BIN), "ingest", str(batch), "--catalog", str(cat)])
            ingest.append(t)
            rss.append(m)
            shutil.rmtree(cat)
            out = subprocess.run([py, "-c", PANDAS_READ, str(batch)], check=True, capture_output=True, text=True)
            pandas.append(float(out.stdout.split()[0]))
        ti, tp = statistics.median(ingest), statistics.median(pandas)
        print(f"machine: {os.cpu_count()} cores; batch: {len(logs)} logs, {mb:.1f} MB")
        print(f"soilbin ingest (whole command, median of {args.runs}): {ti:.3f} s = {mb / ti:.0f} MB/s, peak RSS {max(rss):.0f} MB")
        print(f"pandas read_csv only (median of {args.runs}):          {tp:.3f} s = {mb / tp:.0f} MB/s")
        print(f"ratio ingest / pandas-read: {ti / tp:.2f}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
