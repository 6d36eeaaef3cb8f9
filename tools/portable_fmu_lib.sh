#!/usr/bin/env bash
# The FMU library (the `yawdamp-fmu` cdylib inside every exported FMU) linked for old Linux
# systems: against the symbol versions of glibc 2.17 (Rust's own minimum on Linux) instead of this
# machine's (2.34 and newer), so an FMU packing it loads on RHEL 7 and 8, SLES 12 and 15 and
# Ubuntu 16.04 and later, as well as on current systems.
#
# How: the library is compiled as in `cargo build --release` (same profile, same dependencies: the
# release build's compiled crates are reused) and only its final link is done by zig
# (`cargo-zigbuild zig cc -target x86_64-linux-gnu.2.17`), which links against stub libraries of
# that glibc version. The result is copied to target/portable/libyawdamp_fmu.so; the release
# build's own library is then relinked as before. Pack it with
#   ./target/release/orchestrator export-fmu --model fsd --out fsd.fmu --library target/portable/libyawdamp_fmu.so
# (export-fmu prints the oldest glibc the packed binary loads on.)
#
# Needs cargo-zigbuild and ziglang (PyPI): `.venv/bin/pip install -r tools/requirements-portable.txt`
# (found on PATH or in <repo>/.venv/bin). Rerun it after changing the damper models: the copy in
# target/portable is not rebuilt by `cargo build`.
#
# Usage: tools/portable_fmu_lib.sh [GLIBC_VERSION]   (default 2.17)
set -euo pipefail
cd "$(dirname "$0")/.."
glibc="${1:-2.17}"
zigbuild="$(command -v cargo-zigbuild || true)"
if [ -z "$zigbuild" ] && [ -x .venv/bin/cargo-zigbuild ]; then
    zigbuild="$PWD/.venv/bin/cargo-zigbuild"
fi
if [ -z "$zigbuild" ]; then
    echo "cargo-zigbuild not found (on PATH or in .venv/bin): .venv/bin/pip install -r tools/requirements-portable.txt" >&2
    exit 2
fi
# cargo-zigbuild finds zig through the `ziglang` Python package of its own venv.
export PATH="$(dirname "$zigbuild"):$PATH"
mkdir -p target/portable
linker="$PWD/target/portable/zig-cc-$glibc"
printf '#!/bin/sh\nexec "%s" zig cc -- -target x86_64-linux-gnu.%s "$@"\n' "$zigbuild" "$glibc" >"$linker"
chmod +x "$linker"
cargo rustc --release --locked -p yawdamp-fmu --lib -- -C "linker=$linker"
cp target/release/libyawdamp_fmu.so target/portable/libyawdamp_fmu.so.partial
mv target/portable/libyawdamp_fmu.so.partial target/portable/libyawdamp_fmu.so
# Back to the release build's own link (what `cargo build --release` would redo anyway).
cargo build --release --locked -p yawdamp-fmu
if command -v objdump >/dev/null; then
    newest="$(objdump -T target/portable/libyawdamp_fmu.so | grep -o 'GLIBC_[0-9.]*' | sort -Vu | tail -1)"
    echo "target/portable/libyawdamp_fmu.so: newest glibc symbol version $newest"
else
    echo "target/portable/libyawdamp_fmu.so written"
fi
