"""MuJoCo models (MJCF) of the leg and of the robot, generated from the geometry:
generated/mujoco/leg.xml and robot.xml (templates/leg.xml.jinja, robot.xml.jinja,
their shared macros in templates/mjcf.jinja).

Emission side, and pure: numbers in, text out (no MuJoCo here; the tests load the
files). The poses of the keyframes come from the derivation's own programs
evaluated numerically (derive.kinematics.numeric on the model's ``ik``,
``platform`` and ``dynamics`` programs), never from the generated code.

The model of one leg (docs/simulation.md):

* limb i: body ``lower_i`` at O_0i = b e_i, its frame turned by alpha_i about z
  (x along e_i, y along the limb-plane normal n_i, z up); hinge ``theta_i`` about
  its y axis: x turns to cos(theta) e_i - sin(theta) z, so the joint's value is
  pmleg's theta_i, same zero and sign. Body ``upper_i`` at the elbow (l1 along the
  lower link), hinge ``phi_i`` about the same axis: its value is the elbow angle
  **relative to the lower link, phi_i - theta_i** (pmleg's phi_i is absolute).
* the platform body (origin O7, axes u, v, w of R) hangs from limb 1's upper link
  by the ball joint ``ball_1`` at S_1; limbs 2 and 3 close their loops by
  ``connect`` equalities between the site ``S_i`` at the end of upper link i and
  the site ``P_i`` at p (cos beta_i, sin beta_i, 0) on the platform.
* inertias: a link turns about n_i only, so only its moment about that axis
  (i1, i2) enters its motion; the model gives it a slender rod's inertia, the same
  moment about the in-plane normal of the link and LINK_AXIAL_INERTIA along it.

Every number of the models that the geometry and robot files do not give (the
timestep, the connects' and the contacts' solref and solimp, leg.xml's servo gains
and foot, ...) was chosen for the default leg and is given to every leg in its own
units (:class:`Scaled`, derive/units.py): similar legs get similar models, the
default leg exactly the numbers chosen (docs/simulation.md: each, and why it scales
as it does).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from . import kinematics as kin
from . import templating
from .motion import rot_x, rot_y, rot_z
from .geometry import Geometry, GeometryError
from .robot import ASSEMBLY_MARGIN, LEGS, Robot, RobotError
from .units import in_units


@dataclass(frozen=True)
class Scaled:
    """A number chosen for the default leg, ``value``, in units of length^length
    mass^mass time^time: for a leg, ``of(leg)``, the same number in its units
    (units.in_units: exactly ``value`` for the default leg)."""
    value: float
    length: float = 0
    mass: float = 0
    time: float = 0

    def of(self, leg) -> float:
        return in_units(leg, self.value, self.length, self.mass, self.time)


#: The links' moment of inertia about their own axis, 1e-7 kg m^2 for the default leg (it never
#: enters the motion of the leg on its base: the links turn about the limb-plane normal only).
LINK_AXIAL_INERTIA = Scaled(1e-7, length=2, mass=1)
#: MuJoCo refuses a moving body whose mass or a principal moment is below mjMINVAL (1e-15): a
#: massless part (the geometry file's 0) is given this mass and these moments, 1e-9 kg and
#: 1e-14 kg m^2 for the default leg; and no mass or moment a model gives a body (these, or the
#: links' axial moment) is below MUJOCO_FLOOR, ten times mjMINVAL, whatever the leg's units
#: (a leg of 0.4 mm whose parts weigh 1 mg: its moments in its units are below mjMINVAL).
MUJOCO_MIN_MASS, MUJOCO_MIN_INERTIA = Scaled(1e-9, mass=1), Scaled(1e-14, length=2, mass=1)
MUJOCO_FLOOR = 1e-14
#: leg.xml's foot radius, 0.02 m for the default leg (robot.xml takes the robot file's), and
#: its servo gains, the default robot file's for the default leg: kp 100 N m/rad (a torque,
#: mass length^2 / time^2, per radian), kv 2 N m s/rad (a torque per radian per second).
LEG_FOOT_RADIUS = Scaled(0.02, length=1)
LEG_SERVO = {"kp": Scaled(100.0, length=2, mass=1, time=-2), "kv": Scaled(2.0, length=2, mass=1, time=-1)}
#: Simulation settings (docs/simulation.md: why): the timestep, 0.5 ms for the default leg, and
#: the solver's tolerance, 1e-12 for the default leg (MuJoCo compares it with the gradient of
#: its cost over the mean inertia: an acceleration, 1 / time^2).
OPTIONS = {"timestep": Scaled(0.0005, time=1), "integrator": "implicitfast", "solver": "Newton", "iterations": 100,
           "ls_iterations": 50, "tolerance": Scaled(1e-12, time=-2), "jacobian": "dense"}
#: The connects' and the contacts' solref (time constant, damping ratio) and solimp (dmin, dmax,
#: width, midpoint, power): the time constants are times, the widths lengths (of the violation
#: over which the impedance goes from dmin to dmax), the rest ratios. The contacts' are MuJoCo's
#: defaults for the default leg (robot.xml states them for every geom).
CONNECT = {"solref": (Scaled(0.002, time=1), 1.0), "solimp": (0.9999, 0.9999, Scaled(0.001, length=1), 0.5, 2.0)}
CONTACT = {"solref": (Scaled(0.02, time=1), 1.0), "solimp": (0.9, 0.95, Scaled(0.001, length=1), 0.5, 2.0)}
#: robot.xml's torsional and rolling friction (MuJoCo's, after the robot file's sliding friction):
#: torque per normal force, lengths, 0.005 m and 0.0001 m for the default leg.
FRICTION = (Scaled(0.005, length=1), Scaled(0.0001, length=1))
#: What the models draw (lengths, drawing only): the links' radius, the half-thickness of the
#: base ring and of the platform disc, the foot's and the joints' site radii, the ground's grid.
DRAWN = {"link_radius": Scaled(0.006, length=1), "disc": Scaled(0.004, length=1), "foot_site": Scaled(0.005, length=1),
         "site": Scaled(0.004, length=1), "grid": Scaled(0.05, length=1)}
#: Actuator groups: motors and servos can be disabled apart (MjModel.opt.disableactuator).
MOTOR_GROUP, SERVO_GROUP = 1, 2


def num(v) -> str:
    """A number with full precision (repr), no negative zero."""
    return repr(float(v) + 0.0)


def vec(*vals) -> str:
    return " ".join(num(v) for v in vals)


def quat(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    t = np.trace(R)
    k = int(np.argmax([t, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = np.array([s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4])
    q = q / np.linalg.norm(q)
    return -q if q[0] < 0 else q


def yaw_quat(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)])


def joint_qpos(theta, phi, pose, alpha_1: float) -> list:
    """MuJoCo's qpos of a leg at one configuration (theta, phi, pose = O7, psi), in the
    order of the joints in the model: theta_1, phi_1 - theta_1, ball_1 (w, x, y, z),
    theta_2, phi_2 - theta_2, theta_3, phi_3 - theta_3. The ball joint's quaternion is
    the platform's R relative to limb 1's upper link, whose frame is Rz(alpha_1)
    Ry(phi_1) in the base frame."""
    R = rot_x(pose[3]) @ rot_y(pose[4]) @ rot_z(pose[5])
    ball = quat((rot_z(alpha_1) @ rot_y(phi[0])).T @ R)
    rel = [math.remainder(phi[i] - theta[i], 2 * math.pi) for i in range(3)]
    return [theta[0], rel[0], *ball, theta[1], rel[1], theta[2], rel[2]]


@functools.lru_cache(maxsize=16)
def _numeric(prog, outputs: tuple):
    """kin.numeric of a program's outputs, built once per program and outputs (leg.xml
    and robot.xml evaluate the same ones)."""
    return kin.numeric(prog, list(outputs))


class LegState:
    """A leg's configuration at task points x (N, 3), from the derivation's programs:
    theta, phi, pose, Delta / (A^2 + B^2) per limb, and MuJoCo's qpos of the leg."""

    def __init__(self, model, x):
        g = model.geometry
        x = np.atleast_2d(np.asarray(x, dtype=float))
        prog, out = model.programs["ik"]
        keys = list(out["theta"]) + list(out["phi"]) + list(out["Delta"]) + list(out["R2"])
        with np.errstate(all="ignore"):
            vals = np.array(_numeric(prog, tuple(keys))(g.params(), x[:, 0], x[:, 1], x[:, 2]))
        self.theta, self.phi = vals[0:3].T, vals[3:6].T
        self.margin = (vals[6:9] / vals[9:12]).T               # sin^2(delta_i), 0 at type 1
        pprog, pout = model.programs["platform"]
        self.pose = np.array(_numeric(pprog, tuple(pout["pose"]))(g.params(), x[:, 0], x[:, 1], x[:, 2])).T
        self.x = x
        self.alpha = np.radians(g.limb_angles_deg)

    def rotation(self, k: int) -> np.ndarray:
        px, py, pz = self.pose[k, 3:6]
        return rot_x(px) @ rot_y(py) @ rot_z(pz)

    def qpos(self, k: int) -> list:
        """MuJoCo's qpos of the leg at point k (joint_qpos)."""
        return joint_qpos(self.theta[k], self.phi[k], self.pose[k], self.alpha[0])

    def coms(self, k: int, g: Geometry) -> list:
        """(mass, COM in the base frame) of the leg's seven moving bodies."""
        out = []
        zh = np.array([0.0, 0.0, 1.0])
        for i, a in enumerate(self.alpha):
            e = np.array([math.cos(a), math.sin(a), 0.0])
            u1 = math.cos(self.theta[k, i]) * e - math.sin(self.theta[k, i]) * zh
            u2 = math.cos(self.phi[k, i]) * e - math.sin(self.phi[k, i]) * zh
            out.append((g.m1, g.b * e + g.d1 * u1))
            out.append((g.m2, g.b * e + g.l1 * u1 + g.d2 * u2))
        w = self.rotation(k)[:, 2]
        out.append((g.mp, self.pose[k, 0:3] + g.dp * w))
        return out


def static_torques(model, x, f_foot) -> np.ndarray:
    """Actuator torques holding the leg at rest at x against gravity and the foot
    force f_foot (the derivation's dynamics program, evaluated numerically)."""
    prog, out = model.programs["dynamics"]
    x, f = np.atleast_2d(x).astype(float), np.atleast_2d(f_foot).astype(float)
    z = np.zeros(len(x))
    vals = _numeric(prog, tuple(out["tau"]))(model.geometry.params(), *x.T, z, z, z, z, z, z, *f.T, z, z, z)
    return np.array(vals).T


def home(model) -> np.ndarray:
    prog, out = model.programs["home"]
    return np.array([float(kin.numeric(prog, out["z_home"])(model.geometry.params())[0]), 0.0, 0.0])


def _assembles(model, x, what: str, source: str, key: str) -> LegState:
    st = LegState(model, x)
    margin = np.where(np.isfinite(st.margin), st.margin, -np.inf)
    if not float(margin.min()) >= ASSEMBLY_MARGIN:
        i = int(np.argmin(margin[0]))
        why = (f"limb {i + 1} cannot close (Delta_{i + 1} < 0)" if not st.margin[0, i] >= 0 else
               f"limb {i + 1} is at a type-1 singularity (sin^2 of its link angle {st.margin[0, i]:.3g} < "
               f"{ASSEMBLY_MARGIN:g})")
        raise GeometryError(key, f"{what} does not assemble: {why}; no MuJoCo model is written", source)
    return st


def least(g: Geometry) -> tuple[float, float, float]:
    """The links' axial moment, and the least mass and moment of a body, in the models of
    the leg g (each at least MUJOCO_FLOOR)."""
    return tuple(max(v.of(g), MUJOCO_FLOOR) for v in (LINK_AXIAL_INERTIA, MUJOCO_MIN_MASS, MUJOCO_MIN_INERTIA))


def _leg_bodies(g: Geometry, prefix: str, foot_radius: float, friction: str | None) -> dict:
    """What the macros of templates/mjcf.jinja print for one leg (all numbers as text)."""
    al, be = np.radians(g.limb_angles_deg), np.radians(g.platform_angles_deg)
    s, least_mass, least_moment = least(g)
    drawn = {k: num(v.of(g)) for k, v in DRAWN.items()}

    def link(length, com, mass, moment):
        return {"com": vec(com, 0, 0), "mass": num(max(mass, least_mass)),
                "inertia": vec(s, max(moment, least_moment), max(moment, s)), "length": num(length)}
    limbs = []
    for i in range(3):
        limbs.append({"k": i + 1, "pos": vec(g.b * math.cos(al[i]), g.b * math.sin(al[i]), 0.0),
                      "quat": vec(*yaw_quat(math.degrees(al[i]))),
                      "lower": link(g.l1, g.d1, g.m1, g.i1), "upper": link(g.l2, g.d2, g.m2, g.i2),
                      "platform_joint": vec(g.p * math.cos(be[i]), g.p * math.sin(be[i]), 0.0)})
    return {"prefix": prefix, "limbs": limbs,
            "platform": {"pos": vec(g.l2 - g.p * math.cos(be[0]), -g.p * math.sin(be[0]), 0.0),
                         "ball": limbs[0]["platform_joint"], "com": vec(0, 0, g.dp),
                         "mass": num(max(g.mp, least_mass)), "inertia": vec(*(max(i, least_moment) for i in g.ip)),
                         "radius": num(g.p), "leg_end": vec(0, 0, -g.leg), "foot_radius": num(foot_radius),
                         "friction": friction},
            "base_radius": num(g.b)} | drawn


def _common(g: Geometry) -> dict:
    """The options, the connects' and the contacts' settings and the actuator groups,
    in the units of the leg ``g``."""
    def value(v):
        return v.of(g) if isinstance(v, Scaled) else v
    o = {k: value(v) for k, v in OPTIONS.items()}
    return {"option": {"timestep": num(o["timestep"]), "integrator": o["integrator"], "solver": o["solver"],
                       "iterations": o["iterations"], "ls_iterations": o["ls_iterations"],
                       "tolerance": num(o["tolerance"]), "jacobian": o["jacobian"], "gravity": vec(0, 0, -g.g)},
            "connect": {k: vec(*map(value, v)) for k, v in CONNECT.items()},
            "contact": {k: vec(*map(value, v)) for k, v in CONTACT.items()},
            "drawn": {k: num(v.of(g)) for k, v in DRAWN.items()},
            "groups": {"motor": MOTOR_GROUP, "servo": SERVO_GROUP}}


def leg_xml(model, banner: dict) -> str:
    """generated/mujoco/leg.xml: the leg on a fixed base, keyframe ``home``."""
    g = model.geometry
    x = home(model)
    st = _assembles(model, x, f"the home pose x = ({x[0]:.6g} m, 0, 0)", g.source, "l1, l2, b, p")
    tau = static_torques(model, x, np.zeros(3))[0]
    key = {"qpos": vec(*st.qpos(0)), "ctrl": vec(*tau, *st.theta[0]), "z": num(x[0])}
    return templating.render("leg.xml.jinja", banner=banner, leg=_leg_bodies(g, "", LEG_FOOT_RADIUS.of(g), None),
                             servo={k: num(v.of(g)) for k, v in LEG_SERVO.items()}, torque_range=None,
                             key=key, **_common(g))


def stand(model, r: Robot) -> list[dict]:
    """The keyframe stand: every leg untilted with its foot on the ground, the body
    level at the stand height (inside the legs' stroke, robot.load's rule); the foot forces that hold the robot (vertical, the
    smallest that balance its weight about its centre of mass) and the torques that
    hold each leg with its foot force (the derivation's dynamics, evaluated). Per leg:
    its qpos, those torques (the motors' ctrl) and theta (the servos' targets)."""
    g = r.leg
    zf = r.foot_radius - r.stand_height - np.array([m.position[2] for m in r.mounts])    # foot centre, leg frame
    x = np.stack([zf + g.leg, np.zeros(4), np.zeros(4)], axis=1)
    st = LegState(model, x)                # inside the stroke: derive/robot.py checked the stand
    # the whole robot's centre of mass (body frame, x and y) and the feet (body frame)
    feet, mass_x = [], []
    for k, m in enumerate(r.mounts):
        Rz = rot_z(math.radians(m.yaw_deg))
        F = np.array(m.position) + Rz @ (st.pose[k, 0:3] + st.rotation(k) @ np.array([0, 0, -g.leg]))
        feet.append(F)
        mass_x += [(mm, np.array(m.position) + Rz @ c) for mm, c in st.coms(k, g)]
    total = r.body_mass + sum(mm for mm, _ in mass_x)
    com = sum(mm * c for mm, c in mass_x) / total          # the body's own COM is at its origin
    feet = np.array(feet)
    A = np.vstack([np.ones(4), feet[:, 0] - com[0], feet[:, 1] - com[1]])
    weight = total * g.g
    fz = A.T @ np.linalg.solve(A @ A.T, np.array([weight, 0.0, 0.0]))
    if weight > 0 and np.any(fz <= 0):          # without gravity there is nothing to hold
        raise RobotError("mounts", f"the feet at the stand cannot hold the robot: its centre of mass "
                         f"({com[0]:.4g}, {com[1]:.4g}) m lies outside the feet's support", r.source)
    tau = static_torques(model, x, np.stack([np.zeros(4), np.zeros(4), fz], axis=1))
    worst = float(np.max(np.abs(tau)))
    if worst > r.stall_torque:
        k, i = np.unravel_index(int(np.argmax(np.abs(tau))), tau.shape)
        raise RobotError("stall_torque", f"holding the stand needs {worst:.4g} N m at {LEGS[k]} theta_{i + 1}, "
                         f"more than the stall torque {r.stall_torque!r} N m", r.source)
    return [{"qpos": st.qpos(k), "tau": tau[k], "theta": st.theta[k]} for k in range(len(r.mounts))]


def robot_xml(model, r: Robot, banner: dict) -> str:
    """generated/mujoco/robot.xml: the body on a free joint, four legs, the ground,
    keyframe ``stand``."""
    g = r.leg
    held = stand(model, r)
    friction = vec(r.friction, *(f.of(g) for f in FRICTION))
    legs = []
    for m in r.mounts:
        leg = _leg_bodies(g, f"{m.name}_", r.foot_radius, friction)
        leg |= {"name": m.name, "mount": vec(*m.position), "yaw": vec(*yaw_quat(m.yaw_deg))}
        legs.append(leg)
    L, W, H = r.body_size
    M = r.body_mass
    body = {"half": vec(L / 2, W / 2, H / 2), "mass": num(M),
            "inertia": vec(M * (W * W + H * H) / 12, M * (L * L + H * H) / 12, M * (L * L + W * W) / 12),
            "height": num(r.stand_height)}
    qpos = [0.0, 0.0, r.stand_height, 1.0, 0.0, 0.0, 0.0] + [v for leg in held for v in leg["qpos"]]
    ctrl = [v for leg in held for v in list(leg["tau"]) + list(leg["theta"])]
    lim = num(r.stall_torque)
    return templating.render("robot.xml.jinja", banner=banner, legs=legs, body=body,
                   servo={"kp": num(r.servo_kp), "kv": num(r.servo_kv)}, torque_range=f"-{lim} {lim}",
                   friction=friction,
                   key={"qpos": vec(*qpos), "ctrl": vec(*ctrl)}, **_common(g))


def same_leg(r: Robot, g: Geometry) -> bool:
    """Whether the robot file's legs are the geometry being generated (the same file contents)."""
    return r.leg.sha256 == g.sha256 and r.leg.params() == g.params() and \
        (r.leg.limb_angles_deg, r.leg.platform_angles_deg) == (g.limb_angles_deg, g.platform_angles_deg)


def render(model, robot: Robot | None = None, geometry: Geometry | None = None) -> dict[str, str]:
    """mujoco/leg.xml, and mujoco/robot.xml when ``robot``'s legs are this geometry;
    raises GeometryError / RobotError (file, key, reason) before anything is written.
    ``geometry``: the models of another leg of the model's layout (the same limb and
    platform angles: the derivation's programs take the lengths, masses and g as
    values) instead of the model's own geometry."""
    if geometry is not None:
        if (geometry.limb_angles_deg, geometry.platform_angles_deg) != \
                (model.geometry.limb_angles_deg, model.geometry.platform_angles_deg):
            raise ValueError("the geometry's limb or platform angles are not the model's: derive its own model")
        model = replace(model, geometry=geometry)
    g = model.geometry
    files = {"mujoco/leg.xml": leg_xml(model, {"template": "leg.xml.jinja", "geometry": g.source})}
    if robot is not None:
        if not same_leg(robot, g):
            raise ValueError("the robot file's leg geometry is not the geometry being generated")
        files["mujoco/robot.xml"] = robot_xml(model, robot, {"template": "robot.xml.jinja", "geometry": g.source,
                                                             "robot": robot.source})
    return files
