"""The verification that `make generate` runs (tests/verification.py), in both
directions: it passes correct code for other layouts and proportions and at badly
conditioned points, and every check fails a deliberately wrong expression."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from derive import api
from tests import checks
from tests import verification as V
from tests import workspace

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = (ROOT / "geometry" / "default.toml").read_text()


def geometry_text(**values) -> str:
    """The default geometry file with some values replaced."""
    return checks.edited(DEFAULT, **values)


#: Layouts the default tests do not cover (one with asymmetric platform angles, one where
#: the report's cos(alpha_i) form fails); the legs of the default layout, of every size and
#: proportion, are tests/test_every_leg.py's.
LEGS = {
    "limbs 0/90/200, l2 0.22": dict(limb_angles_deg="[0.0, 90.0, 200.0]", l2="0.22"),
    "right-angle": dict(limb_angles_deg="[0.0, 90.0, 180.0]", platform_angles_deg="[0.0, 90.0, 180.0]"),
    "asymmetric platform": dict(limb_angles_deg="[0.0, 100.0, 230.0]", platform_angles_deg="[10.0, 125.0, 250.0]"),
}


_GENERATED: dict = {}


def generated_leg(name, tmp_path_factory):
    """(folder, completed process) of LEGS[name] generated (and verified by the
    generator), once per test process."""
    if name not in _GENERATED:
        tmp = tmp_path_factory.mktemp("leg")
        geo = tmp / "leg.toml"
        geo.write_text(geometry_text(**LEGS[name]))
        r = subprocess.run([sys.executable, "-m", "derive", "generate", "--geometry", str(geo), "--out",
                            str(tmp / "gen"), "--no-figures"], cwd=ROOT, capture_output=True, text=True)
        _GENERATED[name] = tmp / "gen", r
    return _GENERATED[name]


@pytest.fixture(scope="module", params=sorted(LEGS))
def leg(request, tmp_path_factory):
    """A folder generated (and verified by the generator) for one of LEGS."""
    return (request.param, *generated_leg(request.param, tmp_path_factory))


def test_other_legs_generate_verified(leg):
    """make generate verifies every function of its own leg (C double, C float,
    CasADi) and passes: the checks do not fail right code."""
    name, out, r = leg
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "all checks passed" in r.stdout
    rows = [line for line in r.stdout.splitlines() if line.startswith("  pmleg_") or line.startswith("  ")]
    for fn in workspace.manifest(out)["functions"]:
        assert any((fn["c"] or fn["name"]) in line for line in rows), fn["name"]
    assert "FAIL" not in r.stdout


def test_fk_counts_other_assembly_modes(leg):
    """For the layout where home reaches other assembly modes, they are counted, not failed."""
    name, out, r = leg
    if name.startswith("limbs 0/90/200"):
        m = re.search(r"C double: from home, (\d+) of (\d+) points reached another assembly mode", r.stdout)
        assert m and int(m.group(1)) > 0, r.stdout


def test_every_declared_function_is_checked_in_every_backend(generated):
    ctx = V.Context(generated, n=500, n_dyn=60)
    rows = V.run(ctx)
    for f in ctx.manifest["functions"]:
        mine = [r for r in rows if r.function == (f["c"] or f["name"])]
        assert mine, f["name"]
        for kind, be in ctx.backends.items():
            if be.has(f["name"]):
                assert any(kind in r.cells for r in mine), (f["name"], kind)
    assert all(r.ok for r in rows)


def test_badly_conditioned_points_pass(tmp_path_factory):
    """The derivative and dynamics checks on the worst-conditioned points of their
    domain (sin(delta_i) > 0.02; cond(J) above 1e3) of the layout where the old
    finite-difference check failed correct code: they pass."""
    folder, r = generated_leg("limbs 0/90/200, l2 0.22", tmp_path_factory)
    assert r.returncode == 0, r.stderr
    ctx = V.Context(folder, n=2000, n_dyn=100)
    x = workspace.reachable(ctx.G, 20_000, seed=3, margin=4e-4)
    cond = ctx.cond(x)
    worst = x[np.argsort(cond)[-300:]]
    assert np.min(cond[np.argsort(cond)[-300:]]) > 1e3
    ctx.x_d = worst
    for check in (V.check_jacobian, V.check_joint_rates, V.check_singularity, V.check_foot_jacobian):
        cell = check(ctx, ctx.backends["double"])
        assert cell.ok, (check.__name__, cell.text(), cell.gates)
    cell = V.check_passive_rates(ctx, ctx.backends["casadi"])
    assert cell.ok, cell.text()
    rng = np.random.default_rng(4)
    xs = worst[:100]
    ctx.state = (xs, rng.uniform(-1, 1, xs.shape), rng.uniform(-5, 5, xs.shape), rng.uniform(-50, 50, xs.shape))
    cell = V.check_inverse_dynamics(ctx, ctx.backends["double"])
    assert cell.ok, cell.text()


# --- wrong code fails ------------------------------------------------------------------------
def mutate(text: str, name: str, scalar: str, rel: float = 0.0, add: float = 0.0) -> str:
    """The C source with the first statement defining ``name`` changed to
    (expr) * (1 + rel) + add: one deliberately wrong expression."""
    sfx = "f" if scalar == "float" else ""
    pat = re.compile(rf"(const {scalar} {re.escape(name)} = )(.*?);")
    new, n = pat.subn(lambda m: f"{m.group(1)}({m.group(2)}) * ({1.0 + rel!r}{sfx}) + {add!r}{sfx};", text, count=1)
    assert n == 1, name
    return new


#: function -> (statement to change, relative change, added value) for double (the float ones are larger),
#: or (text of its own body, its double replacement, its float replacement)
MUTATIONS = {
    "platform": ("psi_z", 0.0, 1e-10), "ik": ("theta_2", 0.0, 1e-10), "foot": ("F_y", 0.0, 1e-10),
    "foot_ik": ("F_x", 0.0, 1e-10), "foot_ik_approx": ("psi_x0", 0.0, 1e-10), "fk": ("f_1", 0.0, 1e-9),
    "jacobian": ("J_12", 1e-7, 0.0), "foot_jacobian": ("dF_y_dpsi_x", 1e-7, 0.0),
    "joint_rates": ("thetadd_1", 1e-7, 0.0), "singularity": ("det_Jx", 1e-5, 0.0),
    "inverse_dynamics": ("L_2", 1e-4, 0.0), "inverse_dynamics_multipliers": ("b_1", 1e-5, 0.0),
    "foot_force": ("km_1", 1e-6, 0.0), "mass_matrix": ("M_12", 1e-7, 0.0), "forward_dynamics": ("r_x_2", 1e-4, 0.0),
    "foot_stiffness": ("C_22", 1e-7, 0.0), "body_ik": ("qb_y", 0.0, 1e-10),
    "leg_update": ("tau[0] = to[0];", "tau[0] = to[0] * 1.0001;", "tau[0] = to[0] * 1.1f;"),
}
FLOAT_REL, FLOAT_ADD = 0.1, 1e6      # float: 10 % of a term, or a million times the added value


def wrong_c(generated, tmp_path, function, scalar):
    src = generated / "c" / ("pmleg_f32.c" if scalar == "float" else "pmleg.c")
    text = src.read_text()
    name, rel, add = MUTATIONS[function]
    if isinstance(rel, str):            # a wrong line of the function's own body: (text, double, float)
        assert text.count(name) == 1, name
        text = text.replace(name, add if scalar == "float" else rel)
    else:
        if scalar == "float":
            rel, add = (FLOAT_REL if rel else 0.0), add * FLOAT_ADD
        text = mutate(text, name, scalar, rel, add)
    folder = tmp_path / "c"
    folder.mkdir()
    for h in (generated / "c").glob("*.h"):
        shutil.copy(h, folder / h.name)
    (folder / src.name).write_text(text)
    return V.CBackend(generated, scalar, source=folder / src.name)


CASES = [(fn, what, check, kind) for fn, checks in V.CHECKS.items() for what, check in checks
         for kind in ("double", "float") if fn in MUTATIONS and kind in V.ONLY_ON.get(check, {kind})]


@pytest.fixture(scope="module")
def ctx(generated):
    return V.Context(generated, n=3000, n_dyn=200)


@pytest.mark.parametrize("function, what, check, scalar", CASES, ids=[f"{c[0]}-{c[1][:18]}-{c[3]}" for c in CASES])
def test_wrong_c_fails_the_check(ctx, generated, tmp_path, function, what, check, scalar):
    good = check(ctx, ctx.backends[scalar])
    assert good.ok, good.text()
    bad = check(ctx, wrong_c(generated, tmp_path, function, scalar))
    assert not bad.ok, (bad.text(), bad.gates)


class WrongCasadi(V.CasadiBackend):
    """CasADi functions whose outputs are off by a relative 1e-6 plus 1e-9."""

    def function(self, name):
        f = super().function(name)
        args = [ca.SX.sym(f.name_in(k), f.size1_in(k)) for k in range(f.n_in())]
        outs = f(*args)
        outs = list(outs) if isinstance(outs, (list, tuple)) else [outs]
        outs = [o * (1 + 1e-6) + 1e-9 for o in outs]
        return ca.Function(f.name(), args, outs)


@pytest.mark.parametrize("function", [f.name for f in api.FUNCTIONS if f.casadi])
def test_wrong_casadi_fails_the_check(ctx, generated, function):
    man = ctx.manifest
    for what, check in V.CHECKS[function]:
        assert check(ctx, ctx.backends["casadi"]).ok
        bad = check(ctx, WrongCasadi(generated, man))
        assert not bad.ok, (function, what, bad.text())


def test_failed_verification_writes_nothing(generated, tmp_path, monkeypatch, capsys):
    """A wrong expression found by the verification: the generator names the function,
    the check and the figure, and the output folder stays as it was."""
    from derive import generation, geometry
    out = tmp_path / "out"
    shutil.copytree(generated, out)                 # a previous output
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    render = generation.render_c

    def wrong(model, robot=None):
        files = render(model, robot)
        files["c/pmleg.c"] = mutate(files["c/pmleg.c"], "J_12", "double", rel=1e-6)
        return files
    monkeypatch.setattr(generation, "render_c", wrong)
    with pytest.raises(generation.VerificationError):
        generation.generate(geometry.load(ROOT / "geometry" / "default.toml"), out, figures=False, verify=V.verify)
    printed = capsys.readouterr().out
    assert re.search(r"FAILED: pmleg_jacobian, J vs reference derivative \(rel\.\), C double: \S+ <= 1e-09", printed)
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_split_verification_is_the_same(generated):
    """make generate runs the dynamics' checks in a second process (verification.checked
    with split): the same rows, in the same order, as in one process."""
    one = V.table(V.checked(V.Context(generated, n=500, n_dyn=60)))
    two = V.table(V.checked(V.Context(generated, n=500, n_dyn=60), split=True))
    assert two == one
    assert any("pmleg_inverse_dynamics" in line for line in two) and any("pmleg_ik" in line for line in two)


def test_split_verification_fails_on_either_side(generated, tmp_path):
    """A wrong expression checked in the second process (the inverse dynamics) and one
    checked in the first (the Jacobian) each fail the split verification."""
    for function in ("inverse_dynamics", "jacobian"):
        ctx = V.Context(generated, n=500, n_dyn=60)
        folder = tmp_path / function
        folder.mkdir()
        ctx.backends["double"] = wrong_c(generated, folder, function, "double")
        rows = V.checked(ctx, split=True)
        assert f"pmleg_{function}" in [r.function for r in rows if not r.ok]


def test_split_verification_reports_a_crash(generated, monkeypatch):
    """An error in the second process is raised in the first, with its message."""
    def crash(ctx, be):
        raise ZeroDivisionError("on purpose")
    monkeypatch.setitem(V.CHECKS, "mass_matrix", [("crashes", crash)])
    with pytest.raises(RuntimeError, match="ZeroDivisionError: on purpose"):
        V.checked(V.Context(generated, n=500, n_dyn=60), split=True)


def test_split_verification_ends_its_second_process_on_a_crash(generated, monkeypatch):
    """A crash in the first process ends the second before the error leaves checked()
    (the caller may remove the folder it reads)."""
    import multiprocessing

    def crash(ctx, be):
        raise ZeroDivisionError("on purpose")
    monkeypatch.setitem(V.CHECKS, "platform", [("crashes", crash)])
    with pytest.raises(ZeroDivisionError):
        V.checked(V.Context(generated, n=500, n_dyn=60), split=True)
    assert not multiprocessing.active_children()


def test_every_declared_function_has_checks_and_a_wrong_expression():
    """A new function needs its checks (tests/verification.py CHECKS) and, for C, a
    deliberately wrong expression above (MUTATIONS): the checks must be able to fail."""
    for f in api.FUNCTIONS:
        assert V.CHECKS.get(f.name), f.name
        if f.c:
            assert f.name in MUTATIONS, f.name
