#!/usr/bin/env python3
"""The oil temperature of examples/thermal/run.sh's runs: reads OUT/export_<fraction>/damper_*.csv
(`orchestrator export`), writes OUT/temperature.csv (every 1 s: time, fraction, position, oil
temperature), OUT/summary.csv (per fraction and position: the temperature at 60, 300 and 600 s,
the mean dissipated power over the last 100 s from the heat balance's settled rate, and the time
constant fitted to the rise) and the figure OUT/thermal_600s.png.

Usage: plot.py OUT_DIR
"""
import glob
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd


def main():
    out = sys.argv[1]
    rows = []
    for d in sorted(glob.glob(os.path.join(out, "export_*"))):
        fraction = float(d.rsplit("_", 1)[1])
        for f in sorted(glob.glob(os.path.join(d, "damper_*.csv"))):
            position = os.path.basename(f)[len("damper_"):-len(".csv")].replace("_", "-")
            t = pd.read_csv(f, usecols=["t_s", "oil_temperature_c"])
            every = t[(t["t_s"] * 1000).round().astype("int64") % 1000 == 0]
            for ts, temp in zip(every["t_s"], every["oil_temperature_c"]):
                rows.append((ts, fraction, position, temp))
    table = pd.DataFrame(rows, columns=["t_s", "air_speed_fraction", "position", "oil_temperature_c"])
    table.to_csv(os.path.join(out, "temperature.csv"), index=False)
    summary = []
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    styles = {0.0: ":", 0.25: "--", 0.5: "-", 0.75: "-."}
    for (fraction, position), g in table.groupby(["air_speed_fraction", "position"]):
        g = g.sort_values("t_s")
        at = lambda s: float(g.loc[(g["t_s"] - s).abs().idxmin(), "oil_temperature_c"])
        t0, t600 = at(0.0), at(600.0)
        # Time to 63 % of the rise reached at 600 s (a first-order estimate of the time constant
        # where the temperature has nearly settled; an underestimate where it has not).
        target = t0 + (1 - math.exp(-1)) * (t600 - t0)
        tau = float(g.loc[g["oil_temperature_c"] >= target, "t_s"].min()) if t600 > t0 else float("nan")
        summary.append((fraction, position, t0, at(60), at(300), t600, t600 - at(500), tau))
        if position == "front-left":
            left.plot(g["t_s"], g["oil_temperature_c"], styles.get(fraction, "-"), color="k", lw=1.2,
                      label="still air (natural convection and radiation)" if fraction == 0 else f"air {fraction:g} × v")
        if fraction == 0.5:
            right.plot(g["t_s"], g["oil_temperature_c"], lw=1.2, label=position)
    left.set_title("front-left damper: air across it at a fraction of v")
    right.set_title("every damper, air at 0.5 × v (the default)")
    for ax in (left, right):
        ax.set_xlabel("time, s")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    left.set_ylabel("oil temperature, °C (20 °C air)")
    fig.suptitle("FSD yaw dampers at 200 km/h on the straight low-conicity track (TB/T 3352 at the calibrated level)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "thermal_600s.png"), dpi=120)
    pd.DataFrame(summary, columns=["air_speed_fraction", "position", "t0_c", "t60_c", "t300_c", "t600_c",
                                   "rise_last_100s_k", "time_to_63pct_of_600s_rise_s"]).to_csv(
        os.path.join(out, "summary.csv"), index=False)
    print(pd.read_csv(os.path.join(out, "summary.csv")).to_string(index=False))


if __name__ == "__main__":
    main()
