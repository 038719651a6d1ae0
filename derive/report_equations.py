"""The report's printed equations, transcribed "as printed", and their audit.

Each entry types one equation of the report exactly as it is printed (in the
report's own symbols, mapped to pmleg's frames where they agree: see
docs/conventions.md), and names the derived quantity it claims to be. The audit
evaluates both at seeded random points and gives a verdict:

* ``identical``: equal to rounding;
* ``identical up to ...``: equal after a stated factor, sign or renaming;
* ``different``: with a numeric counterexample and the size of the difference;
* ``transcription damage``: the printed text is garbled beyond a reading (marked,
  not guessed).

Pure: expressions in, verdicts out. This module covers the velocity section
(issue 3); the derivation report extends it to the rest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from . import kinematics as kin
from .kinematics import Kinematics, Layout

psx, psy = kin.psi_x, kin.psi_y
cx, sx, cy, sy = sp.cos(psx), sp.sin(psx), sp.cos(psy), sp.sin(psy)
p, b, l1, l2 = kin.p, kin.b, kin.l1, kin.l2
Ox, Oz, th, ph = sp.symbols("O_x O_z theta phi", real=True)        # O_7j,x, O_7j,z of one limb
ca = sp.Symbol("c_alpha", real=True)                                 # cos(alpha_1i)


@dataclass
class Equation:
    label: str                 # where it is printed
    quantity: str              # what it claims to be
    printed: sp.Expr | None    # as printed (None: too garbled to transcribe)
    derived: sp.Expr | None    # pmleg's derivation of the same quantity
    variables: tuple           # symbols to sample
    factor: sp.Expr = sp.Integer(1)   # printed == factor * derived expected by the report's own scaling
    factor_note: str = ""
    rename: dict = field(default_factory=dict)    # printed symbols renamed before comparing
    alternatives: list = field(default_factory=list)   # (reading, expr): other readings of garbled print
    report_model: sp.Expr | None = None           # the same quantity from the report's own (flawed) model
    note: str = ""
    verdict: str = ""
    detail: str = ""
    worst: dict = field(default_factory=dict)


def _default_platform():
    k = Kinematics(Layout((0.0, 120.0, 240.0), (0.0, 120.0, 240.0)))
    prog, out = k.platform_program()
    O7x, O7y, psi_z = (prog.expand(s) for s in (out[0], out[1], out[5]))
    return k, O7x, O7y, psi_z


def _limb_derived():
    """The derived loop equation of one limb in terms of its (r, z): the steps
    A_i, B_i, C_i of the kinematics program, with r = O_x / c_alpha - b in the
    report's variables (O_x = rho c_alpha for a point of the limb plane)."""
    k = Kinematics(Layout((0.0, 120.0, 240.0), (0.0, 120.0, 240.0)))
    prog, _ = k.ik_program()
    r1, z1 = prog.step("r_1"), prog.step("z_1")
    f = sum(prog.values[prog.step(n)] * t for n, t in (("A_1", sp.cos(th)), ("B_1", sp.sin(th)))) \
        + prog.values[prog.step("C_1")]
    f = f.subs({prog.step("A_1"): prog.values[prog.step("A_1")], prog.step("B_1"): prog.values[prog.step("B_1")]})
    f = f.subs({r1: Ox / ca - b, z1: Oz})
    return f


def equations() -> list[Equation]:
    k, O7x, O7y, psi_z = _default_platform()
    f = _limb_derived()
    den = 1 + cx * cy
    R = kin.rot_x(cx, sx) * kin.rot_y(cy, sy) * kin.rot_z(sp.cos(psi_z), sp.sin(psi_z))   # u, v, w columns
    out = [
        Equation("psi_z (after 3.5)", "psi_z(psi_x, psi_y), default layout",
                 sp.atan(-sx * sy / (cx + cy)), psi_z, (psx, psy)),
        Equation("O7x (after 3.5)", "O7x = p (u_x - v_y) / 2, default layout",
                 p * (R[0, 0] - R[1, 1]) / 2, O7x, (psx, psy, p)),
        Equation("u_x = u_y (after 3.5)", "u_x - u_y = 0, from subtracting the O7y equations",
                 R[0, 0] - R[1, 0], sp.Integer(0), (psx, psy),
                 note="the derivation gives u_y = v_x instead (u_y - v_x vanishes identically)"),
        Equation("J_psiz (velocity section)", "d psi_z / d(z, psi_x, psi_y)", None, None, (psx, psy)),
        Equation("J_O7x (velocity section)", "d O7x / d(z, psi_x, psi_y)", None, None, (psx, psy, p)),
        Equation("J_O7y (velocity section)", "d O7y / d(z, psi_x, psi_y)", None, None, (psx, psy, p),
                 note="printed with a stray minus and a fraction split over lines; not transcribable"),
        Equation("D_i (velocity section)", "d f_i / d(O_7j,x, O_7j,y, O_7j,z), report's scaled f_i", None, None,
                 (Ox, Oz, th, ca, b, l1, l2)),
        Equation("E_i (velocity section)", "d f_i / d theta_i, report's scaled f_i",
                 2 * l1 * ca * (ca * sp.cos(th) * Oz + (-b * ca + Ox) * sp.sin(th)),
                 sp.diff(f, th), (Ox, Oz, th, ca, b, l1, l2), factor=ca ** 2,
                 factor_note="the report's f_i is the contract's times cos^2(alpha_i)"),
        Equation("J_S,phi (velocity section)", "d phi_i / d S_i (z part)", -1 / (l2 * sp.cos(ph)),
                 None, (ph, l2)),
        Equation("J_theta,phi (velocity section)", "d phi_i / d theta_i",
                 -l1 * sp.cos(th) / (sp.cos(ph) * l2), None, (th, ph, l1, l2)),
    ]
    # the Jacobian rows, as printed (default layout, x = (z, psi_x, psi_y))
    jpsz = [sp.Integer(0), -sy / den, -sx / den]
    jo7x = [sp.Integer(0), -p * cy * sy * (cx + cy * sx * sy) / (2 * den ** 2),
            -p * cy * sx * (cx + cy + sx * sy) / (2 * den ** 2)]
    X = (kin.z, psx, psy)
    for eq, printed, derived in ((out[3], jpsz, psi_z), (out[4], jo7x, O7x)):
        eq.printed = sp.Matrix(printed)
        eq.derived = sp.Matrix([sp.diff(derived, v) for v in X])
    # D_i: gradient of the report's own scaled loop equation in (O_x, O_y, O_z): it writes
    # f_i with O_x only, so the O_y entry is 0 by construction.
    scaled = sp.expand(ca ** 2 * f)
    out[6].printed = sp.Matrix([-2 * ca * (b + l1 * sp.cos(th)) + 2 * Ox, 0, 2 * ca ** 2 * (Oz + l1 * sp.sin(th))])
    out[6].derived = sp.Matrix([sp.diff(scaled, Ox), 0, sp.diff(scaled, Oz)])
    # phi rates from l2 sin(phi) = -z - l1 sin(theta) (the in-plane loop closure)
    zz = sp.Symbol("zz", real=True)
    phi_of = sp.asin((-zz - l1 * sp.sin(th)) / l2)
    out[8].derived = sp.diff(phi_of, zz).subs(zz, -l2 * sp.sin(ph) - l1 * sp.sin(th))
    out[9].derived = sp.diff(phi_of, th).subs(zz, -l2 * sp.sin(ph) - l1 * sp.sin(th))
    return out


def worst_of(vals, k):
    return {str(v): float(vals[v][k[-1]]) for v in vals}


def _sample(var, rng, n):
    ranges = {psx: (-0.6, 0.6), psy: (-0.6, 0.6), p: (0.02, 0.08), b: (0.03, 0.1), l1: (0.1, 0.2),
              l2: (0.15, 0.3), Ox: (0.01, 0.1), Oz: (-0.35, -0.15), th: (-0.5, 1.2), ph: (-1.2, 1.2),
              ca: (0.3, 1.0)}
    lo, hi = ranges.get(var, (-1.0, 1.0))
    if var in (kin.m1, kin.m2, kin.mp, kin.i1, kin.i2, kin.ip_xx, kin.ip_yy, kin.ip_zz, kin.grav):
        lo, hi = (0.5, 2.0)                  # positive physical constants
    return rng.uniform(lo, hi, n)


def _evaluate(expr, vals: dict, n: int) -> np.ndarray:
    """Entries of expr (scalar or matrix) at the sampled points: shape (entries, n)."""
    entries = list(expr) if isinstance(expr, sp.MatrixBase) else [expr]
    out = []
    for e in entries:
        fn = sp.lambdify(list(vals), e, "numpy")
        out.append(np.broadcast_to(np.asarray(fn(*vals.values()), dtype=float), (n,)))
    return np.array(out)


def audit(n: int = 200, seed: int = 20261213, which: str = "velocity") -> list[Equation]:
    rng = np.random.default_rng(seed)
    eqs = equations() if which == "velocity" else dynamics_equations()
    for eq in eqs:
        if eq.printed is None or eq.derived is None:
            eq.verdict = "transcription damage"
            eq.detail = eq.note or "not transcribed"
            continue
        vals = {v: _sample(v, rng, n) for v in eq.variables}
        P = _evaluate(eq.printed, vals, n)
        D = _evaluate(eq.factor * sp.Matrix([eq.derived]) if isinstance(eq.derived, sp.MatrixBase)
                      else eq.factor * eq.derived, vals, n)
        scale = np.maximum(np.abs(D), 1.0)
        diff = np.abs(P - D)
        k = np.unravel_index(np.argmax(diff / scale), diff.shape)
        worst = worst_of(vals, k)

        def same(a, b):
            return (np.abs(a - b) / scale).max() < 1e-12
        readings = ([(", ".join(f"{a} -> {b}" for a, b in eq.rename.items()), eq.printed.xreplace(eq.rename))]
                    if eq.rename else []) + list(eq.alternatives)
        off = f"as printed off by {diff[k]:.3g} (printed {P[k]:.6g}, derived {D[k]:.6g})"
        if same(P, D):
            eq.verdict = "identical" if eq.factor == 1 else "identical up to a factor"
            eq.detail = eq.factor_note or eq.note
        elif any(same(_evaluate(expr, vals, n), D) for _, expr in readings):
            reading = next(r for r, expr in readings if same(_evaluate(expr, vals, n), D))
            eq.verdict = "identical up to renaming" if eq.rename else "identical up to transcription"
            eq.detail = f"{reading}; {eq.note}; {off}"
        elif eq.report_model is not None and any(
                same(_evaluate(expr, vals, n), _evaluate(eq.report_model, vals, n))
                for expr in [eq.printed] + [e for _, e in readings]):
            eq.verdict = "different (the report's model)"
            eq.detail = (f"{eq.note + '; ' if eq.note else ''}it is the Lagrange term of the report's own energy, which pairs the spatial "
                         f"angular velocity with the constant body inertia; {off}")
        else:
            eq.verdict = "different"
            eq.detail = f"{eq.note + '; ' if eq.note else ''}largest difference {diff[k]:.3g} " \
                        f"(printed {P[k]:.6g}, derived {D[k]:.6g}) at {worst}"
        eq.worst = worst
    return eqs


# --- the Lagrange terms L_1 .. L_12 (section 6.3) -------------------------------------------
def dynamics_equations() -> list[Equation]:
    """The report's L_n as printed, against derive.dynamics.lagrange_terms. The
    report's symbols map to pmleg's: I_1,yy -> i1, I_2,yy -> i2, I_P,x/y/z -> ip,
    d_P -> dp, m_P -> mp; O7 accelerations; g along -z as in pmleg."""
    from . import dynamics as dyn
    k = Kinematics(Layout((0.0, 120.0, 240.0), (0.0, 120.0, 240.0)))
    en = dyn.energies(k)
    L = dyn.lagrange_terms(en)
    # the report's model: platform rotation energy 1/2 w_s^T I_P w_s (spatial w, constant I_P)
    ws, wb = dyn.spatial_angular_velocity(), dyn.body_angular_velocity()
    Ip = sp.diag(kin.ip_xx, kin.ip_yy, kin.ip_zz)
    t_report = en.kinetic[-1] - (wb.T * Ip * wb)[0] / 2 + (ws.T * Ip * ws)[0] / 2
    L_report = dyn.lagrange_terms(dyn.Energies(en.kinetic[:-1] + [t_report], en.potential, en.names))
    th1, ph1 = dyn.TH[0], dyn.PH[0]
    thd, phd, thdd, phdd = dyn.QD[0], dyn.QD[3], dyn.QDD[0], dyn.QDD[3]
    px, py, pz = dyn.PS
    pxd, pyd, pzd = dyn.QD[9:]
    pxdd, pydd, pzdd = dyn.QDD[9:]
    Oxdd, Oydd, Ozdd = dyn.QDD[6:9]
    g, m1, m2, mp, d1, d2, dp = kin.grav, kin.m1, kin.m2, kin.mp, kin.d1, kin.d2, kin.dp
    I1, I2, Ix, Iy, Iz = kin.i1, kin.i2, kin.ip_xx, kin.ip_yy, kin.ip_zz
    s, c = sp.sin, sp.cos
    L1 = (g * (-d1 * m1 - l2 * m2) * c(th1) + d2 * l2 * m2 * s(th1 - ph1) * phd ** 2
          + (I1 + d1 ** 2 * m1 + l2 ** 2 * m2) * thdd + d2 * l2 * m2 * c(th1 - ph1) * phdd)
    L7 = mp * (-dp * s(py) * pyd ** 2 + Oxdd + dp * c(py) * pydd)
    L8 = mp * (Oydd + dp * (s(px) * c(py) * pxd ** 2 + 2 * c(px) * s(py) * pxd * pyd
                            + s(px) * c(py) * pyd ** 2 - c(px) * c(py) * pxdd + s(px) * s(py) * pydd))
    L9 = mp * (g + Ozdd + dp * (-c(px) * c(py) * pxd ** 2 + 2 * s(px) * s(py) * pxd * pyd
                                + c(px) * c(py) * pyd ** 2 - s(px) * c(py) * pxdd - c(px) * s(py) * pydd))
    L10 = (-dp * g * mp * s(px) * c(py) - dp ** 2 * mp * s(2 * py) * pxd * pyd
           + sp.Rational(1, 2) * (Iy - Iz) * s(2 * px) * pyd ** 2 - dp * mp * c(px) * c(py) * Oydd
           + (Ix + (Iy - Iz) * c(2 * px)) * c(py) * pyd * pzd - Iy * c(px) * s(px) * c(py) ** 2 * pzd ** 2
           + sp.Rational(1, 2) * Iz * s(2 * px) * c(py) ** 2 * pzd ** 2 - dp * mp * s(px) * c(py) * Ozdd
           + Ix * pxdd + sp.Rational(1, 2) * dp ** 2 * mp * pxdd + sp.Rational(1, 2) * dp ** 2 * mp * c(2 * py) * pxdd
           + Ix * s(py) * pzdd)
    L11 = (-dp * g * mp * c(px) * s(py) + sp.Rational(1, 2) * dp ** 2 * mp * s(2 * py) * pxd ** 2
           + sp.Rational(1, 2) * (Iz * c(px) ** 2 * s(2 * py) + (-Ix + Iy * s(px) ** 2) * s(2 * py)) * pzd ** 2
           + pxd * (-Ix * c(py) * pzd + (-Iy + Iz) * (s(2 * px) * pyd + c(2 * px) * c(py) * pzd))
           + dp * mp * c(py) * Oxdd + dp * mp * s(px) * s(py) * Oydd - dp * mp * c(px) * s(py) * Ozdd
           + sp.Rational(1, 2) * (Iy + Iz) * pydd + dp ** 2 * mp * pydd
           + sp.Rational(1, 2) * c(2 * px) * (Iy - Iz) * pydd - sp.Rational(1, 2) * s(2 * px) * c(py) * (Iy - Iz) * pzdd)
    L12 = (sp.Rational(1, 2) * (Iy - Iz) * s(2 * px) * s(py) * pyd ** 2
           + (-Iz * c(px) ** 2 + (Ix - Iy * s(px) ** 2)) * s(2 * py) * pyd * pzd
           + (Ix + (-Iy + Iz) * c(2 * px)) * c(py) * pxd * pyd + (Iy - Iz) * s(2 * px) * c(py) ** 2 * pxd * pzd
           + (sp.Rational(1, 2) * (-Iy + Iz) * s(2 * px) * c(py) * pyd + (Iz * c(px) ** 2 + Iy * s(px) ** 2)
              * c(py) ** 2 * pzdd)
           + Ix * s(py) * (pxdd + s(py) * pzdd))
    lim = (th1, ph1, thd, phd, thdd, phdd, g, m1, m2, d1, d2, I1, I2, l1, l2)
    plat = (px, py, pz, pxd, pyd, pzd, pxdd, pydd, pzdd, Oxdd, Oydd, Ozdd, g, mp, dp, Ix, Iy, Iz)
    return [
        Equation("L_1 (6.3; L_2, L_3 alike)", "Lagrange term of theta_1", L1, L[0], lim,
                 rename={l2: l1}, note="printed with l2 where the lower link's l1 belongs"),
        Equation("L_4 (6.3; L_5, L_6 alike)", "Lagrange term of phi_1", None, L[3], lim,
                 note="printed as a fraction split over two lines (and with phidot^2 where thetadot^2 "
                      "would belong): not transcribable"),
        Equation("L_7 (6.3)", "Lagrange term of O7x", L7, L[6], plat),
        Equation("L_8 (6.3)", "Lagrange term of O7y", L8, L[7], plat,
                 note="two printed lines joined with '+'"),
        Equation("L_9 (6.3)", "Lagrange term of O7z", L9, L[8], plat,
                 alternatives=[("with '-' for the sign lost at the line break before 'c psi_x c psi_y psidot_y^2'",
                                L9 - 2 * mp * dp * c(px) * c(py) * pyd ** 2)],
                 note="the second printed line starts 'c psi_x c psi_y psidot_y^2' with no sign; read as '+'"),
        Equation("L_10 (6.3)", "Lagrange term of psi_x", L10, L[9], plat, report_model=L_report[9]),
        Equation("L_11 (6.3)", "Lagrange term of psi_y", L11, L[10], plat, report_model=L_report[10],
                 note="printed with psi-double-dot_7,x for the O7 accelerations, read as O7 accelerations"),
        Equation("L_12 (6.3)", "Lagrange term of psi_z", L12, L[11], plat, report_model=L_report[11],
                 alternatives=[("with psi_y double-dot for the psidot_y in the bracket",
                                L12 - (-Iy + Iz) * s(2 * px) * c(py) * (pyd - pydd) / 2)],
                 note="a bracket holds '(-I_Py + I_Pz) s2psi_x c psi_y psidot_y' where psi_y double-dot "
                      "belongs (read so, it is the report's model)"),
    ]
