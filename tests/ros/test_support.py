"""How the robot stands on its feet, through the node on real rclpy: the model `zmp`
(at rest under the CoM; for a motion, from Pinocchio 4.1's centroidal momentum rate in
tests/data/gold/urdf/gold2.json), the `support_polygon` and `balance_margins` against an
independent numpy computation from the gold link poses, and `standing_torques` against
`~/joint_torques` and a static equilibrium rebuilt in numpy from the URDF's inertials.

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/netns.sh python -m pytest -q -c tests/ros/pytest.ini tests/ros/test_support.py
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO
from node_harness import DEFAULT_NAME, Inbox
from test_node import call, close, js_publisher, publish_until

GOLD_DIR = REPO / "tests" / "data" / "gold" / "urdf"
GOLD2 = json.loads((GOLD_DIR / "gold2.json").read_text())
G = 9.80665
FEET = {"bolt": ("FL_FOOT", "FR_FOOT"), "simple_humanoid_classical": ("l_ankle", "r_ankle")}


def joint_state(values: dict, velocities: dict | None, stamp):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.name = list(values)
    msg.position = [float(values[n]) for n in msg.name]
    if velocities is not None:
        msg.velocity = [float(velocities[n]) for n in msg.name]
    return msg


def xyz(p):
    return np.array([p.x, p.y, p.z])


def start_robot(start_node, robot, *more):
    """Single support from the kinematics (no height band: the references here are those of
    the stance foot alone; two feet are the contacts tests' and the engine's tests')."""
    left, right = FEET[robot]
    return start_node("-p", f"config_file:={GOLD_DIR / GOLD2[robot]['file']}", "-p", f"left_foot_frame:={left}",
                      "-p", f"right_foot_frame:={right}", "-p", "contact_height_band:=0.0", *more)


def subscribe(probe, inbox, *topics):
    from biped_dynamics_interfaces.msg import BalanceMargins
    from geometry_msgs.msg import PointStamped, PolygonStamped
    from sensor_msgs.msg import JointState

    types = {"/zmp": PointStamped, "/com": PointStamped, "/capture_point": PointStamped,
             "/pendulum/pivot": PointStamped, "/support_polygon": PolygonStamped,
             "/balance_margins": BalanceMargins, "/standing_torques": JointState}
    for t in topics:
        probe.create_subscription(types[t], t, inbox.callback(t), 50)


def publish_pair(executor, pub, first, second, done, timeout=15.0):
    """Publishes two samples, in order, until `done`: the second is differenced against the
    first (a lone sample lost before discovery would leave the next one nothing to differ
    from)."""
    from conftest import spin_until

    def both():
        pub.publish(first)
        pub.publish(second)

    return spin_until(executor, done, timeout, every=both, every_period=0.1)


def lower_foot(case, robot):
    left, right = FEET[robot]
    zl, zr = case["links"][left]["position"][2], case["links"][right]["position"][2]
    return left if zl <= zr else right


def floor_z(case, robot):
    return min(case["links"][f]["position"][2] for f in FEET[robot])


@pytest.mark.parametrize("robot", ["bolt", "simple_humanoid_classical", "thesis"])
def test_static_zmp_is_under_the_com(start_node, probe, executor, robot):
    """q̇ = q̈ = 0 (two samples at rest): the ZMP is the CoM's projection on the floor
    through the lower foot's contact point (the pendulum's pivot with stance auto)."""
    inbox = Inbox()
    subscribe(probe, inbox, "/zmp", "/com", "/pendulum/pivot")
    if robot == "thesis":
        node = start_node()
        q = dict(zip(ref.JOINT_NAMES, [0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2]))
        floor = None
    else:
        node = start_robot(start_node, robot)
        case = GOLD2[robot]["cases"][1]
        q = case["q"]
        floor = floor_z(case, robot)
    zero = {n: 0.0 for n in q}
    pub = js_publisher(probe)
    stamp = (20, 1_000_000)
    assert publish_pair(executor, pub, joint_state(q, zero, (20, 0)), joint_state(q, zero, stamp),
                        lambda: inbox.with_stamp("/zmp", stamp) and inbox.with_stamp("/com", stamp)
                         and inbox.with_stamp("/pendulum/pivot", stamp)), node.log()
    zmp, com = xyz(inbox.with_stamp("/zmp", stamp)[0].point), xyz(inbox.with_stamp("/com", stamp)[0].point)
    pivot = xyz(inbox.with_stamp("/pendulum/pivot", stamp)[0].point)
    if floor is not None:
        close(pivot[2], floor, atol=1e-12)
    close(zmp, [com[0], com[1], pivot[2]], atol=1e-12)
    assert "ZMP source model" in node.log(), node.log()


@pytest.mark.parametrize("robot", ["bolt", "simple_humanoid_classical"])
def test_model_zmp_of_a_motion_against_numpy(start_node, probe, executor, robot):
    """Two samples 1 ms apart whose velocities differ by q̈ dt: the node's q̈ is the case's,
    and its ZMP the one numpy computes from Pinocchio's ṗ and ḣ_G for (q, q̇, q̈)."""
    gold = GOLD2[robot]
    node = start_robot(start_node, robot)
    inbox = Inbox()
    subscribe(probe, inbox, "/zmp")
    pub = js_publisher(probe)
    dt = 1e-3
    m = gold["mass"]
    for k, case in enumerate(gold["cases"]):
        before = {n: case["qd"][n] - dt * case["qdd"][n] for n in case["qd"]}
        first, second = (30 + 2 * k, 0), (30 + 2 * k, 1_000_000)
        assert publish_pair(executor, pub, joint_state(case["q"], before, first),
                            joint_state(case["q"], case["qd"], second), lambda: inbox.with_stamp("/zmp", second)), \
            node.log()
        got = xyz(inbox.with_stamp("/zmp", second)[0].point)
        c = np.asarray(case["com"])
        f = np.asarray(case["momentum_fixed"]["linear_rate"]) + np.array([0, 0, m * G])
        n = np.asarray(case["momentum_fixed"]["angular_rate"])
        z0 = floor_z(case, robot)
        h = c[2] - z0
        want = [c[0] - (h * f[0] + n[1]) / f[2], c[1] - (h * f[1] - n[0]) / f[2], z0]
        close(got, want, atol=1e-6)


def sole_corners(case, foot, length, width, offset):
    link = case["links"][foot]
    R, t = ref.matrix_from_quat(np.asarray(link["orientation"])), np.asarray(link["position"])
    return [t + R @ (np.asarray(offset) + [sx * length / 2, sy * width / 2, 0.0]) for sx, sy in
            [(1, 1), (-1, 1), (-1, -1), (1, -1)]]


def numpy_hull(points):
    """Gift wrapping (Jarvis march), counter-clockwise."""
    pts = np.unique(np.round(np.asarray(points, float)[:, :2], 12), axis=0)
    if len(pts) < 3:
        return pts
    start = min(range(len(pts)), key=lambda i: (pts[i][0], pts[i][1]))
    hull, i = [], start
    while True:
        hull.append(pts[i])
        j = (i + 1) % len(pts)
        for k in range(len(pts)):
            a, b = pts[j] - pts[i], pts[k] - pts[i]
            cross = a[0] * b[1] - a[1] * b[0]
            if cross < 0 or (cross == 0 and np.linalg.norm(b) > np.linalg.norm(a)):
                j = k
        i = j
        if i == start:
            return np.asarray(hull)


def numpy_signed_distance(hull, p):
    p = np.asarray(p[:2], float)
    if len(hull) == 1:
        return -np.linalg.norm(p - hull[0])
    edges = [(hull[i], hull[(i + 1) % len(hull)]) for i in range(len(hull) if len(hull) > 2 else 1)]
    seg = []
    for a, b in edges:
        t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1)
        seg.append(np.linalg.norm(p - (a + t * (b - a))))
    if len(hull) > 2:
        # inside a convex polygon: the distance to the nearest edge's line
        lines = [((b - a)[0] * (p - a)[1] - (b - a)[1] * (p - a)[0]) / np.linalg.norm(b - a) for a, b in edges]
        if min(lines) >= 0:
            return min(lines)
    return -min(seg)


@pytest.mark.parametrize("robot, double", [("bolt", False), ("simple_humanoid_classical", False),
                                           ("bolt", True), ("simple_humanoid_classical", True)])
def test_support_polygon_and_margins_against_numpy(start_node, probe, executor, robot, double):
    """The soles of the feet in contact (the humanoid: rectangles from the parameters; Bolt:
    point feet) projected on the floor, their hull and the margins of the published capture
    point and ZMP, in numpy. Single support: the lower foot (no height band); double
    support: both feet, within a height band wider than any gap of the gold poses."""
    gold = GOLD2[robot]
    length, width, offset = 0.2, 0.1, [0.02, -0.01, -0.05]
    more = ["-p", f"sole_length:={length}", "-p", f"sole_width:={width}", "-p",
            f"sole_offset:=[{', '.join(map(str, offset))}]"] if robot != "bolt" else []
    if double:
        more += ["-p", "contact_height_band:=10.0"]
    node = start_robot(start_node, robot, *more)
    inbox = Inbox()
    subscribe(probe, inbox, "/support_polygon", "/balance_margins", "/capture_point", "/zmp")
    pub = js_publisher(probe)
    # the capture point needs the CoM above the floor (random poses may hold the legs up)
    cases = [c for c in gold["cases"] if c["com"][2] > floor_z(c, robot)]
    assert cases
    for k, case in enumerate(cases):
        first, second = (50 + k, 0), (50 + k, 2_000_000)
        topics = ("/support_polygon", "/balance_margins", "/capture_point", "/zmp")
        assert publish_pair(executor, pub, joint_state(case["q"], case["qd"], first),
                            joint_state(case["q"], case["qd"], second),
                            lambda: all(inbox.with_stamp(t, second) for t in topics)), node.log()
        poly = inbox.with_stamp("/support_polygon", second)[0]
        assert poly.header.frame_id == gold["root"]
        got = np.array([[p.x, p.y, p.z] for p in poly.polygon.points])
        feet = FEET[robot] if double else [lower_foot(case, robot)]
        if robot == "bolt":
            corners = [np.asarray(case["links"][foot]["position"]) for foot in feet]
        else:
            corners = [c for foot in feet for c in sole_corners(case, foot, length, width, offset)]
        hull = numpy_hull(corners)
        if double:
            assert len(hull) == 2 if robot == "bolt" else len(hull) > 4, hull
        assert len(got) == len(hull), (got, hull)
        close(got[:, 2], [floor_z(case, robot)] * len(got), atol=1e-6)
        # the same vertices, counter-clockwise from any start
        shift = int(np.argmin(np.linalg.norm(hull - got[0, :2], axis=1)))
        close(got[:, :2], np.roll(hull, -shift, axis=0), atol=1e-6)
        margins = inbox.with_stamp("/balance_margins", second)[0]
        xi = xyz(inbox.with_stamp("/capture_point", second)[0].point)
        zmp = xyz(inbox.with_stamp("/zmp", second)[0].point)
        close(margins.capture_point_margin, numpy_signed_distance(hull, xi), atol=1e-9)
        close(margins.zmp_margin, numpy_signed_distance(hull, zmp), atol=1e-9)
    assert node.running()


@pytest.mark.parametrize("offset, inside", [(0.0, True), (0.5, False)])
def test_margins_change_sign_across_the_sole(start_node, probe, executor, offset, inside):
    """At rest the capture point is the CoM's projection: a sole under it gives a positive
    margin, one shifted 0.5 m forward a negative one."""
    gold = GOLD2["simple_humanoid_classical"]
    zeros = {n: 0.0 for n in gold["joints"]}
    node = start_robot(start_node, "simple_humanoid_classical", "-p", "sole_length:=0.3", "-p", "sole_width:=0.3",
                       "-p", f"sole_offset:=[{offset}, 0.0, 0.0]", "-p", "stance_side:=left")
    inbox = Inbox()
    subscribe(probe, inbox, "/balance_margins")
    pub = js_publisher(probe)
    stamp = (60, 0)
    assert publish_until(executor, pub, joint_state(zeros, zeros, stamp),
                         lambda: inbox.with_stamp("/balance_margins", stamp)), node.log()
    m = inbox.with_stamp("/balance_margins", stamp)[0].capture_point_margin
    assert (m > 0) == inside and m != 0, m


def test_markers_of_the_zmp_and_the_polygon(start_node, probe, executor):
    """The ZMP marker at /zmp, the polygon's outline through /support_polygon's vertices and
    back to the first (root frame: no IMU)."""
    from visualization_msgs.msg import MarkerArray

    gold = GOLD2["simple_humanoid_classical"]
    case = gold["cases"][2]
    node = start_robot(start_node, "simple_humanoid_classical", "-p", "sole_length:=0.2", "-p", "sole_width:=0.1")
    inbox = Inbox()
    subscribe(probe, inbox, "/zmp", "/support_polygon")
    probe.create_subscription(MarkerArray, "/markers", inbox.callback("/markers"), 10)
    pub = js_publisher(probe)
    first, second = (90, 0), (90, 1_000_000)
    marked = lambda: [m for m in inbox["/markers"] if m.markers and stamp_of_marker(m) == second]
    assert publish_pair(executor, pub, joint_state(case["q"], case["qd"], first), joint_state(case["q"], case["qd"], second),
                        lambda: marked() and inbox.with_stamp("/zmp", second)
                        and inbox.with_stamp("/support_polygon", second)), node.log()
    by_ns = {m.ns: m for m in marked()[0].markers}
    zmp = by_ns["zmp"]
    assert zmp.action == 0 and zmp.header.frame_id == gold["root"]
    close(xyz(zmp.pose.position), xyz(inbox.with_stamp("/zmp", second)[0].point))
    outline = [xyz(p) for p in by_ns["support_polygon"].points]
    vertices = [[p.x, p.y, p.z] for p in inbox.with_stamp("/support_polygon", second)[0].polygon.points]
    close(outline, vertices + vertices[:1], atol=1e-6)


def stamp_of_marker(m):
    s = m.markers[0].header.stamp
    return (s.sec, s.nanosec)


def link_inertials(path):
    """(mass, CoM in the link frame) of every link of the URDF."""
    out = {}
    for link in ET.parse(path).getroot().findall("link"):
        i = link.find("inertial")
        if i is None:
            continue
        o = i.find("origin")
        c = [float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        out[link.get("name")] = (float(i.find("mass").get("value")), np.asarray(c))
    return out


def static_reference(path, case, joints, foot):
    """Standing on `foot` (a flat contact), at rest, base upright: the joint torques from
    the static equilibrium of the two sides of each joint. The ground carries the whole
    weight, the wrench (F, N) = (M g z, Σ c_b × m_b g z) at the root; a joint holds the
    gravity of the bodies below it, less the ground's wrench when the foot is below it."""
    from test_balance import Tree

    tree = Tree(path)
    bodies = []
    for name, (m, c) in link_inertials(path).items():
        link = case["links"][name]
        R, t = ref.matrix_from_quat(np.asarray(link["orientation"])), np.asarray(link["position"])
        bodies.append((name, m, t + R @ c))
    up = np.array([0.0, 0.0, G])
    F = sum(m * up for _, m, _ in bodies)
    N = sum(np.cross(c, m * up) for _, m, c in bodies)
    tau = []
    for name in joints:
        j = tree.joints[name]
        link = case["links"][j["child"]]
        R, o = ref.matrix_from_quat(np.asarray(link["orientation"])), np.asarray(link["position"])
        u = R @ j["axis"]
        held = sum(np.cross(c - o, m * up) for b, m, c in bodies if tree.supports(name, b))
        t = u @ held
        if tree.supports(name, foot):
            t -= u @ (N - np.cross(o, F))
        tau.append(t)
    return np.asarray(tau)


@pytest.mark.parametrize("robot", ["bolt", "simple_humanoid_classical"])
def test_standing_torques_equal_the_service_and_the_static_equilibrium(start_node, probe, executor, robot):
    from biped_dynamics_interfaces.srv import JointTorques

    gold = GOLD2[robot]
    path = GOLD_DIR / gold["file"]
    left = FEET[robot][0]
    node = start_robot(start_node, robot, "-p", "publish_standing_torques:=true", "-p", "stance_side:=left")
    inbox = Inbox()
    subscribe(probe, inbox, "/standing_torques")
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    pub = js_publisher(probe)
    for k, case in enumerate(gold["cases"]):
        zeros = {n: 0.0 for n in case["q"]}
        stamp = (70 + k, 0)
        assert publish_until(executor, pub, joint_state(case["q"], zeros, stamp),
                             lambda: inbox.with_stamp("/standing_torques", stamp)), node.log()
        msg = inbox.with_stamp("/standing_torques", stamp)[0]
        assert list(msg.name) == gold["joints"] and not msg.position and not msg.velocity
        resp = call(executor, client, JointTorques.Request(use_current_state=True, floating_base=True, contacts=[left]))
        assert resp.success, resp.message
        close(msg.effort, resp.effort, atol=1e-12)
        want = static_reference(path, case, gold["joints"], left)
        close(msg.effort, want, atol=1e-9 * max(1.0, gold["mass"] * G))
        assert np.abs(want).max() > 1e-3
    assert "standing torques on /standing_torques" in node.log(), node.log()


def test_standing_torques_are_off_by_default(start_node, probe, executor):
    node = start_robot(start_node, "bolt")
    from conftest import spin_until
    assert spin_until(executor, lambda: "/zmp" in dict(probe.get_topic_names_and_types()), 15.0), node.log()
    topics = dict(probe.get_topic_names_and_types())
    assert "/standing_torques" not in topics
    assert topics["/support_polygon"] == ["geometry_msgs/msg/PolygonStamped"]
    assert topics["/balance_margins"] == ["biped_dynamics_interfaces/msg/BalanceMargins"]


def test_bad_sole_parameters_are_refused_by_name(start_node):
    node = start_robot(start_node, "bolt", "-p", "sole_length:=0.2")
    assert node.wait_exit() != 0
    lines = [l for l in node.log().splitlines() if "sole_width" in l]
    assert len(lines) == 1 and "sole_length" in lines[0], node.log()


def test_ros2_topic_echo_balance_margins(start_node):
    """The real ros2 CLI: `ros2 topic pub` of the humanoid at rest (every sample the same
    stamp: no joint accelerations, so no ZMP margin), `ros2 topic echo` of the margins
    against numpy's for the capture point (at rest, the CoM's projection)."""

    from conftest import require_loopback_netns
    from test_ros2_tools import echo_while_publishing, yaml_list

    require_loopback_netns()
    gold = GOLD2["simple_humanoid_classical"]
    case = gold["cases"][0]
    start_robot(start_node, "simple_humanoid_classical", "-p", "sole_length:=0.25", "-p", "sole_width:=0.12",
                "-p", "stance_side:=right")
    names = gold["joints"]
    msg = ("{name: [" + ", ".join(names) + "], position: " + yaml_list([case["q"][n] for n in names])
           + ", velocity: " + yaml_list([0.0] * len(names)) + "}")
    m = echo_while_publishing(msg, "/balance_margins", "biped_dynamics_interfaces/msg/BalanceMargins")
    assert m["header"]["frame_id"] == gold["root"]
    hull = numpy_hull(sole_corners(case, "r_ankle", 0.25, 0.12, [0.0, 0.0, 0.0]))
    close(m["capture_point_margin"], numpy_signed_distance(hull, case["com"]), atol=1e-9)
    assert math.isnan(float(m["zmp_margin"])), m


def test_with_the_imu_everything_is_on_the_gravity_aligned_footprint(start_node, probe, executor):
    """use_imu: the ZMP, the polygon and the margins in base_footprint (z up, origin on the
    floor under the lower foot); at rest the ZMP is under the CoM, on the floor (z = 0), and
    Bolt's point-foot polygon is the lower foot's contact point."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    from conftest import spin_until

    gold = GOLD2["bolt"]
    case = gold["cases"][3]
    node = start_robot(start_node, "bolt", "-p", "use_imu:=true")
    inbox = Inbox()
    subscribe(probe, inbox, "/zmp", "/com", "/support_polygon", "/pendulum/pivot")
    pub = js_publisher(probe)
    imu_pub = probe.create_publisher(Imu, "/imu", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    imu = Imu()
    b = case["base_pose"]
    imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = b[3:7]
    zeros = {n: 0.0 for n in case["q"]}
    first, second = (95, 0), (95, 1_000_000)
    msgs = [joint_state(case["q"], zeros, first), joint_state(case["q"], zeros, second)]

    def all_three():
        imu_pub.publish(imu)
        for m in msgs:
            pub.publish(m)

    topics = ("/zmp", "/com", "/support_polygon", "/pendulum/pivot")
    assert spin_until(executor, lambda: all(inbox.with_stamp(t, second) for t in topics), 15.0, every=all_three,
                      every_period=0.1), node.log()
    zmp, com = inbox.with_stamp("/zmp", second)[-1], inbox.with_stamp("/com", second)[-1]
    poly = inbox.with_stamp("/support_polygon", second)[-1]
    pivot = xyz(inbox.with_stamp("/pendulum/pivot", second)[-1].point)
    assert zmp.header.frame_id == poly.header.frame_id == com.header.frame_id == "base_footprint"
    close(xyz(zmp.point), [com.point.x, com.point.y, 0.0], atol=1e-12)
    (p,) = poly.polygon.points
    close([p.x, p.y, p.z], pivot, atol=1e-6)
    close(pivot[2], 0.0, atol=1e-12)
