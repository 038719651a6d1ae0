"""Every named quantity of the derivation, in the order of DERIVATION.md.

Pure: a Model (derive.model.build_model) in, a list of Quantity out. Each entry
holds the SymPy expression the code uses (as one named step: in terms of the
named intermediates before it), the C function and CasADi file that implement it,
and, for the quantities defined in generic coordinates (energies, Lagrange
terms), the expression itself. Used by `python -m derive list|show` and by the
derivation report.
"""

from __future__ import annotations

import difflib
import functools
from dataclasses import dataclass

import sympy as sp

from . import api
from . import dynamics as dyn
from . import kinematics as kin


@dataclass
class Quantity:
    name: str
    section: str
    title: str
    expr: sp.Expr | sp.Matrix
    c_function: str = ""
    casadi: str = ""
    program: str = ""            # the model program holding it as a step ("" for generic expressions)

    @functools.cached_property
    def ops(self) -> int:
        return int(sp.count_ops(self.expr))


SECTIONS = [
    ("constraints", "Platform constraints"),
    ("parasitic", "Parasitic motion"),
    ("loop", "Loop equations"),
    ("ik", "Inverse kinematics"),
    ("passive", "Passive joints"),
    ("foot", "Foot map"),
    ("fk", "Forward kinematics (Newton)"),
    ("jacobians", "Jacobians"),
    ("accelerations", "Accelerations"),
    ("singularities", "Singularities"),
    ("energies", "Energies"),
    ("lagrangian", "Lagrangian and L_1 .. L_12"),
    ("multipliers", "Constraints, multiplier system and torques"),
    ("forward", "Task-space inertia and forward dynamics"),
    ("stiffness", "Foot stiffness (the virtual spring)"),
    ("robot", "The robot: a leg's frame on the body"),
]


_DERIVED: dict = {}          # (what, limb angles, platform angles) -> expressions; see energies()


def _derived(what: str, layout: kin.Layout, compute):
    key = (what, tuple(float(a) for a in layout.limb_angles_deg), tuple(float(a) for a in layout.platform_angles_deg))
    if key not in _DERIVED:
        if len(_DERIVED) >= 8:
            _DERIVED.clear()
        _DERIVED[key] = compute()
    return _DERIVED[key]


def energies(layout: kin.Layout, k: kin.Kinematics | None = None) -> dyn.Energies:
    """derive.dynamics.energies of a layout (``k``: its Kinematics, if at hand), derived
    once per process: the report's quantities and the audit of the report's printed
    equations (derive.report_equations) both read them. Shared: do not modify."""
    return dyn._energies(k or kin.Kinematics(layout))


def lagrange_terms(layout: kin.Layout, k: kin.Kinematics | None = None) -> tuple:
    """derive.dynamics.lagrange_terms (L_1 .. L_12) of the layout's energies, derived once
    per process, as energies()."""
    return _derived("lagrange_terms", layout, lambda: tuple(dyn.lagrange_terms(energies(layout, k))))


def _step(model, program: str, name: str):
    prog, _ = model.programs[program]
    sym = prog.step(name)
    return prog.values[sym]


def function_needs(model) -> list:
    """(declaration, the steps its outputs need) of every declared function (derive/api.py)."""
    needs = []
    for decl in api.FUNCTIONS:
        prog, outs = model.programs[decl.program]
        values = [v for a in decl.outputs for k in a.keys for v in outs.get(k, [])]
        needs.append((decl, prog.needed(values) | {v for v in values if isinstance(v, sp.Symbol)}))
    return needs


def implementing(needs: list, program: str, name: str) -> tuple[str, str]:
    """(C function, CasADi function) of the first declared functions that print
    ``program`` and need its step ``name`` for their outputs (``needs``: function_needs)."""
    sym = sp.Symbol(name, real=True)
    found = [d for d, need in needs if d.program == program and sym in need]
    return next((api.c_name(d) for d in found if d.c), ""), next((d.casadi for d in found if d.casadi), "")


def quantities(model) -> list[Quantity]:
    k = kin.Kinematics(kin.Layout.of(model.geometry))
    out: list[Quantity] = []

    def add(name, section, title, expr, c="", cas="", program=""):
        out.append(Quantity(name, section, title, expr, c, cas, program))

    needs = function_needs(model)

    def step(name, section, title, program):
        add(name, section, title, _step(model, program, name), *implementing(needs, program, name), program)

    # platform constraints n_i . S_i = 0 with the pose unknowns O7x, O7y, psi_z
    pz, ox, oy = sp.symbols("psi_z O7x O7y", real=True)
    R = kin.rot_x(sp.cos(kin.psi_x), sp.sin(kin.psi_x)) * kin.rot_y(sp.cos(kin.psi_y), sp.sin(kin.psi_y)) * \
        kin.rot_z(sp.cos(pz), sp.sin(pz))
    for i in range(3):
        S = sp.Matrix([ox, oy, kin.z]) + kin.p * R * k.c[i]
        add(f"constraint_{i + 1}", "constraints", f"spherical joint {i + 1} stays in limb plane {i + 1}: "
            f"n_{i + 1} . S_{i + 1} = 0", sp.expand((k.n[i].T * S)[0]), "pmleg_platform", "platform")
    step("P_z", "constraints", "P_z in P_z cos(psi_z) + Q_z sin(psi_z) = 0", "platform")
    step("Q_z", "constraints", "Q_z in P_z cos(psi_z) + Q_z sin(psi_z) = 0", "platform")
    for name, title in (("c_z", "cos(psi_z)"), ("s_z", "sin(psi_z)"), ("psi_z", "platform yaw psi_z"),
                        ("O7x", "platform centre x"), ("O7y", "platform centre y")):
        step(name, "parasitic", title, "platform")
    for i in (1, 2, 3):
        for name, title in ((f"r_{i}", f"radial offset of S_{i} from the actuator"),
                            (f"z_{i}", f"height of S_{i}"), (f"A_{i}", "A_i"), (f"B_{i}", "B_i"),
                            (f"C_{i}", "C_i"), (f"Delta_{i}", "discriminant Delta_i (type 1 at 0)")):
            step(name, "loop", title, "ik")
        add(f"f_{i}", "loop", f"loop equation of limb {i}",
            sp.Symbol(f"A_{i}") * sp.cos(sp.Symbol(f"theta_{i}")) + sp.Symbol(f"B_{i}") * sp.sin(sp.Symbol(f"theta_{i}"))
            + sp.Symbol(f"C_{i}"), "pmleg_fk", "loop_equations")
    for i in (1, 2, 3):
        for name, title in ((f"Xc_{i}", "(A^2 + B^2) cos(theta_i)"), (f"Ys_{i}", "(A^2 + B^2) sin(theta_i)"),
                            (f"theta_{i}", f"actuated angle theta_{i} (elbow-out)")):
            step(name, "ik", title, "ik")
        step(f"phi_{i}", "passive", f"passive angle phi_{i}", "ik")
    for a in "xyz":
        step(f"F_{a}", "foot", f"foot centre {a}", "foot")
    for name, title in (("z0", "report mapping: z"), ("psi_x0", "report mapping: psi_x"),
                        ("psi_y0", "report mapping: psi_y")):
        step(name, "foot", title, "foot_ik_approx")
    fprog, fout = model.programs["fk_newton"]
    add("J_x", "fk", "df/dx at fixed theta (the Newton Jacobian; type 2 where singular)",
        sp.Matrix(3, 3, [fprog.values.get(s, s) if isinstance(s, sp.Symbol) else s for s in fout["J"]]),
        "pmleg_fk", "fk")
    for i in (1, 2, 3):
        step(f"E_{i}", "jacobians", f"E_{i} = df_{i}/dtheta_{i}", "jacobian")
    jprog, jout = model.programs["jacobian"]
    add("J", "jacobians", "task-to-joint Jacobian J = -J_theta^-1 J_x (thetadot = J xdot)",
        sp.Matrix(3, 3, [jprog.values[s] for s in jout["J"]]), "pmleg_jacobian", "jacobian")
    nprog, nout = model.programs["foot_newton"]
    add("J_f", "jacobians", "foot Jacobian dF/dx", sp.Matrix(3, 3, [nprog.values.get(s, s) if isinstance(s, sp.Symbol)
                                                                    else s for s in nout["J"]]),
        "pmleg_foot_jacobian", "foot_jacobian")
    rprog, rout = model.programs["joint_rates"]

    def resolved(e):
        """The expression behind a step that only renames another step."""
        while isinstance(e, sp.Symbol) and e in rprog.values:
            e = rprog.values[e]
        return e
    for i in (1, 2, 3):
        add(f"thetad_{i}", "accelerations", f"joint velocity thetadot_{i} = (J xdot)_{i}, from limb {i}'s "
            "closure in its plane", resolved(rout["thetad"][i - 1]), "pmleg_joint_rates", "joint_rates", "joint_rates")
        add(f"thetadd_{i}", "accelerations", f"joint acceleration d/dt (J xdot)_{i}, from the same closure",
            resolved(rout["thetadd"][i - 1]), "pmleg_joint_rates", "joint_rates", "joint_rates")
    for i in (1, 2, 3):
        for name, title in ((f"phi_{i}_dot", f"passive joint velocity phidot_{i}"),
                            (f"phi_{i}_dot_ddt", f"passive joint acceleration phiddot_{i}")):
            add(name, "accelerations", title, rprog.values[rprog.step(name)], "", "passive_rates", "joint_rates")
    add("det_Jx", "singularities", "det(J_x), type 2 where 0", jprog.values[jout["det_Jx"][0]], "pmleg_singularity",
        "singularity", "jacobian")
    en = energies(k.layout, k)
    for name, T, V in zip(en.names, en.kinetic, en.potential):
        key = name.replace(" ", "_").replace("body", "").strip("_")
        add(f"T_{key}", "energies", f"kinetic energy, {name}", T, "pmleg_inverse_dynamics", "energy")
        add(f"V_{key}", "energies", f"potential energy, {name}", V, "pmleg_inverse_dynamics", "energy")
    add("Lagrangian", "lagrangian", "L = sum T - sum V", sum(en.kinetic) - sum(en.potential), "pmleg_inverse_dynamics")
    for n, Ln in enumerate(lagrange_terms(k.layout, k), start=1):
        add(f"L_{n}", "lagrangian", f"Lagrange term of q_{n} = {dyn.Q[n - 1].name[2:]} (evaluated in the projected "
            "Newton-Euler form, from the pieces below; equal, tests/test_dynamics_derivation.py)", Ln,
            "pmleg_inverse_dynamics", "inverse_dynamics")
    pieces = {}
    dyn.newton_euler_terms(k, name=lambda label, e: pieces.setdefault(label, e))
    for label, title in (("a_G", "platform COM acceleration a_G"), ("omega_b", "platform angular velocity, body frame"),
                         ("alpha_b", "platform angular acceleration, body frame"),
                         ("M_b", "platform moment I alpha_b + omega_b x I omega_b, body frame")):
        add(label, "lagrangian", title, sp.Matrix([pieces[f"{label}_{a}"] for a in "xyz"]), "pmleg_inverse_dynamics",
            "inverse_dynamics")
    G = dyn.constraints(k)
    dFdq = dyn.foot_jacobian_q()
    add("Gamma", "multipliers", "constraints Gamma = S_i(limb) - S_i(platform), 9 components", G,
        "pmleg_inverse_dynamics", "inverse_dynamics")
    add("Q_foot", "multipliers", "foot force as generalised force, Q_n = f . dF/dq_n",
        sp.Matrix([sum(dyn.FF[a] * dFdq[a, n] for a in range(3)) for n in range(12)]),
        "pmleg_inverse_dynamics", "inverse_dynamics")
    Mq = dyn.generalised_inertia(en)
    add("M_q", "forward", "generalised inertia d^2 T / dqdot^2 (T = 1/2 qdot^T M_q qdot; 12 x 12, the limb blocks "
        "theta_i, phi_i and the platform block O7, psi)", Mq, "pmleg_mass_matrix", "mass_matrix")
    mprog, mout = model.programs["mass_matrix"]
    add("M", "forward", "task-space inertia M = Jq^T M_q Jq, Jq = dq/dx (T = 1/2 xdot^T M xdot)",
        sp.Matrix(3, 3, [mprog.values[s] for s in mout["M"]]), "pmleg_mass_matrix", "mass_matrix", "mass_matrix")
    fprog, fout = model.programs["forward_dynamics"]
    add("r_x", "forward", "generalised forces on the task motions: J^T tau + (dF/dx)^T f - Jq^T L (L at xddot = 0)",
        sp.Matrix([fprog.values[s] for s in fout["r"]]), "pmleg_forward_dynamics", "forward_dynamics",
        "forward_dynamics")
    add("xdd", "forward", "task acceleration: M xddot = r_x, by Cramer's rule",
        sp.Matrix([fprog.values[s] for s in fout["xdd"]]), "pmleg_forward_dynamics", "forward_dynamics",
        "forward_dynamics")
    sprog, sout = model.programs["foot_stiffness"]
    add("K_foot", "stiffness", "foot stiffness K = B^T diag(k_theta) B, B = J Jf^-1 (f = K dF)",
        sp.Matrix(3, 3, [sprog.values[s] for s in sout["K"]]), "pmleg_foot_stiffness", "foot_stiffness",
        "foot_stiffness")
    lprog, lout = model.programs["leg_frame"]
    add("F_leg", "robot", "a foot centre F given in the world, in the base frame of leg k: "
        "F_leg = Rz(yaw_k)^T (R^T (F - p) - mount_k), R = Rz(yaw) Ry(pitch) Rx(roll) of the body at p",
        sp.Matrix([lprog.expand(v) for v in lout["F_leg"]]), "pmleg_body_ik", "body_ik", "leg_frame")
    return out


def find(model, name: str) -> Quantity:
    qs = {q.name: q for q in quantities(model)}
    if name in qs:
        return qs[name]
    close = difflib.get_close_matches(name, list(qs), n=6, cutoff=0.5)
    raise KeyError(f"no quantity {name!r}" + (f"; did you mean: {', '.join(close)}?" if close else
                                                "; `python -m derive list` shows them all"))


def _latex_names() -> dict:
    names = {kin.grav: "g", kin.ip_xx: r"I_{P,x}", kin.ip_yy: r"I_{P,y}", kin.ip_zz: r"I_{P,z}",
             kin.psi_x: r"\psi_x", kin.psi_y: r"\psi_y", kin.z: "z"}
    labels = [r"\theta_{%d}" % i for i in (1, 2, 3)] + [r"\phi_{%d}" % i for i in (1, 2, 3)] + \
        ["O_{7x}", "O_{7y}", "O_{7z}", r"\psi_x", r"\psi_y", r"\psi_z"]
    for q, qd, qdd, lab in zip(dyn.Q, dyn.QD, dyn.QDD, labels):
        names[q], names[qd], names[qdd] = lab, r"\dot{%s}" % lab, r"\ddot{%s}" % lab
    return names


def latex(q: Quantity) -> str:
    """LaTeX of the quantity, exactly the expression the code is built from."""
    expr = q.expr
    names = _latex_names()
    for s in expr.free_symbols:
        if s not in names:
            base, _, idx = s.name.partition("_")
            if base.startswith("sqrt") and idx:
                names[s] = r"\sqrt{\%s_{%s}}" % (base[4:], idx)
            elif base in ("Delta", "theta", "phi", "psi") and idx:
                names[s] = r"\%s_{%s}" % (base, idx)
    return sp.latex(expr, symbol_names=names)
