#!/usr/bin/env bash
# CPU per JointState of the node with SROS2 against the same node without security, in the
# same run (tests/bench/security_cpu.py; about 2.5 minutes with the defaults).
#
#   tests/bench/run_security.sh [--rate 1000] [--seconds 20] [--repeats 3] [--warmup 2]
#
# Makes the ROS venv and the security build first (tests/ros/setup_ros_env.sh,
# tests/ros/setup_security.sh; BENCH_SKIP_BUILD=1 uses target/security/ as it is), then
# runs the script inside a loopback-only network namespace (tests/ros/netns.sh).
# Writes tests/bench/results/security-<date>.md and .json.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$repo"
bash tests/ros/setup_ros_env.sh
if [ "${BENCH_SKIP_BUILD:-0}" != 1 ]; then
    bash tests/ros/setup_security.sh
fi
echo "[run_security] uptime: $(uptime)"
PYTHONDONTWRITEBYTECODE=1 bash tests/ros/netns.sh python tests/bench/security_cpu.py "$@"
echo "[run_security] uptime: $(uptime)"
