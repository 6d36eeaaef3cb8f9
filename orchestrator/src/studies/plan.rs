//! Run plans: the fully resolved list of runs of a study (`orchestrator study --plan FILE.json`),
//! each entry runnable on its own (`orchestrator run-plan FILE.json --index I --out DIR`) exactly
//! as the study runs it, and collected afterwards (`orchestrator study --collect DIR`).
//!
//! An entry holds the study run as written (its damper, wheel–rail, boss-height and duration
//! overrides), the resolved scenario as TOML (every parameter, defaults included), the mode, the
//! output paths relative to the study directory and the skip key (`<name>.key`: digest of the
//! resolved scenario, the mode and the binaries). An entry whose scenario does not resolve keeps
//! the error instead: it is a failed run of the study.

use crate::runner::RunOptions;
use crate::scenario::Scenario;
use crate::studies::study::{BinariesError, EntryError, RunFailure};
use crate::studies::study::{
    RunPaths, RunResult, StudyFile, StudyRun, binaries_signature, finished_run, link_run, run_key,
    run_one,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `format` field of a plan file.
pub const PLAN_FORMAT: &str = "yawdamp-plan/1";

/// The name of the plan a study keeps in its output directory (read by `--collect`).
pub const PLAN_IN_OUT_DIR: &str = "plan.json";

/// How an entry's co-simulation runs: the engine's [`cosim::observers::Mode`].
pub use cosim::observers::Mode;

/// Output files of an entry, relative to the study's output directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanOutputs {
    pub mcap: String,
    pub metrics: String,
    pub key: String,
}

/// One run of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanEntry {
    pub index: usize,
    pub name: String,
    /// The study run as written: its table, scenario source and overrides.
    pub run: StudyRun,
    pub mode: Mode,
    /// The resolved scenario (TOML, every parameter); `None` when it did not resolve.
    pub scenario: Option<String>,
    /// Why the scenario did not resolve.
    pub error: Option<String>,
    pub outputs: PlanOutputs,
    /// The content of the entry's key file once it has run; `None` when it did not resolve.
    pub key: Option<String>,
    /// The earlier entry whose scenario this one's is in all but the run's name
    /// ([`Plan::same_as`]): `run-plan` gives this entry that entry's outputs once it has finished
    /// instead of running it again (a distributed runner runs this entry after that one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub same_as: Option<usize>,
}

/// A run plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    pub format: String,
    /// Where the study came from (its file, or the embedded default).
    pub study: String,
    /// The study asks for the reference study's bench tests (not a plan entry: the local `study`
    /// and `yawdamp_dask` run it into `bench/`).
    pub bench: bool,
    pub mode: Mode,
    /// The binaries' signature the keys hold (size and modification time of each executable).
    pub binaries: String,
    pub entries: Vec<PlanEntry>,
}

/// Why a run plan is not read. Each names the file (and the field and value).
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The file is not read (not a regular file, too large, not UTF-8, …).
    #[error(transparent)]
    Input(#[from] crate::input::InputError),
    /// Not JSON of a plan.
    #[error("{file}: {source}")]
    Json {
        file: String,
        source: serde_json::Error,
    },
    /// A field that is not what the plan format requires (the message names it and its value).
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
}

/// The signature of the binaries a run in `mode` uses: the orchestrator alone in-process, the
/// orchestrator, damper-proc and vehicle-proc otherwise.
pub fn binaries_for(mode: Mode, bin_dir: Option<&Path>) -> Result<String, BinariesError> {
    match mode {
        Mode::InProcess => {
            let m = std::env::current_exe()
                .and_then(std::fs::metadata)
                .map_err(BinariesError::CurrentExe)?;
            let mtime = m
                .modified()
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_nanos());
            Ok(format!("orchestrator size={} mtime_ns={mtime}\n", m.len()))
        }
        Mode::MultiProcess => binaries_signature(bin_dir),
    }
}

fn rel(p: &Path, out: &Path) -> String {
    p.strip_prefix(out)
        .unwrap_or(p)
        .to_string_lossy()
        .into_owned()
}

impl Plan {
    /// Resolves every run of `file` (scenario paths relative to `base`).
    pub fn build(file: &StudyFile, base: &Path, study: &str, mode: Mode, binaries: &str) -> Plan {
        let out = Path::new("");
        let entries = file
            .runs
            .iter()
            .enumerate()
            .map(|(index, r)| {
                let p = RunPaths::new(out, &r.name);
                let outputs = PlanOutputs {
                    mcap: rel(&p.mcap, out),
                    metrics: rel(&p.metrics, out),
                    key: rel(&p.key, out),
                };
                let (scenario, error, key) = match r.resolve(base) {
                    Ok(sc) => {
                        let key = run_key(&sc, mode.in_process(), binaries);
                        (Some(sc.to_toml()), None, Some(key))
                    }
                    Err(e) => (None, Some(e.to_string()), None),
                };
                PlanEntry {
                    index,
                    name: r.name.clone(),
                    run: r.clone(),
                    mode,
                    scenario,
                    error,
                    outputs,
                    key,
                    same_as: None,
                }
            })
            .collect();
        let mut plan = Plan {
            format: PLAN_FORMAT.into(),
            study: study.into(),
            bench: file.study.bench,
            mode,
            binaries: binaries.into(),
            entries,
        };
        let same = plan.repeats();
        for (e, same) in plan.entries.iter_mut().zip(same) {
            e.same_as = same;
        }
        plan
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    pub fn parse(text: &str, file: &str) -> Result<Plan, PlanError> {
        let p: Plan = serde_json::from_str(text).map_err(|source| PlanError::Json {
            file: file.into(),
            source,
        })?;
        let bad = |message: String| PlanError::Invalid {
            file: file.into(),
            message,
        };
        if p.format != PLAN_FORMAT {
            return Err(bad(format!(
                "format = {:?}: this orchestrator reads {PLAN_FORMAT:?}",
                p.format
            )));
        }
        for (i, e) in p.entries.iter().enumerate() {
            if let Err(why) = crate::studies::study::check_run_name(&e.name) {
                return Err(bad(format!("entries[{i}].name = {:?}: {why}", e.name)));
            }
            if e.index != i {
                return Err(bad(format!(
                    "entries[{i}].index = {}: must be {i}",
                    e.index
                )));
            }
            if e.scenario.is_some() == e.error.is_some() || e.scenario.is_some() != e.key.is_some()
            {
                return Err(bad(format!(
                    "entries[{i}] ({}): needs either `scenario` and `key`, or `error`",
                    e.name
                )));
            }
            if e.mode != p.mode {
                return Err(bad(format!(
                    "entries[{i}].mode = {}: the plan's mode is {}",
                    e.mode.name(),
                    p.mode.name()
                )));
            }
            let expected = RunPaths::new(Path::new(""), &e.name);
            if e.outputs.mcap != rel(&expected.mcap, Path::new(""))
                || e.outputs.metrics != rel(&expected.metrics, Path::new(""))
                || e.outputs.key != rel(&expected.key, Path::new(""))
            {
                return Err(bad(format!(
                    "entries[{i}].outputs = {:?}: must be runs/{}.{{mcap,metrics.json,key}}",
                    e.outputs, e.name
                )));
            }
        }
        for (i, (e, same)) in p.entries.iter().zip(p.repeats()).enumerate() {
            let message = match (e.same_as, same) {
                (Some(a), None) => format!(
                    "entries[{i}].same_as = {a}: no earlier entry has this entry's scenario"
                ),
                (None, Some(b)) => {
                    format!("entries[{i}].same_as is missing: entry {b} has the same scenario")
                }
                (Some(a), Some(b)) if a != b => format!(
                    "entries[{i}].same_as = {a}: the first earlier entry with the same scenario is {b}"
                ),
                _ => continue,
            };
            return Err(bad(message));
        }
        Ok(p)
    }

    pub fn load(path: &Path) -> Result<Plan, PlanError> {
        let text = crate::input::read_input(path, "run plan")?;
        Self::parse(&text, &path.display().to_string())
    }
}

impl Plan {
    /// For each entry, the first earlier entry whose resolved scenario is the same in all but the
    /// run's name (the default study's `boss_low_1.4mm_seed1` is `straight_low_fsd_seed1`: the FSD's own boss
    /// height), whose results are then this entry's bit for bit; `None` for the others and for
    /// unresolved entries. Derived once, when the plan is built, into [`PlanEntry::same_as`]
    /// (checked against it when a plan is read).
    pub fn same_as(&self) -> Vec<Option<usize>> {
        self.entries.iter().map(|e| e.same_as).collect()
    }

    /// [`Self::same_as`] derived from the entries' scenarios.
    fn repeats(&self) -> Vec<Option<usize>> {
        let anonymous: Vec<Option<String>> = self
            .entries
            .iter()
            .map(|e| {
                let mut sc = e.scenario().ok()?;
                sc.run.name.clear();
                Some(sc.to_toml())
            })
            .collect();
        (0..self.entries.len())
            .map(|i| {
                anonymous[i]
                    .as_ref()
                    .and_then(|a| (0..i).find(|&j| anonymous[j].as_ref() == Some(a)))
            })
            .collect()
    }

    /// The entries that run (those not [`Self::same_as`] another), longest first by their number
    /// of coupling steps (a run's cost is nearly proportional to it), in plan order among equals:
    /// with a few parallel jobs a long run started last would leave the other jobs idle at the end.
    pub fn run_order(&self) -> Vec<usize> {
        let same = self.same_as();
        let steps = |e: &PlanEntry| e.scenario().map_or(0, |sc| sc.clock().steps);
        let mut order: Vec<(u64, usize)> = self
            .entries
            .iter()
            .enumerate()
            .filter(|(i, _)| same[*i].is_none())
            .map(|(i, e)| (steps(e), i))
            .collect();
        order.sort_by_key(|&(n, i)| (std::cmp::Reverse(n), i));
        order.into_iter().map(|(_, i)| i).collect()
    }
}

impl PlanEntry {
    /// The entry's resolved scenario, parsed back from the plan.
    pub fn scenario(&self) -> Result<Scenario, EntryError> {
        match (&self.scenario, &self.error) {
            (Some(t), _) => Ok(Scenario::parse(
                t,
                &format!("<plan entry {} `{}`>", self.index, self.name),
            )?),
            (None, Some(e)) => Err(EntryError::Unresolved(e.clone())),
            (None, None) => Err(EntryError::NoScenario {
                index: self.index,
                name: self.name.clone(),
            }),
        }
    }

    pub fn paths(&self, out: &Path) -> RunPaths {
        RunPaths::new(out, &self.name)
    }

    /// The entry's outputs in `out` are those of a finished run with this entry's key.
    pub fn finished(&self, out: &Path) -> bool {
        let p = self.paths(out);
        self.key.is_some() && std::fs::read_to_string(&p.key).ok() == self.key && p.mcap.is_file()
    }
}

/// Runs entry `index` of `plan` into `out` (skipped when its outputs and key are there, unless
/// `force`). `opts.in_process` is taken from the plan.
pub fn run_entry(
    plan: &Plan,
    index: usize,
    out: &Path,
    opts: &RunOptions,
    force: bool,
) -> Result<RunResult, RunFailure> {
    let e = plan.entries.get(index).ok_or(RunFailure::NoEntry {
        index,
        entries: plan.entries.len(),
    })?;
    let sc = e.scenario()?;
    let key = e.key.as_deref().ok_or_else(|| RunFailure::NoKey {
        index,
        name: e.name.clone(),
    })?;
    let paths = e.paths(out);
    if let Some(dir) = paths.mcap.parent() {
        std::fs::create_dir_all(dir).map_err(|source| RunFailure::CreateDir {
            dir: dir.to_path_buf(),
            source,
        })?;
    }
    let mut opts = opts.clone();
    opts.in_process = e.mode.in_process();
    run_one(&sc, key, &paths, &opts, force)
}

/// Gives entry `to` the outputs of the finished entry `from` (its [`Plan::same_as`]), whose
/// result is `result` ([`link_run`]); skipped when its key and outputs are there (unless `force`).
pub fn link_entry(
    plan: &Plan,
    from: usize,
    to: usize,
    out: &Path,
    result: &RunResult,
    force: bool,
) -> Result<RunResult, RunFailure> {
    let (f, t) = (&plan.entries[from], &plan.entries[to]);
    let sc = t.scenario()?;
    let key = t.key.as_deref().ok_or_else(|| RunFailure::NoKey {
        index: to,
        name: t.name.clone(),
    })?;
    link_run(&sc, key, &f.paths(out), &t.paths(out), result, force)
}

/// Entry `index`'s outputs as those of its [`PlanEntry::same_as`] entry, when that one has
/// finished in `out` ([`link_entry`]); `None` when the entry is no such run or that one has not
/// finished (then it is run like any other).
pub fn link_if_finished(
    plan: &Plan,
    index: usize,
    out: &Path,
    force: bool,
) -> Option<(usize, Result<RunResult, RunFailure>)> {
    let j = plan.entries.get(index)?.same_as?;
    let f = plan.entries.get(j)?;
    let done = finished_run(&f.scenario().ok()?, f.key.as_deref()?, &f.paths(out))?;
    Some((j, link_entry(plan, j, index, out, &done, force)))
}

/// The plan's path inside a study directory.
pub fn plan_in(out: &Path) -> PathBuf {
    out.join(PLAN_IN_OUT_DIR)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Validated against the study file itself: every run of the embedded default study is an
    /// entry, in order, whose scenario parses back to the resolved one (same TOML, so the same
    /// key), and the JSON round-trips.
    #[test]
    fn the_default_study_plans_every_run_and_round_trips() {
        let f = StudyFile::default_study();
        let plan = Plan::build(
            &f,
            Path::new("."),
            "<embedded default study>",
            Mode::InProcess,
            "orchestrator size=1 mtime_ns=2\n",
        );
        assert_eq!(plan.entries.len(), f.runs.len());
        for (i, (e, r)) in plan.entries.iter().zip(&f.runs).enumerate() {
            assert_eq!((e.index, &e.name, &e.run), (i, &r.name, r));
            let sc = r.resolve(Path::new(".")).unwrap();
            let back = e.scenario().unwrap();
            assert_eq!(back.to_toml(), sc.to_toml(), "{}", e.name);
            assert_eq!(
                e.key.as_deref(),
                Some(run_key(&back, true, "orchestrator size=1 mtime_ns=2\n").as_str())
            );
            assert_eq!(e.outputs.mcap, format!("runs/{}.mcap", r.name));
        }
        let again = Plan::parse(&plan.to_json(), "x.json").unwrap();
        assert_eq!(again, plan);
    }

    #[test]
    fn a_run_that_does_not_resolve_keeps_its_error_and_bad_plans_are_named() {
        let f = StudyFile::parse(
            "[[runs]]\nname = \"a\"\nscenario = \"nope.toml\"\n",
            "x.toml",
        )
        .unwrap();
        let plan = Plan::build(
            &f,
            Path::new("/nonexistent"),
            "x.toml",
            Mode::MultiProcess,
            "",
        );
        assert!(
            plan.entries[0]
                .error
                .as_deref()
                .unwrap()
                .contains("nope.toml")
        );
        assert!(
            plan.entries[0]
                .scenario()
                .unwrap_err()
                .to_string()
                .contains("nope.toml")
        );
        let mut bad = plan.clone();
        bad.format = "other/9".into();
        assert!(
            Plan::parse(&bad.to_json(), "p.json")
                .unwrap_err()
                .to_string()
                .contains("format = \"other/9\"")
        );
        let mut bad = plan.clone();
        bad.entries[0].outputs.mcap = "../../etc/x.mcap".into();
        assert!(
            Plan::parse(&bad.to_json(), "p.json")
                .unwrap_err()
                .to_string()
                .contains("entries[0].outputs")
        );
        // An entry named `../../x` (whose outputs, derived from the name, are
        // then `runs/../../x.mcap`) is refused by name before anything is written; on 8d33ade
        // `run-plan` wrote its log and key outside `--out`.
        for name in ["../../x", "..", "a/b"] {
            let mut bad = plan.clone();
            bad.entries[0].name = name.into();
            let expected = RunPaths::new(Path::new(""), name);
            bad.entries[0].outputs.mcap = rel(&expected.mcap, Path::new(""));
            bad.entries[0].outputs.metrics = rel(&expected.metrics, Path::new(""));
            bad.entries[0].outputs.key = rel(&expected.key, Path::new(""));
            let e = Plan::parse(&bad.to_json(), "p.json")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("entries[0].name = {name:?}")),
                "{name}: {e}"
            );
        }
        let mut bad = plan;
        bad.entries[0].index = 3;
        assert!(
            Plan::parse(&bad.to_json(), "p.json")
                .unwrap_err()
                .to_string()
                .contains("entries[0].index = 3")
        );
    }

    /// Validated against the default study's own definitions: the FSD's boss height is 1.4 mm (from
    /// the reference study) and both tables run seeds 1-5, so `boss_low_1.4mm_seedK` and
    /// `boss_high_1.4mm_seedK` are `straight_low_fsd_seedK` and `straight_high_fsd_seedK` in all
    /// but their names, and nothing else is a duplicate; the order runs every other entry once, by
    /// non-increasing step count.
    #[test]
    fn duplicate_runs_are_found_and_the_longest_run_first() {
        let f = StudyFile::default_study();
        let plan = Plan::build(
            &f,
            Path::new("."),
            "<embedded default study>",
            Mode::InProcess,
            "",
        );
        let idx = |n: &str| plan.entries.iter().position(|e| e.name == n).unwrap();
        let same = plan.same_as();
        let dups: Vec<(usize, usize)> = same
            .iter()
            .enumerate()
            .filter_map(|(i, j)| j.map(|j| (i, j)))
            .collect();
        let mut expected = Vec::new();
        for cone in ["low", "high"] {
            for k in 1..=5 {
                expected.push((
                    idx(&format!("boss_{cone}_1.4mm_seed{k}")),
                    idx(&format!("straight_{cone}_fsd_seed{k}")),
                ));
            }
        }
        expected.sort_unstable();
        assert_eq!(dups, expected);
        let order = plan.run_order();
        assert_eq!(order.len(), plan.entries.len() - 10);
        let mut seen = order.clone();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), order.len());
        assert!(order.iter().all(|&i| same[i].is_none()));
        let steps: Vec<u64> = order
            .iter()
            .map(|&i| plan.entries[i].scenario().unwrap().clock().steps)
            .collect();
        assert!(steps.windows(2).all(|w| w[0] >= w[1]), "{steps:?}");
        assert!(steps[0] > *steps.last().unwrap());
        // A run with another step is another scenario.
        let mut g = f.clone();
        g.runs[idx("boss_low_1.4mm_seed1")].step_s = Some(0.00005);
        let plan = Plan::build(&g, Path::new("."), "x", Mode::InProcess, "");
        assert_eq!(plan.same_as().iter().flatten().count(), 9);
    }
}
