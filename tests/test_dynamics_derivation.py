"""Symbolic checks of the dynamics derivation: the platform's rotational energy,
against the report's form."""

import numpy as np
import pytest
import sympy as sp

from derive import dynamics as dyn
from derive import kinematics as kin


def rotational_energies(I, psi, rates):
    """(pmleg: 1/2 w_b^T I w_b, report: 1/2 w_s^T I w_s with w_s = J_t,omega tdot)."""
    wb = dyn.body_angular_velocity()
    ws = dyn.spatial_angular_velocity()
    vals = dict(zip(dyn.PS, psi)) | dict(zip(dyn.QD[9:], rates))
    wb = np.array(wb.subs(vals).evalf(), dtype=float).ravel()
    ws = np.array(ws.subs(vals).evalf(), dtype=float).ravel()
    return 0.5 * wb @ I @ wb, 0.5 * ws @ I @ ws


def test_spatial_angular_velocity_is_the_reports_J_t_omega():
    """w_s = R w_b equals the report's printed J_t,omega tdot (rows: [0 0 0 1 0 s_y],
    [0 0 0 0 c_x -s_x c_y], [0 0 0 0 s_x c_x c_y])."""
    px, py = dyn.PS[0], dyn.PS[1]
    printed = sp.Matrix([[1, 0, sp.sin(py)], [0, sp.cos(px), -sp.sin(px) * sp.cos(py)],
                         [0, sp.sin(px), sp.cos(px) * sp.cos(py)]]) * sp.Matrix(dyn.QD[9:])
    assert sp.simplify(dyn.spatial_angular_velocity() - printed) == sp.zeros(3, 1)


def psi_z_at_zero_tilt(limb, plat):
    k = kin.Kinematics(kin.Layout(limb, plat))
    prog, out = k.platform_program()
    return float(prog.expand(out[5]).subs({kin.psi_x: 0, kin.psi_y: 0}))


ISO = np.diag([2e-3, 2e-3, 2e-3])
AXI = np.diag([2.2e-3, 2.2e-3, 3e-4])            # the default: symmetric about w
PRIN = np.diag([2.6e-3, 1.8e-3, 3e-4])           # principal, not axisymmetric
GEN = np.array([[2.2e-3, 4e-4, -2e-4], [4e-4, 1.9e-3, 1e-4], [-2e-4, 1e-4, 5e-4]])   # products of inertia
DEFAULT = ((0.0, 120.0, 240.0), (0.0, 120.0, 240.0))
TWISTED = ((0.0, 120.0, 240.0), (20.0, 140.0, 260.0))       # platform joints rotated: psi_z != 0 untilted


@pytest.mark.parametrize("I, layout, tilted, same", [
    (ISO, DEFAULT, True, True), (ISO, TWISTED, True, True),          # isotropic: always
    (AXI, DEFAULT, False, True), (AXI, TWISTED, False, True),        # R = Rz(psi_z) commutes with diag(a, a, c)
    (AXI, DEFAULT, True, False),
    (PRIN, DEFAULT, False, True), (PRIN, TWISTED, False, False),     # R = I only for the default layout
    (GEN, DEFAULT, False, True), (GEN, TWISTED, False, False), (GEN, DEFAULT, True, False),
])
def test_report_rotational_energy(I, layout, tilted, same):
    """The report pairs the spatial angular velocity with a constant I_P:
    w_s^T I w_s = w_b^T (R^T I R) w_b, equal to the true w_b^T I w_b for every rate
    exactly when R^T I R = I: always for an isotropic body; for a body symmetric
    about w whenever R is a rotation about z (untilted platform, any layout); for
    any other inertia only where R = identity (untilted, and psi_z = 0, which needs
    the default layout)."""
    psz = psi_z_at_zero_tilt(*layout)
    rng = np.random.default_rng(71)
    worst = 0.0
    for _ in range(20):
        if tilted:
            px, py = rng.uniform(-0.5, 0.5, 2)
            k = kin.Kinematics(kin.Layout(*layout))
            prog, out = k.platform_program()
            pz = float(prog.expand(out[5]).subs({kin.psi_x: px, kin.psi_y: py}))
        else:
            px, py, pz = 0.0, 0.0, psz
        ours, report = rotational_energies(I, (px, py, pz), rng.normal(size=3))
        worst = max(worst, abs(ours - report) / abs(ours))
    if same:
        assert worst < 1e-12
    else:
        assert worst > 1e-3


@pytest.mark.parametrize("layout", [DEFAULT, TWISTED])
def test_newton_euler_form_is_lagrange(layout):
    """The projected Newton-Euler form the code evaluates (newton_euler_terms) is
    the same L_n as d/dt dL/dqdot_n - dL/dq_n (lagrange_terms), at random
    coordinates, rates, accelerations and inertias (relative 1e-12)."""
    k = kin.Kinematics(kin.Layout(*layout))
    ne = dyn.newton_euler_terms(k)
    lg = dyn.lagrange_terms(dyn.energies(k))
    syms = sorted(set().union(*[e.free_symbols for e in ne + lg]), key=lambda s: s.name)
    f_ne, f_lg = sp.lambdify(syms, ne), sp.lambdify(syms, lg)
    rng = np.random.default_rng(73)
    for _ in range(20):
        v = rng.normal(size=len(syms))
        a, b = np.array(f_ne(*v)), np.array(f_lg(*v))
        assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()
    # and the check can fail: without the platform's moment I alpha + w x I w
    wrong = dyn.newton_euler_terms(k, name=lambda label, e: 0 * e if label.startswith("M_b") else e)
    v = rng.normal(size=len(syms))
    assert np.abs(np.array(sp.lambdify(syms, wrong)(*v)) - np.array(f_lg(*v))).max() > 1e-6


def test_limb_terms_use_the_angle_between_the_links():
    """In the program the code is emitted from, the limbs' Lagrange terms, gt_i and
    gw_i read cos(theta_i - phi_i) as the step cd_i and sin(theta_i - phi_i) through
    E_i, not as products of the links' cosines and sines (the rewrite matched)."""
    k = kin.Kinematics(kin.Layout((0.0, 120.0, 240.0), (0.0, 120.0, 240.0)))
    prog, out = dyn.dynamics_program(k)
    for i in range(3):
        ct, st, cp, sp_, cd, E = (prog.step(f"{n}_{i + 1}") for n in ("ct", "st", "cp", "sp", "cd", "E"))
        for e in (prog.values[out["L"][i]], prog.values[out["L"][3 + i]], out["gt"][i], out["gw"][i]):
            e = prog.values.get(e, e)
            assert {cd, E} & e.free_symbols
            products = [m for m in sp.preorder_traversal(e) if m.is_Mul and
                        ({ct, cp} <= m.free_symbols or {st, sp_} <= m.free_symbols)]
            assert not products, (i, products)
