#!/usr/bin/env bash
# The yaw dampers' oil temperature over 600 s at 200 km/h (examples/thermal/thermal_600s.toml),
# for the air across the dampers at 0.5 of the vehicle speed (the ASSUMED default), at 0.25 and
# 0.75 (how much the result depends on that assumption) and at 0 (still air: natural convection
# and radiation only). Each run is a coupled run (in-process: the same results as the
# multi-process run, faster), its log exported for the four dampers' channels only
# (`orchestrator export --topics`), the log then removed (≈ 2.7 GB each). Writes OUT/temperature.csv
# (time, fraction, position, oil temperature, every 1 s), OUT/summary.csv and OUT/thermal_600s.png.
#
# Usage: examples/thermal/run.sh [OUT_DIR]   (default out/thermal; needs the release build and
# the project venv's Python with pandas and matplotlib; ≈ 2 min per run on the 2-core machine)
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-out/thermal}"
py="${YAWDAMP_PYTHON:-$PWD/.venv/bin/python3}"
mkdir -p "$out"
for f in 0.5 0.25 0.75 0; do
    sc="$out/thermal_600s_fraction_$f.toml"
    sed "s/^# air_speed_fraction_of_vehicle_speed = 0.5 .*/air_speed_fraction_of_vehicle_speed = $f/" \
        examples/thermal/thermal_600s.toml >"$sc"
    grep -q "^air_speed_fraction_of_vehicle_speed = $f$" "$sc"
    ./target/release/orchestrator run "$sc" --in-process --out "$out/fraction_$f.mcap" --metrics "$out/metrics_$f.json"
    ./target/release/orchestrator export "$out/fraction_$f.mcap" --out "$out/export_$f" \
        --topics /damper/front_left,/damper/front_right,/damper/rear_left,/damper/rear_right
    rm -f "$out/fraction_$f.mcap"
done
"$py" examples/thermal/plot.py "$out"
