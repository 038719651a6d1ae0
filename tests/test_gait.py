"""python -m derive gait: the CSV's columns and rows, the plan's physics (stance feet
fixed in the world, swing feet leaving and landing at rest, the ground forces
carrying the robot), every quantity equal to the generated C of the written states,
bad input, and the trot on the simulated robot."""

import json
import subprocess
import sys

import numpy as np
import pytest

from derive import gait
from derive import robot as robot_file
from derive.motion import COLUMNS, read_csv
from tests import gait_sim
from tests import simulate as S
from tests.pmleg_c import PmlegC

ROOT = S.ROOT
ROBOT = ROOT / "geometry" / "robot.toml"


def run_gait(out, *args):
    return subprocess.run([sys.executable, "-m", "derive", "gait", "--robot", str(ROBOT), "--out", str(out), *args],
                          cwd=ROOT, capture_output=True, text=True)


@pytest.fixture(scope="module")
def trot(tmp_path_factory):
    out = tmp_path_factory.mktemp("gait") / "out"
    r = run_gait(out)
    assert r.returncode == 0, r.stderr
    return out, read_csv(out / "gait.csv"), json.loads((out / "gait.json").read_text())


@pytest.fixture(scope="module")
def spec():
    return robot_file.load(ROBOT)


def per_leg(cols, names):
    n = len(cols["t"]) // 4
    return np.stack([cols[c] for c in names], axis=1).reshape(n, 4, len(names))


def options(info):
    return gait.Options.from_parameters(info["parameters"])


def test_columns_rows_and_units(trot):
    out, cols, info = trot
    head = (out / "gait.csv").read_text().split("\n", 1)[0]
    assert head == ",".join(COLUMNS)
    n = info["samples_per_leg"]
    assert len(cols["t"]) == 4 * n
    assert cols["leg"][:4].tolist() == ["fl", "fr", "rl", "rr"] and np.all(cols["t"][::4] == cols["t"][3::4])
    assert set(cols["phase"]) == {"stance", "swing"} and np.all(cols["status"] == 0)
    assert all(np.all(np.isfinite(cols[c])) for c in COLUMNS if c not in ("leg", "phase", "status"))
    assert list(info["columns"]) == list(COLUMNS) and info["columns"]["tau_1"]["unit"] == "N m"
    assert info["complete"] and info["problems"] == []
    for i in ("1", "2", "3"):
        assert set(info["actuators"][i]) >= {"peak_torque_Nm", "rms_torque_Nm", "peak_speed_rpm", "peak_power_W"}
    assert (out / "gait.png").stat().st_size > 10_000


def test_stance_feet_stay_and_the_robot_advances(trot, spec):
    """A standing foot does not move in the world (its foot from pmleg_foot of the x of
    pmleg_body_ik); it touches the ground (the foot radius above it); the feet advance
    one stride length per stride."""
    out, cols, info = trot
    t, W = gait_sim.world_feet(cols, info, spec)
    stance = cols["phase"].reshape(-1, 4) == "stance"
    for k in range(4):
        edges = np.flatnonzero(np.diff(stance[:, k].astype(int))) + 1
        for seg in np.split(np.arange(len(t)), edges):
            if stance[seg[0], k]:
                assert np.abs(W[seg, k] - W[seg[0], k]).max() <= 1e-9
                assert W[seg[0], k, 2] == pytest.approx(spec.foot_radius, abs=1e-9)
    travel = W[-1, :, 0] - W[0, :, 0]
    assert np.all(travel > 0.5 * info["body_travel_m"])


def test_swing_leaves_and_lands_at_rest(trot, generated, spec):
    """The swing curves have zero velocity and acceleration at both ends: on a fine grid
    (5 kHz) the planned world feet's speed and acceleration next to every lift-off and
    touch-down are a small fraction of their peaks; in the CSV, xdd changes at a phase
    change no more than elsewhere in a step (no jump)."""
    for f in (gait._quintic, gait._bump):
        for u in (0.0, 1.0):
            assert np.abs(f(u)[1:]).max() <= 1e-12
    assert gait._quintic(1.0)[0] == pytest.approx(1.0) and gait._bump(0.5)[0] == pytest.approx(1.0)
    out, cols, info = trot
    o = gait.Options(**(options(info).__dict__ | {"rate": 5000.0, "cycles": 4}))
    plan = gait.plan(PmlegC(generated), spec, o.checked(spec))
    edge = np.zeros_like(plan.stance)
    edge[1:] |= plan.stance[1:] != plan.stance[:-1]
    edge[:-1] |= plan.stance[1:] != plan.stance[:-1]
    v = np.linalg.norm(plan.feet_v, axis=2)
    a = np.linalg.norm(plan.feet_a, axis=2)
    assert edge.sum() > 10
    assert v[edge].max() <= 1e-3 * v.max() and a[edge].max() <= 0.05 * a.max()
    xdd = per_leg(cols, ["zdd", "psidd_x", "psidd_y"])
    change = cols["phase"].reshape(-1, 4)
    at = np.repeat((change[1:] != change[:-1])[:, :, None], 3, axis=2)
    step = np.abs(np.diff(xdd, axis=0))
    assert step[at].max() <= 0.25 * np.abs(xdd).max()


def test_rates_are_the_derivatives_of_x(trot, generated, spec):
    """xd and xdd (derive/motion.py, at 5 kHz) against central differences in time of x
    and xd: within the differences' own error, J dt^2 / 6 and J dt / 2 for a jerk
    bounded by J (xdd is continuous, its slope jumps at the phase changes). Leaving out
    d2F/dx2[xd, xd] from xdd would miss by up to about 20 rad/s^2."""
    from derive import motion
    out, cols, info = trot
    o = gait.Options(**(options(info).__dict__ | {"rate": 5000.0, "cycles": 4}))
    lib = PmlegC(generated)
    m = motion.evaluate(lib, spec, gait.plan(lib, spec, o.checked(spec)))
    assert np.all(m.status == 0)
    dt = 1.0 / o.rate
    J = np.abs(np.diff(m.xdd, axis=0)).max(axis=(0, 1)) / dt
    fd1 = (m.x[2:] - m.x[:-2]) / (2 * dt)
    fd2 = (m.xd[2:] - m.xd[:-2]) / (2 * dt)
    assert np.all(np.abs(fd1 - m.xd[1:-1]).max(axis=(0, 1)) <= J * dt * dt / 6 + 1e-9)
    assert np.all(np.abs(fd2 - m.xdd[1:-1]).max(axis=(0, 1)) <= J * dt / 2 + 1e-6)
    assert (J * dt / 2).max() < 1.0


def test_ground_forces_carry_the_robot(trot, spec):
    """The standing feet's forces (leg frames turned to the world) sum to m (a + g z);
    swing feet carry nothing."""
    out, cols, info = trot
    o = options(info)
    t = cols["t"][::4]
    a = gait.body_motion(o, t)[2]
    f = per_leg(cols, ["f_x", "f_y", "f_z"])
    total = gait_sim.turned(spec, f).sum(axis=1)
    want = spec.mass * np.column_stack([a, np.zeros_like(a), np.full_like(a, spec.leg.g)])
    assert np.abs(total - want).max() <= 1e-9 * spec.mass * spec.leg.g
    swing = cols["phase"].reshape(-1, 4) == "swing"
    assert np.all(f[swing] == 0.0)


def test_joint_quantities_are_the_generated_c(trot, generated):
    """theta from pmleg_ik, thetad and thetadd from pmleg_joint_rates, tau from
    pmleg_inverse_dynamics of the written x, xd, xdd and f."""
    out, cols, info = trot
    lib = PmlegC(generated)
    g = lib.default
    n = len(cols["t"])

    def arr(names):
        return np.stack([cols[c] for c in names], axis=1)
    x, xd, xdd, f = (arr(c) for c in (["z", "psi_x", "psi_y"], ["zd", "psid_x", "psid_y"],
                                      ["zdd", "psidd_x", "psidd_y"], ["f_x", "f_y", "f_z"]))
    st, (th, _) = lib.run("pmleg_ik", g, [x], [3, 3])
    assert np.all(st == 0) and np.abs(th - arr(["theta_1", "theta_2", "theta_3"])).max() <= 1e-12
    st, (thd, thdd) = lib.run("pmleg_joint_rates", g, [x, xd, xdd], [3, 3])
    assert np.all(st == 0)
    assert np.abs(thd - arr(["thetad_1", "thetad_2", "thetad_3"])).max() <= 1e-12 * max(1.0, np.abs(thd).max())
    assert np.abs(thdd - arr(["thetadd_1", "thetadd_2", "thetadd_3"])).max() <= 1e-12 * np.abs(thdd).max()
    st, (tau,) = lib.run("pmleg_inverse_dynamics", g, [x, xd, xdd, f], [3])
    assert np.all(st == 0) and len(tau) == n
    assert np.abs(tau - arr(["tau_1", "tau_2", "tau_3"])).max() <= 1e-12 * np.abs(tau).max()


def test_unknown_option_and_bad_robot_file(tmp_path):
    out = tmp_path / "out"
    r = run_gait(out, "--sped", "0.2")
    assert r.returncode == 2 and "--sped" in r.stderr and not out.exists()
    bad = tmp_path / "robot.toml"
    bad.write_text(ROBOT.read_text().replace("friction     = 0.8", "friction     = -0.8")
                   .replace('leg_geometry = "default.toml"', f'leg_geometry = "{ROOT / "geometry" / "default.toml"}"'))
    r = subprocess.run([sys.executable, "-m", "derive", "gait", "--robot", str(bad), "--out", str(out)], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 2 and "friction" in r.stderr and "nothing was written" in r.stderr
    assert not out.exists()
    r = run_gait(out, "--duty", "0.4")
    assert r.returncode == 2 and "--duty" in r.stderr and not out.exists()


def test_a_speed_the_legs_cannot_reach(tmp_path, trot):
    """3 m/s: strides the legs cannot reach. The problems (leg, time, status) on stderr
    and in gait.json, exit 1, no CSV or figure (an earlier run's are removed)."""
    out = tmp_path / "out"
    good, _, _ = trot
    out.mkdir()
    for name in ("gait.csv", "gait.png"):
        (out / name).write_bytes((good / name).read_bytes())
    r = run_gait(out, "--speed", "3.0")
    assert r.returncode == 1, r.stderr
    assert "PMLEG_E_UNREACHABLE" in r.stderr and "leg " in r.stderr and "t = " in r.stderr
    info = json.loads((out / "gait.json").read_text())
    assert not info["complete"] and info["problems"]
    p = info["problems"][0]
    assert p["leg"] in ("fl", "fr", "rl", "rr") and p["t_start_s"] <= p["t_end_s"]
    assert sorted(x.name for x in out.iterdir()) == ["gait.json"]


def test_the_robot_trots_on_mujoco(trot):
    """Servo targets theta(t) (led by kv/kp thetad) and feed-forward tau(t) trot the MuJoCo
    robot: it does not fall and keeps within 20 % of the commanded speed."""
    pytest.importorskip("mujoco")
    out, cols, info = trot
    r, _ = gait_sim.trot(out)
    p = info["parameters"]
    v = r.speed(p["ramp_cycles"] * p["period"])
    print(f"speed {v:.3f} m/s of {p['speed']}, feet off their paths {r.tracking()}, tilt {r.tilt.max():.3f}")
    assert not r.fell
    assert abs(v - p["speed"]) <= 0.2 * p["speed"]
    assert r.tracking("leg")[1] <= 0.01
