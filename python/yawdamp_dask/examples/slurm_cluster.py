"""A yawdamp study on a Slurm cluster through dask_jobqueue (`pip install dask-jobqueue`).

Run on the login node, with the repository (and its release build) and OUT on a file system
every compute node mounts at the same path:

    target/release/orchestrator study studies/default.toml --plan /shared/plan.json
    python python/yawdamp_dask/examples/slurm_cluster.py /shared/plan.json /shared/out

Each Slurm job is one Dask worker with one task slot: one co-simulation at a time, its four damper
processes and its vehicle process on that node. For PBS use `dask_jobqueue.PBSCluster` with the
same arguments (and `resource_spec` / `queue` as your site asks).
"""

import os
import sys

from dask_jobqueue import SLURMCluster
from distributed import Client

from yawdamp_dask import run_plan

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "../../.."))


def main() -> int:
    plan, out = sys.argv[1], sys.argv[2]
    cluster = SLURMCluster(
        cores=2,  # a co-simulation's processes run in lockstep: about 1-2 busy cores
        processes=1,
        memory="4GB",
        walltime="02:00:00",
        worker_extra_args=["--nthreads", "1"],
        # queue="compute", account="...", job_extra_directives=["--constraint=..."],
    )
    cluster.scale(jobs=16)  # 16 runs at once
    with Client(cluster) as client:
        return run_plan(plan, out, client, orchestrator=os.path.join(REPO, "target/release/orchestrator"), retries=3)


if __name__ == "__main__":
    sys.exit(main())
