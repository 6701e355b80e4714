"""The repository as a ROS 2 package, built the way a Jazzy user builds it: a fresh colcon
workspace holding the repository, `colcon build` with the real colcon, colcon-ros-cargo and
cargo-ament-build (tests/ros/setup_colcon.sh), then `source install/setup.bash` and the real
ros2 tools: `ros2 pkg executables`, `ros2 interface show`, `ros2 run` and `ros2 launch` by
package name. The node they start answers on `com` with the numpy model's CoM
(reference_model.py) for the JointState the test sends.

The workspace's build folder of biped_dynamics is a symlink to the repository's target/
(docs/colcon.md: the release build is not compiled a second time), and the build asks for
the test targets too (`--cargo-args --release --bins --tests`): then cargo resolves the
dependencies' features as tests/run_all.sh's `cargo test --release --all-targets` did and
finds every artifact up to date (a plain `--release` resolves them without the
dev-dependencies' features and compiles the dependency tree again). BIPED_COLCON_OWN_TARGET=1
builds in the workspace instead, with the documented `--cargo-args --release`, as a user's
first `colcon build` does.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO, require_loopback_netns, spin_until

ROBOT = ref.Robot()
Q = [0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2]
EXECUTABLES = {"biped", "biped_dynamics_node", "biped_demo_gait", "biped_bench_relay"}


def colcon_venv() -> Path:
    cache = os.environ.get("BIPED_COLCON_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache"), "biped_dynamics", "colcon")
    venv = Path(cache) / "venv"
    if not (venv / "bin" / "colcon").is_file():
        pytest.fail(f"colcon not found in {venv}: run `bash tests/ros/setup_colcon.sh` first", pytrace=False)
    return venv


def build_env() -> dict[str, str]:
    env = dict(os.environ)
    cargo_bin = str(Path.home() / ".cargo" / "bin")
    env["PATH"] = os.pathsep.join([str(colcon_venv() / "bin"), env.get("PATH", ""), cargo_bin])
    return env


class Workspace:
    def __init__(self, root: Path):
        self.root = root
        self.install = root / "install"
        self._env: dict[str, str] | None = None

    def run(self, *cmd: str, env=None, timeout=120.0, check=True) -> subprocess.CompletedProcess:
        res = subprocess.run(list(cmd), cwd=self.root, env=env or self.env, capture_output=True, text=True,
                             timeout=timeout)
        if check:
            assert res.returncode == 0, f"{' '.join(cmd)}: exit {res.returncode}\n{res.stdout}\n{res.stderr}"
        return res

    @property
    def env(self) -> dict[str, str]:
        """The environment after `source install/setup.bash` (on top of the ROS env)."""
        if self._env is None:
            res = subprocess.run(["bash", "-c", ". install/setup.bash && env -0"], cwd=self.root,
                                 capture_output=True, timeout=60)
            assert res.returncode == 0, res.stderr.decode(errors="replace")
            self._env = dict(kv.split("=", 1) for kv in res.stdout.decode().split("\0") if "=" in kv)
        return self._env

    def ros2(self, *args: str, timeout=60.0, check=True) -> subprocess.CompletedProcess:
        require_loopback_netns()
        return self.run("ros2", *args, timeout=timeout, check=check)


@pytest.fixture(scope="module")
def ws(tmp_path_factory) -> Workspace:
    """A fresh workspace: src/biped_dynamics is the repository; `colcon build` run once."""
    root = tmp_path_factory.mktemp("colcon_ws")
    (root / "src").mkdir()
    (root / "src" / "biped_dynamics").symlink_to(REPO, target_is_directory=True)
    cargo_args = ["--release"]
    if os.environ.get("BIPED_COLCON_OWN_TARGET") != "1":
        (root / "build").mkdir()
        (root / "build" / "biped_dynamics").symlink_to(REPO / "target", target_is_directory=True)
        cargo_args += ["--bins", "--tests"]
    w = Workspace(root)
    env = build_env()
    listed = w.run("colcon", "list", env=env)
    w.colcon_list = listed.stdout
    t0 = time.monotonic()
    res = w.run("colcon", "build", "--cargo-args", *cargo_args, env=env, timeout=3600, check=False)
    w.build_seconds = time.monotonic() - t0
    if res.returncode != 0:
        logs = "\n".join(f"--- {p} ---\n{p.read_text(errors='replace')[-3000:]}"
                         for p in sorted((root / "log" / "latest_build").glob("*/stderr.log")))
        pytest.fail(f"colcon build: exit {res.returncode}\n{res.stdout}\n{res.stderr}\n{logs}", pytrace=False)
    w.build_output = res.stdout
    print(f"colcon build took {w.build_seconds:.1f} s")
    return w


def test_colcon_finds_both_packages_without_base_paths(ws):
    rows = {}
    for line in ws.colcon_list.splitlines():
        name, path, kind = line.split("\t")
        rows[name] = (path, kind)
    assert rows == {
        "biped_dynamics": ("src/biped_dynamics", "(ament_cargo)"),
        "biped_dynamics_interfaces": ("src/biped_dynamics/msg", "(ros.ament_cmake)"),
    }, ws.colcon_list
    assert "Summary: 2 packages finished" in ws.build_output, ws.build_output


def test_install_holds_the_executables_launch_files_and_config(ws):
    lib = ws.install / "biped_dynamics" / "lib" / "biped_dynamics"
    share = ws.install / "biped_dynamics" / "share" / "biped_dynamics"
    assert {p.name for p in lib.iterdir()} == EXECUTABLES
    # the release build of the repository (the build folder is its target/)
    for name in EXECUTABLES:
        assert (lib / name).read_bytes() == (REPO / "target" / "release" / name).read_bytes(), name
    for folder in ("launch_scripts", "config"):
        for src in (REPO / folder).iterdir():
            assert (share / folder / src.name).read_bytes() == src.read_bytes(), src
    assert (share / "package.xml").read_text() == (REPO / "package.xml").read_text()


def test_ros2_pkg_executables_and_prefix(ws):
    res = ws.ros2("pkg", "executables", "biped_dynamics")
    assert set(res.stdout.split()) == EXECUTABLES | {"biped_dynamics"}, res.stdout
    assert sorted(res.stdout.splitlines()) == sorted(f"biped_dynamics {e}" for e in EXECUTABLES), res.stdout
    for pkg in ("biped_dynamics", "biped_dynamics_interfaces"):
        prefix = ws.ros2("pkg", "prefix", pkg).stdout.strip()
        assert prefix == str(ws.install / pkg), (pkg, prefix)


def srv_fields(text: str) -> list[str]:
    """The field and separator lines of a .srv text (comments, blank lines and defaults' spacing dropped)."""
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            out.append(" ".join(line.split()))
    return out


def test_ros2_interface_show_of_the_built_interfaces(ws):
    for srv in ("JointTorques", "PendulumForces"):
        res = ws.ros2("interface", "show", f"biped_dynamics_interfaces/srv/{srv}", "--no-comments")
        # nested types are expanded with a tab indent; the top-level lines are the .srv's own
        top = "\n".join(line for line in res.stdout.splitlines() if not line.startswith("\t"))
        assert srv_fields(top) == srv_fields((REPO / "msg" / "srv" / f"{srv}.srv").read_text()), res.stdout
    # the Python type support is the workspace's
    res = ws.run("python", "-c", "import biped_dynamics_interfaces.srv as s; print(s.__file__)")
    assert res.stdout.strip().startswith(str(ws.install / "biped_dynamics_interfaces")), res.stdout


def test_ros2_run_the_cli(ws):
    res = ws.ros2("run", "biped_dynamics", "biped", "fk", "--q", ",".join(map(str, Q)))
    out = json.loads(res.stdout)
    np.testing.assert_allclose(out["com"], ref.com(ROBOT, Q), atol=1e-12)


class Started:
    """A ros2 command (run or launch) in its own process group, output in a file."""

    def __init__(self, ws: Workspace, tmp_path: Path, *args: str):
        require_loopback_netns()
        self.log_path = tmp_path / f"{args[0]}.log"
        self._log = open(self.log_path, "w", encoding="utf-8")
        self.proc = subprocess.Popen(["ros2", *args], cwd=ws.root, env=ws.env, stdout=self._log,
                                     stderr=subprocess.STDOUT, start_new_session=True)

    def text(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def executables(self) -> set[str]:
        import psutil

        return {p.exe() for p in psutil.Process(self.proc.pid).children(recursive=True)}

    def stop(self) -> int:
        if self.proc.poll() is None:
            # Ctrl-C in a terminal: SIGINT to the whole process group (ros2 run forwards
            # nothing; it waits for its child, which gets the signal itself)
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._log.close()
        return self.proc.returncode


@pytest.fixture
def started(ws, tmp_path):
    runs = []

    def start(*args):
        runs.append(Started(ws, tmp_path, *args))
        return runs[-1]

    yield start
    for r in runs:
        code = r.stop()
        print(f"----- ros2 {r.proc.args[1]} (exit {code}) -----\n{r.text()}")


def com_answer(probe, executor, namespace: str, timeout=60.0) -> np.ndarray:
    """Publishes Q on <namespace>/joint_states until the node answers on <namespace>/com."""
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState

    got = []
    pub = probe.create_publisher(JointState, f"{namespace}/joint_states", 10)
    probe.create_subscription(PointStamped, f"{namespace}/com", got.append, 10)
    js = JointState(name=list(ref.JOINT_NAMES), position=[float(v) for v in Q])
    js.header.stamp.sec = 7
    ok = spin_until(executor, lambda: any(m.header.stamp.sec == 7 for m in got), timeout, every=lambda: pub.publish(js))
    assert ok, f"no answer on {namespace}/com within {timeout} s"
    m = next(m for m in got if m.header.stamp.sec == 7)
    assert m.header.frame_id == "pelvis"
    return np.array([m.point.x, m.point.y, m.point.z])


def test_ros2_run_the_node_by_package(ws, started, probe, executor):
    run = started("run", "biped_dynamics", "biped_dynamics_node", "--ros-args", "-r", "__ns:=/colcon_run")
    np.testing.assert_allclose(com_answer(probe, executor, "/colcon_run"), ref.com(ROBOT, Q), atol=1e-12)
    node = str(ws.install / "biped_dynamics" / "lib" / "biped_dynamics" / "biped_dynamics_node")
    assert node in run.executables()
    assert "started /colcon_run/biped_dynamics_node" in run.text()
    code = run.stop()
    assert code == 0, (code, run.text())


def test_ros2_launch_by_package_uses_the_share_folder(ws, started, probe, executor):
    share = ws.install / "biped_dynamics" / "share" / "biped_dynamics"
    res = ws.ros2("launch", "biped_dynamics", "biped_dynamics.launch.py", "--show-args")
    assert f"(default: '{share / 'config' / 'node_params.yaml'}')" in res.stdout, res.stdout
    launch = started("launch", "biped_dynamics", "biped_dynamics.launch.py", "namespace:=/colcon_launch")
    np.testing.assert_allclose(com_answer(probe, executor, "/colcon_launch"), ref.com(ROBOT, Q), atol=1e-12)
    node = str(ws.install / "biped_dynamics" / "lib" / "biped_dynamics" / "biped_dynamics_node")
    assert node in launch.executables(), launch.executables()
    # the parameter file it passed is the installed one (launch_ros hands it over by path)
    import psutil

    cmdlines = [" ".join(p.cmdline()) for p in psutil.Process(launch.proc.pid).children(recursive=True)]
    assert any(str(share / "config" / "node_params.yaml") in c for c in cmdlines), cmdlines
    assert launch.stop() == 0, launch.text()
    assert re.search(r"\[biped_dynamics_node-\d+\]: process has finished cleanly", launch.text()), launch.text()


def test_the_launch_file_by_path_in_the_clone_still_runs_the_clone(ws):
    res = ws.ros2("launch", str(REPO / "launch_scripts" / "biped_dynamics.launch.py"), "--show-args")
    assert f"(default: '{REPO / 'target' / 'release'}')" in res.stdout, res.stdout
    assert f"(default: '{REPO / 'config' / 'node_params.yaml'}')" in res.stdout, res.stdout


@pytest.fixture(autouse=True)
def no_daemon_left(ws):
    yield
    subprocess.run(["ros2", "daemon", "stop"], cwd=ws.root, env=ws.env, capture_output=True, timeout=30)
