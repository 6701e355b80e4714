"""Helpers shared by the end-to-end benchmark's processes (tests/bench/*.py).

Nothing here starts a DDS participant. Times are CLOCK_MONOTONIC nanoseconds
(``time.monotonic_ns()``); the publisher puts them into ``header.stamp`` and the
subscriber compares them with CLOCK_MONOTONIC at receipt (same machine, same clock).
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO / "tests" / "ros"))

import reference_model as ref  # noqa: E402

CLK_TCK = os.sysconf("SC_CLK_TCK")
JOINT_NAMES = list(ref.JOINT_NAMES)

# The joint trajectory the publisher sends: a smooth function of the stamp, so that the
# subscriber can recompute the expected CoM of any message it receives.
_AMP = np.array([0.5, 0.2, 0.7, 0.3, 0.45, 0.25, 0.65, 0.35])
_OMEGA = np.array([1.3, 2.1, 1.7, 2.9, 1.1, 2.3, 1.9, 3.1])
_PHASE = np.array([0.0, 0.4, 1.0, 2.0, 0.5, 1.5, 2.5, 3.0])


def joint_angles(stamp_ns: int) -> np.ndarray:
    t = stamp_ns * 1e-9
    return _AMP * np.sin(_OMEGA * t + _PHASE)


def joint_velocities(stamp_ns: int) -> np.ndarray:
    t = stamp_ns * 1e-9
    return _AMP * _OMEGA * np.cos(_OMEGA * t + _PHASE)


def joint_angles_n(stamp_ns: int, n: int) -> np.ndarray:
    """n joints: the first eight as joint_angles (a relay's check reads those), the rest the
    same pattern with shifted phases and smaller amplitudes."""
    t = stamp_ns * 1e-9
    k = np.arange(n)
    amp, omega, phase = 0.8 ** (k // 8) * _AMP[k % 8], _OMEGA[k % 8], _PHASE[k % 8] + 0.7 * (k // 8)
    return amp * np.sin(omega * t + phase)


def joint_velocities_n(stamp_ns: int, n: int) -> np.ndarray:
    t = stamp_ns * 1e-9
    k = np.arange(n)
    amp, omega, phase = 0.8 ** (k // 8) * _AMP[k % 8], _OMEGA[k % 8], _PHASE[k % 8] + 0.7 * (k // 8)
    return amp * omega * np.cos(omega * t + phase)


def split_stamp(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


# --------------------------------------------------------------------------------------
# /proc
# --------------------------------------------------------------------------------------

def proc_sample(pid: int | str = "self") -> dict:
    """CPU ticks (utime + stime, all threads), VmRSS / VmHWM / RssAnon / RssFile (kB) and the
    monotonic time."""
    t = _now_ns()
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            stat = f.read()
        # the command name may contain spaces: the fields after ')' are fixed
        fields = stat[stat.rindex(")") + 2:].split()
        utime, stime = int(fields[11]), int(fields[12])  # fields 14, 15 of proc(5)
        ticks = utime + stime
        mem = {}
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                key = line.split(":", 1)[0]
                if key in ("VmRSS", "VmHWM", "RssAnon", "RssFile", "RssShmem"):
                    mem[key] = int(line.split()[1])
        threads = len(os.listdir(f"/proc/{pid}/task"))
    except (FileNotFoundError, ProcessLookupError):
        return {"t_ns": t, "alive": False}
    # RssAnon: heap, stacks, anonymous mappings; RssFile: pages of the binary and the
    # libraries touched so far (grows in 4 KiB steps as rarely run code is first used)
    return {"t_ns": t, "alive": True, "ticks": ticks, "utime": utime, "stime": stime,
            "rss_kb": mem.get("VmRSS"), "hwm_kb": mem.get("VmHWM"), "anon_kb": mem.get("RssAnon"),
            "file_kb": mem.get("RssFile"), "threads": threads}


def thread_ticks(pid: int | str) -> dict[str, list]:
    """Per thread: tid -> [name, utime, stime] (ticks)."""
    out = {}
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except FileNotFoundError:
        return out
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/stat", encoding="ascii", errors="replace") as f:
                stat = f.read()
        except FileNotFoundError:
            continue
        name = stat[stat.index("(") + 1:stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2:].split()
        # voluntary context switches: how often the thread went to sleep, i.e. was woken
        wakes = 0
        try:
            with open(f"/proc/{pid}/task/{tid}/status", encoding="ascii", errors="replace") as f:
                for line in f:
                    if line.startswith("voluntary_ctxt_switches:"):
                        wakes = int(line.split()[1])
        except FileNotFoundError:
            pass
        out[tid] = [name, int(fields[11]), int(fields[12]), wakes]
    return out


def thread_cpu_percent(a: dict, b: dict, seconds: float) -> list[dict]:
    """CPU (% of one core) of each thread between two thread_ticks samples, busiest first."""
    rows = []
    for tid, (name, u1, s1, w1) in b.items():
        _, u0, s0, w0 = a.get(tid, [name, 0, 0, 0])
        rows.append({"tid": int(tid), "name": name,
                     "user": 100.0 * (u1 - u0) / CLK_TCK / seconds,
                     "sys": 100.0 * (s1 - s0) / CLK_TCK / seconds,
                     "wakeups": w1 - w0})
    rows.sort(key=lambda r: -(r["user"] + r["sys"]))
    return rows


def system_sample() -> dict:
    """Load average and the machine's busy/total jiffies (/proc/stat), for context."""
    t = _now_ns()
    with open("/proc/loadavg", encoding="ascii") as f:
        load = [float(x) for x in f.read().split()[:3]]
    with open("/proc/stat", encoding="ascii") as f:
        cpu = [int(x) for x in f.readline().split()[1:]]
    idle = cpu[3] + (cpu[4] if len(cpu) > 4 else 0)
    return {"t_ns": t, "loadavg": load, "busy": sum(cpu) - idle, "total": sum(cpu)}


def cpu_percent(a: dict, b: dict) -> float | None:
    """Share of one core (%) used between two proc samples."""
    return _share(a, b, "ticks")


def _share(a: dict, b: dict, key: str) -> float | None:
    if not (a.get("alive") and b.get("alive")):
        return None
    dt = (b["t_ns"] - a["t_ns"]) * 1e-9
    return 100.0 * (b[key] - a[key]) / CLK_TCK / dt if dt > 0 else None


def cpu_split_percent(a: dict, b: dict) -> dict:
    """User and system shares (% of one core) between two proc samples."""
    return {"user": _share(a, b, "utime"), "sys": _share(a, b, "stime")}


def machine_busy_percent(a: dict, b: dict) -> float | None:
    """Busy share of the whole machine (%, of all cores) between two system samples."""
    total = b["total"] - a["total"]
    return 100.0 * (b["busy"] - a["busy"]) / total if total > 0 else None


def _now_ns() -> int:
    import time

    return time.monotonic_ns()


# --------------------------------------------------------------------------------------
# statistics and files
# --------------------------------------------------------------------------------------

def latency_stats_us(lat_ns) -> dict:
    lat = np.asarray(lat_ns, dtype=np.float64) / 1e3
    if lat.size == 0:
        return {"n": 0}
    p = np.percentile(lat, [50, 90, 99, 99.9])
    return {"n": int(lat.size), "p50": float(p[0]), "p90": float(p[1]), "p99": float(p[2]),
            "p999": float(p[3]), "max": float(lat.max()), "min": float(lat.min()),
            "mean": float(lat.mean())}


def write_json(path: Path, obj) -> None:
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(obj, f, indent=1, default=_json_default)
    os.replace(tmp, path)


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return None if not math.isfinite(o) else float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


def touch(path: str | Path) -> None:
    tmp = Path(str(path) + ".tmp")
    tmp.write_text("1")
    os.replace(tmp, path)


def require_netns() -> None:
    """Refuse to run outside a loopback-only network namespace (tests/ros/netns.sh)."""
    names = set()
    with open("/proc/net/dev", encoding="ascii") as f:
        for line in f.readlines()[2:]:
            names.add(line.split(":", 1)[0].strip())
    if names != {"lo"}:
        sys.exit(f"refusing to speak DDS outside a loopback-only network namespace (interfaces: "
                 f"{sorted(names)}); run through tests/ros/netns.sh")


class Stop:
    """rclpy initialised without its own signal handlers: SIGINT and SIGTERM set this flag,
    so that a probe's loop ends and it writes its results (rclpy's handlers would raise
    inside a callback instead)."""

    def __init__(self) -> None:
        import signal

        import rclpy
        from rclpy.signals import SignalHandlerOptions

        self.requested = False
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)

    def _on_signal(self, _sig, _frm) -> None:
        self.requested = True

    def __bool__(self) -> bool:
        return self.requested
