"""Symbolic checks of the derivation (SymPy, no generated code)."""

import numpy as np
import pytest
import sympy as sp

from derive import kinematics as kin
from derive.kinematics import Kinematics, Layout, psi_x, psi_y, p

DEFAULT = Layout((0.0, 120.0, 240.0), (0.0, 120.0, 240.0))


@pytest.fixture(scope="module")
def platform():
    k = Kinematics(DEFAULT)
    prog, out = k.platform_program()
    return prog, out


def expand(prog, name):
    return prog.expand(prog.step(name))


def test_default_layout_reduces_to_report(platform):
    """For 0/120/240 degrees the general solution is u_y = v_x,
    O7x = p (u_x - v_y) / 2 and tan psi_z = -s_x s_y / (c_x + c_y)."""
    prog, out = platform
    ux, uy, vx, vy = (expand(prog, n) for n in ("u_x", "u_y", "v_x", "v_y"))
    assert sp.simplify(uy - vx) == 0
    assert sp.simplify(prog.expand(out[0]) - p * (ux - vy) / 2) == 0
    assert sp.simplify(prog.expand(out[1]) + p * uy) == 0          # O7y = -p u_y
    tan = expand(prog, "s_z") / expand(prog, "c_z")
    assert sp.simplify(tan + sp.sin(psi_x) * sp.sin(psi_y) / (sp.cos(psi_x) + sp.cos(psi_y))) == 0


def test_report_ux_equals_uy_is_a_typo(platform):
    """The report prints u_x = u_y; the derivation says u_y = v_x. A counterexample."""
    prog, _ = platform
    vals = {psi_x: 0.3, psi_y: -0.2}
    ux, uy = (float(expand(prog, n).subs(vals)) for n in ("u_x", "u_y"))
    assert abs(ux - uy) > 0.5


@pytest.mark.parametrize("layout", [DEFAULT, Layout((0.0, 90.0, 180.0), (0.0, 90.0, 180.0)),
                                    Layout((0.0, 100.0, 230.0), (10.0, 125.0, 250.0))])
def test_constraints_hold_for_any_layout(layout):
    """n_i . S_i = 0 at random tilts, for the closed-form parasitic motion."""
    k = Kinematics(layout)
    prog_l = kin.Program("t", list(kin.X), kin.PARAMS)
    pose = k.pose(prog_l)
    rng = np.random.default_rng(3)
    for _ in range(5):
        vals = {kin.z: -0.3, psi_x: rng.uniform(-0.6, 0.6), psi_y: rng.uniform(-0.6, 0.6), p: 0.04}
        for i in range(3):
            S = k.platform_joint(pose, i)
            val = (k.n[i].T * S)[0]
            assert abs(float(prog_l.expand(val).subs(vals))) < 1e-13


def test_forward_mode_jacobian_equals_direct_diff():
    """Program.derivative (step-by-step chain rule) equals sp.diff of the expanded loop equations."""
    k = Kinematics(DEFAULT)
    prog, (ct, st), f, J = k.fk_program()
    vals = {kin.z: -0.31, psi_x: 0.21, psi_y: -0.13, kin.b: 0.06, p: 0.04, kin.l1: 0.15, kin.l2: 0.25,
            ct[0]: 0.8, ct[1]: 0.6, ct[2]: 0.7, st[0]: 0.6, st[1]: 0.8, st[2]: 0.714}
    for r in range(3):
        full = prog.expand(f[r])
        for c, var in enumerate(kin.X):
            direct = float(sp.diff(full, var).subs(vals))
            fwd = float(prog.expand(J[r][c]).subs(vals))
            assert abs(direct - fwd) <= 1e-12 * max(1.0, abs(direct))


def test_loop_equation_is_the_limb_closure():
    """Eliminating phi from r = l1 c(theta) + l2 c(phi), z = -l1 s(theta) - l2 s(phi)
    gives exactly A cos(theta) + B sin(theta) + C with the contract's A, B, C."""
    r, zz, th, l1, l2 = sp.symbols("r z theta l1 l2", real=True)
    lhs = (r - l1 * sp.cos(th)) ** 2 + (-zz - l1 * sp.sin(th)) ** 2 - l2 ** 2   # = l2^2 (c^2 + s^2) - l2^2
    A, B, C = -2 * l1 * r, 2 * l1 * zz, r ** 2 + zz ** 2 + l1 ** 2 - l2 ** 2
    assert sp.simplify(sp.expand(lhs) - (A * sp.cos(th) + B * sp.sin(th) + C)) == 0


@pytest.mark.parametrize("branch, name", [(+1, "out"), (-1, "in")])
def test_both_branches_match_the_reference(branch, name):
    """The derived atan2 form, evaluated numerically, gives the reference's
    half-angle roots with the geometric branch rule, on both branches."""
    from tests.reference import kinematics as ref
    from tests import workspace
    k = Kinematics(DEFAULT)
    prog, out = k.ik_program(branch)
    run = kin.numeric(prog.pruned(out["theta"]), out["theta"])
    G = ref.Geometry.from_values(0.06, 0.04, 0.15, 0.25, 0.2)
    x = workspace.reachable(G, 2000, seed=5)
    params = [0.06, 0.04, 0.15, 0.25, 0.2] + [1.0] * 12
    th = np.array(run(params, x[:, 0], x[:, 1], x[:, 2])).T
    th_r, _, _ = ref.ik(G, x, branch=name)
    assert np.abs(np.angle(np.exp(1j * (th - th_r)))).max() < 1e-12


def test_report_chain_equals_forward_mode_jacobian():
    """The report's chain J = -J_theta^-1 J_S J_t,S J_xi,t, assembled from separately
    derived pieces (pose Jacobian, spherical joints over the pose, loop equations
    over the joints), equals the forward-mode J of derive/velocity.py."""
    from derive import velocity as vel
    k = Kinematics(DEFAULT)
    prog_p, out_p = k.platform_program()
    pose = [prog_p.expand(o) for o in out_p]                            # t(x), 6 entries
    J_xi_t = sp.Matrix([[sp.diff(t, v) for v in kin.X] for t in pose])  # 6 x 3
    T = sp.symbols("O7x_ O7y_ O7z_ px_ py_ pz_", real=True)
    R = kin.rot_x(sp.cos(T[3]), sp.sin(T[3])) * kin.rot_y(sp.cos(T[4]), sp.sin(T[4])) * \
        kin.rot_z(sp.cos(T[5]), sp.sin(T[5]))
    S = [sp.Matrix(T[:3]) + p * R * k.c[i] for i in range(3)]
    J_t_S = sp.Matrix.vstack(*[S[i].jacobian(T) for i in range(3)])       # 9 x 6
    th_s = sp.symbols("th1:4", real=True)
    Ssym = [sp.Matrix(sp.symbols(f"S{i}x S{i}y S{i}z", real=True)) for i in range(3)]
    f = []
    for i in range(3):
        r, zz = (k.e[i].T * Ssym[i])[0] - kin.b, Ssym[i][2]
        A, B, C = -2 * kin.l1 * r, 2 * kin.l1 * zz, r**2 + zz**2 + kin.l1**2 - kin.l2**2
        f.append(A * sp.cos(th_s[i]) + B * sp.sin(th_s[i]) + C)
    J_S = sp.diag(*[vel.limb_gradient(k, i, th_s[i], Ssym[i]) for i in range(3)])   # 3 x 9, the D_i
    J_th = sp.diag(*[sp.diff(f[i], th_s[i]) for i in range(3)])
    chain = -J_th.inv() * J_S * J_t_S * J_xi_t

    geo = [0.06, 0.04, 0.15, 0.25, 0.2] + [1.0] * 12
    xv = (-0.29, 0.17, -0.23)
    prog, out = vel.jacobian_program(k)
    run = kin.numeric(prog, out["J"] + [prog.step(f"theta_{i}") for i in (1, 2, 3)])
    res = [float(np.asarray(v).ravel()[0]) for v in run(geo, *[np.array([v]) for v in xv])]
    J_fwd, thv = np.array(res[:9]).reshape(3, 3), res[9:]
    vals = dict(zip(kin.PARAMS, geo)) | dict(zip(kin.X, xv)) | dict(zip(th_s, thv))
    tv = [float(t.subs(vals)) for t in pose]
    vals |= dict(zip(T, tv))
    for i in range(3):
        vals |= dict(zip(Ssym[i], [float(e.subs(vals)) for e in S[i]]))
    J_chain = np.array(chain.subs(vals).evalf(), dtype=float)
    assert np.abs(J_chain - J_fwd).max() <= 1e-12 * np.abs(J_fwd).max()


def test_frame_rule_tangents_equal_the_chain_rule():
    """The rotation columns' tangents by u' = w x u (Program.frame_rule) give the same
    rates and accelerations of the platform's u, v and O7 as the plain chain rule
    through every entry's trigonometry, at a random state (relative 1e-12), for a
    layout with psi_z != 0 untilted (the default one is in every other test)."""
    from derive import velocity as vel
    layout = Layout((0.0, 120.0, 240.0), (20.0, 140.0, 260.0))
    rng = np.random.default_rng(81)
    vals = {kin.z: -0.31, psi_x: 0.21, psi_y: -0.13, kin.b: 0.06, p: 0.04, kin.l1: 0.15, kin.l2: 0.25}
    vals |= dict(zip(vel.XD, rng.normal(size=3))) | dict(zip(vel.XDD, rng.normal(size=3)))
    got = []
    for with_rule in (True, False):
        k = Kinematics(layout)
        prog = kin.Program("t", list(kin.X) + list(vel.XD) + list(vel.XDD), kin.PARAMS)
        pose = vel.add_position(k, prog, need_psi_z=True).pose
        assert len(prog.frame_rules) == 6
        if not with_rule:
            prog.frame_rules = {}
        q = list(pose.u) + list(pose.v) + [pose.O7x, pose.O7y]
        qd, qdd = vel.add_rates(k, prog, q)
        got.append([float(prog.expand(e).subs(vals)) for e in qd + qdd])
    a, b = np.array(got[0]), np.array(got[1])
    assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()
    assert np.abs(b).max() > 0.1                       # the state moves the platform


ACCEL_RULES = ["theta_1", "theta_2", "theta_3", "phi_1", "phi_2", "phi_3", "psi_z"]


@pytest.mark.parametrize("flip", [None] + ACCEL_RULES)
def test_accel_rules_equal_the_chain_rule(flip):
    """The closed-form second derivatives of theta_i, phi_i (the limb's 2 x 2 closure
    system with the centripetal terms) and psi_z (AngleRule.accel) equal the chain
    rule through their rate formulas, at random reachable states of a twisted layout
    (each coordinate's q, qdot, qddot to 1e-10 of its own size); all seven rules are
    used, and a sign flipped in any one of them (``flip``) makes them differ."""
    from derive import velocity as vel
    layout = Layout((0.0, 120.0, 240.0), (20.0, 140.0, 260.0))
    geo = [0.06, 0.04, 0.15, 0.25, 0.3, 0.2, 0.3, 1.0, 0.07, 0.12, -0.05, 1e-4, 2e-4, 1e-3, 1e-3, 2e-3, 9.81]
    rng = np.random.default_rng(82)
    n = 40
    inputs = [np.full(n, -0.31) + rng.uniform(-0.02, 0.02, n), rng.uniform(-0.2, 0.2, n),
              rng.uniform(-0.2, 0.2, n)] + [rng.normal(size=n) for _ in range(6)]
    got = []
    for with_rule in (True, False):
        k = Kinematics(layout)
        prog = kin.Program("t", list(kin.X) + list(vel.XD) + list(vel.XDD), kin.PARAMS)
        pos = vel.add_position(k, prog, need_psi_z=True)
        rules = {r.name: r for r in prog.rules.values()}
        assert sorted(rules) == sorted(ACCEL_RULES) and all(r.accel for r in rules.values())
        if not with_rule:
            for r in rules.values():
                r.accel = None
        elif flip:
            acc = rules[flip].accel
            rules[flip].accel = lambda d1, d2, acc=acc: -acc(d1, d2)
        q = vel.coordinates(pos)
        qd, qdd = vel.add_rates(k, prog, q)
        used = sorted(r.rule.name for r in prog.accel_rules.values())
        assert used == (sorted(ACCEL_RULES) if with_rule else [])
        got.append(np.array(kin.numeric(prog, qd + qdd)(geo, *inputs)))
    a, b = got
    assert np.all(np.isfinite(b))
    scale = np.abs(b).max(axis=1)
    assert np.all(scale[12:] > 1e-3)                     # every coordinate accelerates
    err = (np.abs(a - b).max(axis=1) / scale).max()
    assert (err > 1e-3) if flip else (err <= 1e-10)
