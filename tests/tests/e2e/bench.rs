//! The damper bench through the co-simulation.

use damper_proc::bench::{BenchFile, run_in_process};
use orchestrator::runner::RunOptions;
use std::time::Duration;
use tests::{TestRun, bin_dir, output_within, read_mcap};

const SMALL: &str = r#"
coupling_step_s = 0.001
[[points]]
label = "fsd-25mm-1.274Hz"
group = "static"
model = { model = "fsd" }
amplitude_m = 0.025
frequency_hz = 1.274
[[points]]
label = "hyd-25mm-1.274Hz"
group = "static"
model = { model = "hydraulic" }
amplitude_m = 0.025
frequency_hz = 1.274
[[points]]
label = "c800-2mm-5Hz"
group = "dynamic"
model = { model = "c800" }
amplitude_m = 0.002
frequency_hz = 5.0
"#;

/// The bench rig coupled Gauss-Seidel gives the damper the exact sine's end values every step,
/// so the co-simulated trace (damper in its own process) must equal driving the model
/// directly, bit for bit.
#[test]
fn co_simulated_bench_equals_driving_the_model_directly() {
    let run = TestRun::new("bench");
    let file = BenchFile::from_toml(SMALL).unwrap();
    let opts = RunOptions {
        bin_dir: Some(bin_dir()),
        iox_prefix: run.prefix.clone(),
        ..Default::default()
    };
    for p in &file.points {
        let direct = run_in_process(p, file.coupling_step_s).unwrap();
        let mcap = run.path(&format!("{}.mcap", p.label));
        let co =
            orchestrator::studies::bench::run_point(p, file.coupling_step_s, &opts, Some(&mcap))
                .unwrap();
        assert_eq!(co.len(), direct.len(), "{}", p.label);
        for i in 0..co.len() {
            assert_eq!(
                co.signals[i].force_n.to_bits(),
                direct.signals[i].force_n.to_bits(),
                "{} sample {i}",
                p.label
            );
            assert_eq!(
                co.stroke_m[i].to_bits(),
                direct.stroke_m[i].to_bits(),
                "{} sample {i}",
                p.label
            );
        }
        assert_eq!(read_mcap(&mcap).count("/damper/front_left"), co.len() - 1);
    }
    run.assert_clean();
}

#[test]
fn bench_command_writes_results_loops_and_plots() {
    let run = TestRun::new("benchcli");
    let f = run.scenario("bench.toml", SMALL);
    let out = run.path("out");
    let o = output_within(
        run.orchestrator(&[
            "bench",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "2",
        ]),
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for col in [
        "model",
        "amplitude_mm",
        "frequency_hz",
        "dvr_rebound",
        "dvr_compression",
        "dvr",
        "dvr_from_loop",
        "peak_force_rebound_n",
        "peak_force_compression_n",
        "dynamic_stiffness_n_per_m",
        "dynamic_damping_ns_per_m",
    ] {
        assert!(header.contains(&col), "results.csv lacks {col}: {header:?}");
    }
    assert_eq!(csv.lines().count(), 4);
    assert!(out.join("dvr_vs_frequency.png").is_file());
    assert!(out.join("force_velocity.png").is_file());
    assert!(out.join("loops").join("fsd-25mm-1.274Hz.csv").is_file());
    // A bad bench file exits 2 naming the field.
    let bad = run.scenario(
        "bad.toml",
        &SMALL.replace("amplitude_m = 0.002", "amplitude_m = -0.002"),
    );
    let o = output_within(
        run.orchestrator(&[
            "bench",
            bad.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]),
        Duration::from_secs(10),
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("points[2].amplitude_m = -0.002"), "{err}");
    run.assert_clean();
}
