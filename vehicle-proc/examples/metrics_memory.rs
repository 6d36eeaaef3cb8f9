//! Peak memory of the streamed run metrics against the record's length (docs/reliability.md,
//! "Memory against run length"): feeds `MetricsStream` (default `[metrics]` options, the shipped
//! 0.1 ms step) a synthetic record of DURATION_S simulated seconds — carbody and frame lateral
//! accelerations of a few sines plus pseudo-random noise, zero damper outputs — computes the
//! metrics and prints them with the process's peak RSS (`VmHWM` of /proc/self/status). Nothing else
//! runs in the process, so the difference between two durations is the metrics' own. An optional
//! second argument sets `skip_initial_s` (default 2 s, the `[metrics]` default): the shipped
//! default scenario (`scenarios/straight_low_conicity.toml`) skips 3.386 s, which makes its
//! decimated record a prime number of samples at some durations (298 307 at 600 s), and the
//! whole-record FFTs then take rustfft's Bluestein path (far more memory than the mixed-radix path
//! of the 2 s default's lengths). An optional third argument sets `sperling_window_s` (default
//! 0, the `MetricsOptions` default: the whole record; the shipped scenarios set 14.4 s, whose
//! memory is one window's at any duration).
//!
//! ```text
//! cargo run --release -p vehicle-proc --example metrics_memory -- 600
//! /usr/bin/time -f %M target/release/examples/metrics_memory 600
//! /usr/bin/time -f %M target/release/examples/metrics_memory 600 3.386
//! /usr/bin/time -f %M target/release/examples/metrics_memory 600 3.386 14.4
//! ```

use schemas::wire::DamperSignals;
use std::f64::consts::PI;
use vehicle_proc::VehicleSignals;
use vehicle_proc::metrics::{MetricsOptions, MetricsStream};

fn vm_hwm_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

fn main() {
    let duration_s: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(14.0);
    let dt = 1e-4;
    let n = (duration_s / dt).round() as usize;
    let mut opts = MetricsOptions::default();
    if let Some(skip) = std::env::args().nth(2).and_then(|a| a.parse().ok()) {
        opts.skip_initial_s = skip;
    }
    if let Some(window) = std::env::args().nth(3).and_then(|a| a.parse().ok()) {
        opts.sperling_window_s = window;
    }
    let mut s = MetricsStream::with_length(&opts, dt, Some(n)).expect("valid metrics options");
    let d = [DamperSignals::default(); 4];
    let mut v = VehicleSignals {
        speed_m_per_s: 55.6,
        wheel_vertical_force_n: [100e3; 8],
        ..VehicleSignals::default()
    };
    let mut lcg: u64 = 1;
    let mut noise = || {
        lcg = lcg
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (lcg >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for i in 0..n {
        let t = i as f64 * dt;
        v.carbody_lateral_accel_m_per_s2 = [
            0.3 * (2.0 * PI * 1.8 * t).sin() + 0.05 * (2.0 * PI * 12.0 * t).sin() + 0.05 * noise(),
            0.1 * (2.0 * PI * 2.2 * t).sin(),
        ];
        v.frame_lateral_accel_m_per_s2 = [
            0.8 * (2.0 * PI * 4.0 * t).sin() + 1.5 * (2.0 * PI * 60.0 * t).sin() + 0.3 * noise(),
            0.6 * (2.0 * PI * 7.3 * t).sin() + 0.2 * noise(),
        ];
        v.wheelset_lateral_force_n = [15e3 * (2.0 * PI * 1.8 * t).cos(); 4];
        s.push(&v, &d);
    }
    let q = s.decimation();
    let m = s
        .finish()
        .expect("the record is long enough for the metrics");
    println!(
        "duration {duration_s} s, {n} samples, skip {} s, window {} s, decimation {q}: ride index {:.12}, frame max {:?}",
        opts.skip_initial_s,
        opts.sperling_window_s,
        m.ride_index_lateral,
        m.frame_lateral_accel_max_mps2
    );
    println!(
        "peak RSS (VmHWM) {} kB",
        vm_hwm_kb().map_or("unknown".to_string(), |k| k.to_string())
    );
}
