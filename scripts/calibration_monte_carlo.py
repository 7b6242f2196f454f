#!/usr/bin/env python3
"""Monte Carlo check of the calibration's standard deviations on a scenario (default: built-in).

Runs `alscal demo --seed N` for each seed (the same survey, another realisation of every random
error and of the scene), reads each run's demo.json (estimate, truth, σ per parameter) and prints,
per parameter, the RMS of (estimate − truth)/σ over the seeds (about 1 if σ is honest), the largest
|ratio|, and how often the demo's acceptance tolerance was met (docs/calibration.md, *The default
scenario*).

usage: calibration_monte_carlo.py ALSCAL FIRST_SEED LAST_SEED [--scenario FILE] [--output DIR]

Standard library only. About 20 s per seed on the default scenario (2 cores).
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from collections import defaultdict


def short(name):
    """The parameter a combined name starts with (boresight.roll-scan_angle_offset-… → boresight.roll)."""
    for sep in "+-":
        name = name.split(sep)[0]
    return name


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("alscal")
    ap.add_argument("first", type=int)
    ap.add_argument("last", type=int)
    ap.add_argument("--scenario")
    ap.add_argument("--output")
    a = ap.parse_args()
    out = a.output or tempfile.mkdtemp(prefix="alscal-mc-")
    ratios = defaultdict(list)
    tolerance = defaultdict(lambda: [0, 0])
    failed_runs = 0
    for seed in range(a.first, a.last + 1):
        d = os.path.join(out, f"s{seed}")
        cmd = [a.alscal, "demo", "--quiet", "--seed", str(seed), "--output", d]
        if a.scenario:
            cmd += ["--scenario", a.scenario]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"seed {seed}: alscal demo failed:\n{r.stderr}")
        with open(os.path.join(d, "demo.json")) as f:
            demo = json.load(f)
        failed_runs += bool(demo["failed"])
        for e in demo["estimates"]:
            k = short(e["name"])
            ratios[k].append(e["deviation_sigmas"])
            if e["tolerance"] is not None:
                tolerance[k][0] += abs(e["estimate"] - e["truth"]) <= e["tolerance"]
                tolerance[k][1] += 1
        print(f"seed {seed}: failed {demo['failed'] or 'nothing'}", flush=True)
    n = a.last - a.first + 1
    print(f"\n{n} seeds, {failed_runs} with an acceptance check failed; outputs in {out}")
    print(f"{'parameter':40} {'n':>3} {'RMS (est−truth)/σ':>18} {'max |·|':>8}  tolerance met")
    for k, v in ratios.items():
        rms = math.sqrt(sum(x * x for x in v) / len(v))
        t = tolerance.get(k)
        met = f"{t[0]}/{t[1]}" if t else "-"
        print(f"{k:40} {len(v):3d} {rms:18.2f} {max(abs(x) for x in v):8.2f}  {met}")


if __name__ == "__main__":
    main()
