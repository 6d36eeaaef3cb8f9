//! `orchestrator study [STUDY.toml]`: plan (every run resolved; `--plan FILE` writes it and
//! stops), run (every entry in parallel, as `run-plan` runs it), the bench, and collect (the tables
//! `straight.csv`, `boss_height.csv`, `s_curve.csv`, the plots and `report.md`; `--collect DIR`
//! alone does this from the finished runs of `DIR/plan.json`).

use crate::cli::StudyArgs;
use crate::commands::{bad_input, preflight, stop_flag};
use orchestrator::outfile::{lock_dir, partial_path, write_atomic};
use orchestrator::study::{EMBEDDED_SCENARIOS, WRITE_FAILED};
use orchestrator::report::{RunLog, read_run, thin, up_to};
use orchestrator::runner::RunOptions;
use orchestrator::scenario::Scenario;
use orchestrator::plan::{Mode, Plan, binaries_for, plan_in, run_entry};
use orchestrator::study::{RunPaths, RunResult, StudyFile, StudyRun, Table, finished_run};
use std::collections::BTreeMap;
use plot::{Figure, Series};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use vehicle_proc::metrics::Metrics;

struct Job {
    run: StudyRun,
    scenario: Scenario,
    paths: RunPaths,
}

impl Job {
    fn damper(&self) -> String {
        self.run.damper.clone().unwrap_or_else(|| self.scenario.damper(schemas::Position::FrontLeft).map_or("-", |d| d.model_name()).to_string())
    }
    fn conicity(&self) -> Option<f64> {
        self.scenario.vehicle.wheel_rail().map(|w| w.target_conicity())
    }
    fn boss_height_mm(&self) -> Option<f64> {
        self.run.boss_height_mm.or_else(|| match self.scenario.damper(schemas::Position::FrontLeft) {
            Some(damper_proc::DamperConfig::Fsd(p)) => Some(p.fsd_rebound.boss_height_m * 1e3),
            _ => None,
        })
    }
}

pub(crate) fn run(a: StudyArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    if let Some(dir) = &a.collect {
        return collect_only(dir, t0);
    }
    let (file, base, source) = match &a.file {
        Some(p) => match StudyFile::load(p) {
            Ok(f) => (f, p.parent().map(Path::to_path_buf).unwrap_or_default(), p.display().to_string()),
            Err(e) => return Ok(bad_input(e)),
        },
        None => (StudyFile::default_study(), PathBuf::from("."), "<embedded default study>".to_string()),
    };
    if let Err(e) = preflight::check_process_args(&a.process.ipc, !a.process.in_process) {
        return Ok(bad_input(e));
    }
    let mode = if a.process.in_process { Mode::InProcess } else { Mode::MultiProcess };
    let binaries = match binaries_for(mode, a.process.ipc.bin_dir.as_deref()) {
        Ok(s) => s,
        Err(e) => return Ok(bad_input(e)),
    };
    // Plan: every run resolved; a run whose scenario does not resolve is a failed run, the others go on.
    let plan = Plan::build(&file, &base, &source, mode, &binaries);
    // The study's inputs, checked before anything runs (exit 2): every scenario file a run
    // names that exists is a regular file within the size bound (a missing one leaves its run
    // unresolved: a failed run), and the files the resolved scenarios read (irregularity CSVs)
    // are bounded and parse.
    let inputs = match study_inputs(a.file.as_deref(), &base, &plan) {
        Ok(i) => i,
        Err(e) => return Ok(bad_input(e)),
    };
    if let Some(p) = &a.plan {
        if let Err(e) = preflight::check_distinct(&[("--plan".into(), p.clone()), ("--plan (its temporary name)".into(), partial_path(p))], &inputs) {
            return Ok(bad_input(e));
        }
        if let Err(e) = write_atomic(p, plan.to_json().as_bytes()) {
            return Ok(bad_input(format!("--plan {e}")));
        }
        let unresolved = plan.entries.iter().filter(|e| e.error.is_some()).count();
        eprintln!("plan: {} entries ({unresolved} unresolved), {}{} -> {}", plan.entries.len(), mode.name(), if plan.bench { "; the bench is not a plan entry (the local study and yawdamp_dask run it into bench/)" } else { "" }, p.display());
        return Ok(ExitCode::SUCCESS);
    }
    let out = a.out.clone();
    if let Err(e) = preflight::check_distinct(&study_outputs(&out, &plan), &inputs) {
        return Ok(bad_input(e));
    }
    // The directory is this study's until it ends: a second study (or bench) on it is refused.
    let _lock = match lock_dir(&out) {
        Ok(l) => l,
        Err(e) => return Ok(bad_input(format!("--out {e}"))),
    };
    let _bench_lock = match plan.bench.then(|| lock_dir(&out.join("bench"))).transpose() {
        Ok(l) => l,
        Err(e) => return Ok(bad_input(format!("--out {e}"))),
    };
    if let Err(e) = std::fs::create_dir_all(out.join("runs")) {
        return Ok(bad_input(format!("--out {}: {e}", out.display())));
    }
    let plan_path = plan_in(&out);
    if let Err(e) = write_atomic(&plan_path, plan.to_json().as_bytes()) {
        return Ok(bad_input(format!("--out {e}")));
    }
    let opts = RunOptions {
        in_process: a.process.in_process,
        bin_dir: a.process.ipc.bin_dir.clone(),
        iox_prefix: a.process.ipc.iox_prefix.clone(),
        run_id: a.process.ipc.run_id.clone(),
        stop: stop_flag(),
        ..RunOptions::default()
    };
    let jobs = a.jobs.unwrap_or_else(orchestrator::jobs::default_jobs);
    // Several runs at once outnumber the cores: placing each run's vehicle on "its own" CPU
    // would put every run's vehicle on the same one.
    let opts = RunOptions { placement: if jobs == 1 { a.process.placement } else { orchestrator::placement::Placement::Off }, ..opts };
    eprintln!("study: {} runs{}, {jobs} parallel job(s), {} -> {}", plan.entries.len(), if plan.bench { " + bench" } else { "" }, mode.name(), out.display());
    // Run: each entry as `run-plan` runs it.
    let results: Vec<Result<RunResult, String>> = orchestrator::jobs::run_parallel(plan.entries.len(), jobs, "run", |i| plan.entries[i].name.clone(), |i| run_entry(&plan, i, &out, &opts, a.force));
    let runs_wall = t0.elapsed().as_secs_f64();
    let mut run_errors = BTreeMap::new();
    let (mut done, mut skipped) = (0, 0);
    for (i, r) in results.into_iter().enumerate() {
        match r {
            Ok(rr) => {
                done += 1;
                skipped += rr.skipped as usize;
            }
            Err(e) => {
                run_errors.insert(i, e);
            }
        }
    }
    eprintln!("runs: {done} done ({skipped} skipped, unchanged), {} failed, {runs_wall:.1} s", run_errors.len());
    // A write error (full disk, …) stopped the study at once (the runs share the stop flag):
    // no bench, no tables; what each run wrote is kept.
    if let Some(e) = run_errors.values().find(|e| e.starts_with(WRITE_FAILED)) {
        eprintln!("error: the study was stopped at once: {}", crate::output::clean(e));
        eprintln!("study stopped after {:.1} s: no bench, no tables or report written", t0.elapsed().as_secs_f64());
        return Ok(ExitCode::FAILURE);
    }

    let mut bench_failure = None;
    if plan.bench {
        let tb = std::time::Instant::now();
        match orchestrator::bench::run_bench(&damper_proc::bench::default_bench(), &opts, jobs, &out.join("bench")) {
            Ok(rows) => eprintln!("bench: {} points, {:.1} s -> {}", rows.len(), tb.elapsed().as_secs_f64(), out.join("bench").display()),
            Err(e) => bench_failure = Some(format!("bench: {e}")),
        }
    }
    // Collect: tables, figures and report.md from the finished runs.
    let how = How { jobs: Some(jobs), skipped: Some(skipped), collected_only: false, t0 };
    let failures = collect(&out, &plan, &run_errors, bench_failure, &how)?;
    finish(&out, t0, &failures)
}

/// `orchestrator study --collect DIR`: tables, figures and report.md from the finished runs of
/// the plan kept in DIR (`DIR/plan.json`).
fn collect_only(dir: &Path, t0: std::time::Instant) -> anyhow::Result<ExitCode> {
    let _lock = match lock_dir(dir) {
        Ok(l) => l,
        Err(e) => return Ok(bad_input(format!("--collect {e}"))),
    };
    let plan = match Plan::load(&plan_in(dir)) {
        Ok(p) => p,
        Err(e) => return Ok(bad_input(format!("--collect {}: {e} (the study's plan; `orchestrator study --plan` writes one, copy it there)", dir.display()))),
    };
    let bench_failure = (plan.bench && !dir.join("bench/results.csv").is_file()).then(|| "bench: not run (the plan asks for it; `orchestrator bench --out DIR/bench` runs it)".to_string());
    let how = How { jobs: None, skipped: None, collected_only: true, t0 };
    let failures = collect(dir, &plan, &BTreeMap::new(), bench_failure, &how)?;
    let finished = plan.entries.len() - failures.iter().filter(|f| !f.starts_with("bench: ")).count();
    eprintln!("collected {finished} of {} runs", plan.entries.len());
    finish(dir, t0, &failures)
}

fn finish(out: &Path, t0: std::time::Instant, failures: &[String]) -> anyhow::Result<ExitCode> {
    eprintln!("study done in {:.1} s: {}", t0.elapsed().as_secs_f64(), out.join("report.md").display());
    if failures.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("{} failure(s):", failures.len());
        for f in failures {
            eprintln!("  {f}");
        }
        Ok(ExitCode::FAILURE)
    }
}

/// How the study directory was made, for the report's first line.
struct How {
    /// Parallel jobs of the local runner (`None` when only collected).
    jobs: Option<usize>,
    /// Runs skipped as unchanged (`None` when only collected).
    skipped: Option<usize>,
    collected_only: bool,
    t0: std::time::Instant,
}

/// Reads every finished run of `plan` in `out` and writes the tables, figures and report.md;
/// returns the failures (unresolved, failed — `run_errors` by index — or unfinished runs, and
/// `bench_failure`).
fn collect(out: &Path, plan: &Plan, run_errors: &BTreeMap<usize, String>, bench_failure: Option<String>, how: &How) -> anyhow::Result<Vec<String>> {
    let mut failures: Vec<String> = Vec::new();
    let mut jobs: Vec<(Job, Option<RunResult>)> = Vec::new();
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
        jobs.push((Job { run: e.run.clone(), scenario: sc, paths }, rr));
    }
    // The coupling monitor's verdict per run name (marked in the tables and the report).
    let mut unconverged: Vec<String> = Vec::new();
    let mut done: Vec<(&Job, Metrics)> = Vec::new();
    for (j, rr) in &jobs {
        let Some(rr) = rr else { continue };
        if let Some(w) = rr.coupling.as_ref().and_then(|c| c.warning()) {
            eprintln!("warning: {}: {w}", j.run.name);
            unconverged.push(format!("{}: {w}", j.run.name));
        }
        if let Some(m) = rr.metrics {
            done.push((j, m));
        }
    }
    let bench_ok = plan.bench && bench_failure.is_none();
    failures.extend(bench_failure);

    let tables = write_tables(out, &done, &unconverged)?;
    let mut notes = Vec::new();
    if unconverged.is_empty() {
        notes.push("Coupling: the monitor (energy residual and spectral check, `orchestrator/src/coupling.rs`) judged every run converged (`coupling_converged` = yes in the tables).".to_string());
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
    write_report_md(out, plan, how, &tables, &figures, &notes, bench_ok, &failures)?;
    Ok(failures)
}

/// The three tables as CSV text and as Markdown.
struct Tables {
    markdown: Vec<(String, String)>,
}

fn csv_and_md(header: &[&str], rows: &[Vec<String>]) -> (String, String) {
    let mut csv = header.join(",") + "\n";
    let mut md = format!("| {} |\n|{}\n", header.join(" | "), " --- |".repeat(header.len()));
    for r in rows {
        csv += &(r.join(",") + "\n");
        md += &format!("| {} |\n", r.join(" | "));
    }
    (csv, md)
}

fn write_tables(out: &Path, done: &[(&Job, Metrics)], unconverged: &[String]) -> anyhow::Result<Tables> {
    let g = |x: f64| format!("{x:.6}");
    // "yes" when the coupling monitor judged the run converged, "NO" otherwise.
    let conv = |j: &Job| if unconverged.iter().any(|u| u.starts_with(&format!("{}: ", j.run.name))) { "NO".to_string() } else { "yes".to_string() };
    let mut markdown = Vec::new();
    let mut write = |name: &str, header: &[&str], rows: Vec<Vec<String>>| -> anyhow::Result<()> {
        let (csv, md) = csv_and_md(header, &rows);
        write_atomic(&out.join(name), csv.as_bytes()).map_err(anyhow::Error::msg)?;
        markdown.push((name.to_string(), md));
        Ok(())
    };
    let of = |t: Table| done.iter().filter(move |(j, _)| j.run.table == t);
    let cone = |j: &Job| j.conicity().map_or("-".to_string(), |c| format!("{c}"));
    // FSD activity over the four dampers: the largest auxiliary-piston travel (mm) and the
    // largest bypass-open fraction.
    let travel_mm = |m: &Metrics| format!("{:.4}", m.fsd_aux_travel_max_m.iter().fold(0.0f64, |a, b| a.max(*b)) * 1e3);
    let open = |m: &Metrics| format!("{:.4}", m.fsd_bypass_open_fraction.iter().fold(0.0f64, |a, b| a.max(*b)));
    write(
        "straight.csv",
        &[
            "damper",
            "conicity",
            "ride_index_lateral",
            "carbody_lateral_accel_rms_mps2",
            "carbody_lateral_accel_psd_peak",
            "frame_lateral_accel_max_mps2",
            "fsd_aux_travel_max_mm",
            "fsd_bypass_open_fraction",
            "coupling_converged",
        ],
        of(Table::Straight)
            .map(|(j, m)| {
                vec![
                    j.damper(),
                    cone(j),
                    g(m.ride_index_lateral),
                    g(m.carbody_lateral_accel_rms_mps2),
                    format!("{:.6e}", m.carbody_lateral_accel_psd_peak),
                    g(m.frame_lateral_accel_max_mps2[0].max(m.frame_lateral_accel_max_mps2[1])),
                    travel_mm(m),
                    open(m),
                    conv(j),
                ]
            })
            .collect(),
    )?;
    write(
        "boss_height.csv",
        &["boss_height_mm", "conicity", "ride_index_lateral", "frame_lateral_accel_max_mps2", "fsd_aux_travel_max_mm", "fsd_bypass_open_fraction", "coupling_converged"],
        of(Table::BossHeight)
            .map(|(j, m)| {
                vec![
                    j.boss_height_mm().map_or("-".into(), |h| format!("{h:.1}")),
                    cone(j),
                    g(m.ride_index_lateral),
                    g(m.frame_lateral_accel_max_mps2[0].max(m.frame_lateral_accel_max_mps2[1])),
                    travel_mm(m),
                    open(m),
                    conv(j),
                ]
            })
            .collect(),
    )?;
    let front = |m: &Metrics| m.yaw_damper_force_max_n[0].max(m.yaw_damper_force_max_n[1]);
    let rear = |m: &Metrics| m.yaw_damper_force_max_n[2].max(m.yaw_damper_force_max_n[3]);
    write(
        "s_curve.csv",
        &["damper", "front_yaw_damper_force_max_n", "rear_yaw_damper_force_max_n", "wheelset1_lateral_force_max_n", "wheelset3_lateral_force_max_n", "wheelset1_yq_max", "wheelset3_yq_max", "coupling_converged"],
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
    )?;
    Ok(Tables { markdown })
}

/// A figure of the report: file name (relative to the study directory) and caption.
struct Fig {
    file: String,
    caption: String,
}

fn load(done: &[(&Job, Metrics)], pick: impl Fn(&Job) -> bool) -> Result<Vec<(String, RunLog)>, String> {
    done.iter().filter(|(j, _)| pick(j)).map(|(j, _)| read_run(&j.paths.mcap).map(|l| (j.damper(), l)).map_err(|e| e.to_string())).collect()
}

fn grid(path: &Path, w: u32, h: u32, cols: usize, panels: &[(Figure, Vec<Series>)]) -> Result<(), String> {
    plot::draw_grid(path, w, h, cols, panels).map_err(|e| format!("{}: {e}", path.display()))
}

const TIME_POINTS: usize = 3000;
const PSD_MAX_HZ: f64 = 10.0;

fn figures(out: &Path, done: &[(&Job, Metrics)], notes: &mut Vec<String>) -> Result<Vec<Fig>, String> {
    let mut figs = Vec::new();
    let is_state = |j: &Job, c: f64| j.run.table == Table::Straight && j.conicity() == Some(c);

    let low = load(done, |j| is_state(j, 0.04))?;
    if !low.is_empty() {
        let b = (low[0].1.scenario.metrics.carbody_point_bogie - 1) as usize;
        let mut time = Vec::new();
        let mut psd = Vec::new();
        for (i, (d, l)) in low.iter().enumerate() {
            time.push(Series::line(d.clone(), thin(l.series(|s| s.carbody_lateral_accel_m_per_s2[b]), TIME_POINTS)).with_color(i));
            psd.push(Series::line(d.clone(), up_to(l.psd(|s| s.carbody_lateral_accel_m_per_s2[b])?, PSD_MAX_HZ)).with_color(i));
        }
        let f = "carbody_low_conicity.png";
        grid(
            &out.join(f),
            1400,
            1100,
            1,
            &[
                (Figure::new(format!("Straight track, λe 0.04, 200 km/h: carbody floor lateral acceleration above bogie {}", b + 1), "time (s)", "acceleration (m/s²)"), time),
                (Figure::new("Its power spectral density (Welch, Hann, 50 % overlap)", "frequency (Hz)", "PSD ((m/s²)²/Hz)").log_y(), psd),
            ],
        )?;
        figs.push(Fig { file: f.into(), caption: "Carbody lateral acceleration in time and its PSD per damper, low conicity (λe 0.04).".into() });
    }

    let high = load(done, |j| is_state(j, 0.70))?;
    if !high.is_empty() {
        let mut time = Vec::new();
        let mut psd = Vec::new();
        for (i, (d, l)) in high.iter().enumerate() {
            time.push(Series::line(d.clone(), thin(l.series(|s| s.frame_lateral_accel_m_per_s2[0]), TIME_POINTS)).with_color(i));
            psd.push(Series::line(d.clone(), up_to(l.psd(|s| s.frame_lateral_accel_m_per_s2[0])?, PSD_MAX_HZ * 2.0)).with_color(i));
        }
        let f = "frame_high_conicity.png";
        grid(
            &out.join(f),
            1400,
            1100,
            1,
            &[
                (Figure::new("Straight track, λe 0.70, 200 km/h: bogie frame 1 lateral acceleration", "time (s)", "acceleration (m/s²)"), time),
                (Figure::new("Its power spectral density (Welch, Hann, 50 % overlap)", "frequency (Hz)", "PSD ((m/s²)²/Hz)").log_y(), psd),
            ],
        )?;
        figs.push(Fig { file: f.into(), caption: "Frame 1 lateral acceleration in time and its PSD per damper, high conicity (λe 0.70).".into() });
    }

    let sc = load(done, |j| j.run.table == Table::SCurve)?;
    if !sc.is_empty() {
        let mut panels = Vec::new();
        for k in [0usize, 2] {
            panels.push((
                Figure::new(format!("S-curve, 43 km/h: wheelset {} lateral (axle-box H) force", k + 1), "time (s)", "force (kN)"),
                sc.iter().enumerate().map(|(i, (d, l))| Series::line(d.clone(), thin(l.series(|s| s.wheelset_lateral_force_n[k] * 1e-3), TIME_POINTS)).with_color(i)).collect(),
            ));
        }
        for k in [0usize, 2] {
            let series: Vec<Series> = sc.iter().enumerate().map(|(i, (d, l))| Series::line(d.clone(), thin(l.yq_series(k), TIME_POINTS)).with_color(i)).collect();
            let mut fig = Figure::new(format!("S-curve, 43 km/h: wheelset {} derailment coefficient Y/Q (worse wheel)", k + 1), "time (s)", "Y/Q (-)");
            if let Some((lo, hi)) = orchestrator::report::y_extent(&series) {
                fig = fig.y_range(lo, hi);
            }
            panels.push((fig, series));
        }
        let f = "s_curve_wheelsets.png";
        grid(&out.join(f), 2000, 1300, 2, &panels)?;
        figs.push(Fig { file: f.into(), caption: "S-curve: lateral force and Y/Q of wheelsets 1 and 3 in time per damper.".into() });
    }

    let boss: Vec<&(&Job, Metrics)> = done.iter().filter(|(j, _)| j.run.table == Table::BossHeight).collect();
    if !boss.is_empty() {
        let max = boss.iter().flat_map(|(_, m)| m.fsd_aux_travel_max_m).fold(0.0f64, f64::max);
        let open = boss.iter().flat_map(|(_, m)| m.fsd_bypass_open_fraction).fold(0.0f64, f64::max);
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
        let series = |f: &dyn Fn(&Metrics) -> f64| -> Vec<Series> {
            cones
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let mut pts: Vec<(f64, f64)> = boss.iter().filter(|(j, _)| j.conicity() == Some(*c)).filter_map(|(j, m)| j.boss_height_mm().map(|h| (h, f(m)))).collect();
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    Series::line_points(format!("λe {c}"), pts).with_color(i)
                })
                .collect()
        };
        let f = "boss_height.png";
        grid(
            &out.join(f),
            2000,
            700,
            2,
            &[
                (Figure::new("FSD boss height study, 200 km/h: lateral ride index", "boss height h_c (mm)", "Sperling W_z lateral (-)"), series(&|m| m.ride_index_lateral)),
                (
                    Figure::new("FSD boss height study: max. frame lateral acceleration (0.5–10 Hz)", "boss height h_c (mm)", "acceleration (m/s²)"),
                    series(&|m| m.frame_lateral_accel_max_mps2[0].max(m.frame_lateral_accel_max_mps2[1])),
                ),
            ],
        )?;
        figs.push(Fig { file: f.into(), caption: "Boss-height study: ride index and frame lateral acceleration against h_c at both conicities.".into() });
    }
    Ok(figs)
}

#[allow(clippy::too_many_arguments)]
fn write_report_md(out: &Path, plan: &Plan, how: &How, tables: &Tables, figs: &[Fig], notes: &[String], bench_ok: bool, failures: &[String]) -> anyhow::Result<()> {
    let mut s = String::new();
    writeln!(s, "# Yaw damper study\n")?;
    let cmd = std::env::args().collect::<Vec<_>>().join(" ");
    let wall = how.t0.elapsed().as_secs_f64();
    let mode = if plan.mode.in_process() { "in-process" } else { "four damper processes and one vehicle process per run" };
    let bench = if plan.bench { " and the SPEC §1.3 bench" } else { "" };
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
    for n in notes {
        writeln!(s, "{n}\n")?;
    }
    writeln!(s, "## Figures\n")?;
    for f in figs {
        writeln!(s, "![{}]({})\n\n*{}*\n", f.caption, f.file, f.caption)?;
    }
    if bench_ok {
        writeln!(s, "## Bench (SPEC §1.3)\n\nResults: [`bench/results.csv`](bench/results.csv).\n")?;
        // The DVR plot and a few loops (FSD open at low frequency / large stroke, closed at
        // high frequency); every other loop plot is listed.
        const SHOWN: &[&str] = &["dvr_vs_frequency.png", "loops_4.000mm_0.500Hz.png", "loops_25.000mm_0.637Hz.png", "loops_1.000mm_10.000Hz.png"];
        let mut others: Vec<String> = std::fs::read_dir(out.join("bench"))
            .map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().to_string()).filter(|n| n.starts_with("loops_") && n.ends_with(".png") && !SHOWN.contains(&n.as_str())).collect())
            .unwrap_or_default();
        others.sort();
        for p in SHOWN {
            if !out.join("bench").join(p).is_file() {
                continue;
            }
            let cap = if p.starts_with("loops_") { "FSD against the conventional hydraulic damper: force–displacement loop" } else { "Damping variation rate DVR of the FSD damper against frequency" };
            writeln!(s, "![{cap}](bench/{p})\n\n*{cap} (`{p}`).*\n")?;
        }
        if !others.is_empty() {
            writeln!(s, "Other loops: {}.\n", others.iter().map(|o| format!("[{o}](bench/{o})")).collect::<Vec<_>>().join(", "))?;
        }
    }
    write_atomic(&out.join("report.md"), s.as_bytes()).map_err(anyhow::Error::msg)?;
    Ok(())
}

/// The files a study reads besides the embedded ones, named: the study file, the scenario files
/// its runs name, and the files the resolved scenarios read. Each existing one must be a
/// regular file within [`orchestrator::input::MAX_INPUT_BYTES`]; each referenced file's content parses.
fn study_inputs(file: Option<&Path>, base: &Path, plan: &Plan) -> Result<Vec<(String, PathBuf)>, String> {
    let mut inputs = Vec::new();
    if let Some(f) = file {
        inputs.push(("the study file".to_string(), f.to_path_buf()));
    }
    for e in &plan.entries {
        if !EMBEDDED_SCENARIOS.iter().any(|(n, _)| *n == e.run.scenario) {
            let p = base.join(&e.run.scenario);
            orchestrator::input::check_existing_input(&p, &format!("scenario file of run `{}`", e.name))?;
            inputs.push((format!("the scenario file of run `{}`", e.name), p));
        }
        if let Ok(sc) = e.scenario() {
            for (what, p) in preflight::check_referenced_files(&sc).map_err(|err| format!("run `{}`: {err}", e.name))? {
                inputs.push((format!("{what} of run `{}`", e.name), p));
            }
        }
    }
    Ok(inputs)
}

/// Every file a study writes into `out` that can be named before it runs (the figures' names
/// are fixed too), with the temporary names of those written through `.partial`.
fn study_outputs(out: &Path, plan: &Plan) -> Vec<(String, PathBuf)> {
    let mut v: Vec<(String, PathBuf)> = Vec::new();
    let add = |v: &mut Vec<(String, PathBuf)>, what: String, p: PathBuf| {
        v.push((format!("{what} (its temporary name)"), partial_path(&p)));
        v.push((what, p));
    };
    add(&mut v, "the study's plan".into(), plan_in(out));
    for f in ["straight.csv", "boss_height.csv", "s_curve.csv", "report.md", "bench/results.csv"] {
        add(&mut v, format!("the study's {f}"), out.join(f));
    }
    for f in ["carbody_low_conicity.png", "frame_high_conicity.png", "s_curve_wheelsets.png", "boss_height.png"] {
        v.push((format!("the study's {f}"), out.join(f)));
    }
    v.push(("the study's lock".into(), out.join(orchestrator::outfile::DIR_LOCK)));
    for e in &plan.entries {
        let p = e.paths(out);
        add(&mut v, format!("the log of run `{}`", e.name), p.mcap);
        add(&mut v, format!("the metrics of run `{}`", e.name), p.metrics);
        add(&mut v, format!("the key of run `{}`", e.name), p.key);
    }
    v
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|t| t.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|s| s.trim().to_string())).unwrap_or_else(|| "unknown CPU".into());
    format!("{} core(s), {cpu}", orchestrator::jobs::default_jobs())
}
