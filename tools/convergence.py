#!/usr/bin/env python3
"""Coupling convergence matrix: scenario x damper x algorithm x step against a reference.

Runs `orchestrator run --in-process` (the same models and algorithm as the multi-process run,
bit-identical, tested) for every combination, compares every reported metric with a reference
run (Gauss-Seidel at --ref-step, 0.05 ms by default), and writes

  OUT/convergence.csv   one row per run: the largest relative metric error, the metric it is on,
                        the coupling monitor's largest energy residual and high-frequency
                        fraction and its verdict
  OUT/convergence.md    the same as a Markdown table (pasted into docs/validation.md)
  OUT/runs/*.json       every run's metrics JSON

Relative error of a metric: |m - m_ref| / max(|m_ref|, floor) with the floor 1e-3 of the
largest |m_ref| of the same metric family (so a near-zero force of one wheelset does not blow
up), over every number of the metrics JSON except frequencies, windows and resolutions. A
fraction of time (`fsd_bypass_open_fraction`, itself 0.001-0.03 on the track) is compared by its
absolute difference: 0.01 is 1 % of the time.

Usage (from the repository root, after `cargo build --release`):
  python3 tools/convergence.py --out out/convergence [--jobs 2] [--scenarios straight_low_conicity,...]
      [--dampers c200,c800,fsd] [--algorithms jacobi,gauss-seidel,interface-jacobian]
      [--steps 0.001,0.0005,0.0002,0.0001] [--ref-step 0.00005]
Re-running skips runs whose JSON exists (delete OUT to redo).
"""
import argparse
import concurrent.futures as cf
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

SKIP_KEYS = ("_hz", "_window_s", "resolution")


def flat(m, prefix=""):
    """The numbers of a metrics JSON as {name: value} (per-position, -wheelset and -frame values
    indexed from 0 in their order, as `yq_max[0]`; coupling and meta left out)."""
    out = {}
    for k, v in m.items():
        if k in ("coupling", "meta") or any(k.endswith(s) or s in k for s in SKIP_KEYS):
            continue
        if isinstance(v, dict):
            # An object keyed by position, wheelset or frame (files written before the keys: a list).
            v = list(v.values())
        if isinstance(v, list):
            for i, x in enumerate(v):
                out[f"{k}[{i}]"] = float(x)
        elif isinstance(v, (int, float)):
            out[k] = float(v)
    return out


def rel_errors(m, ref):
    a, b = flat(m), flat(ref)
    fam = {}
    for k, v in b.items():
        f = k.split("[")[0]
        fam[f] = max(fam.get(f, 0.0), abs(v))
    errs = {}
    for k, v in b.items():
        floor = 1e-3 * fam[k.split("[")[0]]
        if fam[k.split("[")[0]] == 0.0:
            continue  # e.g. FSD travel of a C-damper: 0 in both
        if "fraction" in k:
            errs[k] = abs(a.get(k, float("nan")) - v)
        else:
            errs[k] = abs(a.get(k, float("nan")) - v) / max(abs(v), floor)
    return errs


def run(binary, scenario, damper, alg, step, out_json):
    if out_json.exists():
        return json.loads(out_json.read_text())
    cmd = [binary, "run", f"scenarios/{scenario}.toml", "--in-process", "--damper", f"all={damper}",
           "--algorithm", alg, "--step", str(step), "--out", str(out_json.with_suffix(".mcap")),
           "--metrics", str(out_json)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0 or not out_json.exists():
        return {"error": (p.stderr.strip().splitlines() or ["?"])[-1]}
    try:
        os.remove(out_json.with_suffix(".mcap"))
    except OSError:
        pass
    return json.loads(out_json.read_text())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/convergence")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--bin", default="target/release/orchestrator")
    ap.add_argument("--scenarios", default="straight_low_conicity,straight_high_conicity,s_curve")
    ap.add_argument("--dampers", default="c200,c400,c600,c800,fsd,hydraulic")
    ap.add_argument("--algorithms", default="jacobi,gauss-seidel,interface-jacobian")
    ap.add_argument("--steps", default="0.001,0.0005,0.0002,0.0001")
    ap.add_argument("--ref-step", type=float, default=0.00005)
    ap.add_argument("--ref-algorithm", default="gauss-seidel")
    a = ap.parse_args()
    out = Path(a.out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    scen, damp, algs = a.scenarios.split(","), a.dampers.split(","), a.algorithms.split(",")
    steps = [float(s) for s in a.steps.split(",")]
    jobs = []
    for s in scen:
        for d in damp:
            jobs.append((s, d, a.ref_algorithm, a.ref_step))
            for al in algs:
                for st in steps:
                    jobs.append((s, d, al, st))
    results = {}
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        futs = {ex.submit(run, a.bin, s, d, al, st, out / "runs" / f"{s}.{d}.{al}.{st:g}.json"): (s, d, al, st) for (s, d, al, st) in jobs}
        for i, f in enumerate(cf.as_completed(futs), 1):
            results[futs[f]] = f.result()
            print(f"[{i}/{len(jobs)}] {' '.join(map(str, futs[f]))}", file=sys.stderr, flush=True)
    rows = []
    for s in scen:
        for d in damp:
            ref = results[(s, d, a.ref_algorithm, a.ref_step)]
            for al in algs:
                for st in steps:
                    m = results[(s, d, al, st)]
                    row = {"scenario": s, "damper": d, "algorithm": al, "step_ms": st * 1e3}
                    if "error" in m or "error" in ref:
                        row.update({"max_rel_error": "", "worst_metric": m.get("error", ref.get("error")), "energy_residual": "", "hf_fraction": "", "monitor": "failed"})
                    else:
                        e = rel_errors(m, ref)
                        worst = max(e, key=e.get)
                        c = m["coupling"]
                        row.update({
                            "max_rel_error": e[worst], "worst_metric": worst,
                            "energy_residual": max(c["energy_residual"].values()),
                            "hf_fraction": max(c["hf_fraction"].values()),
                            "monitor": "converged" if c["converged"] else "NOT converged",
                        })
                    rows.append(row)
    with open(out / "convergence.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(out / "convergence.md", "w") as f:
        f.write(f"Reference: {a.ref_algorithm} at {a.ref_step * 1e3:g} ms. Error: the largest relative error over every reported metric.\n\n")
        f.write("| scenario | damper | algorithm | step ms | max rel. error | worst metric | energy residual | HF fraction | monitor |\n|---|---|---|---:|---:|---|---:|---:|---|\n")
        for r in rows:
            fmt = lambda v, spec: (format(v, spec) if isinstance(v, float) else str(v))
            f.write(f"| {r['scenario']} | {r['damper']} | {r['algorithm']} | {r['step_ms']:g} | {fmt(r['max_rel_error'], '.2%')} | {r['worst_metric']} | {fmt(r['energy_residual'], '.2e')} | {fmt(r['hf_fraction'], '.3f')} | {r['monitor']} |\n")
    print(f"wrote {out / 'convergence.csv'} and {out / 'convergence.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
