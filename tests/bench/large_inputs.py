"""Start-up of the node on large generated robots, and a large robot_description to a late
subscriber: the figures of docs/reliability.md.

    bash tests/ros/netns.sh python3 tests/bench/large_inputs.py startup 10000 continuous
    bash tests/ros/netns.sh python3 tests/bench/large_inputs.py startup 100000 fixed
    bash tests/ros/netns.sh python3 tests/bench/large_inputs.py description 2097152

`startup N KIND`: a binary tree of N joints of KIND (every tenth link with mass); prints
the seconds to the node's "started" line (or its refusal), its peak RSS (VmHWM) and the
CPU time it used. `description BYTES`: Bolt's URDF padded with a comment to BYTES as
config_file; an rclpy transient-local subscriber made 2 s after the node starts; prints
the seconds until the description arrives (whole and equal). The node binary is
target/release/biped_dynamics_node or $BIPED_NODE_BIN.
"""
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
NODE = os.environ.get("BIPED_NODE_BIN") or str(REPO / "target" / "release" / "biped_dynamics_node")


def tree_urdf(n: int, kind: str) -> str:
    inertial = ('<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
                'izz="0.01"/></inertial>')
    parts = ['<?xml version="1.0"?>\n<robot name="big">\n']
    for i in range(n + 1):
        parts.append(f'<link name="l{i}">{inertial}</link>\n' if i % 10 == 0 else f'<link name="l{i}"/>\n')
    for i in range(1, n + 1):
        parts.append(f'<joint name="j{i}" type="{kind}"><parent link="l{(i - 1) // 2}"/><child link="l{i}"/>'
                     '<origin xyz="0.01 0 0"/></joint>\n')
    parts.append("</robot>\n")
    return "".join(parts)


def startup(n: int, kind: str) -> None:
    path = Path(tempfile.mkdtemp()) / f"tree_{n}_{kind}.urdf"
    path.write_text(tree_urdf(n, kind))
    t0 = time.monotonic()
    p = subprocess.Popen([NODE, "--ros-args", "-p", f"config_file:={path}"], stderr=subprocess.PIPE,
                         stdout=subprocess.DEVNULL, text=True)
    line = ""
    for line in p.stderr:
        if "started" in line or "FATAL" in line:
            break
    t = time.monotonic() - t0
    status = Path(f"/proc/{p.pid}/status")
    hwm = next((l.split()[1] + " KiB" for l in status.read_text().splitlines() if l.startswith("VmHWM")), "?") \
        if status.exists() else "?"
    stat = Path(f"/proc/{p.pid}/stat")
    cpu = "?"
    if stat.exists():
        fields = stat.read_text().rsplit(")", 1)[1].split()
        cpu = f"{(int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK'):.2f} s CPU"
    p.terminate()
    rc = p.wait()
    print(f"{n} {kind} joints ({path.stat().st_size} bytes): {t:.2f} s to start, {cpu}, VmHWM {hwm}, exit {rc}: "
          f"{line.strip()[:200]}")


def description(size: int) -> None:
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    base = (REPO / "tests" / "data" / "gold" / "urdf" / "bolt.urdf").read_text()
    text = base.replace("</robot>", "<!--" + "x" * max(0, size - len(base) - 20) + "-->\n</robot>")
    path = Path(tempfile.mkdtemp()) / "big.urdf"
    path.write_text(text)
    node = subprocess.Popen([NODE, "--ros-args", "-p", f"config_file:={path}"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    time.sleep(2.0)
    rclpy.init()
    n = rclpy.create_node("late_probe")
    got = []
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    t0 = time.monotonic()
    n.create_subscription(String, "/robot_description", lambda m: got.append((time.monotonic(), m)), qos)
    while not got and time.monotonic() - t0 < 120:
        rclpy.spin_once(n, timeout_sec=0.05)
    if got:
        print(f"robot_description of {len(text)} bytes: {got[0][0] - t0:.2f} s to the late subscriber, "
              f"equal={got[0][1].data == text}")
    else:
        print(f"robot_description of {len(text)} bytes: not within 120 s")
    node.terminate()
    node.wait()


if __name__ == "__main__":
    if sys.argv[1] == "startup":
        startup(int(sys.argv[2]), sys.argv[3])
    else:
        description(int(sys.argv[2]))
