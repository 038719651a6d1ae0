"""The CasADi builder: the declared functions (derive/api.py) as CasADi functions that
evaluate the same program steps, solves and guards as the C (NaN outputs where a guard
fails), saved by make generate as generated/casadi/*.casadi."""

from __future__ import annotations

import numpy as np
import sympy as sp

from . import api
from . import kinematics as kin
from .emit import NEWTON, SCALARS, TYPE1_TOL, UnsupportedError
from .model import Model
from .program import THRESHOLDS, Program


def _to_sx(expr, env):
    import casadi as ca
    if expr.is_Symbol:
        return env[expr]
    if expr.is_Number or expr.is_NumberSymbol or (expr.is_number and not expr.free_symbols):
        return ca.SX(float(sp.N(expr, 30)))
    args = [_to_sx(a, env) for a in expr.args]
    if expr.is_Add:
        out = args[0]
        for a in args[1:]:
            out = out + a
        return out
    if expr.is_Mul:
        out = args[0]
        for a in args[1:]:
            out = out * a
        return out
    if expr.is_Pow:
        e = expr.exp
        if e == sp.Rational(1, 2):
            return ca.sqrt(args[0])
        if e.is_Integer:
            n = int(e)
            out = args[0] if n > 0 else 1 / args[0]
            base = out
            for _ in range(abs(n) - 1):
                out = out * base
            return out
        return args[0] ** args[1]
    table = {"sin": ca.sin, "cos": ca.cos, "atan": ca.atan, "atan2": ca.atan2, "Abs": ca.fabs,
             "Max": ca.fmax}
    name = type(expr).__name__
    if name in table:
        return table[name](*args)
    raise UnsupportedError(f"no CasADi counterpart for {name}: {expr}")


def casadi_eval(prog: Program, env: dict):
    """Evaluate every step of ``prog`` on CasADi SX values (env: input symbol -> SX)."""
    env = dict(env)
    for blk in prog.blocks:
        for s, e in blk.steps:
            env[s] = _to_sx(e, env)
    return env


_RELATIONS = {">": lambda a, b: a > b, ">=": lambda a, b: a >= b, "<": lambda a, b: a < b, "<=": lambda a, b: a <= b}


def casadi_guards(prog: Program, env: dict):
    """Where every guard of ``prog`` lets the function go on (a CasADi boolean SX; the
    thresholds at the double build's values); a NaN fails a guard as it does in the C."""
    import casadi as ca
    env = dict(env) | {THRESHOLDS[0]: ca.SX(TYPE1_TOL), THRESHOLDS[1]: ca.SX(SCALARS["double"]["dyn_tol"])}
    ok = ca.SX(1)
    for g in prog.guards:
        tests = [_RELATIONS[c.rel_op](_to_sx(c.lhs, env), _to_sx(c.rhs, env)) for c in g.conditions]
        if g.refuse:
            for t in tests:
                ok = ca.logic_and(ok, ca.logic_not(t))
        else:
            for t in tests:
                ok = ca.logic_and(ok, t)
    return ok


def casadi_functions(model: Model) -> dict:
    """The declared CasADi functions (derive/api.py): inputs ``geometry`` (the runtime
    vector) and the declared arguments, evaluating the same program steps as the C."""
    import casadi as ca
    geo = ca.SX.sym("geometry", len(kin.PARAMS))
    penv = {s: geo[k] for k, s in enumerate(kin.PARAMS)}

    def fn(decl: api.Function):
        """A function of one program's steps: its declared inputs are the program's
        input groups of those names (or, without groups, its inputs in order), the
        outputs its declared output steps, NaN where a guard fails."""
        prog, outs = model.programs[decl.program]
        args = [ca.SX.sym(a.name, a.size) for a in decl.inputs]
        groups = prog.groups or None
        if groups is None:
            if sum(a.size for a in decl.inputs) != len(prog.inputs):
                raise ValueError(f"{decl.name}: the declared inputs do not match program {decl.program}'s")
            bound = dict(zip(prog.inputs, [a[k] for a in args for k in range(a.size1())]))
        else:
            bound = {s_: v[k] for a, v in zip(decl.inputs, args) for k, s_ in enumerate(groups[a.name])}
            bound |= {s_: ca.SX(v) for name, v in decl.fixed for s_ in groups[name]}
        prog = prog.pruned([o for a in decl.outputs for key in a.keys for o in outs[key]])
        env = dict(penv) | bound
        env = casadi_eval(prog, env)
        ok = casadi_guards(prog, env)
        res = [ca.if_else(ok, ca.vertcat(*[env[o] if o in env else _to_sx(sp.sympify(o), env) for key in a.keys
                                           for o in outs[key]]), ca.DM.nan(a.size))
               for a in decl.outputs]
        return ca.Function(decl.casadi, [geo] + args, res, ["geometry"] + [a.name for a in decl.inputs],
                           [a.name for a in decl.outputs])

    out = {decl.casadi: fn(decl) for decl in api.FUNCTIONS if decl.casadi and decl.kind in ("kernel", "dynamics")}
    approx = out["foot_ik_approx"]
    loop = out["loop_equations"]
    # CasADi's functions mark a failure by NaN outputs (they have no statuses)
    # (steps and residuals to the rounding of the pose, so that the result is as tight as the C's;
    # both in the leg's units: z over l1 + l2, the loop equations over (l1 + l2)^2, the foot over
    # l1 + l2, so that legs of every size converge alike)
    opts = {"abstol": 1e-15, "abstolStep": 1e-15, "max_iter": NEWTON["maxit"]}
    xs = ca.SX.sym("x", 3)
    npar = len(kin.PARAMS)

    def scaled(p):
        """(the task's units (l1 + l2, 1, 1), l1 + l2) of the geometry at the head of p."""
        span = p[2] + p[3]
        return ca.vertcat(span, 1, 1), span
    # fk: solve loop_equations(geometry, x, cos theta, sin theta) = 0 for x.
    th, x0 = ca.SX.sym("theta", 3), ca.SX.sym("x0", 3)
    pth = ca.SX.sym("p", npar + 3)
    unit, span = scaled(pth)
    resid = ca.Function("fk_residual", [xs, pth], [loop(pth[:npar], xs * unit, ca.cos(pth[npar:]),
                                                         ca.sin(pth[npar:])) / span ** 2])
    solver = ca.rootfinder("fk_newton", "newton", resid, opts | {"error_on_fail": False})
    pt = ca.vertcat(geo, th)
    unit, _ = scaled(geo)
    xf = solver(x0 / unit, pt)
    # converged: the loop equations far below any real gap (1e-10 of (l1 + l2)^2), in the domain
    ok = ca.logic_and(ca.norm_inf(resid(xf, pt)) <= 1e-10,
                      ca.logic_and(ca.fabs(xf[1]) < np.pi / 2, ca.fabs(xf[2]) < np.pi / 2))
    out["fk"] = ca.Function("fk", [geo, th, x0], [ca.if_else(ok, xf * unit, ca.DM.nan(3))], ["geometry", "theta", "x0"],
                            ["x"])
    footf = out["foot"]
    target = ca.SX.sym("foot", 3)
    pf = ca.SX.sym("p", npar + 3)
    unit_f, span_f = scaled(pf)
    fresid = ca.Function("foot_residual", [xs, pf], [(footf(pf[:npar], xs * unit_f) - pf[npar:]) / span_f])
    # as the C: Newton from the report's mapping, and where that fails, from the home pose
    fsolver = ca.rootfinder("foot_newton", "newton", fresid, opts | {"error_on_fail": False})
    pv = ca.vertcat(geo, target)
    first = fsolver(approx(geo, target) / unit, pv)
    home = model.programs["home"]
    zh = casadi_eval(home[0], dict(penv))[home[1]["z_home"][0]]
    second = fsolver(ca.vertcat(zh, 0, 0) / unit, pv)

    def converged(v):
        return ca.logic_and(ca.norm_inf(fresid(v, pv)) <= 1e-10,
                            ca.logic_and(ca.fabs(v[1]) < np.pi / 2, ca.fabs(v[2]) < np.pi / 2))
    nan = ca.DM.nan(3)
    out["foot_ik"] = ca.Function("foot_ik", [geo, target],
                                 [ca.if_else(converged(first), first * unit,
                                             ca.if_else(converged(second), second * unit, nan))],
                                 ["geometry", "foot"], ["x"])
    out["body_ik"] = _casadi_body_ik(out)
    return out


def _casadi_body_ik(out: dict):
    """body_ik: robot (per leg in the order robot.LEGS: its geometry vector, mount, yaw;
    21 numbers each), body, feet -> x, theta; a failing leg's entries NaN (the C's
    statuses), each leg through leg_frame, foot_ik and ik as in the C."""
    import casadi as ca
    n = len(kin.PARAMS)
    per = n + 4
    robot, body, feet = ca.MX.sym("robot", 4 * per), ca.MX.sym("body", 6), ca.MX.sym("feet", 12)   # foot_ik: MX
    xs, ths = [], []
    for k in range(4):
        g = robot[per * k: per * k + n]
        mount, yaw = robot[per * k + n: per * k + n + 3], robot[per * k + n + 3]
        foot = out["leg_frame"](g, body, feet[3 * k: 3 * k + 3], mount, yaw)
        xk = out["foot_ik"](g, foot)
        th, _ = out["ik"](g, xk)
        both = ca.vertcat(xk, th)
        ok = ca.mmin(ca.fabs(both) < ca.inf)    # no NaN: the leg's foot inverse and IK succeeded (x != x folds to 0)
        xs.append(ca.if_else(ok, xk, ca.DM.nan(3)))
        ths.append(ca.if_else(ok, th, ca.DM.nan(3)))
    return ca.Function("body_ik", [robot, body, feet], [ca.vertcat(*xs), ca.vertcat(*ths)], ["robot", "body", "feet"],
                       ["x", "theta"])
