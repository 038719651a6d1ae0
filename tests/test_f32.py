"""The single-precision build: strict compile, accuracy goals, statuses."""

import subprocess

import numpy as np
import pytest

from tests import accuracy, workspace
from tests.pmleg_c import E_INPUT, OK, STRICT, PmlegC
from tests.reference import kinematics as ref

F32_FLAGS = STRICT + ["-Wdouble-promotion", "-Wfloat-conversion", "-Wvla"]


def test_compiles_without_any_double(generated, tmp_path):
    r = subprocess.run(["gcc", *F32_FLAGS, "-c", str(generated / "c" / "pmleg_f32.c"), "-o", str(tmp_path / "f.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    text = (generated / "c" / "pmleg_f32.c").read_text() + (generated / "c" / "pmleg_f32.h").read_text()
    code = "\n".join(line for line in text.splitlines() if not line.lstrip().startswith(("/*", "*")))
    assert "double" not in code
    for fn in ("sin(", "cos(", "atan2(", "sqrt(", "fabs(", "fmax("):
        assert f" {fn}" not in code and f"({fn}" not in code, fn


@pytest.fixture(scope="module")
def measured(generated):
    return accuracy.measure(generated)


def test_accuracy_goals(measured):
    """The float errors within the verification's bound at every point it judges; the
    goals hold where the quantity is well conditioned, which for the default leg is most
    of its workspace; the loops close to float's rounding."""
    m = measured
    for key in ("theta", "J", "tau"):
        judged, b = accuracy.within(m, key)
        assert judged.mean() > 0.8, key
        assert np.all(m[key][judged] <= b[judged]), (key, np.nanmax(m[key][judged] / b[judged]))
    ik = m["ok_theta"]
    assert np.nanmax(m["residual"][ik]) <= 1e-6
    assert np.mean(m["theta"][ik] <= accuracy.GOALS["theta"]) > 0.99
    assert np.mean(m["tau"][m["ok_tau"]] <= accuracy.GOALS["tau"]) > 0.99


def test_statuses_match_double_away_from_thresholds(generated, measured):
    G = workspace.reference_geometry(generated)
    rng = np.random.default_rng(82)
    x = workspace.box(G, 20_000, rng, tilt=1.2).astype(np.float32).astype(np.float64)
    A, B, C, D = ref.limb_terms(G, x)
    rel = np.min(D / (A * A + B * B), axis=1)
    with np.errstate(invalid="ignore"):
        sd = np.sqrt(np.maximum(rel, 0))
        t2 = np.where(rel > 0, workspace.type2_measure(G, np.where(rel[:, None] > 0, x, -0.25)), 1.0)
    away = (np.abs(rel) > 1e-5) & ((sd < 0.5e-4) | (sd > 2e-4)) & (t2 > 1e-4)
    x = x[away]
    c64, c32 = PmlegC(generated), PmlegC(generated, "float")
    z = np.zeros_like(x)
    for name, ins, outs in [("pmleg_ik", [x], [3, 3]), ("pmleg_jacobian", [x], [9]),
                            ("pmleg_singularity", [x], [4]), ("pmleg_inverse_dynamics", [x, z, z, z], [3])]:
        s64, _ = c64.run(name, c64.default, ins, outs)
        s32, _ = c32.run(name, c32.default, ins, outs)
        assert np.array_equal(s64, s32), (name, np.sum(s64 != s32))
    assert 0.2 < np.mean(s64 == OK) < 0.9


def test_float_round_trips(generated):
    c32 = PmlegC(generated, "float")
    G = workspace.reference_geometry(generated)
    x = workspace.reachable(G, 2000, seed=83, tilt=0.5).astype(np.float32).astype(np.float64)
    st, (th, _) = c32.run("pmleg_ik", c32.default, [x], [3, 3])
    st2, (xf,) = c32.run("pmleg_fk", c32.default, [th, x + 1e-3], [3])
    assert np.all(st == OK) and np.all(st2 == OK)
    assert np.abs(xf - x).max() < 1e-4
    F = ref.foot(G, x)
    st3, (xi,) = c32.run("pmleg_foot_ik", c32.default, [F], [3])
    assert np.all(st3 == OK) and np.abs(xi - x).max() < 1e-4


@pytest.mark.parametrize("name, widths", [("pmleg_ik", [3, 3]), ("pmleg_platform", [6]), ("pmleg_jacobian", [9])])
def test_float_bad_input(generated, name, widths):
    c32 = PmlegC(generated, "float")
    for v in (np.nan, np.inf):
        st, outs = c32.run(name, c32.default, [np.array([[-0.3, v, 0.0]])], widths, fill=-7.0)
        assert st[0] == E_INPUT and all(np.all(o == -7.0) for o in outs)
