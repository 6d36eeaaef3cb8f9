#!/usr/bin/env python3
"""Compares two study output directories file for file (the local study against one run through
Slurm, tools/slurm/run_study.sh): byte for byte (SHA-256) every CSV table (the study's tables and
the bench's), every run's `.key` and `.metrics.json`, every figure; and every MCAP log record by
record.

An MCAP log of the same run is not the same bytes from one execution to another: its `run`
metadata holds the run id (`--run-id`: generated per execution) and each `participant/*` metadata
the pid of its process (`mode = "child process pid N"`). Those records come before the data
chunks, so every offset after them (chunk, metadata and attachment indexes, summary offsets, the
footer) and the CRCs over the data and summary sections move with their lengths. This script
parses both logs (the mcap package's stream reader, chunks not decompressed: a chunk's records
compare as its compressed bytes and CRC) and accepts exactly those differences; any other one (a
chunk, a message index, a schema, a channel, the statistics, the attachment, another metadata key)
is a real difference.

Usage: compare_outputs.py A B [--manifest FILE]
  --manifest FILE  also write `sha256  path` of every compared file of B (tables, keys, metrics)
Prints a summary; exit status 0 when all tables, keys, metrics and figures are identical and
every MCAP differs at most in those fields; 1 otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import sys
from pathlib import Path

from mcap.stream_reader import StreamReader

# (record type, field) that move with the lengths of the metadata records before them.
OFFSET_FIELDS = {
    ("ChunkIndex", "chunk_start_offset"),
    ("ChunkIndex", "message_index_offsets"),  # absolute file offsets of each chunk's message indexes
    ("MetadataIndex", "offset"),
    ("MetadataIndex", "length"),
    ("AttachmentIndex", "offset"),
    ("SummaryOffset", "group_start"),
    ("Footer", "summary_start"),
    ("Footer", "summary_offset_start"),
    ("Footer", "summary_crc"),
    ("DataEnd", "data_section_crc"),
}


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def per_execution_metadata(name: str, key: str) -> bool:
    """A metadata value that belongs to one execution: the run id, a participant's pid."""
    return (name == "run" and key == "run_id") or (name.startswith("participant/") and key == "mode")


def records(path: Path) -> list:
    with open(path, "rb") as f:
        return list(StreamReader(f, emit_chunks=True).records)


def mcap_differences(a: Path, b: Path) -> tuple[set, set]:
    """(accepted, real): the differing fields of two MCAP logs, as strings."""
    ra, rb = records(a), records(b)
    accepted, real = set(), set()
    if [type(r).__name__ for r in ra] != [type(r).__name__ for r in rb]:
        real.add(f"record sequence ({len(ra)} vs {len(rb)} records)")
        return accepted, real
    for x, y in zip(ra, rb):
        kind = type(x).__name__
        if x == y:
            continue
        if kind == "Metadata":
            if x.name != y.name:
                real.add(f"Metadata name {x.name!r} vs {y.name!r}")
                continue
            for k in sorted(set(x.metadata) | set(y.metadata)):
                if x.metadata.get(k) != y.metadata.get(k):
                    (accepted if per_execution_metadata(x.name, k) else real).add(f"Metadata {x.name.split('/')[0]}{'/*' if '/' in x.name else ''}.{k}")
            continue
        for fld in dataclasses.fields(x):
            if getattr(x, fld.name) != getattr(y, fld.name):
                (accepted if (kind, fld.name) in OFFSET_FIELDS else real).add(f"{kind}.{fld.name}")
    return accepted, real


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--manifest")
    args = ap.parse_args(argv)
    a, b = Path(args.a), Path(args.b)
    bad = []
    manifest = []

    def same_bytes(rel: str) -> bool:
        fa, fb = a / rel, b / rel
        if not fb.is_file():
            bad.append(f"{rel}: missing in {b}")
            return False
        ha, hb = sha256(fa), sha256(fb)
        manifest.append(f"{hb}  {rel}")
        if ha != hb:
            bad.append(f"{rel}: sha256 differs")
            return False
        return True

    rels = lambda pattern: sorted(str(p.relative_to(a)) for p in a.glob(pattern) if p.is_file())
    # The tables: the study's own (top level) and the bench's (results and loops).
    tables = rels("*.csv") + rels("bench/*.csv") + rels("bench/loops/*.csv")
    n_tables = sum(same_bytes(r) for r in tables)
    print(f"tables (CSV, sha256): {n_tables}/{len(tables)} identical ({', '.join(r for r in tables if '/' not in r)}; bench/results.csv and {len([r for r in tables if r.startswith('bench/loops/')])} bench/loops/*.csv)")

    keys = rels("runs/*.key")
    metrics = rels("runs/*.metrics.json")
    n_keys = sum(same_bytes(r) for r in keys)
    n_metrics = sum(same_bytes(r) for r in metrics)
    print(f"runs/*.key (sha256): {n_keys}/{len(keys)} identical")
    print(f"runs/*.metrics.json (sha256): {n_metrics}/{len(metrics)} identical")

    figures = rels("*.png") + rels("bench/*.png")
    n_fig = sum(same_bytes(r) for r in figures)
    print(f"figures (PNG, sha256): {n_fig}/{len(figures)} identical")

    logs = rels("runs/*.mcap") + rels("bench/runs/*.mcap")
    n_bytes, accepted_all, real_runs = 0, set(), []
    for rel in logs:
        fa, fb = a / rel, b / rel
        if not fb.is_file():
            bad.append(f"{rel}: missing in {b}")
            real_runs.append(rel)
            continue
        if fa.stat().st_size == fb.stat().st_size and sha256(fa) == sha256(fb):
            n_bytes += 1
            continue
        accepted, real = mcap_differences(fa, fb)
        accepted_all |= accepted
        if real:
            bad.append(f"{rel}: {', '.join(sorted(real))}")
            real_runs.append(rel)
    print(f"MCAP logs: {len(logs)} compared record by record, {n_bytes} identical byte for byte, {len(logs) - n_bytes - len(real_runs)} identical but for the per-execution fields, {len(real_runs)} with other differences")
    if accepted_all:
        print(f"  the per-execution fields that differ: {', '.join(sorted(accepted_all))}")

    # Not compared: report.md and report.html (the command line and the wall time), plan.json (the
    # same plan file was copied into each directory; compared as the input, not as an output).
    for rel in ("report.md", "plan.json"):
        if (a / rel).is_file() and (b / rel).is_file():
            print(f"{rel}: {'identical' if sha256(a / rel) == sha256(b / rel) else 'differs'} (not an output compared: {'command line and wall time' if rel == 'report.md' else 'the input'})")

    if args.manifest:
        Path(args.manifest).write_text("\n".join(manifest) + "\n")
    for line in bad:
        print(f"  DIFFERS: {line}")
    print("result: " + ("IDENTICAL outputs" if not bad else f"{len(bad)} DIFFERENCES"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
