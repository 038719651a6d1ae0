"""Straight-line symbolic programs: named steps grouped in blocks.

A derivation builds a :class:`Program`: inputs (SymPy symbols) and an ordered list
of named steps ``name = expr``, where ``expr`` may use the inputs and any earlier
step. Steps are grouped in titled blocks; an emitter writes a block at a time, so
the generated code keeps the derivation's names (``A_1``, ``Delta_1``, ``psi_z``)
and a template can put a guard between two blocks.

:meth:`Program.derivative` differentiates steps in forward mode, step by step,
adding new named steps ``d<name>_d<var>``: the Jacobians stay expressed in terms of
the named intermediates instead of being expanded.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp


@dataclass
class Block:
    """Titled steps. ``level`` names the shared kinematics level the block belongs to
    (declared where the block is built; derive/emit.py LEVELS), None for a
    function's own steps."""

    title: str
    steps: list[tuple[sp.Symbol, sp.Expr]] = field(default_factory=list)
    level: str | None = None
    guard: "Guard | None" = None


@dataclass(frozen=True)
class Guard:
    """A check between blocks: where one of ``conditions`` (SymPy relations of the
    inputs and earlier steps) fails, or is undefined (NaN), the function stops with
    ``status`` (a PMLEG_E_* name): the C returns it, a CasADi function gives NaN.
    With ``refuse``, the conditions are the failures instead: the function stops
    where any holds (a NaN then passes, to be caught as a non-finite result)."""

    conditions: tuple
    status: str
    reason: str
    name: str = ""            # an identifier, for the C helper of a guard several functions share
    refuse: bool = False

    @property
    def free_symbols(self) -> set:
        return set().union(*(c.free_symbols for c in self.conditions))


#: Constants of the build that guards compare with (printed as PMLEG_<name> macros,
#: their values in derive/emit.py): the type-1 threshold and the dynamics' type-2 one.
TYPE1_TOL = sp.Symbol("TYPE1_TOL", positive=True)
DYN_TOL = sp.Symbol("DYN_TOL", positive=True)
THRESHOLDS = (TYPE1_TOL, DYN_TOL)


def _trivial(d) -> bool:
    """A derivative used inline rather than named: a number, a symbol or its negative."""
    return d.is_Symbol or d.is_Number or (d.is_Mul and len(d.args) == 2 and d.args[0] == -1 and d.args[1].is_Symbol)


@dataclass
class AngleRule:
    """Steps (angle, c, s) = (an angle, its cosine, its sine), defined as the root of
    an equation, with the angle's rate in closed form: ``rate(dot)`` gives it from
    the tangents ``dot(u)`` of earlier steps (implicit differentiation of the
    defining equation). ``angle`` may be None when only c and s are steps.

    ``accel``, if given, is the angle's second derivative in closed form as well:
    ``accel(d1, d2)`` with ``d1(u)`` the first tangent of a step (or of a rule's
    key: its rate) and ``d2(e)`` the tangent of a first-tangent expression ``e``
    along the second direction (so ``d2(d1(r))`` is r''). It is used when the rate
    step is differentiated again along the time derivative of the first direction
    (x -> xdot, xdot -> xddot), instead of the chain rule through the rate formula."""

    name: str
    angle: sp.Symbol | None
    c: sp.Symbol
    s: sp.Symbol
    rate: object
    accel: object = None

    @property
    def members(self):
        return [m for m in (self.angle, self.c, self.s) if m is not None]

    @property
    def key(self) -> sp.Symbol:
        """The angle's symbol: its rate is found under it even when the angle
        itself is not a step (only its cosine and sine are)."""
        return sp.Symbol(self.name, real=True)


@dataclass
class FrameRule:
    """Steps ``cols`` (vectors of 3 steps: columns of a rotation matrix R) whose time
    derivative is w x col, ``omega(dot)`` giving the spatial angular velocity w
    (R' = [w]x R) from the tangents of earlier steps. Used by tangents only."""

    name: str
    cols: list
    omega: object

    @property
    def members(self):
        return [m for col in self.cols for m in col]


@dataclass
class AccelRule:
    """The second derivative of a rate step (an angle rule's rate, built by a first
    tangent along ``first_dir``, whose other tangents ``first`` gives)."""

    rule: AngleRule
    first: object
    first_dir: dict

    def applies(self, direction: dict) -> bool:
        """Along ``direction`` the rate's tangent is the angle's second derivative:
        every input moves with the rate the first direction gave it."""
        return all(direction.get(u) == r for u, r in self.first_dir.items())


class Program:
    def __init__(self, name: str, inputs: list[sp.Symbol], params=()):
        self.name = name
        self.inputs = list(inputs)
        self.params = tuple(params)       # runtime parameters (the geometry struct)
        self.blocks: list[Block] = []
        self.values: dict[sp.Symbol, sp.Expr] = {}
        self.rules: dict[sp.Symbol, AngleRule] = {}
        self.frame_rules: dict[sp.Symbol, FrameRule] = {}
        self.accel_rules: dict[sp.Symbol, AccelRule] = {}
        self.derivs: dict = {}            # (step, variable) -> its derivative, shared by derivative() calls
        #: the inputs by argument name (x, xd, ...), for functions that take some of them
        self.groups: dict[str, tuple] = {}

    def __getstate__(self) -> dict:
        """A pickled program (derive/cache.py) keeps its steps, not its rules (closures
        of the derivation): it can be printed and evaluated, not differentiated further."""
        state = dict(self.__dict__)
        state["rules"], state["frame_rules"], state["accel_rules"] = {}, {}, {}
        state["frozen"] = True
        return state

    def _differentiable(self) -> None:
        if getattr(self, "frozen", False):
            raise RuntimeError(f"program {self.name} was read from the derivation cache without its rules: "
                               "derive it again to differentiate it")

    # -- building ---------------------------------------------------------------
    @property
    def guards(self) -> list:
        return [b.guard for b in self.blocks if b.guard is not None]

    def block(self, title: str, level: str | None = None) -> Block:
        if any(b.title == title for b in self.blocks):
            raise ValueError(f"{self.name}: duplicate block {title!r}")
        blk = Block(title, level=level)
        self.blocks.append(blk)
        return blk

    def define(self, name: str, expr) -> sp.Symbol:
        """Add step ``name = expr`` to the last block and return its symbol."""
        if not self.blocks or self.blocks[-1].guard is not None:
            raise ValueError(f"{self.name}: define() needs a block() first (after a guard too)")
        sym = sp.Symbol(name, real=True)
        if sym in self.values or sym in self.inputs:
            raise ValueError(f"{self.name}: {name} defined twice")
        expr = sp.sympify(expr)
        unknown = expr.free_symbols - set(self.values) - set(self.inputs) - set(self.params)
        if unknown:
            raise ValueError(f"{self.name}: {name} uses undefined {sorted(map(str, unknown))}")
        self.blocks[-1].steps.append((sym, expr))
        self.values[sym] = expr
        return sym

    def guard(self, conditions, status: str, reason: str, level: str | None = None, name: str = "",
              refuse: bool = False) -> Guard:
        """A check at this point (a block of its own, without steps): the steps after
        it are computed only where all ``conditions`` hold (or, with ``refuse``, none
        does; see Guard). It protects the next block: a function that needs none of
        that block's steps does not check it (Program.pruned)."""
        g = Guard(tuple(conditions), status, reason, name, refuse)
        unknown = g.free_symbols - set(self.values) - set(self.inputs) - set(self.params) - set(THRESHOLDS)
        if unknown:
            raise ValueError(f"{self.name}: guard {reason!r} uses undefined {sorted(map(str, unknown))}")
        self.blocks.append(Block(f"check: {reason}", [], level, g))
        return g

    def determinant3(self, name: str, M) -> sp.Symbol:
        """det(M) of a 3 x 3 matrix (rows of expressions) as step ``det_<name>``."""
        m = sp.Matrix(M)
        return self.define(f"det_{name}", m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
                           - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
                           + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))

    def solve3(self, name: str, M, rhs, det: sp.Symbol) -> list:
        """The solution of M x = rhs (3 x 3) by Cramer's rule as steps ``<name>_1..3``:
        x_k = det(M with column k replaced by rhs) / det(M), ``det`` the step of
        determinant3 (so that a guard can stand between the two). Where det = 0 the
        steps are not finite: the functions' output check refuses them."""
        m = sp.Matrix(M)
        out = []
        for k in range(3):
            mk = m.copy()
            mk[:, k] = sp.Matrix(rhs)
            num = mk[0, 0] * (mk[1, 1] * mk[2, 2] - mk[1, 2] * mk[2, 1]) \
                - mk[0, 1] * (mk[1, 0] * mk[2, 2] - mk[1, 2] * mk[2, 0]) \
                + mk[0, 2] * (mk[1, 0] * mk[2, 1] - mk[1, 1] * mk[2, 0])
            out.append(self.define(f"{name}_{k + 1}", num / det))
        return out

    def named(self, name: str, expr) -> sp.Expr:
        """``expr`` itself if it is a symbol or a constant, else a new step ``name``."""
        expr = sp.sympify(expr)
        return expr if expr.is_Symbol or expr.is_number else self.define(name, expr)

    def angle_rule(self, name: str, angle, c, s, rate, accel=None) -> None:
        """Differentiate the steps ``angle``, ``c`` = cos(angle), ``s`` = sin(angle)
        by ``rate`` instead of the chain rule through their formulas: angle' = rate,
        c' = -s rate, s' = c rate. The formulas (a square root, an atan2, a division
        by a norm) cost several times more to differentiate than the defining
        equation does; both give the same derivative where the equation holds.
        ``accel`` likewise gives angle'' (see AngleRule)."""
        rule = AngleRule(name, angle, c, s, rate, accel)
        for m in rule.members:
            if m not in self.values:
                raise KeyError(f"{self.name}: angle rule on undefined step {m}")
            self.rules[m] = rule

    def frame_rule(self, name: str, cols, omega) -> None:
        """Differentiate the rotation columns ``cols`` in time as col' = w x col,
        w = omega(dot), instead of the chain rule through each entry's trigonometry
        (its second derivative then is alpha x col + w x col')."""
        rule = FrameRule(name, [list(c) for c in cols], omega)
        for m in rule.members:
            if m not in self.values:
                raise KeyError(f"{self.name}: frame rule on undefined step {m}")
            self.frame_rules[m] = rule

    def _apply_frame_rule(self, rule: FrameRule, dot, store, name_of) -> None:
        """Tangents of a rotation's columns into ``store``: w x col, w named once."""
        reuse = self._reuse_map()
        w = [reuse(sp.sympify(e)) for e in rule.omega(dot)]
        w = [e if _trivial(e) else self.define(name_of(f"{rule.name}_{a}"), e) for e, a in zip(w, "xyz")]
        for col in rule.cols:
            x, y, z_ = col
            for m, e in zip(col, (w[1] * z_ - w[2] * y, w[2] * x - w[0] * z_, w[0] * y - w[1] * x)):
                e = sp.expand(e)
                store[m] = e if _trivial(e) else self.define(name_of(m.name), e)

    def _apply_rule(self, rule: AngleRule, dot, store, name_of, direction=None) -> None:
        """Tangents of one angle's steps into ``store`` (step -> tangent). With
        ``direction`` (a tangent, not a derivative) the rate step gets the rule's
        closed-form second derivative (AccelRule)."""
        rate = self._reuse_map()(sp.sympify(rule.rate(dot)))
        if rate == 0:
            for m in rule.members + [rule.key]:
                store[m] = 0
            return
        if not _trivial(rate):
            rate = self.define(name_of(rule.name), rate)
            if rule.accel is not None and direction is not None:
                self.accel_rules[rate] = AccelRule(rule, store, dict(direction))
        store[rule.key] = rate
        store[rule.c] = self.define(name_of(rule.c.name), -rule.s * rate)
        store[rule.s] = self.define(name_of(rule.s.name), rule.c * rate)

    def step(self, name: str) -> sp.Symbol:
        sym = sp.Symbol(name, real=True)
        if sym not in self.values:
            raise KeyError(f"{self.name}: no step {name}")
        return sym

    # -- queries ----------------------------------------------------------------
    def expand(self, expr) -> sp.Expr:
        """``expr`` with every step substituted: a function of the inputs alone."""
        expr = sp.sympify(expr)
        for blk in reversed(self.blocks):
            for sym, value in reversed(blk.steps):
                if sym in expr.free_symbols:
                    expr = expr.xreplace({sym: value})
        return expr

    def needed(self, outputs) -> set[sp.Symbol]:
        """The steps that ``outputs`` depend on (transitively)."""
        need: set[sp.Symbol] = set()
        todo = set().union(*(sp.sympify(o).free_symbols for o in outputs)) if outputs else set()
        while todo:
            sym = todo.pop()
            if sym in self.values and sym not in need:
                need.add(sym)
                todo |= self.values[sym].free_symbols
        return need

    def pruned(self, outputs) -> "Program":
        """A copy keeping only the steps that ``outputs`` need (no unused variables), and
        the guards that protect steps among those: a guard protects the block after it
        (the next block with steps), and keeping it keeps what its conditions read."""
        keep = self.needed(outputs)
        guards = set()
        while True:
            for k, blk in enumerate(self.blocks):
                if blk.guard is None or k in guards:
                    continue
                after = next((b for b in self.blocks[k + 1:] if b.guard is None and b.steps), None)
                if after is not None and any(s in keep for s, _ in after.steps):
                    guards.add(k)
                    keep |= self.needed(list(blk.guard.conditions))
                    break
            else:
                break
        out = Program(self.name, self.inputs, self.params)
        out.groups = dict(self.groups)
        for k, blk in enumerate(self.blocks):
            if blk.guard is not None:
                if k in guards:
                    out.blocks.append(blk)
                continue
            new = Block(blk.title, [(s, e) for s, e in blk.steps if s in keep], blk.level)
            out.blocks.append(new)
            out.values.update(dict(new.steps))
        out.rules = {k: r for k, r in self.rules.items() if all(m in keep for m in r.members)}
        out.frame_rules = {k: r for k, r in self.frame_rules.items() if all(m in keep for m in r.members)}
        out.accel_rules = {k: r for k, r in self.accel_rules.items() if k in keep}
        return out

    # -- forward-mode differentiation --------------------------------------------
    def derivative(self, outputs, wrt: list[sp.Symbol], title: str, hold=(), level: str | None = None) -> sp.Matrix:
        """Jacobian d outputs / d wrt, built as new named steps in block ``title``.

        Each step s = e(inputs, earlier steps) gets ds/dv = de/dv + sum_u de/du du/dv
        over the earlier steps u it uses. Zero derivatives are dropped and trivial
        ones (a number or a single symbol) are used inline rather than named.

        Steps in ``hold`` are held constant (a partial derivative, e.g. at fixed
        theta); steps that depend on them get names ending in ``_held``. Steps
        that do not are shared with later calls, so a second derivative reuses
        the first.
        """
        self._differentiable()
        outputs = [sp.sympify(o) for o in outputs]
        hold = set(hold)
        keep = self.needed(outputs)
        order = [(s, e) for blk in self.blocks for s, e in blk.steps if s in keep]
        held_dep = set(hold)
        for s, e in order:
            if e.free_symbols & held_dep:
                held_dep.add(s)
        self.block(title, level)
        shared = self.derivs
        local: dict[tuple[sp.Symbol, sp.Symbol], sp.Expr] = {}
        reuse = self._reuse_map()

        def lookup(u, var):
            if u in hold:
                return 0
            return (local if u in held_dep else shared).get((u, var), 0)

        def d_of(expr, var):
            return self._chain(expr, lambda u: 1 if u == var else lookup(u, var), reuse)

        for sym, expr in order:
            if sym in hold:
                continue
            table = local if sym in held_dep else shared
            suffix = "_held" if sym in held_dep else ""
            rule = self.rules.get(sym) if sym not in held_dep else None
            for var in wrt:
                if (sym, var) in table:
                    continue
                if rule is not None:
                    got: dict = {}
                    self._apply_rule(rule, lambda u, v=var: 1 if u == v else lookup(u, v), got,
                                     lambda n, v=var: f"d{n}_d{v.name}")
                    for m in rule.members + [rule.key]:
                        table[(m, var)] = got[m]
                    continue
                d = d_of(expr, var)
                if d == 0:
                    table[(sym, var)] = 0
                elif _trivial(d):
                    table[(sym, var)] = d
                else:
                    table[(sym, var)] = self.define(f"d{sym.name}_d{var.name}{suffix}", d)
        return sp.Matrix([[d_of(o, v) for v in wrt] for o in outputs])

    def tangent(self, outputs, direction: dict, title: str, suffix: str = "_dot", known=None,
                with_map: bool = False, level: str | None = None):
        """Directional derivative of ``outputs`` along ``direction`` (input symbol ->
        its rate), in forward mode with one tangent per step: s_dot = sum_v de/dv v_dot
        + sum_u de/du u_dot. One tangent costs a third of a 3-column Jacobian.

        ``known`` maps steps to tangents already built (by an earlier call along
        the same rates of their inputs), so a second derivative reuses the first.
        With ``with_map`` also returns the step -> tangent map."""
        self._differentiable()
        outputs = [sp.sympify(o) for o in outputs]
        keep = self.needed(outputs)
        order = [(s, e) for blk in self.blocks for s, e in blk.steps if s in keep]
        self.block(title, level)
        dot: dict[sp.Symbol, sp.Expr] = dict(known or {})
        reuse = self._reuse_map()

        def rate(u):
            return direction.get(u, dot.get(u, 0))

        def d_of(expr):
            return self._chain(expr, rate, reuse)

        def first(rule):
            return lambda u: rule.first_dir.get(u, rule.first.get(u, 0))

        for sym, expr in order:
            if sym in dot:
                continue
            acc = self.accel_rules.get(sym)
            if acc is not None and acc.applies(direction):
                e = reuse(sp.sympify(acc.rule.accel(first(acc), lambda e: d_of(sp.sympify(e)))))
                dot[sym] = e if _trivial(e) else self.define(f"{sym.name}{suffix}", e)
                continue
            if sym in self.frame_rules:
                self._apply_frame_rule(self.frame_rules[sym], rate, dot, lambda n: f"{n}{suffix}")
                continue
            if sym in self.rules:
                self._apply_rule(self.rules[sym], rate, dot, lambda n: f"{n}{suffix}", direction)
                continue
            d = d_of(expr)
            if d == 0:
                dot[sym] = 0
                continue
            dot[sym] = d if _trivial(d) else self.define(f"{sym.name}{suffix}", d)
        result = [d_of(o) for o in outputs]
        return (result, dot) if with_map else result

    @staticmethod
    def _chain(expr, rate, reuse) -> sp.Expr:
        """The chain rule over one step: sum_u de/du rate(u) for the symbols u of
        expr (inputs and earlier steps), rewritten in terms of existing steps."""
        total = sp.Integer(0)
        for u in sorted(expr.free_symbols, key=lambda q: q.name):
            r = rate(u)
            if r != 0:
                total += sp.diff(expr, u) * r
        return reuse(total)

    def _reuse_map(self):
        """A function rewriting an expression in terms of existing steps: a step
        s = f(args) replaces f(args), and a step s = base**e replaces base**(k e)
        by s**k (so d sqrt(q) = dq / (2 sqrt(q)) reuses the named square root)."""
        funcs, powers = {}, {}
        for blk in self.blocks:
            for sym, expr in blk.steps:
                if isinstance(expr, sp.Function):
                    funcs[expr] = sym
                elif expr.is_Pow and expr.exp.is_Rational and not expr.exp.is_Integer:
                    powers[expr.base] = (expr.exp, sym)

        def rewrite_pow(e):
            if e.is_Pow and e.base in powers:
                base_exp, sym = powers[e.base]
                k = e.exp / base_exp
                if k.is_Integer:
                    return sym ** k
            return e

        def reuse(expr):
            expr = expr.xreplace(funcs)
            return expr.replace(lambda e: e.is_Pow and e.base in powers, rewrite_pow)
        return reuse
