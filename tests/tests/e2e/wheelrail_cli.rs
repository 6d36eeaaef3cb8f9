//! The wheel–rail commands of the CLI.

use std::time::Duration;
use tests::{TestRun, output_within};

/// A file of `vehicle-proc/data/` (the vendored profiles).
fn data(p: &str) -> String {
    format!("{}/../vehicle-proc/data/{p}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn conicity_of_the_real_profiles_writes_contact_and_conicity_tables() {
    let run = TestRun::new("con");
    let out = run.path("con");
    let o = output_within(
        run.tool(&[
            "conicity",
            "--wheel",
            &data("MBench_S1002_v3.prw"),
            "--rail",
            &data("MBench_UIC60_v3.prr"),
            "--out",
            out.to_str().unwrap(),
        ]),
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let contact = std::fs::read_to_string(out.join("contact.csv")).unwrap();
    let header = contact.lines().find(|l| !l.starts_with('#')).unwrap();
    for c in [
        "y_mm",
        "delta_r_mm",
        "contact_angle_left_rad",
        "contact_angle_right_rad",
        "rolling_radius_left_mm",
        "rolling_radius_right_mm",
        "contact_y_left_mm",
        "contact_y_right_mm",
    ] {
        assert!(
            header.split(',').any(|h| h == c),
            "contact.csv lacks {c}: {header}"
        );
    }
    let con = std::fs::read_to_string(out.join("conicity.csv")).unwrap();
    assert!(
        con.lines().any(|l| l.starts_with("amplitude_mm,conicity")),
        "{con}"
    );
    assert!(out.join("profiles.png").is_file() && out.join("delta_r_conicity.png").is_file());
}

#[test]
fn conicity_of_a_delta_r_file_and_bad_input() {
    let run = TestRun::new("condr");
    // A pure cone of conicity 0.1: Δr = 2 λ y.
    let mut csv = String::from("y_mm,delta_r_mm\n");
    for i in -80..=80 {
        let y = i as f64 * 0.1;
        csv.push_str(&format!("{y},{}\n", 2.0 * 0.1 * y));
    }
    let f = run.scenario("cone.csv", &csv);
    let out = run.path("cone");
    let o = output_within(
        run.tool(&[
            "conicity",
            "--delta-r",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]),
        Duration::from_secs(30),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let at3 = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("3.00"))
        .unwrap();
    assert!(at3.contains("0.1000"), "cone conicity at 3 mm: {at3}");
    let o = output_within(
        run.tool(&["conicity", "--delta-r", "/nonexistent.csv"]),
        Duration::from_secs(10),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent.csv"));
}

#[test]
fn irregularity_command_writes_track_and_psd() {
    let run = TestRun::new("irr");
    let out = run.path("irr");
    let o = output_within(
        run.tool(&[
            "irregularity",
            "--length-m",
            "400",
            "--seed",
            "7",
            "--out",
            out.to_str().unwrap(),
        ]),
        Duration::from_secs(30),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["irregularity.csv", "psd.csv", "psd.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let o = output_within(
        run.tool(&["irregularity", "--spectrum", "martian"]),
        Duration::from_secs(10),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("martian"));
}
