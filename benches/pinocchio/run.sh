#!/usr/bin/env bash
# Pinocchio 4.1 (C++, from PyPI's `pin` wheel) timing the same 8-joint biped as the thesis robot:
# fixed pelvis (8 DOF) and floating pelvis (free-flyer + 8), or any URDF robot (fixed base and
# free-flyer base, as Pinocchio's own URDF parser builds them). Run it right before or after your
# own benchmark, on the same machine, and report the ratio ours/Pinocchio per algorithm.
#   usage: run.sh [N_CALLS_PER_REPEAT] [ROBOT.urdf [FRAME]]
# (biped_dynamics' copy of the shared anchor, with the frame Jacobian, centroidal and contact
#  rows on FRAME; benches/compare.sh runs it only where the shared anchor is present.)
#          (default 1000000 and the thesis robot; prints 'RESULT ...' lines, ns per call)
# Builds once into /tmp/pinocchio-anchor (venv with pin + cmake; needs Debian's libeigen3-dev).
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=${PINOCCHIO_ANCHOR_DIR:-/tmp/pinocchio-anchor}
# One build folder per source folder: CMake refuses a cache made from another checkout.
BUILD="$ROOT/build-biped-$(printf %s "$HERE" | cksum | cut -d" " -f1)"
N=${1:-1000000}
URDF=${2:-}
FRAME=${3:-}
if [ ! -f /usr/include/eigen3/Eigen/Core ]; then
  (apt-get install -y -q libeigen3-dev >/dev/null 2>&1 || { apt-get update -q >/dev/null && apt-get install -y -q libeigen3-dev >/dev/null; })
fi
if [ ! -x "$ROOT/venv/bin/cmake" ] || ! "$ROOT/venv/bin/python" -c 'import pinocchio' 2>/dev/null; then
  python3.11 -m venv "$ROOT/venv"
  "$ROOT/venv/bin/pip" -q install "pin==4.1.0" cmake
fi
PREFIX=$("$ROOT/venv/bin/python" -c 'import cmeel, os; print(os.path.join(os.path.dirname(cmeel.__file__), "..", "cmeel.prefix"))' 2>/dev/null || true)
[ -d "$PREFIX" ] || PREFIX=$(ls -d "$ROOT"/venv/lib/python3.11/site-packages/cmeel.prefix)
if [ ! -x "$BUILD/bench_generic_hdr" ] || [ "$HERE/bench.cpp" -nt "$BUILD/bench_generic_hdr" ]; then
  "$ROOT/venv/bin/cmake" -S "$HERE" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$PREFIX" \
    -DCMAKE_BUILD_RPATH="$PREFIX/lib" >"$ROOT/cmake.log" 2>&1 || { tail -20 "$ROOT/cmake.log"; exit 1; }
  "$ROOT/venv/bin/cmake" --build "$BUILD" -j2 --target bench_generic_hdr >"$ROOT/build.log" 2>&1 || { tail -20 "$ROOT/build.log"; exit 1; }
fi
PIN=""; command -v taskset >/dev/null && PIN="taskset -c 1"
MODEL=()
if [ -n "$URDF" ]; then
  [ -f "$URDF" ] || { echo "run.sh: $URDF not found" >&2; exit 2; }
  mkdir -p "$ROOT/models-biped"; stem="$ROOT/models-biped/$(basename "$URDF" .urdf)"
  "$ROOT/venv/bin/python" "$HERE/export_model.py" "$URDF" "$stem" $FRAME 2>/dev/null || { echo "run.sh: Pinocchio cannot read $URDF" >&2; exit 2; }
  MODEL=(--model "$stem")
  echo "# robot: $URDF"
fi
$PIN "$BUILD/bench_generic_hdr" --N "$N" --reps 7 "${MODEL[@]}"
