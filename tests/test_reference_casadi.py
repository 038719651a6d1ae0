"""The bench's CasADi baselines (tests/reference/casadi_*.py) against the numpy references.

The baselines are a user's CasADi: the leg written directly in CasADi, independently of
derive/ and generated/. Before the bench compares pmleg's C with them, they must compute
the same thing: the closed-form kinematics against tests/reference/kinematics.py, the
AD derivatives against finite differences of it, the Lagrangian inverse dynamics against
tests/reference/dynamics.py (Kane's method, differentiated numerically), for the default
layout and an asymmetric one.
"""

import ast
from pathlib import Path

import numpy as np
import pytest

from tests import workspace
from tests.reference import casadi_dynamics as cdyn
from tests.reference import casadi_kinematics as ckin
from tests.reference import dynamics as rdyn
from tests.reference import kinematics as ref

ROOT = Path(__file__).resolve().parent.parent
LENGTHS = dict(b=0.06, p=0.04, l1=0.15, l2=0.25, leg=0.20)
MASSES = dict(m1=0.10, m2=0.12, mp=0.35, d1=0.075, d2=0.125, dp=-0.08, i1=1.875e-4, i2=6.25e-4, g=9.81)
LAYOUTS = {
    # default layout, inertia symmetric about w
    "default": ((0.0, 120.0, 240.0), (0.0, 120.0, 240.0), (2.2e-3, 2.2e-3, 3.0e-4)),
    # limb and platform angles of their own, and an inertia with three different moments
    "asymmetric": ((0.0, 100.0, 230.0), (10.0, 125.0, 250.0), (2.2e-3, 1.7e-3, 3.0e-4)),
}
N = 300


@pytest.fixture(scope="module", params=sorted(LAYOUTS))
def case(request):
    limb, plat, ip = LAYOUTS[request.param]
    G = ref.Geometry.from_values(*LENGTHS.values(), limb, plat)
    M = rdyn.Masses.from_values(*(MASSES[k] for k in ("m1", "m2", "mp", "d1", "d2", "dp", "i1", "i2")), ip, MASSES["g"])
    geo = ckin.geometry_vector({**LENGTHS, **MASSES, "ip": ip})
    rng = np.random.default_rng(21)
    # away from the type-1 boundary, where numerical differentiation loses its accuracy
    x = workspace.reachable(G, N, seed=20, tilt=0.6, margin=0.02)
    # the states of a running leg (docs/dynamics.md)
    xd = rng.uniform(-1, 1, x.shape) * np.array([1.0, 4.0, 4.0])
    xdd = rng.uniform(-1, 1, x.shape) * np.array([30.0, 100.0, 100.0])
    f = rng.uniform(-1, 1, x.shape) * np.array([100.0, 100.0, 300.0])
    return dict(G=G, M=M, geo=geo, lay=ckin.Layout(limb, plat), x=x, xd=xd, xdd=xdd, f=f)


def _call(fn, *args):
    """Evaluate a CasADi function over N points: args (N, k) or the geometry vector."""
    cols = [a if a.ndim == 1 else a.T for a in args]
    out = fn.map(N)(*cols)
    out = out if isinstance(out, (list, tuple)) else [out]
    return [np.array(o).T for o in out]


def test_geometry_vector_in_struct_order():
    v = ckin.geometry_vector({**LENGTHS, **MASSES, "ip": (1.0, 2.0, 3.0)})
    assert ckin.GEOMETRY_FIELDS[:5] == ("b", "p", "l1", "l2", "leg")
    assert v[ckin.GEOMETRY_FIELDS.index("ip_yy")] == 2.0 and v[-1] == MASSES["g"] and len(v) == 17


def test_pose_and_foot(case):
    pose, foot = _call(ckin.pose_function(case["lay"]), case["geo"], case["x"])
    assert np.abs(pose - ref.platform(case["G"], case["x"])).max() < 1e-13
    assert np.abs(foot - ref.foot(case["G"], case["x"])).max() < 1e-13


def test_ik(case):
    theta, phi = _call(ckin.ik_function(case["lay"]), case["geo"], case["x"])
    th, ph, ok = ref.ik(case["G"], case["x"])
    assert ok.all()
    assert np.abs(theta - th).max() < 1e-12 and np.abs(phi - ph).max() < 1e-12
    assert np.all(np.abs(theta) <= np.pi) and np.all(np.abs(phi) <= np.pi)
    assert ref.loop_residual(case["G"], case["x"], theta, phi).max() < 1e-12


def test_ik_wraps_theta_above_the_base_plane():
    """Where a platform joint rises above the base plane, the closed form's theta_i leaves
    (-pi, pi]: ik() wraps it there, equal to the closed form (in numpy, from the
    reference's A, B, C, Delta) up to 2 pi."""
    lay, geo = ckin.Layout(), ckin.geometry_vector({**LENGTHS, **MASSES, "ip": (1.0, 1.0, 1.0)})
    G = ref.Geometry.from_values(*LENGTHS.values())
    x = np.array([[z, px, py] for z in (0.23, 0.26) for px in (-0.1, 0.0, 0.1) for py in (-0.1, 0.1)])
    A, B, C, D = ref.limb_terms(G, x)
    assert np.all(D > 0)
    closed = np.arctan2(B, A) + np.arctan2(np.sqrt(D), -C)
    assert np.any(closed > np.pi)                            # the wrap is exercised
    f = ckin.ik_function(lay)
    theta = np.array([np.array(f(geo, xi)[0]).ravel() for xi in x])
    assert np.all((theta > -np.pi) & (theta <= np.pi))
    assert np.abs(np.remainder(theta - closed + np.pi, 2 * np.pi) - np.pi).max() < 1e-12


def test_jacobian_against_finite_differences(case):
    """J against central differences of the reference IK, plain (step 1e-6) and
    Richardson-extrapolated in long double (tests/reference/dynamics.py)."""
    (J,) = _call(ckin.jacobian_function(case["lay"]), case["geo"], case["x"])
    J = J.reshape(N, 3, 3)                                  # row-major: J[:, i, k] = dtheta_i/dx_k
    scale = np.maximum(1.0, np.abs(J).max(axis=(1, 2)))
    _, Jq = rdyn._spatial(case["G"], case["M"], rdyn._rows_ld(case["x"]))
    assert (np.abs(J - Jq[:, rdyn._TH].astype(float)).max(axis=(1, 2)) / scale).max() < 1e-9
    h = 1e-6
    for k in range(3):
        d = np.zeros(3)
        d[k] = h
        fd = (ref.ik(case["G"], case["x"] + d)[0] - ref.ik(case["G"], case["x"] - d)[0]) / (2 * h)
        assert (np.abs(J[:, :, k] - fd).max(axis=1) / scale).max() < 1e-6


def test_joint_rates_against_the_reference(case):
    """thetad and thetadd against Richardson-extrapolated time differences of the
    reference IK along x(t) = x + xd t + xdd t^2/2 (tests/reference/dynamics.py)."""
    thd, thdd = _call(ckin.joint_rates_function(case["lay"]), case["geo"], case["x"], case["xd"], case["xdd"])
    _, d1, d2 = rdyn._temporal(case["G"], case["M"], *(rdyn._rows_ld(case[k]) for k in ("x", "xd", "xdd")))
    d1, d2 = d1[:, rdyn._TH].astype(float), d2[:, rdyn._TH].astype(float)
    assert (np.abs(thd - d1).max(axis=1) / np.maximum(1.0, np.abs(d1).max(axis=1))).max() < 1e-9
    # the reference's second time difference is round-off limited at these accelerations
    # (median 3e-10, worst 7e-9 relative; a smaller step makes it worse)
    err = np.abs(thdd - d2).max(axis=1) / np.maximum(1.0, np.abs(d2).max(axis=1))
    assert np.median(err) < 2e-9 and err.max() < 3e-8
    (J,) = _call(ckin.jacobian_function(case["lay"]), case["geo"], case["x"])
    assert np.abs(thd - np.einsum("nik,nk->ni", J.reshape(N, 3, 3), case["xd"])).max() < 1e-12


def test_fk_unrolled_newton(case):
    """Newton steps from a guess one control tick away recover x: the bench's 4 to the
    accuracy of the bench's agreement check, 8 to round-off (the formulation is right)."""
    th, _, _ = ref.ik(case["G"], case["x"])
    rng = np.random.default_rng(22)
    x0 = case["x"] + rng.uniform(-1, 1, case["x"].shape) * np.array([1e-3, 5e-3, 5e-3])
    (x,) = _call(ckin.fk_function(case["lay"]), case["geo"], th, x0)
    assert np.abs(x - case["x"]).max() < 1e-9
    (x,) = _call(ckin.fk_function(case["lay"], steps=8), case["geo"], th, x0)
    assert np.abs(x - case["x"]).max() < 1e-13


def test_inverse_dynamics_against_kane(case):
    (tau,) = _call(cdyn.inverse_dynamics_function(case["lay"]), case["geo"], case["x"], case["xd"], case["xdd"],
                   case["f"])
    tr = rdyn.inverse_dynamics(case["G"], case["M"], case["x"], case["xd"], case["xdd"], case["f"])
    err = np.abs(tau - tr).max(axis=1) / np.abs(tr).max(axis=1)
    assert np.median(err) < 1e-11 and err.max() < 1e-9


def test_inverse_dynamics_signs():
    """At rest without foot force the torques hold the leg against gravity (the reference's
    static torques); a massless leg maps the foot force by -J^-T Jf^T."""
    limb, plat, ip = LAYOUTS["default"]
    G = ref.Geometry.from_values(*LENGTHS.values(), limb, plat)
    M = rdyn.Masses.from_values(*(MASSES[k] for k in ("m1", "m2", "mp", "d1", "d2", "dp", "i1", "i2")), ip, MASSES["g"])
    lay = ckin.Layout(limb, plat)
    x = workspace.reachable(G, 20, seed=23, tilt=0.4)
    zero = np.zeros(3)
    fn = cdyn.inverse_dynamics_function(lay)
    geo = ckin.geometry_vector({**LENGTHS, **MASSES, "ip": ip})
    massless = ckin.geometry_vector({**LENGTHS, **{k: 0.0 for k in MASSES}, "ip": (0.0, 0.0, 0.0)})
    f = np.array([10.0, -20.0, 150.0])
    tmap = rdyn.static_foot_map(G, x)
    hold = rdyn.gravity_torques(G, M, x)
    for k in range(len(x)):
        tau = np.array(fn(geo, x[k], zero, zero, zero)).ravel()
        assert np.allclose(tau, hold[k], rtol=1e-8, atol=1e-12)
        tau = np.array(fn(massless, x[k], zero, zero, f)).ravel()
        assert np.allclose(tau, tmap[k] @ f, rtol=1e-8, atol=1e-10)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            out.add(node.module or "")
    return out


def test_baselines_are_independent_of_derive_and_generated():
    """The baselines import casadi and numpy (and each other), SymForce's script symforce
    and numpy: nothing of derive/, generated/ or SymPy."""
    base = {"__future__", "casadi", "numpy"}
    assert _imports(ROOT / "tests/reference/casadi_kinematics.py") <= base
    assert _imports(ROOT / "tests/reference/casadi_dynamics.py") <= base | {"tests.reference"}
    sf = _imports(ROOT / "tests/symforce_ik.py")
    assert all(m.split(".")[0] in {"__future__", "sys", "pathlib", "numpy", "symforce"} for m in sf), sf
