#!/usr/bin/env python3
"""A Monte Carlo sweep: `mavswarm batch` flies missions/batch_gusts.toml
(three quads: take off, 20 m north, back, land) over gust strengths and
seeds, then this script summarises the runs per gust strength and plots
the worst tracking error and the energy of every run against it (PNG, with
matplotlib).

    python examples/monte_carlo.py --runs 16 --out mc/
    # writes mc/summary.csv (mavswarm batch) and mc/monte_carlo.png

The same seed gives the same table, byte for byte, whatever --jobs.
Prints one line per gust strength: `gust_std_mps runs completed
mean_err_m max_err_m mean_energy_j`, then the PNG's path.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEY = "env.gust_std_mps"


def find_mavswarm(explicit: str | None) -> str:
    if explicit:
        return explicit
    try:
        from mavswarm import find_binary
    except ImportError:  # running from the repository
        sys.path.insert(0, str(ROOT / "python"))
        from mavswarm import find_binary
    return find_binary()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default=str(ROOT / "missions" / "batch_gusts.toml"))
    p.add_argument("--runs", type=int, default=16, help="seeds per gust strength")
    p.add_argument("--seed", type=int, default=1, help="batch seed")
    p.add_argument("--gusts", default="0..3:4", help="gust_std_mps sweep FROM..TO:STEPS")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds per run")
    p.add_argument("--jobs", type=int, default=0, help="worker threads (0: one per core)")
    p.add_argument("--out", default="monte_carlo", help="output folder")
    p.add_argument("--binary", help="the mavswarm binary (default: MAVSWARM_BIN, the package's, PATH)")
    args = p.parse_args(argv)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cmd = [find_mavswarm(args.binary), "batch", args.scenario, "--runs", str(args.runs), "--seed", str(args.seed),
           "--sweep", f"{KEY}={args.gusts}", "--jobs", str(args.jobs), "--record", str(out),
           "--record-summary-only"]
    if args.duration is not None:
        cmd += ["--duration", str(args.duration)]
    subprocess.run(cmd, check=True)

    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    by_gust: dict[float, list[dict[str, str]]] = defaultdict(list)
    for r in rows:
        by_gust[float(r[KEY])].append(r)
    print("gust_std_mps runs completed mean_err_m max_err_m mean_energy_j")
    for g in sorted(by_gust):
        rs = by_gust[g]
        err = [float(r["worst_tracking_error_m"]) for r in rs]
        energy = [float(r["energy_j"]) for r in rs]
        done = sum(r["completed"] == "true" for r in rs)
        print(f"{g:.2f} {len(rs)} {done} {statistics.fmean(err):.4f} {max(err):.4f} {statistics.fmean(energy):.1f}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gusts = sorted(by_gust)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for ax, col, label in ((ax1, "worst_tracking_error_m", "worst tracking error, m"),
                           (ax2, "energy_j", "propulsion energy, J")):
        xs = [float(r[KEY]) for r in rows]
        ys = [float(r[col]) for r in rows]
        ax.scatter(xs, ys, s=12, alpha=0.5, label="runs")
        ax.plot(gusts, [statistics.fmean(float(r[col]) for r in by_gust[g]) for g in gusts], "o-", color="k",
                label="mean")
        ax.set_xlabel("gust standard deviation, m/s")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(f"{Path(args.scenario).name}: {len(rows)} runs, seed {args.seed}")
    png = out / "monte_carlo.png"
    fig.savefig(png, dpi=100)
    print(png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
