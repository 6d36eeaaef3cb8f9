#!/usr/bin/env bash
# A yawdamp study as one Slurm job without dask_jobqueue: a Dask scheduler and the driver
# (python -m yawdamp_dask) in the batch step on the first node, single-threaded Dask workers on
# every node of the allocation (one srun step, one task per node), then `orchestrator study
# --collect`. The repository (with its release build and the venv of tools/requirements.txt +
# python/yawdamp_dask) and OUT are on a file system every node mounts at the same path.
#
# Submit from the repository (the job runs in the submit directory; Slurm runs a copy of this
# script, so paths come from $SLURM_SUBMIT_DIR or $REPO, never from the script's own location):
#
#   sbatch python/yawdamp_dask/examples/slurm_job.sh [STUDY.toml] [OUT]
#
# STUDY defaults to studies/default.toml, OUT to $REPO/out/study-$SLURM_JOB_ID. The #SBATCH lines
# below are defaults for a cluster; sbatch's command-line options override them, e.g. on one
# 2-core node (tools/slurm/run_study.sh):
#
#   YAWDAMP_CPUS_PER_RUN=1 DASK_INTERFACE=lo sbatch --nodes=1 --cpus-per-task=2 --mem=4G \
#       python/yawdamp_dask/examples/slurm_job.sh studies/default.toml out/sbatch
#
# Environment (exported to the job by sbatch):
#   REPO                  the repository (default: $SLURM_SUBMIT_DIR)
#   YAWDAMP_PYTHON        the venv's python (default: $REPO/.venv/bin/python)
#   YAWDAMP_CPUS_PER_RUN  CPUs per co-simulation (default 2: a run's processes in lockstep keep
#                         about 1-2 cores busy); workers per node = cpus-per-task / this, at least 1
#   WORKERS_PER_NODE      set the workers per node directly instead
#   DASK_INTERFACE        network interface of the scheduler and workers (ib0, eth0; lo on one node)
#
#SBATCH --job-name=yawdamp-study
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=8
#SBATCH --time=02:00:00
set -euo pipefail
STUDY=${1:-studies/default.toml}
REPO=${REPO:-$SLURM_SUBMIT_DIR}
OUT=${2:-${OUT:-$REPO/out/study-$SLURM_JOB_ID}}
PY=${YAWDAMP_PYTHON:-$REPO/.venv/bin/python}
ORCH=$REPO/target/release/orchestrator
CPUS=${SLURM_CPUS_PER_TASK:-1}
PER_RUN=${YAWDAMP_CPUS_PER_RUN:-2}
NW=${WORKERS_PER_NODE:-$((CPUS / PER_RUN))}
[ "$NW" -ge 1 ] || NW=1
IFACE=()
[ -n "${DASK_INTERFACE:-}" ] && IFACE=(--interface "$DASK_INTERFACE")
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
echo "slurm_job.sh: job $SLURM_JOB_ID on $SLURM_JOB_NODELIST: $SLURM_JOB_NUM_NODES node(s) x $NW worker(s), study $STUDY -> $OUT"
"$ORCH" study "$STUDY" --plan "$OUT/plan.json"

# The scheduler writes its address to a file in OUT (a stale one from an earlier job is removed
# first: the driver and the workers would read its address).
SCHED_FILE=$OUT/scheduler-$SLURM_JOB_ID.json
rm -f "$SCHED_FILE"
"$PY" -m distributed.cli.dask_scheduler --scheduler-file "$SCHED_FILE" --port 0 --dashboard-address :0 "${IFACE[@]}" &
SCHED_PID=$!
SRUN_PID=
cleanup() {
  # Whatever is still running: the workers' step (srun cancels it), then the scheduler.
  [ -n "$SRUN_PID" ] && kill -TERM "$SRUN_PID" 2>/dev/null && wait "$SRUN_PID" 2>/dev/null || true
  kill -TERM "$SCHED_PID" 2>/dev/null && wait "$SCHED_PID" 2>/dev/null || true
  rm -f "$SCHED_FILE"
}
trap cleanup EXIT
for ((i = 0; i < 120; i++)); do
  [ -s "$SCHED_FILE" ] && break
  kill -0 "$SCHED_PID" 2>/dev/null || { echo "slurm_job.sh: the Dask scheduler exited" >&2; exit 1; }
  sleep 1
done
[ -s "$SCHED_FILE" ] || { echo "slurm_job.sh: no scheduler file after 120 s" >&2; exit 1; }
ADDR=$("$PY" -c "import json,sys; print(json.load(open(sys.argv[1]))['address'])" "$SCHED_FILE")

# One srun task per node, each a nanny with NW single-threaded workers. Since Slurm 22.05 srun does
# not inherit --cpus-per-task from sbatch: it is given again.
srun --ntasks="$SLURM_JOB_NUM_NODES" --ntasks-per-node=1 --cpus-per-task="$CPUS" \
  "$PY" -m distributed.cli.dask_worker "$ADDR" "${IFACE[@]}" \
  --nworkers "$NW" --nthreads 1 --local-directory "${TMPDIR:-/tmp}" &
SRUN_PID=$!
STATUS=0
"$PY" -m yawdamp_dask "$OUT/plan.json" --out "$OUT" --scheduler "$ADDR" --orchestrator "$ORCH" || STATUS=$?

# The workers are retired through the scheduler, so that each dask worker exits 0 and the srun
# step ends COMPLETED (a SIGTERM to srun would cancel the step: CANCELLED in sacct).
"$PY" - "$ADDR" <<'EOF' || echo "slurm_job.sh: retiring the workers failed: the step is cancelled" >&2
import sys
from distributed import Client
with Client(sys.argv[1], timeout=30) as c:
    c.retire_workers(workers=list(c.scheduler_info()["workers"]), close_workers=True)
EOF
for ((i = 0; i < 120; i++)); do kill -0 "$SRUN_PID" 2>/dev/null || break; sleep 0.5; done
if ! kill -0 "$SRUN_PID" 2>/dev/null; then
  wait "$SRUN_PID" || echo "slurm_job.sh: the workers' step exited with $?" >&2
  SRUN_PID=
fi
exit "$STATUS"
