//! Collecting a study (`orchestrator study`, `orchestrator study --collect DIR`): every finished
//! run of its plan read back ([`read_finished`]), then the tables `straight.csv`,
//! `boss_height.csv`, `s_curve.csv`, the figures and `report.md` written ([`write_outputs`]), each
//! through a temporary name. [`study_outputs`] names every file a study writes, so that the CLI
//! can check them against the inputs before anything runs.

use crate::reports::run::{Column, ReportError, RunSeries, read_series, thin, up_to};
use crate::scenario::Scenario;
use crate::studies::plan::{Plan, plan_in};
use crate::studies::study::{RunPaths, RunResult, StudyRun, Table, finished_run};
use cosim::outfile::{partial_path, write_atomic};
use plot::{Figure, Series};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use vehicle_proc::metrics::{Metrics, yq_of};

/// Why the tables, figures or report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum CollectError {
    /// An output file could not be written (the message names it).
    #[error(transparent)]
    Write(#[from] cosim::outfile::WriteError),
    /// Formatting the report failed.
    #[error(transparent)]
    Format(#[from] std::fmt::Error),
    /// The report's HTML could not be written (a figure unreadable, or the file).
    #[error(transparent)]
    Html(#[from] crate::reports::html::HtmlError),
}

/// One entry of the plan, resolved, with where its outputs are.
pub struct Job {
    pub run: StudyRun,
    pub scenario: Scenario,
    pub paths: RunPaths,
}

impl Job {
    fn damper(&self) -> String {
        self.run.damper.clone().unwrap_or_else(|| {
            self.scenario
                .damper(schemas::Position::FrontLeft)
                .map_or("-", |d| d.model_name())
                .to_string()
        })
    }
    fn conicity(&self) -> Option<f64> {
        self.scenario
            .vehicle
            .wheel_rail()
            .map(|w| w.target_conicity())
    }
    fn boss_height_mm(&self) -> Option<f64> {
        self.run.boss_height_mm.or_else(|| {
            match self.scenario.damper(schemas::Position::FrontLeft) {
                Some(damper_proc::DamperConfig::Fsd(p)) => Some(p.fsd_rebound.boss_height_m * 1e3),
                _ => None,
            }
        })
    }
}

/// How the study directory was made, for the report's first line.
pub struct How {
    /// Parallel jobs of the local runner (`None` when only collected).
    pub jobs: Option<usize>,
    /// Runs skipped as unchanged (`None` when only collected).
    pub skipped: Option<usize>,
    pub collected_only: bool,
    pub t0: std::time::Instant,
    /// The command line, as the report quotes it.
    pub command: String,
}

/// The finished runs of a plan, read back from the study directory.
pub struct Finished {
    /// Every resolved entry, with its result when it finished.
    pub runs: Vec<(Job, Option<RunResult>)>,
    /// Unresolved, failed (by the runner's errors) or unfinished runs: `<name>: <why>`.
    pub failures: Vec<String>,
    /// The coupling monitor's warning of each run it judged not converged: `<name>: <warning>`
    /// (marked in the tables and the report).
    pub unconverged: Vec<String>,
}

/// Reads every finished run of `plan` in `out`; `run_errors` are the runner's errors by entry
/// index (those runs are failures without being read).
pub fn read_finished(out: &Path, plan: &Plan, run_errors: &BTreeMap<usize, String>) -> Finished {
    let mut failures: Vec<String> = Vec::new();
    let mut runs: Vec<(Job, Option<RunResult>)> = Vec::new();
    for e in &plan.entries {
        if let Some(err) = run_errors.get(&e.index) {
            failures.push(format!("{}: {err}", e.name));
            continue;
        }
        let sc = match e.scenario() {
            Ok(sc) => sc,
            Err(err) => {
                failures.push(format!("{}: {err}", e.name));
                continue;
            }
        };
        let paths = e.paths(out);
        let rr = finished_run(&sc, e.key.as_deref().unwrap_or_default(), &paths);
        if rr.is_none() {
            failures.push(format!("{}: not finished ({} missing or not of this plan's key, or its MCAP or metrics missing)", e.name, paths.key.display()));
        }
        runs.push((
            Job {
                run: e.run.clone(),
                scenario: sc,
                paths,
            },
            rr,
        ));
    }
    let unconverged = runs
        .iter()
        .filter_map(|(j, rr)| {
            rr.as_ref()?
                .coupling
                .as_ref()?
                .warning()
                .map(|w| format!("{}: {w}", j.run.name))
        })
        .collect();
    Finished {
        runs,
        failures,
        unconverged,
    }
}

/// Writes the tables, figures and report.md of the finished runs into `out`; returns every
/// failure: those of `finished`, then `bench_failure`, then the figures' (a figure that cannot
/// be drawn is a failure, not an error: the tables and the report are still written).
pub fn write_outputs(
    out: &Path,
    plan: &Plan,
    finished: Finished,
    bench_failure: Option<String>,
    how: &How,
) -> Result<Vec<String>, CollectError> {
    let Finished {
        runs,
        mut failures,
        unconverged,
    } = finished;
    let done: Vec<(&Job, Metrics)> = runs
        .iter()
        .filter_map(|(j, rr)| Some((j, rr.as_ref()?.metrics?)))
        .collect();
    let bench_ok = plan.bench && bench_failure.is_none();
    failures.extend(bench_failure);

    let tables = write_tables(out, &done, &unconverged)?;
    let mut notes = Vec::new();
    if unconverged.is_empty() {
        notes.push("Coupling: the monitor (energy residual and spectral check, `cosim/src/observers/coupling.rs`) judged every run converged (`coupling_converged` = yes in the tables).".to_string());
    } else {
        notes.push(format!("Coupling NOT converged in {} run(s) (`coupling_converged` = NO; their figures are coupling artefacts until re-run with a smaller step): {}", unconverged.len(), unconverged.join("; ")));
    }
    let figures = match figures(out, &done, &mut notes) {
        Ok(f) => f,
        Err(e) => {
            failures.push(format!("plots: {e}"));
            Vec::new()
        }
    };
    write_report_md(
        out, plan, how, &tables, &figures, &notes, bench_ok, &failures,
    )?;
    Ok(failures)
}

/// The three tables as CSV text and as Markdown.
struct Tables {
    markdown: Vec<(String, String)>,
    /// The paired differences between dampers, in words (`None`: no pair of realisations).
    differences: Option<String>,
    /// The same between boss heights.
    boss_differences: Option<String>,
}

fn csv_and_md(header: &[&str], rows: &[Vec<String>]) -> (String, String) {
    let mut csv = header.join(",") + "\n";
    let mut md = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        " --- |".repeat(header.len())
    );
    for r in rows {
        csv += &(r.join(",") + "\n");
        md += &format!("| {} |\n", r.join(" | "));
    }
    (csv, md)
}

fn write_tables(
    out: &Path,
    done: &[(&Job, Metrics)],
    unconverged: &[String],
) -> Result<Tables, CollectError> {
    // "yes" when the coupling monitor judged the run converged, "NO" otherwise.
    let conv = |j: &Job| {
        if unconverged
            .iter()
            .any(|u| u.starts_with(&format!("{}: ", j.run.name)))
        {
            "NO".to_string()
        } else {
            "yes".to_string()
        }
    };
    let mut markdown = Vec::new();
    // A table's CSV and, in the report, its Markdown ([`Md`]).
    let mut write =
        |name: &str, header: &[&str], rows: Vec<Vec<String>>, md: Md| -> Result<(), CollectError> {
            let (csv, plain) = csv_and_md(header, &rows);
            write_atomic(&out.join(name), csv.as_bytes()).map_err(CollectError::Write)?;
            match md {
                Md::Plain => markdown.push((name.to_string(), plain)),
                Md::Own(md) => markdown.push((name.to_string(), md)),
                Md::Omit => {}
            }
            Ok(())
        };
    let of = |t: Table| done.iter().filter(move |(j, _)| j.run.table == t);
    let cone = |j: &Job| j.conicity().map_or("-".to_string(), |c| format!("{c}"));
    // The straight table: one row per group of realisations (one run without `seeds`), each
    // metric's mean over the group and the half-width of its 95 % confidence interval.
    let straight: Vec<(&Job, &Metrics)> = of(Table::Straight).map(|(j, m)| (*j, m)).collect();
    let groups = realisation_groups(&straight);
    let damper_key: KeyOf = &|j| j.damper();
    let cone_key: KeyOf = &cone;
    let t = grouped_table(
        &groups,
        &[("damper", damper_key), ("conicity", cone_key)],
        STRAIGHT_METRICS,
        &conv,
    );
    write("straight.csv", &header_of(&t.columns), t.csv, Md::Own(t.md))?;
    // Paired differences between the dampers at each conicity, over the realisations both
    // have (the same seeds: common random numbers).
    let diff_rows =
        paired_differences(&groups, damper_key, &STRAIGHT_METRICS[..DIFFERENCE_METRICS]);
    let differences = (!diff_rows.is_empty()).then(|| differences_md(&diff_rows, ""));
    write(
        "straight_differences.csv",
        &differences_header("damper_a", "damper_b"),
        diff_rows,
        Md::Plain,
    )?;
    // The boss-height table: the same over the realisations of each boss height, and the
    // paired differences between the boss heights at each conicity.
    let boss: Vec<(&Job, &Metrics)> = of(Table::BossHeight).map(|(j, m)| (*j, m)).collect();
    let groups = realisation_groups(&boss);
    let boss_key: KeyOf = &|j| j.boss_height_mm().map_or("-".into(), |h| format!("{h:.1}"));
    let t = grouped_table(
        &groups,
        &[("boss_height_mm", boss_key), ("conicity", cone_key)],
        &metrics_named(BOSS_METRICS),
        &conv,
    );
    write(
        "boss_height.csv",
        &header_of(&t.columns),
        t.csv,
        Md::Own(t.md),
    )?;
    let diff_rows = paired_differences(
        &groups,
        boss_key,
        &metrics_named(&BOSS_METRICS[..BOSS_DIFFERENCE_METRICS]),
    );
    let boss_differences = (!diff_rows.is_empty()).then(|| differences_md(&diff_rows, " mm"));
    // Its 15 pairs per conicity and metric are in the report in words only.
    write(
        "boss_height_differences.csv",
        &differences_header("boss_height_a_mm", "boss_height_b_mm"),
        diff_rows,
        Md::Omit,
    )?;
    let front = |m: &Metrics| m.yaw_damper_force_max_n[0].max(m.yaw_damper_force_max_n[1]);
    let rear = |m: &Metrics| m.yaw_damper_force_max_n[2].max(m.yaw_damper_force_max_n[3]);
    write(
        "s_curve.csv",
        &[
            "damper",
            "front_yaw_damper_force_max_n",
            "rear_yaw_damper_force_max_n",
            "wheelset1_lateral_force_max_n",
            "wheelset3_lateral_force_max_n",
            "wheelset1_yq_max",
            "wheelset3_yq_max",
            "coupling_converged",
        ],
        of(Table::SCurve)
            .map(|(j, m)| {
                vec![
                    j.damper(),
                    format!("{:.1}", front(m)),
                    format!("{:.1}", rear(m)),
                    format!("{:.1}", m.wheelset_lateral_force_max_n[0]),
                    format!("{:.1}", m.wheelset_lateral_force_max_n[2]),
                    format!("{:.4}", m.yq_max[0]),
                    format!("{:.4}", m.yq_max[2]),
                    conv(j),
                ]
            })
            .collect(),
        Md::Plain,
    )?;
    Ok(Tables {
        markdown,
        differences,
        boss_differences,
    })
}

/// A column of a grouped table read off a group's first run.
type KeyOf<'a> = &'a dyn Fn(&Job) -> String;

/// A table of groups of realisations: the CSV and the Markdown rows and the columns.
struct Grouped {
    columns: Vec<String>,
    csv: Vec<Vec<String>>,
    md: String,
}

fn header_of(columns: &[String]) -> Vec<&str> {
    columns.iter().map(String::as_str).collect()
}

/// One row per group: the `keys` of its first run, the number of realisations, each metric's
/// mean and the half-width of its 95 % interval ([`mean_ci95`]; `mean ± half` in the Markdown),
/// and the coupling verdict (`NO (k of n)` when k of its runs were not converged).
fn grouped_table(
    groups: &[Vec<(&Job, &Metrics)>],
    keys: &[(&str, KeyOf)],
    metrics: &[(&str, MetricOf, usize)],
    conv: &dyn Fn(&Job) -> String,
) -> Grouped {
    let mut columns: Vec<String> = keys.iter().map(|(k, _)| (*k).to_string()).collect();
    columns.push("realisations".into());
    for (name, _, _) in metrics {
        columns.push((*name).to_string());
        columns.push(format!("{name}_ci95"));
    }
    columns.push("coupling_converged".into());
    let mut md_rows = Vec::new();
    let mut csv_rows = Vec::new();
    for g in groups {
        let j0 = g[0].0;
        let mut csv: Vec<String> = keys.iter().map(|(_, k)| k(j0)).collect();
        csv.push(g.len().to_string());
        let mut md = csv.clone();
        for (_, f, digits) in metrics {
            let x: Vec<f64> = g.iter().map(|(_, m)| f(m)).collect();
            let (mean, ci) = mean_ci95(&x);
            csv.push(format!("{mean}"));
            csv.push(format!("{ci}"));
            md.push(if g.len() > 1 {
                format!("{} ± {}", sig(mean, *digits), sig(ci, 2))
            } else {
                sig(mean, *digits)
            });
        }
        let bad = g.iter().filter(|(j, _)| conv(j) != "yes").count();
        let verdict = if bad == 0 {
            "yes".to_string()
        } else {
            format!("NO ({bad} of {})", g.len())
        };
        csv.push(verdict.clone());
        md.push(verdict);
        csv_rows.push(csv);
        md_rows.push(md);
    }
    let (_, md) = csv_and_md(&header_md(&header_of(&columns)), &md_rows);
    Grouped {
        columns,
        csv: csv_rows,
        md,
    }
}

/// How a table written by `write_tables` appears in the report.
enum Md {
    /// As its CSV, in Markdown.
    Plain,
    /// Another Markdown than the CSV's (e.g. the means with their intervals in one column).
    Own(String),
    /// Not as a table (the report says it in words).
    Omit,
}

/// The columns of a differences table whose two groups are named by the columns `a` and `b`.
fn differences_header(a: &'static str, b: &'static str) -> Vec<&'static str> {
    vec![
        "conicity",
        a,
        b,
        "metric",
        "pairs",
        "mean_difference_b_minus_a",
        "ci95",
        "relative_difference",
        "significant",
    ]
}

/// Every two groups at one conicity that differ in `label`: per metric, the paired difference
/// b − a over the realisations both have (the same seeds: common random numbers), its mean, the
/// half-width of its 95 % interval, the mean relative to a's and whether the interval excludes 0.
/// Pairs of fewer than two common realisations have no interval and no row.
fn paired_differences(
    groups: &[Vec<(&Job, &Metrics)>],
    label: KeyOf,
    metrics: &[(&str, MetricOf, usize)],
) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for (a, ga) in groups.iter().enumerate() {
        for gb in groups.iter().skip(a + 1) {
            let (ja, jb) = (ga[0].0, gb[0].0);
            if ja.conicity() != jb.conicity() || label(ja) == label(jb) {
                continue;
            }
            for (name, f, _) in metrics {
                let d: Vec<(f64, f64)> = ga
                    .iter()
                    .filter_map(|(j, ma)| {
                        let mb = gb.iter().find(|(k, _)| k.run.seed == j.run.seed)?.1;
                        Some((f(ma), f(mb)))
                    })
                    .collect();
                if d.len() < 2 {
                    continue;
                }
                let diffs: Vec<f64> = d.iter().map(|(x, y)| y - x).collect();
                let (mean, ci) = mean_ci95(&diffs);
                let base = d.iter().map(|p| p.0).sum::<f64>() / d.len() as f64;
                rows.push(vec![
                    ja.conicity().map_or("-".to_string(), |c| format!("{c}")),
                    label(ja),
                    label(jb),
                    (*name).to_string(),
                    d.len().to_string(),
                    format!("{mean}"),
                    format!("{ci}"),
                    format!("{:.4}", mean / base),
                    if mean.abs() > ci { "yes" } else { "no" }.to_string(),
                ]);
            }
        }
    }
    rows
}

/// The straight table's metrics: column name, value of a run, significant digits of its mean.
/// The first [`DIFFERENCE_METRICS`] are compared between dampers in `straight_differences.csv`.
type MetricOf = fn(&Metrics) -> f64;
const STRAIGHT_METRICS: &[(&str, MetricOf, usize)] = &[
    ("ride_index_lateral", |m| m.ride_index_lateral, 6),
    (
        "carbody_lateral_accel_rms_mps2",
        |m| m.carbody_lateral_accel_rms_mps2,
        5,
    ),
    (
        "carbody_lateral_accel_psd_peak",
        |m| m.carbody_lateral_accel_psd_peak,
        4,
    ),
    (
        "frame_lateral_accel_max_mps2",
        |m| m.frame_lateral_accel_max_mps2[0].max(m.frame_lateral_accel_max_mps2[1]),
        5,
    ),
    ("frame_lateral_accel_psd_peak", |m| frame_psd(m).0, 4),
    (
        "carbody_lateral_accel_psd_peak_hz",
        |m| m.carbody_lateral_accel_psd_peak_hz,
        4,
    ),
    ("frame_lateral_accel_psd_peak_hz", |m| frame_psd(m).1, 4),
    (
        "fsd_aux_travel_max_mm",
        |m| m.fsd_aux_travel_max_m.iter().fold(0.0f64, |a, b| a.max(*b)) * 1e3,
        4,
    ),
    (
        "fsd_bypass_open_fraction",
        |m| {
            m.fsd_bypass_open_fraction
                .iter()
                .fold(0.0f64, |a, b| a.max(*b))
        },
        4,
    ),
];
const DIFFERENCE_METRICS: usize = 5;

/// The boss-height table's metrics (of [`STRAIGHT_METRICS`], by name); the first
/// [`BOSS_DIFFERENCE_METRICS`] are compared between boss heights.
const BOSS_METRICS: &[&str] = &[
    "ride_index_lateral",
    "frame_lateral_accel_max_mps2",
    "carbody_lateral_accel_rms_mps2",
    "fsd_aux_travel_max_mm",
    "fsd_bypass_open_fraction",
];
const BOSS_DIFFERENCE_METRICS: usize = 3;

/// The entries of [`STRAIGHT_METRICS`] named, in the order named.
fn metrics_named(names: &[&str]) -> Vec<(&'static str, MetricOf, usize)> {
    names
        .iter()
        .filter_map(|n| STRAIGHT_METRICS.iter().find(|(m, _, _)| m == n).copied())
        .collect()
}

/// The larger of the two frames' lateral-acceleration PSD peaks and its frequency.
fn frame_psd(m: &Metrics) -> (f64, f64) {
    let k = usize::from(m.frame_lateral_accel_psd_peak[1] > m.frame_lateral_accel_psd_peak[0]);
    (
        m.frame_lateral_accel_psd_peak[k],
        m.frame_lateral_accel_psd_peak_hz[k],
    )
}

/// The runs grouped by their realisations' group (a run without one is its own group), in the
/// order the groups first appear.
fn realisation_groups<'a>(runs: &[(&'a Job, &'a Metrics)]) -> Vec<Vec<(&'a Job, &'a Metrics)>> {
    let mut groups: Vec<(String, Vec<(&Job, &Metrics)>)> = Vec::new();
    for &(j, m) in runs {
        let key = j.run.group.clone().unwrap_or_else(|| j.run.name.clone());
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, g)) => g.push((j, m)),
            None => groups.push((key, vec![(j, m)])),
        }
    }
    groups.into_iter().map(|(_, g)| g).collect()
}

/// Mean of `x` and the half-width of the two-sided 95 % confidence interval of the mean:
/// t(0.975, n − 1) · s / √n with the sample standard deviation s (Student's t: the realisations
/// are independent draws of the same random track); NaN half-width for fewer than two values.
pub(crate) fn mean_ci95(x: &[f64]) -> (f64, f64) {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    let n = x.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, f64::NAN);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .map(|d| d.inverse_cdf(0.975))
        .unwrap_or(f64::NAN);
    (mean, t * (var / n as f64).sqrt())
}

/// `x` with `digits` significant digits, plain where that reads well, else in e-notation.
fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a == 0.0 || (1e-3..1e5).contains(&a) {
        let decimals = (digits as i32 - 1 - a.log10().floor() as i32).max(0) as usize;
        let decimals = if a == 0.0 { digits - 1 } else { decimals };
        format!("{x:.decimals$}")
    } else {
        format!("{x:.*e}", digits - 1)
    }
}

/// The Markdown header of a table whose CSV header has `<metric>_ci95` columns: those columns
/// are merged into the metric's (`mean ± half-width`).
fn header_md<'a>(h: &[&'a str]) -> Vec<&'a str> {
    h.iter()
        .copied()
        .filter(|c| !c.ends_with("_ci95"))
        .collect()
}

/// The rows of a differences table (`straight_differences.csv`, `boss_height_differences.csv`)
/// in words: per conicity and metric, the significant differences with their size, then the
/// pairs that are not distinguishable (counted, when more than [`LISTED`]); `unit` follows the
/// groups' labels (" mm" for boss heights).
fn differences_md(rows: &[Vec<String>], unit: &str) -> String {
    const LISTED: usize = 6;
    let mut s = String::new();
    let mut keys: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        if !keys.contains(&(r[0].as_str(), r[3].as_str())) {
            keys.push((r[0].as_str(), r[3].as_str()));
        }
    }
    for (cone, metric) in keys {
        let of: Vec<&Vec<String>> = rows
            .iter()
            .filter(|r| r[0] == cone && r[3] == metric)
            .collect();
        let say = |r: &Vec<String>| {
            let rel: f64 = r[7].parse().unwrap_or(f64::NAN);
            let mean: f64 = r[5].parse().unwrap_or(f64::NAN);
            let ci: f64 = r[6].parse().unwrap_or(f64::NAN);
            format!(
                "{}{unit} − {}{unit}: {} ± {} ({:+.1} %)",
                r[2],
                r[1],
                sig(mean, 3),
                sig(ci, 2),
                rel * 100.0
            )
        };
        let yes: Vec<String> = of
            .iter()
            .filter(|r| r[8] == "yes")
            .map(|r| say(r))
            .collect();
        let no: Vec<String> = of
            .iter()
            .filter(|r| r[8] != "yes")
            .map(|r| say(r))
            .collect();
        let no = match no.len() {
            0 => "none".to_string(),
            n if n > LISTED && yes.is_empty() => format!("all {n} pairs"),
            n if n > LISTED => format!("the other {n} pairs"),
            _ => no.join("; "),
        };
        let _ = writeln!(
            s,
            "- λe {cone}, `{metric}`: significant: {}; not significant: {no}.",
            if yes.is_empty() {
                "none".to_string()
            } else {
                yes.join("; ")
            },
        );
    }
    s
}

/// A figure of the report: file name (relative to the study directory) and caption.
struct Fig {
    file: String,
    caption: String,
}

/// Reads the asked columns of each run's log ([`read_series`]), the logs in parallel on up to
/// [`READERS`] threads, one log at a time each; the results in the order asked.
fn load_all(wants: &[(&Job, &[Column])]) -> Vec<Result<RunSeries, ReportError>> {
    let readers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(READERS)
        .min(wants.len())
        .max(1);
    // The largest logs first, so that no thread is left with a large one at the end.
    let mut order: Vec<usize> = (0..wants.len()).collect();
    let size = |i: usize| std::fs::metadata(&wants[i].0.paths.mcap).map_or(0, |m| m.len());
    order.sort_by_key(|i| std::cmp::Reverse(size(*i)));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Option<Result<RunSeries, ReportError>>>> =
        std::sync::Mutex::new(wants.iter().map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..readers {
            s.spawn(|| {
                while let Some(&i) =
                    order.get(next.fetch_add(1, std::sync::atomic::Ordering::Relaxed))
                {
                    let (j, cols) = wants[i];
                    let r = read_series(&j.paths.mcap, cols);
                    results.lock().unwrap_or_else(|p| p.into_inner())[i] = Some(r);
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .into_iter()
        // Every index was taken by a reader; a reader that panicked has panicked the scope.
        .map(|r| r.expect("every log read"))
        .collect()
}

/// Threads reading the logs of the figures at once (each holds one decompressed chunk and the
/// few series of its log).
const READERS: usize = 2;

/// Why the figures could not be drawn (the report names it; the tables are written all the same).
#[derive(Debug, thiserror::Error)]
enum FigureError {
    /// A run's log could not be read (the message names the file).
    #[error(transparent)]
    Read(#[from] ReportError),
    /// A run's spectrum could not be computed (the message names the file).
    #[error(transparent)]
    Series(#[from] crate::reports::run::SeriesError),
    /// A figure could not be drawn (the message names the file).
    #[error(transparent)]
    Draw(#[from] plot::PlotError),
}

const TIME_POINTS: usize = 3000;
const PSD_MAX_HZ: f64 = 10.0;

fn figures(
    out: &Path,
    done: &[(&Job, Metrics)],
    notes: &mut Vec<String>,
) -> Result<Vec<Fig>, FigureError> {
    let mut figs = Vec::new();
    // Of a group of realisations, the figures show the first (the lowest seed): one line per
    // damper.
    let first = |j: &Job| {
        j.run.group.is_none()
            || done
                .iter()
                .filter(|(k, _)| k.run.group == j.run.group)
                .filter_map(|(k, _)| k.run.seed)
                .min()
                == j.run.seed
    };
    let is_state =
        |j: &Job, c: f64| j.run.table == Table::Straight && j.conicity() == Some(c) && first(j);

    // The series the figures plot, of every log at once (read in parallel).
    const CARBODY: &[&str] = &["carbody_lateral_accel_m_per_s2"];
    const FRAME: &[&str] = &["frame_lateral_accel_m_per_s2"];
    const WHEELSET: &[&str] = &["wheelset_lateral_force_n"];
    const WHEEL: &[&str] = &["wheel_vertical_force_n", "wheel_lateral_force_n"];
    let carbody: [Column; 2] = [
        Column {
            keys: CARBODY,
            f: &|s| s.carbody_lateral_accel_m_per_s2[0],
        },
        Column {
            keys: CARBODY,
            f: &|s| s.carbody_lateral_accel_m_per_s2[1],
        },
    ];
    let frame: [Column; 1] = [Column {
        keys: FRAME,
        f: &|s| s.frame_lateral_accel_m_per_s2[0],
    }];
    // Wheelset 1 and 3: lateral force (kN), then Y/Q.
    let wheelsets: [Column; 4] = [
        Column {
            keys: WHEELSET,
            f: &|s| s.wheelset_lateral_force_n[0] * 1e-3,
        },
        Column {
            keys: WHEELSET,
            f: &|s| s.wheelset_lateral_force_n[2] * 1e-3,
        },
        Column {
            keys: WHEEL,
            f: &|s| yq_of(s, 0),
        },
        Column {
            keys: WHEEL,
            f: &|s| yq_of(s, 2),
        },
    ];
    // The figures' groups of runs, in drawing order: picked by, columns read.
    type Pick<'p> = &'p dyn Fn(&Job) -> bool;
    let groups: [(Pick, &[Column]); 3] = [
        (&|j| is_state(j, 0.04), &carbody),
        (&|j| is_state(j, 0.70), &frame),
        (&|j| j.run.table == Table::SCurve, &wheelsets),
    ];
    let mut wants: Vec<(&Job, &[Column])> = Vec::new();
    let mut group_of = Vec::new();
    for (g, (pick, cols)) in groups.iter().enumerate() {
        for (j, _) in done.iter().filter(|(j, _)| pick(j)) {
            wants.push((j, cols));
            group_of.push(g);
        }
    }
    let mut by_group: [Vec<Result<(String, RunSeries), ReportError>>; 3] = Default::default();
    for ((r, (j, _)), g) in load_all(&wants).into_iter().zip(&wants).zip(group_of) {
        by_group[g].push(r.map(|l| (j.damper(), l)));
    }
    // A group's first failure fails the figures (those drawn before it are kept).
    let mut load = |g: usize| {
        std::mem::take(&mut by_group[g])
            .into_iter()
            .collect::<Result<Vec<_>, ReportError>>()
    };

    let low = load(0)?;
    if !low.is_empty() {
        let b = (low[0].1.scenario.metrics.carbody_point_bogie - 1) as usize;
        let mut time = Vec::new();
        let mut psd = Vec::new();
        for (i, (d, l)) in low.iter().enumerate() {
            time.push(Series::line(d.clone(), thin(l.series(b), TIME_POINTS)).with_color(i));
            psd.push(Series::line(d.clone(), up_to(l.psd(b)?, PSD_MAX_HZ)).with_color(i));
        }
        let f = "carbody_low_conicity.png";
        plot::draw_grid(
            out.join(f),
            1400,
            1100,
            1,
            &[
                (
                    Figure::new(
                        format!(
                            "Straight track, λe 0.04, 200 km/h: carbody floor lateral acceleration above bogie {}",
                            b + 1
                        ),
                        "time (s)",
                        "acceleration (m/s²)",
                    ),
                    time,
                ),
                (
                    Figure::new(
                        "Its power spectral density (Welch, Hann, 50 % overlap)",
                        "frequency (Hz)",
                        "PSD ((m/s²)²/Hz)",
                    )
                    .log_y(),
                    psd,
                ),
            ],
        )?;
        figs.push(Fig { file: f.into(), caption: "Carbody lateral acceleration in time and its PSD per damper, low conicity (λe 0.04).".into() });
    }

    let high = load(1)?;
    if !high.is_empty() {
        let mut time = Vec::new();
        let mut psd = Vec::new();
        for (i, (d, l)) in high.iter().enumerate() {
            time.push(Series::line(d.clone(), thin(l.series(0), TIME_POINTS)).with_color(i));
            psd.push(Series::line(d.clone(), up_to(l.psd(0)?, PSD_MAX_HZ * 2.0)).with_color(i));
        }
        let f = "frame_high_conicity.png";
        plot::draw_grid(
            out.join(f),
            1400,
            1100,
            1,
            &[
                (
                    Figure::new(
                        "Straight track, λe 0.70, 200 km/h: bogie frame 1 lateral acceleration",
                        "time (s)",
                        "acceleration (m/s²)",
                    ),
                    time,
                ),
                (
                    Figure::new(
                        "Its power spectral density (Welch, Hann, 50 % overlap)",
                        "frequency (Hz)",
                        "PSD ((m/s²)²/Hz)",
                    )
                    .log_y(),
                    psd,
                ),
            ],
        )?;
        figs.push(Fig { file: f.into(), caption: "Frame 1 lateral acceleration in time and its PSD per damper, high conicity (λe 0.70).".into() });
    }

    let sc = load(2)?;
    if !sc.is_empty() {
        let mut panels = Vec::new();
        for (c, k) in [0usize, 2].into_iter().enumerate() {
            panels.push((
                Figure::new(
                    format!(
                        "S-curve, 43 km/h: wheelset {} lateral (axle-box H) force",
                        k + 1
                    ),
                    "time (s)",
                    "force (kN)",
                ),
                sc.iter()
                    .enumerate()
                    .map(|(i, (d, l))| {
                        Series::line(d.clone(), thin(l.series(c), TIME_POINTS)).with_color(i)
                    })
                    .collect(),
            ));
        }
        for (c, k) in [0usize, 2].into_iter().enumerate() {
            let series: Vec<Series> = sc
                .iter()
                .enumerate()
                .map(|(i, (d, l))| {
                    Series::line(d.clone(), thin(l.finite_series(2 + c), TIME_POINTS)).with_color(i)
                })
                .collect();
            let mut fig = Figure::new(
                format!(
                    "S-curve, 43 km/h: wheelset {} derailment coefficient Y/Q (worse wheel)",
                    k + 1
                ),
                "time (s)",
                "Y/Q (-)",
            );
            if let Some((lo, hi)) = crate::reports::run::y_extent(&series) {
                fig = fig.y_range(lo, hi);
            }
            panels.push((fig, series));
        }
        let f = "s_curve_wheelsets.png";
        plot::draw_grid(out.join(f), 2000, 1300, 2, &panels)?;
        figs.push(Fig {
            file: f.into(),
            caption: "S-curve: lateral force and Y/Q of wheelsets 1 and 3 in time per damper."
                .into(),
        });
    }

    let boss: Vec<&(&Job, Metrics)> = done
        .iter()
        .filter(|(j, _)| j.run.table == Table::BossHeight)
        .collect();
    if !boss.is_empty() {
        let max = boss
            .iter()
            .flat_map(|(_, m)| m.fsd_aux_travel_max_m)
            .fold(0.0f64, f64::max);
        let open = boss
            .iter()
            .flat_map(|(_, m)| m.fsd_bypass_open_fraction)
            .fold(0.0f64, f64::max);
        notes.push(format!(
            "Boss-height runs: over the measured records the largest FSD auxiliary-piston travel of any damper and valve is {:.4} mm and the largest bypass-open fraction of any damper {:.4}; the bypass opens only past the boss height h_c.",
            max * 1e3,
            open
        ));
    }
    if !boss.is_empty() {
        let mut cones: Vec<f64> = boss.iter().filter_map(|(j, _)| j.conicity()).collect();
        cones.sort_by(f64::total_cmp);
        cones.dedup();
        // Per conicity the mean over the realisations of each boss height (line) and, where
        // there are several, every realisation (points, same colour): the spread is seen.
        let series = |f: &dyn Fn(&Metrics) -> f64| -> Vec<Series> {
            let mut v = Vec::new();
            for (i, c) in cones.iter().enumerate() {
                let mut pts: Vec<(f64, f64)> = boss
                    .iter()
                    .filter(|(j, _)| j.conicity() == Some(*c))
                    .filter_map(|(j, m)| j.boss_height_mm().map(|h| (h, f(m))))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut means: Vec<(f64, f64)> = Vec::new();
                for chunk in pts.chunk_by(|a, b| a.0 == b.0) {
                    let y: Vec<f64> = chunk.iter().map(|p| p.1).collect();
                    means.push((chunk[0].0, mean_ci95(&y).0));
                }
                let several = means.len() < pts.len();
                let label = if several {
                    format!("λe {c}, mean")
                } else {
                    format!("λe {c}")
                };
                v.push(Series::line_points(label, means).with_color(i));
                if several {
                    v.push(Series::points(format!("λe {c}, each realisation"), pts).with_color(i));
                }
            }
            v
        };
        let f = "boss_height.png";
        plot::draw_grid(
            out.join(f),
            2000,
            700,
            2,
            &[
                (
                    Figure::new(
                        "FSD boss height study, 200 km/h: lateral ride index",
                        "boss height h_c (mm)",
                        "Sperling W_z lateral (-)",
                    ),
                    series(&|m| m.ride_index_lateral),
                ),
                (
                    Figure::new(
                        "FSD boss height study: max. frame lateral acceleration (0.5–10 Hz)",
                        "boss height h_c (mm)",
                        "acceleration (m/s²)",
                    ),
                    series(&|m| {
                        m.frame_lateral_accel_max_mps2[0].max(m.frame_lateral_accel_max_mps2[1])
                    }),
                ),
            ],
        )?;
        figs.push(Fig { file: f.into(), caption: "Boss-height study: ride index and frame lateral acceleration against h_c at both conicities (mean over the realisations and each realisation).".into() });
    }
    Ok(figs)
}

#[allow(clippy::too_many_arguments)]
fn write_report_md(
    out: &Path,
    plan: &Plan,
    how: &How,
    tables: &Tables,
    figs: &[Fig],
    notes: &[String],
    bench_ok: bool,
    failures: &[String],
) -> Result<(), CollectError> {
    let mut s = String::new();
    writeln!(s, "# Yaw damper study\n")?;
    let cmd = &how.command;
    let wall = how.t0.elapsed().as_secs_f64();
    let mode = if plan.mode.in_process() {
        "in-process"
    } else {
        "four damper processes and one vehicle process per run"
    };
    let bench = if plan.bench {
        " and the EN 13802-style damper bench of the reference study"
    } else {
        ""
    };
    match (how.collected_only, how.jobs, how.skipped) {
        (false, Some(jobs), Some(skipped)) => writeln!(
            s,
            "Command: `{cmd}`. {} co-simulation runs ({skipped} skipped as unchanged){bench}, {jobs} parallel job(s), {mode}; wall time {wall:.1} s on {}.\n",
            plan.entries.len(),
            machine()
        )?,
        _ => writeln!(
            s,
            "Command: `{cmd}`: collected from the finished runs of the plan `plan.json` ({}): {} co-simulation runs{bench}, {mode}, run by another runner (e.g. `python -m yawdamp_dask`); collecting took {wall:.1} s on {}.\n",
            plan.study,
            plan.entries.len(),
            machine()
        )?,
    }
    if !failures.is_empty() {
        writeln!(s, "## Failures\n")?;
        for f in failures {
            writeln!(s, "- {f}")?;
        }
        writeln!(s)?;
    }
    writeln!(s, "## Tables\n")?;
    for (name, md) in &tables.markdown {
        writeln!(s, "### `{name}`\n\n{md}")?;
    }
    writeln!(
        s,
        "Every metric is over the measured record of a run, after its `[metrics] skip_initial_s` (the start transient and, on the straight track, the run-in before the 800 m section); the ride index is the Sperling index over that whole record, the PSD uses the scenario's `welch_segment_s` Hann segments. Maxima of the frame acceleration are over both frames after the 0.5–10 Hz band-pass; the front/rear yaw damper force is the larger of the two dampers of a bogie; `fsd_aux_travel_max_mm` is the largest FSD auxiliary-piston travel of the four dampers (both valves) and `fsd_bypass_open_fraction` the largest fraction of the measured samples with an open bypass of the four dampers (0 for dampers without FSD valves). Every run's MCAP, metrics JSON and input key are in `runs/`.\n"
    )?;
    writeln!(
        s,
        "`straight.csv`: one row per damper and conicity (`boss_height.csv`: per boss height and conicity); a row of several `realisations` (the same run on tracks synthesised with other seeds of the same spectrum and level) gives each metric's mean over them and, in the `_ci95` column (here after ±), the half-width of the 95 % confidence interval of that mean (Student's t, n − 1 degrees of freedom). `straight_differences.csv`: every pair of dampers at one conicity, per metric, the mean over the common realisations of the paired difference b − a, its 95 % interval and whether the interval excludes 0 (`significant`).\n"
    )?;
    if let Some(d) = &tables.differences {
        writeln!(
            s,
            "### Which differences between dampers are significant\n\n{d}"
        )?;
    }
    if let Some(d) = &tables.boss_differences {
        writeln!(
            s,
            "### Which differences between boss heights are significant\n\n`boss_height_differences.csv`: the same paired differences between every two boss heights of the FSD damper at one conicity.\n\n{d}"
        )?;
    }
    for n in notes {
        writeln!(s, "{n}\n")?;
    }
    writeln!(s, "## Figures\n")?;
    for f in figs {
        writeln!(s, "![{}]({})\n\n*{}*\n", f.caption, f.file, f.caption)?;
    }
    if bench_ok {
        writeln!(
            s,
            "## Bench (EN 13802 style, the reference study's tests)\n\nResults: [`bench/results.csv`](bench/results.csv).\n"
        )?;
        // The DVR plot and a few loops (FSD open at low frequency / large stroke, closed at
        // high frequency); every other loop plot is listed.
        const SHOWN: &[&str] = &[
            "dvr_vs_frequency.png",
            "loops_4.000mm_0.500Hz.png",
            "loops_25.000mm_0.637Hz.png",
            "loops_1.000mm_10.000Hz.png",
        ];
        let mut others: Vec<String> = std::fs::read_dir(out.join("bench"))
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().to_string())
                    .filter(|n| {
                        n.starts_with("loops_")
                            && n.ends_with(".png")
                            && !SHOWN.contains(&n.as_str())
                    })
                    .collect()
            })
            .unwrap_or_default();
        others.sort();
        for p in SHOWN {
            if !out.join("bench").join(p).is_file() {
                continue;
            }
            let cap = if p.starts_with("loops_") {
                "FSD against the conventional hydraulic damper: force–displacement loop"
            } else {
                "Damping variation rate DVR of the FSD damper against frequency"
            };
            writeln!(s, "![{cap}](bench/{p})\n\n*{cap} (`{p}`).*\n")?;
        }
        if !others.is_empty() {
            writeln!(
                s,
                "Other loops: {}.\n",
                others
                    .iter()
                    .map(|o| format!("[{o}](bench/{o})"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )?;
        }
    }
    write_atomic(&out.join("report.md"), s.as_bytes()).map_err(CollectError::Write)?;
    // The same report as one self-contained page (figures inlined), to open in a browser or
    // send on.
    crate::reports::html::write(&out.join("report.html"), "Study report", &s, out)?;
    Ok(())
}

/// Every file a study writes into `out` that can be named before it runs (the figures' names
/// are fixed too), with the temporary names of those written through `.partial`.
pub fn study_outputs(out: &Path, plan: &Plan) -> Vec<(String, PathBuf)> {
    let mut v: Vec<(String, PathBuf)> = Vec::new();
    let add = |v: &mut Vec<(String, PathBuf)>, what: String, p: PathBuf| {
        v.push((format!("{what} (its temporary name)"), partial_path(&p)));
        v.push((what, p));
    };
    add(&mut v, "the study's plan".into(), plan_in(out));
    for f in [
        "straight.csv",
        "straight_differences.csv",
        "boss_height.csv",
        "boss_height_differences.csv",
        "s_curve.csv",
        "report.md",
        "report.html",
        "bench/results.csv",
    ] {
        add(&mut v, format!("the study's {f}"), out.join(f));
    }
    for f in [
        "carbody_low_conicity.png",
        "frame_high_conicity.png",
        "s_curve_wheelsets.png",
        "boss_height.png",
    ] {
        v.push((format!("the study's {f}"), out.join(f)));
    }
    v.push((
        "the study's lock".into(),
        out.join(cosim::outfile::DIR_LOCK),
    ));
    let same = plan.same_as();
    for (e, same) in plan.entries.iter().zip(same) {
        let p = e.paths(out);
        // The log of a run of an earlier run's scenario is that run's file (a hard link,
        // `studies::study::link_run`): it is checked as the earlier run's.
        if same.is_none() {
            add(&mut v, format!("the log of run `{}`", e.name), p.mcap);
        }
        add(
            &mut v,
            format!("the metrics of run `{}`", e.name),
            p.metrics,
        );
        add(&mut v, format!("the key of run `{}`", e.name), p.key);
    }
    v
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{} core(s), {cpu}", crate::studies::jobs::default_jobs())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 95 % interval of the mean against Student's t table (t(0.975, 4) = 2.7764, e.g.
    /// NIST/SEMATECH e-Handbook, Table 1.4.2.2.2): 1, 2, 3, 4, 5 → 3 ± 2.7764 · √2.5 / √5; one
    /// value has no interval.
    #[test]
    fn mean_and_interval_of_the_mean_as_the_t_table() {
        let (m, h) = mean_ci95(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(m, 3.0);
        assert!((h - 2.7764 * (2.5f64 / 5.0).sqrt()).abs() < 1e-4, "{h}");
        let (m, h) = mean_ci95(&[2.5]);
        assert_eq!(m, 2.5);
        assert!(h.is_nan());
        // Two values: t(0.975, 1) = 12.706.
        let (_, h) = mean_ci95(&[1.0, 2.0]);
        assert!(
            (h - 12.706 * 0.5f64.sqrt() / 2f64.sqrt()).abs() < 1e-3,
            "{h}"
        );
    }

    #[test]
    fn significant_digits_read_plainly() {
        assert_eq!(sig(2.320777, 6), "2.32078");
        assert_eq!(sig(0.0431, 3), "0.0431");
        assert_eq!(sig(1.444669e-1, 4), "0.1445");
        assert_eq!(sig(3.2e-5, 2), "3.2e-5");
        assert_eq!(sig(f64::NAN, 2), "NaN");
    }
}
