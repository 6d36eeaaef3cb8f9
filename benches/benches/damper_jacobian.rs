//! Cost of the hydraulic damper's interface Jacobian: one FSD damper at a 1 ms
//! coupling step, plain `step` against `step_with_jacobian` with the analytic sensitivities, and
//! against the finite-difference Jacobian it replaced (`directional_jacobian`: a second full step
//! on a copy).
//!
//! `cargo bench -p benches --bench damper_jacobian`. A bench binary, not criterion: the three
//! variants alternate in every round (11 rounds, one simulated second each per point), so a
//! change of the machine's load hits all three alike; printed are the median wall time per
//! simulated second of each and the median over the rounds of each round's ratio to `step`.

use damper_proc::bench::{BenchPoint, bench_step_input, bench_stroke};
use damper_proc::hydraulic::{HydraulicDamper, HydraulicParams};
use damper_proc::{Damper, directional_jacobian};
use std::hint::black_box;
use std::time::Instant;

#[derive(Clone, Copy)]
enum Variant {
    Plain,
    Analytic,
    FiniteDifference,
}

fn one_second(point: &BenchPoint, dt: f64, v: Variant) -> f64 {
    let mut d = HydraulicDamper::new(HydraulicParams::default(), true);
    let (x0, v0) = bench_stroke(point, 0.0);
    d.initialize(x0, v0);
    let n = (1.0 / dt).round() as usize;
    let mut acc = 0.0;
    for k in 0..n {
        let inp = bench_step_input(point, k as u64, dt);
        let s = match v {
            Variant::Plain => d.step(&inp, dt),
            Variant::Analytic => d.step_with_jacobian(&inp, dt),
            Variant::FiniteDifference => directional_jacobian(&mut d, &inp, dt),
        };
        acc += s.force_n + s.dforce_dstroke_n_per_m;
    }
    acc
}

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument selects points by name.
    let args: Vec<String> = std::env::args().skip(1).collect();
    let variants = ["plain", "analytic", "fd"];
    let filter = args
        .iter()
        .find(|a| !a.starts_with('-') && !variants.contains(&a.as_str()))
        .cloned();
    // `--once VARIANT`: one simulated second of the selected points with one variant (plain,
    // analytic, fd), for an instruction count (`valgrind --tool=callgrind`), which does not
    // depend on the machine's load.
    let once = args
        .iter()
        .position(|a| a == "--once")
        .and_then(|i| args.get(i + 1))
        .map(|v| match v.as_str() {
            "plain" => Variant::Plain,
            "analytic" => Variant::Analytic,
            "fd" => Variant::FiniteDifference,
            other => panic!("--once {other}: expected plain, analytic or fd"),
        });
    let fsd = damper_proc::DamperConfig::from_name("fsd").expect("fsd is a model name");
    let points = [
        // The reference bench's static point: blow-off and FSD switching every half cycle.
        BenchPoint::new("static_25mm_0.637Hz", "static", fsd.clone(), 0.025, 0.637),
        // A dynamic point.
        BenchPoint::new("dynamic_2mm_10Hz", "dynamic", fsd.clone(), 0.002, 10.0),
        // The strokes on the track: 0.7-1.9 mm rms at the carbody and bogie modes.
        BenchPoint::new("track_like_2mm_1.5Hz", "dynamic", fsd, 0.002, 1.5),
    ];
    let dt = 1e-3;
    if let Some(v) = once {
        for p in &points {
            if filter.as_deref().is_none_or(|f| p.label.contains(f)) {
                black_box(one_second(p, dt, v));
            }
        }
        return;
    }
    let rounds = 11;
    println!(
        "hydraulic FSD damper, 1 ms coupling step, {rounds} alternating rounds of one simulated second"
    );
    println!(
        "| point | step, ms per s | analytic Jacobian | ratio | finite-difference Jacobian | ratio |"
    );
    println!("| --- | ---: | ---: | ---: | ---: | ---: |");
    for p in &points {
        if filter.as_deref().is_some_and(|f| !p.label.contains(f)) {
            continue;
        }
        black_box(one_second(p, dt, Variant::Plain)); // warm-up
        let (mut t, mut ra, mut rf) = ([vec![], vec![], vec![]], vec![], vec![]);
        for _ in 0..rounds {
            let mut round = [0.0; 3];
            for (i, v) in [Variant::Plain, Variant::Analytic, Variant::FiniteDifference]
                .into_iter()
                .enumerate()
            {
                let start = Instant::now();
                black_box(one_second(p, dt, v));
                round[i] = start.elapsed().as_secs_f64();
                t[i].push(round[i]);
            }
            ra.push(round[1] / round[0]);
            rf.push(round[2] / round[0]);
        }
        let [t0, t1, t2] = t.map(median);
        println!(
            "| {} | {:.2} | {:.2} | {:.3} | {:.2} | {:.3} |",
            p.label,
            t0 * 1e3,
            t1 * 1e3,
            median(ra),
            t2 * 1e3,
            median(rf)
        );
    }
}
