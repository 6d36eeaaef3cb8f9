//! Per-step costs of the wheel–rail models: one contact-geometry evaluation from the lookup
//! table (target: well under 1 µs) and one creep-force evaluation. `cargo bench -p benches
//! --bench contact`.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vehicle_proc::wheelrail::creep::KalkerShe;
use vehicle_proc::wheelrail::states::{WheelRailState, contact_table};
use vehicle_proc::wheelrail::track::{Track, TrackSpec};
use vehicle_proc::wheelrail::{ContactGeometry, CreepModel, Creepage, TrackGeometry};

fn benches(c: &mut Criterion) {
    let table = contact_table(WheelRailState::Normal);
    let mut y = 0.0_f64;
    c.bench_function("contact_table_eval", |b| {
        b.iter(|| {
            // sweep the displacement so that the branch predictor and cache see varying rows
            y = if y > 0.008 { -0.008 } else { y + 1.3e-5 };
            black_box(table.eval(black_box(y)))
        })
    });
    let creep = KalkerShe::default();
    let cr = Creepage {
        longitudinal: 1e-3,
        lateral: -2e-3,
        spin_1_per_m: 0.05,
    };
    c.bench_function("creep_forces_kalker_she", |b| {
        b.iter(|| {
            black_box(creep.forces(
                black_box(80e3),
                black_box(6e-3),
                black_box(4e-3),
                black_box(&cr),
            ))
        })
    });
    let track = Track::build(&TrackSpec::default(), None).unwrap_or_else(|e| panic!("{e}"));
    let mut s = 0.0_f64;
    c.bench_function("track_at_with_irregularities", |b| {
        b.iter(|| {
            s = if s > 790.0 { 0.0 } else { s + 0.37 };
            black_box(track.at(black_box(s)))
        })
    });
}

criterion_group!(contact, benches);
criterion_main!(contact);
