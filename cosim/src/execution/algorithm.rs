//! The coupling algorithms: what each participant is sent for step n, from what both sides
//! returned at the end of step n − 1 (the [`Interface`]). One function per question; the loop
//! in `execution` only sends, collects and checks.
//!
//! Step n (from t_n to t_n + dt):
//! * **Jacobi**: the vehicle gets F_n held over the step; each damper gets the stroke
//!   extrapolated from (x_n, v_n) at constant velocity; all step in parallel.
//! * **Gauss-Seidel** (vehicle first): the vehicle steps with F_n held and returns (x_{n+1},
//!   v_{n+1}); then the dampers step on the stroke interpolated (cubic Hermite) between
//!   (x_n, v_n) and (x_{n+1}, v_{n+1}).
//! * **Interface Jacobian** (linear-implicit): the Jacobi schedule, the dampers asked for their
//!   interface Jacobian (∂F/∂s, ∂F/∂v); the vehicle applies
//!   `F_n + ∂F/∂s (s − s_ref) + ∂F/∂v (v − v_ref)` inside its own sub-steps, `s_ref, v_ref` the
//!   stroke and velocity the damper computed F_n at (the Jacobi extrapolation), so the
//!   extrapolation error is corrected at once and the damper's stiffness is integrated
//!   implicitly by the vehicle. The part of the force change that is not the stroke's — the
//!   relaxation of a Maxwell element through its dashpot, the valves' flow in a hydraulic damper
//!   — is carried over the step as the damper's own last rate,
//!   `Ḟ_free = (F_n − F_{n−1} − ∂F/∂s (s_ref,n − s_ref,n−1)) / h`: the vehicle's force runs from
//!   F_n to F_n + Ḟ_free h (the two force fields of the command) plus the stroke correction.
//!   Without it the relaxation lags one step, a first-order error of k h / (2 c) (2.5 % for C200
//!   at 1 ms).

use super::Clock;
use schemas::Algorithm;
use schemas::wire::{
    DamperCommand, DamperSignals, StrokeInput, VehicleCommand, VehicleSignals, flags, kind,
};

/// The order in which the participants of a step run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Schedule {
    /// Vehicle and dampers in parallel on the outputs of t_n.
    Parallel,
    /// The vehicle first, then the dampers on its t_{n+1} outputs.
    VehicleFirst,
}

pub(crate) fn schedule(a: Algorithm) -> Schedule {
    match a {
        Algorithm::Jacobi | Algorithm::InterfaceJacobian => Schedule::Parallel,
        Algorithm::GaussSeidel => Schedule::VehicleFirst,
    }
}

/// One damper's last output, with the stroke and velocity it was computed at.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct DamperState {
    pub signals: DamperSignals,
    pub stroke_m: f64,
    pub velocity_m_per_s: f64,
    /// The part of the last step's force change not explained by ∂F/∂s times the stroke change,
    /// per second (interface Jacobian only; 0 after initialisation), N/s.
    pub free_rate_n_per_s: f64,
}

impl DamperState {
    /// The state after a step of `dt_s` that drove the damper from `prev`'s stroke to
    /// `stroke_m` and returned `signals`.
    pub(super) fn after(
        prev: &DamperState,
        signals: DamperSignals,
        stroke_m: f64,
        velocity_m_per_s: f64,
        dt_s: f64,
    ) -> Self {
        let k = signals.dforce_dstroke_n_per_m;
        let free_rate_n_per_s = if k != 0.0 || signals.dforce_dvelocity_ns_per_m != 0.0 {
            (signals.force_n
                - prev.signals.force_n
                - k * (stroke_m - prev.stroke_m)
                - signals.dforce_dvelocity_ns_per_m * (velocity_m_per_s - prev.velocity_m_per_s))
                / dt_s
        } else {
            0.0
        };
        Self {
            signals,
            stroke_m,
            velocity_m_per_s,
            free_rate_n_per_s,
        }
    }
}

/// What the coupling knows at t_n: the vehicle's outputs and each damper's (by position).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Interface {
    pub vehicle: VehicleSignals,
    pub dampers: [DamperState; 4],
}

impl Interface {
    /// The damper forces at t_n by position (0 where no damper is).
    pub(super) fn forces(&self) -> [f64; 4] {
        std::array::from_fn(|i| self.dampers[i].signals.force_n)
    }
}

/// The vehicle's command for step n.
pub(crate) fn vehicle_command(
    a: Algorithm,
    at: &Interface,
    n: u64,
    clock: &Clock,
) -> VehicleCommand {
    let mut c = VehicleCommand::new(kind::STEP, n, clock.t(n).as_ns(), clock.dt.as_ns());
    let f = &mut c.forces;
    f.damper_force_start_n = at.forces();
    f.damper_force_end_n = f.damper_force_start_n;
    if a == Algorithm::InterfaceJacobian {
        let h = clock.dt.as_secs_f64();
        for (i, d) in at.dampers.iter().enumerate() {
            f.damper_force_end_n[i] = d.signals.force_n + d.free_rate_n_per_s * h;
            f.damper_stiffness_n_per_m[i] = d.signals.dforce_dstroke_n_per_m;
            f.damper_damping_ns_per_m[i] = d.signals.dforce_dvelocity_ns_per_m;
            f.damper_stroke_ref_m[i] = d.stroke_m;
            f.damper_velocity_ref_m_per_s[i] = d.velocity_m_per_s;
        }
    }
    c
}

/// The command of the damper at position index `k` for step n; `vehicle_end` is the vehicle's
/// t_{n+1} output under [`Schedule::VehicleFirst`].
pub(crate) fn damper_command(
    a: Algorithm,
    at: &Interface,
    k: usize,
    n: u64,
    clock: &Clock,
    vehicle_end: Option<&VehicleSignals>,
) -> DamperCommand {
    let mut c = DamperCommand::new(kind::STEP, n, clock.t(n).as_ns(), clock.dt.as_ns());
    let (x, v) = (
        at.vehicle.damper_stroke_m[k],
        at.vehicle.damper_velocity_m_per_s[k],
    );
    c.stroke = match (schedule(a), vehicle_end) {
        (Schedule::VehicleFirst, Some(e)) => StrokeInput {
            stroke_start_m: x,
            stroke_end_m: e.damper_stroke_m[k],
            velocity_start_m_per_s: v,
            velocity_end_m_per_s: e.damper_velocity_m_per_s[k],
        },
        _ => StrokeInput::extrapolated(x, v, clock.dt.as_secs_f64()),
    };
    if a == Algorithm::InterfaceJacobian {
        c.flags |= flags::JACOBIAN;
    }
    c
}

/// The forces the vehicle applied at fraction `frac` of the step given by `cmd` (by position),
/// where its own damper strokes and velocities were those of `at` (the same rule the vehicle
/// uses, [`schemas::wire::ForceInput::applied`]).
pub(crate) fn applied_forces(cmd: &VehicleCommand, frac: f64, at: &VehicleSignals) -> [f64; 4] {
    let f = &cmd.forces;
    std::array::from_fn(|k| {
        f.applied(
            k,
            frac,
            at.damper_stroke_m[k],
            at.damper_velocity_m_per_s[k],
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::time::SimDuration;

    /// A 1 ms clock.
    const MS: Clock = Clock {
        dt: SimDuration::from_ns(1_000_000),
        steps: 10,
    };

    fn iface() -> Interface {
        let mut at = Interface::default();
        at.vehicle.damper_stroke_m = [1e-3, 2e-3, 3e-3, 4e-3];
        at.vehicle.damper_velocity_m_per_s = [0.01, -0.02, 0.03, -0.04];
        for (i, d) in at.dampers.iter_mut().enumerate() {
            d.signals.force_n = 100.0 * (i as f64 + 1.0);
            d.signals.dforce_dstroke_n_per_m = 1e7;
            d.signals.dforce_dvelocity_ns_per_m = 5e3;
            d.stroke_m = at.vehicle.damper_stroke_m[i] - 1e-5;
            d.velocity_m_per_s = at.vehicle.damper_velocity_m_per_s[i];
        }
        at
    }

    #[test]
    fn jacobi_holds_the_force_and_extrapolates_the_stroke() {
        let at = iface();
        let v = vehicle_command(Algorithm::Jacobi, &at, 3, &MS);
        assert_eq!(v.forces.damper_force_start_n, [100.0, 200.0, 300.0, 400.0]);
        assert_eq!(v.forces.damper_force_end_n, v.forces.damper_force_start_n);
        assert_eq!(v.forces.damper_stiffness_n_per_m, [0.0; 4]);
        let d = damper_command(Algorithm::Jacobi, &at, 1, 3, &MS, None);
        assert_eq!(
            (d.stroke.stroke_start_m, d.stroke.velocity_start_m_per_s),
            (2e-3, -0.02)
        );
        assert!((d.stroke.stroke_end_m - (2e-3 - 0.02e-3)).abs() < 1e-18);
        assert_eq!(d.flags, 0);
        // The vehicle applies exactly F_n whatever its stroke.
        assert_eq!(applied_forces(&v, 0.7, &at.vehicle)[2], 300.0);
    }

    #[test]
    fn gauss_seidel_drives_the_dampers_to_the_vehicles_new_state() {
        let at = iface();
        let mut end = at.vehicle;
        end.damper_stroke_m[0] = 9e-3;
        end.damper_velocity_m_per_s[0] = 0.5;
        let d = damper_command(Algorithm::GaussSeidel, &at, 0, 0, &MS, Some(&end));
        assert_eq!(
            (d.stroke.stroke_end_m, d.stroke.velocity_end_m_per_s),
            (9e-3, 0.5)
        );
    }

    #[test]
    fn interface_jacobian_corrects_the_force_by_the_strokes_deviation() {
        let at = iface();
        let v = vehicle_command(Algorithm::InterfaceJacobian, &at, 0, &MS);
        let d = damper_command(Algorithm::InterfaceJacobian, &at, 0, 0, &MS, None);
        assert_eq!(d.flags & flags::JACOBIAN, flags::JACOBIAN);
        // F + K (s − s_ref) + C (v − v_ref) with s − s_ref = 1e-5 m, v = v_ref: 100 + 1e7·1e-5.
        assert!((applied_forces(&v, 0.0, &at.vehicle)[0] - 200.0).abs() < 1e-9);
        let mut moved = at.vehicle;
        moved.damper_velocity_m_per_s[0] += 0.01;
        assert!((applied_forces(&v, 1.0, &moved)[0] - (200.0 + 5e3 * 0.01)).abs() < 1e-9);
    }
}
