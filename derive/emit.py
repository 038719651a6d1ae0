"""Emission: derived expressions as C text and CasADi functions.

* :class:`CPrinter` prints SymPy expressions as C99 for a chosen scalar type
  (no ``pow(x, 2)``, no integer division, one literal per numeric coefficient);
  anything it does not know raises instead of printing ``// Not supported``.
* :func:`c_kernel` runs CSE over a :class:`~derive.program.Program` and returns the
  C statements block by block, with the derivation's names kept.
* :func:`casadi_function` evaluates the same program steps on CasADi SX symbols.
* :func:`render_c`, :func:`manifest` and :func:`render_report` fill the templates
  (derive/templating.py); derive/generation.py writes the files.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from sympy.printing.c import C99CodePrinter

from . import api
from . import kinematics as kin
from . import dynamics as dyn
from . import elementary
from . import velocity as vel
from .geometry import PARAM_NAMES, PARAMETERS, UNITS, Geometry
from .program import THRESHOLDS, Block, Program
from .robot import LEGS
from .templating import geometry_context, render, signature


# --- C printing -----------------------------------------------------------------
class UnsupportedError(TypeError):
    pass


#: The two builds, one setting each: scalar type, name prefix, macro prefix, libm
#: suffix, files, and the tolerances that depend on the precision: Newton's step
#: (float steps cannot shrink below the rounding of x, ~1e-7) and the type-2 measure
#: of the dynamics (float carries ~1e-7 rounding in it).
SCALARS = {
    "double": {"S": "double", "pfx": "pmleg", "PFX": "PMLEG", "SFX": "", "header": "pmleg.h", "source": "pmleg.c",
               "newton_tol": 1e-12, "dyn_tol": 1e-10},
    "float": {"S": "float", "pfx": "pmlegf", "PFX": "PMLEGF", "SFX": "f", "header": "pmleg_f32.h",
              "source": "pmleg_f32.c", "newton_tol": 1e-5, "dyn_tol": 1e-5},
}


class CPrinter(C99CodePrinter):
    """C99 for ``double`` or ``float``; fails loudly on anything unsupported."""

    _functions = {"sin": "sin", "cos": "cos", "atan2": "atan2", "atan": "atan", "sqrt": "sqrt",
                  "Abs": "fabs", "Max": "fmax"}

    def __init__(self, scalar: str = "double", prefix: str | None = None):
        super().__init__({"strict": False})
        if scalar not in ("double", "float"):
            raise ValueError(scalar)
        self.scalar = scalar
        self.suffix = "f" if scalar == "float" else ""
        self.prefix = prefix or SCALARS[scalar]["pfx"]
        self.fields, self.access = frozenset(), "core."
        self.helpers = frozenset()          # guards checked by a helper function of their own

    def reading(self, fields, access: str) -> "CPrinter":
        """A printer of the same build that prints the steps ``fields`` as members of
        the shared struct, ``<access><name>`` (read where they are used, not copied)."""
        out = CPrinter(self.scalar, self.prefix)
        out.fields, out.access, out.helpers = frozenset(fields), access, self.helpers
        return out

    def _print_Symbol(self, expr):
        if expr.name in self.fields:
            return self.access + expr.name
        if expr in THRESHOLDS:
            return f"{SCALARS[self.scalar]['PFX']}_{expr.name}"
        return super()._print_Symbol(expr)

    def _print(self, expr, **kwargs):
        allowed = (sp.Symbol, sp.Number, sp.NumberSymbol, sp.Add, sp.Mul, sp.Pow)
        if isinstance(expr, sp.Basic) and not isinstance(expr, allowed) and not expr.is_number \
                and type(expr).__name__ not in self._functions:
            raise UnsupportedError(f"{type(expr).__name__} has no C counterpart here: {expr}")
        return super()._print(expr, **kwargs)

    def literal(self, value) -> str:
        v = float(value)
        if not np.isfinite(v):
            raise UnsupportedError(f"non-finite constant {value}")
        if self.scalar == "float":
            text = np.format_float_positional(np.float32(v), unique=True, trim="0") if abs(v) >= 1e-4 or v == 0 \
                else np.format_float_scientific(np.float32(v), unique=True, trim="0")
        else:
            text = repr(v)
        text = text.replace(".e", "e")          # numpy's 1.e-05
        if not any(ch in text for ch in ".e"):
            text += ".0"
        if text.endswith("."):
            text += "0"
        return text + self.suffix

    def parenthesize(self, item, level, strict=False):
        if getattr(item, "is_Number", False) and item >= 0:
            return self._print(item)          # a literal needs no parentheses
        return super().parenthesize(item, level, strict)

    def _print_Integer(self, expr):
        return self.literal(expr)

    _print_Rational = _print_Integer
    _print_Float = _print_Integer

    def _print_NumberSymbol(self, expr):
        return self.literal(sp.N(expr, 30))

    def _print_Mul(self, expr, **kw):
        nums = [a for a in expr.args if a.is_number]
        if len(nums) > 1 or (nums and not nums[0].is_Rational):
            coeff = float(sp.N(sp.Mul(*nums), 30))
            rest = [a for a in expr.args if not a.is_number]
            return super()._print_Mul(sp.Mul(sp.Float(coeff, 17), *rest, evaluate=False), **kw)
        return super()._print_Mul(expr, **kw)

    def _print_Pow(self, expr, rational=False):
        base, e = expr.base, expr.exp
        if expr.is_number:
            return self.literal(sp.N(expr, 30))
        sq = self._functions["sqrt"] + self.suffix
        b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"])
        if e == sp.Rational(1, 2):
            return f"{sq}({self._print(base)})"
        if e == -sp.Rational(1, 2):
            return f"({self.literal(1)}/{sq}({self._print(base)}))"
        if e.is_Integer and 2 <= abs(int(e)) <= 4:
            n = abs(int(e))
            body = "*".join([b] * n) if base.is_Atom else f"{self.prefix}_sq({self._print(base)})" if n == 2 \
                else None
            if body is None:
                raise UnsupportedError(f"power {e} of a compound base (use CSE): {expr}")
            # parenthesised: a power binds tighter than the * or / around it (a/(x*x))
            if e > 0:
                return f"({body})" if "*" in body else body
            return f"({self.literal(1)}/({body}))"
        if e == -1:
            return f"({self.literal(1)}/{b})"
        raise UnsupportedError(f"unsupported power {expr}")

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name not in self._functions:
            raise UnsupportedError(f"function {name} has no C counterpart here: {expr}")
        args = ", ".join(self._print(a) for a in expr.args)
        return f"{self._functions[name]}{self.suffix}({args})"

    def _print_Max(self, expr):
        if len(expr.args) != 2:
            raise UnsupportedError(f"Max of {len(expr.args)} arguments: {expr}")
        return self._print_Function(expr)

    _print_Abs = _print_Function

    def _print_atan2(self, expr):
        """The library's own atan2 (the template's {prefix}_atan2, derive/elementary.py)."""
        return f"{self.prefix}_atan2({self._print(expr.args[0])}, {self._print(expr.args[1])})"
    def _print_sin(self, expr):
        """The library's own sine and cosine (the template's {prefix}_sincos, one call
        for both; c_kernel pairs a block's sin and cos of one angle)."""
        return f"{self.prefix}_sincos({self._print(expr.args[0])}).{type(expr).__name__}"
    _print_cos = _print_sin
    _print_atan = _print_sqrt = _print_Function

    def emptyPrinter(self, expr):
        raise UnsupportedError(f"cannot print {type(expr).__name__}: {expr}")

    def _print_not_supported(self, expr):
        raise UnsupportedError(f"not supported in C: {expr}")

    def doprint(self, expr, assign_to=None):
        text = super().doprint(expr, assign_to)
        if self._not_supported:
            raise UnsupportedError(f"not supported in C: {sorted(map(str, self._not_supported))}")
        return text


# --- CSE per block -----------------------------------------------------------------
@dataclass
class CBlock:
    """One block of a kernel after CSE: its assignments ``(symbol, expr, named)`` (a
    named step of the derivation, or a ``t<k>`` temporary), the sin/cos pairs taken
    in one call of the own sincos (``trig``: expr -> (call name, its argument)), and
    the steps it reads from the shared struct (``fields``, set by the emitter) with
    the access they are printed with (``core.`` for a local struct, ``core->``
    through a pointer)."""

    title: str
    assignments: list
    ops: int
    trig: dict = field(default_factory=dict)
    fields: frozenset = frozenset()
    access: str = "core."
    guard: object = None                     # a program.Guard: a check instead of statements

    @property
    def defines(self) -> list[str]:
        return [s.name for s, _, _ in self.assignments]

    def reads(self) -> frozenset[str]:
        if "_reads" not in self.__dict__:          # the block is not changed after it is built
            exprs = [e for _, e, _ in self.assignments] + list(self.guard.conditions if self.guard else ())
            self.__dict__["_reads"] = frozenset(q.name for e in exprs for q in e.free_symbols)
        return self.__dict__["_reads"]

    def via(self, fields, access: str) -> "CBlock":
        return CBlock(self.title, self.assignments, self.ops, self.trig, frozenset(fields), access, self.guard)

    def failure(self, printer: "CPrinter") -> str:
        """The guard as one C expression that is true where the function stops, or the
        call of its helper where several functions share it."""
        if self.guard in printer.helpers:
            call = f"{printer.prefix}_{self.guard.name}({'&core' if self.access == 'core.' else 'core'})"
            return call if self.guard.refuse else f"!{call}"
        text = conditions(self.guard, printer.reading(self.fields, self.access))
        return text if self.guard.refuse else f"!({text})"


    def statements(self, printer: "CPrinter") -> list[tuple[str, str]]:
        """(line, the variable it defines) of each statement, printed for one build."""
        printer = printer.reading(self.fields, self.access)
        out, calls = [], set()
        for sym, expr, _ in self.assignments:
            if expr in self.trig:
                name, arg = self.trig[expr]
                if name not in calls:
                    calls.add(name)
                    out.append((f"const {printer.prefix}_trig {name} = {printer.prefix}_sincos({printer.doprint(arg)});",
                                name))
                value = f"{name}.{type(expr).__name__}"
            else:
                value = printer.doprint(expr)
            out.append((f"const {printer.scalar} {sym} = {value};", sym.name))
        return out


def conditions(guard, printer: "CPrinter") -> str:
    """A guard's conditions as one C expression: all of them (any, for a refusing guard)."""
    return (" || " if guard.refuse else " && ").join(f"{printer.doprint(c.lhs)} {c.rel_op} {printer.doprint(c.rhs)}"
                                                    for c in guard.conditions)


@dataclass
class CKernel:
    name: str
    blocks: list[CBlock]
    steps: list[str] = field(default_factory=list)     # named steps, in order

    @property
    def ops(self) -> int:
        return sum(b.ops for b in self.blocks)

    def _index(self, title_prefix: str) -> int:
        for k, b in enumerate(self.blocks):
            if b.title.startswith(title_prefix):
                return k
        raise KeyError(f"{self.name}: no block starting with {title_prefix!r}")

    def until(self, title_prefix: str) -> list[CBlock]:
        return self.blocks[: self._index(title_prefix)]

    def since(self, title_prefix: str) -> list[CBlock]:
        return self.blocks[self._index(title_prefix):]

    def between(self, first: str, stop: str) -> list[CBlock]:
        return self.blocks[self._index(first): self._index(stop)]

    def reads(self) -> frozenset[str]:
        """The names the kernel's expressions read (inputs, parameters, struct fields)."""
        if "_reads" not in self.__dict__:
            self.__dict__["_reads"] = frozenset().union(*(b.reads() for b in self.blocks))
        return self.__dict__["_reads"]

    def uses(self, name: str) -> bool:
        """Whether any statement of this kernel reads the variable ``name``."""
        return name in self.reads()

    def ops_of(self, blocks) -> int:
        return sum(b.ops for b in blocks)

    @property
    def guarded(self) -> bool:
        """Whether the kernel checks something (its C function returns a status)."""
        return any(b.guard is not None for b in self.blocks)

    @property
    def leading_guards(self) -> list[CBlock]:
        """The guards before the kernel's first statement (checked before anything is loaded)."""
        out = []
        for b in self.blocks:
            if b.guard is None:
                break
            out.append(b)
        return out

    @property
    def moves(self) -> bool:
        """Whether the kernel reads the task velocity or acceleration."""
        return any(n.startswith(("xd_", "xdd_")) for n in self.reads())

    def via(self, fields, access: str) -> "CKernel":
        """The kernel reading the shared steps ``fields`` from the struct with ``access``."""
        fields = frozenset(fields) & self.reads()
        return CKernel(self.name, [b.via(fields, access) for b in self.blocks], self.steps)


def _cse_program(blocks, first: int = 0):
    """CSE over a whole program at once; returns, per block, its ordered
    assignments ``(symbol, expr, is_named_step)``. Purely numeric temporaries are
    folded back (they are literals). Each temporary is placed just before the
    first named step that needs it, so it lands in that step's block: a value
    shared by two blocks is computed once, and nothing is hoisted above a guard
    that stands between blocks."""
    steps = [(s, e, k) for k, blk in enumerate(blocks) for s, e in blk.steps]
    temps, reduced = sp.cse([e for _, e, _ in steps], symbols=sp.numbered_symbols("_cse", real=True))
    numeric = {}
    kept = []
    for t, e in temps:
        e = e.xreplace(numeric)
        if e.is_number:
            numeric[t] = e
        else:
            kept.append((t, e))
    reduced = [e.xreplace(numeric) for e in reduced]
    pending = dict(kept)
    out: list[list[tuple[sp.Symbol, sp.Expr, bool]]] = [[] for _ in blocks]
    names = {}

    def place(expr, k):
        for sym in sorted(expr.free_symbols, key=lambda q: q.name):
            if sym in pending:
                value = pending.pop(sym)
                place(value, k)
                names[sym] = sp.Symbol(f"t{first + len(names)}", real=True)
                out[k].append((sym, value, False))

    for (sym, _, k), expr in zip(steps, reduced):
        place(expr, k)
        out[k].append((sym, expr, True))
    return [[(names.get(s, s), e.xreplace(names), named) for s, e, named in blk] for blk in out]


def _sincos_pairs(assignments, first: int = 0) -> dict:
    """Where a block takes both sin(a) and cos(a): one call of the own sincos, named
    sc_<first>, sc_<first + 1>, ...: expr -> (call name, argument)."""
    args = {}
    for _, expr, _ in assignments:
        if isinstance(expr, (sp.sin, sp.cos)):
            args.setdefault(expr.args[0], set()).add(type(expr))
    trig = {}
    for a, kinds in args.items():
        if kinds == {sp.sin, sp.cos}:
            name = f"sc_{first + len(trig) // 2}"
            trig[sp.sin(a)], trig[sp.cos(a)] = (name, a), (name, a)
    return trig


def c_kernel(prog: Program, segments=()) -> CKernel:
    """The CSE'd statements of every block of ``prog`` (printed later, for each
    build): common subexpressions (over the whole program) become ``t<k>``
    temporaries, each named step a ``const`` of the same name. A block whose
    title starts with one of ``segments`` starts a new CSE segment (it shares no
    temporary with the blocks before it: a C function of its own can evaluate it),
    and so does the first block after such a run of blocks."""
    blocks = []
    names = []
    live = [blk for blk in prog.blocks if blk.steps or blk.guard is not None]
    def segment(blk):
        return next((t for t in segments if blk.title.startswith(t)), None)
    cuts = [k for k, blk in enumerate(live) if k and segment(blk) != segment(live[k - 1])]
    parts = [live[a:b] for a, b in zip([0] + cuts, cuts + [len(live)])]
    n_sincos, cse = 0, []
    for part in parts:            # temporaries numbered on across the segments (one C function may hold two)
        cse += _cse_program(part, sum(1 for blk in cse for _, _, named in blk if not named))
    for blk, assignments in zip(live, cse):
        trig = _sincos_pairs(assignments, n_sincos)
        n_sincos += len(trig) // 2
        names += [sym.name for sym, _, named in assignments if named]
        blocks.append(CBlock(blk.title, assignments, int(sum(sp.count_ops(e) for _, e, _ in assignments)), trig,
                             guard=blk.guard))
    return CKernel(prog.name, blocks, names)


# --- CasADi ----------------------------------------------------------------------------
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


# --- the generated API ------------------------------------------------------------------
#: Newton's method of fk and foot_ik: at most maxit steps, each at most maxstep (rad,
#: or that fraction of l1 + l2 in z); the tolerance on the step is the build's.
NEWTON = {"maxit": 40, "maxstep": 0.1}
#: Type-1 threshold: |E_i| <= TYPE1_TOL sqrt(A_i^2 + B_i^2), i.e. sin(delta_i) <= TYPE1_TOL
#: with delta_i the angle at the actuator between the lower link and the line to S_i.
#: Type 2 (PMLEG_E_SINGULAR in the inverse dynamics): the unit-free measure
#: |det(J_x D)| / prod_i |row_i(J_x D)| (docs/velocity.md) at or below the build's dyn_tol.
TYPE1_TOL = 1e-4
#: SymPy symbol name -> C struct field (geometry.PARAMETERS), and the C check of each.
PARAM_FIELDS = {sym: fld for prm in PARAMETERS for sym, fld in zip(prm.symbol_names, prm.fields)}
RUNTIME_RULE = {sym: prm.rule.runtime for prm in PARAMETERS for sym in prm.symbol_names}
POSITIVE = {n for n, rule in RUNTIME_RULE.items() if rule == "positive"}
NONNEGATIVE = {n for n, rule in RUNTIME_RULE.items() if rule == "nonnegative"}


@dataclass
class Param:
    name: str
    field: str
    positive: bool
    nonneg: bool = False


@dataclass
class CFunction:
    """A declared C function (derive/api.py) with its measured cost."""

    decl: api.Function
    ops: int
    cost: str

    @property
    def name(self) -> str:
        return api.c_name(self.decl)

    def for_build(self, sc: dict) -> dict:
        """What the header prints of it, for one build (double or float)."""
        return {"doc": api.doc_lines(self.decl, sc["PFX"], sc["pfx"]),
                "prototype": api.prototype(self.decl, sc["S"], sc["pfx"]),
                "implements": self.decl.implements, "cost": self.cost}


def _params_used(*kernels: CKernel) -> list[Param]:
    """The parameters the kernels' expressions read, in struct order."""
    return _param_list(set().union(*(k.reads() for k in kernels)) if kernels else set())


def _param_list(names) -> list[Param]:
    """The parameters among ``names``, in struct order."""
    return [Param(n, PARAM_FIELDS[n], n in POSITIVE, n in NONNEGATIVE) for n in PARAM_FIELDS if n in names]


@dataclass(frozen=True)
class Level:
    """A level of the shared kinematics: one static C function filling the struct
    with the steps its blocks compute (the blocks declare their level where the
    derivation builds them: Program.block(..., level=NAME)). ``store_early``: the
    level writes each field right after its statement instead of at its end."""

    name: str
    doc: str
    store_early: bool = False


#: The levels, in the order they run; a level reads only the levels before it.
#: store_early measured (callgrind, gcc -O2, x86-64): in dpose, terms and rates the
#: fields are computed among many intermediates, and storing them at once frees
#: their registers (per call: rates -20, dpose -22, terms -16 instructions); in pose,
#: angles and lagrange the stores at the end, which the compiler pairs, were cheaper
#: (+10, +5, +18).
LEVELS = (Level("pose", "Platform pose from the task coordinates: the plane constraints solved for psi_z, O7x, O7y"),
          Level("dpose", "Derivatives of the platform pose (u, v, O7x, O7y) in x", True),
          Level("foot", "The foot centre F and dF/dx"),
          Level("terms", "Limb terms at the pose: the loop equation coefficients A_i, B_i, C_i and Delta_i", True),
          Level("angles", "Cosines and sines of the joint angles (elbow-out) and E_i, after the limb terms"),
          Level("jacobian", "J_x = df/dx at the angles in the struct (theta held), after the terms level"),
          Level("rates", "cos(theta_i - phi_i), then the rates and accelerations of the generalised coordinates "
                         "along (xd, xdd)", True),
          Level("lagrange", "The Lagrange terms L_n at (q, qdot, qddot)"))
LEVEL_NAMES = tuple(lv.name for lv in LEVELS)
#: Functions whose own kernel runs in a helper that gets the struct by pointer (its
#: frame then does not add to the core levels' frames: the stack bound).
BY_POINTER = {"dynamics", "forward_dynamics"}
#: Static entry functions of the template: the input checks of their arguments (by the
#: declarations' names), the parameter checks and the core levels of the function they
#: are named after. A straight-line function with the same levels and parameters
#: enters through it instead of repeating them (a smaller library).
ENTRIES = {"dynamics": ("dynamics_prepare", ("x", "xd", "xdd", "f_foot"))}
#: Runs of core levels that one static function calls in order, pmleg_levels_<name>:
#: the entry of every function outside INLINE_CHECKS that calls all of them (and
#: sets no core field itself; the first run that fits), which then calls its other
#: levels after it (a smaller library: the calls are written once).
LEVEL_RUNS = {"jacobian": ("pose", "dpose", "terms", "angles", "jacobian"), "foot": ("pose", "dpose", "foot")}
#: Kernels evaluated by more than one C function: the blocks from each title on
#: (a prefix) are CSE'd apart from the ones before (the multipliers are a function
#: of their own, so that the torques' frame does not hold their temporaries).
SEGMENTS = {"dynamics": (("dynamics_lambda", dyn.MULTIPLIERS_ONLY),)}
#: Blocks that several functions compute alike (their title prefix): one static C
#: function each, which writes the steps that the callers read afterwards to an array
#: (the task-space inertia of pmleg_mass_matrix and pmleg_forward_dynamics).
SHARED = {"inertia": dyn.INERTIA}
#: Fields every caller of ``angles`` reads directly (the type-1 check).
LIMB_FIELDS = [f"{v}_{k}" for v in ("E", "R2") for k in (1, 2, 3)]
#: Fields the templates read besides the kernels (platform, singularity, dynamics, fk, foot).
TEMPLATE_FIELDS = ["O7x", "O7y"] + [f"{v}_{k}" for v in ("Delta", "L") for k in (1, 2, 3)] + \
    [f"F_{a}" for a in "xyz"]


def _level_of_steps(core: Program) -> dict:
    """Core step -> the level that computes it (as its block declares)."""
    return {s: blk.level for blk in core.blocks if blk.level for s, _ in blk.steps}


def _levels_of(prog: Program, core: Program, step_level: dict) -> tuple:
    """The levels a function's (pruned) program takes from the core, in order: those
    of the core steps it computes or reads, and, for each of those levels, the levels
    of the core steps it reads in turn, except the function's inputs (a function that
    holds theta at its inputs sets cos and sin of theta in the struct itself)."""
    given = set(prog.inputs)
    want = {s for blk in prog.blocks for s, e in blk.steps if s in step_level and core.values.get(s) == e}
    want |= {q for blk in prog.blocks for _, e in blk.steps for q in e.free_symbols if q in step_level} - given
    need, todo = set(), set(want)
    while todo:
        s = todo.pop()
        if step_level[s] in need:
            continue
        lv = step_level[s]
        need.add(lv)
        todo |= {q for t, l in step_level.items() if l == lv for q in core.values[t].free_symbols
                 if q in step_level and step_level[q] not in need} - given
    return tuple(n for n in LEVEL_NAMES if n in need)


def _provides(prog: Program, core: Program, step_level: dict, levels: tuple) -> tuple:
    """The function's inputs that are core steps read by the levels it calls: it sets
    them in the struct itself (the forward kinematics: cos and sin of theta)."""
    reads = {q for t, lv in step_level.items() if lv in levels for q in core.values[t].free_symbols}
    return tuple(s.name for s in prog.inputs if s in step_level and s in reads)


def _split(prog: Program, levels: tuple, core: Program, step_level: dict):
    """(core blocks, own blocks) of a function's program. The blocks of its core
    levels must hold exactly the shared core's steps (same names, same expressions);
    a step of its own blocks that one of its levels computes too is dropped (read
    from the struct instead)."""
    mine, rest = [], []
    for blk in prog.blocks:
        (mine if blk.level in levels else rest).append(blk)
    for blk in mine:
        for sym, expr in blk.steps:
            if core.values.get(sym) != expr:
                raise ValueError(f"{prog.name}: step {sym} differs from the shared core's")
    own = []
    for blk in rest:
        for s, e in blk.steps:
            if step_level.get(s) in levels and core.values.get(s) != e:
                raise ValueError(f"{prog.name}: own step {s} differs from the shared core's step of that name")
        steps = [(s, e) for s, e in blk.steps if step_level.get(s) not in levels]
        if steps or blk.guard is not None:
            own.append(Block(blk.title, steps, guard=blk.guard))
    return mine, own


@dataclass
class Core:
    """The kinematics every function starts with, emitted once: one static C function
    per level of LEVELS filling a struct with the steps that later levels and the
    functions' own kernels read (``fields``)."""

    levels: dict              # level -> CKernel
    fields: dict              # level -> step names it stores
    params: dict              # level -> list[Param]

    @property
    def early(self) -> dict:
        """level -> the fields it stores right after their statements (Level.store_early)."""
        early = {lv.name for lv in LEVELS if lv.store_early}
        return {n: (f if n in early else []) for n, f in self.fields.items()}

    def ops(self, levels) -> int:
        return sum(self.levels[n].ops for n in levels)


@dataclass
class Model:
    """Everything the templates and the CasADi export need, for one geometry (one
    model for both builds: the kernels are printed for double or float at render time)."""

    geometry: Geometry
    programs: dict            # name -> (Program, outputs: dict[str, list])
    kernels: dict             # name -> CKernel: the function's own steps, after its core levels
    params: dict              # name -> list[Param] every parameter it uses (core included): validated
    core: Core | None = None
    level: dict = field(default_factory=dict)          # name -> the core levels it calls
    provides: dict = field(default_factory=dict)       # name -> the core fields it sets itself
    provide_at: dict = field(default_factory=dict)     # name -> the first level that reads them
    tail_params: dict = field(default_factory=dict)    # name -> list[Param] its own kernel reads
    shared: dict = field(default_factory=dict)         # name -> Shared: blocks several kernels compute alike
    runs: dict = field(default_factory=dict)           # name -> the LEVEL_RUNS entry it calls first

    def ops(self, name: str, until: str | None = None) -> int:
        """Operations of a function: its core levels and its own kernel (up to the
        block whose title starts with ``until``, if given)."""
        kern = self.kernels[name]
        own = kern.ops if until is None else kern.ops_of(kern.until(until))
        return own + self.core.ops(self.level.get(name, ()))

    def blocks(self, name: str) -> list:
        """All C blocks a function runs, core levels first (for tests and docs)."""
        return [b for n in self.level.get(name, ()) for b in self.core.levels[n].blocks] + self.kernels[name].blocks


def core_program(k: kin.Kinematics) -> Program:
    """Every level's blocks, in the order they run (LEVELS)."""
    prog = Program("core", list(kin.X) + list(vel.XD) + list(vel.XDD), kin.PARAMS)
    pose = k.pose(prog, need_psi_z=True)
    k.add_pose_derivatives(prog, pose)
    k.add_foot(prog, pose)
    limbs = k.limbs(prog, pose)
    pos = vel.Position(pose, limbs, k.angles(prog, limbs))
    vel._jacobian_steps(k, prog, pos)
    qd, qdd = vel.add_rates(k, prog, vel.coordinates(pos))
    dyn.add_lagrange(k, prog, pos, qd, qdd)
    return prog


@dataclass
class KinematicModel:
    """The first stage of build_model: a geometry's Kinematics (its workspace checked)
    and its position and velocity programs, all the figures need (derive/plots.py reads
    ``geometry`` and ``programs``), so that they can be drawn while the rest is derived."""

    geometry: Geometry
    kinematics: kin.Kinematics
    programs: dict            # name -> (Program, outputs), as Model.programs


#: Model.programs in the order the kernels are built (and the C is printed)
PROGRAM_ORDER = ("platform", "ik", "foot", "foot_newton", "fk_newton", "foot_jacobian", "jacobian", "joint_rates",
                 "passive_rates", "dynamics", "energy", "mass_matrix", "forward_dynamics", "foot_stiffness",
                 "foot_ik_approx", "home", "leg_frame")


def kinematic_model(geometry: Geometry) -> KinematicModel:
    """build_model's first stage (pure): raises GeometryError where the workspace check fails."""
    k = kin.Kinematics(kin.Layout.of(geometry))
    kin.check_workspace(geometry, k)
    programs = {}
    prog, out = k.platform_program()
    programs["platform"] = (prog, {"pose": out})
    prog, out = k.ik_program()
    programs["ik"] = (prog, {"theta": out["theta"], "phi": out["phi"], "Delta": out["Delta"], "R2": out["R2"]})
    prog, out = k.foot_program()
    programs["foot"] = (prog, {"foot": out})
    prog, F, JF = k.foot_jacobian_program()
    programs["foot_newton"] = (prog, {"foot": F, "J": [e for row in JF for e in row],
                                      "step": [prog.step(f"dx_{i}") for i in (1, 2, 3)]})
    prog, _, f, JX = k.fk_program()
    programs["fk_newton"] = (prog, {"f": f, "J": [e for row in JX for e in row],
                                    "step": [prog.step(f"dx_{i}") for i in (1, 2, 3)]})
    programs["foot_jacobian"] = (programs["foot_newton"][0], {"J": [e for row in JF for e in row]})
    prog, out = vel.jacobian_program(k)
    programs["jacobian"] = (prog, out)
    prog, out = kin.home_program()
    programs["home"] = (prog, {"z_home": out})
    return KinematicModel(geometry, k, programs)


def build_model(geometry: Geometry, first: KinematicModel | None = None) -> Model:
    """Derive every program for ``geometry`` (pure: no files); ``first``: its
    kinematic_model, if already derived."""
    first = first or kinematic_model(geometry)
    k = first.kinematics
    programs = dict(first.programs)
    prog, out = vel.joint_rates_program(k)
    programs["joint_rates"] = (prog, out)
    programs["passive_rates"] = vel.passive_rates_program(k)
    programs["dynamics"] = dyn.dynamics_program(k)
    programs["energy"] = dyn.energy_program(k)
    programs["mass_matrix"] = dyn.mass_matrix_program(k)
    programs["forward_dynamics"] = dyn.forward_dynamics_program(k)
    programs["foot_stiffness"] = dyn.foot_stiffness_program(k)
    prog, out = kin.foot_ik_approx_program()
    programs["foot_ik_approx"] = (prog, {"x": out})
    prog, out = kin.leg_frame_program()
    programs["leg_frame"] = (prog, {"F_leg": out})
    if set(programs) != set(PROGRAM_ORDER):
        raise ValueError(f"programs not in PROGRAM_ORDER (or listed there but not built): "
                         f"{sorted(set(programs) ^ set(PROGRAM_ORDER))}")
    programs = {name: programs[name] for name in PROGRAM_ORDER}
    core_prog = core_program(k)
    step_level = _level_of_steps(core_prog)
    deps = {n: set() for n in LEVEL_NAMES}          # level -> the levels its steps read
    for s, lv in step_level.items():
        deps[lv] |= {step_level[q] for q in core_prog.values[s].free_symbols if q in step_level} - {lv}
    for lv in LEVEL_NAMES:          # the level functions run in the order of LEVELS
        later = deps[lv] - set(LEVEL_NAMES[:LEVEL_NAMES.index(lv)])
        if later:
            raise ValueError(f"core level {lv} reads {sorted(later)}, which run after it (LEVELS)")
    wanted = {"jacobian": ("E", "R2", "Delta", "J"), "singularity": ("R2", "Delta", "det_Jx"),
              "dynamics": ("tau", "kappa", "mu", "f_foot", "lambda"), "foot_newton": ("step",),
              "fk_newton": ("f", "step"), "foot": ("foot",), "foot_jacobian": ("J",), "mass_matrix": ("M",),
              "forward_dynamics": ("xdd",), "foot_stiffness": ("K",)}
    programs["singularity"] = programs["jacobian"]
    casadi_only = {"passive_rates", "energy"}     # no C function in the contract
    kernels, level, provides = {}, {}, {}
    for name, (prog, outs) in programs.items():
        if name in casadi_only:
            continue
        flat = [o for key, v in outs.items() if key in wanted.get(name, outs) for o in _flat(v)]
        pruned = prog.pruned(flat)
        level[name] = _levels_of(pruned, core_prog, step_level)
        provides[name] = _provides(pruned, core_prog, step_level, level[name])
        _, own = _split(pruned, level[name], core_prog, step_level)
        tail = Program(name, prog.inputs, kin.PARAMS)
        tail.blocks = own
        kernels[name] = c_kernel(tail, segments=[title for _, title in SEGMENTS.get(name, ())]
                                 + list(SHARED.values()))
    jf = [str(s) for s in programs["foot_newton"][1]["J"] if isinstance(s, sp.Symbol)]
    core = _build_core(core_prog, kernels, level, provides, deps, jf)
    tail_params = {name: _params_used(kern) for name, kern in kernels.items()}
    for name, segments in SEGMENTS.items():     # each segment is a C function of its own
        kern = kernels[name]
        for seg, title in segments:
            tail_params[seg] = _params_used(CKernel(seg, kern.since(title)))
        tail_params[name] = _params_used(CKernel(name, kern.until(segments[0][1])))
    shared = _shared_kernels(kernels, programs)
    for sh in shared.values():
        tail_params[sh.name] = _params_used(sh.kernel)
        for user in sh.users:
            tail_params[user] = _params_used(CKernel(user, [b for b in kernels[user].blocks if b not in sh.blocks(
                kernels[user])]))
    params = {name: _params_used(kern, *(core.levels[n] for n in level[name])) for name, kern in kernels.items()}
    for name in kernels:          # the shared steps (and those the function sets) are read from the struct
        names = [f for n in level[name] for f in core.fields[n]] + list(provides[name])
        kernels[name] = kernels[name].via(names, "core->" if name in BY_POINTER else "core.")
    for n in core.levels:
        core.levels[n] = core.levels[n].via([f for m in core.fields if m != n for f in core.fields[m]], "core->")
    params["fk"] = _merge_params(params["fk_newton"], params["home"])
    params["foot_ik"] = _merge_params(params["foot_newton"], params["foot_ik_approx"], params["home"])
    provide_at = {name: next(n for n in level[name] if set(given) & core.levels[n].reads())
                  for name, given in provides.items() if given}
    for sh in shared.values():
        sh.kernel = sh.kernel.via([f for n in level[sh.users[0]] for f in core.fields[n]], "core->")
    return Model(geometry, programs, kernels, params, core, level, provides, provide_at, tail_params, shared,
                 _level_runs(core, level, provides, params))


def _run_users(model: Model) -> dict:
    """run -> the C functions that enter through it (the Newton iterations by their
    step functions), for the comment above it."""
    c_name = {"foot_newton": "foot_newton_step", "fk_newton": "fk_newton_step"}
    out = {}
    for fn, run in model.runs.items():
        out.setdefault(run, []).append(c_name.get(fn, fn))
    return out


def _entered_by(name: str, level: dict, params: dict) -> str | None:
    """The owner of the ENTRIES helper through which the declared function ``name``
    enters (its checks, geometry and core levels at once): one whose levels and
    parameters are its own and whose arguments it has (as inputs, or sets itself:
    its declaration's ``fixed``); None if there is none."""
    decl = next((d for d in api.FUNCTIONS if d.name == name), None)
    if decl is None:
        return None
    have = {a.name for a in decl.inputs} | {n for n, _ in decl.fixed}
    return next((owner for owner, (_, args) in ENTRIES.items() if owner != name and level[name] == level[owner]
                 and params[name] == params[owner] and set(args) <= have), None)


def _level_runs(core: Core, level: dict, provides: dict, params: dict) -> dict:
    """name -> the LEVEL_RUNS entry a function calls instead of those levels, for the
    runs with two users or more (not the functions that enter through ENTRIES). A
    run's levels must read only each other (the function's other levels run after it)."""
    names = LEVEL_NAMES
    out = {}
    for run, lvls in LEVEL_RUNS.items():
        for n in lvls:
            reads = {m for m in names if m != n and any(core.levels[n].uses(f) for f in core.fields[m])}
            if not reads <= set(lvls):
                raise ValueError(f"level run {run}: level {n} reads {sorted(reads - set(lvls))}, outside the run")
        users = [fn for fn, have in level.items() if fn not in INLINE_CHECKS and not _entered_by(fn, level, params)
                 and fn not in out and set(lvls) <= set(have) and not provides.get(fn)]
        if len(users) > 1:
            out |= {fn: run for fn in users}
    return out


@dataclass
class Shared:
    """Blocks (title prefix ``prefix``) that the kernels of ``users`` compute alike,
    emitted once as the static C function ``<prefix>(g, core, out)``: ``kernel`` its
    statements, ``exports`` the named steps it writes to ``out`` (in order), those
    that a user reads after them (or returns)."""

    name: str
    prefix: str
    users: list
    kernel: CKernel
    exports: list

    def blocks(self, kernel: CKernel) -> list:
        return [b for b in kernel.blocks if b.title.startswith(self.prefix)]


def _shared_kernels(kernels: dict, programs: dict) -> dict:
    """SHARED's blocks in the kernels that have them: checked to be the same statements
    in every user (same derivation, same CSE segment), with the steps each user reads
    after them."""
    out = {}
    for name, prefix in SHARED.items():
        users = [n for n, kern in kernels.items() if any(b.title.startswith(prefix) for b in kern.blocks)]
        if not users:
            continue
        first = [b for b in kernels[users[0]].blocks if b.title.startswith(prefix)]
        defined = [s.name for b in first for s, _, named in b.assignments if named]
        temps = {s.name for b in first for s, _, named in b.assignments if not named}
        exports = set()
        for user in users:
            mine = [b for b in kernels[user].blocks if b.title.startswith(prefix)]
            if [(b.title, b.assignments) for b in mine] != [(b.title, b.assignments) for b in first]:
                raise ValueError(f"{user}: the {prefix!r} blocks differ from {users[0]}'s")
            rest = [b for b in kernels[user].blocks if b not in mine]
            exports |= {n for b in rest for n in b.reads()}
            prog, outs = programs[user]
            exports |= {q.name for v in outs.values() for e in _flat(v) for q in sp.sympify(e).free_symbols}
        order = [s for s in defined if s in exports]
        stray = sorted(temps & exports)
        if stray:
            raise ValueError(f"{prefix}: temporaries {stray} are read after the shared blocks")
        out[name] = Shared(name, prefix, users, CKernel(name, first), order)
    return out


def _merge_params(*lists) -> list[Param]:
    return _param_list({p.name for lst in lists for p in lst})


def _build_core(core_prog: Program, kernels: dict, level: dict, provides: dict, deps: dict, extra=()) -> Core:
    """The static core functions: each level stores the steps that a later level or
    a function's own kernel reads (decided on the expressions)."""
    names = LEVEL_NAMES
    level_steps = {n: [s.name for blk in core_prog.blocks if blk.level == n for s, _ in blk.steps] for n in names}
    needed = set(LIMB_FIELDS) | set(TEMPLATE_FIELDS) | set(extra)
    for name, kern in kernels.items():
        reads = kern.reads()
        for n in level[name]:
            needed |= {s for s in level_steps[n] if s in reads}
    fields, levels = {}, {}
    for idx in reversed(range(len(names))):          # a level's needs include what later levels read
        n = names[idx]
        fields[n] = [s for s in level_steps[n] if s in needed]
        sub = Program(f"core_{n}", core_prog.inputs, kin.PARAMS)
        sub.blocks = [blk for blk in core_prog.blocks if blk.level == n]
        sub.values = {s: e for blk in sub.blocks for s, e in blk.steps}
        levels[n] = c_kernel(sub.pruned([sp.Symbol(f, real=True) for f in fields[n]]))
        reads = levels[n].reads()
        for earlier in names[:idx]:
            needed |= {s for s in level_steps[earlier] if s in reads}
    for fn, lvls in level.items():
        for n in lvls:
            given = set(provides[fn])
            reads = {m for m in names if m != n and any(levels[n].uses(f) for f in fields[m] if f not in given)}
            if not reads <= set(lvls):
                raise ValueError(f"core level {n} reads {sorted(reads - set(lvls))}, which {fn} does not call")
    for n in names:         # the template stores each field right after its statement
        defined = set(levels[n].steps)
        missing = [f for f in fields[n] if f not in defined]
        if missing:
            raise ValueError(f"core level {n}: fields {missing} are not statements of the level")
    params = {n: _params_used(levels[n]) for n in names}
    return Core(levels, {n: fields[n] for n in names}, params)


def _flat(v):
    out = []
    for item in v:
        out.extend(_flat(item) if isinstance(item, (list, tuple)) else [item])
    return [o for o in out if not getattr(sp.sympify(o), "is_Number", False)]


def c_functions(model: Model) -> list[CFunction]:
    """The declared C functions (derive/api.py, in order) with their op counts."""
    maxit = NEWTON["maxit"]
    tau_ops, lambda_ops = model.ops("dynamics", until=dyn.MULTIPLIERS_ONLY), model.ops("dynamics")
    cost = {"foot_ik": (model.ops("foot_newton"), "{} ops per Newton iteration, at most %d iterations from each "
                        "of 2 guesses, plus one pmleg_ik" % maxit),
            "fk": (model.ops("fk_newton"), "{} ops per Newton iteration, at most %d iterations" % maxit),
            "inverse_dynamics": (tau_ops, "{} ops plus a 3x3 solve"),
            "inverse_dynamics_multipliers": (lambda_ops, "{} ops plus 2 3x3 solves"),
            "leg_update": (tau_ops, "{} ops plus the ik and jacobian tails and a 3x3 solve"),
            "foot_force": (tau_ops, "{} ops plus 2 3x3 solves"),
            "body_ik": (model.ops("leg_frame"), "{} ops per leg for its frame, then pmleg_foot_ik and pmleg_ik "
                                                 "of that leg")}
    out = []
    for decl in api.FUNCTIONS:
        if decl.c:
            ops, text = cost.get(decl.name) or (model.ops(decl.name), "{} ops")
            out.append(CFunction(decl, ops, text.format(ops)))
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


#: Functions built for speed with their calls inlined where not -Os (the inverse
#: kinematics, the function called most often, takes its atan2 calls inline).
FLATTEN = {"ik"}
#: Functions that check the geometry fields they read inline (those of the control
#: tick, whose instruction counts `make bench` holds); the others call one checker,
#: pmleg_geometry_ok, with a mask of their fields (the inline check, twelve times
#: over, was a tenth of the library's size).
INLINE_CHECKS = {"ik", "jacobian", "joint_rates", "dynamics"}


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
    owner = _entered_by(decl.name, model.level, model.params)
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
            "tail_prototype": signature(f"static {sc['PFX']}_NOINLINE int {sc['pfx']}_{decl.name}_tail",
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
    gctx = geometry_context(g)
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
            out[f"c/{target}"] = render(name + ".jinja", **ctx)
    return out


# --- CasADi export --------------------------------------------------------------------------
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
    # (steps and residuals to the rounding of the pose, so that the result is as tight as the C's)
    opts = {"abstol": 1e-15, "abstolStep": 1e-15, "max_iter": NEWTON["maxit"]}
    xs = ca.SX.sym("x", 3)
    # fk: solve loop_equations(geometry, x, cos theta, sin theta) = 0 for x.
    th, x0 = ca.SX.sym("theta", 3), ca.SX.sym("x0", 3)
    pth = ca.SX.sym("p", len(kin.PARAMS) + 3)
    resid = ca.Function("fk_residual", [xs, pth], [loop(pth[:len(kin.PARAMS)], xs, ca.cos(pth[len(kin.PARAMS):]),
                                                         ca.sin(pth[len(kin.PARAMS):]))])
    solver = ca.rootfinder("fk_newton", "newton", resid, opts | {"error_on_fail": False})
    pt = ca.vertcat(geo, th)
    xf = solver(x0, pt)
    # converged: the loop equations [m^2] far below any real gap (1e-10 of (l1 + l2)^2), in the domain
    ok = ca.logic_and(ca.norm_inf(resid(xf, pt)) <= 1e-10 * (geo[2] + geo[3]) ** 2,
                      ca.logic_and(ca.fabs(xf[1]) < np.pi / 2, ca.fabs(xf[2]) < np.pi / 2))
    out["fk"] = ca.Function("fk", [geo, th, x0], [ca.if_else(ok, xf, ca.DM.nan(3))], ["geometry", "theta", "x0"],
                            ["x"])
    footf = out["foot"]
    target = ca.SX.sym("foot", 3)
    pf = ca.SX.sym("p", len(kin.PARAMS) + 3)
    fresid = ca.Function("foot_residual", [xs, pf], [footf(pf[:len(kin.PARAMS)], xs) - pf[len(kin.PARAMS):]])
    # as the C: Newton from the report's mapping, and where that fails, from the home pose
    fsolver = ca.rootfinder("foot_newton", "newton", fresid, opts | {"error_on_fail": False})
    pv = ca.vertcat(geo, target)
    first = fsolver(approx(geo, target), pv)
    home = model.programs["home"]
    zh = casadi_eval(home[0], dict(penv))[home[1]["z_home"][0]]
    second = fsolver(ca.vertcat(zh, 0, 0), pv)

    def converged(v):
        return ca.logic_and(ca.norm_inf(fresid(v, pv)) <= 1e-10 * (geo[2] + geo[3]),
                            ca.logic_and(ca.fabs(v[1]) < np.pi / 2, ca.fabs(v[2]) < np.pi / 2))
    nan = ca.DM.nan(3)
    out["foot_ik"] = ca.Function("foot_ik", [geo, target],
                                 [ca.if_else(converged(first), first, ca.if_else(converged(second), second, nan))],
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


# --- writing ------------------------------------------------------------------------------------
def manifest(model: Model, robot=None) -> str:
    """manifest.json: the geometry, the struct's declaration (geometry.PARAMETERS) and
    every function's signature (derive/api.py) with its cost, so that a consumer (the
    tests' bindings, the firmware checks, the benchmark) needs nothing else."""
    import casadi
    g = model.geometry
    costs = {f.decl.name: f for f in c_functions(model)}

    def arg(a: api.Arg) -> dict:
        return {"name": a.name, "size": a.size, "optional": a.optional, "doc": a.doc, "type": a.type}

    def function(decl: api.Function) -> dict:
        f = costs.get(decl.name)
        return {"name": decl.name, "c": api.c_name(decl) if decl.c else None, "on": decl.on,
                "casadi": f"casadi/{decl.casadi}.casadi" if decl.casadi else None, "kind": decl.kind,
                "inputs": [arg(a) for a in decl.inputs], "outputs": [arg(a) for a in decl.outputs],
                "ops": f.ops if f else None, "per": ("iteration" if "iteration" in f.cost else "call") if f else None,
                "cost": f.cost if f else None, "derivation": decl.implements}

    data = {
        "generator": "pmleg",
        "geometry": {"source": g.source, "sha256": g.sha256,
                     "limb_angles_deg": list(g.limb_angles_deg),
                     "platform_angles_deg": list(g.platform_angles_deg),
                     "params": dict(zip(PARAM_NAMES, g.params())),
                     "units": UNITS},
        "struct": [{"field": prm.key, "size": prm.size, "entries": list(prm.names), "unit": prm.unit,
                    "runtime_rule": prm.rule.runtime} for prm in PARAMETERS],
        "robot_struct": [{"field": f, "type": t, "dims": list(d), "doc": doc} for f, t, d, doc in api.ROBOT_FIELDS],
        "robot": None if robot is None else {
            "source": robot.source, "legs": [m.name for m in robot.mounts],
            "mount": [list(m.position) for m in robot.mounts],
            "yaw": [math.radians(m.yaw_deg) for m in robot.mounts]},
        "statuses": {name: value for name, value, _ in api.STATUSES},
        "versions": {"sympy": sp.__version__, "casadi": casadi.__version__},
        "newton": NEWTON | {"tol": SCALARS["double"]["newton_tol"], "tol_float": SCALARS["float"]["newton_tol"]},
        "functions": [function(decl) for decl in api.FUNCTIONS],
    }
    return json.dumps(data, indent=2, sort_keys=False) + "\n"


def render_report(model: Model, figures: bool = True) -> str:
    """generated/DERIVATION.md from the same expressions as the code."""
    from . import quantities as qmod
    from . import report_equations as rq
    groups = {key: [] for key, _ in qmod.SECTIONS}
    for q in qmod.quantities(model):
        small = isinstance(q.expr, sp.MatrixBase) or q.ops <= 240      # larger scalars: by structure
        q.latex = qmod.latex(q) if small else ""
        q.name_latex = sp.latex(sp.Symbol(q.name))
        free = sorted({str(s) for s in (q.expr.free_symbols if hasattr(q.expr, "free_symbols") else [])})
        q.built_from = ", ".join(f"`{s}`" for s in free[:14]) + (" ..." if len(free) > 14 else "")
        groups[q.section].append(q)
    audit = [e for which in ("kinematics", "velocity", "mass centres", "dynamics") for e in rq.audit(which=which)]
    G = dyn.constraints(kin.Kinematics(kin.Layout.of(model.geometry))).jacobian(dyn.Q)
    return render("DERIVATION.md.jinja", geometry=geometry_context(model.geometry), audit=audit,
                   sections=qmod.SECTIONS, groups=groups, figures=figures,
                   newton=NEWTON | {"tol": SCALARS["double"]["newton_tol"]},
                   g_nonzero=sum(1 for v in G if not v.is_number),
                   mq_nonzero=sum(1 for v in dyn.generalised_inertia(qmod.energies(kin.Layout.of(model.geometry)))
                                  if v != 0))
