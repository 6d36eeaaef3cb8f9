#!/usr/bin/env python3
"""One-at-a-time sensitivity of the straight-track results to the assumed parameters.

Reads the runs of `studies/sensitivity.toml` (`<case>_base`, `<case>_<parameter>_lo|hi`) from a
study directory and prints, per parameter and case, the relative change of the ride index W, the
carbody lateral acceleration rms and the frame lateral acceleration maximum against the case's
base run, with the realisation spread beside it: the half-width of the 95 % interval of the mean
and the standard deviation over the five realisations of the default study's straight.csv
(`--spread`), as % of the mean.

Usage (from the repository root, after `cargo build --release`):
  target/release/orchestrator study studies/sensitivity.toml --in-process --jobs 2 --out out/sensitivity
  python3 tools/sensitivity.py out/sensitivity --spread out/study/straight.csv
"""
import argparse
import csv
import json
import math
import re
from pathlib import Path

def dict_or_list(v):
    """The values of a per-frame, per-wheelset or per-position metric, in order."""
    return list(v.values()) if isinstance(v, dict) else v


METRICS = [
    ("W", lambda m: m["ride_index_lateral"], "ride_index_lateral"),
    ("rms", lambda m: m["carbody_lateral_accel_rms_mps2"], "carbody_lateral_accel_rms_mps2"),
    # Per frame: an object keyed by frame (a bare list in files written before the keys).
    ("frame", lambda m: max(dict_or_list(m["frame_lateral_accel_max_mps2"])), "frame_lateral_accel_max_mps2"),
]
CASES = {"c800_low": ("c800", 0.04), "c800_high": ("c800", 0.7), "fsd_low": ("fsd", 0.04), "fsd_high": ("fsd", 0.7)}
# t(0.975, 4): the study's five realisations.
T4 = 2.7764


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", type=Path)
    ap.add_argument("--spread", type=Path, help="the default study's straight.csv")
    ap.add_argument("--toml", type=Path, default=Path(__file__).resolve().parent.parent / "studies" / "sensitivity.toml")
    a = ap.parse_args()
    runs = a.study / "runs"
    metric = lambda name: json.loads((runs / f"{name}.metrics.json").read_text())  # noqa: E731
    # The parameters, their ranges in words, from the study file's comments.
    comments, order = {}, []
    last = None
    for line in a.toml.read_text().splitlines():
        if line.startswith("# ") and not line.startswith("# One-at") and "orchestrator study" not in line:
            last = line[2:]
        m = re.match(r'name = "(c800|fsd)_(low|high)_(.+)_(lo|hi)"', line)
        if m and last:
            key = m.group(3)
            if key not in comments:
                comments[key] = last
                order.append(key)
    spread = {}
    if a.spread:
        for r in csv.DictReader(a.spread.open()):
            for label, _, col in METRICS:
                mean, ci = float(r[col]), float(r[col + "_ci95"])
                n = int(r["realisations"])
                sd = ci / T4 * math.sqrt(n) if n == 5 else float("nan")
                spread[(r["damper"], float(r["conicity"]), label)] = (100 * ci / mean, 100 * sd / mean)
    print("| parameter (range) | case | ΔW lo / hi (%) | Δ carbody rms lo / hi (%) | Δ frame max lo / hi (%) |")
    print("| --- | --- | --- | --- | --- |")
    for case, (damper, cone) in CASES.items():
        if not (runs / f"{case}_base.metrics.json").is_file():
            continue
        cells = []
        for label, _, _ in METRICS:
            s = spread.get((damper, cone, label))
            cells.append("± {:.1f} (sd {:.1f})".format(*s) if s else "-")
        print(f"| realisations: 95 % interval of the mean (sd), % | {damper} λe {cone} | " + " | ".join(cells) + " |")
    for key in order:
        for case, (damper, cone) in CASES.items():
            lo, hi = runs / f"{case}_{key}_lo.metrics.json", runs / f"{case}_{key}_hi.metrics.json"
            if not lo.is_file():
                continue
            base = metric(f"{case}_base")
            ml, mh = metric(f"{case}_{key}_lo"), metric(f"{case}_{key}_hi")
            cells = []
            for _, f, _ in METRICS:
                b = f(base)
                cells.append(f"{100 * (f(ml) - b) / b:+.1f} / {100 * (f(mh) - b) / b:+.1f}")
            print(f"| {comments[key]} | {damper} λe {cone} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
