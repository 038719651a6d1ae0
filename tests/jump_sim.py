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

from tests.simulate import DOCS, GENERATED, LEGS, ROOT, adr, leg_qpos, library, load, mujoco, set_leg

#: seconds the squat is held before the push
SETTLE = 0.1
#: seconds simulated at most after the push (the flight of a 0.5 m jump is 0.64 s)
FLIGHT = 1.0
VARIANTS = ("plan", "stall", "envelope")
#: seconds with every foot off the ground that count as leaving it
MIN_FLIGHT = 0.02


def jump_motion(options=None, folder: Path = GENERATED):
    """(robot, options, motion) of the jump planned for the MuJoCo robot's mass
    (default options otherwise), through the generated C of ``folder``."""
    from derive import jump, motion as mo
    from derive.robot import load as load_robot
    robot = load_robot(ROOT / "geometry" / "robot.toml")
    o = (options or jump.Options(mass=robot.mass)).checked(robot)
    lib = mo.library(folder, robot)
    legs = jump.leg_robot(robot, o)
    m = mo.evaluate(lib, legs, jump.plan(lib, legs, o))
    found = mo.problems(m)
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
    from derive.mjcf import SERVO_GROUP
    m, d = load("robot", folder)
    m.opt.disableactuator = 1 << SERVO_GROUP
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
        for k_ in range(m.neq):
            viol = max(viol, float(np.linalg.norm(d.site_xpos[m.eq_obj1id[k_]] - d.site_xpos[m.eq_obj2id[k_]])))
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
    legs = jump.leg_robot(robot, o)

    def inside(h):
        p = replace(o, height=h).checked(robot)
        mot = mo.evaluate(lib, legs, jump.plan(lib, legs, p))
        a = mo.actuators(robot, mot)
        return not mo.problems(mot) and all(v["inside_envelope"] for v in a.values()), a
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


# --- docs/motor-sizing.md --------------------------------------------------------------------------
def _fmt(x, nd=2):
    return f"{x:.{nd}f}"


def write_docs(info: dict, png: Path, sims: list[Result], env: tuple, sim_o, constant: dict, massless: dict,
               out: Path = DOCS) -> Path:
    """docs/motor-sizing.md from the jump's summary (jump.json), the simulations and
    the envelope's height; jump.png copied to docs/motor-sizing/jump.png."""
    (out / "motor-sizing").mkdir(exist_ok=True)
    shutil.copyfile(png, out / "motor-sizing" / "jump.png")
    from textwrap import dedent
    text = _document(info, sims, env, sim_o, constant, massless)
    path = out / "motor-sizing.md"
    path.write_text(dedent(text).lstrip())
    return path


def _document(info, sims, env, sim_o, constant, massless) -> str:
    from derive.jump import push
    a = info["actuators"]
    worst = min(a.values(), key=lambda v: v["margin"])
    g = info["g_m_s2"]
    s, h, m = info["squat_m"], info["height_m"], info["mass_kg"]
    v = info["takeoff_speed_m_s"]
    lo, hi = info["stroke_body_heights_m"]
    F_report = 10 * 10 * (0.5 + 0.2) / 0.2
    T_const = constant["push_duration_s"]
    ca = constant["actuators"]
    ma = massless["actuators"]
    rpm = 60 / (2 * math.pi)
    mean_rpm = (constant["theta_span_deg"] / 360) / T_const * 60
    per_act = info["peak_ground_force_N"] / 12
    hs, ha = env
    rows = "\n".join(
        f"| {r.variant} | {'yes' if r.left_ground else 'no'} | "
        + (f"{r.takeoff_time_s * 1e3:.1f} ms | {r.takeoff_body_speed_m_s:.2f} | {r.takeoff_com_speed_m_s:.2f} | "
           if r.left_ground else "- | - | - | ")
        + f"{r.apex_gain_m:.3f} | {r.apex_gain_m / r.requested_m * 100:.0f}% | {r.peak_motor_torque_Nm:.2f} | "
          f"{r.saturated_fraction * 100:.0f}% |" for r in sims)
    return f"""\
# Motor sizing from the jump's dynamics

*Written by `make jump` (`python -m derive jump`, then `tests/jump_sim.py`); the
figures are this run's. The command and its options: `python -m derive jump --help`.*

The report sizes its motors for a vertical jump (its section "Motor Sizing"): a
10 kg robot that squats 0.2 m and jumps 0.5 m. `python -m derive jump` plans that
push-off (derive/jump.py) and carries it to every joint through the generated C, as
the gait does (derive/motion.py): `pmleg_body_ik` for the legs' x and theta,
`pmleg_foot_jacobian` and `pmleg_joint_rates` for their rates, and
`pmleg_inverse_dynamics` for the torques that hold the ground forces
m (a + g), shared by the four feet, while the legs' own masses move. It writes
`jump.csv` (the gait's columns), `jump.json` and `jump.png`:

![the push-off on the torque-speed plane](motor-sizing/jump.png)

## The report's figures and this run's

Defaults: m = {m:g} kg, squat s = {s:g} m, jump height h = {h:g} m (the body's rise
above take-off), g = {g:g} m/s^2 (the report rounds it to 10), the `smooth` profile
(below); per actuator the worst of the twelve (all three indices are alike: the
push is vertical and the legs untilted, so every limb carries the same load).

| quantity | report | pmleg, smooth push | pmleg, constant force | why they differ |
|---|---|---|---|---|
| total ground force | 350 N | peak {info['peak_ground_force_N']:.0f} N | {constant['peak_ground_force_N']:.1f} N | the report's m g (h + s) / s = 10 * 10 * 0.7 / 0.2 = {F_report:.0f} N; with g = 9.81 it is {info['massless_estimate_N']:.1f} N, the constant force exactly (the test holds it to 1%). The smooth push starts from the weight and ends unloaded at take-off, so its plateau must be higher: {info['profile_plateau_over_weight']:.2f} m g |
| force per actuator | 30 N (350 / 12) | {per_act:.0f} N | {constant['peak_ground_force_N'] / 12:.1f} N | the same division; a limb's force is not a torque over the arm, see the next row |
| torque per actuator | 4.5 N m (30 N * 0.15 m) | peak {worst['peak_torque_Nm']:.2f}, RMS {worst['rms_torque_Nm']:.2f} N m | peak {max(x['peak_torque_Nm'] for x in ca.values()):.2f}, RMS {max(x['rms_torque_Nm'] for x in ca.values()):.2f} N m (massless legs: {max(x['peak_torque_Nm'] for x in ma.values()):.2f}) | the report multiplies the force by the whole arm l1, as if the limb pulled at right angles to it. pmleg_inverse_dynamics takes the real lever (J^-T: the limb's angle to the arm changes along the push) and adds the legs' own inertia and weight ({4 * 1.01:.2f} kg of the robot's moving parts; 1.01 kg a leg) |
| take-off speed | 1.87 m/s | {v:.3f} m/s | {v:.3f} m/s | v = sqrt(2 g h). The report writes "v^2 = 0.5 g h" and gets 1.87 m/s, which is sqrt(0.5 * 10 * 0.7): both the factor (0.5 for 2) and the height (h + s = 0.7 for h = 0.5) are off. With the report's own force the push gives v^2 = 2 (F / m - g) s = 2 * 25 * 0.2 = 10, v = 3.16 m/s (g = 10), the same as sqrt(2 g h) |
| push duration | 0.0748 s | {info['push_duration_s']:.4f} s | {T_const:.4f} s | the report's 1.87 / (35 - 10) with its wrong speed; 3.16 / 25 = 0.126 s with its own force. The constant push takes T = 2 s / v |
| joint travel | 40 deg | {constant['theta_span_deg']:.1f} deg | {constant['theta_span_deg']:.1f} deg | theta_i from the squat at {info['squat_height_m']:.3f} m to take-off at {info['takeoff_height_m']:.3f} m (body heights); the report's squat is not placed in the stroke (next section) |
| joint speed | 133 rpm | peak {worst['peak_speed_rpm']:.0f} rpm | peak {max(x['peak_speed_rpm'] for x in ca.values()):.0f} rpm (mean {mean_rpm:.0f}) | the report's 40 deg in 0.0748 s is 89 rpm, not 133, and a mean: from rest, the speed at take-off is twice the mean (constant force), and the lever dtheta/dz grows towards the stroke's ends |
| peak power per actuator | - | {worst['peak_power_W']:.0f} W | {max(x['peak_power_W'] for x in ca.values()):.0f} W | the motor's linear envelope gives at most stall * no-load / 4 = {info['motor']['peak_power_W']:.1f} W |
| inside the motor envelope | (4.5 N m and 133 rpm, i.e. the robot file's 6.75 N m stall and 200 rpm no-load with the safety factor 1.5) | {'yes' if all(x['inside_envelope'] for x in a.values()) else 'no'}: margin {worst['margin']:.2f} | {'yes' if all(x['inside_envelope'] for x in ca.values()) else 'no'}: margin {min(x['margin'] for x in ca.values()):.2f} | the report's pair (4.5 N m at 133 rpm) is itself outside the envelope it chose: 4.5 / 6.75 + 133 / 200 = {4.5 / 6.75 + 133 / 199.58:.2f} > 1. A motor delivers its stall torque at rest and none at its no-load speed, and the jump needs both at once |

**The result: the robot file's motors cannot make the report's jump.** The peak
torque ({worst['peak_torque_Nm']:.2f} N m smooth, {max(x['peak_torque_Nm'] for x in ca.values()):.2f}
N m constant) is near or above the stall torque of 6.75 N m, and the joints reach
{worst['peak_speed_rpm']:.0f} rpm, beyond the 200 rpm no-load speed; power is the
binding limit: {worst['peak_power_W']:.0f} W per actuator against the {info['motor']['peak_power_W']:.1f} W
the envelope allows. Within the envelope, with the same squat and take-off height,
the smooth push reaches a jump height of **{hs:.3f} m** (bisection on `--height`,
every sample inside; there actuator 1 peaks at {ha['1']['peak_torque_Nm']:.2f} N m and
{ha['1']['peak_speed_rpm']:.0f} rpm, margin {ha['1']['margin']:.3f}).

## Does a 0.2 m squat fit the leg's stroke?

**Not at the standing height.** Untilted, a leg reaches the ground for body
heights from {lo:.4f} m to {hi:.4f} m (the platform between z = -0.0980 and
-0.3995 m in the leg frame: the two type-1 singularities, docs/geometry.md's
0.3015 m stroke; `stroke` in derive/jump.py). At the robot file's stand height of
{info['stand_height_m']:g} m the body can sink {info['deepest_squat_at_stand_height_m']:.3f} m at most, and only into the
singularity, where dtheta/dz grows without bound; a 0.2 m squat from there
would put the platform 68 mm above the top of the stroke, which no leg reaches.

The stroke is longer than 0.2 m, so the squat fits higher up: the take-off height
(`--takeoff-height`) defaults to the one that centres the push in the stroke,
{info['takeoff_height_m']:.4f} m (the squat at {info['squat_height_m']:.4f} m),
{info['takeoff_height_m'] - hi:.4f} m from the lower end and
{info['squat_height_m'] - lo:.4f} m from the upper one. The robot therefore rises
from its stand ({info['stand_height_m']:g} m) to squat at {info['squat_height_m']:.3f} m before
the jump. A take-off nearer the middle of the stroke would lower the peak speed
(dtheta/dz is smallest at a body height near 0.48 m) but puts the squat into the
singularity; a take-off height for which the push leaves the stroke is reported
as a problem (below).

## The push-off profiles

- `constant` (`--profile constant`): the report's assumption, the total force
  m g (h + s) / s from the first instant to take-off. It jumps from the weight to
  {constant['peak_ground_force_N'] / (m * g):.1f} times the weight at the start and
  from there to nothing at take-off: a servo cannot follow that.
- `smooth` (the default): the force rises from the weight (the squat at rest) to a
  plateau over the first quarter of the push (`--ramp`) and falls to zero over the
  last, each ramp the quintic 10 x^3 - 15 x^4 + 6 x^5: the acceleration and the
  foot loads are continuous, and the feet leave the ground unloaded. For the same
  squat and take-off speed its plateau is higher ({info['profile_plateau_over_weight']:.2f} m g
  against {constant['peak_ground_force_N'] / (m * g):.2f} m g), and so are the torques.

Both plans treat the legs' bases as inertial (derive/motion.py): the body's own
acceleration of up to {info['profile_plateau_over_weight'] - 1:.1f} g does not enter the legs' inertial torques, and
the ground force m (a + g) lets every kilogram move with the body, while the
feet and, with an untilted leg on a foot that stands, the platform body (mp,
0.35 kg a leg) stay where they are. With massless legs (`--massless`) both
approximations are exact; MuJoCo (next section) measures what they leave out.

## Proof in MuJoCo

`tests/jump_sim.py` plays the smooth push-off, planned for the model's mass
({sim_o.mass:g} kg, the robot file's), on `generated/mujoco/robot.xml`: the robot
starts in the plan's squat at rest, holds it {SETTLE:g} s, and each joint's motor
gets the plan's torque plus a PD on the plan's angle and speed (the robot file's
servo gains, {sim_o and 'kp = 100 N m/rad, kv = 2 N m s/rad'}); after the push it holds the last angles. Three
torque limits: none (`plan`, the check of the plan itself), the stall torque
(`stall`, the model's ctrlrange) and the robot file's linear envelope
(`envelope`). Requested: the body {sim_o.height:g} m above the planned take-off
height {sim_o.takeoff_height:.4f} m.

| limit | leaves the ground | take-off after the push's start | body speed there [m/s] | whole robot's speed (centre of mass) [m/s] | apex of the body above take-off [m] | of the request | peak motor command [N m] | push commands cut by the limit |
|---|---|---|---|---|---|---|---|---|
{rows}

The planned take-off speed is {math.sqrt(2 * g * sim_o.height):.3f} m/s, at {push(sim_o, g)[1] * 1e3:.1f} ms.
Without limits the robot leaves the ground, but its apex falls short of the
request: the plan gives the *body* the take-off speed, and the legs, 4.04 of the
{sim_o.mass:g} kg, do not move with it (their feet and platforms stand still until
the feet lift), so the whole robot's centre of mass leaves slower; the body
then pulls the legs up and the robot flies with the centre of mass's momentum. A
jump of h with these legs needs the centre of mass, not the body, at sqrt(2 g h)
when the feet lift. With the motors' limits the push falls much further short:
the motors are too small for this jump (above).

The test `tests/test_jump.py` holds the plan to the report's estimate (massless
legs, constant force: within 1%), the CSV's torques to `pmleg_inverse_dynamics` of
its written states, the bad inputs to one message and nothing partial, and a short
MuJoCo run to leaving the ground.

## Bad input

Unknown options (argparse, exit 2), a robot file that fails validation and an
option out of its range (`error: ...`, exit 2, nothing written), and a squat or
take-off height the legs cannot reach: exit 1, and only `jump.json` is written,
with the problems, e.g. `leg fl, t = 0.0000 .. 0.0334 s: PMLEG_E_UNREACHABLE
(pmleg_body_ik: body height 0.2500 .. 0.3179 m, the untilted legs reach the ground
at 0.3180 .. 0.6195 m; change --squat or --takeoff-height)`; an earlier run's
`jump.csv` and `jump.png` are removed, never left beside a `jump.json` they do not
belong to.
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="the jump's proof in MuJoCo; writes docs/motor-sizing.md")
    ap.add_argument("--jump", default=str(ROOT / "build" / "jump"), help="the folder python -m derive jump wrote")
    ap.add_argument("--no-docs", action="store_true", help="only print the figures")
    args = ap.parse_args(argv)
    from derive import jump, motion as mo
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
    o10 = jump.Options(**{k: v for k, v in info["parameters"].items()})
    env = envelope_height(robot, o10.checked(robot))
    print(f"jump_sim: inside the envelope up to a jump height of {env[0]:.3f} m")
    lib = mo.library(GENERATED, robot)
    extra = {}
    for name, o in (("constant", replace(o10, profile="constant")),
                    ("massless", replace(o10, profile="constant", massless=True))):
        o = o.checked(robot)
        legs = jump.leg_robot(robot, o)
        mot = mo.evaluate(lib, legs, jump.plan(lib, legs, o))
        d = jump.summary(legs, o, mot, mo.problems(mot))
        d["theta_span_deg"] = float(np.degrees(np.abs(mot.theta[-1, 0, 0] - mot.theta[0, 0, 0])))
        extra[name] = d
    if not args.no_docs:
        path = write_docs(info, folder / "jump.png", sims, env, sim_o, extra["constant"], extra["massless"])
        print(f"jump_sim: wrote {path.relative_to(ROOT)} and docs/motor-sizing/jump.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
