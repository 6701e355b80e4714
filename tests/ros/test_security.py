"""SROS2: the node and the demo gait on a secured graph, with real peers.

The secured peer is tests/ros/sros2_peer (a Fast DDS 2.9 program from Debian's
libfastrtps-dev with the rmw's security properties; the PyPI ROS wheels' Fast DDS has no
security), the keystores are made by the real sros2 tools (`ros2 security ...`), and the
binaries are the security build (tests/ros/setup_security.sh puts them in
target/security/). Expected values come from tests/ros/reference_model.py.

    bash tests/ros/setup_ros_env.sh && bash tests/ros/setup_security.sh
    bash tests/ros/netns.sh python -m pytest -q tests/ros/test_security.py
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import reference_model as ref
from conftest import REPO, require_loopback_netns, spin_until

SEC = Path(os.environ.get("BIPED_SECURITY_BIN_DIR") or REPO / "target" / "security")
NODE = SEC / "biped_dynamics_node"
DEMO = SEC / "biped_demo_gait"
PEER = SEC / "sros2_peer"
_missing = [p.name for p in (NODE, DEMO, PEER) if not os.access(p, os.X_OK)]
if _missing:
    pytest.skip(f"the security build is not present ({', '.join(_missing)} missing in {SEC}): "
                "run `bash tests/ros/setup_security.sh`", allow_module_level=True)

NS = "/biped"
NODE_ENCLAVE = "/biped/biped_dynamics_node"
PEER_ENCLAVE = "/biped/sros2_peer"
DEMO_ENCLAVE = "/biped/biped_demo_gait"
NO_COM_ENCLAVE = "/biped/no_com"
TIMEOUT = 30.0  # s: authentication takes a few handshakes per pair on a loaded machine
ROBOT = ref.Robot()
Q = np.array([0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2])
QD = np.array([0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35])
Q_OTHER = np.array([-0.4, 0.3, 0.9, 0.1, 0.2, -0.25, 0.3, -0.3])
# the joint name the capture looks for (not a topic or type name: only in JointState data)
SECRET_JOINT = ref.JOINT_NAMES[0].encode()

# sros2 policy: everything the default enclave allows, except publishing com and serving
# joint_torques
NO_COM_POLICY = """<?xml version="1.0" encoding="UTF-8"?>
<policy version="0.2.0">
  <enclaves>
    <enclave path="{enclave}">
      <profiles>
        <profile ns="{ns}" node="biped_dynamics_node">
          <topics publish="DENY">
            <topic>com</topic>
          </topics>
          <services reply="DENY">
            <service>biped_dynamics_node/joint_torques</service>
          </services>
          <topics publish="ALLOW" subscribe="ALLOW">
            <topic>/*</topic>
          </topics>
          <services reply="ALLOW" request="ALLOW">
            <service>/*</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
"""


def ros2_security(*args: str) -> None:
    done = subprocess.run(["ros2", "security", *args], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"ros2 security {' '.join(args)}:\n{done.stdout}{done.stderr}"


@pytest.fixture(scope="module")
def keystores(tmp_path_factory):
    """(main keystore, a keystore of another identity CA), made by sros2."""
    require_loopback_netns()
    root = tmp_path_factory.mktemp("sros2")
    main, other = root / "keystore", root / "other_keystore"
    ros2_security("create_keystore", str(main))
    for enclave in (NODE_ENCLAVE, PEER_ENCLAVE, DEMO_ENCLAVE, NO_COM_ENCLAVE):
        ros2_security("create_enclave", str(main), enclave)
    policy = root / "no_com_policy.xml"
    policy.write_text(NO_COM_POLICY.format(enclave=NO_COM_ENCLAVE, ns=NS))
    ros2_security("create_permission", str(main), NO_COM_ENCLAVE, str(policy))
    ros2_security("create_keystore", str(other))
    ros2_security("create_enclave", str(other), PEER_ENCLAVE)
    return main, other


def enclave_dir(keystore: Path, enclave: str) -> Path:
    return keystore / "enclaves" / enclave.lstrip("/")


def secured_env(keystore: Path, strategy: str = "Enforce") -> dict[str, str]:
    return {"ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_KEYSTORE": str(keystore),
            "ROS_SECURITY_STRATEGY": strategy}


def unsecured_env() -> dict[str, str]:
    env = dict(os.environ)
    for k in ("ROS_SECURITY_ENABLE", "ROS_SECURITY_KEYSTORE", "ROS_SECURITY_STRATEGY",
              "ROS_SECURITY_ENCLAVE_OVERRIDE"):
        env.pop(k, None)
    return env


class Proc:
    """A child process whose output lines are collected as they come."""

    def __init__(self, args: list[str], env: dict[str, str] | None = None, new_session: bool = False):
        require_loopback_netns()
        self.args = args
        self.new_session = new_session
        full = unsecured_env()
        full.update(env or {})
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=full,
                                     text=True, bufsize=1, start_new_session=new_session)
        self.lines: list[str] = []
        self.lock = threading.Lock()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self.lock:
                self.lines.append(line.rstrip("\n"))

    def output(self) -> list[str]:
        with self.lock:
            return list(self.lines)

    def text(self) -> str:
        return "\n".join(self.output())

    def running(self) -> bool:
        return self.proc.poll() is None

    def wait_for(self, pred, timeout: float = TIMEOUT) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if pred(self):
                return True
            if not self.running():
                return pred(self)
            time.sleep(0.05)
        return False

    def stop(self, timeout: float = 5.0) -> int:
        """SIGTERM (SIGINT for a process group of its own, as Ctrl-C gives ros2 launch);
        killed after ``timeout``."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT if self.new_session else signal.SIGTERM)
            try:
                self.proc.wait(timeout * (4 if self.new_session else 1))
            except subprocess.TimeoutExpired:
                if self.new_session:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                else:
                    self.proc.kill()
                self.proc.wait()
        self.reader.join(2.0)
        return self.proc.returncode


class Peer(Proc):
    """tests/ros/sros2_peer: secured with an enclave directory, or not (None)."""

    def __init__(self, enclave: Path | None, q=None, qd=None, rate: float = 50.0, extra: tuple[str, ...] = ()):
        args = [str(PEER), "--ns", NS, "--rate", str(rate), *extra]
        if enclave is not None:
            args += ["--enclave", str(enclave)]
        if q is None:
            args.append("--no-publish")
        else:
            for i, name in enumerate(ref.JOINT_NAMES):
                args += ["--joint", f"{name}={float(q[i])!r}:{float(qd[i]) if qd is not None else 0.0!r}"]
        super().__init__(args)

    def coms(self) -> list[tuple[tuple[int, int], np.ndarray]]:
        out = []
        for line in self.output():
            if line.startswith("com "):
                _, sec, nsec, _frame, x, y, z = line.split()
                out.append(((int(sec), int(nsec)), np.array([float(x), float(y), float(z)])))
        return out

    def tfs(self) -> list[list[str]]:
        return [line.split()[4].split(",") for line in self.output() if line.startswith("tf ") and
                len(line.split()) > 4]

    def joint_states(self) -> dict[tuple[int, int], dict[str, float]]:
        out = {}
        for line in self.output():
            if line.startswith("js "):
                parts = line.split()
                out[(int(parts[1]), int(parts[2]))] = {k: float(v) for k, v in (p.split("=") for p in parts[3:])}
        return out


def start_node(keystore: Path | None, enclave: str | None = NODE_ENCLAVE, binary: Path = NODE,
               extra_args: tuple[str, ...] = (), env: dict[str, str] | None = None) -> Proc:
    args = [str(binary), "--ros-args", "-r", f"__ns:={NS}", *extra_args]
    if enclave is not None:
        args += ["--enclave", enclave]
    full = secured_env(keystore) if keystore is not None else {}
    full.update(env or {})
    node = Proc(args, full)
    # its participant up before a peer starts, so that the handshakes do not race its start
    node.wait_for(lambda p: started_line(p) != "" or "[FATAL]" in p.text(), timeout=20)
    return node


@pytest.fixture
def procs(request):
    """Every Proc a test starts through ``procs.append`` is stopped afterwards, and its
    output printed (pytest shows it when the test fails)."""
    started: list[Proc] = []
    yield started
    for p in reversed(started):
        p.stop()
    for p in started:
        print(f"----- {' '.join(p.args)} -----\n{p.text()[-6000:]}")


def close(a, b, atol=1e-9):
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=0, atol=atol)


def started_line(p: Proc) -> str:
    return next((l for l in p.output() if "started " in l), "")


# --------------------------------------------------------------------------------------
# the secured pair
# --------------------------------------------------------------------------------------

def test_secured_peer_gets_the_right_com_and_tf(keystores, procs):
    ks, _ = keystores
    node = start_node(ks)
    procs.append(node)
    peer = Peer(enclave_dir(ks, PEER_ENCLAVE), Q, QD)
    procs.append(peer)
    assert peer.wait_for(lambda p: len(p.coms()) >= 5 and len(p.tfs()) >= 1), "no com/tf reached the secured peer"
    assert "security on, enclave '/biped/biped_dynamics_node'" in started_line(node), node.text()
    expected = ref.com(ROBOT, Q)
    for _stamp, c in peer.coms():
        close(c, expected)
    # /tf carries the movable joints' frames
    children = set(peer.tfs()[-1])
    assert {"right_thigh", "left_shank", "right_foot"} <= children, children
    assert "auth ok" in peer.text()


def test_unsecured_rclpy_peer_gets_nothing_and_is_ignored(keystores, procs, node_factory, executor):
    ks, _ = keystores
    procs.append(start_node(ks))
    peer = Peer(enclave_dir(ks, PEER_ENCLAVE), Q, QD)
    procs.append(peer)
    assert peer.wait_for(lambda p: len(p.coms()) >= 3), "the secured peer got no com"

    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    rclpy_node = node_factory("unsecured_peer")
    executor.add_node(rclpy_node)
    heard = []
    rclpy_node.create_subscription(PointStamped, f"{NS}/com", heard.append, 10)
    pub = rclpy_node.create_publisher(JointState, f"{NS}/joint_states",
                                      QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))

    def publish():
        m = JointState()
        m.header.stamp.sec = 7
        m.name = list(ref.JOINT_NAMES)
        m.position = [float(v) for v in Q_OTHER]
        m.velocity = [0.0] * 8
        pub.publish(m)

    n_before = len(peer.coms())
    spin_until(executor, lambda: False, 6.0, every=publish, every_period=0.05)
    assert heard == [], "the unsecured rclpy subscriber heard the secured node"
    assert pub.get_subscription_count() == 0
    coms = peer.coms()
    assert len(coms) > n_before + 50, "the secured node stopped serving its secured peer"
    # every com is the secured peer's robot pose: the unsecured JointStates never got in
    for _stamp, c in coms:
        close(c, ref.com(ROBOT, Q))
    assert all(stamp[0] != 7 for stamp, _ in coms)


def test_peer_with_a_certificate_of_another_identity_ca_is_rejected(keystores, procs):
    ks, other = keystores
    node = start_node(ks)
    procs.append(node)
    good = Peer(enclave_dir(ks, PEER_ENCLAVE), Q, QD)
    procs.append(good)
    # same enclave name, same file layout, but signed by another keystore's CAs
    foreign = Peer(enclave_dir(other, PEER_ENCLAVE), Q_OTHER, None)
    procs.append(foreign)
    assert foreign.wait_for(lambda p: "ready" in p.output())
    assert good.wait_for(lambda p: len(p.coms()) >= 3), "the same-CA peer got no com"
    time.sleep(5.0)
    assert foreign.coms() == [] and foreign.tfs() == [], "the node talked to a peer of another identity CA"
    assert "auth ok" not in "\n".join(l for l in foreign.output()), foreign.text()
    for _stamp, c in good.coms():
        close(c, ref.com(ROBOT, Q))
    assert node.running()


def test_permissions_denying_com_and_a_service_leave_com_unheard_and_the_node_up(keystores, procs):
    ks, _ = keystores
    node = start_node(ks, enclave=NO_COM_ENCLAVE)
    procs.append(node)
    peer = Peer(enclave_dir(ks, PEER_ENCLAVE), Q, QD)
    procs.append(peer)
    assert peer.wait_for(lambda p: len(p.tfs()) >= 5), "the node with com denied published no /tf"
    denied = [l for l in node.output() if "access control" in l]
    assert len(denied) == 1 and "[WARN]" in denied[0], node.text()
    assert "denies publish /biped/com, service /biped/biped_dynamics_node/joint_torques:" in denied[0], denied[0]
    # only those: the other outputs, the input and the other service are there
    for allowed in ("/tf", "joint_states", "pendulum_forces", "com_velocity"):
        assert allowed not in denied[0], denied[0]
    time.sleep(2.0)
    assert peer.coms() == [], "com was published although its permissions deny it"
    assert node.running()


# --------------------------------------------------------------------------------------
# rcl's rules at start-up
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("binary", [NODE, DEMO], ids=["node", "demo"])
def test_enforce_with_a_missing_enclave_exits_2_with_one_line(keystores, binary):
    ks, _ = keystores
    require_loopback_netns()
    env = unsecured_env()
    env.update(secured_env(ks, "Enforce"))
    done = subprocess.run([str(binary), "--ros-args", "--enclave", "/biped/nobody"], capture_output=True,
                          text=True, timeout=30, env=env)
    out = (done.stdout + done.stderr).strip().splitlines()
    assert done.returncode == 2, out
    assert len(out) == 1 and out[0].startswith("[FATAL]"), out
    assert "'/biped/nobody'" in out[0] and "does not exist" in out[0], out


def test_enforce_with_an_unreadable_enclave_exits_2(keystores, tmp_path):
    """An enclave folder without its key (copied without key.pem)."""
    ks, _ = keystores
    broken = tmp_path / "ks"
    d = broken / "enclaves" / "biped" / "broken"
    d.mkdir(parents=True)
    src = enclave_dir(ks, NODE_ENCLAVE)
    for f in src.iterdir():
        if f.name != "key.pem":
            (d / f.name).write_bytes(f.read_bytes())
    env = unsecured_env()
    env.update(secured_env(broken, "Enforce"))
    done = subprocess.run([str(NODE), "--ros-args", "--enclave", "/biped/broken"], capture_output=True,
                          text=True, timeout=30, env=env)
    out = (done.stdout + done.stderr).strip().splitlines()
    assert done.returncode == 2 and len(out) == 1 and "key.pem (missing)" in out[0], out


def test_permissive_with_a_missing_enclave_runs_unsecured_with_a_warning(keystores, procs):
    ks, _ = keystores
    node = start_node(ks, enclave="/biped/nobody", env={"ROS_SECURITY_STRATEGY": "Permissive"})
    procs.append(node)
    assert node.wait_for(lambda p: started_line(p) != ""), node.text()
    warn = [l for l in node.output() if "WITHOUT security" in l]
    assert len(warn) == 1 and "[WARN]" in warn[0] and "'/biped/nobody'" in warn[0], node.text()
    assert "security off" in started_line(node)
    # and it really is unsecured: an unsecured peer gets its com
    peer = Peer(None, Q, QD)
    procs.append(peer)
    assert peer.wait_for(lambda p: len(p.coms()) >= 3), "an unsecured peer got nothing from the unsecured node"
    close(peer.coms()[-1][1], ref.com(ROBOT, Q))


def test_enclave_override_wins_over_the_command_line(keystores, procs):
    ks, _ = keystores
    node = start_node(ks, enclave="/biped/nobody", env={"ROS_SECURITY_ENCLAVE_OVERRIDE": NODE_ENCLAVE})
    procs.append(node)
    peer = Peer(enclave_dir(ks, PEER_ENCLAVE), Q, QD)
    procs.append(peer)
    assert peer.wait_for(lambda p: len(p.coms()) >= 3), "no com with the overridden enclave"
    assert f"enclave '{NODE_ENCLAVE}'" in started_line(node), node.text()


# --------------------------------------------------------------------------------------
# encryption on the wire
# --------------------------------------------------------------------------------------

class Capture(threading.Thread):
    """Counts datagrams on lo whose bytes contain ``needle`` (a raw packet socket)."""

    def __init__(self, needle: bytes):
        super().__init__(daemon=True)
        self.needle = needle
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(0x0003))
        self.sock.bind(("lo", 0))
        self.sock.settimeout(0.1)
        self.halt = threading.Event()
        self.frames = 0
        self.hits = 0

    def run(self) -> None:
        while not self.halt.is_set():
            try:
                frame, (_, _, pkttype, _, _) = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            # lo hands a packet socket each datagram twice: as sent and as received
            if pkttype == socket.PACKET_OUTGOING:
                continue
            self.frames += 1
            if self.needle in frame:
                self.hits += 1

    def stop(self) -> None:
        self.halt.set()
        self.join(2.0)
        self.sock.close()


@pytest.mark.parametrize("secured", [True, False], ids=["secured", "unsecured"])
def test_capture_shows_joint_names_only_without_security(keystores, procs, secured):
    ks, _ = keystores
    cap = Capture(SECRET_JOINT)
    cap.start()
    try:
        if secured:
            procs.append(start_node(ks))
            peer = Peer(enclave_dir(ks, PEER_ENCLAVE), Q, QD)
        else:
            # the same binary with security off, and the same peer unsecured
            procs.append(start_node(None, enclave=None))
            peer = Peer(None, Q, QD)
        procs.append(peer)
        assert peer.wait_for(lambda p: len(p.coms()) >= 20), "no com: the pair did not talk"
    finally:
        cap.stop()
    assert cap.frames > 100
    if secured:
        assert cap.hits == 0, f"{cap.hits} datagrams carry '{SECRET_JOINT.decode()}' in clear text"
    else:
        assert cap.hits >= 10, "the unsecured capture lacks the joint names: the capture sees nothing"


# --------------------------------------------------------------------------------------
# the two secured binaries
# --------------------------------------------------------------------------------------

def test_secured_demo_gait_drives_the_secured_node(keystores, procs):
    ks, _ = keystores
    procs.append(start_node(ks))
    demo = Proc([str(DEMO), "--ros-args", "-r", f"__ns:={NS}", "--enclave", DEMO_ENCLAVE, "-p", "rate:=50.0",
                 "-p", "echo:=true", "-p", "echo_period:=0.2"], secured_env(ks))
    procs.append(demo)
    # a secured listener of both sides: the demo's JointStates and the node's com
    peer = Peer(enclave_dir(ks, PEER_ENCLAVE), None, extra=("--echo-joint-states",))
    procs.append(peer)
    assert demo.wait_for(lambda p: any("com=(" in l for l in p.output())), "the demo gait never echoed a com"
    assert "security on, enclave '/biped/biped_demo_gait'" in started_line(demo), demo.text()

    def matched(p):
        js = p.joint_states()
        return [(js[s], c) for s, c in p.coms() if s in js]
    assert peer.wait_for(lambda p: len(matched(p)) >= 10), "no com matched to a demo JointState"
    for positions, c in matched(peer):
        q = np.array([positions[n] for n in ref.JOINT_NAMES])
        close(c, ref.com(ROBOT, q))


def test_launch_file_runs_the_secured_pair(keystores, procs):
    """`ros2 launch ... enclave:= demo_enclave:= bin_dir:=target/security`."""
    ks, _ = keystores
    launch = Proc(["ros2", "launch", str(REPO / "launch_scripts" / "biped_dynamics.launch.py"), "demo:=true",
                   f"namespace:={NS}", f"bin_dir:={SEC}", f"enclave:={NODE_ENCLAVE}", f"demo_enclave:={DEMO_ENCLAVE}"],
                  secured_env(ks), new_session=True)
    procs.append(launch)
    # the demo's echo shows the node's com, which reached it over the secured graph
    assert launch.wait_for(lambda p: sum("com=(" in l for l in p.output()) >= 3, timeout=60), launch.text()[-3000:]
    text = launch.text()
    assert f"security on, enclave '{NODE_ENCLAVE}'" in text and f"security on, enclave '{DEMO_ENCLAVE}'" in text, \
        text[-3000:]
