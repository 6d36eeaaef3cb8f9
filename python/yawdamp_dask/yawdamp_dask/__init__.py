"""Run a yawdamp study on Dask.

Each entry of a run plan (``orchestrator study STUDY.toml --plan PLAN.json``) becomes one
``dask.distributed`` task that runs ``orchestrator run-plan PLAN.json --index I --out DIR`` on a
worker: one whole co-simulation per task (its damper and vehicle processes share that node's
memory); the engine distributes runs, never the processes of one run. Results go to the shared
output directory; ``orchestrator study --collect DIR`` builds the tables and report at the end.

``run_plan`` is the library entry point, ``python -m yawdamp_dask`` the command line.
"""

from .runner import EntryFailed, load_plan, run_entry, run_plan

__all__ = ["EntryFailed", "load_plan", "run_entry", "run_plan"]
