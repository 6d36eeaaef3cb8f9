"""Design sweeps: a sweep file (TOML) over any numeric damper parameter — a full grid, or a Latin
hypercube with a seed — evaluated on a set of scenarios, written as a study file (one run per
design and scenario, the parameters as ``damper_params``) and ``designs.csv``.

    python -m yawdamp_dask.sweep SWEEP.toml --study OUT/study.toml

The sweep file::

    [sweep]
    method = "lhs"          # "grid" or "lhs"
    samples = 32            # lhs only: number of designs
    seed = 1                # lhs only
    damper = "fsd"          # the damper model at every position
    duration_s = 20.0       # optional, every run

    [[scenarios]]           # each design runs on each scenario
    name = "low"            # short name, part of the run names
    scenario = "straight_low_conicity"   # embedded name or TOML path relative to the study file
    wheel_rail = "low"      # optional, as in a study

    [parameters.h_c]        # a design variable; `paths` are set to the same value
    paths = ["fsd_rebound.boss_height_m", "fsd_compression.boss_height_m"]
    min = 0.0006            # in the parameters' own unit (here m)
    max = 0.0026
    levels = 3              # grid only: values min..max, evenly spaced
    factors = [1.0, 1.0]    # optional, one per path: path i is set to value × factors[i]
                            # (e.g. the compression valve's fixed ratio to the rebound one)

    [[references]]          # optional: runs beside the designs, each on every scenario
    name = "ref_fsd"        # part of the run names (ref_fsd_low, …)
    damper = "fsd"          # its damper model at every position, its own default parameters

The runs are named ``d000_low`` … and ``ref_fsd_low`` …; ``designs.csv`` beside the study has one
row per design with its variables' values (the values before `factors`). The objectives, Pareto
front and sensitivity analysis of a finished sweep: ``python -m yawdamp_dask.design``.
"""

from __future__ import annotations

import argparse
import itertools
import random
import sys
import tomllib
from pathlib import Path

NAME_OK = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.")


class SweepError(ValueError):
    """A bad sweep file: the message names the field and the value."""


def _grid(params: dict) -> list[dict]:
    axes = []
    for name, p in params.items():
        n = p.get("levels")
        if not isinstance(n, int) or n < 1:
            raise SweepError(f"parameters.{name}.levels = {n!r}: a grid needs an integer >= 1")
        axes.append([p["min"]] if n == 1 else [p["min"] + (p["max"] - p["min"]) * i / (n - 1) for i in range(n)])
    return [dict(zip(params, values)) for values in itertools.product(*axes)]


def _lhs(params: dict, samples: int, seed: int) -> list[dict]:
    """Latin hypercube: each variable's range cut into `samples` equal strata, one point drawn
    uniformly in each, the strata of each variable in an independent random order."""
    rng = random.Random(seed)
    columns = {}
    for name, p in params.items():
        strata = list(range(samples))
        rng.shuffle(strata)
        columns[name] = [p["min"] + (p["max"] - p["min"]) * (s + rng.random()) / samples for s in strata]
    return [{name: columns[name][i] for name in params} for i in range(samples)]


def designs(sweep: dict) -> list[dict]:
    """The design points of a parsed sweep file (a list of {variable: value})."""
    s = sweep.get("sweep", {})
    params = sweep.get("parameters", {})
    if not params:
        raise SweepError("[parameters]: no design variable")
    for name, p in params.items():
        for f in ("min", "max"):
            if not isinstance(p.get(f), (int, float)):
                raise SweepError(f"parameters.{name}.{f} = {p.get(f)!r}: must be a number")
        if not p["min"] <= p["max"]:
            raise SweepError(f"parameters.{name}: min = {p['min']} > max = {p['max']}")
        if not p.get("paths") or not all(isinstance(x, str) and x for x in p["paths"]):
            raise SweepError(f"parameters.{name}.paths = {p.get('paths')!r}: a list of damper parameter paths")
        f = p.get("factors")
        if f is not None and (not isinstance(f, list) or len(f) != len(p["paths"]) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0 for x in f)):
            raise SweepError(f"parameters.{name}.factors = {f!r}: one positive number per path ({len(p['paths'])})")
    method = s.get("method")
    if method == "grid":
        return _grid(params)
    if method == "lhs":
        n, seed = s.get("samples"), s.get("seed")
        if not isinstance(n, int) or n < 1:
            raise SweepError(f"sweep.samples = {n!r}: an integer >= 1")
        if not isinstance(seed, int):
            raise SweepError(f"sweep.seed = {seed!r}: an integer (the same seed gives the same designs)")
        return _lhs(params, n, seed)
    raise SweepError(f"sweep.method = {method!r}: \"grid\" or \"lhs\"")


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def study_toml(sweep: dict, points: list[dict]) -> str:
    """The study file of the sweep: one run per design and scenario."""
    s = sweep.get("sweep", {})
    scenarios = sweep.get("scenarios", [])
    if not scenarios:
        raise SweepError("[[scenarios]]: none")
    for i, sc in enumerate(scenarios):
        if not sc.get("name") or not set(sc["name"]) <= NAME_OK or not sc.get("scenario"):
            raise SweepError(f"scenarios[{i}]: needs `name` (A-Z a-z 0-9 - _ .) and `scenario`")
    params = sweep["parameters"]
    out = ["# Generated by python -m yawdamp_dask.sweep: one run per design and scenario.", "[study]", "bench = false", ""]
    for d, point in enumerate(points):
        for sc in scenarios:
            out += ["[[runs]]", f"name = \"d{d:03d}_{sc['name']}\"", f"scenario = {_toml_str(sc['scenario'])}"]
            if s.get("damper"):
                out.append(f"damper = {_toml_str(s['damper'])}")
            if sc.get("wheel_rail"):
                out.append(f"wheel_rail = {_toml_str(sc['wheel_rail'])}")
            if s.get("duration_s") is not None:
                out.append(f"duration_s = {float(s['duration_s'])!r}")
            pairs = [f"{_toml_str(path)} = {_set_value(params[name], i, point[name])!r}" for name in params for i, path in enumerate(params[name]["paths"])]
            out += ["damper_params = { " + ", ".join(pairs) + " }", ""]
    refs = sweep.get("references", [])
    for i, ref in enumerate(refs):
        if not ref.get("name") or not set(ref["name"]) <= NAME_OK or not ref.get("damper"):
            raise SweepError(f"references[{i}]: needs `name` (A-Z a-z 0-9 - _ .) and `damper`")
    for ref in refs:
        for sc in scenarios:
            out += ["[[runs]]", f"name = \"{ref['name']}_{sc['name']}\"", f"scenario = {_toml_str(sc['scenario'])}", f"damper = {_toml_str(ref['damper'])}"]
            if sc.get("wheel_rail"):
                out.append(f"wheel_rail = {_toml_str(sc['wheel_rail'])}")
            if s.get("duration_s") is not None:
                out.append(f"duration_s = {float(s['duration_s'])!r}")
            out.append("")
    return "\n".join(out)


def _set_value(param: dict, i: int, value: float) -> float:
    """The value written for path `i` of a design variable: the design value × its factor."""
    f = param.get("factors")
    return float(value) if f is None else float(value) * float(f[i])


def designs_csv(sweep: dict, points: list[dict]) -> str:
    names = list(sweep["parameters"])
    rows = ["design," + ",".join(names)] + [f"d{d:03d}," + ",".join(repr(float(p[n])) for n in names) for d, p in enumerate(points)]
    return "\n".join(rows) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m yawdamp_dask.sweep", description="Write the study file (and designs.csv) of a design sweep.")
    ap.add_argument("sweep", help="the sweep file (TOML)")
    ap.add_argument("--study", required=True, help="the study file to write; designs.csv goes beside it")
    a = ap.parse_args(argv)
    try:
        with open(a.sweep, "rb") as f:
            sweep = tomllib.load(f)
        points = designs(sweep)
        text = study_toml(sweep, points)
    except (OSError, tomllib.TOMLDecodeError, SweepError) as e:
        print(f"error: {a.sweep}: {e}", file=sys.stderr)
        return 2
    out = Path(a.study)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    (out.parent / "designs.csv").write_text(designs_csv(sweep, points), encoding="utf-8")
    print(f"{len(points)} designs x {len(sweep['scenarios'])} scenarios = {len(points) * len(sweep['scenarios'])} runs -> {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
