#!/usr/bin/env python3
"""Third-party check of an FMU exported by `orchestrator export-fmu`, with FMPy (PyPI).

1. `fmpy.validation.validate_fmu` on the file: every problem is printed, and any problem fails.
   Then the model description as FMPy reads it (`read_model_description`): every variable has a
   description, and every Real or Integer parameter a `min` and a `max` holding its start value.
2. `fmpy.simulate_fmu` (co-simulation, FMI 2.0 or 3.0 as the FMU declares; FMPy's own master loop) on a sine stroke
   x(t) = A sin(2 pi f t), v(t) = A 2 pi f cos(2 pi f t), given to FMPy as an input table sampled
   at the communication step, with `stroke_m`, `stroke_velocity_mps` and `force_n` recorded at
   every communication point.
3. The recorded rows are written to a CSV with every float in full precision (repr): `time_s`,
   `stroke_m`, `stroke_velocity_mps` (the inputs FMPy had set for the step that ended there) and
   `force_n`. The caller (tests/tests/e2e/fmi.rs) steps the native model on exactly these inputs
   and step sizes and compares.

Usage: fmu_check.py FILE.fmu OUT.csv [--amplitude-m A] [--frequency-hz F] [--step-s H]
                    [--duration-s T] [--start NAME=VALUE ...]
`--start` sets a parameter's start value for the simulation (`true`/`false` for a Boolean, a
number otherwise), e.g. `--start thermal.heating=false`.
Exit status 0 when valid and simulated, 1 on a validation problem or a failed simulation.
"""

import argparse
import math
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu


# FMPy's names of the numeric types: FMI 2.0's Real and Integer, FMI 3.0's Float64 and Int32.
NUMERIC = ("Real", "Integer", "Float64", "Int32")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu")
    ap.add_argument("out_csv")
    ap.add_argument("--amplitude-m", type=float, default=5e-3)
    ap.add_argument("--frequency-hz", type=float, default=2.0)
    ap.add_argument("--step-s", type=float, default=1e-4)
    ap.add_argument("--duration-s", type=float, default=0.5)
    ap.add_argument("--start", action="append", default=[], metavar="NAME=VALUE")
    a = ap.parse_args()
    start_values = {}
    for item in a.start:
        name, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--start {item!r}: expected NAME=VALUE")
        start_values[name] = {"true": True, "false": False}.get(value.lower(), None)
        if start_values[name] is None:
            start_values[name] = float(value)

    problems = validate_fmu(a.fmu)
    for p in problems:
        print(f"{a.fmu}: validation problem: {p}")
    if problems:
        return 1
    print(f"{a.fmu}: fmpy.validate_fmu: no problems")

    md = read_model_description(a.fmu)
    bad = []
    params = [v for v in md.modelVariables if v.causality == "parameter"]
    for v in md.modelVariables:
        if not (v.description or "").strip():
            bad.append(f"{v.name}: no description")
        if v.causality != "parameter" or v.type not in NUMERIC:
            continue
        if v.min is None or v.max is None:
            bad.append(f"{v.name}: min {v.min}, max {v.max}")
        elif not float(v.min) <= float(v.start) <= float(v.max):
            bad.append(f"{v.name}: start {v.start} outside [{v.min}, {v.max}]")
    for b in bad:
        print(f"{a.fmu}: model description: {b}")
    if bad:
        return 1
    numeric = sum(1 for v in params if v.type in NUMERIC)
    print(
        f"{a.fmu}: model description: {len(md.modelVariables)} variables described, "
        f"{numeric} of {len(params)} parameters numeric, each with min and max"
    )

    n = int(round(a.duration_s / a.step_s))
    t = np.arange(n + 1) * a.step_s
    w = 2.0 * math.pi * a.frequency_hz
    signals = np.zeros(n + 1, dtype=[("time", np.float64), ("stroke_m", np.float64), ("stroke_velocity_mps", np.float64)])
    signals["time"] = t
    signals["stroke_m"] = a.amplitude_m * np.sin(w * t)
    signals["stroke_velocity_mps"] = a.amplitude_m * w * np.cos(w * t)

    result = simulate_fmu(
        a.fmu,
        start_time=0.0,
        stop_time=t[-1],
        step_size=a.step_s,
        output_interval=a.step_s,
        input=signals,
        output=["stroke_m", "stroke_velocity_mps", "force_n"],
        start_values=start_values,
    )
    with open(a.out_csv, "w") as f:
        f.write("time_s,stroke_m,stroke_velocity_mps,force_n\n")
        for row in result:
            f.write(",".join(repr(float(row[k])) for k in ("time", "stroke_m", "stroke_velocity_mps", "force_n")) + "\n")
    print(f"{a.fmu}: fmpy.simulate_fmu: {len(result)} rows, |force| max {np.max(np.abs(result['force_n'])):.6g} N -> {a.out_csv}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
