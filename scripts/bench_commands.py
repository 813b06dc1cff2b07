#!/usr/bin/env python3
"""Whole-command benchmark of `soilbin discover` (with its nested cross-validation) and
`soilbin fit --effects all --bootstrap 100` on the simulated 168-run campaign.

Usage: python3 scripts/bench_commands.py [--runs 3] [--campaign datasets/campaigns/full-168.toml]
                                         [--against OTHER_SOILBIN] [--only discover|fit]

Builds nothing: run `cargo build --release -p soilbin-cli` first (SOILBIN_BIN overrides the
binary). Simulates the campaign (seed 1) and ingests it into a temporary catalog, then times
each command `--runs` times: wall time, CPU time (user + system, from wait4) and peak RSS.
With `--against`, a second binary runs the same commands on the same catalog, alternating with
the first per repetition (so that both see the same machine: a shared host's speed drifts),
and the outputs of the two are compared byte for byte.
These are README rows 2 and 4 of the speed issue (targets: discover under 30 s wall,
fit --bootstrap 100 under 10 s wall, on 2 cores).
"""
import argparse
import filecmp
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

COMMANDS = {
    "discover": (["discover"], "discovery", 30.0),
    "fit": (["fit", "--effects", "all", "--bootstrap", "100"], "fit.json", 10.0),
}


def same_output(a, b):
    """Whether two outputs (a file, or a folder compared file by file) are byte-identical."""
    if a.is_file():
        return filecmp.cmp(a, b, shallow=False)
    cmp = filecmp.dircmp(a, b)
    names = sorted(set(cmp.left_list) | set(cmp.right_list))
    return all((a / n).is_file() and (b / n).is_file() and filecmp.cmp(a / n, b / n, shallow=False)
               for n in names)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--campaign", default=str(ROOT / "datasets" / "campaigns" / "full-168.toml"))
    ap.add_argument("--against", help="a second soilbin binary to time beside this one")
    ap.add_argument("--only", choices=sorted(COMMANDS), help="time one command only")
    args = ap.parse_args()
    bins = [BIN] + ([Path(args.against)] if args.against else [])
    for b in bins:
        if not b.exists():
            sys.exit(f"{b} does not exist: build first (cargo build --release -p soilbin-cli)")
    work = Path(tempfile.mkdtemp(prefix="soilbin-bench-"))
    try:
        batch, catalog = work / "batch", work / "catalog"
        subprocess.run([str(BIN), "simulate", "--config", args.campaign, "--out", str(batch), "--seed", "1"],
                       check=True, stdout=subprocess.DEVNULL)
        subprocess.run([str(BIN), "ingest", str(batch), "--catalog", str(catalog)],
                       check=True, stdout=subprocess.DEVNULL)
        files = sum(1 for p in batch.iterdir() if p.is_file())
        print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; "
              f"campaign {Path(args.campaign).name} ({files} files)")
        for name, (argv, out_name, target) in COMMANDS.items():
            if args.only and name != args.only:
                continue
            figures = {b: [] for b in bins}
            for i in range(args.runs):
                for k, b in enumerate(bins):
                    out = work / f"{name}-{k}-{i}" / out_name
                    out.parent.mkdir()
                    figures[b].append(timed([str(b), *argv, "--catalog", str(catalog), "--out", str(out)]))
            for k, b in enumerate(bins):
                wall = [f[0] for f in figures[b]]
                cpu = [f[1] for f in figures[b]]
                rss = [f[2] for f in figures[b]]
                verdict = "met" if statistics.median(wall) < target else "NOT met"
                print(f"{name:8} {b}: wall {min(wall):.2f}-{max(wall):.2f} s (median {statistics.median(wall):.2f}), "
                      f"CPU median {statistics.median(cpu):.1f} s, peak RSS {max(rss):.0f} MB; "
                      f"target {target:.0f} s wall {verdict}")
            if len(bins) == 2:
                a, b = (work / f"{name}-{k}-0" / out_name for k in range(2))
                print(f"{name:8} outputs of the two binaries byte-identical: {same_output(a, b)}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
