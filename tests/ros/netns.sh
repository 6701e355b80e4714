#!/usr/bin/env bash
# Usage: tests/ros/netns.sh CMD [ARGS...]
#
# Runs CMD in a fresh network namespace that has nothing but a loopback interface
# (lo up, multicast on, 224.0.0.0/4 routed to lo so DDS discovery works), with
# tests/ros/env.sh sourced, and exits with CMD's exit code. Every process that speaks
# DDS (rclpy, the Rust node, ros2 tools) must be started through this script.
#
# It never falls back to the host network: if the namespace cannot be made, or has any
# interface besides lo, it fails (exit 97) before CMD runs.
#
# As root it uses `unshare -n`; elsewhere it tries `unshare -r -n` (a user namespace).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
self="$here/$(basename "${BASH_SOURCE[0]}")"

die() {
    echo "netns.sh: ERROR: $*" >&2
    echo "netns.sh: refusing to run the command outside a loopback-only network namespace." >&2
    exit 97
}

if [ "${1:-}" != "--inner-9f3c" ]; then
    [ $# -ge 1 ] || { echo "usage: $0 CMD [ARGS...]" >&2; exit 2; }
    command -v unshare >/dev/null || die "unshare not found (Debian: apt-get install util-linux)"
    command -v ip >/dev/null || die "ip not found (Debian: apt-get install iproute2)"
    # Probe first, so a failing CMD is never mistaken for a failing unshare.
    if unshare -n true 2>/dev/null; then
        exec unshare -n -- bash "$self" --inner-9f3c "$@"
    elif unshare -r -n true 2>/dev/null; then
        exec unshare -r -n -- bash "$self" --inner-9f3c "$@"
    else
        err="$(unshare -n true 2>&1 || true)"
        die "cannot create a network namespace (unshare -n: ${err:-failed}; unshare -r -n failed too)"
    fi
fi
shift   # --inner-9f3c

# Inside the new namespace.
ip link set lo up || die "ip link set lo up failed"
ip link set lo multicast on || die "ip link set lo multicast on failed"
ip route add 224.0.0.0/4 dev lo || die "ip route add 224.0.0.0/4 dev lo failed"

# Verify: lo must be the only interface, and must be up. (Not /sys/class/net: sysfs
# shows the namespace it was mounted in. /proc/net/dev and netlink show ours.)
ifaces="$(ip -o link show | awk -F': ' '{print $2}' | sed 's/@.*//' | sort -u | tr '\n' ' ')"
ifaces="${ifaces% }"
[ "$ifaces" = "lo" ] || die "namespace has interfaces other than lo: $ifaces"
ip -o link show lo | grep -q '[<,]UP[,>]' || die "lo is not up"

export BIPED_ROS_NETNS=1
# shellcheck source=env.sh
. "$here/env.sh"

exec "$@"
