//! Test fixtures of the locomotive, shared by vehicle-proc's unit tests (`loco/tests.rs`), the
//! tests crate (`tests/tests/e2e/loco_dampers.rs`) and the `loco` bench (`benches/`): the
//! stand-in contact and track geometries that no
//! scenario file expresses, and a plain Gauss-Seidel loop with dampers in it. Not a coupling
//! algorithm: the coupling is the co-simulation engine's (the engine crate's `execution`).

use super::creep_linear::LinearCreep;
use super::{Locomotive, LocomotiveParams};
use crate::wheelrail::{ConeContact, PerfectTangent, TrackGeometry};
use crate::{ForceInput, Vehicle, VehicleSignals};
use schemas::wire::StrokeInput;
use std::sync::Arc;

/// The stand-in contact: a cone of `conicity`, rolling radius 0.625 m (reference locomotive, as in
/// the scenarios' `wheel_radius_m`), half contact distance b0 = 0.7465 m (ASSUMED: a typical value
/// for 200 km/h Bo'-Bo' locomotives, as in the scenarios), Hertz semi-axes at 1 N of 1.3e-4 m and
/// 1.1e-4 m (ASSUMED stand-in values, the ones the locomotive's tests and its bench have always
/// used).
pub fn cone(conicity: f64) -> Arc<ConeContact> {
    Arc::new(ConeContact {
        conicity,
        radius_m: 0.625,
        half_gauge_m: 0.7465,
        hertz_a_per_n13_m: 1.3e-4,
        hertz_b_per_n13_m: 1.1e-4,
    })
}

/// The locomotive with the default parameters on `track` at `speed_m_per_s`, on the stand-in
/// [`cone`] with the linear creep stand-in.
///
/// # Panics
/// If the default parameters do not build a model (a bug).
#[allow(clippy::unwrap_used)] // a fixture: a failure is a failing test
pub fn loco_on(conicity: f64, track: Arc<dyn TrackGeometry>, speed_m_per_s: f64) -> Locomotive {
    let p = LocomotiveParams::default();
    Locomotive::new(
        p,
        cone(conicity),
        Arc::new(LinearCreep::from_params(&p)),
        track,
        speed_m_per_s,
    )
    .unwrap()
}

/// Perfect straight track, 1000 m.
pub fn tangent() -> Arc<dyn TrackGeometry> {
    Arc::new(PerfectTangent { length_m: 1000.0 })
}

/// Runs `vehicle` from its initial state `start` (what `initialize` returned) with four dampers
/// in a plain Gauss-Seidel loop: each step the vehicle first, with the damper forces of the
/// previous step end held (`forces` at the start), then each damper `i` on the vehicle's stroke
/// and velocity over the step, `damper(i, &StrokeInput, dt_s)` returning its force at the end.
/// `each(signals, forces)` sees every step end.
pub fn run_gauss_seidel(
    vehicle: &mut impl Vehicle,
    start: VehicleSignals,
    forces: [f64; 4],
    dt_s: f64,
    steps: usize,
    mut damper: impl FnMut(usize, &StrokeInput, f64) -> f64,
    mut each: impl FnMut(&VehicleSignals, &[f64; 4]),
) {
    let (mut s, mut f) = (start, forces);
    for _ in 0..steps {
        let next = vehicle.step(&ForceInput::held(f), dt_s);
        for (i, fi) in f.iter_mut().enumerate() {
            let input = StrokeInput {
                stroke_start_m: s.damper_stroke_m[i],
                stroke_end_m: next.damper_stroke_m[i],
                velocity_start_m_per_s: s.damper_velocity_m_per_s[i],
                velocity_end_m_per_s: next.damper_velocity_m_per_s[i],
            };
            *fi = damper(i, &input, dt_s);
        }
        s = next;
        each(&s, &f);
    }
}
