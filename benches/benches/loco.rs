//! Straight 800 m run at 200 km/h, in-process, with four Maxwell C800 dampers computed in the
//! loop (1 ms coupling step, vehicle first then dampers): wall time vs simulated time
//! (14.4 s). Target: ≥ 20× faster than real time on one core.
//!
//! Track: a bench stand-in with sinusoidal alignment (2 mm, 31 m) and vertical (1 mm, 23 m)
//! irregularities, cone λ = 0.04, creep stand-in: the work per step is that of the real run
//! (the contact table and the TB/T 3352 track of `wheelrail` may cost a little more per call).
//!
//! `cargo bench -p benches --bench loco` (in the `benches` crate: the vehicle models do not
//! depend on the damper models).

use criterion::{Criterion, criterion_group, criterion_main};
use damper_proc::Damper;
use damper_proc::maxwell::{Maxwell, MaxwellParams};
use std::hint::black_box;
use std::sync::Arc;
use vehicle_proc::Vehicle;
use vehicle_proc::loco::fixture::{loco_on, run_gauss_seidel};
use vehicle_proc::wheelrail::{TrackGeometry, TrackPoint};

struct SineTrack;

impl TrackGeometry for SineTrack {
    fn at(&self, s: f64) -> TrackPoint {
        let (ka, kv) = (
            2.0 * std::f64::consts::PI / 31.0,
            2.0 * std::f64::consts::PI / 23.0,
        );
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
    let mut loco = loco_on(0.04, Arc::new(SineTrack), SPEED);
    let mut dampers: Vec<Maxwell> = (0..4)
        .map(|_| Maxwell::new(MaxwellParams::preset(800e3), "c800"))
        .collect();
    let start = loco.initialize();
    let steps = (800.0 / SPEED / DT).round() as usize;
    let mut acc = 0.0;
    // The dampers start at zero force (not initialised), as this bench always has.
    run_gauss_seidel(
        &mut loco,
        start,
        [0.0; 4],
        DT,
        steps,
        |i, input, dt| dampers[i].step(input, dt).force_n,
        |s, _| acc += s.carbody_lateral_accel_m_per_s2[0].abs(),
    );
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
    println!(
        "straight 800 m: simulated {sim:.2} s in {wall:.3} s wall → {:.1}× real time",
        sim / wall
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
