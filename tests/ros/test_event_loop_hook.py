"""The user-traffic hook of vendor/rustdds (PATCHES.md section 4) and the node's use of it
(src/node/hot.rs): a handler run on RustDDS's event-loop thread takes each JointState and
writes its outputs there, without waking another thread.

* biped_bench_relay (JointState in, PointStamped = the first three positions out) relays
  every message correctly both through the hook and through the stock async stream; with
  the hook its main thread is not woken per message, on the stock path it is (which shows
  that the count below can tell the two apart).
* The node publishes correct outputs while its main thread sleeps through the JointStates.

"Woken" is the thread's voluntary context switch count (/proc/PID/task/TID/status): a
thread blocked in epoll or on a futex goes to sleep once per wake-up. A count, not a time.
"""

from __future__ import annotations

import signal
import subprocess

import numpy as np
import pytest

import reference_model as ref
from conftest import require_loopback_netns, spin_until
from node_harness import Inbox, node_binary, stamp_of

TIMEOUT = 15.0
MESSAGES = 300


def main_thread_wakeups(pid: int) -> int:
    with open(f"/proc/{pid}/task/{pid}/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("voluntary_ctxt_switches:"):
                return int(line.split()[1])
    raise AssertionError("no voluntary_ctxt_switches in /proc status")


def positions(k: int) -> list[float]:
    """Different joint angles for each message, all well inside any joint's range."""
    return [0.001 * k, -0.002 * k, 0.0005 * k + 0.1] + [0.05] * (len(ref.JOINT_NAMES) - 3)


def joint_state(k: int):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + k // 1000, (k % 1000) * 1000
    msg.header.frame_id = "hook_test"
    msg.name = list(ref.JOINT_NAMES)
    msg.position = positions(k)
    return msg


def key(k: int) -> tuple[int, int]:
    return 100 + k // 1000, (k % 1000) * 1000


def stream(executor, pub, inbox, topic, first: int, count: int) -> None:
    """Publishes JointStates first..first+count-1 at about 100 Hz, spinning between."""
    sent = iter(range(first, first + count))
    done = [False]

    def publish_next():
        k = next(sent, None)
        if k is None:
            done[0] = True
        else:
            pub.publish(joint_state(k))

    spin_until(executor, lambda: done[0], TIMEOUT + count * 0.05, step=0.005, every=publish_next,
               every_period=0.01)
    # the last outputs in flight
    spin_until(executor, lambda: any(stamp_of(m) == key(first + count - 1) for m in inbox[topic]), 2.0)


@pytest.fixture
def start_relay(tmp_path):
    procs = []

    def start(*args: str) -> subprocess.Popen:
        require_loopback_netns()
        log = open(tmp_path / f"relay{len(procs)}.log", "w", encoding="utf-8")
        p = subprocess.Popen([str(node_binary().parent / "biped_bench_relay"), *args], stdout=log,
                             stderr=subprocess.STDOUT)
        procs.append((p, log))
        return p

    yield start
    for p, log in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        log.close()


@pytest.mark.parametrize("mode", ["hook", "stock"])
def test_relay_relays_every_message_and_only_the_stock_path_wakes_the_main_thread(
        start_relay, probe, executor, mode):
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    relay = start_relay("--ns", f"/relay_{mode}", *(["--hook"] if mode == "hook" else []))
    topic = f"/relay_{mode}/com"
    inbox = Inbox()
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    probe.create_subscription(PointStamped, topic, inbox.callback(topic), qos)
    pub = probe.create_publisher(JointState, f"/relay_{mode}/joint_states", qos)
    # matched both ways: the first output is back
    assert spin_until(executor, lambda: len(inbox[topic]) > 0, TIMEOUT,
                      every=lambda: pub.publish(joint_state(0)), every_period=0.1), "no output from the relay"

    before = main_thread_wakeups(relay.pid)
    stream(executor, pub, inbox, topic, 1, MESSAGES)
    woken = main_thread_wakeups(relay.pid) - before
    assert relay.poll() is None, "the relay exited"

    got = {stamp_of(m): m for m in inbox[topic] if stamp_of(m) != key(0)}
    # a best-effort reader on loopback at 100 Hz: nothing is expected to drop, a little may
    assert len(got) >= 0.95 * MESSAGES, f"{len(got)} of {MESSAGES} relayed"
    for k in range(1, MESSAGES + 1):
        m = got.get(key(k))
        if m is not None:
            assert [m.point.x, m.point.y, m.point.z] == positions(k)[:3], k
            assert m.header.frame_id == "hook_test"
    if mode == "hook":
        assert woken < MESSAGES / 10, f"main thread woken {woken} times for {MESSAGES} JointStates"
    else:
        assert woken > MESSAGES / 2, f"main thread woken only {woken} times for {MESSAGES} JointStates"


def test_node_publishes_correct_outputs_while_its_main_thread_sleeps(start_node, probe, executor):
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    node = start_node()
    inbox = Inbox()
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    probe.create_subscription(PointStamped, "/com", inbox.callback("/com"), qos)
    probe.create_subscription(PointStamped, "/pendulum/pivot", inbox.callback("/pendulum/pivot"), qos)
    pub = probe.create_publisher(JointState, "/joint_states", qos)
    assert spin_until(executor, lambda: inbox["/com"] and inbox["/pendulum/pivot"], TIMEOUT,
                      every=lambda: pub.publish(joint_state(0)), every_period=0.1), node.log()[-2000:]

    before = main_thread_wakeups(node.proc.pid)
    stream(executor, pub, inbox, "/com", 1, MESSAGES)
    woken = main_thread_wakeups(node.proc.pid) - before
    assert node.running(), node.log()[-2000:]

    robot = ref.Robot()
    got = {stamp_of(m): m for m in inbox["/com"] if stamp_of(m) != key(0)}
    assert len(got) >= 0.95 * MESSAGES, f"{len(got)} of {MESSAGES} JointStates gave a /com"
    for k in range(1, MESSAGES + 1, 7):
        m = got.get(key(k))
        if m is not None:
            np.testing.assert_allclose([m.point.x, m.point.y, m.point.z], ref.com(robot, np.array(positions(k))),
                                       rtol=0, atol=1e-9, err_msg=str(k))
    # every topic someone subscribed, not only the first: the cached subscriber counts
    assert len({stamp_of(m) for m in inbox["/pendulum/pivot"]} & set(got)) >= 0.95 * MESSAGES
    assert woken < MESSAGES / 10, f"main thread woken {woken} times for {MESSAGES} JointStates"
    # and the async side still answers
    from biped_dynamics_interfaces.srv import JointTorques

    client = probe.create_client(JointTorques, "/biped_dynamics_node/joint_torques")
    assert spin_until(executor, client.service_is_ready, TIMEOUT)
    future = client.call_async(JointTorques.Request(name=list(ref.JOINT_NAMES), position=positions(3)))
    assert spin_until(executor, future.done, TIMEOUT)
    assert future.result().success, future.result().message
