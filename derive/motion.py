"""Planned motions of the robot through the generated C: the applications' common
part (``python -m derive gait`` and ``jump``).

A :class:`Plan` gives the body (pose, linear velocity and acceleration; its
orientation is constant) and the four feet (world positions, velocities and
accelerations, whether each stands, and the force the ground exerts on it) on a
time grid. :func:`evaluate` turns it into every leg's state, each quantity from
the generated library (generated/c, compiled and called through derive/binding.py):

- x from ``pmleg_body_ik`` (its theta too);
- xd = Jf^-1 dF/dt with Jf from ``pmleg_foot_jacobian``, and
  xdd = Jf^-1 (d2F/dt2 - d2F/dx2[xd, xd]), the last term the second difference of
  ``pmleg_foot`` along xd (the foot map is smooth: 1e-8 relative);
- thetad, thetadd from ``pmleg_joint_rates``;
- tau from ``pmleg_inverse_dynamics`` with the foot force in the leg's base frame.

The body is level and does not turn, so a leg's base only translates: its vertical
acceleration enters the inverse dynamics as gravity (g + a_z, exact); its
horizontal acceleration (the gait's speed ramp, at most 0.375 m/s^2 with the
defaults) is left out of the legs' own inertial torques (docs/gait.md). A sample whose status is not PMLEG_OK,
whose platform leaves the heights of the leg's untilted stroke (derive/robot.py
stroke: above the base the closed form's mirror image would close the limbs; a
tilted leg reaches a little beyond the stroke's ends, next to its singularities,
which the plans do not need), or where the Jacobian is nearly singular
(1/cond(J) < NEAR_SINGULAR, z scaled by l1 + l2), is a problem: :func:`problems` gathers them into segments (leg, time,
status, reason); the applications then write no CSV (a problem is never written as
NaN) and exit non-zero.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import api
from .binding import E_UNREACHABLE, OK, PmlegC, layout_problem, manifest, runtime_values
from .robot import LEGS, Robot, stroke

#: the CSV columns of the gait and the jump (docs/conventions.md), in this order
COLUMNS = ("t", "leg", "phase", "foot_x", "foot_y", "foot_z", "z", "psi_x", "psi_y", "zd", "psid_x", "psid_y",
           "zdd", "psidd_x", "psidd_y", "theta_1", "theta_2", "theta_3", "thetad_1", "thetad_2", "thetad_3",
           "thetadd_1", "thetadd_2", "thetadd_3", "f_x", "f_y", "f_z", "tau_1", "tau_2", "tau_3", "status")
UNITS = {"t": "s", "leg": "", "phase": "", "foot_x": "m", "foot_y": "m", "foot_z": "m", "z": "m", "psi_x": "rad",
         "psi_y": "rad", "zd": "m/s", "psid_x": "rad/s", "psid_y": "rad/s", "zdd": "m/s^2", "psidd_x": "rad/s^2",
         "psidd_y": "rad/s^2", **{f"theta_{i}": "rad" for i in (1, 2, 3)},
         **{f"thetad_{i}": "rad/s" for i in (1, 2, 3)}, **{f"thetadd_{i}": "rad/s^2" for i in (1, 2, 3)},
         "f_x": "N", "f_y": "N", "f_z": "N", **{f"tau_{i}": "N m" for i in (1, 2, 3)}, "status": ""}
DOCS = {"foot_x": "foot centre in the leg's base frame", "z": "task coordinates x = (z, psi_x, psi_y)",
        "f_x": "force the ground exerts on the foot, in the leg's base frame",
        "tau_1": "actuator torque, positive increasing theta_i", "phase": "stance or swing",
        "status": "pmleg status of the sample (0 = PMLEG_OK)"}
STATUS_NAMES = {value: f"PMLEG_{name}" for name, value, _ in api.STATUSES}
#: a sample is near a singularity where 1/cond(J diag(l1 + l2, 1, 1)) is below this (inverse_condition):
#: for the report's leg the samples that 2e-3 of the measure before (which divided J's z column by
#: l1 + l2 = 0.4 m, 0.4^2 = 1 / 6.25 of this one there) called so, within 1 %
NEAR_SINGULAR = 0.0125
#: the step of the second difference of the foot map along xd: |h xd|_inf = FOOT_STEP
FOOT_STEP = 1e-4


#: the report's robot (geometry/robot.toml, its legs geometry/default.toml), whose figures the
#: applications' defaults were chosen on: its hips' height at the stand [m] and its g [m/s^2]
#: (its legs' stroke is that of geometry.PARAMETERS' defaults, reference_units)
REFERENCE_LENGTH, REFERENCE_G = 0.45, 9.81


@dataclass(frozen=True)
class Units:
    """A robot's own units, in which the applications' defaults are given
    (docs/gait.md): the untilted legs' vertical ``stroke`` S [m] (robot.stroke), the
    leg length L [m] (the hips' height at the stand: stand_height plus the mounts'
    height, their mean), and the g of its time scale [m/s^2] (the legs' g, or
    REFERENCE_G where that is 0: without gravity the time scale is the report's
    robot's under its g)."""
    stroke: float
    length: float
    g: float

    @property
    def time(self) -> float:
        """sqrt(L / g) [s]: a stride period goes as it (Froude)."""
        return math.sqrt(self.length / self.g)

    @property
    def speed(self) -> float:
        """sqrt(g L) [m/s]: a walking speed goes as it (Froude)."""
        return math.sqrt(self.g * self.length)


def units(robot: Robot) -> Units:
    deep, high = stroke(robot.leg)
    length = robot.stand_height + sum(m.position[2] for m in robot.mounts) / len(robot.mounts)
    return Units(high - deep, length, robot.leg.g if robot.leg.g > 0 else REFERENCE_G)


def reference_units() -> Units:
    """The report's robot's units: its legs' stroke (0.3015 m), its hips' height
    REFERENCE_LENGTH, REFERENCE_G."""
    from .geometry import PARAMETERS, STRUCTURAL, from_mapping
    leg = from_mapping({k: list(v) for k, _, v in STRUCTURAL} | {p.key: list(p.default) if p.size > 1 else p.default
                                                                  for p in PARAMETERS})
    deep, high = stroke(leg)
    return Units(high - deep, REFERENCE_LENGTH, REFERENCE_G)


def in_units(robot: Robot, reference: float, unit: str) -> float:
    """A default of the report's robot (``reference``, in its units) in the robot's own:
    times the ratio of the two robots' ``unit`` ("stroke", "length", "time" or
    "speed"); exactly ``reference`` for the report's robot."""
    return reference * (getattr(units(robot), unit) / getattr(reference_units(), unit))


class MotionError(ValueError):
    """Options or a robot the application cannot plan with (one message, nothing written)."""


def need(ok: bool, name: str, rule: str, value) -> None:
    """MotionError naming the command-line option ``name`` (``--name-with-dashes``) unless ok."""
    if not ok:
        raise MotionError(f"--{name.replace('_', '-')} {value!r}: {rule}")


def need_finite(options, skip=()) -> None:
    """Every numeric option of a dataclass of options (None: its default) finite."""
    from dataclasses import asdict
    for k, v in asdict(options).items():
        if k not in skip and v is not None:
            need(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v), k,
                 "must be a finite number", v)


@dataclass
class Plan:
    t: np.ndarray              # (N,) [s]
    body: np.ndarray           # (N, 6) x, y, z [m], roll, pitch, yaw [rad] (orientation constant)
    body_v: np.ndarray         # (N, 3) [m/s]
    body_a: np.ndarray         # (N, 3) [m/s^2]
    feet: np.ndarray           # (N, 4, 3) world [m]
    feet_v: np.ndarray         # (N, 4, 3)
    feet_a: np.ndarray         # (N, 4, 3)
    stance: np.ndarray         # (N, 4) bool
    force: np.ndarray          # (N, 4, 3) the ground on each foot, world [N]


@dataclass
class Motion:
    """Every leg's state along a plan: arrays (N, 4, 3) unless said, legs in LEGS order."""
    plan: Plan
    foot: np.ndarray           # foot centre in the leg's base frame
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    theta: np.ndarray
    thetad: np.ndarray
    thetadd: np.ndarray
    f: np.ndarray              # ground force on the foot, leg's base frame
    tau: np.ndarray
    status: np.ndarray         # (N, 4) int
    reason: np.ndarray         # (N, 4) str: why the sample is a problem ("" if it is not)
    inv_cond: np.ndarray = field(default=None)      # (N, 4) 1/cond(J D), inverse_condition


# --- the library and the robot -------------------------------------------------------------------
def library(generated: Path, robot: Robot) -> PmlegC:
    """The generated C library of ``generated`` (compiled once, cached), checked to be
    of the robot's leg layout (its lengths and masses are runtime values)."""
    generated = Path(generated)
    if not (generated / "manifest.json").is_file():
        raise MotionError(f"{generated} holds no generated library (manifest.json): run make generate first")
    why = layout_problem(manifest(generated), robot.leg)
    if why:
        raise MotionError(f"{generated}: {why} (then --generated DIR)")
    return PmlegC(generated)


def leg_struct(lib, geometry):
    """The C geometry struct of a leg geometry (derive.geometry.Geometry)."""
    return lib.geometry(**runtime_values(geometry))


def robot_struct(lib, robot: Robot):
    leg = leg_struct(lib, robot.leg)
    return lib.robot(legs=[leg] * 4, mount=[m.position for m in robot.mounts],
                     yaw=[math.radians(m.yaw_deg) for m in robot.mounts])


def leg_com(lib, geometry, g, x) -> np.ndarray:
    """(N, 3): the centre of mass of a leg's moving parts (three lower and three upper
    links, the platform body) in its base frame at task points x (N, 3), from the
    generated pmleg_ik (theta, phi) and pmleg_platform (O7, R); positions as
    docs/conventions.md: the lower link's COM d1 along it from O_0i = b e_i, the
    upper link's d2 along it from the elbow O_ij, the platform body's dp along w
    from O7. NaN where a call fails."""
    s1, (theta, phi) = lib.run("pmleg_ik", g, [x], [3, 3])
    s2, (pose,) = lib.run("pmleg_platform", g, [x], [6])
    a = np.radians(np.asarray(geometry.limb_angles_deg, dtype=float))
    e = np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)                    # (3 limbs, 3)
    zhat = np.array([0.0, 0.0, 1.0])

    def along(angle):                       # cos(angle) e_i - sin(angle) z, (N, 3 limbs, 3)
        return np.cos(angle)[:, :, None] * e[None] - np.sin(angle)[:, :, None] * zhat
    base = g.b * e[None]
    lower = base + g.d1 * along(theta)
    upper = base + g.l1 * along(theta) + g.d2 * along(phi)
    psi_x, psi_y = pose[:, 3], pose[:, 4]
    w = np.stack([np.sin(psi_y), -np.sin(psi_x) * np.cos(psi_y), np.cos(psi_x) * np.cos(psi_y)],
                 axis=1)                    # R e_z for R = Rx(psi_x) Ry(psi_y) Rz(psi_z)
    plat = pose[:, :3] + g.dp * w
    mass = 3 * g.m1 + 3 * g.m2 + g.mp
    com = (g.m1 * lower.sum(axis=1) + g.m2 * upper.sum(axis=1) + g.mp * plat) / mass
    return np.where(((s1 == 0) & (s2 == 0))[:, None], com, np.nan)


def untilted(robot: Robot, body_height) -> np.ndarray:
    """(N, 4, 3): each leg's task point x = (z, 0, 0) that puts its foot sphere on the
    ground under the level body at the body heights (N,): the untilted foot is
    ``leg`` below O7 (F = O7 - leg z), its centre ``foot_radius`` above the ground."""
    h = np.atleast_1d(np.asarray(body_height, dtype=float))
    x = np.zeros((len(h), 4, 3))
    for k, m in enumerate(robot.mounts):
        x[:, k, 0] = robot.leg.leg - (h + m.position[2] - robot.foot_radius)
    return x


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (docs/conventions.md, the robot)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def leg_rotations(robot: Robot, body_rpy) -> list[np.ndarray]:
    """Per leg, the matrix taking world vectors to the leg's base frame: Rz(yaw_k)^T R^T."""
    R = rotation(*body_rpy)
    return [rotation(0.0, 0.0, math.radians(m.yaw_deg)).T @ R.T for m in robot.mounts]


# --- evaluation --------------------------------------------------------------------------------
def evaluate(lib, robot: Robot, plan: Plan) -> Motion:
    """Every leg's state along the plan, through the generated C (module docstring)."""
    n = len(plan.t)
    rpy = plan.body[0, 3:]
    if not np.all(plan.body[:, 3:] == rpy):
        raise MotionError("the body's orientation must be constant along a plan")
    rs = robot_struct(lib, robot)
    g = rs.leg[0]
    st_ik, (x12, th12, st4) = lib.run("pmleg_body_ik", rs, [plan.body, plan.feet.reshape(n, 12)], [12, 12, 4],
                                      fill=0.0)
    status = st4.astype(int)
    shape = (n, 4, 3)
    res = {k: np.zeros(shape) for k in ("foot", "xd", "xdd", "thetad", "thetadd", "f", "tau")}
    x, theta = x12.reshape(shape), th12.reshape(shape)
    reason = np.full((n, 4), "", dtype=object)
    inv_cond = np.zeros((n, 4))
    deep, high = stroke(robot.leg)
    for k, M in enumerate(leg_rotations(robot, rpy)):
        good = status[:, k] == OK
        reason[~good, k] = "pmleg_body_ik"
        out = good & ((x[:, k, 0] <= deep) | (x[:, k, 0] >= high))
        status[out, k], reason[out, k] = E_UNREACHABLE, outside_stroke(robot)
        good &= ~out
        xs = np.where(good[:, None], x[:, k], home_point(g))
        dF = (plan.feet_v[:, k] - plan.body_v) @ M.T
        d2F = (plan.feet_a[:, k] - plan.body_a) @ M.T
        s1, (F,) = lib.run("pmleg_foot", g, [xs], [3])
        s2, (Jf,) = lib.run("pmleg_foot_jacobian", g, [xs], [9])
        Jf = Jf.reshape(n, 3, 3)
        ok = (s1 == OK) & (s2 == OK) & np.all(np.isfinite(Jf), axis=(1, 2))
        Jf_safe = np.where(ok[:, None, None], Jf, np.eye(3))
        xd = np.linalg.solve(Jf_safe, dF[:, :, None])[:, :, 0]
        h = FOOT_STEP / np.maximum(np.abs(xd).max(axis=1), 1e-12)
        sp_, (Fp,) = lib.run("pmleg_foot", g, [xs + h[:, None] * xd], [3])
        sm, (Fm,) = lib.run("pmleg_foot", g, [xs - h[:, None] * xd], [3])
        curv = (Fp - 2.0 * F + Fm) / (h * h)[:, None]
        xdd = np.linalg.solve(Jf_safe, (d2F - curv)[:, :, None])[:, :, 0]
        s3, (thd, thdd) = lib.run("pmleg_joint_rates", g, [xs, xd, xdd], [3, 3])
        fl = plan.force[:, k] @ M.T
        s4, tau = _inverse_dynamics(lib, g, xs, xd, xdd, fl, (plan.body_a @ M.T)[:, 2])
        inv_cond[:, k] = inverse_condition(lib, g, xs)
        for s, what in ((np.where(ok & (sp_ == OK) & (sm == OK), OK, -3), "pmleg_foot_jacobian"),
                        (s3, "pmleg_joint_rates"), (s4, "pmleg_inverse_dynamics")):
            bad = good & (s != OK)
            status[bad, k], reason[bad, k] = s[bad], what
            good &= ~bad
        near = good & (inv_cond[:, k] < NEAR_SINGULAR)
        status[near, k] = -3
        reason[near, k] = f"near a singularity (1/cond(J) < {NEAR_SINGULAR:g})"
        for name, v in (("foot", F), ("xd", xd), ("xdd", xdd), ("thetad", thd), ("thetadd", thdd), ("f", fl),
                        ("tau", tau)):
            res[name][:, k] = np.where(status[:, k, None] == OK, v, 0.0)
    return Motion(plan, res["foot"], np.where(status[:, :, None] == OK, x, 0.0), res["xd"], res["xdd"],
                  np.where(status[:, :, None] == OK, theta, 0.0), res["thetad"], res["thetadd"], res["f"],
                  res["tau"], status, reason, inv_cond)


def outside_stroke(robot: Robot) -> str:
    """The reason of a sample whose platform leaves the untilted stroke's heights."""
    deep, high = stroke(robot.leg)
    return (f"outside the leg's stroke: its platform above z = {high:.4g} m or below {deep:.4g} m in its base frame, "
            "the untilted stroke's ends")


def inverse_condition(lib, g, x) -> np.ndarray:
    """(N,): 1/cond(J D) of pmleg_jacobian at task points x (N, 3), D = diag(l1 + l2,
    1, 1): z in units of the links' span, so that J D is free of units and alike for
    legs of every size (0 where pmleg_jacobian fails)."""
    s, (J,) = lib.run("pmleg_jacobian", g, [x], [9])
    J = J.reshape(len(x), 3, 3)
    J[:, :, 0] *= g.l1 + g.l2
    with np.errstate(invalid="ignore", divide="ignore"):
        sv = np.linalg.svd(np.where(np.isfinite(J), J, 0.0), compute_uv=False)
        return np.where(s == OK, sv[:, -1] / sv[:, 0], 0.0)


def _inverse_dynamics(lib, g, x, xd, xdd, f, base_az):
    """pmleg_inverse_dynamics with the base's vertical acceleration a_z (in the leg's
    frame) as gravity: in a base translating with acceleration a every part feels
    -m a besides its weight, exactly what gravity g + a_z does when a is vertical
    (the horizontal part, the gait's speed ramp, is left out: module docstring)."""
    status = np.full(len(x), OK)
    tau = np.zeros((len(x), 3))
    for a in np.unique(base_az):
        sel = base_az == a
        ga = g
        if a != 0.0:
            ga = type(g).from_buffer_copy(g)
            ga.g = g.g + a
        s, (t,) = lib.run("pmleg_inverse_dynamics", ga, [x[sel], xd[sel], xdd[sel], f[sel]], [3])
        status[sel], tau[sel] = s, t
    return status, tau


def home_point(g) -> np.ndarray:
    """A harmless stand-in task point for samples whose body_ik failed (never written)."""
    r = g.b - g.p
    z = -(math.sqrt((g.l1 + g.l2) ** 2 - r * r) + math.sqrt(max(0.0, (g.l2 - g.l1) ** 2 - r * r))) / 2
    return np.array([z, 0.0, 0.0])


def problems(motion: Motion) -> list[dict]:
    """The samples that are not PMLEG_OK, as segments: leg, first and last time, status, reason."""
    t = motion.plan.t
    out = []
    for k, leg in enumerate(LEGS):
        bad = motion.status[:, k] != 0
        i = 0
        while i < len(t):
            if not bad[i]:
                i += 1
                continue
            j = i
            while j + 1 < len(t) and bad[j + 1] and motion.reason[j + 1, k] == motion.reason[i, k]:
                j += 1
            out.append({"leg": leg, "t_start_s": float(t[i]), "t_end_s": float(t[j]),
                        "status": STATUS_NAMES.get(int(motion.status[i, k]), str(int(motion.status[i, k]))),
                        "reason": str(motion.reason[i, k])})
            i = j + 1
    return sorted(out, key=lambda p: (p["t_start_s"], LEGS.index(p["leg"])))


def describe(p: dict) -> str:
    return (f"leg {p['leg']}, t = {p['t_start_s']:.4f} .. {p['t_end_s']:.4f} s: {p['status']} "
            f"({p['reason']})")


# --- output ------------------------------------------------------------------------------------
def rows(motion: Motion):
    """The CSV rows, time-major (one per time step per leg, legs in LEGS order)."""
    m, p = motion, motion.plan
    for i, t in enumerate(p.t):
        for k, leg in enumerate(LEGS):
            vals = [t, leg, "stance" if p.stance[i, k] else "swing", *m.foot[i, k], *m.x[i, k], *m.xd[i, k],
                    *m.xdd[i, k], *m.theta[i, k], *m.thetad[i, k], *m.thetadd[i, k], *m.f[i, k], *m.tau[i, k],
                    int(m.status[i, k])]
            yield [repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in vals]


def csv_text(motion: Motion) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    w.writerows(rows(motion))
    return buf.getvalue()


def read_csv(path) -> dict:
    """A written CSV as columns: floats, except leg and phase (str) and status (int)."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        head = next(r)
        data = list(r)
    cols = {}
    for j, name in enumerate(head):
        v = [row[j] for row in data]
        cols[name] = np.array(v) if name in ("leg", "phase") else \
            np.array(v, dtype=int) if name == "status" else np.array(v, dtype=float)
    return cols


def envelope(robot: Robot, tau: np.ndarray, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(inside, margin) of torque-speed samples against the robot's linear motor envelope
    |tau| / stall + |omega| / no_load <= 1 (margin = 1 minus that sum: > 0 inside)."""
    use = np.abs(tau) / robot.stall_torque + np.abs(speed) / robot.no_load_speed
    return use <= 1.0, 1.0 - use


def actuators(robot: Robot, motion: Motion) -> dict:
    """Per actuator index 1..3, over the four legs: peak and RMS torque, peak speed,
    peak power, and the envelope (every sample inside, the smallest margin)."""
    out = {}
    for i in range(3):
        tau, w = motion.tau[:, :, i], motion.thetad[:, :, i]
        inside, margin = envelope(robot, tau, w)
        out[str(i + 1)] = {"peak_torque_Nm": float(np.abs(tau).max()), "rms_torque_Nm": float(np.sqrt(np.mean(tau ** 2))),
                           "peak_speed_rpm": float(np.abs(w).max() * 60.0 / (2.0 * math.pi)),
                           "peak_power_W": float(np.abs(tau * w).max()),
                           "inside_envelope": bool(inside.all()), "margin": float(margin.min())}
    return out


def columns_doc() -> dict:
    return {c: {"unit": UNITS[c], **({"meaning": DOCS[c]} if c in DOCS else {})} for c in COLUMNS}


def finish(out_dir, what: str, motion: "Motion", info: dict, figure) -> int:
    """An application's output: DIR/<what>.csv, <what>.json (``info``) and <what>.png
    (``figure``, a callable writing it), exit code 0; with problems (info["problems"])
    the JSON alone, exit code 1."""
    names = tuple(f"{what}.{ext}" for ext in ("csv", "json", "png"))
    text = json.dumps(info, indent=2) + "\n"
    if info["problems"]:
        write(out_dir, {names[1]: text}, stale=names)
        return 1
    write(out_dir, {names[0]: csv_text(motion), names[1]: text, names[2]: figure})
    return 0


def write(out_dir, files: dict, stale=()) -> None:
    """Write ``files`` (name -> str or bytes, or a callable writing the file given its
    path) into ``out_dir``, all or nothing: into a fresh staging folder beside it first
    (derive/staging.py: locked while this process lives, and a killed run's cleared by
    the next), then moved in name by name; the names in ``stale`` (an earlier run's
    outputs that this one does not write) are removed; other files in ``out_dir`` are
    left alone."""
    from .staging import Staging
    out_dir = Path(out_dir)
    staging = Staging(out_dir)
    tmp = staging.path
    try:
        for name, content in files.items():
            path = tmp / name
            if callable(content):
                content(path)
            elif isinstance(content, bytes):
                path.write_bytes(content)
            else:
                path.write_text(content)
        out_dir.mkdir(exist_ok=True)
        for name in stale:
            if name not in files and (out_dir / name).is_file():
                (out_dir / name).unlink()
        for name in files:
            os.replace(tmp / name, out_dir / name)
    finally:
        staging.discard()
