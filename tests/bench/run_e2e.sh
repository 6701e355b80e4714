#!/usr/bin/env bash
# End-to-end benchmark of biped_dynamics_node against an rclpy baseline (issue 5).
#
#   tests/bench/run_e2e.sh [--quick] [e2e.py options...]
#
# Builds the ROS test environment (tests/ros/setup_ros_env.sh) and the node
# (cargo build --release --bin biped_dynamics_node), then runs tests/bench/e2e.py inside
# a loopback-only network namespace (tests/ros/netns.sh): no DDS traffic leaves lo.
# Writes tests/bench/results/e2e-<date>[-quick].md and .json.
#
# Default (full): 100 Hz for 30 s, 1 kHz for 60 s, max rate for 20 s, on the node, the
# rclpy baseline and the baseline without shared memory; 10 000 calls per service
# (about 8-10 minutes). --quick: 5 s / 10 s / 5 s, 1000 calls, no UDP-only baseline
# (about 1.5 minutes). Environment (flags win): BENCH_LOADS ("100:30,1000:60,max:20",
# RATE:SECONDS), BENCH_WARMUP (s), BENCH_SERVICE_CALLS, BENCH_TARGETS
# ("ours,baseline,baseline_udp"), BENCH_IDLE (s), BENCH_OUT_DIR, BENCH_NODE_BIN,
# BENCH_SKIP_BUILD=1 (use the binary as it is).
set -euo pipefail
bins=(--bin biped_dynamics_node --bin biped_bench_relay)
. "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
bench_run run_e2e python "$here/e2e.py" "$@"
