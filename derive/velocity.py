"""Velocity and acceleration kinematics, rederived from the loop equations.

Pure: programs of SymPy expressions out. Differentiating f_i(theta_i, x) = 0 in
time gives  E_i thetadot_i + (df_i/dx) xdot = 0  with

    E_i = df_i/dtheta_i = -A_i sin(theta_i) + B_i cos(theta_i)   (J_theta = diag(E))
    J_x = df/dx at fixed theta                                    (3 x 3)
    J   = -J_theta^-1 J_x,     thetadot = J xdot.

At the IK solution E_i^2 = A_i^2 + B_i^2 - C_i^2 = Delta_i: J_theta is singular
exactly on the type-1 boundary. J_x = 2 (S_i - O_ij) . dS_i/dx uses only the
spherical joints' motion in their limb planes (Kinematics.add_loop_jacobian).
Rates and accelerations: forward-mode tangents along xdot, then (xdot, xddot);
theta_i and phi_i through the limb's planar closure, a 2 x 2 system of determinant
E_i / 2 (Program.angle_rule with AngleRule.accel, Kinematics._limb_rules):
thetadot_i = 2 l2 (sin(phi_i) zdot_i - cos(phi_i) rdot_i) / E_i = (J xdot)_i, and
thetaddot_i = d/dt (J xdot)_i = (J xddot + Jdot xdot)_i from the same system with
the centripetal terms (docs/velocity.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import kinematics
from .kinematics import PARAMS, X, Kinematics
from .program import TYPE1_TOL, Program

XD = sp.symbols("xd_z xd_psi_x xd_psi_y", real=True)       # task velocity
XDD = sp.symbols("xdd_z xdd_psi_x xdd_psi_y", real=True)   # task acceleration


def limb_gradient(kin: Kinematics, i: int, theta_i, S) -> sp.Matrix:
    """D_i = df_i/dS_i (a row, 1 x 3) of f_i = A_i cos(theta_i) + B_i sin(theta_i) + C_i
    with r_i = e_i . S_i - b and z_i = S_i . z: D_i = (df/dr) e_i^T + (df/dz) z^T,
    df/dr = 2 r_i - 2 l1 cos(theta_i), df/dz = 2 z_i + 2 l1 sin(theta_i). The report's
    J_S is diag(D_1, D_2, D_3)."""
    r = (kin.e[i].T * S)[0] - kinematics.b
    zi = S[2]
    f = -2 * kinematics.l1 * r * sp.cos(theta_i) + 2 * kinematics.l1 * zi * sp.sin(theta_i) + r ** 2 + zi ** 2 \
        + kinematics.l1 ** 2 - kinematics.l2 ** 2
    return sp.Matrix([[sp.diff(f, s_) for s_ in S]])


@dataclass
class Position:
    """The position kinematics every velocity and dynamics program starts with."""

    pose: kinematics.Pose
    limbs: kinematics.Limbs
    angles: kinematics.Angles


def add_position(kin: Kinematics, prog: Program, need_psi_z: bool = False) -> Position:
    pose = kin.pose(prog, need_psi_z=need_psi_z)
    limbs = kin.limbs(prog, pose)
    return Position(pose, limbs, kin.angles(prog, limbs))


def add_rates(kin: Kinematics, prog: Program, q: list):
    """Rates and accelerations of the steps ``q`` (the generalised coordinates) as
    forward-mode tangents along xdot, then (xdot, xddot) reusing the first; the
    angles through their defining equations (Program.angle_rule). Returns (qdot, qddot)."""
    qd, dmap = prog.tangent(q, dict(zip(X, XD)), "velocities qdot (forward mode along xdot)", with_map=True,
                            level="rates")
    qd = [prog.named(f"qd_{n + 1}", v) for n, v in enumerate(qd)]
    qdd = prog.tangent(qd, dict(zip(X, XD)) | dict(zip(XD, XDD)),
                       "accelerations qddot (forward mode along xdot, xddot)", suffix="_ddt", known=dmap, level="rates")
    qdd = [prog.named(f"qdd_{n + 1}", v) for n, v in enumerate(qdd)]
    return qd, qdd


def coordinates(pos: Position) -> list:
    """The 12 generalised coordinates q = (theta, phi, O7, psi) as steps (of a program
    whose position kinematics ``pos`` is, built with need_psi_z)."""
    return list(pos.angles.theta) + list(pos.angles.phi) + [pos.pose.O7x, pos.pose.O7y, kinematics.z,
                                                            kinematics.psi_x, kinematics.psi_y, pos.pose.psi_z]


def type1_guard(prog: Program, pos: Position):
    """Away from type-1 singularities: |E_i| > PMLEG_TYPE1_TOL sqrt(A_i^2 + B_i^2) for
    every limb (sin(delta_i) above the threshold; J_theta = diag(E) is inverted)."""
    prog.guard([sp.Abs(E) <= TYPE1_TOL * sp.sqrt(R2) for E, R2 in zip(pos.angles.E, pos.limbs.R2)],
               "E_SINGULAR", "near a type-1 singularity (|E_i| <= TYPE1_TOL |(A_i, B_i)|)", name="type1",
               refuse=True)


def _jacobian_steps(kin: Kinematics, prog: Program, pos: Position):
    """J_x (theta held) and J = -diag(E)^-1 J_x as named steps (after add_position)."""
    ang = pos.angles
    _, Jx = kin.add_loop_jacobian(prog, pos.limbs, ang.ct, ang.st)
    type1_guard(prog, pos)
    prog.block("task-to-joint Jacobian J = -J_theta^-1 J_x")
    J = [[prog.define(f"J_{r + 1}{c + 1}", -Jx[r][c] / ang.E[r]) for c in range(3)] for r in range(3)]
    return Jx, J


def jacobian_program(kin: Kinematics):
    prog = Program("jacobian", list(X), PARAMS)
    pos = add_position(kin, prog)
    Jx, J = _jacobian_steps(kin, prog, pos)
    prog.block("type-2 measure det(J_x)")
    det = prog.define("det_Jx", sp.Matrix(Jx).det(method="berkowitz"))
    return prog, {"E": pos.angles.E, "R2": pos.limbs.R2, "Delta": pos.limbs.Delta,
                  "J": [e for row in J for e in row], "Jx": [e for row in Jx for e in row], "det_Jx": [det]}


def joint_rates_program(kin: Kinematics):
    """thetadot = J xdot, thetaddot = J xddot + Jdot xdot."""
    prog = Program("joint_rates", list(X) + list(XD) + list(XDD), PARAMS)
    pos = add_position(kin, prog, need_psi_z=True)
    qd, qdd = add_rates(kin, prog, coordinates(pos))
    type1_guard(prog, pos)
    prog.block("joint velocities thetadot = J xdot and accelerations thetaddot = J xddot + Jdot xdot")
    thd = [prog.define(f"thetad_{r + 1}", qd[r]) for r in range(3)]
    thdd = [prog.define(f"thetadd_{r + 1}", qdd[r]) for r in range(3)]
    return prog, {"E": pos.angles.E, "R2": pos.limbs.R2, "Delta": pos.limbs.Delta, "thetad": thd, "thetadd": thdd}


def passive_rates_program(kin: Kinematics):
    """Passive joint rates phidot (the report's J_xi,phi xdot) and phiddot, as
    forward-mode tangents of the IK's phi_i along (xdot, xddot)."""
    prog = Program("passive_rates", list(X) + list(XD) + list(XDD), PARAMS)
    pos = add_position(kin, prog)
    phid, dmap = prog.tangent(pos.angles.phi, dict(zip(X, XD)), "passive rates phidot along xdot", suffix="_dot",
                              with_map=True)
    phid = [prog.define(f"phid_{k + 1}", e) for k, e in enumerate(phid)]
    phidd = prog.tangent(phid, dict(zip(X, XD)) | dict(zip(XD, XDD)), "passive accelerations along (xdot, xddot)",
                         suffix="_ddt", known=dmap)
    phidd = [prog.define(f"phidd_{k + 1}", e) for k, e in enumerate(phidd)]
    return prog, {"phid": phid, "phidd": phidd}
