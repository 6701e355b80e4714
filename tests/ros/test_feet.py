"""How the robot stands, measured: the feet's force/torque sensors (``foot_wrenches``) on
real rclpy publishers of geometry_msgs/WrenchStamped, and what the node makes of them —
``contacts`` with hysteresis, ``left_foot/cop``, ``right_foot/cop``, the measured ``zmp``
and the pendulum's pivot at the stance foot's CoP — on Bolt, the 29-joint humanoid and the
thesis robot.

Every expected value is computed here in numpy from link poses the node does not give:
Pinocchio's (tests/data/gold/urdf/gold2.json) for the URDF robots, the independent
reference model (tests/ros/reference_model.py) for the thesis robot. The CoP and the ZMP
are checked both against the closed form and by their defining property (the moment of
the wrenches about them has no component in their plane).

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/netns.sh python -m pytest -q -c tests/ros/pytest.ini tests/ros/test_feet.py
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO, spin_until
from node_harness import Inbox, stamp_of, xyz
from test_node import Q as THESIS_Q, TIMEOUT, close, js_publisher

GOLD_DIR = REPO / "tests" / "data" / "gold" / "urdf"
GOLD2 = json.loads((GOLD_DIR / "gold2.json").read_text())
G = 9.80665  # the URDF robots' gravity (the node's: standard gravity)
SIDES = ("left", "right")


def urdf_poses(path, q):
    """Every link's pose (R, p) in the root frame: the URDF's joint origins and axes
    composed at the joint positions `q` (revolute, continuous, prismatic, fixed)."""
    import xml.etree.ElementTree as ET

    def rpy(r, p, y):
        return (ref.rodrigues(np.array([0, 0, 1.0]), y) @ ref.rodrigues(np.array([0, 1.0, 0]), p)
                @ ref.rodrigues(np.array([1.0, 0, 0]), r))

    joints = {}
    for j in ET.parse(path).getroot().findall("joint"):
        o = j.find("origin")
        xyz_ = [float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy_ = [float(x) for x in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        axis = j.find("axis")
        axis = np.array([float(x) for x in (axis.get("xyz") if axis is not None else "1 0 0").split()])
        joints[j.find("child").get("link")] = (j.get("name"), j.get("type"), j.find("parent").get("link"),
                                               rpy(*rpy_), np.array(xyz_), axis / np.linalg.norm(axis))
    poses = {}

    def pose(link):
        if link in poses:
            return poses[link]
        if link not in joints:
            poses[link] = (np.eye(3), np.zeros(3))
            return poses[link]
        name, kind, parent, R0, t0, axis = joints[link]
        Rp, tp = pose(parent)
        R, t = Rp @ R0, Rp @ t0 + tp
        if kind in ("revolute", "continuous"):
            R = R @ ref.rodrigues(axis, q[name])
        elif kind == "prismatic":
            t = t + R @ axis * q[name]
        poses[link] = (R, t)
        return poses[link]

    for j in joints:
        pose(j)
    return poses


class Robot:
    """One robot: its node arguments, its joint positions, and the root-frame poses of the
    frames the test names (the feet and the sensors)."""

    def __init__(self, name):
        self.name = name
        if name == "thesis":
            model = ref.Robot()
            kin = ref.forward_kinematics(model, THESIS_Q)
            self.args = []
            self.values = {n: float(THESIS_Q[i]) for i, n in enumerate(ref.JOINT_NAMES)}
            self.mass, self.gravity, self.root = model.total_mass, model.gravity, "pelvis"
            self.poses = {}
            for side in SIDES:
                R = kin["link_rotation"][f"{side}_foot"]
                ankle, toe = kin["points"][side]["ankle"], kin["points"][side]["toe"]
                self.poses[f"{side}_foot"] = (R, ankle)
                # the sole: the foot's frame moved to the foot's centre (pivot foot_centre)
                self.poses[f"{side}_sole"] = (R, 0.5 * (ankle + toe))
            self.feet = ("left_sole", "right_sole")
            self.sensors = ("left_foot", "right_foot")
        else:
            gold = GOLD2[name]
            self.feet = {"bolt": ("FL_FOOT", "FR_FOOT"), "simple_humanoid_classical": ("l_ankle", "r_ankle")}[name]
            # Bolt's sensors sit in the lower legs (a frame that is not the foot's); the
            # humanoid's in the ankles.
            self.sensors = {"bolt": ("FL_LOWER_LEG", "FR_LOWER_LEG"), "simple_humanoid_classical": self.feet}[name]
            path = GOLD_DIR / gold["file"]
            self.args = ["-p", f"config_file:={path}",
                         "-p", f"left_foot_frame:={self.feet[0]}", "-p", f"right_foot_frame:={self.feet[1]}"]
            # A standing pose: every joint a little off zero, the soles near level.
            self.values = {n: 0.15 * math.sin(1.7 * k + 0.4) for k, n in enumerate(gold["joints"])}
            self.mass, self.gravity, self.root = gold["mass"], G, gold["root"]
            self.poses = urdf_poses(path, self.values)
            # The forward kinematics here against Pinocchio's at a gold configuration.
            case = gold["cases"][1]
            for link, pose in urdf_poses(path, case["q"]).items():
                want = case["links"][link]
                close(pose[1], want["position"], atol=1e-12)
                close(pose[0], ref.matrix_from_quat(np.asarray(want["orientation"])), atol=1e-12)
        self.weight = self.mass * self.gravity

    def foot(self, side):
        return self.poses[self.feet[SIDES.index(side)]]

    def sensor(self, side):
        return self.poses[self.sensors[SIDES.index(side)]]

    def joint_state(self, stamp):
        from sensor_msgs.msg import JointState

        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        msg.name = list(self.values)
        msg.position = [float(self.values[n]) for n in msg.name]
        return msg


def wrench_msg(frame, force, torque, stamp):
    from geometry_msgs.msg import WrenchStamped

    m = WrenchStamped()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = (float(v) for v in force)
    m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z = (float(v) for v in torque)
    return m


def sensor_reading(robot, side, normal, shear, moment):
    """A wrench in the sensor's frame whose root-frame force has the normal (z) component
    `normal` and horizontal `shear`, with the root-frame moment `moment` about the sensor."""
    R, _ = robot.sensor(side)
    f_root = np.array([shear[0], shear[1], normal])
    return R.T @ f_root, R.T @ np.asarray(moment, dtype=float)


def expected(robot, readings):
    """From sensor-frame readings {side: (f, τ)}: per side the root-frame wrench about its
    sensor origin and normal force, each CoP on its sole plane, and the ZMP on the floor
    through the lower foot."""
    out = {}
    for side, (f, t) in readings.items():
        R, o = robot.sensor(side)
        out[side] = dict(point=o, force=R @ f, torque=R @ t)
        out[side]["normal"] = out[side]["force"][2]
    for side in SIDES:
        Rf, c = robot.foot(side)
        n = Rf[:, 2]
        w = out[side]
        tau_c = w["torque"] + np.cross(w["point"] - c, w["force"])
        out[side]["cop"] = c + np.cross(n, tau_c) / (n @ w["force"])
        out[side]["sole_normal"] = n
    lower = min(SIDES, key=lambda s: robot.foot(s)[1][2])
    p = robot.foot(lower)[1]
    F = sum(out[s]["force"] for s in SIDES)
    tau = sum(out[s]["torque"] + np.cross(out[s]["point"] - p, out[s]["force"]) for s in SIDES)
    out["zmp"] = p + np.cross([0.0, 0.0, 1.0], tau) / F[2]
    out["floor"] = p
    return out


def in_plane_moment(wrenches, point, normal):
    m = sum(w["torque"] + np.cross(w["point"] - point, w["force"]) for w in wrenches)
    n = np.asarray(normal) / np.linalg.norm(normal)
    return m - (m @ n) * n


class Bench:
    """The node, its publishers and what it publishes."""

    def __init__(self, start_node, probe, executor, robot, *more):
        from biped_dynamics_interfaces.msg import BalanceMargins, Contacts
        from geometry_msgs.msg import PointStamped, PolygonStamped, WrenchStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from visualization_msgs.msg import MarkerArray

        self.robot, self.executor = robot, executor
        self.node = start_node(*robot.args, "-p", "foot_wrenches:=true", *more)
        self.inbox = Inbox()
        for topic, ty in [("/contacts", Contacts), ("/left_foot/cop", PointStamped), ("/right_foot/cop", PointStamped),
                          ("/zmp", PointStamped), ("/pendulum/pivot", PointStamped), ("/com", PointStamped),
                          ("/capture_point", PointStamped), ("/support_polygon", PolygonStamped),
                          ("/balance_margins", BalanceMargins)]:
            probe.create_subscription(ty, topic, self.inbox.callback(topic), 50)
        # MarkerArray has no header: its own list, by the markers' stamp
        self.markers = []
        probe.create_subscription(MarkerArray, "/markers", self.markers.append, 50)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.wrench_pubs = {s: probe.create_publisher(WrenchStamped, f"/{s}_foot/wrench", qos) for s in SIDES}
        self.js = js_publisher(probe)

    def wrench(self, side, frame, force, torque, stamp):
        self.wrench_pubs[side].publish(wrench_msg(frame, force, torque, stamp))

    def step(self, stamp, readings, frames=None, wrench_stamp=None):
        """Publishes both feet's readings, then the JointState at `stamp` until its
        contacts arrive; returns the messages stamped `stamp`."""
        frames = frames or dict(zip(SIDES, self.robot.sensors))
        for side, (f, t) in readings.items():
            self.wrench(side, frames[side], f, t, wrench_stamp or stamp)
        # The wrenches go first: a JointState is resolved with the latest ones.
        spin_until(self.executor, lambda: False, 0.2)
        js = self.robot.joint_state(stamp)
        ok = spin_until(self.executor, lambda: self.inbox.with_stamp("/contacts", stamp), TIMEOUT,
                        every=lambda: self.js.publish(js), every_period=0.1)
        assert ok, f"no contacts for the JointState at {stamp}\n{self.node.log()}"
        spin_until(self.executor, lambda: False, 0.2)  # the other outputs of that JointState
        got = {t: self.inbox.with_stamp(t, stamp) for t in self.inbox.messages}
        got["/markers"] = [a for a in self.markers if a.markers and stamp_of(a.markers[0]) == stamp]
        return got

    def warm_up(self, readings):
        """Until the wrench publishers are matched: the contacts say "force"."""
        for k in range(40):
            got = self.step((1, k), readings)
            if got["/contacts"][-1].source == "force":
                return
        raise AssertionError("the wrenches never reached the node")


ADD, DELETE, SPHERE, ARROW = 0, 2, 2, 0  # visualization_msgs/Marker


def check_measured(got, want, robot):
    c = got["/contacts"][-1]
    assert c.header.frame_id == robot.root and c.source == "force" and c.zmp_source == "force"
    close([c.left_normal_force, c.right_normal_force], [want["left"]["normal"], want["right"]["normal"]], atol=1e-9)
    for side in SIDES:
        if getattr(c, f"{side}_in_contact"):
            cop = got[f"/{side}_foot/cop"]
            assert cop, f"no CoP for the {side} foot in contact"
            p = xyz(cop[-1].point)
            close(p, want[side]["cop"], atol=1e-9)
            # on its sole plane, and no in-plane moment about it
            assert abs((p - robot.foot(side)[1]) @ want[side]["sole_normal"]) < 1e-9
            assert np.linalg.norm(in_plane_moment([want[side]], p, want[side]["sole_normal"])) < 1e-7
        else:
            assert not got.get(f"/{side}_foot/cop"), f"a CoP for the {side} foot out of contact"
    z = xyz(got["/zmp"][-1].point)
    close(z, want["zmp"], atol=1e-9)
    assert abs(z[2] - want["floor"][2]) < 1e-12
    assert np.linalg.norm(in_plane_moment([want["left"], want["right"]], z, [0, 0, 1])) < 1e-7
    return c


@pytest.mark.parametrize("robot_name", ["bolt", "simple_humanoid_classical", "thesis"])
def test_contacts_cop_and_zmp_with_hysteresis(start_node, probe, executor, robot_name):
    robot = Robot(robot_name)
    w = robot.weight
    # in contact above 0.3 m g, out below 0.1 m g
    bench = Bench(start_node, probe, executor, robot, "-p", "contact_load_on:=0.3", "-p", "contact_load_off:=0.1",
                  "-p", "foot_wrench_max_age:=0.5")
    right = sensor_reading(robot, "right", 0.6 * w, (0.02 * w, -0.01 * w), (0.3, -0.2, 0.05))
    bench.warm_up({"left": sensor_reading(robot, "left", 0.2 * w, (0, 0), (0, 0, 0)), "right": right})
    # The left foot's normal force through the band both ways: (load, in contact after).
    sequence = [(0.2, False), (0.4, True), (0.2, True), (0.05, False), (0.2, False), (0.5, True)]
    for k, (load, want_left) in enumerate(sequence):
        left = sensor_reading(robot, "left", load * w, (-0.01 * w, 0.03 * w), (-0.2, 0.4 * load, 0.01))
        readings = {"left": left, "right": right}
        got = bench.step((10 + k, 0), readings)
        want = expected(robot, readings)
        c = check_measured(got, want, robot)
        assert (c.left_in_contact, c.right_in_contact) == (want_left, True), (k, load)
        # The pivot: the stance foot's CoP. The right foot carries the robot alone, and
        # stays the stance while both are in contact.
        close(xyz(got["/pendulum/pivot"][-1].point), want["right"]["cop"], atol=1e-9)
    assert bench.node.running()


def test_stale_and_malformed_wrenches_are_dropped_by_name(start_node, probe, executor):
    robot = Robot("bolt")
    w = robot.weight
    bench = Bench(start_node, probe, executor, robot, "-p", "foot_wrench_max_age:=0.5")
    readings = {s: sensor_reading(robot, s, 0.5 * w, (0, 0), (0.01, -0.02, 0)) for s in SIDES}
    bench.warm_up(readings)
    want = expected(robot, readings)
    got = bench.step((20, 0), readings)
    check_measured(got, want, robot)
    # NaN, and a frame the robot does not have: dropped, the latest good wrench stays.
    bench.wrench("left", robot.sensors[0], (math.nan, 0, 10), (0, 0, 0), (20, 100))
    bench.wrench("right", "no_such_link", (0, 0, 10), (0, 0, 0), (20, 100))
    got = bench.step((20, 200_000_000), {})
    check_measured(got, want, robot)
    spin_until(executor, lambda: False, 2.1)  # past the throttle of the warm-up's lines
    # A JointState 3 s after the latest wrenches (the sensors stopped): stale, nothing
    # measured is published from them. The contacts are the kinematics', no CoP, and the
    # ZMP is the model's: the robot at rest (the same positions throughout), so the CoM's
    # projection on the floor through the lower foot. The other outputs as ever.
    stamp = (23, 0)
    got = bench.step(stamp, {})
    c = got["/contacts"][-1]
    assert c.source == "kinematics" and math.isnan(c.left_normal_force) and math.isnan(c.right_normal_force)
    assert c.zmp_source == "model"
    lower = min(SIDES, key=lambda s: robot.foot(s)[1][2])
    assert getattr(c, f"{lower}_in_contact")
    for topic in ["/left_foot/cop", "/right_foot/cop"]:
        assert not got.get(topic), f"{topic} from stale wrenches"
    assert got["/com"], "the com of the JointState with stale wrenches"
    com = xyz(got["/com"][-1].point)
    assert got["/zmp"], "no model ZMP while the wrenches are stale"
    z = xyz(got["/zmp"][-1].point)
    close(z, [com[0], com[1], robot.foot(lower)[1][2]], atol=1e-9)
    assert np.linalg.norm(z - want["zmp"]) > 1e-4, "the measured ZMP again"
    # the markers: the ZMP's follows the model's, the feet's are gone
    assert got["/markers"], "no markers for the JointState with stale wrenches"
    markers = got["/markers"][-1]
    by_ns = {(m.ns, m.id): m for m in markers.markers}
    close(xyz(by_ns[("zmp", 0)].pose.position), z, atol=1e-9)
    assert all(by_ns[(ns, k)].action == DELETE for ns in ("cop", "force") for k in (0, 1))
    # the pivot falls back to the lower foot's contact point
    close(xyz(got["/pendulum/pivot"][-1].point), robot.foot(lower)[1], atol=1e-9)
    # and fresh wrenches bring the measurement back
    got = bench.step((24, 0), readings)
    check_measured(got, want, robot)
    log = bench.node.log().splitlines()

    def lines(needle):
        return [line for line in log if line.startswith("[WARN]") and needle in line]

    nan = lines("dropped a wrench on /left_foot/wrench")
    assert len(nan) == 1 and "finite" in nan[0] and "nan" in nan[0].lower(), nan
    frame = lines("dropped a wrench on /right_foot/wrench")
    assert len(frame) == 1 and "'no_such_link'" in frame[0] and "FR_FOOT" in frame[0], frame
    for side in SIDES:
        stale = lines(f"the latest wrench on /{side}_foot/wrench is")
        assert len(stale) == 1 and "older than the JointState" in stale[0] and "0.5 s" in stale[0], stale
        assert "ZMP from the model" in stale[0], stale
    # the return to the sensors is said, after the stale lines
    last_stale = max(i for i, line in enumerate(log) if "older than the JointState" in line)
    fresh = [line for line in log[last_stale:] if line.startswith("[INFO]") and "fresh wrenches on" in line]
    assert len(fresh) == 1 and "/left_foot/wrench" in fresh[0] and "measured" in fresh[0], log


def test_the_sign_flip_and_a_reversed_sensor(start_node, probe, executor):
    """foot_wrench_sign -1: sensors that report the foot's wrench on the ground give the
    same outputs negated; unflipped, such a sensor pulls the foot and is said to."""
    robot = Robot("bolt")
    w = robot.weight
    bench = Bench(start_node, probe, executor, robot, "-p", "foot_wrench_sign:=-1.0")
    readings = {s: sensor_reading(robot, s, (0.4 if s == "left" else 0.6) * w, (0.01 * w, 0), (0.02, -0.01, 0.0))
                for s in SIDES}
    reversed_ = {s: (-f, -t) for s, (f, t) in readings.items()}
    bench.warm_up(reversed_)
    got = bench.step((30, 0), reversed_)
    c = check_measured(got, expected(robot, readings), robot)
    assert c.left_in_contact and c.right_in_contact
    # The ground's wrench given to this node: the normal force is negative, flagged once.
    got = bench.step((31, 0), readings)
    c = got["/contacts"][-1]
    assert c.source == "force" and not c.left_in_contact and not c.right_in_contact
    close([c.left_normal_force, c.right_normal_force], [-0.4 * w, -0.6 * w], atol=1e-9)
    assert not got.get("/zmp") and not got.get("/left_foot/cop")
    pulls = [line for line in bench.node.log().splitlines() if "pulls the foot into the ground" in line]
    assert len(pulls) == 2 and all("foot_wrench_sign" in line for line in pulls), pulls


def test_the_pivot_stays_at_the_contact_point_without_pivot_from_cop(start_node, probe, executor):
    robot = Robot("thesis")
    w = robot.weight
    bench = Bench(start_node, probe, executor, robot, "-p", "pivot_from_cop:=false")
    readings = {"left": sensor_reading(robot, "left", 0.02 * w, (0, 0), (0, 0, 0)),
                "right": sensor_reading(robot, "right", 0.9 * w, (0, 0), (0.5, -0.3, 0))}
    bench.warm_up(readings)
    got = bench.step((40, 0), readings)
    want = expected(robot, readings)
    check_measured(got, want, robot)
    # the right foot carries the robot: its sole centre, not its CoP
    close(xyz(got["/pendulum/pivot"][-1].point), robot.foot("right")[1], atol=1e-9)
    assert np.linalg.norm(want["right"]["cop"] - robot.foot("right")[1]) > 1e-3


def test_ros2_topic_echo_contacts_from_the_kinematics(start_node):
    """The real ros2 CLI on Bolt without sensors: `ros2 topic pub` of a configuration,
    `ros2 topic echo` of `contacts`: the lower foot, the other when within the band."""

    from conftest import require_loopback_netns
    from test_ros2_tools import echo_while_publishing, yaml_list

    require_loopback_netns()
    robot = Robot("bolt")
    heights = {s: robot.foot(s)[1][2] for s in SIDES}
    lower = min(SIDES, key=heights.get)
    gap = abs(heights["left"] - heights["right"])
    assert gap > 1e-3
    for band, both in [(0.5 * gap, False), (2.0 * gap, True)]:
        node = start_node(*robot.args, "-p", f"contact_height_band:={band}")
        names = list(robot.values)
        msg = "{name: [" + ", ".join(names) + "], position: " + yaml_list([robot.values[n] for n in names]) + "}"
        try:
            m = echo_while_publishing(msg, "/contacts", "biped_dynamics_interfaces/msg/Contacts")
        finally:
            node.stop()
        assert m["header"]["frame_id"] == robot.root
        assert m["source"] == "kinematics" and m["zmp_source"] == "model"
        assert m[f"{lower}_in_contact"] is True
        other = "right" if lower == "left" else "left"
        assert m[f"{other}_in_contact"] is both, (band, gap, m)
        assert all(str(m[f"{s}_normal_force"]).lower() == "nan" or math.isnan(float(m[f"{s}_normal_force"]))
                   for s in SIDES), m


def test_best_effort_readers_under_remapped_names(start_node, probe, executor):
    """The readers are best effort (a best-effort sensor driver matches them as a reliable
    one does) and their names relative: remapped, the wrenches come from the new names."""
    from biped_dynamics_interfaces.msg import Contacts
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from node_harness import DEFAULT_NAME

    robot = Robot("bolt")
    w = robot.weight
    start_node(*robot.args, "-p", "foot_wrenches:=true", "-r", "left_foot/wrench:=/ft/left", "-r", "__ns:=/bolt")
    inbox = Inbox()
    probe.create_subscription(Contacts, "/bolt/contacts", inbox.callback("/bolt/contacts"), 50)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    pubs = {"left": probe.create_publisher(WrenchStamped, "/ft/left", best_effort),
            "right": probe.create_publisher(WrenchStamped, "/bolt/right_foot/wrench", best_effort)}
    js = js_publisher(probe, "/bolt/joint_states")
    readings = {s: sensor_reading(robot, s, (0.3 if s == "left" else 0.7) * w, (0, 0), (0, 0, 0)) for s in SIDES}
    stamp = (50, 0)
    msgs = {s: wrench_msg(robot.sensors[SIDES.index(s)], f, t, stamp) for s, (f, t) in readings.items()}

    def send():
        for s in SIDES:
            pubs[s].publish(msgs[s])
        js.publish(robot.joint_state(stamp))

    def measured():
        return any(m.source == "force" for m in inbox.with_stamp("/bolt/contacts", stamp))

    assert spin_until(executor, measured, TIMEOUT, every=send, every_period=0.1)
    c = [m for m in inbox.with_stamp("/bolt/contacts", stamp) if m.source == "force"][-1]
    want = expected(robot, readings)
    close([c.left_normal_force, c.right_normal_force], [want["left"]["normal"], want["right"]["normal"]], atol=1e-9)
    def readers(topic):
        return [i for i in probe.get_subscriptions_info_by_topic(topic) if i.node_name == DEFAULT_NAME]

    for topic in ["/ft/left", "/bolt/right_foot/wrench"]:
        # The graph (the node's ros_discovery_info) may come after the data has flowed.
        assert spin_until(executor, lambda: readers(topic), TIMEOUT), topic
        (info,) = readers(topic)
        assert info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT, topic
    assert not [i for i in probe.get_subscriptions_info_by_topic("/bolt/left_foot/wrench") if i.node_name == DEFAULT_NAME]


def line_length(m):
    a, b = (xyz(p) for p in m.points)
    return np.linalg.norm(b - a)


@pytest.mark.parametrize("robot_name", ["bolt", "simple_humanoid_classical"])
def test_cop_and_force_markers_against_numpy(start_node, probe, executor, robot_name):
    """The markers of the feet (root frame, like the other markers): a sphere at each loaded
    foot's CoP (ns `cop`, id 0 left, 1 right) and an arrow from it along the ground's force
    (ns `force`), as long as the robot's longest link line for the robot's weight; the foot
    out of contact has neither (DELETE)."""
    robot = Robot(robot_name)
    w = robot.weight
    bench = Bench(start_node, probe, executor, robot, "-p", "foot_wrench_max_age:=0.5")
    readings = {"left": sensor_reading(robot, "left", 0.7 * w, (0.05 * w, -0.08 * w), (0.02 * w, -0.01 * w, 0.003 * w)),
                "right": sensor_reading(robot, "right", 0.02 * w, (0, 0), (0, 0, 0))}
    bench.warm_up(readings)
    got = bench.step((60, 0), readings)
    want = expected(robot, readings)
    c = check_measured(got, want, robot)
    assert c.left_in_contact and not c.right_in_contact
    assert got["/markers"], bench.node.log()
    markers = got["/markers"][-1].markers
    by = {(m.ns, m.id): m for m in markers}
    assert all(m.header.frame_id == robot.root for m in markers)
    assert [(m.ns, m.id) for m in markers[-4:]] == [("cop", 0), ("cop", 1), ("force", 0), ("force", 1)]
    sphere, arrow = by[("cop", 0)], by[("force", 0)]
    assert (sphere.type, sphere.action, arrow.type, arrow.action) == (SPHERE, ADD, ARROW, ADD)
    close(xyz(sphere.pose.position), want["left"]["cop"], atol=1e-9)
    # the scale: the longest of the links' lines (rigid: the same in every configuration)
    longest = max(line_length(m) for m in markers if m.ns in ("links", "joints"))
    start, end = (xyz(p) for p in arrow.points)
    close(start, want["left"]["cop"], atol=1e-9)
    close(end, want["left"]["cop"] + want["left"]["force"] * longest / w, atol=1e-9)
    assert np.linalg.norm(end - start) > 0.5 * longest
    assert by[("cop", 1)].action == DELETE and by[("force", 1)].action == DELETE
    # the right foot loaded too: both drawn
    readings["right"] = sensor_reading(robot, "right", 0.4 * w, (-0.02 * w, 0.01 * w), (0, 0.01 * w, 0))
    got = bench.step((61, 0), readings)
    want = expected(robot, readings)
    check_measured(got, want, robot)
    by = {(m.ns, m.id): m for m in got["/markers"][-1].markers}
    for k, side in enumerate(SIDES):
        close(xyz(by[("cop", k)].pose.position), want[side]["cop"], atol=1e-9)
        start, end = (xyz(p) for p in by[("force", k)].points)
        close([start, end], [want[side]["cop"], want[side]["cop"] + want[side]["force"] * longest / w], atol=1e-9)


def rz(a):
    return ref.rodrigues(np.array([0.0, 0.0, 1.0]), a)


def test_with_the_imu_cops_and_zmp_are_in_the_footprint_frame(start_node, probe, executor):
    """use_imu with the sensors: "up" is gravity's, and the contacts, the CoPs and the ZMP
    come in the gravity-aligned footprint frame `com` is published in. Expected in numpy:
    the world is the IMU's (the root turned by its orientation), the footprint REP-120's
    (z up, x along the base's heading, origin between the feet's contact points on the
    floor through the lower one: both feet carry the robot here)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    robot = Robot("simple_humanoid_classical")
    w = robot.weight
    bench = Bench(start_node, probe, executor, robot, "-p", "use_imu:=true", "-p", "foot_wrench_max_age:=0.5")
    quat = np.array([0.06, -0.09, 0.3, 1.0])
    quat /= np.linalg.norm(quat)
    imu = Imu()
    imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = (float(v) for v in quat)
    imu_pub = probe.create_publisher(Imu, "/imu", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    # the orientation first: JointStates wait for it
    spin_until(executor, lambda: False, 1.0, every=lambda: imu_pub.publish(imu), every_period=0.1)
    readings = {"left": sensor_reading(robot, "left", 0.55 * w, (0.04 * w, 0.02 * w), (0.01 * w, -0.02 * w, 0.002 * w)),
                "right": sensor_reading(robot, "right", 0.45 * w, (-0.03 * w, 0.01 * w), (-0.015 * w, 0.01 * w, 0))}
    for k in range(40):
        imu_pub.publish(imu)
        got = bench.step((70, k), readings)
        if got["/contacts"] and got["/contacts"][-1].source == "force":
            break
    else:
        raise AssertionError(f"never measured with the IMU\n{bench.node.log()}")
    got = bench.step((71, 0), readings)
    R = ref.matrix_from_quat(quat)  # world_R_root
    # root-frame wrenches about the sensors' origins, turned into the world
    world = {}
    for side, (f, t) in readings.items():
        Rs, o = robot.sensor(side)
        world[side] = dict(point=R @ o, force=R @ Rs @ f, torque=R @ Rs @ t)
    contact = {s: R @ robot.foot(s)[1] for s in SIDES}
    heading = math.atan2(R[1, 0], R[0, 0])
    origin = np.array([0.5 * (contact["left"][0] + contact["right"][0]), 0.5 * (contact["left"][1] + contact["right"][1]),
                       min(contact[s][2] for s in SIDES)])

    def footprint(p_world):
        return rz(heading).T @ (p_world - origin)

    c = got["/contacts"][-1]
    assert c.header.frame_id == "base_footprint" and c.source == "force" and c.zmp_source == "force"
    assert c.left_in_contact and c.right_in_contact
    close([c.left_normal_force, c.right_normal_force], [world[s]["force"][2] for s in SIDES], atol=1e-9)
    assert got["/com"][-1].header.frame_id == "base_footprint"
    for side in SIDES:
        # the CoP on the sole plane (normal: the foot's z), no in-plane moment about it
        Rf, p = robot.foot(side)
        n, pw = R @ Rf[:, 2], contact[side]
        ws = world[side]
        tau = ws["torque"] + np.cross(ws["point"] - pw, ws["force"])
        cop = pw + np.cross(n, tau) / (n @ ws["force"])
        msg = got[f"/{side}_foot/cop"][-1]
        assert msg.header.frame_id == "base_footprint"
        close(xyz(msg.point), footprint(cop), atol=1e-9)
    # the ZMP on gravity's horizontal through the lower foot: z = 0 in the footprint frame
    lower = min(SIDES, key=lambda s: contact[s][2])
    p = contact[lower]
    F = sum(world[s]["force"] for s in SIDES)
    tau = sum(world[s]["torque"] + np.cross(world[s]["point"] - p, world[s]["force"]) for s in SIDES)
    zmp = p + np.cross([0.0, 0.0, 1.0], tau) / F[2]
    msg = got["/zmp"][-1]
    assert msg.header.frame_id == "base_footprint"
    close(xyz(msg.point), footprint(zmp), atol=1e-9)
    close(msg.point.z, 0.0, atol=1e-12)
    # the root frame's ZMP would be elsewhere: the tilt matters
    root_zmp = expected(robot, readings)["zmp"]
    assert np.linalg.norm(footprint(R @ root_zmp) - footprint(zmp)) > 1e-3


def test_double_support_polygon_and_margins_from_the_sensors(start_node, probe, executor):
    """Both feet loaded: the support polygon is the convex hull of both sole rectangles
    (sole_length × sole_width about sole_offset in each foot frame) on the floor through
    the lower foot, and the margins of the capture point and of the measured ZMP are their
    signed distances to it, in numpy."""
    from test_support import numpy_hull, numpy_signed_distance

    robot = Robot("simple_humanoid_classical")
    w = robot.weight
    length, width, offset = 0.22, 0.1, np.array([0.03, 0.01, -0.04])
    bench = Bench(start_node, probe, executor, robot, "-p", f"sole_length:={length}", "-p", f"sole_width:={width}",
                  "-p", f"sole_offset:=[{', '.join(map(str, offset))}]", "-p", "foot_wrench_max_age:=0.5")
    readings = {"left": sensor_reading(robot, "left", 0.5 * w, (0, 0), (0.01 * w, -0.005 * w, 0)),
                "right": sensor_reading(robot, "right", 0.5 * w, (0, 0), (-0.008 * w, 0.004 * w, 0))}
    bench.warm_up(readings)
    got = bench.step((80, 0), readings)
    want = expected(robot, readings)
    c = check_measured(got, want, robot)
    assert c.left_in_contact and c.right_in_contact
    corners = []
    for side in SIDES:
        R, t = robot.foot(side)
        corners += [t + R @ (offset + [sx * length / 2, sy * width / 2, 0.0]) for sx, sy in
                    [(1, 1), (-1, 1), (-1, -1), (1, -1)]]
    hull = numpy_hull(corners)
    assert len(hull) > 4, "both soles make the hull"
    poly = got["/support_polygon"][-1]
    assert poly.header.frame_id == robot.root
    pts = np.array([[p.x, p.y, p.z] for p in poly.polygon.points])
    assert len(pts) == len(hull), (pts, hull)
    close(pts[:, 2], [want["floor"][2]] * len(pts), atol=1e-6)
    shift = int(np.argmin(np.linalg.norm(hull - pts[0, :2], axis=1)))
    close(pts[:, :2], np.roll(hull, -shift, axis=0), atol=1e-6)
    margins = got["/balance_margins"][-1]
    xi = xyz(got["/capture_point"][-1].point)
    close(margins.capture_point_margin, numpy_signed_distance(hull, xi), atol=1e-9)
    close(margins.zmp_margin, numpy_signed_distance(hull, want["zmp"]), atol=1e-9)
    assert margins.zmp_margin > 0, "the ZMP between both feet"
