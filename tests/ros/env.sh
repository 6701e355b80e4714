# shellcheck shell=bash
# Source this file (bash) to use the project's Python/ROS 2 Jazzy test environment,
# which tests/ros/setup_ros_env.sh creates:
#
#     bash tests/ros/setup_ros_env.sh && . tests/ros/env.sh
#
# It only sets variables (it runs nothing and starts no DDS participant). Anything that
# speaks DDS must still be run inside a loopback-only network namespace: use
# tests/ros/netns.sh, which sources this file itself.
#
# Exports:
#   BIPED_ROS_CACHE    the cache dir (default ${XDG_CACHE_HOME:-$HOME/.cache}/biped_dynamics/ros)
#   BIPED_ROS_VENV     $BIPED_ROS_CACHE/venv     the venv; also the ROS prefix of the wheels
#   BIPED_ROS_INSTALL  $BIPED_ROS_CACHE/install  the prefix of the interfaces built from source
#   PATH, VIRTUAL_ENV, AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH, PYTHONPATH, LD_LIBRARY_PATH,
#   RMW_IMPLEMENTATION=rmw_fastrtps_cpp, _ROS_WHEELS_BOOTSTRAP_COMPLETE=1

BIPED_ROS_CACHE="${BIPED_ROS_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/biped_dynamics/ros}"
case "$BIPED_ROS_CACHE" in /*) ;; *) BIPED_ROS_CACHE="$PWD/$BIPED_ROS_CACHE" ;; esac
export BIPED_ROS_CACHE
export BIPED_ROS_VENV="$BIPED_ROS_CACHE/venv"
export BIPED_ROS_INSTALL="$BIPED_ROS_CACHE/install"
export BIPED_ROS_PYVER="${BIPED_ROS_PYVER:-3.11}"

# _biped_ros_prepend VAR DIR...: put DIRs in front of VAR (in the given order), dropping
# any copy of them further back, so sourcing this file twice changes nothing.
_biped_ros_prepend() {
    local var="$1" dir cur out
    shift
    cur="${!var:-}"
    out=""
    for dir in "$@"; do
        out="${out:+$out:}$dir"
    done
    local IFS=:
    for dir in $cur; do
        case ":$out:" in
            *":$dir:"*) ;;
            *) [ -n "$dir" ] && out="$out:$dir" ;;
        esac
    done
    printf -v "$var" '%s' "$out"
    export "${var?}"
}

_biped_ros_site="$BIPED_ROS_VENV/lib/python$BIPED_ROS_PYVER/site-packages"

export VIRTUAL_ENV="$BIPED_ROS_VENV"
_biped_ros_prepend PATH "$BIPED_ROS_VENV/bin"

# The ROS prefix of the wheels is the venv itself (venv/share/<pkg>, venv/lib/lib*.so,
# venv/share/ament_index). Our interfaces are an overlay on top of it. Set exactly, so a
# sourced /opt/ros/* (another ABI) cannot leak in.
export AMENT_PREFIX_PATH="$BIPED_ROS_INSTALL:$BIPED_ROS_VENV"
export CMAKE_PREFIX_PATH="$BIPED_ROS_INSTALL:$BIPED_ROS_VENV"

# Python packages of the built interfaces (the wheels' own are in the venv's site-packages).
_biped_ros_prepend PYTHONPATH "$BIPED_ROS_INSTALL/lib/python$BIPED_ROS_PYVER/site-packages"

# Shared libraries: the built interfaces, the wheels' venv/lib, and the wheels' vendored
# libraries (site-packages/ros_*.libs). The wheels' ros_wheels_bootstrapper.pth would
# otherwise re-exec every python with an LD_LIBRARY_PATH in random order; setting
# _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 skips that, since the path is complete here.
_biped_ros_libs=("$BIPED_ROS_INSTALL/lib" "$BIPED_ROS_VENV/lib")
for _biped_ros_d in "$_biped_ros_site"/ros_*.libs; do
    [ -d "$_biped_ros_d" ] && _biped_ros_libs+=("$_biped_ros_d")
done
_biped_ros_prepend LD_LIBRARY_PATH "${_biped_ros_libs[@]}"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1

export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# ROS_AUTOMATIC_DISCOVERY_RANGE is left at its default (SUBNET): inside the loopback-only
# namespace of netns.sh the "subnet" is lo alone, and the default keeps Fast DDS's
# multicast discovery, which the Rust node's RustDDS relies on to find rclpy peers.
# ROS_LOCALHOST_ONLY is deprecated in Jazzy and would override the range.
unset ROS_LOCALHOST_ONLY
# Unbuffered ROS log output, and the nodes' log files in the cache, not in ~/.ros.
export RCUTILS_LOGGING_BUFFERED_STREAM="${RCUTILS_LOGGING_BUFFERED_STREAM:-0}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$BIPED_ROS_CACHE/log}"

unset _biped_ros_site _biped_ros_libs _biped_ros_d
unset -f _biped_ros_prepend
