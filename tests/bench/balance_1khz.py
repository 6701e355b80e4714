"""The node with every input and every output at 1 kHz on a humanoid, against the
cheapest ros2-client relay of the same shape (and the rclpy baseline) in the same run.

    bash tests/ros/netns.sh python tests/bench/balance_1khz.py [--rounds 3] [--seconds 20]
        [--urdf tests/data/gold/urdf/simple_humanoid_classical.urdf] [-p NAME:=VALUE ...]

Per window: a reliable rclpy publisher sends the JointState (every joint of the URDF,
positions and velocities), an Imu and one WrenchStamped per foot, all stamped alike, at the
rate; `listener.py` holds a subscription to every topic the node publishes (so the node
computes them all); `com_subscriber.py` times `com`. The relay and the baseline get the
same publisher (the relay reads the JointState only; the baseline is the thesis robot's
rclpy node, so it gets the thesis JointState). Windows are interleaved over the targets,
`--rounds` times; the verdict takes each target's median. Writes
tests/bench/results/balance-<date>.md and .json.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

import benchlib as bl

HERE, REPO, PY = bl.HERE, bl.REPO, sys.executable


def die_with_parent() -> None:
    import ctypes

    ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def movable_joints(urdf: Path) -> list[str]:
    root = ET.parse(urdf).getroot()
    return [j.get("name") for j in root.iter("joint")
            if j.get("type") not in ("fixed", "floating", "planar") and j.find("mimic") is None]


def start(cmd, log: Path, env=None) -> subprocess.Popen:
    f = open(log, "w", encoding="utf-8")
    return subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, cwd=REPO, env=env, preexec_fn=die_with_parent)


def stop(p: subprocess.Popen | None) -> None:
    if p is None or p.poll() is not None:
        return
    p.send_signal(signal.SIGTERM)
    try:
        p.wait(10)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def wait_file(path: Path, timeout: float, procs) -> bool:
    deadline = time.monotonic() + timeout
    while not path.exists():
        if time.monotonic() > deadline or any(p is not None and p.poll() is not None for p in procs):
            return False
        time.sleep(0.02)
    return True


def window(target: str, args, work: Path, k: int, joints: list[str]) -> dict:
    ns = f"/bal_{target}_{k}"
    tag = work / f"{target}-{k}"
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    node_bin = Path(args.node_bin)
    pub_extra: list[str] = []
    if target == "ours":
        cmd = [str(node_bin), "--ros-args", "-r", f"__ns:={ns}", "-p", f"config_file:={args.urdf}",
               "-p", f"left_foot_frame:={args.left_foot}", "-p", f"right_foot_frame:={args.right_foot}",
               "-p", "use_imu:=true"]
        for p in args.param:
            cmd += ["-p", p]
        pub_extra = ["--names", ",".join(joints), "--imu", f"{ns}/imu",
                     "--wrench", f"{ns}/left_foot/wrench:{args.left_foot}:{args.fz}",
                     "--wrench", f"{ns}/right_foot/wrench:{args.right_foot}:{args.fz}"]
        probe_type = "point"
    elif target == "relay_hook":
        cmd = [str(node_bin.parent / "biped_bench_relay"), "--ns", ns, "--hook"]
        # the same four messages per tick (the relay reads only the JointState)
        pub_extra = ["--names", ",".join(joints), "--imu", f"{ns}/imu",
                     "--wrench", f"{ns}/left_foot/wrench:{args.left_foot}:{args.fz}",
                     "--wrench", f"{ns}/right_foot/wrench:{args.right_foot}:{args.fz}"]
        probe_type = "relay"
    else:  # baseline: the thesis robot's rclpy node (its only job)
        cmd = [PY, str(HERE / "baseline_node.py"), "--ros-args", "-r", f"__ns:={ns}"]
        probe_type = "point"
    target_p = start(cmd, Path(f"{tag}-target.log"), env)
    listener = None
    procs = [target_p]
    try:
        if target == "ours":
            ready_l = Path(f"{tag}-listener.ready")
            listener = start([PY, str(HERE / "listener.py"), "--ready", str(ready_l), "--all-of", f"{ns}/biped_dynamics_node"],
                             Path(f"{tag}-listener.log"), env)
            procs.append(listener)
            if not wait_file(ready_l, 60, procs):
                return {"target": target, "error": "listener not ready: " + Path(f"{tag}-listener.log").read_text()[-500:]
                        + Path(f"{tag}-target.log").read_text()[-1500:]}
        ready, first = Path(f"{tag}.ready"), Path(f"{tag}.first")
        probe = start([PY, str(HERE / "com_subscriber.py"), "--topic", f"{ns}/com", "--type", probe_type,
                       "--ready", str(ready), "--first-file", str(first), "--out", f"{tag}-probe",
                       "--check-every", "1000000000"], Path(f"{tag}-probe.log"), env)
        procs.append(probe)
        if not wait_file(ready, 60, procs):
            return {"target": target, "error": "probe not ready: " + Path(f"{tag}-target.log").read_text()[-1500:]}
        pub_out = Path(f"{tag}-pub.json")
        rc = subprocess.run([PY, str(HERE / "js_publisher.py"), "--topic", f"{ns}/joint_states", "--rate", str(args.rate),
                             "--seconds", str(args.seconds), "--warmup", "2", "--first-file", str(first),
                             "--pid", str(target_p.pid), "--out", str(pub_out), *pub_extra],
                            cwd=REPO, env=env, preexec_fn=die_with_parent).returncode
        time.sleep(0.5)  # the last outputs arrive
        stop(probe)
        pub = json.loads(pub_out.read_text())
        if rc != 0 or not pub.get("ok"):
            return {"target": target, "error": pub.get("error", f"publisher exit {rc}")}
        sent = np.load(pub_out.with_suffix(".npy"))
        got = np.load(f"{tag}-probe.npz")
        recv = dict(zip(got["stamps"].tolist(), got["recv"].tolist()))
        lat = [recv[s] - s for s in sent.tolist() if s in recv]
        lost = int(len(sent) - len(lat))
        cpu = pub["node_cpu_percent"]
        return {"target": target, "published": int(len(sent)), "lost": lost, "rate": pub["achieved_rate"],
                "cpu_percent": cpu, "cpu_us_per_msg": cpu / 100.0 / pub["achieved_rate"] * 1e6,
                "latency_us": bl.latency_stats_us(lat), "machine_busy_percent": pub["machine_busy_percent"],
                "loadavg": [pub["system_before"]["loadavg"], pub["system_after"]["loadavg"]],
                "listener": Path(f"{tag}-listener.log").read_text().strip() if listener else ""}
    finally:
        for p in reversed(procs):
            stop(p)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--urdf", default=str(REPO / "tests/data/gold/urdf/simple_humanoid_classical.urdf"))
    ap.add_argument("--left-foot", default="l_ankle")
    ap.add_argument("--right-foot", default="r_ankle")
    ap.add_argument("--fz", type=float, default=150.0, help="N along each foot's z in the wrenches")
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--targets", default="ours,relay_hook,baseline")
    ap.add_argument("-p", "--param", action="append", default=[], help="NAME:=VALUE for the node")
    ap.add_argument("--node-bin", default=os.environ.get("BIPED_NODE_BIN", str(REPO / "target/release/biped_dynamics_node")))
    ap.add_argument("--out-dir", default=str(HERE / "results"))
    args = ap.parse_args()
    bl.require_netns()
    joints = movable_joints(Path(args.urdf))
    work = Path(os.environ.get("TMPDIR", "/tmp")) / f"biped-balance-{os.getpid()}"
    work.mkdir(parents=True)
    date = time.strftime("%Y-%m-%d_%H%M%S", time.gmtime())
    load0 = os.getloadavg()
    runs = []
    for k in range(args.rounds):
        for t in args.targets.split(","):
            r = window(t, args, work, k, joints)
            runs.append(r)
            print(f"[balance] round {k + 1} {t}: " + (r["error"] if "error" in r else
                  f"CPU {r['cpu_us_per_msg']:.1f} µs/msg, p50 {r['latency_us'].get('p50', float('nan')):.0f} µs, "
                  f"lost {r['lost']}/{r['published']}, load {r['loadavg'][1][0]:.2f}"), flush=True)
    med = {}
    for t in args.targets.split(","):
        ok = [r for r in runs if r["target"] == t and "error" not in r]
        if ok:
            med[t] = {"cpu_us_per_msg": statistics.median(r["cpu_us_per_msg"] for r in ok),
                      "p50_us": statistics.median(r["latency_us"]["p50"] for r in ok),
                      "p99_us": statistics.median(r["latency_us"]["p99"] for r in ok),
                      "lost": sum(r["lost"] for r in ok), "published": sum(r["published"] for r in ok), "windows": len(ok)}
    load1 = os.getloadavg()
    lines = [f"# The node with every input and output at {args.rate:g} Hz — {date} UTC", "",
             f"Robot `{Path(args.urdf).name}` ({len(joints)} joints), Imu and two WrenchStamped with every JointState, "
             f"every published topic subscribed; {args.rounds} rounds of {args.seconds:g} s per target, interleaved. "
             f"Load average before {load0[0]:.2f}, after {load1[0]:.2f} (2 cores). Node parameters: "
             + (" ".join(f"`{p}`" for p in args.param) or "defaults") + ".", "",
             "| target | CPU per JointState (µs, median) | latency p50 / p99 (µs) | lost / published | windows |",
             "| --- | --- | --- | --- | --- |"]
    for t, m in med.items():
        lines.append(f"| {t} | {m['cpu_us_per_msg']:.1f} | {m['p50_us']:.0f} / {m['p99_us']:.0f} | {m['lost']} / {m['published']} | {m['windows']} |")
    if "ours" in med and "relay_hook" in med:
        lines += ["", f"CPU ours / relay_hook: **{med['ours']['cpu_us_per_msg'] / med['relay_hook']['cpu_us_per_msg']:.2f}**"]
    if "ours" in med and "baseline" in med:
        lines.append(f"Latency p50 ours / rclpy baseline: **{med['ours']['p50_us'] / med['baseline']['p50_us']:.2f}**")
    listened = next((r["listener"] for r in runs if r.get("listener")), "")
    lines += ["", f"Topics held by the listener: {listened.removeprefix('listener: ')}"]
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"balance-{date}.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    bl.write_json(out / f"balance-{date}.json", {"runs": runs, "medians": med, "args": vars(args)})
    print("\n".join(lines))
    print(f"[balance] wrote {out}/balance-{date}.md and .json")
    return 0 if med else 1


if __name__ == "__main__":
    sys.exit(main())
