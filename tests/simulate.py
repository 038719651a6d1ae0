"""The MuJoCo models of generated/mujoco/ against pmleg, and `make simulate`.

The scenarios (docs/simulation.md), shared by the tests (tests/test_mujoco_*.py, which
run them for the shortest time their checks need) and by `make simulate` (python -m
tests.simulate), which runs them in full, writes the plots and the rendered image
into docs/simulation/, the figures into docs/simulation.md and prints the
real-time factor of each simulation:

* the leg's configurations from pmleg's IK (the C library, tests/pmleg_c.py): theta,
  the elbows phi - theta and the ball joint's quaternion;
* statics: the torques that hold the leg against gravity and a foot load, from
  MuJoCo's model alone, against pmleg_inverse_dynamics;
* dynamics: one torque history (pmleg's gravity torques at home and a smooth
  excitation) applied to the MuJoCo leg and to pmleg's forward dynamics (RK4, 1 ms);
* the robot standing from its keyframe with its ctrl held.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from derive.robot import LEGS      # the legs' order, as the models name them (re-exported)
from tests.workspace import Units, units

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ROOT / "generated"
DOCS = ROOT / "docs"
FIGURES = DOCS / "simulation"

#: The dynamic scenario: 2 s; the agreement is checked over the first 0.5 s.
DYNAMIC_SECONDS, AGREE_SECONDS = 2.0, 0.5
#: pmleg's side: RK4 with this step [s].
RK4_STEP = 1e-3
#: The excitation: amplitude [N m] of each motor's sum of sines (the tilts reach
#: about 0.28 rad in 2 s; at 0.08 N m they pass 1 rad before 2 s, the leg tipping
#: over), its frequencies [Hz] and phases [rad], and the ramp [s] that starts it from zero.
EXCITATION = {"amplitude": 0.07, "ramp": 0.25,
              "terms": (((1.3, 0.0), (3.4, 1.0)), ((2.1, 2.0), (1.3, 0.3)), ((3.4, 4.0), (2.1, 2.5)))}
STAND_SECONDS = 10.0


def mujoco():
    import mujoco as mj
    return mj


# --- the models -------------------------------------------------------------------------------
def load(name: str, folder: Path = GENERATED):
    """(MjModel, MjData) of generated/mujoco/<name>.xml."""
    mj = mujoco()
    m = mj.MjModel.from_xml_path(str(folder / "mujoco" / f"{name}.xml"))
    return m, mj.MjData(m)


def motors_only(m) -> None:
    """Disable the servos' actuator group: the motors alone drive the joints."""
    from derive.mjcf import SERVO_GROUP
    m.opt.disableactuator = 1 << SERVO_GROUP


def reset(m, d, key: str) -> None:
    mj = mujoco()
    mj.mj_resetDataKeyframe(m, d, mj.mj_name2id(m, mj.mjtObj.mjOBJ_KEY, key))
    mj.mj_forward(m, d)


def loop_violation(m, d) -> float:
    """The largest distance between the two sites of a connect [m] (after mj_forward or a step)."""
    out = 0.0
    for k in range(m.neq):
        out = max(out, float(np.linalg.norm(d.site_xpos[m.eq_obj1id[k]] - d.site_xpos[m.eq_obj2id[k]])))
    return out


def equality_jacobian(m, d) -> np.ndarray:
    """The rows of efc_J that belong to the equality constraints (after mj_forward)."""
    mj = mujoco()
    rows = d.efc_type == mj.mjtConstraint.mjCNSTR_EQUALITY
    return np.asarray(d.efc_J).reshape(d.nefc, m.nv)[rows]


def degrees_of_freedom(m, d) -> int:
    """nv less the rank of the equality constraints' Jacobian (its singular values
    counted down to 1e-9 of its largest: free of the leg's size)."""
    sv = np.linalg.svd(equality_jacobian(m, d), compute_uv=False)
    return m.nv - int(np.sum(sv > 1e-9 * sv.max())) if sv.size else m.nv


def adr(m, name: str) -> tuple[int, int]:
    """(qpos address, dof address) of a joint."""
    j = m.joint(name)
    return int(j.qposadr[0]), int(j.dofadr[0])


def task(d, prefix: str = "") -> np.ndarray:
    """pmleg's task coordinates (z, psi_x, psi_y) of a leg from MuJoCo's state: the
    platform body's origin and axes in the leg's base frame (R = Rx Ry Rz)."""
    base, plat = d.body(prefix + "base"), d.body(prefix + "platform")
    Rb = base.xmat.reshape(3, 3)
    R = Rb.T @ plat.xmat.reshape(3, 3)
    O7 = Rb.T @ (plat.xpos - base.xpos)
    return np.array([O7[2], math.atan2(-R[1, 2], R[2, 2]), math.asin(max(-1.0, min(1.0, R[0, 2])))])


def foot(d, prefix: str = "") -> np.ndarray:
    base = d.body(prefix + "base")
    return base.xmat.reshape(3, 3).T @ (d.site(prefix + "foot").xpos - base.xpos)


# --- pmleg -------------------------------------------------------------------------------------
def library(folder: Path = GENERATED):
    from tests.pmleg_c import PmlegC
    return PmlegC(folder)


def leg_qpos(lib, x, limb_angles_deg, g=None) -> np.ndarray:
    """MuJoCo qpos of the leg (N, 10), in the model's joint order, from pmleg's IK and
    platform pose (the C library, for the geometry struct ``g``, default the library's
    own): theta_1, phi_1 - theta_1, ball_1, theta_2, ... (derive/mjcf.py joint_qpos,
    as the keyframes)."""
    from derive.mjcf import joint_qpos
    x = np.atleast_2d(x)
    g = lib.default if g is None else g
    st, (theta, phi) = lib.run("pmleg_ik", g, [x], [3, 3])
    sp, (pose,) = lib.run("pmleg_platform", g, [x], [6])
    if np.any(st != 0) or np.any(sp != 0):
        raise ValueError("pmleg_ik or pmleg_platform failed at a task point")
    a1 = math.radians(limb_angles_deg[0])
    return np.array([joint_qpos(theta[k], phi[k], pose[k], a1) for k in range(len(x))])


def set_leg(m, d, qpos, prefix: str = "") -> None:
    """Write one leg's qpos (leg_qpos order) into MuJoCo's state by joint name."""
    names = ["theta_1", "phi_1", "ball_1", "theta_2", "phi_2", "theta_3", "phi_3"]
    sizes = [1, 1, 4, 1, 1, 1, 1]
    k = 0
    for name, n in zip(names, sizes):
        a, _ = adr(m, prefix + name)
        d.qpos[a:a + n] = qpos[k:k + n]
        k += n


#: Torques are compared relative to their largest, but to no less than this fraction of the
#: leg's torque unit (workspace.Units: its moving weight times l1 + l2), so that a figure never
#: divides by zero (the torques at home of a leg without gravity are 0).
TORQUE_FLOOR = 1e-3
#: The foot loads of the model checks: each entry normal with this deviation, in the leg's force
#: unit (its moving weight m g; about 30 N for the default leg, 3 m g: a standing robot's foot).
FOOT_LOAD = 3.0


def torque_difference(a, b, u) -> float:
    """The largest difference of the torques a from b relative to the largest of b, or to
    TORQUE_FLOOR of the leg's torque unit where b is smaller (``u``: workspace.Units)."""
    return float(np.abs(np.asarray(a) - b).max() / max(float(np.abs(b).max()), TORQUE_FLOOR * u.torque))


def pose_checks(m, d, lib, xs, fs, g=None, u=None) -> tuple[float, set, float]:
    """The leg model set to pmleg's IK at the task points xs, each holding the foot force
    of its row of fs: (the largest loop violation [l1 + l2], the degrees of freedom
    seen, the largest relative difference of MuJoCo's static torques from
    pmleg_inverse_dynamics: torque_difference). ``g``: the geometry struct of the
    model's leg (default the library's own), ``u`` its units (workspace.Units)."""
    mj = mujoco()
    g = lib.default if g is None else g
    u = units(lib.folder) if u is None else u
    z = np.zeros_like(xs)
    _, (tau,) = lib.run("pmleg_inverse_dynamics", g, [xs, z, z, fs], [3])
    viol, dofs, stat = 0.0, set(), 0.0
    for q, f, t in zip(leg_qpos(lib, xs, lib.manifest["geometry"]["limb_angles_deg"], g), fs, tau):
        set_leg(m, d, q)
        mj.mj_forward(m, d)
        viol = max(viol, loop_violation(m, d) / u.length)
        dofs.add(degrees_of_freedom(m, d))
        stat = max(stat, torque_difference(static_torques(m, d, f), t, u))
    return viol, dofs, stat


def random_poses(n: int, seed: int = 12, tilt: float = 0.3) -> np.ndarray:
    """Task points inside the default leg's working box: z in [-0.33, -0.17] m, |psi| <= tilt."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.33, -0.17, n), rng.uniform(-tilt, tilt, n), rng.uniform(-tilt, tilt, n)])


def home_x(lib, g=None) -> np.ndarray:
    """pmleg's home pose x = (z_home, 0, 0) of the library's default geometry (or of the
    geometry struct ``g``), by the reference's formula (tests/reference/kinematics.py
    home, docs/conventions.md)."""
    from tests.reference import kinematics as ref
    return ref.home(lib.default if g is None else g)


# --- statics -----------------------------------------------------------------------------------
def static_torques(m, d, f_foot) -> np.ndarray:
    """The motor torques that hold the leg at rest in its current configuration against
    gravity and the foot force f_foot (what the ground exerts on the foot, base frame),
    from MuJoCo's model alone: qfrc_bias = B tau + J_eq^T lambda + J_foot^T f, solved
    for (tau, lambda) (9 equations, 3 torques and 6 connect forces)."""
    mj = mujoco()
    d.qvel[:] = 0
    motors_only(m)
    motors = [k for k in range(m.nu) if m.actuator(k).name.startswith("motor_")]
    B = np.zeros((m.nv, len(motors)))
    for c, k in enumerate(motors):
        d.ctrl[:] = 0
        d.ctrl[k] = 1.0
        mj.mj_forward(m, d)
        B[:, c] = d.qfrc_actuator
    d.ctrl[:] = 0
    mj.mj_forward(m, d)
    Jeq = equality_jacobian(m, d)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mj.mj_jacSite(m, d, jp, jr, m.site("foot").id)
    A = np.hstack([B, Jeq.T])
    sol, *_ = np.linalg.lstsq(A, d.qfrc_bias - jp.T @ np.asarray(f_foot), rcond=None)
    return sol[:len(motors)]


# --- dynamics ----------------------------------------------------------------------------------
def excitation(t: float) -> np.ndarray:
    """The smooth torque excitation [N m] at time t (zero at t = 0 with its rates)."""
    ramp = math.sin(0.5 * math.pi * min(t, EXCITATION["ramp"]) / EXCITATION["ramp"]) ** 2
    return EXCITATION["amplitude"] * ramp * np.array(
        [sum(c * math.sin(2 * math.pi * f * t + ph) for c, (f, ph) in zip((1.0, 0.5), terms))
         for terms in EXCITATION["terms"]])


class PmlegForwardDynamics:
    """xdd from pmleg_forward_dynamics (the C library)."""

    name = "pmleg_forward_dynamics"

    def __init__(self, lib):
        self.lib = lib

    def __call__(self, x, xd, tau, f) -> np.ndarray:
        st, (xdd,) = self.lib.run("pmleg_forward_dynamics", self.lib.default, [x, xd, tau, f], [3])
        if st[0] != 0:
            raise RuntimeError(f"pmleg_forward_dynamics returned {st[0]} at x = {x}")
        return xdd[0]


def rk4(fd, x0, T: float, h: float, torque, f=np.zeros(3)):
    """RK4 on (x, xd) with xdd = fd(x, xd, torque(t), f); (t, x, xd) at every step."""
    n = int(round(T / h))
    t = np.arange(n + 1) * h
    X, V = np.zeros((n + 1, 3)), np.zeros((n + 1, 3))
    X[0] = x0
    for k in range(n):
        x, v, tk = X[k], V[k], t[k]
        a1 = fd(x, v, torque(tk), f)
        a2 = fd(x + 0.5 * h * v, v + 0.5 * h * a1, torque(tk + 0.5 * h), f)
        v2 = v + 0.5 * h * a1
        a3 = fd(x + 0.5 * h * v2, v + 0.5 * h * a2, torque(tk + 0.5 * h), f)
        v3 = v + 0.5 * h * a2
        a4 = fd(x + h * v3, v + h * a3, torque(tk + h), f)
        v4 = v + h * a3
        X[k + 1] = x + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
        V[k + 1] = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return t, X, V


@dataclass
class Dynamic:
    """The dynamic scenario's trajectories on pmleg's grid (every RK4_STEP)."""

    t: np.ndarray
    x_mujoco: np.ndarray
    x_pmleg: np.ndarray
    theta_mujoco: np.ndarray
    theta_pmleg: np.ndarray
    foot_mujoco: np.ndarray
    foot_pmleg: np.ndarray
    violation: np.ndarray           # loop violation at every MuJoCo step [m]
    t_violation: np.ndarray
    forward_dynamics: str
    seconds: dict = field(default_factory=dict)

    def task_error(self, x_mujoco, until: float) -> tuple[float, float]:
        """Largest differences up to ``until`` [s] of MuJoCo task coordinates (sampled as
        x_mujoco) from pmleg's: z [m], tilts [rad]."""
        k = self.t <= until + 1e-12
        return (float(np.abs(x_mujoco[k, 0] - self.x_pmleg[k, 0]).max()),
                float(np.abs(x_mujoco[k, 1:] - self.x_pmleg[k, 1:]).max()))

    def error(self, until: float) -> dict:
        """Largest differences up to ``until`` [s]: z [m], tilts [rad], theta [rad], foot [m]."""
        k = self.t <= until + 1e-12
        z, psi = self.task_error(self.x_mujoco, until)
        return {"z": z, "psi": psi,
                "theta": float(np.abs(self.theta_mujoco[k] - self.theta_pmleg[k]).max()),
                "foot": float(np.linalg.norm(self.foot_mujoco[k] - self.foot_pmleg[k], axis=1).max())}


def leg_torque(lib):
    """(x_home, tau(t)): the torque history pmleg's gravity torques at home + excitation(t)."""
    x0 = home_x(lib)
    z = np.zeros(3)
    st, (tau_g,) = lib.run("pmleg_inverse_dynamics", lib.default, [x0, z, z, z], [3])
    if st[0] != 0:
        raise RuntimeError("pmleg_inverse_dynamics failed at home")
    tau_g = tau_g[0]
    return x0, lambda t: tau_g + excitation(t)


def _apply(m, settings: dict | None) -> None:
    """Another timestep, or solref / solimp of every connect, on a loaded model."""
    if settings:
        m.opt.timestep = settings.get("timestep", m.opt.timestep)
        for k in range(m.neq):
            m.eq_solref[k] = settings.get("solref", m.eq_solref[k])
            m.eq_solimp[k] = settings.get("solimp", m.eq_solimp[k])


def mujoco_leg(T: float, torque, folder: Path = GENERATED, settings: dict | None = None) -> dict:
    """The MuJoCo leg (motors only) from the keyframe home at rest, ctrl = torque at each
    step's midpoint: its task coordinates, theta and foot every RK4_STEP, and the loop
    violation after every step. ``settings``: timestep, solref, solimp to use instead of
    the model's (the comparison of docs/simulation.md)."""
    mj = mujoco()
    m, d = load("leg", folder)
    motors_only(m)
    _apply(m, settings)
    reset(m, d, "home")
    dt = m.opt.timestep
    per = int(round(RK4_STEP / dt))
    n = int(round(T / dt))
    thetas = [adr(m, f"theta_{i}")[0] for i in (1, 2, 3)]
    xs, th, ft, viol, tv = [task(d)], [d.qpos[thetas].copy()], [foot(d)], [], []
    start = time.perf_counter()
    for k in range(n):
        d.ctrl[:3] = torque(d.time + 0.5 * dt)
        mj.mj_step(m, d)
        mj.mj_kinematics(m, d)         # mj_step leaves the positions of the step's start
        viol.append(loop_violation(m, d))
        tv.append(d.time)
        if (k + 1) % per == 0:
            xs.append(task(d))
            th.append(d.qpos[thetas].copy())
            ft.append(foot(d))
    return {"x": np.array(xs), "theta": np.array(th), "foot": np.array(ft), "violation": np.array(viol),
            "t_violation": np.array(tv), "seconds": time.perf_counter() - start}


def leg_dynamic(T: float = DYNAMIC_SECONDS, pmleg_seconds: float | None = None, folder: Path = GENERATED) -> Dynamic:
    """The torque history tau(t) = pmleg's gravity torques at home + excitation(t),
    applied for T seconds to the MuJoCo leg (motors only, from the keyframe home at
    rest) and for ``pmleg_seconds`` (default T) to pmleg's forward dynamics (RK4)."""
    lib = library(folder)
    fd = PmlegForwardDynamics(lib)
    x0, torque = leg_torque(lib)
    mj = mujoco_leg(T, torque, folder)
    start = time.perf_counter()
    t, X, _ = rk4(fd, x0, T if pmleg_seconds is None else pmleg_seconds, RK4_STEP, torque)
    seconds = {"mujoco": mj["seconds"], "pmleg": time.perf_counter() - start}
    _, (theta, _phi) = lib.run("pmleg_ik", lib.default, [X], [3, 3])
    _, (F,) = lib.run("pmleg_foot", lib.default, [X], [3])
    k = len(t)
    return Dynamic(t, mj["x"][:k], X, mj["theta"][:k], theta, mj["foot"][:k], F, mj["violation"],
                   mj["t_violation"], fd.name, seconds)


def stepping_rtf(name: str, key: str, T: float, folder: Path = GENERATED) -> float:
    """Simulated over wall-clock seconds of mj_step alone from a keyframe, ctrl held."""
    mj = mujoco()
    m, d = load(name, folder)
    reset(m, d, key)
    n = int(round(T / m.opt.timestep))
    start = time.perf_counter()
    for _ in range(n):
        mj.mj_step(m, d)
    return T / (time.perf_counter() - start)


# --- the robot --------------------------------------------------------------------------------
@dataclass
class Stand:
    t: np.ndarray
    height: np.ndarray       # body origin above the ground [m]
    tilt: np.ndarray         # angle between the body's z axis and the vertical [rad]
    yaw: np.ndarray          # the body's yaw [rad]
    violation: np.ndarray    # largest loop violation of the 8 connects [m]
    seconds: float
    simulated: float

    @property
    def drift(self) -> float:
        return float(np.abs(self.height - self.height[0]).max())


def robot_stand(T: float = STAND_SECONDS, folder: Path = GENERATED, every: int = 10,
                servo: dict | None = None, settings: dict | None = None) -> Stand:
    """From the keyframe stand, ctrl held: body height, tilt, yaw and loop violation,
    every ``every`` steps and after the last (at the model's timestep, for at least T).
    ``servo``: kp, kv of every servo, ``settings``: timestep, solref, solimp of the
    connects, instead of the model's (the comparisons of docs/simulation.md)."""
    mj = mujoco()
    m, d = load("robot", folder)
    _apply(m, settings)
    if servo:
        for k in range(m.nu):
            if "_servo_" in m.actuator(k).name:
                m.actuator_gainprm[k, 0], m.actuator_biasprm[k, 1] = servo["kp"], -servo["kp"]
                m.actuator_biasprm[k, 2] = -servo["kv"]
    reset(m, d, "stand")
    n = math.ceil(T / m.opt.timestep - 1e-6)      # at least T
    body = d.body("body")

    def sample():
        R = body.xmat.reshape(3, 3)
        tilt = math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])
        return [d.time, float(body.xpos[2]), tilt, math.atan2(R[1, 0], R[0, 0]),
                loop_violation(m, d)]
    out = [sample()]
    start = time.perf_counter()
    for k in range(n):
        mj.mj_step(m, d)
        if (k + 1) % every == 0 or k + 1 == n:
            mj.mj_kinematics(m, d)
            out.append(sample())
    sec = time.perf_counter() - start
    a = np.array(out)
    return Stand(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], sec, T)


# --- similar robots ------------------------------------------------------------------------------
#: The robots similar to the default compared (tests/similar.py: every key of the robot file in
#: its units), at these scales: the default robot in other units.
SIMILAR_SCALES = (0.3, 3.0)


def similar_robot(model, folder: Path, s: float):
    """tests/similar.py's robot at scale s written into ``folder`` with its MuJoCo models,
    rendered from the default
    leg's derivation ``model`` (derive.model.build_model) with its leg's values
    (derive.mjcf.render's ``geometry``): its Robot."""
    from derive import mjcf
    from derive import robot as robot_file
    from tests import similar
    folder = Path(folder)
    r = robot_file.load(similar.write(folder, s))
    for path, text in mjcf.render(model, r, geometry=r.leg).items():
        (folder / path).parent.mkdir(parents=True, exist_ok=True)
        (folder / path).write_text(text)
    return r


def plan_trot(robot: Path, plan: Path) -> Path:
    """The default trot of the robot file ``robot`` (derive.gait.run, python -m derive
    gait's plan) into the folder ``plan``."""
    from derive import gait
    from derive import robot as robot_file
    code, _ = gait.run(robot_file.load(robot), gait.Options(), plan, GENERATED)
    if code:
        raise RuntimeError(f"derive gait failed for {robot}")
    return Path(plan)


def trot_error(plan: Path, models: Path = GENERATED, robot: Path | None = None):
    """The trot planned in ``plan`` played on the robot model of ``models`` (tests/gait_sim.py;
    ``robot``: its robot file, for the servos' gains, default the plan's): (the body's
    speed after the ramp over the commanded - 1, the Trot)."""
    from tests import gait_sim
    tr, info = gait_sim.trot(Path(plan), models=models, robot=robot)
    p = info["parameters"]
    return tr.speed(p["ramp_cycles"] * p["period"]) / p["speed"] - 1, tr


def render_robot(path: Path, folder: Path = GENERATED, width: int = 960, height: int = 720) -> None:
    """A picture of the robot at the keyframe stand (offscreen, MUJOCO_GL=egl)."""
    import os
    os.environ.setdefault("MUJOCO_GL", "egl")
    ensure_gl()
    mj = mujoco()
    m, d = load("robot", folder)
    reset(m, d, "stand")
    cam = mj.MjvCamera()
    cam.lookat[:] = [0.0, 0.0, 0.3]
    cam.distance, cam.azimuth, cam.elevation = 1.9, 135.0, -18.0
    with mj.Renderer(m, height, width) as r:
        r.update_scene(d, cam)
        img = r.render()
    from PIL import Image
    Image.fromarray(img).save(path, format="PNG", optimize=True)


def ensure_gl() -> None:
    """Mesa's EGL and GL libraries for offscreen rendering (Debian packages)."""
    from tests import debian
    lib = "/usr/lib/x86_64-linux-gnu"
    debian.ensure({f"{lib}/libEGL.so.1": "libegl1", f"{lib}/libEGL_mesa.so.0": "libegl-mesa0",
                   f"{lib}/libGL.so.1": "libgl1", f"{lib}/libGLESv2.so.2": "libgles2",
                   f"{lib}/dri/swrast_dri.so": "libgl1-mesa-dri"}, "simulate")


# --- make simulate ----------------------------------------------------------------------------
#: MuJoCo's defaults for an equality's solref and solimp.
MUJOCO_DEFAULT_CONNECT = {"solref": (0.02, 1.0), "solimp": (0.9, 0.95, 0.001, 0.5, 2.0)}
#: The constraint settings compared in docs/simulation.md: (label, timestep, solref, solimp);
#: the first is the models'.
SETTINGS = (
    ("the models': 0.5 ms, solref (2 ms, 1), solimp 0.9999", None),
    ("MuJoCo's default solref (20 ms, 1) and solimp (0.9, 0.95)", MUJOCO_DEFAULT_CONNECT),
    ("solref (2 ms, 1) with MuJoCo's default solimp (0.9, 0.95)", {"solimp": (0.9, 0.95, 0.001, 0.5, 2.0)}),
    ("solref (1 ms, 1): two timesteps", {"solref": (0.001, 1.0)}),
    ("timestep 1 ms", {"timestep": 0.001}),
    ("timestep 0.25 ms, solref (1 ms, 1)", {"timestep": 0.00025, "solref": (0.001, 1.0)}),
)
#: The standing robot compared (label, servo gains, settings); the first is the models'.
STANDS = (("the models': kp 100 N m/rad, kv 2 N m s/rad, 0.5 ms", None, None),
          ("kp 50, kv 2", {"kp": 50.0, "kv": 2.0}, None),
          ("kp 50, kv 1", {"kp": 50.0, "kv": 1.0}, None),
          ("MuJoCo's default solref and solimp on the connects", None, MUJOCO_DEFAULT_CONNECT),
          ("timestep 1 ms", None, {"timestep": 0.001}))


def _plots(dyn: Dynamic, stand: Stand) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9, "axes.grid": True,
                         "grid.alpha": 0.3, "path.simplify": False})
    FIGURES.mkdir(parents=True, exist_ok=True)

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(FIGURES / name, format="png", metadata={"Software": None})
        plt.close(fig)
        return name
    names = []
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for r, (k, label, scale) in enumerate(((0, "z [mm]", 1e3), (1, "psi_x [rad]", 1.0), (2, "psi_y [rad]", 1.0))):
        ax[r].plot(dyn.t, scale * dyn.x_mujoco[:, k], color="tab:blue", label="MuJoCo (leg.xml)")
        ax[r].plot(dyn.t, scale * dyn.x_pmleg[:, k], color="tab:orange", linestyle="--",
                   label=f"pmleg ({dyn.forward_dynamics}, RK4 1 ms)")
        ax[r].set_ylabel(label)
    ax[0].legend(loc="lower left", fontsize=8)
    ax[3].semilogy(dyn.t, 1e3 * np.abs(dyn.x_mujoco[:, 0] - dyn.x_pmleg[:, 0]) + 1e-12, label="|z| difference [mm]")
    ax[3].semilogy(dyn.t, np.abs(dyn.x_mujoco[:, 1:] - dyn.x_pmleg[:, 1:]).max(axis=1) + 1e-15,
                   label="max |psi| difference [rad]")
    ax[3].axvline(AGREE_SECONDS, color="gray", linewidth=0.8)
    ax[3].set(xlabel="t [s]", ylabel="difference")
    ax[3].legend(loc="lower right", fontsize=8)
    fig.suptitle("One leg, the same torque history: MuJoCo against pmleg's forward dynamics")
    names.append(save(fig, "leg_dynamics.png"))
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5))
    ax[0].semilogy(dyn.t_violation, 1e3 * dyn.violation + 1e-15, color="tab:blue")
    ax[0].set(xlabel="t [s]", ylabel="[mm]", title="loop violation, the leg under the torque history")
    ax[1].semilogy(stand.t, 1e3 * stand.violation + 1e-15, color="tab:green")
    ax[1].set(xlabel="t [s]", ylabel="[mm]", title="loop violation, the robot standing (8 connects)")
    for a in ax:
        a.axhline(0.1, color="tab:red", linewidth=0.8, label="bound 0.1 mm")
        a.legend(loc="lower right", fontsize=8)
    names.append(save(fig, "loop_violation.png"))
    fig, ax = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    ax[0].plot(stand.t, 1e3 * (stand.height - stand.height[0]), color="tab:brown")
    ax[0].set(ylabel="body height change [mm]", title="the robot standing from the keyframe stand, ctrl held")
    ax[1].plot(stand.t, 1e3 * stand.tilt, color="tab:purple")
    ax[1].set(xlabel="t [s]", ylabel="body tilt [mrad]")
    names.append(save(fig, "robot_stand.png"))
    return names


def _section(r: dict) -> str:
    dyn, st = r["dynamic"], r["stand"]
    e05, e2 = dyn.error(AGREE_SECONDS), dyn.error(DYNAMIC_SECONDS)
    lines = [
        f"Measured by `make simulate` (MuJoCo {r['version']}).",
        "",
        "| check | figure | bound |",
        "|---|---|---|",
        f"| degrees of freedom, nv less the rank of the equality Jacobian ({r['poses']} IK poses and home) | "
        f"{r['dof']} | 3 |",
        f"| loop violation at home | {r['home_violation']:.1e} m | 1e-9 m |",
        f"| loop violation at {r['poses']} random IK poses | {r['pose_violation']:.1e} m | 1e-9 m |",
        f"| statics: torques from MuJoCo's model against `pmleg_inverse_dynamics`, {r['poses']} poses with "
        f"foot loads (rel.) | {r['statics']:.1e} | 1e-6 |",
        f"| dynamics, first {AGREE_SECONDS} s: z, foot | {1e3 * e05['z']:.4f} mm, {1e3 * e05['foot']:.4f} mm | 1 mm |",
        f"| dynamics, first {AGREE_SECONDS} s: psi, theta | {e05['psi']:.1e} rad, {e05['theta']:.1e} rad | 0.01 rad |",
        f"| dynamics, whole {DYNAMIC_SECONDS} s: z, foot | {1e3 * e2['z']:.4f} mm, {1e3 * e2['foot']:.4f} mm | "
        "(reported) |",
        f"| dynamics, whole {DYNAMIC_SECONDS} s: psi, theta | {e2['psi']:.1e} rad, {e2['theta']:.1e} rad | "
        "(reported) |",
        f"| dynamics: largest tilt reached (MuJoCo, pmleg) | {np.abs(dyn.x_mujoco[:, 1:]).max():.3f} rad, "
        f"{np.abs(dyn.x_pmleg[:, 1:]).max():.3f} rad | 0.3 rad |",
        f"| dynamics: loop violation over {DYNAMIC_SECONDS} s | {1e3 * dyn.violation.max():.2e} mm | 0.1 mm |",
        f"| robot weighs | {r['robot_mass']:.6g} kg | the robot file's {r['file_mass']:g} kg |",
        f"| robot standing {STAND_SECONDS:g} s: body height drift | {1e3 * st.drift:.3f} mm | 5 mm |",
        f"| robot standing: tilt | {st.tilt.max():.1e} rad | 0.01 rad |",
        f"| robot standing: loop violation | {1e3 * st.violation.max():.2e} mm | 0.1 mm |",
        "",
        f"pmleg's side of the dynamics: {dyn.forward_dynamics}.",
        "",
        "Real-time factors (simulated over wall-clock seconds, one core of this 2-core machine):",
        "",
        "| simulation | real-time factor |",
        "|---|---|",
    ]
    lines += [f"| {k} | {v:.3g} |" for k, v in r["rtf"].items()]
    lines += ["", f"Constraint settings of the leg under the same torque history ({DYNAMIC_SECONDS} s; agreement "
              f"with pmleg over the first {AGREE_SECONDS} s and over the whole run):", "",
              "| settings | loop violation | z, first 0.5 s | psi, first 0.5 s | z, 2 s | psi, 2 s | "
              "real-time factor |",
              "|---|---|---|---|---|---|---|"]
    for label, v in r["settings"]:
        lines.append(f"| {label} | {1e3 * v['violation']:.2e} mm | {1e3 * v['z05']:.4f} mm | {v['psi05']:.1e} rad | "
                     f"{1e3 * v['z2']:.4f} mm | {v['psi2']:.1e} rad | {v['rtf']:.1f} |")
    lines += ["", f"The standing robot with other servo gains and settings ({r['servo_seconds']:g} s from stand, "
              "ctrl held):", "",
              "| robot | body height drift | largest tilt | largest yaw | loop violation |", "|---|---|---|---|---|"]
    for label, s in r["servos"]:
        lines.append(f"| {label} | {1e3 * s.drift:.3f} mm | {s.tilt.max():.1e} rad | {np.abs(s.yaw).max():.1e} rad | "
                     f"{1e3 * s.violation.max():.2e} mm |")
    lines += ["", f"Similar robots (tests/similar.py: lengths times s, masses s^3, inertias s^5, the robot file's "
              f"torques s^4), {STAND_SECONDS:g} s standing from stand with ctrl held, and the default trot "
              "(python -m derive gait's plan, in the robot's units) played on each (tests/gait_sim.py); "
              "lengths in the robot's l1 + l2:", "",
              "| robot | timestep | body height drift | largest tilt | loop violation | trot: speed against the "
              "command |", "|---|---|---|---|---|---|"]
    for label, v in r["similar"]:
        lines.append(f"| {label} | {1e3 * v['timestep']:.4g} ms | {v['drift']:.3e} | {v['tilt']:.1e} rad | "
                     f"{v['violation']:.2e} | {100 * v['trot']:+.2f} % |")
    lines += [""] + [f"![{n}](simulation/{n})" for n in r["figures"]]
    return "\n".join(lines)


def similar_figures(stand: Stand) -> list:
    """The default robot (its ``stand``) and the similar ones (SIMILAR_SCALES), standing and
    trotting: (label, figures) each, lengths over l1 + l2."""
    import tempfile

    from derive import model as derivation
    from derive import geometry as geo
    from derive import robot as robot_file
    model = derivation.build_model(geo.load(ROOT / "geometry" / "default.toml"))
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)

        def row(label, folder, path, st, plan):
            robot = robot_file.load(path)
            L = robot.leg.l1 + robot.leg.l2
            err, _ = trot_error(plan, folder, path)
            out.append((label, {"timestep": load("robot", folder)[0].opt.timestep, "drift": st.drift / L,
                                "tilt": float(st.tilt.max()), "violation": float(st.violation.max()) / L,
                                "trot": err}))
        path = ROOT / "geometry" / "robot.toml"
        row("the default robot, s = 1", GENERATED, path, stand, plan_trot(path, tmp / "gait1"))
        for s in SIMILAR_SCALES:
            folder = tmp / f"s{s:g}"
            similar_robot(model, folder, s)
            row(f"s = {s:g}", folder, folder / "robot.toml", robot_stand(STAND_SECONDS, folder=folder),
                plan_trot(folder / "robot.toml", tmp / f"gait{s:g}"))
    return out


def main() -> int:
    import mujoco as mj
    lib = library()
    r = {"version": mj.__version__, "rtf": {}}
    m, d = load("leg")
    reset(m, d, "home")
    r["home_violation"] = loop_violation(m, d)
    dofs = {degrees_of_freedom(m, d)}
    xs = random_poses(200, seed=21)
    rng = np.random.default_rng(22)
    u = units(GENERATED)
    fs = rng.normal(0.0, FOOT_LOAD * u.force, xs.shape)
    viol, seen, stat = pose_checks(m, d, lib, xs, fs, u=u)
    dofs |= seen
    r |= {"poses": len(xs), "pose_violation": viol * u.length, "statics": stat,
          "dof": ", ".join(map(str, sorted(dofs)))}
    print(f"statics: {len(xs)} poses, worst relative error {stat:.2e}; loop violation {viol * u.length:.1e} m; "
          f"dof {r['dof']}")

    dyn = leg_dynamic(DYNAMIC_SECONDS)
    r["dynamic"] = dyn
    r["rtf"]["leg under the torque history (MuJoCo, with the measurements each step)"] = \
        DYNAMIC_SECONDS / dyn.seconds["mujoco"]
    r["rtf"]["the same, pmleg's forward dynamics (RK4, 1 ms, through ctypes)"] = DYNAMIC_SECONDS / dyn.seconds["pmleg"]
    r["rtf"]["leg, mj_step alone from home"] = stepping_rtf("leg", "home", DYNAMIC_SECONDS)
    print(f"dynamics ({dyn.forward_dynamics}): first {AGREE_SECONDS} s {dyn.error(AGREE_SECONDS)}, "
          f"whole {DYNAMIC_SECONDS} s {dyn.error(DYNAMIC_SECONDS)}, loop violation {dyn.violation.max():.2e} m")

    _, torque = leg_torque(lib)
    r["settings"] = []
    for label, settings in SETTINGS:         # the models' own settings: the run above
        run = mujoco_leg(DYNAMIC_SECONDS, torque, settings=settings) if settings else \
            {"x": dyn.x_mujoco, "violation": dyn.violation, "seconds": dyn.seconds["mujoco"]}
        z05, psi05 = dyn.task_error(run["x"], AGREE_SECONDS)
        z2, psi2 = dyn.task_error(run["x"], DYNAMIC_SECONDS)
        r["settings"].append((label, {"violation": float(run["violation"].max()), "z05": z05, "psi05": psi05,
                                      "z2": z2, "psi2": psi2, "rtf": DYNAMIC_SECONDS / run["seconds"]}))
        print(f"settings {label}: violation {run['violation'].max():.2e} m, z {z05:.2e} m, psi {psi05:.2e} rad")

    stand = robot_stand(STAND_SECONDS)
    r["stand"] = stand
    r["rtf"]["robot standing (MuJoCo, measured every 10 steps)"] = STAND_SECONDS / stand.seconds
    r["rtf"]["robot, mj_step alone from stand"] = stepping_rtf("robot", "stand", STAND_SECONDS)
    mr, _ = load("robot")
    r["robot_mass"] = float(sum(mr.body_mass))
    from derive import robot as robot_file
    r["file_mass"] = robot_file.load(ROOT / "geometry" / "robot.toml").mass
    print(f"robot standing {STAND_SECONDS:g} s: height drift {stand.drift * 1e3:.3f} mm, tilt {stand.tilt.max():.2e} "
          f"rad, loop violation {stand.violation.max():.2e} m")
    r["servo_seconds"] = 12.0
    r["servos"] = [(label, robot_stand(12.0, servo=servo, settings=settings, every=50))
                   for label, servo, settings in STANDS]

    r["similar"] = similar_figures(stand)
    for label, v in r["similar"]:
        print(f"{label}: drift {v['drift']:.3e} (l1 + l2), tilt {v['tilt']:.1e} rad, trot {100 * v['trot']:+.2f} %")

    r["figures"] = _plots(dyn, stand)
    render_robot(FIGURES / "robot.png")
    r["figures"].append("robot.png")
    path = DOCS / "simulation.md"
    text = path.read_text()
    start, end = "<!-- simulate:start (make simulate writes this section) -->", "<!-- simulate:end -->"
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    path.write_text(head + start + "\n" + _section(r) + "\n" + end + tail)
    print("real-time factors:")
    for k, v in r["rtf"].items():
        print(f"  {k:<72} {v:8.3g}")
    print("simulate: docs/simulation.md and docs/simulation/ written")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


# --- the models' verification in make generate -------------------------------------------------
def check_models(folder: Path, models: Path | None = None,
                 values: dict | None = None) -> list[tuple[str, str, float, float]]:
    """The checks make generate runs on the MuJoCo models it is about to write, for its
    geometry: (model, check, figure, bound) each, the figure to be at most the bound.
    Against the folder's own C library (compiled for its verification). ``models``: the
    folder of the mujoco/*.xml to check (default ``folder``), ``values``: the runtime
    values (manifest.json geometry.params names) of their leg, another of the folder's
    layout (default the folder's own). Every figure is in the leg's units
    (workspace.Units): lengths in l1 + l2, task coordinates in (l1 + l2, 1, 1), torques
    relative (torque_difference), the foot loads in its moving weight."""
    from tests.verification import struct_values
    folder = Path(folder)
    models = folder if models is None else Path(models)
    lib = library(folder)
    prm = dict(lib.manifest["geometry"]["params"]) | dict(values or {})
    g = lib.default if values is None else lib.geometry(**struct_values(lib.manifest, prm))
    u = Units.of(prm)
    rows = []
    m, d = load("leg", models)
    reset(m, d, "home")
    x0 = home_x(lib, g)
    z3 = np.zeros(3)
    _, (tau,) = lib.run("pmleg_inverse_dynamics", g, [x0, z3, z3, z3], [3])
    rows += [("mujoco/leg.xml", "home: loop violation [l1 + l2]", loop_violation(m, d) / u.length, 1e-9),
             ("mujoco/leg.xml", "home: |dof - 3|", abs(degrees_of_freedom(m, d) - 3), 0),
             ("mujoco/leg.xml", "home: task coordinates vs z_home [l1 + l2, rad]",
              float(np.abs((task(d) - x0) / u.task).max()), 1e-12),
             ("mujoco/leg.xml", "home: motors' ctrl vs pmleg's gravity torques (rel.)",
              torque_difference(d.ctrl[:3], tau[0], u), 1e-9)]
    # task points around home that pmleg's IK reaches
    rng = np.random.default_rng(31)
    xs = np.column_stack([x0[0] + rng.uniform(-0.25, 0.25, 60) * u.length / 2, rng.uniform(-0.25, 0.25, 60),
                          rng.uniform(-0.25, 0.25, 60)])
    st, _ = lib.run("pmleg_ik", g, [xs], [3, 3])
    st2, _ = lib.run("pmleg_jacobian", g, [xs], [9])
    xs = xs[(st == 0) & (st2 == 0)][:20]
    fs = rng.normal(0.0, FOOT_LOAD * u.force, xs.shape)
    viol, dofs, stat = pose_checks(m, d, lib, xs, fs, g, u)
    dof = max((abs(n - 3) for n in dofs), default=0)
    rows += [("mujoco/leg.xml", f"{len(xs)} IK poses: loop violation [l1 + l2]", viol, 1e-9),
             ("mujoco/leg.xml", f"{len(xs)} IK poses: |dof - 3|", dof, 0),
             ("mujoco/leg.xml", f"{len(xs)} IK poses: statics vs pmleg_inverse_dynamics (rel.)", stat, 1e-6)]
    if (models / "mujoco" / "robot.xml").is_file():
        m, d = load("robot", models)
        reset(m, d, "stand")
        feet = max(abs(d.site(f"{leg}_foot").xpos[2] - m.geom(f"{leg}_foot").size[0]) for leg in LEGS)
        rows += [("mujoco/robot.xml", "stand: loop violation [l1 + l2]", loop_violation(m, d) / u.length, 1e-9),
                 ("mujoco/robot.xml", "stand: |dof - 18|", abs(degrees_of_freedom(m, d) - 18), 0),
                 ("mujoco/robot.xml", "stand: feet above the ground [l1 + l2]", float(feet) / u.length, 1e-9)]
    return rows


class WithModels:
    """A verifier (tests.verification.Verifier) that also checks the MuJoCo models
    (check_models) once the C has passed; for make generate."""

    def __init__(self, inner, quiet: bool = False):
        self.inner, self.quiet = inner, quiet

    def prepare(self, folder) -> None:
        self.inner.prepare(folder)

    def __call__(self, folder) -> bool:
        if not self.inner(folder):
            return False
        start = time.perf_counter()
        rows = check_models(folder)
        good = all(v <= bound for _, _, v, bound in rows)
        if not self.quiet or not good:
            print(f"MuJoCo models against the C library, in {time.perf_counter() - start:.1f} s:")
            w = max(len(c) for _, c, _, _ in rows)
            for model, check, v, bound in rows:
                print(f"  {model:<18} {check:<{w}}  {v:.1e} <= {bound:g}  {'PASS' if v <= bound else 'FAIL'}")
            for model, check, v, bound in rows:
                if v > bound:
                    print(f"FAILED: {model}, {check}: {v:.3g} > {bound:g}")
        return good
