"""The Maxwell yaw damper with blow-off: a line-by-line port of `damper-proc/src/maxwell.rs`.

A dashpot with blow-off in series with a spring of stiffness k: the spring carries
F = k (x - x_d); the dashpot velocity v_d = g^-1(F) follows its force-velocity curve g (linear
F = c v up to the blow-off force F_b, then F = F_b + c2 (v - F_b / c)), so dF/dt = k (v - g^-1(F)).
Integrated with the trapezoidal rule on ceil(dt / max_substep_s) equal sub-steps per coupling
step, the stroke inside the step given by cubic Hermite interpolation of the step's end values;
the implicit equation of a sub-step is solved exactly, segment by segment.

Every arithmetic expression keeps the operand order of the Rust code, so the IEEE-754 results
are the same bit for bit (CPython floats are binary64, and Rust does not fuse multiply-adds
unless asked to); the end-to-end test `tests/tests/e2e/external.rs` checks it against the Rust
damper.
"""

import math
from dataclasses import dataclass


def _signum(x: float) -> float:
    """`f64::signum`: 1.0 for +0.0 and positives, -1.0 for -0.0 and negatives, NaN for NaN."""
    if math.isnan(x):
        return math.nan
    return math.copysign(1.0, x)


@dataclass(frozen=True)
class MaxwellParams:
    """Parameters of a Maxwell damper, SI units (`damper_proc::maxwell::MaxwellParams`)."""

    #: Linear damping coefficient below blow-off, N*s/m.
    damping_ns_per_m: float = 800e3
    #: Blow-off force, N: 16 kN, measured on the reference hydraulic yaw damper (the reference study).
    blowoff_force_n: float = 16e3
    #: Damping past blow-off, N*s/m: 15 kN*s/m (16 kN -> ~20 kN up to ~0.3 m/s, the reference damper).
    post_blowoff_damping_ns_per_m: float = 15e3
    #: Series stiffness of end joints and oil column, N/m: 13.8 MN/m, the hydraulic damper's own
    #: (measured on the bench; the reference study's comparison dampers share the physical damper's compliance).
    series_stiffness_n_per_m: float = 13.8e6
    #: Largest internal integration step, s.
    max_substep_s: float = 1e-4

    @staticmethod
    def preset(damping_ns_per_m: float) -> "MaxwellParams":
        """The comparison damper C<c/1000> of the reference study's comparison set (`MaxwellParams::preset`)."""
        return MaxwellParams(damping_ns_per_m=damping_ns_per_m)

    def validate(self) -> None:
        """Raises ValueError naming the first bad field (same rules as the Rust `Validate`)."""
        for name in ("damping_ns_per_m", "blowoff_force_n", "post_blowoff_damping_ns_per_m", "series_stiffness_n_per_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} = {v}: must be a finite number > 0")
        v = self.max_substep_s
        if not (isinstance(v, (int, float)) and 1e-7 <= v <= 1e-2):
            raise ValueError(f"max_substep_s = {v}: must lie in [1e-7, 1e-2]")

    def dashpot_velocity(self, f: float) -> float:
        """Dashpot velocity carrying force f (inverse of the force-velocity curve), m/s."""
        c = self.damping_ns_per_m
        fb = self.blowoff_force_n
        if abs(f) <= fb:
            return f / c
        return _signum(f) * (fb / c + (abs(f) - fb) / self.post_blowoff_damping_ns_per_m)

    def force_at_velocity(self, v: float) -> float:
        """Steady force at dashpot velocity v, N."""
        c = self.damping_ns_per_m
        vb = self.blowoff_force_n / c
        if abs(v) <= vb:
            return c * v
        return _signum(v) * (self.blowoff_force_n + self.post_blowoff_damping_ns_per_m * (abs(v) - vb))


def hermite_stroke(x0: float, x1: float, v0: float, v1: float, s: float, dt_s: float) -> float:
    """Stroke at fraction s of a step of dt_s by cubic Hermite interpolation of the end values
    (`damper_proc::StrokeInput::at`, the stroke part)."""
    m0 = v0 * dt_s
    m1 = v1 * dt_s
    s2 = s * s
    s3 = s2 * s
    h00 = 2.0 * s3 - 3.0 * s2 + 1.0
    h10 = s3 - 2.0 * s2 + s
    h01 = -2.0 * s3 + 3.0 * s2
    h11 = s3 - s2
    return h00 * x0 + h10 * m0 + h01 * x1 + h11 * m1


class Maxwell:
    """A Maxwell damper; `initialize` and `step` return (force_n, piston_stroke_m)."""

    def __init__(self, params: MaxwellParams):
        params.validate()
        self.p = params
        self.force_n = 0.0
        self.stroke_m = 0.0

    def jacobian(self, dt_s: float):
        """Interface Jacobian (dF/ds, dF/dv) at the end of a step of dt_s: the trapezoidal
        discrete-step stiffness k / (1 + k dt / (2 c')), c' the slope of the branch the force is
        on, and 0 (`damper_proc::maxwell`, analytic)."""
        p = self.p
        slope = p.damping_ns_per_m if abs(self.force_n) <= p.blowoff_force_n else p.post_blowoff_damping_ns_per_m
        k = p.series_stiffness_n_per_m
        return k / (1.0 + k * dt_s / (2.0 * slope)), 0.0

    def _outputs(self):
        return self.force_n, self.stroke_m - self.force_n / self.p.series_stiffness_n_per_m

    def _substep(self, dx: float, h: float) -> None:
        """One trapezoidal sub-step: F1 + (k h/2) g^-1(F1) = F0 + k dx - (k h/2) g^-1(F0)."""
        p = self.p
        a = 0.5 * p.series_stiffness_n_per_m * h
        rhs = self.force_n + p.series_stiffness_n_per_m * dx - a * p.dashpot_velocity(self.force_n)
        f_lin = rhs / (1.0 + a / p.damping_ns_per_m)
        if abs(f_lin) <= p.blowoff_force_n:
            self.force_n = f_lin
        else:
            s = _signum(rhs)
            fb = p.blowoff_force_n
            c2 = p.post_blowoff_damping_ns_per_m
            self.force_n = (rhs - a * s * (fb / p.damping_ns_per_m - fb / c2)) / (1.0 + a / c2)

    def initialize(self, stroke_m: float, velocity_m_per_s: float):
        """Steady state at constant velocity: the dashpot carries the whole velocity."""
        self.stroke_m = stroke_m
        self.force_n = self.p.force_at_velocity(velocity_m_per_s)
        return self._outputs()

    def step(self, x0: float, x1: float, v0: float, v1: float, dt_s: float):
        """Advances over one coupling step of dt_s from stroke/velocity (x0, v0) to (x1, v1)."""
        n = int(max(float(math.ceil(dt_s / self.p.max_substep_s)), 1.0))
        h = dt_s / float(n)
        # From the stroke the spring last saw, not x0: under Jacobi coupling x0 (the vehicle's
        # actual stroke) differs from the last step's extrapolated end, and the spring takes
        # that jump too (as damper_proc::maxwell does).
        x_prev = self.stroke_m
        for i in range(1, n + 1):
            x = hermite_stroke(x0, x1, v0, v1, float(i) / float(n), dt_s)
            self._substep(x - x_prev, h)
            x_prev = x
        self.stroke_m = x_prev
        return self._outputs()


#: The damper configurations this implementation serves (`model` of the JSON configuration).
PRESETS = {"c200": 200e3, "c400": 400e3, "c600": 600e3, "c800": 800e3}


def params_from_config(config: dict) -> MaxwellParams:
    """`{"model": "c800"}` (c200 ... c800, no other field) or `{"model": "maxwell", ...fields}`."""
    if not isinstance(config, dict):
        raise ValueError("the damper configuration must be a JSON object")
    model = config.get("model")
    if model in PRESETS:
        extra = sorted(set(config) - {"model"})
        if extra:
            raise ValueError(f"unknown field `{extra[0]}` for preset {model} (a preset takes none)")
        return MaxwellParams.preset(PRESETS[model])
    if model == "maxwell":
        known = set(MaxwellParams.__dataclass_fields__)
        fields = {k: v for k, v in config.items() if k != "model"}
        unknown = sorted(set(fields) - known)
        if unknown:
            raise ValueError(f"unknown field `{unknown[0]}` (known: {', '.join(sorted(known))})")
        p = MaxwellParams(**{k: float(v) for k, v in fields.items()})
        p.validate()
        return p
    raise ValueError(f"unknown damper model {model!r} (this damper serves {', '.join(list(PRESETS) + ['maxwell'])})")
