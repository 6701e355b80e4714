"""The benchmark's load: an rclpy publisher of sensor_msgs/JointState (its own process).

    js_publisher.py --topic /ns/joint_states --rate 1000|max --seconds S --warmup W
                    --first-file F --pid PID --out OUT.json

Reliable QoS (keep last 10). Each message carries CLOCK_MONOTONIC (taken just before
``publish``) in header.stamp, the 8 joints of the thesis robot in model order, positions
and velocities from benchlib.joint_angles / joint_velocities of the stamp.

Sequence: wait until the target's reader has matched; publish at the rate until the
subscriber has received one output (it creates F), then ``--warmup`` more seconds; then
the measurement window of ``--seconds``, bracketed by /proc samples of PID (the node
under test) and of this machine. Writes OUT.json (summary) and OUT.npy (the stamps
published inside the window, int64 ns).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from array import array
from pathlib import Path

import benchlib as bl


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--topic", required=True)
    ap.add_argument("--rate", required=True, help="messages per second, or 'max'")
    ap.add_argument("--seconds", type=float, required=True)
    ap.add_argument("--warmup", type=float, default=1.0)
    ap.add_argument("--first-file", required=True)
    ap.add_argument("--pid", type=int, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--no-velocity", action="store_true")
    ap.add_argument("--match-timeout", type=float, default=20.0)
    ap.add_argument("--names", help="comma-separated joint names (default: the thesis robot's 8)")
    ap.add_argument("--imu", metavar="TOPIC", help="also an Imu (at rest, upright) with every JointState")
    ap.add_argument("--wrench", metavar="TOPIC:FRAME:FZ", action="append", default=[],
                    help="also a WrenchStamped (force FZ N along FRAME's z) with every JointState")
    args = ap.parse_args()
    bl.require_netns()

    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rate = None if args.rate == "max" else float(args.rate)
    out = Path(args.out)
    rclpy.init()
    node = rclpy.create_node(f"bench_js_pub_{os.getpid()}")
    qos = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(JointState, args.topic, qos)
    names = args.names.split(",") if args.names else list(bl.JOINT_NAMES)
    extra = []  # (publisher, message): sent with every JointState, stamped alike
    if args.imu:
        from sensor_msgs.msg import Imu

        imu = Imu()
        imu.orientation.w = 1.0
        imu.linear_acceleration.z = 9.81
        extra.append((node.create_publisher(Imu, args.imu, qos), imu))
    for spec in args.wrench:
        from geometry_msgs.msg import WrenchStamped

        topic, frame, fz = spec.rsplit(":", 2)
        w = WrenchStamped()
        w.header.frame_id = frame
        w.wrench.force.z = float(fz)
        extra.append((node.create_publisher(WrenchStamped, topic, qos), w))
    summary: dict = {"topic": args.topic, "rate": args.rate, "seconds": args.seconds, "ok": False}

    deadline = time.monotonic() + args.match_timeout
    while pub.get_subscription_count() < 1:
        if time.monotonic() > deadline:
            summary["error"] = f"no reader matched {args.topic} within {args.match_timeout} s"
            bl.write_json(out, summary)
            return 1
        time.sleep(0.01)

    msg = JointState()
    msg.name = names
    msg.header.frame_id = ""
    with_vel = not args.no_velocity
    mono = time.monotonic_ns
    period_ns = int(1e9 / rate) if rate else 0

    def publish_one() -> int:
        t = mono()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
        if args.names:
            msg.position = bl.joint_angles_n(t, len(names)).tolist()
            if with_vel:
                msg.velocity = bl.joint_velocities_n(t, len(names)).tolist()
        else:
            msg.position = bl.joint_angles(t).tolist()
            if with_vel:
                msg.velocity = bl.joint_velocities(t).tolist()
        for p, m in extra:
            m.header.stamp = msg.header.stamp
            p.publish(m)
        pub.publish(msg)
        return t

    def paced(until_ns: int, record: array | None, stop=None) -> int:
        """Publishes at the rate until ``until_ns`` (or ``stop()``); returns the count."""
        n = 0
        next_ns = mono()
        while True:
            now = mono()
            if now >= until_ns or (stop is not None and stop()):
                return n
            if period_ns:
                if now < next_ns:
                    time.sleep((next_ns - now) * 1e-9)
                next_ns += period_ns
                if mono() - next_ns > 20 * period_ns:  # far behind: do not burst to catch up
                    next_ns = mono() + period_ns
            t = publish_one()
            n += 1
            if record is not None:
                record.append(t)

    # warm-up: until the subscriber has an output, then --warmup seconds more
    first = Path(args.first_file)
    t0 = mono()
    warm = paced(t0 + int(30e9), None, stop=first.exists)
    if not first.exists():
        summary["error"] = "the subscriber received nothing within 30 s of warm-up"
        bl.write_json(out, summary)
        return 1
    summary["time_to_first_output_s"] = (mono() - t0) * 1e-9
    warm += paced(mono() + int(args.warmup * 1e9), None)
    summary["warmup_messages"] = warm

    stamps = array("q")
    target = args.pid if args.pid > 0 else "self"  # --pid 0: no node under test
    sys0, node0, self0 = bl.system_sample(), bl.proc_sample(target), bl.proc_sample()
    thr0 = bl.thread_ticks(target)
    w0 = mono()
    n = paced(w0 + int(args.seconds * 1e9), stamps)
    w1 = mono()
    sys1, node1, self1 = bl.system_sample(), bl.proc_sample(target), bl.proc_sample()
    thr1 = bl.thread_ticks(target)
    if args.pid <= 0:
        node0 = node1 = {"alive": False}
        thr0 = thr1 = {}

    import numpy as np

    np.save(out.with_suffix(".npy"), np.frombuffer(stamps, dtype=np.int64))
    summary.update({
        "ok": True, "published": n, "window_start_ns": w0, "window_end_ns": w1,
        "window_s": (w1 - w0) * 1e-9, "achieved_rate": n / ((w1 - w0) * 1e-9),
        "node_before": node0, "node_after": node1,
        "node_cpu_percent": bl.cpu_percent(node0, node1),
        "node_cpu_split_percent": bl.cpu_split_percent(node0, node1),
        "node_threads_cpu_percent": bl.thread_cpu_percent(thr0, thr1, (w1 - w0) * 1e-9),
        "publisher_cpu_percent": bl.cpu_percent(self0, self1),
        "system_before": sys0, "system_after": sys1,
        "machine_busy_percent": bl.machine_busy_percent(sys0, sys1),
        "velocities": with_vel,
    })
    bl.write_json(out, summary)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
