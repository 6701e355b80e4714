"""The ROS 2 node biped_dynamics_node on real rclpy (Fast DDS), against the independent
numpy model (tests/ros/reference_model.py), never against the Rust library.

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/setup_ros_env.sh
    bash tests/ros/netns.sh python -m pytest -q tests/ros/test_node.py

The node binary is target/release/biped_dynamics_node (override with BIPED_NODE_BIN).
Every test starts its own node process (inside the loopback-only namespace pytest runs
in) and its own rclpy context.
"""

from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO, require_loopback_netns, spin_until
from node_harness import DEFAULT_NAME, Inbox, NodeProcess, run_node_to_exit, stamp_of, xyz, xyzw

TIMEOUT = 15.0  # s, per exchange (discovery on lo takes well under a second)
ATOL = 1e-9

ROBOT = ref.Robot()  # the embedded thesis robot, chained convention
Q = np.array([0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2])
QD = np.array([0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35])
QDD = np.array([0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7, 0.8])
# message order of the joints: shuffled, with an unknown joint in the middle
ORDER = [5, 2, 7, 0, 3, 6, 1, 4]

OUTPUT_TOPICS = ["/link_poses", "/com", "/com_velocity", "/pendulum/pivot",
                 "/pendulum/coordinates", "/pendulum/rates", "/tf"]


# --------------------------------------------------------------------------------------
# fixtures and helpers
# --------------------------------------------------------------------------------------

def wait_in_graph(executor, node, name=DEFAULT_NAME, ns="/", timeout=TIMEOUT) -> bool:
    return spin_until(executor, lambda: (name, ns) in node.get_node_names_and_namespaces(), timeout)


def joint_state(q, qd=None, stamp=(1, 0), names=None, order=ORDER, extra=True):
    """A JointState with the joints in ``order`` (model indices) and, if ``extra``, an
    unknown joint among them."""
    from sensor_msgs.msg import JointState

    names = names or ref.JOINT_NAMES
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = "ignored"
    name, pos, vel = [], [], []
    for k, i in enumerate(order):
        if extra and k == 3:
            name.append("gripper_joint")
            pos.append(0.5)
            vel.append(1.5)
        name.append(names[i])
        pos.append(float(q[i]))
        vel.append(float(qd[i]) if qd is not None else 0.0)
    msg.name = name
    msg.position = pos
    msg.velocity = vel if qd is not None else []
    return msg


def js_publisher(node, topic="/joint_states", reliability="reliable"):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rel = ReliabilityPolicy.RELIABLE if reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
    return node.create_publisher(JointState, topic, QoSProfile(depth=10, reliability=rel))


def subscribe_outputs(node, inbox: Inbox, prefix=""):
    from geometry_msgs.msg import PointStamped, PoseArray, Vector3Stamped
    from tf2_msgs.msg import TFMessage

    types = {"/link_poses": PoseArray, "/com": PointStamped, "/com_velocity": Vector3Stamped,
             "/pendulum/pivot": PointStamped, "/pendulum/coordinates": Vector3Stamped,
             "/pendulum/rates": Vector3Stamped, "/tf": TFMessage}
    for topic, ty in types.items():
        full = topic if topic == "/tf" else prefix + topic
        node.create_subscription(ty, full, inbox.callback(full), 50)


def publish_until(executor, pub, msg, done, timeout=TIMEOUT) -> bool:
    return spin_until(executor, done, timeout, every=lambda: pub.publish(msg), every_period=0.1)


_WARM_CLIENTS: set[int] = set()


def call(executor, client, request, timeout=TIMEOUT):
    assert spin_until(executor, client.service_is_ready, timeout), f"service {client.srv_name} never appeared"
    if id(client) not in _WARM_CLIENTS:
        # A request sent the instant the client sees the server can reach RustDDS before
        # the announcement of the client's writer; RustDDS drops it and Fast DDS resends
        # on its next heartbeat, 3 s later. A short wait avoids that delay (not needed
        # for correctness: the call then just takes 3 s).
        spin_until(executor, lambda: False, 0.25)
        _WARM_CLIENTS.add(id(client))
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout), f"no response from {client.srv_name}"
    return future.result()


def close(actual, expected, atol=ATOL):
    np.testing.assert_allclose(np.asarray(actual, dtype=float), np.asarray(expected, dtype=float),
                               rtol=0, atol=atol)


def frame_poses(robot, q):
    """Pose (R, t) in the pelvis frame of every frame of the tree: pelvis, <side>_hip (after
    the hip pitch joint), thigh, shank, foot (at their proximal joints), toe, sole (the
    foot's centre), from the reference model."""
    kin = ref.forward_kinematics(robot, q, "chained")
    poses = {"pelvis": (np.eye(3), np.zeros(3))}
    for side in ref.SIDES:
        O = kin["_leg_orientations"][side]
        p = kin["points"][side]
        poses[f"{side}_hip"] = (O[0], p["hip"])
        poses[f"{side}_thigh"] = (O[1], p["hip"])
        poses[f"{side}_shank"] = (O[2], p["knee"])
        poses[f"{side}_foot"] = (O[3], p["ankle"])
        poses[f"{side}_toe"] = (O[3], p["toe"])
        poses[f"{side}_sole"] = (O[3], 0.5 * (p["ankle"] + p["toe"]))
    return poses


PARENT = {}
for _side in ref.SIDES:
    PARENT.update({f"{_side}_hip": "pelvis", f"{_side}_thigh": f"{_side}_hip",
                   f"{_side}_shank": f"{_side}_thigh", f"{_side}_foot": f"{_side}_shank",
                   f"{_side}_toe": f"{_side}_foot", f"{_side}_sole": f"{_side}_foot"})
MOVABLE = [f for f in PARENT if not f.endswith(("_toe", "_sole"))]
FIXED = [f for f in PARENT if f.endswith(("_toe", "_sole"))]


def check_transforms(transforms, robot, q, names, prefix=""):
    """Each transform parent → child as the reference's relative pose; returns the set of
    children seen."""
    poses = frame_poses(robot, q)
    seen = set()
    for t in transforms:
        child = t.child_frame_id
        assert child.startswith(prefix), child
        child = child[len(prefix):]
        assert child in names, f"unexpected frame {t.child_frame_id}"
        assert t.header.frame_id == prefix + PARENT[child], (t.header.frame_id, t.child_frame_id)
        Rp, tp = poses[PARENT[child]]
        Rc, tc = poses[child]
        close(xyz(t.transform.translation), Rp.T @ (tc - tp))
        close(ref.matrix_from_quat(xyzw(t.transform.rotation)), Rp.T @ Rc)
        assert abs(np.linalg.norm(xyzw(t.transform.rotation)) - 1) < 1e-12
        seen.add(child)
    return seen


def expect_outputs(inbox: Inbox, stamp, robot, q, qd, prefix="", frame_prefix="", stance="auto",
                   pivot="foot_centre", convention=None):
    """Every output with ``stamp`` holds the reference's numbers."""
    conv = convention or robot.convention
    kin = ref.forward_kinematics(robot, q, conv)
    st = ref.pendulum_state(robot, q, stance, pivot, conv)
    base = frame_prefix + "pelvis"

    (poses,) = inbox.with_stamp(prefix + "/link_poses", stamp)[:1]
    assert poses.header.frame_id == base
    assert len(poses.poses) == 7
    origins = {"pelvis": np.zeros(3)}
    for side in ref.SIDES:
        p = kin["points"][side]
        origins.update({f"{side}_thigh": p["hip"], f"{side}_shank": p["knee"], f"{side}_foot": p["ankle"]})
    for pose, link in zip(poses.poses, ref.LINKS):
        close(xyz(pose.position), origins[link])
        close(ref.matrix_from_quat(xyzw(pose.orientation)), kin["link_rotation"][link])
        close(xyzw(pose.orientation), ref.quat_from_matrix(kin["link_rotation"][link]))

    (com,) = inbox.with_stamp(prefix + "/com", stamp)[:1]
    assert com.header.frame_id == base
    close(xyz(com.point), kin["com"])
    (pv,) = inbox.with_stamp(prefix + "/pendulum/pivot", stamp)[:1]
    assert pv.header.frame_id == base
    close(xyz(pv.point), st["pivot"])
    (co,) = inbox.with_stamp(prefix + "/pendulum/coordinates", stamp)[:1]
    close(xyz(co.vector), st["coords"][2:])
    if qd is not None:
        (cv,) = inbox.with_stamp(prefix + "/com_velocity", stamp)[:1]
        assert cv.header.frame_id == base
        close(xyz(cv.vector), ref.com_jacobian(robot, q, conv) @ qd)
        (ra,) = inbox.with_stamp(prefix + "/pendulum/rates", stamp)[:1]
        close(xyz(ra.vector), ref.pendulum_rates(robot, q, qd, stance, pivot, conv)[2:])
    return kin, st


# --------------------------------------------------------------------------------------
# graph, names, namespaces
# --------------------------------------------------------------------------------------

def test_node_in_graph_with_its_topics_and_services(start_node, probe, executor):
    start_node()
    assert wait_in_graph(executor, probe), probe.get_node_names_and_namespaces()
    want_pubs = {
        "/link_poses": "geometry_msgs/msg/PoseArray", "/com": "geometry_msgs/msg/PointStamped",
        "/com_velocity": "geometry_msgs/msg/Vector3Stamped",
        "/pendulum/pivot": "geometry_msgs/msg/PointStamped",
        "/pendulum/coordinates": "geometry_msgs/msg/Vector3Stamped",
        "/pendulum/rates": "geometry_msgs/msg/Vector3Stamped",
        "/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
        "/rosout": "rcl_interfaces/msg/Log",
    }
    want_services = {
        f"/{DEFAULT_NAME}/pendulum_forces": "biped_dynamics_interfaces/srv/PendulumForces",
        f"/{DEFAULT_NAME}/joint_torques": "biped_dynamics_interfaces/srv/JointTorques",
        f"/{DEFAULT_NAME}/get_parameters": "rcl_interfaces/srv/GetParameters",
        f"/{DEFAULT_NAME}/list_parameters": "rcl_interfaces/srv/ListParameters",
    }

    def graph_complete():
        pubs = dict((n, t[0]) for n, t in probe.get_publisher_names_and_types_by_node(DEFAULT_NAME, "/"))
        subs = dict((n, t[0]) for n, t in probe.get_subscriber_names_and_types_by_node(DEFAULT_NAME, "/"))
        srvs = dict((n, t[0]) for n, t in probe.get_service_names_and_types_by_node(DEFAULT_NAME, "/"))
        return (all(pubs.get(k) == v for k, v in want_pubs.items())
                and subs.get("/joint_states") == "sensor_msgs/msg/JointState"
                and all(srvs.get(k) == v for k, v in want_services.items()))

    assert spin_until(executor, graph_complete, TIMEOUT), (
        probe.get_publisher_names_and_types_by_node(DEFAULT_NAME, "/"),
        probe.get_subscriber_names_and_types_by_node(DEFAULT_NAME, "/"),
        probe.get_service_names_and_types_by_node(DEFAULT_NAME, "/"))
    # the input is a best-effort reader, so that reliable and best-effort publishers match
    from rclpy.qos import ReliabilityPolicy
    (info,) = [i for i in probe.get_subscriptions_info_by_topic("/joint_states") if i.node_name == DEFAULT_NAME]
    assert info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    (static,) = [i for i in probe.get_publishers_info_by_topic("/tf_static") if i.node_name == DEFAULT_NAME]
    from rclpy.qos import DurabilityPolicy
    assert static.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert static.qos_profile.reliability == ReliabilityPolicy.RELIABLE


def test_remapped_namespace_name_and_topics(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import PendulumForces

    start_node("-r", "__ns:=/robot1", "-r", "__node:=dyn", "-r", "joint_states:=/hw/joint_states",
               "-r", "com:=com_remapped")
    assert wait_in_graph(executor, probe, "dyn", "/robot1"), probe.get_node_names_and_namespaces()
    inbox = Inbox()
    subscribe_outputs(probe, inbox, prefix="/robot1")
    from geometry_msgs.msg import PointStamped
    probe.create_subscription(PointStamped, "/robot1/com_remapped", inbox.callback("/robot1/com_remapped"), 10)
    pub = js_publisher(probe, "/hw/joint_states")
    stamp = (7, 123)
    msg = joint_state(Q, QD, stamp)
    assert publish_until(executor, pub, msg, lambda: inbox.with_stamp("/robot1/com_remapped", stamp)
                         and inbox.with_stamp("/robot1/link_poses", stamp) and inbox.with_stamp("/tf", stamp))
    (com,) = inbox.with_stamp("/robot1/com_remapped", stamp)[:1]
    close(xyz(com.point), ref.com(ROBOT, Q))
    assert not inbox["/robot1/com"], "the remapped topic must replace /robot1/com"
    # /tf stays absolute; services are private to the node
    client = probe.create_client(PendulumForces, "/robot1/dyn/pendulum_forces")
    resp = call(executor, client, PendulumForces.Request(q=[0.0, 0.0, 0.2, 0.1, 3.0]))
    assert resp.success, resp.message


# --------------------------------------------------------------------------------------
# outputs
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("reliability", ["reliable", "best_effort"])
def test_outputs_match_the_reference(start_node, probe, executor, reliability):
    node = start_node()
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    pub = js_publisher(probe, reliability=reliability)
    stamp = (1234, 567_890_123)
    msg = joint_state(Q, QD, stamp)
    assert publish_until(executor, pub, msg, lambda: all(inbox.with_stamp(t, stamp) for t in OUTPUT_TOPICS)), \
        {t: len(inbox[t]) for t in OUTPUT_TOPICS}
    expect_outputs(inbox, stamp, ROBOT, Q, QD)
    (tf,) = inbox.with_stamp("/tf", stamp)[:1]
    assert len(tf.transforms) == len(MOVABLE)
    assert all(stamp_of(t) == stamp for t in tf.transforms)
    assert check_transforms(tf.transforms, ROBOT, Q, MOVABLE) == set(MOVABLE)
    assert node.running()


def test_rates_by_finite_differences_without_velocities(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import JointTorques, PendulumForces

    node = start_node()
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    pub = js_publisher(probe)
    q1 = Q
    q2 = Q + 0.01 * QD
    s1, s2 = (20, 0), (20, 10_000_000)
    dt = 0.01
    assert publish_until(executor, pub, joint_state(q1, None, s1), lambda: inbox.with_stamp("/com", s1))
    assert publish_until(executor, pub, joint_state(q2, None, s2),
                         lambda: inbox.with_stamp("/pendulum/rates", s2) and inbox.with_stamp("/com_velocity", s2))
    spin_until(executor, lambda: False, 0.3)
    # no rates for the first sample: nothing to differentiate against
    assert not inbox.with_stamp("/com_velocity", s1) and not inbox.with_stamp("/pendulum/rates", s1)
    expect_outputs(inbox, s2, ROBOT, q2, None)
    (cv,) = inbox.with_stamp("/com_velocity", s2)[:1]
    close(xyz(cv.vector), (ref.com(ROBOT, q2) - ref.com(ROBOT, q1)) / dt)
    c1 = ref.pendulum_state(ROBOT, q1)["coords"]
    c2 = ref.pendulum_state(ROBOT, q2)["coords"]
    d = c2 - c1
    d[3] = (d[3] + math.pi) % (2 * math.pi) - math.pi
    (ra,) = inbox.with_stamp("/pendulum/rates", s2)[:1]
    close(xyz(ra.vector), d[2:] / dt)

    # the services' current state uses the same estimates
    pf = probe.create_client(PendulumForces, f"/{DEFAULT_NAME}/pendulum_forces")
    resp = call(executor, pf, PendulumForces.Request(use_current_state=True, q_ddot=[0.1, 0.0, 0.2, 0.0, -0.3]))
    assert resp.success, resp.message
    close(resp.q_used, c2)
    close(resp.q_dot_used, d / dt)
    close([resp.f_x, resp.f_y, resp.q_alpha, resp.q_phi, resp.f_l],
          ref.pendulum_forces(c2, d / dt, [0.1, 0.0, 0.2, 0.0, -0.3], ROBOT.total_mass, ROBOT.gravity), atol=1e-8)
    jt = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    resp = call(executor, jt, JointTorques.Request(use_current_state=True))
    assert resp.success, resp.message
    assert list(resp.name) == ref.JOINT_NAMES
    close(resp.effort, ref.rnea(ROBOT, q2, (q2 - q1) / dt, np.zeros(8)), atol=1e-8)

    # a stamp going backwards: outputs, but no rates, and a warning saying why
    assert publish_until(executor, pub, joint_state(q1, None, s1), lambda: len(inbox.with_stamp("/com", s1)) > 1)
    spin_until(executor, lambda: False, 0.2)
    assert not inbox.with_stamp("/pendulum/rates", s1)
    assert "not after the previous one" in node.log()


def test_tf_frames_prefix_and_late_static_subscriber(start_node, probe, executor):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage

    start_node("-p", "frame_prefix:=robot1/")
    inbox = Inbox()
    probe.create_subscription(TFMessage, "/tf", inbox.callback("/tf"), 50)
    pub = js_publisher(probe)
    stamp = (55, 5)
    assert publish_until(executor, pub, joint_state(Q, QD, stamp), lambda: inbox.with_stamp("/tf", stamp))
    (tf,) = inbox.with_stamp("/tf", stamp)[:1]
    assert check_transforms(tf.transforms, ROBOT, Q, MOVABLE, prefix="robot1/") == set(MOVABLE)
    # A subscriber joining well after the node published /tf_static still gets it
    # (transient local, one message with every static transform).
    spin_until(executor, lambda: False, 0.5)
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.create_subscription(TFMessage, "/tf_static", inbox.callback("/tf_static"), qos)
    assert spin_until(executor, lambda: inbox["/tf_static"], TIMEOUT), "no /tf_static for a late subscriber"
    static = inbox["/tf_static"][0]
    assert len(static.transforms) == len(FIXED)
    assert check_transforms(static.transforms, ROBOT, Q, FIXED, prefix="robot1/") == set(FIXED)
    # the output headers carry the prefixed pelvis frame
    from geometry_msgs.msg import PointStamped
    probe.create_subscription(PointStamped, "/com", inbox.callback("/com"), 10)
    stamp2 = (56, 0)
    assert publish_until(executor, pub, joint_state(Q, QD, stamp2), lambda: inbox.with_stamp("/com", stamp2))
    assert inbox.with_stamp("/com", stamp2)[0].header.frame_id == "robot1/pelvis"


def test_publish_tf_false(start_node, probe, executor):
    start_node("-p", "publish_tf:=false")
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    pub = js_publisher(probe)
    stamp = (3, 3)
    assert publish_until(executor, pub, joint_state(Q, QD, stamp), lambda: inbox.with_stamp("/com", stamp))
    spin_until(executor, lambda: False, 0.3)
    assert not inbox["/tf"]
    pubs = dict(probe.get_publisher_names_and_types_by_node(DEFAULT_NAME, "/"))
    assert "/tf" not in pubs and "/tf_static" not in pubs and "/com" in pubs


# --------------------------------------------------------------------------------------
# services
# --------------------------------------------------------------------------------------

def test_pendulum_forces_service(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import PendulumForces

    start_node()
    client = probe.create_client(PendulumForces, f"/{DEFAULT_NAME}/pendulum_forces")
    q = [0.1, -0.2, 0.3, 0.8, 2.5]
    qd = [0.0, 0.1, 0.2, -0.3, 0.05]
    qdd = [0.4, 0.0, -0.1, 0.2, 0.3]

    # mass and gravity 0: the robot's
    resp = call(executor, client, PendulumForces.Request(q=q, q_dot=qd, q_ddot=qdd))
    assert resp.success, resp.message
    close([resp.f_x, resp.f_y, resp.q_alpha, resp.q_phi, resp.f_l],
          ref.pendulum_forces(q, qd, qdd, ROBOT.total_mass, ROBOT.gravity))
    close(resp.q_used, q)
    close(resp.q_dot_used, qd)
    resp = call(executor, client, PendulumForces.Request(q=q, q_dot=qd, q_ddot=qdd, mass=70.0, gravity=1.62))
    assert resp.success, resp.message
    close([resp.f_x, resp.f_y, resp.q_alpha, resp.q_phi, resp.f_l], ref.pendulum_forces(q, qd, qdd, 70.0, 1.62))

    # use_current_state before any JointState
    resp = call(executor, client, PendulumForces.Request(use_current_state=True))
    assert not resp.success and "JointState" in resp.message, resp.message

    # bad requests
    for bad, needle in [
        (dict(q=[0.0, 0.0, 0.1, 0.0, 0.0]), "length"),
        (dict(q=[0.0, 0.0, 0.1, 0.0, -2.0]), "length"),
        (dict(q=q, q_dot=[math.nan, 0, 0, 0, 0]), "q_dot"),
        (dict(q=q, q_ddot=[0, 0, math.inf, 0, 0]), "q_ddot"),
        (dict(q=[math.nan, 0, 0.1, 0, 1.0]), "finite"),
        (dict(q=q, mass=-3.0), "mass"),
        (dict(q=q, mass=math.nan), "mass"),
        (dict(q=q, gravity=-9.8), "gravity"),
    ]:
        resp = call(executor, client, PendulumForces.Request(**bad))
        assert not resp.success, bad
        assert needle in resp.message, (bad, resp.message)

    # use_current_state with velocities in the JointState
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    pub = js_publisher(probe)
    stamp = (9, 9)
    assert publish_until(executor, pub, joint_state(Q, QD, stamp), lambda: inbox.with_stamp("/com", stamp))
    resp = call(executor, client, PendulumForces.Request(use_current_state=True, q_ddot=qdd))
    assert resp.success, resp.message
    coords = ref.pendulum_state(ROBOT, Q)["coords"]
    rates = ref.pendulum_rates(ROBOT, Q, QD)
    close(resp.q_used, coords)
    close(resp.q_dot_used, rates)
    close([resp.f_x, resp.f_y, resp.q_alpha, resp.q_phi, resp.f_l],
          ref.pendulum_forces(coords, rates, qdd, ROBOT.total_mass, ROBOT.gravity))


def test_joint_torques_service(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import JointTorques
    from geometry_msgs.msg import Accel, Pose, Twist

    start_node()
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    order = [3, 0, 7, 1, 6, 2, 5, 4]
    names = [ref.JOINT_NAMES[i] for i in order]

    def request(**kw):
        r = JointTorques.Request(name=names, position=[float(Q[i]) for i in order],
                                 velocity=[float(QD[i]) for i in order],
                                 acceleration=[float(QDD[i]) for i in order])
        for k, v in kw.items():
            setattr(r, k, v)
        return r

    # fixed base, effort in the request's order
    resp = call(executor, client, request())
    assert resp.success, resp.message
    assert list(resp.name) == names
    close(resp.effort, ref.rnea(ROBOT, Q, QD, QDD)[order], atol=1e-8)
    # velocity and acceleration may be empty (zeros)
    resp = call(executor, client, request(velocity=[], acceleration=[]))
    assert resp.success, resp.message
    close(resp.effort, ref.rnea(ROBOT, Q, np.zeros(8), np.zeros(8))[order], atol=1e-8)

    # floating base
    quat = np.array([0.1, -0.2, 0.3, 0.9])
    quat /= np.linalg.norm(quat)
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = 0.5, -0.25, 4.2
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = map(float, quat)
    v = [0.3, -0.1, 0.2, 0.05, -0.4, 0.25]
    a = [-0.2, 0.6, 0.1, 0.3, 0.2, -0.5]
    twist, accel = Twist(), Accel()
    twist.linear.x, twist.linear.y, twist.linear.z, twist.angular.x, twist.angular.y, twist.angular.z = v
    accel.linear.x, accel.linear.y, accel.linear.z, accel.angular.x, accel.angular.y, accel.angular.z = a
    resp = call(executor, client, request(floating_base=True, base_pose=pose, base_velocity=twist,
                                          base_acceleration=accel))
    assert resp.success, resp.message
    wrench, tau = ref.rnea(ROBOT, Q, QD, QDD, base={"q": [0.5, -0.25, 4.2, *quat], "v": v, "a": a})
    close(resp.effort, tau[order], atol=1e-8)
    w = resp.base_wrench
    close([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z], wrench, atol=1e-8)

    # bad requests: success false, a message saying what is wrong, no efforts
    short = request()
    short.position = short.position[:-1]
    missing = request(name=names[:-1])
    missing.position, missing.velocity, missing.acceleration = (list(x[:-1]) for x in
                                                                 (missing.position, missing.velocity, missing.acceleration))
    nan = request()
    nan.velocity[2] = math.nan
    zero_quat = request(floating_base=True, base_pose=Pose())
    zero_quat.base_pose.orientation.w = 0.0
    bad_accel = request()
    bad_accel.acceleration = [0.0, 1.0]
    for bad, needle in [
        (request(name=["elbow", *names[1:]]), "unknown joint name 'elbow'"),
        (missing, f"joint '{names[-1]}' is missing"),
        (short, "position"),
        (bad_accel, "acceleration"),
        (nan, f"velocity of '{names[2]}'"),
        (request(name=[names[0], *names[:-1]]), "more than once"),
        (zero_quat, "quaternion"),
        (JointTorques.Request(), "missing"),
        (JointTorques.Request(use_current_state=True), "JointState"),
    ]:
        resp = call(executor, client, bad)
        assert not resp.success, needle
        assert needle in resp.message, (needle, resp.message)
        assert len(resp.effort) == 0

    # use_current_state: positions and velocities of the latest JointState, configured order
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    pub = js_publisher(probe)
    stamp = (11, 0)
    assert publish_until(executor, pub, joint_state(Q, QD, stamp), lambda: inbox.with_stamp("/com", stamp))
    resp = call(executor, client, JointTorques.Request(use_current_state=True, acceleration=list(map(float, QDD))))
    assert resp.success, resp.message
    assert list(resp.name) == ref.JOINT_NAMES
    close(resp.effort, ref.rnea(ROBOT, Q, QD, QDD), atol=1e-8)


# --------------------------------------------------------------------------------------
# robustness
# --------------------------------------------------------------------------------------

def test_bad_joint_states_are_dropped_with_throttled_warnings(start_node, probe, executor):
    node = start_node()
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    pub = js_publisher(probe)
    assert publish_until(executor, pub, joint_state(Q, QD, (1, 0)), lambda: inbox.with_stamp("/com", (1, 0)))

    def nan_position(s):
        m = joint_state(Q, QD, s)
        m.position[m.name.index("left_knee")] = math.nan
        return m

    def inf_velocity(s):
        m = joint_state(Q, QD, s)
        m.velocity[m.name.index("right_hip_roll")] = math.inf
        return m

    def short_position(s):
        m = joint_state(Q, QD, s)
        m.position = m.position[:-1]
        return m

    def long_velocity(s):
        m = joint_state(Q, QD, s)
        m.velocity = [*m.velocity, 0.0]
        return m

    def missing_joint(s):
        m = joint_state(Q, QD, s)
        k = m.name.index("right_ankle")
        del m.name[k], m.position[k], m.velocity[k]
        return m

    def duplicate_joint(s):
        m = joint_state(Q, QD, s)
        m.name[m.name.index("gripper_joint")] = "left_hip_pitch"
        return m

    bad = [nan_position, inf_velocity, short_position, long_velocity, missing_joint, duplicate_joint]
    sec = 100
    t0 = time.monotonic()
    for make in bad:
        for _ in range(5):  # a burst: only one warning per reason may come out of it
            pub.publish(make((sec, 0)))
            sec += 1
            executor.spin_once(timeout_sec=0.01)
    burst = time.monotonic() - t0
    good = (500, 0)
    assert publish_until(executor, pub, joint_state(Q, QD, good),
                         lambda: all(inbox.with_stamp(t, good) for t in OUTPUT_TOPICS))
    expect_outputs(inbox, good, ROBOT, Q, QD)
    for topic in OUTPUT_TOPICS:
        assert all(not (100 <= stamp_of(m)[0] < sec) for m in inbox[topic]), f"a bad JointState produced {topic}"
    assert node.running()

    log = node.log()
    warnings = [line for line in log.splitlines() if line.startswith("[WARN]") and "dropped a JointState" in line]
    # Each reason is reported once per 2 s, saying why; the burst is shorter than that,
    # so the second kind of each pair (same reason) stays silent.
    assert burst < 2.0
    for needle in ["position of 'left_knee'", "position has 8 values but name has 9",
                   "joint 'right_ankle' is missing", "joint 'left_hip_pitch' is given more than once"]:
        assert sum(needle in w for w in warnings) == 1, (needle, warnings)
    assert len(warnings) == 4, warnings
    assert all("finite" in w for w in warnings if "left_knee" in w), warnings


def test_rosout(start_node, probe, executor):
    from rcl_interfaces.msg import Log
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    logs: list = []
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.create_subscription(Log, "/rosout", logs.append, qos)
    start_node()
    ours = lambda: [m for m in logs if m.name == DEFAULT_NAME]  # noqa: E731
    assert spin_until(executor, ours, TIMEOUT), "no /rosout message from the node"
    pub = js_publisher(probe)
    bad = joint_state(Q, QD, (2, 0))
    bad.position = bad.position[:-1]
    assert publish_until(executor, pub, bad, lambda: any(m.level == Log.WARN and "dropped" in m.msg for m in ours()))


# --------------------------------------------------------------------------------------
# parameters
# --------------------------------------------------------------------------------------

def get_parameters(executor, probe, names, node=f"/{DEFAULT_NAME}"):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    client = probe.create_client(GetParameters, f"{node}/get_parameters")
    resp = call(executor, client, GetParameters.Request(names=names))
    return {n: parameter_value_to_python(v) for n, v in zip(names, resp.values)}


def test_parameters_are_listed_and_readable(start_node, probe, executor):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import ListParameters, SetParameters

    start_node("-p", "frame_prefix:=robot1/", "-p", "pivot:=toe", "-p", "publish_tf:=false",
               "-p", "stance_side:=right")
    names = ["config_file", "axis_convention", "stance_side", "pivot", "base_frame", "frame_prefix", "publish_tf"]
    lister = probe.create_client(ListParameters, f"/{DEFAULT_NAME}/list_parameters")
    listed = call(executor, lister, ListParameters.Request()).result.names
    assert set(names) <= set(listed), listed
    assert get_parameters(executor, probe, names) == {
        "config_file": "", "axis_convention": "", "stance_side": "right", "pivot": "toe",
        "base_frame": "pelvis", "frame_prefix": "robot1/", "publish_tf": False}
    # parameters are fixed at startup: setting one is refused with a reason
    setter = probe.create_client(SetParameters, f"/{DEFAULT_NAME}/set_parameters")
    p = Parameter(name="pivot", value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="ankle"))
    result = call(executor, setter, SetParameters.Request(parameters=[p])).results[0]
    assert not result.successful and "read-only" in result.reason, result.reason
    assert get_parameters(executor, probe, ["pivot"]) == {"pivot": "toe"}


def test_params_file(start_node, probe, executor, tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text(
        "/**:\n"
        "  ros__parameters:\n"
        "    frame_prefix: \"file/\"\n"
        "    stance_side: right\n"
        f"{DEFAULT_NAME}:\n"
        "  ros__parameters:\n"
        "    pivot: ankle\n"
        "/some_other_node:\n"
        "  ros__parameters:\n"
        "    pivot: toe\n")
    # a later -p overrides the file
    start_node("--params-file", str(path), "-p", "stance_side:=left")
    assert get_parameters(executor, probe, ["frame_prefix", "stance_side", "pivot"]) == {
        "frame_prefix": "file/", "stance_side": "left", "pivot": "ankle"}
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    pub = js_publisher(probe)
    stamp = (4, 4)
    assert publish_until(executor, pub, joint_state(Q, QD, stamp),
                         lambda: all(inbox.with_stamp(t, stamp) for t in OUTPUT_TOPICS))
    expect_outputs(inbox, stamp, ROBOT, Q, QD, frame_prefix="file/", stance="left", pivot="ankle")


def test_config_file(start_node, probe, executor):
    from biped_dynamics_interfaces.srv import JointTorques

    path = REPO / "config" / "small_biped.yaml"
    robot = ref.Robot.from_yaml(path, "chained")
    start_node("-p", f"config_file:={path}", "-p", "axis_convention:=chained")
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    pub = js_publisher(probe)
    stamp = (6, 6)
    msg = joint_state(Q, QD, stamp, names=robot.joint_names)
    assert publish_until(executor, pub, msg, lambda: all(inbox.with_stamp(t, stamp) for t in OUTPUT_TOPICS[:-1]))
    expect_outputs(inbox, stamp, robot, Q, QD)
    # the default robot's names are unknown to this one
    stamp2 = (6, 7)
    for _ in range(5):
        pub.publish(joint_state(Q, QD, stamp2))
        spin_until(executor, lambda: False, 0.05)
    assert not inbox.with_stamp("/com", stamp2)
    # full-body dynamics of this robot, by its joint names
    client = probe.create_client(JointTorques, f"/{DEFAULT_NAME}/joint_torques")
    resp = call(executor, client, JointTorques.Request(name=robot.joint_names, position=[float(x) for x in Q]))
    assert resp.success, resp.message
    close(resp.effort, ref.rnea(robot, Q, np.zeros(8), np.zeros(8)), atol=1e-8)


@pytest.mark.parametrize("make_args", [
    lambda tmp: ["-p", "axis_convention:=thesis"],
    lambda tmp: ["-p", f"config_file:={thesis_yaml(tmp)}"],
])
def test_the_thesis_convention_is_the_clis(make_args, tmp_path):
    """The thesis's own axes are no tree with fixed axes: the node refuses them with one
    line that points to the CLI, whether the parameter or the description asks for them."""
    code, out = run_node_to_exit(["--ros-args", *make_args(tmp_path)])
    assert code == 2, out
    errors = [line for line in out.splitlines() if line.startswith(("[FATAL]", "[ERROR]"))]
    assert len(errors) == 1 and "`biped fk --convention thesis`" in errors[0], out


def thesis_yaml(tmp_path):
    path = tmp_path / "thesis_axes.yaml"
    path.write_text((REPO / "config" / "small_biped.yaml").read_text()
                    .replace("axis_convention: chained", "axis_convention: thesis"))
    return path


@pytest.mark.parametrize("args, env, needle", [
    (["--ros-args", "-p", "config_file:=/nonexistent/robot.yaml"], {}, "/nonexistent/robot.yaml"),
    (["--ros-args", "-p", "axis_convention:=sideways"], {}, "axis_convention"),
    (["--ros-args", "-p", "pivot:=heel"], {}, "pivot"),
    (["--ros-args", "-p", "stance_side:=both"], {}, "stance_side"),
    (["--ros-args", "-p", "publish_tf:=maybe"], {}, "publish_tf"),
    (["--ros-args", "--params-file", "/nonexistent/params.yaml"], {}, "/nonexistent/params.yaml"),
    (["--ros-args", "-r", "__node:=9lives"], {}, "node name"),
    (["--ros-args", "-r", "joint_states"], {}, "invalid command line"),
    (["--bogus"], {}, "invalid command line"),
    ([], {"ROS_DOMAIN_ID": "banana"}, "ROS_DOMAIN_ID"),
])
def test_bad_startup_is_one_clear_error(args, env, needle):
    code, out = run_node_to_exit(args, env=env)
    assert code != 0, out
    errors = [line for line in out.splitlines() if line.startswith(("[FATAL]", "[ERROR]"))]
    assert len(errors) == 1, out
    assert needle in errors[0], out


def test_bad_config_file_contents(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text((REPO / "config" / "thesis.yaml").read_text().replace("thigh_length: 2.0", "thigh_length: -2.0"))
    code, out = run_node_to_exit(["--ros-args", "-p", f"config_file:={path}"])
    assert code != 0
    assert "thigh_length" in out and str(path) in out, out


# --------------------------------------------------------------------------------------
# environment, signals
# --------------------------------------------------------------------------------------

def test_ros_domain_id(start_node):
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    import rclpy

    require_loopback_netns()
    start_node(env={"ROS_DOMAIN_ID": "7"})
    contexts, nodes, executors = [], [], []
    try:
        for domain in (7, 0):
            ctx = Context()
            rclpy.init(context=ctx, domain_id=domain)
            contexts.append(ctx)
            nodes.append(Node(f"domain_probe_{domain}", context=ctx))
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(nodes[-1])
            executors.append(ex)

        def seen(i):
            return (DEFAULT_NAME, "/") in nodes[i].get_node_names_and_namespaces()

        def spin_both():
            executors[1].spin_once(timeout_sec=0.01)
            return seen(0)

        assert spin_until(executors[0], spin_both, TIMEOUT), "not seen on domain 7"
        spin_until(executors[1], lambda: seen(1), 1.5)
        assert not seen(1), "the node must not be visible on domain 0"
    finally:
        for ex in executors:
            ex.shutdown(timeout_sec=1.0)
        for n in nodes:
            n.destroy_node()
        for ctx in contexts:
            ctx.try_shutdown()


def test_localhost_discovery_range_still_talks_on_lo(start_node, probe, executor):
    """That LOCALHOST keeps RustDDS off other interfaces is checked where there is one
    (test_rcl_behaviour.py); here, that the node still works on lo with it."""
    node = start_node(env={"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    assert wait_in_graph(executor, probe)
    inbox = Inbox()
    subscribe_outputs(probe, inbox)
    pub = js_publisher(probe)
    assert publish_until(executor, pub, joint_state(Q, QD, (8, 8)), lambda: inbox.with_stamp("/com", (8, 8)))
    assert "discovery LOCALHOST" in node.log()


@pytest.mark.parametrize("sig, name", [(signal.SIGTERM, "SIGTERM"), (signal.SIGINT, "SIGINT")])
def test_clean_exit_on_signal(start_node, probe, executor, sig, name):
    node = start_node()
    assert wait_in_graph(executor, probe)
    code, seconds = node.stop(sig)
    assert code == 0, node.log()
    assert seconds < 1.0, seconds
    assert f"received {name}" in node.log()
