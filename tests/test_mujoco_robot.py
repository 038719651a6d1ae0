"""generated/mujoco/robot.xml: the names, the mass of the robot file, the keyframe
stand (loops closed, feet on the ground, ctrl from pmleg), and 10 s of standing."""

import math

import numpy as np
import pytest

from derive import robot as robot_file
from tests import simulate as S

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def robot():
    return S.load("robot")


@pytest.fixture(scope="module")
def spec():
    return robot_file.load(S.ROOT / "geometry" / "robot.toml")


def test_names(robot):
    m, _ = robot
    assert m.njnt == 1 + 4 * 7 and m.joint("root").type == mujoco.mjtJoint.mjJNT_FREE
    assert sum(m.jnt_type == mujoco.mjtJoint.mjJNT_FREE) == 1
    for leg in S.LEGS:
        for i in (1, 2, 3):
            th = m.joint(f"{leg}_theta_{i}").id
            assert m.joint(f"{leg}_phi_{i}").id >= 0
            assert m.actuator(f"{leg}_motor_{i}").trnid[0] == th
            assert m.actuator(f"{leg}_servo_{i}").trnid[0] == th
        assert m.site(f"{leg}_foot").id >= 0
    assert m.key("stand").id == 0 and m.geom("ground").id >= 0


def test_weighs_what_the_robot_file_says(robot, spec):
    m, _ = robot
    assert sum(m.body_mass) == pytest.approx(spec.mass, rel=1e-14)


def test_stand_keyframe(robot, spec):
    """Feet on the ground, body level at the stand height, loops closed, ctrl = the
    servos' targets (theta) and pmleg's feed-forward torques for a quarter of the weight."""
    m, d = robot
    S.reset(m, d, "stand")
    assert S.loop_violation(m, d) <= 1e-9
    assert S.degrees_of_freedom(m, d) == 6 + 4 * 3
    assert d.body("body").xpos[2] == pytest.approx(spec.stand_height, abs=1e-15)
    assert np.allclose(d.body("body").xmat.reshape(3, 3), np.eye(3), atol=1e-15)
    lib = S.library()
    for leg in S.LEGS:
        assert d.site(f"{leg}_foot").xpos[2] == pytest.approx(spec.foot_radius, abs=1e-9)
        x = S.task(d, f"{leg}_")
        assert np.abs(x[1:]).max() <= 1e-12
        theta = [d.qpos[S.adr(m, f"{leg}_theta_{i}")[0]] for i in (1, 2, 3)]
        servo = [d.ctrl[m.actuator(f"{leg}_servo_{i}").id] for i in (1, 2, 3)]
        motor = np.array([d.ctrl[m.actuator(f"{leg}_motor_{i}").id] for i in (1, 2, 3)])
        assert np.abs(np.array(servo) - theta).max() <= 1e-12
        f = np.array([[0.0, 0.0, spec.mass * lib.default.g / 4]])     # the default robot is symmetric
        _, (tau,) = lib.run("pmleg_inverse_dynamics", lib.default, [x[None], np.zeros((1, 3)), np.zeros((1, 3)), f],
                            [3])
        assert np.abs(motor - tau[0]).max() <= 1e-9 * np.abs(tau).max()
        assert np.abs(motor).max() <= spec.stall_torque


def test_stands_for_10_s(spec):
    """ctrl held from stand: body height within 5 mm, tilt within 0.01 rad, loops within 0.1 mm."""
    s = S.robot_stand(S.STAND_SECONDS)
    assert s.t[-1] >= S.STAND_SECONDS - 1e-9
    assert s.drift <= 5e-3, s.drift
    assert s.tilt.max() <= 0.01, s.tilt.max()
    assert s.violation.max() <= 1e-4, s.violation.max()
