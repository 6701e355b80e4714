"""`biped bag` on rosbag2 MCAP recordings written by Python's mcap + mcap-ros2-support: the
outputs, read back with the same library, against the numpy model (reference_model.py),
Pinocchio's Bolt references (tests/data/gold/urdf/gold.json) and the running node fed the
same messages; bad files refused in one line with nothing written; the SVG picture parsed
and its series checked against the data they draw.

The recordings' schemas are composed here from the ROS venv's own .msg files (as rosbag2
does), independently of the ones `biped bag` carries.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import reference_model as ref
import test_feet
import test_support
from conftest import REPO, spin_until

ROBOT = ref.Robot()
GOLD_DIR = REPO / "tests" / "data" / "gold" / "urdf"
GOLD = json.loads((GOLD_DIR / "gold.json").read_text())
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
              "int64", "uint64", "string", "wstring"}
SVG = "{http://www.w3.org/2000/svg}"


def cli() -> Path:
    path = Path(os.environ.get("BIPED_CLI_BIN") or REPO / "target" / "release" / "biped")
    if not path.is_file():
        pytest.fail(f"{path} not found: cargo build --release --bin biped", pytrace=False)
    return path


def msg_text(name: str) -> str:
    pkg, ty = name.split("/")
    return (Path(os.environ["BIPED_ROS_VENV"]) / "share" / pkg / "msg" / f"{ty}.msg").read_text()


def msgdef(type_name: str) -> str:
    """The ros2msg schema of package/msg/Type as rosbag2 writes it (dependencies after `=` lines)."""
    root = type_name.replace("/msg/", "/")
    parts, seen, queue = [msg_text(root)], {root}, [root]
    while queue:
        name = queue.pop(0)
        pkg = name.split("/")[0]
        for line in msg_text(name).splitlines():
            tokens = line.split("#")[0].split()
            if len(tokens) < 2:
                continue
            ty = tokens[0].split("[")[0].split("<")[0]
            if ty in PRIMITIVES:
                continue
            dep = "std_msgs/Header" if ty == "Header" else (ty if "/" in ty else f"{pkg}/{ty}")
            if dep not in seen:
                seen.add(dep)
                queue.append(dep)
                parts.append("=" * 80 + f"\nMSG: {dep}\n" + msg_text(dep))
    return "\n".join(p.rstrip("\n") for p in parts) + "\n"


def stamp(t: float) -> dict:
    sec = math.floor(t)
    return {"sec": int(sec), "nanosec": int(round((t - sec) * 1e9))}


def joint_state(t: float, names, q, qd=None) -> dict:
    return {"header": {"stamp": stamp(t), "frame_id": ""}, "name": list(names), "position": [float(v) for v in q],
            "velocity": [] if qd is None else [float(v) for v in qd], "effort": []}


def imu_msg(t: float, quat) -> dict:
    zero = {"x": 0.0, "y": 0.0, "z": 0.0}
    return {"header": {"stamp": stamp(t), "frame_id": "imu"},
            "orientation": dict(zip("xyzw", map(float, quat))), "orientation_covariance": [0.0] * 9,
            "angular_velocity": zero, "angular_velocity_covariance": [-1.0] + [0.0] * 8,
            "linear_acceleration": zero, "linear_acceleration_covariance": [-1.0] + [0.0] * 8}


def write_bag(path: Path, records) -> None:
    """records: (topic, package/msg/Type, message dict, log time in s), in recording order."""
    from mcap_ros2.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        schemas = {}
        for k, (topic, ty, msg, t) in enumerate(records):
            if ty not in schemas:
                schemas[ty] = w.register_msgdef(ty, msgdef(ty))
            ns = int(round(t * 1e9))
            w.write_message(topic=topic, schema=schemas[ty], message=msg, log_time=ns, publish_time=ns, sequence=k)
        w.finish()


def read_bag(path: Path) -> dict[str, list]:
    """topic -> [(log time ns, schema name, decoded message)]"""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
            out.setdefault(channel.topic, []).append((message.log_time, schema.name, decoded))
    return out


def run_bag(*args, check=True) -> subprocess.CompletedProcess:
    res = subprocess.run([str(cli()), "bag", *map(str, args)], capture_output=True, text=True, timeout=300)
    if check:
        assert res.returncode == 0, f"biped bag {args}: exit {res.returncode}\n{res.stdout}\n{res.stderr}"
    return res


def xyz(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def by_stamp(msgs) -> dict:
    return {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, _, m in msgs}


def key(t: float):
    s = stamp(t)
    return (s["sec"], s["nanosec"])


# --------------------------------------------------------------------------------------
# the thesis robot, against the numpy model
# --------------------------------------------------------------------------------------

def thesis_run(n=40, seed=3):
    """A walk-like run: n JointStates 10 ms apart, velocities in all but the last three."""
    rng = np.random.default_rng(seed)
    base = np.array([0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2])
    runs = []
    for k in range(n):
        q = base + 0.3 * np.sin(0.4 * k + np.arange(8)) + 0.01 * rng.standard_normal(8)
        qd = 0.3 * 0.4 / 0.01 * np.cos(0.4 * k + np.arange(8))  # d q / d t of the sine
        runs.append((100.0 + 0.01 * k, q, None if k >= n - 3 else qd))
    return runs


@pytest.fixture(scope="module")
def thesis_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp("thesis_bag")
    run = thesis_run()
    records = [("/joint_states", "sensor_msgs/msg/JointState", joint_state(t, ref.JOINT_NAMES, q, qd), t + 0.5)
               for t, q, qd in run]
    # a topic the node does not use is left alone
    records.insert(5, ("/chatter", "std_msgs/msg/String", {"data": "hello"}, 100.02))
    write_bag(d / "in.mcap", records)
    res = run_bag(d / "in.mcap", "-o", d / "out.mcap", "--plot", d / "run.svg")
    return d, run, json.loads(res.stdout), read_bag(d / "out.mcap")


def test_thesis_outputs_equal_the_reference_model(thesis_bag):
    _, run, summary, out = thesis_bag
    assert summary["joint_states"]["processed"] == len(run) and summary["joint_states"]["dropped"] == 0, summary
    assert summary["robot_from"] == "the embedded thesis robot", summary
    com, vel, pivot, coords = (by_stamp(out[t]) for t in ("/com", "/com_velocity", "/pendulum/pivot",
                                                          "/pendulum/coordinates"))
    rates, capture = by_stamp(out["/pendulum/rates"]), by_stamp(out["/capture_point"])
    for t, q, qd in run:
        k = key(t)
        np.testing.assert_allclose(xyz(com[k].point), ref.com(ROBOT, q), atol=1e-12)
        assert com[k].header.frame_id == "pelvis"
        st = ref.pendulum_state(ROBOT, q)
        np.testing.assert_allclose(xyz(pivot[k].point), st["pivot"], atol=1e-12)
        c = coords[k].vector
        np.testing.assert_allclose([c.x, c.y, c.z], st["coords"][2:], atol=1e-12)
        if qd is None:
            continue
        v = ref.com_jacobian(ROBOT, q) @ qd
        np.testing.assert_allclose(xyz(vel[k].vector), v, atol=1e-10)
        r = ref.pendulum_rates(ROBOT, q, qd)
        np.testing.assert_allclose(xyz(rates[k].vector), r[2:], atol=1e-9)
        # ξ = c + ċ/ω on the pivot's plane, ω = √(g/h)
        h = st["com"][2] - st["pivot"][2]
        xi = st["com"][:2] + v[:2] / math.sqrt(ROBOT.gravity / h)
        np.testing.assert_allclose(xyz(capture[k].point)[:2], xi, atol=1e-10)
    # without velocities the rates are differenced from the previous sample (the node's rule)
    (t1, q1, _), (t2, q2, _) = run[-2], run[-1]
    fd = (ref.com(ROBOT, q2) - ref.com(ROBOT, q1)) / (t2 - t1)
    np.testing.assert_allclose(xyz(vel[key(t2)].vector), fd, atol=1e-9)


def test_thesis_output_topics_types_and_times(thesis_bag):
    _, run, summary, out = thesis_bag
    types = {topic: msgs[0][1] for topic, msgs in out.items()}
    assert types == {
        "/link_poses": "geometry_msgs/msg/PoseArray", "/com": "geometry_msgs/msg/PointStamped",
        "/com_velocity": "geometry_msgs/msg/Vector3Stamped", "/pendulum/pivot": "geometry_msgs/msg/PointStamped",
        "/pendulum/coordinates": "geometry_msgs/msg/Vector3Stamped",
        "/pendulum/rates": "geometry_msgs/msg/Vector3Stamped", "/capture_point": "geometry_msgs/msg/PointStamped",
        "/centroidal_momentum": "biped_dynamics_interfaces/msg/CentroidalMomentum",
        "/contacts": "biped_dynamics_interfaces/msg/Contacts", "/zmp": "geometry_msgs/msg/PointStamped",
        "/support_polygon": "geometry_msgs/msg/PolygonStamped",
        "/balance_margins": "biped_dynamics_interfaces/msg/BalanceMargins",
        "/markers": "visualization_msgs/msg/MarkerArray", "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage", "/robot_description": "std_msgs/msg/String",
    }, types
    n = len(run)
    counts = {t: len(m) for t, m in out.items()}
    # velocities from the first JointState on: every output each time, except the pendulum's
    # rates of a JointState without velocities whose stance foot is not the previous one's
    # (no difference across a change of pivot)
    stance = [ref.pendulum_state(ROBOT, q)["stance"] for _, q, _ in run]
    no_rates = sum(1 for k, (_, _, qd) in enumerate(run) if qd is None and stance[k] != stance[k - 1])
    assert no_rates == 1  # the run is made so that the case is there
    # the model's ZMP from the second JointState on (the joint accelerations are the
    # velocities' difference with the previous sample), where the ground carries weight:
    # m (c̈_z + g) > 0, c̈ along q + q̇ t + q̈ t²/2 by central differences
    with_zmp, qd_prev = [], None
    for k, (t, q, qd) in enumerate(run):
        qd = qd if qd is not None else (q - run[k - 1][1]) / (t - run[k - 1][0])
        if qd_prev is not None:
            qdd, h = (qd - qd_prev) / (t - run[k - 1][0]), 1e-3
            c = [ref.com(ROBOT, q + qd * d + qdd * d * d / 2) for d in (-h, 0.0, h)]
            cdd_z = (c[0][2] - 2 * c[1][2] + c[2][2]) / h**2
            assert abs(cdd_z + ROBOT.gravity) > 0.01 * ROBOT.gravity  # not a borderline case
            if cdd_z + ROBOT.gravity > 0:
                with_zmp.append(key(t))
        qd_prev = qd
    assert 0 < len(with_zmp) < n - 1  # the run has both
    assert sorted(by_stamp(out["/zmp"])) == with_zmp
    assert counts == {**{t: n for t in types}, "/tf_static": 1, "/robot_description": 1,
                      "/pendulum/rates": n - no_rates, "/zmp": len(with_zmp)}, counts
    assert summary["topics"] == counts, summary
    # each output at its input's log time
    want = [int(round((t + 0.5) * 1e9)) for t, _, _ in run]
    assert [lt for lt, _, _ in out["/com"]] == want
    assert out["/tf_static"][0][0] == want[0]
    assert "<robot" in out["/robot_description"][0][2].data
    assert len(out["/link_poses"][0][2].poses) == 7
    assert {t.child_frame_id for t in out["/tf_static"][0][2].transforms} == {
        "right_toe", "right_sole", "left_toe", "left_sole"}


def series_points(root, sid):
    el = root.find(f".//*[@id='series-{sid}']")
    assert el is not None, f"no series {sid}"
    if el.tag == SVG + "g":
        return el, np.array([[float(c.get("cx")), float(c.get("cy"))] for c in el])
    return el, np.array([[float(v) for v in p.split(",")] for p in el.get("points").split()])


def affine_residual(data, pixels) -> float:
    """Largest distance (px) of pixels from the best affine map of the data."""
    a = np.column_stack([data, np.ones(len(data))])
    coef, *_ = np.linalg.lstsq(a, pixels, rcond=None)
    return float(np.max(np.abs(a @ coef - pixels)))


def test_the_plot_is_an_svg_of_the_series(thesis_bag):
    d, run, _, out = thesis_bag
    root = ET.parse(d / "run.svg").getroot()
    assert root.tag == SVG + "svg" and float(root.get("width")) > 0
    coms = np.array([xyz(m.point) for _, _, m in out["/com"]])
    caps = np.array([xyz(m.point) for _, _, m in out["/capture_point"]])
    times = np.array([t for t, _, _ in run]) - run[0][0]
    for sid, x, y in [("com-x", times, coms[:, 0]), ("com-y", times, coms[:, 1]), ("com-z", times, coms[:, 2]),
                      ("capture-point-x", times, caps[:, 0]), ("capture-point-y", times, caps[:, 1]),
                      ("com-ground", coms[:, 0], coms[:, 1]), ("capture-point-ground", caps[:, 0], caps[:, 1])]:
        el, px = series_points(root, sid)
        assert len(px) == len(x), sid
        # the picture's x and y are affine in the data, y pointing up
        assert affine_residual(x, px[:, 0]) < 0.02 and affine_residual(y, px[:, 1]) < 0.02, sid
        if np.ptp(y) > 1e-6:
            slope = np.polyfit(y, px[:, 1], 1)[0]
            assert slope < 0, sid
        assert el.get("data-label"), sid
    # the ground plane has one scale for both axes
    _, g = series_points(root, "com-ground")
    sx = np.polyfit(coms[:, 0], g[:, 0], 1)[0]
    sy = -np.polyfit(coms[:, 1], g[:, 1], 1)[0]
    assert sx == pytest.approx(sy, rel=1e-3)
    _, piv = series_points(root, "pivot-ground")
    assert len(piv) == len(run)


# --------------------------------------------------------------------------------------
# Bolt from the recorded robot_description, against Pinocchio
# --------------------------------------------------------------------------------------

def test_bolt_from_the_recorded_robot_description_equals_pinocchio(tmp_path):
    gold = GOLD["bolt"]
    urdf = (GOLD_DIR / gold["file"]).read_text()
    records = [("/robot_description", "std_msgs/msg/String", {"data": urdf}, 1.0)]
    for k, case in enumerate(gold["cases"]):
        names = list(reversed(gold["joints"]))
        records.append(("/joint_states", "sensor_msgs/msg/JointState",
                        joint_state(10 + k, names, [case["q"][n] for n in names], [case["qd"][n] for n in names]),
                        2.0 + k))
    write_bag(tmp_path / "bolt.mcap", records)
    res = run_bag(tmp_path / "bolt.mcap", "-o", tmp_path / "out.mcap")
    summary = json.loads(res.stdout)
    assert summary["robot_from"] == "the recorded robot_description" and "'bolt'" in summary["robot"], summary
    out = read_bag(tmp_path / "out.mcap")
    # no feet named: no pendulum topics, as the node
    assert not {"/pendulum/pivot", "/capture_point"} & set(out), sorted(out)
    links = [line.split('"')[1] for line in urdf.splitlines() if line.strip().startswith("<link name=")]
    com, poses = by_stamp(out["/com"]), by_stamp(out["/link_poses"])
    for k, case in enumerate(gold["cases"]):
        s = (10 + k, 0)
        np.testing.assert_allclose(xyz(com[s].point), case["com"], atol=1e-9)
        assert com[s].header.frame_id == gold["root"]
        for name, pose in zip(links, poses[s].poses):
            np.testing.assert_allclose(xyz(pose.position), case["links"][name]["position"], atol=1e-9)
            o = pose.orientation
            q, g = np.array([o.x, o.y, o.z, o.w]), np.array(case["links"][name]["orientation"])
            assert min(np.abs(q - g).max(), np.abs(q + g).max()) < 1e-9, name
    assert out["/robot_description"][0][2].data == urdf


def test_a_new_recorded_urdf_rebuilds_the_robot_between_joint_states(tmp_path):
    """Bolt, then a broken URDF (refused by name, Bolt kept), then the humanoid: each
    JointState is computed with the robot recorded before it, against Pinocchio's CoMs."""
    bolt, humanoid = GOLD["bolt"], json.loads((GOLD_DIR / "gold2.json").read_text())["simple_humanoid_classical"]
    records = [("/robot_description", "std_msgs/msg/String", {"data": (GOLD_DIR / bolt["file"]).read_text()}, 1.0)]
    t = 2.0
    for case in bolt["cases"]:
        records.append(("/joint_states", "sensor_msgs/msg/JointState",
                        joint_state(t, list(case["q"]), list(case["q"].values()), list(case["qd"].values())), t))
        t += 1.0
    # the same URDF again changes nothing; a broken one is refused
    records.append(("/robot_description", "std_msgs/msg/String", records[0][2], t - 0.5))
    records.append(("/robot_description", "std_msgs/msg/String", {"data": "<robot name='broken'><link"}, t - 0.4))
    records.append(("/joint_states", "sensor_msgs/msg/JointState", records[1][2] | {"header": {"stamp": stamp(t), "frame_id": ""}}, t))
    t += 1.0
    records.append(("/robot_description", "std_msgs/msg/String",
                    {"data": (GOLD_DIR / humanoid["file"]).read_text()}, t - 0.5))
    for case in humanoid["cases"]:
        records.append(("/joint_states", "sensor_msgs/msg/JointState",
                        joint_state(t, list(case["q"]), list(case["q"].values()), list(case["qd"].values())), t))
        t += 1.0
    write_bag(tmp_path / "in.mcap", records)
    res = run_bag(tmp_path / "in.mcap", "-o", tmp_path / "out.mcap")
    summary = json.loads(res.stdout)
    d = summary["robot_description"]
    assert d["messages"] == 4 and d["rebuilds"] == 1 and d["refused"] == 1, summary
    assert "still serving robot 'bolt'" in d["reasons"]["refused"]["first"], summary
    assert summary["joint_states"]["processed"] == len(bolt["cases"]) + 1 + len(humanoid["cases"]), summary
    out = read_bag(tmp_path / "out.mcap")
    com = by_stamp(out["/com"])
    n = len(bolt["cases"])
    for k, case in enumerate(bolt["cases"] + [bolt["cases"][0]]):
        np.testing.assert_allclose(xyz(com[(2 + k, 0)].point), case["com"], atol=1e-9)
    for k, case in enumerate(humanoid["cases"]):
        np.testing.assert_allclose(xyz(com[(3 + n + k, 0)].point), case["com"], atol=1e-9)
    # the new robot's URDF and fixed frames, and the old one's markers cleared
    descriptions = [m.data for _, _, m in out["/robot_description"]]
    assert len(descriptions) == 2 and "simple_humanoid" in descriptions[1] and "bolt" in descriptions[0]
    assert len(out["/tf_static"]) == 2
    clear = [m for _, _, m in out["/markers"] if len(m.markers) == 1 and m.markers[0].action == 3]
    assert len(clear) == 1 and clear[0].markers[0].header.frame_id == bolt["root"]


# --------------------------------------------------------------------------------------
# the same messages through the running node
# --------------------------------------------------------------------------------------

def out_types():
    from biped_dynamics_interfaces.msg import BalanceMargins, Contacts
    from geometry_msgs.msg import PointStamped, PolygonStamped, Vector3Stamped
    from sensor_msgs.msg import JointState

    points = ["/com", "/capture_point", "/pendulum/pivot", "/left_foot/cop", "/right_foot/cop", "/zmp"]
    return {**{t: PointStamped for t in points}, "/com_velocity": Vector3Stamped, "/pendulum/coordinates": Vector3Stamped,
            "/contacts": Contacts, "/support_polygon": PolygonStamped, "/balance_margins": BalanceMargins,
            "/standing_torques": JointState}


def live_outputs(start_node, probe, executor, ros_args, records, topics):
    """Publishes the records' Imu, WrenchStamped and JointState messages to a running node
    one by one in log-time order (as the node would have received them), waiting for its
    answer on `com` after each JointState; returns topic -> {stamp: message}."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosidl_runtime_py.set_message import set_message_fields
    from sensor_msgs.msg import Imu, JointState

    node = start_node(*ros_args)
    got = {t: {} for t in {"/com", *topics}}
    types = out_types()
    for t in got:
        probe.create_subscription(types[t], t, lambda m, t=t: got[t].__setitem__(
            (m.header.stamp.sec, m.header.stamp.nanosec), m), 100)
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    in_types = {"sensor_msgs/msg/JointState": JointState, "sensor_msgs/msg/Imu": Imu,
                "geometry_msgs/msg/WrenchStamped": WrenchStamped}
    pubs = {topic: probe.create_publisher(in_types[ty], topic, reliable) for topic, ty, _, _ in records}
    # until the node hears us and we hear it (then every JointState is delivered: reliable)
    assert spin_until(executor, lambda: all(p.get_subscription_count() > 0 for p in pubs.values()) and
                      all(probe.count_publishers(t) > 0 for t in got), 30), node.log()
    # The sensors' readers are best effort: until the node takes our wrenches (one with a
    # frame the robot does not have, refused without changing its state).
    for topic in [t for t in pubs if t.endswith("/wrench")]:
        w = WrenchStamped()
        w.header.frame_id = "warm_up"
        assert spin_until(executor, lambda: f"dropped a wrench on {topic}" in node.log(), 30,
                          every=lambda: pubs[topic].publish(w), every_period=0.1), node.log()
    spin_until(executor, lambda: False, 0.5)
    for topic, ty, msg, _ in sorted(records, key=lambda r: r[3]):
        m = in_types[ty]()
        set_message_fields(m, msg)
        if ty != "sensor_msgs/msg/JointState":
            pubs[topic].publish(m)
            spin_until(executor, lambda: False, 0.05)
            continue
        s = (m.header.stamp.sec, m.header.stamp.nanosec)
        pubs[topic].publish(m)
        assert spin_until(executor, lambda: s in got["/com"], 10), node.log()
    # the outputs published after com for the last one
    spin_until(executor, lambda: False, 1.0)
    return got


def fields(m) -> list:
    """The values of an output message (rclpy's or mcap_ros2's), for comparison."""
    if hasattr(m, "point"):
        return list(xyz(m.point))
    if hasattr(m, "vector"):
        return list(xyz(m.vector))
    if hasattr(m, "polygon"):
        return [v for p in m.polygon.points for v in (p.x, p.y, p.z)]
    if hasattr(m, "capture_point_margin"):
        return [m.capture_point_margin, m.zmp_margin]
    if hasattr(m, "left_in_contact"):
        return [m.left_in_contact, m.right_in_contact, m.left_normal_force, m.right_normal_force, m.source, m.zmp_source]
    return [*m.name, *m.position, *m.velocity, *m.effort]


def assert_same_as_live(out, live, topics):
    for topic in topics:
        bag = by_stamp(out.get(topic, []))
        assert set(bag) == set(live[topic]), (topic, sorted(set(bag) ^ set(live[topic])))
        for s, m in bag.items():
            n = live[topic][s]
            assert m.header.frame_id == n.header.frame_id, (topic, s)
            # the same engine on the same inputs: the same numbers, to the bit (NaN too)
            np.testing.assert_array_equal(np.array(fields(m), dtype=object).astype(str),
                                          np.array(fields(n), dtype=object).astype(str), err_msg=f"{topic} {s}")


def test_imu_bag_equals_the_running_node(tmp_path, start_node, probe, executor):
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    use_imu: true\n    footprint_heading: world\n")
    run = thesis_run(12, seed=5)
    records = []
    for k, (t, q, qd) in enumerate(run):
        yaw, pitch = 0.1 * k, 0.05 * math.sin(k)
        quat = [0.0, math.sin(pitch / 2), math.sin(yaw / 2), math.cos(pitch / 2) * math.cos(yaw / 2)]
        quat = np.array(quat) / np.linalg.norm(quat)
        records.append(("/imu", "sensor_msgs/msg/Imu", imu_msg(t - 0.001, quat), t + 0.4))
        records.append(("/joint_states", "sensor_msgs/msg/JointState", joint_state(t, ref.JOINT_NAMES, q, qd), t + 0.5))
    # a JointState before any Imu waits for one, as in the node
    records.insert(0, ("/joint_states", "sensor_msgs/msg/JointState",
                       joint_state(99.0, ref.JOINT_NAMES, run[0][1]), 99.0))
    write_bag(tmp_path / "imu.mcap", records)
    res = run_bag(tmp_path / "imu.mcap", "-o", tmp_path / "out.mcap", "--params", params)
    summary = json.loads(res.stdout)
    assert summary["joint_states"]["dropped"] == 1 and "NoImu" in summary["joint_states"]["reasons"], summary
    assert summary["imu"]["messages"] == len(run), summary
    out = read_bag(tmp_path / "out.mcap")
    # the model's ZMP, the contacts from the kinematics and the polygon too
    topics = ["/com", "/capture_point", "/com_velocity", "/pendulum/coordinates", "/contacts", "/zmp",
              "/support_polygon", "/balance_margins"]
    live = live_outputs(start_node, probe, executor, ["--params-file", str(params)], records[1:], topics)
    assert_same_as_live(out, live, topics)
    for topic in topics:
        assert out[topic] and all(m.header.frame_id == "base_footprint" for _, _, m in out[topic]), topic
    assert {m.source for _, _, m in out["/contacts"]} == {"kinematics"}


# --------------------------------------------------------------------------------------
# the feet's force/torque sensors: how the robot stands
# --------------------------------------------------------------------------------------

STANDING = ["/contacts", "/left_foot/cop", "/right_foot/cop", "/zmp", "/support_polygon", "/balance_margins",
            "/standing_torques", "/com", "/capture_point"]
# (left, right) normal force as fractions of the weight, per JointState; None: no wrench
# recorded (stale after foot_wrench_max_age), NaN: a wrench the node refuses
LOADS = [(0.6, 0.4), (0.6, 0.3), (0.7, 0.2), (0.8, 0.05), (0.7, 0.2), (0.6, 0.4), (math.nan, 0.4),
         None, None, None, None, None, (0.5, 0.5), (0.4, 0.6)]
SOLE = (0.1, 0.05, [0.01, 0.0, 0.0])  # length, width, offset in the foot frame


def wrench_dict(frame, force, torque, t):
    v = lambda a: dict(zip("xyz", map(float, a)))  # noqa: E731
    return {"header": {"stamp": stamp(t), "frame_id": frame}, "wrench": {"force": v(force), "torque": v(torque)}}


def standing_run(robot, names, pose_at, dt=0.01, t0=20.0):
    """JointStates of `names` at pose_at(k) -> (q, qd) every dt, each after both feet's
    wrenches (stamped and logged 3 ms before it) from LOADS; the last JointState's wrenches
    are written after it in the file (merged recordings are not in log-time order)."""
    records, readings = [], []
    for k, load in enumerate(LOADS):
        t = t0 + dt * k
        q, qd = pose_at(k)
        robot.set_pose(q)
        step = None
        if load is not None:
            step = {}
            for side, frac in zip(("left", "right"), load):
                f, tau = test_feet.sensor_reading(robot, side, frac * robot.weight, (0.02 * robot.weight, -0.01 * robot.weight),
                                        (0.01, -0.02, 0.003))
                step[side] = (f, tau)
                records.append((f"/{side}_foot/wrench", "geometry_msgs/msg/WrenchStamped",
                                wrench_dict(robot.sensors[("left", "right").index(side)], f, tau, t - 0.003), t - 0.003))
        readings.append(step)
        records.append(("/joint_states", "sensor_msgs/msg/JointState", joint_state(t, names, q, qd), t))
    records.append(records.pop(-3))
    records.append(records.pop(-3))
    return records, readings


def standing_params(path, *lines):
    path.write_text("/**:\n  ros__parameters:\n    foot_wrenches: true\n    publish_standing_torques: true\n"
                    "    foot_wrench_max_age: 0.05\n    contact_load_on: 0.3\n    contact_load_off: 0.1\n"
                    + "".join(f"    {line}\n" for line in lines))
    return path


def test_bolt_wrenches_bag_equals_the_running_node_and_numpy(tmp_path, start_node, probe, executor):
    """Bolt with both feet's sensors (in the lower legs): the contacts with hysteresis (the
    right foot's load crosses both thresholds), the CoPs and the ZMP against the closed form
    in numpy from the URDF's kinematics, the polygon of the soles in contact and its margins
    against a numpy hull; a refused wrench and stale ones; everything equal to the node's."""
    robot = test_feet.Robot("bolt")
    urdf_path = GOLD_DIR / "bolt.urdf"
    base = dict(robot.values)
    names = list(base)

    def pose_at(k):
        q = {n: v + 0.02 * math.sin(0.5 * k + j) for j, (n, v) in enumerate(base.items())}
        qd = {n: 0.02 * 0.5 / 0.01 * math.cos(0.5 * k + j) for j, n in enumerate(base)}
        return [q[n] for n in names], [qd[n] for n in names]

    def set_pose(q):
        robot.values = dict(zip(names, q))
        robot.poses = test_feet.urdf_poses(urdf_path, robot.values)
    robot.set_pose = set_pose
    records, readings = standing_run(robot, names, pose_at)
    length, width, offset = SOLE
    params = standing_params(tmp_path / "params.yaml", f"config_file: {urdf_path}", "left_foot_frame: FL_FOOT",
                             "right_foot_frame: FR_FOOT", f"sole_length: {length}", f"sole_width: {width}",
                             f"sole_offset: {offset}")
    write_bag(tmp_path / "bolt.mcap", records)
    res = run_bag(tmp_path / "bolt.mcap", "-o", tmp_path / "out.mcap", "--params", params, "--plot", tmp_path / "run.svg")
    summary = json.loads(res.stdout)
    w = summary["wrenches"]
    assert w["topics"] == ["/left_foot/wrench", "/right_foot/wrench"], summary
    assert w["messages"] == [sum(1 for r in LOADS if r is not None)] * 2, summary
    assert w["refused"] == 1 and "NonFinite" in w["reasons"], summary
    assert "older than the JointState" in w["warnings"]["stale"]["first"], summary
    out = read_bag(tmp_path / "out.mcap")
    assert {t: out[t][0][1] for t in STANDING} == {
        "/contacts": "biped_dynamics_interfaces/msg/Contacts", "/left_foot/cop": "geometry_msgs/msg/PointStamped",
        "/right_foot/cop": "geometry_msgs/msg/PointStamped", "/zmp": "geometry_msgs/msg/PointStamped",
        "/support_polygon": "geometry_msgs/msg/PolygonStamped",
        "/balance_margins": "biped_dynamics_interfaces/msg/BalanceMargins",
        "/standing_torques": "sensor_msgs/msg/JointState", "/com": "geometry_msgs/msg/PointStamped",
        "/capture_point": "geometry_msgs/msg/PointStamped"}

    # numpy, from the URDF: hysteresis, normal forces, CoPs, ZMP, polygon, margins
    contacts, cops = by_stamp(out["/contacts"]), [by_stamp(out["/left_foot/cop"]), by_stamp(out["/right_foot/cop"])]
    zmps, polys, margins = by_stamp(out["/zmp"]), by_stamp(out["/support_polygon"]), by_stamp(out["/balance_margins"])
    caps = by_stamp(out["/capture_point"])
    state, last_good, seen = [False, False], [None, None], {"force": 0, "kinematics": 0}
    for k, load in enumerate(LOADS):
        t = 20.0 + 0.01 * k
        s = key(t)
        set_pose(pose_at(k)[0])
        if load is not None:
            for j, side in enumerate(("left", "right")):
                if not math.isnan(load[j]):
                    last_good[j] = (t - 0.003, readings[k][side])
        fresh = all(g is not None and t - g[0] <= 0.05 + 1e-9 for g in last_good)
        c = contacts[s]
        seen[c.source] += 1
        assert c.header.frame_id == "base_link"
        if not fresh:
            # contacts from the kinematics, the model's ZMP, no CoP
            assert (c.source, c.zmp_source) == ("kinematics", "model") and s not in cops[0] and s not in cops[1], k
            state = [False, False]
            continue
        want = test_feet.expected(robot, {side: last_good[j][1] for j, side in enumerate(("left", "right"))})
        normal = [want["left"]["normal"], want["right"]["normal"]]
        on, off = 0.3 * robot.weight, 0.1 * robot.weight
        state = [n > (off if was else on) for n, was in zip(normal, state)]
        assert (c.source, c.zmp_source) == ("force", "force"), k
        assert [c.left_in_contact, c.right_in_contact] == state, (k, normal)
        np.testing.assert_allclose([c.left_normal_force, c.right_normal_force], normal, atol=1e-9)
        for j, side in enumerate(("left", "right")):
            if state[j]:
                np.testing.assert_allclose(xyz(cops[j][s].point), want[side]["cop"], atol=1e-9)
            else:
                assert s not in cops[j], (k, side)
        np.testing.assert_allclose(xyz(zmps[s].point), want["zmp"], atol=1e-9)
        corners = []
        for j, side in enumerate(("left", "right")):
            if state[j]:
                R, p = robot.foot(side)
                corners += [p + R @ (np.asarray(offset) + [sx * length / 2, sy * width / 2, 0.0])
                            for sx, sy in [(1, 1), (-1, 1), (-1, -1), (1, -1)]]
        hull = test_support.numpy_hull(corners)
        got = np.array([[v.x, v.y, v.z] for v in polys[s].polygon.points])
        assert len(got) == len(hull), (k, got, hull)
        shift = int(np.argmin(np.linalg.norm(hull - got[0, :2], axis=1)))
        np.testing.assert_allclose(got[:, :2], np.roll(hull, -shift, axis=0), atol=1e-6)
        np.testing.assert_allclose(got[:, 2], want["floor"][2], atol=1e-6)
        m = margins[s]
        np.testing.assert_allclose(m.zmp_margin, test_support.numpy_signed_distance(hull, want["zmp"]), atol=1e-6)
        if s in caps:
            np.testing.assert_allclose(m.capture_point_margin,
                                       test_support.numpy_signed_distance(hull, xyz(caps[s].point)), atol=1e-6)
    assert seen["force"] >= 8 and seen["kinematics"] >= 2, seen
    assert len(out["/standing_torques"]) == len(LOADS)
    assert list(out["/standing_torques"][0][2].name) == robot_dofs(urdf_path)

    # the same messages through the running node
    live = live_outputs(start_node, probe, executor, ["--params-file", str(params)], records, STANDING)
    assert_same_as_live(out, live, STANDING)

    # the picture has the ZMP and the polygons
    root = ET.parse(tmp_path / "run.svg").getroot()
    z = np.array([xyz(m.point) for _, _, m in out["/zmp"]])
    _, px = series_points(root, "zmp-ground")
    assert len(px) == len(z) and affine_residual(z[:, 0], px[:, 0]) < 0.02 and affine_residual(z[:, 1], px[:, 1]) < 0.02
    polygons = root.findall(f".//{SVG}polygon[@class='series']")
    assert 1 <= len(polygons) <= 5, len(polygons)
    zm = [(t, m.zmp_margin) for t, _, m in out["/balance_margins"] if math.isfinite(m.zmp_margin)]
    _, mp = series_points(root, "zmp-margin")
    assert len(mp) == len(zm)
    assert affine_residual(np.array([t for t, _ in zm]) * 1e-9, mp[:, 0]) < 0.02
    assert affine_residual(np.array([v for _, v in zm]), mp[:, 1]) < 0.02


def robot_dofs(urdf_path):
    """The movable joints of a URDF, in its order (the names of standing_torques)."""
    return [j.get("name") for j in ET.parse(urdf_path).getroot().findall("joint") if j.get("type") != "fixed"]


def test_thesis_wrenches_and_imu_bag_equals_the_running_node(tmp_path, start_node, probe, executor):
    """The thesis robot with its IMU and both feet's sensors: every standing output, in
    the gravity-aligned footprint frame, equal to the node's for the same messages."""
    robot = test_feet.Robot("thesis")
    base = np.array(list(robot.values.values()))

    def pose_at(k):
        return base + 0.02 * np.sin(0.5 * k + np.arange(8)), 0.02 * 0.5 / 0.01 * np.cos(0.5 * k + np.arange(8))

    robot.set_pose = lambda q: None  # the sensors' readings are taken at the base pose
    records, _ = standing_run(robot, ref.JOINT_NAMES, pose_at)
    for k in range(len(LOADS)):
        t = 20.0 + 0.01 * k
        yaw, pitch = 0.1 * k, 0.03 * math.sin(k)
        quat = np.array([0.0, math.sin(pitch / 2), math.sin(yaw / 2), math.cos(pitch / 2) * math.cos(yaw / 2)])
        records.append(("/imu", "sensor_msgs/msg/Imu", imu_msg(t - 0.005, quat / np.linalg.norm(quat)), t - 0.005))
    params = standing_params(tmp_path / "params.yaml", "use_imu: true", "footprint_heading: world")
    write_bag(tmp_path / "thesis.mcap", records)
    res = run_bag(tmp_path / "thesis.mcap", "-o", tmp_path / "out.mcap", "--params", params)
    summary = json.loads(res.stdout)
    assert summary["joint_states"]["processed"] == len(LOADS), summary
    out = read_bag(tmp_path / "out.mcap")
    assert {m.source for _, _, m in out["/contacts"]} == {"force", "kinematics"}
    for topic in STANDING:
        # joint efforts have no frame
        frame = "" if topic == "/standing_torques" else "base_footprint"
        assert out[topic] and all(m.header.frame_id == frame for _, _, m in out[topic]), topic
    live = live_outputs(start_node, probe, executor, ["--params-file", str(params)], records, STANDING)
    assert_same_as_live(out, live, STANDING)


# --------------------------------------------------------------------------------------
# bad files
# --------------------------------------------------------------------------------------

def assert_refused(res, d: Path, *needles):
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    for n in needles:
        assert n in lines[0], lines[0]
    assert res.stdout == ""
    left = sorted(p.name for p in d.iterdir())
    assert "out.mcap" not in left and not [p for p in left if "partial" in p], left


def test_a_truncated_recording_is_refused_and_nothing_is_written(tmp_path):
    run = thesis_run(30)
    write_bag(tmp_path / "in.mcap", [("/joint_states", "sensor_msgs/msg/JointState",
                                      joint_state(t, ref.JOINT_NAMES, q, qd), t) for t, q, qd in run])
    data = (tmp_path / "in.mcap").read_bytes()
    for cut in (len(data) // 2, len(data) - 10):
        (tmp_path / "cut.mcap").write_bytes(data[:cut])
        res = run_bag(tmp_path / "cut.mcap", "-o", tmp_path / "out.mcap", "--plot", tmp_path / "run.svg",
                      check=False)
        assert_refused(res, tmp_path, "cut.mcap", "truncated")
        assert not (tmp_path / "run.svg").exists()


def test_a_string_on_joint_states_is_refused_by_name(tmp_path):
    write_bag(tmp_path / "in.mcap", [("/joint_states", "std_msgs/msg/String", {"data": "not a joint state"}, 1.0)])
    res = run_bag(tmp_path / "in.mcap", "-o", tmp_path / "out.mcap", check=False)
    assert_refused(res, tmp_path, "'/joint_states'", "std_msgs/msg/String", "not sensor_msgs/msg/JointState")


def test_a_string_on_a_wrench_topic_is_refused_by_name(tmp_path):
    params = standing_params(tmp_path / "params.yaml")
    records = [("/joint_states", "sensor_msgs/msg/JointState", joint_state(1.0, ref.JOINT_NAMES, [0.1] * 8), 1.0),
               ("/left_foot/wrench", "geometry_msgs/msg/WrenchStamped",
                wrench_dict("left_foot", [0, 0, 10], [0, 0, 0], 1.0), 1.0),
               ("/right_foot/wrench", "std_msgs/msg/String", {"data": "not a wrench"}, 1.0)]
    write_bag(tmp_path / "in.mcap", records)
    res = run_bag(tmp_path / "in.mcap", "-o", tmp_path / "out.mcap", "--params", params, "--plot", tmp_path / "run.svg",
                  check=False)
    assert_refused(res, tmp_path, "'/right_foot/wrench'", "std_msgs/msg/String", "not geometry_msgs/msg/WrenchStamped")
    assert not (tmp_path / "run.svg").exists()
    # and a foot without its sensor's topic, by name
    write_bag(tmp_path / "in.mcap", records[:2])
    res = run_bag(tmp_path / "in.mcap", "-o", tmp_path / "out.mcap", "--params", params, check=False)
    assert_refused(res, tmp_path, "foot_wrenches is true", "'/right_foot/wrench'")


def test_joint_states_of_another_robot_are_refused(tmp_path):
    write_bag(tmp_path / "in.mcap", [("/joint_states", "sensor_msgs/msg/JointState",
                                      joint_state(1.0, ["elbow"], [0.1]), 1.0)])
    res = run_bag(tmp_path / "in.mcap", "-o", tmp_path / "out.mcap", check=False)
    assert_refused(res, tmp_path, "none of the 1 JointStates", "elbow")
