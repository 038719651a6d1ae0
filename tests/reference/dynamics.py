"""Hand-written numpy reference for the inverse dynamics of the 3-RRS leg.

Independent of derive/ and generated/ (no SymPy, no CasADi): the only input is
the kinematics reference tests/reference/kinematics.py (platform(), ik(),
rotation()), differentiated NUMERICALLY.  The method is Kane's method /
virtual power in the reduced (task) coordinates x = (z, psi_x, psi_y); no
Lagrange multipliers and no symbolic mass matrix.

Model (docs/conventions.md frames; base z up, gravity g along -z)
-----------------------------------------------------------------
    u(a)_i = cos a e_i - sin a z                         in-plane unit vector
    lower link i : mass m1, COM  O_0i + d1 u(theta_i),  inertia i1 (joint axis)
    upper link i : mass m2, COM  O_ij + d2 u(phi_i),    inertia i2 (joint axis)
                   O_ij = O_0i + l1 u(theta_i)
    platform     : mass mp, COM  O7 + R (0, 0, dp),
                   inertia diag(ip) about its COM in body axes (columns of R),
                   body angular velocity [w_b]x = R^T Rdot
    potential    : V = g sum m z_COM
    externals    : tau_i about joint i (positive increasing theta_i),
                   f = force of the environment on the foot F = O7 + R(0,0,-leg)
    power        : tau . thetadot + f . Fdot = d/dt (T + V)

Generalised inertia + gravity force on x (Kane)
    Q_x = sum_bodies  (dG/dx)^T m (a_G + g z_hat)
        + sum_i i1 thetaddot_i dtheta_i/dx + i2 phiddot_i dphi_i/dx
        + W^T (I alpha_b + w_b x I w_b),        W = d w_b / d xdot
and by virtual power J^T tau + Jf^T f = Q_x  (J = dtheta/dx, Jf = dF/dx):
    tau = J^-T (Q_x - Jf^T f).

Numerics -- this reference DIFFERENTIATES NUMERICALLY
------------------------------------------------------
All kinematics are evaluated in numpy longdouble (x87 80-bit, eps 1.1e-19 on
x86-64 Linux).  Per point a "configuration vector" q(x) (39 entries: the 7 COM
positions, theta, phi, R, F) is differentiated by central finite differences
with Richardson extrapolation (steps h, h/2, ..., h/2^L, even-power error
series):

    dq/dx        spatial Jacobian, step H_X in the leg's units (1e-5 rad in the
                 tilts, 1e-5 (l1 + l2) in z; L = 2; 1e-4 is too coarse near the
                 ends of the stroke, where errors reach 1e-5)
    d2q/dt2      along x(t) = x + xd t + xdd t^2/2, step H_T in the leg's time
                 unit sqrt((l1 + l2) / g) (1.5e-3 of it, divided by the speed of
                 the motion in the leg's units, see _temporal; L = 3); gives a_G,
                 thetaddot, phiddot and Rddot.
    The steps are in the leg's own units, so that a leg scaled by s (masses by
    s^3, inertias by s^5) is differentiated exactly as the unscaled one.
    Both steps shrink per point near the type-1 boundary (_scale): there the IK
    goes like the square root of the distance d, its k-th derivative like
    d^(1/2 - k), and a fixed step loses accuracy (1e-6 relative on the torques at
    sin^2(delta) ~ 1e-3 with the fixed steps, 1e-10 with the scaled ones).
    W[:, k]      = vee(R^T dR/dx_k),  w_b = W xd,
    alpha_b      = vee(skew part of R^T Rddot)   ([alpha] = R^T Rdd + [w]^2).

Expected accuracy: about 1e-12 relative on the torques (max over a torque
row, relative to that row's largest entry) for points well inside the
workspace.  Measured on 1000 random points (z in [-0.33, -0.18], |psi| < 0.4,
|xd| < 1, |xdd| < 5, |f| ~ 20-50 N): runs with other steps / levels agree to
2e-13; the power balance tau.thetadot + f.Fdot = dE/dt (energy() differenced
in time) holds to ~1e-13 relative (worst 3e-12); the full torque vector agrees
with Lagrange's equations built from energy() (mass matrix by polarisation) to
5e-12.  The limiting term is the longdouble round-off of the second time
difference (~eps |q| / h^2, amplified by the tableau); truncation is below it.
The smaller steps h_x = 1e-6, h_t = 1e-5..2e-5 with one Richardson level are
round-off limited at ~1e-10 (4e-11 worst for 2e-5).  Close to a type-1
singularity (Delta_i -> 0) the derivatives of ik() blow up and the accuracy
degrades accordingly.  Where longdouble is plain float64 (Windows, some ARM)
expect ~3e-10 (measured by forcing float64).

Unreachable points give NaN rows.  Outputs are float64.
"""

from __future__ import annotations

import numpy as np

from tests.reference import kinematics as kin

LD = np.longdouble

# Finite-difference settings (see the module docstring), in the leg's units.
H_X, LEVELS_X = 1e-5, 2          # spatial partials dq/dx [rad, l1 + l2] (1e-4 loses ~1e-5 near the stroke ends)
H_T, LEVELS_T = 1.5e-3, 3        # second time derivative along x(t) [sqrt((l1 + l2) / g)], scaled for fast motion
STANDARD_GRAVITY = 9.80665       # the time unit of a leg without gravity is that of the leg under it
SCALE_AT, SCALE_MIN = 0.01, 1e-3  # steps shrink near the type-1 boundary (_scale)

# Layout of the configuration vector q (39 entries).
_LOW = slice(0, 9)               # lower-link COMs, limb-major (i, xyz)
_UPP = slice(9, 18)              # upper-link COMs
_PLT = slice(18, 21)             # platform COM
_TH = slice(21, 24)              # theta
_PH = slice(24, 27)              # phi
_ROT = slice(27, 36)             # R, row-major
_FT = slice(36, 39)              # foot centre F
_ANGLES = slice(21, 27)          # columns that are angles (unwrapped in differences)
_NQ = 39


class Masses:
    """Inertial parameters of one leg (kg, m, kg m^2, m/s^2).

    m1, d1, i1: lower link mass, COM distance from O_0i, inertia about its COM
                about the joint axis;
    m2, d2, i2: the same for the upper link (d2 from the elbow O_ij);
    mp, dp, ip: platform mass, COM offset along the body w axis from O7,
                principal inertia (ip_xx, ip_yy, ip_zz) in body axes;
    g:          gravity (acts along -z).
    """

    def __init__(self, m1, m2, mp, d1, d2, dp, i1, i2, ip, g=9.81):
        self.m1 = float(m1)
        self.m2 = float(m2)
        self.mp = float(mp)
        self.d1 = float(d1)
        self.d2 = float(d2)
        self.dp = float(dp)
        self.i1 = float(i1)
        self.i2 = float(i2)
        self.ip = np.asarray(ip, dtype=float).reshape(3)
        self.g = float(g)

    @classmethod
    def from_values(cls, m1, m2, mp, d1, d2, dp, i1, i2, ip, g=9.81):
        return cls(m1, m2, mp, d1, d2, dp, i1, i2, ip, g)

    def __repr__(self):
        return (f"Masses(m1={self.m1}, m2={self.m2}, mp={self.mp}, d1={self.d1}, "
                f"d2={self.d2}, dp={self.dp}, i1={self.i1}, i2={self.i2}, "
                f"ip={self.ip.tolist()}, g={self.g})")


# --------------------------------------------------------------------------
# configuration vector

def _rows_ld(a):
    """(3,) or (N, 3) -> longdouble (N, 3)."""
    a = np.asarray(a, dtype=LD)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"expected shape (3,) or (N, 3), got {a.shape}")
    return a


def _config(G, M, X):
    """q(X), shape (K, 39), longdouble, for task points X (K, 3) longdouble."""
    theta, phi, _ = kin.ik(G, X)
    pose = kin.platform(G, X)
    O7 = pose[:, 0:3]
    R = kin.rotation(pose[:, 3], pose[:, 4], pose[:, 5])            # (K, 3, 3)
    e = G.e.astype(LD)                                              # (3 limbs, 3)
    zhat = np.array([0.0, 0.0, 1.0], dtype=LD)

    def u(a):                                                       # (K, 3, 3)
        return np.cos(a)[:, :, None] * e[None] - np.sin(a)[:, :, None] * zhat

    O0 = G.b * e[None]                                              # (1, 3, 3)
    lower = O0 + M.d1 * u(theta)
    upper = O0 + G.l1 * u(theta) + M.d2 * u(phi)
    plat = O7 + M.dp * R[:, :, 2]
    F = O7 - G.leg * R[:, :, 2]
    K = X.shape[0]
    return np.concatenate([lower.reshape(K, 9), upper.reshape(K, 9), plat,
                           theta, phi, R.reshape(K, 9), F], axis=1)


def _delta(a, b):
    """a - b for q rows, angle columns wrapped to (-pi, pi]."""
    d = a - b
    d[..., _ANGLES] = kin._wrap(d[..., _ANGLES])
    return d


def _richardson(D):
    """D: list over levels j of estimates at step h/2^j (error in h^2, h^4, ...).
    Returns the extrapolated estimate."""
    T = list(D)
    for m in range(1, len(T)):
        c = 4.0 ** m - 1.0
        T = [T[j] + (T[j] - T[j - 1]) / c for j in range(1, len(T))]
    return T[0]


def _eval_stencil(G, M, Xs):
    """q at stencil points Xs (N, S, 3) -> (N, S, 39)."""
    N, S, _ = Xs.shape
    return _config(G, M, Xs.reshape(N * S, 3)).reshape(N, S, _NQ)


def _scale(G, x):
    """Per point, the factor on the difference steps: 1 in the middle of the
    workspace, falling linearly with the distance to the type-1 boundary (where the
    IK behaves like the square root of that distance and its higher derivatives
    grow without bound) once sin^2(delta_i) = Delta_i / (A_i^2 + B_i^2) < SCALE_AT."""
    A, B, C, D = kin.limb_terms(G, np.asarray(x, dtype=float))
    s2 = np.min(D / (A * A + B * B), axis=1)
    return np.clip(s2 / SCALE_AT, SCALE_MIN, 1.0)


def _units(G, M):
    """The leg's units: of the task coordinates (l1 + l2 for z, 1 for the tilts) and
    of time, sqrt((l1 + l2) / g) (standard gravity for a leg without gravity)."""
    span = G.l1 + G.l2
    g = M.g if M.g > 0 else STANDARD_GRAVITY
    return np.array([span, 1.0, 1.0]), np.sqrt(span / g)


def _spatial(G, M, x, h=H_X, levels=LEVELS_X):
    """(q (N, 39), dq/dx (N, 39, 3)) by central differences + Richardson, the base
    step h in the units of each coordinate, scaled per point (_scale)."""
    N = x.shape[0]
    unit = _units(G, M)[0].astype(LD)
    base = LD(h) * _scale(G, x).astype(LD)                         # (N,)
    steps = [base / LD(2.0) ** j for j in range(levels + 1)]
    offs = [np.zeros((N, 3), dtype=LD)]
    for s in steps:
        for k in range(3):
            for sgn in (1, -1):
                d = np.zeros((N, 3), dtype=LD)
                d[:, k] = sgn * s * unit[k]
                offs.append(d)
    Xs = x[:, None, :] + np.stack(offs, axis=1)
    q = _eval_stencil(G, M, Xs)
    q0 = q[:, 0]
    Jq = np.empty((N, _NQ, 3), dtype=LD)
    for k in range(3):
        D = []
        for j, s in enumerate(steps):
            ip = 1 + 6 * j + 2 * k
            hp = Xs[:, ip, k] - x[:, k]                   # actual (rounded) steps
            hm = x[:, k] - Xs[:, ip + 1, k]
            D.append((_delta(q[:, ip], q0) - _delta(q[:, ip + 1], q0))
                     / (hp + hm)[:, None])
        Jq[:, :, k] = _richardson(D)
    return q0, Jq


def _temporal(G, M, x, xd, xdd, h=H_T, levels=LEVELS_T):
    """(q, dq/dt, d2q/dt2), each (N, 39), along x(t) = x + xd t + xdd t^2/2.

    The time step is per point: h time units divided by max(1, 4 max|xd|,
    sqrt(max|xdd|)), xd and xdd in the leg's units, so that one step moves the
    configuration by at most about h/4 (in units of l1 + l2 and radians) however
    fast the motion; a fixed step would sample fast motions far from t = 0, where
    the kinematics near the stroke ends curve strongly."""
    unit, T = _units(G, M)
    speed = np.maximum(1.0, np.maximum(4.0 * np.abs(xd * (T / unit)).max(axis=1).astype(float),
                                       np.sqrt(np.abs(xdd * (T * T / unit)).max(axis=1).astype(float))))
    hs = LD(h * T) * (_scale(G, x) / speed).astype(LD)            # (N,)
    steps = [hs / LD(2.0) ** j for j in range(levels + 1)]
    ts = [np.zeros_like(hs)]
    for st in steps:
        ts += [st, -st]
    ts = np.stack(ts, axis=1)                                      # (N, S)
    Xs = (x[:, None, :] + xd[:, None, :] * ts[:, :, None]
          + 0.5 * xdd[:, None, :] * (ts * ts)[:, :, None])
    q = _eval_stencil(G, M, Xs)
    q0 = q[:, 0]
    D1, D2 = [], []
    for j, st in enumerate(steps):
        dp = _delta(q[:, 1 + 2 * j], q0)
        dm = _delta(q[:, 2 + 2 * j], q0)
        D1.append((dp - dm) / (2.0 * st)[:, None])
        D2.append((dp + dm) / (st * st)[:, None])
    return q0, _richardson(D1), _richardson(D2)


# --------------------------------------------------------------------------
# small linear algebra in longdouble

def _vee_skew(S):
    """vee of the skew-symmetric part of S (..., 3, 3) -> (..., 3)."""
    A = 0.5 * (S - np.swapaxes(S, -1, -2))
    return np.stack([A[..., 2, 1], A[..., 0, 2], A[..., 1, 0]], axis=-1)


def _solve_transpose(J, B):
    """Solve J^T X = B for X, J (N, 3, 3), B (N, 3) or (N, 3, m); longdouble
    (numpy.linalg does not take longdouble).  inv(A) has columns
    (a1 x a2, a2 x a0, a0 x a1) / det for A with rows a0, a1, a2."""
    A = np.swapaxes(J, 1, 2)
    a0, a1, a2 = A[:, 0], A[:, 1], A[:, 2]
    c0, c1, c2 = np.cross(a1, a2), np.cross(a2, a0), np.cross(a0, a1)
    det = np.einsum("na,na->n", a0, c0)
    inv = np.stack([c0, c1, c2], axis=2) / det[:, None, None]
    if B.ndim == 2:
        return np.einsum("nab,nb->na", inv, B)
    return np.einsum("nab,nbm->nam", inv, B)


def _broadcast(*arrs):
    arrs = [_rows_ld(a) for a in arrs]
    n = max(a.shape[0] for a in arrs)
    return [np.array(np.broadcast_to(a, (n, 3))) for a in arrs]


def _gravity_gen_force(M, Jq):
    """dV/dx = g sum m dz_G/dx, (N, 3)."""
    N = Jq.shape[0]
    dz_low = Jq[:, _LOW].reshape(N, 3, 3, 3)[:, :, 2, :].sum(axis=1)
    dz_upp = Jq[:, _UPP].reshape(N, 3, 3, 3)[:, :, 2, :].sum(axis=1)
    dz_plt = Jq[:, _PLT][:, 2, :]
    return M.g * (M.m1 * dz_low + M.m2 * dz_upp + M.mp * dz_plt)


# --------------------------------------------------------------------------
# public API

def generalized_force(G, M, x, xd, xdd):
    """Q_x (N, 3): generalised inertia + gravity force on the task coordinates,
    together with J = dtheta/dx and Jf = dF/dx (each (N, 3, 3)), longdouble."""
    x, xd, xdd = _broadcast(x, xd, xdd)
    N = x.shape[0]
    q0, Jq = _spatial(G, M, x)
    _, _, acc = _temporal(G, M, x, xd, xdd)
    gz = np.array([0.0, 0.0, M.g], dtype=LD)

    # Translational terms: (dG/dx)^T m (a_G + g z_hat), COMs as (N, body, 3).
    Jlow = Jq[:, _LOW].reshape(N, 3, 3, 3)
    Jupp = Jq[:, _UPP].reshape(N, 3, 3, 3)
    alow = acc[:, _LOW].reshape(N, 3, 3) + gz
    aupp = acc[:, _UPP].reshape(N, 3, 3) + gz
    aplt = acc[:, _PLT] + gz
    Q = (M.m1 * np.einsum("niak,nia->nk", Jlow, alow)
         + M.m2 * np.einsum("niak,nia->nk", Jupp, aupp)
         + M.mp * np.einsum("nak,na->nk", Jq[:, _PLT], aplt))

    # Link rotations about fixed-direction axes.
    Q += M.i1 * np.einsum("nik,ni->nk", Jq[:, _TH], acc[:, _TH])
    Q += M.i2 * np.einsum("nik,ni->nk", Jq[:, _PH], acc[:, _PH])

    # Platform rotation (body frame).
    R = q0[:, _ROT].reshape(N, 3, 3)
    dR = Jq[:, _ROT].reshape(N, 3, 3, 3)                            # (N, a, b, k)
    W = np.stack([_vee_skew(np.einsum("nba,nbc->nac", R, dR[..., k]))
                  for k in range(3)], axis=2)                       # (N, 3, 3)
    w = np.einsum("nak,nk->na", W, xd)
    Rdd = acc[:, _ROT].reshape(N, 3, 3)
    alpha = _vee_skew(np.einsum("nba,nbc->nac", R, Rdd))
    Ip = M.ip.astype(LD)
    moment = Ip * alpha + np.cross(w, Ip * w)
    Q += np.einsum("nak,na->nk", W, moment)

    return Q, Jq[:, _TH], Jq[:, _FT]


def inverse_dynamics(G, M, x, xd, xdd, f):
    """Actuator torques tau (N, 3) for task motion (x, xd, xdd) and foot force f
    (force of the environment on the foot):  tau = J^-T (Q_x - Jf^T f)."""
    x, xd, xdd, f = _broadcast(x, xd, xdd, f)
    Q, J, Jf = generalized_force(G, M, x, xd, xdd)
    rhs = Q - np.einsum("nak,na->nk", Jf, f)
    return _solve_transpose(J, rhs).astype(float)


def gravity_torques(G, M, x):
    """Static torques holding the leg against gravity (no foot force):
    tau = J^-T dV/dx, (N, 3)."""
    x = _rows_ld(x)
    _, Jq = _spatial(G, M, x)
    return _solve_transpose(Jq[:, _TH], _gravity_gen_force(M, Jq)).astype(float)


def static_foot_map(G, x):
    """Tmap (N, 3, 3) with tau = Tmap f for a massless leg: Tmap = -J^-T Jf^T."""
    x = _rows_ld(x)
    M0 = Masses(0, 0, 0, 0, 0, 0, 0, 0, (0, 0, 0), 0)
    _, Jq = _spatial(G, M0, x)
    J, Jf = Jq[:, _TH], Jq[:, _FT]
    return _solve_transpose(J, -np.swapaxes(Jf, 1, 2)).astype(float)


def _energy_ld(G, M, x, xd):
    """(T, V), longdouble, velocities by time differences along x + xd t."""
    x, xd = _broadcast(x, xd)
    N = x.shape[0]
    q0, vel, _ = _temporal(G, M, x, xd, np.zeros_like(x))
    vlow = vel[:, _LOW].reshape(N, 3, 3)
    vupp = vel[:, _UPP].reshape(N, 3, 3)
    vplt = vel[:, _PLT]
    R = q0[:, _ROT].reshape(N, 3, 3)
    Rd = vel[:, _ROT].reshape(N, 3, 3)
    w = _vee_skew(np.einsum("nba,nbc->nac", R, Rd))
    Ip = M.ip.astype(LD)
    T = 0.5 * (M.m1 * np.einsum("nia,nia->n", vlow, vlow)
               + M.m2 * np.einsum("nia,nia->n", vupp, vupp)
               + M.mp * np.einsum("na,na->n", vplt, vplt)
               + M.i1 * np.einsum("ni,ni->n", vel[:, _TH], vel[:, _TH])
               + M.i2 * np.einsum("ni,ni->n", vel[:, _PH], vel[:, _PH])
               + np.einsum("na,a,na->n", w, Ip, w))
    V = M.g * (M.m1 * q0[:, _LOW].reshape(N, 3, 3)[:, :, 2].sum(axis=1)
               + M.m2 * q0[:, _UPP].reshape(N, 3, 3)[:, :, 2].sum(axis=1)
               + M.mp * q0[:, _PLT][:, 2])
    return T, V


def energy(G, M, x, xd):
    """(kinetic (N,), potential (N,)) from body velocities (finite differences
    of the positions along x + xd t), for power-balance checks."""
    T, V = _energy_ld(G, M, x, xd)
    return T.astype(float), V.astype(float)


def velocities(G, x, xd):
    """(thetadot (N, 3), Fdot (N, 3)) = (J xd, Jf xd), for power checks."""
    x, xd = _broadcast(x, xd)
    M0 = Masses(0, 0, 0, 0, 0, 0, 0, 0, (0, 0, 0), 0)
    _, Jq = _spatial(G, M0, x)
    return (np.einsum("nik,nk->ni", Jq[:, _TH], xd).astype(float),
            np.einsum("nik,nk->ni", Jq[:, _FT], xd).astype(float))
