#!/usr/bin/env python3
"""The per-run coupling steps of the default study, checked (docs/validation.md, "Per-run steps").

Runs `studies/per_run_steps.toml` in-process (every case at its study step `_a`, half of it `_b`,
and a finer reference `_f` / `_c` where it has one) and prints, per case, the largest relative
metric error between the step and its half and between the step and the reference, with the
metric it is on (the error of tools/convergence.py: every reported number but frequencies,
windows and resolutions, fractions of time by their absolute difference).

Usage (from the repository root, after `cargo build --release`):
  python3 tools/per_run_steps.py --out out/per_run_steps [--jobs 2]
About 5 min on the idle 2-core machine; a re-run skips the runs that are there.
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from convergence import rel_errors  # noqa: E402


def worst(a, b):
    e = rel_errors(json.loads(a.read_text()), json.loads(b.read_text()))
    k = max(e, key=e.get)
    return f"{100 * e[k]:.2f} % ({k})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--jobs", default="2")
    ap.add_argument("--orchestrator", default="target/release/orchestrator")
    a = ap.parse_args()
    study = Path(__file__).resolve().parent.parent / "studies" / "per_run_steps.toml"
    subprocess.run([a.orchestrator, "study", str(study), "--in-process", "--jobs", a.jobs, "--out", str(a.out)], check=True)
    runs = a.out / "runs"
    cases = sorted({p.name[: -len("_a.metrics.json")] for p in runs.glob("*_a.metrics.json")})
    print("| case | step against half of it | step against the reference |")
    print("| --- | --- | --- |")
    for c in cases:
        m = lambda t: runs / f"{c}_{t}.metrics.json"  # noqa: E731
        ref = next((t for t in ("f", "c") if m(t).is_file()), None)
        print(f"| {c} | {worst(m('a'), m('b'))} | {worst(m('a'), m(ref)) if ref else '-'} |")


if __name__ == "__main__":
    main()
