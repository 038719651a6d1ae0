"""Hand-written numpy reference for the kinematics of the 3-RRS leg.

Typed from the mathematics in docs/conventions.md, independently of derive/
and generated/ (no SymPy).  Every function is vectorised over N task points:
inputs of shape (N, 3) or (3,), outputs always keep the leading N axis.

Names follow docs/conventions.md:

    x      = (z, psi_x, psi_y)                          task coordinates
    pose   = (O7x, O7y, O7z, psi_x, psi_y, psi_z)
    R      = Rx(psi_x) Ry(psi_y) Rz(psi_z)
    e_i    = (cos alpha_i, sin alpha_i, 0)              radial unit vector of limb i
    n_i    = (-sin alpha_i, cos alpha_i, 0)             normal of limb plane i
    c_i    = (cos beta_i, sin beta_i, 0)                platform joint direction
    O_0i   = b e_i                                      active joint centre
    O_ij   = O_0i + l1 (cos theta_i e_i - sin theta_i z)  elbow
    S_i    = O_ij + l2 (cos phi_i e_i - sin phi_i z)    (chain)
           = O7 + R p c_i                               (platform)
    F      = O7 + R (0, 0, -leg)                        foot centre
    rho_i  = e_i . S_i,  r_i = rho_i - b,  z_i = S_i . z
    A_i = -2 l1 r_i,  B_i = 2 l1 z_i,  C_i = r_i^2 + z_i^2 + l1^2 - l2^2
    f_i = A_i cos theta_i + B_i sin theta_i + C_i        loop equation
    Delta_i = A_i^2 + B_i^2 - C_i^2                      discriminant
"""

from __future__ import annotations

import numpy as np

# Status codes (contract section 3).
OK, E_INPUT, E_UNREACHABLE, E_SINGULAR, E_NOCONVERGE = 0, -1, -2, -3, -4

# Newton settings shared by foot_ik and fk.
_NEWTON_MAX_ITER = 50
_NEWTON_TOL = 1e-13
_FD_STEP = 1e-7


class Geometry:
    """Lengths (m) and structural angles (rad) of one leg."""

    def __init__(self, b, p, l1, l2, leg, alpha, beta):
        self.b = float(b)
        self.p = float(p)
        self.l1 = float(l1)
        self.l2 = float(l2)
        self.leg = float(leg)
        self.alpha = np.asarray(alpha, dtype=float).reshape(3)
        self.beta = np.asarray(beta, dtype=float).reshape(3)

    @classmethod
    def from_values(cls, b, p, l1, l2, leg,
                    limb_angles_deg=(0.0, 120.0, 240.0),
                    platform_angles_deg=(0.0, 120.0, 240.0)):
        return cls(b, p, l1, l2, leg,
                   np.deg2rad(np.asarray(limb_angles_deg, dtype=float)),
                   np.deg2rad(np.asarray(platform_angles_deg, dtype=float)))

    # Per-limb unit vectors, each (3, 3) with row i for limb / joint i.
    @property
    def e(self):
        """e_i = (cos alpha_i, sin alpha_i, 0)."""
        return np.stack([np.cos(self.alpha), np.sin(self.alpha),
                         np.zeros(3)], axis=1)

    @property
    def n(self):
        """n_i = (-sin alpha_i, cos alpha_i, 0)."""
        return np.stack([-np.sin(self.alpha), np.cos(self.alpha),
                         np.zeros(3)], axis=1)

    @property
    def c(self):
        """c_i = (cos beta_i, sin beta_i, 0)."""
        return np.stack([np.cos(self.beta), np.sin(self.beta),
                         np.zeros(3)], axis=1)

    def __repr__(self):
        return (f"Geometry(b={self.b}, p={self.p}, l1={self.l1}, l2={self.l2}, "
                f"leg={self.leg}, alpha_deg={np.rad2deg(self.alpha).tolist()}, "
                f"beta_deg={np.rad2deg(self.beta).tolist()})")


# --------------------------------------------------------------------------
# helpers

def _rows(a):
    """(3,) or (N, 3) -> float (N, 3)."""
    a = np.asarray(a)
    a = a.astype(np.result_type(a, np.float64))     # float64, or longdouble if given
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"expected shape (3,) or (N, 3), got {a.shape}")
    return a


def _wrap(a):
    """Wrap angles to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _null_vector(g):
    """w_i = sin(alpha_k - alpha_j), (i, j, k) cyclic: N w = 0 for
    N = [[-sin alpha_i], [cos alpha_i]] (2x3), i.e. sum_i w_i n_i = 0."""
    a = g.alpha
    return np.array([np.sin(a[2] - a[1]),
                     np.sin(a[0] - a[2]),
                     np.sin(a[1] - a[0])])


# --------------------------------------------------------------------------
# platform

def rotation(psi_x, psi_y, psi_z):
    """R = Rx(psi_x) Ry(psi_y) Rz(psi_z), shape (N, 3, 3): _tilt(psi_x, psi_y) times
    Rz(psi_z) (_turned)."""
    dtype = np.result_type(*(np.asarray(a) for a in (psi_x, psi_y, psi_z)), np.float64)
    psi_x, psi_y, psi_z = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a)).astype(dtype)
                                                for a in (psi_x, psi_y, psi_z)))
    return _turned(_tilt(psi_x, psi_y), np.cos(psi_z), np.sin(psi_z))


def _tilt(psi_x, psi_y):
    """Rx(psi_x) Ry(psi_y) = [[cy, 0, sy], [sx sy, cx, -sx cy], [-cx sy, sx, cx cy]],
    shape (N, 3, 3), filled entry by entry (the verification calls it thousands of
    times on small batches, where stacking nine arrays costs more than the arithmetic)."""
    cx, sx = np.cos(psi_x), np.sin(psi_x)
    cy, sy = np.cos(psi_y), np.sin(psi_y)
    T = np.empty(cx.shape + (3, 3), dtype=cx.dtype)
    T[:, 0, 0], T[:, 0, 1], T[:, 0, 2] = cy, 0.0, sy
    T[:, 1, 0], T[:, 1, 1], T[:, 1, 2] = sx * sy, cx, -sx * cy
    T[:, 2, 0], T[:, 2, 1], T[:, 2, 2] = -cx * sy, sx, cx * cy
    return T


def _turned(T, cz, sz):
    """T Rz(psi_z) for Rz = [[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]: column 0 is
    cz t_0 + sz t_1, column 1 is cz t_1 - sz t_0, column 2 is t_2."""
    R = np.empty_like(T)
    t0, t1 = T[:, :, 0], T[:, :, 1]
    R[:, :, 0] = cz[:, None] * t0 + sz[:, None] * t1
    R[:, :, 1] = cz[:, None] * t1 - sz[:, None] * t0
    R[:, :, 2] = T[:, :, 2]
    return R


def _platform_rows(g, dtype):
    """The layout's constant maps from the entries of a rotation R (row-major, 9) to
    the platform equations, in ``dtype``:
      n_i . (R p c_i) = (R.ravel() @ K)_i,    K[(a, b), i] = p n_i[a] c_i[b];
      g(psi_z) = sum_i w_i n_i . (R p c_i) = R.ravel() @ (K @ w) (w: _null_vector)."""
    n, c = g.n.astype(dtype), g.c.astype(dtype)
    K = (dtype(g.p) * n[:, :, None] * c[:, None, :]).reshape(3, 9).T
    return K, K @ _null_vector(g).astype(dtype)


def _platform(g, x):
    """(pose (N, 6), R (N, 3, 3)) of task points x (platform)."""
    x = _rows(x)
    z, psi_x, psi_y = x[:, 0], x[:, 1], x[:, 2]
    K, wK = _platform_rows(g, x.dtype.type)
    T = _tilt(psi_x, psi_y)
    # g is linear in (cos psi_z, sin psi_z): P = g(0) from T, Q = g(pi/2) from T Rz(pi/2)
    ones, zeros = np.ones_like(z), np.zeros_like(z)
    P = T.reshape(-1, 9) @ wK
    Q = _turned(T, zeros, ones).reshape(-1, 9) @ wK
    eye = np.eye(3, dtype=K.dtype)[None]                    # Q at zero tilt (T = I)
    Q0 = _turned(eye, np.zeros(1, K.dtype), np.ones(1, K.dtype)).reshape(9) @ wK
    sigma = np.sign(Q0)
    if sigma == 0.0:
        raise ValueError("degenerate layout: Q(psi_x = psi_y = 0) = 0")
    psi_z = np.arctan2(-sigma * P, sigma * Q)

    R = _turned(T, np.cos(psi_z), np.sin(psi_z))
    rhs = -(R.reshape(-1, 9) @ K)                            # (N, 3): -n_i . (R p c_i)
    M = g.n[:, :2]                                          # (3, 2): rows n_i (x, y)
    # Normal equations; M^T M is constant (2x2) for the layout.
    o_xy = (np.linalg.inv(M.T @ M) @ (M.T @ rhs.T)).T        # (N, 2); matmul keeps longdouble
    return np.stack([o_xy[:, 0], o_xy[:, 1], z, psi_x, psi_y, psi_z], axis=1), R


def platform(g, x):
    """Pose (N, 6) = (O7x, O7y, O7z, psi_x, psi_y, psi_z) of task points x.

    psi_z: g(psi_z) = P cos psi_z + Q sin psi_z = 0, with P = g(0) and
    Q = g(pi/2) evaluated numerically; psi_z = atan2(-sigma P, sigma Q) with
    sigma = sign(Q at psi_x = psi_y = 0) (picks the root continuous with the
    untilted platform).
    O7x, O7y: least squares on the three equations
        -sin alpha_i O7x + cos alpha_i O7y = -n_i . (R p c_i).
    """
    return _platform(g, x)[0]


def _pose_parts(pose):
    pose = np.asarray(pose)
    pose = pose.astype(np.result_type(pose, np.float64))
    if pose.ndim == 1:
        pose = pose[None, :]
    O7 = pose[:, 0:3]
    R = rotation(pose[:, 3], pose[:, 4], pose[:, 5])
    return O7, R


def _joints(g, O7, R):
    """S_i = O7 + R p c_i, (N, 3, 3) [point, limb i, xyz]."""
    return O7[:, None, :] + g.p * (R @ g.c.T.astype(R.dtype)).transpose(0, 2, 1)


def spherical_joints(g, pose):
    """S (N, 3, 3) [point, limb i, xyz]: S_i = O7 + R p c_i."""
    return _joints(g, *_pose_parts(pose))


def foot(g, x):
    """Foot centre F = O7 + R (0, 0, -leg), shape (N, 3)."""
    pose, R = _platform(g, x)
    return pose[:, 0:3] - g.leg * R[:, :, 2]


# --------------------------------------------------------------------------
# limbs

def _limb_coords(g, x):
    """(r_i, z_i), each (N, 3): S_i in limb-plane coordinates relative to O_0i,
    r_i = e_i . S_i - b (radial), z_i = S_i . z (vertical)."""
    pose, R = _platform(g, x)
    S = _joints(g, pose[:, 0:3], R)
    r = (S[:, :, 0] * g.e[:, 0] + S[:, :, 1] * g.e[:, 1]) - g.b       # e_i . S_i - b (e_i has no z)
    return r, S[:, :, 2]


def _abc(g, r, zi):
    """A = -2 l1 r, B = 2 l1 z, C = r^2 + z^2 + l1^2 - l2^2, Delta = A^2 + B^2 - C^2."""
    A = -2.0 * g.l1 * r
    B = 2.0 * g.l1 * zi
    C = r * r + zi * zi + g.l1 ** 2 - g.l2 ** 2
    Delta = A * A + B * B - C * C
    return A, B, C, Delta


def limb_terms(g, x):
    """(A, B, C, Delta), each (N, 3), at task points x."""
    return _abc(g, *_limb_coords(g, x))


def loop_equations(g, theta, x):
    """f_i = A_i cos theta_i + B_i sin theta_i + C_i, shape (N, 3)."""
    A, B, C, _ = limb_terms(g, x)
    theta = _rows(theta)
    return A * np.cos(theta) + B * np.sin(theta) + C


def _half_angle_root(A, B, C, sq, sign):
    """Root t = (-B + sign sq) / (C - A) = (C + A) / (-B - sign sq) of
    (C - A) t^2 + 2 B t + (C + A) = 0; the form with the larger |denominator|
    is used.  Returns theta = 2 atan(t)."""
    num1, den1 = -B + sign * sq, C - A
    num2, den2 = C + A, -B - sign * sq
    use1 = np.abs(den1) >= np.abs(den2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(use1, num1 / den1, num2 / den2)
    return 2.0 * np.arctan(t)


def ik(g, x, branch="out"):
    """Inverse kinematics: (theta (N, 3), phi (N, 3), ok (N,)).

    theta from the tangent half-angle substitution t = tan(theta/2); of the two
    roots the branch is chosen geometrically: in limb-plane coordinates
    (radial, vertical) relative to O_0i, with d = S_i - O_0i = (r_i, z_i),
    elbow offset l1 (cos theta, -sin theta) and o = origin - O_0i = (-b, 0),
    elbow-out has cross(d, elbow) and cross(d, o) of opposite signs.  (For
    z_i < 0 this coincides with atan2(B, A) + atan2(sqrt(Delta), -C); the
    rule is undefined at z_i = 0, where the first root is returned.)
    phi = atan2((-z_i - l1 sin theta)/l2, (r_i - l1 cos theta)/l2).
    ok = all Delta_i >= 0; rows not ok are NaN.
    """
    if branch not in ("out", "in"):
        raise ValueError("branch must be 'out' or 'in'")
    x = _rows(x)
    r, zi = _limb_coords(g, x)
    A, B, C, Delta = _abc(g, r, zi)
    ok = np.all(Delta >= 0.0, axis=1) & np.all(np.isfinite(x), axis=1)
    sq = np.sqrt(np.where(Delta >= 0.0, Delta, 0.0))

    roots = [_half_angle_root(A, B, C, sq, +1.0),
             _half_angle_root(A, B, C, sq, -1.0)]

    def cross2(ax, ay, bx, by):
        return ax * by - ay * bx

    cross_o = cross2(r, zi, -g.b, 0.0)                       # = b z_i
    # Score > 0 means "opposite side from the axis" (elbow-out).
    scores = [cross2(r, zi, g.l1 * np.cos(t), -g.l1 * np.sin(t)) * (-cross_o)
              for t in roots]
    pick_first = scores[0] >= scores[1]
    if branch == "in":
        pick_first = ~pick_first
    theta = np.where(pick_first, roots[0], roots[1])

    cphi = (r - g.l1 * np.cos(theta)) / g.l2
    sphi = (-zi - g.l1 * np.sin(theta)) / g.l2
    phi = np.arctan2(sphi, cphi)

    theta = _wrap(theta)
    phi = _wrap(phi)
    theta[~ok] = np.nan
    phi[~ok] = np.nan
    return theta, phi, ok


def chain_joints(g, theta, phi):
    """S (N, 3, 3) through the limb chain:
    S_i = b e_i + (l1 cos theta_i + l2 cos phi_i) e_i
                - (l1 sin theta_i + l2 sin phi_i) z."""
    theta, phi = _rows(theta), _rows(phi)
    radial = g.b + g.l1 * np.cos(theta) + g.l2 * np.cos(phi)          # (N, 3)
    vertical = -(g.l1 * np.sin(theta) + g.l2 * np.sin(phi))
    S = radial[:, :, None] * g.e[None, :, :]
    S[:, :, 2] += vertical
    return S


def loop_residual(g, x, theta, phi):
    """max over limbs of |S_i(platform) - S_i(chain)| in metres, shape (N,)."""
    pose, R = _platform(g, x)
    Sp = _joints(g, pose[:, 0:3], R)
    Sc = chain_joints(g, theta, phi)
    return np.max(np.linalg.norm(Sp - Sc, axis=2), axis=1)


# --------------------------------------------------------------------------
# iterative inverses

def home(g):
    """x_home = (z_home, 0, 0), mid-stroke of the untilted platform:
    z_home = -( sqrt((l1+l2)^2 - (b-p)^2) + sqrt(max(0, (l2-l1)^2 - (b-p)^2)) ) / 2."""
    d2 = (g.b - g.p) ** 2
    z_far = np.sqrt((g.l1 + g.l2) ** 2 - d2)
    z_near = np.sqrt(max(0.0, (g.l2 - g.l1) ** 2 - d2))
    return np.array([-(z_far + z_near) / 2.0, 0.0, 0.0])


def _fd_jacobian(fun, x, unit):
    """Central finite-difference Jacobian of fun: (M, 3) -> (M, 3), (M, 3, 3); the
    step _FD_STEP in the units of each coordinate (``unit``)."""
    J = np.empty((x.shape[0], 3, 3))
    for k in range(3):
        dx = np.zeros(3)
        dx[k] = _FD_STEP * unit[k]
        J[:, :, k] = (fun(x + dx) - fun(x - dx)) / (2.0 * dx[k])
    return J


def _newton(fun, x0, valid, unit):
    """Vectorised Newton on fun(rows, x[rows]) = 0, rows independent.

    fun(rows, xr) evaluates the residual (M, 3) of the rows with indices
    `rows` at xr (M, 3).  Up to _NEWTON_MAX_ITER iterations of
    {f, J at x; dx = J^-1 f; x -= dx}; a row stops when max |dx| <= _NEWTON_TOL in
    the units of each coordinate (``unit``: l1 + l2 for z, 1 for the tilts).
    A row whose f, J or dx is non-finite or whose J is singular fails.
    Returns (x, converged)."""
    x = x0.copy()
    conv = np.zeros(x.shape[0], dtype=bool)
    alive = valid.copy()
    for _ in range(_NEWTON_MAX_ITER):
        idx = np.flatnonzero(alive & ~conv)
        if idx.size == 0:
            break
        xi = x[idx]

        def fi(xr, idx=idx):
            return fun(idx, xr)

        with np.errstate(all="ignore"):
            f = fi(xi)
            J = _fd_jacobian(fi, xi, unit)
            det = np.linalg.det(J)
        good = (np.isfinite(det) & (det != 0.0)
                & np.all(np.isfinite(f), axis=1)
                & np.all(np.isfinite(J), axis=(1, 2)))
        dx = np.full_like(xi, np.nan)
        if np.any(good):
            dx[good] = np.linalg.solve(J[good], f[good][:, :, None])[:, :, 0]
        good &= np.all(np.isfinite(dx), axis=1)
        alive[idx[~good]] = False
        gi = idx[good]
        x[gi] = xi[good] - dx[good]
        conv[gi] = np.max(np.abs(dx[good]) / unit, axis=1) <= _NEWTON_TOL
    return x, conv & alive


def _status_after_newton(g, x, conv, valid):
    """Status codes shared by foot_ik and fk; x rows not OK become NaN.

    E_INPUT for non-finite input rows; E_NOCONVERGE when Newton failed or
    |psi_x| or |psi_y| >= pi/2; E_UNREACHABLE when converged but some
    Delta_i < 0 there; OK otherwise."""
    status = np.full(x.shape[0], E_NOCONVERGE, dtype=int)
    status[~valid] = E_INPUT
    in_domain = valid & conv & np.all(np.abs(x[:, 1:3]) < np.pi / 2.0, axis=1)
    if np.any(in_domain):
        _, _, _, Delta = limb_terms(g, x[in_domain])
        reach = np.all(Delta >= 0.0, axis=1)
        status[np.flatnonzero(in_domain)] = np.where(reach, OK, E_UNREACHABLE)
    x = x.copy()
    x[status != OK] = np.nan
    return x, status


def foot_ik_report(g, F):
    """The report's approximate foot inverse, in pmleg's frames:
    z0 = F_z + leg, h = -z0 (platform depth), psi_x0 = atan(F_y / h),
    psi_y0 = atan(-F_x / h).  Returns x0 = (z0, psi_x0, psi_y0), (N, 3)."""
    F = _rows(F)
    z0 = F[:, 2] + g.leg
    h = -z0
    return np.stack([z0, np.arctan(F[:, 1] / h), np.arctan(-F[:, 0] / h)], axis=1)


def foot_ik(g, F):
    """Exact foot inverse, by a method of its own (not Newton): the foot map is
    F = (O7x(psi), O7y(psi), z) - leg (s_y, -s_x c_y, c_x c_y), where O7x, O7y
    do not depend on z. So psi solves the fixed point
        psi_y = asin((O7x(psi) - F_x) / leg),  psi_x = asin((F_y - O7y(psi)) / (leg c_y)),
    a contraction while the parasitic motion (size ~p) is small against leg;
    then z = F_z + leg c_x c_y.

    Returns (x (N, 3), status (N,)): E_INPUT for non-finite F, E_NOCONVERGE if
    no task point maps to F (an asin argument leaves [-1, 1] or the iteration
    does not settle), E_UNREACHABLE if the task point exists but some
    Delta_i < 0 there, OK otherwise. Rows not OK are NaN."""
    F = _rows(F)
    n = F.shape[0]
    valid = np.all(np.isfinite(F), axis=1)
    Fv = np.where(valid[:, None], F, 0.0)
    psi = np.zeros((n, 2))
    alive = valid.copy()
    conv = np.zeros(n, dtype=bool)
    with np.errstate(all="ignore"):
        for _ in range(500):
            pose = platform(g, np.column_stack([np.zeros(n), psi]))
            sy = (pose[:, 0] - Fv[:, 0]) / g.leg
            new_y = np.arcsin(sy)
            sx = (Fv[:, 1] - pose[:, 1]) / (g.leg * np.cos(new_y))
            new_x = np.arcsin(sx)
            ok = (np.abs(sy) <= 1.0) & (np.abs(sx) <= 1.0)
            alive &= ok
            step = np.maximum(np.abs(new_x - psi[:, 0]), np.abs(new_y - psi[:, 1]))
            psi = np.where(alive[:, None], np.column_stack([new_x, new_y]), psi)
            conv |= alive & (step <= 1e-15)
            if np.all(conv | ~alive):
                break
    x = np.column_stack([Fv[:, 2] + g.leg * np.cos(psi[:, 0]) * np.cos(psi[:, 1]), psi])
    return _status_after_newton(g, x, conv & alive, valid)


def fk(g, theta, x0=None):
    """Forward kinematics: Newton on loop_equations(theta, x) = 0 from x0
    (default home(g)); x0 is (3,) or (N, 3).  Returns (x (N, 3), status (N,))
    with the same status rules as foot_ik.  Rows not OK are NaN.

    Note: f_i = 0 holds on both branches, so a converged x may place some limb
    on the elbow-in branch; compare ik(g, x)[0] with theta to detect it."""
    theta = _rows(theta)
    n = theta.shape[0]
    if x0 is None:
        x0 = home(g)
    x0 = np.array(np.broadcast_to(_rows(x0), (n, 3)), dtype=float)
    valid = np.all(np.isfinite(theta), axis=1) & np.all(np.isfinite(x0), axis=1)
    x0[~valid] = 0.0
    x, conv = _newton(lambda rows, xr: loop_equations(g, theta[rows], xr),
                      x0, valid, np.array([g.l1 + g.l2, 1.0, 1.0]))
    return _status_after_newton(g, x, conv, valid)
