"""What a user sees in RViz and on the console, on real rclpy (Fast DDS): the URDF on
robot_description, the markers, the capture point, the demo gait (biped_demo_gait) driving
the node, and the warnings a user meets.

    cargo build --release
    bash tests/ros/setup_ros_env.sh
    bash tests/ros/netns.sh python -m pytest -q tests/ros/test_visualization.py

Expected values come from the independent numpy model (reference_model.py) and from the
URDF as parsed by urdf_parser_py, never from the Rust library.
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO, require_loopback_netns, spin_until
from node_harness import DEFAULT_NAME, NodeProcess, xyz, xyzw
from node_harness import Inbox as _Inbox
from node_harness import stamp_of as _stamp_of

TIMEOUT = 15.0
ATOL = 1e-9

ROBOT = ref.Robot()
Q = np.array([0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2])
QD = np.array([0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35])

PARENT = {}
for _side in ref.SIDES:
    PARENT.update({f"{_side}_hip": "pelvis", f"{_side}_thigh": f"{_side}_hip",
                   f"{_side}_shank": f"{_side}_thigh", f"{_side}_foot": f"{_side}_shank",
                   f"{_side}_toe": f"{_side}_foot", f"{_side}_sole": f"{_side}_foot"})
FRAMES = ["pelvis", *PARENT]
# the joint that moves each frame (θ order), as on TF
JOINT_OF = {}
for _s, _side in enumerate(ref.SIDES):
    for _k, _f in enumerate(("hip", "thigh", "shank", "foot")):
        JOINT_OF[f"{_side}_{_f}"] = ref.JOINT_NAMES[4 * _s + _k]

# visualization_msgs/Marker constants
CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST = 1, 2, 3, 4, 5
ADD, DELETE = 0, 2


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------

def stamp_of(msg) -> tuple[int, int]:
    if hasattr(msg, "markers"):
        return _stamp_of(msg.markers[0])
    return _stamp_of(msg)


class Inbox(_Inbox):
    """node_harness's Inbox, knowing MarkerArray's stamp too."""

    def with_stamp(self, topic, stamp):
        return [m for m in self[topic] if stamp_of(m) == stamp]


def demo_binary() -> Path:
    path = Path(os.environ.get("BIPED_DEMO_BIN") or REPO / "target" / "release" / "biped_demo_gait")
    if not path.is_file():
        pytest.fail(f"{path} not found: build it with `cargo build --release --bin biped_demo_gait`", pytrace=False)
    return path


class DemoProcess:
    """biped_demo_gait as a child process; stdout (the echo lines) and stderr (logs) apart."""

    def __init__(self, ros_args: list[str], tmp: Path, env: dict[str, str] | None = None):
        require_loopback_netns()
        self.args = [str(demo_binary()), "--ros-args", *ros_args]
        self.out_path, self.err_path = tmp / "demo.out", tmp / "demo.err"
        self._out = open(self.out_path, "w", encoding="utf-8")
        self._err = open(self.err_path, "w", encoding="utf-8")
        self.proc = subprocess.Popen(self.args, stdout=self._out, stderr=self._err, env={**os.environ, **(env or {})})

    def stdout(self) -> str:
        return self.out_path.read_text(encoding="utf-8", errors="replace")

    def stderr(self) -> str:
        return self.err_path.read_text(encoding="utf-8", errors="replace")

    def stop(self, sig=signal.SIGINT, timeout=5.0) -> tuple[int, float]:
        t0 = time.monotonic()
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                return self.proc.returncode, math.inf
        self._out.close()
        self._err.close()
        return self.proc.returncode, time.monotonic() - t0


def joint_state(q, qd=None, stamp=(1, 0), names=None):
    """A JointState in a shuffled joint order."""
    from sensor_msgs.msg import JointState

    names = names or ref.JOINT_NAMES
    order = [5, 2, 7, 0, 3, 6, 1, 4]
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.name = [names[i] for i in order]
    msg.position = [float(q[i]) for i in order]
    msg.velocity = [float(qd[i]) for i in order] if qd is not None else []
    return msg


def js_publisher(node, topic="/joint_states"):
    from sensor_msgs.msg import JointState

    return node.create_publisher(JointState, topic, 10)


def publish_until(executor, pub, msg, done, timeout=TIMEOUT) -> bool:
    return spin_until(executor, done, timeout, every=lambda: pub.publish(msg), every_period=0.1)


def latched_qos(depth=1):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def subscribe(node, inbox: Inbox, ns=""):
    """The node's outputs (ns-prefixed), TF and, transient local, /tf_static."""
    from geometry_msgs.msg import PointStamped, PoseArray, Vector3Stamped
    from tf2_msgs.msg import TFMessage
    from visualization_msgs.msg import MarkerArray

    for topic, ty in {"/link_poses": PoseArray, "/com": PointStamped, "/com_velocity": Vector3Stamped,
                      "/pendulum/pivot": PointStamped, "/pendulum/coordinates": Vector3Stamped,
                      "/capture_point": PointStamped, "/markers": MarkerArray}.items():
        node.create_subscription(ty, ns + topic, inbox.callback(topic), 50)
    node.create_subscription(TFMessage, "/tf", inbox.callback("/tf"), 50)
    node.create_subscription(TFMessage, "/tf_static", inbox.callback("/tf_static"), latched_qos())


def robot_description(executor, node, topic="/robot_description"):
    """The URDF text, by a subscriber created now (transient local)."""
    from std_msgs.msg import String

    got: list = []
    node.create_subscription(String, topic, got.append, latched_qos())
    assert spin_until(executor, lambda: got, TIMEOUT), f"no {topic} for a late transient-local subscriber"
    spin_until(executor, lambda: False, 0.2)
    assert len(got) == 1, f"{len(got)} messages on {topic}: it is published once"
    return got[0].data


def close(actual, expected, atol=ATOL):
    np.testing.assert_allclose(np.asarray(actual, dtype=float), np.asarray(expected, dtype=float), rtol=0, atol=atol)


def rpy_matrix(rpy):
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def axis_angle(axis, theta):
    u = np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * K @ K


def urdf_fk(robot, angles: dict[str, float]):
    """(relative, absolute): per child link its joint transform (R, t) from the parent, and
    every link's pose in the root link's frame, from the parsed URDF alone."""
    relative = {}
    for j in robot.joints:
        xyz_ = j.origin.xyz if j.origin is not None and j.origin.xyz is not None else [0, 0, 0]
        rpy = j.origin.rpy if j.origin is not None and j.origin.rpy is not None else [0, 0, 0]
        R = rpy_matrix(rpy)
        if j.type in ("revolute", "continuous"):
            R = R @ axis_angle(j.axis, angles[j.name])
        else:
            assert j.type == "fixed", j.type
        relative[j.child] = (j.parent, R, np.asarray(xyz_, dtype=float))
    root = robot.get_root()
    absolute = {root: (np.eye(3), np.zeros(3))}

    def pose(link):
        if link not in absolute:
            parent, R, t = relative[link]
            Rp, tp = pose(parent)
            absolute[link] = (Rp @ R, tp + Rp @ t)
        return absolute[link]

    for link in robot.link_map:
        pose(link)
    return relative, absolute


def urdf_com(robot, absolute):
    total, weighted = 0.0, np.zeros(3)
    for link in robot.links:
        if link.inertial is None:
            continue
        R, t = absolute[link.name]
        c = np.asarray(link.inertial.origin.xyz if link.inertial.origin is not None else [0, 0, 0], dtype=float)
        total += link.inertial.mass
        weighted += link.inertial.mass * (t + R @ c)
    return weighted / total


def capture_point(robot, q, qd):
    """ξ = c + ċ/ω, ω = √(g/h), h = the CoM's height over the pivot, on the pivot's plane."""
    st = ref.pendulum_state(robot, q)
    c = st["com"]
    v = ref.com_jacobian(robot, q) @ qd
    h = c[2] - st["pivot"][2]
    w = math.sqrt(robot.gravity / h)
    return np.array([c[0] + v[0] / w, c[1] + v[1] / w, st["pivot"][2]])


# --------------------------------------------------------------------------------------
# robot_description
# --------------------------------------------------------------------------------------

def test_robot_description_gives_the_nodes_frames_poses_and_com(start_node, probe, executor):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from urdf_parser_py.urdf import URDF

    start_node()
    inbox = Inbox()
    subscribe(probe, inbox)
    pub = js_publisher(probe)
    stamp = (21, 500)
    assert publish_until(executor, pub, joint_state(Q, QD, stamp), lambda: all(
        inbox.with_stamp(t, stamp) for t in ("/link_poses", "/com", "/tf")) and inbox["/tf_static"])
    # the node published its URDF at startup, seconds ago: a late subscriber still gets it
    spin_until(executor, lambda: False, 0.3)
    text = robot_description(executor, probe)
    (info,) = [i for i in probe.get_publishers_info_by_topic("/robot_description") if i.node_name == DEFAULT_NAME]
    assert info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert info.topic_type == "std_msgs/msg/String"

    robot = URDF.from_xml_string(text)
    # the same tree as the node's TF
    assert sorted(robot.link_map) == sorted(FRAMES)
    assert robot.get_root() == "pelvis"
    assert {j.child: j.parent for j in robot.joints} == PARENT
    revolute = {j.child: j.name for j in robot.joints if j.type == "revolute"}
    assert revolute == JOINT_OF
    (tf,) = inbox.with_stamp("/tf", stamp)[:1]
    tf_edges = {t.child_frame_id: t.header.frame_id for t in tf.transforms + inbox["/tf_static"][0].transforms}
    assert tf_edges == PARENT

    # FK from the parsed joints (origin xyz/rpy, axis, angle) = the node's TF ...
    relative, absolute = urdf_fk(robot, dict(zip(ref.JOINT_NAMES, Q)))
    for t in tf.transforms + inbox["/tf_static"][0].transforms:
        parent, R, p = relative[t.child_frame_id]
        assert parent == t.header.frame_id
        close(xyz(t.transform.translation), p)
        close(ref.matrix_from_quat(xyzw(t.transform.rotation)), R)
    # ... its link poses ...
    (poses,) = inbox.with_stamp("/link_poses", stamp)[:1]
    for pose, link in zip(poses.poses, ref.LINKS):
        R, p = absolute[link]
        close(xyz(pose.position), p)
        close(ref.matrix_from_quat(xyzw(pose.orientation)), R)
    # ... and, with the URDF's inertials, its CoM (and the reference model's)
    (com,) = inbox.with_stamp("/com", stamp)[:1]
    close(xyz(com.point), urdf_com(robot, absolute))
    close(urdf_com(robot, absolute), ref.com(ROBOT, Q))
    # the masses are the robot's
    assert sum(l.inertial.mass for l in robot.links if l.inertial) == pytest.approx(ROBOT.total_mass, abs=1e-12)


def test_robot_description_with_namespace_prefix_and_base_frame(start_node, probe, executor):
    from urdf_parser_py.urdf import URDF

    start_node("-r", "__ns:=/robot1", "-p", "frame_prefix:=robot1/", "-p", "base_frame:=base_link")
    inbox = Inbox()
    subscribe(probe, inbox, ns="/robot1")
    pub = js_publisher(probe, "/robot1/joint_states")
    stamp = (22, 0)
    assert publish_until(executor, pub, joint_state(Q, QD, stamp), lambda: inbox.with_stamp("/tf", stamp)
                         and inbox.with_stamp("/markers", stamp) and inbox["/tf_static"])
    robot = URDF.from_xml_string(robot_description(executor, probe, "/robot1/robot_description"))
    base = "robot1/base_link"
    # The URDF carries no frame_prefix, as robot_state_publisher's (RViz's TF Prefix would
    # double it); base_frame renames its root as on TF.
    assert robot.get_root() == "base_link"
    in_urdf = {c: ("base_link" if p == "pelvis" else p) for c, p in PARENT.items()}
    assert {j.child: j.parent for j in robot.joints} == in_urdf
    # joint names are not prefixed
    assert {j.name for j in robot.joints if j.type == "revolute"} == set(ref.JOINT_NAMES)
    (tf,) = inbox.with_stamp("/tf", stamp)[:1]
    edges = {t.child_frame_id: t.header.frame_id for t in tf.transforms + inbox["/tf_static"][0].transforms}
    assert edges == {"robot1/" + c: "robot1/" + p for c, p in in_urdf.items()}
    relative, _ = urdf_fk(robot, dict(zip(ref.JOINT_NAMES, Q)))
    for t in tf.transforms:
        child = t.child_frame_id[len("robot1/"):]
        close(xyz(t.transform.translation), relative[child][2])
        close(ref.matrix_from_quat(xyzw(t.transform.rotation)), relative[child][1])
    (markers,) = inbox.with_stamp("/markers", stamp)[:1]
    assert {m.header.frame_id for m in markers.markers} == {base}
    assert inbox.with_stamp("/capture_point", stamp)[0].header.frame_id == base


# --------------------------------------------------------------------------------------
# markers and the capture point
# --------------------------------------------------------------------------------------

def test_markers_and_capture_point(start_node, probe, executor):
    from urdf_parser_py.urdf import URDF

    start_node()
    inbox = Inbox()
    subscribe(probe, inbox)
    pub = js_publisher(probe)
    # without velocities the first sample has no CoM velocity: no capture point yet
    s0 = (30, 0)
    assert publish_until(executor, pub, joint_state(Q, None, s0), lambda: inbox.with_stamp("/markers", s0))
    stamp = (31, 250)
    topics = ("/markers", "/capture_point", "/com", "/link_poses", "/pendulum/pivot")
    assert publish_until(executor, pub, joint_state(Q, QD, stamp),
                         lambda: all(inbox.with_stamp(t, stamp) for t in topics) and inbox["/tf_static"])
    assert not inbox.with_stamp("/capture_point", s0)
    (first,) = inbox.with_stamp("/markers", s0)[:1]
    assert [m.action for m in first.markers if m.ns == "capture_point"] == [DELETE]

    (msg,) = inbox.with_stamp("/markers", stamp)[:1]
    markers = {(m.ns, m.id): m for m in msg.markers}
    assert len(markers) == len(msg.markers) == 13, [(m.ns, m.id) for m in msg.markers]
    for m in msg.markers:
        assert m.header.frame_id == "pelvis" and stamp_of(m) == stamp
        # the ZMP needs two samples with velocities: hidden after the first
        assert m.action == (DELETE if m.ns == "zmp" else ADD), m.ns
        assert m.lifetime.sec == 0 and m.lifetime.nanosec == 0
        # the fields we do not use arrive empty (the whole Jazzy layout deserialised)
        assert len(m.colors) == 0 and len(m.uv_coordinates) == 0 and m.text == "" and m.mesh_resource == ""
        assert m.texture_resource == "" and len(m.texture.data) == 0 and m.mesh_file.filename == ""
        assert not m.mesh_use_embedded_materials and not m.frame_locked
        assert all(x >= 0 for x in (m.scale.x, m.scale.y, m.scale.z)) and m.scale.x > 0
        assert m.color.a > 0

    # links: a LINE_STRIP each, from its joint to the next point, in the URDF's colours
    robot = URDF.from_xml_string(robot_description(executor, probe))
    colours = {mat.name: mat.color.rgba for mat in robot.materials}
    (poses,) = inbox.with_stamp("/link_poses", stamp)[:1]
    origin = {link: xyz(p.position) for link, p in zip(ref.LINKS, poses.poses)}
    static = {t.child_frame_id: xyz(t.transform.translation) for t in inbox["/tf_static"][0].transforms}
    ends = {"pelvis": (origin["right_thigh"], origin["left_thigh"])}
    for side in ref.SIDES:
        foot_r = ref.matrix_from_quat(xyzw(poses.poses[ref.LINKS.index(f"{side}_foot")].orientation))
        toe = origin[f"{side}_foot"] + foot_r @ static[f"{side}_toe"]
        ends[f"{side}_thigh"] = (origin[f"{side}_thigh"], origin[f"{side}_shank"])
        ends[f"{side}_shank"] = (origin[f"{side}_shank"], origin[f"{side}_foot"])
        ends[f"{side}_foot"] = (origin[f"{side}_foot"], toe)
    kin = ref.forward_kinematics(ROBOT, Q)
    for k, link in enumerate(ref.LINKS):
        m = markers[("links", k)]
        assert m.type == LINE_STRIP, link
        close([xyz(p) for p in m.points], ends[link])
        segment = link.split("_")[-1]
        close([m.color.r, m.color.g, m.color.b, m.color.a], colours[segment], atol=1e-6)
    close(xyz(markers[("links", 3)].points[1]), kin["points"]["right"]["toe"])

    # the CoM: a red sphere at /com
    com = markers[("com", 0)]
    assert com.type == SPHERE
    close([com.color.r, com.color.g, com.color.b, com.color.a], [1, 0, 0, 1])
    c = xyz(inbox.with_stamp("/com", stamp)[0].point)
    close(xyz(com.pose.position), c)
    # the pendulum: its pivot and the leg pivot → CoM
    pivot = xyz(inbox.with_stamp("/pendulum/pivot", stamp)[0].point)
    assert markers[("pendulum", 0)].type in (CUBE, SPHERE, CYLINDER)
    close(xyz(markers[("pendulum", 0)].pose.position), pivot)
    leg = markers[("pendulum", 1)]
    assert leg.type in (LINE_STRIP, LINE_LIST)
    close([xyz(p) for p in leg.points], [pivot, c])
    # the capture point ξ = c + ċ/ω, computed here from the reference model
    xi = capture_point(ROBOT, Q, QD)
    cp = inbox.with_stamp("/capture_point", stamp)[0]
    assert cp.header.frame_id == "pelvis"
    close(xyz(cp.point), xi)
    close(xyz(markers[("capture_point", 0)].pose.position), xi)
    # the support polygon of the thesis robot's point feet: the stance sole's centre
    close([xyz(p) for p in markers[("support_polygon", 0)].points], [pivot])


def test_markers_and_description_can_be_switched_off(start_node, probe, executor):
    start_node("-p", "publish_markers:=false", "-p", "publish_robot_description:=false")
    inbox = Inbox()
    subscribe(probe, inbox)
    pub = js_publisher(probe)
    stamp = (40, 0)
    assert publish_until(executor, pub, joint_state(Q, QD, stamp), lambda: inbox.with_stamp("/capture_point", stamp))
    spin_until(executor, lambda: False, 0.3)
    assert not inbox["/markers"]
    pubs = dict(probe.get_publisher_names_and_types_by_node(DEFAULT_NAME, "/"))
    assert "/markers" not in pubs and "/robot_description" not in pubs and "/capture_point" in pubs


# --------------------------------------------------------------------------------------
# warnings a user meets
# --------------------------------------------------------------------------------------

def test_joint_names_matching_none(start_node, probe, executor):
    from rcl_interfaces.msg import Log

    logs: list = []
    probe.create_subscription(Log, "/rosout", logs.append, latched_qos(100))
    node = start_node()
    ours = lambda: [m for m in logs if m.name == DEFAULT_NAME]  # noqa: E731
    assert spin_until(executor, lambda: ours(), TIMEOUT), "no /rosout message from the node"

    # a JointState of another robot: one throttled warning that says what to do
    from sensor_msgs.msg import JointState

    pub = js_publisher(probe)
    msg = JointState(name=["elbow", "wrist", "gripper"], position=[0.1, 0.2, 0.3])
    needle = "none of the 8 configured joints"
    for _ in range(10):
        pub.publish(msg)
        executor.spin_once(timeout_sec=0.02)
    assert publish_until(executor, pub, msg, lambda: any(needle in m.msg and m.level == Log.WARN for m in ours()))
    (line,) = [m.msg for m in ours() if needle in m.msg][:1]
    assert "right_hip_pitch" in line and "left_ankle" in line, line
    assert "elbow, wrist, gripper" in line and "config_file" in line and "joints" in line, line
    stderr = [ln for ln in node.log().splitlines() if needle in ln]
    assert len(stderr) == 1 and stderr[0].startswith("[WARN]"), stderr  # throttled: one per 2 s


# --------------------------------------------------------------------------------------
# the demo gait
# --------------------------------------------------------------------------------------

def test_demo_gait_drives_the_node_and_echoes(start_node, probe, executor, tmp_path):
    from geometry_msgs.msg import PointStamped, Vector3Stamped
    from sensor_msgs.msg import JointState

    rate = 50.0
    start_node("-r", "__ns:=/demo")
    inbox = Inbox()
    ns = "/demo"
    probe.create_subscription(JointState, ns + "/joint_states", inbox.callback("js"), 200)
    probe.create_subscription(PointStamped, ns + "/com", inbox.callback("com"), 200)
    probe.create_subscription(Vector3Stamped, ns + "/pendulum/coordinates", inbox.callback("coords"), 200)
    probe.create_subscription(PointStamped, ns + "/capture_point", inbox.callback("capture"), 200)
    demo = DemoProcess(["-r", "__ns:=/demo", "-p", f"rate:={rate}", "-p", "echo:=true", "-p", "echo_period:=0.5",
                        "-p", "period:=1.5", "-p", "hip_swing:=0.3", "-p", "knee_bend:=0.6", "-p", "sway:=0.05"],
                       tmp_path)
    try:
        assert spin_until(executor, lambda: len(inbox["com"]) > 5, TIMEOUT), (demo.stderr(), len(inbox["js"]))
        n0, t0 = len(inbox["com"]), time.monotonic()
        spin_until(executor, lambda: False, 2.5)
        arrived = (len(inbox["com"]) - n0) / (time.monotonic() - t0)
        assert 0.7 * rate < arrived < 1.3 * rate, arrived
        spin_until(executor, lambda: "torques" in demo.stdout(), 5.0)
        code, seconds = demo.stop(signal.SIGINT)
    finally:
        if demo.proc.poll() is None:
            demo.stop(signal.SIGKILL)
    assert code == 0 and seconds < 2.0, (code, seconds, demo.stderr())
    assert "received SIGINT" in demo.stderr()

    # the joint states: the configured names, positions and velocities
    js = inbox["js"]
    assert all(list(m.name) == ref.JOINT_NAMES and len(m.velocity) == 8 for m in js)
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in js]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert np.median(np.diff(stamps)) == pytest.approx(1 / rate, rel=0.2)
    q = np.array([m.position for m in js])
    assert np.max(np.abs(q[:, 0])) <= 0.3 + 1e-12 and np.max(np.abs(q[:, 1])) <= 0.05 + 1e-12
    assert np.all(q[:, 2] <= 0) and np.min(q[:, 2]) > -0.6 - 1e-12
    # the velocities are the positions' derivatives (central differences, loose)
    qd = np.array([m.velocity for m in js])
    fd = (q[2:] - q[:-2]) / (np.array(stamps[2:]) - np.array(stamps[:-2]))[:, None]
    assert np.median(np.abs(fd - qd[1:-1])) < 0.05

    # the node's outputs at the published joint states equal the reference model's
    by_stamp = {stamp_of(m): m for m in js}
    coords = {stamp_of(m): m for m in inbox["coords"]}
    capture = {stamp_of(m): m for m in inbox["capture"]}
    matched = [(by_stamp[stamp_of(c)], c) for c in inbox["com"] if stamp_of(c) in by_stamp]
    assert len(matched) > 0.9 * len(inbox["com"]) and len(matched) > 50
    for m, c in matched[:: max(1, len(matched) // 15)]:
        qm, qdm = np.array(m.position), np.array(m.velocity)
        close(xyz(c.point), ref.com(ROBOT, qm))
        close(xyz(coords[stamp_of(m)].vector), ref.pendulum_state(ROBOT, qm)["coords"][2:])
        close(xyz(capture[stamp_of(m)].point), capture_point(ROBOT, qm, qdm))

    # the echo: one line per echo_period with the node's numbers, and the torques
    out = demo.stdout().splitlines()
    echo = [ln for ln in out if re.match(r"^t=\d+\.\d\ds  com=\( *-?\d+\.\d{3}, *-?\d+\.\d{3}, *-?\d+\.\d{3}\)"
                                         r"  alpha=-?\d\.\d{3} phi=-?\d\.\d{3} l=\d+\.\d{3}  capture=\(", ln)]
    assert len(echo) >= 4, out
    torques = [ln for ln in out if " torques [N m] " in ln]
    assert torques, out
    names = re.findall(r" (\w+)=-?\d+\.\d{3}", torques[0].split("torques [N m]")[1])
    assert names == ref.JOINT_NAMES, torques[0]


def test_demo_gait_duration_and_bad_parameters(tmp_path):
    demo = DemoProcess(["-p", "duration:=0.8", "-p", "rate:=20"], tmp_path)
    try:
        demo.proc.wait(10)
    finally:
        code, _ = demo.stop()
    assert code == 0, demo.stderr()
    assert "duration of 0.8 s reached" in demo.stderr()
    assert re.search(r"published 1\d JointStates", demo.stderr()), demo.stderr()

    bad_config = tmp_path / "robot.yaml"
    bad_config.write_text((REPO / "config" / "thesis.yaml").read_text().replace("foot_com: 0.25", "foot_com: 0.75"))
    for args, env, needle in [
        (["-p", "rate:=-5"], {}, "rate"),
        (["-p", "period:=0"], {}, "period"),
        (["-p", "echo:=maybe"], {}, "echo"),
        (["-p", "config_file:=/nonexistent/robot.yaml"], {}, "/nonexistent/robot.yaml"),
        (["-p", f"config_file:={bad_config}"], {}, "foot_com"),
        (["-r", "__ns:=/9bad"], {}, "namespace"),
        ([], {"ROS_DOMAIN_ID": "banana"}, "ROS_DOMAIN_ID"),
    ]:
        require_loopback_netns()
        done = subprocess.run([str(demo_binary()), "--ros-args", *args], capture_output=True, text=True,
                              timeout=10, env={**os.environ, **env})
        lines = (done.stdout + done.stderr).splitlines()
        assert done.returncode != 0, (args, lines)
        errors = [ln for ln in lines if ln.startswith(("[FATAL]", "[ERROR]"))]
        assert len(errors) == 1 and needle in errors[0], (args, lines)
