//! `orchestrator stability`: the linear and the nonlinear analysis of the same model
//! agree, and bad input is refused by name.
use std::time::Duration;
use tests::{TestRun, output_within};

fn csv(path: &std::path::Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

/// On the default scenario (λe 0.04) with C800 at 200 km/h, the carbody mode's growth rate and
/// frequency fitted from the nonlinear run after the kick equal those of the linearisation of
/// the same model (its contact table and creep law, `--compare-contacts`) within 0.05 1/s and
/// 0.03 Hz: the time domain and the eigenvalues of one model, two independent computations.
#[test]
fn the_nonlinear_carbody_decay_is_the_linearised_models() {
    let run = TestRun::new("stability");
    let out = run.path("out");
    let o = output_within(
        run.tool(&[
            "stability",
            "--damper",
            "all=c800",
            "--speeds",
            "180:200:20",
            "--nonlinear-speeds",
            "200:200:40",
            "--duration",
            "14",
            "--step",
            "0.001",
            "--compare-contacts",
            "--out",
            out.to_str().unwrap(),
        ]),
        Duration::from_secs(120),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let lin = csv(&out.join("linear.csv"));
    // Two speeds, two mode kinds, three contacts.
    assert_eq!(lin.len(), 12, "{lin:?}");
    let l = lin
        .iter()
        .find(|r| r[0] == "scenario" && r[2] == "200" && r[3] == "carbody-lateral")
        .unwrap();
    let (f_lin, s_lin): (f64, f64) = (l[4].parse().unwrap(), l[6].parse().unwrap());
    let nl = csv(&out.join("nonlinear.csv"));
    assert_eq!(nl.len(), 1);
    let (s_nl, f_nl): (f64, f64) = (nl[0][4].parse().unwrap(), nl[0][5].parse().unwrap());
    println!(
        "carbody at 200 km/h: linearised σ {s_lin} 1/s at {f_lin} Hz, nonlinear σ {s_nl} 1/s at {f_nl} Hz"
    );
    assert!((s_nl - s_lin).abs() < 0.05, "σ {s_nl} against {s_lin}");
    assert!((f_nl - f_lin).abs() < 0.03, "f {f_nl} against {f_lin}");
    for f in [
        "stability.json",
        "root_locus.png",
        "nonlinear.png",
        "kick.csv",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    run.assert_clean();
}

#[test]
fn bad_stability_options_exit_2_naming_the_option() {
    let run = TestRun::new("stability-bad");
    for (args, named) in [
        (vec!["--speeds", "400:100:20"], "--speeds 400:100:20"),
        (vec!["--speeds", "1:2"], "--speeds 1:2"),
        (vec!["--duration", "1"], "--duration 1"),
        (vec!["--conicity", "3"], "--conicity 3"),
        (
            vec!["--damper", "front-left=c200"],
            "differ between positions",
        ),
    ] {
        let out = run.path("bad");
        let mut a = vec!["stability", "--out", out.to_str().unwrap()];
        a.extend(args.iter());
        let o = output_within(run.tool(&a), Duration::from_secs(30));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(named), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}: nothing written");
    }
    run.assert_clean();
}
