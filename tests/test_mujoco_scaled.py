"""The MuJoCo models in the leg's own units (derive/mjcf.py Scaled, derive/units.py):
every number of a similar robot's models is the default's times the power of its
scale that its units say; the similar robots of tests/similar.py at 0.3 and 3 pass
make generate's model checks, stand for 10 s from `stand` and trot as the default
robot does; a robot without gravity gets its models. A similar robot (every key of
the robot file in its units: tests/similar.py) is the default robot in other units,
so its figures are the default's."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from derive import geometry as geo
from derive import robot as rb
from tests import similar
from tests import simulate as S

mujoco = pytest.importorskip("mujoco")

SCALES = S.SIMILAR_SCALES


@pytest.fixture(scope="module")
def robots(tmp_path_factory, default_model):
    """s -> (folder, Robot): the similar robots' files and models (simulate.similar_robot);
    1.0 is the default robot and generated/."""
    out = {1.0: (S.GENERATED, rb.load(S.ROOT / "geometry" / "robot.toml"))}
    for s in SCALES:
        folder = tmp_path_factory.mktemp(f"s{s:g}")
        out[s] = folder, S.similar_robot(default_model, folder, s)
    return out


def robot_path(robots, s) -> Path:
    return S.ROOT / "geometry" / "robot.toml" if s == 1.0 else robots[s][0] / "robot.toml"


def values(r) -> dict:
    """A robot's leg's runtime values by their manifest.json names."""
    return dict(zip(geo.PARAM_NAMES, r.leg.params()))


def length(r) -> float:
    return r.leg.l1 + r.leg.l2


# --- every number scales --------------------------------------------------------------------------
def powers(m, name: str) -> list:
    """(what, array, its power of the scale s) for the numbers of a model: lengths s,
    masses s^3, inertias s^5, times s^(1/2), torques s^4, the servos' kv s^4.5; ratios 1
    (leg.xml's geoms collide with nothing: no contact settings)."""
    servo = np.array(["servo_" in m.actuator(k).name for k in range(m.nu)])
    out = [("timestep", np.array([m.opt.timestep]), 0.5), ("tolerance", np.array([m.opt.tolerance]), -1.0),
           ("gravity", m.opt.gravity, 0.0),
           ("connect solref time", m.eq_solref[:, 0], 0.5), ("connect damping ratio", m.eq_solref[:, 1], 0.0),
           ("connect solimp width", m.eq_solimp[:, 2], 1.0),
           ("connect solimp ratios", m.eq_solimp[:, [0, 1, 3, 4]], 0.0)]
    if name == "robot":
        out += [("contact solref time", m.geom_solref[:, 0], 0.5), ("contact damping ratio", m.geom_solref[:, 1], 0.0),
                ("contact solimp width", m.geom_solimp[:, 2], 1.0),
                ("contact solimp ratios", m.geom_solimp[:, [0, 1, 3, 4]], 0.0),
                ("sliding friction", m.geom_friction[:, 0], 0.0),
                ("torsional, rolling friction", m.geom_friction[:, 1:], 1.0)]
    out += [("geom sizes", m.geom_size, 1.0), ("geom positions", m.geom_pos, 1.0),
            ("site radii", m.site_size[:, 0], 1.0),
            ("site positions", m.site_pos, 1.0), ("body positions", m.body_pos, 1.0), ("body COMs", m.body_ipos, 1.0),
            ("body masses", m.body_mass, 3.0), ("body inertias", m.body_inertia, 5.0),
            ("servo kp", m.actuator_gainprm[servo, 0], 4.0), ("servo -kp", m.actuator_biasprm[servo, 1], 4.0),
            ("servo -kv", m.actuator_biasprm[servo, 2], 4.5), ("motor gain", m.actuator_gainprm[~servo, 0], 0.0),
            ("torque ranges", np.concatenate([m.actuator_ctrlrange[~servo], m.actuator_forcerange[servo]]), 4.0),
            ("keyframe torques", m.key_ctrl[:, ~servo], 4.0), ("keyframe angles", m.key_ctrl[:, servo], 0.0)]
    if name == "robot":
        out += [("keyframe body position", m.key_qpos[:, :3], 1.0), ("keyframe joints", m.key_qpos[:, 3:], 0.0)]
    else:
        out += [("keyframe joints", m.key_qpos, 0.0)]
    return out


@pytest.mark.parametrize("s", SCALES)
@pytest.mark.parametrize("name", ["leg", "robot"])
def test_every_number_of_a_similar_robots_models_scales(robots, s, name):
    """The similar robot's leg.xml and robot.xml: each number the default's times s to
    its power (the settings the files do not give in the leg's units, the rest from
    the files), to rounding."""
    base, _ = S.load(name, S.GENERATED)
    m, _ = S.load(name, robots[s][0])
    for (what, a, power), (_, b, _) in zip(powers(base, name), powers(m, name)):
        assert a.shape == b.shape and a.size, what
        assert np.allclose(b, a * s ** power, rtol=1e-12, atol=0.0), (what, s, power, a, b)


# --- the model checks, standing, trotting ---------------------------------------------------------
@pytest.mark.parametrize("s", SCALES)
def test_similar_robots_pass_the_model_checks(robots, s):
    """make generate's checks of the models (tests.simulate.check_models) on the similar
    robots' leg.xml and robot.xml, against the default folder's C with their legs' values."""
    folder, r = robots[s]
    rows = S.check_models(S.GENERATED, folder, values(r))
    assert len(rows) == 10 and all(v <= bound for _, _, v, bound in rows), [x for x in rows if not x[2] <= x[3]]


@pytest.fixture(scope="module")
def stands(robots):
    """10 s from stand with ctrl held, of every robot of ``robots``."""
    return {key: S.robot_stand(S.STAND_SECONDS, folder=folder) for key, (folder, _) in robots.items()}


@pytest.mark.parametrize("s", SCALES)
def test_similar_robots_stand_for_10_s(robots, stands, s):
    """tests/similar.py's robots at 0.3 and 3 stand for 10 s from stand, ctrl held: the body
    height within 2 % of the leg length l1 + l2 of its start, the tilt below 0.01 rad, the
    loops within 2.5e-4 (l1 + l2) (the default robot's 0.1 mm)."""
    _, r = robots[s]
    st = stands[s]
    assert st.t[-1] >= S.STAND_SECONDS - 1e-9
    assert st.drift <= 0.02 * length(r), st.drift / length(r)
    assert st.tilt.max() <= 0.01, st.tilt.max()
    assert st.violation.max() <= 2.5e-4 * length(r), st.violation.max() / length(r)


@pytest.mark.parametrize("s", SCALES)
def test_similar_robots_stand_as_the_default(robots, stands, s):
    """In its units the standing similar robot is the default robot: its height drift and
    loop violation over l1 + l2 are the default's to rounding (1e-6)."""
    _, r1 = robots[1.0]
    one = stands[1.0]
    _, r = robots[s]
    st = stands[s]
    assert st.drift / length(r) == pytest.approx(one.drift / length(r1), rel=1e-6)
    assert st.violation.max() / length(r) == pytest.approx(one.violation.max() / length(r1), rel=1e-6)


@pytest.fixture(scope="module")
def trots(robots, tmp_path_factory):
    """The default trot of each scale (python -m derive gait's plan) played on its robot
    (tests/gait_sim.py): s -> (speed over the command - 1, Trot)."""
    out = {}
    for s in (1.0,) + SCALES:
        plan = S.plan_trot(robot_path(robots, s), tmp_path_factory.mktemp(f"gait{s:g}"))
        out[s] = S.trot_error(plan, robots[s][0], robot_path(robots, s))
    return out


def test_similar_robots_trot_as_the_default(trots):
    """The similar robots at 0.3 and 3 trot within 20 % of their commanded speed (the goal
    of docs/gait.md) and within 0.5 points of the default robot's figure (with the
    contacts' MuJoCo defaults in seconds and metres the one at 3 was 17 % slow), and
    none falls (what is left is the plan's sample rate, not in the robot's units)."""
    base = trots[1.0][0]
    for s in SCALES:
        err, tr = trots[s]
        assert not tr.fell and abs(err) <= 0.2 and abs(err - base) <= 0.005, (s, err, base)


# --- without gravity -------------------------------------------------------------------------------
def test_a_robot_without_gravity_gets_its_models(default_model, tmp_path):
    """A robot whose legs have g = 0 (on a horizontal test stand): its models are written
    (its feet need no force: the support check is on the weight) and pass their checks;
    the stand's torques are 0, its servo targets the legs' theta."""
    from derive import mjcf
    from tests import checks
    similar.write(tmp_path, 1.0)
    leg = tmp_path / "leg.toml"
    leg.write_text(checks.edited(leg.read_text(), g="0.0"))
    r = rb.load(tmp_path / "robot.toml")
    assert r.leg.g == 0.0
    for path, text in mjcf.render(default_model, r, geometry=r.leg).items():
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text(text)
    rows = S.check_models(S.GENERATED, tmp_path, values(r))
    assert len(rows) == 10 and all(v <= bound for _, _, v, bound in rows), [x for x in rows if not x[2] <= x[3]]
    m, d = S.load("robot", tmp_path)
    S.reset(m, d, "stand")
    motors = [k for k in range(m.nu) if "_motor_" in m.actuator(k).name]
    assert np.all(d.ctrl[motors] == 0.0) and np.allclose(m.opt.gravity, 0.0)
    assert math.isclose(m.opt.timestep, 0.0005 * math.sqrt(9.81 / 9.80665), rel_tol=1e-14)
