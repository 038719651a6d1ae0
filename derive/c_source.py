"""The C library's source: templates/pmleg.h.jinja and pmleg.c.jinja filled from the
model, for the double and the float build (:func:`render_c`): the straight-line
functions' bodies (:func:`kernel_body`), the calls of the shared blocks, the guards
several functions check, the default geometry's and robot's initializers, and the
constants of the library's own trigonometry."""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

from . import api
from . import dynamics as dyn
from . import elementary
from . import kinematics as kin
from . import templating
from .c_printer import CKernel, CPrinter, conditions
from .emit import BY_POINTER, ENTRIES, FLATTEN, INLINE_CHECKS, LEVEL_RUNS, LEVELS, NEWTON, SCALARS, TYPE1_TOL
from .geometry import PARAM_NAMES, PARAMETERS, Geometry
from .model import NONNEGATIVE, PARAM_FIELDS, POSITIVE, Model, Shared, c_functions, entered_by
from .program import THRESHOLDS, Program
from .robot import LEGS


def _run_users(model: Model) -> dict:
    """run -> the C functions that enter through it (the Newton iterations by their
    step functions), for the comment above it."""
    c_name = {"foot_newton": "foot_newton_step", "fk_newton": "fk_newton_step"}
    out = {}
    for fn, run in model.runs.items():
        out.setdefault(run, []).append(c_name.get(fn, fn))
    return out


def designated(g: Geometry, printer: "CPrinter") -> list[str]:
    """``.key = value`` of every parameter of ``g`` (geometry.PARAMETERS), in struct order."""
    out = []
    for prm in PARAMETERS:
        value = getattr(g, prm.key)
        text = "{" + ", ".join(printer.literal(v) for v in value) + "}" if prm.size > 1 else printer.literal(value)
        out.append(f".{prm.key} = {text}")
    return out


def default_initializer(g: Geometry, printer: "CPrinter") -> list[str]:
    """The lines of the default geometry's initializer: one designated initializer per
    parameter, with its unit."""
    return [f"{d + ',':<30} /* [{prm.unit}] */" for d, prm in zip(designated(g, printer), PARAMETERS)]


def trig_context(printer: CPrinter) -> dict:
    """The own sin/cos/atan2's constants (derive/elementary.py), printed for one build."""
    k = elementary.kernels(printer.scalar)

    def lit(v) -> str:
        text = printer.literal(float(v))
        return f"({text})" if text.startswith("-") else text

    def horner(var: str, coeffs) -> str:
        """c0 + var (c1 + var (c2 + ...)), one coefficient per line (the template indents)."""
        head = [f"({lit(coeffs[0])}"] + [f" + {var} * ({lit(c)}" for c in coeffs[1:]]
        return "\n".join(head) + ")" * len(coeffs)
    return {"sin_poly": horner("r2", k.sin), "cos_poly": horner("r2", k.cos), "atan_poly": horner("u2", k.atan),
            "pio2": [lit(v) for v in k.pio2], "reduce_max": lit(k.reduce_max), "two_over_pi": lit(k.two_over_pi),
            "quarter_pi": lit(k.quarter_pi), "centres": [lit(v) for v in k.centres],
            "centre_atans": [lit(v) for v in k.centre_atans], "splits": [lit(v) for v in k.splits]}


def _lambda_inputs(model: Model, dout: dict) -> list:
    """(name, source) of what pmleg_dynamics_lambda reads from its arguments: the foot
    force components it uses, mu and kappa. Its blocks are a CSE segment of their
    own; any other step of the torques' segment they read would be undefined there."""
    kern = model.kernels["dynamics"]
    lam = CKernel("dynamics_lambda", kern.since(dyn.MULTIPLIERS_ONLY))
    inputs = [(n, f"f[{i}]") for i, n in enumerate(("f_x", "f_y", "f_z")) if lam.uses(n)] + \
        [(str(m), f"mu[{i}]") for i, m in enumerate(dout["mu"])] + \
        [(str(m), f"kap[{i}]") for i, m in enumerate(dout["kappa"])]
    own = {n for blk in lam.blocks for n in blk.defines}
    torques = {n for blk in kern.until(dyn.MULTIPLIERS_ONLY) for n in blk.defines}
    stray = sorted(n for n in torques - own - {n for n, _ in inputs} if lam.uses(n))
    if stray:
        raise ValueError(f"the multipliers' blocks read {stray} of the torques' blocks: pass them to "
                         "pmleg_dynamics_lambda")
    return inputs


def param_mask(params) -> str:
    """The C mask of pmleg_geometry_ok for ``params``: bit k = the k-th field of the
    struct (geometry.PARAMETERS order, arrays entry by entry)."""
    order = list(PARAM_FIELDS)
    bits = sum(1 << order.index(p.name) for p in params)
    return f"0x{bits:05x}UL"


def geometry_checker() -> list:
    """(C field, rule) of every number of the struct in order, for pmleg_geometry_ok:
    rule 1 = a length (> 0), 2 = a mass or an inertia (>= 0), 0 = finite only."""
    return [(fld, 1 if n in POSITIVE else 2 if n in NONNEGATIVE else 0) for n, fld in PARAM_FIELDS.items()]


def _is_angle(prog: Program, sym) -> bool:
    return isinstance(prog.values.get(sym), sp.atan2)


@dataclass


class SharedCall:
    """In a function's blocks, the call of a Shared function in place of its blocks:
    printed by the blocks macro like a block (an array, the call, the steps it
    exports as local constants)."""

    shared: "Shared"
    ops: int
    used: frozenset = frozenset()          # the exports this caller reads
    access: str = "core."                  # how the caller reaches its struct
    guard: object = None
    assignments: tuple = ()

    @property
    def title(self) -> str:
        return f"{self.shared.prefix}: {self.shared.name}() (the statements of {' and '.join(self.shared.users)})"

    @property
    def defines(self) -> list[str]:
        return list(self.shared.exports)

    def reads(self) -> frozenset:
        return frozenset()

    def statements(self, printer: "CPrinter") -> list[tuple[str, str]]:
        arr = f"{self.shared.name}_out"
        lines = [(f"{printer.scalar} {arr}[{len(self.shared.exports)}];", arr),
                 (f"{printer.prefix}_{self.shared.name}(g, {'core' if self.access == 'core->' else '&core'}, {arr});",
                  "")]
        return lines + [(f"const {printer.scalar} {n} = {arr}[{k}];", n) for k, n in enumerate(self.shared.exports)
                        if n in self.used]


def _with_shared_calls(model: Model, name: str, blocks: list, returns=frozenset(), access: str = "core.") -> list:
    """The blocks of a function, each run of a Shared function's blocks replaced by its
    call (``returns``: the names its outputs read, which the call must unpack too)."""
    for sh in model.shared.values():
        if name in sh.users:
            mine = sh.blocks(model.kernels[name])
            at = blocks.index(mine[0])
            if blocks[at:at + len(mine)] != mine:
                raise ValueError(f"{name}: the {sh.prefix!r} blocks are not consecutive")
            used = frozenset(returns).union(*(b.reads() for b in blocks[at + len(mine):]))
            blocks = blocks[:at] + [SharedCall(sh, sum(b.ops for b in mine), used, access)] + blocks[at + len(mine):]
    return blocks


def kernel_body(model: Model, decl: api.Function, printer: CPrinter, sc: dict) -> dict:
    """What the generic C body of a straight-line function (kind ``kernel``) prints,
    from its declaration and its kernel: the argument checks, its levels, its own
    blocks (those only an optional output needs under that output's test), and each
    output checked (finite; atan2 results only for NaN) before any is written."""
    kern = model.kernels[decl.name]
    prog, outs = model.programs[decl.program]
    fields = [f for n in model.level[decl.name] for f in model.core.fields[n]]
    access = "core->" if decl.name in BY_POINTER else "core."
    out_printer = printer.reading(fields, access)
    values = {a.name: [v for key in a.keys for v in outs[key]] for a in decl.outputs}
    required = prog.needed([v for a in decl.outputs if not a.optional for v in values[a.name]])
    groups = prog.groups or {}
    own = _with_shared_calls(model, decl.name, kern.blocks,
                             {q.name for v in values.values() for e in v for q in sp.sympify(e).free_symbols}, access)
    inputs, start = [], 0
    for a in decl.inputs:
        syms = groups.get(a.name) or prog.inputs[start:start + a.size]
        start += a.size
        reads = frozenset().union(*(b.reads() for b in own)) | \
            {q.name for v in values.values() for e in v for q in sp.sympify(e).free_symbols}
        inputs += [(str(q), f"{a.name}[{k}]") for k, q in enumerate(syms) if str(q) in reads]
    blocks, optional = [], {a.name: [] for a in decl.outputs if a.optional}
    for blk in own:
        named = [s for s, _, is_step in blk.assignments if is_step]
        owner = [a for a in decl.outputs if a.optional and named and all(s not in required for s in named)
                 and set(named) <= prog.needed(values[a.name])]
        (optional[owner[0].name] if owner else blocks).append(blk)
    later = {n for b in blocks for n in b.reads()}
    for name, blks in optional.items():
        stray = {n for b in blks for n in b.defines} & later
        if stray:
            raise ValueError(f"{decl.name}: the blocks of the optional {name} define {sorted(stray)}, which the "
                             "others read")

    def output(a):
        check = "angles_ok" if all(_is_angle(prog, v) for v in values[a.name]) and a.size == 3 else \
            ("finite3" if a.size == 3 else "finite")
        return {"name": a.name, "size": a.size, "entries": [out_printer.doprint(v) for v in values[a.name]],
                "check": check, "blocks": optional.get(a.name, [])}
    fixed, ref = [], {}
    for name, value in decl.fixed:          # inputs of the program the function sets itself
        syms = groups[name]
        if float(value) == 0.0 and len(syms) == 3:
            ref[name] = f"{sc['pfx']}_zero3"    # the library's one zero vector
        else:
            ref[name] = f"{name}_fixed"
            fixed.append({"name": name, "size": len(syms), "value": printer.literal(float(value))})
    rates = [ref.get(a, a) for a in ("xd", "xdd")]
    entry = None
    owner = entered_by(decl.name, model.level, model.params)
    if owner:
        helper, args = ENTRIES[owner]
        entry = f"{sc['pfx']}_{helper}(g, {', '.join(ref.get(a, a) for a in args)}, &core)"
        checked = set(args) & {a.name for a in decl.inputs}      # the outputs are the function's to check
    checks = [f"{a.name} == NULL" for a in decl.args if not a.optional and not (entry and a.name in checked)]
    checks += [f"!{sc['pfx']}_task_ok({a.name})" if a.domain == "task" else f"!{sc['pfx']}_finite3({a.name})"
               for a in decl.inputs if not (entry and a.name in checked)]
    if not entry:
        checks = ["g == NULL"] + checks
    read = [a for a in decl.inputs if any(src.startswith(a.name + "[") for _, src in inputs)]
    return {"name": decl.name, "prototype": api.prototype(decl, sc["S"], sc["pfx"]),
            "flatten": decl.name in FLATTEN, "input_check": " || ".join(checks), "entry": entry,
            "inline_checks": decl.name in INLINE_CHECKS, "by_pointer": decl.name in BY_POINTER,
            "tail_prototype": templating.signature(f"static {sc['PFX']}_NOINLINE int {sc['pfx']}_{decl.name}_tail",
                                        [f"const {sc['pfx']}_geometry *g", f"const {sc['pfx']}_core *core"]
                                        + [f"const {sc['S']} {a.name}[{a.size}]" for a in read]
                                        + [f"{sc['S']} {a.name}[{a.size}]" for a in decl.outputs]),
            "call_tail": f"{sc['pfx']}_{decl.name}_tail(g, &core, "
                         f"{', '.join(a.name for a in list(read) + list(decl.outputs))})",
            "levels": bool(model.level[decl.name]), "inputs": inputs, "blocks": blocks, "fixed": fixed,
            "rates": rates,
            "required": [output(a) for a in decl.outputs if not a.optional],
            "optional": [output(a) for a in decl.outputs if a.optional]}


def _guard_helpers(model: Model) -> list:
    """The guards that more than one function checks on the shared struct alone: each
    becomes one static C function (one copy in .text) that the functions call."""
    fields = {f for names in model.core.fields.values() for f in names} | {t.name for t in THRESHOLDS}
    count: dict = {}
    for kern in model.kernels.values():
        for g in {b.guard for b in kern.blocks if b.guard is not None}:
            count[g] = count.get(g, 0) + 1
    out = [g for g, n in count.items() if n > 1 and g.name and {q.name for q in g.free_symbols} <= fields]
    return sorted(out, key=lambda g: g.name)


def _leg_frame_inputs(model: Model) -> list:
    """(name, source) of the inputs pmleg_leg_frame's statements read: body, foot, mount, yaw."""
    kern = model.kernels["leg_frame"]
    src = [(s, f"body[{k}]") for k, s in enumerate(kin.BODY)] + [(s, f"foot[{k}]") for k, s in enumerate(kin.FOOT_WORLD)]
    src += [(s, f"mount[{k}]") for k, s in enumerate(kin.MOUNT)]
    return [(str(s), where) for s, where in src if kern.uses(str(s))]      # mount_yaw: the argument itself


def robot_initializer(model: Model, robot, printer: "CPrinter") -> list[str] | None:
    """The lines of pmleg_default_robot's initializer (the robot file's mounts, the
    leg's default geometry four times), or None without a robot file."""
    if robot is None:
        return None
    legs = [m.name for m in robot.mounts]
    if tuple(legs) != LEGS:
        raise ValueError(f"the robot's legs {legs} are not {LEGS}")
    lit = printer.literal
    fields = designated(model.geometry, printer)
    lines = [".leg = {"]
    for name in legs:
        lines.append(f"    {{   /* {name}: {model.geometry.source} */")
        lines += [f"        {', '.join(fields[k:k + 6])}," for k in range(0, len(fields), 6)]
        lines.append("    },")
    lines += ["},", ".mount = {"]
    lines += [f"    {{{', '.join(lit(float(v)) for v in m.position)}}},   /* {m.name} */" for m in robot.mounts]
    lines += ["},", ".yaw = {" + ", ".join(lit(math.radians(m.yaw_deg)) for m in robot.mounts) + "},"]
    return lines


def render_c(model: Model, robot=None) -> dict[str, str]:
    g = model.geometry
    gctx = templating.geometry_context(g)
    JF = [str(s) for s in model.programs["foot_newton"][1]["J"]]
    JX = [str(s) for s in model.programs["fk_newton"][1]["J"]]
    JV = [str(s) for s in model.programs["jacobian"][1]["J"]]
    dout = model.programs["dynamics"][1]
    lambda_in = _lambda_inputs(model, dout)
    DOUT = {key: [str(v) for v in dout[key]] for key in ("tau", "kappa", "mu", "f_foot", "lambda")}
    DOUT["tau_m"] = [str(v) for v in dyn.TM]
    helpers = _guard_helpers(model)
    fields = {f for names in model.core.fields.values() for f in names}
    out = {}
    for scalar in ("double", "float"):
        sc = SCALARS[scalar]
        printer = CPrinter(scalar)
        printer.helpers = frozenset(helpers)
        helper_code = [(g, conditions(g, printer.reading(fields, "core->"))) for g in helpers]

        functions = [f.for_build(sc) for f in c_functions(model)]
        bodies = {d.name: kernel_body(model, d, printer, sc) for d in api.FUNCTIONS if d.c and d.kind == "kernel"}
        ctx = dict(geometry=gctx, K=model.kernels, P=model.params, printer=printer,
                   PT=model.tail_params, core=model.core, level=model.level, provides=model.provides,
                   CK=model.core.levels, levels={lv.name: lv for lv in LEVELS}, provide_at=model.provide_at,
                   runs=model.runs, level_runs=LEVEL_RUNS, run_users=_run_users(model),
                   guard_helpers=helper_code, bodies=bodies, shared=list(model.shared.values()),
                   functions=functions, params=PARAM_NAMES, parameters=PARAMETERS, newton=NEWTON,
                   param_mask=param_mask, checker=geometry_checker(), robot_fields=api.ROBOT_FIELDS,
                   robot_init=robot_initializer(model, robot, printer), LEG_FRAME_IN=_leg_frame_inputs(model),
                   LEG_FRAME_OUT=[str(v) for v in model.programs["leg_frame"][1]["F_leg"]],
                   robot_source=robot.source if robot is not None else None,
                   type1_tol=TYPE1_TOL, lit=printer.literal,
                   default_init=default_initializer(g, printer), JF=JF, JX=JX, JV=JV, DOUT=DOUT,
                   JFS=[n for n in JF if n.isidentifier()], trig=trig_context(printer), LAMBDA_IN=lambda_in,
                   MULTIPLIERS_ONLY=dyn.MULTIPLIERS_ONLY, FOOT_FORCE_ONLY=dyn.FOOT_FORCE_ONLY, **sc)
        for name in ("pmleg.h", "pmleg.c"):
            target = sc["header"] if name.endswith(".h") else sc["source"]
            out[f"c/{target}"] = templating.render(name + ".jinja", **ctx)
    return out
