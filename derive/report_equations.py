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
(issue 3); the derivation report extends it to the rest. The derived expressions
of the default layout are built once per process (_default_derivation, and
derive.quantities' energies and Lagrange terms, shared with the report); the
samples are evaluated by walking the expression trees in numpy, each distinct
subexpression once (the values of lambdify, to rounding: tests).
"""

from __future__ import annotations

import functools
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
DEFAULT_LAYOUT = Layout((0.0, 120.0, 240.0), (0.0, 120.0, 240.0))    # the report's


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
    sampler: object = None                         # rng, n -> {symbol: values} (consistent samples)
    note: str = ""
    verdict: str = ""
    detail: str = ""
    worst: dict = field(default_factory=dict)


def spatial_angular_velocity() -> sp.Matrix:
    """The report's J_t,omega tdot, the platform's angular velocity in the base frame:
    e_x psidot_x + Rx e_y psidot_y + Rx Ry e_z psidot_z. It is derive.dynamics'
    R w_b (tests/test_report_equations.py), in the form whose Lagrange terms stay small."""
    from . import dynamics as dyn
    px, py = dyn.PS[0], dyn.PS[1]
    Rx, Ry = kin.rot_x(sp.cos(px), sp.sin(px)), kin.rot_y(sp.cos(py), sp.sin(py))
    return sp.Matrix([dyn.QD[9], 0, 0]) + Rx * sp.Matrix([0, dyn.QD[10], 0]) + Rx * Ry * sp.Matrix([0, 0, dyn.QD[11]])


@functools.lru_cache(maxsize=None)
def _default_derivation() -> dict:
    """The derivation's expressions for the default layout that the audits compare
    with, built once (one Kinematics, its platform and IK programs): O7x, O7y, psi_z
    and the spherical joints S_i in the task coordinates, Delta_1, and limb 1's loop
    equation f in its (r, z): the steps A_1, B_1, C_1 of the IK program, with
    r = O_x / c_alpha - b in the report's variables (O_x = rho c_alpha for a point
    of the limb plane). Shared: do not modify."""
    k = Kinematics(DEFAULT_LAYOUT)
    prog, out = k.platform_program()
    O7x, O7y, psi_z = (prog.expand(s) for s in (out[0], out[1], out[5]))
    prog = kin.Program("ik", list(kin.X), kin.PARAMS)
    pose = k.pose(prog)
    limbs = k.limbs(prog, pose)
    S = [k.platform_joint(pose, i) for i in range(3)]
    steps = set(prog.values)

    def expand(e):                 # prog.expand, skipping expressions without any of its steps
        return prog.expand(e) if hasattr(e, "free_symbols") and e.free_symbols & steps else e
    S = [[expand(c_) for c_ in s_] for s_ in S]
    r1, z1 = prog.step("r_1"), prog.step("z_1")
    f = sum(prog.values[prog.step(n)] * t for n, t in (("A_1", sp.cos(th)), ("B_1", sp.sin(th)))) \
        + prog.values[prog.step("C_1")]
    f = f.subs({prog.step("A_1"): prog.values[prog.step("A_1")], prog.step("B_1"): prog.values[prog.step("B_1")]})
    f = f.subs({r1: Ox / ca - b, z1: Oz})
    return {"O7x": O7x, "O7y": O7y, "psi_z": psi_z, "S": S, "Delta_1": prog.expand(limbs.Delta[0]), "f": f}


def equations() -> list[Equation]:
    d = _default_derivation()
    O7x, psi_z, f = d["O7x"], d["psi_z"], d["f"]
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
    ranges[kin.d1], ranges[kin.d2], ranges[kin.dp] = (0.02, 0.1), (0.05, 0.15), (-0.1, -0.02)
    lo, hi = ranges.get(var, (-1.0, 1.0))
    if var in (kin.m1, kin.m2, kin.mp, kin.i1, kin.i2, kin.ip_xx, kin.ip_yy, kin.ip_zz, kin.grav):
        lo, hi = (0.5, 2.0)                  # positive physical constants
    return rng.uniform(lo, hi, n)


def _evaluate(expr, vals: dict, n: int, memo: dict | None = None) -> np.ndarray:
    """Entries of expr (scalar or matrix) at the sampled points: shape (entries, n).
    The expression tree is evaluated in numpy, each distinct subexpression once;
    ``memo`` (subexpression -> values) may be shared by calls with the same ``vals``."""
    memo = {} if memo is None else memo
    entries = list(expr) if isinstance(expr, sp.MatrixBase) else [sp.sympify(expr)]
    with np.errstate(all="ignore"):
        return np.array([np.broadcast_to(np.asarray(_value(e, vals, memo), dtype=float), (n,)) for e in entries])


_NUMPY = {sp.sin: np.sin, sp.cos: np.cos, sp.tan: np.tan, sp.atan: np.arctan, sp.asin: np.arcsin,
          sp.acos: np.arccos, sp.exp: np.exp, sp.log: np.log, sp.Abs: np.abs}


def _value(e, vals: dict, memo: dict):
    r = memo.get(e)
    if r is not None:
        return r
    if e.is_Symbol:
        r = vals[e]
    elif not e.free_symbols:
        r = float(e)
    elif e.is_Add or e.is_Mul:
        args = [_value(a, vals, memo) for a in e.args]
        r = functools.reduce(np.add if e.is_Add else np.multiply, args)
    elif e.is_Pow:
        base, x = _value(e.base, vals, memo), e.exp
        if x == sp.S.Half:
            r = np.sqrt(base)
        elif x == -sp.S.Half:
            r = 1.0 / np.sqrt(base)
        elif x.is_Integer:
            r = base ** int(x) if x > 0 else 1.0 / base ** int(-x)
        else:
            r = np.power(base, float(x))
    elif e.func in _NUMPY:
        r = _NUMPY[e.func](_value(e.args[0], vals, memo))
    elif e.func is sp.atan2:
        r = np.arctan2(_value(e.args[0], vals, memo), _value(e.args[1], vals, memo))
    else:                                   # anything else: SymPy's own translation
        r = sp.lambdify(list(vals), e, "numpy")(*vals.values())
    memo[e] = r
    return r


def audit(n: int = 200, seed: int = 20261213, which: str = "velocity") -> list[Equation]:
    rng = np.random.default_rng(seed)
    eqs = {"velocity": equations, "dynamics": dynamics_equations, "kinematics": kinematics_equations,
           "mass centres": mass_centre_equations}[which]()
    for eq in eqs:
        if eq.printed is None or eq.derived is None:
            eq.verdict = "transcription damage"
            eq.detail = eq.note or "not transcribed"
            continue
        vals = eq.sampler(rng, n) if eq.sampler else {v: _sample(v, rng, n) for v in eq.variables}
        memo = {}                  # the values of every subexpression at these samples

        def ev(expr):
            return _evaluate(expr, vals, n, memo)
        P = ev(eq.printed)
        D = ev(eq.factor * sp.Matrix([eq.derived]) if isinstance(eq.derived, sp.MatrixBase) else eq.factor * eq.derived)
        scale = np.maximum(np.abs(D), 1.0)
        diff = np.where(np.isfinite(D), np.abs(P - D), 0.0)     # where the derived value exists
        diff = np.where(np.isnan(diff), np.inf, diff)
        k = np.unravel_index(np.argmax(diff / scale), diff.shape)
        worst = worst_of(vals, k)

        def same(a, b):
            d_ = np.where(np.isfinite(b), np.abs(a - b), 0.0)
            return bool((np.nan_to_num(d_, nan=np.inf) / scale).max() < 1e-12)
        readings = ([(", ".join(f"{a} -> {b}" for a, b in eq.rename.items()), eq.printed.xreplace(eq.rename))]
                    if eq.rename else []) + list(eq.alternatives)
        off = f"as printed off by {diff[k]:.3g} (printed {P[k]:.6g}, derived {D[k]:.6g})"
        if same(P, D):
            eq.verdict = "identical" if eq.factor == 1 else "identical up to a factor"
            eq.detail = eq.factor_note or eq.note
        elif any(same(ev(alt[1]), D) for alt in readings):
            alt = next(a for a in readings if same(ev(a[1]), D))
            eq.verdict = alt[2] if len(alt) > 2 else \
                "identical up to renaming" if eq.rename else "identical up to transcription"
            eq.detail = f"{alt[0]}; {eq.note}; {off}"
        elif eq.report_model is not None and any(
                same(ev(expr), ev(eq.report_model))
                for expr in [eq.printed] + [e for _, e in readings]):
            eq.verdict = "different (the report's model)"
            eq.detail = (f"{eq.note + '; ' if eq.note else ''}it matches the report's own model, which pairs the "
                         f"spatial angular velocity with the constant body inertia; {off}")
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
    from .quantities import energies, lagrange_terms
    en, L = energies(DEFAULT_LAYOUT), lagrange_terms(DEFAULT_LAYOUT)
    # the report's model: platform rotation energy 1/2 w_s^T I_P w_s (spatial w, constant I_P)
    ws, wb = spatial_angular_velocity(), dyn.body_angular_velocity()
    Ip = sp.diag(kin.ip_xx, kin.ip_yy, kin.ip_zz)
    d_report = (ws.T * Ip * ws)[0] / 2 - (wb.T * Ip * wb)[0] / 2      # its energy minus the derivation's
    t_report = en.kinetic[-1] + d_report
    # its L_n: Lagrange's operator is linear, so the derivation's L_n plus the terms of the
    # difference in energy (a function of the platform's angles and rates alone: 0 for n = 1..9)
    L_report = [Ln + dLn for Ln, dLn in zip(L, dyn.lagrange_terms(dyn.Energies([d_report], [], ["difference"])))]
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
    TH, PH, QD = dyn.TH, dyn.PH, dyn.QD
    Oxd, Oyd, Ozd = QD[6:9]
    Lag = (-g * mp * (dp * c(px) * c(py) + dyn.O7[2]) + sum(d1 * g * m1 * s(TH[i]) for i in range(3))
           - sum(g * m2 * (-l1 * s(TH[i]) - d2 * s(PH[i])) for i in range(3))
           + sp.Rational(1, 2) * mp * (Oxd ** 2 + Oyd ** 2 + Ozd ** 2)
           + sp.Rational(1, 2) * (I1 + d1 ** 2 * m1 + l1 ** 2 * m2) * sum(QD[i] ** 2 for i in range(3))
           + sum(d2 * l1 * m2 * c(TH[i] - PH[i]) * QD[i] * QD[3 + i] for i in range(3))
           + sp.Rational(1, 2) * (I2 + d2 ** 2 * m2) * sum(QD[3 + i] ** 2 for i in range(3))
           + dp * mp * c(py) * (-c(px) * Oyd - s(px) * Ozd) * pxd
           + (sp.Rational(1, 2) * Ix + dp ** 2 * mp / 4 + dp ** 2 * mp * c(2 * py) / 4) * pxd ** 2
           + (Iy / 4 + Iz / 4 + dp ** 2 * mp / 2 + (Iy / 4 - Iz / 4) * c(2 * px)) * pyd ** 2
           + dp * mp * (c(py) * Oxd + s(py) * (s(px) * Oyd - s(px) * Ozd)) * pyd
           + (Ix * s(py) * pxd + (-Iy + Iz) * c(px) * s(px) * c(py) * pyd) * pzd
           + sp.Rational(1, 2) * (Ix * s(py) ** 2 + c(py) ** 2 * (Iz * c(px) ** 2 + Iy * s(px) ** 2)) * pzd ** 2)
    Lag_fixed = Lag + dp * mp * s(py) * (s(px) - c(px)) * Ozd * pyd      # c psi_x for the second s psi_x
    all_vars = tuple(TH) + tuple(PH) + tuple(QD) + tuple(dyn.PS) + (dyn.O7[2], g, m1, m2, mp, d1, d2, dp, I1, I2,
                                                                    Ix, Iy, Iz, l1, l2)
    lim = (th1, ph1, thd, phd, thdd, phdd, g, m1, m2, d1, d2, I1, I2, l1, l2)
    plat = (px, py, pz, pxd, pyd, pzd, pxdd, pydd, pzdd, Oxdd, Oydd, Ozdd, g, mp, dp, Ix, Iy, Iz)
    lagrangian = Equation("Lagrangian (6.3)", "L = sum KE - sum PE", Lag, sum(en.kinetic) - sum(en.potential),
                          all_vars, report_model=sum(en.kinetic[:-1]) + t_report - sum(en.potential),
                          alternatives=[("with c psi_x for the second s psi_x in the psidot_y cross term", Lag_fixed)],
                          note="the psidot_y cross term prints s psi_x O7z-dot where the platform's velocity "
                               "has c psi_x")
    return [lagrangian,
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


# --- section 3: loop equations and IK; section 6.1: mass centres; 6.3: energies ---------------
def kinematics_equations() -> list[Equation]:
    """Equations 3.4 - 3.19 and the passive angle, as printed, for the default
    layout. Task-space symbols are the derivation's; per-limb quantities are
    limb 1 (alpha = 0) unless the equation is limb 2's (3.5)."""
    d = _default_derivation()
    O7x, O7y, psi_z, S = d["O7x"], d["O7y"], d["psi_z"], d["S"]
    R = kin.rot_x(cx, sx) * kin.rot_y(cy, sy) * kin.rot_z(sp.cos(psi_z), sp.sin(psi_z))
    u, v = R[:, 0], R[:, 1]
    r3 = sp.sqrt(3)
    # IK of limb 1 in the report's variables (O_74,x, O_74,z) = (Ox, Oz), alpha = 0
    A = 2 * l1 * ca * (b * ca - Ox)
    B = 2 * l1 * Oz * ca ** 2
    C = Ox ** 2 - 2 * b * Ox * ca + ca ** 2 * (b ** 2 + l1 ** 2 - l2 ** 2 + Oz ** 2)
    r1, z1 = Ox / ca - b, Oz                                  # contract's r, z of the limb
    Ac, Bc, Cc = -2 * l1 * r1, 2 * l1 * z1, r1 ** 2 + z1 ** 2 + l1 ** 2 - l2 ** 2
    disc = sp.sqrt(Ac ** 2 + Bc ** 2 - Cc ** 2)
    th_out = sp.atan2(Bc, Ac) + sp.atan2(disc, -Cc)           # the derivation's elbow-out theta
    th_rep_minus = 2 * sp.atan((-B - sp.sqrt(A ** 2 + B ** 2 - C ** 2)) / (C - A))
    th_rep_plus = 2 * sp.atan((-B + sp.sqrt(A ** 2 + B ** 2 - C ** 2)) / (C - A))
    cphi = (Ox - ca * (b + l1 * sp.cos(th_out))) / (l2 * ca)
    sphi = -(Oz + l1 * sp.sin(th_out)) / l2
    ikvars = (Ox, Oz, ca, b, l1, l2)

    def ik_sampler(rng, n):
        """Points a limb can reach: from random joint angles forward to (O_x, O_z)."""
        t, q = rng.uniform(-0.3, 1.2, n), rng.uniform(0.4, 2.6, n)
        vb, v1, v2, vc = rng.uniform(0.03, 0.1, n), rng.uniform(0.1, 0.2, n), rng.uniform(0.15, 0.3, n), \
            rng.uniform(0.3, 1.0, n)
        rho = vb + v1 * np.cos(t) + v2 * np.cos(q)
        return {Ox: vc * rho, Oz: -v1 * np.sin(t) - v2 * np.sin(q), ca: vc, b: vb, l1: v1, l2: v2}
    return [
        Equation("3.4", "O_74 in the xz plane: O_74,y = O7y + p u_y = 0", O7y + p * u[1], sp.Integer(0),
                 (psx, psy, p)),
        Equation("3.5", "O_75 = O7 - p u / 2 + sqrt(3) p v / 2 on y = tan(120 deg) x",
                 sp.Matrix([O7x - p * u[0] / 2 + r3 * p * v[0] / 2, O7y - p * u[1] / 2 + r3 * p * v[1] / 2]),
                 sp.Matrix([S[1][0], S[1][1]]), (psx, psy, p)),
        Equation("3.5 plane", "O_75,y = -sqrt(3) O_75,x", S[1][1] + r3 * S[1][0], sp.Integer(0), (psx, psy, p)),
        Equation("O7y (i)", "O7y = -u_y p", -u[1] * p, O7y, (psx, psy, p)),
        Equation("O7y (ii)", "O7y from joint 5's plane",
                 p * u[1] / 2 - r3 * p * v[1] / 2 - r3 * (O7x - p * u[0] / 2 + r3 * p * v[0] / 2),
                 O7y, (psx, psy, p)),
        Equation("O7y (iii)", "O7y from joint 6's plane",
                 p * u[1] / 2 + r3 * p * v[1] / 2 + r3 * (O7x - p * u[0] / 2 - r3 * p * v[0] / 2),
                 O7y, (psx, psy, p)),
        Equation("3.15 - 3.17", "in-plane loop closure of limb 1 at the IK solution: (x, z) residuals",
                 sp.Matrix([l2 * ca * cphi - (Ox - ca * (b + l1 * sp.cos(th_out))),
                            l2 * sphi - (-Oz - l1 * sp.sin(th_out))]), sp.zeros(2, 1), ikvars,
                 note="with phi from the derivation's branch", sampler=ik_sampler),
        Equation("3.18", "A_i, B_i, C_i", sp.Matrix([A, B, C]), sp.Matrix([Ac, Bc, Cc]), ikvars, factor=ca ** 2, sampler=ik_sampler,
                 factor_note="the report's A_i, B_i, C_i are the contract's times cos^2(alpha_i) (it divides "
                             "by cos alpha_i: no limb may sit at 90 degrees)"),
        Equation("3.19", "theta_i by the tangent half-angle", th_rep_plus, th_out, ikvars, sampler=ik_sampler,
                 alternatives=[("with the '-' of the +-: that root is elbow-out", th_rep_minus,
                                "identical (the '-' root)")],
                 note="printed with +-; undefined where C_i = A_i"),
        Equation("type-1 polynomial (3.x)", "A_1^2 + B_1^2 - C_1^2 in the task coordinates, as printed",
                 _type1_polynomial(), d["Delta_1"], (kin.z, psx, psy, b, l1, l2, p),
                 sampler=_task_sampler,
                 note="it contains no platform radius p; its zero set is not the derived type-1 surface "
                      "(the two disagree in sign at reachable points)"),
        Equation("phi_i (after 3.19)", "phi_i = atan2(c phi, s phi) as printed", sp.atan2(cphi, sphi),
                 sp.atan2(sphi, cphi), ikvars, note="the atan2 arguments are swapped: atan2(s phi, c phi)",
                 sampler=ik_sampler),
    ]


def _task_sampler(rng, n):
    return {kin.z: rng.uniform(-0.4, -0.1, n), psx: rng.uniform(-0.5, 0.5, n), psy: rng.uniform(-0.5, 0.5, n),
            b: np.full(n, 0.06), l1: np.full(n, 0.15), l2: np.full(n, 0.25), p: np.full(n, 0.04)}


def _type1_polynomial():
    """The report's type-1 condition, -(first factor)(second factor), term by term as printed."""
    z_, c_x, c_y, s_x, s_y = kin.z, cx, cy, sx, sy
    common = (-4 * b ** 2 - 4 * z_ ** 2 - 4 * b ** 2 * c_x ** 2 - b ** 2 * c_x ** 4 - 8 * z_ ** 2 * c_x * c_y
              + 6 * b ** 2 * c_x ** 2 * c_y ** 2 - 4 * z_ ** 2 * c_x ** 2 * c_y ** 2 - 9 * b ** 2 * c_y ** 4
              + 8 * b * z_ * s_y + 16 * b * z_ * c_x * c_y * s_y + 8 * b * z_ * c_x ** 2 * c_y ** 2 * s_y
              - 4 * b ** 2 * s_y ** 2 - 8 * b ** 2 * c_x * c_y * s_y ** 2 - 4 * b ** 2 * c_x ** 2 * c_y ** 2 * s_y ** 2
              - 4 * b ** 2 * s_x ** 2 * s_y ** 2 - b ** 2 * s_x ** 4 * s_y ** 4 - 2 * b ** 2 * c_x ** 2 * s_x ** 2 * s_y ** 2
              + 6 * b ** 2 * c_y ** 2 * s_x ** 2 * s_y ** 2 + 12 * b ** 2 * c_y ** 2)
    lengths = lambda sg: (4 * l1 ** 2 + sg * 8 * l1 * l2 + 4 * l2 ** 2) * (1 + 2 * c_x * c_y + c_x ** 2 * c_y ** 2)  # noqa: E731
    return -(common + lengths(-1)) * (common + lengths(+1))


def mass_centre_equations() -> list[Equation]:
    """Section 6.1 (limb 1, alpha = 0) and the energies of 6.3."""
    from . import dynamics as dyn
    th, ph = dyn.TH[0], dyn.PH[0]
    thd, phd = dyn.QD[0], dyn.QD[3]
    c, s = sp.cos, sp.sin
    d1, d2, dp, m1, m2, mp, g = kin.d1, kin.d2, kin.dp, kin.m1, kin.m2, kin.mp, kin.grav
    from .quantities import energies
    en = energies(DEFAULT_LAYOUT)
    e = sp.Matrix([1, 0, 0])
    zh = sp.Matrix([0, 0, 1])
    pGi = b * e + d1 * (c(th) * e - s(th) * zh)
    pGj = b * e + l1 * (c(th) * e - s(th) * zh) + d2 * (c(ph) * e - s(ph) * zh)
    px_, py_ = dyn.PS[0], dyn.PS[1]
    w = sp.Matrix([s(py_), -s(px_) * c(py_), c(px_) * c(py_)])
    limb = (th, ph, thd, phd, b, l1, l2, d1, d2)
    G_p = sp.Matrix(dyn.O7) + dyn.platform_rotation() * sp.Matrix([0, 0, dp])
    v_p = G_p.jacobian(dyn.Q) * sp.Matrix(dyn.QD)
    w_s = dyn.spatial_angular_velocity()
    ke_p_report = (mp * (v_p.T * v_p)[0] + (w_s.T * sp.diag(kin.ip_xx, kin.ip_yy, kin.ip_zz) * w_s)[0]) / 2
    plat = (px_, py_, dp)
    I1, I2 = kin.i1, kin.i2
    return [
        Equation("p_Gi (6.1)", "lower-link COM", sp.Matrix([b + d1 * c(th), 0, -d1 * s(th)]), pGi, limb),
        Equation("J_theta,Gi (6.1)", "d p_Gi / d theta_i", -sp.Matrix([d1 * s(th), 0, d1 * c(th)]), pGi.diff(th), limb),
        Equation("Jdot_theta,Gi (6.1)", "d/dt J_theta,Gi", sp.Matrix([-d1 * c(th), 0, d1 * s(th)]) * thd,
                 pGi.diff(th).diff(th) * thd, limb),
        Equation("p_Gj (6.1)", "upper-link COM", sp.Matrix([b + l1 * c(th) + d2 * c(ph), 0, -l1 * s(th) - d2 * s(ph)]),
                 pGj, limb),
        Equation("J_theta,Gj (6.1)", "d p_Gj / d theta_i", -sp.Matrix([l1 * s(th), 0, l1 * c(th)]), pGj.diff(th), limb),
        Equation("J_phi,Gj (6.1)", "d p_Gj / d phi_i", -sp.Matrix([d2 * s(ph), 0, d2 * c(ph)]), pGj.diff(ph), limb),
        Equation("Jdot_phi,Gj (6.1)", "d/dt J_phi,Gj", sp.Matrix([l1 * s(th), 0, l1 * c(th)]) * phd,
                 pGj.diff(ph).diff(ph) * phd, limb, note="printed with the lower link's l1 and theta terms"),
        Equation("p_GP (6.1)", "platform COM minus r_P", dp * w, dp * w, plat),
        Equation("J_psi,GP (6.1)", "d p_GP / d psi",
                 sp.Matrix([[0, dp * c(py_), 0], [-dp * c(px_) * c(py_), dp * s(px_) * s(py_), 0],
                            [-dp * c(py_) * s(px_), -dp * c(px_) * s(py_), 0]]),
                 (dp * w).jacobian(sp.Matrix(dyn.PS)), plat),
        Equation("KE_i (6.3)", "lower-link kinetic energy", (I1 + m1 * d1 ** 2) * thd ** 2 / 2, en.kinetic[0],
                 limb + (m1, I1)),
        Equation("KE_j (6.3)", "upper-link kinetic energy",
                 (m2 * l1 ** 2 * thd ** 2 + (I2 + m2 * d2 ** 2) * phd ** 2 + 2 * m2 * l1 * d2 * c(th - ph) * phd * thd) / 2,
                 en.kinetic[1], limb + (m2, I2)),
        Equation("KE_P (6.3)", "platform kinetic energy 1/2 (m_P V_GP^2 + w^T I_P w)", ke_p_report, en.kinetic[6],
                 tuple(dyn.QD[6:]) + tuple(dyn.PS) + (dp, mp, kin.ip_xx, kin.ip_yy, kin.ip_zz),
                 report_model=ke_p_report,
                 note="w is the report's J_t,omega tdot (the spatial angular velocity) with the constant I_P"),
        Equation("PE_i (6.3)", "lower-link potential energy", -g * d1 * s(th), en.potential[0], limb + (m1, g),
                 factor=1 / m1, factor_note="the mass m1 is missing"),
        Equation("PE_j (6.3)", "upper-link potential energy", -g * (l1 * s(th) + d2 * s(ph)), en.potential[1],
                 limb + (m2, g), factor=1 / m2, factor_note="the mass m2 is missing"),
        Equation("PE_P (6.3)", "platform potential energy", g * (dyn.O7[2] + dp * c(px_) * c(py_)), en.potential[6],
                 plat + (dyn.O7[2], mp, g), factor=1 / mp, factor_note="the mass m_P is missing"),
    ]
