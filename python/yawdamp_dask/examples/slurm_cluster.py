"""A yawdamp study on a Slurm cluster through dask_jobqueue (`pip install -r tools/requirements-slurm.txt`).

Run on the login node, with the repository (its release build and venv) and OUT on a file system
every compute node mounts at the same path:

    target/release/orchestrator study studies/default.toml --plan /shared/plan.json
    .venv/bin/python python/yawdamp_dask/examples/slurm_cluster.py /shared/plan.json /shared/out \\
        --jobs 16 --cpus-per-job 2 --memory 4GB --queue compute

The Dask scheduler runs in this process (on the login node); each Slurm job is one Dask worker
with one single-threaded task slot: one co-simulation at a time, its four damper processes and
its vehicle process on that job's node (they run in lockstep: about 1-2 busy cores, hence
`--cpus-per-job 2` by default). The workers' job logs go to OUT/slurm-logs. It prints the job
script it submits and the Slurm job ids (`slurm job ids: ...`), then runs the plan
(`yawdamp_dask.run_plan`) and `orchestrator study --collect OUT`; exit status 0 when every entry
finished. The jobs end with the study: the workers are retired, so that each job exits 0
(COMPLETED in sacct); a job still there a minute later is cancelled.

Run for real on a single-node Slurm 22.05 (tools/slurm/single_node.sh, tools/slurm/run_study.sh:
`--jobs 2 --cpus-per-job 1 --interface lo` on a 2-core machine; docs/studies.md).

For PBS use `dask_jobqueue.PBSCluster` with the same arguments (and `resource_spec` / `queue` as
your site asks).
"""

import argparse
import os
import subprocess
import sys
import time

from dask_jobqueue import SLURMCluster
from distributed import Client

from yawdamp_dask import run_plan

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "../../.."))


def job_ids(cluster) -> list:
    """The Slurm job ids of the cluster's current jobs (those sbatch has accepted)."""
    return sorted(j.job_id for j in cluster.workers.values() if getattr(j, "job_id", None))


def in_queue(ids: list) -> bool:
    """Whether any of these jobs is still in Slurm's queue (squeue)."""
    p = subprocess.run(["squeue", "-h", "-o", "%i", "-j", ",".join(ids)], capture_output=True, text=True)
    return p.returncode == 0 and bool(p.stdout.strip())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("plan", help="the run plan (orchestrator study STUDY.toml --plan PLAN.json), on the shared file system")
    ap.add_argument("out", help="the study's output directory, on the shared file system")
    ap.add_argument("--jobs", type=int, default=int(os.environ.get("YAWDAMP_SLURM_JOBS", 16)), help="Slurm jobs = Dask workers = runs at once (default 16, env YAWDAMP_SLURM_JOBS)")
    ap.add_argument("--cpus-per-job", type=int, default=int(os.environ.get("YAWDAMP_SLURM_CPUS", 2)), help="CPUs each job books (sbatch --cpus-per-task; default 2, env YAWDAMP_SLURM_CPUS): one run's processes")
    ap.add_argument("--memory", default=os.environ.get("YAWDAMP_SLURM_MEMORY", "4GB"), help="memory of each job (sbatch --mem; default 4GB, env YAWDAMP_SLURM_MEMORY)")
    ap.add_argument("--walltime", default=os.environ.get("YAWDAMP_SLURM_WALLTIME", "02:00:00"), help="time limit of each job (default 02:00:00)")
    ap.add_argument("--queue", default=os.environ.get("YAWDAMP_SLURM_QUEUE"), help="partition (sbatch -p; default: the cluster's default)")
    ap.add_argument("--account", default=os.environ.get("YAWDAMP_SLURM_ACCOUNT"), help="account (sbatch -A)")
    ap.add_argument("--job-extra", action="append", default=[], metavar="DIRECTIVE", help="one more #SBATCH line, e.g. --job-extra=--constraint=avx2 (repeatable)")
    ap.add_argument("--python", default=os.environ.get("YAWDAMP_PYTHON", sys.executable), help="the venv's python on the compute nodes (default: this one, env YAWDAMP_PYTHON)")
    ap.add_argument("--interface", default=os.environ.get("YAWDAMP_DASK_INTERFACE"), help="network interface of the scheduler and workers (e.g. ib0; lo on a single node)")
    ap.add_argument("--local-directory", default=None, help="workers' scratch directory on the node (default: Dask's, under $TMPDIR)")
    ap.add_argument("--orchestrator", default=os.path.join(REPO, "target/release/orchestrator"), help="the orchestrator binary, same path on every node (default: this repository's release build)")
    ap.add_argument("--retries", type=int, default=3, help="retries of a failed task (default 3)")
    a = ap.parse_args(argv)

    os.makedirs(a.out, exist_ok=True)
    log_dir = os.path.join(os.path.abspath(a.out), "slurm-logs")
    cluster = SLURMCluster(
        job_name="yawdamp-worker",
        cores=1,  # one thread: one co-simulation at a time per worker
        processes=1,
        job_cpu=a.cpus_per_job,  # what the job books (a run's processes), not the worker's threads
        memory=a.memory,
        walltime=a.walltime,
        queue=a.queue,
        account=a.account,
        job_extra_directives=a.job_extra,
        python=a.python,
        interface=a.interface,
        local_directory=a.local_directory,
        log_directory=log_dir,
    )
    with cluster, Client(cluster) as client:
        print("--- the job script of each worker (sbatch) ---", flush=True)
        print(cluster.job_script(), flush=True)
        print("---", flush=True)
        cluster.scale(jobs=a.jobs)
        # The job ids as soon as sbatch has given them (the workers themselves may queue longer).
        deadline = time.monotonic() + 120
        while len(job_ids(cluster)) < a.jobs and time.monotonic() < deadline:
            time.sleep(0.5)
        submitted = job_ids(cluster)
        print(f"slurm job ids: {' '.join(submitted)}", flush=True)
        status = run_plan(a.plan, a.out, client, orchestrator=a.orchestrator, retries=a.retries, log=lambda s: print(s, flush=True))
        # A job that died and was replaced during the run has a new id: report every one seen.
        ids = job_ids(cluster)
        later = [j for j in ids if j not in submitted]
        if later:
            print(f"slurm job ids (replacements during the run): {' '.join(later)}", flush=True)
        # End the jobs cleanly: retire every worker (named: without names the scheduler picks
        # only the ones it can spare), so that each worker's job script exits 0 and Slurm
        # records the job COMPLETED; the cluster's close then cancels (scancel) only jobs that are
        # still there after a minute.
        client.retire_workers(workers=list(client.scheduler_info()["workers"]), close_workers=True)
        deadline = time.monotonic() + 60
        while ids and in_queue(ids) and time.monotonic() < deadline:
            time.sleep(0.5)
    return status


if __name__ == "__main__":
    sys.exit(main())
