"""Robustness of biped_dynamics_node on real rclpy (Fast DDS).

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/setup_ros_env.sh
    bash tests/ros/netns.sh python -m pytest -q tests/ros/test_robustness.py

* bad JointStates (NaN, ±inf, wrong array lengths, unknown names only, empty) mixed into
  a ~1 kHz stream: every good message still yields its ``com`` (matched by stamp), no bad
  one yields anything;
* subscribers, publishers and whole participants that come and go (one killed with
  SIGKILL) while the stream runs: the node keeps serving topics and services;
* SIGTERM / SIGINT under load: exit code 0 within 1 s;
* two instances in two namespaces: each answers only its own namespace's joint_states,
  with its own robot's numbers (topics, /tf with frame prefixes, services);
* SIGSTOP / SIGCONT (a terminal's Ctrl-Z and fg, a debugger attaching): the node serves
  again afterwards.

Expected values come from tests/ros/reference_model.py (numpy), never from the Rust
library. The node binary is target/release/biped_dynamics_node (or $BIPED_NODE_BIN).
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO, spin_until
from node_harness import DEFAULT_NAME, Inbox, NodeProcess, stamp_of, xyz

TIMEOUT = 15.0
ATOL = 1e-9
ROBOT = ref.Robot()
SMALL = ref.Robot.from_yaml(REPO / "config" / "small_biped.yaml")
Q = np.array([0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2])
QD = np.array([0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35])


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------

def qos(depth=1000, reliable=True):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT)


def js_publisher(node, topic="/joint_states"):
    from sensor_msgs.msg import JointState

    return node.create_publisher(JointState, topic, qos(depth=10))


def com_subscription(node, inbox: Inbox, topic="/com"):
    from geometry_msgs.msg import PointStamped

    return node.create_subscription(PointStamped, topic, inbox.callback(topic), qos())


def joint_state(q, stamp, qd=None, names=None):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.name = list(names or ref.JOINT_NAMES)
    msg.position = [float(x) for x in q]
    msg.velocity = [float(x) for x in qd] if qd is not None else []
    return msg


def trajectory(k: int) -> np.ndarray:
    """Joint angles of message k of a stream: a smooth, distinct configuration each time."""
    return Q + 0.3 * np.sin(0.01 * k + np.arange(8))


def stamp_of_index(k: int, base_sec: int = 1000) -> tuple[int, int]:
    return base_sec + k // 1000, (k % 1000) * 1_000_000


def bad_message(kind: str, k: int, stamp):
    """A JointState the node must drop."""
    m = joint_state(trajectory(k), stamp, QD)
    if kind == "nan_position":
        m.position[k % 8] = math.nan
    elif kind == "inf_velocity":
        m.velocity[k % 8] = -math.inf
    elif kind == "short_position":
        m.position = m.position[:-1]
    elif kind == "long_velocity":
        m.velocity = [*m.velocity, 0.0]
    elif kind == "no_positions":
        m.position = []
    elif kind == "unknown_names_only":
        m.name = [f"elbow_{i}" for i in range(8)]
    elif kind == "empty":
        m.name, m.position, m.velocity = [], [], []
    else:
        raise ValueError(kind)
    return m


BAD_KINDS = ["nan_position", "inf_velocity", "short_position", "long_velocity", "no_positions",
             "unknown_names_only", "empty"]


def wait_for_com(executor, pub, inbox, topic="/com", stamp=(1, 0), q=Q, names=None) -> bool:
    """Publishes one good JointState until its com comes back (discovery done)."""
    msg = joint_state(q, stamp, names=names)
    return spin_until(executor, lambda: inbox.with_stamp(topic, stamp), TIMEOUT,
                      every=lambda: pub.publish(msg), every_period=0.1)


def stream(executor, pub, seconds: float, rate: float, make, on_tick=None) -> int:
    """Publishes make(k) at ``rate`` for ``seconds`` from this thread, spinning ``executor``
    in between; returns the number published."""
    period = 1.0 / rate
    t0 = time.monotonic()
    k = 0
    while True:
        now = time.monotonic()
        if now - t0 >= seconds:
            return k
        due = t0 + k * period
        if now >= due:
            msg = make(k)
            if msg is not None:
                pub.publish(msg)
            k += 1
            if on_tick is not None:
                on_tick(k)
            # drain what has arrived without sleeping past the next deadline
            executor.spin_once(timeout_sec=0)
        else:
            executor.spin_once(timeout_sec=min(due - now, 0.005))


class BackgroundStream(threading.Thread):
    """Publishes good JointStates at ``rate`` from its own thread (no executor needed)."""

    def __init__(self, pub, rate: float, base_sec: int):
        super().__init__(daemon=True)
        self.pub, self.period, self.base_sec = pub, 1.0 / rate, base_sec
        self.sent: list[tuple[int, int]] = []
        self.halt = threading.Event()

    def run(self) -> None:
        t0 = time.monotonic()
        k = 0
        while not self.halt.is_set():
            stamp = stamp_of_index(k, self.base_sec)
            self.pub.publish(joint_state(trajectory(k), stamp, QD))
            self.sent.append(stamp)
            k += 1
            delay = t0 + k * self.period - time.monotonic()
            if delay > 0:
                self.halt.wait(delay)

    def stop(self) -> None:
        self.halt.set()
        self.join(5)


def com_count_in(inbox, topic, base_sec) -> int:
    return sum(1 for m in inbox[topic] if stamp_of(m)[0] >= base_sec)


# --------------------------------------------------------------------------------------
# bad messages in a 1 kHz stream
# --------------------------------------------------------------------------------------

def test_bad_joint_states_in_a_1khz_stream(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import PendulumForces

    node = start_node()
    inbox = Inbox()
    com_subscription(probe, inbox)
    pub = js_publisher(probe)
    assert wait_for_com(executor, pub, inbox), "no com for a first good JointState"

    good: dict[tuple[int, int], int] = {}
    bad: dict[tuple[int, int], str] = {}

    def make(k):
        stamp = stamp_of_index(k)
        if k % 5 == 4:  # one in five is bad, every kind in turn
            kind = BAD_KINDS[(k // 5) % len(BAD_KINDS)]
            bad[stamp] = kind
            return bad_message(kind, k, stamp)
        good[stamp] = k
        return joint_state(trajectory(k), stamp, QD if k % 2 else None)

    t0 = time.monotonic()
    n = stream(executor, pub, 3.0, 1000.0, make)
    elapsed = time.monotonic() - t0
    assert n > 2000, f"the test could only publish {n} JointStates in {elapsed:.1f} s"

    def received_good():
        return {stamp_of(m) for m in inbox["/com"]} & good.keys()

    spin_until(executor, lambda: len(received_good()) == len(good), 3.0)
    got = received_good()
    # Reliable publisher, best-effort reader on the same host: all are expected; DDS may
    # still drop a few best-effort samples under load.
    assert len(got) >= 0.99 * len(good), f"com for only {len(got)} of {len(good)} good JointStates"
    from_bad = [(s, bad[s]) for s in (stamp_of(m) for m in inbox["/com"]) if s in bad]
    assert not from_bad, f"bad JointStates produced com: {from_bad[:10]}"
    # every com holds the reference CoM of its own JointState
    for m in inbox["/com"]:
        s = stamp_of(m)
        if s in good:
            np.testing.assert_allclose(xyz(m.point), ref.com(ROBOT, trajectory(good[s])), rtol=0, atol=ATOL)
    assert node.running()

    # still serving: a service call and a fresh JointState
    client = probe.create_client(PendulumForces, f"/{DEFAULT_NAME}/pendulum_forces")
    assert spin_until(executor, client.service_is_ready, TIMEOUT)
    future = client.call_async(PendulumForces.Request(q=[0.0, 0.0, 0.2, 0.1, 3.0]))
    assert spin_until(executor, future.done, TIMEOUT) and future.result().success
    assert wait_for_com(executor, pub, inbox, stamp=(5000, 1))
    dropped = [line for line in node.log().splitlines() if "dropped a JointState" in line]
    assert dropped, "the node logged no warning about the dropped JointStates"


# --------------------------------------------------------------------------------------
# endpoints and participants that come and go
# --------------------------------------------------------------------------------------

PUBLISH_AND_DIE = r"""
import sys, time, rclpy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node("doomed_publisher")
pub = node.create_publisher(JointState, "/joint_states", 10)
msg = JointState()
msg.name = sys.argv[1].split(",")
msg.position = [0.1] * 8
k = 0
print("ready", flush=True)
while True:
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7000, k
    pub.publish(msg)
    k += 1
    time.sleep(0.002)
"""


def test_endpoints_and_participants_come_and_go(start_node, probe, executor):
    import rclpy
    from biped_dynamics_interfaces.srv import JointTorques
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    node = start_node()
    inbox = Inbox()
    com_subscription(probe, inbox)
    pub = js_publisher(probe)
    assert wait_for_com(executor, pub, inbox)
    main_stream = BackgroundStream(pub, 500.0, base_sec=2000)
    main_stream.start()
    try:
        for cycle in range(4):
            # a subscriber of the same participant comes and goes
            extra = Inbox()
            sub = com_subscription(probe, extra)
            assert spin_until(executor, lambda: com_count_in(extra, "/com", 2000) >= 5, TIMEOUT), \
                f"cycle {cycle}: a new subscriber got no com"
            probe.destroy_subscription(sub)

            # a second publisher of the same participant, with its own stamps
            pub2 = js_publisher(probe)
            s2 = (3000 + cycle, 0)
            assert wait_for_com(executor, pub2, inbox, stamp=s2), f"cycle {cycle}: no com for a second publisher"
            probe.destroy_publisher(pub2)

            # a whole participant comes, publishes and subscribes, and goes
            ctx = Context()
            rclpy.init(context=ctx)
            try:
                other = Node(f"visitor_{cycle}", context=ctx)
                ex2 = SingleThreadedExecutor(context=ctx)
                ex2.add_node(other)
                theirs = Inbox()
                com_subscription(other, theirs)
                pub3 = js_publisher(other)
                s3 = (4000 + cycle, 0)
                msg = joint_state(Q, s3)

                def both_spun():
                    executor.spin_once(timeout_sec=0)
                    return bool(theirs.with_stamp("/com", s3))

                assert spin_until(ex2, both_spun, TIMEOUT, every=lambda: pub3.publish(msg), every_period=0.1), \
                    f"cycle {cycle}: a new participant got no com for its own JointState"
                ex2.shutdown(timeout_sec=1.0)
                other.destroy_node()
            finally:
                ctx.try_shutdown()
            assert node.running()

        # a participant that dies without saying goodbye (SIGKILL): its lease just expires
        doomed = subprocess.Popen([sys.executable, "-c", PUBLISH_AND_DIE, ",".join(ref.JOINT_NAMES)],
                                  stdout=subprocess.PIPE, text=True)
        try:
            assert doomed.stdout.readline().strip() == "ready"
            assert spin_until(executor, lambda: any(stamp_of(m)[0] == 7000 for m in inbox["/com"]), TIMEOUT), \
                "no com for the doomed publisher's JointStates"
        finally:
            doomed.kill()
            doomed.wait()

        # the stream is still served, and so are the services
        before = com_count_in(inbox, "/com", 2000)
        assert spin_until(executor, lambda: com_count_in(inbox, "/com", 2000) >= before + 200, TIMEOUT), \
            "the main stream's com stopped after the churn"
        client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
        assert spin_until(executor, client.service_is_ready, TIMEOUT)
        req = JointTorques.Request(name=list(ref.JOINT_NAMES), position=Q.tolist(), velocity=QD.tolist())
        future = client.call_async(req)
        assert spin_until(executor, future.done, TIMEOUT)
        resp = future.result()
        assert resp.success, resp.message
        np.testing.assert_allclose(resp.effort, ref.rnea(ROBOT, Q, QD, np.zeros(8)), rtol=0, atol=1e-8)
    finally:
        main_stream.stop()
    sent = set(main_stream.sent)

    def got():
        return {stamp_of(m) for m in inbox["/com"]} & sent

    spin_until(executor, lambda: len(got()) == len(sent), 3.0)  # the last ones may be in flight
    missing = sorted(sent - got())
    print(f"main stream: {len(sent)} sent, {len(missing)} without com")
    # best-effort input: a few may drop while participants come and go, no more than 2 %
    assert len(missing) <= 0.02 * len(sent), \
        f"no com for {len(missing)} of {len(sent)} JointStates of the main stream: {missing[:20]}"
    assert node.running()


# --------------------------------------------------------------------------------------
# shutdown under load
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_under_load_exits_cleanly_within_1s(start_node, probe, executor, sig):
    from biped_dynamics_interfaces.srv import JointTorques

    node = start_node()
    inbox = Inbox()
    com_subscription(probe, inbox)
    pub = js_publisher(probe)
    assert wait_for_com(executor, pub, inbox)
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    assert spin_until(executor, client.service_is_ready, TIMEOUT)
    load = BackgroundStream(pub, 1000.0, base_sec=2000)
    load.start()
    try:
        assert spin_until(executor, lambda: com_count_in(inbox, "/com", 2000) >= 500, TIMEOUT), \
            "the node is not serving the 1 kHz stream"
        # requests in flight too
        req = JointTorques.Request(name=list(ref.JOINT_NAMES), position=Q.tolist())
        futures = [client.call_async(req) for _ in range(20)]
        executor.spin_once(timeout_sec=0)
        code, seconds = node.stop(sig, timeout=5.0)
    finally:
        load.stop()
    for f in futures:
        if not f.done():
            client.remove_pending_request(f)
    assert code == 0, f"exit code {code} after {signal.Signals(sig).name}"
    assert seconds < 1.0, f"the node took {seconds:.2f} s to exit after {signal.Signals(sig).name}"
    assert "shutting down" in node.log()


# --------------------------------------------------------------------------------------
# two instances
# --------------------------------------------------------------------------------------

def test_two_instances_in_two_namespaces_do_not_interfere(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import JointTorques, PendulumForces
    from tf2_msgs.msg import TFMessage

    start_node("-r", "__ns:=/robot_a", "-p", "frame_prefix:=robot_a/")
    start_node("-r", "__ns:=/robot_b", "-p", f"config_file:={REPO / 'config' / 'small_biped.yaml'}",
               "-p", "frame_prefix:=robot_b/")
    inbox = Inbox()
    com_subscription(probe, inbox, "/robot_a/com")
    com_subscription(probe, inbox, "/robot_b/com")
    probe.create_subscription(TFMessage, "/tf", inbox.callback("/tf"), qos())
    pub_a = js_publisher(probe, "/robot_a/joint_states")
    pub_b = js_publisher(probe, "/robot_b/joint_states")
    assert wait_for_com(executor, pub_a, inbox, "/robot_a/com", (1, 0))
    assert wait_for_com(executor, pub_b, inbox, "/robot_b/com", (1, 1), names=SMALL.joint_names)

    qa = {}
    qb = {}

    def both(k):
        # robot a on even ticks, robot b on odd ones, distinct stamps and angles
        if k % 2 == 0:
            s = (100 + k // 1000, k % 1000 * 1000)
            qa[s] = trajectory(k)
            pub_a.publish(joint_state(qa[s], s, QD))
        else:
            s = (200 + k // 1000, k % 1000 * 1000)
            qb[s] = -0.5 * trajectory(k)
            pub_b.publish(joint_state(qb[s], s, QD, names=SMALL.joint_names))
        return None

    stream(executor, pub_a, 1.5, 400.0, both)
    got_a = lambda: {stamp_of(m) for m in inbox["/robot_a/com"]} & qa.keys()  # noqa: E731
    got_b = lambda: {stamp_of(m) for m in inbox["/robot_b/com"]} & qb.keys()  # noqa: E731
    spin_until(executor, lambda: len(got_a()) == len(qa) and len(got_b()) == len(qb), 3.0)
    assert len(got_a()) >= 0.99 * len(qa) and len(got_b()) >= 0.99 * len(qb), \
        (len(got_a()), len(qa), len(got_b()), len(qb))
    for topic, mine, theirs, robot in [("/robot_a/com", qa, qb, ROBOT), ("/robot_b/com", qb, qa, SMALL)]:
        for m in inbox[topic]:
            s = stamp_of(m)
            assert s not in theirs, f"{topic} answered the other namespace's JointState {s}"
            if s in mine:
                np.testing.assert_allclose(xyz(m.point), ref.com(robot, mine[s]), rtol=0, atol=ATOL)
        assert {m.header.frame_id for m in inbox[topic]} == {topic.split("/")[1] + "/pelvis"}
    # /tf is shared (absolute): each instance's transforms carry its own prefix and stamps
    for msg in inbox["/tf"]:
        prefixes = {t.child_frame_id.split("/")[0] for t in msg.transforms}
        assert len(prefixes) == 1, prefixes
        s = stamp_of(msg)
        assert (prefixes == {"robot_a"}) == (s in qa or s == (1, 0)), (prefixes, s)

    # services: each instance answers from its own state and robot
    last_a = max(got_a())
    last_b = max(got_b())
    for ns, robot, q_last in [("/robot_a", ROBOT, qa[last_a]), ("/robot_b", SMALL, qb[last_b])]:
        pf = probe.create_client(PendulumForces, f"{ns}/{DEFAULT_NAME}/pendulum_forces")
        jt = probe.create_client(JointTorques, f"{ns}/{DEFAULT_NAME}/joint_torques")
        assert spin_until(executor, lambda: pf.service_is_ready() and jt.service_is_ready(), TIMEOUT)
        fut = pf.call_async(PendulumForces.Request(use_current_state=True))
        assert spin_until(executor, fut.done, TIMEOUT)
        resp = fut.result()
        assert resp.success, resp.message
        np.testing.assert_allclose(resp.q_used, ref.pendulum_state(robot, q_last)["coords"], rtol=0, atol=ATOL)
        fut = jt.call_async(JointTorques.Request(use_current_state=True))
        assert spin_until(executor, fut.done, TIMEOUT)
        resp = fut.result()
        assert resp.success, resp.message
        assert list(resp.name) == robot.joint_names
        np.testing.assert_allclose(resp.effort, ref.rnea(robot, q_last, QD, np.zeros(8)), rtol=0, atol=1e-8)


# --------------------------------------------------------------------------------------
# stopped and continued
# --------------------------------------------------------------------------------------

def test_node_serves_again_after_sigstop_sigcont(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import PendulumForces

    node = start_node()
    inbox = Inbox()
    com_subscription(probe, inbox)
    pub = js_publisher(probe)
    assert wait_for_com(executor, pub, inbox)
    load = BackgroundStream(pub, 200.0, base_sec=2000)
    load.start()
    try:
        assert spin_until(executor, lambda: com_count_in(inbox, "/com", 2000) >= 50, TIMEOUT)
        node.proc.send_signal(signal.SIGSTOP)
        spin_until(executor, lambda: False, 0.3)
        node.proc.send_signal(signal.SIGCONT)
        spin_until(executor, lambda: False, 0.3)
        before = com_count_in(inbox, "/com", 2000)
        resumed = spin_until(executor, lambda: com_count_in(inbox, "/com", 2000) >= before + 100, 5.0)
    finally:
        load.stop()
    assert node.running()
    assert resumed, (f"no com after SIGSTOP/SIGCONT ({com_count_in(inbox, '/com', 2000) - before} in 5 s, "
                     "200 JointStates/s sent)")
    client = probe.create_client(PendulumForces, f"/{DEFAULT_NAME}/pendulum_forces")
    assert spin_until(executor, client.service_is_ready, TIMEOUT)
    future = client.call_async(PendulumForces.Request(q=[0.0, 0.0, 0.2, 0.1, 3.0]))
    assert spin_until(executor, future.done, 5.0), "no service response after SIGSTOP/SIGCONT"
    assert future.result().success


def test_node_never_stays_deaf_after_sigstop_sigcont(start_node, probe, executor):
    """The watchdog's contract, whatever stops RustDDS's threads: the node must not linger
    deaf and mute: it serves again, or it exits non-zero with an error saying why, so that a
    supervisor (systemd, launch's respawn) restarts it."""
    node = start_node()
    inbox = Inbox()
    com_subscription(probe, inbox)
    pub = js_publisher(probe)
    assert wait_for_com(executor, pub, inbox)
    node.proc.send_signal(signal.SIGSTOP)
    spin_until(executor, lambda: False, 0.3)
    node.proc.send_signal(signal.SIGCONT)
    load = BackgroundStream(pub, 200.0, base_sec=3000)
    load.start()
    try:
        before = com_count_in(inbox, "/com", 3000)
        outcome = spin_until(executor, lambda: (not node.running()) or com_count_in(inbox, "/com", 3000) >= before + 100, 5.0)
    finally:
        load.stop()
    assert outcome, "after SIGSTOP/SIGCONT the node neither serves nor exits"
    if not node.running():
        assert node.proc.returncode != 0
        assert "DDS" in node.log() and "thread has stopped" in node.log(), node.log()[-2000:]


# --------------------------------------------------------------------------------------
# huge samples
# --------------------------------------------------------------------------------------

MAX_SAMPLE_BYTES = 1 << 20  # src/node/input.rs


def vm_rss_kib(pid: int) -> int:
    with open(f"/proc/{pid}/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError(f"no VmRSS for pid {pid}")


def test_huge_joint_states_are_refused_unread_and_memory_stays_at_baseline(start_node, probe, executor):
    from sensor_msgs.msg import JointState

    node = start_node()
    inbox = Inbox()
    com_subscription(probe, inbox)
    pub = js_publisher(probe)
    assert wait_for_com(executor, pub, inbox), "no com for a first good JointState"
    # Steady state first: buffers that any stream of good input allocates are baseline.
    stream(executor, pub, 1.0, 500.0, lambda k: joint_state(trajectory(k), stamp_of_index(k, 10), QD))
    spin_until(executor, lambda: False, 1.0)
    baseline = vm_rss_kib(node.proc.pid)

    # 10⁶ names: 18 MB of names and 8 MB of positions, 28 MB serialized.
    n_names = 1_000_000
    huge = JointState()
    huge.name = [f"joint_{i:07d}" for i in range(n_names)]
    huge.position = [0.0] * n_names
    sent = 30
    between = {}
    for k in range(sent):
        huge.header.stamp.sec = 20_000 + k
        pub.publish(huge)
        stamp = (30_000 + k, 0)
        between[stamp] = trajectory(k)
        pub.publish(joint_state(between[stamp], stamp, QD))
        executor.spin_once(timeout_sec=0.01)
    spin_until(executor, lambda: False, 3.0)
    after = vm_rss_kib(node.proc.pid)
    print(f"VmRSS: baseline {baseline} KiB, after {sent} samples of {n_names} names {after} KiB")

    # Without a limit each huge sample left its ~28 MB reassembly buffer or cache entry
    # behind (+550 MB here); refused on the first fragment, nothing sample-sized is ever
    # allocated.
    assert after <= baseline + 48 * 1024, f"VmRSS grew from {baseline} to {after} KiB"
    lines = [line for line in node.log().splitlines() if f"maximum of {MAX_SAMPLE_BYTES} bytes" in line]
    assert lines, "no line about the refused samples:\n" + node.log()[-3000:]
    for line in lines:
        assert line.startswith("[WARN]") and "on /joint_states" in line and "28000036 bytes" in line, line
    # Throttled: each line counts the refusals it stands for, never more than were sent.
    suppressed = sum(int(line.rsplit("(", 1)[1].split()[0]) if "suppressed" in line else 0 for line in lines)
    assert len(lines) + suppressed <= sent, lines
    assert len(lines) < sent / 2, f"{len(lines)} lines for {sent} samples: not throttled"
    assert "could not read a JointState" not in node.log()

    # Good input between the huge samples and after them is still served, and right.
    served = [s for s in between if inbox.with_stamp("/com", s)]
    assert served, "no com for any of the good JointStates between the huge ones"
    for s in served:
        np.testing.assert_allclose(xyz(inbox.with_stamp("/com", s)[-1].point), ref.com(ROBOT, between[s]),
                                   rtol=0, atol=ATOL)
    q_after = trajectory(12345)
    assert wait_for_com(executor, pub, inbox, stamp=(40_000, 0), q=q_after)
    np.testing.assert_allclose(xyz(inbox.with_stamp("/com", (40_000, 0))[-1].point), ref.com(ROBOT, q_after),
                               rtol=0, atol=ATOL)
    assert node.running()


# --------------------------------------------------------------------------------------
# restarts under load
# --------------------------------------------------------------------------------------

def test_long_lived_subscriber_gets_com_from_each_instance_after_kill_9_restarts(start_node, probe, executor):
    """The issue saw a long-lived /com subscriber get nothing for 38 s or more from the
    instance after the third kill -9 restart under load. Not reproduced here (48 restarts:
    first /com 0.1-1.3 s after start); this keeps the scenario: 1 kHz input, kill -9,
    immediate restart, five instances, the same subscriber throughout."""
    inbox = Inbox()
    com_subscription(probe, inbox)
    pub = js_publisher(probe)
    base_sec = 6000
    bg = BackgroundStream(pub, 1000.0, base_sec=base_sec)
    bg.start()
    try:
        for instance in range(5):
            node = start_node()
            # Every JointState sent from now on reaches only this instance: the previous
            # one is dead, so a com stamped after it is this instance's.
            first_new = len(bg.sent)

            def from_this_instance():
                sent_after = set(bg.sent[first_new:])
                return any(stamp_of(m) in sent_after for m in inbox["/com"][-2000:])

            # 30 s: a generous bound that fails only on a stall like the issue's.
            assert spin_until(executor, from_this_instance, 30.0), \
                f"instance {instance}: no /com for its input within 30 s\n{node.log()[-2000:]}"
            spin_until(executor, lambda: False, 0.5)
            node.proc.kill()
            node.wait_exit(5.0)
    finally:
        bg.stop()
    # the coms are right: each one's stamp names the trajectory index it came from
    sent_index = {s: k for k, s in enumerate(bg.sent)}
    checked = 0
    for m in inbox["/com"]:
        k = sent_index.get(stamp_of(m))
        if k is not None:
            np.testing.assert_allclose(xyz(m.point), ref.com(ROBOT, trajectory(k)), rtol=0, atol=ATOL)
            checked += 1
    assert checked > 1000, checked
