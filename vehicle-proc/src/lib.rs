//! Vehicle-side models. Pure: no transport, clock or file reaches a model (profile files are
//! read by the [`wheelrail`] loaders into plain data before a model is built).
//!
//! A vehicle model implements [`Vehicle`]: it takes the four yaw-damper forces over one
//! coupling step and returns, at the end of the step, the damper strokes and velocities and the
//! vehicle's signals ([`VehicleSignals`]).
//!
//! ```
//! use vehicle_proc::config::VehicleConfig;
//! use vehicle_proc::{ForceInput, Vehicle};
//! // The linear test bogie with its four dampers pulling 100 N, ten steps of 1 ms.
//! let mut v = VehicleConfig::TestBogie(Default::default()).build().unwrap();
//! let mut s = v.initialize();
//! for _ in 0..10 {
//!     s = v.step(&ForceInput::held([100.0; 4]), 1e-3);
//! }
//! assert!(s.damper_stroke_m.iter().all(|x| x.is_finite()));
//! ```

pub mod bench_rig;
pub mod config;
pub mod loco;
pub mod metrics;
pub mod participant;
pub mod test_bogie;
pub mod wheelrail;

pub use config::VehicleConfig;
pub use schemas::wire::VehicleSignals;

/// The four damper forces over one coupling step: the wire type itself (the vehicle command's
/// `forces`), so a command's input reaches the model without a copy.
pub use schemas::wire::ForceInput;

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
