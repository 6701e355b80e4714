"""How the robot stands, through the node on real rclpy: the `centroidal_momentum` topic
against Pinocchio 4.1 (tests/data/gold/urdf/gold2.json, `momentum_fixed` and
`momentum_floating`), and `~/joint_torques` with contacts against Pinocchio's contact
inverse dynamics (`contact_one`, `contact_two`) and against the equation of motion
rebuilt here in numpy from the gold link poses and the URDF's joint axes.

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/netns.sh python -m pytest -q -c tests/ros/pytest.ini tests/ros/test_balance.py
"""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO
from node_harness import DEFAULT_NAME, Inbox
from test_node import call, close, js_publisher, publish_until

GOLD_DIR = REPO / "tests" / "data" / "gold" / "urdf"
GOLD2 = json.loads((GOLD_DIR / "gold2.json").read_text())


def joint_state(values: dict, velocities: dict | None, stamp):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.name = list(reversed(list(values)))
    msg.position = [float(values[n]) for n in msg.name]
    if velocities is not None:
        msg.velocity = [float(velocities[n]) for n in msg.name]
    return msg


def momentum_of(m):
    return [m.linear.x, m.linear.y, m.linear.z], [m.angular.x, m.angular.y, m.angular.z]


def subscribe_momentum(probe, inbox):
    from biped_dynamics_interfaces.msg import CentroidalMomentum
    from geometry_msgs.msg import Vector3Stamped

    probe.create_subscription(CentroidalMomentum, "/centroidal_momentum", inbox.callback("/centroidal_momentum"), 50)
    probe.create_subscription(Vector3Stamped, "/com_velocity", inbox.callback("/com_velocity"), 50)


@pytest.mark.parametrize("robot", ["bolt", "simple_humanoid_classical", "random_mimic_tree"])
def test_centroidal_momentum_matches_pinocchio(start_node, probe, executor, robot):
    gold = GOLD2[robot]
    node = start_node("-p", f"config_file:={GOLD_DIR / gold['file']}")
    inbox = Inbox()
    subscribe_momentum(probe, inbox)
    pub = js_publisher(probe)
    for k, case in enumerate(gold["cases"]):
        stamp = (40 + k, 7)
        assert publish_until(executor, pub, joint_state(case["q"], case["qd"], stamp),
                             lambda: inbox.with_stamp("/centroidal_momentum", stamp)), node.log()
        (m,) = inbox.with_stamp("/centroidal_momentum", stamp)[:1]
        assert m.header.frame_id == gold["root"]
        linear, angular = momentum_of(m)
        want = case["momentum_fixed"]
        close(linear, want["linear"])
        close(angular, want["angular"])
    # positions only: the velocities are differences; the same positions again, at rest
    stamp = (60, 0)
    case = gold["cases"][0]
    pub.publish(joint_state(case["q"], None, stamp))
    assert publish_until(executor, pub, joint_state(case["q"], None, (61, 0)),
                         lambda: inbox.with_stamp("/centroidal_momentum", (61, 0))), node.log()
    close(momentum_of(inbox.with_stamp("/centroidal_momentum", (61, 0))[0]), [[0.0] * 3, [0.0] * 3])
    assert "/centroidal_momentum" in node.log().split("publishes", 1)[1].split("\n", 1)[0], node.log()


def test_centroidal_momentum_with_the_imu_counts_the_base_rate(start_node, probe, executor):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    gold = GOLD2["bolt"]
    node = start_node("-p", f"config_file:={GOLD_DIR / gold['file']}", "-p", "left_foot_frame:=FL_FOOT",
                      "-p", "right_foot_frame:=FR_FOOT", "-p", "use_imu:=true")
    inbox = Inbox()
    subscribe_momentum(probe, inbox)
    pub = js_publisher(probe)
    imu_pub = probe.create_publisher(Imu, "/imu", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    for k, case in enumerate(gold["cases"]):
        b, v = case["base_pose"], case["base_velocity"]
        imu = Imu()
        imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = b[3:7]
        imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = v[3:6]
        stamp = (70 + k, 0)
        msg = joint_state(case["q"], case["qd"], stamp)

        def both():
            imu_pub.publish(imu)
            pub.publish(msg)

        from conftest import spin_until
        # The Imu and the JointState come on two readers: the first JointState of a case may
        # still meet the previous case's Imu; after a few rounds both are this case's.
        assert spin_until(executor, lambda: len(inbox.with_stamp("/centroidal_momentum", stamp)) >= 4
                          and len(inbox.with_stamp("/com_velocity", stamp)) >= 4, 15.0, every=both,
                          every_period=0.1), node.log()
        m = inbox.with_stamp("/centroidal_momentum", stamp)[-1]
        assert m.header.frame_id == "base_footprint"
        linear, angular = momentum_of(m)
        # the world's angular momentum about the CoM (Pinocchio, base turning at the
        # IMU's rate), in the footprint frame: z up, x along the base's heading
        R = ref.matrix_from_quat(np.asarray(b[3:7]))
        yaw = math.atan2(R[1, 0], R[0, 0])
        c, s = math.cos(yaw), math.sin(yaw)
        footprint_R_world = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        close(angular, footprint_R_world @ np.asarray(case["momentum_floating"]["angular"]))
        cv = inbox.with_stamp("/com_velocity", stamp)[-1]
        close(linear, gold["mass"] * np.array([cv.vector.x, cv.vector.y, cv.vector.z]), atol=1e-12)


# ---- joint_torques with contacts ----------------------------------------------------------

class Tree:
    """The URDF's joints (parent, child, type, axis), for the numpy equation of motion."""

    def __init__(self, path):
        root = ET.parse(path).getroot()
        self.joints = {}
        for j in root.findall("joint"):
            axis = j.find("axis")
            self.joints[j.get("name")] = dict(
                type=j.get("type"), parent=j.find("parent").get("link"), child=j.find("child").get("link"),
                axis=np.array([float(x) for x in (axis.get("xyz") if axis is not None else "1 0 0").split()]))
        self.parent_of = {j["child"]: j["parent"] for j in self.joints.values()}

    def supports(self, joint, link):
        """Is `link` in the subtree below `joint`?"""
        child = self.joints[joint]["child"]
        while link is not None:
            if link == child:
                return True
            link = self.parent_of.get(link)
        return False


def root_wrench(case, frame, f, n):
    """A wrench in `frame` (about its origin) moved to the root frame, root origin."""
    link = case["links"][frame]
    R, p = ref.matrix_from_quat(np.asarray(link["orientation"])), np.asarray(link["position"])
    force = R @ f
    return force, R @ n + np.cross(p, force)


def equation_of_motion_residual(tree, case, joints, effort, contacts):
    """[base_wrench; tau_floating] (Pinocchio: M a + h) − ([0; τ] + Σ J_cᵀ f_c), the contacts'
    J_cᵀ f_c from the gold link poses: the base rows are the sum of the wrenches at the
    root, joint j's row the power of the wrenches below it on its motion subspace."""
    F, N = np.zeros(3), np.zeros(3)
    root_wrenches = []
    for frame, (f, n) in contacts.items():
        rf, rn = root_wrench(case, frame, np.asarray(f, float), np.asarray(n, float))
        F, N = F + rf, N + rn
        root_wrenches.append((frame, rf, rn))
    base = np.asarray(case["base_wrench"]) - np.concatenate([F, N])
    rows = []
    for name, tau in zip(joints, effort):
        j = tree.joints[name]
        link = case["links"][j["child"]]
        R, p = ref.matrix_from_quat(np.asarray(link["orientation"])), np.asarray(link["position"])
        u = R @ j["axis"]
        carried = 0.0
        for frame, rf, rn in root_wrenches:
            if tree.supports(name, frame):
                carried += u @ rf if j["type"] == "prismatic" else u @ (rn - np.cross(p, rf))
        rows.append(case["tau_floating"][name] - tau - carried)
    return np.concatenate([base, rows])


def torques_request(case, names, contacts, **more):
    from biped_dynamics_interfaces.srv import JointTorques
    from geometry_msgs.msg import Accel, Point, Pose, Quaternion, Twist, Vector3

    bp, bv, ba = case["base_pose"], case["base_velocity"], case["base_acceleration"]
    return JointTorques.Request(
        name=names, position=[case["q"][n] for n in names], velocity=[case["qd"][n] for n in names],
        acceleration=[case["qdd"][n] for n in names], floating_base=True,
        base_pose=Pose(position=Point(x=bp[0], y=bp[1], z=bp[2]), orientation=Quaternion(x=bp[3], y=bp[4], z=bp[5], w=bp[6])),
        base_velocity=Twist(linear=Vector3(x=bv[0], y=bv[1], z=bv[2]), angular=Vector3(x=bv[3], y=bv[4], z=bv[5])),
        base_acceleration=Accel(linear=Vector3(x=ba[0], y=ba[1], z=ba[2]), angular=Vector3(x=ba[3], y=ba[4], z=ba[5])),
        contacts=contacts, **more)


def wrenches_of(resp, frames):
    assert len(resp.contact_wrenches) == len(frames), resp
    return {f: ([w.force.x, w.force.y, w.force.z], [w.torque.x, w.torque.y, w.torque.z])
            for f, w in zip(frames, resp.contact_wrenches)}


@pytest.mark.parametrize("robot", ["bolt", "simple_humanoid_classical"])
def test_joint_torques_with_contacts_match_pinocchio_and_the_equation_of_motion(start_node, probe, executor, robot):
    from biped_dynamics_interfaces.srv import JointTorques

    gold = GOLD2[robot]
    tree = Tree(GOLD_DIR / gold["file"])
    node = start_node("-p", f"config_file:={GOLD_DIR / gold['file']}")
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    names = list(reversed(gold["joints"]))
    scale = gold["mass"] * 9.80665
    for case in gold["cases"]:
        for which in ("contact_one", "contact_two"):
            want = case[which]
            frames = want["frames"]
            resp = call(executor, client, torques_request(case, names, frames))
            assert resp.success, resp.message
            assert ("exact" if which == "contact_one" else "least-norm") in resp.message, resp.message
            assert list(resp.name) == names
            close(resp.effort, [want["tau"][n] for n in names], atol=1e-9 * max(1.0, scale))
            got = wrenches_of(resp, frames)
            for f in frames:
                close(got[f][0], want["contacts"][f]["force"], atol=1e-9 * max(1.0, scale))
                close(got[f][1], want["contacts"][f]["torque"], atol=1e-9 * max(1.0, scale))
            w = resp.base_wrench
            assert [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z] == [0.0] * 6
            residual = equation_of_motion_residual(tree, case, names, resp.effort, got)
            assert np.abs(residual).max() <= 1e-9 * max(1.0, scale), (which, residual)
    assert node.running()


def test_joint_torques_from_the_current_state_keep_the_feet_at_rest(start_node, probe, executor):
    """use_current_state with a contact: the base velocity is the one that keeps the foot at
    rest, from Pinocchio's local Jacobian of the foot's body (gold2 `jacobians`, FL_LOWER_LEG,
    to which FL_FOOT is fixed) solved in numpy; the torques equal those of an explicit
    request with that base velocity."""
    from biped_dynamics_interfaces.srv import JointTorques
    from geometry_msgs.msg import Twist, Vector3

    gold = GOLD2["bolt"]
    node = start_node("-p", f"config_file:={GOLD_DIR / gold['file']}")
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    pub = js_publisher(probe)
    names = list(gold["joints"])
    inbox = Inbox()
    subscribe_momentum(probe, inbox)
    cases = [c for c in gold["cases"] if any(j["frame"] == "FL_LOWER_LEG" for j in c["jacobians"])]
    assert cases
    for k, case in enumerate(cases):
        stamp = (80 + k, 0)
        assert publish_until(executor, pub, joint_state(case["q"], case["qd"], stamp),
                             lambda: inbox.with_stamp("/centroidal_momentum", stamp)), node.log()
        (jac,) = [j for j in case["jacobians"] if j["frame"] == "FL_LOWER_LEG" and j["reference"] == "local"]
        J = np.asarray(jac["matrix"])
        qd = np.array([case["qd"][c] for c in jac["columns"][6:]])
        v = np.linalg.solve(J[:, :6], -J[:, 6:] @ qd)
        current = torques_request(case, names, ["FL_FOOT"], use_current_state=True)
        current.name, current.position, current.velocity = [], [], []
        current.base_velocity = Twist()  # ignored
        got = call(executor, client, current)
        assert got.success and "base velocity from the contacts at rest" in got.message, got.message
        explicit = torques_request(case, names, ["FL_FOOT"])
        explicit.base_velocity = Twist(linear=Vector3(x=v[0], y=v[1], z=v[2]), angular=Vector3(x=v[3], y=v[4], z=v[5]))
        want = call(executor, client, explicit)
        assert want.success, want.message
        close(got.effort, want.effort)
        close([[w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z] for w in got.contact_wrenches],
              [[w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z] for w in want.contact_wrenches])
        # and the request's own base velocity would give other torques
        explicit.base_velocity = Twist()
        assert np.abs(np.asarray(call(executor, client, explicit).effort) - got.effort).max() > 1e-6


def rpy_matrix(r, p, y):
    return ref.rodrigues(np.array([0, 0, 1.0]), y) @ ref.rodrigues(np.array([0, 1.0, 0]), p) @ ref.rodrigues(
        np.array([1.0, 0, 0]), r)


def links_at_zero(path):
    """Every link's pose in the root frame with all joints at 0: the URDF's origins composed."""
    root = ET.parse(path).getroot()
    joints = {}
    for j in root.findall("joint"):
        o = j.find("origin")
        xyz = [float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(x) for x in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        joints[j.find("child").get("link")] = (j.find("parent").get("link"), rpy_matrix(*rpy), np.array(xyz))

    def pose(link):
        if link not in joints:
            return np.eye(3), np.zeros(3)
        parent, R, t = joints[link]
        Rp, tp = pose(parent)
        return Rp @ R, Rp @ t + tp

    out = {}
    for link in [l.get("name") for l in root.findall("link")]:
        R, t = pose(link)
        out[link] = {"position": list(t), "orientation": list(ref.quat_from_matrix(R))}
    return out


def torque_difference_residual(tree, case, joints, a, b):
    """Two answers (effort, wrenches) for the same motion: the joint rows of the equation of
    motion give τ_a − τ_b = Σ J_cᵀ (f_b − f_a), the base rows Σ X*_c (f_a − f_b) = 0."""
    zero = dict(case, base_wrench=[0.0] * 6, tau_floating={n: 0.0 for n in joints})
    (ta, wa), (tb, wb) = a, b
    diff = {f: (np.asarray(wa[f][0]) - wb[f][0], np.asarray(wa[f][1]) - wb[f][1]) for f in wa}
    return equation_of_motion_residual(tree, zero, joints, np.asarray(ta) - tb, diff)


def test_joint_torques_under_friction_and_soles(start_node, probe, executor):
    """Standing straight on both ankles, the base accelerating sideways, with μ and soles:
    the QP's wrenches push, stay in the pyramid and keep their CoP in the sole, where the
    least-norm ones do not; both answers are the same motion (the equation of motion's rows
    in numpy from the URDF). A CoP that no sole can hold, or too little friction, is refused
    naming the foot or the friction; so are bad contacts, friction and soles."""
    from biped_dynamics_interfaces.srv import JointTorques

    gold = GOLD2["simple_humanoid_classical"]
    path = GOLD_DIR / gold["file"]
    tree = Tree(path)
    node = start_node("-p", f"config_file:={path}")
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    names = list(gold["joints"])
    zeros = {n: 0.0 for n in names}
    case = dict(q=zeros, qd=zeros, qdd=zeros, links=links_at_zero(path), base_pose=[0, 0, 1.0, 0, 0, 0, 1.0],
                base_velocity=[0.0] * 6, base_acceleration=[0, 1.0, 0, 0, 0, 0])
    frames = ["l_ankle", "r_ankle"]
    mu, length, width = 0.5, 0.2, 0.1
    resp = call(executor, client, torques_request(case, names, frames, mu=mu, sole_length=length, sole_width=width))
    assert resp.success and "QP" in resp.message, resp.message
    got = wrenches_of(resp, frames)
    tol = 1e-9 * gold["mass"] * 9.80665
    for f, (force, torque) in got.items():
        fx, fy, fz = force
        nx, ny, _ = torque
        assert fz >= -tol and abs(fx) <= mu * fz + tol and abs(fy) <= mu * fz + tol, (f, force)
        assert abs(ny) <= length / 2 * fz + tol and abs(nx) <= width / 2 * fz + tol, (f, torque)
    free = call(executor, client, torques_request(case, names, frames))
    assert free.success, free.message
    free_w = wrenches_of(free, frames)
    assert any(abs(nx) > width / 2 * fz for (_, _, fz), (nx, _, _) in free_w.values()), free_w
    residual = torque_difference_residual(tree, case, names, (resp.effort, got), (free.effort, free_w))
    assert np.abs(residual).max() <= 1e-6, [(n, r) for n, r in zip(["base"] * 6 + names, residual) if abs(r) > 1e-6]
    # with limits the least-norm answer already meets, the answer is the least-norm one
    loose = call(executor, client, torques_request(case, names, frames, mu=1.0, sole_length=1.0, sole_width=1.0))
    assert loose.success and "least-norm wrenches meet every limit" in loose.message, loose.message
    close(loose.effort, free.effort)

    # impossible: one foot under a body whose CoM is between the feet (its CoP, unique, is
    # off the sole), and the soles against a base rolling fast; too little friction
    for more, needle in [
        (dict(contacts=["l_ankle"], sole_length=length, sole_width=width), "centre of pressure would leave the sole of l_ankle"),
        (dict(contacts=frames, sole_length=length, sole_width=width,
              base_acceleration_linear_y=0.0, base_acceleration_angular_x=4.0), "centre of pressure would leave the sole of l_ankle"),
        (dict(contacts=frames, mu=0.01, base_acceleration_linear_x=2.0, base_acceleration_linear_y=0.0), "friction cannot hold this motion: it needs μ ≥"),
        (dict(contacts=["l_ankle", "no_such_foot"]), "'no_such_foot' is no link or frame"),
        (dict(contacts=["l_ankle", "l_ankle"]), "more than once"),
        (dict(contacts=["l_ankle"], mu=-1.0), "mu must be"),
        (dict(contacts=["l_ankle"], mu=float("nan")), "mu must be"),
        (dict(contacts=["l_ankle"], sole_length=0.2), "sole_length and sole_width"),
        (dict(contacts=["l_ankle:point"], sole_length=0.2, sole_width=0.1), "point contact"),
        (dict(contacts=[], mu=0.5), "contacts is empty"),
        (dict(contacts=["l_ankle"], floating_base=False), "floating_base true"),
    ]:
        req = torques_request(case, names, [])
        for k, v in more.items():
            if k.startswith("base_acceleration_"):
                part, axis = k.removeprefix("base_acceleration_").split("_")
                setattr(getattr(req.base_acceleration, part), axis, v)
            else:
                setattr(req, k, v)
        r = call(executor, client, req)
        assert not r.success and needle in r.message and "\n" not in r.message, (more, r.message)
        assert list(r.contact_wrenches) == [] and list(r.effort) == []
    # and good requests are still served
    assert call(executor, client, torques_request(case, names, frames, mu=mu)).success
    assert node.running()


def test_ros2_service_call_with_contacts(start_node):
    """The real ros2 CLI: a YAML request with two contacts; the printed effort and wrenches
    against Pinocchio's least-norm contact inverse dynamics."""
    from test_ros2_tools import ros2, yaml_list

    gold = GOLD2["bolt"]
    start_node("-p", f"config_file:={GOLD_DIR / gold['file']}")
    case = gold["cases"][1]
    names = gold["joints"]
    bp, bv, ba = case["base_pose"], case["base_velocity"], case["base_acceleration"]
    v3 = lambda v: f"{{x: {v[0]!r}, y: {v[1]!r}, z: {v[2]!r}}}"  # noqa: E731
    req = (
        "{name: [" + ", ".join(names) + "], "
        f"position: {yaml_list([case['q'][n] for n in names])}, velocity: {yaml_list([case['qd'][n] for n in names])}, "
        f"acceleration: {yaml_list([case['qdd'][n] for n in names])}, floating_base: true, "
        f"base_pose: {{position: {v3(bp[:3])}, orientation: {{x: {bp[3]!r}, y: {bp[4]!r}, z: {bp[5]!r}, w: {bp[6]!r}}}}}, "
        f"base_velocity: {{linear: {v3(bv[:3])}, angular: {v3(bv[3:])}}}, "
        f"base_acceleration: {{linear: {v3(ba[:3])}, angular: {v3(ba[3:])}}}, "
        "contacts: [FL_FOOT, FR_FOOT]}"
    )
    res = ros2("service", "call", f"/{DEFAULT_NAME}/joint_torques", "biped_dynamics_interfaces/srv/JointTorques", req)
    response = res.stdout.split("response:", 1)[1]
    assert "success=True" in response, response
    m = re.search(r"effort=(?:array\('d', )?\[([^\]]*)\]", response)
    assert m, response
    close([float(x) for x in m.group(1).split(",")], [case["contact_two"]["tau"][n] for n in names])
    forces = [[float(m.group(k)) for k in (1, 2, 3)] for m in re.finditer(
        r"force=geometry_msgs\.msg\.Vector3\(x=([-+0-9.eE]+), y=([-+0-9.eE]+), z=([-+0-9.eE]+)\)", response)]
    want = case["contact_two"]["contacts"]
    # base_wrench's force (zero) first, then the two contacts'
    assert len(forces) == 3, response
    close(forces[1:], [want["FL_FOOT"]["force"], want["FR_FOOT"]["force"]])


def test_ros2_topic_echo_centroidal_momentum(start_node):
    """The real ros2 CLI: `ros2 topic pub` of a Bolt configuration with velocities,
    `ros2 topic echo` of the momentum, against Pinocchio's."""

    from conftest import require_loopback_netns
    from test_ros2_tools import echo_while_publishing, yaml_list

    require_loopback_netns()
    gold = GOLD2["bolt"]
    start_node("-p", f"config_file:={GOLD_DIR / gold['file']}")
    case = gold["cases"][2]
    names = gold["joints"]
    msg = ("{name: [" + ", ".join(names) + "], position: " + yaml_list([case["q"][n] for n in names])
           + ", velocity: " + yaml_list([case["qd"][n] for n in names]) + "}")
    m = echo_while_publishing(msg, "/centroidal_momentum", "biped_dynamics_interfaces/msg/CentroidalMomentum")
    assert m["header"]["frame_id"] == gold["root"]
    close([m["linear"][k] for k in "xyz"], case["momentum_fixed"]["linear"])
    close([m["angular"][k] for k in "xyz"], case["momentum_fixed"]["angular"])
