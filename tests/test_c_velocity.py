"""Velocity and acceleration kinematics and singularity measures of the generated C,
against finite differences of the hand-written reference IK."""

import numpy as np
import pytest

from tests import workspace
from tests.checks import fd_jacobian, rel_err, trajectory_derivatives
from tests.pmleg_c import E_INPUT, E_SINGULAR, E_UNREACHABLE, OK
from tests.reference import kinematics as ref

SENTINEL = -12345.0
TYPE1_TOL = 1e-4        # PMLEG_TYPE1_TOL (header)
REL = 1e-7              # issue 3: relative error against finite differences


@pytest.fixture(scope="module")
def pts(checker):
    """10,000 reachable points with sin(delta_i) > 0.02 (Delta_i / (A_i^2 + B_i^2)
    > 4e-4): theta ~ sqrt(distance to the boundary), so finite differences lose
    accuracy right at it; this excludes about 0.02% of the reachable workspace.
    The threshold tests below cover the rest."""
    return workspace.reachable(checker.G, 10_000, seed=31, margin=4e-4)


def theta_of(G, x):
    th, _, ok = ref.ik(G, x)
    assert np.all(ok)
    return th


def test_jacobian_against_finite_differences(checker, pts):
    G = checker.G
    st, (J,) = checker.c.run("pmleg_jacobian", checker.g, [pts], [9])
    assert np.all(st == OK)
    Jfd = fd_jacobian(lambda x: theta_of(G, x), pts)
    err = rel_err(J.reshape(-1, 3, 3), Jfd)
    assert len(pts) >= 10_000 and err.max() <= REL, err.max()


def test_foot_jacobian_against_finite_differences(checker, pts):
    G = checker.G
    st, (Jf,) = checker.c.run("pmleg_foot_jacobian", checker.g, [pts], [9])
    assert np.all(st == OK)
    err = rel_err(Jf.reshape(-1, 3, 3), fd_jacobian(lambda x: ref.foot(G, x), pts))
    assert err.max() <= REL, err.max()


def test_joint_rates_along_smooth_trajectories(checker, pts):
    """x(t) = x + xd t + xdd t^2/2 + j t^3/6: thetadot(0), thetaddot(0) against
    Richardson-extrapolated differences of the reference theta(t) in long double
    (tests.checks.trajectory_derivatives)."""
    G = checker.G
    rng = np.random.default_rng(32)
    n = len(pts)
    xd = rng.uniform(-1, 1, (n, 3)) * np.array([0.2, 0.5, 0.5])
    xdd = rng.uniform(-1, 1, (n, 3)) * np.array([2.0, 5.0, 5.0])
    jerk = rng.uniform(-1, 1, (n, 3)) * np.array([20.0, 50.0, 50.0])

    v_fd, a_fd = trajectory_derivatives(lambda v: theta_of(G, v), pts, xd, xdd, jerk)
    st, (v, a) = checker.c.run("pmleg_joint_rates", checker.g, [pts, xd, xdd], [3, 3])
    assert np.all(st == OK)
    ev, ea = rel_err(v, v_fd), rel_err(a, a_fd)
    assert ev.max() <= REL, ev.max()
    assert ea.max() <= REL, ea.max()
    # the acceleration really carries the Jdot xd term
    _, (J,) = checker.c.run("pmleg_jacobian", checker.g, [pts], [9])
    Jxdd = np.einsum("nij,nj->ni", J.reshape(-1, 3, 3), xdd)
    assert np.median(rel_err(Jxdd, a_fd)) > 1e-3


def test_singularity_measures(checker, pts):
    G = checker.G
    st, (s,) = checker.c.run("pmleg_singularity", checker.g, [pts], [4])
    assert np.all(st == OK)
    A, B, C, D = ref.limb_terms(G, pts)
    assert np.abs(s[:, :3] - D).max() <= 1e-13 * np.abs(D).max()
    th = theta_of(G, pts)
    Jx = fd_jacobian(lambda x: ref.loop_equations(G, th, x), pts)
    det = np.linalg.det(Jx)
    assert np.all(np.abs(s[:, 3] - det) <= REL * np.abs(Jx).reshape(len(pts), -1).max(axis=1) ** 3)


def test_type1_zero_set_is_the_reachability_boundary(checker):
    """At points 1e-12 m inside the boundary found by the reference IK (bisection on z),
    one Delta_i / (A_i^2 + B_i^2) is ~0 (type 1) and pmleg_jacobian says SINGULAR."""
    G, c = checker.G, checker.c
    rng = np.random.default_rng(33)
    pts = []
    for _ in range(100):
        px, py = rng.uniform(-0.4, 0.4, 2)
        for lo, hi in [(ref.home(G)[0], -(G.l1 + G.l2 + abs(G.b - G.p))), (ref.home(G)[0], -1e-3)]:
            if ref.ik(G, np.array([hi, px, py]))[2][0]:
                continue
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if ref.ik(G, np.array([mid, px, py]))[2][0] else (lo, mid)
            pts.append([lo + 1e-12 * np.sign(ref.home(G)[0] - lo), px, py])
    x = np.array(pts)
    x = x[ref.ik(G, x)[2]]
    assert len(x) > 100
    st, (s,) = c.run("pmleg_singularity", checker.g, [x], [4])
    A, B, C, D = ref.limb_terms(G, x)
    assert np.all(st == OK)
    assert np.all(np.min(s[:, :3] / (A * A + B * B), axis=1) < 1e-10)
    st, (J,) = c.run("pmleg_jacobian", checker.g, [x], [9], fill=SENTINEL)
    assert np.all(st == E_SINGULAR) and np.all(J == SENTINEL)


def sin_delta(G, x):
    A, B, C, D = ref.limb_terms(G, x)
    return np.sqrt(np.maximum(D, 0) / (A * A + B * B)).min(axis=1)


@pytest.mark.parametrize("factor, status", [(0.9, E_SINGULAR), (1.1, OK)])
def test_type1_threshold_both_sides(checker, factor, status):
    """Points where min_i sin(delta_i) = factor * PMLEG_TYPE1_TOL (bisection on z
    with the reference): SINGULAR below the threshold, finite values above it."""
    G = checker.G
    rng = np.random.default_rng(34)
    target = factor * TYPE1_TOL
    pts = []
    for _ in range(60):
        px, py = rng.uniform(-0.3, 0.3, 2)
        lo, hi = ref.home(G)[0], -(G.l1 + G.l2 + abs(G.b - G.p))
        if ref.ik(G, np.array([hi, px, py]))[2][0] or sin_delta(G, np.array([[lo, px, py]]))[0] < target:
            continue
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            ok = ref.ik(G, np.array([mid, px, py]))[2][0] and sin_delta(G, np.array([[mid, px, py]]))[0] > target
            lo, hi = (mid, hi) if ok else (lo, mid)
        pts.append([0.5 * (lo + hi), px, py])
    x = np.array(pts)
    assert np.abs(sin_delta(G, x) / target - 1).max() < 1e-3
    for name, width in [("pmleg_jacobian", [9]), ("pmleg_joint_rates", [3, 3])]:
        inputs = [x] + ([np.ones_like(x), np.ones_like(x)] if name == "pmleg_joint_rates" else [])
        st, outs = checker.c.run(name, checker.g, inputs, width, fill=SENTINEL)
        assert np.all(st == status), name
        for o in outs:
            assert np.all(o == SENTINEL) if status != OK else np.all(np.isfinite(o))


FUNCS = {"pmleg_jacobian": (1, [9]), "pmleg_foot_jacobian": (1, [9]), "pmleg_singularity": (1, [4]),
         "pmleg_joint_rates": (3, [3, 3])}


@pytest.mark.parametrize("name", sorted(FUNCS))
def test_bad_input_untouched(checker, name):
    nin, outs = FUNCS[name]
    good = [np.array([[-0.3, 0.1, -0.1]]), np.array([[0.1, 0.2, 0.3]]), np.array([[1.0, 2.0, 3.0]])][:nin]
    for a in range(nin):
        for k in range(3):
            for v in (np.nan, np.inf, -np.inf):
                ins = [g.copy() for g in good]
                ins[a][0, k] = v
                st, res = checker.c.run(name, checker.g, ins, outs, fill=SENTINEL)
                assert st[0] == E_INPUT and all(np.all(r == SENTINEL) for r in res), (name, a, k, v)
    import ctypes
    from tests.pmleg_c import D3
    fn = getattr(checker.c.lib, name)
    bufs = [g[0].copy() for g in good] + [np.full(w, SENTINEL) for w in outs]
    args = [b.ctypes.data_as(D3) for b in bufs]
    assert fn(None, *args) == E_INPUT
    for k in range(len(args)):
        a = list(args)
        a[k] = None
        assert fn(ctypes.byref(checker.g), *a) == E_INPUT
    assert all(np.all(b == SENTINEL) for b in bufs[nin:])


def test_unreachable(checker):
    x = checker.x_far[:300]
    for name in ("pmleg_jacobian", "pmleg_singularity"):
        st, (out,) = checker.c.run(name, checker.g, [x], FUNCS[name][1], fill=SENTINEL)
        assert np.all(st == E_UNREACHABLE) and np.all(out == SENTINEL)
    st, (Jf,) = checker.c.run("pmleg_foot_jacobian", checker.g, [x], [9])
    assert np.all(st == OK)          # the foot map is defined everywhere in the task domain
