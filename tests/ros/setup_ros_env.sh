#!/usr/bin/env bash
# Creates (or brings up to date) the Python/ROS 2 Jazzy environment the project's ROS
# tests run in, outside the repo:
#
#   $CACHE = ${BIPED_ROS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/biped_dynamics/ros}
#   $CACHE/venv      CPython 3.11 venv with tests/ros/requirements.txt (the ROS wheels'
#                    prefix is the venv itself: venv/share/<pkg>, venv/lib/lib*.so)
#   $CACHE/install   biped_dynamics_interfaces (msg/), tf2_msgs (tests/ros/tf2_msgs/) and
#                    composition_interfaces (tests/ros/composition_interfaces/),
#                    built with cmake against the venv
#   $CACHE/logs      logs of pip and of each cmake step
#
# Idempotent: stamp files keyed by hashes of requirements.txt, the ros2 tool wheels
# (tests/ros/wheels/*.whl), msg/, tests/ros/tf2_msgs/ and this script make a repeated run a no-op that takes a fraction of a second.
# Then: `. tests/ros/env.sh`, or `bash tests/ros/netns.sh CMD...` for anything that
# speaks DDS.
#
# Environment: BIPED_ROS_CACHE (see above), BIPED_ROS_PYTHON (default python3.11),
# BIPED_ROS_FORCE=1 (redo everything but the venv's creation), BIPED_ROS2_TOOLS (the
# folder of the ros2 tool wheels, default tests/ros/wheels).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
SELF="$HERE/$(basename "${BASH_SOURCE[0]}")"
CACHE="${BIPED_ROS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/biped_dynamics/ros}"
case "$CACHE" in /*) ;; *) CACHE="$PWD/$CACHE" ;; esac
export BIPED_ROS_CACHE="$CACHE"
VENV="$CACHE/venv"
INSTALL="$CACHE/install"
BUILD="$CACHE/build"
LOGS="$CACHE/logs"
PYTHON="${BIPED_ROS_PYTHON:-python3.11}"
PYVER=3.11
REQ="$HERE/requirements.txt"
# The real ros2 CLI, ros2 launch, launch_testing and sros2: pure-Python wheels that are not
# on PyPI, carried in the repository (tests/ros/wheels/README.md: provenance, licence).
TOOLS="${BIPED_ROS2_TOOLS:-$HERE/wheels}"
VENV_STAMP="$CACHE/.venv.stamp"
BUILD_STAMP="$CACHE/.build.stamp"
T0=$SECONDS

say() { printf '[setup_ros_env %3ds] %s\n' "$((SECONDS - T0))" "$*"; }
fail() {
    local log="${2:-}"
    echo "[setup_ros_env] FAILED: $1" >&2
    if [ -n "$log" ] && [ -f "$log" ]; then
        echo "----- last 40 lines of $log -----" >&2
        tail -n 40 "$log" >&2
        echo "----- end of $log -----" >&2
    fi
    exit 1
}
# run LOG CMD...: run CMD with its output in LOG; on failure show LOG's tail and exit 1.
run() {
    local log="$1"
    shift
    local rc=0
    "$@" >"$log" 2>&1 || rc=$?
    [ "$rc" = 0 ] || fail "$* (exit $rc)" "$log"
}
hash_files() { sha256sum "$@" | sed "s|  $REPO/|  |" | sha256sum | cut -c1-64; }

# ---- inputs and stamps ----------------------------------------------------------------
mapfile -t MSG_FILES < <(find "$REPO/msg" "$HERE/tf2_msgs" "$HERE/composition_interfaces" -type f | LC_ALL=C sort)
[ "${#MSG_FILES[@]}" -gt 0 ] || fail "no interface sources under $REPO/msg"
mapfile -t TOOL_WHEELS < <(find "$TOOLS" -maxdepth 1 -name '*.whl' 2>/dev/null | LC_ALL=C sort)
[ "${#TOOL_WHEELS[@]}" -gt 0 ] ||
    fail "no ros2 tool wheels in $TOOLS (expected tests/ros/wheels/*.whl; or set BIPED_ROS2_TOOLS)"
# The wheels are hashed by content: a rebuilt wheel with the same name reinstalls.
VENV_KEY="$(printf '%s\n' "$(hash_files "$REQ" "$SELF")" "$(sha256sum "${TOOL_WHEELS[@]}" | sed 's|  .*/|  |' | sha256sum)" "$PYTHON" | sha256sum | cut -c1-64)"
BUILD_KEY="$(printf '%s\n' "$VENV_KEY" "$(hash_files "${MSG_FILES[@]}")" | sha256sum | cut -c1-64)"

up_to_date() {
    [ "${BIPED_ROS_FORCE:-0}" != 1 ] &&
        [ -x "$VENV/bin/python" ] &&
        [ "$(cat "$BUILD_STAMP" 2>/dev/null)" = "$BUILD_KEY" ] &&
        [ -f "$INSTALL/share/biped_dynamics_interfaces/package.xml" ] &&
        [ -f "$INSTALL/share/tf2_msgs/package.xml" ] &&
        [ -f "$INSTALL/share/composition_interfaces/package.xml" ]
}
if up_to_date; then
    say "up to date ($CACHE)"
    exit 0
fi

mkdir -p "$CACHE" "$LOGS"
# One setup at a time per cache dir.
exec 9>"$CACHE/.lock"
if ! flock -n 9; then
    say "another setup_ros_env.sh is running on $CACHE; waiting for it"
    flock 9
fi
if up_to_date; then
    say "up to date ($CACHE)"
    exit 0
fi
say "cache: $CACHE"

# ---- host tools -------------------------------------------------------------------------
command -v "$PYTHON" >/dev/null || fail "$PYTHON not found (set BIPED_ROS_PYTHON to a CPython $PYVER)"
"$PYTHON" -c "import sys; sys.exit(sys.version_info[:2] != tuple(map(int, '$PYVER'.split('.'))))" ||
    fail "$PYTHON is not CPython $PYVER (the ROS wheels are cp311)"
missing=()
command -v cc >/dev/null || missing+=(gcc)
command -v c++ >/dev/null || missing+=(g++)
command -v make >/dev/null || missing+=(make)
command -v flock >/dev/null || missing+=(util-linux)
if [ "${#missing[@]}" -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        say "installing ${missing[*]} with apt-get"
        run "$LOGS/apt.log" bash -c "apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y ${missing[*]}"
    else
        fail "missing build tools: ${missing[*]}"
    fi
fi

# ---- venv ------------------------------------------------------------------------------
if [ -x "$VENV/bin/python" ] && ! "$VENV/bin/python" -c 'import sys' >/dev/null 2>&1; then
    say "venv at $VENV is broken; recreating it"
    rm -rf "$VENV"
fi
if [ ! -x "$VENV/bin/python" ]; then
    say "creating venv $VENV ($("$PYTHON" --version 2>&1))"
    rm -f "$VENV_STAMP" "$BUILD_STAMP"
    run "$LOGS/venv.log" "$PYTHON" -m venv "$VENV"
fi
# The wheels' ros_wheels_bootstrapper.pth re-execs python to set LD_LIBRARY_PATH; harmless,
# but skip it here (pip and cmake need none of the ROS libraries).
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
unset PYTHONPATH PYTHONHOME AMENT_PREFIX_PATH CMAKE_PREFIX_PATH

if [ "${BIPED_ROS_FORCE:-0}" = 1 ] || [ "$(cat "$VENV_STAMP" 2>/dev/null)" != "$VENV_KEY" ]; then
    rm -f "$BUILD_STAMP"
    pip_pin="$(grep -E '^pip==' "$REQ" || true)"
    if [ -n "$pip_pin" ]; then
        say "installing $pip_pin"
        run "$LOGS/pip-self.log" "$VENV/bin/python" -m pip install --disable-pip-version-check "$pip_pin"
    fi
    say "installing tests/ros/requirements.txt into the venv (log: $LOGS/pip.log)"
    run "$LOGS/pip.log" "$VENV/bin/python" -m pip install --disable-pip-version-check \
        --no-input -r "$REQ"
    say "installing the ros2 tool wheels from $TOOLS (no dependencies: requirements.txt pins them)"
    run "$LOGS/pip-tools.log" "$VENV/bin/python" -m pip install --disable-pip-version-check \
        --no-input --no-deps --force-reinstall "${TOOL_WHEELS[@]}"
    # The tool wheels name their ROS dependencies as ROS does (ament-index-python), which
    # PyPI's ROS wheels call ros-ament-index-python: `pip check` may report only those,
    # and only when the ros- distribution is installed.
    run "$LOGS/pip-check.log" "$VENV/bin/python" - <<'PY'
import re, subprocess, sys
from importlib.metadata import PackageNotFoundError, version
out = subprocess.run([sys.executable, "-m", "pip", "check", "--disable-pip-version-check"],
                     capture_output=True, text=True).stdout
left = []
for line in out.splitlines():
    m = re.match(r"\S+ \S+ requires ([A-Za-z0-9_.-]+), which is not installed\.$", line)
    try:
        if m and version("ros-" + m.group(1).lower().replace("_", "-")):
            continue
    except PackageNotFoundError:
        pass
    if line.strip() and line.strip() != "No broken requirements found.":
        left.append(line)
print("\n".join(left) or "ok")
sys.exit(1 if left else 0)
PY
    echo "$VENV_KEY" >"$VENV_STAMP"
else
    say "venv packages up to date"
fi

SITE="$VENV/lib/python$PYVER/site-packages"
[ -f "$VENV/share/ament_cmake/cmake/ament_cmakeConfig.cmake" ] ||
    fail "ament_cmake not found in the venv's ROS prefix ($VENV/share); is requirements.txt complete?"

# ---- /opt/python/cp311-cp311 quirk -------------------------------------------------------
# The wheels were built in a manylinux image, and some CMake exports (e.g.
# geometry_msgs__rosidl_generator_py) name that image's Python and numpy include dirs,
# /opt/python/cp311-cp311/include/python3.11 and
# /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include. Anything that
# links against them (our generated Python extensions) fails without those paths, so
# point them at the real dirs. Root is needed for /opt; without it, rewrite the venv's
# export files instead.
PY_INC="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
NP_INC="$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')"
[ -f "$PY_INC/Python.h" ] ||
    fail "Python.h not found in $PY_INC (install the Python $PYVER headers, e.g. python$PYVER-dev)"
[ -f "$NP_INC/numpy/ndarrayobject.h" ] || fail "numpy headers not found in $NP_INC"
mapfile -t FOREIGN < <(grep -rhoE '/opt/python/[^/";]+/[^";]*include[^";]*' \
    "$VENV/share" --include='*.cmake' 2>/dev/null | LC_ALL=C sort -u)
patch_exports=0
for p in "${FOREIGN[@]}"; do
    case "$p" in
        */include/python*) target="$PY_INC" ;;
        */numpy/_core/include | */numpy/core/include) target="$NP_INC" ;;
        *)
            say "note: unknown foreign path in the CMake exports, left alone: $p"
            continue
            ;;
    esac
    if [ -L "$p" ]; then
        [ "$(readlink "$p")" = "$target" ] || ln -sfn "$target" "$p" 2>/dev/null || patch_exports=1
    elif [ -e "$p" ]; then
        : # a real dir (we are in a manylinux-like image): keep it
    elif mkdir -p "$(dirname "$p")" 2>/dev/null && ln -s "$target" "$p" 2>/dev/null; then
        say "linked $p -> $target"
    else
        patch_exports=1
    fi
done
if [ "$patch_exports" = 1 ]; then
    say "cannot write under /opt/python; rewriting the paths in the venv's CMake exports instead"
    grep -rlE '/opt/python/' "$VENV/share" --include='*.cmake' | while read -r f; do
        sed -i -E \
            -e "s|/opt/python/[^/\";]+/include/python[0-9.]+|$PY_INC|g" \
            -e "s|/opt/python/[^/\";]+/lib/python[0-9.]+/site-packages/numpy/_?core/include|$NP_INC|g" \
            "$f"
    done
fi

# ---- build the interface packages --------------------------------------------------------
export PATH="$VENV/bin:$PATH"
export AMENT_PREFIX_PATH="$INSTALL:$VENV"
export CMAKE_PREFIX_PATH="$INSTALL:$VENV"
JOBS="$(nproc 2>/dev/null || echo 2)"

if [ "$(cat "$BUILD_STAMP" 2>/dev/null)" != "$BUILD_KEY" ] ||
    [ ! -f "$INSTALL/share/biped_dynamics_interfaces/package.xml" ] ||
    [ ! -f "$INSTALL/share/tf2_msgs/package.xml" ] ||
    [ ! -f "$INSTALL/share/composition_interfaces/package.xml" ]; then
    rm -f "$BUILD_STAMP"
    rm -rf "$BUILD" "$INSTALL"
    mkdir -p "$BUILD" "$INSTALL"
    build_pkg() { # NAME SOURCE_DIR
        local name="$1" src="$2"
        say "building $name (cmake, -j$JOBS; logs: $LOGS/$name-*.log)"
        run "$LOGS/$name-configure.log" cmake -S "$src" -B "$BUILD/$name" \
            -DCMAKE_INSTALL_PREFIX="$INSTALL" \
            -DCMAKE_BUILD_TYPE=Release \
            -DPython3_EXECUTABLE="$VENV/bin/python" \
            -DBUILD_TESTING=OFF \
            -Wno-dev -Wno-deprecated
        run "$LOGS/$name-build.log" cmake --build "$BUILD/$name" -j "$JOBS"
        run "$LOGS/$name-install.log" cmake --install "$BUILD/$name"
    }
    build_pkg biped_dynamics_interfaces "$REPO/msg"
    build_pkg tf2_msgs "$HERE/tf2_msgs"
    # launch_ros imports it (for composable nodes, which we do not use); no wheel on PyPI
    build_pkg composition_interfaces "$HERE/composition_interfaces"
else
    say "interfaces up to date"
fi

# ---- check (imports only; no DDS participant is created, and it runs in the netns anyway)
say "checking the imports (in a loopback-only network namespace)"
run "$LOGS/check.log" bash "$HERE/netns.sh" python -c '
import rclpy, numpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from geometry_msgs.msg import TransformStamped
from visualization_msgs.msg import MarkerArray
from rcl_interfaces.srv import SetParameters
from biped_dynamics_interfaces.srv import PendulumForces, JointTorques
from tf2_msgs.msg import TFMessage, TF2Error
from tf2_msgs.srv import FrameGraph
from tf2_msgs.action import LookupTransform
for t in (PendulumForces, JointTorques, TFMessage, FrameGraph, LookupTransform):
    t.__class__.__import_type_support__()
import ros2cli, ros2topic, ros2service, ros2param, launch, launch_ros, ros2launch, launch_testing
print("ok")
'
run "$LOGS/check-ros2.log" bash "$HERE/netns.sh" ros2 launch --help
echo "$BUILD_KEY" >"$BUILD_STAMP"
say "done: . tests/ros/env.sh  (venv $VENV, interfaces $INSTALL)"
