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
    assert counts == {**{t: n for t in types}, "/tf_static": 1, "/robot_description": 1,
                      "/pendulum/rates": n - no_rates}, counts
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


# --------------------------------------------------------------------------------------
# the same messages through the running node
# --------------------------------------------------------------------------------------

def live_outputs(start_node, probe, executor, ros_args, records, topics):
    """Publishes the records' Imu and JointState messages to a running node one by one,
    waiting for its answer on `com` each time; returns topic -> {stamp: message}."""
    from geometry_msgs.msg import PointStamped, Vector3Stamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosidl_runtime_py.set_message import set_message_fields
    from sensor_msgs.msg import Imu, JointState

    node = start_node(*ros_args)
    got = {t: {} for t in topics}
    types = {"/com": PointStamped, "/capture_point": PointStamped, "/com_velocity": Vector3Stamped,
             "/pendulum/coordinates": Vector3Stamped}
    for t in topics:
        probe.create_subscription(types[t], t, lambda m, t=t: got[t].__setitem__(
            (m.header.stamp.sec, m.header.stamp.nanosec), m), 100)
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {"/joint_states": probe.create_publisher(JointState, "/joint_states", reliable),
            "/imu": probe.create_publisher(Imu, "/imu", reliable)}
    # until the node hears us and we hear it (then every message is delivered: reliable)
    assert spin_until(executor, lambda: all(p.get_subscription_count() > 0 for p in pubs.values()) and
                      all(probe.count_publishers(t) > 0 for t in topics), 30), node.log()
    spin_until(executor, lambda: False, 0.5)
    for topic, ty, msg, _ in records:
        m = (JointState if ty.endswith("JointState") else Imu)()
        set_message_fields(m, msg)
        if topic == "/imu":
            pubs["/imu"].publish(m)
            spin_until(executor, lambda: False, 0.05)
            continue
        s = (m.header.stamp.sec, m.header.stamp.nanosec)
        pubs["/joint_states"].publish(m)
        assert spin_until(executor, lambda: s in got["/com"], 10), node.log()
    # the outputs published after com for the last one
    spin_until(executor, lambda: False, 1.0)
    return got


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
    topics = ["/com", "/capture_point", "/com_velocity", "/pendulum/coordinates"]
    live = live_outputs(start_node, probe, executor, ["--params-file", str(params)], records[1:], topics)
    for topic in topics:
        bag = by_stamp(out[topic])
        assert set(bag) == set(live[topic]), topic
        for s, m in bag.items():
            n = live[topic][s]
            assert m.header.frame_id == n.header.frame_id == "base_footprint"
            a = xyz(m.point if hasattr(m, "point") else m.vector)
            b = xyz(n.point if hasattr(n, "point") else n.vector)
            assert np.array_equal(a, b), (topic, s, a, b)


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


def test_joint_states_of_another_robot_are_refused(tmp_path):
    write_bag(tmp_path / "in.mcap", [("/joint_states", "sensor_msgs/msg/JointState",
                                      joint_state(1.0, ["elbow"], [0.1]), 1.0)])
    res = run_bag(tmp_path / "in.mcap", "-o", tmp_path / "out.mcap", check=False)
    assert_refused(res, tmp_path, "none of the 1 JointStates", "elbow")
