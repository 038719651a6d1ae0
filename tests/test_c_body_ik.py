"""pmleg_body_ik, the whole-body inverse kinematics of the generated C: the report's
"dancing" body (the feet stay, the body moves), the keyframe `stand` of the MuJoCo
robot, calibrated legs, statuses and untouched outputs, the float build and the
initializer PMLEG_DEFAULT_ROBOT. tests/verification.py checks it against the
reference frames (tests/reference/robot.py) for every generated leg."""

import ctypes
import math
import subprocess

import numpy as np
import pytest

from tests import simulate as S
from tests import verification as V
from tests.pmleg_c import E_INPUT, E_UNREACHABLE, OK, PmlegC
from tests.reference import robot as rrobot

SENTINEL = -12345.0


@pytest.fixture(scope="module")
def lib(generated):
    return PmlegC(generated)


def robot_of(lib):
    """The folder's robot (PMLEG_DEFAULT_ROBOT), else the verification's test layout."""
    return lib.default_robot or lib.robot(mount=V.TEST_MOUNTS, yaw=V.TEST_YAWS)


@pytest.fixture(scope="module")
def robot(lib):
    return robot_of(lib)


def body_ik(lib, robot, body, feet):
    """(return values, x, theta, status) over the rows; outputs pre-filled with SENTINEL."""
    ret, (x, th, st) = lib.run("pmleg_body_ik", robot, [body, feet], [12, 12, 4], fill=SENTINEL)
    return ret, x, th, st.astype(int)


def stand_feet(lib, robot, height):
    """World feet of the untilted legs at mid-stroke under a level body at ``height``."""
    x0 = S.home_x(lib)
    _, (F,) = lib.run("pmleg_foot", lib.default, [x0[None, :]], [3])
    body = np.array([[0.0, 0.0, height, 0.0, 0.0, 0.0]])
    return np.concatenate([rrobot.foot_in_world(body, robot.mount[k][:], robot.yaw[k], F) for k in range(4)],
                          axis=1)[0]


def dance(n=400):
    """A body motion over fixed feet: sway, heave, and roll, pitch, yaw of 0.1-0.15 rad."""
    t = np.linspace(0.0, 4.0, n)
    w = 2 * np.pi / 4.0
    return np.column_stack([0.03 * np.sin(w * t), 0.03 * np.sin(2 * w * t), 0.05 * np.cos(w * t),
                            0.12 * np.sin(w * t), 0.10 * np.sin(2 * w * t + 0.5), 0.15 * np.sin(w * t + 1.0)])


def test_dancing_body_keeps_the_feet(lib, robot):
    """The feet fixed in the world, the body dancing: every leg solved, the feet of the
    returned x (pmleg_foot, then the reference's frames) on the fixed points to 1e-12 m,
    theta continuous along the motion (no jump to another branch)."""
    home = S.home_x(lib)
    _, (F0,) = lib.run("pmleg_foot", lib.default, [home[None, :]], [3])
    height = -F0[0, 2] + 0.02
    feet = stand_feet(lib, robot, height)
    body = dance() + np.array([0.0, 0.0, height, 0.0, 0.0, 0.0])
    ret, x, th, st = body_ik(lib, robot, body, np.tile(feet, (len(body), 1)))
    assert np.all(ret == OK) and np.all(st == OK)
    for k in range(4):
        _, (F,) = lib.run("pmleg_foot", lib.default, [x[:, 3 * k: 3 * k + 3]], [3])
        world = rrobot.foot_in_world(body, robot.mount[k][:], robot.yaw[k], F)
        assert np.abs(world - feet[3 * k: 3 * k + 3]).max() <= 1e-12
    assert np.abs(np.diff(th, axis=0)).max() < 0.05          # 400 samples over 4 s: small steps only
    assert np.abs(th - th[0]).max() > 0.05                   # and the legs do move


def test_the_stand_keyframe_of_the_mujoco_robot(lib):
    """body_ik of the MuJoCo robot's body and foot sites at `stand` gives the keyframe's
    joint angles (the keyframe was closed by pmleg's IK through the other path,
    derive/robot.py)."""
    mujoco = pytest.importorskip("mujoco")
    m, d = S.load("robot")
    S.reset(m, d, "stand")
    rpy = np.zeros(3)
    mujoco.mju_quat2Vel(rpy, d.qpos[3:7], 1.0)           # rotation vector of a level body: 0
    assert np.abs(rpy).max() <= 1e-15
    body = np.concatenate([d.qpos[:3], rpy])[None, :]
    feet = np.concatenate([d.site(f"{leg}_foot").xpos for leg in S.LEGS])[None, :]
    ret, x, th, st = body_ik(lib, lib.default_robot, body, feet)
    assert ret[0] == OK
    for k, leg in enumerate(S.LEGS):
        want = [d.qpos[S.adr(m, f"{leg}_theta_{i}")[0]] for i in (1, 2, 3)]
        assert np.abs(th[0, 3 * k: 3 * k + 3] - want).max() <= 1e-9
        assert np.abs(x[0, 3 * k: 3 * k + 3] - S.task(d, f"{leg}_")).max() <= 1e-9


def test_each_leg_its_own_geometry(lib, robot):
    """A calibrated robot: lengthening one leg's l1 changes that leg's theta only."""
    height = 0.42
    feet = stand_feet(lib, robot, height)[None, :]
    body = np.array([[0.01, -0.02, height, 0.05, -0.04, 0.1]])
    _, _, th0, _ = body_ik(lib, robot, body, feet)
    legs = [robot.leg[k] for k in range(4)]
    legs[2] = lib.geometry(l1=lib.default.l1 * 1.01)
    other = lib.robot(legs=legs, mount=[robot.mount[k][:] for k in range(4)], yaw=robot.yaw[:])
    ret, _, th1, _ = body_ik(lib, other, body, feet)
    assert ret[0] == OK
    moved = np.abs(th1 - th0).reshape(4, 3).max(axis=1)
    assert moved[2] > 1e-4 and np.all(moved[[0, 1, 3]] == 0.0)


def test_statuses_and_untouched_outputs(lib, robot):
    """A foot out of reach fails its leg only (E_UNREACHABLE, its x and theta
    untouched, the others written); the return value is the first failing leg's;
    a NaN foot is E_INPUT for its leg, a NaN body for all four."""
    height = 0.42
    feet = np.tile(stand_feet(lib, robot, height), (4, 1))
    body = np.tile([0.0, 0.0, height, 0.0, 0.0, 0.0], (4, 1))
    feet[0, 5] -= 1.0                    # fr, 1 m below its reach
    feet[1, 9:12] = np.nan               # rr
    feet[2, 3] = np.inf                  # fr
    body[3, 4] = np.nan                  # every leg
    ret, x, th, st = body_ik(lib, robot, body, feet)
    assert st[0].tolist() == [OK, E_UNREACHABLE, OK, OK] and ret[0] == E_UNREACHABLE
    assert st[1].tolist() == [OK, OK, OK, E_INPUT] and ret[1] == E_INPUT
    assert st[2].tolist() == [OK, E_INPUT, OK, OK] and ret[2] == E_INPUT
    assert st[3].tolist() == [E_INPUT] * 4 and ret[3] == E_INPUT
    for row, leg in ((0, 1), (1, 3), (2, 1)):
        assert np.all(x[row, 3 * leg: 3 * leg + 3] == SENTINEL) and np.all(th[row, 3 * leg: 3 * leg + 3] == SENTINEL)
        written = [k for k in range(4) if k != leg]
        assert np.all(np.isfinite(x[row].reshape(4, 3)[written]))
    assert np.all(x[3] == SENTINEL) and np.all(th[3] == SENTINEL)


def test_null_arguments(lib, robot):
    """Every NULL pointer is E_INPUT with nothing written, status included."""
    f = lib.fn("pmleg_body_ik")
    D = ctypes.c_double
    body, feet = (D * 6)(0.0, 0.0, 0.42, 0.0, 0.0, 0.0), (D * 12)(*stand_feet(lib, robot, 0.42))
    args = [ctypes.byref(robot), body, feet, (D * 12)(*[SENTINEL] * 12), (D * 12)(*[SENTINEL] * 12),
            (ctypes.c_int * 4)(7, 7, 7, 7)]
    assert f(*args) == OK and list(args[5]) == [OK] * 4
    for k in range(len(args)):
        fresh = [(D * 12)(*[SENTINEL] * 12), (D * 12)(*[SENTINEL] * 12), (ctypes.c_int * 4)(7, 7, 7, 7)]
        call = args[:3] + fresh
        call[k] = None
        assert f(*call) == E_INPUT
        assert all(v == SENTINEL for a in fresh[:2] if a is not None for v in a)
        assert list(fresh[2]) == [7] * 4


def test_float_build_agrees(generated, lib, robot):
    f32 = PmlegC(generated, "float")
    robot_f = robot_of(f32)
    height = 0.42
    body = dance(100) + np.array([0.0, 0.0, height, 0.0, 0.0, 0.0])
    feet = np.tile(stand_feet(lib, robot, height), (len(body), 1))
    _, x, th, st = body_ik(lib, robot, body, feet)
    ret, (xf, thf, stf) = f32.run("pmleg_body_ik", robot_f, [body, feet], [12, 12, 4], fill=SENTINEL)
    assert np.all(stf == OK) and np.all(st == OK)
    assert np.abs(thf - th).max() <= 2e-4 and np.abs(xf - x).max() <= 2e-4


def test_default_robot_initializer(generated, tmp_path):
    """PMLEG_DEFAULT_ROBOT compiles in C99 and holds the robot file's mounts and yaws
    and four legs of the default geometry."""
    from derive import robot as robot_file
    spec = robot_file.load(S.ROOT / "geometry" / "robot.toml")
    src = tmp_path / "robot.c"
    src.write_text('#include <stdio.h>\n#include "pmleg.h"\n'
                   "static const pmleg_robot r = PMLEG_DEFAULT_ROBOT;\n"
                   "int main(void) { int k; for (k = 0; k < 4; ++k) printf(\"%.17g %.17g %.17g %.17g %d\\n\", "
                   "r.mount[k][0], r.mount[k][1], r.mount[k][2], r.yaw[k], "
                   "r.leg[k].l1 == pmleg_default_geometry.l1 && r.leg[k].ip[2] == pmleg_default_geometry.ip[2]); "
                   "return 0; }\n")
    exe = tmp_path / "robot"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{generated / 'c'}", str(src),
                    str(generated / "c" / "pmleg.c"), "-lm", "-o", str(exe)], check=True)
    rows = [line.split() for line in subprocess.run([str(exe)], check=True, capture_output=True,
                                                    text=True).stdout.splitlines()]
    for k, mount in enumerate(spec.mounts):
        assert [float(v) for v in rows[k][:3]] == list(mount.position)
        assert float(rows[k][3]) == pytest.approx(math.radians(mount.yaw_deg), abs=1e-15)
        assert rows[k][4] == "1"
