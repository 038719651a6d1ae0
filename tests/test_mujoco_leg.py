"""generated/mujoco/leg.xml against pmleg: names, degrees of freedom, closed loops,
statics and dynamics (tests/simulate.py has the scenarios)."""


import numpy as np
import pytest

from tests import simulate as S

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def lib():
    return S.library()


@pytest.fixture(scope="module")
def leg():
    return S.load("leg")


def test_names(leg):
    m, _ = leg
    for i in (1, 2, 3):
        assert m.joint(f"theta_{i}").type == mujoco.mjtJoint.mjJNT_HINGE
        assert m.joint(f"phi_{i}").type == mujoco.mjtJoint.mjJNT_HINGE
        assert m.actuator(f"motor_{i}").trntype == mujoco.mjtTrn.mjTRN_JOINT
        assert m.actuator(f"servo_{i}").trnid[0] == m.joint(f"theta_{i}").id
        assert m.actuator(f"motor_{i}").trnid[0] == m.joint(f"theta_{i}").id
    assert m.joint("ball_1").type == mujoco.mjtJoint.mjJNT_BALL
    assert m.site("foot").id >= 0 and m.key("home").id == 0
    assert (m.nq, m.nv, m.nu, m.neq) == (10, 9, 6, 2)


def test_masses_and_inertias_are_the_geometry(leg, lib):
    m, _ = leg
    g = lib.default
    assert sum(m.body_mass) == pytest.approx(3 * g.m1 + 3 * g.m2 + g.mp, rel=1e-15)
    for i in (1, 2, 3):
        low, up = m.body(f"lower_{i}"), m.body(f"upper_{i}")
        assert (low.mass[0], up.mass[0]) == (g.m1, g.m2)
        assert np.allclose(low.ipos, [g.d1, 0, 0], atol=1e-15) and np.allclose(up.ipos, [g.d2, 0, 0], atol=1e-15)
        # the moment about the joint axis (the body's y axis) is i1, i2
        assert max(low.inertia) == g.i1 and max(up.inertia) == g.i2
    p = m.body("platform")
    assert p.mass[0] == g.mp and np.allclose(p.ipos, [0, 0, g.dp], atol=1e-15)
    assert sorted(p.inertia) == sorted(g.ip)
    assert np.allclose(m.opt.gravity, [0, 0, -g.g])


def test_home_keyframe(leg, lib):
    """The loops closed by pmleg's IK at home; ctrl holds the leg there."""
    m, d = leg
    S.reset(m, d, "home")
    x = S.home_x(lib)
    assert S.loop_violation(m, d) <= 1e-9
    assert S.degrees_of_freedom(m, d) == 3
    assert np.abs(S.task(d) - x).max() <= 1e-12
    st, (theta, _) = lib.run("pmleg_ik", lib.default, [x], [3, 3])
    assert st[0] == 0
    q = [d.qpos[S.adr(m, f"theta_{i}")[0]] for i in (1, 2, 3)]
    assert np.abs(np.array(q) - theta[0]).max() <= 1e-12
    _, (tau,) = lib.run("pmleg_inverse_dynamics", lib.default, [x, np.zeros(3), np.zeros(3), np.zeros(3)], [3])
    assert np.abs(d.ctrl[:3] - tau[0]).max() <= 1e-9 * np.abs(tau).max()
    assert np.abs(d.ctrl[3:] - theta[0]).max() <= 1e-12
    # the foot site is pmleg's foot centre
    _, (F,) = lib.run("pmleg_foot", lib.default, [x], [3])
    assert np.abs(S.foot(d) - F[0]).max() <= 1e-12


def test_random_poses_closed_with_3_dof(leg, lib):
    m, d = leg
    g = lib.manifest["geometry"]
    xs = S.random_poses(40)
    qs = S.leg_qpos(lib, xs, g["limb_angles_deg"])
    worst = 0.0
    for x, q in zip(xs, qs):
        S.set_leg(m, d, q)
        mujoco.mj_forward(m, d)
        worst = max(worst, S.loop_violation(m, d))
        assert S.degrees_of_freedom(m, d) == 3
        assert np.abs(S.task(d) - x).max() <= 1e-12
    assert worst <= 1e-9


def test_statics_agree_with_pmleg_inverse_dynamics(leg, lib):
    """Torques that hold random poses against gravity and a foot load, from MuJoCo's
    model alone, against pmleg_inverse_dynamics(x, 0, 0, f): 1e-6 relative."""
    m, d = leg
    xs = S.random_poses(25, seed=5)
    rng = np.random.default_rng(7)
    fs = rng.normal(0.0, 30.0, (len(xs), 3))
    qs = S.leg_qpos(lib, xs, lib.manifest["geometry"]["limb_angles_deg"])
    z = np.zeros_like(xs)
    st, (tau,) = lib.run("pmleg_inverse_dynamics", lib.default, [xs, z, z, fs], [3])
    assert np.all(st == 0)
    worst = 0.0
    for q, f, t in zip(qs, fs, tau):
        S.set_leg(m, d, q)
        mine = S.static_torques(m, d, f)
        worst = max(worst, np.abs(mine - t).max() / np.abs(t).max())
    assert worst <= 1e-6, worst


def test_statics_check_fails_on_a_wrong_model(lib, tmp_path):
    """The statics check can fail: with limb 2's lower link's COM on the wrong side,
    MuJoCo's torques disagree with pmleg's."""
    text = (S.GENERATED / "mujoco" / "leg.xml").read_text()
    g = lib.default
    wrong = text.replace(f'<inertial pos="{g.d1!r} 0.0 0.0" mass="{g.m1!r}"', f'<inertial pos="{-g.d1!r} 0.0 0.0" '
                         f'mass="{g.m1!r}"', 1)
    assert wrong != text
    m = mujoco.MjModel.from_xml_string(wrong)
    d = mujoco.MjData(m)
    x = S.random_poses(1, seed=3)
    S.set_leg(m, d, S.leg_qpos(lib, x, lib.manifest["geometry"]["limb_angles_deg"])[0])
    z = np.zeros((1, 3))
    _, (tau,) = lib.run("pmleg_inverse_dynamics", lib.default, [x, z, z, z], [3])
    assert np.abs(S.static_torques(m, d, np.zeros(3)) - tau[0]).max() / np.abs(tau).max() > 1e-3


def test_dynamics_agree_with_pmleg(lib):
    """One torque history, MuJoCo's leg (2 s) and pmleg's forward dynamics (RK4, the first
    0.5 s): within 1 mm and 0.01 rad; the loops closed within 0.1 mm throughout."""
    dyn = S.leg_dynamic(S.DYNAMIC_SECONDS, pmleg_seconds=S.AGREE_SECONDS)
    err = dyn.error(S.AGREE_SECONDS)
    assert err["z"] <= 1e-3 and err["foot"] <= 1e-3, err
    assert err["psi"] <= 0.01 and err["theta"] <= 0.01, err
    assert dyn.violation.max() <= 1e-4
    assert dyn.t_violation[-1] >= S.DYNAMIC_SECONDS - 1e-9
    # the excitation moves the leg: the tilts reach a fifth of their 0.3 rad in 0.5 s
    assert np.abs(dyn.x_mujoco[:, 1:]).max() >= 0.05


def test_other_layout(tmp_path):
    """Another layout (limb 1 not along x, platform joints off the limb planes): its
    leg.xml closes at home and at IK poses with 3 degrees of freedom, and its statics
    agree with its own pmleg_inverse_dynamics."""
    import subprocess
    import sys
    from tests.checks import edited
    text = edited((S.ROOT / "geometry" / "default.toml").read_text(), limb_angles_deg="[30.0, 140.0, 260.0]",
                  platform_angles_deg="[20.0, 135.0, 250.0]")
    (tmp_path / "layout.toml").write_text(text)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "derive", "generate", "--geometry", str(tmp_path / "layout.toml"),
                        "--out", str(out), "--no-verify", "--no-figures", "--no-robot"], cwd=S.ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    lib = S.library(out)
    m, d = S.load("leg", out)
    S.reset(m, d, "home")
    assert S.loop_violation(m, d) <= 1e-9 and S.degrees_of_freedom(m, d) == 3
    assert np.abs(S.task(d) - S.home_x(lib)).max() <= 1e-12
    xs = S.random_poses(12, seed=9, tilt=0.2)
    fs = np.random.default_rng(4).normal(0.0, 30.0, xs.shape)
    z = np.zeros_like(xs)
    st, (tau,) = lib.run("pmleg_inverse_dynamics", lib.default, [xs, z, z, fs], [3])
    assert np.all(st == 0)
    for q, x, f, t in zip(S.leg_qpos(lib, xs, lib.manifest["geometry"]["limb_angles_deg"]), xs, fs, tau):
        S.set_leg(m, d, q)
        mujoco.mj_forward(m, d)
        assert S.loop_violation(m, d) <= 1e-9
        assert np.abs(S.task(d) - x).max() <= 1e-12
        assert np.abs(S.static_torques(m, d, f) - t).max() <= 1e-6 * np.abs(t).max()


def test_generate_verifies_the_models(tmp_path):
    """make generate's check of the models (tests.simulate.check_models) passes on
    generated/ and fails on a leg whose limb 2 turns the wrong way."""
    import shutil
    rows = S.check_models(S.GENERATED)
    assert rows and all(v <= bound for _, _, v, bound in rows)
    copy = tmp_path / "generated"
    shutil.copytree(S.GENERATED, copy)
    path = copy / "mujoco" / "leg.xml"
    text = path.read_text()
    wrong = text.replace('<joint name="theta_2" type="hinge" axis="0 1 0"/>',
                         '<joint name="theta_2" type="hinge" axis="0 -1 0"/>')
    assert wrong != text
    path.write_text(wrong)
    failed = {check for model, check, v, bound in S.check_models(copy) if v > bound}
    assert "home: task coordinates vs z_home" not in failed          # limb 1 carries the platform
    assert any(c.endswith("IK poses: loop violation [l1 + l2]") for c in failed)
    assert any(c.endswith("statics vs pmleg_inverse_dynamics (rel.)") for c in failed)
