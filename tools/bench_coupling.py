#!/usr/bin/env python3
"""Cost of converged coupling: wall time per simulated second, multi-process (four
damper processes, one vehicle process), for each algorithm at the step it needs for the 1 % rule
on a case (the steps come from docs/validation.md, convergence table). Runs alternate between the
configurations, --reps times; the median is reported with the range.

Usage (repository root, after `cargo build --release`; run it on an otherwise idle machine):
  python3 tools/bench_coupling.py [--reps 3] [--duration 6]
"""
import argparse
import os
import re
import statistics
import subprocess
import tempfile

# (case, scenario, damper, [(algorithm, step needed for <= 1 % on every metric)])
CASES = [
    ("straight low, C800", "straight_low_conicity", "c800", [("interface-jacobian", 0.001), ("jacobi", 0.0005), ("gauss-seidel", 0.0005)]),
    ("straight low, FSD", "straight_low_conicity", "fsd", [("interface-jacobian", 0.0001), ("jacobi", 0.0001), ("gauss-seidel", 0.0001)]),
    ("straight high, C200", "straight_high_conicity", "c200", [("interface-jacobian", 0.0002), ("jacobi", 0.0001), ("gauss-seidel", 0.0001)]),
    ("S-curve, FSD", "s_curve", "fsd", [("interface-jacobian", 0.0002), ("jacobi", 0.0002), ("gauss-seidel", 0.0002)]),
]


def once(binary, scenario, damper, alg, step, duration, out):
    p = subprocess.run([binary, "run", f"scenarios/{scenario}.toml", "--damper", f"all={damper}", "--algorithm", alg,
                        "--step", str(step), "--duration", str(duration), "--out", out], capture_output=True, text=True)
    m = re.search(r"simulated in ([0-9.]+) s wall", p.stderr)
    if p.returncode != 0 or not m:
        raise SystemExit(f"{scenario} {damper} {alg} {step}: {p.stderr.strip().splitlines()[-1:]}")
    return float(m.group(1)) / duration


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--bin", default="target/release/orchestrator")
    a = ap.parse_args()
    res = {}
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "run.mcap")
        for _ in range(a.reps):
            for case, sc, dm, algs in CASES:
                for alg, st in algs:
                    res.setdefault((case, alg, st), []).append(once(a.bin, sc, dm, alg, st, a.duration, out))
    print("| case | algorithm | step needed (1 % rule) | wall s per simulated s, median | range | vs interface-jacobian |")
    print("| --- | --- | ---: | ---: | --- | ---: |")
    for case, _, _, algs in CASES:
        base = statistics.median(res[(case, algs[0][0], algs[0][1])])
        for alg, st in algs:
            v = res[(case, alg, st)]
            print(f"| {case} | {alg} | {st * 1e3:g} ms | {statistics.median(v):.3f} | {min(v):.3f}–{max(v):.3f} | {statistics.median(v) / base:.2f} |")


if __name__ == "__main__":
    main()
