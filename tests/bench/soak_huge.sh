#!/usr/bin/env bash
# Huge-sample soak: good JointStates at 1 kHz with one JointState of
# 10⁶ names (28 MB) every second, VmRSS of the node sampled every second. See
# tests/bench/soak_huge.py for the environment knobs (SOAK_SECONDS, SOAK_RATE, SOAK_NAMES,
# BENCH_NODE_BIN); BENCH_SKIP_BUILD=1 skips the build. Runs inside tests/ros/netns.sh.
set -euo pipefail
bins=(--bin biped_dynamics_node)
. "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
bench_run soak_huge python "$here/soak_huge.py"
