"""Beside robot_state_publisher: rclcpp's QoS-override parameters on the node's
joint_states subscription (`qos_overrides.<resolved topic>.subscription.<policy>`) as the
graph reports them, bad values refused in one line, velocity-only JointStates ignored
with a throttled warning, and the launch file's tf_owner argument."""

from __future__ import annotations

import time

import numpy as np

import reference_model as ref
from conftest import spin_until
from node_harness import run_node_to_exit

ROBOT = ref.Robot()
Q = [0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2]
OVERRIDE = "qos_overrides./joint_states.subscription."


def js(sec: int, positions=True):
    from sensor_msgs.msg import JointState

    m = JointState(name=list(ref.JOINT_NAMES), position=[float(v) for v in Q] if positions else [],
                   velocity=[] if positions else [0.1] * len(Q))
    m.header.stamp.sec = sec
    return m


def inbox(probe, ty, topic):
    got = []
    probe.create_subscription(ty, topic, got.append, 10)
    return got


def node_reader(probe, executor, topic="/joint_states"):
    """The node's joint_states reader, as the graph reports it."""
    found = []

    def look():
        found[:] = [i for i in probe.get_subscriptions_info_by_topic(topic) if i.node_name == "biped_dynamics_node"]
        return bool(found)

    assert spin_until(executor, look, 20)
    return found[0].qos_profile


def test_the_default_reader_is_best_effort_depth_10(start_node, probe, executor):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    start_node()
    qos = node_reader(probe, executor)
    # history and depth are not in DDS discovery (rclpy reports depth 0 for any remote
    # reader): reliability and durability are
    assert qos.reliability == ReliabilityPolicy.BEST_EFFORT, qos
    assert qos.durability == DurabilityPolicy.VOLATILE, qos


def test_reliable_override_matches_a_reliable_only_publisher(start_node, probe, executor):
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    node = start_node("-p", f"{OVERRIDE}reliability:=reliable", "-p", f"{OVERRIDE}depth:=3",
                      "-p", f"{OVERRIDE}durability:=transient_local")
    qos = node_reader(probe, executor)
    assert qos.reliability == ReliabilityPolicy.RELIABLE, qos
    assert qos.durability == DurabilityPolicy.TRANSIENT_LOCAL, qos
    assert "QoS from the qos_overrides parameters: reliable, transient_local, keep_last 3" in node.log()
    assert "unknown parameter" not in node.log(), node.log()
    got = inbox(probe, PointStamped, "/com")
    # a transient-local reader matches transient-local writers only (DDS's rule)
    pub = probe.create_publisher(type(js(0)), "/joint_states",
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert spin_until(executor, lambda: any(m.header.stamp.sec == 21 for m in got), 20,
                      every=lambda: pub.publish(js(21))), node.log()
    # the writer matched the reader as reliable
    (info,) = [i for i in probe.get_publishers_info_by_topic("/joint_states") if i.node_name == probe.get_name()]
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    m = next(m for m in got if m.header.stamp.sec == 21)
    np.testing.assert_allclose([m.point.x, m.point.y, m.point.z], ref.com(ROBOT, Q), atol=1e-12)


def test_the_key_uses_the_resolved_topic(start_node, probe, executor):
    from rclpy.qos import ReliabilityPolicy

    node = start_node("-r", "__ns:=/biped", "-p", "qos_overrides./biped/joint_states.subscription.reliability:=reliable",
                      "-p", "qos_overrides./biped/joint_states.subscription.depth:=7",
                      "-p", f"{OVERRIDE}depth:=4", "-p", "qos_overrides./tf.publisher.depth:=5")
    qos = node_reader(probe, executor, "/biped/joint_states")
    assert qos.reliability == ReliabilityPolicy.RELIABLE, qos
    log = node.log()
    assert "/biped/joint_states: QoS from the qos_overrides parameters: reliable, volatile, keep_last 7" in log, log
    # the keys that do not name this node's joint_states reader: one warning naming them
    (line,) = [l for l in log.splitlines() if "ignoring" in l and "qos_overrides" in l]
    assert f"'{OVERRIDE}depth'" in line and "'qos_overrides./tf.publisher.depth'" in line, log


def test_bad_overrides_refuse_start_up_in_one_line():
    for value, expected in [(f"{OVERRIDE}reliability:=sometimes", "expected one of reliable, best_effort"),
                            (f"{OVERRIDE}durability:=3", "expected one of volatile, transient_local"),
                            (f"{OVERRIDE}history:=keep_most", "expected one of keep_last, keep_all"),
                            (f"{OVERRIDE}depth:=0", "expected an integer from 1 to"),
                            (f"{OVERRIDE}lifespan:=3", "unknown QoS policy 'lifespan'")]:
        code, out = run_node_to_exit(["--ros-args", "-p", value])
        name = value.split(":=")[0]
        errors = [line for line in out.splitlines() if line.startswith(("[FATAL]", "[ERROR]"))]
        assert code == 2 and len(errors) == 1, out
        assert f"'{name}'" in errors[0] and expected in errors[0], out


def test_velocity_only_joint_states_update_nothing_and_warn_once_per_period(start_node, probe, executor):
    from geometry_msgs.msg import PointStamped
    from tf2_msgs.msg import TFMessage

    node = start_node()
    com = inbox(probe, PointStamped, "/com")
    tf = inbox(probe, TFMessage, "/tf")
    pub = probe.create_publisher(type(js(0)), "/joint_states", 10)
    node_reader(probe, executor)
    assert spin_until(executor, lambda: "no positions" in node.log(), 20, every=lambda: pub.publish(js(5, False)))
    t0 = time.monotonic()
    spin_until(executor, lambda: False, 5.0, every=lambda: pub.publish(js(5, False)), every_period=0.05)
    elapsed = time.monotonic() - t0
    assert not com and not tf, (com[:1], tf[:1])
    lines = [l for l in node.log().splitlines() if "no positions" in l]
    # the throttle period is 2 s: the first line, then one per period
    assert len(lines) == 1 + int(elapsed // 2.0) or len(lines) == 2 + int(elapsed // 2.0), lines
    assert all(l.startswith("[WARN]") for l in lines) and all("suppressed" in l for l in lines[1:]), lines
    assert "velocity- or effort-only" in lines[0] and "TF" in lines[0], lines
    # a full JointState after them is served
    assert spin_until(executor, lambda: any(m.header.stamp.sec == 6 for m in com) and tf, 20,
                      every=lambda: pub.publish(js(6))), node.log()
    m = next(m for m in com if m.header.stamp.sec == 6)
    np.testing.assert_allclose([m.point.x, m.point.y, m.point.z], ref.com(ROBOT, Q), atol=1e-12)


def test_launch_with_robot_state_publisher_owning_tf(tmp_path, probe, executor):
    from test_ros2_tools import Launch

    run = Launch(tmp_path, "tf_owner:=robot_state_publisher")
    try:
        assert run.wait_for(lambda t: "started /biped/biped_dynamics_node" in t or "FATAL" in t), run.text()[-3000:]
        node_reader(probe, executor, "/biped/joint_states")
        for topic in ("/tf", "/tf_static", "/biped/robot_description"):
            assert not [i for i in probe.get_publishers_info_by_topic(topic) if i.node_name == "biped_dynamics_node"], topic
        # the node is serving: /biped/com has its publisher
        assert [i for i in probe.get_publishers_info_by_topic("/biped/com") if i.node_name == "biped_dynamics_node"]
    finally:
        assert run.stop() == 0, run.text()[-3000:]
    # and by default it publishes both
    run = Launch(tmp_path, "namespace:=/other")
    try:
        assert run.wait_for(lambda t: "started /other/biped_dynamics_node" in t or "FATAL" in t), run.text()[-3000:]
        has = lambda topic: bool([i for i in probe.get_publishers_info_by_topic(topic)  # noqa: E731
                                  if i.node_name == "biped_dynamics_node"])
        assert spin_until(executor, lambda: has("/tf") and has("/other/robot_description"), 20), run.text()[-3000:]
    finally:
        assert run.stop() == 0, run.text()[-3000:]
