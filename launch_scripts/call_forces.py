#!/usr/bin/env python3
"""Calls biped_dynamics_node's services from rclpy and prints the answers as JSON.

    python3 launch_scripts/call_forces.py [--node /biped/biped_dynamics_node]
        [--q X,Y,ALPHA,PHI,L] [--qd ...] [--qdd ...] [--current] [--torques]

Pendulum forces for the given trajectory point (or, with --current, for the robot's
current pendulum state); with --torques also the joint torques of the current joint
state (pelvis fixed). Needs rclpy and the biped_dynamics_interfaces package on the path
(a sourced colcon workspace, or `. tests/ros/env.sh` after `bash tests/ros/setup_ros_env.sh`).
"""

import argparse
import json
import sys


def numbers(text, n, what):
    values = [float(v) for v in text.split(",")]
    if len(values) != n:
        raise SystemExit(f"call_forces.py: {what} needs {n} comma-separated numbers, got {len(values)}")
    return values


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--node", default="/biped_dynamics_node", help="the node's full name (namespace/name)")
    p.add_argument("--q", default="0,0,0.2,0.5,1.8", help="x_A,y_A,alpha,phi,l")
    p.add_argument("--qd", default="0,0,0,0,0")
    p.add_argument("--qdd", default="0,0,0,0,0")
    p.add_argument("--current", action="store_true", help="use the node's current pendulum state for q and q_dot")
    p.add_argument("--torques", action="store_true", help="also call joint_torques with the current joint state")
    p.add_argument("--timeout", type=float, default=10.0)
    args = p.parse_args(argv)

    try:
        import rclpy
        from rclpy.node import Node
    except ImportError:
        raise SystemExit("call_forces.py: rclpy is not importable: source your ROS 2 Jazzy setup "
                         "(or `. tests/ros/env.sh` after `bash tests/ros/setup_ros_env.sh`)")
    try:
        from biped_dynamics_interfaces.srv import JointTorques, PendulumForces
    except ImportError:
        raise SystemExit("call_forces.py: the interface package biped_dynamics_interfaces is not built: "
                         "build msg/ in your colcon workspace (colcon build --packages-select "
                         "biped_dynamics_interfaces; source install/setup.bash), or run "
                         "`bash tests/ros/setup_ros_env.sh && . tests/ros/env.sh`")

    rclpy.init()
    node = Node("call_forces")
    try:
        out = {}
        client = node.create_client(PendulumForces, f"{args.node}/pendulum_forces")
        if not client.wait_for_service(timeout_sec=args.timeout):
            raise SystemExit(f"call_forces.py: no service {args.node}/pendulum_forces after {args.timeout} s: "
                             "is the node running (same ROS_DOMAIN_ID, same network)? `--node` names it")
        req = PendulumForces.Request()
        req.use_current_state = args.current
        req.q = numbers(args.q, 5, "--q")
        req.q_dot = numbers(args.qd, 5, "--qd")
        req.q_ddot = numbers(args.qdd, 5, "--qdd")
        res = call(node, client, req, args.timeout)
        out["pendulum_forces"] = {
            "success": res.success, "message": res.message,
            "F_x": res.f_x, "F_y": res.f_y, "Q_alpha": res.q_alpha, "Q_phi": res.q_phi, "F_l": res.f_l,
            "q_used": list(res.q_used), "q_dot_used": list(res.q_dot_used),
        }
        if args.torques:
            client = node.create_client(JointTorques, f"{args.node}/joint_torques")
            client.wait_for_service(timeout_sec=args.timeout)
            req = JointTorques.Request()
            req.use_current_state = True
            res = call(node, client, req, args.timeout)
            out["joint_torques"] = {"success": res.success, "message": res.message,
                                    "effort": dict(zip(res.name, res.effort))}
        print(json.dumps(out, indent=2))
        return 0 if all(v["success"] for v in out.values()) else 1
    finally:
        node.destroy_node()
        rclpy.shutdown()


def call(node, client, req, timeout):
    import rclpy
    future = client.call_async(req)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise SystemExit(f"call_forces.py: {client.srv_name} did not answer within {timeout} s")
    return future.result()


if __name__ == "__main__":
    sys.exit(main())
