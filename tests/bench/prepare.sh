# Sourced by the benchmark scripts: into the repository, the ROS venv made, the binaries
# built (BENCH_SKIP_BUILD=1: as they are), and `bench_run TAG CMD...` to run CMD in the
# loopback-only namespace between two load readings.
#   bins=(--bin NAME ...); . "$(dirname "${BASH_SOURCE[0]}")/prepare.sh"
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[1]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
cd "$repo"
export PATH="$HOME/.cargo/bin:$PATH"

bash tests/ros/setup_ros_env.sh
if [ "${BENCH_SKIP_BUILD:-0}" != 1 ]; then
    cargo build --release "${bins[@]}"
fi

bench_run() {
    local tag="$1"
    shift
    echo "[$tag] uptime: $(uptime)"
    # PYTHONDONTWRITEBYTECODE: no __pycache__ in the source tree
    PYTHONDONTWRITEBYTECODE=1 bash tests/ros/netns.sh "$@"
    echo "[$tag] uptime: $(uptime)"
}
