"""Service round trips from rclpy (its own process).

    srv_client.py --service /ns/node/pendulum_forces --kind pendulum|torques --calls N
                  --warmup W --pid PID --out OUT.json

One call at a time: ``call_async`` then spinning a SingleThreadedExecutor until the
future is done; the round trip is CLOCK_MONOTONIC before ``call_async`` to after the
future completes. The first response is checked against tests/ros/reference_model.py.
Writes OUT.json with the statistics (µs) and OUT.npy (every round trip, ns).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import benchlib as bl

Q8 = np.array([0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2])
QD8 = np.array([0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35])
QDD8 = np.array([0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7, 0.8])
PQ = [0.1, -0.2, 0.3, 0.8, 2.5]
PQD = [0.0, 0.1, 0.2, -0.3, 0.05]
PQDD = [0.4, 0.0, -0.1, 0.2, 0.3]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--service", required=True)
    ap.add_argument("--kind", choices=["pendulum", "torques"], required=True)
    ap.add_argument("--calls", type=int, default=10_000)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--pid", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=5.0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    bl.require_netns()

    import rclpy
    from biped_dynamics_interfaces.srv import JointTorques, PendulumForces
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node("bench_srv_client")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    robot = bl.ref.Robot()
    if args.kind == "pendulum":
        client = node.create_client(PendulumForces, args.service)
        req = PendulumForces.Request(q=PQ, q_dot=PQD, q_ddot=PQDD)
        expected = bl.ref.pendulum_forces(PQ, PQD, PQDD, robot.total_mass, robot.gravity)

        def values(r):
            return np.array([r.f_x, r.f_y, r.q_alpha, r.q_phi, r.f_l])
    else:
        client = node.create_client(JointTorques, args.service)
        req = JointTorques.Request(name=list(bl.JOINT_NAMES), position=Q8.tolist(),
                                   velocity=QD8.tolist(), acceleration=QDD8.tolist())
        expected = bl.ref.rnea(robot, Q8, QD8, QDD8)

        def values(r):
            return np.array(r.effort)
    summary: dict = {"service": args.service, "kind": args.kind, "ok": False}
    out = Path(args.out)

    deadline = time.monotonic() + 20.0
    while not client.service_is_ready():
        if time.monotonic() > deadline:
            summary["error"] = f"service {args.service} not available within 20 s"
            bl.write_json(out, summary)
            return 1
        ex.spin_once(timeout_sec=0.05)

    mono = time.monotonic_ns
    rtt = np.zeros(args.calls, dtype=np.int64)
    failed = timeouts = 0
    first_error = None
    node0 = bl.proc_sample(args.pid) if args.pid else None
    sys0 = bl.system_sample()
    t_start = 0
    for i in range(args.warmup + args.calls):
        if i == args.warmup:
            node0 = bl.proc_sample(args.pid) if args.pid else None
            sys0 = bl.system_sample()
            t_start = mono()
        t0 = mono()
        fut = client.call_async(req)
        limit = t0 + int(args.timeout * 1e9)
        while not fut.done():
            ex.spin_once(timeout_sec=args.timeout)
            if mono() > limit:
                break
        t1 = mono()
        if not fut.done():
            timeouts += 1
            client.remove_pending_request(fut)
            continue
        resp = fut.result()
        if i == 0:
            first_error = float(np.max(np.abs(values(resp) - expected))) if resp.success else None
            summary["first_response"] = {"success": resp.success, "message": resp.message}
        if not resp.success:
            failed += 1
        if i >= args.warmup:
            rtt[i - args.warmup] = t1 - t0
    t_end = mono()
    node1 = bl.proc_sample(args.pid) if args.pid else None
    sys1 = bl.system_sample()
    np.save(out.with_suffix(".npy"), rtt)
    summary.update({
        "ok": timeouts == 0 and failed == 0 and first_error is not None and first_error < 1e-8,
        "calls": args.calls, "failed": failed, "timeouts": timeouts,
        "max_abs_error_first": first_error,
        "rtt_us": bl.latency_stats_us(rtt[rtt > 0]),
        "calls_per_s": args.calls / ((t_end - t_start) * 1e-9),
        "node_cpu_percent": bl.cpu_percent(node0, node1) if node0 else None,
        "machine_busy_percent": bl.machine_busy_percent(sys0, sys1),
        "loadavg": sys1["loadavg"],
    })
    bl.write_json(out, summary)
    ex.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
