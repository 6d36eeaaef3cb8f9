//! Cost of the hydraulic FSD damper: one damper driven at a 1 ms coupling step.
//!
//! `cargo bench -p benches --bench fsd`. Each iteration simulates one second of the reference
//! study's static bench test point 25 mm / 0.637 Hz (blow-off and FSD switching every half cycle)
//! and of a dynamic point 2 mm / 10 Hz; criterion's time per iteration is wall seconds per
//! simulated second, its inverse the real-time factor (target ≥ 200).

use criterion::{Criterion, criterion_group, criterion_main};
use damper_proc::DamperConfig;
use damper_proc::bench::BenchPoint;
use damper_proc::bench::{bench_step_input, bench_stroke};
use std::hint::black_box;

fn simulate_one_second(point: &BenchPoint, dt: f64) -> f64 {
    let mut d = point.model.build().expect("default fsd builds");
    let (x0, v0) = bench_stroke(point, 0.0);
    d.initialize(x0, v0);
    let n = (1.0 / dt).round() as usize;
    let mut f = 0.0;
    for k in 0..n {
        f += d.step(&bench_step_input(point, k as u64, dt), dt).force_n;
    }
    f
}

fn fsd(c: &mut Criterion) {
    let fsd = DamperConfig::from_name("fsd").expect("fsd is a model name");
    let static_point = BenchPoint::new("s", "static", fsd.clone(), 0.025, 0.637);
    let dynamic_point = BenchPoint::new("d", "dynamic", fsd, 0.002, 10.0);
    let mut g = c.benchmark_group("fsd_damper_1ms_coupling");
    g.sample_size(20);
    g.bench_function("one_simulated_second_static_25mm_0.637Hz", |b| {
        b.iter(|| black_box(simulate_one_second(&static_point, 1e-3)))
    });
    g.bench_function("one_simulated_second_dynamic_2mm_10Hz", |b| {
        b.iter(|| black_box(simulate_one_second(&dynamic_point, 1e-3)))
    });
    g.finish();
}

criterion_group!(benches, fsd);
criterion_main!(benches);
