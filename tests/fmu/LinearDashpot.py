"""A linear viscous yaw damper, F = c·v, as a third-party FMU: built by pythonfmu (PyPI
`pythonfmu`, not this project's exporter) in tests/tests/e2e/fmi.rs, imported as `model = "fmu"`.

Variables by the project's conventional names (stroke_m, stroke_velocity_mps → force_n), the
damping coefficient as a tunable parameter (N·s/m). Closed form of one step: the force is the
damping times the stroke velocity the master set for the step.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class LinearDashpot(Fmi2Slave):
    author = "yawdamp tests"
    description = "Linear dashpot F = c v (third-party FMU for the import test)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.stroke_m = 0.0
        self.stroke_velocity_mps = 0.0
        self.force_n = 0.0
        self.damping_ns_per_m = 1.0e5
        self.register_variable(Real("stroke_m", causality=Fmi2Causality.input))
        self.register_variable(Real("stroke_velocity_mps", causality=Fmi2Causality.input))
        self.register_variable(Real("force_n", causality=Fmi2Causality.output))
        self.register_variable(Real("damping_ns_per_m", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        self.force_n = self.damping_ns_per_m * self.stroke_velocity_mps
        return True
