"""The node through the real ROS 2 Jazzy tools (tests/ros/wheels): `ros2 launch`
of the launch file itself, `ros2 topic pub/echo`, `ros2 service call` with YAML requests
and `ros2 param list/get/describe/set` — each answer checked against the independent
numpy model (reference_model.py) or the values the node was given."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

import reference_model as ref
from conftest import REPO, require_loopback_netns
from node_harness import DEFAULT_NAME

ROBOT = ref.Robot()
SMALL = REPO / "config" / "small_biped.yaml"
LAUNCH_FILE = REPO / "launch_scripts" / "biped_dynamics.launch.py"
Q = [0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2]


def ros2(*args, timeout=60.0, check=True):
    require_loopback_netns()
    res = subprocess.run(["ros2", *args], cwd=REPO, capture_output=True, text=True, timeout=timeout)
    if check:
        assert res.returncode == 0, f"ros2 {' '.join(args)}: exit {res.returncode}\n{res.stdout}\n{res.stderr}"
    return res


def yaml_list(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def fields(text: str, *names: str) -> dict[str, float]:
    """Scalar fields of a printed rosidl response, e.g. `f_x=1.25`."""
    out = {}
    for n in names:
        m = re.search(rf"\b{n}=([-+0-9.eE]+|nan|inf)", text)
        assert m, f"no {n}= in {text}"
        out[n] = float(m.group(1))
    return out


class Launch:
    """`ros2 launch FILE ARGS...` in its own process group, output collected."""

    def __init__(self, tmp_path, *args: str):
        require_loopback_netns()
        self.log_path = tmp_path / "launch.log"
        self._log = open(self.log_path, "w", encoding="utf-8")
        self.proc = subprocess.Popen(["ros2", "launch", str(LAUNCH_FILE), *args], cwd=REPO, stdout=self._log,
                                     stderr=subprocess.STDOUT, start_new_session=True)

    def text(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(encoding="utf-8", errors="replace")

    def wait_for(self, done, timeout=60.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if done(self.text()):
                return True
            if self.proc.poll() is not None:
                return done(self.text())
            time.sleep(0.2)
        return False

    def stop(self, timeout=20.0) -> int:
        """SIGINT, as Ctrl-C gives ros2 launch; kills the group if that does not end it."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
                self._log.close()
                pytest.fail(f"ros2 launch did not stop within {timeout} s on SIGINT:\n{self.text()[-3000:]}")
        self._log.close()
        return self.proc.returncode


@pytest.fixture
def launch(tmp_path):
    runs = []

    def start(*args):
        runs.append(Launch(tmp_path, *args))
        return runs[-1]

    yield start
    for r in runs:
        if r.proc.poll() is None:
            r.stop()
        print(f"----- ros2 launch log -----\n{r.text()}")


@pytest.fixture(autouse=True)
def no_daemon_left():
    """The ros2 CLI may start its daemon; it must not outlive the test."""
    yield
    subprocess.run(["ros2", "daemon", "stop"], capture_output=True, timeout=30)


# --------------------------------------------------------------------------------------
# ros2 launch
# --------------------------------------------------------------------------------------

def test_ros2_launch_runs_the_node_and_the_demo_in_the_default_namespace(launch):
    run = launch("demo:=true", f"config_file:={SMALL}")
    com_lines = lambda t: [line for line in t.splitlines() if "com=" in line]  # noqa: E731
    assert run.wait_for(lambda t: len(com_lines(t)) >= 3), run.text()[-3000:]
    text = run.text()
    # README's examples use /biped: the launch file's default namespace
    assert "started /biped/biped_dynamics_node" in text and "robot 'small_biped'" in text, text[-3000:]
    assert "started /biped/biped_demo_gait" in text, text[-3000:]
    # the echoed CoM is the node's answer, not a placeholder
    assert not any("waiting" in line for line in com_lines(text)[-2:]), text[-3000:]
    assert run.stop() == 0, run.text()[-3000:]
    text = run.text()
    for name in ("biped_dynamics_node", "biped_demo_gait"):
        assert re.search(rf"\[INFO\] \[{name}-\d+\]: process has finished cleanly", text), text[-3000:]


def test_ros2_launch_with_a_urdf_file(launch):
    bolt = REPO / "tests" / "data" / "gold" / "urdf" / "bolt.urdf"
    run = launch(f"urdf_file:={bolt}")
    started = lambda t: [line for line in t.splitlines() if "started /biped/biped_dynamics_node" in line]  # noqa: E731
    assert run.wait_for(lambda t: started(t) or "FATAL" in t), run.text()[-3000:]
    (line,) = started(run.text())
    assert "robot 'bolt'" in line and "6 joints, 9 links" in line and "(URDF)" in line, line
    res = ros2("param", "get", "/biped/biped_dynamics_node", "link_names")
    assert "FL_FOOT" in res.stdout and "base_link" in res.stdout, res.stdout
    assert run.stop() == 0, run.text()[-3000:]


def test_ros2_launch_describes_every_argument():
    res = ros2("launch", str(LAUNCH_FILE), "--show-args")
    args = re.findall(r"^\s+'([a-z_]+)':\n\s+(.+)$", res.stdout, flags=re.M)
    names = [a for a, _ in args]
    for expected in ("namespace", "params_file", "config_file", "urdf_file", "demo", "respawn", "bin_dir",
                     "use_sim_time"):
        assert expected in names, res.stdout
    for name, description in args:
        assert "no description given" not in description, (name, res.stdout)
    assert "(default: '/biped')" in res.stdout, res.stdout


def test_ros2_launch_respawns_the_node(launch):
    import psutil

    run = launch("respawn:=true", "respawn_delay:=0.2", "namespace:=/respawned")
    assert run.wait_for(lambda t: "started /respawned/biped_dynamics_node" in t), run.text()[-3000:]

    def node_pids():
        kids = psutil.Process(run.proc.pid).children(recursive=True)
        return [p.pid for p in kids if p.name() == "biped_dynamics_node"]

    first = node_pids()
    assert len(first) == 1, first
    os.kill(first[0], signal.SIGKILL)
    assert run.wait_for(lambda t: t.count("started /respawned/biped_dynamics_node") >= 2, timeout=30), \
        run.text()[-3000:]
    second = node_pids()
    assert len(second) == 1 and second != first, (first, second)
    assert run.stop() == 0, run.text()[-3000:]


# --------------------------------------------------------------------------------------
# ros2 topic, ros2 service, ros2 param against a running node
# --------------------------------------------------------------------------------------

@pytest.fixture
def joint_states_from_ros2_topic_pub():
    """`ros2 topic pub` of one configuration at 20 Hz on /joint_states, for as long as the test."""
    require_loopback_netns()
    msg = "{name: [" + ", ".join(ref.JOINT_NAMES) + "], position: " + yaml_list(Q) + "}"
    proc = subprocess.Popen(["ros2", "topic", "pub", "-r", "20", "/joint_states", "sensor_msgs/msg/JointState", msg],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    yield proc
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def echo_once(topic: str, ty: str) -> dict:
    res = ros2("topic", "echo", "--once", "--no-daemon", "--spin-time", "3", "--timeout", "30", topic, ty,
               timeout=60)
    return yaml.safe_load(res.stdout.split("\n---")[0])


def echo_while_publishing(joint_state_yaml: str, topic: str, ty: str) -> dict:
    """One message of `topic` from the real `ros2 topic echo`, while the real `ros2 topic
    pub` sends the JointState (YAML) at 20 Hz."""
    proc = subprocess.Popen(["ros2", "topic", "pub", "-r", "20", "/joint_states", "sensor_msgs/msg/JointState",
                             joint_state_yaml], cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        return echo_once(topic, ty)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_ros2_topic_echo_matches_the_reference(start_node, joint_states_from_ros2_topic_pub):
    start_node()
    kin = ref.forward_kinematics(ROBOT, np.array(Q))
    pend = ref.pendulum_state(ROBOT, np.array(Q))

    com = echo_once("/com", "geometry_msgs/msg/PointStamped")
    assert com["header"]["frame_id"] == "pelvis"
    got = [com["point"][k] for k in "xyz"]
    np.testing.assert_allclose(got, kin["com"], rtol=0, atol=1e-9)

    coords = echo_once("/pendulum/coordinates", "geometry_msgs/msg/Vector3Stamped")
    got = [coords["vector"][k] for k in "xyz"]
    np.testing.assert_allclose(got, pend["coords"][2:], rtol=0, atol=1e-9)

    pivot = echo_once("/pendulum/pivot", "geometry_msgs/msg/PointStamped")
    np.testing.assert_allclose([pivot["point"][k] for k in "xyz"], pend["pivot"], rtol=0, atol=1e-9)

    poses = echo_once("/link_poses", "geometry_msgs/msg/PoseArray")
    knee = poses["poses"][2]["position"]  # right shank: its frame is at the right knee
    np.testing.assert_allclose([knee[k] for k in "xyz"], kin["points"]["right"]["knee"], rtol=0, atol=1e-9)


def test_ros2_service_call_with_yaml_requests(start_node):
    node = start_node("-r", "__ns:=/cli")
    service = f"/cli/{DEFAULT_NAME}"
    q, qd, qdd = [0.1, -0.2, 0.3, 0.8, 1.7], [0.0, 0.1, -0.2, 0.3, 0.1], [0.5, 0.0, 0.1, -0.1, 0.2]
    res = ros2("service", "call", f"{service}/pendulum_forces", "biped_dynamics_interfaces/srv/PendulumForces",
               f"{{q: {yaml_list(q)}, q_dot: {yaml_list(qd)}, q_ddot: {yaml_list(qdd)}, mass: 0.0, gravity: 0.0}}")
    response = res.stdout.split("response:", 1)[1]
    got = fields(response, "f_x", "f_y", "q_alpha", "q_phi", "f_l")
    want = ref.pendulum_forces(np.array(q), np.array(qd), np.array(qdd), ROBOT.total_mass, ROBOT.gravity)
    np.testing.assert_allclose(list(got.values()), want, rtol=1e-9, atol=1e-9)
    assert "success=True" in response, response

    qd8 = [0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35]
    res = ros2("service", "call", f"{service}/joint_torques", "biped_dynamics_interfaces/srv/JointTorques",
               "{name: [" + ", ".join(ref.JOINT_NAMES) + f"], position: {yaml_list(Q)}, velocity: {yaml_list(qd8)}, "
               "acceleration: [], floating_base: false}")
    response = res.stdout.split("response:", 1)[1]
    m = re.search(r"effort=(?:array\('d', )?\[([^\]]*)\]", response)
    assert m, response
    effort = [float(x) for x in m.group(1).split(",")]
    want = ref.rnea(ROBOT, np.array(Q), np.array(qd8), np.zeros(8))
    np.testing.assert_allclose(effort, want, rtol=1e-9, atol=1e-9)

    # a bad YAML request gets the node's one-line reason
    res = ros2("service", "call", f"{service}/joint_torques", "biped_dynamics_interfaces/srv/JointTorques",
               "{name: [elbow], position: [0.0]}")
    assert "success=False" in res.stdout and "unknown joint name 'elbow'" in res.stdout, res.stdout
    assert node.running()


def test_ros2_param_list_get_describe_set(start_node):
    start_node("-r", "__node:=dyn", "-p", "pivot:=toe", "-p", f"config_file:={SMALL}")
    names = ros2("param", "list", "--no-daemon", "--spin-time", "3", "/dyn").stdout.split()
    for p in ("config_file", "axis_convention", "stance_side", "pivot", "base_frame", "frame_prefix",
              "publish_tf", "publish_markers", "publish_robot_description", "use_sim_time"):
        assert p in names, names
    assert "String value is: toe" in ros2("param", "get", "--no-daemon", "/dyn", "pivot").stdout
    assert f"String value is: {SMALL}" in ros2("param", "get", "--no-daemon", "/dyn", "config_file").stdout
    assert "Boolean value is: True" in ros2("param", "get", "--no-daemon", "/dyn", "publish_tf").stdout
    described = ros2("param", "describe", "--no-daemon", "/dyn", "publish_tf", "stance_side").stdout
    assert re.search(r"Parameter name: publish_tf\n\s+Type: boolean", described), described
    assert re.search(r"Parameter name: stance_side\n\s+Type: string", described), described
    res = ros2("param", "set", "--no-daemon", "/dyn", "pivot", "ankle", check=False)
    assert "read-only" in res.stdout + res.stderr, res.stdout + res.stderr
    assert "String value is: toe" in ros2("param", "get", "--no-daemon", "/dyn", "pivot").stdout
