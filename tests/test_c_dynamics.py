"""Inverse dynamics of the generated C: power balance, statics, the foot-force
inverse, Newton's laws on the platform, statuses."""

import casadi as ca
import numpy as np
import pytest

from tests import workspace
from tests.checks import masses_of, trajectory_derivatives, type2_point
from tests.pmleg_c import E_INPUT, E_SINGULAR, E_UNREACHABLE, OK
from tests.reference import kinematics as ref

SENTINEL = -12345.0


@pytest.fixture(scope="module")
def states(checker):
    """10,000 random states: reachable x (sin(delta_i) > 0.02), velocities and
    accelerations of a running leg, foot forces up to a few body weights."""
    rng = np.random.default_rng(61)
    x = workspace.reachable(checker.G, 10_000, seed=62, margin=4e-4)
    return (x, *workspace.running(x, rng, workspace.units(checker.gen_dir)))


@pytest.fixture(scope="module")
def energy(generated):
    return ca.Function.load(str(generated / "casadi" / "energy.casadi"))


def params_of(generated):
    return np.array(list(workspace.manifest(generated)["geometry"]["params"].values()))


def energy_rate(energy, params, x, xd, xdd):
    """d/dt (T + V) = dE/dx xd + dE/dxd xdd, by CasADi's AD of the derived energy."""
    xs, xds, xdds = ca.SX.sym("x", 3), ca.SX.sym("xd", 3), ca.SX.sym("xdd", 3)
    kin, pot = energy(params, xs, xds)
    E = kin + pot
    rate = ca.Function("rate", [xs, xds, xdds], [ca.jtimes(E, xs, xds) + ca.jtimes(E, xds, xdds)])
    return np.array(rate.map(len(x))(x.T, xd.T, xdd.T)).ravel()


def test_power_balance(checker, states, energy, generated):
    """sum tau_i thetadot_i + f . footdot = d/dt (kinetic + potential), relative to
    the size of the terms (1e-9)."""
    x, xd, xdd, f = states
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x, xd, xdd, f], [3])
    assert np.all(st == OK)
    st, (thd, _) = checker.c.run("pmleg_joint_rates", checker.g, [x, xd, xdd], [3, 3])
    st, (Jf,) = checker.c.run("pmleg_foot_jacobian", checker.g, [x], [9])
    Fd = np.einsum("nij,nj->ni", Jf.reshape(-1, 3, 3), xd)
    p_act, p_foot = np.sum(tau * thd, axis=1), np.sum(f * Fd, axis=1)
    dE = energy_rate(energy, params_of(generated), x, xd, xdd)
    scale = np.abs(tau * thd).sum(axis=1) + np.abs(f * Fd).sum(axis=1) + np.abs(dE)
    err = np.abs(p_act + p_foot - dE) / scale
    assert err.max() <= 1e-9, err.max()


def test_statics_gravity_by_virtual_work(checker, energy, generated):
    """At rest: J^T tau = dV/dx (virtual work of gravity), V from the derived energy."""
    x = workspace.reachable(checker.G, 2000, seed=63, margin=4e-4)
    z = np.zeros_like(x)
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x, z, z, z], [3])
    assert np.all(st == OK)
    xs = ca.SX.sym("x", 3)
    _, pot = energy(params_of(generated), xs, ca.DM.zeros(3))
    dV = np.array(ca.Function("dV", [xs], [ca.gradient(pot, xs)]).map(len(x))(x.T)).T
    st, (J,) = checker.c.run("pmleg_jacobian", checker.g, [x], [9])
    lhs = np.einsum("nji,nj->ni", J.reshape(-1, 3, 3), tau)
    assert np.abs(lhs - dV).max() <= 1e-11 * np.abs(dV).max()


def test_massless_leg_is_the_static_foot_map(checker, states):
    """All masses and inertias zero: tau = -J^-T Jf^T f, whatever the motion."""
    x, xd, xdd, f = (a[:3000] for a in states)
    g0 = checker.c.geometry(m1=0.0, m2=0.0, mp=0.0, i1=0.0, i2=0.0, ip=[0.0, 0.0, 0.0])
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", g0, [x, xd, xdd, f], [3])
    assert np.all(st == OK)
    _, (J,) = checker.c.run("pmleg_jacobian", checker.g, [x], [9])
    _, (Jf,) = checker.c.run("pmleg_foot_jacobian", checker.g, [x], [9])
    J, Jf = J.reshape(-1, 3, 3), Jf.reshape(-1, 3, 3)
    expect = -np.linalg.solve(np.transpose(J, (0, 2, 1)), np.einsum("nji,nj->ni", Jf, f)[:, :, None])[:, :, 0]
    assert np.abs(tau - expect).max() <= 1e-10 * np.abs(expect).max()


def test_foot_force_inverts_inverse_dynamics(checker, states):
    """Away from type-2 singularities (measure > 1e-4; next to them the multiplier
    system is ill-conditioned and the foot-force map is refused as singular)."""
    x, xd, xdd, f = states
    keep = workspace.type2_measure(checker.G, x) > 1e-4
    assert keep.mean() > 0.99
    x, xd, xdd, f = x[keep], xd[keep], xdd[keep], f[keep]
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x, xd, xdd, f], [3])
    st2, (fr,) = checker.c.run("pmleg_foot_force", checker.g, [x, xd, xdd, tau], [3])
    assert np.all(st2 == OK)
    assert np.abs(fr - f).max() <= 1e-9 * np.abs(f).max()


def test_platform_obeys_newton(checker, states):
    """The multipliers are the joint reactions: on the platform body,
    mp (a_G + g z) = f - sum_i lambda_i (lambda_i: force of the platform on limb i),
    a_G from differences of the reference platform kinematics."""
    x, xd, xdd, f = (a[:2000] for a in states)
    st, (tau, lam) = checker.c.run("pmleg_inverse_dynamics_multipliers", checker.g, [x, xd, xdd, f], [3, 9])
    assert np.all(st == OK)
    G, g = checker.G, checker.g

    def com(v):
        pose = ref.platform(G, v)
        R = ref.rotation(pose[:, 3], pose[:, 4], pose[:, 5])
        return pose[:, :3] + g.dp * R[:, :, 2]
    _, a = trajectory_derivatives(com, x, xd, xdd)
    net = f - lam.reshape(-1, 3, 3).sum(axis=1)
    expect = g.mp * (a + np.array([0.0, 0.0, g.g]))
    assert np.abs(net - expect).max() <= 1e-6 * np.abs(expect).max()


def test_massless_limbs_moment_balance(checker, states):
    """With massless links the multipliers carry the joint loads: about the elbow
    axis n_i the upper link takes no moment, n_i . ((S_i - O_ij) x lambda_i) = 0,
    and about the actuator axis the torque balances the platform's force,
    tau_i + n_i . ((S_i - O_0i) x lambda_i) = 0 (n_i is the axis of positive theta)."""
    x, xd, xdd, f = (a[:2000] for a in states)
    g0 = checker.c.geometry(m1=0.0, m2=0.0, i1=0.0, i2=0.0)
    st, (tau, lam) = checker.c.run("pmleg_inverse_dynamics_multipliers", g0, [x, xd, xdd, f], [3, 9])
    assert np.all(st == OK)
    G = checker.G
    th, ph, _ = ref.ik(G, x)
    e, n, zhat = G.e[None], G.n[None], np.array([0, 0, 1.0])
    O0 = G.b * e
    elbow = O0 + G.l1 * (np.cos(th)[:, :, None] * e - np.sin(th)[:, :, None] * zhat)
    S = ref.spherical_joints(G, ref.platform(G, x))
    L = lam.reshape(-1, 3, 3)
    scale = np.linalg.norm(L, axis=2).max() * (G.l1 + G.l2)
    m_elbow = np.einsum("nia,nia->ni", np.broadcast_to(n, L.shape), np.cross(S - elbow, L))
    assert np.abs(m_elbow).max() <= 1e-10 * scale
    m_base = np.einsum("nia,nia->ni", np.broadcast_to(n, L.shape), np.cross(S - O0, L))
    assert np.abs(tau + m_base).max() <= 1e-10 * scale


def test_bad_input_and_statuses(checker, states):
    x, xd, xdd, f = (a[:1] for a in states)
    for k in range(4):
        for v in (np.nan, np.inf):
            ins = [a.copy() for a in (x, xd, xdd, f)]
            ins[k][0, 1] = v
            st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, ins, [3], fill=SENTINEL)
            assert st[0] == E_INPUT and np.all(tau == SENTINEL)
            st, (ff,) = checker.c.run("pmleg_foot_force", checker.g, ins[:3] + [f], [3], fill=SENTINEL)
            assert st[0] == (E_INPUT if k < 3 else OK)
    for field in ("m1", "mp", "i2"):
        g = checker.c.geometry(**{field: -1.0})
        st, (tau,) = checker.c.run("pmleg_inverse_dynamics", g, [x, xd, xdd, f], [3], fill=SENTINEL)
        assert st[0] == E_INPUT and np.all(tau == SENTINEL)
    far = checker.x_far[:50]
    z = np.zeros_like(far)
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [far, z, z, z], [3], fill=SENTINEL)
    assert np.all(st == E_UNREACHABLE) and np.all(tau == SENTINEL)
    import ctypes
    from tests.pmleg_c import D3
    bufs = [a[0].copy() for a in (x, xd, xdd, f)] + [np.full(3, SENTINEL), np.full(9, SENTINEL)]
    args = [b.ctypes.data_as(D3) for b in bufs]
    lib = checker.c.lib
    assert lib.pmleg_inverse_dynamics(None, *args[:5]) == E_INPUT
    for k in range(5):
        a = list(args[:5])
        a[k] = None
        assert lib.pmleg_inverse_dynamics(ctypes.byref(checker.g), *a) == E_INPUT
        assert lib.pmleg_foot_force(ctypes.byref(checker.g), *a) == E_INPUT
    assert lib.pmleg_inverse_dynamics_multipliers(ctypes.byref(checker.g), *args[:5], None) == E_INPUT
    assert np.all(bufs[4] == SENTINEL) and np.all(bufs[5] == SENTINEL)


def test_singular_at_type1_and_type2(checker):
    """Type 1 (sin delta below PMLEG_TYPE1_TOL) and type 2 (det J_x = 0, found by
    bisection with the reference) give PMLEG_E_SINGULAR; just off type 2, OK."""
    G = checker.G
    x_sing = type2_point(G)
    zero = np.zeros_like(x_sing)
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x_sing, zero, zero, zero], [3], fill=SENTINEL)
    assert st[0] == E_SINGULAR and np.all(tau == SENTINEL)
    x_off = x_sing - np.array([[0.0, 0.0, 0.05]])
    assert workspace.type2_measure(G, x_off)[0] > 1e-3
    st, _ = checker.c.run("pmleg_inverse_dynamics", checker.g, [x_off, zero, zero, zero], [3])
    assert st[0] == OK


def test_against_hand_written_c(checker, states):
    """The hand-written C (Kane's method in task coordinates, analytic, default
    layout) on all 10,000 states: 1e-11 relative."""
    from tests.hand_c import HandC
    x, xd, xdd, f = states
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x, xd, xdd, f], [3])
    hst, tau_h = HandC().inverse_dynamics(checker.g, x, xd, xdd, f)
    assert np.all(st == OK) and np.all(hst == OK)
    err = np.abs(tau - tau_h).max(axis=1) / np.abs(tau_h).max(axis=1)
    assert err.max() <= 1e-11, err.max()


def test_against_reference_kane(checker, states):
    """The numpy reference (Kane's method in task coordinates, derivatives by
    Richardson-extrapolated differences in long double) on 3,000 states. It
    differentiates numerically, so the bound is 1e-6 relative; in fact it agrees
    to ~1e-12 typically and 4e-9 at worst."""
    from tests.reference import dynamics as rdyn
    x, xd, xdd, f = (a[:3000] for a in states)
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x, xd, xdd, f], [3])
    assert np.all(st == OK)
    tau_ref = rdyn.inverse_dynamics(checker.G, masses_of(checker.g), x, xd, xdd, f)
    # the reference's difference stencil (1e-4 in x) must stay reachable: it returns
    # NaN for the few points closer than that to the boundary
    ok = np.all(np.isfinite(tau_ref), axis=1)
    assert ok.mean() > 0.98
    tau, tau_ref = tau[ok], tau_ref[ok]
    err = np.abs(tau - tau_ref).max(axis=1) / np.abs(tau_ref).max(axis=1)
    assert err.max() <= 1e-6, err.max()
    assert np.median(err) <= 1e-11


def test_statics_against_reference(checker):
    from tests.reference import dynamics as rdyn
    x = workspace.reachable(checker.G, 1000, seed=64, margin=4e-4)
    z = np.zeros_like(x)
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x, z, z, z], [3])
    tau_ref = rdyn.gravity_torques(checker.G, masses_of(checker.g), x)
    ok = np.all(np.isfinite(tau_ref), axis=1)
    assert ok.mean() > 0.98
    assert np.abs(tau[ok] - tau_ref[ok]).max() <= 1e-9 * np.abs(tau_ref[ok]).max()
    f = np.tile([3.0, -7.0, 120.0], (len(x), 1))
    g0 = checker.c.geometry(m1=0.0, m2=0.0, mp=0.0, i1=0.0, i2=0.0, ip=[0.0, 0.0, 0.0])
    st, (tau0,) = checker.c.run("pmleg_inverse_dynamics", g0, [x, z, z, f], [3])
    T = rdyn.static_foot_map(checker.G, x)
    expect = np.einsum("nij,nj->ni", T, f)
    ok = np.all(np.isfinite(expect), axis=1)
    assert np.abs(tau0[ok] - expect[ok]).max() <= 1e-9 * np.abs(expect[ok]).max()


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_leg_update_is_the_three_calls(generated, checker, states, scalar):
    """pmleg_leg_update gives bit for bit theta of pmleg_ik, J of pmleg_jacobian and
    tau of pmleg_inverse_dynamics; PMLEG_E_INPUT if any of them refuses its inputs,
    else the status of the first of them that fails, writing nothing then: on workspace states, past the workspace (unreachable, type
    1 and 2 singular) and with non-finite inputs."""
    from tests.pmleg_c import PmlegC
    c = checker.c if scalar == "double" else PmlegC(generated, "float")
    g = checker.g if scalar == "double" else c.geometry()
    x, xd, xdd, f = (a[:3000].copy() for a in states)
    rng = np.random.default_rng(63)
    m = len(x)
    x[: m // 4] += rng.uniform(-1, 1, (m // 4, 3)) * np.array([0.1, 0.6, 0.6])   # out of the workspace too
    bad = rng.uniform(size=(m, 4)) < 0.03
    for k, a in enumerate((x, xd, xdd, f)):
        a[bad[:, k], rng.integers(0, 3)] = np.nan
    x[:, 1:] = np.clip(x[:, 1:], -1.5, 1.5)
    sp = workspace.special_points(checker.G)             # exactly type-1 singular poses, the domain edge
    x[-len(sp):], xd[-len(sp):], xdd[-len(sp):], f[-len(sp):] = sp, 0.1, 1.0, 10.0
    s1, (th, _) = c.run("pmleg_ik", g, [x], [3, 3], fill=SENTINEL)
    s2, (J,) = c.run("pmleg_jacobian", g, [x], [9], fill=SENTINEL)
    s3, (tau,) = c.run("pmleg_inverse_dynamics", g, [x, xd, xdd, f], [3], fill=SENTINEL)
    st, (th_u, J_u, tau_u) = c.run("pmleg_leg_update", g, [x, xd, xdd, f], [3, 9, 3], fill=SENTINEL)
    first = np.where(s1 != OK, s1, np.where(s2 != OK, s2, s3))
    first[(s1 == E_INPUT) | (s2 == E_INPUT) | (s3 == E_INPUT)] = E_INPUT
    assert np.array_equal(st, first)
    ok = st == OK
    assert 0.3 < ok.mean() < 0.9, ok.mean()          # both branches are exercised
    assert {E_INPUT, E_UNREACHABLE, E_SINGULAR} <= set(st[~ok])
    assert np.array_equal(th_u[ok], th[ok]) and np.array_equal(J_u[ok], J[ok]) and np.array_equal(tau_u[ok], tau[ok])
    assert np.all(th_u[~ok] == SENTINEL) and np.all(J_u[~ok] == SENTINEL) and np.all(tau_u[~ok] == SENTINEL)


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_every_bad_geometry_field_is_refused(generated, scalar):
    """Every field of the geometry struct NaN or infinite, every length zero (either
    sign) or negative, every mass and inertia negative: PMLEG_E_INPUT from the
    inverse dynamics, the foot force and the leg update, outputs untouched; a
    subnormal length or a zero mass is a valid (if odd) leg."""
    from tests.pmleg_c import PmlegC
    c = PmlegC(generated, scalar)
    x, xd, xdd, f = np.array([[-0.3, 0.1, -0.05]]), np.array([[0.1, 0.2, -0.3]]), np.array([[1.0, 2.0, 3.0]]), \
        np.array([[5.0, -4.0, 60.0]])
    lengths, masses = ["b", "p", "l1", "l2", "leg"], ["m1", "m2", "mp", "i1", "i2"]
    assert c.scalar_fields == ["b", "p", "l1", "l2", "leg", "m1", "m2", "mp", "d1", "d2", "dp", "i1", "i2", "g"]
    bad = [(k, v) for k in c.scalar_fields for v in (np.nan, np.inf, -np.inf)]
    bad += [("ip", [v, 1e-3, 1e-3]) for v in (np.nan, np.inf, -1e-3)] + [("ip", [1e-3, 1e-3, -np.inf])]
    bad += [(k, v) for k in lengths for v in (0.0, -0.0, -1e-3)] + [(k, -1e-6) for k in masses]
    for key, v in bad:
        g = c.geometry(**{key: v})
        st, (tau,) = c.run("pmleg_inverse_dynamics", g, [x, xd, xdd, f], [3], fill=SENTINEL)
        assert st[0] == E_INPUT and np.all(tau == SENTINEL), (key, v)
        st, (ff,) = c.run("pmleg_foot_force", g, [x, xd, xdd, np.zeros((1, 3))], [3], fill=SENTINEL)
        assert st[0] == E_INPUT and np.all(ff == SENTINEL), (key, v)
        st, outs = c.run("pmleg_leg_update", g, [x, xd, xdd, f], [3, 9, 3], fill=SENTINEL)
        assert st[0] == E_INPUT and all(np.all(o == SENTINEL) for o in outs), (key, v)
    for key, v in [("m1", 0.0), ("i2", -0.0), ("b", np.finfo(c.dtype).tiny / 4)]:
        st, _ = c.run("pmleg_inverse_dynamics", c.geometry(**{key: v}), [x, xd, xdd, f], [3])
        assert st[0] != E_INPUT, (key, v)
