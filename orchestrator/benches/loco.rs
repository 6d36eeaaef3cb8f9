//! Straight 800 m run at 200 km/h, in-process, with four Maxwell C800 dampers computed in the
//! loop (1 ms coupling step, vehicle first then dampers): wall time vs simulated time
//! (14.4 s). Target: ≥ 20× faster than real time on one core.
//!
//! Track: a bench stand-in with sinusoidal alignment (2 mm, 31 m) and vertical (1 mm, 23 m)
//! irregularities, cone λ = 0.04, creep stand-in: the work per step is that of the real run
//! (the contact table and the TB/T 3352 track of `wheelrail` may cost a little more per call).
//!
//! `cargo bench -p orchestrator --bench loco` (here, not in vehicle-proc, since the vehicle
//! models do not depend on the damper models).

use criterion::{Criterion, criterion_group, criterion_main};
use damper_proc::maxwell::{Maxwell, MaxwellParams};
use damper_proc::{Damper, StrokeInput};
use std::hint::black_box;
use std::sync::Arc;
use vehicle_proc::loco::creep_linear::LinearCreep;
use vehicle_proc::loco::{Locomotive, LocomotiveParams};
use vehicle_proc::wheelrail::{ConeContact, TrackGeometry, TrackPoint};
use vehicle_proc::{ForceInput, Vehicle};

struct SineTrack;

impl TrackGeometry for SineTrack {
    fn at(&self, s: f64) -> TrackPoint {
        let (ka, kv) = (2.0 * std::f64::consts::PI / 31.0, 2.0 * std::f64::consts::PI / 23.0);
        TrackPoint {
            alignment_m: 2e-3 * (ka * s).sin(),
            alignment_slope: 2e-3 * ka * (ka * s).cos(),
            vertical_m: 1e-3 * (kv * s).sin(),
            vertical_slope: 1e-3 * kv * (kv * s).cos(),
            ..TrackPoint::default()
        }
    }
    fn length_m(&self) -> f64 {
        800.0 + 2.0 * 5.95
    }
}

const DT: f64 = 1e-3;
const SPEED: f64 = 200.0 / 3.6;

fn run() -> f64 {
    let p = LocomotiveParams::default();
    let contact = Arc::new(ConeContact { conicity: 0.04, radius_m: 0.625, half_gauge_m: 0.7465, hertz_a_per_n13_m: 1.3e-4, hertz_b_per_n13_m: 1.1e-4 });
    let mut loco = Locomotive::new(p, contact, Arc::new(LinearCreep::from_params(&p)), Arc::new(SineTrack), SPEED).expect("valid model");
    let mut dampers: Vec<Maxwell> = (0..4).map(|_| Maxwell::new(MaxwellParams::preset(800e3), "c800")).collect();
    let mut s = loco.initialize();
    let mut f = [0.0; 4];
    let steps = (800.0 / SPEED / DT).round() as usize;
    let mut acc = 0.0;
    for _ in 0..steps {
        let next = loco.step(&ForceInput::held(f), DT);
        for (i, d) in dampers.iter_mut().enumerate() {
            let inp = StrokeInput {
                stroke_start_m: s.damper_stroke_m[i],
                stroke_end_m: next.damper_stroke_m[i],
                velocity_start_m_per_s: s.damper_velocity_m_per_s[i],
                velocity_end_m_per_s: next.damper_velocity_m_per_s[i],
            };
            f[i] = d.step(&inp, DT).force_n;
        }
        s = next;
        acc += s.carbody_lateral_accel_m_per_s2[0].abs();
    }
    acc
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("loco");
    g.sample_size(10);
    g.bench_function("straight_800m_200kmh_c800", |b| b.iter(|| black_box(run())));
    g.finish();
    // Informational real-time factor of one run (criterion's figure above is the reference).
    let t = std::time::Instant::now();
    black_box(run());
    let wall = t.elapsed().as_secs_f64();
    let sim = 800.0 / SPEED;
    println!("straight 800 m: simulated {sim:.2} s in {wall:.3} s wall → {:.1}× real time", sim / wall);
}

criterion_group!(benches, bench);
criterion_main!(benches);
