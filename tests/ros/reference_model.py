"""An independent numpy implementation of the biped model, written from SPEC.md.

It is a test oracle for the Rust library and the ROS node: it shares no code with them
(and was not ported from them). Everything is in the pelvis frame (x right along the hip
line, y forward, z up) unless a base pose is given. Equation numbers are the thesis's.

Parameters are a dict with the schema of the project's YAML (``config/thesis.yaml``)::

    geometry: {pelvis_half_width, thigh_length, shank_length, foot_length,
               thigh_com, shank_com, foot_com}
    masses:   {pelvis, thigh, shank, foot}
    gravity:  9.80665
    axis_convention: chained | thesis
    joints:   [8 names, θ1…θ8]                      (optional)
    joint_axes: {hip_pitch, hip_roll, knee, ankle}  (optional, zero-angle axes)
    inertia:  {pelvis|thigh|shank|foot: {ixx, iyy, izz, ixy, ixz, iyz}}  (optional,
              about the link CoM in the link frame)

Contents:

* ``rodrigues`` (eq 3), ``quat_from_matrix`` / ``matrix_from_quat`` (x, y, z, w);
* ``forward_kinematics``: joint axes, link orientations (matrices and quaternions), joint
  points (eqs 9–16), link CoMs (eqs 17–23), whole-body CoM (eq 28), both conventions;
* ``com_jacobian``: analytic (chained), complex-step (exact, any convention) or central
  differences;
* ``pendulum_state`` / ``pendulum_rates``: the robot as an inverted pendulum;
* ``pendulum_forces``: the corrected generalized forces (SPEC), and
  ``pendulum_forces_as_printed`` (thesis eqs 107–111 with their errata);
* ``rnea``: Newton–Euler inverse dynamics on the chained model, fixed or floating base,
  point masses plus optional rotational inertias; ``lagrangian_inverse_dynamics``:
  τ = Σ m_i J_iᵀ (c̈_i + g ẑ) for point masses, by complex-step / finite differences,
  in either convention.

Complex inputs are supported through forward kinematics (for complex-step derivatives).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

__all__ = [
    "JOINT_NAMES", "SIDES", "LINKS", "THESIS_CONFIG", "load_config", "normalize_config",
    "Robot", "skew", "rodrigues", "quat_from_matrix", "matrix_from_quat",
    "forward_kinematics", "com", "com_jacobian", "pendulum_state", "pendulum_rates",
    "spherical_rates", "pendulum_forces", "pendulum_forces_as_printed", "rnea",
    "lagrangian_inverse_dynamics", "kinetic_energy", "potential_energy",
]

JOINT_NAMES = [
    "right_hip_pitch", "right_hip_roll", "right_knee", "right_ankle",
    "left_hip_pitch", "left_hip_roll", "left_knee", "left_ankle",
]
SIDES = ("right", "left")
SEGMENTS = ("thigh", "shank", "foot")
LINKS = ("pelvis", "right_thigh", "right_shank", "right_foot",
         "left_thigh", "left_shank", "left_foot")
POINTS = ("hip", "knee", "ankle", "toe")
JOINT_TYPES = ("hip_pitch", "hip_roll", "knee", "ankle")

DEFAULT_GRAVITY = 9.80665
DEFAULT_AXES = {"hip_pitch": [1.0, 0.0, 0.0], "hip_roll": [0.0, 1.0, 0.0],
                "knee": [1.0, 0.0, 0.0], "ankle": [1.0, 0.0, 0.0]}

#: The thesis's example robot (appendix A).
THESIS_CONFIG: dict[str, Any] = {
    "name": "thesis_biped",
    "geometry": {
        "pelvis_half_width": 1.0, "thigh_length": 2.0, "shank_length": 2.0,
        "foot_length": 0.5, "thigh_com": 1.0, "shank_com": 1.0, "foot_com": 0.25,
    },
    "masses": {"pelvis": 1.0, "thigh": 1.0, "shank": 1.0, "foot": 0.5},
    "gravity": DEFAULT_GRAVITY,
    "axis_convention": "chained",
    "joints": list(JOINT_NAMES),
}

GEOMETRY_KEYS = ("pelvis_half_width", "thigh_length", "shank_length", "foot_length",
                 "thigh_com", "shank_com", "foot_com")
MASS_KEYS = ("pelvis", "thigh", "shank", "foot")
INERTIA_KEYS = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")


# --------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------

def normalize_config(cfg: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of ``cfg`` with defaults filled in and every value checked."""
    out = copy.deepcopy(cfg)
    for section, keys in (("geometry", GEOMETRY_KEYS), ("masses", MASS_KEYS)):
        if section not in out or not isinstance(out[section], dict):
            raise ValueError(f"missing section '{section}'")
        for k in keys:
            if k not in out[section]:
                raise ValueError(f"missing {section}.{k}")
            v = float(out[section][k])
            if not math.isfinite(v):
                raise ValueError(f"{section}.{k} must be finite, got {v}")
            out[section][k] = v
    g = out["geometry"]
    for k in ("thigh_length", "shank_length", "foot_length"):
        if g[k] <= 0:
            raise ValueError(f"geometry.{k} must be positive, got {g[k]}")
    for k in MASS_KEYS:
        if out["masses"][k] < 0:
            raise ValueError(f"masses.{k} must not be negative, got {out['masses'][k]}")
    if sum(out["masses"][k] * (1 if k == "pelvis" else 2) for k in MASS_KEYS) <= 0:
        raise ValueError("the total mass must be positive")
    out["gravity"] = float(out.get("gravity", DEFAULT_GRAVITY))
    conv = out.get("axis_convention", "chained")
    if conv not in ("chained", "thesis"):
        raise ValueError(f"axis_convention must be 'thesis' or 'chained', got {conv!r}")
    out["axis_convention"] = conv
    out["joints"] = list(out.get("joints") or JOINT_NAMES)
    if len(out["joints"]) != 8 or len(set(out["joints"])) != 8:
        raise ValueError("joints must be 8 distinct names")
    axes = dict(DEFAULT_AXES)
    axes.update(out.get("joint_axes") or {})
    for k in JOINT_TYPES:
        a = np.asarray(axes[k], dtype=float)
        n = np.linalg.norm(a)
        if a.shape != (3,) or not n > 0:
            raise ValueError(f"joint_axes.{k} must be a non-zero 3-vector")
        axes[k] = list(a / n)
    out["joint_axes"] = axes
    inertia = out.get("inertia") or {}
    out["inertia"] = {k: {ik: float((inertia.get(k) or {}).get(ik, 0.0)) for ik in INERTIA_KEYS}
                      for k in MASS_KEYS}
    return out


def load_config(path) -> dict[str, Any]:
    """Reads a robot description YAML (the schema of ``config/thesis.yaml``)."""
    import yaml

    with open(path, encoding="utf-8") as f:
        raw = yaml.safe_load(f)
    return normalize_config(raw)


def config_from_params(P, M, L, F, m, l, f, mass, gravity=DEFAULT_GRAVITY,
                       axis_convention="chained") -> dict[str, Any]:
    """A config from the thesis's symbols (P, M, L, F, m, l, f) and a mass dict."""
    return normalize_config({
        "geometry": {"pelvis_half_width": P, "thigh_length": M, "shank_length": L,
                     "foot_length": F, "thigh_com": m, "shank_com": l, "foot_com": f},
        "masses": dict(mass), "gravity": gravity, "axis_convention": axis_convention,
    })


class Robot:
    """The numbers the algorithms need, from a (normalised) config."""

    def __init__(self, cfg: dict[str, Any] | None = None, convention: str | None = None):
        cfg = normalize_config(THESIS_CONFIG if cfg is None else cfg)
        self.config = cfg
        g = cfg["geometry"]
        self.P = g["pelvis_half_width"]
        self.M = g["thigh_length"]
        self.L = g["shank_length"]
        self.F = g["foot_length"]
        self.m = g["thigh_com"]
        self.l = g["shank_com"]
        self.f = g["foot_com"]
        ms = cfg["masses"]
        self.link_mass = {"pelvis": ms["pelvis"]}
        for side in SIDES:
            for seg in SEGMENTS:
                self.link_mass[f"{side}_{seg}"] = ms[seg]
        self.total_mass = sum(self.link_mass.values())
        self.gravity = cfg["gravity"]
        self.convention = convention or cfg["axis_convention"]
        if self.convention not in ("chained", "thesis"):
            raise ValueError(f"unknown convention {self.convention!r}")
        self.axes = [np.asarray(cfg["joint_axes"][k], dtype=float) for k in JOINT_TYPES]
        self.joint_names = list(cfg["joints"])

        def inertia_matrix(d):
            return np.array([[d["ixx"], d["ixy"], d["ixz"]],
                             [d["ixy"], d["iyy"], d["iyz"]],
                             [d["ixz"], d["iyz"], d["izz"]]])

        self.link_inertia = {"pelvis": inertia_matrix(cfg["inertia"]["pelvis"])}
        for side in SIDES:
            for seg in SEGMENTS:
                self.link_inertia[f"{side}_{seg}"] = inertia_matrix(cfg["inertia"][seg])
        self.has_inertia = any(np.any(I != 0) for I in self.link_inertia.values())

    @classmethod
    def from_yaml(cls, path, convention: str | None = None) -> "Robot":
        return cls(load_config(path), convention)

    def with_convention(self, convention: str) -> "Robot":
        return Robot(self.config, convention)

    def hip(self, side: str) -> np.ndarray:
        return np.array([self.P if side == "right" else -self.P, 0.0, 0.0])


# --------------------------------------------------------------------------------------
# Rotations
# --------------------------------------------------------------------------------------

def skew(u) -> np.ndarray:
    """[u]× with [u]× v = u × v."""
    u = np.asarray(u)
    z = np.zeros((), dtype=u.dtype)
    return np.array([[z, -u[2], u[1]], [u[2], z, -u[0]], [-u[1], u[0], z]])


def rodrigues(u, theta) -> np.ndarray:
    """R(u, θ) = I + sin θ [u]× + (1 − cos θ) [u]×² (eq 3); u a unit vector."""
    K = skew(u)
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * (K @ K)


def quat_from_matrix(R) -> np.ndarray:
    """The unit quaternion (x, y, z, w) of a rotation matrix, with w ≥ 0."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    # Shepperd: pivot on the largest of w², x², y², z² for accuracy.
    cands = [1 + tr, 1 + 2 * R[0, 0] - tr, 1 + 2 * R[1, 1] - tr, 1 + 2 * R[2, 2] - tr]
    i = int(np.argmax(cands))
    s = 2.0 * math.sqrt(max(cands[i], 0.0))
    if i == 0:
        w = s / 4
        x = (R[2, 1] - R[1, 2]) / s
        y = (R[0, 2] - R[2, 0]) / s
        z = (R[1, 0] - R[0, 1]) / s
    elif i == 1:
        x = s / 4
        w = (R[2, 1] - R[1, 2]) / s
        y = (R[0, 1] + R[1, 0]) / s
        z = (R[0, 2] + R[2, 0]) / s
    elif i == 2:
        y = s / 4
        w = (R[0, 2] - R[2, 0]) / s
        x = (R[0, 1] + R[1, 0]) / s
        z = (R[1, 2] + R[2, 1]) / s
    else:
        z = s / 4
        w = (R[1, 0] - R[0, 1]) / s
        x = (R[0, 2] + R[2, 0]) / s
        y = (R[1, 2] + R[2, 1]) / s
    q = np.array([x, y, z, w])
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def matrix_from_quat(q) -> np.ndarray:
    """The rotation matrix of a quaternion (x, y, z, w) (normalised first)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


# --------------------------------------------------------------------------------------
# Forward kinematics
# --------------------------------------------------------------------------------------

def _leg_rotations(robot: Robot, theta, convention: str):
    """Joint axes u_i, joint rotations R_i and link orientations O_i = R_i ⋯ R_1 of one leg.

    Section 6.1: u_1 = x_1, R_1 = R(u_1, θ_1), u_(i+1) = A_i x_(i+1), with
    A_i = R_i (``thesis``) or A_i = R_i R_(i−1) ⋯ R_1 (``chained``).
    """
    axes, rots, orients = [], [], []
    O = np.eye(3)
    A = np.eye(3)
    for k in range(4):
        u = robot.axes[k] if k == 0 else A @ robot.axes[k]
        R = rodrigues(u, theta[k])
        O = R @ O
        axes.append(u)
        rots.append(R)
        orients.append(O)
        A = R if convention == "thesis" else O
    return axes, rots, orients


def forward_kinematics(robot: Robot, q, convention: str | None = None,
                       base_rotation=None, base_position=None) -> dict[str, Any]:
    """Everything about the configuration ``q`` (θ1…θ8, model order).

    Returns a dict: ``points[side][hip|knee|ankle|toe]``, ``link_com[link]``,
    ``link_rotation[link]``, ``link_quaternion[link]`` (x, y, z, w), ``joint_axes``
    (8×3), ``joint_rotations`` (8×3×3), ``com``, ``convention``. With a base pose the
    results are in the world: r_world = R + Q r (eq 24).
    """
    conv = convention or robot.convention
    q = np.asarray(q)
    if q.shape != (8,):
        raise ValueError(f"q must have 8 entries, got shape {q.shape}")
    Q = np.eye(3) if base_rotation is None else np.asarray(base_rotation, dtype=float)
    T = np.zeros(3) if base_position is None else np.asarray(base_position, dtype=float)
    out: dict[str, Any] = {"convention": conv, "points": {}, "link_com": {}, "link_rotation": {},
                           "joint_axes": [], "joint_rotations": []}
    out["link_com"]["pelvis"] = T + Q @ np.zeros(3)
    out["link_rotation"]["pelvis"] = Q.copy()
    for s, side in enumerate(SIDES):
        axes, rots, O = _leg_rotations(robot, q[4 * s:4 * s + 4], conv)
        thigh, shank, foot = O[1], O[2], O[3]  # R2R1, R3R2R1, R4R3R2R1
        hip = robot.hip(side)
        knee = thigh @ np.array([0.0, 0.0, -robot.M]) + hip       # eqs 11, 12
        ankle = shank @ np.array([0.0, 0.0, -robot.L]) + knee     # eqs 13, 14
        toe = foot @ np.array([0.0, robot.F, 0.0]) + ankle        # eqs 15, 16
        c_thigh = thigh @ np.array([0.0, 0.0, -robot.m]) + hip    # eqs 18, 19
        c_shank = shank @ np.array([0.0, 0.0, -robot.l]) + knee   # eqs 20, 21
        c_foot = foot @ np.array([0.0, robot.f, 0.0]) + ankle     # eqs 22, 23
        out["points"][side] = {n: T + Q @ p for n, p in zip(POINTS, (hip, knee, ankle, toe))}
        for seg, c, R in zip(SEGMENTS, (c_thigh, c_shank, c_foot), (thigh, shank, foot)):
            out["link_com"][f"{side}_{seg}"] = T + Q @ c
            out["link_rotation"][f"{side}_{seg}"] = Q @ R
        out["joint_axes"].extend(Q @ u for u in axes)
        out["joint_rotations"].extend(Q @ R @ Q.T for R in rots)
        out.setdefault("_leg_orientations", {})[side] = [Q @ o for o in O]
    out["joint_axes"] = np.array(out["joint_axes"])
    out["joint_rotations"] = np.array(out["joint_rotations"])
    weighted = sum(robot.link_mass[k] * out["link_com"][k] for k in LINKS)
    out["com"] = weighted / robot.total_mass                        # eq 28
    if not np.iscomplexobj(q):
        out["link_quaternion"] = {k: quat_from_matrix(R) for k, R in out["link_rotation"].items()}
    return out


def com(robot: Robot, q, convention: str | None = None) -> np.ndarray:
    """The whole-body centre of mass in the pelvis frame (eq 28)."""
    return forward_kinematics(robot, q, convention)["com"]


def _directional(fun, q, dq, h=1e-20):
    """d/dt fun(q + t dq) at t = 0 by the complex step (exact to rounding)."""
    return np.imag(fun(np.asarray(q, dtype=complex) + 1j * h * np.asarray(dq, dtype=float))) / h


def com_jacobian(robot: Robot, q, convention: str | None = None, method: str = "complex_step",
                 h: float | None = None) -> np.ndarray:
    """∂c/∂q (3×8).

    ``analytic`` (chained only): column k = u_k × Σ_(links below k) m_i (c_i − p_k) / M_total,
    p_k the joint's position. ``complex_step`` (any convention, exact). ``central``:
    central differences with step h (default 1e-6).
    """
    conv = convention or robot.convention
    q = np.asarray(q, dtype=float)
    J = np.zeros((3, 8))
    if method == "analytic":
        if conv != "chained":
            raise ValueError("the analytic Jacobian assumes the chained convention")
        kin = forward_kinematics(robot, q, conv)
        for s, side in enumerate(SIDES):
            pts = kin["points"][side]
            links = [f"{side}_{seg}" for seg in SEGMENTS]
            pivots = [pts["hip"], pts["hip"], pts["knee"], pts["ankle"]]
            below = [links, links, links[1:], links[2:]]
            for k in range(4):
                moment = sum(robot.link_mass[n] * (kin["link_com"][n] - pivots[k]) for n in below[k])
                J[:, 4 * s + k] = np.cross(kin["joint_axes"][4 * s + k], moment) / robot.total_mass
        return J
    for k in range(8):
        e = np.zeros(8)
        e[k] = 1.0
        if method == "complex_step":
            J[:, k] = _directional(lambda x: com(robot, x, conv), q, e)
        elif method == "central":
            step = 1e-6 if h is None else h
            J[:, k] = (com(robot, q + step * e, conv) - com(robot, q - step * e, conv)) / (2 * step)
        else:
            raise ValueError(f"unknown method {method!r}")
    return J


def link_com_jacobians(robot: Robot, q, convention: str | None = None) -> dict[str, np.ndarray]:
    """∂c_i/∂q (3×8) of every link CoM, by the complex step."""
    conv = convention or robot.convention
    out = {k: np.zeros((3, 8)) for k in LINKS}
    for j in range(8):
        e = np.zeros(8)
        e[j] = 1.0
        for k in LINKS:
            out[k][:, j] = _directional(lambda x: forward_kinematics(robot, x, conv)["link_com"][k], q, e)
    return out


# --------------------------------------------------------------------------------------
# The robot as an inverted pendulum
# --------------------------------------------------------------------------------------

def _pivot_point(kin, side: str, pivot: str) -> np.ndarray:
    ankle = kin["points"][side]["ankle"]
    toe = kin["points"][side]["toe"]
    if pivot == "ankle":
        return ankle
    if pivot == "toe":
        return toe
    if pivot in ("foot_centre", "foot_center", "centre", "center"):
        return 0.5 * (ankle + toe)
    raise ValueError(f"pivot must be 'ankle', 'toe' or 'foot_centre', got {pivot!r}")


def _stance_side(kin, stance: str, pivot: str) -> str:
    if stance in SIDES:
        return stance
    if stance == "auto":
        # The foot whose pivot is lower (ties: right).
        lz = _pivot_point(kin, "left", pivot)[2]
        rz = _pivot_point(kin, "right", pivot)[2]
        return "left" if lz < rz else "right"
    raise ValueError(f"stance must be 'left', 'right' or 'auto', got {stance!r}")


def pendulum_state(robot: Robot, q, stance: str = "auto", pivot: str = "foot_centre",
                   convention: str | None = None, base_rotation=None) -> dict[str, Any]:
    """The pendulum the robot is at q.

    A is the stance foot's pivot; x_A, y_A its x, y (ground frame with the axes of the
    pelvis frame, or rotated by ``base_rotation``); l = |CoM − A|,
    α = acos((z_CoM − z_A)/l), φ = atan2(y_CoM − y_A, x_CoM − x_A).
    Returns ``stance``, ``pivot`` (A), ``com``, ``coords`` = [x_A, y_A, α, φ, l].
    """
    kin = forward_kinematics(robot, q, convention, base_rotation=base_rotation)
    side = _stance_side(kin, stance, pivot)
    A = _pivot_point(kin, side, pivot)
    d = kin["com"] - A
    l = float(np.linalg.norm(d))
    if not l > 0:
        raise ValueError("the CoM coincides with the pivot")
    alpha = math.acos(max(-1.0, min(1.0, d[2] / l)))
    phi = math.atan2(d[1], d[0])
    return {"stance": side, "pivot": A, "com": kin["com"],
            "coords": np.array([A[0], A[1], alpha, phi, l])}


def spherical_rates(d, dd) -> tuple[float, float, float]:
    """(α̇, φ̇, l̇) of d = l (sinα cosφ, sinα sinφ, cosα) moving at ḋ (φ̇ = 0 if vertical)."""
    d = np.asarray(d, dtype=float)
    dd = np.asarray(dd, dtype=float)
    l2 = float(d @ d)
    l = math.sqrt(l2)
    rho2 = d[0] ** 2 + d[1] ** 2
    rho = math.sqrt(rho2)
    l_dot = float(d @ dd) / l
    if rho > 1e-12 * l:
        rho_dot = (d[0] * dd[0] + d[1] * dd[1]) / rho
        # α = atan2(ρ, d_z)
        alpha_dot = (d[2] * rho_dot - rho * dd[2]) / l2
        phi_dot = (d[0] * dd[1] - d[1] * dd[0]) / rho2
    else:
        alpha_dot = math.hypot(dd[0], dd[1]) / l
        phi_dot = 0.0
    return alpha_dot, phi_dot, l_dot


def pendulum_rates(robot: Robot, q, qd, stance: str = "auto", pivot: str = "foot_centre",
                   convention: str | None = None, method: str = "complex_step",
                   base_rotation=None) -> np.ndarray:
    """(ẋ_A, ẏ_A, α̇, φ̇, l̇) from joint velocities qd, with the stance foot fixed at q's.

    ``complex_step``: the CoM and pivot velocities J(q) q̇ by the complex step, then the
    spherical rates. ``central``: central differences of ``pendulum_state`` along q̇
    (φ unwrapped).
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    st = pendulum_state(robot, q, stance, pivot, convention, base_rotation)
    side = st["stance"]
    if method == "central":
        h = 1e-6
        a = pendulum_state(robot, q + h * qd, side, pivot, convention, base_rotation)["coords"]
        b = pendulum_state(robot, q - h * qd, side, pivot, convention, base_rotation)["coords"]
        diff = a - b
        diff[3] = (diff[3] + math.pi) % (2 * math.pi) - math.pi
        return diff / (2 * h)
    if method != "complex_step":
        raise ValueError(f"unknown method {method!r}")

    def com_and_pivot(x):
        kin = forward_kinematics(robot, x, convention, base_rotation=base_rotation)
        return np.concatenate([kin["com"], _pivot_point(kin, side, pivot)])

    v = _directional(com_and_pivot, q, qd)
    v_com, v_pivot = v[:3], v[3:]
    alpha_dot, phi_dot, l_dot = spherical_rates(st["com"] - st["pivot"], v_com - v_pivot)
    return np.array([v_pivot[0], v_pivot[1], alpha_dot, phi_dot, l_dot])


def pendulum_forces(q, qd, qdd, M: float, g: float) -> np.ndarray:
    """The corrected generalized forces (F_x, F_y, Q_α, Q_φ, F_l) of SPEC.md.

    q = (x_A, y_A, α, φ, l) and its first and second time derivatives; L = ½ M |Ṙ|² −
    M g l cos α. F_x, F_y, Q_φ are eqs 107, 108, 110 as printed; Q_α and F_l the
    corrected eqs 109 and 111.
    """
    _, _, a, p, l = q
    xd, yd, ad, pd, ld = qd
    xdd, ydd, add, pdd, ldd = qdd
    sa, ca, sp, cp = math.sin(a), math.cos(a), math.sin(p), math.cos(p)
    f_x = (M * ca * (2 * ad * (ld * cp - l * pd * sp) + l * add * cp)
           + M * sa * (cp * (ldd - l * (ad ** 2 + pd ** 2)) - sp * (2 * ld * pd + l * pdd))
           + M * xdd)
    f_y = (M * sp * (sa * (ldd - l * (ad ** 2 + pd ** 2)) + ca * (2 * ld * ad + l * add))
           + M * cp * (2 * pd * (ld * sa + l * ad * ca) + l * sa * pdd)
           + M * ydd)
    q_alpha = M * l * (2 * ld * ad + l * add + ca * (-l * sa * pd ** 2 + xdd * cp + ydd * sp) - g * sa)
    q_phi = M * l * sa * (2 * pd * (ld * sa + l * ad * ca) + l * sa * pdd - xdd * sp + ydd * cp)
    f_l = M * (ldd - l * (ad ** 2 + sa ** 2 * pd ** 2) + sa * (xdd * cp + ydd * sp) + g * ca)
    return np.array([f_x, f_y, q_alpha, q_phi, f_l])


def pendulum_forces_as_printed(q, qd, qdd, M: float, g: float) -> np.ndarray:
    """Thesis eqs 107–111 as printed: eq 109 has M g sin α for M g l sin α, eq 111 lacks
    + M g cos α (the potential written as M g cos α)."""
    out = pendulum_forces(q, qd, qdd, M, g)
    a, l = q[2], q[4]
    out[2] += M * g * l * math.sin(a) - M * g * math.sin(a)
    out[4] -= M * g * math.cos(a)
    return out


# --------------------------------------------------------------------------------------
# Inverse dynamics
# --------------------------------------------------------------------------------------

def rnea(robot: Robot, q, qd, qdd, gravity: float | None = None, base=None):
    """Recursive Newton–Euler inverse dynamics of the ``chained`` model.

    Fixed base (``base`` None): the pelvis frame is inertial with gravity along −z;
    returns τ (8).

    Floating base: ``base`` a dict with ``q`` (x, y, z, qx, qy, qz, qw: pelvis position
    and orientation in the world), ``v`` and ``a`` (6 each, linear first, in the pelvis
    frame; ``a`` is the derivative of the local spatial velocity, so the pelvis origin's
    classical acceleration is a_lin + ω × v_lin, as in Pinocchio). Returns
    (base wrench (6, in the pelvis frame, force first, moment about the pelvis origin), τ).

    Links are point masses at their CoMs plus the configured rotational inertias.
    Everything is computed in pelvis-frame coordinates.
    """
    g = robot.gravity if gravity is None else gravity
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    qdd = np.asarray(qdd, dtype=float)
    kin = forward_kinematics(robot, q, "chained")
    if base is None:
        Rb = np.eye(3)
        w0 = np.zeros(3)
        dw0 = np.zeros(3)
        a0 = np.zeros(3)
    else:
        Rb = matrix_from_quat(np.asarray(base["q"], dtype=float)[3:7])
        v = np.asarray(base["v"], dtype=float)
        a = np.asarray(base["a"], dtype=float)
        w0 = v[3:]
        dw0 = a[3:]
        a0 = a[:3] + np.cross(w0, v[:3])
    # Gravity as a fictitious upward acceleration of everything: F = m (a − g_vec).
    g_vec = Rb.T @ np.array([0.0, 0.0, -g])
    tau = np.zeros(8)
    f_base = robot.link_mass["pelvis"] * (a0 - g_vec)
    I0 = robot.link_inertia["pelvis"]
    n_base = I0 @ dw0 + np.cross(w0, I0 @ w0)  # the pelvis CoM is its origin
    for s, side in enumerate(SIDES):
        pts = kin["points"][side]
        O = kin["_leg_orientations"][side]
        links = [None] + [f"{side}_{seg}" for seg in SEGMENTS]  # body 1: massless, after hip pitch
        origins = [pts["hip"], pts["hip"], pts["knee"], pts["ankle"]]
        coms = [pts["hip"]] + [kin["link_com"][n] for n in links[1:]]
        masses = [0.0] + [robot.link_mass[n] for n in links[1:]]
        inertias = [np.zeros((3, 3))] + [O[j] @ robot.link_inertia[links[j]] @ O[j].T for j in (1, 2, 3)]
        axes = kin["joint_axes"][4 * s:4 * s + 4]
        # Forward: angular velocity / acceleration and origin acceleration of bodies 1..4.
        w_prev, dw_prev, a_prev, o_prev = w0, dw0, a0, np.zeros(3)
        w, dw, ao, ac = [], [], [], []
        for j in range(4):
            u = axes[j]
            r = origins[j] - o_prev
            a_o = a_prev + np.cross(dw_prev, r) + np.cross(w_prev, np.cross(w_prev, r))
            w_j = w_prev + u * qd[4 * s + j]
            dw_j = dw_prev + u * qdd[4 * s + j] + qd[4 * s + j] * np.cross(w_prev, u)
            rc = coms[j] - origins[j]
            ac.append(a_o + np.cross(dw_j, rc) + np.cross(w_j, np.cross(w_j, rc)))
            w.append(w_j)
            dw.append(dw_j)
            ao.append(a_o)
            w_prev, dw_prev, a_prev, o_prev = w_j, dw_j, a_o, origins[j]
        # Backward: the force and moment (about its origin) each body gets from its parent.
        f_next = np.zeros(3)
        n_next = np.zeros(3)
        o_next = origins[3]
        for j in range(3, -1, -1):
            fi = masses[j] * (ac[j] - g_vec)
            f = fi + f_next
            n = (np.cross(coms[j] - origins[j], fi)
                 + inertias[j] @ dw[j] + np.cross(w[j], inertias[j] @ w[j])
                 + n_next + np.cross(o_next - origins[j], f_next))
            tau[4 * s + j] = axes[j] @ n
            f_next, n_next, o_next = f, n, origins[j]
        f_base = f_base + f_next
        n_base = n_base + n_next + np.cross(origins[0], f_next)
    if base is None:
        return tau
    return np.concatenate([f_base, n_base]), tau


def kinetic_energy(robot: Robot, q, qd, convention: str | None = None) -> float:
    """½ Σ m_i |ċ_i|² (+ ½ ωᵀ I ω if inertias, chained only), pelvis fixed."""
    conv = convention or robot.convention
    T = 0.0
    for k in LINKS:
        v = _directional(lambda x: forward_kinematics(robot, x, conv)["link_com"][k], q, qd)
        T += 0.5 * robot.link_mass[k] * float(v @ v)
    if robot.has_inertia:
        if conv != "chained":
            raise NotImplementedError("rotational inertias: chained convention only")
        kin = forward_kinematics(robot, np.asarray(q, dtype=float), conv)
        for s, side in enumerate(SIDES):
            w = np.zeros(3)
            for j in range(4):
                w = w + kin["joint_axes"][4 * s + j] * qd[4 * s + j]
                if j >= 1:
                    n = f"{side}_{SEGMENTS[j - 1]}"
                    O = kin["link_rotation"][n]
                    T += 0.5 * float(w @ (O @ robot.link_inertia[n] @ O.T) @ w)
    return T


def potential_energy(robot: Robot, q, convention: str | None = None, gravity: float | None = None) -> float:
    """M g z_CoM (pelvis fixed, gravity along −z)."""
    g = robot.gravity if gravity is None else gravity
    return robot.total_mass * g * float(com(robot, q, convention)[2])


def lagrangian_inverse_dynamics(robot: Robot, q, qd, qdd, convention: str | None = None,
                                gravity: float | None = None, step: float = 1e-3) -> np.ndarray:
    """τ = d/dt ∂L/∂q̇ − ∂L/∂q for point masses with the pelvis fixed, in either convention.

    For point masses this is Σ m_i J_iᵀ (c̈_i + g ẑ), with c̈_i = J_i q̈ + J̇_i q̇. J_i q̈ and
    J_i q̇ come from the complex step (exact); J̇_i q̇ = d/ds [J_i(q + s q̇) q̇] from
    Richardson-extrapolated central differences (error ~ step⁴).
    """
    conv = convention or robot.convention
    g = robot.gravity if gravity is None else gravity
    if robot.has_inertia:
        raise NotImplementedError("the Lagrangian path models point masses only")
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    qdd = np.asarray(qdd, dtype=float)

    def coms(x):
        kin = forward_kinematics(robot, x, conv)
        return np.concatenate([kin["link_com"][k] for k in LINKS])

    def vel(x):  # J(x) q̇, all links stacked
        return _directional(coms, x, qd)

    def d_ds(h):
        return (vel(q + h * qd) - vel(q - h * qd)) / (2 * h)

    jdot_qd = (4 * d_ds(step / 2) - d_ds(step)) / 3
    acc = _directional(coms, q, qdd) + jdot_qd
    jac = link_com_jacobians(robot, q, conv)
    tau = np.zeros(8)
    for i, k in enumerate(LINKS):
        a = acc[3 * i:3 * i + 3] + np.array([0.0, 0.0, g])
        tau += robot.link_mass[k] * jac[k].T @ a
    return tau
