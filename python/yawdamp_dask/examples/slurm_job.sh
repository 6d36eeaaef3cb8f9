#!/usr/bin/env bash
# A yawdamp study as one Slurm job without dask_jobqueue: a Dask scheduler on the first node,
# one single-threaded Dask worker per task slot, and the driver. The repository (with its release
# build and the venv of tools/requirements.txt + python/yawdamp_dask) and OUT are on a shared file
# system. Submit with:  sbatch python/yawdamp_dask/examples/slurm_job.sh studies/default.toml
#SBATCH --job-name=yawdamp-study
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=8
#SBATCH --time=02:00:00
set -euo pipefail
STUDY=${1:-studies/default.toml}
REPO=${REPO:-$SLURM_SUBMIT_DIR}
OUT=${OUT:-$REPO/out/study-$SLURM_JOB_ID}
PY=$REPO/.venv/bin/python
ORCH=$REPO/target/release/orchestrator
mkdir -p "$OUT"
"$ORCH" study "$STUDY" --plan "$OUT/plan.json"

SCHED_FILE=$OUT/scheduler.json
"$PY" -m distributed.cli.dask_scheduler --scheduler-file "$SCHED_FILE" --port 0 --dashboard-address :0 &
SCHED_PID=$!
trap 'kill $SCHED_PID 2>/dev/null || true' EXIT
while [ ! -s "$SCHED_FILE" ]; do sleep 1; done
# One worker process per node, one task slot per 2 cores (a run's 5 processes in lockstep).
srun --ntasks="$SLURM_JOB_NUM_NODES" --ntasks-per-node=1 \
  "$PY" -m distributed.cli.dask_worker --scheduler-file "$SCHED_FILE" \
  --nworkers $((SLURM_CPUS_PER_TASK / 2)) --nthreads 1 --local-directory /tmp &
ADDR=$("$PY" -c "import json,sys; print(json.load(open(sys.argv[1]))['address'])" "$SCHED_FILE")
"$PY" -m yawdamp_dask "$OUT/plan.json" --out "$OUT" --scheduler "$ADDR" --orchestrator "$ORCH"
