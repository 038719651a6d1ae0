"""The trot of `python -m derive gait` on the simulated robot (generated/mujoco/robot.xml):
from the keyframe stand, each leg's servos follow theta(t) and its motors add the
feed-forward tau(t) of the plan. ``python -m tests.gait_sim DIR`` (make gait) measures
whether the robot falls, its speed against the command, how far the feet are from
their planned paths, and writes docs/gait.md with the figures and an animation.

Imports MuJoCo; derive/ does not (the plan is the derivation's, the check is here).
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from derive.motion import read_csv
from derive.robot import LEGS
from tests import simulate as S

ROOT = S.ROOT
DOCS = ROOT / "docs"
FIGURES = DOCS / "gait"
#: the robot has fallen if its body drops below this fraction of the planned height or tilts more than this
FALL_HEIGHT, FALL_TILT = 0.6, 0.5


@dataclass
class Trot:
    t: np.ndarray               # (K,) sample times [s]
    body: np.ndarray            # (K, 3) body origin, world [m]
    tilt: np.ndarray            # (K,) [rad]
    feet: np.ndarray            # (K, 4, 3) foot sites, world [m]
    planned: np.ndarray         # (K, 4, 3) the plan's feet, world [m]
    violation: np.ndarray       # (K,) loop violation [m]
    legs: np.ndarray            # (K, 4, 3) foot sites in their legs' base frames [m]
    planned_legs: np.ndarray    # (K, 4, 3) the plan's (the CSV's foot_x, foot_y, foot_z)
    fell: bool
    seconds: float              # wall time of the simulation
    frames: list                # rendered RGB frames (if asked)

    def speed(self, t0: float) -> float:
        """Mean body speed along x after t0 [m/s]."""
        k = self.t >= t0 - 1e-12
        return float((self.body[-1, 0] - self.body[k][0, 0]) / (self.t[-1] - self.t[k][0]))

    def tracking(self, frame: str = "world") -> tuple[float, float]:
        """Largest and RMS distance of the feet from their planned paths [m], in the world
        or in their legs' frames (``frame="leg"``: the legs' own tracking, without the
        body's lag or the feet's slip)."""
        a, b = (self.feet, self.planned) if frame == "world" else (self.legs, self.planned_legs)
        e = np.linalg.norm(a - b, axis=2)
        return float(e.max()), float(np.sqrt(np.mean(e ** 2)))


def turned(robot, v) -> np.ndarray:
    """Vectors (T, 4, 3) given in the legs' base frames, in the axes of a level body:
    Rz(yaw_k) v (docs/conventions.md, the robot)."""
    out = np.empty_like(v)
    for k, m in enumerate(robot.mounts):
        c, s = math.cos(math.radians(m.yaw_deg)), math.sin(math.radians(m.yaw_deg))
        out[:, k] = np.column_stack([c * v[:, k, 0] - s * v[:, k, 1], s * v[:, k, 0] + c * v[:, k, 1], v[:, k, 2]])
    return out


def world_feet(cols, info, robot) -> tuple[np.ndarray, np.ndarray]:
    """Times and planned world feet (T, 4, 3) from the CSV's leg-frame feet and the body's
    planned position (level body: world = body + mount + Rz(yaw) F_leg)."""
    from derive import gait
    t = cols["t"][::4]
    o = gait.Options.from_parameters(info["parameters"])
    F = np.stack([cols[f"foot_{a}"] for a in "xyz"], axis=1).reshape(len(t), 4, 3)
    body = np.zeros((len(t), 1, 3))
    body[:, 0, 0], body[:, 0, 2] = gait.body_motion(o, t)[0], o.body_height
    return t, body + np.array([m.position for m in robot.mounts]) + turned(robot, F)


def trot(folder: Path, frames_per_second: float = 0.0, size=(320, 240), models: Path = S.GENERATED,
         robot: Path | None = None) -> tuple[Trot, dict]:
    """Play DIR/gait.csv on the robot of ``models``/mujoco/robot.xml (default generated/)
    from `stand`; sample at the first step at or after each plan step, the plan
    interpolated to the sample's time (the model's timestep need not divide the
    plan's). ``robot``: the robot file planned (default gait.json's, from the root)."""
    from derive import robot as robot_file
    mj = S.mujoco()
    info = json.loads((folder / "gait.json").read_text())
    robot = robot_file.load(robot if robot is not None else ROOT / info["robot"])   # an absolute path stays itself
    cols = read_csv(folder / "gait.csv")
    n = len(cols["t"]) // 4
    t_plan = cols["t"][::4]
    theta, thetad, tau = (np.stack([cols[f"{q}_{i}"] for i in (1, 2, 3)], axis=1).reshape(n, 4, 3)
                          for q in ("theta", "thetad", "tau"))
    _, planned = world_feet(cols, info, robot)
    m, d = S.load("robot", models)
    # MuJoCo's position servo is kp (target - q) - kv qdot: its damping acts on the joint's
    # speed, not on the error. Led by kv/kp thetad the target gives kp (theta - q) +
    # kv (thetad - qdot), a PD servo along the plan (without the lead, the damping
    # fights every planned motion and eats the motors' torque).
    theta = theta + robot.servo_kv / robot.servo_kp * thetad
    S.reset(m, d, "stand")
    servo = [[m.actuator(f"{leg}_servo_{i}").id for i in (1, 2, 3)] for leg in LEGS]
    motor = [[m.actuator(f"{leg}_motor_{i}").id for i in (1, 2, 3)] for leg in LEGS]
    body = d.body("body")
    h = m.opt.timestep
    steps = int(round(t_plan[-1] / h))
    samples, frames, fell = [], [], False
    renderer = cam = None
    if frames_per_second:
        S.ensure_gl()
        renderer = mj.Renderer(m, size[1], size[0])
        cam = mj.MjvCamera()
        cam.distance, cam.azimuth, cam.elevation = 1.6, 120.0, -15.0
    next_frame = 0.0

    def sample():
        R = body.xmat.reshape(3, 3)
        return (d.time, body.xpos.copy(), math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2]),
                np.array([d.site(f"{leg}_foot").xpos.copy() for leg in LEGS]), S.loop_violation(m, d),
                np.array([S.foot(d, f"{leg}_") for leg in LEGS]))
    start = time.perf_counter()
    j, due = 0, 0                     # the plan step under way, the next plan step to sample
    for step in range(steps + 1):
        tk = d.time
        while j + 1 < n and t_plan[j + 1] <= tk + 1e-12:
            j += 1
        if due < n and tk >= t_plan[due] - 1e-9:
            due = j + 1
            samples.append(sample())
            z, tilt = samples[-1][1][2], samples[-1][2]
            fell |= z < FALL_HEIGHT * info["parameters"]["body_height"] or tilt > FALL_TILT
        if renderer is not None and tk >= next_frame - 1e-12:
            cam.lookat[:] = [body.xpos[0], 0.0, 0.25]
            renderer.update_scene(d, cam)
            frames.append(renderer.render().copy())
            next_frame += 1.0 / frames_per_second
        if step == steps:
            break
        w = 0.0 if j + 1 >= n else (tk - t_plan[j]) / (t_plan[j + 1] - t_plan[j])
        k1 = min(j + 1, n - 1)
        for k in range(4):
            for i in range(3):
                d.ctrl[servo[k][i]] = (1 - w) * theta[j, k, i] + w * theta[k1, k, i]
                d.ctrl[motor[k][i]] = (1 - w) * tau[j, k, i] + w * tau[k1, k, i]
        mj.mj_step(m, d)
    seconds = time.perf_counter() - start
    if renderer is not None:
        renderer.close()
    ts = np.array([s[0] for s in samples])
    F = np.stack([cols[f"foot_{a}"] for a in "xyz"], axis=1).reshape(n, 4, 3)

    def at(v):                        # the plan's (n, 4, 3) at the sample times
        flat = v.reshape(n, -1)
        return np.stack([np.interp(ts, t_plan, flat[:, c]) for c in range(flat.shape[1])], axis=1).reshape(-1, 4, 3)
    out = Trot(ts, np.array([s[1] for s in samples]), np.array([s[2] for s in samples]),
               np.array([s[3] for s in samples]), at(planned), np.array([s[4] for s in samples]),
               np.array([s[5] for s in samples]), at(F), fell, seconds, frames)
    return out, info


def save_gif(frames, path: Path, fps: float) -> None:
    from PIL import Image
    imgs = [Image.fromarray(f).convert("P", palette=Image.ADAPTIVE, colors=48) for f in frames]
    imgs[0].save(path, save_all=True, append_images=imgs[1:], duration=int(round(1000 / fps)), loop=0,
                 optimize=True)


def _plot(r: Trot, info: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    e = np.linalg.norm(r.feet - r.planned, axis=2)
    for k, leg in enumerate(LEGS):
        ax[0].plot(r.t, 1e3 * e[:, k], label=leg, lw=1)
    ax[0].set(xlabel="t [s]", ylabel="foot off its planned path [mm]", title="foot tracking (MuJoCo vs plan)")
    ax[0].legend(fontsize=8)
    ax[1].plot(r.t, r.body[:, 0], label="MuJoCo body x")
    from derive import gait
    o = gait.Options.from_parameters(info["parameters"])
    ax[1].plot(r.t, gait.body_motion(o, r.t)[0], "--", label="planned")
    ax[1].set(xlabel="t [s]", ylabel="body x [m]", title="body travel")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    folder = Path(argv[0] if argv else ROOT / "build" / "gait")
    fps = 20.0
    r, info = trot(folder, fps)
    bare, _ = trot(folder)                   # the real-time factor without the rendering
    p = info["parameters"]
    ramp_end = p["ramp_cycles"] * p["period"]
    v = r.speed(ramp_end)
    e_max, e_rms = r.tracking()
    l_max, l_rms = r.tracking("leg")
    ok = (not r.fell) and abs(v - p["speed"]) <= 0.2 * p["speed"]
    FIGURES.mkdir(parents=True, exist_ok=True)
    save_gif(r.frames, FIGURES / "trot.gif", fps)
    shutil.copy(folder / "gait.png", FIGURES / "gait.png")
    _plot(r, info, FIGURES / "tracking.png")
    a = info["actuators"]
    lines = [f"| {i} | {a[i]['peak_torque_Nm']:.2f} | {a[i]['rms_torque_Nm']:.2f} | {a[i]['peak_speed_rpm']:.0f} | "
             f"{a[i]['peak_power_W']:.1f} | {'yes' if a[i]['inside_envelope'] else 'no'} | {a[i]['margin']:.2f} |"
             for i in ("1", "2", "3")]
    section = "\n".join([
        f"Plan: {p['speed']:g} m/s, stride {p['period']:g} s ({p['stride_length_m'] * 1e3:.0f} mm), duty "
        f"{p['duty']:g}, step height {p['step_height'] * 1e3:.0f} mm, body at {p['body_height']:g} m, {p['cycles']} "
        f"strides ({info['duration_s']:.2f} s, the first {p['ramp_cycles']:g} ramping the speed up), "
        f"{p['rate']:g} samples per second.", "",
        "| actuator | peak torque [N m] | RMS torque [N m] | peak speed [rpm] | peak power [W] | inside the motor "
        "envelope | margin |", "|---|---|---|---|---|---|---|", *lines, "",
        "On the simulated robot (servo targets theta(t), feed-forward tau(t), from `stand`):", "",
        f"- fell: **{'yes' if r.fell else 'no'}** (body below {FALL_HEIGHT:g} of its height or tilted more than "
        f"{FALL_TILT:g} rad at any sample); largest tilt {r.tilt.max():.3f} rad;",
        f"- body speed after the ramp: **{v:.3f} m/s** against {p['speed']:g} m/s commanded "
        f"({100 * (v / p['speed'] - 1) if p['speed'] else 0.0:+.1f} %; the goal: within 20 %);",
        f"- feet off their planned paths in the world: largest {e_max * 1e3:.1f} mm, RMS {e_rms * 1e3:.1f} mm "
        f"(the body's lag and the feet's slip included); in their legs' frames (the legs' own tracking): "
        f"largest {l_max * 1e3:.1f} mm, RMS {l_rms * 1e3:.1f} mm;",
        f"- loop violation at most {r.violation.max():.1e} m; simulated {bare.t[-1]:.2f} s in {bare.seconds:.2f} s "
        f"(real-time factor {bare.t[-1] / bare.seconds:.1f}, without the rendering).", "",
        "![the trot](gait/trot.gif)", "", "![feet and torques over the last stride](gait/gait.png)", "",
        "![tracking](gait/tracking.png)"])
    path = DOCS / "gait.md"
    text = path.read_text()
    start, end = "<!-- gait:start (make gait writes this section) -->", "<!-- gait:end -->"
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    path.write_text(head + start + "\n" + section + "\n" + end + tail)
    print(f"trot on MuJoCo: fell {r.fell}, speed {v:.3f} m/s (commanded {p['speed']:g}), feet off their paths "
          f"max {e_max * 1e3:.1f} mm RMS {e_rms * 1e3:.1f} mm (leg frames {l_max * 1e3:.1f}, {l_rms * 1e3:.1f} mm), "
          f"tilt {r.tilt.max():.3f} rad; docs/gait.md written")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
