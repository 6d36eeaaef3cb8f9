//! FMI 3.0 import: `model = "fmu"` with an FMI 3.0 co-simulation FMU, the version taken from its
//! model description (the same mapping fields as FMI 2.0). A third-party FMU built by another
//! project's FMI 3.0 exporter (pythonfmu3, PyPI `pythonfmu3`) runs in the co-simulation and gives
//! the native model's forces bit for bit; bad FMI 3.0 FMUs are refused before the run, naming the
//! problem.
//!
//! The interpreter is `$YAWDAMP_PYTHON`, default `<repo>/.venv/bin/python3`; without it the
//! pythonfmu3 test prints `SKIP: …` and passes (unless `YAWDAMP_REQUIRE_PYTHON` is set, as in
//! CI). The bad-input test needs no Python (its FMUs are written here, their library compiled
//! with the C compiler).

use super::fmi::{
    RUN_STEPS, assert_fmu_dashpot_is_the_linear_damper, python_runtime_for_a_host, run_scenario,
    scenario,
};
use damper_proc::DamperConfig;
use damper_proc::fmu_import::{FmuParams, FmuStart};
use schemas::Position;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;
use tests::{TestRun, output_within, python, read_mcap, repo};

/// Builds tests/fmu/LinearDashpot3.py with pythonfmu3's own exporter and checks that the FMU is
/// FMI 3.0 (`fmiVersion="3.0"`, an `instantiationToken`, `<Float64>` variables, its library only
/// in `binaries/x86_64-linux/`), so that a run of it goes through the FMI 3.0 path.
fn build_linear_dashpot3(py: &Path, run: &TestRun) -> PathBuf {
    let dir = run.path("pythonfmu3");
    let mut build = Command::new(py);
    build.args([
        "-m",
        "pythonfmu3",
        "build",
        "-f",
        repo().join("tests/fmu/LinearDashpot3.py").to_str().unwrap(),
        "-d",
        dir.to_str().unwrap(),
    ]);
    let o = output_within(build, Duration::from_secs(60));
    assert!(
        o.status.success(),
        "pythonfmu3 build (`.venv/bin/pip install --no-deps -r tools/requirements-nodeps.txt`): {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let fmu = dir.join("LinearDashpot3.fmu");
    {
        let mut z = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
        let mut md = String::new();
        z.by_name("modelDescription.xml")
            .unwrap()
            .read_to_string(&mut md)
            .unwrap();
        for want in [
            r#"fmiVersion="3.0""#,
            "instantiationToken=",
            r#"<Float64 name="force_n""#,
        ] {
            assert!(md.contains(want), "an FMI 3.0 description: {want}: {md}");
        }
        let names: Vec<String> = z.file_names().map(|n| n.unwrap().into_owned()).collect();
        assert!(
            names.contains(&"binaries/x86_64-linux/LinearDashpot3.so".to_string()),
            "{names:?}"
        );
        assert!(
            !names.iter().any(|n| n.starts_with("binaries/linux64/")),
            "no FMI 2.0 platform folder: {names:?}"
        );
    }
    fmu
}

/// A third-party FMI 3.0 FMU as a damper: a linear dashpot F = c·v written as a pythonfmu3
/// slave (`tests/fmu/LinearDashpot3.py`) and built into an FMI 3.0 co-simulation FMU by
/// pythonfmu3 (PyPI `pythonfmu3`, another project's exporter and C++ wrapper; checked to be FMI
/// 3.0, [`build_linear_dashpot3`]), imported at front-left with its damping set through
/// `parameters`. Then as the FMI 2.0 test of `fmi.rs`: the logged force is c times the logged stroke velocity, exactly, at every step
/// (under Jacobi the damper is sent a constant velocity over the step), and every force at every
/// position and step is bit-identical to an independent run with this project's native `linear`
/// damper of the same c at that position.
///
/// pythonfmu3's wrapper needs the Python runtime in the host process, like pythonfmu's:
/// `LD_PRELOAD` of the venv interpreter's `libpython` and its `site-packages` on `PYTHONPATH`; a
/// Python built without a shared libpython skips the test.
#[test]
fn a_third_party_pythonfmu_damper_runs_in_the_cosimulation_and_matches_the_closed_form() {
    let Some(py) = python() else { return };
    let run = TestRun::new("fmi3-3rdparty");
    let Some((libpython, site)) = python_runtime_for_a_host(&py) else {
        return;
    };
    let fmu = build_linear_dashpot3(&py, &run);
    let c = 2.0e5;
    let mut p = FmuParams::new(&fmu);
    p.parameters
        .insert("damping_ns_per_m".into(), FmuStart::Real(c));
    let env = [
        ("LD_PRELOAD", libpython.as_str()),
        ("PYTHONPATH", site.as_str()),
    ];
    let (peak, _) = assert_fmu_dashpot_is_the_linear_damper(&run, "pythonfmu3", p, c, &env);
    assert!(peak > 10.0, "the run loads the damper (peak {peak} N)");
    println!(
        "pythonfmu3 LinearDashpot3 FMI 3.0 FMU at front-left: {RUN_STEPS} steps, F = c·v exactly (peak {peak:.1} N), all 4 positions bit-identical to the native linear damper"
    );
    run.assert_clean();
}

/// The model description of the hand-made FMI 3.0 FMUs below: a dashpot with the conventional
/// variable names, `force_n` as `FORCE` (a scalar, or an array with a `<Dimension>`).
fn description(version: &str, interface: &str, force: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="{version}" modelName="Dashpot3" instantiationToken="{{8c4e810f-3df3-4a00-8276-176fa3c9f000}}">
  <{interface} modelIdentifier="Dashpot3"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="stroke_m" valueReference="1" causality="input" start="0"/>
    <Float64 name="stroke_velocity_mps" valueReference="2" causality="input" start="0"/>
    {force}
    <Float64 name="damping_ns_per_m" valueReference="4" causality="parameter" variability="tunable" start="1e5"/>
    <UInt64 name="n" valueReference="5" causality="structuralParameter" variability="fixed" start="2"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3"/>
  </ModelStructure>
</fmiModelDescription>
"#
    )
}

/// Writes an FMU of `entries` (name, bytes).
fn write_fmu(path: &Path, entries: &[(&str, &[u8])]) {
    let mut z = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    for (name, bytes) in entries {
        z.start_file(*name, zip::write::SimpleFileOptions::default())
            .unwrap();
        z.write_all(bytes).unwrap();
    }
    z.finish().unwrap();
}

/// Bad FMI 3.0 FMUs are refused before the run: exit 2, the message naming the position, the
/// file and the problem, no log written. The FMUs are written here: an FMI 3.0 description and an
/// ELF shared library compiled with the C compiler that exports no FMI function. Refused by the
/// check of the archive and description (no library loaded): the mapped force variable missing,
/// the force an array (a `<Dimension>` child), a model-exchange-only FMU, the library in FMI 2.0's
/// platform folder (`binaries/linux64`) instead of FMI 3.0's (`binaries/x86_64-linux`), FMI 1.0.
/// Refused by the probe, which loads the library the FMI 3.0 way in the damper process (and
/// in-process with `--in-process`): the library without `fmi3InstantiateCoSimulation`. Nothing
/// is left in the run's temporary directory (a private `TMPDIR`).
#[test]
fn bad_fmi3_fmus_exit_2_naming_file_and_problem_before_the_run() {
    let run = TestRun::new("fmi3-badfmu");
    let src = run.path("notfmi.c");
    std::fs::write(&src, "int yawdamp_not_an_fmu(void) { return 3; }\n").unwrap();
    let so = run.path("Dashpot3.so");
    let o = Command::new("cc")
        .args(["-shared", "-fPIC", "-o"])
        .arg(&so)
        .arg(&src)
        .output()
        .expect("cc");
    assert!(
        o.status.success(),
        "cc: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let lib = std::fs::read(&so).unwrap();
    let scalar = r#"<Float64 name="force_n" valueReference="3" causality="output"/>"#;
    let array = r#"<Float64 name="force_n" valueReference="3" causality="output"><Dimension valueReference="5"/></Float64>"#;
    let fmi3_lib = "binaries/x86_64-linux/Dashpot3.so";
    let fmu = |name: &str, md: String, lib_entry: &str| {
        let path = run.path(&format!("{name}.fmu"));
        write_fmu(
            &path,
            &[("modelDescription.xml", md.as_bytes()), (lib_entry, &lib)],
        );
        path
    };
    let good_md = description("3.0", "CoSimulation", scalar);
    let good = fmu("good", good_md.clone(), fmi3_lib);
    let missing = FmuParams {
        force_output: "axial_force".into(),
        ..FmuParams::new(&good)
    };
    let cases: [(&str, FmuParams, &str); 6] = [
        (
            "missing",
            missing,
            "force_output `axial_force`: no such variable in the model description",
        ),
        (
            "array",
            FmuParams::new(fmu(
                "array",
                description("3.0", "CoSimulation", array),
                fmi3_lib,
            )),
            "force_output `force_n`: an array (with 1 <Dimension>), expected a scalar variable",
        ),
        (
            "me",
            FmuParams::new(fmu(
                "me",
                description("3.0", "ModelExchange", scalar),
                fmi3_lib,
            )),
            "model exchange only: the FMU has no CoSimulation interface",
        ),
        (
            "fmi2folder",
            FmuParams::new(fmu(
                "fmi2folder",
                good_md.clone(),
                "binaries/linux64/Dashpot3.so",
            )),
            "no binary for this platform: binaries/x86_64-linux/Dashpot3.so is missing in the FMU",
        ),
        (
            "fmi1",
            FmuParams::new(fmu(
                "fmi1",
                description("1.0", "CoSimulation", scalar),
                fmi3_lib,
            )),
            "FMI version \"1.0\": only FMI 2.0 and 3.0 co-simulation FMUs are supported",
        ),
        (
            "nofmi3",
            FmuParams::new(&good),
            "the FMU's library has no function fmi3InstantiateCoSimulation",
        ),
    ];
    for (name, p, problem) in cases {
        let file = p.path.display().to_string();
        let sc = scenario(Some((Position::RearLeft, DamperConfig::Fmu(p))));
        let probe = name == "nofmi3";
        let variants: &[(&str, &[&str])] = if probe {
            &[("multi", &[]), ("inproc", &["--in-process"])]
        } else {
            &[("multi", &[])]
        };
        for (how, args) in variants {
            let tag = format!("{name}-{how}");
            let tmp = run.path(&format!("tmp-{tag}"));
            std::fs::create_dir_all(&tmp).unwrap();
            let (code, err, out) =
                run_scenario(&run, &tag, &sc, args, &[("TMPDIR", tmp.to_str().unwrap())]);
            assert_eq!(code, Some(2), "{tag}: {err}");
            assert!(
                err.contains(&file) && err.contains(problem),
                "{tag}: the message names {file} and `{problem}`: {err}"
            );
            assert!(
                err.contains("dampers.rear-left"),
                "{tag}: names the position: {err}"
            );
            assert_eq!(
                err.contains("the FMU does not load"),
                probe,
                "{tag}: refused by the probe only when the description is good: {err}"
            );
            assert!(
                !out.exists() && !run.path(&format!("{tag}.mcap.partial")).exists(),
                "{tag}: nothing ran"
            );
            let left: Vec<_> = std::fs::read_dir(&tmp)
                .unwrap()
                .flatten()
                .map(|e| e.path())
                .collect();
            assert!(left.is_empty(), "{tag}: left in TMPDIR: {left:?}");
            println!("{tag}: {}", err.trim());
        }
    }
    run.assert_clean();
}

/// An FMI 3.0 FMU that fails mid-run fails the run like an FMI 2.0 one: the damper reports a
/// non-finite force at that step, the run exits 1 naming the position and the step, the damper
/// process's stderr names the failed call, and the log is marked failed. Two ways, by the test
/// hooks of tests/fmu/LinearDashpot3.py at t = 0.2 s: `fmi3DoStep` asks to end the simulation
/// (`terminateSimulation = true`, with an OK status), and the slave raises an exception, which
/// pythonfmu3's wrapper reports through the host's FMI 3.0 log callback (its message on stderr,
/// with the instance's name) and an error status.
#[test]
fn an_fmi3_fmu_that_fails_mid_run_fails_the_run_naming_position_and_step() {
    let Some(py) = python() else { return };
    let run = TestRun::new("fmi3-midrun");
    let Some((libpython, site)) = python_runtime_for_a_host(&py) else {
        return;
    };
    let fmu = build_linear_dashpot3(&py, &run);
    let cases: [(&str, &str, &[&str]); 2] = [
        (
            "terminate",
            "YAWDAMP_FMU3_TEST_TERMINATE_AT_S",
            &["fmi3DoStep asked to terminate the simulation (terminateSimulation = true)"],
        ),
        (
            "raise",
            "YAWDAMP_FMU3_TEST_RAISE_AT_S",
            &[
                "FMU yawdamp [",
                "yawdamp test hook: LinearDashpot3 raises at t = 0.2",
                "fmi3DoStep returned fmi3",
            ],
        ),
    ];
    for (name, hook, wants) in cases {
        let env = [
            ("LD_PRELOAD", libpython.as_str()),
            ("PYTHONPATH", site.as_str()),
            (hook, "0.2"),
        ];
        let (code, err, out) = run_scenario(
            &run,
            name,
            &scenario(Some((
                Position::RearRight,
                DamperConfig::Fmu(FmuParams::new(&fmu)),
            ))),
            &[],
            &env,
        );
        assert_eq!(code, Some(1), "{name}: {err}");
        assert!(
            err.contains("rear-right"),
            "{name}: names the position: {err}"
        );
        assert!(
            err.contains("step 200") || err.contains("step 199") || err.contains("step 201"),
            "{name}: names the step: {err}"
        );
        for want in wants {
            assert!(err.contains(want), "{name}: names `{want}`: {err}");
        }
        let m = read_mcap(&out);
        assert_eq!(m.status()["outcome"], "failed", "{name}: {:?}", m.status());
        println!("{name}: {}", err.trim());
    }
    run.assert_clean();
}
