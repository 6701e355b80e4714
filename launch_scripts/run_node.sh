#!/usr/bin/env bash
# Runs biped_dynamics_node (and optionally the demo gait) without ROS installed.
#
#   launch_scripts/run_node.sh [--demo] [--ns NAMESPACE] [--node ROS_ARGS...] [--gait ROS_ARGS...]
#     e.g. launch_scripts/run_node.sh --demo --ns /robot1 --node -p config_file:=config/small_biped.yaml \
#              --gait -p config_file:=config/small_biped.yaml -p duration:=10
#
# --ns applies to both programs (they must share a namespace to talk); the ROS arguments
# after --node go to the node only, those after --gait to the demo gait only (`--` is
# --node, as before). Builds the release binaries first when they are missing or older
# than the sources. SIGINT or SIGTERM to this script stops both programs cleanly; the
# exit status is the node's (0 after a clean stop), or the gait's if that failed.
#
# By default both run in a fresh loopback-only network namespace (tests/ros/netns.sh),
# where only processes started inside it can see them. On your own robot or workstation,
# where the node must join the real ROS 2 network, set BIPED_HOST_NETWORK=1.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"
export PATH="$HOME/.cargo/bin:$PATH"
demo=0 ns=""
node_args=() gait_args=()
while [ $# -gt 0 ]; do
    case "$1" in
        --demo) demo=1; shift ;;
        --ns) [ $# -ge 2 ] || { echo "run_node.sh: --ns needs a namespace" >&2; exit 2; }; ns="$2"; shift 2 ;;
        --node | --) shift; while [ $# -gt 0 ] && [ "$1" != --gait ]; do node_args+=("$1"); shift; done ;;
        --gait) shift; while [ $# -gt 0 ] && [ "$1" != --node ] && [ "$1" != -- ]; do gait_args+=("$1"); shift; done ;;
        -h | --help) sed -n '2,16p' "$0"; exit 0 ;;
        *) echo "run_node.sh: unknown option '$1' (ROS arguments go after --node or --gait; see --help)" >&2; exit 2 ;;
    esac
done
if [ ${#gait_args[@]} -gt 0 ] && [ "$demo" = 0 ]; then
    echo "run_node.sh: --gait arguments given without --demo" >&2
    exit 2
fi
if [ -n "$ns" ]; then
    node_args=(-r "__ns:=$ns" "${node_args[@]}")
    gait_args=(-r "__ns:=$ns" "${gait_args[@]}")
fi

bin="$repo/target/release"
stale() {
    local b
    for b in "$bin/biped_dynamics_node" "$bin/biped_demo_gait"; do
        [ -x "$b" ] || return 0
        [ -z "$(find "$repo/src" "$repo/model/src" "$repo/Cargo.toml" "$repo/Cargo.lock" "$repo/model/Cargo.toml" \
            -newer "$b" -print -quit 2>/dev/null)" ] || return 0
    done
    return 1
}
if stale; then
    echo "run_node.sh: building the release binaries (the first time takes a few minutes)..." >&2
    (cd "$repo" && cargo build --release --bin biped_dynamics_node --bin biped_demo_gait >&2)
    # cargo leaves an up-to-date binary untouched: mark both as built now.
    touch "$bin/biped_dynamics_node" "$bin/biped_demo_gait"
fi

# Inside: both programs in the background, so that this shell (the script's PID, kept
# through netns.sh's execs) runs its trap at once when signalled.
inner=$(cat <<'INNER'
set -uo pipefail
n="$1"; shift
node_args=("${@:1:$n}"); gait_args=("${@:$((n + 1))}")
"$bin/biped_dynamics_node" --ros-args --params-file "$repo/config/node_params.yaml" "${node_args[@]}" &
node=$!
pids=("$node") gait=""
if [ "$demo" = 1 ]; then
    "$bin/biped_demo_gait" --ros-args "${gait_args[@]}" -p echo:=true &
    gait=$!
    pids+=("$gait")
fi
finish() {
    kill -TERM "${pids[@]}" 2>/dev/null || true
    local rc=0 grc=0
    wait "$node" || rc=$?
    if [ -n "$gait" ]; then wait "$gait" || grc=$?; fi
    [ "$rc" = 0 ] && rc=$grc
    exit "$rc"
}
trap finish INT TERM
# Whichever ends first (the gait's duration, a node that cannot start) ends both.
wait -n "${pids[@]}" || true
finish
INNER
)
export repo bin demo
if [ "${BIPED_HOST_NETWORK:-0}" = 1 ]; then
    exec bash -c "$inner" run_node "${#node_args[@]}" "${node_args[@]}" "${gait_args[@]}"
fi
exec bash "$repo/tests/ros/netns.sh" bash -c "$inner" run_node "${#node_args[@]}" "${node_args[@]}" "${gait_args[@]}"
