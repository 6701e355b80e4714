"""Gravity, not the pelvis, defines "vertical": with ``use_imu`` the node
takes the base orientation from sensor_msgs/Imu and publishes the CoM, pivot, pendulum
state and capture point in the REP-120 footprint frame, which it puts on /tf.

Every expected value here is computed from world-frame positions with the independent
reference model (tests/ros/reference_model.py): the robot's pose with the pelvis pitched
and rolled and both feet flat on the floor is solved for numerically, the world is the
IMU's (ENU), and the footprint frame is built from REP-120's words (z up, origin the
barycentre of the feet's projections, the floor at the lower sole, x along the base's
yaw or, with ``footprint_heading:=world``, east).

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/netns.sh python -m pytest -q -c tests/ros/pytest.ini tests/ros/test_imu.py
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import reference_model as ref
from conftest import spin_until
from node_harness import Inbox, run_node_to_exit, stamp_of, xyz, xyzw
from test_node import TIMEOUT, joint_state, js_publisher, subscribe_outputs

ROBOT = ref.Robot()
PIVOT = "foot_centre"
G = ROBOT.gravity
#: Both soles are on the floor, so "the lower foot" is a tie: the stance is named.
STANCE = "right"
#: The pelvis: pitched (about the thesis robot's x, its hip-pitch axis) and rolled.
PELVIS = ref.rodrigues(np.array([1.0, 0.0, 0.0]), 0.15) @ ref.rodrigues(np.array([0.0, 1.0, 0.0]), -0.1)
QD = np.array([0.4, -0.2, 0.3, 0.1, -0.3, 0.25, -0.5, 0.2])


def rz(a):
    return ref.rodrigues(np.array([0.0, 0.0, 1.0]), a)


def sole(kin, side):
    return 0.5 * (kin["points"][side]["ankle"] + kin["points"][side]["toe"])


def flat_feet_pose(pelvis):
    """Joint angles for which, with the pelvis at `pelvis` in the world, both feet are flat
    (their x and y axes horizontal) and both soles at the same height: Gauss–Newton on
    those five conditions from a bent-knee guess (the minimum-norm step keeps it near)."""
    def residual(q):
        kin = ref.forward_kinematics(ROBOT, q, base_rotation=pelvis)
        r = []
        for side in ref.SIDES:
            foot = kin["link_rotation"][f"{side}_foot"]
            r += [foot[2, 0], foot[2, 1]]
        r.append(sole(kin, "left")[2] - sole(kin, "right")[2])
        return np.array(r)

    q = np.array([0.3, 0.0, -0.5, 0.2, 0.3, 0.0, -0.5, 0.2])
    for _ in range(50):
        r = residual(q)
        if np.max(np.abs(r)) < 1e-14:
            break
        J = np.column_stack([(residual(q + 1e-7 * e) - residual(q - 1e-7 * e)) / 2e-7 for e in np.eye(8)])
        q = q - np.linalg.pinv(J) @ r
    assert np.max(np.abs(residual(q))) < 1e-12
    return q


def world_expectations(q, qd, base, omega_world, heading):
    """The pendulum from world-frame positions (the root at the origin, rotated by `base`),
    expressed in the footprint frame. Returns the expected messages' values."""
    kin = ref.forward_kinematics(ROBOT, q, base_rotation=base)
    soles = {s: sole(kin, s) for s in ref.SIDES}
    stance = STANCE
    a, c = soles[stance], kin["com"]
    d = c - a
    l = np.linalg.norm(d)
    alpha, phi_world = math.acos(d[2] / l), math.atan2(d[1], d[0])
    yaw = math.atan2(base[1, 0], base[0, 0]) if heading == "base" else 0.0
    origin = np.array([(soles["left"][0] + soles["right"][0]) / 2, (soles["left"][1] + soles["right"][1]) / 2,
                       min(soles["left"][2], soles["right"][2])])
    to_fp = lambda p: rz(yaw).T @ (p - origin)  # noqa: E731

    # The CoM over the ground with the stance pivot at rest, by the complex step through
    # the reference model, the base turning at omega_world.
    def leg(x):
        k = ref.forward_kinematics(ROBOT, x)
        return k["com"] - 0.5 * (k["points"][stance]["ankle"] + k["points"][stance]["toe"])
    v = base @ ref._directional(leg, q, qd) + np.cross(omega_world, d)
    h = c[2] - a[2]
    xi = c + v * math.sqrt(h / G)
    xi[2] = a[2]

    # Rates: central differences of the coordinates the frame reads along the motion.
    def coords_at(t):
        turn = ref.rodrigues(omega_world / np.linalg.norm(omega_world), np.linalg.norm(omega_world) * t) \
            if np.linalg.norm(omega_world) > 0 else np.eye(3)
        b = turn @ base
        dd = b @ leg(q + t * qd)
        y = math.atan2(b[1, 0], b[0, 0]) if heading == "base" else 0.0
        return np.array([math.acos(dd[2] / np.linalg.norm(dd)), math.atan2(dd[1], dd[0]) - y, np.linalg.norm(dd)])
    step = 1e-6
    rates = (coords_at(step) - coords_at(-step)) / (2 * step)
    return {
        "stance": stance, "alpha": alpha, "phi": phi_world - yaw, "phi_world": phi_world, "l": l,
        "com": to_fp(c), "pivot": to_fp(a), "com_velocity": rz(yaw).T @ v, "capture_point": to_fp(xi),
        "rates": rates, "root_com": base.T @ c, "root_origin": base.T @ origin, "yaw": yaw,
    }


def imu_message(orientation, omega_body=None):
    from sensor_msgs.msg import Imu

    m = Imu()
    m.header.frame_id = "imu_link"
    m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = (float(v) for v in ref.quat_from_matrix(orientation))
    if omega_body is None:
        m.angular_velocity_covariance[0] = -1.0  # not measured
    else:
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(v) for v in omega_body)
    m.linear_acceleration_covariance[0] = -1.0
    return m


def run_case(start_node, probe, executor, params, q, qd, imu, stamp):
    """The node with `params`, fed an Imu and a JointState; the outputs with `stamp`."""
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    node = start_node(*sum((["-p", p] for p in params + [f"stance_side:={STANCE}"]), []))
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    probe.create_subscription(PointStamped, "/capture_point", inbox.callback("/capture_point"), 50)
    imu_pub = probe.create_publisher(Imu, "/imu", QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
    js_pub = js_publisher(probe)
    msg = joint_state(q, qd, stamp)
    topics = ["/com", "/com_velocity", "/pendulum/pivot", "/pendulum/coordinates", "/pendulum/rates",
              "/capture_point", "/tf"]

    def send():
        imu_pub.publish(imu)
        js_pub.publish(msg)
    assert spin_until(executor, lambda: all(inbox.with_stamp(t, stamp) for t in topics), TIMEOUT,
                      every=send, every_period=0.1), {t: len(inbox[t]) for t in topics}
    assert node.running()
    out = {t: inbox.with_stamp(t, stamp)[0] for t in topics}
    node.stop()
    return out, node


def check(out, want, frame="base_footprint", atol=1e-9):
    for t in ("/com", "/pendulum/pivot", "/capture_point", "/com_velocity", "/pendulum/coordinates",
              "/pendulum/rates"):
        assert out[t].header.frame_id == frame, t
    alpha, phi, l = xyz(out["/pendulum/coordinates"].vector)
    np.testing.assert_allclose([alpha, l], [want["alpha"], want["l"]], rtol=0, atol=atol)
    assert abs(math.remainder(phi - want["phi"], 2 * math.pi)) < atol, (phi, want["phi"])
    np.testing.assert_allclose(xyz(out["/com"].point), want["com"], rtol=0, atol=atol)
    np.testing.assert_allclose(xyz(out["/pendulum/pivot"].point), want["pivot"], rtol=0, atol=atol)
    np.testing.assert_allclose(xyz(out["/com_velocity"].vector), want["com_velocity"], rtol=0, atol=atol)
    np.testing.assert_allclose(xyz(out["/capture_point"].point), want["capture_point"], rtol=0, atol=atol)
    # central differences: good to ~1e-8
    np.testing.assert_allclose(xyz(out["/pendulum/rates"].vector), want["rates"], rtol=0, atol=1e-6)
    # The footprint frame on /tf, a child of the root: it maps the footprint CoM back to
    # the root-frame CoM, and its origin is on the floor between the feet.
    (t,) = [t for t in out["/tf"].transforms if t.child_frame_id == frame]
    assert t.header.frame_id == "pelvis" and stamp_of(t) == stamp_of(out["/com"])
    R = ref.matrix_from_quat(xyzw(t.transform.rotation))
    np.testing.assert_allclose(R @ xyz(out["/com"].point) + xyz(t.transform.translation), want["root_com"],
                               rtol=0, atol=atol)
    np.testing.assert_allclose(xyz(t.transform.translation), want["root_origin"], rtol=0, atol=atol)


@pytest.mark.parametrize("heading", ["base", "world"])
def test_tilted_pelvis_with_flat_feet_matches_world_frame_values(start_node, probe, executor, heading):
    q = flat_feet_pose(PELVIS)
    want = world_expectations(q, QD, PELVIS, np.zeros(3), heading)
    # the pose is what the issue asks: the pelvis tilted, the joints compensating
    kin = ref.forward_kinematics(ROBOT, q, base_rotation=PELVIS)
    for side in ref.SIDES:
        np.testing.assert_allclose(kin["link_rotation"][f"{side}_foot"][2], [0, 0, 1], atol=1e-12)
    assert math.degrees(math.acos(PELVIS[2, 2])) > 10
    # ... where the pelvis frame's pendulum would be wrong
    in_pelvis = ref.pendulum_state(ROBOT, q, "auto", PIVOT)["coords"]
    assert abs(in_pelvis[2] - want["alpha"]) > 0.05
    out, _ = run_case(start_node, probe, executor, ["use_imu:=true", f"footprint_heading:={heading}"], q, QD,
                      imu_message(PELVIS), (10, 0))
    check(out, want)


def test_a_yaw_of_the_whole_robot_turns_phi_only(start_node, probe, executor):
    q = flat_feet_pose(PELVIS)
    psi = 0.7
    base = rz(psi) @ PELVIS
    runs = {}
    for heading in ("world", "base"):
        want = world_expectations(q, QD, base, np.zeros(3), heading)
        out, _ = run_case(start_node, probe, executor, ["use_imu:=true", f"footprint_heading:={heading}"], q, QD,
                          imu_message(base), (11, 0))
        check(out, want)
        runs[heading] = xyz(out["/pendulum/coordinates"].vector)
    level = world_expectations(q, QD, PELVIS, np.zeros(3), "world")
    level_base = world_expectations(q, QD, PELVIS, np.zeros(3), "base")
    alpha, phi, l = runs["world"]
    # in the world's heading, the yaw shows in φ alone
    assert abs(alpha - level["alpha"]) < 1e-9 and abs(l - level["l"]) < 1e-9
    assert abs(math.remainder(phi - level["phi_world"] - psi, 2 * math.pi)) < 1e-9
    # in REP-120's base_footprint the frame turns with the base: nothing changes
    np.testing.assert_allclose(runs["base"][[0, 2]], [level["alpha"], level["l"]], rtol=0, atol=1e-9)
    assert abs(math.remainder(runs["base"][1] - level_base["phi"], 2 * math.pi)) < 1e-9


def test_imu_on_another_link_with_angular_velocity(start_node, probe, executor):
    """An IMU on the right thigh reports that link's orientation and its own-axes angular
    velocity: the base orientation comes out the same, and ω enters the velocities."""
    q = flat_feet_pose(PELVIS)
    omega_world = np.array([0.2, -0.35, 0.5])
    thigh = ref.forward_kinematics(ROBOT, q, base_rotation=PELVIS)["link_rotation"]["right_thigh"]
    want = world_expectations(q, QD, PELVIS, omega_world, "base")
    out, _ = run_case(start_node, probe, executor, ["use_imu:=true", "imu_frame:=right_thigh"], q, QD,
                      imu_message(thigh, thigh.T @ omega_world), (12, 0))
    check(out, want)


def test_joint_states_wait_for_the_imu_and_bad_imus_are_named(start_node, probe, executor):
    from sensor_msgs.msg import Imu

    node = start_node("-p", "use_imu:=true")
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    js_pub = js_publisher(probe)
    imu_pub = probe.create_publisher(Imu, "/imu", 5)
    bad = imu_message(np.eye(3))
    bad.orientation.w = 0.0
    none = imu_message(np.eye(3))
    none.orientation_covariance[0] = -1.0
    q = flat_feet_pose(PELVIS)

    # one bad kind at a time: the warnings are throttled (one line per 2 s)
    for imu, line in ((bad, "dropped an Imu on /imu: orientation: the quaternion is zero"),
                      (none, "dropped an Imu on /imu: it carries no orientation")):
        def send(imu=imu):
            imu_pub.publish(imu)
            js_pub.publish(joint_state(q, QD, (13, 0)))
        assert spin_until(executor, lambda: line in node.log(), TIMEOUT, every=send), node.log()
    assert "no valid Imu has arrived yet" in node.log()
    assert not inbox["/com"], "a JointState was used without a base orientation"
    # then a good one: outputs flow
    good = imu_message(PELVIS)
    assert spin_until(executor, lambda: inbox.with_stamp("/com", (14, 0)), TIMEOUT,
                      every=lambda: (imu_pub.publish(good), js_pub.publish(joint_state(q, QD, (14, 0)))))
    assert node.running()


def test_imu_quaternions_far_from_unit_are_refused_each_reason_on_its_own_throttle(start_node, probe, executor):
    """A pitch of 0.3 rad scaled to a denormal 3e-323 is refused by name (not normalised
    into a rotation), and the refusal of an Imu without orientation is still reported
    while the first warning's throttle (2 s) runs: each reason has its own."""
    from sensor_msgs.msg import Imu

    node = start_node("-p", "use_imu:=true")
    imu_pub = probe.create_publisher(Imu, "/imu", 5)
    tiny = imu_message(ref.rodrigues(np.array([0.0, 1.0, 0.0]), 0.3))
    for f in ("x", "y", "z", "w"):
        setattr(tiny.orientation, f, getattr(tiny.orientation, f) * 1e-323)
    none = imu_message(PELVIS)
    none.orientation_covariance[0] = -1.0
    lines = ("dropped an Imu on /imu: orientation: the quaternion", "dropped an Imu on /imu: it carries no orientation")

    def send():
        imu_pub.publish(tiny)
        imu_pub.publish(none)

    assert spin_until(executor, lambda: all(t in node.log() for t in lines), TIMEOUT, every=send), node.log()
    log = node.log().splitlines()
    (first,) = [ln for ln in log if lines[0] in ln][:1]
    (second,) = [ln for ln in log if lines[1] in ln][:1]
    assert "not 1" in first and "0.01" in first, first
    # [WARN] [sec.nsec] [name]: both within one throttle period
    at = lambda ln: float(ln.split("] [", 2)[1])  # noqa: E731
    assert abs(at(second) - at(first)) < 2.0, (first, second)
    assert node.running()


@pytest.mark.parametrize("params, message", [
    (["use_imu:=true", "footprint_heading:=north"], "footprint_heading"),
    (["use_imu:=true", "imu_frame:=head"], "imu_frame"),
    (["use_imu:=true", "footprint_frame:= "], "footprint_frame"),
])
def test_bad_imu_parameters_are_refused_at_startup(ros_context, params, message):
    code, output = run_node_to_exit(sum((["-p", p] for p in params), ["--ros-args"]))
    assert code == 2, output
    assert message in output, output


def test_urdf_robot_against_pinocchio_positions(start_node, probe, executor):
    """Bolt (URDF), the IMU on its right upper leg: the footprint outputs from Pinocchio's
    link positions (tests/data/gold/urdf/gold.json) rotated into the IMU's world."""
    from test_any_robot import GOLD, GOLD_DIR
    from test_any_robot import joint_state as named_joint_state

    case = GOLD["bolt"]["cases"][1]
    links = {n: (np.asarray(v["position"]), ref.matrix_from_quat(np.asarray(v["orientation"])))
             for n, v in case["links"].items()}
    base = rz(-0.4) @ ref.rodrigues(np.array([0.3, 1.0, 0.0]) / math.hypot(0.3, 1.0), 0.2)
    feet = {"left": base @ links["FL_FOOT"][0], "right": base @ links["FR_FOOT"][0]}
    stance = "left" if feet["left"][2] < feet["right"][2] else "right"
    c = base @ np.asarray(case["com"])
    d = c - feet[stance]
    yaw = math.atan2(base[1, 0], base[0, 0])
    origin = np.array([*(0.5 * (feet["left"][:2] + feet["right"][:2])), min(feet["left"][2], feet["right"][2])])

    node = start_node("-p", f"config_file:={GOLD_DIR / GOLD['bolt']['file']}", "-p", "left_foot_frame:=FL_FOOT",
                      "-p", "right_foot_frame:=FR_FOOT", "-p", "use_imu:=true", "-p", "imu_frame:=FR_UPPER_LEG")
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    from sensor_msgs.msg import Imu
    imu_pub = probe.create_publisher(Imu, "/imu", 5)
    js_pub = js_publisher(probe)
    imu = imu_message(base @ links["FR_UPPER_LEG"][1])
    stamp = (20, 0)
    msg = named_joint_state(case["q"], None, stamp)
    topics = ["/com", "/pendulum/pivot", "/pendulum/coordinates", "/tf", "/link_poses"]
    assert spin_until(executor, lambda: all(inbox.with_stamp(t, stamp) for t in topics), TIMEOUT,
                      every=lambda: (imu_pub.publish(imu), js_pub.publish(msg))), node.log()
    out = {t: inbox.with_stamp(t, stamp)[0] for t in topics}
    to_fp = lambda p: rz(yaw).T @ (p - origin)  # noqa: E731
    assert out["/com"].header.frame_id == "base_footprint"
    np.testing.assert_allclose(xyz(out["/com"].point), to_fp(c), rtol=0, atol=1e-9)
    np.testing.assert_allclose(xyz(out["/pendulum/pivot"].point), to_fp(feet[stance]), rtol=0, atol=1e-9)
    alpha, phi, l = xyz(out["/pendulum/coordinates"].vector)
    np.testing.assert_allclose([alpha, l], [math.acos(d[2] / np.linalg.norm(d)), np.linalg.norm(d)], rtol=0, atol=1e-9)
    assert abs(math.remainder(phi - (math.atan2(d[1], d[0]) - yaw), 2 * math.pi)) < 1e-9
    (t,) = [t for t in out["/tf"].transforms if t.child_frame_id == "base_footprint"]
    assert t.header.frame_id == "base_link"
    np.testing.assert_allclose(xyz(t.transform.translation), base.T @ origin, rtol=0, atol=1e-9)
    # the links stay in the root frame, as robot_state_publisher's
    assert out["/link_poses"].header.frame_id == "base_link"
    assert node.running()


def test_floating_base_torques_take_the_imu_orientation(start_node, probe, executor):
    """joint_torques with use_current_state and floating_base: the base orientation and
    angular velocity are the IMU's at that JointState (the request's ignored), against the
    reference model's RNEA; without use_current_state the request's stand."""
    from biped_dynamics_interfaces.srv import JointTorques
    from geometry_msgs.msg import Accel, Point, Pose, Quaternion, Twist, Vector3
    from sensor_msgs.msg import Imu
    from test_node import call

    q = flat_feet_pose(PELVIS)
    omega_world = np.array([0.3, 0.1, -0.2])
    node = start_node("-p", "use_imu:=true")
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    imu_pub = probe.create_publisher(Imu, "/imu", 5)
    js_pub = js_publisher(probe)
    imu = imu_message(PELVIS, PELVIS.T @ omega_world)
    msg = joint_state(q, QD, (15, 0))
    assert spin_until(executor, lambda: inbox.with_stamp("/com", (15, 0)), TIMEOUT,
                      every=lambda: (imu_pub.publish(imu), js_pub.publish(msg))), node.log()
    qdd = np.array([0.2, -0.1, 0.3, 0.05, -0.2, 0.1, 0.4, -0.3])
    v_lin, a = np.array([0.1, -0.2, 0.05]), np.array([0.3, 0.1, -0.2, 0.05, -0.1, 0.2])
    client = probe.create_client(JointTorques, "/biped_dynamics_node/joint_torques")
    req = JointTorques.Request(use_current_state=True, floating_base=True, acceleration=[float(x) for x in qdd])
    req.base_pose = Pose(position=Point(x=0.5, y=-0.2, z=1.1), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
    req.base_velocity = Twist(linear=Vector3(x=v_lin[0], y=v_lin[1], z=v_lin[2]), angular=Vector3(x=9.0, y=9.0, z=9.0))
    req.base_acceleration = Accel(linear=Vector3(x=a[0], y=a[1], z=a[2]), angular=Vector3(x=a[3], y=a[4], z=a[5]))
    resp = call(executor, client, req)
    assert resp.success and "orientation from the IMU" in resp.message, resp.message
    base = {"q": [0.5, -0.2, 1.1, *ref.quat_from_matrix(PELVIS)], "v": [*v_lin, *(PELVIS.T @ omega_world)], "a": a}
    wrench, tau = ref.rnea(ROBOT, q, QD, qdd, base=base)
    np.testing.assert_allclose(resp.effort, tau, rtol=0, atol=1e-9)
    w = resp.base_wrench
    np.testing.assert_allclose([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z], wrench,
                               rtol=0, atol=1e-9)
    # the tilt matters: the pelvis-level answer differs
    level = {"q": [0.5, -0.2, 1.1, 0, 0, 0, 1], "v": base["v"], "a": a}
    assert np.max(np.abs(np.asarray(ref.rnea(ROBOT, q, QD, qdd, base=level)[1]) - tau)) > 0.1
