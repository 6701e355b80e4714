#!/usr/bin/env bash
# Creates (or brings up to date) colcon with Rust support (colcon-common-extensions,
# colcon-ros-cargo, the cargo-ament-build binary from its PyPI wheel) in a venv of its own,
# outside the repo:
#
#   $CACHE = ${BIPED_COLCON_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/biped_dynamics/colcon}
#   $CACHE/venv   CPython 3.11 venv with tests/ros/colcon-requirements.txt
#   $CACHE/logs   pip's log
#
# Idempotent: a stamp keyed by the hashes of colcon-requirements.txt and this script makes
# a repeated run a no-op. Then `PATH=$CACHE/venv/bin:$PATH` (after `. tests/ros/env.sh`)
# gives `colcon` and `cargo ament-build`; docs/colcon.md has the workspace commands.
#
# Environment: BIPED_COLCON_CACHE (above), BIPED_ROS_PYTHON (default python3.11, the ROS
# venv's Python: setup scripts run it), BIPED_COLCON_FORCE=1 (reinstall).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
SELF="$HERE/$(basename "${BASH_SOURCE[0]}")"
CACHE="${BIPED_COLCON_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/biped_dynamics/colcon}"
case "$CACHE" in /*) ;; *) CACHE="$PWD/$CACHE" ;; esac
VENV="$CACHE/venv"
LOGS="$CACHE/logs"
REQ="$HERE/colcon-requirements.txt"
PYTHON="${BIPED_ROS_PYTHON:-python3.11}"
STAMP="$CACHE/.venv.stamp"
T0=$SECONDS

say() { printf '[setup_colcon %3ds] %s\n' "$((SECONDS - T0))" "$*"; }
fail() {
    echo "[setup_colcon] FAILED: $1" >&2
    if [ -n "${2:-}" ] && [ -f "$2" ]; then
        echo "----- last 40 lines of $2 -----" >&2
        tail -n 40 "$2" >&2
        echo "----- end of $2 -----" >&2
    fi
    exit 1
}
run() {
    local log="$1" rc=0
    shift
    "$@" >"$log" 2>&1 || rc=$?
    [ "$rc" = 0 ] || fail "$* (exit $rc)" "$log"
}

KEY="$(cat "$REQ" "$SELF" | sha256sum | cut -c1-64) $PYTHON"
up_to_date() {
    [ "${BIPED_COLCON_FORCE:-0}" != 1 ] && [ -x "$VENV/bin/colcon" ] && [ -x "$VENV/bin/cargo-ament-build" ] &&
        [ "$(cat "$STAMP" 2>/dev/null)" = "$KEY" ]
}
if up_to_date; then
    say "up to date ($VENV)"
    exit 0
fi
mkdir -p "$CACHE" "$LOGS"
exec 9>"$CACHE/.lock"
if ! flock -n 9; then
    say "another setup_colcon.sh is running on $CACHE; waiting for it"
    flock 9
fi
if up_to_date; then
    say "up to date ($VENV)"
    exit 0
fi

command -v "$PYTHON" >/dev/null || fail "$PYTHON not found (set BIPED_ROS_PYTHON)"
command -v cargo >/dev/null || [ -x "$HOME/.cargo/bin/cargo" ] || fail "cargo not found (colcon-ros-cargo runs it)"
if [ -x "$VENV/bin/python" ] && ! "$VENV/bin/python" -c 'import sys' >/dev/null 2>&1; then
    say "venv at $VENV is broken; recreating it"
    rm -rf "$VENV"
fi
if [ ! -x "$VENV/bin/python" ]; then
    say "creating venv $VENV ($("$PYTHON" --version 2>&1))"
    run "$LOGS/venv.log" "$PYTHON" -m venv "$VENV"
fi
rm -f "$STAMP"
unset PYTHONPATH PYTHONHOME
say "installing tests/ros/colcon-requirements.txt (log: $LOGS/pip.log)"
run "$LOGS/pip.log" "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input -r "$REQ"
run "$LOGS/check.log" "$VENV/bin/colcon" --log-base /dev/null extension-points
grep -q "colcon_core.package_identification" "$LOGS/check.log" || fail "colcon lists no extension points" "$LOGS/check.log"
run "$LOGS/check-ament-build.log" "$VENV/bin/cargo-ament-build" --help
echo "$KEY" >"$STAMP"
say "done: PATH=$VENV/bin:\$PATH colcon build ... (docs/colcon.md)"
