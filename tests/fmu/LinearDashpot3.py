"""A linear viscous yaw damper, F = c·v, as a third-party FMI 3.0 FMU: built by pythonfmu3 (PyPI
`pythonfmu3`, not this project's exporter) in tests/tests/e2e/fmi3_import.rs, imported as
`model = "fmu"`. The FMI 3.0 twin of tests/fmu/LinearDashpot.py (pythonfmu, FMI 2.0).

Variables by the project's conventional names (stroke_m, stroke_velocity_mps → force_n), as FMI
3.0 `Float64` variables, the damping coefficient as a tunable parameter (N·s/m), and the
independent variable `time` that FMI 3.0 descriptions declare. Closed form of one step: the force
is the damping times the stroke velocity the importer set for the step.

Test hooks: with `YAWDAMP_FMU3_TEST_TERMINATE_AT_S` set, the step that starts at or after that
time asks the importer to end the simulation (`terminateSimulation = true` from fmi3DoStep); with
`YAWDAMP_FMU3_TEST_RAISE_AT_S`, that step raises an exception (which pythonfmu3's wrapper reports
through the importer's log callback and an error status).
"""

import os

from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3StepResult, Fmi3Variability, Float64


class LinearDashpot3(Fmi3Slave):
    author = "yawdamp tests"
    description = "Linear dashpot F = c v (third-party FMI 3.0 FMU for the import test)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.stroke_m = 0.0
        self.stroke_velocity_mps = 0.0
        self.force_n = 0.0
        self.damping_ns_per_m = 1.0e5
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous))
        self.register_variable(Float64("stroke_m", causality=Fmi3Causality.input))
        self.register_variable(Float64("stroke_velocity_mps", causality=Fmi3Causality.input))
        self.register_variable(Float64("force_n", causality=Fmi3Causality.output))
        self.register_variable(Float64("damping_ns_per_m", causality=Fmi3Causality.parameter, variability=Fmi3Variability.tunable))

    def do_step(self, current_time, step_size):
        self.force_n = self.damping_ns_per_m * self.stroke_velocity_mps
        def at(hook):
            t = os.environ.get(hook)
            return t is not None and current_time >= float(t) - 1e-9

        if at("YAWDAMP_FMU3_TEST_RAISE_AT_S"):
            raise RuntimeError(f"yawdamp test hook: LinearDashpot3 raises at t = {current_time} s")
        if at("YAWDAMP_FMU3_TEST_TERMINATE_AT_S"):
            return Fmi3StepResult(terminateSimulation=True)
        return True
