"""Points and numerical helpers shared by the tests of the default geometry.

The verification of any generated folder (what `make generate` prints) is
tests/verification.py; the tests here go further for the default geometry
(statuses near thresholds, hostile input, the report's claims).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests import workspace
from tests.pmleg_c import OK, PmlegC
from tests.reference import kinematics as ref

# Acceptance bounds (issue 2): theta [rad], loop closure [m], round trips.
BOUNDS = {"theta": 1e-12, "phi": 1e-12, "pose": 1e-12, "foot": 1e-12, "residual": 1e-12,
          "foot_ik": 1e-12, "fk": 1e-10, "jacobian": 1e-7}
FK_HOME_TILT = 0.5       # fk from the home guess is checked for |psi| <= this [rad]


def fd_jacobian(fun, x, h=1e-6):
    """Central differences of fun: (N, 3) -> (N, m), with one Richardson step
    (error ~h^4); returns (N, m, 3)."""
    def central(step):
        cols = []
        for k in range(3):
            d = np.zeros(3)
            d[k] = step
            cols.append((fun(x + d) - fun(x - d)) / (2 * step))
        return np.stack(cols, axis=2)
    return (4 * central(h / 2) - central(h)) / 3


def rel_err(a, b):
    """Largest entry error over the largest entry, per point."""
    return np.abs(a - b).reshape(len(a), -1).max(axis=1) / np.abs(b).reshape(len(b), -1).max(axis=1)


def trajectory_derivatives(fun, x, xd, xdd, jerk=None):
    """First and second time derivatives at t = 0 of fun(x(t)) along
    x(t) = x + xd t + xdd t^2/2 + jerk t^3/6, by Richardson-extrapolated central
    differences evaluated in long double (eps 1e-19, so the second difference's
    rounding ~4 eps / h^2 stays small). Steps: 1e-6 s for the first derivative,
    2e-5 s for the second, shrunk where fun moves fast."""
    jerk = np.zeros_like(x) if jerk is None else jerk
    X0, V, A, Jk = (np.asarray(a, dtype=np.longdouble) for a in (x, xd, xdd, jerk))

    def f(t):
        t = np.asarray(t, dtype=np.longdouble)[:, None]
        return fun(X0 + V * t + A * t * t / 2 + Jk * t ** 3 / 6)

    def d1(h):
        return (f(h) - f(-h)) / (2 * h[:, None])

    def d2(h):
        return (f(h) - 2 * f(0 * h) + f(-h)) / (h * h)[:, None]

    hv = np.full(len(x), 1e-6)
    v = (4 * d1(hv / 2) - d1(hv)) / 3
    ha = 2e-5 / np.maximum(1.0, np.abs(v).max(axis=1).astype(float))
    a = (4 * d2(ha / 2) - d2(ha)) / 3
    return v.astype(float), a.astype(float)


def edited(text: str, **values) -> str:
    """A TOML file's text with the first line assigning each key set to its value
    (None: that line removed); every key must be there."""
    out, left = [], dict(values)
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        if key in left:
            value = left.pop(key)
            if value is None:
                continue
            line = f"{key} = {value}"
        out.append(line)
    assert not left, f"not in the file: {sorted(left)}"
    return "\n".join(out) + "\n"


def masses_of(g):
    """The reference's masses (tests/reference/dynamics.py) of a library's geometry struct."""
    from tests.reference import dynamics as rdyn
    return rdyn.Masses.from_values(m1=g.m1, m2=g.m2, mp=g.mp, d1=g.d1, d2=g.d2, dp=g.dp, i1=g.i1, i2=g.i2,
                                   ip=list(g.ip), g=g.g)


def type2_point(G, z: float = -0.219, lo: float = 0.5, hi: float = 1.15) -> np.ndarray:
    """A task point on the type-2 locus (det J_x = 0 at fixed theta), found by
    bisection in psi_y at psi_x = 0 with the reference; the defaults bracket the
    default leg's crossing near psi_y = 0.98 (generated/figures). (1, 3)."""
    def signed(py):
        th, _, _ = ref.ik(G, np.array([[z, 0.0, py]]))
        Jx = fd_jacobian(lambda v: ref.loop_equations(G, th, v), np.array([[z, 0.0, py]]))
        return np.linalg.det(Jx[0])
    s_lo = np.sign(signed(lo))
    assert np.sign(signed(hi)) != s_lo, "no type-2 crossing in the bracket"
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(signed(mid)) == s_lo else (lo, mid)
    return np.array([[z, 0.0, 0.5 * (lo + hi)]])


class Checker:
    def __init__(self, gen_dir, n: int = 10_000, seed: int = 20261213):
        self.gen_dir = Path(gen_dir)
        self.c = PmlegC(self.gen_dir)
        self.g = self.c.default
        self.G = workspace.reference_geometry(self.gen_dir)
        self.x = workspace.reachable(self.G, n, seed)
        self.x_far = workspace.unreachable(self.G, max(n // 10, 100), seed + 1)
        self.x_fk = workspace.reachable(self.G, n, seed + 2, tilt=FK_HOME_TILT)

    def platform(self):
        st, (pose,) = self.c.run("pmleg_platform", self.g, [self.x], [6])
        return st, np.abs(pose - ref.platform(self.G, self.x)).max()

    def ik(self):
        st, (th, ph) = self.c.run("pmleg_ik", self.g, [self.x], [3, 3])
        th_r, ph_r, ok = ref.ik(self.G, self.x)
        return (st, ok, np.abs(th - th_r).max(), np.abs(ph - ph_r).max(),
                ref.loop_residual(self.G, self.x, th, ph).max())

    def ik_unreachable(self):
        st, (th, ph) = self.c.run("pmleg_ik", self.g, [self.x_far], [3, 3], fill=7.0)
        _, _, ok = ref.ik(self.G, self.x_far)
        return st, ok, bool(np.all(th == 7.0) and np.all(ph == 7.0))

    def foot(self):
        st, (F,) = self.c.run("pmleg_foot", self.g, [self.x], [3])
        return st, np.abs(F - ref.foot(self.G, self.x)).max(), F

    def foot_ik(self):
        F = ref.foot(self.G, self.x)
        st, (xi,) = self.c.run("pmleg_foot_ik", self.g, [F], [3])
        return st, np.abs(xi - self.x).max(), np.abs(ref.foot(self.G, xi) - F).max()

    def foot_ik_approx(self):
        """Foot error [m] of the report's approximate mapping over the workspace."""
        F = ref.foot(self.G, self.x)
        st, (xa,) = self.c.run("pmleg_foot_ik_approx", self.g, [F], [3])
        ok = st == OK
        err = np.linalg.norm(ref.foot(self.G, xa[ok]) - F[ok], axis=1)
        return st, err
