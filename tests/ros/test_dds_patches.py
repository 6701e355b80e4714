"""The node against real rclpy (Fast DDS) where stock rustdds 0.15.1 failed; each test
fails with the unpatched crate and passes with vendor/rustdds (see its PATCHES.md).

* Service replies larger than one UDP datagram (~64 KiB) reach the rclpy client, and the
  same client's next call still works.
* Stopped and continued (SIGSTOP/SIGCONT: Ctrl-Z and fg, a debugger attaching) again and
  again, the node keeps serving topics and services without a restart.
* A reliable subscriber to a stream does not answer every few samples with an ACKNACK;
  one killed or stopped costs only itself (KEEP_LAST writers never wait for it).

The node binary is target/release/biped_dynamics_node (or $BIPED_NODE_BIN).
"""

from __future__ import annotations

import signal
import socket
import threading
import time

import pytest

import reference_model as ref
from conftest import spin_until
from node_harness import DEFAULT_NAME, Inbox, stamp_of

TIMEOUT = 15.0


def call(executor, client, request, timeout=TIMEOUT):
    assert spin_until(executor, client.service_is_ready, TIMEOUT), f"service {client.srv_name} never appeared"
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout), f"no response from {client.srv_name}"
    return future.result()


def valid_torques_request():
    from biped_dynamics_interfaces.srv import JointTorques

    return JointTorques.Request(name=list(ref.JOINT_NAMES), position=[0.1] * 8)


# 70_001 and 300_003: a sample size that is not a multiple of 4 (an unaligned last fragment)
@pytest.mark.parametrize("name_bytes", [70_000, 70_001, 300_003])
def test_large_service_reply_arrives_and_the_client_keeps_working(start_node, probe, executor, name_bytes):
    from biped_dynamics_interfaces.srv import JointTorques

    start_node()
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    assert call(executor, client, valid_torques_request()).success
    huge = "j" * name_bytes
    resp = call(executor, client, JointTorques.Request(name=[huge, *ref.JOINT_NAMES[1:]], position=[0.1] * 8))
    assert not resp.success
    assert "unknown joint name" in resp.message, resp.message[:200]
    for _ in range(3):
        resp = call(executor, client, valid_torques_request())
        assert resp.success, resp.message[:200]
        assert list(resp.name) == list(ref.JOINT_NAMES)


def test_get_parameters_with_2000_names_gets_a_reply(start_node, probe, executor):
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters

    start_node()
    client = probe.create_client(GetParameters, f"/{DEFAULT_NAME}/get_parameters")
    names = [f"no_such_parameter_{i:05d}_{'x' * 40}" for i in range(2000)] + ["pivot"]
    resp = call(executor, client, GetParameters.Request(names=names))
    assert len(resp.values) == len(names)
    assert all(v.type == ParameterType.PARAMETER_NOT_SET for v in resp.values[:-1])
    assert resp.values[-1].string_value == "foot_centre"
    resp = call(executor, client, GetParameters.Request(names=["pivot"]))
    assert [v.string_value for v in resp.values] == ["foot_centre"]


def joint_state(stamp):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.name = list(ref.JOINT_NAMES)
    msg.position = [0.1] * len(ref.JOINT_NAMES)
    return msg


def test_repeated_sigstop_sigcont_while_serving(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import JointTorques
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    node = start_node()
    inbox = Inbox()
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    probe.create_subscription(PointStamped, "/com", inbox.callback("/com"), qos)
    pub = probe.create_publisher(JointState, "/joint_states", qos)
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    counter = iter(range(10**6))

    def com_from(sec):
        return any(stamp_of(m)[0] == sec for m in inbox["/com"])

    def publish(sec):
        pub.publish(joint_state((sec, next(counter))))

    assert spin_until(executor, lambda: com_from(1), TIMEOUT, every=lambda: publish(1), every_period=0.05)
    for cycle in range(2, 8):
        node.proc.send_signal(signal.SIGSTOP)
        spin_until(executor, lambda: False, 0.2, every=lambda: publish(cycle), every_period=0.02)
        node.proc.send_signal(signal.SIGCONT)
        assert spin_until(executor, lambda: com_from(cycle), TIMEOUT, every=lambda: publish(cycle),
                          every_period=0.05), f"no /com after SIGSTOP/SIGCONT number {cycle - 1}"
        assert node.running(), node.log()[-2000:]
    huge = call(executor, client, JointTorques.Request(name=["k" * 70_000, *ref.JOINT_NAMES[1:]], position=[0.1] * 8))
    assert not huge.success
    assert call(executor, client, valid_torques_request()).success
    assert node.running()
    assert "thread has stopped" not in node.log()


class AckNackCounter(threading.Thread):
    """Counts the RTPS ACKNACK submessages on lo that acknowledge a user-data writer
    (entity kind 0x02 or 0x03, RTPS 2.5 9.3.1.2; discovery writers are 0xc2/0xc3), read
    from a packet socket: the wire itself, not anything the node or rclpy reports."""

    ACKNACK = 0x06

    def __init__(self):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(0x0003))
        self.sock.bind(("lo", 0))
        self.sock.settimeout(0.1)
        self.halt = threading.Event()
        self.counting = threading.Event()
        self.acknacks = 0
        # per reader: (the sender's GUID prefix, the readerId)
        self.by_reader: dict[tuple[bytes, bytes], int] = {}

    def run(self) -> None:
        while not self.halt.is_set():
            try:
                frame, (_, _, pkttype, _, _) = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            # lo hands a packet socket each datagram twice: as sent and as received.
            if pkttype == socket.PACKET_OUTGOING or not self.counting.is_set():
                continue
            for reader in self.user_acknacks(frame):
                self.acknacks += 1
                self.by_reader[reader] = self.by_reader.get(reader, 0) + 1

    @classmethod
    def user_acknacks(cls, frame: bytes) -> list[tuple[bytes, bytes]]:
        """The readers (GUID prefix, readerId) of the frame's ACKNACKs to user writers."""
        ip = frame[14:]  # Ethernet header (lo has an all-zero one)
        if len(ip) < 28 or ip[0] >> 4 != 4 or ip[9] != 17:
            return []
        rtps = ip[(ip[0] & 0x0F) * 4 + 8:]
        if rtps[:4] != b"RTPS":
            return []
        pos, readers = 20, []
        while pos + 4 <= len(rtps):
            sub_id, flags = rtps[pos], rtps[pos + 1]
            length = int.from_bytes(rtps[pos + 2:pos + 4], "little" if flags & 1 else "big")
            body = rtps[pos + 4:pos + 4 + length]
            # ACKNACK: readerId (4 octets), writerId (4 octets; its last octet is the kind), ...
            if sub_id == cls.ACKNACK and len(body) >= 8 and body[7] in (0x02, 0x03):
                readers.append((rtps[8:20], body[:4]))
            if length == 0:  # the last submessage runs to the end of the datagram
                break
            pos += 4 + length
        return readers

    def stop(self) -> None:
        self.halt.set()
        self.join(5)
        self.sock.close()


def test_a_reliable_subscriber_does_not_acknowledge_every_few_samples(start_node, probe, executor):
    """Every sample's piggybacked HEARTBEAT was non-final, so Fast DDS answered one every
    5 ms (its heartbeat-response delay) with an ACKNACK: a datagram and a wake-up for the
    node. Final piggybacked heartbeats (patch 6), non-final only from a periodic heartbeat
    until every reader has acknowledged what it announced, still collect acknowledgements
    ten times a second; a reader that
    misses a sample still asks for it. Two subscribers: one's answer must not end the
    writer's request to the other. Every sample still arrives, in order."""
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    start_node()
    inbox = Inbox()
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    probe.create_subscription(PointStamped, "/com", inbox.callback("/com"), qos)
    probe.create_subscription(PointStamped, "/com", inbox.callback("/com second"), qos)
    pub = probe.create_publisher(JointState, "/joint_states", qos)
    assert spin_until(executor, lambda: inbox["/com"] and inbox["/com second"], TIMEOUT,
                      every=lambda: pub.publish(joint_state((1, 0))), every_period=0.05), "no /com"
    spin_until(executor, lambda: False, 1.0)
    counter = AckNackCounter()
    counter.start()
    try:
        counter.counting.set()
        n, rate = 600, 200.0
        t0 = time.monotonic()
        for k in range(n):
            pub.publish(joint_state((2, k)))
            while (left := t0 + (k + 1) / rate - time.monotonic()) > 0:
                executor.spin_once(timeout_sec=left)
        def count(topic):
            return sum(1 for m in inbox[topic] if stamp_of(m)[0] == 2)

        assert spin_until(executor, lambda: count("/com") >= n and count("/com second") >= n, TIMEOUT)
        counter.counting.clear()
    finally:
        counter.stop()
    for topic in ("/com", "/com second"):
        got = [stamp_of(m)[1] for m in inbox[topic] if stamp_of(m)[0] == 2]
        assert got == list(range(n)), f"reliable {topic} lost or reordered samples"
    seconds = time.monotonic() - t0
    counts = sorted(counter.by_reader.values())
    print(f"{counter.acknacks} ACKNACKs for user writers over {n} samples in {seconds:.1f} s, per reader {counts}")
    # Before: about one per two samples at 200 Hz for each reader (one per 5 ms, Fast
    # DDS's response delay). After: one per periodic heartbeat, 10 a second while a
    # reader is behind (100 ms). At least a few from each: without them the writer
    # never learns what that reader received.
    assert len(counts) >= 2, counter.by_reader
    assert counts[-2] >= 2 * seconds, f"a subscriber acknowledged only {counts[-2]} times in {seconds:.1f} s"
    assert counter.acknacks <= 2 * (15 * seconds + 10), f"{counter.acknacks} ACKNACKs for {n} samples"


# A reliable /com subscriber in its own process: it writes every stamp it got to OUT at
# SIGTERM, and READY once it matches the node's writer.
STAMP_RECORDER = r"""
import signal, sys, time
import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
out, ready = sys.argv[1], sys.argv[2]
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node("stamp_recorder")
got = []
sub = node.create_subscription(PointStamped, "/com", lambda m: got.append((m.header.stamp.sec, m.header.stamp.nanosec)),
                               QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE))
stop = []
signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
while not stop:
    if sub.get_publisher_count() and ready:
        open(ready, "w").close()
        ready = ""
    rclpy.spin_once(node, timeout_sec=0.05)
with open(out, "w") as f:
    f.write("\n".join(f"{s} {n}" for s, n in got))
"""


def udp_receive_buffer_errors() -> int:
    """This network namespace's count of datagrams dropped for a full socket buffer."""
    lines = [line.split() for line in open("/proc/net/snmp") if line.startswith("Udp:")]
    return int(lines[1][lines[0].index("RcvbufErrors")])


def rss_kib(pid: int) -> int:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError(f"no VmRSS for {pid}")


# A reliable subscriber of /com, /link_poses and /markers in its own process, to be killed.
VICTIM = r"""
import sys
import rclpy
from geometry_msgs.msg import PointStamped, PoseArray
from rclpy.qos import QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray
rclpy.init()
node = rclpy.create_node("victim")
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
subs = [node.create_subscription(t, n, lambda m: None, qos)
        for t, n in ((PointStamped, "/com"), (PoseArray, "/link_poses"), (MarkerArray, "/markers"))]
ready = sys.argv[1]
while True:
    if ready and all(s.get_publisher_count() for s in subs):
        open(ready, "w").close()
        ready = ""
    rclpy.spin_once(node, timeout_sec=0.05)
"""


def stream(executor, pub, first: int, count: int, rate: float, on_tick=None):
    """Publishes JointStates stamped (3, first..first+count) at `rate`, spinning between."""
    t0 = time.monotonic()
    for k in range(count):
        if on_tick is not None:
            on_tick(k)
        pub.publish(joint_state((3, first + k)))
        while (left := t0 + (k + 1) / rate - time.monotonic()) > 0:
            executor.spin_once(timeout_sec=left)


def test_a_killed_subscriber_does_not_silence_the_others(start_node, probe, executor, tmp_path):
    """A reliable subscriber killed with SIGKILL never acknowledges again until its lease
    ends (20 s for Fast DDS). Under a 1 kHz stream the node's KEEP_LAST writers keep their
    last samples and go on: a surviving reliable /com subscriber goes on hearing /com as
    before the kill, with no gap, for the 14 s after it (stock rustdds: its reliable window
    of 8192 unacknowledged samples fills ~8 s after the kill, and /com stops for ~12 s),
    and the node does not grow holding samples for the dead reader. (The JointState input
    is best effort, so on a loaded machine some never reach the node: the share heard
    before the kill is the yardstick, not 100 %.)"""
    import subprocess
    import sys

    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    node = start_node()
    ready = tmp_path / "ready"
    victim = subprocess.Popen([sys.executable, "-c", VICTIM, str(ready)])
    try:
        arrivals: list[tuple[float, tuple[int, int]]] = []
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        probe.create_subscription(PointStamped, "/com", lambda m: arrivals.append((time.monotonic(), stamp_of(m))), qos)
        pub = probe.create_publisher(JointState, "/joint_states", qos)
        assert spin_until(executor, lambda: arrivals and ready.exists(), TIMEOUT,
                          every=lambda: pub.publish(joint_state((1, 0))), every_period=0.05), "no /com or no victim"
        stream(executor, pub, 0, 2000, 1000.0)
        victim.kill()
        victim.wait(5)
        rss_at_kill = rss_kib(node.proc.pid)
        t_kill = time.monotonic()
        stream(executor, pub, 2000, 14000, 1000.0)
        t_end = time.monotonic()
        spin_until(executor, lambda: False, 0.5)
        rss_after = rss_kib(node.proc.pid)
    finally:
        if victim.poll() is None:
            victim.kill()
    before = {s for t, s in arrivals if s[0] == 3 and s[1] < 2000}
    after = [(t, s) for t, s in arrivals if s[0] == 3 and s[1] >= 2000]
    got = {s for _, s in after}
    times = [t_kill] + [t for t, _ in after if t <= t_end] + [t_end]
    gap = max(b - a for a, b in zip(times, times[1:]))
    print(f"before the kill: {len(before)} of 2000 /com heard; after: {len(got)} of 14000, longest "
          f"gap {gap * 1e3:.0f} ms; node RSS {rss_at_kill} -> {rss_after} KiB")
    assert "could not publish" not in node.log(), node.log()[-2000:]
    assert gap < 1.0, f"/com stopped for {gap:.1f} s after a subscriber was killed"
    # A blackout from 8.2 s on would leave at most 8.2 / 14 of the samples.
    assert len(got) / 14000 >= 0.9 * len(before) / 2000, f"{len(got)} of 14000 after, {len(before)} of 2000 before"
    assert rss_after - rss_at_kill < 8 * 1024, f"node RSS grew {rss_at_kill} -> {rss_after} KiB"


def test_a_stopped_reader_misses_only_what_left_the_history(start_node, probe, executor, tmp_path):
    """KEEP_LAST as Fast DDS does it: a reliable subscriber stopped for 3 s under a 1 kHz
    stream (its socket buffer overflows, the datagrams are gone) costs nobody else a
    sample; after SIGCONT it is told by GAP of what left the node's history and gets every
    /com from shortly after it resumed, in order, instead of waiting for samples that no
    longer exist."""
    import subprocess
    import sys

    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    start_node()
    out, ready = tmp_path / "stamps.txt", tmp_path / "ready"
    recorder = subprocess.Popen([sys.executable, "-c", STAMP_RECORDER, str(out), str(ready)])
    try:
        inbox = Inbox()
        qos = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)
        probe.create_subscription(PointStamped, "/com", inbox.callback("/com"), qos)
        pub = probe.create_publisher(JointState, "/joint_states", qos)
        assert spin_until(executor, lambda: inbox["/com"] and ready.exists(), TIMEOUT,
                          every=lambda: pub.publish(joint_state((1, 0))), every_period=0.05), "no /com or no recorder"
        spin_until(executor, lambda: False, 0.5, every=lambda: pub.publish(joint_state((1, 0))), every_period=0.05)
        dropped_before = udp_receive_buffer_errors()
        t0 = time.monotonic()
        for k in range(5000):
            if k == 1000:
                recorder.send_signal(signal.SIGSTOP)
            if k == 4000:
                recorder.send_signal(signal.SIGCONT)
            pub.publish(joint_state((2, k)))
            while (left := t0 + (k + 1) / 1000.0 - time.monotonic()) > 0:
                executor.spin_once(timeout_sec=left)
        spin_until(executor, lambda: False, 1.0)
        dropped = udp_receive_buffer_errors() - dropped_before
        reference = {stamp_of(m)[1] for m in inbox["/com"] if stamp_of(m)[0] == 2}

        def recorded():
            recorder.send_signal(signal.SIGTERM)
            recorder.wait(10)
            return [tuple(map(int, line.split())) for line in out.read_text().splitlines() if line]

        time.sleep(2.0)
        got = [s[1] for s in recorded() if s[0] == 2]
    finally:
        if recorder.poll() is None:
            recorder.send_signal(signal.SIGCONT)
            recorder.kill()
    missing = sorted(reference - set(got))
    print(f"the probe got {len(reference)} of 5000, the recorder {len(got)}; missing {len(missing)} "
          f"({missing[0] if missing else '-'}..{missing[-1] if missing else '-'}); "
          f"{dropped} datagrams dropped by full socket buffers")
    # The probe went on hearing /com while the recorder was stopped, as much as before.
    stopped = [k for k in reference if 1000 <= k < 4000]
    assert len(stopped) / 3000 >= 0.9 * (len(reference) - len(stopped)) / 2000, (len(stopped), len(reference))
    # The stop did lose datagrams.
    assert dropped > 500, dropped
    assert got == sorted(got), "samples out of order"
    # What it misses lies in the stop (plus the socket buffer's drain after SIGCONT).
    assert missing and all(1000 <= k < 4500 for k in missing), missing[:5] + missing[-5:]
    assert not [k for k in reference if k >= 4500 and k not in set(got)]
