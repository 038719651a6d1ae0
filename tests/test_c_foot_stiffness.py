"""The foot stiffness of the generated C: the statics of the virtual spring (the
inverse dynamics of the massless leg holds it with the joints' spring torques),
symmetry and definiteness, linearity in the joint stiffnesses, statuses.
tests/verification.py checks it against the reference for every generated leg."""

import numpy as np
import pytest

from tests import verification as V
from tests import workspace
from tests.pmleg_c import E_INPUT, E_SINGULAR, E_UNREACHABLE, OK, PmlegC

SENTINEL = -12345.0


@pytest.fixture(scope="module")
def points(checker):
    x = workspace.reachable(checker.G, 5000, seed=91, margin=4e-4)
    k = np.random.default_rng(92).uniform(1.0, 40.0, x.shape)
    return x, k


def test_the_massless_leg_holds_the_spring_force(checker, points):
    """A small task displacement dx moves the foot by dF = Jf dx and the joints by
    dtheta = J dx; the foot force f = K dF is held, on the massless leg at rest, by
    the joints' spring torques tau = -k dtheta (pmleg_inverse_dynamics)."""
    x, k = points
    st, (K,) = checker.c.run("pmleg_foot_stiffness", checker.g, [x, k], [9])
    _, (J,) = checker.c.run("pmleg_jacobian", checker.g, [x], [9])
    _, (Jf,) = checker.c.run("pmleg_foot_jacobian", checker.g, [x], [9])
    good = (st == OK) & (workspace.type2_measure(checker.G, x) > 1e-3)      # away from type 2
    assert good.mean() > 0.7
    dx = np.random.default_rng(93).uniform(-1, 1, x.shape) * np.array([1e-3, 1e-2, 1e-2])
    dF = np.einsum("nij,nj->ni", Jf.reshape(-1, 3, 3), dx)
    f = np.einsum("nij,nj->ni", K.reshape(-1, 3, 3), dF)
    massless = checker.c.geometry(m1=0.0, m2=0.0, mp=0.0, i1=0.0, i2=0.0, ip=[0.0, 0.0, 0.0])
    z = np.zeros_like(x)
    s2, (tau,) = checker.c.run("pmleg_inverse_dynamics", massless, [x[good], z[good], z[good], f[good]], [3])
    assert np.all(s2 == OK)
    spring = -k[good] * np.einsum("nij,nj->ni", J.reshape(-1, 3, 3)[good], dx[good])
    assert V.rel(tau, spring).max() <= 1e-9


def test_symmetric_positive_definite_and_linear_in_k(checker, points):
    x, k = points
    st, (K,) = checker.c.run("pmleg_foot_stiffness", checker.g, [x, k], [9])
    good = st == OK
    Km = K[good].reshape(-1, 3, 3)
    assert np.array_equal(Km, np.swapaxes(Km, 1, 2))
    assert np.linalg.eigvalsh(Km).min(axis=1).min() > 0
    parts = []
    for i in range(3):
        e = np.zeros_like(k)
        e[:, i] = k[:, i]
        parts.append(checker.c.run("pmleg_foot_stiffness", checker.g, [x, e], [9])[1][0])
    assert V.rel(sum(parts)[good], K[good]).max() <= 1e-12


def test_units_scale(checker, points):
    """K scales with k (N m/rad) and, for a leg scaled by s in every length, with 1/s^2."""
    x, k = (a[:200] for a in points)
    _, (K1,) = checker.c.run("pmleg_foot_stiffness", checker.g, [x, k], [9])
    _, (K2,) = checker.c.run("pmleg_foot_stiffness", checker.g, [x, 3.0 * k], [9])
    assert V.rel(K2, 3.0 * K1).max() <= 1e-13
    g = checker.g
    s = 2.0
    big = checker.c.geometry(b=g.b * s, p=g.p * s, l1=g.l1 * s, l2=g.l2 * s, leg=g.leg * s)
    xs = x * np.array([s, 1.0, 1.0])
    st, (Ks,) = checker.c.run("pmleg_foot_stiffness", big, [xs, k], [9])
    assert np.all(st == OK)
    assert V.rel(Ks, K1 / s ** 2).max() <= 1e-12


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_statuses(generated, checker, scalar):
    c = PmlegC(generated, scalar)
    x, k = np.array([[-0.3, 0.1, -0.05]]), np.array([[10.0, 12.0, 8.0]])
    for arr, j in ((x, 0), (k, 1)):
        for v in (np.nan, np.inf):
            ins = [x.copy(), k.copy()]
            ins[j][0, 1] = v
            st, (K,) = c.run("pmleg_foot_stiffness", c.default, ins, [9], fill=SENTINEL)
            assert st[0] == E_INPUT and np.all(K == SENTINEL)
    far = checker.x_far[:30]
    st, (K,) = c.run("pmleg_foot_stiffness", c.default, [far, k.repeat(len(far), 0)], [9], fill=SENTINEL)
    assert np.all(st == E_UNREACHABLE) and np.all(K == SENTINEL)
    st, (K,) = c.run("pmleg_foot_stiffness", c.geometry(leg=-0.1), [x, k], [9], fill=SENTINEL)
    assert st[0] == E_INPUT and np.all(K == SENTINEL)
    st, _ = c.run("pmleg_foot_stiffness", c.default, [x, np.zeros((1, 3))], [9])
    assert st[0] == OK                       # no stiffness: K = 0, a valid answer
    assert E_SINGULAR == -3
