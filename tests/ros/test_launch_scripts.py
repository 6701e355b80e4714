"""What a newcomer runs: the demo (README's first command), the shell launcher, and the
rclpy client script — each run as a user would, checked against the numpy reference."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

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
    torques = [line for line in text.splitlines() if "right_knee" in line or "torques" in line.lower()]
    assert torques, text[-3000:]
    assert time.monotonic() - t0 < 240


def test_run_node_launcher_with_the_demo(tmp_path):
    res = run(["bash", "launch_scripts/run_node.sh", "--demo", "--", "-r", "__ns:=/launcher", "-p", "duration:=3"], timeout=240)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert sum("com=" in line for line in res.stdout.splitlines()) >= 3, res.stdout[-3000:]


def test_launch_file_commands_run_the_node_and_the_gait(tmp_path):
    """The argv lists biped_dynamics.launch.py hands to ExecuteProcess, run here as they are
    (`ros2 launch` itself is not on PyPI)."""
    import py_compile
    py_compile.compile(str(REPO / "launch_scripts" / "biped_dynamics.launch.py"), doraise=True)
    sys.path.insert(0, str(REPO / "launch_scripts"))
    import biped_launch_common as common
    cmds = dict(common.commands(namespace="/launched", demo="true",
                                config_file=str(REPO / "config" / "small_biped.yaml")))
    assert set(cmds) == {"biped_dynamics_node", "biped_demo_gait"}
    assert set(dict(common.commands()).keys()) == {"biped_dynamics_node"}
    require_loopback_netns()
    node = subprocess.Popen(cmds["biped_dynamics_node"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(0.5)
        gait = subprocess.run(cmds["biped_demo_gait"] + ["-p", "duration:=3"], capture_output=True, text=True, timeout=60)
        assert gait.returncode == 0, gait.stdout + gait.stderr
        assert sum("com=" in line for line in gait.stdout.splitlines()) >= 3, gait.stdout
        assert "small_biped" in gait.stdout + gait.stderr
    finally:
        node.terminate()
        out, _ = node.communicate(timeout=10)
    assert node.returncode == 0, out
    assert "started /launched/biped_dynamics_node" in out and "robot 'small_biped'" in out, out
