"""derive/binding.py's users' API (docs/python.md): one point or a batch, broadcasts,
statuses per point and by name, NaN where a point fails, the geometry at run time,
the float build, the robot, clear errors; and every example of docs/python.md run
against the output it shows."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest

from derive.binding import Library, PmlegC

ROOT = Path(__file__).resolve().parent.parent


def task_points(n: int, seed: int) -> np.ndarray:
    """n seeded task points of the default leg's working region (z, |psi| <= 0.4)."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.38, -0.12, n), rng.uniform(-0.4, 0.4, n), rng.uniform(-0.4, 0.4, n)])


@pytest.fixture(scope="module")
def lib(generated):
    return Library(generated)


@pytest.fixture(scope="module")
def low(generated):
    return PmlegC(generated)


def test_every_c_function_is_a_method(lib):
    want = {f["name"] for f in lib.manifest["functions"] if f["c"]}
    assert set(lib.functions) == want and all(callable(getattr(lib, n)) for n in want)
    assert "x (3,)" in lib.ik.__doc__ and "geometry" in str(lib.ik.__signature__)
    assert "robot" in str(lib.body_ik.__signature__)


def test_a_batch_is_the_low_level_call_point_by_point(lib, low):
    """Every function of one argument list over a batch: the same statuses and outputs
    as the low-level binding (PmlegC.run, the C's batch shim), NaN where a point's
    status is not OK, and one point alone the same as its row of the batch."""
    x = task_points(200, seed=3)
    x[::7, 0] -= 0.5                                   # some out of reach
    x[::23, 1] = np.nan                                # some not numbers (E_INPUT)
    rng = np.random.default_rng(4)
    extra = {"xd": rng.normal(size=(200, 3)), "xdd": rng.normal(size=(200, 3)),
             "f_foot": rng.normal(size=(200, 3)) * 20, "tau": rng.normal(size=(200, 3)),
             "k_theta": np.abs(rng.normal(size=(200, 3))) * 50 + 1, "x0": None}
    done = 0
    for name, fn in lib.functions.items():
        if fn.on == "robot" or fn.inputs[0]["name"] != "x":
            continue
        args = [x] + [extra[a["name"]] for a in fn.inputs[1:]]
        status, out = fn(*args)
        outs = out if isinstance(out, tuple) else (out,)
        s_low, o_low = low.run(fn.c_name, low.default, args, [a["size"] for a in fn.outputs])
        assert np.array_equal(status, s_low), name
        assert np.any(status != 0) and np.any(status == 0), name
        for o, ol, a in zip(outs, o_low, fn.outputs):
            assert o.shape == (200,) + ((3, 3) if a["size"] == 9 else (a["size"],)), name
            assert np.array_equal(o.reshape(200, -1), ol, equal_nan=True), name
            assert np.all(np.isnan(o[status != 0])), name
        k = int(np.flatnonzero(status == 0)[0])
        s1, o1 = fn(*[None if a is None else a[k] for a in args])
        assert s1 == 0 and isinstance(s1, int)
        for o, ok in zip(o1 if isinstance(o1, tuple) else (o1,), outs):
            assert np.array_equal(o, ok[k]), name
        done += 1
    assert done >= 12


def test_shapes_broadcast_and_keywords(lib):
    x = np.array([-0.23, 0.05, -0.02])
    grid = np.broadcast_to(x, (2, 5, 3)).copy()
    grid[1, :, 0] = np.linspace(-0.3, -0.15, 5)
    status, (theta, phi) = lib.ik(grid)
    assert status.shape == (2, 5) and theta.shape == (2, 5, 3) and phi.shape == (2, 5, 3)
    assert np.array_equal(theta[1, 2], lib.ik(grid[1, 2])[1][0])
    # a point broadcasts against a batch, by position or by name
    s1, tau1 = lib.inverse_dynamics(grid, np.zeros(3), np.zeros(3), [0.0, 0.0, 30.0])
    s2, tau2 = lib.inverse_dynamics(x=grid, xd=np.zeros((2, 5, 3)), xdd=[0.0, 0.0, 0.0],
                                    f_foot=np.tile([0.0, 0.0, 30.0], (5, 1)))
    assert np.array_equal(tau1, tau2) and tau1.shape == (2, 5, 3)
    # matrices (3, 3); flat (9,) inputs and (4, 3) per-leg ones accepted alike
    assert lib.jacobian(x)[1].shape == (3, 3)
    feet = np.array([[0.25, 0.215, 0.02], [0.25, -0.215, 0.02], [-0.25, 0.215, 0.02], [-0.25, -0.215, 0.02]])
    body = [0.0, 0.0, 0.45, 0.0, 0.0, 0.0]
    sa, (xa, ta, la) = lib.body_ik(body, feet)
    sb, (xb, tb, lb) = lib.body_ik(np.array([body] * 3), feet.ravel())
    assert sa == 0 and xa.shape == (4, 3) and la.shape == (4,) and la.dtype.kind == "i"
    assert sb.shape == (3,) and xb.shape == (3, 4, 3) and np.array_equal(xb[2], xa)
    # an optional input: None or left out (NULL: fk from home)
    s, th = lib.ik(x)[0], lib.ik(x)[1][0]
    assert np.array_equal(lib.fk(th)[1], lib.fk(th, None)[1]) and lib.fk(th, x)[0] == 0
    # an empty batch
    s, (th, _) = lib.ik(np.zeros((0, 3)))
    assert s.shape == (0,) and th.shape == (0, 3)


def test_statuses_by_name(lib):
    S = lib.Status
    assert (S.OK, S.E_INPUT, S.E_UNREACHABLE, S.E_SINGULAR, S.E_NOCONVERGE) == (0, -1, -2, -3, -4)
    status, _ = lib.ik([[-0.23, 0, 0], [-0.9, 0, 0], [np.nan, 0, 0]])
    assert list(status) == [S.OK, S.E_UNREACHABLE, S.E_INPUT]
    assert list(lib.status_name(status)) == ["OK", "E_UNREACHABLE", "E_INPUT"]
    assert lib.status_name(-3) == "E_SINGULAR"


def test_geometry_at_run_time(lib, tmp_path):
    g = lib.geometry(l1=0.152, ip=[2e-3, 2e-3, 3e-4])
    v = lib.values(g)
    assert v["l1"] == 0.152 and v["ip"] == [2e-3, 2e-3, 3e-4] and v["l2"] == lib.values()["l2"]
    x = [-0.23, 0.0, 0.0]
    assert not np.array_equal(lib.ik(x, geometry=g)[1][0], lib.ik(x)[1][0])
    assert lib.ik(x, geometry=lib.geometry(l1=-0.15))[0] == lib.Status.E_INPUT      # the C checks the values
    # from a geometry file: its runtime values, the library's layout
    text = (ROOT / "geometry" / "default.toml").read_text().replace("l2  = 0.25 ", "l2  = 0.26 ")
    (tmp_path / "leg.toml").write_text(text)
    assert lib.values(lib.geometry(tmp_path / "leg.toml"))["l2"] == 0.26
    assert lib.values(lib.geometry(tmp_path / "leg.toml", l2=0.27))["l2"] == 0.27
    (tmp_path / "other.toml").write_text(text.replace("[0.0, 120.0, 240.0]\nplatform", "[0.0, 110.0, 240.0]\nplatform"))
    with pytest.raises(ValueError, match=r"the library is for limb angles \(0.0, 120.0, 240.0\).*110.0"):
        lib.geometry(tmp_path / "other.toml")
    # the robot of a robot file: its legs, mounts and yaws
    r = lib.robot(ROOT / "geometry" / "robot.toml")
    assert [list(m) for m in r.mount] == [list(m) for m in lib.default_robot.mount]
    r2 = lib.robot(legs=g, yaw=[0.0, 0.0, 0.0, 0.0])
    assert r2.leg[3].l1 == 0.152 and list(r2.yaw) == [0.0] * 4 and r2.mount[0][0] == 0.25


def test_float_build(lib, generated):
    libf = Library(generated, scalar="float")
    x = task_points(50, seed=5)
    s, (th, _) = libf.ik(x)
    s64, (th64, _) = lib.ik(x)
    assert th.dtype == np.float32 and np.array_equal(s, s64)
    assert np.abs(th - th64)[s == 0].max() < 2e-5
    assert libf.values(libf.geometry(l1=0.16))["l1"] == pytest.approx(0.16, rel=1e-7)
    with pytest.raises(TypeError, match="geometry must be a geometry of this library.*float build"):
        libf.ik(x, geometry=lib.default)


@pytest.mark.parametrize("call, error, says", [
    (lambda lib: lib.ikk, AttributeError, "has no function 'ikk'; did you mean ik?"),
    (lambda lib: lib.call("pmleg_jacobain", [0, 0, 0]), AttributeError, "did you mean jacobian"),
    (lambda lib: lib.ik([-0.23, 0.0]), ValueError, "x must have the shape (3,) (one point) or a batch"),
    (lambda lib: lib.ik(np.zeros((4, 2))), ValueError, "got (4, 2)"),
    (lambda lib: lib.body_ik(np.zeros(6), np.zeros((4, 2))), ValueError, "feet must have the shape (4, 3) or (12,)"),
    (lambda lib: lib.inverse_dynamics(np.zeros((4, 3)), np.zeros((5, 3)), np.zeros(3), np.zeros(3)), ValueError,
     "the inputs' batches do not broadcast: x (4,), xd (5,)"),
    (lambda lib: lib.ik(), TypeError, "missing a required argument: 'x'"),
    (lambda lib: lib.ik([-0.23, 0, 0], y=1), TypeError, "unexpected keyword argument 'y'"),
    (lambda lib: lib.ik(["a", "b", "c"]), TypeError, "x must be an array of numbers"),
    (lambda lib: lib.ik([-0.23, 0, 0], geometry=3), TypeError, "geometry must be a geometry of this library"),
    (lambda lib: lib.body_ik(np.zeros(6), np.zeros(12), robot=lib.default), TypeError, "robot must be a robot"),
    (lambda lib: lib.geometry(l3=0.1), TypeError, "unknown field 'l3'; the fields: b, p, l1"),
    (lambda lib: lib.geometry(ip=[1.0, 2.0]), ValueError, "ip must be 3 numbers [kg m^2]"),
    (lambda lib: lib.geometry(l1="long"), ValueError, "l1 must be a number [m]"),
    (lambda lib: lib.robot(mount=np.zeros((3, 3))), ValueError, "mount must have the shape (4, 3)"),
    (lambda lib: Library(lib.folder, scalar="single"), ValueError, "scalar must be 'double' or 'float'"),
    (lambda lib: Library(ROOT / "docs"), FileNotFoundError, "no manifest.json): run make generate"),
    (lambda lib: Library(lib.folder, cache=lib.folder / "build"), ValueError, "inside the generated folder"),
])
def test_clear_errors(lib, call, error, says):
    with pytest.raises(error) as exc:
        call(lib)
    assert says in str(exc.value)


def test_the_cache_is_the_callers(generated, tmp_path):
    before = sorted(p.name for p in generated.rglob("*"))
    lib = Library(generated, cache=tmp_path / "cache")
    assert lib.c.path.parent == tmp_path / "cache" and lib.ik([-0.23, 0, 0])[0] == 0
    assert sorted(p.name for p in generated.rglob("*")) == before


def examples(text: str):
    """The python blocks of a page, each with the text block that follows it (its output)."""
    return re.findall(r"```python\n(.*?)```\n\n```text\n(.*?)```", text, re.S)


def test_the_documented_examples_run(monkeypatch):
    """docs/python.md: every example, in order in one namespace from the repository's
    root, prints what the page shows."""
    monkeypatch.chdir(ROOT)
    page = (ROOT / "docs" / "python.md").read_text()
    blocks = examples(page)
    assert len(blocks) == page.count("```python") >= 8
    namespace = {}
    for code, shown in blocks:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, "docs/python.md", "exec"), namespace)        # noqa: S102 (our documentation)
        assert out.getvalue() == shown, code
