"""The forward dynamics and the task-space inertia of the generated C (double and
float): the inverse of the inverse dynamics, M against the reference's kinetic
energy, the energy of a free leg, type 2 (where the forward dynamics is still
defined), statuses and hostile input. tests/verification.py checks the same for
every generated leg; here the default leg on more points and at its edges."""

import ctypes

import numpy as np
import pytest

from tests import verification as V
from tests import workspace
from tests.checks import masses_of, type2_point
from tests.pmleg_c import D3, E_INPUT, E_SINGULAR, E_UNREACHABLE, OK, PmlegC
from tests.reference import dynamics as rdyn
from tests.reference import kinematics as ref

SENTINEL = -12345.0


@pytest.fixture(scope="module")
def states(checker):
    """10,000 states of a running leg (reachable x with sin(delta_i) > 0.02), foot
    forces up to a few body weights and torques of the leg's own scale."""
    rng = np.random.default_rng(81)
    x = workspace.reachable(checker.G, 10_000, seed=82, margin=4e-4)
    return (x, *workspace.running(x, rng, workspace.units(checker.gen_dir)))


def test_inverse_of_the_inverse_dynamics_both_ways(checker, states):
    """forward_dynamics(inverse_dynamics(xdd)) = xdd and inverse_dynamics(forward_dynamics(tau))
    = tau (1e-10 relative) on every state where the inverse dynamics is defined."""
    x, xd, xdd, f = states
    st, (tau,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x, xd, xdd, f], [3])
    ok = st == OK
    assert ok.mean() > 0.99
    st2, (a,) = checker.c.run("pmleg_forward_dynamics", checker.g, [x, xd, tau, f], [3])
    assert np.all(st2 == OK)
    e1 = V.rel(a[ok], xdd[ok])
    tau_r = tau[ok] + np.random.default_rng(3).uniform(-2, 2, (ok.sum(), 3))
    st3, (a2,) = checker.c.run("pmleg_forward_dynamics", checker.g, [x[ok], xd[ok], tau_r, f[ok]], [3])
    st4, (tau2,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x[ok], xd[ok], a2, f[ok]], [3])
    assert np.all(st3 == OK) and np.all(st4 == OK)
    e2 = V.rel(tau2, tau_r)
    print(f"inverse(forward(tau)) worst {e2.max():.1e}")
    assert e2.max() <= 1e-10
    # the other way round, xdd = M^-1 J^T (tau - tau(xdd = 0)) amplifies the torques' rounding
    # (relative to the largest of tau and tau(xdd = 0)) by kappa = |M^-1 J^T| |tau| / |xdd|:
    # large near type 2 and where the foot force dominates. Bounded by that conditioning.
    z = np.zeros_like(x[ok])
    _, (t0,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x[ok], xd[ok], z, f[ok]], [3])
    _, (M,) = checker.c.run("pmleg_mass_matrix", checker.g, [x[ok]], [9])
    _, (J,) = checker.c.run("pmleg_jacobian", checker.g, [x[ok]], [9])
    P = np.linalg.solve(M.reshape(-1, 3, 3), np.swapaxes(J.reshape(-1, 3, 3), 1, 2))
    kappa = np.abs(P).sum(axis=2).max(axis=1) * np.maximum(np.abs(tau[ok]), np.abs(t0)).max(axis=1) \
        / np.abs(xdd[ok]).max(axis=1)
    print(f"forward(inverse(xdd)): worst {e1.max():.1e}, worst over kappa eps {(e1 / (kappa * 2.2e-16)).max():.0f}")
    assert np.all(e1 <= 1e3 * 2.2e-16 * kappa)


def test_mass_matrix_is_the_kinetic_energy_and_spd(checker, states):
    """1/2 xd^T M xd = T of the reference; M symmetric, positive definite, wherever
    the Jacobian is regular (both refuse the same points)."""
    x, xd, _, _ = states
    st, (M,) = checker.c.run("pmleg_mass_matrix", checker.g, [x], [9])
    sj, _ = checker.c.run("pmleg_jacobian", checker.g, [x], [9])
    assert np.array_equal(st, sj)
    M = M[st == OK].reshape(-1, 3, 3)
    assert np.array_equal(M, np.swapaxes(M, 1, 2))
    assert np.linalg.eigvalsh(M).min(axis=1).min() > 0
    T, _ = rdyn.energy(checker.G, masses_of(checker.g), x[st == OK][:2000], xd[st == OK][:2000])
    got = 0.5 * np.einsum("ni,nij,nj->n", xd[st == OK][:2000], M[:2000], xd[st == OK][:2000])
    assert (np.abs(got - T) / T).max() <= 1e-9


def test_mass_matrix_against_the_inverse_dynamics(checker, states):
    """M = J^T d tau / d xdd (the inverse dynamics is linear in xdd): the columns of
    the inverse dynamics' response to unit accelerations, mapped by J^T."""
    x, xd, _, f = (a[:500] for a in states)
    st, (M,) = checker.c.run("pmleg_mass_matrix", checker.g, [x], [9])
    _, (J,) = checker.c.run("pmleg_jacobian", checker.g, [x], [9])
    z = np.zeros_like(x)
    _, (t0,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x, xd, z, f], [3])
    cols = []
    for k in range(3):
        e = np.zeros_like(x)
        e[:, k] = 1.0
        _, (tk,) = checker.c.run("pmleg_inverse_dynamics", checker.g, [x, xd, e, f], [3])
        cols.append(tk - t0)
    A = np.stack(cols, axis=2)
    JM = np.einsum("nji,njk->nik", J.reshape(-1, 3, 3), A)
    good = (st == OK) & (workspace.type2_measure(checker.G, x) > 1e-2)
    assert V.rel(JM[good].reshape(-1, 9), M[good]).max() <= 1e-9


@pytest.mark.parametrize("kind", ["double", "casadi"])
def test_free_leg_conserves_energy(checker, kind):
    """The unactuated, frictionless leg on a conservative foot spring (RK4, 1 ms,
    2 s, three initial velocities): total energy of the reference within 1e-6 of
    the largest kinetic energy; the leg swings about 10 mm and 0.1 rad. In C double
    and in CasADi (make generate runs it in double only)."""
    ctx = V.Context(checker.gen_dir, n=200, n_dyn=20, backends={})
    be = V.CBackend(checker.gen_dir, "double") if kind == "double" else \
        V.CasadiBackend(checker.gen_dir, ctx.manifest)
    t, X, XD, status, total, T = V.free_motion(ctx, be)
    assert np.all(status == OK)
    drift = np.abs(total - total[0]).max(axis=0) / T.max(axis=0)
    swing = np.abs(X - X[0]).max(axis=(0, 1))
    print(f"energy drift / max T per trajectory: {', '.join(f'{d:.1e}' for d in drift)}; "
          f"swing (z, psi_x, psi_y): {swing[0] * 1e3:.1f} mm, {swing[1]:.3f}, {swing[2]:.3f} rad")
    assert drift.max() <= 1e-6
    assert swing[0] > 5e-3 and min(swing[1], swing[2]) > 0.05


def test_defined_through_type_2(checker):
    """On the type-2 locus the inverse dynamics refuses (the actuators cannot hold the
    platform); the motion under given torques is still defined, and continuous there."""
    x2 = type2_point(checker.G)
    xd = np.array([[0.1, 0.5, -0.3]])
    tau, f = np.array([[0.5, -0.2, 0.3]]), np.array([[0.0, 0.0, 30.0]])
    st, _ = checker.c.run("pmleg_inverse_dynamics", checker.g, [x2, xd, np.zeros((1, 3)), f], [3])
    assert st[0] == E_SINGULAR
    near = x2 + np.array([[0.0, 0.0, 1e-7], [0.0, 0.0, -1e-7], [0.0, 0.0, 0.0]])
    st, (a,) = checker.c.run("pmleg_forward_dynamics", checker.g, [near, np.repeat(xd, 3, 0), np.repeat(tau, 3, 0),
                                                                   np.repeat(f, 3, 0)], [3])
    assert np.all(st == OK)
    assert V.rel(a[:2], a[2:].repeat(2, 0)).max() < 1e-5


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_statuses_and_hostile_input(generated, checker, scalar):
    """Non-finite inputs and NULL pointers: PMLEG_E_INPUT; out of reach: E_UNREACHABLE;
    at type 1: E_SINGULAR; a leg without mass: E_SINGULAR from the forward dynamics
    (M = 0), M itself returned; outputs untouched on every error."""
    c = PmlegC(generated, scalar)
    x, xd, tau, f = (np.array([v]) for v in ([-0.3, 0.1, -0.05], [0.1, 0.2, -0.3], [0.4, -0.2, 0.1], [5.0, -4.0, 60.0]))
    for k in range(4):
        for v in (np.nan, np.inf, -np.inf):
            ins = [a.copy() for a in (x, xd, tau, f)]
            ins[k][0, 1] = v
            st, (a,) = c.run("pmleg_forward_dynamics", c.default, ins, [3], fill=SENTINEL)
            assert st[0] == E_INPUT and np.all(a == SENTINEL), (k, v)
            if k == 0:
                st, (M,) = c.run("pmleg_mass_matrix", c.default, ins[:1], [9], fill=SENTINEL)
                assert st[0] == E_INPUT and np.all(M == SENTINEL)
    st, (a,) = c.run("pmleg_forward_dynamics", c.default, [np.array([[-0.3, 1.6, 0.0]]), xd, tau, f], [3], fill=SENTINEL)
    assert st[0] == E_INPUT and np.all(a == SENTINEL)         # |psi| >= pi/2: outside the task domain
    far = checker.x_far[:50]
    n = len(far)
    st, (a,) = c.run("pmleg_forward_dynamics", c.default, [far, xd.repeat(n, 0), tau.repeat(n, 0), f.repeat(n, 0)],
                     [3], fill=SENTINEL)
    assert np.all(st == E_UNREACHABLE) and np.all(a == SENTINEL)
    st, (M,) = c.run("pmleg_mass_matrix", c.default, [far], [9], fill=SENTINEL)
    assert np.all(st == E_UNREACHABLE) and np.all(M == SENTINEL)
    # type 1: sin(delta) of limb 1 below the threshold, on the boundary of the untilted stroke
    G = checker.G
    lo, hi = -(G.l1 + G.l2) - 0.01, ref.home(G)[0]           # below the stroke, and mid-stroke
    for _ in range(80):                                        # to the lowest reachable z (limbs stretched)
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if np.isfinite(ref.ik(G, np.array([[mid, 0.0, 0.0]]))[0][0, 0]) else (mid, hi)
    edge = np.array([[hi, 0.0, 0.0]])
    st, (a,) = c.run("pmleg_forward_dynamics", c.default, [edge, xd, tau, f], [3], fill=SENTINEL)
    st_j, _ = c.run("pmleg_jacobian", c.default, [edge], [9])
    assert st[0] == st_j[0]            # the same type-1 guard (float: the rounded edge may fall either side)
    if scalar == "double":
        assert st[0] == E_SINGULAR and np.all(a == SENTINEL)
    massless = c.geometry(m1=0.0, m2=0.0, mp=0.0, i1=0.0, i2=0.0, ip=[0.0, 0.0, 0.0])
    st, (a,) = c.run("pmleg_forward_dynamics", massless, [x, xd, tau, f], [3], fill=SENTINEL)
    assert st[0] == E_SINGULAR and np.all(a == SENTINEL)
    st, (M,) = c.run("pmleg_mass_matrix", massless, [x], [9])
    assert st[0] == OK and np.all(M == 0)
    for key, v in (("m1", -1.0), ("l2", np.nan), ("ip", [1e-3, -1e-3, 1e-3])):
        st, (a,) = c.run("pmleg_forward_dynamics", c.geometry(**{key: v}), [x, xd, tau, f], [3], fill=SENTINEL)
        assert st[0] == E_INPUT and np.all(a == SENTINEL), key
    if scalar == "double":
        lib, g = c.lib, ctypes.byref(c.default)
        bufs = [a[0].copy() for a in (x, xd, tau, f)] + [np.full(3, SENTINEL)]
        args = [b.ctypes.data_as(D3) for b in bufs]
        assert lib.pmleg_forward_dynamics(None, *args) == E_INPUT
        for k in range(5):
            a = list(args)
            a[k] = None
            assert lib.pmleg_forward_dynamics(g, *a) == E_INPUT
        m = np.full(9, SENTINEL)
        assert lib.pmleg_mass_matrix(g, None, m.ctypes.data_as(D3)) == E_INPUT
        assert lib.pmleg_mass_matrix(g, args[0], None) == E_INPUT
        assert np.all(bufs[4] == SENTINEL) and np.all(m == SENTINEL)
