//! Vehicle-side models. Pure: no transport, clock or file reaches a model (profile files are
//! read by the [`wheelrail`] loaders into plain data before a model is built).
//!
//! A vehicle model implements [`Vehicle`]: it takes the four yaw-damper forces over one
//! coupling step and returns, at the end of the step, the damper strokes and velocities and the
//! vehicle's signals ([`VehicleSignals`]).

pub mod bench_rig;
pub mod config;
pub mod loco;
pub mod metrics;
pub mod participant;
pub mod test_bogie;
pub mod wheelrail;

pub use config::VehicleConfig;
pub use schemas::wire::VehicleSignals;

/// The four damper forces over one coupling step (index = `schemas::Position`), N, tension
/// positive: a line in time between start and end, plus — for interface-Jacobian coupling — a
/// linear correction from the vehicle's own damper stroke and velocity (see [`ForceInput::applied`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceInput {
    pub damper_force_start_n: [f64; 4],
    pub damper_force_end_n: [f64; 4],
    /// ∂F/∂s per damper, N/m (0: no correction).
    pub damper_stiffness_n_per_m: [f64; 4],
    /// ∂F/∂v per damper, N·s/m.
    pub damper_damping_ns_per_m: [f64; 4],
    /// Stroke and velocity the damper was driven to when it computed the force, m and m/s.
    pub damper_stroke_ref_m: [f64; 4],
    pub damper_velocity_ref_m_per_s: [f64; 4],
}

impl ForceInput {
    /// Forces at fraction `s ∈ [0, 1]` of the step, before the Jacobian correction.
    pub fn at(&self, s: f64) -> [f64; 4] {
        std::array::from_fn(|i| self.damper_force_start_n[i] + s * (self.damper_force_end_n[i] - self.damper_force_start_n[i]))
    }

    /// The force to apply at damper `i` at fraction `s` of the step when the vehicle's own damper
    /// stroke and velocity there are `stroke_m`, `velocity_m_per_s`:
    /// `F_i(s) + K_i (stroke − s_ref_i) + C_i (velocity − v_ref_i)` (the correction is 0 for
    /// Jacobi and Gauss-Seidel, whose K and C are 0).
    #[inline]
    pub fn applied(&self, i: usize, s: f64, stroke_m: f64, velocity_m_per_s: f64) -> f64 {
        self.damper_force_start_n[i]
            + s * (self.damper_force_end_n[i] - self.damper_force_start_n[i])
            + self.damper_stiffness_n_per_m[i] * (stroke_m - self.damper_stroke_ref_m[i])
            + self.damper_damping_ns_per_m[i] * (velocity_m_per_s - self.damper_velocity_ref_m_per_s[i])
    }

    /// Forces held constant over the step.
    pub fn held(f: [f64; 4]) -> Self {
        Self { damper_force_start_n: f, damper_force_end_n: f, ..Self::default() }
    }

    /// The forces of a vehicle command.
    pub fn from_command(cmd: &schemas::wire::VehicleCommand) -> Self {
        Self {
            damper_force_start_n: cmd.damper_force_start_n,
            damper_force_end_n: cmd.damper_force_end_n,
            damper_stiffness_n_per_m: cmd.damper_stiffness_n_per_m,
            damper_damping_ns_per_m: cmd.damper_damping_ns_per_m,
            damper_stroke_ref_m: cmd.damper_stroke_ref_m,
            damper_velocity_ref_m_per_s: cmd.damper_velocity_ref_m_per_s,
        }
    }
}

/// A vehicle (or test rig) model driving the four yaw dampers.
pub trait Vehicle: Send {
    /// Implementation name reported in `hello` and the MCAP metadata.
    fn implementation(&self) -> &str;

    /// Sets the initial state and returns the outputs at t = 0.
    fn initialize(&mut self) -> VehicleSignals;

    /// Advances over one coupling step of `dt_s` with the given damper forces and returns the
    /// outputs at its end.
    fn step(&mut self, forces: &ForceInput, dt_s: f64) -> VehicleSignals;
}

/// Errors of building a vehicle model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Config(#[from] schemas::validate::ConfigError),
    #[error("{0}")]
    Build(String),
}
