"""The node on URDF robots (ODRI Bolt, a 29-joint humanoid) on real rclpy, against
Pinocchio 4.1's references in tests/data/gold/urdf/gold.json: link poses, the /tf chain,
the CoM and the joint_torques service at 1e-9; the pendulum on named feet; bad robots.

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/netns.sh python -m pytest -q -c tests/ros/pytest.ini tests/ros/test_any_robot.py
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO, spin_until
from node_harness import DEFAULT_NAME, Inbox, run_node_to_exit, xyz, xyzw
from test_node import TIMEOUT, call, close, get_parameters, js_publisher, publish_until

GOLD_DIR = REPO / "tests" / "data" / "gold" / "urdf"
GOLD = json.loads((GOLD_DIR / "gold.json").read_text())


def start_on(start_node, robot, how, *more):
    """The node on gold robot `robot`, given as the URDF text (`robot_description`) or as
    a `.urdf` config_file."""
    path = GOLD_DIR / GOLD[robot]["file"]
    if how == "robot_description":
        return start_node("-p", f"robot_description:={path.read_text()}", *more)
    return start_node("-p", f"config_file:={path}", *more)


def joint_state(values: dict, velocities: dict | None, stamp):
    """A JointState by name, in reverse model order with an unknown joint first."""
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    names = ["gripper_joint"] + list(reversed(list(values)))
    msg.name = names
    msg.position = [0.25] + [float(values[n]) for n in names[1:]]
    if velocities is not None:
        msg.velocity = [1.0] + [float(velocities[n]) for n in names[1:]]
    return msg


def subscribe(node, inbox):
    from geometry_msgs.msg import PointStamped, PoseArray, Vector3Stamped
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage

    for topic, ty in {"/link_poses": PoseArray, "/com": PointStamped, "/com_velocity": Vector3Stamped,
                      "/tf": TFMessage, "/pendulum/pivot": PointStamped,
                      "/pendulum/coordinates": Vector3Stamped}.items():
        node.create_subscription(ty, topic, inbox.callback(topic), 50)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(TFMessage, "/tf_static", inbox.callback("/tf_static"), latched)


def read_link_names(executor, probe):
    """`link_names` through rclpy's own parameter client."""
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(probe, DEFAULT_NAME)
    assert client.wait_for_services(timeout_sec=TIMEOUT)
    future = client.get_parameters(["link_names"])
    assert spin_until(executor, future.done, TIMEOUT)
    (value,) = future.result().values
    return parameter_value_to_python(value)


def matrix(q):
    return ref.matrix_from_quat(np.asarray(q, dtype=float))


def check_case(inbox, robot, case, stamp, link_names, prefix=""):
    gold = GOLD[robot]
    root = gold["root"]
    (poses,) = inbox.with_stamp("/link_poses", stamp)[:1]
    assert poses.header.frame_id == prefix + root
    assert len(poses.poses) == len(link_names) == len(case["links"])
    for name, pose in zip(link_names, poses.poses):
        want = case["links"][name]
        close(xyz(pose.position), want["position"])
        close(matrix(xyzw(pose.orientation)), matrix(want["orientation"]))
    (com,) = inbox.with_stamp("/com", stamp)[:1]
    assert com.header.frame_id == prefix + root
    close(xyz(com.point), case["com"])

    # TF as robot_state_publisher: movable joints on /tf with the stamp, fixed on /tf_static
    (tf,) = inbox.with_stamp("/tf", stamp)[:1]
    (static,) = inbox["/tf_static"][:1]
    edges = {}
    for t in list(tf.transforms) + list(static.transforms):
        assert t.child_frame_id not in edges, t.child_frame_id
        edges[t.child_frame_id] = (t.header.frame_id, matrix(xyzw(t.transform.rotation)), xyz(t.transform.translation))
    assert all((t.header.stamp.sec, t.header.stamp.nanosec) == stamp for t in tf.transforms)
    assert set(edges) == {prefix + n for n in link_names if n != root}
    for name in link_names:
        R, p = np.eye(3), np.zeros(3)
        at = prefix + name
        while at in edges:
            parent, Rj, pj = edges[at]
            R, p = Rj @ R, Rj @ p + pj
            at = parent
        assert at == prefix + root, (name, at)
        close(p, case["links"][name]["position"])
        close(R, matrix(case["links"][name]["orientation"]))


@pytest.mark.parametrize("robot, how", [("bolt", "robot_description"),
                                        ("simple_humanoid_classical", "config_file")])
def test_urdf_robot_matches_pinocchio(start_node, probe, executor, robot, how):
    from biped_dynamics_interfaces.srv import JointTorques
    from geometry_msgs.msg import Accel, Point, Pose, Quaternion, Twist, Vector3

    gold = GOLD[robot]
    node = start_on(start_node, robot, how, "-p", "frame_prefix:=r1/")
    link_names = read_link_names(executor, probe)
    assert set(link_names) == set(gold["cases"][0]["links"])
    urdf_links = [line.split('"')[1] for line in (GOLD_DIR / gold["file"]).read_text().splitlines()
                  if line.strip().startswith("<link name=")]
    assert link_names == urdf_links  # the URDF's order
    inbox = Inbox()
    subscribe(probe, inbox)
    pub = js_publisher(probe)
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    for k, case in enumerate(gold["cases"]):
        stamp = (30 + k, 5)
        msg = joint_state(case["q"], case["qd"], stamp)
        assert publish_until(executor, pub, msg, lambda: all(
            inbox.with_stamp(t, stamp) for t in ("/link_poses", "/com", "/tf")) and inbox["/tf_static"]), node.log()
        check_case(inbox, robot, case, stamp, link_names, prefix="r1/")

        # joint_torques by name (the request's order), fixed root then floating
        names = list(reversed(gold["joints"]))
        req = JointTorques.Request(name=names, position=[case["q"][n] for n in names],
                                   velocity=[case["qd"][n] for n in names],
                                   acceleration=[case["qdd"][n] for n in names])
        resp = call(executor, client, req)
        assert resp.success, resp.message
        assert list(resp.name) == names
        close(resp.effort, [case["tau_fixed"][n] for n in names])
        bp, bv, ba = case["base_pose"], case["base_velocity"], case["base_acceleration"]
        req.floating_base = True
        req.base_pose = Pose(position=Point(x=bp[0], y=bp[1], z=bp[2]),
                             orientation=Quaternion(x=bp[3], y=bp[4], z=bp[5], w=bp[6]))
        req.base_velocity = Twist(linear=Vector3(x=bv[0], y=bv[1], z=bv[2]), angular=Vector3(x=bv[3], y=bv[4], z=bv[5]))
        req.base_acceleration = Accel(linear=Vector3(x=ba[0], y=ba[1], z=ba[2]),
                                      angular=Vector3(x=ba[3], y=ba[4], z=ba[5]))
        resp = call(executor, client, req)
        assert resp.success, resp.message
        close(resp.effort, [case["tau_floating"][n] for n in names])
        w = resp.base_wrench
        close([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z], case["base_wrench"])

    # the robot's own joint names only
    bad = call(executor, client, JointTorques.Request(name=["right_knee"], position=[0.0]))
    assert not bad.success and "unknown joint name 'right_knee'" in bad.message, bad.message
    log = node.log()
    started = [line for line in log.splitlines() if "started" in line]
    assert len(started) == 1, log
    assert f"robot '{gold['file'].removesuffix('.urdf')}'" in started[0], started[0]
    assert f"{len(gold['joints'])} joints, {len(link_names)} links" in started[0], started[0]
    mass = float(started[0].split("total mass ")[1].split()[0])
    assert mass == pytest.approx(gold["mass"], abs=1e-9), started[0]
    assert "pendulum and capture point off" in started[0], started[0]


def test_urdf_published_unchanged_and_no_pendulum_without_feet(start_node, probe, executor):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    text = (GOLD_DIR / "bolt.urdf").read_text()
    node = start_on(start_node, "bolt", "robot_description", "-p", "frame_prefix:=robot1/")
    got = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.create_subscription(String, "/robot_description", got.append, latched)
    assert spin_until(executor, lambda: got, TIMEOUT), node.log()
    assert got[0].data == text  # byte for byte: no prefix in the URDF
    assert spin_until(executor, lambda: "/link_poses" in dict(probe.get_topic_names_and_types()), TIMEOUT)
    topics = dict(probe.get_topic_names_and_types())
    for t in ("/pendulum/pivot", "/pendulum/coordinates", "/pendulum/rates", "/capture_point"):
        assert t not in topics, topics
    assert "pendulum and capture point off: no feet configured" in node.log(), node.log()


def test_pendulum_on_bolts_feet(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import PendulumForces

    contact = [0.0, 0.0, -0.01]
    node = start_on(start_node, "bolt", "config_file", "-p", "left_foot_frame:=FL_FOOT",
                    "-p", "right_foot_frame:=FR_FOOT", "-p", f"left_foot_contact:={contact}",
                    "-p", f"right_foot_contact:={contact}")
    inbox = Inbox()
    subscribe(probe, inbox)
    pub = js_publisher(probe)
    case = GOLD["bolt"]["cases"][2]
    stamp = (50, 0)
    assert publish_until(executor, pub, joint_state(case["q"], case["qd"], stamp), lambda: inbox.with_stamp(
        "/pendulum/coordinates", stamp) and inbox.with_stamp("/pendulum/pivot", stamp)), node.log()
    # the pivot: the lower foot's contact point, from Pinocchio's foot poses
    pivots = []
    for foot in ("FL_FOOT", "FR_FOOT"):
        link = case["links"][foot]
        pivots.append(np.asarray(link["position"]) + matrix(link["orientation"]) @ np.asarray(contact))
    a = min(pivots, key=lambda p: p[2])
    (pv,) = inbox.with_stamp("/pendulum/pivot", stamp)[:1]
    close(xyz(pv.point), a)
    d = np.asarray(case["com"]) - a
    (co,) = inbox.with_stamp("/pendulum/coordinates", stamp)[:1]
    close([co.vector.x, co.vector.y, co.vector.z],
          [math.acos(d[2] / np.linalg.norm(d)), math.atan2(d[1], d[0]), np.linalg.norm(d)])
    # the service on the current state uses Bolt's mass
    client = probe.create_client(PendulumForces, f"/{DEFAULT_NAME}/pendulum_forces")
    resp = call(executor, client, PendulumForces.Request(use_current_state=True))
    assert resp.success, resp.message
    assert f"mass {GOLD['bolt']['mass']} kg" in resp.message, resp.message
    close(resp.q_used[:2], a[:2])
    assert "pendulum on feet 'FL_FOOT' and 'FR_FOOT'" in node.log(), node.log()


@pytest.mark.parametrize("args, needle", [
    (["-p", "robot_description:=<robot name='broken'><link name='a'/>"], "not a valid URDF"),
    (["-p", "robot_description:=<robot name='r'><link name='a'/><link name='b'/></robot>"], "robot from"),
    (["-p", f"config_file:={GOLD_DIR / 'bolt.urdf'}", "-p", "left_foot_frame:=left_foot",
      "-p", "right_foot_frame:=FR_FOOT"], "no link 'left_foot'"),
    (["-p", "config_file:=/nonexistent/robot.urdf"], "/nonexistent/robot.urdf"),
    (["-p", "left_foot_contact:=[0.1, 0.2]"], "left_foot_contact"),
])
def test_bad_robot_is_one_line_and_exit_2(args, needle):
    code, out = run_node_to_exit(["--ros-args", *args])
    assert code == 2, out
    errors = [line for line in out.splitlines() if line.startswith(("[FATAL]", "[ERROR]"))]
    assert len(errors) == 1, out
    assert needle in errors[0], out
    assert "panicked" not in out, out


def test_thesis_robot_link_names(start_node, probe, executor):
    start_node()
    assert read_link_names(executor, probe) == ["pelvis", "right_thigh", "right_shank", "right_foot",
                                                 "left_thigh", "left_shank", "left_foot"]
    got = get_parameters(executor, probe, ["left_foot_frame", "left_foot_contact"])
    assert got["left_foot_frame"] == "" and list(got["left_foot_contact"]) == [], got


def test_markers_for_any_tree(start_node, probe, executor):
    from visualization_msgs.msg import MarkerArray

    gold = GOLD["bolt"]
    start_on(start_node, "bolt", "robot_description", "-p", "left_foot_frame:=FL_FOOT",
             "-p", "right_foot_frame:=FR_FOOT")
    inbox = Inbox()
    probe.create_subscription(MarkerArray, "/markers", inbox.callback("/markers"), 10)
    pub = js_publisher(probe)
    case = gold["cases"][1]
    stamp = (60, 1)
    assert publish_until(executor, pub, joint_state(case["q"], case["qd"], stamp),
                         lambda: [m for m in inbox["/markers"] if m.markers and
                                  (m.markers[0].header.stamp.sec, m.markers[0].header.stamp.nanosec) == stamp])
    (msg,) = [m for m in inbox["/markers"] if (m.markers[0].header.stamp.sec, m.markers[0].header.stamp.nanosec)
              == stamp][:1]
    by_ns = {}
    for m in msg.markers:
        by_ns.setdefault(m.ns, []).append(m)
        assert m.header.frame_id == gold["root"]
    (com,) = by_ns["com"]
    close(xyz(com.pose.position), case["com"])
    # one line per joint (6 movable, 2 fixed): parent link origin to child link origin
    positions = {n: np.asarray(link["position"]) for n, link in case["links"].items()}
    lines = [(xyz(m.points[0]), xyz(m.points[1])) for m in by_ns["joints"]]
    assert len(lines) == 8
    urdf = (GOLD_DIR / gold["file"]).read_text()
    import xml.etree.ElementTree as ET

    for j in ET.fromstring(urdf).iter("joint"):
        a, b = positions[j.find("parent").get("link")], positions[j.find("child").get("link")]
        assert any(np.abs(p - a).max() <= 1e-9 and np.abs(q - b).max() <= 1e-9 for p, q in lines), j.get("name")
    assert {m.id for m in by_ns["pendulum"]} == {0, 1}
    assert len(by_ns["capture_point"]) == 1
