"""The generated API, declared once: every public function with its arguments,
units, statuses, documentation and the derivation it prints.

Pure data: no SymPy, no files. The C header's prototypes and documentation, the
CasADi functions' signatures, the manifest (and through it the tests' bindings,
the firmware checks and the benchmark) and `python -m derive list` all read
these declarations. A new function needs its derivation (a program of
derive.kinematics / velocity / dynamics) and an entry in FUNCTIONS.
"""

from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass

#: The contract's statuses (value, meaning), in the order of the header's enum.
STATUSES = (("OK", 0, "success"), ("E_INPUT", -1, "a NULL pointer or a non-finite or out-of-domain input"),
            ("E_UNREACHABLE", -2, "no inverse-kinematics solution"), ("E_SINGULAR", -3, "at a singularity"),
            ("E_NOCONVERGE", -4, "an iteration failed"))


@dataclass(frozen=True)
class Arg:
    """One array argument: ``size`` numbers, documented with their units.

    ``optional``: the caller may pass NULL (C only; CasADi always takes it).
    ``key``: the entries of the derivation program's outputs it holds, in order
    (default: its own name), for outputs of a straight-line function.
    ``domain``: what an input must be, else PMLEG_E_INPUT: ``finite``, or ``task``
    (finite task coordinates with |psi_x|, |psi_y| < pi/2)."""

    name: str
    size: int
    doc: str
    optional: bool = False
    key: tuple[str, ...] = ()
    domain: str = "finite"
    type: str = "real"            # or "int" (statuses)

    @property
    def keys(self) -> tuple[str, ...]:
        return self.key or (self.name,)


@dataclass(frozen=True)
class Function:
    """A public function.

    ``kind`` says how its body is built: ``kernel`` (a straight-line derivation
    program: ``program`` in, ``outputs`` out), ``newton`` (an iteration on the steps
    of ``program``), ``dynamics`` (the multiplier system of the dynamics program) or
    ``composite`` (calls of the others). ``c`` and ``casadi`` say which backends
    have it (``casadi`` is the name of its CasADi function, saved as NAME.casadi).
    ``statuses`` are (status, when) beyond PMLEG_OK and PMLEG_E_INPUT."""

    name: str
    summary: tuple[str, ...]
    inputs: tuple[Arg, ...]
    outputs: tuple[Arg, ...]
    program: str
    implements: str
    kind: str = "kernel"
    notes: tuple[str, ...] = ()
    statuses: tuple[tuple[str, str], ...] = ()
    statuses_as: str = ""
    c: bool = True
    casadi: str | None = None
    fixed: tuple[tuple[str, float], ...] = ()     # inputs of the program it sets itself, (name, value)
    on: str = "geometry"          # its first argument: the leg's geometry, or the robot (ROBOT_FIELDS)

    @property
    def args(self) -> tuple[Arg, ...]:
        return self.inputs + self.outputs


#: The robot struct (pmleg_robot): four legs on a body, in the order robot.LEGS; (field, C type
#: of an entry, its dimensions, documentation). "geometry" is the leg's struct.
ROBOT_FIELDS = (("leg", "geometry", (4,), "each leg's geometry (calibrated legs may differ)"),
                ("mount", "real", (4, 3), "each leg's base frame origin in the body frame [m]"),
                ("yaw", "real", (4,), "each leg's base frame yaw about the body's z axis [rad]"))

# --- the arguments --------------------------------------------------------------------
X = Arg("x", 3, "task coordinates (z [m], psi_x [rad], psi_y [rad]), |psi| < pi/2", domain="task")
XD = Arg("xd", 3, "task velocity (m/s, rad/s, rad/s)")
XDD = Arg("xdd", 3, "task acceleration (m/s^2, rad/s^2, rad/s^2)")
F_FOOT = Arg("f_foot", 3, "force the environment exerts on the foot centre, base frame [N]")
TAU = Arg("tau", 3, "actuator torques about the joint axes, positive increasing theta [N m]")
THETA = Arg("theta", 3, "actuated joint angles [rad]")
FOOT = Arg("foot", 3, "foot centre (x, y, z) [m]")
J = Arg("J", 9, "row-major 3x3, J[3 i + k] = d theta_i / d x_k [rad/m, rad/rad]")
_TYPE1 = ("E_SINGULAR", "near a type-1 singularity: |E_i| <= PMLEG_TYPE1_TOL sqrt(A_i^2 + B_i^2)")
_UNREACHABLE = ("E_UNREACHABLE", "where the IK has no solution")
_DYNAMICS = (("E_SINGULAR", "at type-1 singularities (as pmleg_jacobian) and where the multiplier system is "
                            "singular (type 2: the platform cannot be held)"), _UNREACHABLE)

FUNCTIONS = (
    Function(
        "platform", ("Platform pose from the task coordinates (closed form, any layout).",),
        (X,), (Arg("pose", 6, "(O7x, O7y, O7z [m], psi_x, psi_y, psi_z [rad])"),),
        "platform", "derive/kinematics.py Kinematics.add_parasitic (platform constraints n_i . S_i = 0)",
        notes=("O7x, O7y, psi_z are the parasitic motion fixed by the three limb planes.",),
        statuses=(("E_SINGULAR", "if the plane constraints degenerate (P_z = Q_z = 0)"),), casadi="platform"),
    Function(
        "ik", ("Inverse kinematics: actuated and passive joint angles, elbow-out branch.",),
        (X,), (THETA, Arg("phi", 3, "passive (upper link) angles [rad]", optional=True)),
        "ik", "derive/kinematics.py Kinematics.add_limbs, add_angles (loop equations f_i)",
        notes=("theta_i = atan2(B_i, A_i) + atan2(sqrt(Delta_i), -C_i), finite where C_i = A_i.",),
        statuses=(("E_UNREACHABLE", "if any Delta_i < 0 (a limb cannot close)"),
                  ("E_SINGULAR", "if the platform constraints degenerate")), casadi="ik"),
    Function(
        "foot", ("Foot centre F = O7 + R (0, 0, -leg) in base coordinates.",),
        (X,), (FOOT,), "foot", "derive/kinematics.py Kinematics.foot", casadi="foot"),
    Function(
        "foot_ik", ("Exact inverse of pmleg_foot: the task coordinates that put the foot centre",
                    "at foot[3] [m]. Newton's method with the analytic dF/dx, from the report's",
                    "approximate mapping (pmleg_foot_ik_approx), then from the home pose."),
        (FOOT,), (Arg("x", 3, "task coordinates"),), "foot_newton",
        "derive/kinematics.py Kinematics.foot_jacobian_program", kind="newton",
        statuses=(("E_UNREACHABLE", "if the foot point maps to a task point where a limb cannot close"),
                  ("E_NOCONVERGE", "if no iteration converges in the domain")), casadi="foot_ik"),
    Function(
        "foot_ik_approx", ("The report's approximate foot-to-task mapping, in these frames:",
                           "z = F_z + leg, psi_x = atan(F_y / h), psi_y = atan(-F_x / h), h = -(F_z + leg).",
                           "Not exact (see docs/kinematics.md for its error); pmleg_foot_ik uses it as a guess."),
        (FOOT,), (Arg("x", 3, "task coordinates of the mapping"),), "foot_ik_approx",
        "derive/kinematics.py foot_ik_approx_program",
        statuses=(("E_UNREACHABLE", "if h <= 0 (platform not below the base)"),), casadi="foot_ik_approx"),
    Function(
        "fk", ("Forward kinematics: task coordinates from the actuated joint angles.",
               "Newton's method on the loop equations f_i(theta, x) = 0 with the analytic",
               "Jacobian df/dx, from x0 (typically the previous tick's solution) or, if x0",
               "is NULL, from the home pose (z_home, 0, 0), z_home = mid-stroke of the",
               "untilted platform. The forward kinematics has several assembly modes: the",
               "one returned is the one Newton reaches from the guess."),
        (THETA, Arg("x0", 3, "initial guess (task coordinates)", optional=True, domain="task")),
        (Arg("x", 3, "task coordinates"),),
        "fk_newton", "derive/kinematics.py Kinematics.fk_program", kind="newton",
        statuses=(("E_NOCONVERGE", "if the iteration fails or leaves |psi| < pi/2"),), casadi="fk"),
    Function(
        "jacobian", ("Task-to-joint Jacobian J = -J_theta^-1 J_x: thetadot = J xdot.",),
        (X,), (J,), "jacobian", "derive/velocity.py jacobian_program",
        notes=("J_theta = diag(E_i), E_i = df_i/dtheta_i; J_x = df/dx at fixed theta.",),
        statuses=(_TYPE1, _UNREACHABLE), casadi="jacobian"),
    Function(
        "foot_jacobian", ("Foot Jacobian: footdot = Jf xdot.",),
        (X,), (Arg("Jf", 9, "row-major 3x3, Jf[3 i + k] = d F_i / d x_k [m/m, m/rad]", key=("J",)),),
        "foot_jacobian", "derive/kinematics.py Kinematics.foot_jacobian_program", casadi="foot_jacobian"),
    Function(
        "joint_rates", ("Joint velocities and accelerations from task velocities and accelerations:",
                        "thetad = J xd, thetadd = J xdd + Jdot xd."),
        (X, XD, XDD), (Arg("thetad", 3, "joint velocities [rad/s]"), Arg("thetadd", 3, "joint accelerations [rad/s^2]")),
        "joint_rates", "derive/velocity.py joint_rates_program", statuses_as="jacobian", casadi="joint_rates"),
    Function(
        "singularity", ("Singularity measures at a reachable task point.",),
        (X,), (Arg("s", 4, "Delta_1, Delta_2, Delta_3 [m^4] (type 1 where 0) and det(df/dx) at fixed theta "
                           "[m^6/rad^2] (type 2 where 0)", key=("Delta", "det_Jx")),),
        "jacobian", "derive/velocity.py jacobian_program", statuses=(_UNREACHABLE,), casadi="singularity"),
    Function(
        "inverse_dynamics", ("Inverse dynamics: actuator torques for a task trajectory point and a foot force.",),
        (X, XD, XDD, F_FOOT), (TAU,), "dynamics", "derive/dynamics.py dynamics_program", kind="dynamics",
        notes=("Lagrange's equations with multipliers over q = (theta, phi, O7, psi): the 9",
               "passive rows give the multipliers (the 3 upper-link rows directly, the 6",
               "platform rows, projected on the task motions, as a 3x3 system), the 3",
               "actuated rows the torques."),
        statuses=_DYNAMICS, casadi="inverse_dynamics"),
    Function(
        "inverse_dynamics_multipliers", ("pmleg_inverse_dynamics, also returning the Lagrange multipliers.",),
        (X, XD, XDD, F_FOOT),
        (TAU, Arg("lambda", 9, "lambda[3 i .. 3 i + 2] = force the platform exerts on limb i at its spherical "
                               "joint S_i, base frame [N] (the joint reaction; the limb pushes back with -lambda_i)")),
        "dynamics", "derive/dynamics.py dynamics_program", kind="dynamics", statuses_as="inverse_dynamics",
        casadi="inverse_dynamics_multipliers"),
    Function(
        "leg_update", ("One leg's control tick in one call: theta of pmleg_ik (without phi), J of",
                       "pmleg_jacobian and tau of pmleg_inverse_dynamics, from the same statements,",
                       "with the kinematics levels they share computed once."),
        (X, XD, XDD, F_FOOT), (THETA, Arg("J", 9, "thetadot = J xdot, row-major [rad/m, 1]"), TAU),
        "dynamics", "derive/kinematics.py ik_program, derive/velocity.py jacobian_program, "
                    "derive/dynamics.py dynamics_program", kind="composite",
        notes=("PMLEG_E_INPUT if any of the three would refuse its inputs; otherwise the status",
               "of the first of them that fails. On any error none of the outputs is written."),
        statuses_as="inverse_dynamics"),
    Function(
        "foot_force", ("Foot force from measured actuator torques at a known state: the exact inverse",
                       "of pmleg_inverse_dynamics in f_foot, compensating the leg's own dynamics and",
                       "gravity (the multiplier system run backwards: tau gives the upper-link forces,",
                       "then (dF/dx)^T f)."),
        (X, XD, XDD, Arg("tau", 3, "measured actuator torques [N m]")), (F_FOOT,),
        "dynamics", "derive/dynamics.py dynamics_program", kind="dynamics", fixed=(("f_foot", 0.0),),
        statuses=(("E_SINGULAR", "as pmleg_inverse_dynamics, or where the foot Jacobian dF/dx is singular "
                                 "(its measure at or below PMLEG_DYN_TOL)"), _UNREACHABLE),
        casadi="foot_force"),
    Function(
        "mass_matrix", ("Task-space inertia M(x): the kinetic energy is T = 1/2 xd^T M xd.",),
        (X,), (Arg("M", 9, "row-major 3x3, symmetric, positive definite: M[0] [kg], M[1], M[2], M[3], M[6] "
                           "[kg m], the rest [kg m^2]"),),
        "mass_matrix", "derive/dynamics.py add_mass_matrix (M = Jq^T M_q Jq, M_q = d^2 T / dqdot^2)",
        notes=("Jq = dq/dx over the 12 generalised coordinates, M_q the generalised inertia of",
               "the 7 bodies (the energies of pmleg_inverse_dynamics)."),
        statuses=(_TYPE1, _UNREACHABLE), casadi="mass_matrix"),
    Function(
        "forward_dynamics", ("Forward dynamics: the task acceleration that the actuator torques tau and the",
                             "foot force f_foot produce at (x, xd); the exact inverse of",
                             "pmleg_inverse_dynamics in xdd."),
        (X, XD, TAU, F_FOOT), (XDD,),
        "forward_dynamics", "derive/dynamics.py forward_dynamics_program", fixed=(("xdd", 0.0),),
        notes=("Lagrange's equations projected on the task motions (the constraint forces do no",
               "work on them): M xdd = J^T tau + (dF/dx)^T f_foot - Jq^T L(xdd = 0), M of",
               "pmleg_mass_matrix. No multiplier is solved for, so it is defined through",
               "type-2 singularities too, where pmleg_inverse_dynamics refuses."),
        statuses=(("E_SINGULAR", "at type-1 singularities (as pmleg_jacobian) and where M is singular (its "
                                 "measure det(M) / (M_11 M_22 M_33) at or below PMLEG_DYN_TOL: a leg without "
                                 "mass)"), _UNREACHABLE),
        casadi="forward_dynamics"),
    Function(
        "foot_stiffness", ("Cartesian stiffness at the foot of the joint stiffnesses k_theta (servo gains,",
                           "or current limits over the allowed error), at zero load: the foot force",
                           "f = K dF holds a small foot displacement dF."),
        (X, Arg("k_theta", 3, "joint stiffnesses [N m/rad]")),
        (Arg("K", 9, "row-major 3x3, symmetric [N/m]"),), "foot_stiffness",
        "derive/dynamics.py foot_stiffness_program (K = B^T diag(k_theta) B, B = J Jf^-1)",
        notes=("By virtual work on the massless leg: the joints resist tau = -k_theta dtheta,",
               "dtheta = J dx, dF = Jf dx, and J^T tau + Jf^T f = 0."),
        statuses=(("E_SINGULAR", "at type-1 singularities (as pmleg_jacobian) and where K is not finite "
                                 "(a singular foot Jacobian: the leg holds the foot rigidly in some direction)"),
                  _UNREACHABLE),
        casadi="foot_stiffness"),
    Function(
        "body_ik", ("Whole-body inverse kinematics: the task coordinates and joint angles of the four",
                    "legs that put their feet at feet[12] (world) with the body at body[6]."),
        (Arg("body", 6, "the body in the world: x, y, z [m], roll, pitch, yaw [rad], R = Rz(yaw) Ry(pitch) "
                        "Rx(roll)"),
         Arg("feet", 12, "the foot centres in the world, legs fl, fr, rl, rr [m]")),
        (Arg("x", 12, "each leg's task coordinates (z [m], psi_x, psi_y [rad]), legs in the order of feet"),
         Arg("theta", 12, "each leg's actuated joint angles [rad]"),
         Arg("status", 4, "each leg's status (that of pmleg_foot_ik, then pmleg_ik)", type="int")),
        "leg_frame", "derive/kinematics.py leg_frame_program, then pmleg_foot_ik and pmleg_ik per leg",
        kind="composite", on="robot",
        statuses=(("E_UNREACHABLE", "if a leg's foot point maps to a task point where a limb cannot close"),
                  ("E_NOCONVERGE", "if the foot inverse of a leg does not converge"),
                  ("E_SINGULAR", "if a leg's platform constraints degenerate")),
        notes=("Each foot in its leg's base frame, F_leg = Rz(yaw)^T (R^T (F - body) - mount),",
               "then the exact foot inverse and the IK of that leg's geometry. Returns",
               "PMLEG_OK when all four legs are, else the first failing leg's status; a",
               "failing leg's x and theta are left as they were, the others are written;",
               "status is written unless an argument is NULL."),
        casadi="body_ik"),
    # CasADi only: intermediate quantities the contract has no C function for
    Function(
        "loop_equations", ("The loop equations f_i = A_i cos(theta_i) + B_i sin(theta_i) + C_i [m^2].",),
        (X, Arg("cos_theta", 3, "cos(theta_i)"), Arg("sin_theta", 3, "sin(theta_i)")),
        (Arg("f", 3, "loop equations [m^2]"),), "fk_newton", "derive/kinematics.py Kinematics.add_loop_jacobian",
        c=False, casadi="loop_equations"),
    Function(
        "passive_rates", ("Passive joint velocities and accelerations (the report's J_xi,phi).",),
        (X, XD, XDD), (Arg("phid", 3, "passive joint velocities [rad/s]"),
                       Arg("phidd", 3, "passive joint accelerations [rad/s^2]")),
        "passive_rates", "derive/velocity.py passive_rates_program", c=False, casadi="passive_rates"),
    Function(
        "leg_frame", ("A foot centre given in the world in one leg's base frame (pmleg_body_ik's frames).",),
        (Arg("body", 6, "the body in the world: x, y, z [m], roll, pitch, yaw [rad]"),
         Arg("foot", 3, "a foot centre in the world [m]"), Arg("mount", 3, "the leg's base frame origin, body "
                                                                         "frame [m]"),
         Arg("yaw", 1, "the leg's base frame yaw [rad]")),
        (Arg("foot_leg", 3, "the foot centre in the leg's base frame [m]", key=("F_leg",)),),
        "leg_frame", "derive/kinematics.py leg_frame_program", c=False, casadi="leg_frame"),
    Function(
        "energy", ("Kinetic and potential energy of the leg [J].",),
        (X, XD), (Arg("kinetic", 1, "kinetic energy [J]", key=("T",)), Arg("potential", 1, "potential energy [J]",
                                                                            key=("V",))),
        "energy", "derive/dynamics.py energy_program", c=False, casadi="energy"),
)

BY_NAME = {f.name: f for f in FUNCTIONS}


def c_name(fn: Function, prefix: str = "pmleg") -> str:
    return f"{prefix}_{fn.name}"


def prototype(fn: Function, scalar: str = "double", prefix: str = "pmleg") -> str:
    """The C prototype, wrapped after 110 columns like the rest of the header."""
    head = f"int {c_name(fn, prefix)}("
    first = f"const {prefix}_robot *r" if fn.on == "robot" else f"const {prefix}_geometry *g"
    args = [first] + [f"const {scalar} {a.name}[{a.size}]" for a in fn.inputs] + \
        [f"{'int' if a.type == 'int' else scalar} {a.name}[{a.size}]" for a in fn.outputs]
    lines, line = [], head
    for k, a in enumerate(args):
        piece = a + (", " if k + 1 < len(args) else ")")
        if len(line) + len(piece.rstrip()) > 110 and line.strip() != head.strip():
            lines.append(line.rstrip())
            line = " " * len(head)
        line += piece
    lines.append(line)
    return "\n".join(lines)


def doc_lines(fn: Function, macro: str = "PMLEG", prefix: str = "pmleg", width: int = 84) -> list[str]:
    """The header comment's lines (without the cost and derivation lines), wrapped."""
    def local(text: str) -> str:
        return text.replace("PMLEG_", f"{macro}_").replace("pmleg_", f"{prefix}_")

    def wrap(text: str, indent: int = 0, first: str = "") -> list[str]:
        # a unit in brackets stays on one line
        text = re.sub(r"\[[^\]]*\]", lambda m: m.group(0).replace(" ", "\0"), local(text))
        lines = textwrap.wrap(text, width, initial_indent=first, subsequent_indent=" " * indent,
                              break_on_hyphens=False) or [first.rstrip()]
        return [line.replace("\0", " ") for line in lines]
    out = [local(s) for s in fn.summary] + [""]
    column = max(10, max(len(f"{a.name}[{a.size}]") for a in fn.args) + 1)
    for a in fn.args:
        text = ("out: " if a in fn.outputs else "") + a.doc + ("; may be NULL" if a.optional else "")
        out += wrap(text, column, f"{a.name}[{a.size}]".ljust(column))
    tail = [local(s) for s in fn.notes]
    if fn.statuses_as:
        tail.append(f"Statuses as {prefix}_{fn.statuses_as}.")
    for k, (status, when) in enumerate(fn.statuses):
        tail += wrap(f"{macro}_{status} {when}" + (";" if k + 1 < len(fn.statuses) else "."))
    return out + ([""] + tail if tail else [])
