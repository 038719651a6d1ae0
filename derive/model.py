"""The model: every program derived for one geometry, and the plan of the C drawn
from them (pure: no files; one model for both builds).

* :func:`kinematic_model` and :func:`build_model` derive the programs
  (PROGRAM_ORDER) and CSE each function's own blocks (derive/c_printer.py).
* The plan, decided on the expressions: the levels of the shared kinematics
  (emit.LEVELS) each function calls and what each level stores in the struct
  (:class:`Core`), checked to be the level's own steps; the blocks several functions
  compute alike (:class:`Shared`, emit.SHARED); the runs of levels one static
  function calls (emit.LEVEL_RUNS); the parameters every function reads and its cost
  (:func:`c_functions`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from . import api
from . import dynamics as dyn
from . import kinematics as kin
from . import velocity as vel
from .c_printer import CKernel, c_kernel
from .emit import BY_POINTER, ENTRIES, INLINE_CHECKS, LEVEL_NAMES, LEVEL_RUNS, LEVELS, LIMB_FIELDS, NEWTON, SEGMENTS, \
    SHARED, TEMPLATE_FIELDS
from .geometry import PARAMETERS, Geometry
from .program import Block, Program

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


def level_of_steps(core: Program) -> dict:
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


def split_blocks(prog: Program, levels: tuple, core: Program, step_level: dict):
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
    step_level = level_of_steps(core_prog)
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
        _, own = split_blocks(pruned, level[name], core_prog, step_level)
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


def entered_by(name: str, level: dict, params: dict) -> str | None:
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
        users = [fn for fn, have in level.items() if fn not in INLINE_CHECKS and not entered_by(fn, level, params)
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
