"""``python -m derive gait``: a trot of the robot planned in the world and carried
to every joint through the generated C (derive/motion.py); docs/gait.md.

The plan (all of it smooth: position, velocity and acceleration continuous):

- the body level at ``body_height``, moving along its x axis; its speed ramps from
  0 to ``speed`` over the first ``ramp_cycles`` strides (smoothstep: the
  acceleration is 0 at both ends), then stays;
- diagonal pairs (fl, rr) and (fr, rl) half a stride apart, each foot on the
  ground for ``duty`` of a stride (duty > 1/2: two or four feet always stand).
  The phases start where both pairs carry the same load, so t = 0 is the keyframe
  `stand` of the MuJoCo robot: the body at rest, every foot below its hip;
- a stance foot stays where it touched down: below its hip at the middle of that
  stance (at t = 0 for the stance under way at the start);
- a swing foot moves from its lift-off point to its next foothold with
  s(u) = 10u^3 - 15u^4 + 6u^5 along the ground and step_height 64 u^3 (1 - u)^3
  above it, u the fraction of the swing: zero velocity and acceleration at lift-off
  and touch-down;
- the ground forces carry the whole robot's weight and the body's acceleration,
  m (a + g z), shared by the standing feet in proportion to sin(pi s / duty), s the
  fraction of the stride since touch-down: each foot's load rises from 0 after
  touch-down and falls to 0 before lift-off.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from . import motion as mo
from .robot import LEGS, Robot, stand_problem, stroke

#: the diagonal pairs: each leg's phase offset is that of its pair
PAIR = {"fl": 0, "rr": 0, "fr": 1, "rl": 1}


#: the defaults of the report's robot (docs/gait.md: chosen on its simulation), in its units:
#: speed [m/s], stride period [s], step height [m]; for a robot they are in_units of these
SPEED, PERIOD, STEP_HEIGHT = 0.2, 0.4, 0.03


@dataclass(frozen=True)
class Options:
    speed: float | None = None      # m/s, forward (the body's x axis); default: defaults()
    period: float | None = None     # s, one stride; default: defaults()
    duty: float = 0.65              # fraction of a stride each foot stands
    step_height: float | None = None  # m, swing foot's rise; default: defaults()
    body_height: float | None = None  # m, default: the robot file's stand_height
    cycles: int = 8                 # strides in all, the ramp included
    rate: float = 500.0             # Hz, samples per second
    ramp_cycles: float = 2.0        # strides of the speed ramp

    @classmethod
    def from_parameters(cls, parameters: dict) -> "Options":
        """The options of gait.json's "parameters" (which add the stride length)."""
        return cls(**{k: v for k, v in parameters.items() if k in cls.__dataclass_fields__})

    def checked(self, robot: Robot) -> "Options":
        """The options with the defaults filled in (defaults()); MotionError naming the
        option, among them a body height or a step whose untilted legs leave their
        stroke."""
        need = mo.need
        mo.need_finite(self)
        need(self.speed is None or self.speed >= 0, "speed", "must be >= 0", self.speed)
        need(self.period is None or self.period > 0, "period", "must be > 0", self.period)
        need(0.5 < self.duty < 1.0, "duty", "must be between 0.5 and 1 (a trot with two or four feet down)",
             self.duty)
        need(self.step_height is None or self.step_height >= 0, "step_height", "must be >= 0", self.step_height)
        need(self.body_height is None or self.body_height > robot.foot_radius, "body_height",
             f"must be above the foot radius {robot.foot_radius} m", self.body_height)
        need(float(self.cycles).is_integer() and self.cycles >= 1, "cycles", "must be a whole number >= 1",
             self.cycles)
        need(0 <= self.ramp_cycles <= self.cycles, "ramp_cycles", "must be between 0 and --cycles",
             self.ramp_cycles)
        height = robot.stand_height if self.body_height is None else self.body_height
        why = stand_problem(robot, height)
        need(why is None, "body_height", f"{why}: body heights in ({robot.stroke_heights()[0]:.4g}, "
             f"{robot.stroke_heights()[1]:.4g}) m", self.body_height)
        o = Options(**(asdict(self) | {"cycles": int(self.cycles), "body_height": height}
                       | {k: v for k, v in defaults(robot, height).items() if getattr(self, k) is None}))
        why = stand_problem(robot, height - o.step_height, f"swing foot, {o.step_height:.4g} m above the ground below "
                            f"its hip (the body at {height:.4g} m), is out of reach")
        need(why is None, "step_height", str(why), o.step_height)
        need(o.rate > 0 and o.rate * o.period >= 8, "rate", "must give at least 8 samples per stride", o.rate)
        return o


def defaults(robot: Robot, body_height: float) -> dict:
    """The speed, stride period and step height of a robot that gives none: those of
    the report's robot (SPEED, PERIOD, STEP_HEIGHT) in its own units (motion.in_units):
    the speed as sqrt(g L), the period as sqrt(L / g) (the same Froude number, the
    same stride in leg lengths), the step height as the legs' stroke S (0.0995 S),
    and at most half the room between the highest platform at ``body_height`` and
    the stroke's top (the apex inside the stroke)."""
    room = stroke(robot.leg)[1] - max(robot.platform_z(body_height))
    return {"speed": mo.in_units(robot, SPEED, "speed"), "period": mo.in_units(robot, PERIOD, "time"),
            "step_height": min(mo.in_units(robot, STEP_HEIGHT, "stroke"), room / 2)}


def body_motion(o: Options, t):
    """Body x position, speed, acceleration along x at times t (0 before t = 0)."""
    t = np.asarray(t, dtype=float)
    v, Tr = o.speed, o.ramp_cycles * o.period
    if Tr == 0.0:
        return np.where(t > 0, v * t, 0.0), np.where(t >= 0, v, 0.0), np.zeros_like(t)
    u = np.clip(t / Tr, 0.0, 1.0)
    ramp_x = v * Tr * (u ** 3 - u ** 4 / 2)
    x = np.where(t <= Tr, ramp_x, v * Tr / 2 + v * (t - Tr))
    xd = v * (3 * u ** 2 - 2 * u ** 3)
    xdd = np.where((t >= 0) & (t <= Tr), v / Tr * (6 * u - 6 * u ** 2), 0.0)
    return x, xd, xdd


def offsets(o: Options) -> dict:
    """Each leg's phase at t = 0: both pairs in stance with the same load."""
    a = (o.duty - 0.5) / 2
    return {leg: a + 0.5 * PAIR[leg] for leg in LEGS}


def neutral_feet(lib, robot: Robot, body_height: float) -> np.ndarray:
    """(4, 3): each foot in the body frame when its leg is untilted with the foot
    sphere on the ground under the level body at ``body_height``."""
    g = mo.leg_struct(lib, robot.leg)
    st, (F,) = lib.run("pmleg_foot", g, [mo.untilted(robot, body_height)[0]], [3])
    if np.any(st != 0):
        s = int(st[st != 0][0])
        raise mo.MotionError(f"--body-height {body_height}: the untilted leg cannot put its foot on the ground "
                             f"(pmleg_foot: {mo.STATUS_NAMES.get(s, s)})")
    return np.array([np.array(m.position) + M.T @ f
                     for m, M, f in zip(robot.mounts, mo.leg_rotations(robot, (0.0, 0.0, 0.0)), F)])


def _quintic(u):
    return 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5, 30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4, \
        60 * u - 180 * u ** 2 + 120 * u ** 3


def _bump(u):
    """64 u^3 (1 - u)^3 and its first two derivatives in u (1 at u = 1/2)."""
    return 64 * u ** 3 * (1 - u) ** 3, 64 * (3 * u ** 2 * (1 - u) ** 3 - 3 * u ** 3 * (1 - u) ** 2), \
        64 * (6 * u * (1 - u) ** 3 - 18 * u ** 2 * (1 - u) ** 2 + 6 * u ** 3 * (1 - u))


def plan(lib, robot: Robot, o: Options) -> mo.Plan:
    T, beta = o.period, o.duty
    n = int(round(o.cycles * T * o.rate)) + 1
    t = np.arange(n) / o.rate
    bx, bv, ba = body_motion(o, t)
    body = np.zeros((n, 6))
    body[:, 0], body[:, 2] = bx, o.body_height
    body_v, body_a = np.zeros((n, 3)), np.zeros((n, 3))
    body_v[:, 0], body_a[:, 0] = bv, ba
    home = neutral_feet(lib, robot, o.body_height)        # body frame
    off = offsets(o)
    feet, feet_v, feet_a = np.zeros((n, 4, 3)), np.zeros((n, 4, 3)), np.zeros((n, 4, 3))
    stance, weight = np.zeros((n, 4), dtype=bool), np.zeros((n, 4))
    ground = robot.foot_radius

    Tsw = (1 - beta) * T
    for k, leg in enumerate(LEGS):
        phase = t / T + off[leg]
        m = np.floor(phase).astype(int)
        s = phase - m                                    # fraction of the stride since touch-down
        on = s < beta
        stance[:, k] = on
        weight[:, k] = np.where(on, np.sin(np.pi * s / beta), 0.0)
        # each stance's foothold, world: below the hip at the stance's middle (the stance
        # under way at t = 0: where the foot stands)
        ms = np.arange(m.min(), m.max() + 2)
        t_mid = np.where((ms - off[leg]) * T <= 0.0, 0.0, (ms + beta / 2 - off[leg]) * T)
        holds = np.tile(home[k], (len(ms), 1))
        holds[:, 0] += body_motion(o, t_mid)[0]
        holds[:, 2] = ground
        a, b = holds[m - ms[0]], holds[m + 1 - ms[0]]
        u = np.where(on, 0.0, (s - beta) / (1 - beta))[:, None]
        q, qd, qdd = _quintic(u)
        h, hd, hdd = _bump(u[:, 0])
        swing = ~on[:, None]
        feet[:, k] = np.where(swing, a + (b - a) * q, a)
        feet_v[:, k] = np.where(swing, (b - a) * qd / Tsw, 0.0)
        feet_a[:, k] = np.where(swing, (b - a) * qdd / Tsw ** 2, 0.0)
        feet[~on, k, 2] = ground + o.step_height * h[~on]
        feet_v[~on, k, 2] = o.step_height * hd[~on] / Tsw
        feet_a[~on, k, 2] = o.step_height * hdd[~on] / Tsw ** 2
    g = robot.leg.g
    total = robot.mass * (body_a + np.array([0.0, 0.0, g]))           # (n, 3)
    share = weight / weight.sum(axis=1, keepdims=True)
    force = share[:, :, None] * total[:, None, :]
    return mo.Plan(t, body, body_v, body_a, feet, feet_v, feet_a, stance, force)


def summary(robot: Robot, o: Options, motion: mo.Motion, found: list) -> dict:
    per_leg = {}
    for k, leg in enumerate(LEGS):
        per_leg[leg] = {str(i + 1): {"peak_torque_Nm": float(np.abs(motion.tau[:, k, i]).max()),
                                     "rms_torque_Nm": float(np.sqrt(np.mean(motion.tau[:, k, i] ** 2))),
                                     "peak_speed_rad_s": float(np.abs(motion.thetad[:, k, i]).max())}
                        for i in range(3)}
    dt = 1.0 / o.rate
    x_end = float(motion.plan.body[-1, 0])
    return {"robot": robot.source, "parameters": asdict(o) | {"stride_length_m": o.speed * o.period},
            "duration_s": float(motion.plan.t[-1]), "samples_per_leg": len(motion.plan.t), "time_step_s": dt,
            "body_travel_m": x_end, "columns": mo.columns_doc(), "actuators": mo.actuators(robot, motion),
            "per_leg": per_leg, "min_inverse_condition_of_J": float(motion.inv_cond.min()),
            "complete": not found, "problems": found}


def figure(motion: mo.Motion, o: Options):
    """gait.png: the feet's paths over the last stride in each leg's frame (fore-aft
    and height), and the joint torques over that stride."""
    def draw(path):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        t = motion.plan.t
        last = t >= t[-1] - o.period - 1e-12
        fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
        for k, leg in enumerate(LEGS):
            ax[0].plot(1e3 * motion.foot[last, k, 0], 1e3 * motion.foot[last, k, 2], label=leg)
        ax[0].set(xlabel="foot x, leg frame [mm]", ylabel="foot z, leg frame [mm]",
                  title="foot paths over the last stride")
        ax[0].legend(fontsize=8)
        ax[0].set_aspect("equal", adjustable="datalim")
        tt = t[last] - t[last][0]
        for k, (leg, style) in enumerate(zip(LEGS, ("-", "--", ":", "-."))):
            for i, colour in enumerate(("C0", "C1", "C2")):
                ax[1].plot(tt, motion.tau[last, k, i], style, color=colour,
                           label=f"tau_{i + 1}" if k == 0 else None, lw=1.2)
        ax[1].set(xlabel="time in the stride [s]", ylabel="torque [N m]",
                  title="joint torques (fl solid, fr dashed, rl dotted, rr dash-dot)")
        ax[1].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return draw


def run(robot: Robot, o: Options, out_dir, generated) -> tuple[int, dict]:
    """Plan, evaluate and write DIR/gait.csv, gait.json, gait.png; (exit code, summary).
    With problems: gait.json only (its problems), exit code 1."""
    o = o.checked(robot)
    lib = mo.library(generated, robot)
    motion = mo.evaluate(lib, robot, plan(lib, robot, o))
    info = summary(robot, o, motion, mo.problems(motion))
    return mo.finish(out_dir, "gait", motion, info, figure(motion, o)), info
