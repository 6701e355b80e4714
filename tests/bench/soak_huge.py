"""Huge-sample soak of biped_dynamics_node (issue 10 item 3): good JointStates at RATE Hz
from one reliable rclpy publisher and, on another, one JointState of NAMES names every
second, for SECONDS; VmRSS of the node every second. Prints a markdown summary: RSS
before, max during, after; good JointStates sent and /com received; refusal lines.

Run inside tests/ros/netns.sh (tests/bench/soak_huge.sh does). Environment:
SOAK_SECONDS (120), SOAK_RATE (1000), SOAK_NAMES (1000000), BENCH_NODE_BIN.
"""
import os
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ros"))
if os.environ.get("BENCH_NODE_BIN"):
    os.environ["BIPED_NODE_BIN"] = os.environ["BENCH_NODE_BIN"]

import rclpy  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

import reference_model as ref  # noqa: E402
from node_harness import NodeProcess  # noqa: E402

SECONDS = float(os.environ.get("SOAK_SECONDS", "120"))
RATE = float(os.environ.get("SOAK_RATE", "1000"))
NAMES = int(os.environ.get("SOAK_NAMES", "1000000"))


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))


def good(k):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = 1000 + k // 1000, (k % 1000) * 1_000_000
    m.name = list(ref.JOINT_NAMES)
    m.position = [0.1 + 1e-6 * (k % 1000)] * 8
    return m


def main():
    rclpy.init()
    node = rclpy.create_node("soak_huge")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    qos = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(JointState, "/joint_states", qos)
    pub_huge = node.create_publisher(JointState, "/joint_states", qos)
    coms = []
    node.create_subscription(PointStamped, "/com", lambda m: coms.append(m.header.stamp.sec),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    log_path = Path(os.environ.get("TMPDIR", "/tmp")) / f"soak_huge_node_{os.getpid()}.log"
    proc = NodeProcess([], log_path)
    pid = proc.proc.pid
    t0 = time.monotonic()
    while not coms and time.monotonic() - t0 < 20:
        pub.publish(good(0))
        ex.spin_once(timeout_sec=0.1)
    assert coms, "no /com for a first JointState"
    # warm-up: 5 s of good input only
    k = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < 5:
        pub.publish(good(k))
        k += 1
        ex.spin_once(timeout_sec=0)
        time.sleep(max(0.0, t0 + k / RATE - time.monotonic()))
    time.sleep(1)
    before = rss_kib(pid)
    coms.clear()

    huge = JointState()
    huge.name = [f"joint_{i:07d}" for i in range(NAMES)]
    huge.position = [0.0] * NAMES
    halt = threading.Event()
    huge_sent = [0]

    def huge_loop():
        while not halt.is_set():
            huge.header.stamp.sec = 500_000 + huge_sent[0]
            pub_huge.publish(huge)
            huge_sent[0] += 1
            halt.wait(1.0)

    th = threading.Thread(target=huge_loop, daemon=True)
    samples = []
    # The executor on a thread of its own: spun between publishes it took one /com in two.
    spinner = threading.Thread(target=ex.spin, daemon=True)
    th.start()
    spinner.start()
    sent = 0
    t0 = time.monotonic()
    next_rss = t0
    while time.monotonic() - t0 < SECONDS:
        pub.publish(good(10_000_000 + sent))
        sent += 1
        now = time.monotonic()
        if now >= next_rss:
            samples.append(rss_kib(pid))
            next_rss += 1.0
        delay = t0 + sent / RATE - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    halt.set()
    th.join(5)
    time.sleep(5)
    after = rss_kib(pid)
    received = sum(1 for s in coms if s >= 1000 + 10_000_000 // 1000)
    proc.stop()
    log = proc.log()
    refusals = [line for line in log.splitlines() if "unread: more than the maximum" in line]
    represented = sum(1 + (int(line.rsplit("(", 1)[1].split()[0]) if "suppressed" in line else 0) for line in refusals)
    print(f"| huge-sample soak, {SECONDS:.0f} s | value |\n| --- | ---: |")
    print(f"| huge JointStates sent ({NAMES} names each) | {huge_sent[0]} |")
    print(f"| refusal lines / refusals they count | {len(refusals)} / {represented} |")
    print(f"| good JointStates sent at {RATE:.0f} Hz / /com received | {sent} / {received} |")
    print(f"| VmRSS before / max during / 5 s after (KiB) | {before} / {max(samples)} / {after} |")
    print(f"| node exit code on SIGTERM | {proc.returncode} |")
    other = [line for line in log.splitlines() if line.startswith(("[WARN]", "[ERROR]", "[FATAL]")) and line not in refusals]
    print(f"| other warnings or errors | {len(other)} |")
    for line in other[:5]:
        print("    ", line[:300])
    ex.shutdown()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
