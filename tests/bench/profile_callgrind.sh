#!/usr/bin/env bash
# Profiles biped_dynamics_node with valgrind's callgrind under a JointState load (perf
# counters are not available on the project's machines).
#
#   tests/bench/profile_callgrind.sh [RATE:SECONDS]     (default 100:20)
#
# Runs e2e.py (inside tests/ros/netns.sh) with the node started under
# `valgrind --tool=callgrind`, one load, no services; writes
# tests/bench/results/callgrind-<date>.out and prints the top functions (inclusive and
# self). Under callgrind the node runs some 50× slower: keep the rate low (100 Hz).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
cd "$repo"
export PATH="$HOME/.cargo/bin:$PATH"
load="${1:-100:20}"
bash tests/ros/setup_ros_env.sh
[ "${BENCH_SKIP_BUILD:-0}" = 1 ] || cargo build --release --bin biped_dynamics_node
out="$here/results/callgrind-$(date +%Y-%m-%d_%H%M%S).out"
wrapper="$(mktemp /tmp/callgrind-node.XXXXXX)"
cat >"$wrapper" <<EOW
#!/bin/sh
exec valgrind --tool=callgrind --callgrind-out-file="$out" "$repo/target/release/biped_dynamics_node" "\$@"
EOW
chmod +x "$wrapper"
tmpres="$(mktemp -d /tmp/callgrind-res.XXXXXX)"
BENCH_NODE_BIN="$wrapper" PYTHONDONTWRITEBYTECODE=1 bash tests/ros/netns.sh python "$here/e2e.py" \
    --loads "$load" --service-calls 0 --idle 0 --targets ours --warmup 3 --out-dir "$tmpres" |
    grep '^\[bench\]'
rm -f "$wrapper"
rm -rf "$tmpres"
echo "== inclusive =="
callgrind_annotate --inclusive=yes "$out" 2>/dev/null | head -60
echo "== self =="
callgrind_annotate "$out" 2>/dev/null | head -60
echo "profile: $out"
