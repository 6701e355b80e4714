#!/usr/bin/env bash
# Runs biped_dynamics_node (and optionally the demo gait) without ROS installed.
#
#   launch_scripts/run_node.sh [--demo] [-- ROS_ARGS...]
#     e.g. launch_scripts/run_node.sh --demo -- -r __ns:=/robot1 -p config_file:=config/small_biped.yaml
#
# By default both run in a fresh loopback-only network namespace (tests/ros/netns.sh),
# where only processes started inside it can see them. On your own robot or workstation,
# where the node must join the real ROS 2 network, set BIPED_HOST_NETWORK=1.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
export PATH="$HOME/.cargo/bin:$PATH"
demo=0
while [ $# -gt 0 ]; do
    case "$1" in
        --demo) demo=1; shift ;;
        --) shift; break ;;
        -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
        *) echo "run_node.sh: unknown option '$1' (ROS arguments go after --)" >&2; exit 2 ;;
    esac
done
(cd "$repo" && cargo build --release --bin biped_dynamics_node --bin biped_demo_gait >/dev/null)
bin="$repo/target/release"
ros_args=("$@")
inner=$(cat <<'INNER'
set -euo pipefail
read -r -a ros_args <<<"$ROS_ARGS_FLAT"
"$bin/biped_dynamics_node" --ros-args --params-file "$repo/config/node_params.yaml" "${ros_args[@]}" &
node=$!
trap 'kill -TERM $node 2>/dev/null || true; wait $node 2>/dev/null || true' EXIT INT TERM
if [ "$demo" = 1 ]; then
    # The demo gait takes the same namespace/remap arguments as the node.
    "$bin/biped_demo_gait" --ros-args "${ros_args[@]}" -p echo:=true
else
    wait $node
fi
INNER
)
export repo bin demo
export ROS_ARGS_FLAT="${ros_args[*]:-}"
if [ "${BIPED_HOST_NETWORK:-0}" = 1 ]; then
    exec bash -c "$inner"
fi
exec bash "$repo/tests/ros/netns.sh" bash -c "$inner"
