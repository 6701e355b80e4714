"""rcl behaviour users rely on, checked against real rclpy: security is refused by a build
without it rather than silently off, node-prefixed remapping rules follow the node's current name, use_sim_time
stamps with /clock (published here by rclpy), and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
keeps RustDDS off a second, non-loopback interface (a veth pair in a nested namespace)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from conftest import require_loopback_netns, spin_until
from node_harness import DEFAULT_NAME, Inbox, node_binary, stamp_of
from test_node import Q, QD, TIMEOUT, js_publisher, joint_state, publish_until, wait_in_graph

DEMO_BIN = node_binary().parent / "biped_demo_gait"


# --------------------------------------------------------------------------------------
# security
# --------------------------------------------------------------------------------------

# The default build has no DDS security (tests/ros/test_security.py tests the security build).
@pytest.mark.parametrize("binary", ["biped_dynamics_node", "biped_demo_gait"])
@pytest.mark.parametrize("args, env, code, needle", [
    ([], {"ROS_SECURITY_ENABLE": "true"}, 2, "ROS_SECURITY_ENABLE=true, but this build has no DDS security"),
    (["--ros-args", "--enclave", "/biped"], {"ROS_SECURITY_ENABLE": "true"}, 2, "--features security"),
    # rcl_init checks the enclave's name whether or not security is on
    (["--ros-args", "-e", "biped//x"], {}, 2, "--enclave: invalid enclave name 'biped//x'"),
])
def test_security_is_refused_with_one_line(binary, args, env, code, needle):
    require_loopback_netns()
    full = dict(os.environ, **env)
    done = subprocess.run([str(node_binary().parent / binary), *args], capture_output=True, text=True, timeout=20,
                          env=full)
    out = done.stdout + done.stderr
    assert done.returncode == code, out
    lines = out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("[FATAL]") and needle in lines[0], out


def test_security_disabled_values_run(start_node, probe, executor):
    # rcl turns security on for exactly "true"; anything else runs without it, and an
    # enclave is then only a name
    node = start_node("--enclave", "/biped", env={"ROS_SECURITY_ENABLE": "false"})
    assert wait_in_graph(executor, probe)
    assert "security off" in node.log()


# --------------------------------------------------------------------------------------
# node-prefixed remapping rules
# --------------------------------------------------------------------------------------

def test_node_prefixed_rules_match_the_current_name(start_node, probe, executor):
    start_node("-r", "__node:=dyn", "-r", "dyn:com:=com_of_dyn", "-r", f"{DEFAULT_NAME}:link_poses:=never",
               "-r", "dyn:__ns:=/renamed")
    assert wait_in_graph(executor, probe, "dyn", "/renamed"), probe.get_node_names_and_namespaces()

    def topics():
        return {name for name, _ in probe.get_topic_names_and_types()}

    assert spin_until(executor, lambda: "/renamed/com_of_dyn" in topics(), TIMEOUT), sorted(topics())
    t = topics()
    # the rule for the old name does not apply any more, as in rcl
    assert "/renamed/link_poses" in t and "/renamed/never" not in t and "/renamed/com" not in t, sorted(t)


# --------------------------------------------------------------------------------------
# use_sim_time
# --------------------------------------------------------------------------------------

def clock_publisher(probe):
    from rosgraph_msgs.msg import Clock

    pub = probe.create_publisher(Clock, "/clock", 10)

    def publish(sec, nanosec=0):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = sec, nanosec
        pub.publish(msg)

    return publish


def latched_tf_static(probe, inbox):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage

    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.create_subscription(TFMessage, "/tf_static", inbox.callback("/tf_static"), qos)


def test_use_sim_time_stamps_tf_static_with_clock(start_node, probe, executor):
    node = start_node("-p", "use_sim_time:=true")
    assert wait_in_graph(executor, probe)
    inbox = Inbox()
    latched_tf_static(probe, inbox)
    # no /clock yet: nothing stamped at time zero
    spin_until(executor, lambda: inbox["/tf_static"], 1.5)
    assert not inbox["/tf_static"], [stamp_of(m) for m in inbox["/tf_static"]]
    publish = clock_publisher(probe)
    assert spin_until(executor, lambda: inbox["/tf_static"], TIMEOUT, every=lambda: publish(4242, 500), every_period=0.1)
    static = inbox["/tf_static"][0]
    assert {(t.header.stamp.sec, t.header.stamp.nanosec) for t in static.transforms} == {(4242, 500)}
    assert "use_sim_time: stamping with /clock" in node.log()
    # the outputs keep the JointState's stamp
    from geometry_msgs.msg import PointStamped
    probe.create_subscription(PointStamped, "/com", inbox.callback("/com"), 10)
    pub = js_publisher(probe)
    assert publish_until(executor, pub, joint_state(Q, QD, (4243, 0)), lambda: inbox.with_stamp("/com", (4243, 0)))


def test_without_use_sim_time_clock_is_ignored(start_node, probe, executor):
    publish = clock_publisher(probe)
    inbox = Inbox()
    latched_tf_static(probe, inbox)
    t0 = time.time()
    start_node()
    assert spin_until(executor, lambda: inbox["/tf_static"], TIMEOUT, every=lambda: publish(7, 0), every_period=0.1)
    t = inbox["/tf_static"][0].transforms[0].header.stamp
    assert abs(t.sec + 1e-9 * t.nanosec - t0) < 30, (t.sec, t0)


def test_demo_gait_with_use_sim_time_stamps_and_walks_on_clock(probe, executor, tmp_path):
    from sensor_msgs.msg import JointState

    require_loopback_netns()
    inbox = Inbox()
    probe.create_subscription(JointState, "/joint_states", inbox.callback("js"), 100)
    log = open(tmp_path / "demo.log", "w", encoding="utf-8")
    demo = subprocess.Popen([str(DEMO_BIN), "--ros-args", "-p", "use_sim_time:=true", "-p", "rate:=50"],
                            stdout=log, stderr=subprocess.STDOUT)
    try:
        spin_until(executor, lambda: inbox["js"], 1.5)
        assert not inbox["js"], "published before the first /clock"
        publish = clock_publisher(probe)
        # simulated time 100 s, then 100.6 s: the gait's phase follows it
        assert spin_until(executor, lambda: len(inbox["js"]) >= 5, TIMEOUT, every=lambda: publish(100, 0),
                          every_period=0.05)
        first = inbox["js"][-1]
        assert stamp_of(first) == (100, 0)
        n = len(inbox["js"])
        assert spin_until(executor, lambda: any(stamp_of(m) == (100, 600_000_000) for m in inbox["js"][n:]),
                          TIMEOUT, every=lambda: publish(100, 600_000_000), every_period=0.05)
        later = next(m for m in inbox["js"][n:] if stamp_of(m) == (100, 600_000_000))
    finally:
        demo.send_signal(signal.SIGINT)
        demo.wait(10)
        log.close()
    assert demo.returncode == 0, (tmp_path / "demo.log").read_text()
    # phase 0 at the first /clock, 0.6 s of gait at the second: positions differ, and the
    # positions at phase 0 are those of every sample stamped at the first clock value
    assert not np.allclose(first.position, later.position, rtol=0, atol=1e-6)
    at_first = [m.position for m in inbox["js"] if stamp_of(m) == (100, 0)]
    assert all(np.allclose(p, at_first[0], rtol=0, atol=0) for p in at_first)


# --------------------------------------------------------------------------------------
# ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST with a second interface
# --------------------------------------------------------------------------------------

# Inside a namespace nested in the test's: lo plus a veth pair whose both ends stay in it
# (nothing leaves the machine), with multicast routed to one end. A node that uses that
# interface sends its SPDP announcements out of it (its counters show them); a node kept
# on 127.0.0.1 sends none.
_NESTED = r"""
set -euo pipefail
ip link set lo up
ip link set lo multicast on
ip link add biped0 type veth peer name biped1
# no IPv6: the kernel's own router solicitations and MLD reports would count too
sysctl -qw net.ipv6.conf.all.disable_ipv6=1
ip addr add 10.77.0.1/24 dev biped0
ip link set biped0 multicast on
ip link set biped1 up
ip link set biped0 up
ip route add 224.0.0.0/4 dev biped0
tx() { ip -s -j link show biped0; }
sleep 0.5
before=$(tx)
"$NODE" &
node=$!
sleep 3
after=$(tx)
kill -TERM $node
wait $node
printf '%s\n%s\n' "$before" "$after"
"""


def tx_packets_of_a_second_interface(env: dict[str, str]) -> int:
    """Packets sent out of the second interface while a node ran for 3 s."""
    require_loopback_netns()
    full = dict(os.environ, NODE=str(node_binary()), **env)
    done = subprocess.run(["unshare", "-n", "bash", "-c", _NESTED], capture_output=True, text=True, timeout=60,
                          env=full)
    assert done.returncode == 0, done.stdout + done.stderr
    before, after = (json.loads(line)[0]["stats64"]["tx"]["packets"] for line in done.stdout.strip().splitlines()[-2:])
    return after - before


def test_localhost_range_keeps_rustdds_off_other_interfaces():
    # the check can fail: by default the node announces itself on the second interface
    assert tx_packets_of_a_second_interface({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}) > 0
    assert tx_packets_of_a_second_interface({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}) == 0
