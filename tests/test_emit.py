"""The C printer and per-block CSE (derive/c_printer.py) and the model's plan of the C
(derive/model.py): printed statements compute what the derivation says (evaluated
line by line in Python), and unsupported input fails."""

import math
from pathlib import Path
from types import SimpleNamespace

import pytest
import sympy as sp

from derive import geometry
from derive import kinematics as kin
from derive import model as mdl
from derive.c_printer import CPrinter, c_kernel
from derive.emit import LEVELS, UnsupportedError

ROOT = Path(__file__).resolve().parent.parent
a, b, c = sp.symbols("a b c", positive=True)
FUNCS = dict(sqrt=math.sqrt, atan2=math.atan2, pmleg_atan2=math.atan2, cos=math.cos, sin=math.sin, fabs=abs, fmax=max, atan=math.atan,
             pmleg_sq=lambda v: v * v, pmleg_sincos=lambda v: SimpleNamespace(sin=math.sin(v), cos=math.cos(v)))


def c_eval(text, env):
    return eval(text, dict(FUNCS), dict(env))


@pytest.mark.parametrize("expr", [
    a / b**2, a / (b**2 * c), a * b**-2 * c, a / sp.sqrt(b), (a + b)**2 / c, c / (a + b)**2, a**3 / b**4,
    -a / (2 * b), sp.Rational(1, 3) * a, sp.sqrt(3) * a / 2, a**-1, 1 / (a * b), a - b / c**2,
    sp.atan2(a, -b), sp.Max(a, b), sp.Abs(a - b) / b**2,
])
def test_printed_c_evaluates_to_the_expression(expr):
    env = {"a": 0.7, "b": 1.3, "c": 2.1}
    text = CPrinter().doprint(expr)
    assert "pow(" not in text
    assert c_eval(text, env) == pytest.approx(float(expr.subs({a: 0.7, b: 1.3, c: 2.1})), rel=1e-15)


def test_no_integer_division_and_literals_are_doubles():
    text = CPrinter().doprint(sp.Rational(1, 2) * a + 3)
    assert "1/2" not in text and "0.5" in text and "3.0" in text
    assert CPrinter("float").doprint(sp.Rational(1, 3) * a).startswith("0.33333334f")


def test_sin_and_cos_of_one_angle_are_one_call():
    """A block's sin(a) and cos(a) share one call of the own sincos; a lone one is a
    field of its own call; values as math's."""
    from derive.program import Program
    prog = Program("t", [a, b], [])
    prog.block("trig")
    prog.define("ca", sp.cos(a))
    prog.define("sa", sp.sin(a))
    prog.define("sb", sp.sin(b))
    lines = [line for line, _ in c_kernel(prog).blocks[0].statements(CPrinter())]
    assert sum("pmleg_sincos(a)" in line for line in lines) == 1
    assert sum("pmleg_sincos(b)" in line for line in lines) == 1
    env = {"a": 0.7, "b": -2.5}
    for line in lines:
        lhs, rhs = line.split(" ", 2)[2].rstrip(";").split(" = ", 1)
        env[lhs] = c_eval(rhs, env)
    assert (env["ca"], env["sa"], env["sb"]) == (math.cos(0.7), math.sin(0.7), math.sin(-2.5))


@pytest.mark.parametrize("expr", [sp.exp(a), sp.gamma(a), a**sp.Rational(1, 3), sp.Piecewise((a, a > 1), (b, True))])
def test_unsupported_fails_loudly(expr):
    with pytest.raises(UnsupportedError):
        CPrinter().doprint(expr)


def test_every_kernel_line_by_line():
    """Each emitted statement of every C kernel (the shared core levels it calls,
    then its own), evaluated in order, reproduces the derivation's value of every
    named step at a sample point."""
    g = geometry.load(ROOT / "geometry" / "default.toml")
    model = mdl.build_model(g)
    env0 = {str(s): v for s, v in zip(kin.PARAMS, g.params())}
    sample = {"z": -0.3, "psi_x": 0.2, "psi_y": -0.1, "xd_z": 0.1, "xd_psi_x": 0.3, "xd_psi_y": -0.2,
              "xdd_z": 1.0, "xdd_psi_x": 2.0, "xdd_psi_y": 0.5, "F_x": 0.02, "F_y": -0.03, "F_z": -0.5,
              "ct_1": 0.8, "ct_2": 0.6, "ct_3": 0.7, "st_1": 0.6, "st_2": 0.8, "st_3": 0.71,
              "f_x": 5.0, "f_y": -3.0, "f_z": 40.0, "F_tx": 0.01, "F_ty": -0.02, "F_tz": -0.45,
              "tau_m1": 0.5, "tau_m2": -0.3, "tau_m3": 0.8, "k_th1": 12.0, "k_th2": 9.0, "k_th3": 15.0,
              "body_x": 0.1, "body_y": -0.05, "body_z": 0.45, "body_roll": 0.1, "body_pitch": -0.2, "body_yaw": 2.5,
              "Fw_x": 0.3, "Fw_y": 0.2, "Fw_z": 0.01, "mount_x": 0.25, "mount_y": 0.215, "mount_z": 0.0,
              "mount_yaw": 3.0}
    for name, (prog, outs) in model.programs.items():
        if name not in model.kernels:
            continue
        env = dict(env0, **{str(s): sample[str(s)] for s in prog.inputs})
        expected = dict(env)
        for blk in prog.blocks:
            for sym, expr in blk.steps:
                free = {str(q): expected[str(q)] for q in expr.free_symbols}
                expected[str(sym)] = float(sp.lambdify(list(map(sp.Symbol, free)), expr, "math")(*free.values()))
        got = dict(env)
        for blk in model.blocks(name):
            # the struct of shared steps printed as plain names: its members are the steps
            for line, _ in blk.via((), "").statements(CPrinter()):
                lhs, rhs = line.split(" ", 2)[2].rstrip(";").split(" = ", 1)
                got[lhs] = c_eval(rhs, got)
                if lhs in expected:
                    assert got[lhs] == pytest.approx(expected[lhs], rel=1e-11, abs=1e-14), (name, line)


def test_shared_steps_must_be_the_levels_own():
    """A function's step that bears the name of a step of a core level it calls must
    be that step (then it is read from the struct); a different expression under the
    same name is refused instead of silently reading the level's value."""
    from derive.program import Program
    core = Program("core", list(kin.X), kin.PARAMS)
    core.block("task-angle trigonometry", level="pose")
    core.define("c_x", sp.cos(kin.psi_x))
    levels = mdl.level_of_steps(core)
    same = Program("f", list(kin.X), kin.PARAMS)
    same.block("own work")
    c = same.define("c_x", sp.cos(kin.psi_x))
    same.define("w", 2 * c)
    _, own = mdl.split_blocks(same, ("pose",), core, levels)
    assert [s.name for blk in own for s, _ in blk.steps] == ["w"]
    other = Program("g", list(kin.X), kin.PARAMS)
    other.block("own work")
    other.define("c_x", sp.sin(kin.psi_x))
    with pytest.raises(ValueError, match="c_x"):
        mdl.split_blocks(other, ("pose",), core, levels)
    _, own = mdl.split_blocks(other, (), core, levels)          # not calling the level: its own step
    assert [s.name for blk in own for s, _ in blk.steps] == ["c_x"]


def _functions(text: str) -> dict:
    """C function name -> body, for the static functions of a generated source."""
    import re
    out = {}
    for m in re.finditer(r"^static [^\n(]*?(\w+)\((?:[^)]|\n)*\)\n\{\n(.*?)\n\}\n", text, re.S | re.M):
        out[m.group(1)] = m.group(2)
    return out


@pytest.mark.parametrize("source", ["pmleg.c", "pmleg_f32.c"])
def test_core_levels_store_each_field_once(source):
    """Every field of the core struct is written by exactly one level function, once
    (right after its statement in the levels that store early, else at the end)."""
    import re
    text = (ROOT / "generated" / "c" / source).read_text()
    pfx = "pmlegf" if "f32" in source else "pmleg"
    struct = re.search(r"typedef struct %s_core \{(.*?)\} %s_core;" % (pfx, pfx), text, re.S).group(1)
    fields = re.findall(r"\b(\w+)\b(?=[,;])", struct)
    writes = {}
    for name, body in _functions(text).items():
        if name.startswith(pfx + "_core_"):
            for f in re.findall(r"^\s*core->(\w+) = \1;$", body, re.M):
                writes.setdefault(f, []).append(name)
    assert sorted(writes) == sorted(fields)
    assert all(len(w) == 1 for w in writes.values()), {f: w for f, w in writes.items() if len(w) > 1}
    early = [f for f in fields if any(f"{pfx}_core_{lv.name}" in writes[f] for lv in LEVELS if lv.store_early)]
    assert early and len(early) < len(fields)            # both kinds are in use


@pytest.mark.parametrize("flag", ["-ffast-math", "-ffinite-math-only"])
def test_sources_refuse_non_ieee_builds(flag):
    """The input checks need NaN and infinity: a build that assumes them away fails
    with a message naming the flag, and the plain build passes."""
    import subprocess
    for source in ("pmleg.c", "pmleg_f32.c"):
        path = ROOT / "generated" / "c" / source
        bad = subprocess.run(["gcc", "-std=c99", flag, "-fsyntax-only", str(path)], capture_output=True, text=True)
        assert bad.returncode != 0 and "needs IEEE arithmetic" in bad.stderr
        good = subprocess.run(["gcc", "-std=c99", "-fsyntax-only", str(path)], capture_output=True, text=True)
        assert good.returncode == 0, good.stderr
