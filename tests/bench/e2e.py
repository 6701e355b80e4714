"""End-to-end benchmark of biped_dynamics_node against a minimal rclpy baseline.

Run it through tests/bench/run_e2e.sh (or soak.sh), which builds everything and runs this
file inside tests/ros/netns.sh's loopback-only network namespace; it refuses to run
anywhere else.

For every load (100 Hz, 1 kHz, as fast as rclpy can publish; configurable) and every
target (our node; the rclpy baseline tests/bench/baseline_node.py; the baseline
restricted to UDPv4, i.e. without Fast DDS's shared-memory transport, as the Rust node
is; as diagnostics, our node without /tf and markers, and no node at all), one process publishes JointState (js_publisher.py) and another subscribes
the target's ``com`` (com_subscriber.py). The loads are interleaved (100 Hz on each
target, then 1 kHz on each, ...), so that both see the same background load. Then the
service round trips (srv_client.py) of both services of every target.

Measured: JointState → com latency from the header stamps (CLOCK_MONOTONIC, same
machine), messages lost (stamps published in the window minus stamps received), the
target's CPU share (/proc/PID/stat utime+stime over the window) and RSS
(/proc/PID/status VmRSS, sampled over the whole run), service round trips (p50/p99/max).
Writes a markdown table and the raw JSON to tests/bench/results/.

    e2e.py [--quick] [--loads 100:30,1000:60,max:20] [--warmup S] [--service-calls N]
           [--targets ours,baseline,baseline_udp[,ours_lean,direct]] [--idle S] [--out-dir DIR]
    e2e.py --soak [--soak-seconds 600] [--soak-rate 1000] [--targets ours]

Every option has an environment variable (BENCH_LOADS, BENCH_WARMUP,
BENCH_SERVICE_CALLS, BENCH_TARGETS, BENCH_IDLE, BENCH_OUT_DIR, BENCH_SOAK_SECONDS,
BENCH_SOAK_RATE, BENCH_NODE_BIN); a flag wins over its variable.
"""

from __future__ import annotations

import argparse
import ctypes
import datetime as dt
import hashlib
import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

import benchlib as bl

_LIBC = ctypes.CDLL(None, use_errno=True)


def die_with_parent() -> None:
    """preexec_fn: the child gets SIGTERM when this process dies (PR_SET_PDEATHSIG), so that
    an interrupted run leaves no node behind."""
    _LIBC.prctl(1, signal.SIGTERM)


HERE = bl.HERE
REPO = bl.REPO
PY = sys.executable

FULL = {"loads": "100:30,1000:60,max:20", "warmup": 2.0, "service_calls": 10_000,
        "targets": "ours,baseline,baseline_udp,direct", "idle": 5.0}
QUICK = {"loads": "100:5,1000:10,max:5", "warmup": 1.0, "service_calls": 1000,
         "targets": "ours,baseline", "idle": 2.0}
SOAK = {"soak_seconds": 600.0, "soak_rate": 1000.0, "targets": "ours", "warmup": 10.0}

TARGET_LABEL = {"ours": "ours (Rust node)", "ours_lean": "ours, no tf/markers", "baseline": "rclpy baseline",
                "baseline_udp": "rclpy baseline, UDPv4 only",
                "direct": "no node (JointState straight to the probe)",
                "relay": "minimal ros2-client relay", "relay_hook": "minimal relay, on the DDS thread"}


# --------------------------------------------------------------------------------------
# targets: the processes under test
# --------------------------------------------------------------------------------------

class Target:
    def __init__(self, name: str, node_bin: Path, workdir: Path):
        self.name = name
        self.workdir = workdir
        self.env = dict(os.environ)
        self.env.pop("ROS_DOMAIN_ID", None)
        if name in ("ours", "ours_lean"):
            self.ns = f"/bench_{name}"
            self.node = "biped_dynamics_node"
            self.cmd = [str(node_bin), "--ros-args", "-r", f"__ns:={self.ns}"]
            if name == "ours_lean":  # diagnostic: without the two biggest outputs nobody reads here
                self.cmd += ["-p", "publish_tf:=false", "-p", "publish_markers:=false"]
        elif name in ("baseline", "baseline_udp"):
            self.ns = f"/bench_{name}"
            self.node = "baseline_node"
            self.cmd = [PY, str(HERE / "baseline_node.py"), "--ros-args", "-r", f"__ns:={self.ns}"]
            if name == "baseline_udp":
                self.env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
        elif name in ("relay", "relay_hook"):  # the floor: src/bin/biped_bench_relay.rs, same crates
            self.ns = f"/bench_{name}"
            self.node = None
            self.cmd = [str(node_bin.parent / "biped_bench_relay"), "--ns", self.ns]
            if name == "relay_hook":
                self.cmd.append("--hook")
        elif name == "direct":  # diagnostic: no node, the probe subscribes joint_states itself
            self.ns = "/bench_direct"
            self.node = None
            self.cmd = None
        else:
            raise SystemExit(f"unknown target {name!r} (ours, ours_lean, baseline, baseline_udp, relay, relay_hook, "
                             "direct)")
        self.proc: subprocess.Popen | None = None
        self.log_path = workdir / f"{name}.log"
        self.samples: list[dict] = []

    @property
    def probe_type(self) -> str:
        if self.cmd is None:
            return "joint_state"
        return "relay" if self.name.startswith("relay") else "point"

    @property
    def js_topic(self) -> str:
        return f"{self.ns}/joint_states"

    @property
    def com_topic(self) -> str:
        return self.js_topic if self.cmd is None else f"{self.ns}/com"

    def service(self, kind: str) -> str:
        return f"{self.ns}/{self.node}/{'pendulum_forces' if kind == 'pendulum' else 'joint_torques'}"

    def start(self) -> None:
        if self.cmd is None:
            return
        self._log = open(self.log_path, "w", encoding="utf-8")
        self.proc = subprocess.Popen(self.cmd, stdout=self._log, stderr=subprocess.STDOUT, env=self.env,
                                     cwd=REPO, preexec_fn=die_with_parent)

    @property
    def pid(self) -> int:
        return 0 if self.proc is None else self.proc.pid

    def alive(self) -> bool:
        return self.cmd is None or (self.proc is not None and self.proc.poll() is None)

    def stop(self) -> dict:
        if self.proc is None:
            return {}
        if self.proc.poll() is not None:
            return {"exit_code": self.proc.returncode, "stop_s": 0.0, "was_running": False}
        t0 = time.monotonic()
        self.proc.send_signal(signal.SIGTERM)
        try:
            code = self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
            return {"exit_code": code, "stop_s": None, "was_running": True, "killed": True}
        finally:
            self._log.close()
        return {"exit_code": code, "stop_s": time.monotonic() - t0, "was_running": True}


class Monitor(threading.Thread):
    """Samples every target's /proc (CPU ticks, RSS) and the machine's load periodically."""

    def __init__(self, targets: list[Target], period: float):
        super().__init__(daemon=True)
        self.targets = targets
        self.period = period
        self.system: list[dict] = []
        self._halt = threading.Event()

    def run(self) -> None:
        while not self._halt.is_set():
            for t in self.targets:
                if t.pid and t.alive():
                    s = bl.proc_sample(t.pid)
                    if s.get("alive"):
                        t.samples.append(s)
            self.system.append(bl.system_sample())
            self._halt.wait(self.period)

    def stop(self) -> None:
        self._halt.set()
        self.join(5)


# --------------------------------------------------------------------------------------
# one load on one target
# --------------------------------------------------------------------------------------

def wait_file(path: Path, timeout: float, proc: subprocess.Popen | None = None) -> bool:
    deadline = time.monotonic() + timeout
    while not path.exists():
        if time.monotonic() > deadline or (proc is not None and proc.poll() is not None):
            return False
        time.sleep(0.02)
    return True


def run_load(target: Target, label: str, rate: float | None, seconds: float, warmup: float,
             workdir: Path, velocities: bool) -> dict:
    tag = f"{target.name}-{label}"
    ready, first = workdir / f"{tag}.ready", workdir / f"{tag}.first"
    sub_out, pub_out = workdir / f"{tag}-sub", workdir / f"{tag}-pub.json"
    res: dict = {"target": target.name, "load": label, "rate": rate, "seconds": seconds, "ok": False}
    if not target.alive():
        res["error"] = f"{target.name} is not running"
        return res
    sub_log = open(workdir / f"{tag}-sub.log", "w", encoding="utf-8")
    sub = subprocess.Popen([PY, str(HERE / "com_subscriber.py"), "--topic", target.com_topic,
                            "--ready", str(ready), "--first-file", str(first), "--out", str(sub_out),
                            "--type", target.probe_type],
                           stdout=sub_log, stderr=subprocess.STDOUT, cwd=HERE,
                           preexec_fn=die_with_parent)
    try:
        if not wait_file(ready, 30, sub):
            res["error"] = "the subscriber never matched the target's com writer"
            return res
        pub_cmd = [PY, str(HERE / "js_publisher.py"), "--topic", target.js_topic,
                   "--rate", "max" if rate is None else str(rate), "--seconds", str(seconds),
                   "--warmup", str(warmup), "--first-file", str(first), "--pid", str(target.pid),
                   "--out", str(pub_out)]
        if not velocities:
            pub_cmd.append("--no-velocity")
        with open(workdir / f"{tag}-pub.log", "w", encoding="utf-8") as pub_log:
            pub = subprocess.run(pub_cmd, stdout=pub_log, stderr=subprocess.STDOUT, cwd=HERE,
                                 timeout=seconds + warmup + 90, preexec_fn=die_with_parent)
        time.sleep(3.0 if rate is None else 1.0)  # let in-flight outputs arrive
    finally:
        sub.send_signal(signal.SIGINT)
        try:
            sub.wait(120)
        except subprocess.TimeoutExpired:
            sub.kill()
            sub.wait()
        sub_log.close()
    if not pub_out.exists():
        res["error"] = f"the publisher wrote no result (exit {pub.returncode})"
        return res
    p = json.loads(pub_out.read_text())
    res["publisher"] = {k: v for k, v in p.items() if k not in ("node_before", "node_after")}
    if not p.get("ok"):
        res["error"] = p.get("error", "publisher failed")
        return res
    s = json.loads(sub_out.with_suffix(".json").read_text())
    data = np.load(sub_out.with_suffix(".npz"))
    pub_stamps = np.load(pub_out.with_suffix(".npy"))
    stamps, recv = data["stamps"], data["recv"]
    in_window = np.isin(stamps, pub_stamps)
    unique = np.unique(stamps[in_window])
    lat = recv[in_window] - stamps[in_window]
    res.update({
        "ok": True,
        "published": int(pub_stamps.size),
        "received": int(unique.size),
        "lost": int(pub_stamps.size - unique.size),
        "lost_percent": 100.0 * (pub_stamps.size - unique.size) / max(1, pub_stamps.size),
        "duplicates": int(in_window.sum() - unique.size),
        "achieved_rate": p["achieved_rate"],
        "window_s": p["window_s"],
        "latency_us": bl.latency_stats_us(lat),
        "node_cpu_percent": p["node_cpu_percent"],
        "node_cpu_split_percent": p.get("node_cpu_split_percent"),
        "node_threads_cpu_percent": [x for x in p.get("node_threads_cpu_percent", [])
                                     if x["user"] + x["sys"] > 0 or x.get("wakeups")][:8],
        "node_wakeups": sum(x.get("wakeups", 0) for x in p.get("node_threads_cpu_percent", [])),
        "node_rss_kb_before": (p.get("node_before") or {}).get("rss_kb"),
        "node_rss_kb_after": (p.get("node_after") or {}).get("rss_kb"),
        "node_threads": (p.get("node_after") or {}).get("threads"),
        "node_proc_before": p.get("node_before"), "node_proc_after": p.get("node_after"),
        "machine_busy_percent": p["machine_busy_percent"],
        "loadavg_after": p["system_after"]["loadavg"],
        "publisher_cpu_percent": p["publisher_cpu_percent"],
        "subscriber_cpu_percent": s["subscriber_cpu_percent"],
        "values_checked": s["checked"], "values_max_abs_error": s["max_abs_error"],
        "frame_ids": s["frame_ids"],
        "time_to_first_output_s": p.get("time_to_first_output_s"),
    })
    if lat.size:
        # latency over the window in 10 slices: shows drift or queues building up
        slices = np.array_split(lat, 10)
        res["latency_p50_by_tenth_us"] = [float(np.median(x)) / 1e3 if x.size else None for x in slices]
    if unique.size < pub_stamps.size:
        missing = np.setdiff1d(pub_stamps, unique)
        res["lost_positions"] = summarize_positions(np.searchsorted(pub_stamps, missing), pub_stamps.size)
    return res


def summarize_positions(idx: np.ndarray, n: int) -> dict:
    """Where in the window the lost messages were: runs of consecutive indices."""
    runs = np.split(idx, np.where(np.diff(idx) != 1)[0] + 1) if idx.size else []
    return {"count": int(idx.size), "runs": len(runs),
            "longest_run": int(max((r.size for r in runs), default=0)),
            "first_runs": [[int(r[0]), int(r.size)] for r in runs[:20]], "window_messages": n}


def run_service(target: Target, kind: str, calls: int, workdir: Path) -> dict:
    out = workdir / f"{target.name}-srv-{kind}.json"
    with open(workdir / f"{target.name}-srv-{kind}.log", "w", encoding="utf-8") as log:
        subprocess.run([PY, str(HERE / "srv_client.py"), "--service", target.service(kind), "--kind", kind,
                        "--calls", str(calls), "--pid", str(target.pid), "--out", str(out)],
                       stdout=log, stderr=subprocess.STDOUT, cwd=HERE, timeout=calls * 0.05 + 120,
                       preexec_fn=die_with_parent)
    if not out.exists():
        return {"ok": False, "error": "the service client wrote no result"}
    return json.loads(out.read_text())


def idle_cpu(targets: list[Target], seconds: float) -> dict:
    real = [t for t in targets if t.pid]
    a = {t.name: bl.proc_sample(t.pid) for t in real}
    time.sleep(seconds)
    return {t.name: bl.cpu_percent(a[t.name], bl.proc_sample(t.pid)) for t in real}


# --------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------

def fmt(v, digits=0, unit=""):
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:,.{digits}f}{unit}"
    return f"{v:,}{unit}"


def ratio(a, b):
    return None if a is None or b in (None, 0) else a / b


def rss_summary(t: Target, windows: list[dict]) -> dict:
    s = [x for x in t.samples if x.get("alive")]
    if not s:
        return {}
    first_window = windows[0] if windows else None
    start = first_window.get("node_rss_kb_before") if first_window else None
    rss = np.array([x["rss_kb"] for x in s], dtype=float)
    return {"first_sample_kb": int(rss[0]), "after_warmup_kb": start, "last_sample_kb": int(rss[-1]),
            "max_kb": int(rss.max()), "hwm_kb": s[-1].get("hwm_kb"),
            "growth_kb": (int(rss[-1]) - start) if start is not None else None,
            "threads": s[-1].get("threads")}


def cpu_us_per_msg(r: dict):
    """The target's CPU time per JointState: its share of a core over the window divided by the rate."""
    c, rate = r.get("node_cpu_percent"), r.get("achieved_rate")
    return None if c is None or not rate else c / 100.0 * 1e6 / rate


def render(res: dict) -> str:
    names = res["config"]["targets"]
    base = "baseline" if "baseline" in names else None
    L = [f"# End-to-end benchmark — {res['meta']['date']} ({res['config']['mode']})", ""]
    m = res["meta"]
    L.append(f"Machine: {m['nproc']} cores, `{m['uname']}`; load average before {m['loadavg_before']}, "
             f"after {m['loadavg_after']} (shared with other builds). Node binary sha256 "
             f"{m['node_sha256'][:12]} ({m['node_mtime']}), git {m['git']}. rclpy {m['rmw']}; "
             f"loads {res['config']['loads']}, warm-up {res['config']['warmup']} s, "
             f"{res['config']['service_calls']} calls per service.")
    L.append("")
    L.append("All latencies in µs, JointState header stamp (CLOCK_MONOTONIC before `publish`) to "
             "CLOCK_MONOTONIC in the com subscriber's callback; both ends are rclpy processes. "
             "CPU in % of one core (utime+stime of all the target's threads over the window). "
             "Ratio = ours / baseline (below 1: ours is better).")
    L.append("")
    head = "| load | metric | " + " | ".join(TARGET_LABEL[n] for n in names) + (" | ratio |" if base and "ours" in names else " |")
    L.append("## JointState → com")
    L.append("")
    L.append(head)
    L.append("|" + " --- |" * (len(names) + 2 + (1 if base and "ours" in names else 0)))
    metrics = [
        ("published (msg/s)", lambda r: r.get("achieved_rate"), 0),
        ("received / published", lambda r: f"{r['received']:,} / {r['published']:,}" if r.get("ok") else None, None),
        ("lost", lambda r: f"{r['lost']:,} ({r['lost_percent']:.2f} %)" if r.get("ok") else None, None),
        ("latency p50", lambda r: r.get("latency_us", {}).get("p50"), 0),
        ("latency p99", lambda r: r.get("latency_us", {}).get("p99"), 0),
        ("latency max", lambda r: r.get("latency_us", {}).get("max"), 0),
        ("node CPU %", lambda r: r.get("node_cpu_percent"), 2),
        ("node CPU µs/msg", cpu_us_per_msg, 1),
        ("node thread wake-ups / msg", lambda r: r["node_wakeups"] / r["published"]
         if r.get("node_wakeups") is not None and r.get("published") else None, 2),
        ("node RSS (MiB, end)", lambda r: (r["node_rss_kb_after"] / 1024) if r.get("node_rss_kb_after") else None, 1),
        ("machine busy % (2 cores)", lambda r: r.get("machine_busy_percent"), 0),
    ]
    for label in res["config"]["load_labels"]:
        runs = {n: res["loads"][label].get(n, {}) for n in names}
        for mname, get, digits in metrics:
            vals = []
            for n in names:
                r = runs[n]
                v = get(r) if r.get("ok") else (("error: " + r.get("error", "?")) if mname == "published (msg/s)" else None)
                vals.append(v)
            cells = [fmt(v, digits) if digits is not None or not isinstance(v, str) else v for v in vals]
            row = f"| {label} | {mname} | " + " | ".join(cells) + " |"
            if base and "ours" in names:
                a = get(runs["ours"]) if runs["ours"].get("ok") else None
                b = get(runs[base]) if runs[base].get("ok") else None
                rr = ratio(a, b) if isinstance(a, (int, float)) and isinstance(b, (int, float)) else None
                if mname.startswith("machine busy"):
                    rr = None  # the machine is shared: not a property of the target
                row += f" {fmt(rr, 2)} |"
            L.append(row)
    L.append("")
    if res.get("services"):
        L.append("## Service round trips (rclpy client, one call at a time)")
        L.append("")
        L.append("| service | metric | " + " | ".join(TARGET_LABEL[n] for n in names)
                 + (" | ratio |" if base and "ours" in names else " |"))
        L.append("|" + " --- |" * (len(names) + 2 + (1 if base and "ours" in names else 0)))
        for kind, sname in (("pendulum", "pendulum_forces"), ("torques", "joint_torques")):
            runs = {n: res["services"].get(kind, {}).get(n, {}) for n in names}
            for mname, get, digits in [
                ("p50", lambda r: r.get("rtt_us", {}).get("p50"), 0),
                ("p99", lambda r: r.get("rtt_us", {}).get("p99"), 0),
                ("max", lambda r: r.get("rtt_us", {}).get("max"), 0),
                ("calls/s", lambda r: r.get("calls_per_s"), 0),
                ("server CPU %", lambda r: r.get("node_cpu_percent"), 1),
                ("failed+timeouts", lambda r: (r.get("failed", 0) + r.get("timeouts", 0)) if "calls" in r else None, None),
            ]:
                vals = [get(runs[n]) for n in names]
                row = f"| {sname} | {mname} | " + " | ".join(fmt(v, digits or 0) for v in vals) + " |"
                if base and "ours" in names:
                    rr = ratio(get(runs["ours"]), get(runs[base])) if mname != "failed+timeouts" else None
                    row += f" {fmt(rr, 2)} |"
                L.append(row)
        L.append("")
    L.append("## Memory and shutdown")
    L.append("")
    L.append("| metric | " + " | ".join(TARGET_LABEL[n] for n in names) + " |")
    L.append("|" + " --- |" * (len(names) + 1))
    for mname, key, scale, digits in [("idle CPU %", None, 1, 2), ("RSS after first warm-up (MiB)", "after_warmup_kb", 1024, 2),
                                      ("RSS at end (MiB)", "last_sample_kb", 1024, 2),
                                      ("RSS growth over the run (KiB)", "growth_kb", 1, 0),
                                      ("RSS peak, VmHWM (MiB)", "hwm_kb", 1024, 2), ("threads", "threads", 1, 0)]:
        vals = []
        for n in names:
            if key is None:
                vals.append(res["idle_cpu_percent"].get(n))
            else:
                v = res["rss"].get(n, {}).get(key)
                vals.append(None if v is None else (v / scale if scale != 1 else v))
        L.append(f"| {mname} | " + " | ".join(fmt(v if not isinstance(v, int) or digits == 0 else float(v), digits) for v in vals) + " |")
    stops = res.get("shutdown", {})
    L.append("| SIGTERM: exit code, seconds | " + " | ".join(
        f"{stops.get(n, {}).get('exit_code')}, {fmt(stops.get(n, {}).get('stop_s'), 3)}" for n in names) + " |")
    L.append("")
    if res.get("targets_eval"):
        L.append("## Targets (issue 5)")
        L.append("")
        L.append("| target | measured | verdict |")
        L.append("| --- | --- | --- |")
        for t in res["targets_eval"]:
            L.append(f"| {t['target']} | {t['measured']} | {t['verdict']} |")
        L.append("")
    L.append("## Notes")
    L.append("")
    for n in res["notes"]:
        L.append(f"- {n}")
    L.append("")
    return "\n".join(L)


def evaluate(res: dict) -> list[dict]:
    out = []
    loads = res["loads"]
    names = res["config"]["targets"]
    for label in res["config"]["load_labels"]:
        if label.startswith("max") or "ours" not in names or "baseline" not in names:
            continue
        a = loads[label].get("ours", {})
        b = loads[label].get("baseline", {})
        if a.get("ok") and b.get("ok"):
            pa, pb = a["latency_us"]["p50"], b["latency_us"]["p50"]
            out.append({"target": f"latency p50 ≤ ½ baseline's ({label})",
                        "measured": f"{pa:.0f} µs vs {pb:.0f} µs (ratio {pa / pb:.2f})",
                        "verdict": "met" if pa <= 0.5 * pb else f"missed (by {pa - 0.5 * pb:.0f} µs: needs ≤ {0.5 * pb:.0f})"})
    k = next((lab for lab in res["config"]["load_labels"] if lab == "1 kHz"), None)
    if k and loads[k].get("ours", {}).get("ok"):
        r = loads[k]["ours"]
        full = r["window_s"] >= 59.0
        out.append({"target": "no loss at 1 kHz, reliable publisher, 60 s",
                    "measured": f"{r['lost']} lost of {r['published']:,} over {r['window_s']:.0f} s",
                    "verdict": ("met" if r["lost"] == 0 else f"missed ({r['lost']} lost, {r['lost_percent']:.3f} %)")
                    + ("" if full else " (window shorter than 60 s: indicative)")})
        # A repeated 1 kHz load ("1000:30,1000:30,...", interleaved over the targets)
        # gives one figure per window; the verdict takes each target's median.
        reps = [lab for lab in res["config"]["load_labels"] if lab == k or lab.startswith(f"{k} #")]

        def cpu(o):
            v = [cpu_us_per_msg(loads[lab][o]) for lab in reps if loads[lab].get(o, {}).get("ok")]
            v = [x for x in v if x is not None]
            return (float(np.median(v)), min(v), max(v), len(v)) if v else None

        def text(o):
            med, lo, hi, n = cpu(o)
            return f"{med:.1f} µs" + (f" (median of {n}: {lo:.1f}–{hi:.1f})" if n > 1 else "")

        mine = cpu("ours")
        if mine is not None:
            out.append({"target": "node CPU ≤ 60 µs per JointState at 1 kHz (issue 10; aim 45)",
                        "measured": text("ours") + f" ({mine[0] / 10:.2f} % of a core)"
                        + "".join(f"; {TARGET_LABEL[o]} {text(o)}" for o in names if o != "ours" and cpu(o)),
                        "verdict": "met" if mine[0] <= 60.0 else f"missed (by {mine[0] - 60.0:.1f} µs)"})
        c = r["node_cpu_percent"]
        out.append({"target": "node CPU < 5 % of one core at 1 kHz",
                    "measured": f"{c:.2f} %",
                    "verdict": "met" if c < 5.0 else f"missed (by {c - 5.0:.2f} points, {c / 5.0:.1f}× the budget)"})
    return out


# --------------------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------------------

def parse_loads(spec: str) -> list[tuple[str, float | None, float]]:
    loads = []
    for item in spec.split(","):
        rate, _, secs = item.strip().partition(":")
        if not secs:
            raise SystemExit(f"bad load {item!r}: RATE:SECONDS, e.g. 1000:60 or max:20")
        if rate == "max":
            loads.append(("max", None, float(secs)))
        else:
            r = float(rate)
            label = f"{r / 1000:g} kHz" if r >= 1000 else f"{r:g} Hz"
            loads.append((label, r, float(secs)))
    seen: dict[str, int] = {}
    for i, (label, r, secs) in enumerate(loads):  # a repeated load gets its own label
        seen[label] = seen.get(label, 0) + 1
        if seen[label] > 1:
            loads[i] = (f"{label} #{seen[label]}", r, secs)
    return loads


def meta(node_bin: Path) -> dict:
    def sh(*cmd):
        try:
            return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=10).stdout.strip()
        except Exception:  # noqa: BLE001
            return "?"
    rev = sh("git", "rev-parse", "--short", "HEAD")
    dirty = sh("git", "status", "--porcelain", "--untracked-files=no")
    h = hashlib.sha256(node_bin.read_bytes()).hexdigest() if node_bin.exists() else "?"
    return {
        "date": dt.datetime.now().strftime("%Y-%m-%d %H:%M:%S"),
        "nproc": os.cpu_count(), "uname": " ".join(platform.uname()[:3]),
        "python": platform.python_version(), "rmw": os.environ.get("RMW_IMPLEMENTATION", "?"),
        "git": rev + (" (+ uncommitted changes)" if dirty else ""),
        "node_bin": str(node_bin), "node_sha256": h,
        "node_mtime": dt.datetime.fromtimestamp(node_bin.stat().st_mtime).strftime("%Y-%m-%d %H:%M:%S"),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a 1-2 minute smoke run")
    ap.add_argument("--soak", action="store_true", help="RSS soak of the node at one rate")
    ap.add_argument("--loads")
    ap.add_argument("--warmup", type=float)
    ap.add_argument("--service-calls", type=int)
    ap.add_argument("--targets")
    ap.add_argument("--idle", type=float)
    ap.add_argument("--soak-seconds", type=float)
    ap.add_argument("--soak-rate", type=float)
    ap.add_argument("--sample-period", type=float, default=1.0, help="s between /proc samples of the targets")
    ap.add_argument("--no-velocity", action="store_true", help="JointState without velocities")
    ap.add_argument("--out-dir")
    ap.add_argument("--keep-workdir", action="store_true")
    ap.add_argument("--rerender", metavar="JSON", help="only rewrite the .md of an earlier run's .json")
    args = ap.parse_args()
    if args.rerender:
        return rerender(Path(args.rerender))
    bl.require_netns()

    def on_term(_sig, _frm):
        raise KeyboardInterrupt("SIGTERM")

    signal.signal(signal.SIGTERM, on_term)
    env = os.environ.get
    mode = "soak" if args.soak else ("quick" if args.quick else "full")
    dflt = {"full": FULL, "quick": QUICK, "soak": {**FULL, **SOAK}}[mode]

    def opt(name, cast):
        v = getattr(args, name)
        if v is None:
            v = env(f"BENCH_{name.upper()}")
        return cast(v if v is not None else dflt[name])

    targets_s = opt("targets", str)
    warmup = opt("warmup", float)
    if mode == "soak":
        secs, rate = opt("soak_seconds", float), opt("soak_rate", float)
        loads = parse_loads(f"{rate:g}:{secs:g}")
        calls, idle = 0, 0.0
    else:
        loads = parse_loads(opt("loads", str))
        calls, idle = opt("service_calls", int), opt("idle", float)
    out_dir = Path(args.out_dir or env("BENCH_OUT_DIR") or HERE / "results")
    node_bin = Path(env("BENCH_NODE_BIN") or env("BIPED_NODE_BIN") or REPO / "target" / "release" / "biped_dynamics_node")
    if not node_bin.is_file():
        raise SystemExit(f"{node_bin} not found: cargo build --release --bin biped_dynamics_node")
    names = [n.strip() for n in targets_s.split(",") if n.strip()]
    out_dir.mkdir(parents=True, exist_ok=True)
    workdir = Path(tempfile.mkdtemp(prefix="biped-bench-"))
    stamp = dt.datetime.now().strftime("%Y-%m-%d_%H%M%S")
    base_name = {"full": f"e2e-{stamp}", "quick": f"e2e-{stamp}-quick", "soak": f"soak-{stamp}"}[mode]

    res: dict = {"meta": meta(node_bin), "config": {
        "mode": mode, "targets": names, "loads": ", ".join(f"{lab} for {s:g} s" for lab, _, s in loads),
        "load_labels": [lab for lab, _, _ in loads], "warmup": warmup, "service_calls": calls,
        "velocities": not args.no_velocity, "sample_period": args.sample_period, "workdir": str(workdir)},
        "loads": {}, "services": {}, "rss": {}, "shutdown": {}}
    res["meta"]["loadavg_before"] = bl.system_sample()["loadavg"]
    print(f"[bench] {mode} run: targets {names}; {res['config']['loads']}; {calls} service calls; "
          f"work dir {workdir}", flush=True)

    targets = [Target(n, node_bin, workdir) for n in names]
    monitor = Monitor(targets, args.sample_period)
    t_start = time.monotonic()
    res["meta"]["t_start_monotonic_s"] = t_start
    try:
        for t in targets:
            t.start()
        time.sleep(1.0)
        for t in targets:
            if not t.alive():
                raise SystemExit(f"{t.name} exited at startup:\n{t.log_path.read_text()}")
        monitor.start()
        res["idle_cpu_percent"] = idle_cpu(targets, idle) if idle > 0 else {}
        for label, rate, secs in loads:
            res["loads"][label] = {}
            # A repeated load starts one target later each time ("1 kHz #2" from the second
            # target...), so that no target always runs right after the baseline's busy
            # window or always first.
            k = int(label.split("#")[1]) - 1 if "#" in label else 0
            for t in targets[k % len(targets):] + targets[:k % len(targets)]:
                print(f"[bench] {label:>7} × {secs:g} s on {t.name} ...", flush=True)
                r = run_load(t, label, rate, secs, warmup, workdir, not args.no_velocity)
                res["loads"][label][t.name] = r
                if r.get("ok"):
                    lu = r["latency_us"]
                    sp = r.get("node_cpu_split_percent") or {}
                    thr = ", ".join(f"{x['name']} {x['user']:.1f}u+{x['sys']:.1f}s {x.get('wakeups', 0)}w"
                                    for x in r.get("node_threads_cpu_percent", [])[:4])
                    print(f"[bench]         {r['achieved_rate']:.0f} msg/s, lost {r['lost']}/{r['published']}, "
                          f"latency p50 {lu.get('p50', 0):.0f} p99 {lu.get('p99', 0):.0f} max {lu.get('max', 0):.0f} µs, "
                          f"node CPU {r['node_cpu_percent'] or 0:.2f} % (user {sp.get('user') or 0:.1f}, sys "
                          f"{sp.get('sys') or 0:.1f}; {thr}), RSS {r['node_rss_kb_after']} kB", flush=True)
                else:
                    print(f"[bench]         FAILED: {r.get('error')}", flush=True)
        for kind in (("pendulum", "torques") if calls > 0 else ()):
            res["services"][kind] = {}
            for t in targets:
                if t.node is None:
                    continue
                print(f"[bench] service {kind} × {calls} on {t.name} ...", flush=True)
                r = run_service(t, kind, calls, workdir)
                res["services"][kind][t.name] = r
                rt = r.get("rtt_us", {})
                print(f"[bench]         p50 {rt.get('p50', 0):.0f} p99 {rt.get('p99', 0):.0f} µs "
                      f"ok={r.get('ok')} {r.get('error', '')}", flush=True)
    finally:
        for t in targets:
            res["shutdown"][t.name] = t.stop()
        monitor.stop()
        for t in targets:
            res["rss"][t.name] = rss_summary(t, [res["loads"][lab].get(t.name, {}) for lab, _, _ in loads
                                                 if res["loads"].get(lab, {}).get(t.name, {}).get("ok")])
            res.setdefault("rss_series", {})[t.name] = [
                [round((s["t_ns"] * 1e-9) - t_start, 2), s["rss_kb"], s["ticks"], s.get("anon_kb"),
                 s.get("file_kb")] for s in t.samples]
            res.setdefault("target_log_tail", {})[t.name] = t.log_path.read_text(errors="replace")[-3000:] \
                if t.log_path.exists() else ""
    res["meta"]["loadavg_after"] = bl.system_sample()["loadavg"]
    res["meta"]["duration_s"] = time.monotonic() - t_start
    res["notes"] = notes(res)
    if mode == "soak":
        res["soak"] = soak_summary(res, targets)
        md = render_soak(res)
    else:
        res["targets_eval"] = evaluate(res)
        md = render(res)
    bl.write_json(out_dir / f"{base_name}.json", res)
    (out_dir / f"{base_name}.md").write_text(md, encoding="utf-8")
    print(md)
    print(f"[bench] wrote {out_dir / (base_name + '.md')} and .json ({res['meta']['duration_s']:.0f} s)")
    if not args.keep_workdir:
        shutil.rmtree(workdir, ignore_errors=True)
    return 0


def rerender(path: Path) -> int:
    """Rewrites the markdown of an earlier run from its JSON (after a change of the tables)."""
    res = json.loads(path.read_text())
    if res["config"]["mode"] == "soak":
        # recompute the summary from the stored series
        for name, series in res.get("rss_series", {}).items():
            d = res["soak"].get(name, {})
            r = res["loads"][res["config"]["load_labels"][0]].get(name, {})
            if not d.get("ok"):
                continue
            p = r["publisher"]
            arr = np.array(series, dtype=float)
            t0 = res["meta"].get("t_start_monotonic_s")
            if t0 is not None:  # series times are monotonic seconds since t0
                w0, w1 = p["window_start_ns"] * 1e-9 - t0, p["window_end_ns"] * 1e-9 - t0
            else:  # older runs: the window ended a couple of seconds before the last sample
                w1 = arr[:, 0].max() - 2.0
                w0 = w1 - p["window_s"]
            inside = arr[(arr[:, 0] >= w0) & (arr[:, 0] <= w1)]
            tt, rss = inside[:, 0] - w0, inside[:, 1]
            late = tt >= 60.0
            if late.any():
                d["rss_at_1min_kb"] = int(rss[late][0])
                d["growth_after_1min_kb"] = int(d["rss_end_kb"] - rss[late][0])
        md = render_soak(res)
    else:
        md = render(res)
    path.with_suffix(".md").write_text(md, encoding="utf-8")
    print(md)
    return 0


def notes(res: dict) -> list[str]:
    n = [
        "QoS: the publisher is reliable (keep last 10), but the node's `joint_states` reader is "
        "best-effort (as the baseline's), and a reliable writer matched with a best-effort reader "
        "communicates best-effort: nothing lost on the JointState hop (socket buffer overflow, "
        "the reader's keep-last-10 history overwritten before the node takes it) is ever resent. "
        "The output hop (node → com probe) is reliable on both sides (the node: keep last 10, "
        "sample dropped instead of blocking when full; the probe: keep last 1000).",
        "The Rust node computes all its outputs for every JointState (link_poses, com, "
        "com_velocity, pendulum pivot/coordinates/rates, capture_point, markers, /tf); only com "
        "is subscribed here. Nodes from commit a4886f8 on write only to topics with matched "
        "subscribers (here: com alone); earlier ones wrote all nine every time. The baseline "
        "computes and publishes only com. The JointState carries positions and velocities "
        f"({'yes' if res['config']['velocities'] else 'no'}).",
        "Transports: the Rust node (RustDDS) talks UDP over lo; rclpy↔rclpy (Fast DDS) uses "
        "shared memory by default, so the plain baseline's two hops skip the network stack; "
        "`baseline_udp` (FASTDDS_BUILTIN_TRANSPORTS=UDPv4 on the baseline) isolates that.",
        "The probes are rclpy: their own cost (executor wake-up, a few tens of µs) is in every "
        "latency, for every target alike; at `max` the publisher's rate is what one rclpy "
        "process can push, and the latencies there include queueing.",
    ]
    return n


def soak_summary(res: dict, targets: list[Target]) -> dict:
    out = {}
    for t in targets:
        label = res["config"]["load_labels"][0]
        r = res["loads"][label].get(t.name, {})
        if not r.get("ok"):
            out[t.name] = {"ok": False, "error": r.get("error")}
            continue
        p = r["publisher"]
        w0, w1 = p["window_start_ns"], p["window_end_ns"]
        s = [x for x in t.samples if x.get("alive") and w0 <= x["t_ns"] <= w1]
        tt = np.array([(x["t_ns"] - w0) * 1e-9 for x in s])
        rss = np.array([x["rss_kb"] for x in s], dtype=float)
        nb, na = r.get("node_proc_before") or {}, r.get("node_proc_after") or {}
        d = {"ok": True, "window_s": r["window_s"], "rss_start_kb": r["node_rss_kb_before"],
             "anon_start_kb": nb.get("anon_kb"), "anon_end_kb": na.get("anon_kb"),
             "file_start_kb": nb.get("file_kb"), "file_end_kb": na.get("file_kb"),
             "rss_end_kb": r["node_rss_kb_after"], "growth_kb": r["node_rss_kb_after"] - r["node_rss_kb_before"],
             "rss_min_kb": int(rss.min()) if rss.size else None, "rss_max_kb": int(rss.max()) if rss.size else None}
        late = tt >= 60.0
        if late.any():
            d["rss_at_1min_kb"] = int(rss[late][0])
            d["growth_after_1min_kb"] = int(rss[-1] - rss[late][0])
            anon = [x.get("anon_kb") for x in s]
            if None not in anon:
                anon = np.array(anon, dtype=float)
                d["anon_growth_after_1min_kb"] = int(anon[-1] - anon[late][0])
        if rss.size > 10:
            slope = np.polyfit(tt, rss, 1)[0]
            half = tt >= tt[-1] / 2
            d["slope_kb_per_min"] = float(slope * 60)
            d["second_half_growth_kb"] = float(rss[half][-1] - rss[half][0])
            # RSS at each tenth of the window
            d["rss_by_tenth_kb"] = [int(np.median(x)) for x in np.array_split(rss, 10)]
        d["lost"], d["published"] = r["lost"], r["published"]
        d["latency_us"] = r["latency_us"]
        d["node_cpu_percent"] = r["node_cpu_percent"]
        d["latency_p50_by_tenth_us"] = r.get("latency_p50_by_tenth_us")
        out[t.name] = d
    return out


def render_soak(res: dict) -> str:
    m = res["meta"]
    label = res["config"]["load_labels"][0]
    L = [f"# RSS soak — {m['date']}", "",
         f"Machine: {m['nproc']} cores; load average before {m['loadavg_before']}, after {m['loadavg_after']}. "
         f"Node binary sha256 {m['node_sha256'][:12]} ({m['node_mtime']}), git {m['git']}. "
         f"Load: {res['config']['loads']} (reliable rclpy publisher, rclpy com probe), RSS sampled every "
         f"{res['config']['sample_period']:g} s.", "",
         "| metric | " + " | ".join(TARGET_LABEL[n] for n in res["config"]["targets"]) + " |",
         "|" + " --- |" * (len(res["config"]["targets"]) + 1)]
    rows = [("window (s)", "window_s", 0), ("RSS after warm-up (KiB)", "rss_start_kb", 0),
            ("RSS at end (KiB)", "rss_end_kb", 0), ("RSS growth (KiB)", "growth_kb", 0),
            ("RSS min / max in window (KiB)", None, 0), ("RSS slope (KiB/min, fit)", "slope_kb_per_min", 1),
            ("RSS growth, second half (KiB)", "second_half_growth_kb", 0),
            ("RSS at 1 min into the window (KiB)", "rss_at_1min_kb", 0),
            ("RSS growth after the first minute (KiB)", "growth_after_1min_kb", 0),
            ("RssAnon start → end (KiB)", None, 0), ("RssFile start → end (KiB)", None, 0),
            ("RssAnon growth after the first minute (KiB)", "anon_growth_after_1min_kb", 0),
            ("lost / published", None, 0), ("latency p50 / p99 / max (µs)", None, 0),
            ("node CPU %", "node_cpu_percent", 2)]
    for name, key, digits in rows:
        cells = []
        for n in res["config"]["targets"]:
            d = res["soak"].get(n, {})
            if not d.get("ok"):
                cells.append("error: " + str(d.get("error")))
            elif name.startswith("RssAnon start") or name.startswith("RssFile start"):
                k = "anon" if name.startswith("RssAnon") else "file"
                a, b = d.get(f"{k}_start_kb"), d.get(f"{k}_end_kb")
                cells.append("—" if a is None or b is None else f"{a:,} → {b:,} ({b - a:+,})")
            elif name.startswith("RSS min"):
                cells.append(f"{d['rss_min_kb']:,} / {d['rss_max_kb']:,}")
            elif name.startswith("lost"):
                cells.append(f"{d['lost']:,} / {d['published']:,}")
            elif name.startswith("latency"):
                lu = d["latency_us"]
                cells.append(f"{lu['p50']:.0f} / {lu['p99']:.0f} / {lu['max']:.0f}")
            else:
                cells.append(fmt(d.get(key), digits))
        L.append(f"| {name} | " + " | ".join(cells) + " |")
    L.append("")
    d = res["soak"].get("ours", {})
    if d.get("ok"):
        g = d["growth_kb"]
        verdict = "met" if g < 1024 else f"missed (by {g - 1024} KiB)"
        full = d["window_s"] >= 599
        L.append(f"Target (issue 5): RSS growth under 1 MiB over a 10-minute soak at 1 kHz: {g} KiB over "
                 f"{d['window_s']:.0f} s at {label} → **{verdict}**"
                 + ("" if full else " (window shorter than 10 minutes: indicative)") + ".")
        if d.get("growth_after_1min_kb") is not None:
            g1 = d["growth_after_1min_kb"]
            L.append("")
            L.append(f"Without the first minute (buffers reaching their working size): {g1} KiB over the "
                     f"remaining {d['window_s'] - 60:.0f} s ({'under' if g1 < 1024 else 'over'} 1 MiB); "
                     f"fitted slope over the whole window {d.get('slope_kb_per_min', 0):.1f} KiB/min.")
        if d.get("rss_by_tenth_kb"):
            L.append("")
            L.append("RSS by tenth of the window (KiB): " + ", ".join(f"{x:,}" for x in d["rss_by_tenth_kb"]))
        L.append("")
    L.append("## Notes")
    L.append("")
    for n in res["notes"]:
        L.append(f"- {n}")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    sys.exit(main())
