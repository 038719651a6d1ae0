"""The numerical checks shared by the test suite and `make generate`'s summary.

Each check compares generated code (C through ctypes, or a CasADi function) with
the hand-written reference on seeded random task points and returns the largest
error; the tests assert the bounds in BOUNDS, the summary prints them.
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

    def jacobians(self):
        """pmleg_jacobian and pmleg_foot_jacobian against finite differences of the
        reference (points with sin(delta_i) > 0.02), relative errors."""
        x = workspace.reachable(self.G, len(self.x), seed=31, margin=4e-4)
        st, (J,) = self.c.run("pmleg_jacobian", self.g, [x], [9])
        e = rel_err(J.reshape(-1, 3, 3), fd_jacobian(lambda v: ref.ik(self.G, v)[0], x))
        st2, (Jf,) = self.c.run("pmleg_foot_jacobian", self.g, [x], [9])
        ef = rel_err(Jf.reshape(-1, 3, 3), fd_jacobian(lambda v: ref.foot(self.G, v), x))
        return st, e.max(), st2, ef.max()

    def inverse_dynamics(self):
        """pmleg_inverse_dynamics against the hand-written C (Kane's method) on states
        of a running leg; relative error. Only for the default layout (the
        hand-written C knows no other)."""
        from tests.hand_c import HandC
        rng = np.random.default_rng(61)
        x = self.x
        n = len(x)
        xd = rng.uniform(-1, 1, (n, 3)) * np.array([1.0, 4.0, 4.0])
        xdd = rng.uniform(-1, 1, (n, 3)) * np.array([30.0, 100.0, 100.0])
        f = rng.uniform(-1, 1, (n, 3)) * np.array([50.0, 50.0, 300.0])
        st, (tau,) = self.c.run("pmleg_inverse_dynamics", self.g, [x, xd, xdd, f], [3])
        ok = st == OK
        _, tau_h = HandC().inverse_dynamics(self.g, x[ok], xd[ok], xdd[ok], f[ok])
        err = np.abs(tau[ok] - tau_h).max(axis=1) / np.abs(tau_h).max(axis=1)
        return st, err.max()

    def fk_home(self):
        th, _, _ = ref.ik(self.G, self.x_fk)
        st, (xf,) = self.c.run("pmleg_fk", self.g, [th, None], [3])
        return st, np.abs(xf - self.x_fk).max()


def summary(gen_dir) -> bool:
    """Print each generated function, its op count and its verification result."""
    import json
    man = json.loads((Path(gen_dir) / "manifest.json").read_text())
    ops = {f["name"]: f"{f['ops']}" + (" /iteration" if f["per"] == "iteration" else "") for f in man["functions"]}
    ch = Checker(gen_dir)
    rows = []

    def row(name, what, err, bound, ok_status=True):
        good = bool(ok_status and err <= bound)
        rows.append((name, ops.get(name, ""), what, f"{err:.1e}", f"<= {bound:.0e}", "PASS" if good else "FAIL"))
        return good

    good = True
    st, e = ch.platform()
    good &= row("pmleg_platform", "pose vs reference", e, BOUNDS["pose"], np.all(st == OK))
    st, ok, et, ep, res = ch.ik()
    good &= row("pmleg_ik", "theta vs reference", et, BOUNDS["theta"], np.all(st == OK) and np.all(ok))
    good &= row("", "loop-closure residual [m]", res, BOUNDS["residual"])
    st, ok, untouched = ch.ik_unreachable()
    rows.append(("", "", "status on unreachable points", "", "", "PASS" if np.all(st[~ok] == -2) and untouched else "FAIL"))
    good &= bool(np.all(st[~ok] == -2) and untouched)
    st, e, _ = ch.foot()
    good &= row("pmleg_foot", "foot vs reference [m]", e, BOUNDS["foot"], np.all(st == OK))
    st, ex, ef = ch.foot_ik()
    good &= row("pmleg_foot_ik", "x from foot(x)", ex, BOUNDS["foot_ik"], np.all(st == OK))
    st, err = ch.foot_ik_approx()
    rows.append(("pmleg_foot_ik_approx", ops["pmleg_foot_ik_approx"], "foot error of the report's map",
                 f"{1e3 * err.max():.1f} mm", "(informative)", "-"))
    st, e = ch.fk_home()
    good &= row("pmleg_fk", f"x from ik(x), home guess, |psi|<={FK_HOME_TILT}", e, BOUNDS["fk"], np.all(st == OK))
    st, e, st2, ef = ch.jacobians()
    good &= row("pmleg_jacobian", "J vs finite differences (rel.)", e, BOUNDS["jacobian"], np.all(st == OK))
    good &= row("pmleg_foot_jacobian", "Jf vs finite differences (rel.)", ef, BOUNDS["jacobian"], np.all(st2 == OK))
    rows.append(("pmleg_joint_rates", ops["pmleg_joint_rates"], "see tests/test_c_velocity.py", "", "", "-"))
    default_layout = (list(man["geometry"]["limb_angles_deg"]) == [0, 120, 240]
                      and list(man["geometry"]["platform_angles_deg"]) == [0, 120, 240])
    if default_layout:
        st, e = ch.inverse_dynamics()
        good &= row("pmleg_inverse_dynamics", "tau vs hand-written C (rel.)", e, 1e-11, np.mean(st == OK) > 0.999)
    rows.append(("pmleg_foot_force", ops["pmleg_foot_force"], "see tests/test_c_dynamics.py", "", "", "-"))
    rows.append(("pmleg_singularity", ops["pmleg_singularity"], "see tests/test_c_velocity.py", "", "", "-"))
    widths = [max(len(str(r[k])) for r in rows + [("function", "ops", "check", "max error", "bound", "result")])
              for k in range(6)]
    head = ("function", "ops", "check", "max error", "bound", "result")
    print(f"verification against tests/reference ({len(ch.x)} reachable task points):")
    for r in [head] + rows:
        print("  " + "  ".join(str(v).ljust(w) for v, w in zip(r, widths)).rstrip())
    print("all checks passed" if good else "SOME CHECKS FAILED")
    return good
