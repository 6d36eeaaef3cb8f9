#!/usr/bin/env bash
# Do the README's two quick-start commands work word for word on a fresh machine that has
# only a Rust toolchain and the prerequisites the README states?
#
# Builds a minimal Debian bookworm root (debootstrap, variant minbase), installs in it only the
# prerequisites below, copies in this machine's active Rust toolchain (not ~/.cargo: crates are
# downloaded anew from crates.io with an empty CARGO_HOME, which tests Cargo.lock), clones the
# committed repository into it, extracts the two commands of README.md's "## Quick start" section
# from the clone's text and runs each in a chroot, logging to ROOT/logs/.
#
# Usage: tools/fresh_root.sh [--root DIR] [--reuse] [--repo DIR] [--rev REV] [--only-setup]
# Run as root. See --help.
set -euo pipefail

# The prerequisites the README states, and nothing else (in particular no libclang/clang/llvm):
#   gcc, libc6-dev   a C compiler and the C library's headers (linker driver, zstd-sys' C code)
#   ca-certificates  cargo fetches crates over HTTPS
#   git              to clone the repository
PREREQS="gcc libc6-dev ca-certificates git"

SUITE=bookworm
MIRROR=http://deb.debian.org/debian
CHROOT_PATH=/opt/rust/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
CLONE_IN_ROOT=/src/yawdamp

usage() {
    cat <<'EOF'
Usage: tools/fresh_root.sh [options]

Proves the README's quick-start commands on a fresh Debian bookworm root (debootstrap minbase)
with only a Rust toolchain (this machine's, copied to /opt/rust) and the README's prerequisites.

Options:
  --root DIR     where the root is built (default /var/tmp/yawdamp-fresh-root)
  --reuse        reuse an existing debootstrapped root in DIR (skips debootstrap when
                 DIR/etc/debian_version exists); without it DIR is rebuilt from scratch
  --repo DIR     the git repository to clone (default: the repository holding this script)
  --rev REV      the commit to test (default HEAD); only committed content is tested
  --only-setup   build the root, clone, extract and print the commands, then stop
  -h, --help     this text

Logs: DIR/logs/run.log and DIR/logs/test.log. Exit status 0 only if both commands exit 0 and
the root has no libclang; 1 otherwise (2 for bad options).
EOF
}

die() { echo "fresh_root: error: $*" >&2; exit 1; }
say() { echo "== $*"; }
now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

ROOT=/var/tmp/yawdamp-fresh-root
REUSE=0
REPO=
REV=HEAD
ONLY_SETUP=0
while [ $# -gt 0 ]; do
    case "$1" in
        --root) [ $# -ge 2 ] || { echo "fresh_root: --root needs a directory" >&2; exit 2; }; ROOT=$2; shift 2 ;;
        --root=*) ROOT=${1#*=}; shift ;;
        --reuse) REUSE=1; shift ;;
        --repo) [ $# -ge 2 ] || { echo "fresh_root: --repo needs a directory" >&2; exit 2; }; REPO=$2; shift 2 ;;
        --repo=*) REPO=${1#*=}; shift ;;
        --rev) [ $# -ge 2 ] || { echo "fresh_root: --rev needs a revision" >&2; exit 2; }; REV=$2; shift 2 ;;
        --rev=*) REV=${1#*=}; shift ;;
        --only-setup) ONLY_SETUP=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) echo "fresh_root: unknown option '$1' (see --help)" >&2; exit 2 ;;
    esac
done

[ "$(id -u)" = 0 ] || die "must run as root (debootstrap, chroot and mount need it)"
for tool in chroot mount umount findmnt git rustc awk; do
    command -v "$tool" >/dev/null || die "'$tool' not found on this machine"
done

# The root's path: absolute, no whitespace (mount tables escape it), never / or a top directory.
case "$ROOT" in *[[:space:]]*) die "--root '$ROOT' contains whitespace" ;; esac
ROOT=$(realpath -m -- "$ROOT")
case "$ROOT" in
    /|/bin|/boot|/dev|/etc|/home|/lib|/lib64|/opt|/proc|/root|/run|/sbin|/srv|/sys|/tmp|/usr|/var|/var/tmp|/work)
        die "--root '$ROOT' is a system directory" ;;
esac
MARKER="$ROOT/.yawdamp-fresh-root"

# One run per root at a time (a second one would unmount the first's mounts and end its processes).
command -v flock >/dev/null || die "'flock' not found (util-linux)"
mkdir -p "$(dirname "$ROOT")"
exec 9>"$ROOT.lock"
flock -n 9 || die "another tools/fresh_root.sh is using $ROOT (lock $ROOT.lock)"

[ -n "$REPO" ] || REPO="$(dirname "$0")/.."
[ -d "$REPO" ] || die "--repo '$REPO' is not a directory"
REPO=$(cd "$REPO" && pwd -P)
git -C "$REPO" rev-parse --git-dir >/dev/null 2>&1 || die "--repo '$REPO' is not a git repository"
COMMIT=$(git -C "$REPO" rev-parse --verify --quiet "$REV^{commit}") || die "--rev '$REV' is not a commit of $REPO"

# --- mounts: every mount under ROOT, deepest first; unmounted on any exit --------------------------
mounts_under_root() {
    awk -v r="$ROOT" '$5 == r || index($5, r "/") == 1 { print $5 }' /proc/self/mountinfo | sort -r
}
kill_root_processes() {
    # Processes whose root directory is ROOT: only the ones this script started in the chroot.
    local p pids=()
    for p in /proc/[0-9]*; do
        [ "$(readlink "$p/root" 2>/dev/null)" = "$ROOT" ] && pids+=("${p#/proc/}")
    done
    [ ${#pids[@]} -gt 0 ] || return 0
    echo "fresh_root: stopping processes still running in the root: ${pids[*]}" >&2
    kill -TERM "${pids[@]}" 2>/dev/null || true
    sleep 2
    kill -KILL "${pids[@]}" 2>/dev/null || true
    sleep 0.5
}
unmount_all() {
    local m left
    for m in $(mounts_under_root); do
        umount "$m" 2>/dev/null || umount -l "$m" 2>/dev/null || echo "fresh_root: could not unmount $m" >&2
    done
    left=$(mounts_under_root)
    if [ -n "$left" ]; then
        echo "fresh_root: still mounted under $ROOT:" $left >&2
        return 1
    fi
}
CLEANED=0
cleanup() {
    local rc=$?
    set +e
    [ "$CLEANED" = 1 ] && return
    CLEANED=1
    if [ -n "$(mounts_under_root)" ]; then
        kill_root_processes
        unmount_all && echo "== unmounted everything under $ROOT"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'echo; echo "fresh_root: interrupted" >&2; exit 130' INT TERM HUP

# Leftovers of an earlier run that was killed hard: unmount before touching the root.
if [ -n "$(mounts_under_root)" ]; then
    echo "fresh_root: unmounting leftovers under $ROOT:" $(mounts_under_root)
    kill_root_processes
    unmount_all || die "cannot unmount what is mounted under $ROOT"
fi

T_START=$(now)
say "machine"
echo "uname -a: $(uname -a)"
echo "nproc:    $(nproc)"
echo "root:     $ROOT$([ "$REUSE" = 1 ] && echo ' (--reuse)')"
echo "repo:     $REPO"
echo "commit:   $COMMIT ($(git -C "$REPO" log -1 --format='%cd %s' --date=short "$COMMIT" | cut -c1-100))"
DIRTY=$(git -C "$REPO" status --porcelain --untracked-files=no | wc -l)
[ "$DIRTY" = 0 ] || echo "note:     $DIRTY uncommitted change(s) in $REPO are NOT tested (only the commit is cloned)"

# --- 1. the Debian root ------------------------------------------------------------------------
T0=$(now)
if [ "$REUSE" = 1 ] && [ -f "$ROOT/etc/debian_version" ]; then
    say "1. reusing the debootstrapped root $ROOT"
    DEBOOTSTRAP_S=0
else
    if [ -e "$ROOT" ]; then
        if [ -n "$(ls -A "$ROOT")" ] && [ ! -e "$MARKER" ]; then
            die "$ROOT exists, is not empty and was not made by this script ($MARKER missing): not removing it"
        fi
        say "1. removing the old root $ROOT"
        rm -rf --one-file-system -- "$ROOT"
    fi
    if ! command -v debootstrap >/dev/null; then
        say "installing debootstrap on this machine"
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null \
            || die "could not install debootstrap (apt-get install -y debootstrap)"
    fi
    mkdir -p "$ROOT"
    echo "made by tools/fresh_root.sh (yawdamp issue 28); safe to delete when nothing is mounted under it" >"$MARKER"
    say "1. debootstrap --variant=minbase $SUITE $ROOT $MIRROR (a few minutes)"
    DBLOG=$(mktemp /tmp/yawdamp-debootstrap.XXXXXX.log)
    if ! debootstrap --variant=minbase "$SUITE" "$ROOT" "$MIRROR" >"$DBLOG" 2>&1; then
        tail -n 30 "$DBLOG" >&2
        die "debootstrap failed (full log: $DBLOG)"
    fi
    mkdir -p "$ROOT/logs"
    mv "$DBLOG" "$ROOT/logs/debootstrap.log"
    DEBOOTSTRAP_S=$(secs "$T0" "$(now)")
    echo "debootstrap: ${DEBOOTSTRAP_S} s"
fi
[ -f "$ROOT/etc/debian_version" ] || die "$ROOT/etc/debian_version missing: not a Debian root"
ROOT_DEBIAN=$(cat "$ROOT/etc/debian_version")
echo "root Debian version: $ROOT_DEBIAN"
mkdir -p "$ROOT/logs"
rm -f "$ROOT/logs/run.log" "$ROOT/logs/test.log"

# A fresh machine: empty CARGO_HOME, empty /tmp, no clone left from an earlier run.
rm -rf --one-file-system -- "$ROOT/root/.cargo" "$ROOT$CLONE_IN_ROOT"
find "$ROOT/tmp" -mindepth 1 -maxdepth 1 -exec rm -rf --one-file-system -- {} +

# --- 5. mounts and resolv.conf (before apt, which wants /proc and /dev) -----------------------
say "5. mounting /proc /sys /dev /dev/pts /dev/shm in the root"
mount -t proc -o nosuid,nodev,noexec proc "$ROOT/proc"
mount -t sysfs -o ro,nosuid,nodev,noexec sysfs "$ROOT/sys"
mount --bind /dev "$ROOT/dev"
mount --make-private "$ROOT/dev"   # nothing mounted below it reaches the host's /dev
mkdir -p "$ROOT/dev/pts" "$ROOT/dev/shm"
mount --bind /dev/pts "$ROOT/dev/pts"
mount --make-private "$ROOT/dev/pts"
# POSIX shared memory of the co-simulation (iceoryx2): the root's own tmpfs, not the host's.
mount -t tmpfs -o nosuid,nodev,mode=1777 tmpfs "$ROOT/dev/shm"
mounts_under_root | sed 's/^/  mounted: /'
rm -f "$ROOT/etc/resolv.conf"
cp -L /etc/resolv.conf "$ROOT/etc/resolv.conf"

# The environment of a login on the fresh machine: nothing of this one's.
CHROOT_ENV=(PATH="$CHROOT_PATH" HOME=/root CARGO_HOME=/root/.cargo USER=root LOGNAME=root
            SHELL=/bin/bash LANG=C.UTF-8 TERM=dumb)
in_root() { chroot "$ROOT" /usr/bin/env -i "${CHROOT_ENV[@]}" "$@"; }

# --- 2. the prerequisites --------------------------------------------------------------------
say "2. prerequisites: $PREREQS"
missing=()
for pkg in $PREREQS; do
    in_root dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed' || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
    cat >"$ROOT/etc/apt/sources.list" <<EOF
deb $MIRROR $SUITE main
deb $MIRROR $SUITE-updates main
deb http://deb.debian.org/debian-security $SUITE-security main
EOF
    APTLOG="$ROOT/logs/apt.log"
    if ! in_root sh -c "apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends ${missing[*]} && apt-get clean" >"$APTLOG" 2>&1; then
        tail -n 30 "$APTLOG" >&2
        die "apt-get install in the root failed (log: $APTLOG)"
    fi
    echo "installed: ${missing[*]} (--no-install-recommends; log: $APTLOG)"
else
    echo "already installed"
fi
echo "packages in the root: $(in_root dpkg-query -W -f='${Status}\n' | grep -c 'install ok installed')"
in_root sh -c 'cc --version | head -n 1; git --version'

# This site's network, like resolv.conf: where HTTPS goes through a proxy with a local CA, the
# host's local CA certificates (/usr/local/share/ca-certificates/*.crt) are copied in and added
# with the root's own update-ca-certificates (of the ca-certificates package, so the prerequisite
# is still what makes HTTPS work). Refreshed on every run: such a CA may change between sessions.
rm -f "$ROOT"/usr/local/share/ca-certificates/*.crt
LOCAL_CAS=$(find /usr/local/share/ca-certificates -maxdepth 1 -name '*.crt' -type f 2>/dev/null | sort)
if [ -n "$LOCAL_CAS" ]; then
    mkdir -p "$ROOT/usr/local/share/ca-certificates"
    # shellcheck disable=SC2086
    cp -- $LOCAL_CAS "$ROOT/usr/local/share/ca-certificates/"
    echo "this site's local CA certificates copied in: $(basename -a $LOCAL_CAS | tr '\n' ' ')"
fi
in_root update-ca-certificates --fresh >"$ROOT/logs/ca.log" 2>&1 \
    || { cat "$ROOT/logs/ca.log" >&2; die "update-ca-certificates failed in the root"; }
echo "update-ca-certificates: $(grep -E 'added|removed' "$ROOT/logs/ca.log" | tail -n 1)"

# --- 3. the Rust toolchain of this machine, at /opt/rust ----------------------------------------
SYSROOT=$(cd "$REPO" && rustc --print sysroot) || die "rustc --print sysroot failed"
SYSROOT=$(realpath -- "$SYSROOT")
[ -x "$SYSROOT/bin/cargo" ] && [ -x "$SYSROOT/bin/rustc" ] || die "$SYSROOT has no bin/cargo and bin/rustc"
STAMP="$SYSROOT
$("$SYSROOT/bin/rustc" -vV)
$(cat "$SYSROOT/lib/rustlib/components" 2>/dev/null)"
if [ -f "$ROOT/opt/rust/.copied-from" ] && [ "$(cat "$ROOT/opt/rust/.copied-from")" = "$STAMP" ]; then
    say "3. toolchain $SYSROOT already at /opt/rust"
else
    say "3. copying the toolchain $SYSROOT to /opt/rust ($(du -sh "$SYSROOT" | cut -f1))"
    rm -rf --one-file-system -- "$ROOT/opt/rust"
    mkdir -p "$ROOT/opt"
    cp -a -- "$SYSROOT" "$ROOT/opt/rust"
    printf '%s\n' "$STAMP" >"$ROOT/opt/rust/.copied-from"
fi
in_root cargo --version || die "cargo --version fails in the root"
in_root rustc --version || die "rustc --version fails in the root"
echo "CARGO_HOME=/root/.cargo (empty), PATH=$CHROOT_PATH"

# --- 2b. no libclang in the root ---------------------------------------------------------------
say "2b. libclang check"
LIBCLANG_OK=1
NLIBS=$(in_root sh -c 'ldconfig -p | wc -l')
[ "$NLIBS" -gt 1 ] || die "ldconfig -p lists nothing in the root: the check would be void"
if in_root sh -c 'ldconfig -p | grep -q libclang'; then
    echo "FAIL: ldconfig -p in the root lists libclang:"; in_root sh -c 'ldconfig -p | grep libclang'
    LIBCLANG_OK=0
else
    echo "ok: ldconfig -p in the root ($NLIBS lines) lists no libclang"
fi
FOUND=$(find "$ROOT/usr/lib" "$ROOT/usr/local" "$ROOT/opt" -name 'libclang*.so*' 2>/dev/null | head -n 5)
if [ -n "$FOUND" ]; then
    echo "FAIL: libclang files in the root:"; echo "$FOUND"
    LIBCLANG_OK=0
else
    echo "ok: no file libclang*.so* under $ROOT/usr/lib, /usr/local, /opt"
fi
for bin in clang llvm-config; do
    if in_root sh -c "command -v $bin" >/dev/null; then echo "FAIL: $bin is in the root"; LIBCLANG_OK=0; fi
done
[ "$LIBCLANG_OK" = 1 ] || { echo "libclang check FAILED: the root is not the README's fresh machine"; exit 1; }

# --- 4. the clone ------------------------------------------------------------------------------
say "4. git clone --no-hardlinks $REPO -> $ROOT$CLONE_IN_ROOT"
mkdir -p "$(dirname "$ROOT$CLONE_IN_ROOT")"
git clone -q --no-hardlinks "$REPO" "$ROOT$CLONE_IN_ROOT"
git -C "$ROOT$CLONE_IN_ROOT" -c advice.detachedHead=false checkout -q --detach "$COMMIT" \
    || die "commit $COMMIT is not reachable in the clone"
echo "tested commit: $(git -C "$ROOT$CLONE_IN_ROOT" rev-parse HEAD)"

# --- 6. the README's two commands, from the clone's text -------------------------------------
say "6. commands of README.md '## Quick start'"
README="$ROOT$CLONE_IN_ROOT/README.md"
[ -f "$README" ] || die "the clone has no README.md"
EXTRACT=$(mktemp -d /tmp/yawdamp-readme.XXXXXX)
# The first two ```sh blocks after the line starting with '## Quick start'; other fenced blocks in
# between are skipped whole (their closing fence is not an opening one).
awk -v out="$EXTRACT" '
    !started { if (/^## Quick start/) started = 1; next }
    state == "sh" && /^ *```[ \t]*$/ { state = ""; close(out "/" n); if (n == 2) exit; next }
    state == "sh" { print > (out "/" n); next }
    state == "other" { if (/^ *```[ \t]*$/) state = ""; next }
    /^ *```(sh|bash|shell)[ \t]*$/ { state = "sh"; n++; printf "" > (out "/" n); next }
    /^ *```/ { state = "other"; next }
    END { if (!started) exit 3 }
' "$README" || { rm -rf "$EXTRACT"; die "README.md has no line starting with '## Quick start'"; }
RUN_CMD=$( [ -f "$EXTRACT/1" ] && cat "$EXTRACT/1" || true)
TEST_CMD=$( [ -f "$EXTRACT/2" ] && cat "$EXTRACT/2" || true)
rm -rf "$EXTRACT"
[ -n "${RUN_CMD//[[:space:]]/}" ] || die "no (non-empty) first \`\`\`sh block after '## Quick start' in README.md"
[ -n "${TEST_CMD//[[:space:]]/}" ] || die "no (non-empty) second \`\`\`sh block after '## Quick start' in README.md"
[ "$(grep -c . <<<"$RUN_CMD")" = 1 ] || echo "note: the run block has more than one line; it is run whole with bash -c"
echo "run command:  $RUN_CMD"
echo "test command: $TEST_CMD"

SETUP_S=$(secs "$T_START" "$(now)")
say "setup done in ${SETUP_S} s (debootstrap ${DEBOOTSTRAP_S} s); root uses $(du -sh --one-file-system "$ROOT" | cut -f1)"
if [ "$ONLY_SETUP" = 1 ]; then
    echo "--only-setup: stopping here. In the root (mounted by the script), the commands would run as:"
    echo "  chroot $ROOT env -i ${CHROOT_ENV[*]} bash -c '<command>'  (in $CLONE_IN_ROOT)"
    exit 0
fi

# --- 7. run both ----------------------------------------------------------------------------
run_in_clone() {  # name command: runs it, sets RC_<name> and S_<name>
    local name=$1 cmd=$2 log="$ROOT/logs/$1.log" t0 t1 rc
    say "7. $name: $cmd"
    echo "   (log: $log)"
    t0=$(now)
    # In the background with default signal dispositions, so that the script's traps run at once
    # on Ctrl-C or a kill of the script alone (cleanup then ends what still runs in the root).
    ( trap - INT QUIT TERM HUP
      exec chroot "$ROOT" /usr/bin/env -i -C "$CLONE_IN_ROOT" "${CHROOT_ENV[@]}" /bin/bash -c "$cmd" \
          </dev/null >"$log" 2>&1 ) &
    set +e
    wait $!
    rc=$?
    set -e
    t1=$(now)
    printf -v "RC_$name" '%s' "$rc"
    printf -v "S_$name" '%s' "$(secs "$t0" "$t1")"
    echo "   exit status $rc, wall time $(secs "$t0" "$t1") s; last lines:"
    tail -n 8 "$log" | sed 's/^/   | /'
}
run_in_clone run "$RUN_CMD"
run_in_clone test "$TEST_CMD"

TEST_SUMMARY=$(grep -E '^test result:' "$ROOT/logs/test.log" | awk '
    { n++; for (i = 2; i <= NF; i++) {
          if ($i ~ /^passed;?$/) p += $(i-1)
          if ($i ~ /^failed;?$/) f += $(i-1)
          if ($i ~ /^ignored;?$/) g += $(i-1) } }
    END { if (n) printf "cargo test: %d passed, %d failed, %d ignored in %d test binaries", p, f, g, n
          else printf "cargo test: no \"test result:\" line in the log" }')

say "summary"
echo "uname -a: $(uname -a)"
echo "nproc: $(nproc); root: Debian $ROOT_DEBIAN ($SUITE minbase) + $PREREQS; toolchain: $(in_root rustc --version)"
echo "commit: $COMMIT"
echo "libclang in the root: none (check passed)"
echo "run:  exit $RC_run in $S_run s   $RUN_CMD"
echo "test: exit $RC_test in $S_test s   $TEST_CMD"
echo "$TEST_SUMMARY"
echo "logs: $ROOT/logs/{run,test}.log"
if [ "$RC_run" = 0 ] && [ "$RC_test" = 0 ]; then
    echo "RESULT: both README commands pass on the fresh root"
    exit 0
fi
echo "RESULT: FAILED (run exit $RC_run, test exit $RC_test)"
exit 1
