"""Round trips of `~/joint_torques` with contacts, from rclpy, beside the cheapest service
of the node (`~/pendulum_forces`: the floor of an rclpy call here).

    bash tests/ros/netns.sh python tests/bench/contact_torques.py [--calls 2000]

The node serves the 29-joint humanoid; the requests: both soles as flat contacts with
friction and soles (the QP), the same without limits (least norm), and one sole. Each
reply is checked for success; the figures are p50/p90/p99 of the round trip (µs), one call
at a time. Writes tests/bench/results/contact-torques-<date>.md.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import benchlib as bl

HERE, REPO = bl.HERE, bl.REPO


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--node-bin", default=os.environ.get("BIPED_NODE_BIN", str(REPO / "target/release/biped_dynamics_node")))
    ap.add_argument("--out-dir", default=str(HERE / "results"))
    args = ap.parse_args()
    bl.require_netns()
    gold = json.loads((REPO / "tests/data/gold/urdf/gold2.json").read_text())["simple_humanoid_classical"]
    urdf = REPO / "tests/data/gold/urdf" / gold["file"]
    ns = "/bench_contacts"
    node = subprocess.Popen([args.node_bin, "--ros-args", "-r", f"__ns:={ns}", "-p", f"config_file:={urdf}",
                             "-p", "left_foot_frame:=l_ankle", "-p", "right_foot_frame:=r_ankle"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, cwd=REPO)
    import rclpy
    from biped_dynamics_interfaces.srv import JointTorques, PendulumForces
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    try:
        client_node = rclpy.create_node("bench_contact_torques")
        ex = SingleThreadedExecutor()
        ex.add_node(client_node)
        torques = client_node.create_client(JointTorques, f"{ns}/biped_dynamics_node/joint_torques")
        pendulum = client_node.create_client(PendulumForces, f"{ns}/biped_dynamics_node/pendulum_forces")
        deadline = time.monotonic() + 30
        while not (torques.service_is_ready() and pendulum.service_is_ready()):
            if time.monotonic() > deadline:
                print("services not available within 30 s", file=sys.stderr)
                return 1
            ex.spin_once(timeout_sec=0.05)
        case = gold["cases"][0]
        names = list(case["q"])

        def req(contacts, mu=0.0, sole=(0.0, 0.0)):
            r = JointTorques.Request(name=names, position=[case["q"][n] for n in names], floating_base=True,
                                     contacts=contacts, mu=mu, sole_length=sole[0], sole_width=sole[1])
            r.base_pose.position.z = 0.8
            r.base_pose.orientation.w = 1.0
            return r

        cases = {
            "pendulum_forces (the floor)": (pendulum, PendulumForces.Request(q=[0.1, -0.2, 0.3, 0.8, 2.5])),
            "joint_torques, no contacts": (torques, req([])),
            "joint_torques, one sole": (torques, req(["l_ankle"])),
            "joint_torques, two soles, least norm": (torques, req(["l_ankle", "r_ankle"])),
            "joint_torques, two soles, mu 1.0 and 0.3 x 0.2 m soles (QP)": (torques, req(["l_ankle", "r_ankle"], 1.0, (0.3, 0.2))),
        }
        rows = []
        for label, (client, request) in cases.items():
            rtt = []
            message = ""
            for i in range(args.warmup + args.calls):
                t0 = time.monotonic_ns()
                fut = client.call_async(request)
                while not fut.done():
                    ex.spin_once(timeout_sec=5.0)
                t1 = time.monotonic_ns()
                r = fut.result()
                ok = getattr(r, "success", True)
                if not ok:
                    print(f"{label}: refused: {r.message}", file=sys.stderr)
                    return 1
                message = getattr(r, "message", "")
                if i >= args.warmup:
                    rtt.append(t1 - t0)
            s = bl.latency_stats_us(rtt)
            rows.append((label, s, message))
            print(f"[contacts] {label}: p50 {s['p50']:.0f} µs, p90 {s['p90']:.0f}, p99 {s['p99']:.0f} ({message})", flush=True)
    finally:
        node.send_signal(signal.SIGTERM)
        node.wait(10)
        rclpy.try_shutdown()
    date = time.strftime("%Y-%m-%d_%H%M%S", time.gmtime())
    load = os.getloadavg()
    lines = [f"# ~/joint_torques with contacts, from rclpy — {date} UTC", "",
             f"29-joint humanoid, {args.calls} calls each after {args.warmup}, one at a time; load average {load[0]:.2f} "
             "(2 cores).", "", "| request | p50 (µs) | p90 | p99 | the node's message |", "| --- | --- | --- | --- | --- |"]
    lines += [f"| {l} | {s['p50']:.0f} | {s['p90']:.0f} | {s['p99']:.0f} | {m} |" for l, s, m in rows]
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"contact-torques-{date}.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
