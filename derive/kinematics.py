"""Position kinematics of the 3-RRS leg, derived from the loop-closure vectors.

Pure: a :class:`Layout` (the structural angles, exact) goes in, :class:`Program`
objects of SymPy expressions come out. Frames and names follow docs/conventions.md.

The derivation, in order:

1. Loop closure of limb i:  r_P + p_i = b_i + r_i + r_j, i.e. the spherical joint
   S_i reached through the platform, O7 + R p c_i, equals the one reached through
   the limb, O_0i + l1 (cos theta_i e_i - sin theta_i z) + l2 (cos phi_i e_i - sin phi_i z).
2. Taking the limb-plane normal component of (1): n_i . (O7 + R p c_i) = 0, three
   platform constraints. They are linear in (O7x, O7y) and, for R = M Rz(psi_z)
   with M = Rx(psi_x) Ry(psi_y), linear in (cos psi_z, sin psi_z). Eliminating
   (O7x, O7y) with the null vector w of the 2x3 matrix [n_1 n_2 n_3] (xy parts)
   leaves P cos psi_z + Q sin psi_z = 0: psi_z in closed form for any layout;
   then (O7x, O7y) by the (exact) least-squares solution of the three constraints.
3. The in-plane components of (1): r_i = l1 cos theta + l2 cos phi,
   z_i = -l1 sin theta - l2 sin phi; eliminating phi gives the loop equation
   f_i = A_i cos theta_i + B_i sin theta_i + C_i = 0.
4. theta_i = atan2(B, A) + atan2(sqrt(Delta), -C): its cosine and sine in closed
   form, (-A C - B sqrt(Delta), A sqrt(Delta) - B C) / (A^2 + B^2), finite wherever
   C = A, and theta_i = atan2(sin, cos).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp

from .geometry import PARAMETERS, Geometry, GeometryError
from .program import Program

# --- symbols ------------------------------------------------------------------
# The SymPy assumptions of each rule of geometry.PARAMETERS (a length is positive). A mass
# is taken positive though the file accepts 0: no step divides by one (the forward
# dynamics' det M, which vanishes without mass, is guarded by its status), and
# nonnegative would change the CSE'd output.
_ASSUME = {"length": {"positive": True}, "mass": {"positive": True}, "offset": {"real": True},
           "inertia": {"nonnegative": True}, "principal inertia": {"nonnegative": True},
           "gravity": {"nonnegative": True}}
#: The runtime parameters in struct order (geometry.PARAMETERS, the runtime vector).
PARAMS = tuple(sp.Symbol(name, **_ASSUME[prm.rule.name]) for prm in PARAMETERS for name in prm.symbol_names)
b, p, l1, l2, leg, m1, m2, mp, d1, d2, dp, i1, i2, ip_xx, ip_yy, ip_zz, grav = PARAMS

z, psi_x, psi_y = sp.symbols("z psi_x psi_y", real=True)
X = (z, psi_x, psi_y)                                    # task coordinates
theta = sp.symbols("theta_1:4", real=True)
foot_sym = sp.symbols("F_x F_y F_z", real=True)          # a foot position
FOOT_TARGET = sp.symbols("F_tx F_ty F_tz", real=True)    # the foot point the foot inverse looks for


@functools.lru_cache(maxsize=None)       # pure; each Kinematics (the report builds several) asks for the same few
def _const(value) -> sp.Expr:
    """A structural constant, exact where that stays small (cos 120 deg = -1/2,
    sin 120 deg = sqrt(3)/2), else a 30-digit Float (cos 100 deg): exact forms of
    arbitrary angles would swamp the expressions without adding accuracy."""
    y = sp.nsimplify(sp.simplify(value))
    if y.has(sp.sin, sp.cos, sp.pi) or sp.count_ops(y) > 6:
        return sp.Float(sp.N(value, 30), 30)
    return y


def _exact_angle(deg: float) -> sp.Expr:
    """Degrees (as written in the geometry file) to an exact multiple of pi."""
    return sp.pi * sp.Rational(Fraction(str(deg))) / 180


@dataclass(frozen=True)
class Layout:
    """The structural part of a geometry: limb angles alpha_i, platform angles beta_i."""

    limb_angles_deg: tuple[float, float, float]
    platform_angles_deg: tuple[float, float, float]

    @classmethod
    def of(cls, geometry: Geometry) -> "Layout":
        return cls(geometry.limb_angles_deg, geometry.platform_angles_deg)

    @property
    def alpha(self):
        return [_exact_angle(a) for a in self.limb_angles_deg]

    @property
    def beta(self):
        return [_exact_angle(a) for a in self.platform_angles_deg]


def rot_x(c, s):
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(c, s):
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(c, s):
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


class Kinematics:
    """Builds the kinematic programs for one structural layout."""

    def __init__(self, layout: Layout):
        self.layout = layout
        al, be = layout.alpha, layout.beta
        ca, sa = [_const(sp.cos(a)) for a in al], [_const(sp.sin(a)) for a in al]
        cb, sb = [_const(sp.cos(a)) for a in be], [_const(sp.sin(a)) for a in be]
        self.e = [sp.Matrix([ca[i], sa[i], 0]) for i in range(3)]         # radial unit vectors
        self.n = [sp.Matrix([-sa[i], ca[i], 0]) for i in range(3)]        # limb-plane normals
        self.c = [sp.Matrix([cb[i], sb[i], 0]) for i in range(3)]         # platform joint directions
        self.c_perp = [sp.Matrix([-sb[i], cb[i], 0]) for i in range(3)]
        # null vector of the 2x3 matrix of plane normals (xy parts): sum_i w_i n_i = 0
        self.w = [_const(sp.sin(al[(i + 2) % 3] - al[(i + 1) % 3])) for i in range(3)]
        nmat = sp.Matrix([[self.n[i][0] for i in range(3)], [self.n[i][1] for i in range(3)]])
        # (O7x, O7y) = -p K h solves the three constraints n_i.O7 = -p h_i (consistent).
        self.K = ((nmat * nmat.T).inv() * nmat).applyfunc(_const)
        self.sigma = self._branch_sign()

    def _branch_sign(self) -> int:
        """Choose between the two roots (psi_z, psi_z + pi) of P cos + Q sin = 0.

        At zero tilt, P0 = sum w_i sin(beta_i - alpha_i), Q0 = sum w_i cos(beta_i - alpha_i).
        The physical root puts the platform joints on their own limbs' half-planes:
        sum_i e_i . Rz(psi_z) c_i > 0. sigma = +1 takes (cos, sin) = (Q, -P)/norm.
        """
        al, be = self.layout.alpha, self.layout.beta
        p0 = sum(self.w[i] * sp.sin(be[i] - al[i]) for i in range(3))
        q0 = sum(self.w[i] * sp.cos(be[i] - al[i]) for i in range(3))
        p0, q0 = float(sp.N(p0, 30)), float(sp.N(q0, 30))
        norm = math.hypot(p0, q0)
        if norm < 1e-9:
            raise ValueError("layout cannot hold the platform (P = Q = 0 at zero tilt)")
        for sigma in (1, -1):
            cz, sz = sigma * q0 / norm, -sigma * p0 / norm
            radial = sum(math.cos(float(be[i] - al[i])) * cz - math.sin(float(be[i] - al[i])) * sz
                         for i in range(3))
            if radial > 1e-12:
                return sigma
        return 1 if q0 > 0 else -1

    # --- building blocks: each adds named steps to a program and returns what it built --
    def pose(self, prog: Program, need_psi_z: bool = False) -> "Pose":
        """The platform pose from x: the task angles' trigonometry, then the platform
        constraints n_i . S_i = 0 solved for psi_z, O7x, O7y (level ``pose``)."""
        prog.block("task-angle trigonometry", level="pose")
        cx = prog.define("c_x", sp.cos(psi_x))
        sx = prog.define("s_x", sp.sin(psi_x))
        cy = prog.define("c_y", sp.cos(psi_y))
        sy = prog.define("s_y", sp.sin(psi_y))
        M = rot_x(cx, sx) * rot_y(cy, sy)
        P = sp.expand(sum(self.w[i] * (self.n[i].T * M * self.c[i])[0] for i in range(3)))
        Q = sp.expand(sum(self.w[i] * (self.n[i].T * M * self.c_perp[i])[0] for i in range(3)))
        # P and Q may share a constant factor (3 sqrt(3)/4 for the default layout);
        # only their ratio matters, so divide it out.
        k = max((abs(t.as_independent(cx, sx, cy, sy)[0]) for t in sp.Add.make_args(Q)), key=float)
        P, Q = sp.expand(P / k), sp.expand(Q / k)
        prog.block("platform constraints reduced to P_z cos(psi_z) + Q_z sin(psi_z) = 0", level="pose")
        Ps = prog.define("P_z", P)
        Qs = prog.define("Q_z", Q)
        norm = prog.define("N_z", sp.sqrt(Ps**2 + Qs**2))
        prog.guard([norm > 0], "E_SINGULAR", "the plane constraints degenerate (P_z = Q_z = 0)", level="pose")
        prog.block("parasitic motion: psi_z, O7x, O7y", level="pose")
        cz = prog.define("c_z", self.sigma * Qs / norm)
        sz = prog.define("s_z", -self.sigma * Ps / norm)
        u = M * sp.Matrix([cz, sz, 0])
        v = M * sp.Matrix([-sz, cz, 0])
        u = [prog.define(f"u_{a}", sp.expand(u[j])) for j, a in enumerate("xyz")]
        v = [prog.define(f"v_{a}", sp.expand(v[j])) for j, a in enumerate("xyz")]
        h = sp.Matrix([(self.n[i].T * (self.c[i][0] * sp.Matrix(u) + self.c[i][1] * sp.Matrix(v)))[0]
                       for i in range(3)])
        o = -p * self.K * h
        O7x = prog.define("O7x", sp.expand(o[0]))
        O7y = prog.define("O7y", sp.expand(o[1]))
        psz = None
        if need_psi_z:
            prog.block("yaw angle psi_z")
            psz = prog.define("psi_z", sp.atan2(sz, cz))
        # P cos + Q sin = 0 in time: psi_z' (Q c_z - P s_z) = -(P' c_z + Q' s_z), Q c_z - P s_z = sigma N_z;
        # again: psi_z'' sigma N_z = -(P'' c_z + Q'' s_z + 2 psi_z' (Q' c_z - P' s_z)) (the psi_z'^2 term is
        # -psi_z'^2 (P c_z + Q s_z) = 0)
        sigma = self.sigma
        pz_rate = sp.Symbol("psi_z", real=True)       # the psi_z rule's key: d1 of it is its rate

        def accel(d1, d2):
            Pd, Qd = d1(Ps), d1(Qs)
            return -sigma * (d2(Pd) * cz + d2(Qd) * sz + 2 * d1(pz_rate) * (Qd * cz - Pd * sz)) / norm
        prog.angle_rule("psi_z", psz, cz, sz, lambda d: -sigma * (d(Ps) * cz + d(Qs) * sz) / norm, accel)
        # R = Rx Ry Rz: R' = [w]x R with w = e_x psi_x' + Rx e_y psi_y' + Rx Ry e_z psi_z'
        prog.frame_rule("omega_s", [u, v],
                        lambda d: [d(psi_x) + sy * d(pz_rate), cx * d(psi_y) - sx * cy * d(pz_rate),
                                   sx * d(psi_y) + cx * cy * d(pz_rate)])
        return Pose(cx, sx, cy, sy, Ps, Qs, norm, cz, sz, u, v, O7x, O7y, psz)

    def platform_joint(self, pose: "Pose", i: int) -> sp.Matrix:
        """S_i = O7 + R p c_i with R c_i = cos(beta_i) u + sin(beta_i) v."""
        O7 = sp.Matrix([pose.O7x, pose.O7y, z])
        return O7 + p * (self.c[i][0] * sp.Matrix(pose.u) + self.c[i][1] * sp.Matrix(pose.v))

    def limbs(self, prog: Program, pose: "Pose") -> "Limbs":
        """Per limb: r_i, z_i, A_i, B_i, C_i, Delta_i (loop equation coefficients; level ``terms``)."""
        prog.block("limb terms: loop equation f_i = A_i cos(theta_i) + B_i sin(theta_i) + C_i", level="terms")
        out = Limbs([], [], [], [], [], [], [])
        for i in range(3):
            k = i + 1
            S = self.platform_joint(pose, i)
            r = prog.define(f"r_{k}", sp.expand((self.e[i].T * S)[0] - b))
            zi = prog.define(f"z_{k}", sp.expand(S[2]))
            A = prog.define(f"A_{k}", -2 * l1 * r)
            B = prog.define(f"B_{k}", 2 * l1 * zi)
            C = prog.define(f"C_{k}", r**2 + zi**2 + l1**2 - l2**2)
            D = prog.define(f"Delta_{k}", A**2 + B**2 - C**2)
            R2 = prog.define(f"R2_{k}", A**2 + B**2)
            for lst, val in zip((out.r, out.z, out.A, out.B, out.C, out.Delta, out.R2), (r, zi, A, B, C, D, R2)):
                lst.append(val)
        return out

    def angles(self, prog: Program, limbs: "Limbs", branch: int = +1) -> "Angles":
        """cos, sin of theta_i (elbow-out for branch=+1) and of the passive angles phi_i,
        E_i = df_i/dtheta_i (level ``angles``), then theta_i and phi_i themselves (atan2, in
        blocks of their own: only the functions that return angles evaluate them)."""
        level = "angles" if branch > 0 else None
        prog.guard([D >= 0 for D in limbs.Delta], "E_UNREACHABLE", "a limb cannot close (Delta_i < 0)", level)
        prog.guard([R2 > 0 for R2 in limbs.R2], "E_SINGULAR", "a spherical joint on its actuator axis", level)
        prog.block("joint angles (elbow-out)" if branch > 0 else "joint angles (elbow-in)", level=level)
        ct, st, E, cp, sn = [], [], [], [], []
        for i in range(3):
            k = i + 1
            A, B, C = limbs.A[i], limbs.B[i], limbs.C[i]
            sq = prog.define(f"sqrtDelta_{k}", sp.sqrt(limbs.Delta[i]))
            Xc = prog.define(f"Xc_{k}", -A * C - branch * B * sq)       # (A^2+B^2) cos(theta_i)
            Ys = prog.define(f"Ys_{k}", branch * A * sq - B * C)        # (A^2+B^2) sin(theta_i)
            ct.append(prog.define(f"ct_{k}", Xc / limbs.R2[i]))
            st.append(prog.define(f"st_{k}", Ys / limbs.R2[i]))
            E.append(prog.define(f"E_{k}", -A * st[i] + B * ct[i]))       # df_i/dtheta_i
            # l2 cos(phi) = r - l1 cos(theta), l2 sin(phi) = -z - l1 sin(theta)
            cp.append(prog.define(f"cp_{k}", (limbs.r[i] - l1 * ct[i]) / l2))
            sn.append(prog.define(f"sp_{k}", (-limbs.z[i] - l1 * st[i]) / l2))
        prog.block("joint angles theta_i by atan2")
        theta = [prog.define(f"theta_{i + 1}", sp.atan2(st[i], ct[i])) for i in range(3)]
        prog.block("passive angles phi_i by atan2")
        phi = [prog.define(f"phi_{i + 1}", sp.atan2(sn[i], cp[i])) for i in range(3)]
        # sin(theta_i - phi_i) is E_i / (2 l1 l2) at the solution (docs/velocity.md)
        prog.block("angles between the links: cos(theta_i - phi_i)", level="rates")
        cd = [prog.define(f"cd_{k}", ct[k - 1] * cp[k - 1] + st[k - 1] * sn[k - 1]) for k in (1, 2, 3)]
        # products of the links' cosines and sines -> the angle between the links
        # (rewrites the dynamics' expressions in terms of these steps)
        differences = {}
        for i in range(3):
            sd = E[i] / (2 * l1 * l2)
            differences |= {ct[i] * cp[i] + st[i] * sn[i]: cd[i],
                            st[i] * cp[i] - ct[i] * sn[i]: sd, ct[i] * sn[i] - st[i] * cp[i]: -sd}
        out = Angles(ct, st, E, cp, sn, theta, phi, cd, differences)
        for i in range(3):
            self._limb_rules(prog, limbs, out, i)
        return out

    @staticmethod
    def _limb_rules(prog: Program, limbs: "Limbs", ang: "Angles", i: int):
        """Rates of theta_i and phi_i from the limb's closure in its plane,
        (r_i, z_i) = l1 (cos theta, -sin theta) + l2 (cos phi, -sin phi):

            r' = -l1 sin(theta) theta' - l2 sin(phi) phi',  z' = -l1 cos(theta) theta' - l2 cos(phi) phi',

        a 2 x 2 system of determinant l1 l2 sin(theta - phi) = E_i / 2 (E_i = df_i/dtheta_i
        at the solution: singular exactly at type 1). Differentiated again, the same
        system with r'', z'' less the centripetal terms gives theta'', phi''."""
        r, zi, th, ph = limbs.r[i], limbs.z[i], ang.theta[i], ang.phi[i]
        c, s, cq, sq, E, cd = ang.ct[i], ang.st[i], ang.cp[i], ang.sp[i], ang.E[i], ang.cd[i]

        def theta_rate(d):
            return 2 * l2 * (sq * d(zi) - cq * d(r)) / E

        def phi_rate(d):
            return 2 * l1 * (c * d(r) - s * d(zi)) / E

        def theta_accel(d1, d2):
            return 2 * l2 * (sq * d2(d1(zi)) - cq * d2(d1(r)) - l1 * cd * d1(th) ** 2 - l2 * d1(ph) ** 2) / E

        def phi_accel(d1, d2):
            return 2 * l1 * (c * d2(d1(r)) - s * d2(d1(zi)) + l1 * d1(th) ** 2 + l2 * cd * d1(ph) ** 2) / E
        prog.angle_rule(th.name, th, c, s, theta_rate, theta_accel)
        prog.angle_rule(ph.name, ph, cq, sq, phi_rate, phi_accel)

    @staticmethod
    def add_pose_derivatives(prog: Program, pose: "Pose"):
        """d(u, v, O7x, O7y)/dx as steps (forward mode, level ``dpose``): the platform's
        motion, which the foot, the loop equations and the dynamics differentiate further."""
        prog.derivative(list(pose.u) + list(pose.v) + [pose.O7x, pose.O7y], list(X),
                        "pose derivatives d(u, v, O7x, O7y)/dx (forward mode)", level="dpose")

    def add_foot(self, prog: Program, pose: "Pose"):
        """The foot centre F and its Jacobian dF/dx (forward mode) as steps (level ``foot``);
        returns both."""
        prog.block("foot centre F = O7 + R (0, 0, -leg)", level="foot")
        F = pose.foot()
        F = [prog.define(f"F_{a}", F[k]) for k, a in enumerate("xyz")]
        J = prog.derivative(F, list(X), "foot Jacobian dF/dx (forward mode)", level="foot")
        return F, self._named(prog, J, "JF")

    def add_loop_jacobian(self, prog: Program, limbs: "Limbs", ct, st):
        """The loop equations f_i = A_i cos(theta_i) + B_i sin(theta_i) + C_i at the given
        cosines and sines (steps or inputs) and J_x = df/dx with them held (level ``jacobian``)."""
        prog.block("loop equations f_i at the given joint angles")
        f = [prog.define(f"f_{k}", limbs.A[k - 1] * ct[k - 1] + limbs.B[k - 1] * st[k - 1] + limbs.C[k - 1])
             for k in (1, 2, 3)]
        # f_i = |S_i - O_ij|^2 - l2^2 (for cos^2 + sin^2 = 1), so at fixed theta
        # df_i/dx = 2 (S_i - O_ij) . dS_i/dx, and S_i - O_ij lies in limb plane i:
        # (r_i - l1 cos theta_i) e_i + (z_i + l1 sin theta_i) z, against dr_i/dx and dz_i/dx
        rz = [v for i in range(3) for v in (limbs.r[i], limbs.z[i])]
        d = prog.derivative(rz, list(X), "J_x = df/dx at fixed theta: the spherical joints in their planes "
                                         "dr_i/dx, dz_i/dx (forward mode)", level="jacobian")
        prog.block("J_x = df/dx at fixed theta = 2 (S_i - O_ij) . dS_i/dx", level="jacobian")
        J = sp.zeros(3, 3)
        for i in range(3):
            k = i + 1
            hr = prog.named(f"hr_{k}", 2 * (limbs.r[i] - l1 * ct[i]))
            hz = prog.named(f"hz_{k}", 2 * (limbs.z[i] + l1 * st[i]))
            for j in range(3):
                J[i, j] = hr * d[2 * i, j] + hz * d[2 * i + 1, j]
        return f, self._named(prog, J, "Jx")

    @staticmethod
    def _named(prog: Program, J: sp.Matrix, name: str):
        """Entries of a derivative matrix as symbols: existing steps stay as they are."""
        return [[J[r, c] if (J[r, c].is_Symbol or J[r, c].is_Number)
                 else prog.define(f"{name}_{r + 1}{c + 1}", J[r, c]) for c in range(J.cols)]
                for r in range(J.rows)]

    # --- the programs the emitters turn into functions -------------------------
    def platform_program(self):
        prog = Program("platform", list(X), PARAMS)
        pose = self.pose(prog, need_psi_z=True)
        return prog, [pose.O7x, pose.O7y, z, psi_x, psi_y, pose.psi_z]

    def ik_program(self, branch: int = +1):
        prog = Program("ik", list(X), PARAMS)
        limbs = self.limbs(prog, self.pose(prog))
        ang = self.angles(prog, limbs, branch)
        return prog, {"Delta": limbs.Delta, "R2": limbs.R2, "theta": ang.theta, "phi": ang.phi}

    def foot_program(self):
        prog, F, _ = self.foot_jacobian_program()
        prog.name = "foot"
        return prog, F

    def foot_jacobian_program(self):
        """F(x) and dF/dx, and the step of Newton's method for the exact foot inverse:
        dF/dx dx = F(x) - target (Cramer; target = the foot point, inputs F_t)."""
        prog = Program("foot_newton", list(X) + list(FOOT_TARGET), PARAMS)
        prog.groups = {"x": X, "foot": FOOT_TARGET}
        F, J = self.add_foot(prog, self.pose(prog))
        prog.block("Newton step for the foot: dF/dx dx = F - target (Cramer)")
        res = [prog.define(f"res_{a}", F[k] - FOOT_TARGET[k]) for k, a in enumerate("xyz")]
        prog.solve3("dx", J, res, prog.determinant3("newton", J))
        return prog, F, J

    def fk_program(self):
        """Loop equations f_i(theta, x) at fixed theta (ct_i, st_i = cos, sin theta_i
        are inputs), their Jacobian df/dx and the step of Newton's method,
        df/dx dx = f (Cramer)."""
        ct = sp.symbols("ct_1:4", real=True)
        st = sp.symbols("st_1:4", real=True)
        prog = Program("fk_newton", list(X) + list(ct) + list(st), PARAMS)
        prog.groups = {"x": X, "cos_theta": ct, "sin_theta": st}
        limbs = self.limbs(prog, self.pose(prog))
        f, J = self.add_loop_jacobian(prog, limbs, ct, st)
        prog.block("Newton step for the forward kinematics: J_x dx = f (Cramer)")
        prog.solve3("dx", J, f, prog.determinant3("newton", J))
        return prog, (ct, st), f, J


@dataclass
class Pose:
    """The platform pose's steps: the task angles' cosines and sines, the reduced
    constraint P_z cos + Q_z sin = 0 and its norm N_z, psi_z's cosine and sine, the
    rotation's first two columns u, v, O7x, O7y, and psi_z itself if asked for."""

    cx: sp.Symbol
    sx: sp.Symbol
    cy: sp.Symbol
    sy: sp.Symbol
    P: sp.Symbol
    Q: sp.Symbol
    N: sp.Symbol
    cz: sp.Symbol
    sz: sp.Symbol
    u: list
    v: list
    O7x: sp.Symbol
    O7y: sp.Symbol
    psi_z: sp.Symbol | None = None

    def tilt(self) -> sp.Matrix:
        """M = Rx(psi_x) Ry(psi_y), in terms of the named sines and cosines."""
        return rot_x(self.cx, self.sx) * rot_y(self.cy, self.sy)

    def foot(self) -> sp.Matrix:
        """F = O7 + R (0, 0, -leg) = O7 - leg w, w = (s_y, -s_x c_y, c_x c_y)."""
        w = self.tilt() * sp.Matrix([0, 0, 1])
        return sp.Matrix([self.O7x, self.O7y, z]) - leg * w


@dataclass
class Limbs:
    """Per limb (lists of 3 steps): S_i in its plane (r_i, z_i), the loop equation's
    coefficients A_i, B_i, C_i, the discriminant Delta_i and R2_i = A_i^2 + B_i^2."""

    r: list
    z: list
    A: list
    B: list
    C: list
    Delta: list
    R2: list


@dataclass
class Angles:
    """Per limb: cos, sin of theta_i and phi_i, E_i = df_i/dtheta_i, the angles, and
    cd_i = cos(theta_i - phi_i); ``differences`` rewrites the products of the links'
    cosines and sines into cd_i and E_i / (2 l1 l2)."""

    ct: list
    st: list
    E: list
    cp: list
    sp: list
    theta: list
    phi: list
    cd: list
    differences: dict


def foot_ik_approx_program():
    """The report's foot-to-task mapping, adapted to these frames (an approximation):
    O7z = F_z + leg; psi_x = atan(F_y / h), psi_y = atan(-F_x / h), h = -(F_z + leg).
    Written as atan2 of (F_y, h) and (-F_x, h), the same for h > 0 (the caller's
    guard), each pair scaled by 1/n, n = max(|F_y|, h, 2^-120) (and |F_x| for the
    second): finite where 1/h would overflow, and within the range where the C's
    atan2 keeps full precision (largest argument 1, or at least 2^-954 below
    n = 2^-120; 1/n is finite in float and double)."""
    Fx, Fy, Fz = foot_sym
    prog = Program("foot_ik_approx", list(foot_sym), PARAMS)
    prog.guard([Fz + leg < 0], "E_UNREACHABLE", "the mapping needs the platform below the base")
    prog.block("report mapping (approximate)")
    z0 = prog.define("z0", Fz + leg)
    h = prog.define("h", -z0)
    n_h = prog.define("n_h", sp.Max(h, sp.Integer(2) ** -120))
    n_x = prog.define("n_x", sp.Max(sp.Abs(Fy), n_h))
    n_y = prog.define("n_y", sp.Max(sp.Abs(Fx), n_h))
    px = prog.define("psi_x0", sp.atan2(Fy / n_x, h / n_x))
    py = prog.define("psi_y0", sp.atan2(-Fx / n_y, h / n_y))
    return prog, [z0, px, py]


def home_z() -> sp.Expr:
    """Documented home pose: mid-stroke of the untilted platform, x = (z_home, 0, 0),
    z_home = -(sqrt((l1+l2)^2 - (b-p)^2) + sqrt(max(0, (l2-l1)^2 - (b-p)^2))) / 2."""
    outer = sp.sqrt((l1 + l2) ** 2 - (b - p) ** 2)
    inner = sp.sqrt(sp.Max(0, (l2 - l1) ** 2 - (b - p) ** 2))
    return -(outer + inner) / 2


# --- the robot: a leg's base frame on the body ------------------------------------------
BODY = sp.symbols("body_x body_y body_z body_roll body_pitch body_yaw", real=True)   # the body in the world
FOOT_WORLD = sp.symbols("Fw_x Fw_y Fw_z", real=True)                   # a foot centre in the world [m]
MOUNT = sp.symbols("mount_x mount_y mount_z", real=True)              # a leg's base frame origin, body frame [m]
MOUNT_YAW = sp.Symbol("mount_yaw", real=True)                          # its yaw about the body's z axis [rad]


def body_rotation(roll, pitch, yaw) -> sp.Matrix:
    """The body's orientation in the world, R = Rz(yaw) Ry(pitch) Rx(roll) (roll about
    the body's forward axis x, then pitch, then yaw about the world's vertical)."""
    return rot_z(sp.cos(yaw), sp.sin(yaw)) * rot_y(sp.cos(pitch), sp.sin(pitch)) * rot_x(sp.cos(roll), sp.sin(roll))


def leg_frame_program():
    """A foot centre given in the world, in the base frame of one leg: the body at
    (position, R) in the world, the leg's base frame at ``mount`` turned by
    ``mount_yaw`` about the body's z axis,

        F_leg = Rz(mount_yaw)^T (R^T (F_world - position) - mount)."""
    prog = Program("leg_frame", list(BODY) + list(FOOT_WORLD) + list(MOUNT) + [MOUNT_YAW], ())
    prog.groups = {"body": BODY, "foot": FOOT_WORLD, "mount": MOUNT, "yaw": (MOUNT_YAW,)}
    prog.block("the body's orientation R = Rz(yaw) Ry(pitch) Rx(roll)")
    (cr, sr), (cp, spi), (cy, sy) = [(prog.define(f"c_{a.name}", sp.cos(a)), prog.define(f"s_{a.name}", sp.sin(a)))
                                     for a in BODY[3:]]
    cm, sm = prog.define("c_mount", sp.cos(MOUNT_YAW)), prog.define("s_mount", sp.sin(MOUNT_YAW))
    prog.block("the foot in the body frame, R^T (F - position) = Rx^T Ry^T Rz^T (F - position), "
               "then in the leg's base frame")
    d = [prog.define(f"dw_{a}", FOOT_WORLD[k] - BODY[k]) for k, a in enumerate("xyz")]
    # one plane rotation at a time (30 operations where the product R^T takes 51)
    yx, yy = prog.define("qy_x", cy * d[0] + sy * d[1]), prog.define("qy_y", cy * d[1] - sy * d[0])
    px, pz = prog.define("qp_x", cp * yx - spi * d[2]), prog.define("qp_z", spi * yx + cp * d[2])
    ry, rz = prog.define("qr_y", cr * yy + sr * pz), prog.define("qr_z", cr * pz - sr * yy)
    q = [prog.define(f"qb_{a}", v - MOUNT[k]) for k, (a, v) in enumerate(zip("xyz", (px, ry, rz)))]
    F = [prog.define("F_leg_x", cm * q[0] + sm * q[1]), prog.define("F_leg_y", cm * q[1] - sm * q[0]), q[2]]
    return prog, F


def home_program():
    prog = Program("home", [], PARAMS)
    prog.block("home pose: mid-stroke of the untilted platform")
    prog.define("z_home", home_z())
    return prog, [prog.step("z_home")]


# --- numeric checks used by the generator before it writes anything ---------------
def numeric(prog: Program, outputs, params=PARAMS, inputs=None):
    """A numpy function (params, *inputs) -> list of outputs, evaluating the steps
    the outputs need in order (one generated Python function, vectorised);
    ``inputs``: the program inputs it takes (default all)."""
    from sympy.printing.numpy import NumPyPrinter
    printer = NumPyPrinter({"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": False})
    prog = prog.pruned(outputs)
    names = [str(s) for s in list(params) + list(prog.inputs if inputs is None else inputs)]
    lines = [f"def _f({', '.join(names)}):"]
    for blk in prog.blocks:
        for sym, expr in blk.steps:
            lines.append(f"    {sym} = {printer.doprint(expr)}")
    lines.append(f"    return [{', '.join(printer.doprint(sp.sympify(o)) for o in outputs)}]")
    import functools
    env = {"numpy": np, "reduce": functools.reduce,
           **{n: getattr(np, n) for n in ("sin", "cos", "sqrt", "arctan2", "arctan", "fmax", "amax", "maximum", "abs")}}
    exec("\n".join(lines), env)              # noqa: S102 (our own generated source)
    fn = env["_f"]

    def run(param_values, *inputs):
        outs = fn(*param_values, *inputs)
        if not inputs:
            return outs
        shape = np.broadcast(*inputs).shape           # constant outputs broadcast too
        return [np.broadcast_to(np.asarray(o, dtype=float), shape) for o in outs]
    return run


def check_workspace(geometry: Geometry, kin: Kinematics | None = None) -> None:
    """Reject a geometry whose reachable workspace is empty (no task point with
    z < 0 and |psi| < pi/2 at which all three limbs can close)."""
    kin = kin or Kinematics(Layout.of(geometry))
    prog, out = kin.ik_program()
    run = numeric(prog.pruned(out["Delta"]), out["Delta"])
    reach = geometry.l1 + geometry.l2 + geometry.p + geometry.b
    zs = np.linspace(-reach, 0.0, 241)[1:-1]
    ang = np.linspace(-1.2, 1.2, 25)
    Z, PX, PY = (a.ravel() for a in np.meshgrid(zs, ang, ang, indexing="ij"))
    with np.errstate(all="ignore"):
        D = np.array(run(geometry.params(), Z, PX, PY))
    if not np.any(np.all(D >= 0.0, axis=0)):
        raise GeometryError("l1, l2, b, p", "empty workspace: no task point (z < 0, |psi| < 1.2 rad) "
                            "lets all three limbs close (Delta_i >= 0)", geometry.source)
