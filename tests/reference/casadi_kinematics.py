"""The kinematics of the 3-RRS leg written directly in CasADi: a user's CasADi.

This is the baseline that `make bench` compares pmleg's generated C with: what a
user who picks CasADi instead of pmleg would write, typed from the mathematics in
docs/conventions.md. It imports casadi and numpy only; nothing of derive/ or
generated/, no SymPy. Derivatives are CasADi's automatic differentiation of the
closed form; the forward kinematics is Newton on the loop equations, unrolled.

Runtime geometry is the 17-vector `geo` in the order of pmleg_geometry
(GEOMETRY_FIELDS); the structural angles (limb angles alpha_i, platform angles
beta_i) are baked in as numbers, as they are in pmleg's generated code.

The closed form (names of docs/conventions.md):

    psi_z    the constraints n_i . S_i = 0 are n_i . O7 + p (P_i cos psi_z + Q_i sin psi_z) = 0
             with P_i, Q_i the components of Rxy^T n_i along c_i and along z x c_i
             (Rxy = Rx(psi_x) Ry(psi_y)); the null vector w of the n_i
             (w_i = sin(alpha_k - alpha_j), i j k cyclic, sum w_i n_i = 0) removes O7:
             P cos psi_z + Q sin psi_z = 0 with P = sum w_i P_i, Q = sum w_i Q_i, so
             (cos psi_z, sin psi_z) = sigma (Q, -P) / |(P, Q)|, sigma = sign of Q untilted
             (the root continuous with the untilted platform, as tests/reference/kinematics.py)
    O7x, O7y the three (consistent) equations n_i . O7 = -p n_i . R c_i, by the layout's
             constant pseudo-inverse
    theta_i  atan2(B_i, A_i) + atan2(sqrt(Delta_i), -C_i)      (elbow-out), in (-pi, pi]
    phi_i    atan2(-z_i - l1 sin theta_i, r_i - l1 cos theta_i) (the limb closure)
"""

from __future__ import annotations

import casadi as ca
import numpy as np

GEOMETRY_FIELDS = ("b", "p", "l1", "l2", "leg", "m1", "m2", "mp", "d1", "d2", "dp",
                   "i1", "i2", "ip_xx", "ip_yy", "ip_zz", "g")
DEFAULT_ANGLES_DEG = (0.0, 120.0, 240.0)
FK_UNROLL = 4          # Newton steps of fk (warm-started one control tick away: 3-4 suffice)
OPTS = {"cse": True}   # CasADi's common-subexpression elimination: the strongest plain setting


def geometry_vector(params: dict) -> np.ndarray:
    """The 17 runtime values in struct order from a dict with the keys of the
    geometry file (ip as ip_xx, ip_yy, ip_zz or as the list ip)."""
    p = dict(params)
    if "ip" in p:
        p["ip_xx"], p["ip_yy"], p["ip_zz"] = p.pop("ip")
    return np.array([float(p[k]) for k in GEOMETRY_FIELDS])


class Layout:
    """The structural angles: limb angles alpha_i, platform angles beta_i (degrees in)."""

    def __init__(self, limb_angles_deg=DEFAULT_ANGLES_DEG, platform_angles_deg=DEFAULT_ANGLES_DEG):
        self.alpha = np.deg2rad(np.asarray(limb_angles_deg, dtype=float).reshape(3))
        self.beta = np.deg2rad(np.asarray(platform_angles_deg, dtype=float).reshape(3))
        a, b = self.alpha, self.beta
        self.e = np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)       # rows e_i
        self.n = np.stack([-np.sin(a), np.cos(a), np.zeros(3)], axis=1)      # rows n_i
        self.c = np.stack([np.cos(b), np.sin(b), np.zeros(3)], axis=1)       # rows c_i
        self.w = np.array([np.sin(a[2] - a[1]), np.sin(a[0] - a[2]), np.sin(a[1] - a[0])])
        q0 = float(np.sum(self.w * np.cos(a - b)))                          # Q untilted
        if q0 == 0.0:
            raise ValueError("degenerate layout: Q(psi_x = psi_y = 0) = 0")
        self.sigma = 1.0 if q0 > 0 else -1.0
        self.pinv = np.linalg.pinv(self.n[:, :2])                           # (2, 3)


def _rx(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.blockcat([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.blockcat([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def geometry_symbols(geo):
    """dict name -> SX entry of the geometry vector."""
    return {k: geo[i] for i, k in enumerate(GEOMETRY_FIELDS)}


def platform(lay: Layout, geo, x):
    """(O7 (3x1), R (3x3), cos psi_z, sin psi_z) as SX expressions of x = (z, psi_x, psi_y)."""
    g = geometry_symbols(geo)
    rxy = ca.mtimes(_rx(x[1]), _ry(x[2]))
    P, Q, Pn, Qn = 0, 0, [], []
    for i in range(3):
        a = ca.mtimes(rxy.T, ca.DM(lay.n[i]))                 # Rxy^T n_i
        cb, sb = lay.c[i, 0], lay.c[i, 1]
        Pn.append(a[0] * cb + a[1] * sb)
        Qn.append(-a[0] * sb + a[1] * cb)
        P, Q = P + lay.w[i] * Pn[i], Q + lay.w[i] * Qn[i]
    h = ca.sqrt(P * P + Q * Q)
    cz, sz = lay.sigma * Q / h, -lay.sigma * P / h
    rz = ca.blockcat([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    R = ca.mtimes(rxy, rz)
    rhs = ca.vertcat(*[-g["p"] * (Pn[i] * cz + Qn[i] * sz) for i in range(3)])   # -p n_i . R c_i
    oxy = ca.mtimes(ca.DM(lay.pinv), rhs)
    O7 = ca.vertcat(oxy[0], oxy[1], x[0])
    return O7, R, cz, sz


def limb_terms(lay: Layout, geo, x):
    """r_i, z_i (S_i in its limb plane relative to O_0i) and A_i, B_i, C_i, Delta_i, each 3x1 SX."""
    g = geometry_symbols(geo)
    O7, R, _, _ = platform(lay, geo, x)
    r, zi = [], []
    for i in range(3):
        S = O7 + g["p"] * ca.mtimes(R, ca.DM(lay.c[i]))
        r.append(ca.dot(ca.DM(lay.e[i]), S) - g["b"])
        zi.append(S[2])
    r, zi = ca.vertcat(*r), ca.vertcat(*zi)
    A = -2 * g["l1"] * r
    B = 2 * g["l1"] * zi
    C = r * r + zi * zi + g["l1"] ** 2 - g["l2"] ** 2
    return r, zi, A, B, C, A * A + B * B - C * C


def angles(lay: Layout, geo, x):
    """(theta, phi) 3x1 SX, elbow-out. theta is not wrapped here (it lies in
    (-pi, 2 pi]; in (-pi, pi) whenever S_i is below the base plane), so that its
    derivatives are those of one smooth expression; ik() wraps it."""
    g = geometry_symbols(geo)
    r, zi, A, B, C, D = limb_terms(lay, geo, x)
    theta = ca.atan2(B, A) + ca.atan2(ca.sqrt(D), -C)
    phi = ca.atan2(-zi - g["l1"] * ca.sin(theta), r - g["l1"] * ca.cos(theta))
    return theta, phi


def wrap(theta):
    """(-pi, 2 pi] -> (-pi, pi]."""
    return ca.if_else(theta > np.pi, theta - 2 * np.pi, theta)


def foot(lay: Layout, geo, x):
    """F = O7 + R (0, 0, -leg)."""
    g = geometry_symbols(geo)
    O7, R, _, _ = platform(lay, geo, x)
    return O7 - g["leg"] * R[:, 2]


def _row_major(M):
    """A 3x3 SX as a 9-vector, row after row (pmleg's layout)."""
    return ca.reshape(M.T, 9, 1)


# --------------------------------------------------------------------------
# the functions that the bench generates C for

def ik_function(lay: Layout, name: str = "ik") -> ca.Function:
    """(geo, x) -> (theta, phi), as pmleg_ik with phi."""
    geo, x = ca.SX.sym("geo", 17), ca.SX.sym("x", 3)
    theta, phi = angles(lay, geo, x)
    return ca.Function(name, [geo, x], [wrap(theta), phi], ["geo", "x"], ["theta", "phi"], OPTS)


def jacobian_function(lay: Layout, name: str = "jacobian") -> ca.Function:
    """(geo, x) -> J = dtheta/dx by AD, row-major 9-vector as pmleg_jacobian."""
    geo, x = ca.SX.sym("geo", 17), ca.SX.sym("x", 3)
    theta, _ = angles(lay, geo, x)
    return ca.Function(name, [geo, x], [_row_major(ca.jacobian(theta, x))], ["geo", "x"], ["J"], OPTS)


def joint_rates_function(lay: Layout, name: str = "joint_rates") -> ca.Function:
    """(geo, x, xd, xdd) -> (thetad, thetadd) by AD: thetad = J xd,
    thetadd = d/dt thetad = (d thetad/dx) xd + J xdd (forward-mode directional
    derivatives, CasADi's jtimes)."""
    geo, x = ca.SX.sym("geo", 17), ca.SX.sym("x", 3)
    xd, xdd = ca.SX.sym("xd", 3), ca.SX.sym("xdd", 3)
    theta, _ = angles(lay, geo, x)
    thetad = ca.jtimes(theta, x, xd)
    thetadd = ca.jtimes(thetad, x, xd) + ca.jtimes(theta, x, xdd)
    return ca.Function(name, [geo, x, xd, xdd], [thetad, thetadd], ["geo", "x", "xd", "xdd"],
                       ["thetad", "thetadd"], OPTS)


def loop_equations(lay: Layout, geo, x, theta):
    """f_i = A_i cos theta_i + B_i sin theta_i + C_i (3x1 SX)."""
    _, _, A, B, C, _ = limb_terms(lay, geo, x)
    return A * ca.cos(theta) + B * ca.sin(theta) + C


def fk_function(lay: Layout, name: str = "fk", steps: int = FK_UNROLL) -> ca.Function:
    """(geo, theta, x0) -> x: `steps` Newton steps x <- x - (df/dx)^-1 f on the loop
    equations from the guess x0, df/dx by AD, unrolled (CasADi generates no code for
    its rootfinder)."""
    geo, theta, x0 = ca.SX.sym("geo", 17), ca.SX.sym("theta", 3), ca.SX.sym("x0", 3)
    x = ca.SX.sym("x", 3)
    f = loop_equations(lay, geo, x, theta)
    step = ca.Function("step", [geo, x, theta], [ca.solve(ca.jacobian(f, x), f)])
    xk = x0
    for _ in range(steps):
        xk = xk - step(geo, xk, theta)
    return ca.Function(name, [geo, theta, x0], [xk], ["geo", "theta", "x0"], ["x"], OPTS)


def pose_function(lay: Layout, name: str = "platform") -> ca.Function:
    """(geo, x) -> pose (O7x, O7y, O7z, psi_x, psi_y, psi_z) and foot F."""
    geo, x = ca.SX.sym("geo", 17), ca.SX.sym("x", 3)
    O7, _, cz, sz = platform(lay, geo, x)
    pose = ca.vertcat(O7, x[1], x[2], ca.atan2(sz, cz))
    return ca.Function(name, [geo, x], [pose, foot(lay, geo, x)], ["geo", "x"], ["pose", "foot"], OPTS)
