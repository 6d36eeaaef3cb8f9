//! The damper test bench (the reference study's bench tests, EN 13802 style) as a vehicle
//! participant: it imposes a sinusoidal stroke `x = A sin(2π f t)` on every damper and ignores the
//! forces (they are what is measured).

use crate::{ForceInput, Vehicle, VehicleSignals};
use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Parameters of the bench rig.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct BenchRigParams {
    /// Stroke amplitude A, m (static test: 25 mm; dynamic test 0.2–4 mm).
    pub amplitude_m: f64,
    /// Excitation frequency f, Hz.
    pub frequency_hz: f64,
}

impl Default for BenchRigParams {
    fn default() -> Self {
        Self {
            amplitude_m: 0.025,
            frequency_hz: 0.637,
        }
    }
}

impl Validate for BenchRigParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(path, "amplitude_m", self.amplitude_m, 1e-6, 0.1)?;
        validate::in_range(path, "frequency_hz", self.frequency_hz, 1e-3, 200.0)
    }
}

/// The bench rig (see the module docs).
#[derive(Debug, Clone)]
pub struct BenchRig {
    p: BenchRigParams,
    t_s: f64,
    steps: u64,
    dt_s: f64,
}

impl BenchRig {
    pub fn new(p: BenchRigParams) -> Self {
        Self {
            p,
            t_s: 0.0,
            steps: 0,
            dt_s: 0.0,
        }
    }

    fn signals(&self) -> VehicleSignals {
        let w = 2.0 * PI * self.p.frequency_hz;
        let x = self.p.amplitude_m * (w * self.t_s).sin();
        let v = self.p.amplitude_m * w * (w * self.t_s).cos();
        VehicleSignals {
            damper_stroke_m: [x; 4],
            damper_velocity_m_per_s: [v; 4],
            ..Default::default()
        }
    }
}

impl Vehicle for BenchRig {
    fn implementation(&self) -> &str {
        "bench-rig"
    }

    fn initialize(&mut self) -> VehicleSignals {
        self.t_s = 0.0;
        self.steps = 0;
        self.signals()
    }

    fn step(&mut self, _forces: &ForceInput, dt_s: f64) -> VehicleSignals {
        // Time from the step count, not by accumulation, so that long runs do not drift.
        self.steps += 1;
        self.dt_s = dt_s;
        self.t_s = self.steps as f64 * dt_s;
        self.signals()
    }
}
