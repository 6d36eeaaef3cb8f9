"""The sweep designs: checked against the definitions (grid = the Cartesian product of evenly
spaced levels; Latin hypercube = exactly one point in each of the n equal strata of every
variable, reproducible by its seed)."""

import unittest

from yawdamp_dask.sweep import SweepError, designs, study_toml

PARAMS = {
    "h_c": {"paths": ["fsd_rebound.boss_height_m", "fsd_compression.boss_height_m"], "min": 0.0006, "max": 0.0026, "levels": 3},
    "f_pre": {"paths": ["fsd_rebound.spring_preload_n"], "min": 40.0, "max": 80.0, "levels": 2},
}


class SweepTest(unittest.TestCase):
    def test_grid_is_the_product_of_the_levels(self):
        d = designs({"sweep": {"method": "grid"}, "parameters": PARAMS})
        self.assertEqual(len(d), 6)
        self.assertEqual(sorted({round(p["h_c"], 12) for p in d}), [0.0006, 0.0016, 0.0026])
        self.assertEqual(sorted({p["f_pre"] for p in d}), [40.0, 80.0])
        self.assertEqual(len({(p["h_c"], p["f_pre"]) for p in d}), 6)

    def test_lhs_has_one_point_per_stratum_and_is_seeded(self):
        sweep = {"sweep": {"method": "lhs", "samples": 32, "seed": 7}, "parameters": PARAMS}
        d = designs(sweep)
        self.assertEqual(len(d), 32)
        for name, p in PARAMS.items():
            strata = sorted(int((x[name] - p["min"]) / (p["max"] - p["min"]) * 32) for x in d)
            self.assertEqual(strata, list(range(32)), name)
        self.assertEqual(designs(sweep), d)
        self.assertNotEqual(designs({"sweep": {"method": "lhs", "samples": 32, "seed": 8}, "parameters": PARAMS}), d)

    def test_study_runs_every_design_on_every_scenario(self):
        sweep = {"sweep": {"method": "grid", "damper": "fsd", "duration_s": 2.0}, "parameters": PARAMS, "scenarios": [{"name": "low", "scenario": "straight_low_conicity"}, {"name": "s", "scenario": "s_curve"}]}
        text = study_toml(sweep, designs(sweep))
        self.assertEqual(text.count("[[runs]]"), 12)
        self.assertIn('name = "d005_s"', text)
        self.assertIn('"fsd_compression.boss_height_m" = 0.0026', text)

    def test_factors_scale_each_path_and_references_run_on_every_scenario(self):
        """A variable with factors writes value × factor per path (designs.csv keeps the value);
        each reference runs once per scenario with its own damper and no damper_params."""
        params = {"k_d": {"paths": ["fsd_rebound.spring_stiffness_n_per_m", "fsd_compression.spring_stiffness_n_per_m"], "factors": [1.0, 0.5], "min": 60000.0, "max": 60000.0, "levels": 1}}
        sweep = {"sweep": {"method": "grid", "damper": "fsd"}, "parameters": params,
                 "scenarios": [{"name": "low", "scenario": "straight_low_conicity"}, {"name": "s", "scenario": "s_curve"}],
                 "references": [{"name": "ref_fsd", "damper": "fsd"}, {"name": "c200", "damper": "c200"}]}
        text = study_toml(sweep, designs(sweep))
        self.assertIn('"fsd_rebound.spring_stiffness_n_per_m" = 60000.0, "fsd_compression.spring_stiffness_n_per_m" = 30000.0', text)
        self.assertEqual(text.count("[[runs]]"), 2 + 4)
        self.assertIn('name = "c200_s"\nscenario = "s_curve"\ndamper = "c200"\n', text)
        self.assertEqual(text.count("damper_params"), 2)
        with self.assertRaisesRegex(SweepError, "parameters.k_d.factors"):
            designs({"sweep": {"method": "grid"}, "parameters": {"k_d": dict(params["k_d"], factors=[1.0])}})
        with self.assertRaisesRegex(SweepError, "references\\[0\\]"):
            study_toml(dict(sweep, references=[{"name": "x y", "damper": "fsd"}]), designs(sweep))

    def test_bad_sweeps_are_named(self):
        with self.assertRaisesRegex(SweepError, "sweep.method = 'sobol'"):
            designs({"sweep": {"method": "sobol"}, "parameters": PARAMS})
        with self.assertRaisesRegex(SweepError, "sweep.seed"):
            designs({"sweep": {"method": "lhs", "samples": 4}, "parameters": PARAMS})
        with self.assertRaisesRegex(SweepError, "parameters.x: min = 2"):
            designs({"sweep": {"method": "grid"}, "parameters": {"x": {"paths": ["a"], "min": 2, "max": 1, "levels": 2}}})


if __name__ == "__main__":
    unittest.main()
