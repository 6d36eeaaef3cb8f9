"""``python -m yawdamp_dask PLAN.json --out DIR [--scheduler ADDR | --local N] [--orchestrator PATH]``"""

from __future__ import annotations

import argparse
import os
import shutil
import sys

from .runner import run_plan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m yawdamp_dask",
        description="Run the entries of a yawdamp run plan (orchestrator study STUDY.toml --plan PLAN.json) as "
        "dask.distributed tasks, then `orchestrator study --collect DIR`. Without --scheduler: a LocalCluster.",
    )
    ap.add_argument("plan", help="the run plan (JSON)")
    ap.add_argument("--out", required=True, help="the study's output directory (shared by every worker on a cluster)")
    where = ap.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDR", help="address of a running Dask scheduler (tcp://host:8786)")
    where.add_argument("--local", metavar="N", type=int, help="a LocalCluster of N single-threaded worker processes (default: the core count)")
    ap.add_argument("--orchestrator", metavar="PATH", help="the orchestrator binary, at the same path on every worker (default: $YAWDAMP_ORCHESTRATOR, then `orchestrator` on PATH)")
    ap.add_argument("--bin-dir", help="directory of damper-proc and vehicle-proc on the workers (default: next to the orchestrator)")
    ap.add_argument("--retries", type=int, default=3, help="retries of a failed task (default 3); a task of a lost worker is re-run by the scheduler")
    ap.add_argument("--run-id", help="base of the per-task run ids (default: generated)")
    ap.add_argument("--iox-prefix", default="yd", help="base of the per-task iceoryx2 prefixes (default: yd)")
    ap.add_argument("--min-workers", type=int, default=0, metavar="N", help="wait (up to 10 min) for N workers before submitting")
    ap.add_argument("--force", action="store_true", help="redo finished entries")
    ap.add_argument("--no-collect", action="store_true", help="do not run `orchestrator study --collect` at the end")
    a = ap.parse_args(argv)

    orch = a.orchestrator or os.environ.get("YAWDAMP_ORCHESTRATOR") or shutil.which("orchestrator")
    if not orch or not os.path.isfile(orch):
        print(f"error: orchestrator binary not found ({orch or 'give --orchestrator PATH'})", file=sys.stderr)
        return 2
    if not os.path.isfile(a.plan):
        print(f"error: {a.plan}: no such plan file", file=sys.stderr)
        return 2

    from distributed import Client, LocalCluster

    cluster = None
    if a.scheduler:
        client = Client(a.scheduler)
    else:
        cluster = LocalCluster(n_workers=a.local or os.cpu_count() or 1, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        if a.min_workers > 0:
            client.wait_for_workers(a.min_workers, timeout=600)
        return run_plan(
            a.plan, a.out, client, orch, retries=a.retries, run_id=a.run_id, iox_prefix=a.iox_prefix,
            bin_dir=a.bin_dir, force=a.force, collect=not a.no_collect,
            log=lambda s: print(s, flush=True),
        )
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
