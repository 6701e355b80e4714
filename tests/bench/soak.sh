#!/usr/bin/env bash
# RSS soak of biped_dynamics_node: JointState at 1 kHz for 10 minutes from a
# reliable rclpy publisher, VmRSS sampled every second, loss and latency over the window.
#
#   tests/bench/soak.sh [--soak-seconds S] [--soak-rate HZ] [--targets ours,baseline]
#
# Environment (flags win): BENCH_SOAK_SECONDS (600), BENCH_SOAK_RATE (1000),
# BENCH_TARGETS (ours), BENCH_WARMUP, BENCH_OUT_DIR, BENCH_NODE_BIN, BENCH_SKIP_BUILD=1.
# Runs inside tests/ros/netns.sh; writes tests/bench/results/soak-<date>.md and .json.
set -euo pipefail
bins=(--bin biped_dynamics_node)
. "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
bench_run soak python "$here/e2e.py" --soak "$@"
