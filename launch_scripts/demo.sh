#!/usr/bin/env bash
# The main job on the embedded thesis robot, with live output: biped_dynamics_node fed by
# the demo walking gait; the gait process echoes what the node publishes (CoM, pendulum,
# capture point) and the joint torques it serves, twice a second.
#
#   launch_scripts/demo.sh [--duration SECONDS] [--config FILE] [--rate HZ] [--period S]
#
# Needs only Rust (cargo builds the binaries the first time). Every DDS process runs in a
# fresh loopback-only network namespace (tests/ros/netns.sh; root for `unshare -n`), so
# the demo is self-contained. To put the node on a real ROS 2 network instead, run the
# binaries directly, see launch_scripts/run_node.sh.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
export PATH="$HOME/.cargo/bin:$PATH"

duration=20 config="" rate=100 period=1.2
while [ $# -gt 0 ]; do
    case "$1" in
        --duration) duration="$2"; shift 2 ;;
        --config) config="$(realpath "$2")"; shift 2 ;;
        --rate) rate="$2"; shift 2 ;;
        --period) period="$2"; shift 2 ;;
        -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
        *) echo "demo.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
    esac
done
if [ -n "$config" ] && [ ! -f "$config" ]; then
    echo "demo.sh: config file '$config' not found" >&2; exit 2
fi

bin="$repo/target/release"
if [ ! -x "$bin/biped_dynamics_node" ] || [ ! -x "$bin/biped_demo_gait" ] || [ -n "$(find "$repo/src" "$repo/Cargo.toml" -newer "$bin/biped_dynamics_node" -print -quit 2>/dev/null)" ]; then
    echo "demo.sh: building the release binaries (the first time takes a few minutes)..."
    (cd "$repo" && cargo build --release --bin biped_dynamics_node --bin biped_demo_gait)
fi

# Inside the namespace: the node in the background, the gait in the foreground; both
# stopped cleanly (SIGTERM) at the end.
inner=$(cat <<'INNER'
set -euo pipefail
node_args=(--ros-args -r __ns:=/biped --params-file "$repo/config/node_params.yaml")
gait_args=(--ros-args -r __ns:=/biped -p echo:=true -p rate:="$rate" -p period:="$period" -p duration:="$duration")
if [ -n "$config" ]; then
    node_args+=(-p config_file:="$config"); gait_args+=(-p config_file:="$config")
fi
"$bin/biped_dynamics_node" "${node_args[@]}" &
node=$!
trap 'kill -TERM $node 2>/dev/null || true; wait $node 2>/dev/null || true' EXIT
sleep 0.5
"$bin/biped_demo_gait" "${gait_args[@]}"
INNER
)
export repo bin duration config rate period
exec bash "$repo/tests/ros/netns.sh" bash -c "$inner"
