//! Fuzz targets of every parser of outside input: scenario TOML, study TOML, run-plan
//! JSON, measured irregularity CSV, MCAP logs (`report`'s reader and `recover`), FMU archives
//! (the zip and its `modelDescription.xml`). Property-based with `proptest` on stable Rust: each
//! case is a seed input (the shipped files, or one made here with the project's own writers) with
//! up to eight random edits (bit flips, inserted or deleted bytes, duplicated ranges, a cut, a
//! number replaced by an extreme token: `1e308`, `nan`, `-0`, `18446744073709551616`, …). The
//! property: the parser returns (an error or a value), it does not panic, abort or hang, and
//! what it accepts holds its own bounds (a plan's entries parse as scenarios; a recovered log is
//! valid MCAP).
//!
//! Budget (CI runs them as part of `cargo test`): the case counts below, a few seconds per target
//! on the 2-core machine; `PROPTEST_CASES` overrides them all for a longer session
//! (`PROPTEST_CASES=20000 cargo test --release -p tests --test e2e fuzz::`). A failing case is
//! shrunk and its seed written to `tests/corpus/fuzz/<target>.txt` (proptest's regression file,
//! replayed first by every later run): the regression corpus, kept in the repository.

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, FileFailurePersistence};
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::LazyLock;
use tests::{TestRun, output_within, repo};

/// Tokens a number may be replaced by.
const EXTREMES: &[&str] = &[
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "-0",
    "0",
    "-1",
    "18446744073709551616",
    "4294967296",
    "\"x\"",
    "[]",
    "{}",
    "true",
    "",
];

/// One edit of a seed input.
#[derive(Debug, Clone)]
enum Edit {
    Flip(Index, u8),
    Insert(Index, Vec<u8>),
    Delete(Index, u16),
    Duplicate(Index, u16),
    Cut(Index),
    Number(Index, &'static str),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<Index>(), 0u8..8).prop_map(|(i, b)| Edit::Flip(i, b)),
        (any::<Index>(), prop::collection::vec(any::<u8>(), 1..12))
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<Index>(), 1u16..400).prop_map(|(i, n)| Edit::Delete(i, n)),
        (any::<Index>(), 1u16..400).prop_map(|(i, n)| Edit::Duplicate(i, n)),
        any::<Index>().prop_map(Edit::Cut),
        (any::<Index>(), prop::sample::select(EXTREMES)).prop_map(|(i, t)| Edit::Number(i, t)),
    ]
}

/// A seed index and its edits.
fn case(seeds: usize) -> impl Strategy<Value = (Index, Vec<Edit>)> {
    assert!(seeds > 0);
    (any::<Index>(), prop::collection::vec(edit(), 0..8))
}

fn apply(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for e in edits {
        let at = |i: &Index, b: &Vec<u8>| if b.is_empty() { 0 } else { i.index(b.len()) };
        match e {
            Edit::Flip(i, bit) => {
                if !b.is_empty() {
                    let k = at(i, &b);
                    b[k] ^= 1 << bit;
                }
            }
            Edit::Insert(i, bytes) => {
                let k = at(i, &b);
                b.splice(k..k, bytes.iter().copied());
            }
            Edit::Delete(i, n) => {
                let k = at(i, &b);
                let end = (k + *n as usize).min(b.len());
                b.drain(k..end);
            }
            Edit::Duplicate(i, n) => {
                let k = at(i, &b);
                let end = (k + *n as usize).min(b.len());
                let copy = b[k..end].to_vec();
                b.splice(end..end, copy);
            }
            Edit::Cut(i) => {
                let k = at(i, &b);
                b.truncate(k);
            }
            Edit::Number(i, token) => {
                // The first number at or after the position, replaced whole.
                let k = at(i, &b);
                let is_num = |c: u8| c.is_ascii_digit() || b".eE+-".contains(&c);
                if let Some(s) = (k..b.len()).find(|&j| b[j].is_ascii_digit()) {
                    let e = (s..b.len()).find(|&j| !is_num(b[j])).unwrap_or(b.len());
                    b.splice(s..e, token.bytes());
                }
            }
        }
    }
    b
}

/// The seed chosen by `i`, edited.
fn input(seeds: &[Vec<u8>], i: &Index, edits: &[Edit]) -> Vec<u8> {
    apply(&seeds[i.index(seeds.len())], edits)
}

/// The run configuration of a target: `cases` (unless `PROPTEST_CASES` is set) and its
/// regression file `tests/corpus/fuzz/<target>.txt`.
fn config(cases: u32, regressions: &'static str) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(regressions))),
        ..Config::default()
    }
}

/// The text files with extension `ext` in the repository's folder `dir`.
fn files_in(dir: &str, ext: &str) -> Vec<Vec<u8>> {
    let mut out: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(repo().join(dir))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    out.sort();
    assert!(!out.is_empty(), "no *.{ext} in {dir}");
    out.into_iter().map(|(_, b)| b).collect()
}

static SCENARIOS: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| files_in("scenarios", "toml"));
static STUDIES: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| files_in("studies", "toml"));

/// The plan of each shipped study (as `orchestrator study --plan` writes it).
static PLANS: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| {
    let base = repo().join("studies");
    // The run studies (`fsd_design.toml` is a design study, another format).
    STUDIES
        .iter()
        .filter_map(|s| {
            orchestrator::studies::study::StudyFile::parse(std::str::from_utf8(s).ok()?, "seed")
                .ok()
        })
        .map(|f| {
            orchestrator::studies::plan::Plan::build(
                &f,
                &base,
                "seed",
                cosim::observers::Mode::MultiProcess,
                "seed",
            )
            .to_json()
            .into_bytes()
        })
        .collect()
});

/// The shipped measured-irregularity example and one synthesised realisation.
static IRREGULARITIES: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| {
    use vehicle_proc::wheelrail::irregularity::{Irregularity, IrregularityParams};
    let synth = Irregularity::synthesize(&IrregularityParams {
        length_m: 60.0,
        ..IrregularityParams::default()
    })
    .unwrap()
    .to_csv();
    vec![
        b"s_m,alignment_mm,vertical_mm\n0,0,0\n1,0.5,-0.2\n2.5,1.0,0.1\n4,0,0\n".to_vec(),
        synth.into_bytes(),
    ]
});

/// A 0.05 s test-bogie run log (written by the orchestrator) and the same cut at 70 %, as a
/// killed run leaves it.
static LOGS: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| {
    let run = TestRun::new("fuzzlog");
    let mcap = run.path("seed.mcap");
    let o = output_within(
        run.orchestrator(&[
            "run",
            repo().join("scenarios/test_bogie.toml").to_str().unwrap(),
            "--duration",
            "0.05",
            "--out",
            mcap.to_str().unwrap(),
        ]),
        std::time::Duration::from_secs(60),
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let whole = std::fs::read(&mcap).unwrap();
    let cut = whole[..whole.len() * 7 / 10].to_vec();
    run.assert_clean();
    vec![whole, cut]
});

/// The model description of this project's exported FSD FMU.
static DESCRIPTIONS: LazyLock<Vec<Vec<u8>>> = LazyLock::new(|| {
    ["fsd", "c800"]
        .iter()
        .map(|m| {
            let c = damper_proc::fmi::export_config(m).unwrap();
            damper_proc::fmi::model_description(&c, m).into_bytes()
        })
        .collect()
});

/// An FMU archive with `description`, the model's resource and a stand-in for its library (not
/// a loadable binary: the targets never load one).
fn fmu_zip(description: &[u8]) -> Vec<u8> {
    let mut z = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let o = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in [
        ("modelDescription.xml".to_string(), description),
        (
            "resources/damper.json".to_string(),
            b"{\"model\":\"c800\"}".as_slice(),
        ),
        (
            format!("binaries/linux64/{}.so", damper_proc::fmi::MODEL_IDENTIFIER),
            b"not a shared library".as_slice(),
        ),
    ] {
        z.start_file(name, o).unwrap();
        z.write_all(bytes).unwrap();
    }
    z.finish().unwrap().into_inner()
}

static FMUS: LazyLock<Vec<Vec<u8>>> =
    LazyLock::new(|| DESCRIPTIONS.iter().map(|d| fmu_zip(d)).collect());

/// A file for one case (the readers of logs and FMUs take paths), removed on drop.
struct CaseFile(PathBuf);

impl CaseFile {
    fn new(ext: &str, bytes: &[u8]) -> Self {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let p = std::env::temp_dir().join(format!(
            "yawdamp-fuzz-{}-{}.{ext}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::write(&p, bytes).unwrap();
        Self(p)
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for CaseFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// An FMU case: the check before a run and, when it passes, the build (unpacking; the stand-in
/// library then fails to load). Neither may panic; the build may not leave its folder.
fn exercise_fmu(bytes: &[u8]) {
    let f = CaseFile::new("fmu", bytes);
    let p = damper_proc::fmu_import::FmuParams::new(f.path());
    if fmu_import::check(&p).is_ok() {
        fmu_import::install();
        assert!(damper_proc::DamperConfig::Fmu(p).build().is_err());
    }
}

proptest! {
    #![proptest_config(config(2000, "corpus/fuzz/scenario.txt"))]
    /// Scenario TOML: parsed (with its validation) and, when accepted, written back and parsed
    /// again to the same scenario.
    #[test]
    fn scenario_parser((i, edits) in case(SCENARIOS.len())) {
        let text = String::from_utf8_lossy(&input(&SCENARIOS, &i, &edits)).into_owned();
        if let Ok(sc) = orchestrator::scenario::Scenario::parse(&text, "fuzz") {
            let again = orchestrator::scenario::Scenario::parse(&sc.to_toml(), "fuzz-again")
                .expect("an accepted scenario's own TOML parses");
            prop_assert_eq!(again.to_toml(), sc.to_toml());
        }
    }
}

proptest! {
    #![proptest_config(config(2000, "corpus/fuzz/study.txt"))]
    /// Study TOML.
    #[test]
    fn study_parser((i, edits) in case(STUDIES.len())) {
        let text = String::from_utf8_lossy(&input(&STUDIES, &i, &edits)).into_owned();
        let _ = orchestrator::studies::study::StudyFile::parse(&text, "fuzz");
    }
}

proptest! {
    #![proptest_config(config(1000, "corpus/fuzz/plan.txt"))]
    /// Run-plan JSON; every entry of an accepted plan resolves to a scenario or its error.
    #[test]
    fn plan_parser((i, edits) in case(PLANS.len())) {
        let text = String::from_utf8_lossy(&input(&PLANS, &i, &edits)).into_owned();
        if let Ok(plan) = orchestrator::studies::plan::Plan::parse(&text, "fuzz") {
            for e in &plan.entries {
                let _ = e.scenario();
            }
        }
    }
}

proptest! {
    #![proptest_config(config(2000, "corpus/fuzz/irregularity.txt"))]
    /// Measured irregularity CSV: an accepted file is within its bounds.
    #[test]
    fn irregularity_csv((i, edits) in case(IRREGULARITIES.len())) {
        use vehicle_proc::wheelrail::irregularity::{Irregularity, MAX_IRREGULARITY_M, MAX_RESAMPLED_POINTS};
        let text = String::from_utf8_lossy(&input(&IRREGULARITIES, &i, &edits)).into_owned();
        if let Ok(irr) = Irregularity::parse_csv("fuzz", &text) {
            prop_assert!(irr.len() <= MAX_RESAMPLED_POINTS);
            for c in &irr.values_m {
                prop_assert!(c.iter().all(|v| v.abs() <= MAX_IRREGULARITY_M));
            }
        }
    }
}

proptest! {
    #![proptest_config(config(1000, "corpus/fuzz/mcap.txt"))]
    /// MCAP logs: `recover` (in memory) and `report`'s reader (from a file). A recovered log is
    /// read back whole by the `mcap` crate.
    #[test]
    fn mcap_readers((i, edits) in case(LOGS.len())) {
        let bytes = input(&LOGS, &i, &edits);
        if let Ok((_, out)) = cosim::observers::mcap_recover::recover(
            &mut Cursor::new(&bytes),
            "fuzz",
            Cursor::new(Vec::new()),
        ) {
            let out = out.into_inner();
            for m in mcap::MessageStream::new(&out).expect("a recovered log reads") {
                prop_assert!(m.is_ok(), "a recovered log reads whole");
            }
        }
        let f = CaseFile::new("mcap", &bytes);
        let _ = orchestrator::reports::run::read_run(f.path());
    }
}

proptest! {
    #![proptest_config(config(1000, "corpus/fuzz/fmu_zip.txt"))]
    /// FMU archives edited as bytes (mostly the zip's own structure).
    #[test]
    fn fmu_archive((i, edits) in case(FMUS.len())) {
        exercise_fmu(&input(&FMUS, &i, &edits));
    }
}

proptest! {
    #![proptest_config(config(1000, "corpus/fuzz/fmu_description.txt"))]
    /// FMU archives whose `modelDescription.xml` is edited (the archive itself whole).
    #[test]
    fn fmu_model_description((i, edits) in case(DESCRIPTIONS.len())) {
        exercise_fmu(&fmu_zip(&input(&DESCRIPTIONS, &i, &edits)));
    }
}
