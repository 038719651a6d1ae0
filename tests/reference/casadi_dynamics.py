"""The inverse dynamics of the 3-RRS leg written directly in CasADi: a user's CasADi.

The baseline that `make bench` compares `pmleg_inverse_dynamics` (and
`pmleg_forward_dynamics`) with: Lagrange's
equations in the reduced (task) coordinates x = (z, psi_x, psi_y), every
derivative by CasADi's automatic differentiation of the closed-form kinematics of
tests/reference/casadi_kinematics.py. Imports casadi and numpy only (and that
sibling module); nothing of derive/ or generated/, no SymPy. Typed from
docs/conventions.md and docs/dynamics.md (bodies, signs), not from pmleg's code.

    bodies       lower link i: m1, COM O_0i + d1 u(theta_i), i1 about the joint axis
                 upper link i: m2, COM O_0i + l1 u(theta_i) + d2 u(phi_i), i2
                 platform body: mp, COM O7 + dp R (0, 0, 1), diag(ip) in body axes
                 u(a)_i = cos a e_i - sin a z
    velocities   v = (d position / dx) xd, thetad = J xd, phid = (dphi/dx) xd,
                 platform w_b = vee(R^T Rdot), Rdot = (dR/dx) xd           (all by AD)
    Lagrangian   L = T - V, T = 1/2 sum m v.v + 1/2 sum (i1 thetad_i^2 + i2 phid_i^2)
                 + 1/2 w_b . diag(ip) w_b,  V = g sum m z_COM
    equations    d/dt(dL/dxd) - dL/dx = J^T tau + Jf^T f
                 d/dt(dL/dxd) = (d2L/dxd dx) xd + (d2L/dxd2) xdd   (AD, forward mode)
                 J = dtheta/dx, Jf = dF/dx (AD), F = O7 + R (0, 0, -leg)
    torques      tau = J^-T (d/dt(dL/dxd) - dL/dx - Jf^T f)                 (ca.solve)

f is the force that the environment exerts on the foot centre (base frame);
tau_i is positive in the sense of increasing theta_i, as pmleg_inverse_dynamics.
"""

from __future__ import annotations

import casadi as ca

from tests.reference import casadi_kinematics as ck


def _vee(S):
    """vee of a (skew-symmetric) 3x3: (S32, S13, S21)."""
    return ca.vertcat(S[2, 1], S[0, 2], S[1, 0])


def lagrangian(lay: ck.Layout, geo, x, xd):
    """(L, T, V) as SX expressions of x and xd."""
    g = ck.geometry_symbols(geo)
    O7, R, _, _ = ck.platform(lay, geo, x)
    theta, phi = ck.angles(lay, geo, x)
    zhat = ca.DM([0, 0, 1])

    def u(a, i):
        return ca.cos(a[i]) * ca.DM(lay.e[i]) - ca.sin(a[i]) * zhat

    lower = [g["b"] * ca.DM(lay.e[i]) + g["d1"] * u(theta, i) for i in range(3)]
    upper = [g["b"] * ca.DM(lay.e[i]) + g["l1"] * u(theta, i) + g["d2"] * u(phi, i) for i in range(3)]
    plat = O7 + g["dp"] * R[:, 2]

    def vel(pos):
        return ca.mtimes(ca.jacobian(pos, x), xd)

    thetad, phid = vel(theta), vel(phi)
    Rdot = ca.reshape(vel(ca.reshape(R, 9, 1)), 3, 3)
    w = _vee(ca.mtimes(R.T, Rdot))
    ip = ca.vertcat(g["ip_xx"], g["ip_yy"], g["ip_zz"])

    T = 0
    for i in range(3):
        vl, vu = vel(lower[i]), vel(upper[i])
        T += 0.5 * g["m1"] * ca.dot(vl, vl) + 0.5 * g["m2"] * ca.dot(vu, vu)
        T += 0.5 * g["i1"] * thetad[i] ** 2 + 0.5 * g["i2"] * phid[i] ** 2
    vp = vel(plat)
    T += 0.5 * g["mp"] * ca.dot(vp, vp) + 0.5 * ca.dot(w, ip * w)
    V = g["g"] * (g["m1"] * sum(lower[i][2] for i in range(3))
                  + g["m2"] * sum(upper[i][2] for i in range(3)) + g["mp"] * plat[2])
    return T - V, T, V


def inverse_dynamics_expr(lay: ck.Layout, geo, x, xd, xdd, f):
    """tau (3x1 SX)."""
    L, _, _ = lagrangian(lay, geo, x, xd)
    dL_dxd = ca.gradient(L, xd)
    # (d2L/dxd dx) xd + (d2L/dxd2) xdd as forward-mode directional derivatives: the
    # cheapest of the forms tried (jacobian(...) @ xd: 12,105 SX instructions, these 9,470)
    ddt = ca.jtimes(dL_dxd, x, xd) + ca.jtimes(dL_dxd, xd, xdd)
    dL_dx = ca.gradient(L, x)
    theta, _ = ck.angles(lay, geo, x)
    J = ca.jacobian(theta, x)
    Jf = ca.jacobian(ck.foot(lay, geo, x), x)
    return ca.solve(J.T, ddt - dL_dx - ca.mtimes(Jf.T, f))


def inverse_dynamics_function(lay: ck.Layout, name: str = "inverse_dynamics") -> ca.Function:
    """(geo, x, xd, xdd, f_foot) -> tau, as pmleg_inverse_dynamics."""
    geo, x = ca.SX.sym("geo", 17), ca.SX.sym("x", 3)
    xd, xdd, f = ca.SX.sym("xd", 3), ca.SX.sym("xdd", 3), ca.SX.sym("f", 3)
    tau = inverse_dynamics_expr(lay, geo, x, xd, xdd, f)
    return ca.Function(name, [geo, x, xd, xdd, f], [tau], ["geo", "x", "xd", "xdd", "f_foot"], ["tau"],
                       ck.OPTS)


def forward_dynamics_expr(lay: ck.Layout, geo, x, xd, tau, f):
    """xdd (3x1 SX): the same equations solved for the acceleration,
    (d2L/dxd2) xdd = J^T tau + Jf^T f - (d2L/dxd dx) xd + dL/dx      (ca.solve)."""
    L, _, _ = lagrangian(lay, geo, x, xd)
    dL_dxd = ca.gradient(L, xd)
    M = ca.jacobian(dL_dxd, xd)
    theta, _ = ck.angles(lay, geo, x)
    J = ca.jacobian(theta, x)
    Jf = ca.jacobian(ck.foot(lay, geo, x), x)
    rhs = ca.mtimes(J.T, tau) + ca.mtimes(Jf.T, f) - ca.jtimes(dL_dxd, x, xd) + ca.gradient(L, x)
    return ca.solve(M, rhs)


def forward_dynamics_function(lay: ck.Layout, name: str = "forward_dynamics") -> ca.Function:
    """(geo, x, xd, tau, f_foot) -> xdd, as pmleg_forward_dynamics."""
    geo, x = ca.SX.sym("geo", 17), ca.SX.sym("x", 3)
    xd, tau, f = ca.SX.sym("xd", 3), ca.SX.sym("tau", 3), ca.SX.sym("f", 3)
    xdd = forward_dynamics_expr(lay, geo, x, xd, tau, f)
    return ca.Function(name, [geo, x, xd, tau, f], [xdd], ["geo", "x", "xd", "tau", "f_foot"], ["xdd"], ck.OPTS)


def energy_function(lay: ck.Layout, name: str = "energy") -> ca.Function:
    """(geo, x, xd) -> (T, V)."""
    geo, x, xd = ca.SX.sym("geo", 17), ca.SX.sym("x", 3), ca.SX.sym("xd", 3)
    _, T, V = lagrangian(lay, geo, x, xd)
    return ca.Function(name, [geo, x, xd], [T, V], ["geo", "x", "xd"], ["T", "V"], ck.OPTS)
