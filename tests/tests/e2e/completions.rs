//! Shell completions and man pages generated from the clap definition, and the run's
//! progress when stderr is not a terminal.

use std::process::Command;
use std::time::Duration;
use tests::{TestRun, output_within, repo};

/// `completions bash|zsh|fish`: exit 0, a script that completes every subcommand and a run's
/// options (`--duration`); bash parses it (`bash -n`), and zsh
/// and fish do where they are installed (they are not on the CI machine: said, not skipped
/// silently).
#[test]
fn completions_for_bash_zsh_and_fish_name_every_subcommand() {
    let run = TestRun::new("compl");
    for shell in ["bash", "zsh", "fish"] {
        let o = output_within(run.tool(&["completions", shell]), Duration::from_secs(20));
        assert_eq!(
            o.status.code(),
            Some(0),
            "{shell}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let script = String::from_utf8(o.stdout).unwrap();
        for word in [
            "run",
            "bench",
            "study",
            "report",
            "recover",
            "run-plan",
            "export-fmu",
            "stability",
            "completions",
            "man",
        ] {
            assert!(script.contains(word), "{shell}: `{word}` not completed");
        }
        let duration = if shell == "fish" {
            "-l duration"
        } else {
            "--duration"
        };
        assert!(
            script.contains(duration),
            "{shell}: `{duration}` not completed"
        );
        // The hidden test hooks (`--inject-nan`, `--inject-kill`) are completed too:
        // clap_complete's generators do not filter hidden arguments (upstream behaviour).
        let path = run.path(&format!("orchestrator.{shell}"));
        std::fs::write(&path, &script).unwrap();
        match Command::new(shell).arg("-n").arg(&path).output() {
            Ok(c) => assert!(
                c.status.success(),
                "{shell} -n: {}",
                String::from_utf8_lossy(&c.stderr)
            ),
            Err(e) => println!("{shell} not installed ({e}): its script's syntax not checked"),
        }
    }
    let o = output_within(run.tool(&["completions", "tcsh"]), Duration::from_secs(20));
    assert_eq!(o.status.code(), Some(2), "an unknown shell is bad input");
}

/// `man --out DIR`: a page per subcommand and one for the program, each rendered by groff
/// (`-k`: UTF-8 input through preconv, as `man` does) without a warning, the run page naming its
/// options.
#[test]
fn man_pages_are_written_for_the_program_and_every_subcommand() {
    let run = TestRun::new("man");
    let dir = run.path("man");
    let o = output_within(
        run.tool(&["man", "--out", dir.to_str().unwrap()]),
        Duration::from_secs(20),
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for page in [
        "orchestrator",
        "orchestrator-run",
        "orchestrator-study",
        "orchestrator-export-fmu",
        "orchestrator-completions",
    ] {
        let p = dir.join(format!("{page}.1"));
        let roff = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(
            roff.starts_with(".ie") || roff.contains(".TH"),
            "{page}: not a man page"
        );
        match Command::new("groff")
            .args(["-k", "-man", "-Tutf8", "-ww", "-z"])
            .arg(&p)
            .output()
        {
            Ok(g) => assert!(
                g.status.success() && g.stderr.is_empty(),
                "{page}: groff: {}",
                String::from_utf8_lossy(&g.stderr)
            ),
            Err(e) => println!("groff not installed ({e}): {page} not rendered"),
        }
    }
    let run_page = std::fs::read_to_string(dir.join("orchestrator-run.1")).unwrap();
    assert!(
        run_page.contains("duration") && run_page.contains("quiet"),
        "the run page names its options"
    );
}

/// A run whose stderr is a pipe prints a progress line every interval (here 0.01 s, through
/// `YAWDAMP_PROGRESS_INTERVAL_S`) with the step, simulated time and real-time factor; `--quiet`
/// prints none. On 8d33ade a piped run printed nothing between its start and end lines.
#[test]
fn a_piped_run_prints_progress_lines_and_quiet_silences_them() {
    let run = TestRun::new("progress");
    let sc = repo().join("scenarios/test_bogie.toml");
    let mut counts = Vec::new();
    for quiet in [false, true] {
        let out = run.path(&format!("p{quiet}.mcap"));
        let mut args = vec![
            "run",
            sc.to_str().unwrap(),
            "--duration",
            "10",
            "--out",
            out.to_str().unwrap(),
        ];
        if quiet {
            args.push("--quiet");
        }
        let mut c = run.orchestrator(&args);
        c.env("YAWDAMP_PROGRESS_INTERVAL_S", "0.01");
        let o = output_within(c, Duration::from_secs(120));
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(0), "{err}");
        let lines: Vec<&str> = err
            .lines()
            .filter(|l| l.starts_with("progress: "))
            .collect();
        if !quiet {
            assert!(!lines.is_empty(), "no progress line: {err}");
            let first = lines[0];
            assert!(
                first.contains("`test-bogie` step ")
                    && first.contains(" of 10000 (")
                    && first.contains("x real time"),
                "{first}"
            );
            println!("{} progress lines, first: {first}", lines.len());
        }
        counts.push(lines.len());
    }
    assert_eq!(counts[1], 0, "--quiet printed progress");
    run.assert_clean();
}
