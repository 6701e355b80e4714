#!/usr/bin/env bash
# Everything the SROS2 tests (tests/ros/test_security.py) need, on a fresh Debian machine:
#
#   1. Debian packages (as root; apt-get update first): libssl-dev and pkg-config (RustDDS's
#      security plugins link OpenSSL), g++, libfastrtps-dev and libfastcdr-dev (Fast DDS
#      2.9 with HAVE_SECURITY, for the secured C++ peer).
#   2. sros2's Python dependencies in the ROS venv (tests/ros/setup_ros_env.sh makes it;
#      the sros2 wheel itself is one of the ros2 tool wheels): `cryptography<46` (newer
#      releases refuse sros2's key generation) and lxml, pinned in requirements.txt.
#   3. The secured binaries: `cargo build --release --features security`, copied to
#      target/security/ (biped_dynamics_node, biped_demo_gait), then
#      the default build again so that target/release/ keeps the unsecured binaries.
#   4. The secured peer: tests/ros/sros2_peer/sros2_peer.cpp -> target/security/sros2_peer.
#
# Idempotent (a second run only checks). Run it after setup_ros_env.sh:
#     bash tests/ros/setup_ros_env.sh && bash tests/ros/setup_security.sh
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
OUT="$REPO/target/security"
CACHE="${BIPED_ROS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/biped_dynamics/ros}"
VENV="$CACHE/venv"
export PATH="$HOME/.cargo/bin:$PATH"
T0=$SECONDS
say() { printf '[setup_security %3ds] %s\n' "$((SECONDS - T0))" "$*"; }
fail() { echo "[setup_security] FAILED: $*" >&2; exit 1; }

# ---- 1. Debian packages -----------------------------------------------------------------
PKGS=(libssl-dev pkg-config g++ libfastrtps-dev libfastcdr-dev)
missing=()
for p in "${PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        say "installing ${missing[*]} with apt-get"
        apt-get update >/dev/null
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}" >/dev/null
    else
        fail "missing Debian packages: ${missing[*]} (as root: apt-get update && apt-get install -y ${missing[*]})"
    fi
fi
grep -qs '#define HAVE_SECURITY 1' /usr/include/*/fastrtps/config.h /usr/include/fastrtps/config.h ||
    fail "the installed Fast DDS is built without security (HAVE_SECURITY 1 not in fastrtps/config.h)"

# ---- 2. sros2's dependencies in the ROS venv ---------------------------------------------
[ -x "$VENV/bin/python" ] || fail "no ROS venv at $VENV: run tests/ros/setup_ros_env.sh first"
# (sros2 itself imports ament_index at import time: only its distribution is checked here)
check_sros2='import cryptography, lxml, importlib.metadata as m; m.version("sros2"); assert int(cryptography.__version__.split(".")[0]) < 46'
if ! _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 "$VENV/bin/python" -c "$check_sros2" 2>/dev/null; then
    pins=()
    for name in cryptography cffi pycparser lxml; do
        pin="$(grep -iE "^$name==" "$HERE/requirements.txt" || true)"
        [ -n "$pin" ] || fail "no pin for $name in tests/ros/requirements.txt"
        pins+=("$pin")
    done
    say "installing ${pins[*]} into $VENV"
    _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 "$VENV/bin/python" -m pip install --disable-pip-version-check --no-input \
        --no-deps "${pins[@]}" >/dev/null
    _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 "$VENV/bin/python" -c "$check_sros2" ||
        fail "sros2's dependencies are not usable in $VENV (is sros2 among the ros2 tool wheels?)"
fi

# ---- 3. the secured binaries ---------------------------------------------------------------
cd "$REPO"
BINS=(biped_dynamics_node biped_demo_gait)
bin_args=()
for b in "${BINS[@]}"; do bin_args+=(--bin "$b"); done
say "cargo build --release --features security (the secured binaries)"
cargo build --release --features security "${bin_args[@]}"
mkdir -p "$OUT"
for b in "${BINS[@]}"; do
    cp -f "target/release/$b" "$OUT/$b.tmp" && mv -f "$OUT/$b.tmp" "$OUT/$b"
done
# cargo keeps both feature sets' artifacts: this only puts the unsecured binaries back.
# --all-targets: the features cargo unifies for tests/run_all.sh's `cargo test --release
# --all-targets`, whose artifacts are then fresh (bins alone unify differently: a rebuild).
say "cargo build --release --all-targets (target/release/ keeps the unsecured binaries)"
cargo build --release --all-targets
if cmp -s "target/release/biped_dynamics_node" "$OUT/biped_dynamics_node"; then
    fail "target/release/biped_dynamics_node is still the secured build"
fi

# ---- 4. the secured peer ---------------------------------------------------------------------
SRC="$HERE/sros2_peer/sros2_peer.cpp"
if [ ! -x "$OUT/sros2_peer" ] || [ "$SRC" -nt "$OUT/sros2_peer" ]; then
    say "building the secured Fast DDS peer (g++, Fast DDS $(dpkg-query -W -f='${Version}' libfastrtps-dev))"
    g++ -O2 -std=c++17 -Wall -o "$OUT/sros2_peer.tmp" "$SRC" -lfastrtps -lfastcdr
    mv -f "$OUT/sros2_peer.tmp" "$OUT/sros2_peer"
fi
say "done: $OUT/{$(IFS=,; echo "${BINS[*]}"),sros2_peer}"
