"""Objectives, Pareto front and global sensitivity of a finished design sweep.

    python -m yawdamp_dask.design OUT_DIR [--sweep SWEEP.toml] [--figures DIR]

OUT_DIR is a finished study of a sweep (``python -m yawdamp_dask.sweep SWEEP.toml --study
OUT_DIR/study.toml``, then ``orchestrator study`` or ``python -m yawdamp_dask``): it holds
``designs.csv`` and ``runs/<design>_<scenario>.metrics.json``. Written into OUT_DIR:

``objectives.csv``
    one row per design (``d000`` …) and per reference run (``ref_fsd``, ``c200`` …: ``kind`` =
    ``reference``), the design variables, then per scenario ``<sc>_<objective>``:

    ===================================  =====================================================
    ``<sc>_ride_index_w_1``              lateral Sperling ride index W_z (dimensionless, "1")
    ``<sc>_frame_lateral_accel_max_mps2`` largest bogie-frame lateral acceleration, both frames
    ``<sc>_wheelset_lateral_force_max_kn`` largest wheelset lateral force, wheelsets 1-4
    ``<sc>_yq_max_1``                    largest Y/Q (2 m sliding mean), wheelsets 1-4
    ``<sc>_fsd_bypass_open_fraction_max_1`` FSD bypass open time fraction, largest of the 4
    ``<sc>_coupling_converged``          the coupling monitor's verdict (True/False)
    ===================================  =====================================================

    The metrics are the run's own ``.metrics.json`` (the ``/metrics`` the vehicle process
    computed, the ones ``orchestrator study --collect`` tabulates); the maxima over frames and
    wheelsets are taken here, as the study's tables take the frame maximum. A missing run is an
    empty cell.
``pareto_front.csv``, ``pareto_front_3obj.csv``
    the non-dominated FSD settings (the designs and ``ref_fsd``) of the objectives in
    ``PARETO_2D`` / ``PARETO_3D``, every objective minimised, sorted by the first one.
``sensitivity.csv``
    per objective and design variable: SALib's RBD-FAST first-order index (with its bootstrap
    95 % half-width) and PAWN index, both given-data estimators valid on any sample of
    independent inputs, so on the Latin hypercube of the sweep itself (Morris would need its
    own trajectories, Saltelli-Sobol' its own N·(2k+2) sample), and the Spearman rank
    correlation for the direction (``sensitivity``). SALib's delta was tried and dropped: at
    N = 32 its bootstrap gave values above its range [0, 1] on the bimodal outputs.
``pareto_*.png``, ``hc_effect.png``
    the fronts with the reference FSD, C200 and C800 marked, and the objectives of the
    contradiction against h_c (into ``--figures``, default OUT_DIR).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import tomllib
from pathlib import Path

# The objectives, per scenario: (column suffix, metrics JSON field, reduction, scale).
OBJECTIVES = [
    ("ride_index_w_1", "ride_index_lateral", None, 1.0),
    ("frame_lateral_accel_max_mps2", "frame_lateral_accel_max_mps2", max, 1.0),
    ("wheelset_lateral_force_max_kn", "wheelset_lateral_force_max_n", max, 1e-3),
    ("yq_max_1", "yq_max", max, 1.0),
]
# Beside them, the FSD valve's activity that explains them (not an objective): the largest
# fraction of the run any of the four FSD dampers had its bypass open (0 for Maxwell dampers).
DIAGNOSTICS = [("fsd_bypass_open_fraction_max_1", "fsd_bypass_open_fraction", max, 1.0)]

# The competing objectives of the reference's open contradiction: ride comfort on the
# low-conicity track (λe 0.04) against bogie stability, the frame's lateral acceleration at
# high conicity (λe 0.70, the hunting case). The reference: a larger h_c helps the second and
# hurts the first.
PARETO_2D = ["low_ride_index_w_1", "high_frame_lateral_accel_max_mps2"]
# … and the curving load: the largest wheelset lateral force on the S-curve (the FSD damper's
# purpose is a low force in slow curving, where a conventional yaw damper resists the bogie).
PARETO_3D = PARETO_2D + ["s_wheelset_lateral_force_max_kn"]


class DesignError(ValueError):
    """A study directory that cannot be analysed: the message names the file."""


def pareto_mask(points: list[list[float]]) -> list[bool]:
    """True for each point not dominated by another, every coordinate minimised. A point
    dominates another when it is no worse in every coordinate and better in one; points with a
    NaN coordinate are never on the front and dominate nothing; equal points are both kept."""
    ok = [all(not math.isnan(v) for v in p) for p in points]
    out = []
    for i, p in enumerate(points):
        if not ok[i]:
            out.append(False)
            continue
        dominated = any(
            ok[j] and j != i and all(q[k] <= p[k] for k in range(len(p))) and any(q[k] < p[k] for k in range(len(p)))
            for j, q in enumerate(points)
        )
        out.append(not dominated)
    return out


def run_objectives(metrics: dict) -> dict:
    """The objectives of one run's metrics JSON (column suffix → value)."""
    out = {}
    for col, field, reduce, scale in OBJECTIVES + DIAGNOSTICS:
        v = metrics.get(field)
        if v is None:
            raise DesignError(f"metrics field {field!r} missing")
        if isinstance(v, dict):
            # Per wheelset, frame or damper position: an object keyed by name (files written
            # before the keys hold a bare list).
            v = list(v.values())
        out[col] = (reduce(v) if reduce else v) * scale
    out["coupling_converged"] = bool(metrics.get("coupling", {}).get("converged", False))
    return out


def split_name(name: str, scenarios: list[str]) -> tuple[str, str] | None:
    """(design or reference, scenario) of a run name ``<design>_<scenario>``: the longest
    scenario name that ends it."""
    for sc in sorted(scenarios, key=len, reverse=True):
        if name.endswith("_" + sc) and len(name) > len(sc) + 1:
            return name[: -len(sc) - 1], sc
    return None


def read_designs(path: Path) -> tuple[list[str], dict[str, dict[str, float]]]:
    """designs.csv: (variable names, design → {variable: value})."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise DesignError(f"{path}: {e}") from e
    if not rows or rows[0][0] != "design":
        raise DesignError(f"{path}: first column must be `design`")
    names = rows[0][1:]
    return names, {r[0]: {n: float(x) for n, x in zip(names, r[1:])} for r in rows[1:] if r}


def objectives_table(variables: list[str], designs: dict, references: list[str], scenarios: list[str], runs: dict) -> tuple[list[str], list[dict]]:
    """(header, rows) of the objectives table. `runs` maps (design or reference, scenario) to
    that run's objectives (``run_objectives``)."""
    header = ["design", "kind"] + variables + [f"{sc}_{c}" for sc in scenarios for c in [o[0] for o in OBJECTIVES + DIAGNOSTICS] + ["coupling_converged"]]
    rows = []
    for kind, names in (("design", list(designs)), ("reference", references)):
        for d in names:
            row = {"design": d, "kind": kind}
            row.update(designs.get(d, {}))
            for sc in scenarios:
                for c, v in runs.get((d, sc), {}).items():
                    row[f"{sc}_{c}"] = v
            rows.append(row)
    return header, rows


def write_csv(path: Path, header: list[str], rows: list[dict]) -> None:
    def cell(v):
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return ""
        if isinstance(v, bool):
            return "True" if v else "False"
        return repr(v) if isinstance(v, float) else str(v)

    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        for r in rows:
            w.writerow([cell(r.get(h)) for h in header])


def front_rows(rows: list[dict], objectives: list[str], members: set[str]) -> list[dict]:
    """The rows of `members` (FSD settings) on the Pareto front of `objectives`, sorted by the
    first objective."""
    cand = [r for r in rows if r["design"] in members]
    pts = [[float(r.get(o, math.nan)) for o in objectives] for r in cand]
    front = [r for r, on in zip(cand, pareto_mask(pts)) if on]
    return sorted(front, key=lambda r: r[objectives[0]])


def sensitivity(variables: list[str], bounds: list[tuple[float, float]], x: list[list[float]], outputs: dict[str, list[float]], seed: int = 1) -> list[dict]:
    """Given-data sensitivity of each output to each variable, on the sample itself (valid for
    any sample of independent inputs, so for the sweep's Latin hypercube):

    * ``rbd_fast_s1`` ± ``rbd_fast_s1_conf``: SALib's RBD-FAST first-order index (the share of
      the output variance explained by the variable alone) with its bootstrap 95 % half-width;
      M = 4 harmonics (with 32 points the spectrum has 16 frequencies, a larger M counts noise);
    * ``pawn_median``: SALib's PAWN index (median over S = 4 conditioning slices, 8 points each
      at N = 32, of the Kolmogorov-Smirnov distance between the conditional and the
      unconditional output distribution; 0 = no influence, 1 = the largest) — moment-free, so
      not thrown by a bimodal output (a design hunts or it does not), documented as robust at
      small N for ranking and screening;
    * ``spearman_rho`` (scipy): the rank correlation, the *direction* of the effect (the
      indices above have none), with its two-sided p-value ``spearman_p``.
    """
    import contextlib
    import io

    import numpy as np
    from SALib.analyze import pawn, rbd_fast
    from scipy.stats import spearmanr

    problem = {"num_vars": len(variables), "names": list(variables), "bounds": [list(b) for b in bounds]}
    X = np.asarray(x, dtype=float)
    rows = []
    for name, y in outputs.items():
        Y = np.asarray(y, dtype=float)
        keep = ~np.isnan(Y)
        if keep.sum() < 8 or np.ptp(Y[keep]) == 0.0:
            continue
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            r = rbd_fast.analyze(problem, X[keep], Y[keep], M=4, seed=seed)
            p = pawn.analyze(problem, X[keep], Y[keep], S=4, seed=seed)
        for i, v in enumerate(variables):
            rho, pval = spearmanr(X[keep][:, i], Y[keep])
            rows.append(
                {
                    "objective": name,
                    "parameter": v,
                    "n": int(keep.sum()),
                    "rbd_fast_s1": float(r["S1"][i]),
                    "rbd_fast_s1_conf": float(r["S1_conf"][i]),
                    "pawn_median": float(p["median"][i]),
                    "spearman_rho": float(rho),
                    "spearman_p": float(pval),
                }
            )
    return rows


SENSITIVITY_COLUMNS = ["objective", "parameter", "n", "rbd_fast_s1", "rbd_fast_s1_conf", "pawn_median", "spearman_rho", "spearman_p"]


MARKERS = {"ref_fsd": ("*", "tab:red", "reference FSD (the reference study's valve)"), "c200": ("s", "k", "C200"), "c800": ("^", "tab:blue", "C800")}


def _label(col: str) -> str:
    sc, _, rest = col.partition("_")
    where = {"low": "λe 0.04", "high": "λe 0.70", "s": "S-curve"}.get(sc, sc)
    what = {
        "ride_index_w_1": "Sperling W lateral (-)",
        "frame_lateral_accel_max_mps2": "frame lateral accel. max (m/s²)",
        "wheelset_lateral_force_max_kn": "wheelset lateral force max (kN)",
        "yq_max_1": "Y/Q max (-)",
    }.get(rest, rest)
    return f"{what}, {where}"


def _mark_unconverged(ax, rows, xo, yo) -> None:
    """Crosses over the designs one of whose two plotted runs the coupling monitor did not
    judge converged (their values are not certified by it)."""
    bad = [r for r in rows if xo in r and yo in r and not (r.get(xo.split("_", 1)[0] + "_coupling_converged", True) and r.get(yo.split("_", 1)[0] + "_coupling_converged", True))]
    if bad:
        ax.scatter([r[xo] for r in bad], [r[yo] for r in bad], marker="x", color="tab:red", s=60, zorder=4, label="coupling not converged")


def plot_front(path: Path, rows: list[dict], xo: str, yo: str, front: list[dict], color_by: str | None, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    des = [r for r in rows if r["kind"] == "design" and xo in r and yo in r]
    if des:
        c = [r.get(color_by, 0.0) * (1e3 if color_by and color_by.endswith("_m") else 1.0) for r in des] if color_by else None
        sc = ax.scatter([r[xo] for r in des], [r[yo] for r in des], c=c, cmap="viridis", s=28, zorder=2, label="LHS designs")
        if color_by:
            fig.colorbar(sc, ax=ax).set_label(color_by.replace("_m", " (mm)") if color_by.endswith("_m") else color_by)
    if front:
        ax.plot([r[xo] for r in front], [r[yo] for r in front], "-o", color="tab:orange", mfc="none", ms=10, zorder=1, label="Pareto front (FSD settings)")
    for r in rows:
        m = MARKERS.get(r["design"])
        if m and xo in r and yo in r:
            ax.scatter([r[xo]], [r[yo]], marker=m[0], color=m[1], s=160 if m[0] == "*" else 70, zorder=3, label=m[2])
    _mark_unconverged(ax, rows, xo, yo)
    ax.set_xlabel(_label(xo))
    ax.set_ylabel(_label(yo))
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_hc(path: Path, rows: list[dict], hc: str, cols: list[str], color_by: str | None = None) -> None:
    """Each objective of `cols` against h_c, every design coloured by `color_by` (a length
    variable in m, shown in mm), the references marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(cols), figsize=(4.4 * len(cols), 3.8))
    for ax, col in zip(axes, cols):
        des = [r for r in rows if r["kind"] == "design" and col in r and hc in r]
        c = [r[color_by] * 1e3 for r in des] if color_by else None
        sc = ax.scatter([r[hc] * 1e3 for r in des], [r[col] for r in des], c=c, cmap="plasma", s=22, label="LHS designs (all parameters varied)")
        if color_by and ax is axes[-1]:
            fig.colorbar(sc, ax=ax).set_label(color_by.replace("_m", " (mm)"))
        for r in rows:
            m = MARKERS.get(r["design"])
            if m and col in r:
                if r["design"] == "ref_fsd":
                    ax.scatter([1.4], [r[col]], marker=m[0], color=m[1], s=140, zorder=3, label=m[2])
                else:
                    ax.axhline(r[col], color=m[1], ls="--", lw=0.8, label=m[2])
        ax.set_xlabel("boss height h_c (mm)")
        ax.set_ylabel(_label(col), fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def analyse(out: Path, sweep_file: Path | None = None, figures: Path | None = None) -> dict:
    """Writes the tables (and figures) of the study in `out`; returns a summary."""
    variables, designs = read_designs(out / "designs.csv")
    runs_dir = out / "runs"
    names = sorted(p.name[: -len(".metrics.json")] for p in runs_dir.glob("*.metrics.json"))
    if sweep_file is not None:
        with open(sweep_file, "rb") as f:
            sweep = tomllib.load(f)
        scenarios = [s["name"] for s in sweep.get("scenarios", [])]
        references = [r["name"] for r in sweep.get("references", [])]
        bounds = [(float(sweep["parameters"][v]["min"]), float(sweep["parameters"][v]["max"])) for v in variables]
    else:
        scenarios = sorted({n.split("_", 1)[1] for n in names if n.split("_", 1)[0] in designs and "_" in n})
        references = sorted({s[0] for n in names if (s := split_name(n, scenarios)) and s[0] not in designs})
        bounds = [(min(d[v] for d in designs.values()), max(d[v] for d in designs.values())) for v in variables]
    runs = {}
    for n in names:
        s = split_name(n, scenarios)
        if s is None:
            continue
        p = runs_dir / f"{n}.metrics.json"
        try:
            runs[s] = run_objectives(json.loads(p.read_text(encoding="utf-8")))
        except (OSError, json.JSONDecodeError, DesignError) as e:
            raise DesignError(f"{p}: {e}") from e
    header, rows = objectives_table(variables, designs, references, scenarios, runs)
    write_csv(out / "objectives.csv", header, rows)

    fsd = set(designs) | ({"ref_fsd"} & set(references))
    summary = {"designs": len(designs), "references": references, "scenarios": scenarios, "runs": len(runs)}
    for fname, objs in (("pareto_front.csv", PARETO_2D), ("pareto_front_3obj.csv", PARETO_3D)):
        if not all(any(o in r for r in rows) for o in objs):
            continue
        front = front_rows(rows, objs, fsd)
        write_csv(out / fname, ["design", "kind"] + variables + objs, front)
        summary[fname] = [r["design"] for r in front]

    ds = [r for r in rows if r["kind"] == "design"]
    outputs = {f"{sc}_{c}": [r.get(f"{sc}_{c}", math.nan) for r in ds] for sc in scenarios for c in [o[0] for o in OBJECTIVES + DIAGNOSTICS]}
    sens = sensitivity(variables, bounds, [[r[v] for v in variables] for r in ds], outputs)
    write_csv(out / "sensitivity.csv", SENSITIVITY_COLUMNS, sens)

    fig_dir = figures or out
    fig_dir.mkdir(parents=True, exist_ok=True)
    hc = next((v for v in variables if v.startswith("h_c")), None)
    if all(any(o in r for r in rows) for o in PARETO_2D):
        plot_front(fig_dir / "pareto_low_ride_vs_high_frame.png", rows, PARETO_2D[0], PARETO_2D[1], front_rows(rows, PARETO_2D, fsd), hc,
                   "FSD design study: ride comfort at λe 0.04 vs bogie stability at λe 0.70 (both minimised)")
    if all(any(o in r for r in rows) for o in PARETO_3D):
        f3 = set(summary.get("pareto_front_3obj.csv", []))
        front3 = sorted([r for r in rows if r["design"] in f3], key=lambda r: r[PARETO_3D[2]])
        _circle(fig_dir / "pareto_s_curve_force_vs_high_frame.png", rows, front3, PARETO_3D[2], PARETO_3D[1], hc)
        if hc:
            plot_hc(fig_dir / "hc_effect.png", rows, hc, PARETO_3D, next((v for v in variables if v.startswith("d_c1")), None))
    return summary


def _circle(path: Path, rows, front, xo, yo, hc) -> None:
    """A projection of the 3-objective front: every design, the front's members circled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    des = [r for r in rows if r["kind"] == "design" and xo in r and yo in r]
    sc = ax.scatter([r[xo] for r in des], [r[yo] for r in des], c=[r[hc] * 1e3 for r in des] if hc else None, cmap="viridis", s=28, zorder=2, label="LHS designs")
    if hc:
        fig.colorbar(sc, ax=ax).set_label("h_c (mm)")
    ax.scatter([r[xo] for r in front], [r[yo] for r in front], s=140, facecolors="none", edgecolors="tab:orange", zorder=1,
               label="on the 3-objective front (+ W at λe 0.04)")
    for r in rows:
        m = MARKERS.get(r["design"])
        if m and xo in r and yo in r:
            ax.scatter([r[xo]], [r[yo]], marker=m[0], color=m[1], s=160 if m[0] == "*" else 70, zorder=3, label=m[2])
    _mark_unconverged(ax, rows, xo, yo)
    ax.set_xlabel(_label(xo))
    ax.set_ylabel(_label(yo))
    ax.set_title("S-curve wheelset force vs bogie stability at λe 0.70 (all minimised)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m yawdamp_dask.design", description="Objectives table, Pareto fronts and SALib sensitivity of a finished design-sweep study.")
    ap.add_argument("out", help="the study's output directory (designs.csv, runs/)")
    ap.add_argument("--sweep", help="the sweep file (scenario and reference names, variable bounds); default: inferred from the run names and designs.csv")
    ap.add_argument("--figures", help="directory of the PNG figures (default: OUT)")
    a = ap.parse_args(argv)
    try:
        s = analyse(Path(a.out), Path(a.sweep) if a.sweep else None, Path(a.figures) if a.figures else None)
    except (DesignError, OSError, KeyError, tomllib.TOMLDecodeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(s, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
