"""CPU per JointState of the node with SROS2 (encrypted, as sros2's default governance
asks) against the same node without security, in the same run.

    bash tests/bench/run_security.sh [--rate 1000] [--seconds 20] [--repeats 3]

Both targets are the security build (target/security/biped_dynamics_node), so the code
is the same and only the participant's security differs. Each is fed by the Fast DDS peer
of the SROS2 tests (tests/ros/sros2_peer: reliable JointState writer, and a reliable `com`
reader so that the node publishes `com`, its only heard output here, as in run_e2e.sh's
probe), secured with its own enclave or not. The secured pair runs on ROS domain 0, the
unsecured pair on domain 1. Windows alternate (unsecured, secured, unsecured, ...) and only
one pair runs at a time, so both see the same background load; each window starts after a
warm-up once `com` flows. CPU = utime + stime of all the node's threads over the window
(/proc/PID/stat); per message = that CPU / the JointStates the peer sent in the window.
The verdict takes each target's median over the repeats.

Writes tests/bench/results/security-<date>.md and .json. Runs only inside tests/ros/netns.sh.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import benchlib as bl  # noqa: E402

REPO = HERE.parents[1]
SEC = Path(os.environ.get("BIPED_SECURITY_BIN_DIR") or REPO / "target" / "security")
NODE, PEER = SEC / "biped_dynamics_node", SEC / "sros2_peer"
Q = [0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2]
QD = [0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35]


class Lines:
    """A child process whose stdout lines are collected."""

    def __init__(self, args, env):
        self.args = args
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, text=True,
                                     bufsize=1)
        self.lines: list[str] = []
        self.lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            with self.lock:
                self.lines.append(line.rstrip("\n"))

    def last(self, prefix: str) -> str | None:
        with self.lock:
            return next((l for l in reversed(self.lines) if l.startswith(prefix)), None)

    def text(self) -> str:
        with self.lock:
            return "\n".join(self.lines)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def counts(peer: Lines) -> tuple[int, int, float] | None:
    """(sent, com received, peer time) from the peer's latest report line."""
    line = peer.last("sent ")
    if line is None:
        return None
    p = line.split()
    return int(p[1]), int(p[3]), float(p[7])


def keystore(root: Path) -> Path:
    ks = root / "keystore"
    env = dict(os.environ, ROS_DOMAIN_ID="0")
    for args in (["create_keystore", str(ks)],
                 ["create_enclave", str(ks), "/bench/biped_dynamics_node"],
                 ["create_enclave", str(ks), "/bench/sros2_peer"]):
        subprocess.run(["ros2", "security", *args], check=True, capture_output=True, env=env, timeout=120)
    return ks


def base_env() -> dict[str, str]:
    env = dict(os.environ)
    for k in ("ROS_SECURITY_ENABLE", "ROS_SECURITY_KEYSTORE", "ROS_SECURITY_STRATEGY",
              "ROS_SECURITY_ENCLAVE_OVERRIDE"):
        env.pop(k, None)
    return env


def start_target(secured: bool, ks: Path) -> tuple[Lines, dict[str, str], list[str]]:
    """The node of one target, and the environment and arguments of its peer."""
    ns = "/bench_sec" if secured else "/bench_plain"
    env = base_env()
    env["ROS_DOMAIN_ID"] = "0" if secured else "1"
    node_args = [str(NODE), "--ros-args", "-r", f"__ns:={ns}"]
    peer_args = [str(PEER), "--ns", ns, "--domain", env["ROS_DOMAIN_ID"], "--quiet", "--no-tf", "--report-period", "0.1"]
    if secured:
        env.update(ROS_SECURITY_ENABLE="true", ROS_SECURITY_KEYSTORE=str(ks), ROS_SECURITY_STRATEGY="Enforce")
        node_args += ["--enclave", "/bench/biped_dynamics_node"]
        peer_args += ["--enclave", str(ks / "enclaves" / "bench" / "sros2_peer")]
    for name, q, qd in zip(bl.JOINT_NAMES, Q, QD):
        peer_args += ["--joint", f"{name}={q}:{qd}"]
    return Lines(node_args, env), env, peer_args


def window(node: Lines, env, peer_args, rate: float, seconds: float, warmup: float) -> dict:
    peer = Lines(peer_args + ["--rate", str(rate)], env)
    try:
        deadline = time.monotonic() + 60
        while (c := counts(peer)) is None or c[1] == 0:
            if time.monotonic() > deadline or peer.proc.poll() is not None:
                raise RuntimeError(f"no com within 60 s:\n{peer.text()[-2000:]}\n{node.text()[-2000:]}")
            time.sleep(0.05)
        time.sleep(warmup)
        c0, p0, s0, th0 = counts(peer), bl.proc_sample(node.proc.pid), bl.system_sample(), bl.thread_ticks(node.proc.pid)
        time.sleep(seconds)
        c1, p1, s1, th1 = counts(peer), bl.proc_sample(node.proc.pid), bl.system_sample(), bl.thread_ticks(node.proc.pid)
    finally:
        peer.stop()
    dt = (p1["t_ns"] - p0["t_ns"]) * 1e-9
    cpu_s = (p1["ticks"] - p0["ticks"]) / bl.CLK_TCK
    sent, got = c1[0] - c0[0], c1[1] - c0[1]
    wakes = sum(v[3] for v in th1.values()) - sum(th0.get(k, [0, 0, 0, 0])[3] for k in th1)
    return {"seconds": dt, "cpu_percent": 100 * cpu_s / dt, "sent": sent, "com": got,
            "sent_rate": sent / (c1[2] - c0[2]), "us_per_msg": 1e6 * cpu_s / sent if sent else None,
            "wakeups_per_msg": wakes / sent if sent else None,
            "user_percent": bl.cpu_split_percent(p0, p1)["user"], "sys_percent": bl.cpu_split_percent(p0, p1)["sys"],
            "loadavg": s1["loadavg"], "machine_busy_percent": bl.machine_busy_percent(s0, s1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--warmup", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out-dir", type=Path, default=HERE / "results")
    a = ap.parse_args()
    bl.require_netns()
    for p in (NODE, PEER):
        if not os.access(p, os.X_OK):
            sys.exit(f"{p} not found: run tests/ros/setup_security.sh")
    root = Path(tempfile.mkdtemp(prefix="biped-sec-bench-"))
    ks = keystore(root)
    targets = {}
    for secured in (False, True):
        targets[secured] = start_target(secured, ks)
    results: dict[str, list[dict]] = {"unsecured": [], "secured": []}
    try:
        time.sleep(1.0)
        for r in range(a.repeats):
            for secured in (False, True):
                name = "secured" if secured else "unsecured"
                node, env, peer_args = targets[secured]
                w = window(node, env, peer_args, a.rate, a.seconds, a.warmup)
                results[name].append(w)
                print(f"[{r + 1}/{a.repeats}] {name:9s} {w['us_per_msg']:7.1f} us/msg  cpu {w['cpu_percent']:5.1f} %  "
                      f"sent {w['sent']} ({w['sent_rate']:.0f}/s)  com {w['com']}  "
                      f"wake-ups {w['wakeups_per_msg']:.2f}/msg  load {w['loadavg'][0]:.1f}", flush=True)
    finally:
        logs = {}
        for secured, (node, _, _) in targets.items():
            node.stop()
            logs["secured" if secured else "unsecured"] = node.text()
    med = {k: statistics.median(w["us_per_msg"] for w in v) for k, v in results.items()}
    ratio = med["secured"] / med["unsecured"]
    stamp = time.strftime("%Y-%m-%d_%H%M%S")
    a.out_dir.mkdir(parents=True, exist_ok=True)
    out = a.out_dir / f"security-{stamp}"
    rows = ["| window | unsecured µs/msg | secured µs/msg | secured / unsecured | com delivered (uns. / sec.) | load avg |",
            "| --- | --- | --- | --- | --- | --- |"]
    for i, (u, s) in enumerate(zip(results["unsecured"], results["secured"])):
        rows.append(f"| {a.rate:.0f} Hz #{i + 1} | {u['us_per_msg']:.1f} | {s['us_per_msg']:.1f} | "
                    f"{s['us_per_msg'] / u['us_per_msg']:.2f} | {u['com'] / u['sent']:.3f} / {s['com'] / s['sent']:.3f} | "
                    f"{u['loadavg'][0]:.1f} / {s['loadavg'][0]:.1f} |")
    rows.append(f"| **median** | **{med['unsecured']:.1f}** | **{med['secured']:.1f}** | **{ratio:.2f}** | | |")
    md = (f"# SROS2 CPU per JointState, {stamp}\n\n"
          f"`tests/bench/security_cpu.py --rate {a.rate:g} --seconds {a.seconds:g} --repeats {a.repeats}`: "
          f"target/security/biped_dynamics_node with and without security (sros2's default governance: "
          f"discovery, liveliness and data encrypted, RTPS messages signed), fed by tests/ros/sros2_peer "
          f"(Fast DDS 2.9), `com` heard.\n\n" + "\n".join(rows) +
          f"\n\nTarget: secured ≤ 2 × unsecured; measured {ratio:.2f} ×.\n")
    (out.with_suffix(".md")).write_text(md)
    bl.write_json(out.with_suffix(".json"), {"args": vars(a) | {"out_dir": str(a.out_dir)}, "results": results,
                                             "median_us_per_msg": med, "ratio": ratio, "node_logs": logs})
    print(md)
    print(f"wrote {out}.md and .json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
