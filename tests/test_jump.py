"""python -m derive jump (derive/jump.py): the push-off against the report's
estimate, its torques against pmleg_inverse_dynamics, bad input, and the
robot leaving the ground in MuJoCo (tests/jump_sim.py)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from derive import jump as jp
from derive import motion as mo
from derive.robot import LEGS
from derive.robot import load as load_robot

ROOT = Path(__file__).resolve().parent.parent
ROBOT = ROOT / "geometry" / "robot.toml"


def jump(out: Path, *options: str, robot: Path = ROBOT):
    return subprocess.run([sys.executable, "-m", "derive", "jump", "--robot", str(robot), "--out", str(out),
                           *options], cwd=ROOT, capture_output=True, text=True)


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("jump") / "default"
    r = jump(out)
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def massless_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("jump") / "massless"
    r = jump(out, "--profile", "constant", "--massless", "--mass", "10")      # the report's 10 kg
    assert r.returncode == 0, r.stderr
    return out


def per_time(cols: dict, name: str) -> np.ndarray:
    """A CSV column as (time steps, legs), checking the rows' order (time-major, LEGS)."""
    n = len(cols["t"]) // 4
    assert list(cols["leg"][:4]) == list(LEGS)
    return cols[name].reshape(n, 4)


def test_massless_constant_force_is_the_reports_estimate(massless_run):
    info = json.loads((massless_run / "jump.json").read_text())
    m, g, s, h = 10.0, 9.81, 0.2, 0.5                      # the report's mass, the robot's g, the default squat and height
    estimate = m * g * (h + s) / s
    assert (info["mass_kg"], info["g_m_s2"], info["squat_m"], info["height_m"]) == (m, g, s, h)
    assert info["massless_estimate_N"] == pytest.approx(estimate, rel=1e-12)
    cols = mo.read_csv(massless_run / "jump.csv")
    total = per_time(cols, "f_z").sum(axis=1)               # leg frames are z-up: f_z is vertical
    assert np.all(np.abs(total / estimate - 1) < 0.01), (total.min(), total.max(), estimate)
    assert np.all(np.abs(total / estimate - 1) < 1e-9)     # exact in fact: 1% would pass the robot file's 9.9 kg
    assert np.all(np.abs(per_time(cols, "f_x")) < 1e-9) and np.all(np.abs(per_time(cols, "f_y")) < 1e-9)
    assert abs(info["peak_ground_force_N"] / estimate - 1) < 0.01
    assert info["takeoff_speed_m_s"] == pytest.approx(np.sqrt(2 * g * h), rel=1e-12)
    assert info["push_duration_s"] == pytest.approx(2 * s / np.sqrt(2 * g * h), rel=1e-9)


def test_smooth_push_reaches_takeoff_at_its_speed():
    """The smooth profile: from rest in the squat to the take-off height at the
    take-off speed, the ground force from the weight to zero."""
    robot = load_robot(ROBOT)
    o = jp.Options().checked(robot)
    g = robot.leg.g
    k, T, v = jp.push(o, g)
    z, zd, zdd, f = jp.body_motion(o, g, [0.0, T])
    assert z[0] == pytest.approx(o.takeoff_height - o.squat, abs=1e-12)
    assert z[1] == pytest.approx(o.takeoff_height, abs=1e-9)
    assert (zd[0], zd[1]) == (pytest.approx(0.0, abs=1e-12), pytest.approx(v, rel=1e-9))
    assert (f[0], f[1]) == (pytest.approx(1.0, abs=1e-12), pytest.approx(0.0, abs=1e-9))
    t = np.linspace(0.0, T, 4001)
    zz, vv, aa, _ = jp.body_motion(o, g, t)
    assert np.allclose(np.gradient(zz, t), vv, atol=1e-4 * v)     # the integrals are each other's
    assert np.allclose(np.gradient(vv, t), aa, atol=1e-3 * aa.max())


def test_torques_are_inverse_dynamics_of_the_written_states(default_run):
    from tests.pmleg_c import PmlegC
    robot = load_robot(ROBOT)
    lib = PmlegC(ROOT / "generated")
    g = mo.leg_struct(lib, robot.leg)
    cols = mo.read_csv(default_run / "jump.csv")
    assert np.all(cols["status"] == 0)
    x = np.column_stack([cols["z"], cols["psi_x"], cols["psi_y"]])
    xd = np.column_stack([cols["zd"], cols["psid_x"], cols["psid_y"]])
    xdd = np.column_stack([cols["zdd"], cols["psidd_x"], cols["psidd_y"]])
    f = np.column_stack([cols["f_x"], cols["f_y"], cols["f_z"]])
    tau = np.column_stack([cols[f"tau_{i}"] for i in (1, 2, 3)])
    # the legs' bases rise with the body: its vertical acceleration (the plan's, at the
    # CSV's times) acts in each leg's frame as gravity g + a
    info = json.loads((default_run / "jump.json").read_text())
    o = jp.Options(**info["parameters"]).checked(robot)
    plan = jp.plan(lib, jp.leg_robot(robot, o), o)
    assert np.array_equal(np.repeat(plan.t, 4), cols["t"])
    a = np.repeat(plan.body_a[:, 2], 4)
    assert a.max() > 10.0
    want = np.zeros_like(tau)
    for i in range(len(a)):
        ga = type(g).from_buffer_copy(g)
        ga.g = g.g + a[i]
        st, (want[i],) = lib.run("pmleg_inverse_dynamics", ga, [x[i:i + 1], xd[i:i + 1], xdd[i:i + 1], f[i:i + 1]], [3])
        assert st[0] == 0
    scale = np.abs(want).max()
    assert np.abs(tau - want).max() <= 1e-9 * scale
    st, (theta, _) = lib.run("pmleg_ik", g, [x], [3, 3])
    assert np.abs(np.column_stack([cols[f"theta_{i}"] for i in (1, 2, 3)]) - theta).max() < 1e-12
    info = json.loads((default_run / "jump.json").read_text())
    a = info["actuators"]
    for i in (1, 2, 3):
        assert a[str(i)]["peak_torque_Nm"] == pytest.approx(np.abs(tau[:, i - 1]).max(), rel=1e-12)
        assert set(a[str(i)]) >= {"peak_torque_Nm", "rms_torque_Nm", "peak_speed_rpm", "peak_power_W",
                                  "inside_envelope", "margin"}
    assert (default_run / "jump.png").stat().st_size > 10_000
    assert info["mass_kg"] == robot.mass == 9.9             # the robot file's, by default
    # the default squat does not fit at the stand height, so the take-off is raised into the stroke
    lo, hi = info["stroke_body_heights_m"]
    assert info["squat_fits_at_stand_height"] is False and info["stand_height_m"] - 0.2 < lo
    assert lo < info["squat_height_m"] and info["takeoff_height_m"] < hi


def test_unknown_option(tmp_path):
    r = jump(tmp_path / "out", "--jump-height", "0.5")
    assert r.returncode == 2 and "unrecognized arguments" in r.stderr
    assert not (tmp_path / "out").exists()


def test_invalid_robot_file(tmp_path):
    text = ROBOT.read_text().replace('leg_geometry = "default.toml"',
                                     f'leg_geometry = "{(ROOT / "geometry" / "default.toml").as_posix()}"')
    text = text.replace("stall_torque = 6.75", "stall_torque = -6.75")
    assert "stall_torque = -6.75" in text
    bad = tmp_path / "robot.toml"
    bad.write_text(text)
    r = jump(tmp_path / "out", robot=bad)
    assert r.returncode == 2
    assert "stall_torque" in r.stderr and "must be > 0" in r.stderr and "nothing was written" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 2
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("options, says", [(("--height", "-0.5"), "--height -0.5: must be > 0"),
                                           (("--rate", "20"), "--rate 20.0: must give at least 8 samples"),
                                           (("--ramp", "0.7"), "--ramp 0.7: must be in (0, 0.5]")])
def test_option_out_of_range(tmp_path, options, says):
    r = jump(tmp_path / "out", *options)
    assert r.returncode == 2 and says in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("options", [("--squat", "0.35"), ("--takeoff-height", "0.66")])
def test_unreachable_squat_or_takeoff(tmp_path, default_run, options):
    out = tmp_path / "out"
    shutil.copytree(default_run, out)                      # an earlier run's outputs: removed, not left
    (out / "other.txt").write_text("not ours")
    r = jump(out, *options)
    assert r.returncode == 1, r.stderr
    assert "PMLEG_E_UNREACHABLE" in r.stderr and "untilted legs reach the ground at" in r.stderr
    assert "no CSV written" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["jump.json", "other.txt"]
    info = json.loads((out / "jump.json").read_text())
    assert info["problems"] and not info["complete"]
    assert {p["status"] for p in info["problems"]} == {"PMLEG_E_UNREACHABLE"}


def test_mujoco_robot_leaves_the_ground():
    """The planned push (for the model's 9.9 kg, motors without a limit) lifts the
    MuJoCo robot off the ground with its centre of mass at the planned take-off speed
    (within 10 %: the PD and the soft contacts), and the body near the requested height
    (within 10 %). The body's take-off speed alone, the plan before the centre of mass,
    left it 29 % short."""
    pytest.importorskip("mujoco")
    from tests import jump_sim
    robot, o, motion = jump_sim.jump_motion()
    assert o.mass == robot.mass
    r = jump_sim.simulate(robot, o, motion, "plan", flight=0.45)
    v = np.sqrt(2 * robot.leg.g * o.height)
    print(f"centre of mass {r.takeoff_com_speed_m_s:.3f} m/s of {v:.3f}, apex {r.apex_gain_m:.3f} m of {o.height}")
    assert r.left_ground
    assert abs(r.takeoff_com_speed_m_s - v) <= 0.1 * v
    assert abs(r.apex_gain_m - o.height) <= 0.1 * o.height
    assert r.max_loop_violation_m < 1e-3


def test_leg_centre_of_mass_is_mujocos():
    """derive/motion.py leg_com (from the generated pmleg_ik and pmleg_platform and the
    conventions' link positions) against the MuJoCo leg's own centre of mass of its
    moving bodies (generated/mujoco/leg.xml, posed by the same IK), at random poses."""
    mujoco = pytest.importorskip("mujoco")
    from tests import simulate as S
    from tests.pmleg_c import PmlegC
    robot = load_robot(ROBOT)
    lib = PmlegC(ROOT / "generated")
    m, d = S.load("leg")
    x = S.random_poses(50, seed=31, tilt=0.4)
    com = mo.leg_com(lib, robot.leg, lib.default, x)
    assert np.all(np.isfinite(com))
    qs = S.leg_qpos(lib, x, robot.leg.limb_angles_deg)
    base = m.body("base").id
    moving = [b for b in range(m.nbody) if b not in (0, base)]
    assert sum(m.body_mass[moving]) == pytest.approx(robot.leg_mass, rel=1e-12)
    worst = 0.0
    for q, c in zip(qs, com):
        S.set_leg(m, d, q)
        mujoco.mj_kinematics(m, d)
        mj = sum(m.body_mass[b] * d.xipos[b] for b in moving) / sum(m.body_mass[b] for b in moving)
        R = d.xmat[base].reshape(3, 3)
        worst = max(worst, float(np.abs(R.T @ (mj - d.xpos[base]) - c).max()))
    assert worst <= 1e-12
