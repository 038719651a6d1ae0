"""The jump's proof in MuJoCo, and docs/motor-sizing.md (``make jump``).

The push-off of ``python -m derive jump`` (derive/jump.py), planned for the MuJoCo
robot's own mass (the robot file's), is played on generated/mujoco/robot.xml:

- the robot is put in the plan's first sample, the squat: the body level at its
  height, every leg's joints (theta, the elbows, the ball joint) from pmleg's IK at
  the plan's x (tests/simulate.py ``leg_qpos``), at rest;
- each joint is driven by its motor alone (the servo group disabled) with
  tau = tau_plan(t) + kp (theta_plan(t) - theta) + kv (thetad_plan(t) - thetad),
  kp and kv the robot file's servo gains: the plan's torque as feed-forward and a
  PD on the plan's joint angle and speed. It holds the squat for ``SETTLE`` s,
  plays the push, then holds the last angles (no feed-forward) in flight;
- the motor's torque is limited as the variant says: ``plan`` not at all (the
  check of the plan itself), ``stall`` to the stall torque (the model's
  ctrlrange), ``envelope`` to the robot file's linear torque-speed envelope
  (stall (1 - |omega| / no_load) while the motor drives the joint, the stall torque
  while it brakes; MuJoCo itself has no envelope).

Why not the model's position servos with the motors' feed-forward: a servo's
damping acts on the joint's speed, not on its error (-kv thetad, 40 N m at the
push's 20 rad/s, against it), and the servo and the motor are each clipped at
the stall torque, so together they could give twice the stall torque.

Measured: whether the robot leaves the ground (every foot out of contact), the
take-off (the last foot's lift-off), the body's and the whole robot's centre of
mass's speed there, and the apex of the body above the planned take-off height
against the requested jump height.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from tests.simulate import (DOCS, GENERATED, LEGS, ROOT, adr, leg_qpos, library, load, loop_violation, motors_only,
                            mujoco, set_leg)

#: seconds the squat is held before the push
SETTLE = 0.1
#: seconds simulated at most after the push (the flight of a 0.5 m jump is 0.64 s)
FLIGHT = 1.0
VARIANTS = ("plan", "stall", "envelope")
#: seconds with every foot off the ground that count as leaving it
MIN_FLIGHT = 0.02


def jump_motion(options=None, folder: Path = GENERATED):
    """(robot, options, motion) of the jump planned for the MuJoCo robot (the default
    options, whose mass is the robot file's), through the generated C of ``folder``."""
    from derive import jump, motion as mo
    from derive.robot import load as load_robot
    robot = load_robot(ROOT / "geometry" / "robot.toml")
    o = (options or jump.Options()).checked(robot)
    _, _, m, found = jump.evaluated(mo.library(folder, robot), robot, o)
    if found:
        raise RuntimeError("the jump's plan has problems: " + "; ".join(mo.describe(p) for p in found))
    return robot, o, m


@dataclass
class Result:
    variant: str
    left_ground: bool
    takeoff_time_s: float           # from the start of the push, the last foot's lift-off
    takeoff_body_height_m: float
    takeoff_body_speed_m_s: float
    takeoff_com_speed_m_s: float
    apex_body_height_m: float
    apex_gain_m: float              # the body's apex above the planned take-off height
    requested_m: float
    peak_motor_torque_Nm: float
    saturated_fraction: float       # of the push's motor commands, cut by the limit
    max_loop_violation_m: float


def simulate(robot, o, motion, variant: str = "plan", folder: Path = GENERATED, flight: float = FLIGHT) -> Result:
    mj = mujoco()
    m, d = load("robot", folder)
    motors_only(m)
    motors = [m.actuator(f"{leg}_motor_{i}").id for leg in LEGS for i in (1, 2, 3)]
    if variant == "plan":
        for k in motors:
            m.actuator_ctrllimited[k] = 0
    mj.mj_resetDataKeyframe(m, d, m.key("stand").id)
    lib = library(folder)
    root, root_v = adr(m, "root")
    d.qpos[root:root + 7] = [0.0, 0.0, motion.plan.body[0, 2], 1.0, 0.0, 0.0, 0.0]
    for k, leg in enumerate(LEGS):
        set_leg(m, d, leg_qpos(lib, motion.x[0, k], robot.leg.limb_angles_deg)[0], leg + "_")
    d.qvel[:] = 0.0
    d.ctrl[:] = 0.0
    mj.mj_forward(m, d)
    q = [adr(m, f"{leg}_theta_{i}") for leg in LEGS for i in (1, 2, 3)]
    qa, va = np.array([a for a, _ in q]), np.array([b for _, b in q])
    t_plan = motion.plan.t
    th, thd, tau = (a.reshape(len(t_plan), 12) for a in (motion.theta, motion.thetad, motion.tau))
    kp, kv, stall, w0 = robot.servo_kp, robot.servo_kv, robot.stall_torque, robot.no_load_speed
    feet = {m.geom(f"{leg}_foot").id for leg in LEGS}
    ground = m.geom("ground").id
    bid = m.body("body").id
    body = d.body("body")
    T = float(t_plan[-1])
    dt = m.opt.timestep
    n = int(round((SETTLE + T + flight) / dt))
    hist, cut, pushes, viol = [], 0, 0, 0.0
    for step in range(n):
        tp = d.time - SETTLE
        if tp < 0:
            ref, vref, ff = th[0], np.zeros(12), tau[0]
        elif tp <= T:
            ref = np.array([np.interp(tp, t_plan, th[:, j]) for j in range(12)])
            vref = np.array([np.interp(tp, t_plan, thd[:, j]) for j in range(12)])
            ff = np.array([np.interp(tp, t_plan, tau[:, j]) for j in range(12)])
        else:
            ref, vref, ff = th[-1], np.zeros(12), np.zeros(12)
        w = d.qvel[va]
        u = ff + kp * (ref - d.qpos[qa]) + kv * (vref - w)
        if variant != "plan":
            lim = np.full(12, stall)
            if variant == "envelope":
                drive = u * w > 0
                lim[drive] = stall * np.clip(1.0 - np.abs(w[drive]) / w0, 0.0, 1.0)
            c = np.clip(u, -lim, lim)
            if 0 <= tp <= T:
                cut += int(np.sum(np.abs(c - u) > 1e-12))
            u = c
        if 0 <= tp <= T:
            pushes += 12
        d.ctrl[motors] = u
        mj.mj_step(m, d)
        mj.mj_kinematics(m, d)
        mj.mj_comPos(m, d)
        mj.mj_subtreeVel(m, d)
        touching = set()
        for c_ in d.contact[:d.ncon]:
            g1, g2 = int(c_.geom1), int(c_.geom2)
            if ground in (g1, g2):
                touching |= {g1, g2} & feet
        viol = max(viol, loop_violation(m, d))
        hist.append((d.time - SETTLE, float(body.xpos[2]), float(d.qvel[root_v + 2]),
                     float(d.subtree_linvel[bid][2]), len(touching), float(np.abs(u).max())))
        if tp > T + 0.05 and touching and hist[-2][4] == 0:
            break                                               # landed
    h = np.array(hist)
    tt, z, vz, vc, nt = h[:, 0], h[:, 1], h[:, 2], h[:, 3], h[:, 4]
    after = tt >= 0
    airborne = after & (nt == 0)
    # the flight: the longest stretch with no foot on the ground (a foot may flicker off before)
    best, i = None, 0
    while i < len(tt):
        if not airborne[i]:
            i += 1
            continue
        j = i
        while j + 1 < len(tt) and airborne[j + 1]:
            j += 1
        if best is None or j - i > best[1] - best[0]:
            best = (i, j)
        i = j + 1
    left = best is not None and tt[best[1]] - tt[best[0]] >= MIN_FLIGHT
    if left:
        i0, j = best
        apex = float(z[i0:j + 1].max())
        tk, zk, vk, vck = float(tt[i0]), float(z[i0]), float(vz[i0]), float(vc[i0])
    else:
        apex = float(z[after].max())
        tk = zk = vk = vck = float("nan")
    peak = float(h[after & (tt <= T), 5].max())
    return Result(variant, left, tk, zk, vk, vck, apex, apex - o.takeoff_height, o.height, peak,
                  cut / pushes if pushes else 0.0, viol)


# --- the envelope's jump ------------------------------------------------------------------------
def envelope_height(robot, o, folder: Path = GENERATED, lo: float = 0.0, hi: float = None, tol: float = 1e-3):
    """The largest jump height whose plan (the other options as ``o``) keeps every
    sample inside the motor envelope (bisection), and its actuators' figures."""
    from derive import jump, motion as mo
    lib = mo.library(folder, robot)
    seen = {}

    def inside(h):
        """(inside, the actuators' figures) of the jump of height h, each evaluated once."""
        if h not in seen:
            _, _, mot, found = jump.evaluated(lib, robot, replace(o, height=h).checked(robot))
            a = mo.actuators(robot, mot)
            seen[h] = (not found and all(v["inside_envelope"] for v in a.values()), a)
        return seen[h]
    hi = hi or o.height
    if inside(hi)[0]:
        return hi, inside(hi)[1]
    lo = max(lo, 1e-3)
    if not inside(lo)[0]:
        return 0.0, None
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inside(mid)[0] else (lo, mid)
    return lo, inside(lo)[1]


def figures(robot, o) -> dict:
    """The docs' other figures, for the options ``o`` of jump.json: the constant
    profile with and without the legs' masses (and the effective lever of an
    actuator, tau over a third of the foot's force, with massless legs), the take-off
    height's effect, and the message of a squat the legs cannot reach."""
    from derive import jump, motion as mo
    lib = mo.library(GENERATED, robot)
    out = {}

    def one(p):
        p = p.checked(robot)
        legs, oc, mot, found = jump.evaluated(lib, robot, p)
        return mot, jump.summary(legs, p, mot, found, oc)
    for name, p in (("constant", replace(o, profile="constant")),
                    ("massless", replace(o, profile="constant", massless=True))):
        mot, d = one(p)
        d["theta_span_deg"] = float(np.degrees(np.abs(mot.theta[-1, 0, 0] - mot.theta[0, 0, 0])))
        if name == "massless":
            lever = mot.tau[:, 0, 0] / (mot.f[:, 0, 2] / 3.0)
            d["lever_m"] = (float(lever.min()), float(lever.max()))
        out[name] = d
    lo, hi = jump.stroke(robot)
    rows = []
    for H in sorted({round(lo + o.squat + 0.01, 3), 0.54, jump.default_takeoff(robot, o.squat), round(hi - 0.01, 3)}):
        _, d = one(replace(o, takeoff_height=H))
        a = d["actuators"]["1"]
        rows.append((H, a["peak_torque_Nm"], a["peak_speed_rpm"], a["peak_power_W"], a["margin"]))
    out["takeoff"] = rows
    _, d = one(replace(o, squat=0.35))
    out["unreachable"] = mo.describe(d["problems"][0])
    return out


# --- docs/motor-sizing.md --------------------------------------------------------------------------
def _fmt(x, nd=2):
    return f"{x:.{nd}f}"


def write_docs(robot, info: dict, png: Path, sims: list[Result], sim_o, extra: dict, out: Path = DOCS) -> Path:
    """docs/motor-sizing.md from the jump's summary (jump.json), the simulations and
    the other figures; jump.png copied to docs/motor-sizing/jump.png."""
    (out / "motor-sizing").mkdir(exist_ok=True)
    shutil.copyfile(png, out / "motor-sizing" / "jump.png")
    path = out / "motor-sizing.md"
    path.write_text(_document(robot, info, sims, sim_o, extra))
    return path


def _document(robot, info, sims, sim_o, extra) -> str:
    a = info["actuators"]
    worst = min(a.values(), key=lambda v: v["margin"])
    g = info["g_m_s2"]
    s, h, m = info["squat_m"], info["height_m"], info["mass_kg"]
    v = info["takeoff_speed_m_s"]
    lo, hi = info["stroke_body_heights_m"]
    S = hi - lo
    constant, massless = extra["constant"], extra["massless"]
    ca = constant["actuators"]
    cw = min(ca.values(), key=lambda x: x["margin"])
    mw = massless["actuators"]["1"]
    T_const = constant["push_duration_s"]
    span = constant["theta_span_deg"]
    mean_rpm = span / 360 / T_const * 60
    hs, ha = extra["envelope"]
    lever = massless["lever_m"]
    F_report = 10 * 10 * (0.5 + 0.2) / 0.2
    w0_rpm = robot.no_load_speed * 60 / (2 * math.pi)
    report_use = 4.5 / robot.stall_torque + 133 / w0_rpm
    by = {r.variant: r for r in sims}
    rows = "\n".join(
        f"| {r.variant} | {'yes' if r.left_ground else 'no'} | "
        + (f"{r.takeoff_time_s * 1e3:.1f} ms | {r.takeoff_body_height_m:.3f} | {r.takeoff_body_speed_m_s:.2f} | "
           f"{r.takeoff_com_speed_m_s:.2f} | " if r.left_ground else "- | - | - | - | ")
        + f"{r.apex_gain_m:.3f} | {r.apex_gain_m / r.requested_m * 100:.0f}% | {r.peak_motor_torque_Nm:.2f} | "
          f"{r.saturated_fraction * 100:.0f}% |" for r in sims)
    takeoff = "\n".join(f"| {H:.4f}{' (default)' if abs(H - info['takeoff_height_m']) < 1e-9 else ''} | {H - s:.4f} | "
                        f"{t:.2f} | {w:.0f} | {p:.0f} | {mg:.2f} |" for H, t, w, p, mg in extra["takeoff"])
    T_sim = extra["sim_T"]
    com_rise = by["plan"].takeoff_com_speed_m_s ** 2 / (2 * g)
    s_com, v_body = info["centre_of_mass_rise_m"], info["body_takeoff_speed_m_s"]
    a_body = info["peak_body_acceleration_m_s2"]
    return f"""\
# Motor sizing from the jump's dynamics

*Written by `make jump` (`python -m derive jump --robot geometry/robot.toml --out
build/jump`, then `python -m tests.jump_sim`); every figure below is that run's.
The options: `python -m derive jump --help`.*

The report sizes its motors for a vertical jump (its section "Motor Sizing"): a
10 kg robot squats 0.2 m and jumps 0.5 m. `python -m derive jump` plans that
push-off for the robot file's robot ({m:g} kg in all: the jump's mass is the robot
file's unless `--mass` says otherwise; derive/jump.py) and carries it to every
joint through the generated C, as the gait does (derive/motion.py):
`pmleg_body_ik` gives each leg's x and theta,
`pmleg_foot_jacobian` and `pmleg_joint_rates` their rates, and
`pmleg_inverse_dynamics` the torques that put the ground force through the legs
while the legs' own masses move: the force m (a + g) that moves the robot's centre
of mass (not its body), a quarter on each foot. It writes
`jump.csv` (the gait's columns), `jump.json` and `jump.png`, here the samples of
all twelve actuators on the torque-speed plane with the robot file's motor
envelope (|tau| / {robot.stall_torque:g} N m + |omega| / {w0_rpm:.0f} rpm <= 1):

![the push-off on the torque-speed plane](motor-sizing/jump.png)

## The report's figures and this run's

Defaults: m = {m:g} kg, the robot file's mass; the report's squat s = {s:g} m (the
body's rise from the squat to take-off) and jump height h = {h:g} m (the rise of the
centre of mass in flight), which are {s / S:.4f} S and {h / S:.4f} S of the legs' untilted
stroke S = {S * 1e3:.1f} mm: for another robot the defaults are those fractions of its
legs' stroke (docs/gait.md, the defaults in the robot's units); g = {g:g} m/s^2 (the report rounds it to 10). The `smooth`
profile is the default; `constant` is the report's assumption (next sections).
Until the defaults came from the robot file, the jump's mass was the report's 10 kg
whatever the file said, and this page's plan was that of 10 kg (the smooth push's
peak 8.54 N m, 293 rpm, 185 W; the MuJoCo run below was planned apart, for the
model's 9.9 kg); `--mass 10` plans it still.
Per actuator the worst of the twelve; the three indices come out alike, as the
push is vertical and the legs untilted, so that every limb carries the same load.

| quantity | report | pmleg, smooth push | pmleg, constant force | why they differ |
|---|---|---|---|---|
| total ground force | 350 N | peak {info['peak_ground_force_N']:.0f} N | {constant['peak_ground_force_N']:.1f} N | the report's m g (h + s) / s = 10 * 10 * 0.7 / 0.2 = {F_report:.0f} N, with g = 10; with the robot's {m:g} kg and g = 9.81 it is {info['massless_estimate_N']:.1f} N, which the constant push holds from the squat to take-off when the legs are massless (tests/test_jump.py). With the legs' masses the centre of mass rises only {s_com:.3f} m while the body rises {s:g} m (the feet and the platforms stay on the ground, the links move at a fraction of the body's speed), so the same take-off speed needs the larger force. The smooth push starts from the weight and ends with no load at take-off, so its plateau is higher: {info['profile_plateau_over_weight']:.2f} m g against {constant['peak_ground_force_N'] / (m * g):.2f} m g |
| force per actuator | 30 N (350 / 12) | {info['peak_ground_force_N'] / 12:.1f} N | {constant['peak_ground_force_N'] / 12:.1f} N | the same division; pmleg needs no such figure: each foot carries a quarter, and the torques follow from it |
| torque per actuator | 4.5 N m (30 N * 0.15 m) | peak {worst['peak_torque_Nm']:.2f} N m, RMS {worst['rms_torque_Nm']:.2f} | peak {cw['peak_torque_Nm']:.2f} N m, RMS {cw['rms_torque_Nm']:.2f}; massless legs {mw['peak_torque_Nm']:.2f}, RMS {mw['rms_torque_Nm']:.2f} | the report lifts a twelfth of the force straight up at the end of a horizontal 0.15 m arm. In the leg the upper link pulls at an angle, and pmleg_inverse_dynamics (tau = J^-T f with the legs massless) gives an effective lever, an actuator's torque over a third of its foot's force, of {lever[0] * 1e3:.0f} to {lever[1] * 1e3:.0f} mm over the push (the report's 150 mm): more than the arm where the inclined upper link must pull harder than its vertical share. The legs' own masses (1.01 kg of moving parts a leg, {4 * robot.leg_mass:.2f} kg of the robot's {m:g}) add their weight and inertia; the smooth push its higher peak |
| take-off speed | 1.87 m/s | {v:.3f} m/s (the centre of mass; the body {v_body:.2f} m/s) | {v:.3f} m/s | v = sqrt(2 g h), of the centre of mass. The report writes v^2 = 0.5 g h, and its 1.87 m/s is sqrt(0.5 * 10 * 0.7): the factor (0.5 for 2) and the height (h + s = 0.7 for h = 0.5) are both off. Its own force gives v^2 = 2 (F / m - g) s = 2 * 25 * 0.2 = 10, v = 3.16 m/s with g = 10: sqrt(2 g h) again |
| push duration | 0.0748 s | {info['push_duration_s']:.4f} s | {T_const:.4f} s | the report's 1.87 / (35 - 10) carries its speed's error; with 3.16 m/s it is 3.16 / 25 = 0.126 s. A constant push takes T = 2 s / v, s the centre of mass's rise |
| joint travel | 40 deg | {span:.1f} deg | {span:.1f} deg | theta_i from the squat (body at {info['squat_height_m']:.3f} m) to take-off ({info['takeoff_height_m']:.3f} m); the report does not say where in the stroke its squat lies, and at the stand height the squat does not fit (next section) |
| joint speed | 133 rpm | peak {worst['peak_speed_rpm']:.0f} rpm | peak {cw['peak_speed_rpm']:.0f} rpm, mean {mean_rpm:.0f} | the report's 40 deg in 0.0748 s is 89 rpm, not 133, and it is a mean: from rest under a constant force the body leaves at twice its mean speed, and dtheta/dz grows towards the ends of the stroke |
| peak power per actuator | - | {worst['peak_power_W']:.0f} W | {cw['peak_power_W']:.0f} W | a motor of the robot file's linear envelope gives at most stall torque * no-load speed / 4 = {info['motor']['peak_power_W']:.1f} W, at half the no-load speed |
| inside the motor envelope | (the report's motor: 4.5 N m and 133 rpm, times its safety factor 1.5: the robot file's 6.75 N m and 200 rpm) | {'yes' if all(x['inside_envelope'] for x in a.values()) else 'no'}, margin {worst['margin']:.2f} | {'yes' if all(x['inside_envelope'] for x in ca.values()) else 'no'}, margin {cw['margin']:.2f} | the report's own operating point is outside the envelope it chose: 4.5 / 6.75 + 133 / 200 = {report_use:.2f} > 1. A motor gives its stall torque at rest and none at its no-load speed; the jump needs much of both at once |

**The robot file's motors cannot make the report's jump.** The joints reach
{worst['peak_speed_rpm']:.0f} rpm, above the no-load speed of {w0_rpm:.0f} rpm, the planned peak torque
({worst['peak_torque_Nm']:.2f} N m smooth, {cw['peak_torque_Nm']:.2f} N m constant) is near or above the
stall torque of {robot.stall_torque:g} N m, and power is the binding limit: {worst['peak_power_W']:.0f} W per
actuator (constant force: {cw['peak_power_W']:.0f} W) against the {info['motor']['peak_power_W']:.1f} W the envelope
allows. With the same squat and take-off height, the smooth push stays inside the
envelope up to a jump height of **{hs:.3f} m** (bisection on `--height`; there
actuator 1 peaks at {ha['1']['peak_torque_Nm']:.2f} N m and {ha['1']['peak_speed_rpm']:.0f} rpm, margin {ha['1']['margin']:.3f}).
The report's jump needs motors of about {worst['peak_power_W'] / info['motor']['peak_power_W']:.1f} times the peak power, or a
longer squat (a smaller force for the same take-off speed), which this leg's
stroke does not leave room for.

## Does a 0.2 m squat fit the leg's stroke?

**Not at the standing height.** Untilted, a leg reaches the ground for body
heights from {lo:.4f} m (the leg folded) to {hi:.4f} m (stretched): its platform
between the two type-1 singularities at z = -0.0980 and -0.3995 m in the leg
frame, docs/geometry.md's 0.3015 m stroke (derive/robot.py `stroke`). From the
robot file's stand height of {info['stand_height_m']:g} m the body can sink
{info['deepest_squat_at_stand_height_m']:.3f} m at most, and only into the singularity, where dtheta/dz grows
without bound: a 0.2 m squat from there (body at {info['stand_height_m'] - s:.2f} m) would need
the platform {(lo - (info['stand_height_m'] - s)) * 1e3:.0f} mm above the top of the stroke.

The stroke is longer than 0.2 m, so the squat fits higher up. The take-off height
(`--takeoff-height`) defaults to the one that centres the push in the stroke:
take-off at {info['takeoff_height_m']:.4f} m, {hi - info['takeoff_height_m']:.4f} m below the stretched end, the squat
at {info['squat_height_m']:.4f} m, {info['squat_height_m'] - lo:.4f} m above the folded one. From its stand the
robot sinks {info['stand_height_m'] - info['squat_height_m']:.3f} m into the squat and takes off {info['takeoff_height_m'] - info['stand_height_m']:.3f} m above
the stand height. Where the push sits changes the figures (actuator 1, smooth
profile; the four legs alike):

| take-off height [m] | squat height [m] | peak torque [N m] | peak speed [rpm] | peak power [W] | envelope margin |
|---|---|---|---|---|---|
{takeoff}

A lower push is a little better on every count: the take-off, where the joints
are fastest, comes nearer the body height of about 0.48 m where dtheta/dz is
smallest, and the squat's torque is small near the folded singularity; a higher
one is much worse, the take-off nearing the stretched singularity. The default
keeps the same distance from both singular ends rather than squatting within
millimetres of one; no placement brings the push inside the envelope. A squat or take-off height for which the
push leaves the stroke is a problem (below).

## The push-off profiles

- `constant` (`--profile constant`): the report's assumption, the total force
  m g (h + s) / s from the squat to take-off, s the centre of mass's rise. It steps from the weight to
  {constant['peak_ground_force_N'] / (m * g):.2f} times the weight at the start and from there to nothing at
  take-off: no servo follows that.
- `smooth` (the default): the force rises from the weight (the squat at rest) to a
  plateau over the first quarter of the push (`--ramp 0.25`) and falls to zero over
  the last quarter, each ramp the quintic 10 x^3 - 15 x^4 + 6 x^5: the body's
  acceleration and the foot loads are continuous, and the feet leave the ground
  with no load. For the same squat and take-off speed its plateau is higher
  ({info['profile_plateau_over_weight']:.2f} m g against {constant['peak_ground_force_N'] / (m * g):.2f} m g), and so is its peak torque.

Both profiles are those of the ground force, m g f(u): it moves the robot's centre
of mass, which is not the body's. The feet stand still during the push, and with
them the platform bodies (mp, {robot.leg.mp:g} kg a leg: an untilted leg's platform is rigidly
above its foot), while the links move at a fraction of the body's speed. The
centre of mass is at Z(z_b) = z_b + sum of m_leg / m times each leg's centre of
mass height (derive/jump.py `Centre`, the legs' link and platform positions from
the generated `pmleg_ik` and `pmleg_platform`); the push gives Z its rise
({s_com:.3f} m for the body's {s:g} m) and its take-off speed sqrt(2 g h), and the body
goes where it puts Z, leaving at {v_body:.2f} m/s. The body's vertical acceleration,
up to {a_body / g:.2f} g, enters each leg's inverse dynamics as gravity (g + a: exact for
a base that translates, derive/motion.py). With massless legs (`--massless`) the
centre of mass is the body's.

## Proof in MuJoCo

`tests/jump_sim.py` plays the default smooth push-off, planned for the model's
own mass ({sim_o.mass:g} kg, the robot file's), on
`generated/mujoco/robot.xml`. The robot starts in the plan's squat at rest (the body
level at {sim_o.takeoff_height - sim_o.squat:.4f} m, every leg's joints, elbows and ball joint from
pmleg's IK at the plan's x) and holds it {SETTLE:g} s; then each joint's motor gets
the plan's torque plus a PD on the plan's angle and speed, with the robot file's
servo gains (kp = {robot.servo_kp:g} N m/rad, kv = {robot.servo_kv:g} N m s/rad); after the push it
holds the last angles. The model's position servos are off: their damping acts
on the joint's speed rather than on its error (at the push's {extra['sim_peak_speed']:.0f} rad/s it would
brake with {robot.servo_kv * extra['sim_peak_speed']:.0f} N m), and a servo and a motor, each clipped at the stall torque,
could give a joint twice that. Three torque limits: none (`plan`, the check of
the plan itself), the stall torque (`stall`, the model's ctrlrange), and the
robot file's linear envelope (`envelope`: stall (1 - |omega| / no-load) while
the motor drives, which MuJoCo does not model). Requested: a rise of {sim_o.height:g} m above
the planned take-off height of {sim_o.takeoff_height:.4f} m; the plan reaches that
height at {T_sim * 1e3:.1f} ms, the body at {extra['sim_body_v']:.2f} m/s and the centre of mass at
{math.sqrt(2 * g * sim_o.height):.3f} m/s.

| limit | leaves the ground | last foot lifts at | body height there [m] | body speed there [m/s] | the whole robot's speed (centre of mass) [m/s] | apex of the body above the planned take-off [m] | of the request | peak motor command [N m] | push commands the limit cut |
|---|---|---|---|---|---|---|---|---|---|
{rows}

**The planned push-off makes the robot leave the ground and lifts its body
{by['plan'].apex_gain_m:.3f} m above the planned take-off height, {by['plan'].apex_gain_m / sim_o.height * 100:.0f}% of the {sim_o.height:g} m requested.** The last
foot lifts at {by['plan'].takeoff_time_s * 1e3:.1f} ms (planned: {T_sim * 1e3:.1f} ms), the body at {by['plan'].takeoff_body_speed_m_s:.2f} m/s, the whole
robot's centre of mass at {by['plan'].takeoff_com_speed_m_s:.2f} m/s against the planned {math.sqrt(2 * g * sim_o.height):.3f} m/s (enough for
{com_rise:.3f} m); in flight the body rises with the centre of mass, the legs hanging
below it. The motors' commands (the plan's torque and the PD) peak at
{by['plan'].peak_motor_torque_Nm:.2f} N m, the plan's torque alone at {extra['sim_plan_peak_Nm']:.2f} N m.

With the stall torque as the limit, {by['stall'].saturated_fraction * 100:.0f}% of the push's commands are cut at
{robot.stall_torque:g} N m, yet the apex is {by['stall'].apex_gain_m:.3f} m: a torque limit alone lets the
joints run at any speed. With the envelope the motors give
{by['envelope'].saturated_fraction * 100:.0f}% of the commands less than asked and the apex drops to {by['envelope'].apex_gain_m:.3f} m: the motors'
speed, not their torque, is what they lack.

`tests/test_jump.py` holds the plan to the report's estimate (massless legs,
constant force: within 1%, exactly in fact), the CSV's torques to
`pmleg_inverse_dynamics` of its written states (the body's acceleration as
gravity; 1e-9), the legs' centres of mass to MuJoCo's (1e-12 m), the bad inputs to
one message and nothing partial, and a MuJoCo run to leaving the ground with the
centre of mass at the planned take-off speed and the body at the requested
height (each within 10%).

## Bad input

An unknown option (argparse's message, exit 2); a robot file that fails
validation or an option out of its range (`error: ...` naming the key or the
option and the rule, exit 2, nothing written); a squat or take-off height for
which the push leaves the legs' stroke (where `pmleg_body_ik` finds no solution,
or where the platforms would rise out of the stroke's heights: above their bases
the C closes the legs' mirror image, PMLEG_OK, which no leg can take; `--takeoff-height
0.12 --squat 0.09` was planned so, with exit 0): exit 1, and only `jump.json` is
written, listing the problems, e.g. for `--squat 0.35`:

```
jump: {extra['unreachable']}
```

An earlier run's `jump.csv` and `jump.png` are then removed, never left beside a
`jump.json` they do not belong to.
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="the jump's proof in MuJoCo; writes docs/motor-sizing.md")
    ap.add_argument("--jump", default=str(ROOT / "build" / "jump"), help="the folder python -m derive jump wrote")
    ap.add_argument("--no-docs", action="store_true", help="only print the figures")
    args = ap.parse_args(argv)
    from derive import jump
    folder = Path(args.jump)
    info = json.loads((folder / "jump.json").read_text())
    if info["problems"]:
        print(f"jump_sim: {folder}/jump.json lists problems", file=sys.stderr)
        return 1
    robot, sim_o, motion = jump_motion()
    sims = []
    for variant in VARIANTS:
        r = simulate(robot, sim_o, motion, variant)
        sims.append(r)
        print(f"jump_sim: {variant:<8} left the ground: {r.left_ground}, apex {r.apex_gain_m:.3f} m above take-off "
              f"({r.apex_gain_m / r.requested_m * 100:.0f}% of {r.requested_m:g} m), take-off body speed "
              f"{r.takeoff_body_speed_m_s:.2f} m/s, centre of mass {r.takeoff_com_speed_m_s:.2f} m/s, "
              f"peak command {r.peak_motor_torque_Nm:.2f} N m, {r.saturated_fraction * 100:.0f}% cut, "
              f"loops {r.max_loop_violation_m * 1e3:.2f} mm")
    o = jump.Options(**info["parameters"])
    env = envelope_height(robot, o.checked(robot))
    print(f"jump_sim: inside the envelope up to a jump height of {env[0]:.3f} m")
    extra = figures(robot, o)
    extra["envelope"] = env
    extra["sim_plan_peak_Nm"] = float(np.abs(motion.tau).max())
    extra["sim_T"] = float(motion.plan.t[-1])
    extra["sim_body_v"] = float(motion.plan.body_v[-1, 2])
    extra["sim_peak_speed"] = float(np.abs(motion.thetad).max())
    if not args.no_docs:
        path = write_docs(robot, info, folder / "jump.png", sims, sim_o, extra)
        print(f"jump_sim: wrote {path.relative_to(ROOT)} and docs/motor-sizing/jump.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
