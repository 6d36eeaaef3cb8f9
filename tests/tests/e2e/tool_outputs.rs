//! The tools that write their outputs from an input (`irregularity`,
//! `recover -o`, `export-fmu`, `report`, `export`) on a write error exit 1 with the OS error and the file named,
//! nothing left under the final name and no `.partial`; `recover` streams its input (memory
//! independent of the log's size).

use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::Duration;
use tests::{SmallFs, TestRun, bin_dir, output_within};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file under `dir` (recursively).
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(files_under(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// The common assertions of a write error: exit 1, one `error:` line naming `file` and the OS
/// error, no `.partial` anywhere under `dir`, `file` not there.
fn assert_write_error(what: &str, o: &Output, dir: &Path, file: &Path) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{what}: {err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{what}: one error line: {err}");
    assert!(
        errors[0].contains("No space left on device")
            && errors[0].contains(&file.display().to_string()),
        "{what}: the OS error and the file: {err}"
    );
    assert!(!file.exists(), "{what}: {} was left", file.display());
    let left = files_under(dir);
    assert!(
        !left
            .iter()
            .any(|p| p.to_string_lossy().contains(".partial")),
        "{what}: a .partial was left: {left:?}"
    );
}

/// On a 64 KiB filesystem (tmpfs; skipped where mounting is not permitted).
/// On 8d33ade `irregularity` exited 2 (bad input) on a full disk, `recover -o` blamed its input
/// ("nothing is readable"), `export-fmu` printed two messages on one line and left an empty
/// `.partial`. Validated against ENOSPC semantics of tmpfs (a write past its size fails).
#[test]
fn tools_on_a_full_disk_exit_1_naming_the_file_and_leave_nothing() {
    let run = TestRun::new("toolfull");
    let log = tests::bogie_log(&run, "0.5");
    let Some(fs) = SmallFs::mount(run.path("fs"), "64k") else {
        return;
    };
    // irregularity: the 2 km default realisation's CSV is ≈ 0.5 MB.
    let dir = fs.0.join("irr");
    let o = output_within(
        run.tool(&["irregularity", "--out", dir.to_str().unwrap()]),
        Duration::from_secs(60),
    );
    assert_write_error("irregularity", &o, &fs.0, &dir.join("irregularity.csv"));
    // recover -o onto the full filesystem, from a whole log elsewhere.
    let out = fs.0.join("rebuilt.mcap");
    let o = output_within(
        run.tool(&[
            "recover",
            log.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]),
        Duration::from_secs(60),
    );
    assert_write_error("recover", &o, &fs.0, &out);
    assert!(
        !stderr(&o).contains("nothing is readable"),
        "recover blamed its input: {}",
        stderr(&o)
    );
    // export-fmu: the FMU holds the 1.2 MB library, far more than the 64 KiB disk.
    let fmu = fs.0.join("c800.fmu");
    let o = output_within(
        run.tool(&[
            "export-fmu",
            "--model",
            "c800",
            "--out",
            fmu.to_str().unwrap(),
        ]),
        Duration::from_secs(120),
    );
    assert_write_error("export-fmu", &o, &fs.0, &fmu);
    // export: one table per channel; exit 1 (not bad input), the table named, no
    // `.partial` left, every file left complete.
    let exp = fs.0.join("exp");
    let o = output_within(
        run.tool(&[
            "export",
            log.to_str().unwrap(),
            "--out",
            exp.to_str().unwrap(),
        ]),
        Duration::from_secs(60),
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "export: {err}");
    assert!(
        err.contains("No space left on device") && err.contains(&exp.display().to_string()),
        "export: {err}"
    );
    for f in files_under(&exp) {
        assert!(
            !f.to_string_lossy().contains(".partial"),
            "export left {}",
            f.display()
        );
    }
    std::fs::remove_dir_all(&exp).unwrap();
    // report: several files; the one the disk could not take is named, none is left empty or
    // half-written under its final name (on 8d33ade an empty PNG was).
    let rep = fs.0.join("rep");
    let o = output_within(
        run.tool(&[
            "report",
            log.to_str().unwrap(),
            "--out",
            rep.to_str().unwrap(),
        ]),
        Duration::from_secs(60),
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "report: {err}");
    assert!(
        err.contains("No space left on device") && err.contains(&rep.display().to_string()),
        "report: {err}"
    );
    for f in files_under(&rep) {
        let n = std::fs::metadata(&f).unwrap().len();
        assert!(
            n > 0 && !f.to_string_lossy().contains(".partial"),
            "report left {} ({n} bytes)",
            f.display()
        );
        if f.extension().is_some_and(|e| e == "png") {
            let b = std::fs::read(&f).unwrap();
            assert!(
                b.ends_with(&[0xae, 0x42, 0x60, 0x82]),
                "{}: no IEND",
                f.display()
            );
        }
    }
    run.assert_clean();
}

/// An MCAP of `mb` MiB of incompressible messages (uncompressed chunks): what `recover` must
/// read whole.
fn big_mcap(path: &Path, mb: usize) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .chunk_size(Some(1 << 20))
        .create(f)
        .unwrap();
    let sid = w.add_schema("bytes", "", &[]).unwrap();
    let cid = w
        .add_channel(
            sid,
            "/noise",
            "application/octet-stream",
            &Default::default(),
        )
        .unwrap();
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    let mut body = vec![0u8; 64 * 1024];
    for i in 0..(mb * 16) as u64 {
        for b in body.chunks_mut(8) {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            b.copy_from_slice(&x.to_le_bytes()[..b.len()]);
        }
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: cid,
                sequence: i as u32,
                log_time: i,
                publish_time: i,
            },
            &body,
        )
        .unwrap();
    }
    w.finish().unwrap();
}

/// Peak resident memory (KiB) and exit code of `recover IN -o OUT`. Measured by a small Python
/// parent (`resource.getrusage(RUSAGE_CHILDREN)`), not by this process: Linux carries a
/// process's peak RSS over `fork` and `exec` into the child's account, so a child of this
/// test binary (hundreds of MB while the other tests run) would report at least that.
fn recover_peak_rss(input: &Path, out: &Path) -> Option<(i64, Option<i32>)> {
    let py = tests::python()?;
    let o = output_within(
        {
            let mut c = std::process::Command::new(py);
            c.args([
                "-c",
                "import resource, subprocess, sys\n\
                 r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)\n\
                 print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, r.returncode)",
            ])
            .arg(bin_dir().join("orchestrator"))
            .args(["recover", input.to_str().unwrap(), "-o", out.to_str().unwrap()])
            .stdin(Stdio::null());
            c
        },
        Duration::from_secs(120),
    );
    let text = String::from_utf8_lossy(&o.stdout);
    let mut it = text.split_whitespace();
    let kib = it.next()?.parse().ok()?;
    let code = it.next().and_then(|c| c.parse().ok());
    Some((kib, code))
}

/// `recover` of a 16 MiB and a 96 MiB log peaks at about the same resident
/// memory, far below the larger log (measured through Python: skipped without an interpreter,
/// which CI requires). On 8d33ade it read the whole log into memory (633 MB for a
/// 619 MB log). Validated against the kernel's peak-RSS account of the process.
#[test]
fn recover_streams_its_input_memory_does_not_grow_with_the_log() {
    let run = TestRun::new("recmem");
    let mut peaks = Vec::new();
    for mb in [16usize, 96] {
        let input = run.path(&format!("big{mb}.mcap"));
        big_mcap(&input, mb);
        let Some((kib, code)) = recover_peak_rss(&input, &run.path(&format!("big{mb}.rec.mcap")))
        else {
            return;
        };
        assert_eq!(code, Some(0), "recover of {mb} MiB");
        let _ = std::fs::remove_file(&input);
        let _ = std::fs::remove_file(run.path(&format!("big{mb}.rec.mcap")));
        println!(
            "recover of a {mb} MiB log: peak RSS {:.1} MiB",
            kib as f64 / 1024.0
        );
        peaks.push(kib);
    }
    assert!(
        peaks[1] < 48 * 1024,
        "96 MiB log: peak {} KiB, half the log or more",
        peaks[1]
    );
    assert!(
        peaks[1] - peaks[0] < 16 * 1024,
        "peak grew from {} to {} KiB with the log",
        peaks[0],
        peaks[1]
    );
}
