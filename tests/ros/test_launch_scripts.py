"""What a newcomer runs: the demo (README's first command), the shell launcher, and the
rclpy client script — each run as a user would, checked against the numpy reference.
(`ros2 launch` of the launch file is in test_ros2_tools.py.)"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO, require_loopback_netns
from node_harness import NodeProcess

ROBOT = ref.Robot()


def run(cmd, timeout, env=None):
    full = dict(os.environ)
    full.update(env or {})
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=timeout, env=full)


def test_call_forces_script_answers_from_the_node(tmp_path):
    require_loopback_netns()
    node = NodeProcess(["-r", "__ns:=/scripts"], tmp_path / "node.log")
    try:
        q, qd, qdd = [0.1, -0.2, 0.3, 0.8, 1.7], [0.0, 0.1, -0.2, 0.3, 0.1], [0.5, 0.0, 0.1, -0.1, 0.2]
        csv = lambda v: ",".join(map(repr, v))  # noqa: E731
        res = run([sys.executable, "launch_scripts/call_forces.py", "--node", "/scripts/biped_dynamics_node",
                   "--q", csv(q), "--qd", csv(qd), "--qdd", csv(qdd)], timeout=60)
        assert res.returncode == 0, res.stderr + res.stdout
        out = json.loads(res.stdout)["pendulum_forces"]
        assert out["success"], out
        want = ref.pendulum_forces(np.array(q), np.array(qd), np.array(qdd), ROBOT.total_mass, ROBOT.gravity)
        got = [out[k] for k in ("F_x", "F_y", "Q_alpha", "Q_phi", "F_l")]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    finally:
        node.stop()


def test_call_forces_script_says_what_to_do_without_the_interfaces():
    # The same Python, without the built interfaces on its path.
    install = os.environ["BIPED_ROS_INSTALL"]
    path = os.pathsep.join(p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if not p.startswith(install))
    res = run([sys.executable, "launch_scripts/call_forces.py"], timeout=30, env={"PYTHONPATH": path})
    assert res.returncode != 0
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "biped_dynamics_interfaces is not built" in lines[0] and "colcon build" in lines[0], res.stderr


def test_demo_script_shows_the_node_working(tmp_path):
    """README's first command, shortened: the node plus the demo gait in a fresh namespace."""
    t0 = time.monotonic()
    res = run(["bash", "launch_scripts/demo.sh", "--duration", "4"], timeout=240)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    text = res.stdout + res.stderr
    echo = [line for line in text.splitlines() if "com=" in line]
    assert len(echo) >= 4, text[-3000:]
    # an answer of the node's joint_torques service, every joint with a number (not the
    # "torques: waiting for the service" line)
    number = r"-?\d+\.\d{3}"
    torque_line = r"torques \[N m\]  " + " ".join(f"{j}={number}" for j in ref.JOINT_NAMES) + "$"
    torques = [line for line in text.splitlines() if re.search(torque_line, line)]
    assert torques, text[-3000:]
    assert time.monotonic() - t0 < 240


RUN_NODE = ["bash", "launch_scripts/run_node.sh"]
BIN = REPO / "target" / "release"


def test_run_node_routes_arguments_to_the_node_and_to_the_demo_separately():
    res = run(RUN_NODE + ["--demo", "--ns", "/launcher", "--node", "-p", "pivot:=toe",
                          "--gait", "-p", "duration:=3", "-p", "echo_period:=0.25"], timeout=240)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    assert sum("com=" in line for line in res.stdout.splitlines()) >= 6, out[-3000:]
    # --ns reached both, each got only its own parameters
    assert "started /launcher/biped_dynamics_node" in out and "pivot toe" in out, out[-3000:]
    assert "started /launcher/biped_demo_gait" in out and "for 3 s" in out, out[-3000:]
    assert "unknown parameter" not in out, out[-3000:]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_run_node_stops_both_programs_on_a_signal_to_its_pid(tmp_path, sig):
    import psutil

    require_loopback_netns()
    log = tmp_path / "run_node.log"
    with open(log, "w", encoding="utf-8") as f:
        proc = subprocess.Popen(RUN_NODE + ["--demo", "--ns", "/stopped"], cwd=REPO, stdout=f,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while sum("com=" in line for line in log.read_text().splitlines()) < 2:
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()[-3000:]
            time.sleep(0.2)
        family = psutil.Process(proc.pid).children(recursive=True)
        names = sorted(p.name() for p in family if p.name().startswith("biped_"))
        assert names == ["biped_demo_gait", "biped_dynamics_node"], names
        proc.send_signal(sig)  # to the script's PID only, not to its process group
        assert proc.wait(10) == 0, log.read_text()[-3000:]
        gone, alive = psutil.wait_procs(family, timeout=5)
        assert not alive, [p.name() for p in alive]
        text = log.read_text()
        assert "[stopped.biped_dynamics_node]: received SIGTERM" in text, text[-3000:]
        assert "[stopped.biped_demo_gait]: received SIGTERM" in text, text[-3000:]
        assert "published" in text and "JointStates in" in text, text[-3000:]  # the gait's clean end
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_run_node_builds_only_when_needed():
    args = RUN_NODE + ["--demo", "--gait", "-p", "duration:=0.5"]
    res = run(args, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    stamp = (BIN / "biped_demo_gait").stat().st_mtime
    res = run(args, timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "building" not in res.stderr, res.stderr[-3000:]
    assert (BIN / "biped_demo_gait").stat().st_mtime == stamp
    # a binary older than the sources is rebuilt (cargo finds nothing to do here, and the
    # launcher marks the binaries as built)
    os.utime(BIN / "biped_demo_gait", (1e9, 1e9))
    res = run(args, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "run_node.sh: building the release binaries" in res.stderr, res.stderr[-3000:]
    assert (BIN / "biped_demo_gait").stat().st_mtime > 1e9 + 1
    res = run(args, timeout=120)
    assert "building" not in res.stderr, res.stderr[-3000:]


def test_run_node_refuses_what_it_cannot_route():
    res = run(RUN_NODE + ["--gait", "-p", "duration:=1"], timeout=30)
    assert res.returncode == 2 and "without --demo" in res.stderr, res.stderr
    res = run(RUN_NODE + ["-p", "pivot:=toe"], timeout=30)
    assert res.returncode == 2 and "unknown option '-p'" in res.stderr, res.stderr
