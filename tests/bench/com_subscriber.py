"""The benchmark's probe: an rclpy subscriber of the CoM output (its own process).

    com_subscriber.py --topic /ns/com --ready READY --first-file FIRST --out OUT

Reliable, keep last 1000 (so that the probe's own history never overwrites a sample).
It takes the messages serialized (``raw=True``) and reads header.stamp straight out of
the CDR bytes, so that its per-message cost is as small as rclpy allows and the same for
every target; it records (stamp, CLOCK_MONOTONIC at receipt) of every message. It keeps
a sample of the raw messages and, after the run, deserializes them and checks their CoM
against tests/ros/reference_model.py at the joint angles of their stamp.

Creates READY once a writer of the topic is matched (at once with --type joint_state), FIRST on the first message; runs
until SIGINT/SIGTERM, then writes OUT.npz (stamps, receipt times) and OUT.json.
"""

from __future__ import annotations

import argparse
import struct
import sys
import time
from array import array
from pathlib import Path

import numpy as np

import benchlib as bl


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--topic", required=True)
    ap.add_argument("--ready", required=True)
    ap.add_argument("--first-file", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--check-every", type=int, default=500)
    ap.add_argument("--type", choices=["point", "relay", "joint_state"], default="point",
                    help="point: geometry_msgs/PointStamped (a node's com); joint_state: "
                         "sensor_msgs/JointState (the publisher's own topic, no node in between)")
    args = ap.parse_args()
    bl.require_netns()

    import rclpy
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message

    stop = bl.Stop()
    node = rclpy.create_node("bench_com_sub")
    stamps = array("q")
    recv = array("q")
    samples: list[bytes] = []
    first = Path(args.first_file)
    mono = time.monotonic_ns
    unpack = struct.Struct("<iI").unpack_from
    every = max(1, args.check_every)
    bad_header = 0

    def on_msg(data: bytes) -> None:
        nonlocal bad_header
        t = mono()
        if data[1] != 1:  # CDR_LE / PL_CDR_LE encapsulation expected
            bad_header += 1
            return
        sec, nsec = unpack(data, 4)
        stamps.append(sec * 1_000_000_000 + nsec)
        recv.append(t)
        n = len(stamps)
        if n == 1:
            bl.touch(first)
        if n <= 20 or n % every == 0:
            samples.append(bytes(data))

    qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    msg_type = JointState if args.type == "joint_state" else PointStamped
    sub = node.create_subscription(msg_type, args.topic, on_msg, qos, raw=True)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    # a JointState probe (no node in between) cannot wait for its writer: the publisher
    # starts after READY
    ready = args.type == "joint_state"
    if ready:
        bl.touch(args.ready)
    self0 = bl.proc_sample()
    while not stop:
        if not ready and sub.get_publisher_count() >= 1:
            bl.touch(args.ready)
            ready = True
        ex.spin_once(timeout_sec=0.05)
    self1 = bl.proc_sample()

    # value check of the sampled messages, after the run
    robot = ref_robot()
    max_err = 0.0
    frames = set()
    for data in samples:
        m = deserialize_message(data, msg_type)
        s = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        if args.type == "relay":  # biped_bench_relay: the first three positions
            expected = bl.joint_angles(s)[:3]
            got = np.array([m.point.x, m.point.y, m.point.z])
        elif msg_type is PointStamped:
            expected = bl.ref.com(robot, bl.joint_angles(s))
            got = np.array([m.point.x, m.point.y, m.point.z])
        else:
            expected, got = bl.joint_angles(s), np.array(m.position)
        err = float(np.max(np.abs(got - expected)))
        max_err = max(max_err, err)
        frames.add(m.header.frame_id)
    out = Path(args.out)
    np.savez(out.with_suffix(".npz"), stamps=np.frombuffer(stamps, dtype=np.int64),
             recv=np.frombuffer(recv, dtype=np.int64))
    bl.write_json(out.with_suffix(".json"), {
        "received": len(stamps), "checked": len(samples), "max_abs_error": max_err,
        "frame_ids": sorted(frames), "bad_encapsulation": bad_header,
        "subscriber_cpu_percent": bl.cpu_percent(self0, self1)})
    ex.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def ref_robot():
    return bl.ref.Robot()


if __name__ == "__main__":
    sys.exit(main())
