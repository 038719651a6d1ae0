"""The C printer: SymPy expressions as C99 for one build, and the kernels it prints.

* :class:`CPrinter` prints SymPy expressions as C99 for a chosen scalar type (no
  ``pow(x, 2)``, no integer division, one literal per numeric coefficient); anything
  it does not know raises UnsupportedError instead of printing ``// Not supported``.
* :func:`c_kernel` runs CSE over a :class:`~derive.program.Program` and returns the C
  statements block by block (:class:`CKernel` of :class:`CBlock`), with the
  derivation's names kept, printed later for either build.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from sympy.printing.c import C99CodePrinter

from .emit import SCALARS, UnsupportedError
from .program import THRESHOLDS, Program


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
        if not np.isfinite(v) or (self.scalar == "float" and abs(v) > float(np.finfo(np.float32).max)):
            raise UnsupportedError(f"constant {value} is not a finite {self.scalar}")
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
