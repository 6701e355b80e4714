"""Checks of the independent numpy reference model (reference_model.py) against the gold
reference values and against itself (derivatives, energy, symmetry).

Needs numpy and PyYAML only; no ROS. Run e.g. with::

    python -m pytest -q tests/ros/test_reference_model.py

The gold file is ``<repo>/tests/data/gold/reference.json``; if it is missing the gold
tests FAIL (they never skip).
"""

from __future__ import annotations

import functools
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE))

import reference_model as rm  # noqa: E402

GOLD_PATH = REPO / "tests" / "data" / "gold" / "reference.json"
SIDE_KEYS = ("hip", "knee", "ankle", "toe", "thigh", "shank", "foot")


@functools.lru_cache(maxsize=1)
def _read_gold():
    with open(GOLD_PATH, encoding="utf-8") as f:
        return json.load(f)


def load_gold():
    """The gold values. A missing file fails the calling test; it never skips."""
    if not GOLD_PATH.is_file():
        pytest.fail(f"the gold reference file is missing: {GOLD_PATH}", pytrace=False)
    return _read_gold()


def robot_of(case, convention="chained", gravity=rm.DEFAULT_GRAVITY):
    return rm.Robot(rm.config_from_params(**case["params"], gravity=gravity,
                                          axis_convention=convention))


def random_q(rng, bound=1.2):
    return rng.uniform(-bound, bound, 8)


def close_rel(a, b, rel, abs_floor=1.0):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    scale = max(abs_floor, float(np.max(np.abs(a))), float(np.max(np.abs(b))))
    return float(np.max(np.abs(a - b))) <= rel * scale


# --------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------

def test_load_repo_config_is_the_thesis_robot():
    cfg = rm.load_config(REPO / "config" / "thesis.yaml")
    ref = rm.normalize_config(rm.THESIS_CONFIG)
    assert cfg["geometry"] == ref["geometry"]
    assert cfg["masses"] == ref["masses"]
    assert cfg["gravity"] == pytest.approx(9.80665, abs=0)
    assert cfg["axis_convention"] in ("chained", "thesis")
    assert cfg["joints"] == rm.JOINT_NAMES
    robot = rm.Robot(cfg)
    assert robot.total_mass == pytest.approx(6.0, abs=0)


def test_config_validation():
    bad = rm.normalize_config(rm.THESIS_CONFIG)
    bad["geometry"]["thigh_length"] = -1.0
    with pytest.raises(ValueError, match="thigh_length"):
        rm.normalize_config(bad)
    bad = rm.normalize_config(rm.THESIS_CONFIG)
    bad["axis_convention"] = "urdf"
    with pytest.raises(ValueError, match="axis_convention"):
        rm.normalize_config(bad)
    bad = rm.normalize_config(rm.THESIS_CONFIG)
    del bad["masses"]["foot"]
    with pytest.raises(ValueError, match="masses.foot"):
        rm.normalize_config(bad)


# --------------------------------------------------------------------------------------
# Rotations
# --------------------------------------------------------------------------------------

def test_rodrigues_is_a_rotation_about_its_axis():
    rng = np.random.default_rng(3)
    for _ in range(50):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        t = rng.uniform(-3, 3)
        R = rm.rodrigues(u, t)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-14, rtol=0)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        assert np.allclose(R @ u, u, atol=1e-14, rtol=0)
        assert np.trace(R) == pytest.approx(1 + 2 * math.cos(t), abs=1e-14)
    # Right-handed: about z, x goes to y.
    assert np.allclose(rm.rodrigues([0, 0, 1], math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15, rtol=0)


def test_quaternion_round_trip():
    rng = np.random.default_rng(4)
    for _ in range(200):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        t = rng.uniform(-math.pi, math.pi)
        R = rm.rodrigues(u, t)
        qv = rm.quat_from_matrix(R)
        assert qv[3] >= 0
        assert np.linalg.norm(qv) == pytest.approx(1.0, abs=1e-15)
        assert np.allclose(rm.matrix_from_quat(qv), R, atol=1e-14, rtol=0)
        # (x, y, z, w) = (u sin t/2, cos t/2) up to sign.
        expected = np.concatenate([u * math.sin(t / 2), [math.cos(t / 2)]])
        expected = -expected if expected[3] < 0 else expected
        assert np.allclose(qv, expected, atol=1e-14, rtol=0)


# --------------------------------------------------------------------------------------
# Kinematics against gold
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("convention", ["thesis", "chained"])
def test_points_coms_orientations_match_gold(convention):
    gold = load_gold()
    cases = gold["kinematics"]
    assert len(cases) > 0
    for n, case in enumerate(cases):
        robot = robot_of(case, convention)
        kin = rm.forward_kinematics(robot, np.array(case["q"]))
        ref = case[convention]
        for side in rm.SIDES:
            for key in SIDE_KEYS:
                mine = kin["points"][side][key] if key in rm.POINTS else kin["link_com"][f"{side}_{key}"]
                err = np.max(np.abs(mine - np.array(ref[side][key])))
                assert err <= 1e-12, f"case {n} {convention} {side} {key}: {mine} vs {ref[side][key]}"
            for seg in rm.SEGMENTS:
                R = kin["link_rotation"][f"{side}_{seg}"]
                err = np.max(np.abs(R - np.array(ref[side][f"R_{seg}"])))
                assert err <= 1e-12, f"case {n} {convention} {side} R_{seg}"
                # The quaternion describes the same rotation.
                assert np.allclose(rm.matrix_from_quat(kin["link_quaternion"][f"{side}_{seg}"]), R, atol=1e-12, rtol=0)
        err = np.max(np.abs(kin["com"] - np.array(ref["com"])))
        assert err <= 1e-12, f"case {n} {convention} com: {kin['com']} vs {ref['com']}"


def test_thesis_robot_at_zero():
    robot = rm.Robot()
    kin = rm.forward_kinematics(robot, np.zeros(8))
    assert np.allclose(kin["points"]["right"]["toe"], [1, 0.5, -4], atol=0, rtol=0)
    assert np.allclose(kin["points"]["left"]["ankle"], [-1, 0, -4], atol=0, rtol=0)
    # Thighs at z = −1, shanks at −3, half-mass feet at −4: Σ m z / Σ m = −12 / 6.
    assert kin["com"][2] == pytest.approx(-2.0, abs=1e-15)
    # The feet's CoMs stick out 0.25 forward: y = 2 · 0.5 · 0.25 / 6.
    assert kin["com"][0] == pytest.approx(0.0, abs=1e-15)
    assert kin["com"][1] == pytest.approx(2 * 0.5 * 0.25 / 6, abs=1e-15)


def test_chained_is_the_product_of_local_rotations():
    robot = rm.Robot()
    rng = np.random.default_rng(5)
    for _ in range(100):
        q = random_q(rng)
        kin = rm.forward_kinematics(robot, q, "chained")
        for s, side in enumerate(rm.SIDES):
            O = np.eye(3)
            for j, seg in enumerate((None, "thigh", "shank", "foot")):
                O = O @ rm.rodrigues(robot.axes[j], q[4 * s + j])
                if seg:
                    assert np.allclose(kin["link_rotation"][f"{side}_{seg}"], O, atol=1e-14, rtol=0)


def test_conventions_agree_above_the_ankle_and_differ_below():
    robot = rm.Robot()
    rng = np.random.default_rng(6)
    worst = 0.0
    for _ in range(300):
        q = random_q(rng)
        a = rm.forward_kinematics(robot, q, "thesis")
        b = rm.forward_kinematics(robot, q, "chained")
        for side in rm.SIDES:
            for p in ("hip", "knee", "ankle"):
                assert np.allclose(a["points"][side][p], b["points"][side][p], atol=1e-13, rtol=0)
            worst = max(worst, float(np.linalg.norm(a["points"][side]["toe"] - b["points"][side]["toe"])))
    # SPEC: up to ~0.35 m on the thesis robot within ±1.2 rad.
    assert 0.1 < worst < 0.5
    # And they agree when hip roll or knee is straight.
    q = random_q(rng)
    q[[1, 5]] = 0.0
    a = rm.forward_kinematics(robot, q, "thesis")
    b = rm.forward_kinematics(robot, q, "chained")
    for side in rm.SIDES:
        assert np.allclose(a["points"][side]["toe"], b["points"][side]["toe"], atol=1e-13, rtol=0)


def test_mirror_symmetry():
    """Reflecting through x = 0 swaps the legs and flips the hip-roll angles."""
    robot = rm.Robot()
    rng = np.random.default_rng(7)
    flip = np.diag([-1.0, 1.0, 1.0])
    for conv in ("thesis", "chained"):
        for _ in range(50):
            q = random_q(rng)
            m = np.concatenate([q[4:], q[:4]])
            m[[1, 5]] *= -1
            a = rm.forward_kinematics(robot, q, conv)
            b = rm.forward_kinematics(robot, m, conv)
            for side, other in (("right", "left"), ("left", "right")):
                for p in rm.POINTS:
                    assert np.allclose(flip @ a["points"][side][p], b["points"][other][p], atol=1e-13, rtol=0)
            assert np.allclose(flip @ a["com"], b["com"], atol=1e-13, rtol=0)


def test_world_frame():
    robot = rm.Robot()
    rng = np.random.default_rng(8)
    q = random_q(rng)
    Q = rm.rodrigues(np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]), 0.7)
    T = np.array([0.1, 2.0, 4.5])
    a = rm.forward_kinematics(robot, q)
    b = rm.forward_kinematics(robot, q, base_rotation=Q, base_position=T)
    assert np.allclose(b["com"], T + Q @ a["com"], atol=1e-14, rtol=0)
    assert np.allclose(b["points"]["left"]["toe"], T + Q @ a["points"]["left"]["toe"], atol=1e-14, rtol=0)
    assert np.allclose(b["link_rotation"]["right_foot"], Q @ a["link_rotation"]["right_foot"], atol=1e-14, rtol=0)


# --------------------------------------------------------------------------------------
# CoM Jacobian
# --------------------------------------------------------------------------------------

def test_com_jacobian_methods_agree():
    robot = rm.Robot()
    rng = np.random.default_rng(9)
    for _ in range(30):
        q = random_q(rng)
        cs = rm.com_jacobian(robot, q, "chained", "complex_step")
        an = rm.com_jacobian(robot, q, "chained", "analytic")
        fd = rm.com_jacobian(robot, q, "chained", "central")
        assert np.allclose(cs, an, atol=1e-14, rtol=0)
        assert np.allclose(cs, fd, atol=1e-8, rtol=0)
        cs_t = rm.com_jacobian(robot, q, "thesis", "complex_step")
        fd_t = rm.com_jacobian(robot, q, "thesis", "central")
        assert np.allclose(cs_t, fd_t, atol=1e-8, rtol=0)


# --------------------------------------------------------------------------------------
# Pendulum
# --------------------------------------------------------------------------------------

def test_pendulum_state_definition():
    robot = rm.Robot()
    rng = np.random.default_rng(10)
    for _ in range(100):
        q = random_q(rng, 0.8)
        for pivot in ("ankle", "toe", "foot_centre"):
            st = rm.pendulum_state(robot, q, "auto", pivot)
            kin = rm.forward_kinematics(robot, q)
            lower = min(rm.SIDES, key=lambda s: rm._pivot_point(kin, s, pivot)[2])
            assert st["stance"] == lower
            x, y, alpha, phi, l = st["coords"]
            A = st["pivot"]
            assert (x, y) == (A[0], A[1])
            # eq 32 with z measured from A gives back the CoM.
            c = np.array([x + l * math.sin(alpha) * math.cos(phi), y + l * math.sin(alpha) * math.sin(phi),
                          A[2] + l * math.cos(alpha)])
            assert np.allclose(c, kin["com"], atol=1e-13, rtol=0)
        st = rm.pendulum_state(robot, q, "left", "foot_centre")
        kin = rm.forward_kinematics(robot, q)
        assert np.allclose(st["pivot"], 0.5 * (kin["points"]["left"]["ankle"] + kin["points"]["left"]["toe"]), rtol=0, atol=1e-13)
    # Standing straight: the CoM is above the feet's centres' midpoint, 2 m above them.
    st = rm.pendulum_state(robot, np.zeros(8), "right", "foot_centre")
    assert st["pivot"] == pytest.approx([1.0, 0.25, -4.0])


def test_pendulum_rates_complex_step_vs_central():
    robot = rm.Robot()
    rng = np.random.default_rng(11)
    for conv in ("chained", "thesis"):
        for _ in range(30):
            q = random_q(rng, 0.8)
            qd = rng.uniform(-2, 2, 8)
            a = rm.pendulum_rates(robot, q, qd, "auto", "foot_centre", conv, "complex_step")
            b = rm.pendulum_rates(robot, q, qd, "auto", "foot_centre", conv, "central")
            assert np.allclose(a, b, atol=1e-6, rtol=0), (a, b)


def test_pendulum_forces_match_gold():
    gold = load_gold()
    cases = gold["pendulum"]
    assert len(cases) > 0
    for n, c in enumerate(cases):
        assert c["order"] == ["F_x", "F_y", "Q_alpha", "Q_phi", "F_l"]
        Q = rm.pendulum_forces(c["q"], c["qd"], c["qdd"], c["M"], c["g"])
        assert close_rel(Q, c["Q_correct"], 1e-9), f"case {n}: {Q} vs {c['Q_correct']}"
        P = rm.pendulum_forces_as_printed(c["q"], c["qd"], c["qdd"], c["M"], c["g"])
        assert close_rel(P, c["Q_as_printed"], 1e-9), f"case {n}: {P} vs {c['Q_as_printed']}"


def test_pendulum_forces_from_the_lagrangian():
    """Q_k = d/dt ∂L/∂q̇_k − ∂L/∂q_k of L = ½ M |Ṙ|² − M g l cos α, by finite differences."""
    rng = np.random.default_rng(12)

    def lagrangian(q, qd, M, g):
        x, y, a, p, l = q
        xd, yd, ad, pd, ld = qd
        vx = xd + ld * np.sin(a) * np.cos(p) + l * ad * np.cos(a) * np.cos(p) - l * pd * np.sin(a) * np.sin(p)
        vy = yd + ld * np.sin(a) * np.sin(p) + l * ad * np.cos(a) * np.sin(p) + l * pd * np.sin(a) * np.cos(p)
        vz = ld * np.cos(a) - l * ad * np.sin(a)
        return 0.5 * M * (vx ** 2 + vy ** 2 + vz ** 2) - M * g * l * np.cos(a)

    for _ in range(20):
        q = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.1, 1.2), rng.uniform(-3, 3),
                      rng.uniform(0.5, 3)])
        qd = rng.uniform(-1.5, 1.5, 5)
        qdd = rng.uniform(-3, 3, 5)
        M, g = rng.uniform(1, 30), 9.80665
        h = 1e-5

        def dL_dqd(t, k):
            qt = q + qd * t + 0.5 * qdd * t * t
            qdt = qd + qdd * t
            e = np.zeros(5)
            e[k] = h
            return (lagrangian(qt, qdt + e, M, g) - lagrangian(qt, qdt - e, M, g)) / (2 * h)

        Q = np.zeros(5)
        for k in range(5):
            e = np.zeros(5)
            e[k] = h
            ddt = (dL_dqd(1e-4, k) - dL_dqd(-1e-4, k)) / 2e-4
            dq = (lagrangian(q + e, qd, M, g) - lagrangian(q - e, qd, M, g)) / (2 * h)
            Q[k] = ddt - dq
        ref = rm.pendulum_forces(q, qd, qdd, M, g)
        assert close_rel(Q, ref, 1e-5), (Q, ref)


def test_printed_pendulum_errata():
    """Eqs 107, 108, 110 as printed are the correct ones; 109 and 111 differ by gravity."""
    rng = np.random.default_rng(13)
    for _ in range(200):
        q = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3),
                      rng.uniform(0.1, 4)])
        qd, qdd = rng.uniform(-2, 2, 5), rng.uniform(-2, 2, 5)
        M, g = rng.uniform(1, 50), rng.uniform(0, 12)
        c = rm.pendulum_forces(q, qd, qdd, M, g)
        p = rm.pendulum_forces_as_printed(q, qd, qdd, M, g)
        assert np.allclose(c[[0, 1, 3]], p[[0, 1, 3]], rtol=0, atol=0)
        assert c[2] - p[2] == pytest.approx(-M * g * q[4] * math.sin(q[2]) + M * g * math.sin(q[2]), rel=1e-9, abs=1e-9)
        assert c[4] - p[4] == pytest.approx(M * g * math.cos(q[2]), rel=1e-9, abs=1e-9)


def test_pendulum_at_rest():
    M, g = 6.0, 9.80665
    q = [0.0, 0.0, 0.3, 0.4, 3.0]
    Q = rm.pendulum_forces(q, np.zeros(5), np.zeros(5), M, g)
    assert Q == pytest.approx([0, 0, -M * g * 3.0 * math.sin(0.3), 0, M * g * math.cos(0.3)], abs=1e-12)


# --------------------------------------------------------------------------------------
# Inverse dynamics
# --------------------------------------------------------------------------------------

def test_rnea_fixed_matches_gold():
    gold = load_gold()
    for n, case in enumerate(gold["kinematics"]):
        r = case["rnea_fixed"]
        assert r["joint_order"] == ["r_hip_pitch", "r_hip_roll", "r_knee", "r_ankle",
                                    "l_hip_pitch", "l_hip_roll", "l_knee", "l_ankle"]
        robot = robot_of(case, "chained", r["g"])
        tau = rm.rnea(robot, case["q"], r["qd"], r["qdd"])
        assert close_rel(tau, r["tau"], 1e-9, abs_floor=1e-9 + float(np.max(np.abs(r["tau"])))), \
            f"case {n}: {tau} vs {r['tau']}"


def test_rnea_floating_matches_gold():
    gold = load_gold()
    for n, case in enumerate(gold["kinematics"]):
        r = case["rnea_floating"]
        robot = robot_of(case, "chained", r["g"])
        base = {"q": r["base_q_xyz_qxyzw"], "v": r["base_v_local"], "a": r["base_a_local"]}
        wrench, tau = rm.rnea(robot, case["q"], r["qd"], r["qdd"], base=base)
        ref = np.concatenate([r["base_wrench_local"], r["tau"]])
        mine = np.concatenate([wrench, tau])
        assert close_rel(mine, ref, 1e-9), f"case {n}: {mine} vs {ref}"


@pytest.mark.parametrize("convention", ["chained", "thesis"])
def test_lagrangian_inverse_dynamics(convention):
    robot = rm.Robot()
    rng = np.random.default_rng(14)
    for _ in range(10):
        q, qd, qdd = random_q(rng), rng.uniform(-2, 2, 8), rng.uniform(-3, 3, 8)
        lag = rm.lagrangian_inverse_dynamics(robot, q, qd, qdd, convention)
        if convention == "chained":
            assert close_rel(lag, rm.rnea(robot, q, qd, qdd), 1e-8)
        # Static: τ = ∂V/∂q = M g ∂z_CoM/∂q.
        static = rm.lagrangian_inverse_dynamics(robot, q, np.zeros(8), np.zeros(8), convention)
        grad = robot.total_mass * robot.gravity * rm.com_jacobian(robot, q, convention)[2]
        assert close_rel(static, grad, 1e-12)


@pytest.mark.parametrize("with_inertia", [False, True])
def test_rnea_energy_balance(with_inertia):
    """τ·q̇ = dE/dt along q(t) = q + q̇ t + ½ q̈ t² (pelvis fixed)."""
    cfg = rm.normalize_config(rm.THESIS_CONFIG)
    if with_inertia:
        cfg["inertia"] = {
            "pelvis": {"ixx": 0.1, "iyy": 0.2, "izz": 0.3},
            "thigh": {"ixx": 0.05, "iyy": 0.04, "izz": 0.01, "ixy": 0.002},
            "shank": {"ixx": 0.03, "iyy": 0.03, "izz": 0.005, "iyz": -0.001},
            "foot": {"ixx": 0.002, "iyy": 0.001, "izz": 0.002, "ixz": 0.0003},
        }
    robot = rm.Robot(cfg, "chained")
    rng = np.random.default_rng(15)
    for _ in range(10):
        q, qd, qdd = random_q(rng), rng.uniform(-2, 2, 8), rng.uniform(-3, 3, 8)

        def energy(t):
            return (rm.kinetic_energy(robot, q + qd * t + 0.5 * qdd * t * t, qd + qdd * t)
                    + rm.potential_energy(robot, q + qd * t + 0.5 * qdd * t * t))

        h = 1e-4
        de = (energy(h) - energy(-h)) / (2 * h)
        power = float(rm.rnea(robot, q, qd, qdd) @ qd)
        assert power == pytest.approx(de, rel=1e-6, abs=1e-6)


def test_rnea_floating_with_fixed_pelvis_is_the_fixed_case():
    robot = rm.Robot()
    rng = np.random.default_rng(16)
    q, qd, qdd = random_q(rng), rng.uniform(-2, 2, 8), rng.uniform(-3, 3, 8)
    base = {"q": [0, 0, 0, 0, 0, 0, 1], "v": np.zeros(6), "a": np.zeros(6)}
    wrench, tau = rm.rnea(robot, q, qd, qdd, base=base)
    assert np.allclose(tau, rm.rnea(robot, q, qd, qdd), atol=1e-12, rtol=0)
    # At rest the base carries the whole weight.
    wrench, _ = rm.rnea(robot, q, np.zeros(8), np.zeros(8), base=base)
    assert wrench[:3] == pytest.approx([0, 0, robot.total_mass * robot.gravity], abs=1e-12)
    c = rm.com(robot, q)
    assert wrench[3:] == pytest.approx(np.cross(c, [0, 0, robot.total_mass * robot.gravity]), abs=1e-12)
