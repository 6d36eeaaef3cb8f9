//! Yaw-damper models. Pure: no transport, clock or file ever reaches a model, which is what lets
//! the same model run as its own process (the `damper-proc` binary) or inside the orchestrator
//! (`--in-process`), bit for bit the same.
//!
//! A model implements [`Damper`]: it is driven by the stroke over one coupling step
//! ([`StrokeInput`]) and returns its force and internal signals at the end of the step
//! ([`DamperSignals`]). Models sub-step internally as their stiffness requires.
//!
//! Conventions (see `schemas`): stroke positive in extension (rebound), force positive in
//! tension.
//!
//! ```
//! use damper_proc::{Damper, DamperConfig, StrokeInput};
//! // The C200 comparison damper pulled out at 0.1 m/s for one 1 ms step.
//! let mut d = DamperConfig::from_name("c200").unwrap().build().unwrap();
//! d.initialize(0.0, 0.1);
//! let out = d.step(
//!     &StrokeInput {
//!         stroke_start_m: 0.0,
//!         stroke_end_m: 1e-4,
//!         velocity_start_m_per_s: 0.1,
//!         velocity_end_m_per_s: 0.1,
//!     },
//!     1e-3,
//! );
//! // Tension in rebound: the damper dissipates.
//! assert!(out.force_n > 0.0);
//! ```

pub mod bench;
pub mod config;
pub mod fmi;
pub mod fmu_import;
pub mod hydraulic;
pub mod maxwell;
pub mod participant;
pub mod ssv;

pub use config::DamperConfig;
pub use schemas::wire::DamperSignals;

/// The stroke imposed on a damper over one coupling step: the wire type itself (the damper
/// command's `stroke`), so a command's input reaches the model without a copy.
pub use schemas::wire::StrokeInput;

/// A yaw-damper model.
pub trait Damper: Send {
    /// Implementation name reported in `hello` and the MCAP metadata (for example `maxwell`).
    fn implementation(&self) -> &str;

    /// Sets the state at rest at the given initial stroke and velocity, and returns the outputs
    /// there.
    fn initialize(&mut self, stroke_m: f64, velocity_m_per_s: f64) -> DamperSignals;

    /// Advances the model over one coupling step of `dt_s` seconds and returns the outputs at its
    /// end.
    fn step(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals;

    /// [`Damper::step`], with the interface Jacobian at the end of the step in the outputs
    /// (`dforce_dstroke_n_per_m`, `dforce_dvelocity_ns_per_m`): how the force responds to the
    /// stroke and stroke velocity over the next step of the same length, which the vehicle uses
    /// to integrate the damper's stiff part implicitly (interface-Jacobian coupling). The default
    /// reports zeros (the vehicle then holds the force, as in Jacobi); models override it
    /// analytically or with [`directional_jacobian`]. Never changes the step itself: the force
    /// is bit-identical to `step`'s.
    fn step_with_jacobian(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        self.step(input, dt_s)
    }
}

/// Stroke perturbation of [`directional_jacobian`], m: 1 µm, about 1e-3 of the strokes on the
/// track, small enough for the linearisation and large against the integrator's round-off.
pub const JACOBIAN_STROKE_PERTURBATION_M: f64 = 1e-6;

/// The interface Jacobian of a model that has no analytic one: steps `model`, then steps a copy
/// of its state from before the step with the end stroke moved by
/// [`JACOBIAN_STROKE_PERTURBATION_M`] (the perturbation ramps in over the step, as a stroke
/// deviation the vehicle produces would); ∂F/∂s is the force difference over the perturbation,
/// the discrete-step stiffness. ∂F/∂v is reported 0: the models that use this (the hydraulic
/// damper) compute the force from chamber pressures, which are state, not from the velocity.
/// Costs one extra step on a copy.
pub fn directional_jacobian<D: Damper + Clone>(
    model: &mut D,
    input: &StrokeInput,
    dt_s: f64,
) -> DamperSignals {
    let mut probe = model.clone();
    let mut out = model.step(input, dt_s);
    let perturbed = StrokeInput {
        stroke_end_m: input.stroke_end_m + JACOBIAN_STROKE_PERTURBATION_M,
        ..*input
    };
    let f = probe.step(&perturbed, dt_s).force_n;
    out.dforce_dstroke_n_per_m = (f - out.force_n) / JACOBIAN_STROKE_PERTURBATION_M;
    out.dforce_dvelocity_ns_per_m = 0.0;
    out
}

/// Errors of building a model from its configuration.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Config(#[from] schemas::validate::ConfigError),
    #[error("damper model `{0}` is not served by this library: {1}")]
    NotBuildable(String, String),
    /// An FMU damper that did not open, load or instantiate (the FMU host's message, which
    /// names the file).
    #[error("{0}")]
    Fmu(String),
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn hermite_interpolation_reproduces_a_cubic_exactly() {
        // x(t) = 1 + 2t - t^2 + 0.5 t^3 on [0, 0.2]
        let x = |t: f64| 1.0 + 2.0 * t - t * t + 0.5 * t * t * t;
        let v = |t: f64| 2.0 - 2.0 * t + 1.5 * t * t;
        let dt = 0.2;
        let inp = StrokeInput {
            stroke_start_m: x(0.0),
            stroke_end_m: x(dt),
            velocity_start_m_per_s: v(0.0),
            velocity_end_m_per_s: v(dt),
        };
        for k in 0..=10 {
            let s = k as f64 / 10.0;
            let (xi, vi) = inp.at(s, dt);
            assert_relative_eq!(xi, x(s * dt), epsilon = 1e-14);
            assert_relative_eq!(vi, v(s * dt), epsilon = 1e-13);
        }
    }

    /// `step_with_jacobian` never changes the step: for every model its force (and every other
    /// output but the two derivatives) is bit-identical to `step`'s on the same inputs, and the
    /// derivatives are the documented ones (Maxwell: k/(1 + k h/(2c)) below blow-off; dashpot: c;
    /// hydraulic: a finite, non-negative stiffness).
    #[test]
    fn step_with_jacobian_steps_exactly_like_step() {
        let h = 1e-3;
        // Every model that can be built by name (the real list: a new one is checked too).
        for name in DamperConfig::names() {
            let cfg = DamperConfig::from_name(name).unwrap();
            let (mut a, mut b) = (cfg.build().unwrap(), cfg.build().unwrap());
            a.initialize(0.0, 0.0);
            b.initialize(0.0, 0.0);
            for n in 0..200 {
                let t0 = n as f64 * h;
                let x = |t: f64| 2e-3 * (2.0 * std::f64::consts::PI * 2.0 * t).sin();
                let v = |t: f64| {
                    2e-3 * 4.0 * std::f64::consts::PI * (2.0 * std::f64::consts::PI * 2.0 * t).cos()
                };
                let inp = StrokeInput {
                    stroke_start_m: x(t0),
                    stroke_end_m: x(t0 + h),
                    velocity_start_m_per_s: v(t0),
                    velocity_end_m_per_s: v(t0 + h),
                };
                let sa = a.step(&inp, h);
                let sb = b.step_with_jacobian(&inp, h);
                let strip = |s: DamperSignals| DamperSignals {
                    dforce_dstroke_n_per_m: 0.0,
                    dforce_dvelocity_ns_per_m: 0.0,
                    ..s
                };
                assert_eq!(strip(sa), strip(sb), "{name} step {n}");
                assert!(
                    sb.dforce_dstroke_n_per_m.is_finite() && sb.dforce_dstroke_n_per_m >= 0.0,
                    "{name}: {sb:?}"
                );
            }
        }
        // The analytic values.
        let mut m = maxwell::Maxwell::new(maxwell::MaxwellParams::preset(800e3), "c800");
        m.initialize(0.0, 0.0);
        let s = m.step_with_jacobian(&StrokeInput::extrapolated(0.0, 1e-3, h), h);
        assert_relative_eq!(
            s.dforce_dstroke_n_per_m,
            {
                let k = maxwell::PRESET_SERIES_STIFFNESS_N_PER_M;
                k / (1.0 + k * h / (2.0 * 800e3))
            },
            max_relative = 1e-12
        );
        let mut d = maxwell::LinearDashpot::new(maxwell::LinearParams {
            damping_ns_per_m: 5e4,
        });
        assert_eq!(
            d.step_with_jacobian(&StrokeInput::extrapolated(0.0, 1e-3, h), h)
                .dforce_dvelocity_ns_per_m,
            5e4
        );
    }
}
