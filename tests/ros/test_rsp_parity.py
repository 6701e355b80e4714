"""The rows of docs/robot_state_publisher.md where the node does what robot_state_publisher
does, on real rclpy. robot_state_publisher itself is not installable here (no PyPI
wheel), so the expected values follow its source's rules (src/robot_state_publisher.cpp
of ros/robot_state_publisher: a `fixed` joint on /tf_static, a `floating` one skipped,
every other on /tf, a mimic joint = multiplier * its joint + offset unless the message
names it, frame_prefix on both frame ids) applied to the URDF text, with numpy for the
transforms; never the node's own code.

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/netns.sh python -m pytest -q -c tests/ros/pytest.ini tests/ros/test_rsp_parity.py
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

import reference_model as ref
from conftest import spin_until
from node_harness import DEFAULT_NAME, Inbox, xyz, xyzw
from test_node import QD, TIMEOUT, Q, joint_state, js_publisher, publish_until

INERTIAL = ('<inertial><mass value="{m}"/><inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/>'
            '</inertial>')
URDF = f"""<robot name="parity">
  <link name="world"/>
  <link name="base">{INERTIAL.format(m=2.0)}</link>
  <joint name="free" type="floating"><parent link="world"/><child link="base"/><origin xyz="0 0 1"/></joint>
  <link name="a">{INERTIAL.format(m=0.5)}</link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0.1 0 0" rpy="0.2 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="b">{INERTIAL.format(m=0.4)}</link>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0.2 0"/>
    <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="2" offset="0.1"/></joint>
  <link name="tip">{INERTIAL.format(m=0.1)}</link>
  <joint name="tip_joint" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0 0 0.3" rpy="0 0 0.5"/></joint>
  <link name="c">{INERTIAL.format(m=0.3)}</link>
  <joint name="j3" type="prismatic"><parent link="base"/><child link="c"/><origin xyz="-0.1 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""
PREFIX = "p1/"


def rpy_matrix(r, p, y):
    """URDF's fixed-axis roll, pitch, yaw: Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def rsp_transforms(urdf: str, positions: dict[str, float]):
    """robot_state_publisher's /tf and /tf_static for `positions` (by joint name), from its
    rules: {child: (parent, R, p)} of the movable joints it can place, and of the fixed ones."""
    root = ET.fromstring(urdf)
    joints = root.findall("joint")
    values = dict(positions)
    for j in joints:  # mimic joints follow their joint unless the message names them
        m = j.find("mimic")
        if m is not None and m.get("joint") in positions and j.get("name") not in values:
            values[j.get("name")] = float(m.get("multiplier", 1)) * positions[m.get("joint")] + float(m.get("offset", 0))
    moving, fixed = {}, {}
    for j in joints:
        kind, name = j.get("type"), j.get("name")
        if kind == "floating":
            continue  # "Floating joint is not supported; skipping segment"
        o = j.find("origin")
        p0 = np.array([float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
        r0 = rpy_matrix(*[float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()])
        parent, child = PREFIX + j.find("parent").get("link"), PREFIX + j.find("child").get("link")
        if kind == "fixed":
            fixed[child] = (parent, r0, p0)
            continue
        if name not in values:
            continue  # only the joints the message (or a mimic) gives
        axis = np.array([float(v) for v in j.find("axis").get("xyz").split()])
        q = values[name]
        if kind == "prismatic":
            moving[child] = (parent, r0, p0 + r0 @ (axis * q))
        else:
            moving[child] = (parent, r0 @ ref.rodrigues(axis, q), p0)
    return moving, fixed


def edges(msg):
    return {t.child_frame_id: (t.header.frame_id, ref.matrix_from_quat(np.asarray(xyzw(t.transform.rotation))),
                               xyz(t.transform.translation)) for t in msg.transforms}


def assert_same(got, want):
    assert set(got) == set(want), (sorted(got), sorted(want))
    for child, (parent, R, p) in want.items():
        assert got[child][0] == parent, (child, got[child][0], parent)
        np.testing.assert_allclose(got[child][1], R, atol=1e-12, err_msg=child)
        np.testing.assert_allclose(got[child][2], p, atol=1e-12, err_msg=child)


def parity_joint_state(values: dict, stamp):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.name = list(values)
    msg.position = [float(v) for v in values.values()]
    return msg


def test_tf_follows_robot_state_publishers_rules(start_node, probe, executor):
    """Fixed joints once on /tf_static, movable ones on /tf with the message's stamp, the
    floating root joint skipped (no `world` frame), a mimic joint following its joint when
    the message does not name it and keeping its own value when it does, frame_prefix on
    both frame ids; the publishers' QoS as tf2_ros's broadcasters'."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage

    from test_robot_description import latched_qos

    node = start_node("-p", f"robot_description:={URDF}", "-p", f"frame_prefix:={PREFIX}")
    inbox = Inbox()
    probe.create_subscription(TFMessage, "/tf", inbox.callback("/tf"), 50)
    probe.create_subscription(TFMessage, "/tf_static", inbox.callback("/tf_static"), latched_qos())
    pub = js_publisher(probe)
    for k, values in enumerate([{"j1": 0.3, "j3": -0.2},                  # j2 follows j1
                                {"j3": 0.25, "j2": -0.05, "j1": -0.7}]):  # j2 named: its own
        stamp = (80 + k, 3)
        assert publish_until(executor, pub, parity_joint_state(values, stamp),
                             lambda: inbox.with_stamp("/tf", stamp) and inbox["/tf_static"]), node.log()
        (tf,) = inbox.with_stamp("/tf", stamp)[:1]
        moving, fixed = rsp_transforms(URDF, values)
        assert set(moving) == {PREFIX + "a", PREFIX + "b", PREFIX + "c"}
        assert_same(edges(tf), moving)
        assert all((t.header.stamp.sec, t.header.stamp.nanosec) == stamp for t in tf.transforms)
    assert len(inbox["/tf_static"]) == 1, inbox["/tf_static"]  # once
    assert_same(edges(inbox["/tf_static"][0]), fixed)
    assert not any("world" in t.header.frame_id for m in inbox["/tf"] for t in m.transforms)

    def qos(topic):
        def writers():
            return [i for i in probe.get_publishers_info_by_topic(topic) if i.node_name == DEFAULT_NAME]

        spin_until(executor, writers, 10.0)  # the graph may come after the data
        (info,) = writers()
        return info.qos_profile.reliability, info.qos_profile.durability

    assert qos("/tf") == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    assert qos("/tf_static") == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    assert qos("/robot_description") == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)


def test_every_joint_state_is_served_whatever_its_stamp(start_node, probe, executor):
    """As robot_state_publisher with ignore_timestamp:=true: a repeated stamp, one going
    back, one going far back are each published on /tf with their own stamp (its default,
    publish_frequency 20 Hz, would send none of them: none is 50 ms newer than stamp 30).
    publish_frequency and ignore_timestamp are not the node's: given, they are named in
    one warning."""
    from tf2_msgs.msg import TFMessage

    node = start_node("-p", "publish_frequency:=20.0", "-p", "ignore_timestamp:=false")
    inbox = Inbox()
    probe.create_subscription(TFMessage, "/tf", inbox.callback("/tf"), 50)
    pub = js_publisher(probe)
    assert publish_until(executor, pub, joint_state(Q, QD, (30, 0)), lambda: inbox.with_stamp("/tf", (30, 0)))
    sequence = [(20, 0), (20, 0), (19, 0), (10, 5)]
    for k, stamp in enumerate(sequence):
        q = Q + 0.01 * (k + 1)
        pub.publish(joint_state(q, QD, stamp))
        assert spin_until(executor, lambda: len([m for m in inbox["/tf"] if m.transforms[0].header.stamp.sec != 30]) > k,
                          TIMEOUT), node.log()
    got = [m for m in inbox["/tf"] if m.transforms[0].header.stamp.sec != 30]
    assert [(m.transforms[0].header.stamp.sec, m.transforms[0].header.stamp.nanosec) for m in got] == sequence
    warnings = [line for line in node.log().splitlines() if "publish_frequency" in line]
    assert len(warnings) == 1 and warnings[0].startswith("[WARN]") and "ignore_timestamp" in warnings[0], node.log()
