"""Smoke test of the Python/ROS 2 test environment (tests/ros/setup_ros_env.sh).

    bash tests/ros/setup_ros_env.sh && bash tests/ros/netns.sh python -m pytest -q tests/ros/smoke_test.py

Checks that rclpy talks to itself over Fast DDS inside the loopback-only namespace, and
that our interfaces (msg/ -> biped_dynamics_interfaces) and tf2_msgs were built and
match their definition files.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, in_loopback_only_netns, network_interfaces

TIMEOUT = 15.0  # s, per exchange; discovery on lo takes well under a second

# .srv/.msg primitive types -> the names rosidl's Python classes report
_PRIMITIVES = {
    "bool": "boolean", "byte": "octet", "char": "uint8",
    "float32": "float", "float64": "double",
    "int8": "int8", "uint8": "uint8", "int16": "int16", "uint16": "uint16",
    "int32": "int32", "uint32": "uint32", "int64": "int64", "uint64": "uint64",
    "string": "string", "wstring": "wstring",
}


def _expected_fields(text: str) -> dict[str, str]:
    """Field name -> rosidl Python type string, from one section of a .msg/.srv file."""
    fields = {}
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        typ, rest = line.split(None, 1)
        if re.match(r"^\w+\s*=", rest):  # a constant: TYPE NAME=VALUE
            continue
        name = rest.split()[0]  # (a default value may follow)
        m = re.fullmatch(r"([\w/]+)(\[(\d*)\])?", typ)
        assert m, f"cannot parse type {typ!r}"
        base, is_array, size = m.group(1), m.group(2), m.group(3)
        base = _PRIMITIVES.get(base, base)
        if is_array and size:
            typ = f"{base}[{size}]"
        elif is_array:
            typ = f"sequence<{base}>"
        else:
            typ = base
        fields[name] = typ
    return fields


def _srv_sections(path: Path) -> tuple[dict[str, str], dict[str, str]]:
    request, response = re.split(r"^---\s*$", path.read_text(), maxsplit=1, flags=re.M)
    return _expected_fields(request), _expected_fields(response)


def test_runs_in_loopback_only_netns():
    assert in_loopback_only_netns(), (
        f"interfaces {sorted(network_interfaces())}: run through tests/ros/netns.sh")


@pytest.mark.parametrize("name", ["PendulumForces", "JointTorques"])
def test_biped_interfaces_match_srv_files(name):
    import biped_dynamics_interfaces.srv as srv

    cls = getattr(srv, name)
    want_req, want_resp = _srv_sections(REPO / "msg" / "srv" / f"{name}.srv")
    # order matters too (it is the wire order)
    assert list(cls.Request.get_fields_and_field_types().items()) == list(want_req.items())
    assert list(cls.Response.get_fields_and_field_types().items()) == list(want_resp.items())
    cls.__class__.__import_type_support__()  # the C type support libraries load


def test_biped_interfaces_field_lists_literal():
    """The same, spelled out, so a parser bug above cannot hide a wrong build."""
    from biped_dynamics_interfaces.srv import JointTorques, PendulumForces

    assert list(PendulumForces.Request.get_fields_and_field_types()) == [
        "use_current_state", "q", "q_dot", "q_ddot", "mass", "gravity"]
    assert list(PendulumForces.Response.get_fields_and_field_types()) == [
        "f_x", "f_y", "q_alpha", "q_phi", "f_l", "q_used", "q_dot_used", "success", "message"]
    assert list(JointTorques.Request.get_fields_and_field_types()) == [
        "use_current_state", "name", "position", "velocity", "acceleration",
        "floating_base", "base_pose", "base_velocity", "base_acceleration",
        "contacts", "mu", "sole_length", "sole_width"]
    assert list(JointTorques.Response.get_fields_and_field_types()) == [
        "name", "effort", "base_wrench", "success", "message", "contact_wrenches"]
    assert PendulumForces.Request.get_fields_and_field_types()["q"] == "double[5]"
    assert JointTorques.Request.get_fields_and_field_types()["base_pose"] == "geometry_msgs/Pose"


def test_contacts_msg_matches_its_file():
    """msg/msg/Contacts.msg as built, in wire order, and spelled out."""
    from biped_dynamics_interfaces.msg import Contacts

    want = _expected_fields((REPO / "msg" / "msg" / "Contacts.msg").read_text())
    want["header"] = "std_msgs/Header"
    assert list(Contacts.get_fields_and_field_types().items()) == list(want.items())
    assert list(Contacts.get_fields_and_field_types()) == [
        "header", "left_in_contact", "right_in_contact", "left_normal_force", "right_normal_force", "source",
        "zmp_source"]
    Contacts.__class__.__import_type_support__()


def test_tf2_msgs():
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from tf2_msgs.action import LookupTransform
    from tf2_msgs.msg import TF2Error, TFMessage
    from tf2_msgs.srv import FrameGraph

    assert TFMessage.get_fields_and_field_types() == {
        "transforms": "sequence<geometry_msgs/TransformStamped>"}
    assert TF2Error.get_fields_and_field_types() == {"error": "uint8", "error_string": "string"}
    assert (TF2Error.NO_ERROR, TF2Error.LOOKUP_ERROR, TF2Error.TRANSFORM_ERROR) == (0, 1, 6)
    assert FrameGraph.Response.get_fields_and_field_types() == {"frame_yaml": "string"}
    assert "transform" in LookupTransform.Result.get_fields_and_field_types()

    t = TransformStamped()
    t.header.frame_id = "world"
    t.child_frame_id = "pelvis"
    t.transform.translation.z = 0.9
    t.transform.rotation.w = 1.0
    back = deserialize_message(serialize_message(TFMessage(transforms=[t])), TFMessage)
    assert [(x.header.frame_id, x.child_frame_id, x.transform.translation.z)
            for x in back.transforms] == [("world", "pelvis", 0.9)]


def test_urdf_parser():
    from urdf_parser_py.urdf import URDF

    robot = URDF.from_xml_string(
        '<robot name="b"><link name="pelvis"><inertial><mass value="3"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        '<link name="thigh"/><joint name="hip" type="revolute"><parent link="pelvis"/>'
        '<child link="thigh"/><origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/>'
        '<limit lower="-1" upper="1" effort="10" velocity="5"/></joint></robot>')
    assert [j.name for j in robot.joints] == ["hip"]
    assert robot.link_map["pelvis"].inertial.mass == 3.0
    assert robot.joint_map["hip"].axis == [0.0, 1.0, 0.0]


def test_joint_state_pub_sub(node_factory, executor, spin_until):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub_node = node_factory("smoke_js_pub")
    sub_node = node_factory("smoke_js_sub")
    got: list[JointState] = []
    sub_node.create_subscription(JointState, "/smoke/joint_states", got.append, qos)
    pub = pub_node.create_publisher(JointState, "/smoke/joint_states", qos)
    executor.add_node(pub_node)
    executor.add_node(sub_node)

    msg = JointState()
    msg.header.stamp = pub_node.get_clock().now().to_msg()
    msg.header.frame_id = "pelvis"
    msg.name = ["l_hip", "l_knee", "r_hip", "r_knee"]
    msg.position = [0.1, -0.2, 0.3, -0.4]
    msg.velocity = [1.0, 2.0, 3.0, 4.0]
    msg.effort = []

    assert spin_until(executor, lambda: bool(got), TIMEOUT, every=lambda: pub.publish(msg)), \
        "no JointState arrived"
    m = got[0]
    assert m.header.frame_id == "pelvis"
    assert list(m.name) == msg.name
    np.testing.assert_array_equal(m.position, msg.position)
    np.testing.assert_array_equal(m.velocity, msg.velocity)
    assert len(m.effort) == 0


def test_pendulum_forces_service_round_trip_with_the_node(start_node, node_factory, executor, spin_until):
    """The interface round trip against the real node, checked with the numpy model."""
    import reference_model as ref
    from biped_dynamics_interfaces.srv import PendulumForces

    start_node("-r", "__ns:=/smoke")
    client_node = node_factory("smoke_pf_client")
    client = client_node.create_client(PendulumForces, "/smoke/biped_dynamics_node/pendulum_forces")
    executor.add_node(client_node)
    assert spin_until(executor, client.service_is_ready, TIMEOUT), "service never appeared"

    req = PendulumForces.Request()
    req.use_current_state = False
    req.q = [0.01, -0.02, 0.1, 0.5, 0.9]
    req.q_dot = [0.0, 0.0, 0.2, 0.0, -0.1]
    req.q_ddot = [1.0, 2.0, 0.0, 0.0, 0.5]
    req.mass = 10.0
    req.gravity = 0.0
    future = client.call_async(req)
    assert spin_until(executor, future.done, TIMEOUT), "no response"
    resp = future.result()

    assert resp.success, resp.message
    robot = ref.Robot()
    want = ref.pendulum_forces(np.array(req.q), np.array(req.q_dot), np.array(req.q_ddot), 10.0, robot.gravity)
    got = [resp.f_x, resp.f_y, resp.q_alpha, resp.q_phi, resp.f_l]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(resp.q_used, req.q)
    np.testing.assert_array_equal(resp.q_dot_used, req.q_dot)
    assert isinstance(resp.q_used, np.ndarray) and resp.q_used.shape == (5,)


_PUBLISHER_PROCESS = r"""
import sys, time
import rclpy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node("smoke_js_remote_pub")
pub = node.create_publisher(JointState, "/smoke/remote_joint_states", 10)
msg = JointState(name=["l_ankle"], position=[0.25])
deadline = time.monotonic() + float(sys.argv[1])
while time.monotonic() < deadline:
    pub.publish(msg)
    time.sleep(0.1)
node.destroy_node()
rclpy.shutdown()
"""


def test_joint_state_from_another_process_over_udp(node_factory, executor, spin_until):
    """Two participants in two processes: SPDP multicast discovery and UDP data on lo.

    The publisher is restricted to the UDPv4 transport (no shared memory), as the Rust
    node's RustDDS is, so this checks that the namespace's lo/multicast setup suffices.
    """
    import os
    import subprocess
    import sys

    from sensor_msgs.msg import JointState

    got: list[JointState] = []
    sub_node = node_factory("smoke_js_remote_sub")
    sub_node.create_subscription(JointState, "/smoke/remote_joint_states", got.append, 10)
    executor.add_node(sub_node)

    env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
    proc = subprocess.Popen([sys.executable, "-c", _PUBLISHER_PROCESS, str(TIMEOUT + 5)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        ok = spin_until(executor, lambda: bool(got), TIMEOUT)
    finally:
        proc.terminate()
        try:
            out, _ = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert ok, f"nothing from the publisher process; its output:\n{out.decode(errors='replace')}"
    assert list(got[0].name) == ["l_ankle"]
    np.testing.assert_array_equal(got[0].position, [0.25])
