#!/usr/bin/env python3
"""Compares the runs of two study directories file for file, as tests/tests/e2e/dask.rs does:
`.key` and `.metrics.json` byte for byte, and each MCAP's message payloads per channel (a
SHA-256 over every payload of the channel in log order), every channel but `/run/status` (it
holds wall times).

Usage: compare_runs.py DIR_A DIR_B [NAME ...]   (default: every run with a key in DIR_B)
Prints one line per run; exit status 0 when every run is identical, 1 otherwise.
"""

import hashlib
import sys
from pathlib import Path

from mcap.reader import make_reader


def digests(path: Path) -> dict:
    h = {}
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if channel.topic == "/run/status":
                continue
            h.setdefault(channel.topic, hashlib.sha256()).update(len(message.data).to_bytes(8, "little") + message.data)
    return {t: d.hexdigest() for t, d in sorted(h.items())}


def main(argv) -> int:
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    a, b = Path(argv[0]), Path(argv[1])
    names = argv[2:] or sorted(p.name[:-4] for p in (b / "runs").glob("*.key"))
    bad = 0
    for n in names:
        why = []
        for ext in ("key", "metrics.json"):
            fa, fb = a / "runs" / f"{n}.{ext}", b / "runs" / f"{n}.{ext}"
            if fa.is_file() != fb.is_file() or (fa.is_file() and fa.read_bytes() != fb.read_bytes()):
                why.append(ext)
        da, db = digests(a / "runs" / f"{n}.mcap"), digests(b / "runs" / f"{n}.mcap")
        if da != db:
            why.append("mcap: " + ", ".join(t for t in sorted(set(da) | set(db)) if da.get(t) != db.get(t)))
        print(f"{n}: {'identical' if not why else 'DIFFERS ' + '; '.join(why)} ({len(da)} channels)")
        bad += bool(why)
    print(f"{len(names) - bad}/{len(names)} runs identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
