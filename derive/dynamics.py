"""Inverse dynamics by Lagrange's equations with multipliers.

Pure: SymPy expressions and programs out. The formulation (docs/dynamics.md):

* generalised coordinates q = (theta_1..3, phi_1..3, O7x, O7y, O7z, psi_x, psi_y, psi_z);
* 9 constraints Gamma = S_i(chain: theta_i, phi_i) - S_i(platform: O7, psi), i = 1..3;
* kinetic energy of each lower link (m1, COM at d1 along it, i1 about its COM), upper
  link (m2, d2, i2) and the platform body (mp, COM at dp along w, principal inertia
  ip in the body axes u, v, w) with the BODY-frame angular velocity w_b
  (R^T Rdot = [w_b]x); potential energy m g z_G of each;
* L_n = d/dt dL/dqdot_n - dL/dq_n, n = 1..12;
* generalised forces: actuator torques tau_i at n = 1..3 and the foot force f (the
  force the environment exerts on the foot centre F = O7 + R (0, 0, -leg)) by virtual
  work, Q_n = f . dF/dq_n (a force and a moment on the platform);
* sum_k lambda_k dGamma_k/dq_n = L_n - Q_n: the 9 passive rows give the multipliers
  lambda (lambda_i = force the platform exerts on limb i at S_i, base frame [N]),
  the 3 actuated rows then give tau.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import kinematics as kin
from .kinematics import PARAMS, X, Kinematics, rot_x, rot_y, rot_z
from .program import Program
from .velocity import XD, XDD

# generic coordinates, rates and accelerations
TH = sp.symbols("q_th1:4", real=True)
PH = sp.symbols("q_ph1:4", real=True)
O7 = sp.symbols("q_O7x q_O7y q_O7z", real=True)
PS = sp.symbols("q_psx q_psy q_psz", real=True)
Q = list(TH) + list(PH) + list(O7) + list(PS)
QD = [sp.Symbol(f"{s.name}_d", real=True) for s in Q]
QDD = [sp.Symbol(f"{s.name}_dd", real=True) for s in Q]
FF = sp.symbols("f_x f_y f_z", real=True)          # foot force [N], base frame


def _time_derivative(expr):
    return sum(sp.diff(expr, q) * qd for q, qd in zip(Q, QD)) + \
        sum(sp.diff(expr, qd) * qdd for qd, qdd in zip(QD, QDD))


def platform_rotation(psx=PS[0], psy=PS[1], psz=PS[2]):
    return rot_x(sp.cos(psx), sp.sin(psx)) * rot_y(sp.cos(psy), sp.sin(psy)) * rot_z(sp.cos(psz), sp.sin(psz))


def body_angular_velocity():
    """w_b with R^T Rdot = [w_b]x for R = Rx(psi_x) Ry(psi_y) Rz(psi_z):
    w_b = Rz^T Ry^T e_x psi_x' + Rz^T e_y psi_y' + e_z psi_z'."""
    Ry = rot_y(sp.cos(PS[1]), sp.sin(PS[1]))
    Rz = rot_z(sp.cos(PS[2]), sp.sin(PS[2]))
    ex, ey, ez = sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, 0]), sp.Matrix([0, 0, 1])
    return Rz.T * Ry.T * ex * QD[9] + Rz.T * ey * QD[10] + ez * QD[11]


def spatial_angular_velocity():
    """The report's J_t,omega tdot: w_s = R w_b."""
    return platform_rotation() * body_angular_velocity()


@dataclass
class Energies:
    kinetic: list          # per body, expressions in Q, QD
    potential: list        # per body, expressions in Q
    names: list


def energies(k: Kinematics) -> Energies:
    """Kinetic and potential energy of the 7 bodies in the generic coordinates."""
    zhat = sp.Matrix([0, 0, 1])
    T, V, names = [], [], []

    def vel(p):
        return p.jacobian(Q) * sp.Matrix(QD)

    for i in range(3):
        e = k.e[i]
        O0 = kin.b * e
        lower = O0 + kin.d1 * (sp.cos(TH[i]) * e - sp.sin(TH[i]) * zhat)
        v = vel(lower)
        T.append(sp.Rational(1, 2) * kin.m1 * (v.T * v)[0] + sp.Rational(1, 2) * kin.i1 * QD[i] ** 2)
        V.append(kin.m1 * kin.grav * lower[2])
        names.append(f"lower link {i + 1}")
        elbow = O0 + kin.l1 * (sp.cos(TH[i]) * e - sp.sin(TH[i]) * zhat)
        upper = elbow + kin.d2 * (sp.cos(PH[i]) * e - sp.sin(PH[i]) * zhat)
        v = vel(upper)
        T.append(sp.Rational(1, 2) * kin.m2 * (v.T * v)[0] + sp.Rational(1, 2) * kin.i2 * QD[3 + i] ** 2)
        V.append(kin.m2 * kin.grav * upper[2])
        names.append(f"upper link {i + 1}")
    R = platform_rotation()
    G = sp.Matrix(O7) + R * sp.Matrix([0, 0, kin.dp])
    v = vel(G)
    wb = body_angular_velocity()
    I = sp.diag(kin.ip_xx, kin.ip_yy, kin.ip_zz)
    T.append(sp.Rational(1, 2) * kin.mp * (v.T * v)[0] + sp.Rational(1, 2) * (wb.T * I * wb)[0])
    V.append(kin.mp * kin.grav * G[2])
    names.append("platform body")
    return Energies(T, V, names)


def constraints(k: Kinematics) -> sp.Matrix:
    """Gamma (9): S_i through limb i minus S_i through the platform."""
    zhat = sp.Matrix([0, 0, 1])
    R = platform_rotation()
    rows = []
    for i in range(3):
        e = k.e[i]
        chain = kin.b * e + kin.l1 * (sp.cos(TH[i]) * e - sp.sin(TH[i]) * zhat) + \
            kin.l2 * (sp.cos(PH[i]) * e - sp.sin(PH[i]) * zhat)
        plat = sp.Matrix(O7) + kin.p * R * k.c[i]
        rows.extend(list(chain - plat))
    return sp.Matrix(rows)


def foot_jacobian_q() -> sp.Matrix:
    """dF/dq (3 x 12) for the foot centre F = O7 + R (0, 0, -leg)."""
    F = sp.Matrix(O7) + platform_rotation() * sp.Matrix([0, 0, -kin.leg])
    return F.jacobian(Q)


def lagrange_terms(e: Energies) -> list:
    """L_n = d/dt dL/dqdot_n - dL/dq_n with L = sum T - sum V."""
    L = sum(e.kinetic) - sum(e.potential)
    out = []
    for q, qd in zip(Q, QD):
        out.append(sp.expand(_time_derivative(sp.diff(L, qd)) - sp.diff(L, q)))
    return out


def _trig_map(prog: Program, k: Kinematics):
    """Generic-coordinate trig functions -> the program's named steps."""
    m = {sp.cos(PS[0]): k.cx, sp.sin(PS[0]): k.sx, sp.cos(PS[1]): k.cy, sp.sin(PS[1]): k.sy,
         sp.cos(PS[2]): k.cz, sp.sin(PS[2]): k.sz}
    for i in range(3):
        m[sp.cos(TH[i])] = prog.step(f"ct_{i + 1}")
        m[sp.sin(TH[i])] = prog.step(f"st_{i + 1}")
        m[sp.cos(PH[i])] = prog.step(f"cp_{i + 1}")
        m[sp.sin(PH[i])] = prog.step(f"sp_{i + 1}")
    return m


def _coordinates(k: Kinematics, prog: Program) -> list:
    """Add the kinematics to ``prog`` (pose, limb terms, angles, cos/sin of phi) and
    return the 12 generalised coordinates as program steps, in the order of Q."""
    k.add_trig(prog)
    k.add_parasitic(prog, need_psi_z=True)
    k.add_limbs(prog)
    k.add_angles(prog)
    return list(k.theta) + list(k.phi) + [k.O7x, k.O7y, kin.z, kin.psi_x, kin.psi_y, prog.step("psi_z")]


def dynamics_program(k: Kinematics):
    """From (x, xdot, xddot, f): q, qdot, qddot by the kinematics and its forward-mode
    tangents, then L_n, dGamma/dq and Q_n as named steps; the template solves
    dGamma/dq[passive]^T lambda = (L - Q)[passive] and tau = (L - Q)[actuated] -
    dGamma/dq[actuated]^T lambda."""
    prog = Program("dynamics", list(X) + list(XD) + list(XDD) + list(FF), PARAMS)
    q_steps = _coordinates(k, prog)
    E = [prog.step(f"E_{i + 1}") for i in range(3)]
    qd, dmap = prog.tangent(q_steps, dict(zip(X, XD)), "velocities qdot (forward mode along xdot)",
                            with_map=True)
    qd = [prog.define(f"qd_{n + 1}", v) if not (v.is_Symbol or v.is_Number) else v for n, v in enumerate(qd)]
    qdd = prog.tangent(qd, dict(zip(X, XD)) | dict(zip(XD, XDD)),
                       "accelerations qddot (forward mode along xdot, xddot)", suffix="_ddt", known=dmap)
    qdd = [prog.define(f"qdd_{n + 1}", v) if not (v.is_Symbol or v.is_Number) else v for n, v in enumerate(qdd)]
    trig = _trig_map(prog, k)
    values = dict(zip(QD, qd)) | dict(zip(QDD, qdd)) | {O7[0]: k.O7x, O7[1]: k.O7y, O7[2]: kin.z}

    def mapped(expr):
        expr = sp.expand(sp.expand_trig(expr)).xreplace(trig).xreplace(values)
        left = expr.free_symbols & set(Q)
        if left:
            raise ValueError(f"coordinates left outside trig functions: {sorted(map(str, left))}")
        return expr

    en = energies(k)
    Ls = lagrange_terms(en)
    prog.block("Lagrange terms L_n = d/dt dL/dqdot_n - dL/dq_n")
    L = [prog.define(f"L_{n + 1}", mapped(e)) for n, e in enumerate(Ls)]
    G = constraints(k).jacobian(Q)
    prog.block("constraint Jacobian dGamma_k/dq_n")
    Gq = [[G[r, c] if G[r, c].is_Number else prog.define(f"G_{r + 1}_{c + 1}", mapped(G[r, c]))
           for c in range(12)] for r in range(9)]
    prog.block("foot force as generalised force Q_n = f . dF/dq_n")
    JFq = foot_jacobian_q()
    JF = [[JFq[a, n] if JFq[a, n].is_Number else prog.define(f"JFq_{a + 1}_{n + 1}", mapped(JFq[a, n]))
           for n in range(12)] for a in range(3)]
    Qf = [sum(FF[a] * JF[a][n] for a in range(3)) for n in range(12)]
    Qf = [v if v.is_Number else prog.define(f"Qf_{n + 1}", v) for n, v in enumerate(Qf)]
    prog.block("right-hand side L_n - Q_n")
    rhs = [prog.define(f"rhs_{n + 1}", L[n] - Qf[n]) for n in range(12)]
    red = _reduced_multiplier_system(k, prog, Gq, rhs, JF)
    return prog, {"E": E, "R2": [prog.step(f"R2_{k_ + 1}") for k_ in range(3)], "Delta": k.D,
                  "rhs": rhs, "G": Gq, "JFq": JF, "Qf": Qf, "L": L, "q": q_steps, "qd": qd, "qdd": qdd, **red}


def _reduced_multiplier_system(k: Kinematics, prog: Program, Gq, rhs, JF) -> dict:
    """The 9 passive rows solved in closed form, in each limb's orthonormal basis
    (t_i, w_i, n_i): t_i = dGamma_i/dphi_i / l2 (in the limb plane, across the upper
    link), w_i = t_i x n_i (along the upper link), n_i the limb-plane normal.

    * Row phi_i reads l2 t_i . lambda_i = rhs_phi_i, so lambda_i = mu_i t_i + kappa_i w_i
      + nu_i n_i with mu_i = rhs_phi_i / l2.
    * The 6 platform rows are W_k kappa + W_n nu = b, b_n = rhs_n - sum_i mu_i
      dGamma_i/dq_n . t_i, with columns W_k[n][i] = dGamma_i/dq_n . w_i, W_n[n][i] =
      dGamma_i/dq_n . n_i (forces along the six constraint lines).
    * Multiplied by the platform's task motions Gp = d(pose)/dx (6 x 3), the nu terms
      vanish: Gp^T W_n = -(dS_i/dx . n_i) = 0 because n_i . S_i = 0 for every x. So
      K kappa = c with K = Gp^T W_k (3 x 3, K[j][i] = -dS_i/dx_j . w_i, proportional to
      J_x^T: singular exactly at type 2) and c = Gp^T b.
    * Then nu from the rest, W_n nu = b - W_k kappa (consistent; least squares with
      N = W_n^T W_n), only when the multipliers are asked for.
    * tau_i = rhs_theta_i - dGamma_i/dtheta_i . lambda_i = rhs_theta_i - gt_i mu_i - gw_i
      kappa_i (dGamma_i/dtheta_i lies in the limb plane, so n_i drops out).
    * The foot-force map T = d tau / d f: f enters b only, as -dF/dq_n (the foot does not
      move with theta or phi), so dc/df = -Gp^T (dF/dq)^T = -(dF/dx)^T."""
    def num(v):
        return sp.sympify(v)

    def col(i, n):
        return [num(Gq[3 * i + r][n]) for r in range(3)]

    def named(name, v):
        v = sp.sympify(v)
        return v if v.is_number or v.is_Symbol else prog.define(name, v)

    prog.block("multiplier bases: t_i, w_i across and along the upper links, mu_i = lambda_i . t_i")
    T, Wv, Nv, mu, gt, gw = [], [], [], [], [], []
    for i in range(3):
        t = [sp.expand(prog.values.get(g, g) / kin.l2) for g in col(i, 3 + i)]
        T.append([named(f"tl_{i + 1}_{a}", v) for v, a in zip(t, "xyz")])
        w = sp.Matrix(T[i]).cross(k.n[i])
        Wv.append([named(f"wl_{i + 1}_{a}", v) for v, a in zip(w, "xyz")])
        Nv.append(list(k.n[i]))
        mu.append(prog.define(f"mu_{i + 1}", rhs[3 + i] / kin.l2))
        ga = col(i, i)
        gt.append(named(f"gt_{i + 1}", sum(ga[r] * T[i][r] for r in range(3))))
        gw.append(named(f"gw_{i + 1}", sum(ga[r] * Wv[i][r] for r in range(3))))
    prog.block("platform rows W_k kappa + W_n nu = b")
    Wk = [[named(f"Wk_{n - 5}_{i + 1}", sum(col(i, n)[r] * Wv[i][r] for r in range(3))) for i in range(3)]
          for n in range(6, 12)]
    b = [prog.define(f"b_{n - 5}", rhs[n] - sum(mu[i] * sum(col(i, n)[r] * T[i][r] for r in range(3))
                                                 for i in range(3))) for n in range(6, 12)]
    pose = [k.O7x, k.O7y, kin.z, kin.psi_x, kin.psi_y, prog.step("psi_z")]
    Gp = prog.derivative(pose, list(X), "task motions of the platform Gp = d(pose)/dx (forward mode)")
    prog.block("platform rows on the task motions: K kappa = c (K = Gp^T W_k, c = Gp^T b)")
    K = [[named(f"K_{j + 1}_{i + 1}", sum(Gp[n, j] * Wk[n][i] for n in range(6))) for i in range(3)]
         for j in range(3)]
    c = [named(f"c_{j + 1}", sum(Gp[n, j] * b[n] for n in range(6))) for j in range(3)]
    for a in range(3):
        if any(not num(JF[a][m]).is_zero for m in range(6)):
            raise ValueError("the foot moves with theta or phi: T needs the limb rows too")
    cf = [[named(f"cf_{a + 1}_{j + 1}", -sum(Gp[n, j] * num(JF[a][6 + n]) for n in range(6))) for j in range(3)]
          for a in range(3)]
    prog.block("multipliers only: W_n and N = W_n^T W_n")
    Wn = [[named(f"Wn_{n - 5}_{i + 1}", sum(col(i, n)[r] * Nv[i][r] for r in range(3))) for i in range(3)]
          for n in range(6, 12)]
    N = [[None] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i, 3):
            N[i][j] = N[j][i] = named(f"N_{i + 1}_{j + 1}", sum(Wn[n][i] * Wn[n][j] for n in range(6)))
    return {"K": K, "c": c, "cf": cf, "b": b, "Wk": Wk, "Wn": Wn, "N": N, "tl": T, "wl": Wv, "nl": Nv,
            "mu": mu, "gt": gt, "gw": gw}


def energy_program(k: Kinematics):
    """Kinetic and potential energy [J] at (x, xdot), for tests and CasADi."""
    prog = Program("energy", list(X) + list(XD), PARAMS)
    q_steps = _coordinates(k, prog)
    qd = prog.tangent(q_steps, dict(zip(X, XD)), "velocities qdot (forward mode along xdot)")
    trig = _trig_map(prog, k)
    values = dict(zip(QD, qd)) | {O7[0]: k.O7x, O7[1]: k.O7y, O7[2]: kin.z}
    en = energies(k)
    prog.block("energies")
    T = prog.define("T", sp.expand(sp.expand_trig(sum(en.kinetic))).xreplace(trig).xreplace(values))
    V = prog.define("V", sp.expand(sp.expand_trig(sum(en.potential))).xreplace(trig).xreplace(values))
    return prog, {"T": [T], "V": [V]}
