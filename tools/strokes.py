#!/usr/bin/env python3
"""Yaw-damper strokes and FSD auxiliary-piston travel of finished runs, from their MCAPs.

For each RUN.mcap: per run, over the measured record (after the scenario's [metrics]
skip_initial_s, read from the attached scenario.toml): the largest rms and the largest absolute
stroke over the four dampers, and the largest FSD auxiliary-piston travel of the four. Prints a
Markdown table.

Usage: python3 tools/strokes.py out/study/runs/*.mcap
"""
import json
import re
import sys

from mcap.reader import make_reader


def one(path):
    with open(path, "rb") as f:
        r = make_reader(f)
        skip = 0.0
        for att in r.iter_attachments():
            if att.name == "scenario.toml":
                m = re.search(r"^skip_initial_s\s*=\s*([0-9.eE+-]+)", att.data.decode(), re.M)
                skip = float(m.group(1)) if m else 0.0
    strokes, travel = {}, 0.0
    with open(path, "rb") as f:
        for _, ch, msg in make_reader(f).iter_messages():
            if not ch.topic.startswith("/damper/"):
                continue
            j = json.loads(msg.data)
            if j["t_s"] < skip:
                continue
            strokes.setdefault(ch.topic, []).append(j["stroke_m"])
            travel = max(travel, j["aux_travel_rebound_m"], j["aux_travel_compression_m"])
    rms = max((sum(x * x for x in v) / len(v)) ** 0.5 for v in strokes.values())
    peak = max(max(abs(x) for x in v) for v in strokes.values())
    return rms, peak, travel


def main():
    print("| run | stroke rms, largest of 4 (mm) | stroke max (mm) | FSD aux travel max (mm) |")
    print("| --- | ---: | ---: | ---: |")
    for p in sys.argv[1:]:
        rms, peak, travel = one(p)
        name = p.rsplit("/", 1)[-1].removesuffix(".mcap")
        print(f"| {name} | {rms * 1e3:.3f} | {peak * 1e3:.3f} | {travel * 1e3:.3f} |")


if __name__ == "__main__":
    main()
