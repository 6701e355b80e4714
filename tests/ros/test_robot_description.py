"""The robot from the graph (`description_source:=topic`), on real rclpy: the URDF a
transient-local `robot_description` publisher latched before the node started, or sends
after; a new URDF mid-run (Bolt, then the 29-joint humanoid) rebuilds the robot; a bad
one is refused by name and the running robot kept. Expected values are Pinocchio's
(tests/data/gold/urdf/gold.json), never the node's own.

    cargo build --release --bin biped_dynamics_node
    bash tests/ros/netns.sh python -m pytest -q -c tests/ros/pytest.ini tests/ros/test_robot_description.py
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import spin_until
from node_harness import Inbox, run_node_to_exit
from test_any_robot import GOLD, GOLD_DIR, check_case, joint_state, read_link_names, subscribe
from test_node import TIMEOUT, js_publisher, publish_until

TOPIC = "/robot_description"


def latched_qos():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def description_publisher(probe, topic=TOPIC):
    """robot_state_publisher's robot_description writer: reliable, transient local, depth 1."""
    from std_msgs.msg import String

    return probe.create_publisher(String, topic, latched_qos())


def send(pub, text):
    from std_msgs.msg import String

    pub.publish(String(data=text))


def urdf_of(robot):
    return (GOLD_DIR / GOLD[robot]["file"]).read_text()


def wait_log(executor, node, needle, count=1):
    """Spins until the node's log holds `needle` `count` times; returns those lines."""
    assert spin_until(executor, lambda: node.log().count(needle) >= count or not node.running(), TIMEOUT), node.log()
    lines = [line for line in node.log().splitlines() if needle in line]
    assert len(lines) >= count, node.log()
    return lines


def serves(executor, probe, node, robot, stamp0):
    """The node answers every gold case of `robot` on com, link_poses and TF (the
    /tf_static it latched now is this robot's) with Pinocchio's values."""
    inbox = Inbox()
    subscribe(probe, inbox)
    pub = js_publisher(probe)
    link_names = read_link_names(executor, probe)
    assert link_names == list(GOLD[robot]["cases"][0]["links"]) or set(link_names) == set(GOLD[robot]["cases"][0]["links"])
    for k, case in enumerate(GOLD[robot]["cases"]):
        stamp = (stamp0 + k, 7)
        msg = joint_state(case["q"], case["qd"], stamp)
        assert publish_until(executor, pub, msg, lambda: all(
            inbox.with_stamp(t, stamp) for t in ("/link_poses", "/com", "/tf")) and inbox["/tf_static"]), node.log()
        check_case(inbox, robot, case, stamp, link_names)
    probe.destroy_publisher(pub)
    return link_names


def test_a_urdf_latched_before_the_node_starts_it(start_node, probe, executor):
    """robot_state_publisher latched the URDF before the node started: the node takes it,
    serves that robot, and does not publish robot_description itself."""
    desc = description_publisher(probe)
    send(desc, urdf_of("bolt"))
    node = start_node("-p", "description_source:=topic")
    (started,) = wait_log(executor, node, "started ")
    assert "robot 'bolt' from topic /robot_description (URDF)" in started, started
    assert "URDF off (publish_robot_description false)" in node.log(), node.log()
    serves(executor, probe, node, "bolt", 40)
    # one writer on robot_description: ours; the node only reads it
    assert probe.count_publishers(TOPIC) == 1
    def readers_now():
        return [i for i in probe.get_subscriptions_info_by_topic(TOPIC) if i.node_name == "biped_dynamics_node"]

    # The graph (the node's ros_discovery_info) may come after the data has flowed.
    spin_until(executor, lambda: len(readers_now()) == 1, TIMEOUT)
    readers = readers_now()
    assert len(readers) == 1, readers
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    assert readers[0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert readers[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert node.running(), node.log()


def test_the_node_waits_then_rebuilds_on_a_new_urdf_and_refuses_bad_ones(start_node, probe, executor):
    """Started first, the node waits (its parameter services answer); a broken URDF before
    the first good one is refused; Bolt starts it; a broken and an empty one are refused
    and Bolt keeps being served; the humanoid rebuilds it, which is then served."""
    node = start_node("-p", "description_source:=topic", "-p", "publish_robot_description:=true")
    wait_log(executor, node, "waiting for the robot's URDF on /robot_description")
    assert "publish_robot_description true is ignored with description_source topic" in node.log(), node.log()
    assert read_link_names(executor, probe) == []  # no robot yet, but the node answers
    desc = description_publisher(probe)
    send(desc, "<robot name='broken'><link name='a'/>")
    (refused,) = wait_log(executor, node, "refused the URDF on /robot_description")
    assert "robot from topic /robot_description:" in refused and "still waiting for one" in refused, refused
    assert "started " not in node.log()

    send(desc, urdf_of("bolt"))
    (started,) = wait_log(executor, node, "started ")
    assert "robot 'bolt' from topic /robot_description" in started, started
    serves(executor, probe, node, "bolt", 50)

    # bad ones: refused by name, Bolt kept
    for k, (text, why) in enumerate([("<robot name='broken'><link name='a'/>", "robot from topic /robot_description:"),
                                     ("", "the URDF is empty")]):
        send(desc, text)
        lines = wait_log(executor, node, "refused the URDF on /robot_description", count=2 + k)
        assert why in lines[-1] and "still serving robot 'bolt'" in lines[-1], lines[-1]
    serves(executor, probe, node, "bolt", 60)

    # the humanoid: rebuilt, its joints and links named, then served; RViz is told to
    # forget Bolt's markers first (visualization_msgs DELETEALL = 3)
    from visualization_msgs.msg import MarkerArray

    markers = Inbox()
    probe.create_subscription(MarkerArray, "/markers", markers.callback("/markers"), 50)
    # the node writes an output only while a subscriber is matched: give its graph
    # refresh (on discovery, and every second) time to see this one
    spin_until(executor, lambda: False, 1.2)
    send(desc, urdf_of("simple_humanoid_classical"))
    (rebuilt,) = wait_log(executor, node, "rebuilt the robot from a new URDF on /robot_description")
    humanoid, bolt = GOLD["simple_humanoid_classical"], GOLD["bolt"]
    assert "robot 'bolt' -> 'simple_humanoid_classical'" in rebuilt, rebuilt
    assert f"{len(humanoid['joints'])} joints (was {len(bolt['joints'])}; +{len(humanoid['joints'])} [" in rebuilt, rebuilt
    assert all(j in rebuilt for j in bolt["joints"]), rebuilt  # every removed joint by name
    assert spin_until(executor, lambda: any(len(m.markers) == 1 and m.markers[0].action == 3
                                            for m in markers["/markers"]), TIMEOUT), node.log()
    (clear,) = [m for m in markers["/markers"] if len(m.markers) == 1]
    assert clear.markers[0].header.frame_id == GOLD["bolt"]["root"]
    links = serves(executor, probe, node, "simple_humanoid_classical", 70)
    assert len(links) == len(humanoid["cases"][0]["links"])

    # the same URDF again changes nothing
    send(desc, urdf_of("simple_humanoid_classical"))
    wait_log(executor, node, "is the one served (robot 'simple_humanoid_classical'): nothing to rebuild")
    assert node.log().count("rebuilt the robot") == 1
    assert node.running(), node.log()


@pytest.mark.parametrize("args, needle", [
    (["-p", "description_source:=topic", "-p", "config_file:=x.urdf"],
     "parameter 'description_source' is 'topic' but 'config_file' is set too"),
    (["-p", "description_source:=graph"], "parameter 'description_source': expected auto or topic, got 'graph'"),
])
def test_bad_description_source_is_one_line_and_exit_2(args, needle):
    code, out = run_node_to_exit(["--ros-args", *args])
    assert code == 2, out
    errors = [line for line in out.splitlines() if line.startswith(("[FATAL]", "[ERROR]"))]
    assert len(errors) == 1 and needle in errors[0], out
    assert "panicked" not in out, out


def test_auto_keeps_its_own_robot_and_does_not_listen(start_node, probe, executor):
    """description_source auto (the default), nothing given: the thesis robot, published by
    the node; a URDF another node latched on robot_description is not read."""
    from std_msgs.msg import String

    desc = description_publisher(probe)
    send(desc, urdf_of("bolt"))
    node = start_node()
    (started,) = wait_log(executor, node, "started ")
    assert "robot 'thesis_biped'" in started and "from topic" not in started, started
    got = []
    probe.create_subscription(String, TOPIC, got.append, latched_qos())
    # two writers latch there: ours (Bolt) and the node's own (the thesis robot)
    assert spin_until(executor, lambda: any('<robot name="thesis_biped"' in m.data for m in got), TIMEOUT)
    readers = [i for i in probe.get_subscriptions_info_by_topic(TOPIC) if i.node_name == "biped_dynamics_node"]
    assert readers == [], readers
    spin_until(executor, lambda: False, 0.5)
    assert "rebuilt" not in node.log() and "refused the URDF" not in node.log(), node.log()


def test_a_signal_while_waiting_stops_cleanly(start_node, executor):
    import signal

    node = start_node("-p", "description_source:=topic")
    wait_log(executor, node, "waiting for the robot's URDF")
    code, _ = node.stop(signal.SIGINT)
    assert code == 0, node.log()
    assert "received SIGINT while waiting for the URDF on /robot_description: shutting down" in node.log(), node.log()


def test_a_urdf_over_the_size_limit_is_refused_and_bolt_kept(start_node, probe, executor):
    """16 MiB is the limit of config_file and the robot_description parameter: a larger URDF
    on the topic is refused by its size, and Bolt keeps being served."""
    desc = description_publisher(probe)
    send(desc, urdf_of("bolt"))
    node = start_node("-p", "description_source:=topic")
    wait_log(executor, node, "started ")
    big = urdf_of("bolt").replace("</robot>", "<!--" + "x" * (16 * 1024 * 1024) + "--></robot>")
    send(desc, big)
    (refused,) = wait_log(executor, node, "refused the URDF on /robot_description")
    assert f"the URDF is {len(big)} bytes, more than the maximum of 16777216 bytes" in refused, refused
    assert "still serving robot 'bolt'" in refused, refused
    serves(executor, probe, node, "bolt", 90)


def test_launch_beside_robot_state_publisher_reads_its_urdf(tmp_path, probe, executor):
    """The launch file's tf_owner:=robot_state_publisher description_source:=topic: the node
    takes the URDF latched on <namespace>/robot_description, publishes neither TF nor it."""
    from test_ros2_tools import Launch

    desc = description_publisher(probe, "/biped/robot_description")
    send(desc, urdf_of("bolt"))
    run = Launch(tmp_path, "tf_owner:=robot_state_publisher", "description_source:=topic")
    try:
        assert run.wait_for(lambda t: "started /biped/biped_dynamics_node" in t or "FATAL" in t), run.text()[-3000:]
        assert "robot 'bolt' from topic /biped/robot_description (URDF)" in run.text(), run.text()[-3000:]
        for topic in ("/tf", "/tf_static", "/biped/robot_description"):
            assert not [i for i in probe.get_publishers_info_by_topic(topic) if i.node_name == "biped_dynamics_node"], topic
    finally:
        assert run.stop() == 0, run.text()[-3000:]


def test_a_rebuild_during_a_stream_serves_each_joint_state_with_one_robot(start_node, probe, executor):
    """JointStates of Bolt at ~200 Hz while the humanoid's URDF arrives: every com the node
    publishes is Pinocchio's for one robot — Bolt's up to the rebuild, then (Bolt's being
    dropped, naming the joints the humanoid misses) the humanoid's; none is a mix."""
    from geometry_msgs.msg import PointStamped

    desc = description_publisher(probe)
    send(desc, urdf_of("bolt"))
    node = start_node("-p", "description_source:=topic")
    wait_log(executor, node, "started ")
    com = Inbox()
    probe.create_subscription(PointStamped, "/com", com.callback("/com"), 1000)
    pub = js_publisher(probe)
    bolt, humanoid = GOLD["bolt"]["cases"][0], GOLD["simple_humanoid_classical"]["cases"][0]
    assert publish_until(executor, pub, joint_state(bolt["q"], bolt["qd"], (100, 0)), lambda: com["/com"]), node.log()
    sec = 101
    for k in range(300):
        if k == 100:
            send(desc, urdf_of("simple_humanoid_classical"))
        case = bolt if k < 200 else humanoid
        pub.publish(joint_state(case["q"], case["qd"], (sec, 0)))
        sec += 1
        executor.spin_once(timeout_sec=0.005)
    assert spin_until(executor, lambda: any(m.header.stamp.sec >= 300 for m in com["/com"]), TIMEOUT), node.log()
    rebuilt = node.log().find("rebuilt the robot")
    assert rebuilt > 0, node.log()
    served = {}
    for m in com["/com"]:
        got = np.array([m.point.x, m.point.y, m.point.z])
        robot = "bolt" if np.allclose(got, bolt["com"], atol=1e-9) else (
            "humanoid" if np.allclose(got, humanoid["com"], atol=1e-9) else None)
        assert robot is not None, (m.header.stamp.sec, got)
        served[m.header.stamp.sec] = robot
    # Bolt's before, the humanoid's after, in stamp order: one switch
    order = [served[s] for s in sorted(served)]
    switch = order.index("humanoid")
    assert set(order[:switch]) == {"bolt"} and set(order[switch:]) == {"humanoid"}, order
    assert all(s >= 301 for s, r in served.items() if r == "humanoid")
    assert "dropped a JointState on /joint_states" in node.log()[rebuilt:], node.log()
    assert node.running(), node.log()
