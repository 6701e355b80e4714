"""The benchmark's baseline: a minimal rclpy node doing the same job as biped_dynamics_node's
CoM path and services, with numpy.

    python tests/bench/baseline_node.py [--ros-args -r __ns:=/x -r __node:=name]

* subscribes ``joint_states`` (sensor_msgs/JointState, best-effort reader, keep last 10,
  as the Rust node), maps the joints by name, computes the whole-body CoM of the thesis
  robot (SPEC.md, ``chained`` convention) with numpy and publishes ``com``
  (geometry_msgs/PointStamped, reliable, keep last 10) with the input's stamp and frame
  ``pelvis``. Bad messages (lengths, unknown/missing joints, non-finite values) are
  dropped.
* services ``~/pendulum_forces`` (reference_model.pendulum_forces: the corrected eqs
  107-111) and ``~/joint_torques`` (reference_model.rnea: recursive Newton-Euler, fixed or
  floating base), explicit requests only (no ``use_current_state``).

The CoM is a straight numpy transcription of SPEC.md (link orientations as the product of
the joint rotations, eqs 9-23, eq 28), checked against reference_model.com at startup; it
is written for speed (the reference model computes much more than the CoM).
"""

from __future__ import annotations

import math
import sys

import numpy as np

import benchlib as bl

ref = bl.ref


class FastCom:
    """The whole-body CoM (pelvis frame) of a Robot, chained convention."""

    def __init__(self, robot: "ref.Robot"):
        self.axes = [np.asarray(a, dtype=float) for a in robot.axes]
        self.K = [ref.skew(a) for a in self.axes]
        self.K2 = [k @ k for k in self.K]
        self.hip = {s: robot.hip(s) for s in ref.SIDES}
        self.down_thigh = np.array([0.0, 0.0, -robot.M])
        self.down_shank = np.array([0.0, 0.0, -robot.L])
        self.c_thigh = np.array([0.0, 0.0, -robot.m])
        self.c_shank = np.array([0.0, 0.0, -robot.l])
        self.c_foot = np.array([0.0, robot.f, 0.0])
        self.mass = {k: robot.link_mass[k] for k in ref.LINKS}
        self.total = robot.total_mass

    def rot(self, k: int, theta: float) -> np.ndarray:
        return np.eye(3) + math.sin(theta) * self.K[k] + (1.0 - math.cos(theta)) * self.K2[k]

    def __call__(self, q) -> np.ndarray:
        acc = np.zeros(3)  # the pelvis CoM is its origin
        for s, side in enumerate(ref.SIDES):
            o = 4 * s
            O1 = self.rot(0, q[o])
            O2 = O1 @ self.rot(1, q[o + 1])   # thigh
            O3 = O2 @ self.rot(2, q[o + 2])   # shank
            O4 = O3 @ self.rot(3, q[o + 3])   # foot
            hip = self.hip[side]
            knee = hip + O2 @ self.down_thigh
            ankle = knee + O3 @ self.down_shank
            acc = (acc + self.mass[f"{side}_thigh"] * (hip + O2 @ self.c_thigh)
                   + self.mass[f"{side}_shank"] * (knee + O3 @ self.c_shank)
                   + self.mass[f"{side}_foot"] * (ankle + O4 @ self.c_foot))
        return acc / self.total


def main() -> int:
    bl.require_netns()
    import rclpy
    from biped_dynamics_interfaces.srv import JointTorques, PendulumForces
    from geometry_msgs.msg import PointStamped
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    robot = ref.Robot()
    com_of = FastCom(robot)
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(-1.2, 1.2, 8)
        assert np.allclose(com_of(q), ref.com(robot, q), rtol=0, atol=1e-12), "FastCom disagrees"
    names = list(robot.joint_names)
    index_of = {n: i for i, n in enumerate(names)}

    rclpy.init(args=sys.argv)
    node = Node("baseline_node")
    pub = node.create_publisher(PointStamped, "com",
                                QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                                           reliability=ReliabilityPolicy.RELIABLE))
    out = PointStamped()
    out.header.frame_id = "pelvis"
    cache = {"names": None, "perm": None}
    dropped = [0]

    def perm_of(msg_names):
        key = tuple(msg_names)
        if key != cache["names"]:
            perm = [-1] * 8
            for k, n in enumerate(key):
                i = index_of.get(n)
                if i is not None:
                    if perm[i] != -1:
                        return None
                    perm[i] = k
            if -1 in perm:
                return None
            cache["names"], cache["perm"] = key, np.array(perm)
        return cache["perm"]

    def on_joint_state(msg: JointState) -> None:
        perm = perm_of(msg.name)
        if perm is None or len(msg.position) != len(msg.name) or (
                len(msg.velocity) not in (0, len(msg.name))):
            dropped[0] += 1
            return
        q = np.asarray(msg.position)[perm]
        if not np.all(np.isfinite(q)):
            dropped[0] += 1
            return
        c = com_of(q)
        out.header.stamp = msg.header.stamp
        out.point.x, out.point.y, out.point.z = float(c[0]), float(c[1]), float(c[2])
        pub.publish(out)

    node.create_subscription(JointState, "joint_states", on_joint_state,
                             QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                                        reliability=ReliabilityPolicy.BEST_EFFORT))

    def pendulum_forces(req, resp):
        q, qd, qdd = list(req.q), list(req.q_dot), list(req.q_ddot)
        if req.use_current_state:
            resp.success, resp.message = False, "use_current_state is not supported by the baseline"
            return resp
        if not all(math.isfinite(v) for v in q + qd + qdd) or not q[4] > 0:
            resp.success, resp.message = False, "q, q_dot, q_ddot must be finite and l > 0"
            return resp
        m = req.mass or robot.total_mass
        g = req.gravity or robot.gravity
        f = ref.pendulum_forces(q, qd, qdd, m, g)
        resp.f_x, resp.f_y, resp.q_alpha, resp.q_phi, resp.f_l = map(float, f)
        resp.q_used, resp.q_dot_used = q, qd
        resp.success = True
        return resp

    def joint_torques(req, resp):
        if req.use_current_state:
            resp.success, resp.message = False, "use_current_state is not supported by the baseline"
            return resp
        perm = perm_of(req.name)
        n = len(req.name)
        if perm is None or len(req.position) != n or len(req.velocity) not in (0, n) or \
                len(req.acceleration) not in (0, n):
            resp.success, resp.message = False, "bad joint names or lengths"
            return resp
        q = np.asarray(req.position)[perm]
        qd = np.asarray(req.velocity)[perm] if len(req.velocity) else np.zeros(8)
        qdd = np.asarray(req.acceleration)[perm] if len(req.acceleration) else np.zeros(8)
        if req.floating_base:
            p, o = req.base_pose.position, req.base_pose.orientation
            v, a = req.base_velocity, req.base_acceleration
            base = {"q": [p.x, p.y, p.z, o.x, o.y, o.z, o.w],
                    "v": [v.linear.x, v.linear.y, v.linear.z, v.angular.x, v.angular.y, v.angular.z],
                    "a": [a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z]}
            wrench, tau = ref.rnea(robot, q, qd, qdd, base=base)
            w = resp.base_wrench
            w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z = map(float, wrench)
        else:
            tau = ref.rnea(robot, q, qd, qdd)
        resp.name = list(req.name)
        effort = np.empty(n)
        effort[perm] = tau
        resp.effort = effort.tolist()
        resp.success = True
        return resp

    node.create_service(PendulumForces, "~/pendulum_forces", pendulum_forces)
    node.create_service(JointTorques, "~/joint_torques", joint_torques)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        ex.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.get_logger().info(f"exiting; dropped {dropped[0]} bad JointStates")
    ex.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
