"""Submits the entries of a run plan as dask.distributed tasks and collects the study."""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Callable, Optional

#: The plan format this package reads (the orchestrator's ``PLAN_FORMAT``).
PLAN_FORMAT = "yawdamp-plan/1"


class EntryFailed(RuntimeError):
    """``orchestrator run-plan`` exited non-zero (the task fails; Dask retries it)."""


def load_plan(path) -> dict:
    """The plan JSON, its format checked."""
    with open(path, encoding="utf-8") as f:
        plan = json.load(f)
    if plan.get("format") != PLAN_FORMAT:
        raise ValueError(f"{path}: format = {plan.get('format')!r}: this package reads {PLAN_FORMAT!r}")
    return plan


def _kill_me_with_parent(parent_pid: int) -> Callable[[], None]:
    """A ``preexec_fn`` that makes the kernel SIGKILL the orchestrator when the worker that
    started it dies (Linux ``PR_SET_PDEATHSIG``), so that a lost worker's run does not go on
    writing the files its retry on another worker writes. Elsewhere it does nothing."""

    def f() -> None:
        if sys.platform.startswith("linux"):
            try:
                libc = ctypes.CDLL(None, use_errno=True)
                libc.prctl(1, 9, 0, 0, 0)  # PR_SET_PDEATHSIG = 1, SIGKILL = 9
            except (OSError, AttributeError):
                return
            if os.getppid() != parent_pid:  # the worker died before prctl
                os._exit(1)

    return f


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().name)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_entry(
    orchestrator: str,
    plan: str,
    index: int,
    out: str,
    run_id: str,
    iox_prefix: str,
    bin_dir: Optional[str] = None,
    force: bool = False,
    after: Optional[dict] = None,
) -> dict:
    """Runs entry ``index`` of ``plan`` into ``out`` with ``orchestrator run-plan`` (the task body).

    ``after``: the result of the entry this one's ``same_as`` names (passed as its future, so
    that Dask runs this task once that one has finished); ``run-plan`` then gives this entry that
    entry's outputs (status ``linked``) instead of running the same scenario again.

    Every execution has its own run id (``run_id``, the entry and a random token). The iceoryx2
    prefix is the entry's own (``iox_prefix`` + ``e<index>_``), the same for every attempt: a
    retry on the node of an attempt killed with its worker removes what that attempt left (the
    orchestrator sweeps the dead nodes of its prefix at start and end), and no two attempts of
    one entry run at once (a retry starts after the attempt failed). Returns the entry's index, status
    (``done``, ``skipped``, or ``refused`` with ``error`` for bad input, exit 2, which a retry
    would not change), wall seconds and the worker; raises :class:`EntryFailed` (retried) with
    the end of the orchestrator's stderr for any other non-zero exit.
    """
    token = uuid.uuid4().hex[:6]
    cmd = [
        orchestrator, "run-plan", plan, "--index", str(index), "--out", out,
        "--run-id", f"{run_id}-e{index}-{token}", "--iox-prefix", f"{iox_prefix}e{index}_",
    ]
    if bin_dir:
        cmd += ["--bin-dir", bin_dir]
    if force:
        cmd.append("--force")
    t0 = time.monotonic()
    p = subprocess.run(
        cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True, preexec_fn=_kill_me_with_parent(os.getpid())
    )
    seconds = time.monotonic() - t0
    tail = "\n".join(p.stderr.strip().splitlines()[-5:])
    if p.returncode == 2:
        # Bad input (e.g. the plan names other binaries): the same on every retry, not retried.
        return {"index": index, "status": "refused", "error": f"`{' '.join(cmd)}` exited with 2: {tail}", "seconds": seconds, "worker": _worker_name()}
    if p.returncode != 0:
        raise EntryFailed(f"entry {index}: `{' '.join(cmd)}` exited with {p.returncode}: {tail}")
    status = "skipped" if "skipped" in p.stdout else "linked" if "linked" in p.stdout else "done"
    return {"index": index, "status": status, "seconds": seconds, "worker": _worker_name()}


def run_bench(orchestrator: str, out: str, in_process: bool, iox_prefix: str, bin_dir: Optional[str] = None) -> dict:
    """Runs the default bench (EN 13802 style) into ``out/bench`` as the local study does (the task
    body of a plan whose study asks for it)."""
    cmd = [orchestrator, "bench", "--out", str(Path(out) / "bench"), "--jobs", "1", "--iox-prefix", f"{iox_prefix}bench_"]
    if in_process:
        cmd.append("--in-process")
    if bin_dir:
        cmd += ["--bin-dir", bin_dir]
    t0 = time.monotonic()
    p = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True, preexec_fn=_kill_me_with_parent(os.getpid()))
    if p.returncode != 0:
        tail = "\n".join(p.stderr.strip().splitlines()[-5:])
        raise EntryFailed(f"bench: `{' '.join(cmd)}` exited with {p.returncode}: {tail}")
    return {"index": None, "status": "done", "seconds": time.monotonic() - t0, "worker": _worker_name()}


def run_plan(
    plan_path,
    out,
    client,
    orchestrator: str,
    retries: int = 3,
    run_id: Optional[str] = None,
    iox_prefix: str = "yd",
    bin_dir: Optional[str] = None,
    force: bool = False,
    collect: bool = True,
    log: Callable[[str], None] = print,
) -> int:
    """Runs every entry of the plan on ``client``'s cluster, then ``orchestrator study
    --collect out``. Returns the exit status: 0 when every entry finished and the collect
    succeeded, 1 otherwise.

    ``out`` must be a directory every worker sees at the same path (a shared file system on a
    cluster). The plan is copied to ``out/plan.json`` (the copy the workers read and the collect
    uses). A finished entry (same key) is skipped by ``run-plan``, so re-submitting a plan runs
    only what is missing. A task whose worker dies is re-run by the scheduler on another worker;
    a task that fails is retried ``retries`` times. An entry whose scenario is an earlier entry's
    (its ``same_as``) runs after that entry and gets its outputs (``run-plan`` links them).
    """
    t0 = time.monotonic()
    orchestrator = str(Path(orchestrator).resolve())
    out_dir = Path(out).resolve()
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    plan = load_plan(plan_path)
    shared_plan = out_dir / "plan.json"
    if Path(plan_path).resolve() != shared_plan:
        shutil.copyfile(plan_path, shared_plan)
    run_id = run_id or f"dask{uuid.uuid4().hex[:8]}"
    entries = plan["entries"]
    failures = []
    futures = []
    by_key = {}
    from distributed import as_completed

    # An entry whose scenario is an earlier one's (`same_as`) runs after it, and gets its outputs.
    by_index = {}
    for e in entries:
        if e.get("error"):
            failures.append(f"{e['name']}: {e['error']}")
            continue
        after = by_index.get(e.get("same_as"))
        f = client.submit(
            run_entry, orchestrator, str(shared_plan), e["index"], str(out_dir), run_id, iox_prefix, bin_dir, force, after,
            key=f"yawdamp-{run_id}-entry-{e['index']}", retries=retries, pure=False,
        )
        futures.append(f)
        by_key[f.key] = e
        by_index[e["index"]] = f
    # The bench is not a plan entry (it has no key): one task when the study asks for it and
    # `out/bench/results.csv` is not there yet (or with force).
    bench_task = bool(plan.get("bench")) and (force or not (out_dir / "bench" / "results.csv").is_file())
    if bench_task:
        f = client.submit(
            run_bench, orchestrator, str(out_dir), plan["mode"] == "in-process", iox_prefix, bin_dir,
            key=f"yawdamp-{run_id}-bench", retries=retries, pure=False,
        )
        futures.append(f)
        by_key[f.key] = {"name": "bench"}
    n = len(entries) + bench_task
    log(f"yawdamp_dask: {len(futures) - bench_task} of {len(entries)} entries submitted ({len(failures)} unresolved){' and the bench' if bench_task else ''} to {client.scheduler.address} -> {out_dir}")
    counts = {"done": 0, "skipped": 0, "linked": 0}
    k = len(failures)
    for f in as_completed(futures):
        e = by_key[f.key]
        k += 1
        try:
            r = f.result()
            if r["status"] == "refused":
                failures.append(f"{e['name']}: {r['error']}")
                log(f"[{k}/{n}] {e['name']}: REFUSED: {r['error']}")
                continue
            if r["index"] is not None:
                counts[r["status"]] += 1
            log(f"[{k}/{n}] {e['name']}: {r['status']} in {r['seconds']:.1f} s on {r['worker']}")
        except Exception as exc:  # the task failed after its retries, or the scheduler gave up on it
            failures.append(f"{e['name']}: {exc}")
            log(f"[{k}/{n}] {e['name']}: FAILED: {exc}")
    log(f"runs: {counts['done']} run, {counts['skipped']} skipped (finished, same key), {len(failures)} failed, {counts['linked']} linked (an earlier entry's scenario: its outputs), {time.monotonic() - t0:.1f} s")
    for fl in failures:
        log(f"  failed: {fl}")
    status = 1 if failures else 0
    if collect:
        c = subprocess.run([orchestrator, "study", "--collect", str(out_dir)], stdin=subprocess.DEVNULL)
        status = status or (0 if c.returncode == 0 else 1)
    return status

