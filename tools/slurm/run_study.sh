#!/usr/bin/env bash
# A study run through Slurm both ways on this machine, compared with the same study run locally:
#
#   1. local:   orchestrator study STUDY --jobs 2 --out OUT/local            (the reference)
#   2. dask:    python/yawdamp_dask/examples/slurm_cluster.py OUT/plan.json OUT/dask
#               (dask_jobqueue SLURMCluster: the scheduler here, 2 Slurm jobs of one single-
#               threaded Dask worker each, 1 CPU and 4 GB each)
#   3. sbatch:  sbatch python/yawdamp_dask/examples/slurm_job.sh STUDY OUT/sbatch
#               (one job of 2 CPUs: the scheduler and the driver in its batch step, 2 workers in
#               its srun step)
#   4. the job ids and their sacct lines;
#   5. each Slurm output against the local one:
#      `orchestrator diff` of the study directories (every table) and of every run (metrics;
#      every logged signal with --signals), and tools/slurm/compare_outputs.py (SHA-256 of every
#      CSV table, key, metrics JSON and figure; every MCAP log record by record).
#
#   tools/slurm/run_study.sh [STUDY.toml] [OUT]      (default studies/default.toml, out/slurm-study)
#   tools/slurm/run_study.sh --compare OUT           only step 5 (the comparison) again, of an OUT
#
# Needs: the release binaries in target/release (it builds nothing), the venv .venv with
# tools/requirements.txt, python/yawdamp_dask and tools/requirements-slurm.txt (dask_jobqueue), and
# root (it starts the single-node Slurm of tools/slurm/single_node.sh, and stops it at the end
# unless KEEP_SLURM=1). Everything it prints is also in OUT/run_study.log; the sacct lines in
# OUT/sacct.txt, the comparisons in OUT/compare-*.txt, the SHA-256 manifests in OUT/sha256-*.txt.
# Exit status 0 when both Slurm outputs are identical to the local one.
set -euo pipefail
cd "$(dirname "$0")/../.."
REPO=$PWD
ORCH=$REPO/target/release/orchestrator
PY=$REPO/.venv/bin/python
JOBS=${JOBS:-2}

say() { echo "== $*"; }
secs() { echo $(($(date +%s) - $1)); }

# Each Slurm output (dask/, sbatch/) against OUT/local; sets RESULT=1 on any difference.
compare() {
  local x n same r last f
  cmp -s "$OUT/plan.json" "$OUT/local/plan.json" && cmp -s "$OUT/plan.json" "$OUT/sbatch/plan.json" \
    && echo "plan.json: the same file in local/, dask/ (copied) and sbatch/ (written by the job)" \
    || { echo "plan.json differs between the runs"; RESULT=1; }
  for x in dask sbatch; do
    say "$x: orchestrator diff local $x (the study's tables)"
    "$ORCH" diff "$OUT/local" "$OUT/$x" >"$OUT/diff-study-$x.txt" 2>&1 || RESULT=1
    grep -v '^bench/loops/' "$OUT/diff-study-$x.txt"
    echo "(and $(grep -c '^bench/loops/.*: same' "$OUT/diff-study-$x.txt") bench/loops/*.csv the same: diff-study-$x.txt)"
    say "$x: orchestrator diff --signals per run (metrics and every logged channel), $JOBS at a time"
    rm -rf "$OUT/diff-runs-$x"
    mkdir -p "$OUT/diff-runs-$x"
    ls "$OUT/local/runs/" | sed -n 's/\.mcap$//p' | xargs -P "$JOBS" -I{} sh -c \
      '"$0" diff --signals "$1/local/runs/{}.mcap" "$1/$2/runs/{}.mcap" >"$1/diff-runs-$2/{}.txt" 2>&1 || true' \
      "$ORCH" "$OUT" "$x"
    n=0 same=0
    : >"$OUT/diff-runs-$x.txt"
    for f in "$OUT/local/runs/"*.mcap; do
      r=$(basename "$f" .mcap)
      n=$((n + 1))
      last=$(tail -n 1 "$OUT/diff-runs-$x/$r.txt" 2>/dev/null || echo "no output")
      echo "$r: $last" >>"$OUT/diff-runs-$x.txt"
      case "$last" in same:*) same=$((same + 1)) ;; *) RESULT=1 ;; esac
    done
    echo "orchestrator diff --signals: $same/$n runs the same (diff-runs-$x.txt, each run's output in diff-runs-$x/)"
    say "$x: compare_outputs.py local $x (sha256 of tables, keys, metrics, figures; MCAP record by record)"
    "$PY" tools/slurm/compare_outputs.py "$OUT/local" "$OUT/$x" --manifest "$OUT/sha256-$x.txt" >"$OUT/compare-$x.txt" || RESULT=1
    cat "$OUT/compare-$x.txt"
  done
  (cd "$OUT/local" && sha256sum ./*.csv bench/results.csv) >"$OUT/sha256-tables-local.txt"
  say "the tables' sha256 (local; the same in dask/ and sbatch/ when identical above)"
  cat "$OUT/sha256-tables-local.txt"
}

if [ "${1:-}" = --compare ]; then
  OUT=$(cd "${2:?--compare OUT}" && pwd)
  RESULT=0
  compare
  say "result: $([ $RESULT = 0 ] && echo "IDENTICAL: both Slurm outputs equal the local one" || echo "DIFFERENT (see above)")"
  exit $RESULT
fi

STUDY=${1:-studies/default.toml}
OUT=${2:-out/slurm-study}
for f in "$ORCH" "$REPO/target/release/damper-proc" "$REPO/target/release/vehicle-proc" "$PY"; do
  [ -x "$f" ] || { echo "run_study.sh: $f missing (release build, venv: see the header)" >&2; exit 2; }
done
"$PY" -c "import dask_jobqueue, yawdamp_dask" || { echo "run_study.sh: the venv lacks dask_jobqueue or yawdamp_dask" >&2; exit 2; }
[ -e "$OUT" ] && { echo "run_study.sh: $OUT exists: give a new OUT (or remove it)" >&2; exit 2; }
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
exec > >(tee "$OUT/run_study.log") 2>&1

tools/slurm/single_node.sh start
if [ "${KEEP_SLURM:-0}" != 1 ]; then trap 'tools/slurm/single_node.sh stop' EXIT; fi
say "$(sinfo --version); node: $(scontrol show node "$(hostname -s)" | grep -o 'CPUTot=[0-9]*\|RealMemory=[0-9]*' | tr '\n' ' ')"

say "plan: $ORCH study $STUDY --plan $OUT/plan.json"
"$ORCH" study "$STUDY" --plan "$OUT/plan.json"

say "1. local reference: orchestrator study $STUDY --jobs $JOBS --out $OUT/local"
t=$(date +%s)
"$ORCH" study "$STUDY" --jobs "$JOBS" --out "$OUT/local" >"$OUT/local.log" 2>&1 || { tail -20 "$OUT/local.log"; exit 1; }
tail -n 1 "$OUT/local.log"
say "local: $(secs "$t") s"

say "2. dask_jobqueue: slurm_cluster.py $OUT/plan.json $OUT/dask --jobs $JOBS --cpus-per-job 1 --memory 4GB --interface lo"
t=$(date +%s)
DASK_STATUS=0
"$PY" python/yawdamp_dask/examples/slurm_cluster.py "$OUT/plan.json" "$OUT/dask" \
  --jobs "$JOBS" --cpus-per-job 1 --memory 4GB --interface lo >"$OUT/dask.log" 2>&1 || DASK_STATUS=$?
grep -E '^(runs:|collected|study done)' "$OUT/dask.log" || true
DASK_IDS=$(sed -n 's/^slurm job ids[^:]*: //p' "$OUT/dask.log" | xargs)
say "dask_jobqueue: exit $DASK_STATUS, $(secs "$t") s, Slurm jobs $DASK_IDS"

say "3. sbatch: sbatch --wait --nodes=1 --cpus-per-task=$JOBS --mem=4G python/yawdamp_dask/examples/slurm_job.sh $STUDY $OUT/sbatch"
t=$(date +%s)
SBATCH_STATUS=0
# --wait: sbatch returns when the job has ended, with the job's exit status. The plan the job
# writes is the same file as $OUT/plan.json (checked below).
SBATCH_ID=$(YAWDAMP_CPUS_PER_RUN=1 DASK_INTERFACE=lo sbatch --parsable --wait --nodes=1 --cpus-per-task="$JOBS" \
  --mem=4G --output="$OUT/sbatch-%j.log" python/yawdamp_dask/examples/slurm_job.sh "$STUDY" "$OUT/sbatch") || SBATCH_STATUS=$?
SBATCH_ID=${SBATCH_ID%%;*}
grep -E '^(slurm_job.sh|runs:|collected|study done)' "$OUT/sbatch-$SBATCH_ID.log" || true
say "sbatch: job $SBATCH_ID, exit $SBATCH_STATUS, $(secs "$t") s"

say "4. sacct (the accounting records of every job above)"
IDS=$(echo $DASK_IDS $SBATCH_ID | tr ' ' ',')
# A job's record reaches slurmdbd shortly after it ends: wait until none of them is still open.
for ((i = 0; i < 60; i++)); do
  sacct -n -X -j "$IDS" -o State | grep -qE 'RUNNING|PENDING|COMPLETING' || break
  sleep 1
done
sacct -j "$IDS" --format=JobID,JobName%16,Partition,AllocCPUS,ReqMem,State%16,ExitCode,Start,End,Elapsed,NodeList | tee "$OUT/sacct.txt"

say "5. identical outputs: each Slurm study against the local one"
RESULT=0
compare

[ "$DASK_STATUS" = 0 ] && [ "$SBATCH_STATUS" = 0 ] || RESULT=1
say "result: $([ $RESULT = 0 ] && echo "IDENTICAL: both Slurm outputs equal the local one" || echo "DIFFERENT or FAILED (see above)")"
say "Slurm job ids: dask_jobqueue $DASK_IDS; sbatch $SBATCH_ID"
exit $RESULT
