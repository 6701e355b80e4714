"""Hardening of biped_dynamics_node against large, odd and hostile input, on rclpy.

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/netns.sh python -m pytest -q tests/ros/test_hardening.py

* large robots: a generated URDF of 10 000 joints runs in memory linear in its size
  (peak RSS, /proc VmHWM); one of 100 000 joints, whose JointState could never be read,
  is refused with one line and exit 2 (it aborted with SIGABRT);
* a robot_description of 2 MiB and 6 MiB reaches a late transient-local subscriber
  (fragment repair at a few MB/s: RustDDS patch 8);
* `use_sim_time` is refused at runtime like every other parameter, and stays as it was;
* link names tf2 cannot use, names rcl refuses and remaps that bring endpoints of
  different types together are refused at startup with one line and exit 2;
* no control character from any input reaches the log: every line of the log is one
  ``[LEVEL] [...]`` line.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from conftest import REPO, spin_until
from node_harness import DEFAULT_NAME, run_node_to_exit

TIMEOUT = 15.0
BOLT = REPO / "tests" / "data" / "gold" / "urdf" / "bolt.urdf"
LINE = re.compile(r"^\[(DEBUG|INFO|WARN|ERROR|FATAL)\] \[\d+\.\d{9}\] \[[^\]]*\]: ")


def tree_urdf(n: int, kind: str) -> str:
    """A binary tree of n joints of `kind`, every tenth link with mass."""
    parts = ['<robot name="big">\n']
    inertial = ('<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
                'izz="0.01"/></inertial>')
    for i in range(n + 1):
        parts.append(f'<link name="l{i}">{inertial}</link>\n' if i % 10 == 0 else f'<link name="l{i}"/>\n')
    for i in range(1, n + 1):
        parts.append(f'<joint name="j{i}" type="{kind}"><parent link="l{(i - 1) // 2}"/><child link="l{i}"/>'
                     '<origin xyz="0.01 0 0"/></joint>\n')
    parts.append("</robot>\n")
    return "".join(parts)


def wait_for_line(node, needle: str, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        log = node.log()
        if needle in log:
            return log
        assert node.running(), log
        time.sleep(0.1)
    raise AssertionError(f"no '{needle}' in the log within {timeout} s:\n{node.log()[-2000:]}")


def vm_kib(pid: int, key: str) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise AssertionError(f"no {key} for pid {pid}")


def refused(args: list[str], *needles: str) -> str:
    """The node refuses to start: exit 2, one line, naming every needle."""
    code, out = run_node_to_exit(["--ros-args", *args], timeout=60.0)
    lines = out.splitlines()
    assert code == 2, f"exit {code}: {out[-2000:]}"
    assert len(lines) == 1 and LINE.match(lines[0]) and "FATAL" in lines[0], out[-2000:]
    for n in needles:
        assert n in lines[0], f"{n!r} not in {lines[0]!r}"
    return lines[0]


# --------------------------------------------------------------------------------------
# large robots
# --------------------------------------------------------------------------------------

def test_ten_thousand_joints_run_in_memory_linear_in_the_robot(start_node, tmp_path):
    """10 000 joints: 1.6 GB of peak RSS before (two dense mass matrices the node never
    uses); now the workspace grows with the robot."""
    path = tmp_path / "j10k.urdf"
    path.write_text(tree_urdf(10_000, "continuous"))
    node = start_node("-p", f"config_file:={path}")
    log = wait_for_line(node, "started")
    assert "10000 joints" in log, log[-2000:]
    peak = vm_kib(node.proc.pid, "VmHWM")
    print(f"10 000 joints: VmHWM {peak} KiB")
    assert peak < 256 * 1024, f"peak RSS {peak} KiB"


def test_a_robot_whose_joint_state_cannot_be_read_is_refused(tmp_path):
    """100 000 joints (15 MB of URDF, under the 16 MiB limit): the smallest JointState
    naming them all is over the 1 MiB the node reads, so it is refused at startup (it
    aborted allocating 80 GB before)."""
    path = tmp_path / "j100k.urdf"
    text = tree_urdf(100_000, "continuous")
    assert len(text) < 16 << 20
    path.write_text(text)
    refused(["-p", f"config_file:={path}"], "robot 'big' has 100000 joints", "1 MiB")


# --------------------------------------------------------------------------------------
# a large robot_description reaches a late subscriber
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("size, within", [(2 << 20, 8.0), (6 << 20, 20.0)])
def test_large_robot_description_reaches_a_late_subscriber(start_node, probe, executor, tmp_path, size, within):
    """Bolt's URDF padded with a comment to 2 MiB / 6 MiB, subscribed to after the node
    started: before RustDDS patch 8 it took 11-14 s and 40-48 s (fragments repaired 8 x 256 bytes
    per 10 ms)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    base = BOLT.read_text()
    text = base.replace("</robot>", "<!--" + "x" * (size - len(base) - 20) + "-->\n</robot>")
    path = tmp_path / "big.urdf"
    path.write_text(text)
    node = start_node("-p", f"config_file:={path}")
    wait_for_line(node, "started")
    time.sleep(1.0)  # the node's writer has the sample before anyone asks
    got = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    t0 = time.monotonic()
    probe.create_subscription(String, "/robot_description", lambda m: got.append((time.monotonic(), m)), latched)
    assert spin_until(executor, lambda: got, within), f"no robot_description of {size} bytes within {within} s"
    print(f"robot_description of {len(text)} bytes: {got[0][0] - t0:.2f} s to the late subscriber")
    assert got[0][1].data == text


# --------------------------------------------------------------------------------------
# use_sim_time at runtime
# --------------------------------------------------------------------------------------

def test_use_sim_time_is_read_only_at_runtime(start_node, probe, executor):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters, SetParametersAtomically

    start_node()
    node = f"/{DEFAULT_NAME}"

    def call(client, request):
        assert client.wait_for_service(timeout_sec=TIMEOUT), client.srv_name
        future = client.call_async(request)
        assert spin_until(executor, future.done, TIMEOUT), client.srv_name
        return future.result()

    true = Parameter(name="use_sim_time", value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True))
    setter = probe.create_client(SetParameters, f"{node}/set_parameters")
    (result,) = call(setter, SetParameters.Request(parameters=[true])).results
    assert not result.successful and "'use_sim_time' is read-only" in result.reason, result.reason
    atomic = probe.create_client(SetParametersAtomically, f"{node}/set_parameters_atomically")
    result = call(atomic, SetParametersAtomically.Request(parameters=[true])).result
    assert not result.successful and "read-only" in result.reason, result.reason
    getter = probe.create_client(GetParameters, f"{node}/get_parameters")
    (value,) = call(getter, GetParameters.Request(names=["use_sim_time"])).values
    assert value.type == ParameterType.PARAMETER_BOOL and value.bool_value is False
    describer = probe.create_client(DescribeParameters, f"{node}/describe_parameters")
    (d,) = call(describer, DescribeParameters.Request(names=["use_sim_time"])).descriptors
    assert d.read_only and d.type == ParameterType.PARAMETER_BOOL


# --------------------------------------------------------------------------------------
# names and frames refused at startup
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("link, needle", [
    ("/base", "starts with '/'"),
    ("a&#9;b", "holds a control character"),
    ("a&#10;[ERROR] forged", "holds a control character"),
])
def test_link_names_tf2_cannot_use_are_refused(tmp_path, link, needle):
    text = BOLT.read_text().replace('"base_link"', f'"{link}"')
    assert text != BOLT.read_text()
    path = tmp_path / "bad_frames.urdf"
    path.write_text(text)
    line = refused(["-p", f"config_file:={path}"], "cannot be a TF frame", needle)
    assert "\t" not in line


@pytest.mark.parametrize("args, needles", [
    (["-r", f"__ns:=/{'a' * 240}"], ["set_parameters_atomically", "247"]),
    (["-r", f"__ns:=/{'a' * 250}"], ["245"]),
    (["-r", f"__node:={'n' * 256}"], ["255"]),
    (["-r", "__ns:=/a/"], ["invalid namespace '/a/'", "must not end with '/'"]),
    (["-r", "com:=joint_states"], ["'joint_states' (sensor_msgs/msg/JointState)", "'com' (geometry_msgs/msg/PointStamped)",
                                   "a topic has one type"]),
    (["-r", "com:=/rosout"], ["'/rosout' (rcl_interfaces/msg/Log)"]),
])
def test_names_rcl_refuses_are_refused_at_startup(args, needles):
    refused(args, *needles)


def test_control_characters_never_reach_the_log(start_node):
    """A parameter name with a newline and an escape sequence: the warning that quotes it
    stays one line, the characters escaped."""
    node = start_node("-p", "x\n[ERROR] [0.0] [forged]: owned\x1b[2J:=1")
    log = wait_for_line(node, "started")
    for line in log.splitlines():
        assert LINE.match(line), f"a line that is not a log line: {line!r}"
    assert "x\\n[ERROR] [0.0] [forged]: owned\\u{1b}[2J" in log, log
