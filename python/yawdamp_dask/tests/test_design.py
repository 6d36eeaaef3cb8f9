"""The design-study analysis on small synthetic data: the Pareto front checked against the
definition of dominance on hand-made points, the objectives table against the metrics it is
made of (maxima over frames and wheelsets, N -> kN, a missing run an empty cell, readable by
pandas with default arguments), and the sensitivity ranking against a closed-form case."""

import importlib.util
import json
import math
import tempfile
import unittest
from pathlib import Path

from yawdamp_dask.design import DesignError, analyse, pareto_mask, run_objectives, split_name
from yawdamp_dask.sweep import designs

HAVE_ANALYSIS = all(importlib.util.find_spec(m) for m in ("SALib", "matplotlib", "pandas"))


def keyed(prefix, values):
    """A per-wheelset or per-frame metric as the metrics JSON writes it: an object keyed by name."""
    return {f"{prefix}-{i + 1}": v for i, v in enumerate(values)}


def metrics(w, frame, force_n, yq, converged=True):
    return {
        "ride_index_lateral": w,
        "frame_lateral_accel_max_mps2": keyed("frame", frame),
        "wheelset_lateral_force_max_n": keyed("wheelset", force_n),
        "yq_max": keyed("wheelset", yq),
        "fsd_bypass_open_fraction": {"front-left": 0.0, "front-right": 0.25, "rear-left": 0.5, "rear-right": 0.0},
        "coupling": {"converged": converged},
    }


class ParetoTest(unittest.TestCase):
    def test_front_of_hand_made_points(self):
        """(1,3), (2,2), (3,1) trade off; (2,3) is dominated by (2,2) (equal x, better y),
        (3,3) by all three; a NaN point is never on the front and dominates nothing; a
        duplicate of a front point stays (neither dominates the other)."""
        pts = [[1, 3], [2, 2], [3, 1], [2, 3], [3, 3], [math.nan, 0], [2, 2]]
        self.assertEqual(pareto_mask(pts), [True, True, True, False, False, False, True])

    def test_front_against_brute_force_on_random_points(self):
        """Each front point is dominated by no point, and each other point by some front
        point (the definition, checked independently of the function's loop)."""
        import random

        rng = random.Random(3)
        pts = [[rng.random(), rng.random(), rng.random()] for _ in range(60)]
        mask = pareto_mask(pts)
        dom = lambda q, p: all(a <= b for a, b in zip(q, p)) and any(a < b for a, b in zip(q, p))
        front = [p for p, m in zip(pts, mask) if m]
        self.assertTrue(front)
        for p, m in zip(pts, mask):
            if m:
                self.assertFalse(any(dom(q, p) for q in pts))
            else:
                self.assertTrue(any(dom(q, p) for q in front))


class TableTest(unittest.TestCase):
    def test_run_objectives_reduce_and_scale(self):
        o = run_objectives(metrics(2.3, [1.5, 2.5], [10e3, 40e3, 30e3, 20e3], [0.2, 0.1, 0.4, 0.3], converged=False))
        self.assertEqual(o, {"ride_index_w_1": 2.3, "frame_lateral_accel_max_mps2": 2.5, "wheelset_lateral_force_max_kn": 40.0, "yq_max_1": 0.4, "fsd_bypass_open_fraction_max_1": 0.5, "coupling_converged": False})
        # Files written before the keys hold bare lists: the same objectives.
        old = {k: (list(v.values()) if isinstance(v, dict) and k != "coupling" else v) for k, v in metrics(2.3, [1.5, 2.5], [10e3, 40e3, 30e3, 20e3], [0.2, 0.1, 0.4, 0.3], converged=False).items()}
        self.assertEqual(run_objectives(old), o)
        with self.assertRaisesRegex(DesignError, "yq_max"):
            run_objectives({k: v for k, v in metrics(2.3, [1, 2], [1, 2, 3, 4], [0, 0, 0, 0]).items() if k != "yq_max"})

    def test_split_name_takes_the_longest_scenario(self):
        self.assertEqual(split_name("ref_fsd_low", ["low", "high", "s"]), ("ref_fsd", "low"))
        self.assertEqual(split_name("d003_top_s", ["s", "top_s"]), ("d003", "top_s"))
        self.assertIsNone(split_name("d003_x", ["low"]))

    @unittest.skipUnless(HAVE_ANALYSIS, "SALib, matplotlib and pandas are needed (tools/requirements.txt)")
    def test_study_directory_gives_tables_pandas_reads(self):
        """Three designs and a reference on two scenarios, one run missing: the table holds the
        metrics' values, the missing run is NaN, the fronts follow from the values."""
        import pandas as pd

        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            (out / "runs").mkdir()
            (out / "designs.csv").write_text("design,h_c_m,k_d_n_per_m\nd000,0.001,50000.0\nd001,0.002,60000.0\nd002,0.0015,70000.0\n")
            runs = {
                # low: W; high: frame acceleration; d000 best W, d001 best frame, d002 dominated
                "d000_low": metrics(2.2, [1.0, 1.1], [9e3, 1e3, 2e3, 3e3], [0.1] * 4),
                "d000_high": metrics(2.6, [6.0, 5.0], [30e3] * 4, [0.3] * 4),
                "d001_low": metrics(2.4, [1.0, 1.0], [8e3] * 4, [0.1] * 4),
                "d001_high": metrics(2.5, [5.5, 4.0], [31e3] * 4, [0.3] * 4),
                "d002_low": metrics(2.5, [1.0, 1.0], [8e3] * 4, [0.1] * 4),
                "d002_high": metrics(2.7, [5.8, 5.0], [31e3] * 4, [0.3] * 4, converged=False),
                "ref_fsd_low": metrics(2.3, [1.0, 1.0], [8e3] * 4, [0.1] * 4),
                "c200_low": metrics(2.0, [1.0, 1.0], [8e3] * 4, [0.1] * 4),
                # c200_high missing
                "c200_xyz": metrics(9.9, [9.0, 9.0], [9e3] * 4, [0.9] * 4),  # no such scenario: ignored
            }
            for n, m in runs.items():
                (out / "runs" / f"{n}.metrics.json").write_text(json.dumps(m))
            sweep = out / "sweep.toml"
            sweep.write_text(
                '[[scenarios]]\nname = "low"\nscenario = "straight_low_conicity"\n[[scenarios]]\nname = "high"\nscenario = "straight_high_conicity"\n'
                '[parameters.h_c_m]\npaths = ["a"]\nmin = 0.0006\nmax = 0.0026\n[parameters.k_d_n_per_m]\npaths = ["b"]\nmin = 30000.0\nmax = 120000.0\n'
                '[[references]]\nname = "ref_fsd"\ndamper = "fsd"\n[[references]]\nname = "c200"\ndamper = "c200"\n'
            )
            s = analyse(out, sweep)
            t = pd.read_csv(out / "objectives.csv")
            self.assertEqual(list(t["design"]), ["d000", "d001", "d002", "ref_fsd", "c200"])
            self.assertEqual(t["high_frame_lateral_accel_max_mps2"].dtype.kind, "f")
            self.assertEqual(t.loc[0, "high_frame_lateral_accel_max_mps2"], 6.0)
            self.assertEqual(t.loc[0, "low_wheelset_lateral_force_max_kn"], 9.0)
            self.assertTrue(math.isnan(t.loc[4, "high_ride_index_w_1"]))
            self.assertEqual(t.loc[2, "high_coupling_converged"], False)
            self.assertEqual(t.loc[0, "low_coupling_converged"], True)
            # The 2-objective front over the FSD settings (designs and ref_fsd; ref_fsd lacks
            # its high run, so it is not on it): d000 (best W), d001 (best frame); d002 is
            # dominated by d001. c200 is not an FSD setting.
            self.assertEqual(s["pareto_front.csv"], ["d000", "d001"])
            self.assertEqual(list(pd.read_csv(out / "pareto_front.csv")["design"]), ["d000", "d001"])
            self.assertTrue((out / "pareto_low_ride_vs_high_frame.png").stat().st_size > 1000)


@unittest.skipUnless(HAVE_ANALYSIS, "SALib is needed (tools/requirements.txt)")
class SensitivityTest(unittest.TestCase):
    def test_the_dominant_variable_ranks_first(self):
        """y = 10 x0 + 0.1 x1 on x0, x1 uniform on [0, 1]: the closed-form first-order
        indices are 100/100.01 and 0.01/100.01; on a 32-point Latin hypercube (the sweep's own
        sampler) both estimators must rank x0 first, RBD-FAST S1 of x0 above 0.8 and of x1
        below 0.2, and the rank correlation with x0 (monotone increasing) be above 0.9."""
        from yawdamp_dask.design import sensitivity

        params = {"x0": {"paths": ["a"], "min": 0.0, "max": 1.0}, "x1": {"paths": ["b"], "min": 0.0, "max": 1.0}}
        pts = designs({"sweep": {"method": "lhs", "samples": 32, "seed": 5}, "parameters": params})
        x = [[p["x0"], p["x1"]] for p in pts]
        rows = sensitivity(["x0", "x1"], [(0.0, 1.0), (0.0, 1.0)], x, {"y": [10 * a + 0.1 * b for a, b in x]})
        by = {r["parameter"]: r for r in rows}
        self.assertGreater(by["x0"]["rbd_fast_s1"], 0.8)
        self.assertLess(by["x1"]["rbd_fast_s1"], 0.2)
        self.assertGreater(by["x0"]["pawn_median"], by["x1"]["pawn_median"])
        self.assertGreater(by["x0"]["spearman_rho"], 0.9)


if __name__ == "__main__":
    unittest.main()
