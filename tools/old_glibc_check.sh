#!/usr/bin/env bash
# Does an exported FMU load and run on an older Linux than this machine's? Builds (or reuses) a
# minimal Debian 11 "bullseye" root (glibc 2.31, Python 3.9; debootstrap from Debian's mirror),
# exports the FSD damper as an FMI 3.0 FMU twice — with this machine's release library and with
# the portable one (tools/portable_fmu_lib.sh) — and in the root:
#   1. loads each FMU's binary with ctypes (the release build must fail: it needs glibc >= 2.33),
#   2. drives the portable FMU with tools/fmi3_ctypes_drive.py (a plain-ctypes FMI 3.0 master),
# then drives the same FMU on this machine with the same script and compares the forces (they
# must be bit-identical: the same code, another glibc).
#
# Usage: tools/old_glibc_check.sh [ROOT_DIR]   (default /var/tmp/yawdamp-bullseye; run as root;
# needs debootstrap, and the release build and target/portable/libyawdamp_fmu.so built)
set -euo pipefail
cd "$(dirname "$0")/.."
root="${1:-/var/tmp/yawdamp-bullseye}"
py="${YAWDAMP_PYTHON:-python3}"
if [ ! -x "$root/usr/bin/python3" ]; then
    command -v debootstrap >/dev/null || { echo "debootstrap not found (apt-get install debootstrap)"; exit 2; }
    mkdir -p "$root"
    debootstrap --variant=minbase --include=python3 bullseye "$root" http://deb.debian.org/debian >"$root.log" 2>&1 \
        || { tail "$root.log"; echo "debootstrap failed (log: $root.log)"; exit 1; }
fi
[ -f target/portable/libyawdamp_fmu.so ] || { echo "no target/portable/libyawdamp_fmu.so: run tools/portable_fmu_lib.sh"; exit 2; }
work="$root/tmp/yawdamp-check"
rm -rf "$work" && mkdir -p "$work"
./target/release/orchestrator export-fmu --model fsd --fmi-version 3 --out "$work/release.fmu"
./target/release/orchestrator export-fmu --model fsd --fmi-version 3 --out "$work/portable.fmu" --library target/portable/libyawdamp_fmu.so
cp tools/fmi3_ctypes_drive.py "$work/"
echo "in the root: $(chroot "$root" ldd --version | head -1)"
for f in release portable; do
    chroot "$root" python3 -c "
import ctypes, zipfile, sys
zipfile.ZipFile('/tmp/yawdamp-check/$f.fmu').extract('binaries/x86_64-linux/yawdamp_damper.so', '/tmp/yawdamp-check/$f')
try:
    ctypes.CDLL('/tmp/yawdamp-check/$f/binaries/x86_64-linux/yawdamp_damper.so')
    print('$f.fmu: its binary loads')
except OSError as e:
    print('$f.fmu: its binary does not load:', e)
"
done
chroot "$root" python3 /tmp/yawdamp-check/fmi3_ctypes_drive.py /tmp/yawdamp-check/portable.fmu /tmp/yawdamp-check/old.csv
"$py" tools/fmi3_ctypes_drive.py "$work/portable.fmu" "$work/here.csv"
if cmp -s "$work/old.csv" "$work/here.csv"; then
    echo "forces on glibc 2.31 and on this machine: bit-identical ($(($(wc -l <"$work/here.csv") - 1)) communication points)"
else
    echo "forces differ between glibc 2.31 and this machine"; exit 1
fi
