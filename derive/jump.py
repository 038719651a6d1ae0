"""``python -m derive jump``: a vertical push-off of the robot from a squat to
take-off, planned in the world and carried to every joint through the generated C
(derive/motion.py); the motor sizing of docs/motor-sizing.md.

The plan:

- the body level, straight above its start; all four feet on the ground below
  their hips at the take-off height (derive/gait.py ``neutral_feet``), where they
  stay: the legs are untilted all along and only their z changes;
- the body starts at rest in the squat, ``squat`` below the take-off height, and
  rises to the take-off height; the ground force, vertical, a quarter on each foot,
  moves the robot's centre of mass, which is not the body's: the feet and the
  platforms stay on the ground and the links move at a fraction of the body's
  speed (:class:`Centre`, the legs' centres of mass from the generated C). The
  centre of mass rises from its squat height to its take-off height and leaves
  with v = sqrt(2 g h) (h = ``height``, its rise in a ballistic flight); the body
  goes where it puts the centre of mass. With u = t / T the fraction of the push
  (T its duration) the total force is m g f(u) (m = ``mass``), f the profile:

  * ``constant`` (the report's assumption): f = 1 + h / s, so the total is the
    report's m g (h + s) / s from the first sample to take-off (s the centre of
    mass's rise: the body's for massless legs), and T = 2 s / v;
  * ``smooth``: f rises from 1 (the squat at rest) to a plateau 1 + k over the
    first ``ramp`` of the push and falls from it to 0 over the last ``ramp``, each
    ramp the quintic 10 x^3 - 15 x^4 + 6 x^5: the body's acceleration and the
    foot loads are continuous, start at rest and end unloaded at take-off, so a
    position servo can follow the push. k and T are those that end the push at
    the take-off height with the take-off speed (a quadratic in k).

The take-off height (``takeoff_height``, the body frame's origin above the ground)
defaults to the one that centres the push in the legs' untilted stroke (the body
heights between the two type-1 singularities, :func:`stroke`): the robot file's
stand height is too low for the report's 0.2 m squat (docs/motor-sizing.md).
``massless`` gives the legs zero masses and inertias (the test against the
report's estimate). The body's vertical acceleration enters each leg's inverse
dynamics as gravity (derive/motion.py).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np
from numpy.polynomial import Polynomial

from . import gait
from . import motion as mo
from .robot import Robot

PROFILES = ("smooth", "constant")
#: the quintic smoothstep S(x), 0 -> 1 with zero slope and curvature at both ends
SMOOTHSTEP = Polynomial([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])


#: the report's jump (its section "Motor Sizing"): squat [m] and jump height [m] of its robot,
#: whose legs' stroke is 0.3015 m; for a robot they are in_units of its stroke (defaults())
SQUAT, HEIGHT = 0.2, 0.5


@dataclass(frozen=True)
class Options:
    mass: float | None = None           # kg, the whole robot; default: the robot file's mass
    squat: float | None = None          # m, body's rise from the squat to take-off; default: defaults()
    height: float | None = None         # m, the centre of mass's rise in flight above take-off; default: defaults()
    takeoff_height: float | None = None  # m, body frame origin above the ground at take-off (default: centred)
    profile: str = "smooth"             # "smooth" or "constant" (module docstring)
    ramp: float = 0.25                  # fraction of the push of each ramp of the smooth profile
    rate: float = 2000.0                # Hz, samples per second
    massless: bool = False              # legs of zero masses and inertias

    def checked(self, robot: Robot) -> "Options":
        """The options with the defaults filled in (defaults()); MotionError naming the option."""
        need = mo.need
        mo.need_finite(self, skip=("profile", "massless"))
        need(self.profile in PROFILES, "profile", "must be one of " + ", ".join(PROFILES), self.profile)
        need(isinstance(self.massless, bool), "massless", "must be true or false", self.massless)
        need(self.mass is None or self.mass > 0, "mass", "must be > 0", self.mass)
        need(self.squat is None or self.squat > 0, "squat", "must be > 0", self.squat)
        need(self.height is None or self.height > 0, "height", "must be > 0", self.height)
        need(self.takeoff_height is None or self.takeoff_height > robot.foot_radius, "takeoff_height",
             f"must be above the foot radius {robot.foot_radius} m", self.takeoff_height)
        need(0.0 < self.ramp <= 0.5, "ramp", "must be in (0, 0.5] (each ramp a fraction of the push)", self.ramp)
        need(self.rate > 0, "rate", "must be > 0", self.rate)
        o = replace(self, **{k: v for k, v in defaults(robot).items() if getattr(self, k) is None})
        o = replace(o, takeoff_height=default_takeoff(robot, o.squat) if o.takeoff_height is None
                    else o.takeoff_height)
        g = robot.leg.g
        need(g > 0, "height", f"needs gravity: the leg geometry's g is {g!r}", o.height)
        T = push(o, g)[1]
        need(self.rate * T >= 8, "rate", f"must give at least 8 samples over the push of {T:.4g} s", self.rate)
        return o


def defaults(robot: Robot) -> dict:
    """The mass, squat and jump height of a robot that gives none: the robot file's
    mass; the report's squat and jump height (SQUAT, HEIGHT) in the robot's own
    units (motion.in_units: as its legs' stroke S, 0.663 S and 1.658 S; exactly the
    report's 0.2 m and 0.5 m for its robot)."""
    return {"mass": robot.mass, "squat": mo.in_units(robot, SQUAT, "stroke"),
            "height": mo.in_units(robot, HEIGHT, "stroke")}


# --- the legs' stroke ------------------------------------------------------------------------------
def stroke(robot: Robot) -> tuple[float, float]:
    """The body heights (origin above the ground) between which every untilted leg
    reaches the ground from inside its stroke (derive/robot.py stroke: its platform
    below the base between the two type-1 singularities)."""
    return robot.stroke_heights()


def default_takeoff(robot: Robot, squat: float) -> float:
    """The take-off height that centres a push of ``squat`` in the stroke."""
    lo, hi = stroke(robot)
    return (lo + hi) / 2 + squat / 2


# --- the push ----------------------------------------------------------------------------------
def _pieces(o: Options, k: float) -> list:
    """The profile f(u) = F / (m g) as pieces (u0, u1, polynomial in u)."""
    if o.profile == "constant":
        return [(0.0, 1.0, Polynomial([1.0 + k]))]
    r = o.ramp
    up = 1.0 + k * SMOOTHSTEP(Polynomial([0.0, 1.0 / r]))
    down = (1.0 + k) * SMOOTHSTEP(Polynomial([1.0 / r, -1.0 / r]))
    pieces = [(0.0, r, up)]
    if r < 0.5:
        pieces.append((r, 1.0 - r, Polynomial([1.0 + k])))
    return pieces + [(1.0 - r, 1.0, down)]


def _integral(pieces, at0: float = 0.0) -> list:
    """The pieces of the integral from 0 of piecewise polynomials (continuous)."""
    out, c = [], at0
    for u0, u1, p in pieces:
        q = p.integ(lbnd=u0, k=c)
        out.append((u0, u1, q))
        c = float(q(u1))
    return out


def _value(pieces, u) -> np.ndarray:
    u = np.asarray(u, dtype=float)
    out = np.zeros_like(u)
    for j, (u0, u1, p) in enumerate(pieces):
        sel = (u >= u0) & ((u < u1) if j < len(pieces) - 1 else (u <= u1))
        out[sel] = p(u[sel])
    return out


def _integrals(o: Options, k: float) -> tuple[list, list, list, list]:
    """The profile f of level k, its excess f - 1 over the weight and that excess
    integrated once and twice from u = 0 (pieces, as _pieces)."""
    f = _pieces(o, k)
    excess = [(u0, u1, p - 1.0) for u0, u1, p in f]
    once = _integral(excess)
    return f, excess, once, _integral(once)


def _moments(o: Options, k: float) -> tuple[float, float]:
    """I1 = int_0^1 (f - 1) du and I2 = int_0^1 (1 - u) (f - 1) du: v = g T I1, s = g T^2 I2."""
    _, _, once, twice = _integrals(o, k)
    return float(once[-1][2](1.0)), float(twice[-1][2](1.0))


def push(o: Options, g: float) -> tuple[float, float, float]:
    """(k, T, v): the profile's level k (f's plateau 1 + k), the push's duration T [s]
    and the take-off speed v [m/s] that rise the body by ``squat`` from rest and
    then by ``height`` in flight."""
    s, h = o.squat, o.height
    v = math.sqrt(2.0 * g * h)
    (b1, b2), (c1, c2) = _moments(o, 0.0), _moments(o, 1.0)
    a1, a2 = c1 - b1, c2 - b2                       # I1 = a1 k + b1, I2 = a2 k + b2 (linear in k)
    # s / v^2 = I2 / (g I1^2)  <=>  s I1^2 = 2 h I2
    roots = np.roots([s * a1 * a1, 2 * s * a1 * b1 - 2 * h * a2, s * b1 * b1 - 2 * h * b2])
    good = [float(r.real) for r in roots if abs(r.imag) < 1e-12 and a1 * r.real + b1 > 0 and a2 * r.real + b2 > 0]
    if not good:
        raise mo.MotionError(f"--height {h!r} with --squat {s!r}: no push of the {o.profile} profile reaches them")
    k = max(good)
    return k, v / (g * (a1 * k + b1)), v


def body_motion(o: Options, g: float, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Body height [m], vertical speed, acceleration and the profile f at times t of the push."""
    k, T, _ = push(o, g)
    f, excess, once, twice = _integrals(o, k)
    u = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)
    z0 = o.takeoff_height - o.squat
    return z0 + g * T * T * _value(twice, u), g * T * _value(once, u), g * _value(excess, u), _value(f, u)


def leg_robot(robot: Robot, o: Options) -> Robot:
    """The robot whose legs the plan is evaluated with (massless: zero masses and inertias)."""
    if not o.massless:
        return robot
    return replace(robot, leg=replace(robot.leg, m1=0.0, m2=0.0, mp=0.0, i1=0.0, i2=0.0, ip=(0.0, 0.0, 0.0)))


class Centre:
    """The robot's centre of mass height as a function of the body height z_b during
    the push (feet fixed on the ground, legs untilted): Z(z_b) = z_b + sum over the
    legs of m_leg / m (mount z + the leg's COM z in its base frame, derive/motion.py
    leg_com), the body's own COM at its frame's origin. Z is smooth and increasing
    in z_b; its derivatives by central differences (step STEP)."""

    STEP = 1e-4

    def __init__(self, lib, robot: Robot, mass: float):
        self.lib, self.robot, self.mass = lib, robot, mass
        self.g = mo.leg_struct(lib, robot.leg)
        self.m_leg = robot.leg_mass

    def __call__(self, zb) -> np.ndarray:
        zb = np.atleast_1d(np.asarray(zb, dtype=float))
        out = zb.copy()
        if self.m_leg == 0.0:
            return out
        x = mo.untilted(self.robot, zb)
        for k, m in enumerate(self.robot.mounts):
            c = mo.leg_com(self.lib, self.robot.leg, self.g, x[:, k])
            out += self.m_leg / self.mass * (m.position[2] + c[:, 2])
        return out

    def slopes(self, zb):
        h = self.STEP
        p, c, q = self(zb + h), self(zb), self(zb - h)
        return (p - q) / (2 * h), (p - 2 * c + q) / (h * h)

    def body(self, Z, guess) -> np.ndarray:
        """The body heights whose centre of mass is at Z (Newton from guess)."""
        zb, h = np.array(guess, dtype=float), self.STEP
        for _ in range(30):
            step = (self(zb) - Z) / ((self(zb + h) - self(zb - h)) / (2 * h))      # slopes' first, without its c
            zb -= step
            if np.abs(step).max() < 1e-13:
                break
        return zb


def com_push(lib, robot: Robot, o: Options) -> tuple[Options, "Centre"]:
    """The options of the centre of mass's push: it rises from its height in the squat
    to its height at take-off (the body by ``squat``) and leaves with sqrt(2 g h)."""
    if o.mass <= 4 * robot.leg_mass:
        raise mo.MotionError(f"--mass {o.mass!r}: must be more than the four legs' moving parts "
                             f"({4 * robot.leg_mass:.4g} kg)")
    centre = Centre(lib, robot, o.mass)
    z1 = o.takeoff_height
    Z0, Z1 = centre([z1 - o.squat, z1])
    if not np.isfinite(Z0) or not np.isfinite(Z1):
        return o, None          # a leg cannot reach an end of the push: planned as the body's, a problem (evaluate)
    return replace(o, squat=float(Z1 - Z0)), centre


def plan(lib, robot: Robot, o: Options, pushed: tuple | None = None) -> mo.Plan:
    """The push: the ground force m g f(u) of the profile moves the robot's centre of
    mass (not the body: the feet and the platforms stay on the ground, the links move
    at a fraction of the body's speed) from rest to sqrt(2 g h) over its rise; the
    body follows where it puts the centre of mass (Centre.body). ``pushed``: the
    com_push of these arguments, if at hand."""
    g = robot.leg.g
    oc, centre = pushed or com_push(lib, robot, o)
    _, T, _ = push(oc, g)
    n = max(8, int(math.ceil(o.rate * T - 1e-9)))
    t = np.linspace(0.0, T, n + 1)
    Z, Zd, Zdd, f = body_motion(oc, g, t)              # the centre of mass, from its own start
    if centre is None:
        z, zd, zdd = Z, Zd, Zdd
    else:
        Z = Z - (o.takeoff_height - oc.squat) + centre([o.takeoff_height - o.squat])[0]
        z = centre.body(Z, np.linspace(o.takeoff_height - o.squat, o.takeoff_height, len(t)))
        d1, d2 = centre.slopes(z)
        zd = Zd / d1
        zdd = (Zdd - d2 * zd * zd) / d1
    N = len(t)
    body = np.zeros((N, 6))
    body[:, 2] = z
    body_v, body_a = np.zeros((N, 3)), np.zeros((N, 3))
    body_v[:, 2], body_a[:, 2] = zd, zdd
    feet = gait.neutral_feet(lib, robot, o.takeoff_height)       # body frame = world (x, y)
    feet[:, 2] = robot.foot_radius
    force = np.zeros((N, 4, 3))
    force[:, :, 2] = (o.mass * g * f / 4.0)[:, None]
    return mo.Plan(t, body, body_v, body_a, np.broadcast_to(feet, (N, 4, 3)).copy(), np.zeros((N, 4, 3)),
                   np.zeros((N, 4, 3)), np.ones((N, 4), dtype=bool), force)


# --- output ------------------------------------------------------------------------------------
def summary(robot: Robot, o: Options, motion: mo.Motion, found: list, oc: Options) -> dict:
    """jump.json; ``oc`` the centre of mass's push (com_push)."""
    g = robot.leg.g
    k, T, v = push(oc, g)
    lo, hi = stroke(robot)
    total = motion.plan.force[:, :, 2].sum(axis=1)
    dt = float(motion.plan.t[1] - motion.plan.t[0])
    return {"robot": robot.source, "parameters": asdict(o),
            "mass_kg": o.mass, "g_m_s2": g, "squat_m": o.squat, "height_m": o.height,
            "takeoff_speed_m_s": v, "body_takeoff_speed_m_s": float(motion.plan.body_v[-1, 2]),
            "centre_of_mass_rise_m": oc.squat, "peak_body_acceleration_m_s2": float(motion.plan.body_a[:, 2].max()),
            "peak_ground_force_N": float(total.max()),
            "massless_estimate_N": o.mass * g * (o.height + o.squat) / o.squat,
            "profile_plateau_over_weight": 1.0 + k,
            "takeoff_height_m": o.takeoff_height, "squat_height_m": o.takeoff_height - o.squat,
            "stand_height_m": robot.stand_height, "stroke_body_heights_m": [lo, hi],
            "squat_fits_at_stand_height": robot.stand_height - o.squat >= lo and robot.stand_height <= hi,
            "deepest_squat_at_stand_height_m": robot.stand_height - lo,
            "push_duration_s": T, "duration_s": float(motion.plan.t[-1]), "samples_per_leg": len(motion.plan.t),
            "time_step_s": dt, "legs_massless": o.massless,
            "motor": {"stall_torque_Nm": robot.stall_torque, "no_load_speed_rad_s": robot.no_load_speed,
                      "no_load_speed_rpm": robot.no_load_speed * 60 / (2 * math.pi),
                      "peak_power_W": robot.stall_torque * robot.no_load_speed / 4},
            "columns": mo.columns_doc(), "actuators": mo.actuators(robot, motion),
            "min_inverse_condition_of_J": float(motion.inv_cond.min()), "complete": not found, "problems": found}


def figure(robot: Robot, motion: mo.Motion, o: Options):
    """jump.png: every sample of each actuator index (all four legs) on the
    torque-speed plane with the motor envelope, and the torques over the push."""
    def draw(path):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        rpm = 60.0 / (2.0 * math.pi)
        fig, ax = plt.subplots(1, 2, figsize=(11, 4.4))
        w0, t0 = robot.no_load_speed * rpm, robot.stall_torque
        ax[0].plot([0, w0], [t0, 0], "k-", lw=1.5, label=f"envelope: {t0:g} N m stall, {w0:.0f} rpm no-load")
        ax[0].fill_between([0, w0], [t0, 0], color="0.9")
        for i, (colour, marker, size) in enumerate((("C0", "o", 6), ("C1", "s", 3.5), ("C2", ".", 2))):
            ax[0].plot(np.abs(motion.thetad[:, :, i]).ravel() * rpm, np.abs(motion.tau[:, :, i]).ravel(), marker,
                       ms=size, mfc="none" if i < 2 else colour, color=colour, ls="none",
                       label=f"actuator {i + 1} (four legs)")
        ax[0].set(xlabel="|joint speed| [rpm]", ylabel="|torque| [N m]", xlim=(0, None), ylim=(0, None),
                  title=f"push-off samples, {o.profile} profile ({o.mass:g} kg, {o.squat:g} m squat, "
                        f"{o.height:g} m jump)")
        ax[0].legend(fontsize=8)
        t = motion.plan.t
        for i, (colour, style, width) in enumerate((("C0", "-", 3.0), ("C1", "--", 2.0), ("C2", ":", 1.5))):
            ax[1].plot(t, motion.tau[:, 0, i], style, lw=width, color=colour, label=f"tau_{i + 1} (fl)")
        ax[1].axhline(t0, color="k", lw=0.8, ls="--")
        ax[1].axhline(-t0, color="k", lw=0.8, ls="--", label="stall torque")
        ax[1].set(xlabel="time from the squat [s]", ylabel="torque [N m]", title="torques of leg fl over the push")
        ax[1].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return draw


def _explain(found: list, motion: mo.Motion, robot: Robot) -> list:
    """The problems, the unreachable ones with the body heights the legs reach."""
    lo, hi = stroke(robot)
    z = motion.plan.body[:, 2]
    t = motion.plan.t
    for p in found:
        if p["reason"] in ("pmleg_body_ik", mo.outside_stroke(robot)):
            sel = (t >= p["t_start_s"]) & (t <= p["t_end_s"])
            p["reason"] = (f"{p['reason'].split(':')[0]}: body height {z[sel].min():.4f} .. {z[sel].max():.4f} m, "
                           f"the untilted legs reach the ground at {lo:.4f} .. {hi:.4f} m; "
                           "change --squat or --takeoff-height")
    return found


def evaluated(lib, robot: Robot, o: Options) -> tuple[Robot, Options, mo.Motion, list]:
    """The jump of ``o`` (checked) through the library: (the legs it is evaluated with
    (leg_robot), the centre of mass's push (com_push), the motion, its problems
    explained)."""
    legs = leg_robot(robot, o)
    pushed = com_push(lib, legs, o)
    motion = mo.evaluate(lib, legs, plan(lib, legs, o, pushed))
    return legs, pushed[0], motion, _explain(mo.problems(motion), motion, robot)


def run(robot: Robot, o: Options, out_dir, generated) -> tuple[int, dict]:
    """Plan, evaluate and write DIR/jump.csv, jump.json, jump.png; (exit code, summary).
    With problems: jump.json only (its problems), exit code 1."""
    o = o.checked(robot)
    legs, oc, motion, found = evaluated(mo.library(generated, robot), robot, o)
    info = summary(legs, o, motion, found, oc)
    return mo.finish(out_dir, "jump", motion, info, figure(legs, motion, o)), info

