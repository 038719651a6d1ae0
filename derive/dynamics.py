"""Inverse dynamics by Lagrange's equations with multipliers.

Pure: SymPy expressions and programs out. The formulation (docs/dynamics.md):

* generalised coordinates q = (theta_1..3, phi_1..3, O7x, O7y, O7z, psi_x, psi_y, psi_z);
* 9 constraints Gamma = S_i(chain: theta_i, phi_i) - S_i(platform: O7, psi), i = 1..3;
* kinetic energy of each lower link (m1, COM at d1 along it, i1 about its COM), upper
  link (m2, d2, i2) and the platform body (mp, COM at dp along w, principal inertia
  ip in the body axes u, v, w) with the BODY-frame angular velocity w_b
  (R^T Rdot = [w_b]x); potential energy m g z_G of each;
* L_n = d/dt dL/dqdot_n - dL/dq_n, n = 1..12 (lagrange_terms), evaluated by the code in
  the equal projected Newton-Euler form (newton_euler_terms);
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
from .program import DYN_TOL, Program
from . import velocity as vel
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
TM = sp.symbols("tau_m1:4", real=True)              # measured actuator torques [N m] (pmleg_foot_force)
#: Title prefixes of the blocks only the foot force from measured torques needs, and
#: of those only the multipliers need (not the torques).
FOOT_FORCE_ONLY = "foot force only"
MULTIPLIERS_ONLY = "multipliers only"
#: Title prefix of the task-space inertia's blocks (add_mass_matrix), which the mass
#: matrix and the forward dynamics share (derive/emit.py SHARED: one C function).
INERTIA = "inertia"


#: Results of pure rewritings by their arguments (time derivatives, add_lagrange's
#: maps): the dynamics program and the shared core build the same Lagrange terms.
_MEMO: dict = {}


def _time_derivative(expr):
    key = ("d/dt", expr)
    if key not in _MEMO:
        _MEMO[key] = sum(sp.diff(expr, q) * qd for q, qd in zip(Q, QD)) + \
            sum(sp.diff(expr, qd) * qdd for qd, qdd in zip(QD, QDD))
    return _MEMO[key]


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


def link_centres(i: int):
    """Centres of mass of limb i's lower and upper links in their limb plane, each as
    (rho, zeta): the point rho e_i + zeta z (e_i the plane's unit radial vector)."""
    ct, st, cp, sp_ = sp.cos(TH[i]), sp.sin(TH[i]), sp.cos(PH[i]), sp.sin(PH[i])
    return ((kin.b + kin.d1 * ct, -kin.d1 * st),
            (kin.b + kin.l1 * ct + kin.d2 * cp, -kin.l1 * st - kin.d2 * sp_))


def platform_centre() -> sp.Matrix:
    """Centre of mass of the platform body: G = O7 + R (0, 0, dp)."""
    return sp.Matrix(O7) + platform_rotation() * sp.Matrix([0, 0, kin.dp])


def platform_inertia() -> sp.Matrix:
    """The platform body's principal inertia in its body axes u, v, w."""
    return sp.diag(kin.ip_xx, kin.ip_yy, kin.ip_zz)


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
        for (rho, zeta), m, inertia, rate, name in zip(link_centres(i), (kin.m1, kin.m2), (kin.i1, kin.i2),
                                                       (QD[i], QD[3 + i]), ("lower", "upper")):
            pos = rho * k.e[i] + zeta * zhat
            v = vel(pos)
            T.append(sp.Rational(1, 2) * m * (v.T * v)[0] + sp.Rational(1, 2) * inertia * rate ** 2)
            V.append(m * kin.grav * pos[2])
            names.append(f"{name} link {i + 1}")
    G = platform_centre()
    v = vel(G)
    wb = body_angular_velocity()
    I = platform_inertia()
    T.append(sp.Rational(1, 2) * kin.mp * (v.T * v)[0] + sp.Rational(1, 2) * (wb.T * I * wb)[0])
    V.append(kin.mp * kin.grav * G[2])
    names.append("platform body")
    return Energies(T, V, names)


def _energies(k: Kinematics) -> Energies:
    """energies(k), derived once per layout (shared: do not modify)."""
    key = ("energies", tuple(map(float, k.layout.limb_angles_deg)), tuple(map(float, k.layout.platform_angles_deg)))
    if key not in _MEMO:
        _MEMO[key] = energies(k)
    return _MEMO[key]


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


def _time_derivative_vec(v: sp.Matrix) -> sp.Matrix:
    return v.applyfunc(_time_derivative)


def newton_euler_terms(k: Kinematics, name=None) -> list:
    """The same L_n as lagrange_terms, in the projected Newton-Euler form

        L_n = sum_b m_b (dr_b/dq_n) . (a_b + g z) + (dw_b/dqdot_n) . (I_b alpha_b + w_b x I_b w_b)

    (Lagrange's equations of each body: T_b = 1/2 m_b v_b.v_b + 1/2 w_b.I_b w_b, with v_b
    and w_b linear in qdot). The bodies' accelerations and the platform's angular
    velocity, acceleration and moment are pieces of their own: ``name(label, expr)``,
    if given, turns each into a named quantity (a program step) and returns what
    stands for it, so that the 12 terms share them instead of expanding them; without
    it the terms are plain expressions in Q, QD, QDD (for checking)."""
    name = name or (lambda label, e: e)
    zhat = sp.Matrix([0, 0, 1])
    L = [sp.Integer(0)] * 12

    def vec(label, v):
        return sp.Matrix([name(f"{label}_{a}", v[j]) for j, a in enumerate("xyz")])

    def add_body(label, r, m):
        J = r.jacobian(Q)
        a = vec(f"a_{label}", _time_derivative_vec(J * sp.Matrix(QD)))
        F = m * (a + kin.grav * zhat)
        for n in range(12):
            if any(J[:, n]):
                L[n] += (J[:, n].T * F)[0]

    def add_planar_body(rho, zeta, m):
        """A link moving in its limb plane, at rho e + zeta z (e the plane's unit radial
        vector, constant and normal to z): a . J = a_rho J_rho + a_zeta J_zeta."""
        Jr, Jz = [sp.Matrix([c]).jacobian(Q) for c in (rho, zeta)]
        a_r = _time_derivative((Jr * sp.Matrix(QD))[0])
        a_z = _time_derivative((Jz * sp.Matrix(QD))[0])
        for n in range(12):
            if Jr[0, n] != 0 or Jz[0, n] != 0:
                L[n] += m * (Jr[0, n] * a_r + Jz[0, n] * (a_z + kin.grav))

    for i in range(3):
        (lower, upper) = link_centres(i)
        add_planar_body(*lower, kin.m1)
        L[i] += kin.i1 * QDD[i]
        add_planar_body(*upper, kin.m2)
        L[3 + i] += kin.i2 * QDD[3 + i]
    add_body("G", platform_centre(), kin.mp)
    wb = body_angular_velocity()
    E = wb.jacobian(QD)
    w = vec("omega_b", wb)                                   # body frame
    al = vec("alpha_b", _time_derivative_vec(wb))
    I = platform_inertia()
    M = vec("M_b", I * al + w.cross(I * w))                  # Euler's equations: the moment needed
    for n in range(12):
        if any(E[:, n]):
            L[n] += (E[:, n].T * M)[0]
    return L


def _trig_map(pos: vel.Position):
    """Generic-coordinate trig functions -> the program's named steps."""
    pose, ang = pos.pose, pos.angles
    m = {sp.cos(PS[0]): pose.cx, sp.sin(PS[0]): pose.sx, sp.cos(PS[1]): pose.cy, sp.sin(PS[1]): pose.sy,
         sp.cos(PS[2]): pose.cz, sp.sin(PS[2]): pose.sz}
    for i in range(3):
        m[sp.cos(TH[i])], m[sp.sin(TH[i])] = ang.ct[i], ang.st[i]
        m[sp.cos(PH[i])], m[sp.sin(PH[i])] = ang.cp[i], ang.sp[i]
    return m


def _unit_pairs(trig: dict) -> list:
    """The (cos, sin) steps of each angle of the trig map: c^2 + s^2 = 1 for each."""
    return [(trig[sp.cos(q)], trig[sp.sin(q)]) for q in list(PS) + list(TH) + list(PH)]


def _pythagoras(expr, pairs):
    """``expr`` with s^2 = 1 - c^2 for every (cos, sin) pair, expanded: the terms
    that differ only by c^2 and s^2 collapse (fewer operations, the same value where
    the angles' cosines and sines are consistent, as they are at the solution)."""
    sq = {s: c for c, s in pairs}

    def rule(e):
        n = int(e.exp)
        return (1 - sq[e.base] ** 2) ** (n // 2) * e.base ** (n % 2)
    out = expr.replace(lambda e: e.is_Pow and e.base in sq and e.exp.is_Integer and e.exp >= 2, rule)
    return sp.expand(out)


def dynamics_program(k: Kinematics):
    """From (x, xdot, xddot, f): the kinematics, J_x, q, qdot, qddot (the steps the
    velocity functions share), then L_n and the multiplier system solved in closed
    form (_multiplier_system, add_solutions: the 3 x 3 systems by Cramer's rule as steps)."""
    prog = Program("dynamics", list(X) + list(XD) + list(XDD) + list(FF) + list(TM), PARAMS)
    prog.groups = {"x": X, "xd": XD, "xdd": XDD, "f_foot": FF, "tau": TM}
    pos = vel.add_position(k, prog, need_psi_z=True)
    q_steps = vel.coordinates(pos)
    Jx, _ = vel._jacobian_steps(k, prog, pos)
    qd, qdd = vel.add_rates(k, prog, q_steps)
    L, mapped = add_lagrange(k, prog, pos, qd, qdd)
    vel.type1_guard(prog, pos)        # the rates and L_n divide by E_i: not at type 1
    red = _multiplier_system(k, prog, pos, L, Jx, mapped, q_steps)
    sol = add_solutions(prog, red, L)
    red.pop("multipliers")
    return prog, {"E": pos.angles.E, "R2": pos.limbs.R2, "Delta": pos.limbs.Delta,
                  "L": L, "q": q_steps, "qd": qd, "qdd": qdd, **red, **sol}


def _mapper(pos: vel.Position, values=None):
    """The map that rewrites an expression in q (and the rates ``values`` gives)
    in terms of a program's steps: the angles' cosines and sines, O7, the rates;
    then c^2 + s^2 = 1 applied (_pythagoras)."""
    trig = _trig_map(pos)
    values = dict(values or {}) | {O7[0]: pos.pose.O7x, O7[1]: pos.pose.O7y, O7[2]: kin.z}
    pairs = _unit_pairs(trig)
    context = (tuple(trig.items()), tuple(values.items()))

    def mapped(expr):
        key = ("mapped", expr, context)
        if key not in _MEMO:
            out = sp.expand(sp.expand_trig(expr)).xreplace(trig).xreplace(values)
            left = out.free_symbols & set(Q)
            if left:
                raise ValueError(f"coordinates left outside trig functions: {sorted(map(str, left))}")
            _MEMO[key] = _pythagoras(out, pairs)
        return _MEMO[key]
    return mapped


def add_lagrange(k: Kinematics, prog: Program, pos: vel.Position, qd, qdd):
    """The Lagrange terms L_n as steps of ``prog`` (after the rates; level ``lagrange``),
    in the projected Newton-Euler form with the platform's a_G, w_b, alpha_b, M_b as
    steps of their own, and the map that rewrites an expression in q, qdot, qddot in
    terms of the program's steps."""
    mapped = _mapper(pos, dict(zip(QD, qd)) | dict(zip(QDD, qdd)))
    prog.block("Lagrange terms L_n = d/dt dL/dqdot_n - dL/dq_n (projected Newton-Euler)", level="lagrange")

    def name(label, expr):
        return prog.named(label, mapped(expr))
    rates = [r for r in list(qd) + list(qdd) if isinstance(r, sp.Symbol)] + [kin.grav]

    def grouped(expr):
        """By the rates and gravity, each coefficient factored: the limbs' cos(theta - phi)
        and sin(theta - phi) then appear as such, and become cd_i and E_i / (2 l1 l2)."""
        key = ("grouped", expr, tuple(rates), tuple(pos.angles.differences.items()))
        if key not in _MEMO:
            terms = sp.collect(sp.expand(expr), rates, evaluate=False)
            _MEMO[key] = sp.Add(*[sp.factor(c) * m for m, c in terms.items()]).xreplace(pos.angles.differences)
        return _MEMO[key]
    L = [prog.define(f"L_{n + 1}", grouped(mapped(e))) for n, e in enumerate(newton_euler_terms(k, name))]
    return L, mapped


def _multiplier_system(k: Kinematics, prog: Program, pos: vel.Position, L, Jx, mapped, q_steps) -> dict:
    """Lagrange's equations with multipliers, sum_k lambda_k dGamma_k/dq_n = L_n - Q_n,
    solved in closed form in each limb's orthonormal basis (t_i, w_i, n_i):
    t_i = dGamma_i/dphi_i / l2 (in the limb plane, across the upper link), w_i = t_i x n_i
    (along the upper link), n_i the limb-plane normal.

    * Row phi_i reads l2 t_i . lambda_i = L_phi_i (the foot does not move with phi), so
      lambda_i = mu_i t_i + kappa_i w_i + nu_i n_i with mu_i = L_phi_i / l2.
    * The 6 platform rows are W_k kappa + W_n nu = b, b_n = L_n - Q_n - sum_i mu_i
      dGamma_i/dq_n . t_i, with W_k[n][i] = dGamma_i/dq_n . w_i, W_n[n][i] = dGamma_i/dq_n . n_i
      (forces along the six constraint lines). Multiplied by the platform's task motions
      Gp = d(pose)/dx (6 x 3), the nu terms vanish: Gp^T W_n = -(dS_i/dx . n_i) = 0 because
      n_i . S_i = 0 for every x. With dGamma_i/dpose Gp = -dS_i/dx this leaves K kappa = c:
      K[j][i] = -dS_i/dx_j . w_i = -J_x[i][j] / (2 l2) (df_i/dS_i = 2 l2 w_i^T; singular
      exactly at type 2), c_j = Gp_j . L_pose + sum_i mu_i dS_i/dx_j . t_i - dF/dx_j . f.
    * tau_i = L_theta_i - dGamma_i/dtheta_i . lambda_i = L_theta_i - gt_i mu_i - gw_i kappa_i
      (dGamma_i/dtheta_i lies in the limb plane, so nu_i drops out).
    * nu, only for the multipliers: the rest W_n nu = b - W_k kappa is consistent, so
      three of its rows suffice: O7x, O7y and psi_z, whose W_n is the Jacobian of the
      plane constraints n_i . S_i = 0 in (O7x, O7y, psi_z), regular wherever the
      parasitic motion is determined (N_z > 0).
    * The foot force from measured torques (pmleg_foot_force): each tau_i gives kappa_i
      (gw_i != 0 away from type 1), then (dF/dx)^T f = c(f = 0) - K kappa."""
    G = constraints(k).jacobian(Q)

    named = prog.named

    def gcol(i, n):
        return [named(f"G_{3 * i + r + 1}_{n + 1}", mapped(G[3 * i + r, n])) for r in range(3)]

    prog.block("upper-link forces mu_i = lambda_i . t_i and the actuated rows' gt_i, gw_i (in the limb planes)")
    zhat = sp.Matrix([0, 0, 1])

    def planar(i, v):
        """In-plane coordinates (along e_i, along z) of a vector v of limb plane i."""
        return sp.expand((k.e[i].T * v)[0]), sp.expand(v[2])

    T, Wv, mu, gt, gw = [], [], [], [], []
    for i in range(3):
        t = sp.Matrix([mapped(G[3 * i + r, 3 + i]) for r in range(3)]) / kin.l2
        T.append(planar(i, t))
        Wv.append(planar(i, t.cross(k.n[i])))
        mu.append(prog.define(f"mu_{i + 1}", L[3 + i] / kin.l2))
        ga = planar(i, sp.Matrix([mapped(G[3 * i + r, i]) for r in range(3)]))
        dot = [sp.factor(ga[0] * b[0] + ga[1] * b[1]).xreplace(pos.angles.differences) for b in (T[i], Wv[i])]
        gt.append(named(f"gt_{i + 1}", dot[0]))
        gw.append(named(f"gw_{i + 1}", dot[1]))
    pose = q_steps[6:]
    Gp = prog.derivative(pose, list(X), "task motions of the platform Gp = d(pose)/dx (forward mode)")
    # dS_i/dx . t_i = t_e dr_i/dx + t_z dz_i/dx (t_i in limb plane i); dr_i/dx, dz_i/dx are J_x's
    dRZ = prog.derivative([v for i in range(3) for v in (pos.limbs.r[i], pos.limbs.z[i])], list(X),
                          "motion of the spherical joints in their planes dr_i/dx, dz_i/dx")
    F = pos.pose.foot()
    dF = prog.derivative(list(F), list(X), "foot motion dF/dx (forward mode)")
    prog.block("platform rows on the task motions: K kappa = c")
    K = [[named(f"K_{j + 1}_{i + 1}", -Jx[i][j] / (2 * kin.l2)) for i in range(3)] for j in range(3)]
    dFT = [[named(f"dF_{a + 1}_{j + 1}", dF[a, j]) for a in range(3)] for j in range(3)]
    c = [named(f"c_{j + 1}", sum(Gp[n, j] * L[6 + n] for n in range(6))
               + sum(mu[i] * (T[i][0] * dRZ[2 * i, j] + T[i][1] * dRZ[2 * i + 1, j]) for i in range(3))
               - sum(dFT[j][a] * FF[a] for a in range(3))) for j in range(3)]
    JFq = foot_jacobian_q()
    for a in range(3):
        if any(not JFq[a, m].is_zero for m in range(6)):
            raise ValueError("the foot moves with theta or phi: the limb rows need the foot force too")

    def multipliers(kappa):
        """lambda_i = mu_i t_i + kappa_i w_i + nu_i n_i (blocks of their own, after the
        torques': only pmleg_inverse_dynamics_multipliers evaluates them), nu from the
        rows O7x, O7y, psi_z of W_n nu = b - W_k kappa."""
        prog.block(f"{MULTIPLIERS_ONLY}: the bases in base coordinates; platform rows O7x, O7y, psi_z of W_k, W_n, b")
        T3, W3, Nv = [], [], []
        for i in range(3):
            for store, (ve, vz), label in ((T3, T[i], "tl"), (W3, Wv[i], "wl")):
                v = ve * k.e[i] + vz * zhat
                store.append([named(f"{label}_{i + 1}_{a}", sp.expand(v[r])) for r, a in enumerate("xyz")])
            Nv.append(list(k.n[i]))
        Wk, Wn, b = [], [], []
        for n in (6, 7, 11):
            cols = [gcol(i, n) for i in range(3)]
            Wk.append([named(f"Wk_{n - 5}_{i + 1}", sum(cols[i][r] * W3[i][r] for r in range(3))) for i in range(3)])
            Wn.append([named(f"Wn_{n - 5}_{i + 1}", sum(cols[i][r] * Nv[i][r] for r in range(3))) for i in range(3)])
            Qf = sum(FF[a] * mapped(JFq[a, n]) for a in range(3))
            b.append(named(f"b_{n - 5}", L[n] - Qf - sum(mu[i] * sum(cols[i][r] * T3[i][r] for r in range(3))
                                                          for i in range(3))))
        prog.block(f"{MULTIPLIERS_ONLY}: nu from W_n nu = b - W_k kappa (Cramer), the multipliers lambda_i")
        rest = [named(f"bn_{j + 1}", b[j] - sum(Wk[j][i] * kappa[i] for i in range(3))) for j in range(3)]
        nu = prog.solve3("nu", Wn, rest, prog.determinant3("Wn", Wn))
        lam = [prog.define(f"lambda_{i + 1}_{a}", mu[i] * T3[i][r] + kappa[i] * W3[i][r] + nu[i] * Nv[i][r])
               for i in range(3) for r, a in enumerate("xyz")]
        return {"b": b, "Wk": Wk, "Wn": Wn, "tl": T3, "wl": W3, "nl": Nv, "nu": nu, "lambda": lam}
    return {"K": K, "c": c, "dFT": dFT, "mu": mu, "gt": gt, "gw": gw, "multipliers": multipliers}


def type2_measure(prog: Program, name: str, M, det) -> sp.Symbol:
    """The unit-free type-2 measure of a 3 x 3 matrix whose rows are the task
    coordinates' (z, psi_x, psi_y) as step ``m_<name>``: |det(D M)| over the product of
    the column norms of D M, D = diag(l1 + l2, 1, 1) (z in the units of the tilts),
    in [0, 1], 0 where M is singular (docs/velocity.md); ``det`` = det(M)."""
    span = kin.l1 + kin.l2
    m = sp.Matrix(M)
    norms = [(span * m[0, j]) ** 2 + m[1, j] ** 2 + m[2, j] ** 2 for j in range(3)]
    h = prog.define(f"h_{name}", norms[0] * norms[1] * norms[2])      # one square root of the product
    return prog.define(f"m_{name}", span * sp.Abs(det) / sp.sqrt(h))


def add_solutions(prog: Program, red: dict, L) -> dict:
    """The multiplier system's solutions as steps: kappa from K kappa = c and the
    torques tau_i = L_theta_i - gt_i mu_i - gw_i kappa_i; the foot force the measured
    torques tau_m imply (each gives kappa_i, then (dF/dx)^T f = c - K kappa with c at
    the foot force the caller gives, zero for pmleg_foot_force); the multipliers."""
    K, c, dFT, mu, gt, gw = (red[key] for key in ("K", "c", "dFT", "mu", "gt", "gw"))
    prog.block("type-2 measure of the multiplier system K")
    det_K = prog.determinant3("K", K)
    m_K = type2_measure(prog, "K", K, det_K)
    prog.guard([m_K > DYN_TOL], "E_SINGULAR", "type 2: the multiplier system is singular (the platform cannot be held)")
    prog.block("kappa_i (force along upper link i) from K kappa = c (Cramer)")
    kappa = prog.solve3("kappa", K, c, det_K)
    prog.block("actuator torques tau_i = L_theta_i - gt_i mu_i - gw_i kappa_i")
    tau = [prog.define(f"tau_{i + 1}", L[i] - gt[i] * mu[i] - gw[i] * kappa[i]) for i in range(3)]
    prog.block(f"{FOOT_FORCE_ONLY}: kappa_i from the measured torques, (dF/dx)^T f = c - K kappa")
    km = [prog.define(f"km_{i + 1}", (L[i] - gt[i] * mu[i] - TM[i]) / gw[i]) for i in range(3)]
    r = [prog.define(f"r_f_{j + 1}", c[j] - sum(K[j][i] * km[i] for i in range(3))) for j in range(3)]
    det_F = prog.determinant3("dFT", dFT)
    m_F = type2_measure(prog, "dFT", dFT, det_F)
    prog.guard([m_F > DYN_TOL], "E_SINGULAR", "the foot Jacobian dF/dx is singular")
    prog.block(f"{FOOT_FORCE_ONLY}: the foot force f from (dF/dx)^T f = c - K kappa (Cramer)")
    f = prog.solve3("f_out", dFT, r, det_F)
    return {"kappa": kappa, "tau": tau, "km": km, "f_foot": f} | red["multipliers"](kappa)


def generalised_inertia(e: Energies) -> sp.Matrix:
    """M_q = d^2 T / dqdot^2 (12 x 12, symmetric): T = 1/2 qdot^T M_q qdot, T being
    quadratic in qdot."""
    key = ("M_q", tuple(e.kinetic))
    if key not in _MEMO:
        Mq = sp.zeros(12, 12)
        for T in e.kinetic:       # body by body, as a quadratic form in the few rates it moves with
            rates = [n for n, qd in enumerate(QD) if qd in T.free_symbols]
            for powers, coeff in sp.Poly(T, *[QD[n] for n in rates]).terms():
                a, b = [rates[j] for j, p in enumerate(powers) for _ in range(p)]
                if a == b:
                    Mq[a, a] += 2 * coeff
                else:
                    Mq[a, b] += coeff
                    Mq[b, a] += coeff
        _MEMO[key] = Mq.applyfunc(sp.expand)
    return _MEMO[key]


def _shortest(e, steps):
    """The shortest of: ``e`` expanded, factored (m2 l1 d2 (cp ct + sp st)), Horner in the
    program's trig steps it holds (memoised: the mass matrix and the forward dynamics
    print the same entries)."""
    trig = tuple(sorted((q for q in e.free_symbols if q in steps), key=lambda q: q.name))
    key = ("shortest", e, trig)
    if key not in _MEMO:
        _MEMO[key] = min((e, sp.factor(e)) + ((sp.horner(e, *trig),) if trig else ()), key=sp.count_ops)
    return _MEMO[key]


def add_mass_matrix(k: Kinematics, prog: Program, pos: vel.Position, q_steps, mapped):
    """The task-space inertia M = Jq^T M_q Jq as steps (after the position kinematics
    and a type-1 guard): Jq = dq/dx (12 x 3, forward mode: theta_i and phi_i from
    their limbs' closures), M_q the generalised inertia in the program's steps.
    T = 1/2 qdot^T M_q qdot = 1/2 xdot^T M xdot with qdot = Jq xdot. Returns (M rows,
    Jq); M is symmetric, positive definite where Jq has full rank (always: Jq holds
    the identity in its rows z, psi_x, psi_y) and the leg has mass."""
    Jq = prog.derivative(q_steps, list(X), f"{INERTIA}: task motions of the coordinates Jq = dq/dx (forward mode)")
    Mq = generalised_inertia(_energies(k))
    steps = set(prog.values)
    prog.block(f"{INERTIA}: generalised inertia M_q = d^2 T / dqdot^2 at the pose (its nonzero entries)")
    entries = {}
    for n in range(12):
        for m in range(n, 12):
            e = mapped(Mq[n, m])
            if e != 0:
                entries[n, m] = entries[m, n] = prog.named(f"Mq_{n + 1}_{m + 1}", _shortest(e, steps))
    prog.block(f"{INERTIA}: task-space inertia M = Jq^T (M_q Jq)")
    Lq = [[prog.named(f"Lq_{n + 1}_{j + 1}", sum(entries.get((n, m), 0) * Jq[m, j] for m in range(12)))
           for j in range(3)] for n in range(12)]
    M = [[None] * 3 for _ in range(3)]
    for j in range(3):
        for c in range(j, 3):
            M[j][c] = M[c][j] = prog.define(f"M_{j + 1}{c + 1}", sum(Jq[n, j] * Lq[n][c] for n in range(12)))
    return M, Jq


def mass_matrix_program(k: Kinematics):
    """The task-space inertia M(x) (T = 1/2 xdot^T M xdot)."""
    prog = Program("mass_matrix", list(X), PARAMS)
    pos = vel.add_position(k, prog, need_psi_z=True)
    vel.type1_guard(prog, pos)          # Jq divides by E_i
    M, _ = add_mass_matrix(k, prog, pos, vel.coordinates(pos), _mapper(pos))
    return prog, {"E": pos.angles.E, "R2": pos.limbs.R2, "M": [e for row in M for e in row]}


def forward_dynamics_program(k: Kinematics):
    """The task acceleration under actuator torques tau and the foot force f:
    Lagrange's equations with multipliers projected on the task motions Jq (the
    constraint forces do no work on them: dGamma/dq Jq = 0),

        M xddot = J^T tau + (dF/dx)^T f - Jq^T L(xddot = 0),

    L_n the Lagrange terms (linear in qddot = Jq xddot + Jqdot xdot, so Jq^T L =
    M xddot + Jq^T L(xddot = 0)), J = dtheta/dx (the first rows of Jq). Evaluated
    with the input xddot at 0 (the C and CasADi functions fix it); the 3 x 3 system
    by Cramer's rule. No multiplier is solved for: defined through type 2, where
    the inverse dynamics is not."""
    prog = Program("forward_dynamics", list(X) + list(XD) + list(XDD) + list(FF) + list(TM), PARAMS)
    prog.groups = {"x": X, "xd": XD, "xdd": XDD, "f_foot": FF, "tau": TM}
    pos = vel.add_position(k, prog, need_psi_z=True)
    q_steps = vel.coordinates(pos)
    qd, qdd = vel.add_rates(k, prog, q_steps)
    L, mapped = add_lagrange(k, prog, pos, qd, qdd)
    vel.type1_guard(prog, pos)
    M, Jq = add_mass_matrix(k, prog, pos, q_steps, mapped)
    dF = prog.derivative(list(pos.pose.foot()), list(X), "foot motion dF/dx (forward mode)")
    prog.block("generalised forces on the task motions: J^T tau + (dF/dx)^T f - Jq^T L")
    r = [prog.define(f"r_x_{j + 1}", sum(Jq[i, j] * (TM[i] - L[i]) for i in range(3))
                     + sum(dF[a, j] * FF[a] for a in range(3)) - sum(Jq[n, j] * L[n] for n in range(3, 12)))
         for j in range(3)]
    prog.block("the inertia's measure det(M) / (M_11 M_22 M_33) (Hadamard: 1 diagonal, 0 singular)")
    det_M = prog.determinant3("M", M)
    prog.guard([det_M > DYN_TOL * M[0][0] * M[1][1] * M[2][2]], "E_SINGULAR",
               "the task-space inertia is singular (a leg without mass)")
    prog.block("task acceleration xddot from M xddot = r (Cramer)")
    xdd = prog.solve3("xdd_x", M, r, det_M)
    return prog, {"E": pos.angles.E, "R2": pos.limbs.R2, "M": [e for row in M for e in row], "xdd": xdd, "r": r}


KT = sp.symbols("k_th1:4", real=True)             # joint stiffnesses [N m/rad] (pmleg_foot_stiffness)


def foot_stiffness_program(k: Kinematics):
    """The Cartesian stiffness at the foot of joint stiffnesses k_theta (statics of a
    massless leg): the joints resist tau = -diag(k) dtheta, dtheta = J dx, and the foot
    force that holds a displacement dF = Jf dx balances them by virtual work,
    J^T tau + Jf^T f = 0, so f = K dF with

        K = B^T diag(k) B,   B = J Jf^-1    (symmetric; positive definite for k > 0
                                              away from type 1 and 2),

    Jf^-1 by its adjugate. Where Jf is singular (the foot cannot move in some direction:
    there the leg holds it rigidly, K is infinite) K is not finite and the function's
    output check refuses it; Jf is regular over the whole task domain of the usual
    legs (its determinant is about leg^2 cos(psi_x))."""
    prog = Program("foot_stiffness", list(X) + list(KT), PARAMS)
    prog.groups = {"x": X, "k_theta": KT}
    pos = vel.add_position(k, prog)
    _, JF = k.add_foot(prog, pos.pose)
    Jx, _ = vel._jacobian_steps(k, prog, pos)         # J = -diag(E)^-1 J_x, after the type-1 guard
    prog.block("C = J_x Jf^-1 (Jf^-1 = adj(Jf) / det(Jf)); B = J Jf^-1 = -diag(E)^-1 C")
    det = prog.determinant3("Jf", JF)
    Jf = sp.Matrix(JF)
    adj = Jf.adjugate()
    whole = prog.values[det]
    inv = [[prog.named(f"Jfi_{r + 1}{c + 1}", 1 if sp.expand(adj[r, c] - whole) == 0 else adj[r, c] / det)
            for c in range(3)] for r in range(3)]
    C = [[prog.named(f"C_{i + 1}{a + 1}", sum(Jx[i][j] * inv[j][a] for j in range(3))) for a in range(3)]
         for i in range(3)]
    w = [prog.named(f"w_{i + 1}", KT[i] / pos.angles.E[i] ** 2) for i in range(3)]
    prog.block("foot stiffness K = B^T diag(k_theta) B = sum_i k_theta_i / E_i^2 C_i^T C_i")
    K = [[None] * 3 for _ in range(3)]
    for a in range(3):
        for b in range(a, 3):
            K[a][b] = K[b][a] = prog.define(f"K_{a + 1}{b + 1}", sum(w[i] * C[i][a] * C[i][b] for i in range(3)))
    return prog, {"E": pos.angles.E, "R2": pos.limbs.R2, "K": [e for row in K for e in row]}


def energy_program(k: Kinematics):
    """Kinetic and potential energy [J] at (x, xdot), for tests and CasADi."""
    prog = Program("energy", list(X) + list(XD), PARAMS)
    pos = vel.add_position(k, prog, need_psi_z=True)
    qd = prog.tangent(vel.coordinates(pos), dict(zip(X, XD)), "velocities qdot (forward mode along xdot)")
    trig = _trig_map(pos)
    values = dict(zip(QD, qd)) | {O7[0]: pos.pose.O7x, O7[1]: pos.pose.O7y, O7[2]: kin.z}
    en = energies(k)
    prog.block("energies")
    T = prog.define("T", sp.expand(sp.expand_trig(sum(en.kinetic))).xreplace(trig).xreplace(values))
    V = prog.define("V", sp.expand(sp.expand_trig(sum(en.potential))).xreplace(trig).xreplace(values))
    return prog, {"T": [T], "V": [V]}
