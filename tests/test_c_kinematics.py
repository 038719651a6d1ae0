"""Generated C against the hand-written reference, statuses and hostile input."""

import ctypes
import subprocess

import numpy as np
import pytest

from tests import workspace
from tests.checks import BOUNDS
from tests.pmleg_c import D3, E_INPUT, E_NOCONVERGE, E_UNREACHABLE, OK, STRICT
from tests.reference import kinematics as ref

SENTINEL = -12345.0
FUNCS = {  # name: (input widths, output widths)
    "pmleg_platform": ([3], [6]), "pmleg_ik": ([3], [3, 3]), "pmleg_foot": ([3], [3]),
    "pmleg_foot_ik": ([3], [3]), "pmleg_foot_ik_approx": ([3], [3]), "pmleg_fk": ([3, 3], [3]),
}


def test_compiles_with_strict_flags(generated, tmp_path):
    r = subprocess.run(["gcc", *STRICT, "-c", str(generated / "c" / "pmleg.c"), "-o", str(tmp_path / "p.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_header_is_self_contained_and_cxx_safe(generated, tmp_path):
    src = tmp_path / "h.c"
    src.write_text('#include "pmleg.h"\nint main(void) { return PMLEG_OK + PMLEG_NX - 3; }\n')
    r = subprocess.run(["gcc", *STRICT, "-I", str(generated / "c"), "-c", str(src), "-o", str(tmp_path / "h.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_platform(checker):
    st, err = checker.platform()
    assert np.all(st == OK) and err <= BOUNDS["pose"]


def test_ik_against_reference(checker):
    st, ok, et, ep, res = checker.ik()
    assert len(checker.x) >= 10_000
    assert np.all(ok) and np.all(st == OK)
    assert et <= BOUNDS["theta"], et
    assert ep <= BOUNDS["phi"], ep
    assert res <= BOUNDS["residual"], res


def test_ik_elbow_in_is_not_what_we_return(checker):
    """The test can tell branches apart: elbow-in angles differ by far more than the bound."""
    th_in, _, _ = ref.ik(checker.G, checker.x, branch="in")
    _, (th, _) = checker.c.run("pmleg_ik", checker.g, [checker.x], [3, 3])
    assert np.min(np.abs(th - th_in).max(axis=1)) > 1e-6


def test_ik_unreachable_status_and_untouched(checker):
    st, ok, untouched = checker.ik_unreachable()
    assert not np.any(ok)
    assert np.all(st == E_UNREACHABLE) and untouched


def test_ik_status_agrees_on_the_whole_box(checker):
    """Everywhere in a box around the workspace, C says reachable exactly when the
    reference does (except within rounding of the boundary, |Delta|/(A^2+B^2) < 1e-12)."""
    rng = np.random.default_rng(11)
    x = workspace.box(checker.G, 20_000, rng, tilt=1.2)
    A, B, C, D = ref.limb_terms(checker.G, x)
    rel = np.min(D / (A * A + B * B), axis=1)
    x = x[np.abs(rel) > 1e-12]
    st, _ = checker.c.run("pmleg_ik", checker.g, [x], [3, 3])
    _, _, ok = ref.ik(checker.G, x)
    assert np.array_equal(st == OK, ok)
    assert np.all(st[~ok] == E_UNREACHABLE)
    assert 2_000 < ok.sum() < len(x) - 2_000          # both kinds are really exercised


def test_ik_near_the_type1_boundary(checker):
    """Points 1 nm inside the reachability boundary (bisected on z at fixed tilt)."""
    G, c = checker.G, checker.c
    rng = np.random.default_rng(12)
    pts = []
    for _ in range(200):
        px, py = rng.uniform(-0.4, 0.4, 2)
        lo, hi = ref.home(G)[0], -(G.l1 + G.l2 + abs(G.b - G.p))     # inside, outside (deep)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            ok = ref.ik(G, np.array([mid, px, py]))[2][0]
            lo, hi = (mid, hi) if ok else (lo, mid)
        pts.append([lo + 1e-9, px, py])             # 1 nm inside: beyond rounding of Delta
    x = np.array(pts)
    x = x[ref.ik(G, x)[2]]                          # the reference agrees they are inside
    assert len(x) > 150
    st, (th, ph) = c.run("pmleg_ik", checker.g, [x], [3, 3])
    assert np.all(st == OK)
    assert np.all(np.isfinite(th)) and np.all(np.isfinite(ph))
    # near Delta = 0 theta is ill-conditioned (d theta ~ d Delta / sqrt(Delta)); the
    # chain must still close to within what that conditioning allows
    assert ref.loop_residual(G, x, th, ph).max() < 1e-7


def test_foot(checker):
    st, err, _ = checker.foot()
    assert np.all(st == OK) and err <= BOUNDS["foot"]


def test_foot_ik_round_trip(checker):
    st, ex, ef = checker.foot_ik()
    assert np.all(st == OK)
    assert ex <= BOUNDS["foot_ik"] and ef <= BOUNDS["foot_ik"]


def test_foot_ik_status_agrees_with_reference(checker):
    """Foot points of task points all over a box (|psi| <= 1): OK with the same x,
    or UNREACHABLE where that task point cannot be reached, exactly as the
    reference (which inverts the foot map by a fixed-point iteration, not Newton)."""
    rng = np.random.default_rng(15)
    x = workspace.box(checker.G, 5_000, rng, tilt=1.0)
    F = ref.foot(checker.G, x)
    x_ref, st_ref = ref.foot_ik(checker.G, F)
    st, (out,) = checker.c.run("pmleg_foot_ik", checker.g, [F], [3], fill=SENTINEL)
    assert np.array_equal(st, st_ref)
    assert {OK, E_UNREACHABLE} <= set(st.tolist())
    assert np.abs(out[st == OK] - x[st == OK]).max() <= BOUNDS["foot_ik"]
    assert np.all(out[st != OK] == SENTINEL)


def test_foot_ik_no_preimage(checker):
    """A foot point no task point maps to (farther out than the leg): NOCONVERGE."""
    F = np.array([[0.5, 0.0, -0.3], [0.0, -0.6, -0.2], [0.3, 0.3, -0.1]])
    _, st_ref = ref.foot_ik(checker.G, F)
    st, (out,) = checker.c.run("pmleg_foot_ik", checker.g, [F], [3], fill=SENTINEL)
    assert np.all(st_ref == E_NOCONVERGE) and np.array_equal(st, st_ref)
    assert np.all(out == SENTINEL)


def test_fk_from_home(checker):
    th, _, _ = ref.ik(checker.G, checker.x_fk)
    st, (xf,) = checker.c.run("pmleg_fk", checker.g, [th, None], [3])
    assert len(th) >= 10_000 and np.all(st == OK)
    assert np.abs(xf - checker.x_fk).max() <= BOUNDS["fk"]


def test_fk_from_previous_tick(checker):
    """Warm start from a guess one control tick away (1 mm, 5 mrad) over the whole
    workspace sample, away from type-2 singularities (where two assembly modes
    meet and the nearest one is ambiguous): converges to the same mode."""
    rng = np.random.default_rng(13)
    x = checker.x
    keep = workspace.type2_measure(checker.G, x) > 1e-3     # failures seen only below 3e-4
    assert keep.mean() > 0.9
    x = x[keep]
    th, _, _ = ref.ik(checker.G, x)
    x0 = x + rng.uniform(-1, 1, x.shape) * np.array([1e-3, 5e-3, 5e-3])
    st, (xf,) = checker.c.run("pmleg_fk", checker.g, [th, x0], [3])
    assert np.all(st == OK)
    assert np.abs(xf - x).max() <= BOUNDS["fk"]


def test_fk_noconverge_untouched(checker):
    """Joint angles no pose can produce: NOCONVERGE, output untouched."""
    g = checker.c.geometry(l2=0.05)      # short upper links: elbows 0.3 m apart in height cannot meet
    th = np.array([[1.4, -1.4, 0.0], [-1.4, 1.4, 0.0], [0.0, 1.4, -1.4]])
    st, (xf,) = checker.c.run("pmleg_fk", g, [th, None], [3], fill=SENTINEL)
    assert np.all(st == E_NOCONVERGE) and np.all(xf == SENTINEL)


def test_foot_ik_approx_is_only_approximate(checker):
    st, err = checker.foot_ik_approx()
    assert np.mean(st == OK) > 0.99
    assert err.max() > 1e-3          # it is not exact: that is why pmleg_foot_ik exists


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_foot_ik_approx_at_every_scale(checker, generated, scalar):
    """The report's mapping psi_x = atan(F_y / h), psi_y = atan(-F_x / h) holds for
    feet from subnormal to huge distances (h subnormal, 1/h overflowing, h + F
    overflowing in the C's atan2 without its scaling)."""
    from tests.pmleg_c import PmlegC
    c = checker.c if scalar == "double" else PmlegC(generated, "float")
    big, tiny = (1e308, 5e-324) if scalar == "double" else (3e38, 1.4e-45)
    g = c.geometry(leg=tiny)
    feet = np.array([[0.0, 0.8, -1.7], [1.5, -1.6, -1.0], [-0.3, 0.2, -2.0]])
    for scale in (big / 2, 1.0, tiny * 8, tiny * 2):
        with np.errstate(over="ignore", under="ignore"):
            f = (feet * scale).astype(c.dtype)
        st, (x,) = c.run("pmleg_foot_ik_approx", g, [f], [3])
        h = -(f[:, 2].astype(np.float64) + g.leg)
        assert np.all(st == OK), scale
        want = np.column_stack([np.arctan2(f[:, 1], h), np.arctan2(-f[:, 0].astype(np.float64), h)])
        tol = 1e-15 if scalar == "double" else 4e-7
        assert np.abs(x[:, 1:] - want).max() <= tol, (scale, x[:, 1:], want)


# ---- hostile input --------------------------------------------------------------
BAD_VALUES = [np.nan, np.inf, -np.inf]


@pytest.mark.parametrize("name", sorted(FUNCS))
def test_non_finite_input(checker, name):
    ins, outs = FUNCS[name]
    base = [np.array([[-0.3, 0.1, -0.1]])] if ins[0] == 3 else None
    good = {"pmleg_platform": [-0.3, 0.1, -0.1], "pmleg_ik": [-0.3, 0.1, -0.1], "pmleg_foot": [-0.3, 0.1, -0.1],
            "pmleg_foot_ik": [0.0, 0.0, -0.5], "pmleg_foot_ik_approx": [0.0, 0.0, -0.5],
            "pmleg_fk": [0.6, 0.6, 0.6]}[name]
    del base
    for k in range(3):
        for v in BAD_VALUES:
            a = np.array([good], dtype=float)
            a[0, k] = v
            inputs = [a] + ([np.array([[-0.3, 0.0, 0.0]])] if name == "pmleg_fk" else [])
            st, res = checker.c.run(name, checker.g, inputs, outs, fill=SENTINEL)
            assert st[0] == E_INPUT, (name, k, v)
            assert all(np.all(r == SENTINEL) for r in res)
    if name == "pmleg_fk":       # a non-finite guess
        st, res = checker.c.run(name, checker.g, [np.array([good]), np.array([[np.nan, 0, 0]])], outs,
                                fill=SENTINEL)
        assert st[0] == E_INPUT and np.all(res[0] == SENTINEL)


@pytest.mark.parametrize("name", sorted(FUNCS))
def test_null_pointers(checker, name):
    fn = getattr(checker.c.lib, name)
    ins, outs = FUNCS[name]
    buf = [np.full(max(w, 3), 0.1) for w in ins + outs]
    buf[0][:3] = [-0.3, 0.1, 0.1] if name in ("pmleg_platform", "pmleg_ik", "pmleg_foot") else buf[0][:3]
    args = [b.ctypes.data_as(D3) for b in buf]
    optional = {"pmleg_ik": {2}, "pmleg_fk": {1}}.get(name, set())     # phi, x0
    assert fn(None, *args) == E_INPUT
    for k in range(len(args)):
        if k in optional:
            continue
        a = list(args)
        a[k] = None
        assert fn(ctypes.byref(checker.g), *a) == E_INPUT, (name, k)


def test_optional_pointers(checker):
    x = np.array([-0.3, 0.1, 0.1])
    th = np.full(3, SENTINEL)
    assert checker.c.lib.pmleg_ik(ctypes.byref(checker.g), x.ctypes.data_as(D3), th.ctypes.data_as(D3), None) == OK
    th_r, _, _ = ref.ik(checker.G, x)
    assert np.abs(th - th_r[0]).max() < 1e-12


@pytest.mark.parametrize("field, value", [("l1", np.nan), ("l2", np.inf), ("b", -0.06), ("p", 0.0), ("leg", np.nan)])
def test_bad_geometry_struct(checker, field, value):
    g = checker.c.geometry(**{field: value})
    x = np.array([[-0.3, 0.1, 0.1]])
    uses = {"pmleg_ik": {"b", "p", "l1", "l2"}, "pmleg_foot": {"p", "leg"}, "pmleg_platform": {"p"}}
    for name, used in uses.items():
        st, res = checker.c.run(name, g, [x], FUNCS[name][1], fill=SENTINEL)
        if field in used:
            assert st[0] == E_INPUT and all(np.all(r == SENTINEL) for r in res), name


def test_task_domain(checker):
    """|psi| >= pi/2 is outside the task domain."""
    for psi in (np.pi / 2, -np.pi / 2, 2.0, 1e300):
        st, (th, ph) = checker.c.run("pmleg_ik", checker.g, [np.array([[-0.3, psi, 0.0]])], [3, 3], fill=SENTINEL)
        assert st[0] == E_INPUT and np.all(th == SENTINEL)


def test_hostile_values_never_nan_under_ok(checker):
    """Huge, tiny, subnormal and signed-zero inputs: any OK result is finite, any
    error leaves outputs untouched."""
    vals = np.array([0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e300, -1e300, 1.5707963267948963, -0.3, 0.2, 1e-8,
                     -1e8, np.pi])
    rng = np.random.default_rng(14)
    pts = rng.choice(vals, size=(3000, 3))
    for name, (ins, outs) in FUNCS.items():
        inputs = [pts] + ([pts[::-1].copy()] if name == "pmleg_fk" else [])
        st, res = checker.c.run(name, checker.g, inputs, outs, fill=SENTINEL)
        for r in res:
            assert np.all(np.isfinite(r[st == OK])), name
            assert np.all(r[st != OK] == SENTINEL), name
        assert set(np.unique(st)) <= {OK, E_INPUT, E_UNREACHABLE, -3, E_NOCONVERGE}


def test_angles_in_range(checker, generated):
    _, (th, ph) = checker.c.run("pmleg_ik", checker.g, [checker.x], [3, 3])
    assert np.all(th > -np.pi) and np.all(th <= np.pi) and np.all(ph > -np.pi) and np.all(ph <= np.pi)
    # an upper link pointing along -r: atan2(-tiny, -1) rounds to -pi, which must come out as +pi
    from tests.pmleg_c import PmlegC
    for c, z in ((checker.c, -0.0054763126280373536), (PmlegC(generated, "float"), -0.00547639281)):
        g = c.geometry(b=0.06, p=0.04, l1=0.15, l2=0.1699)
        st, (th, ph) = c.run("pmleg_ik", g, [[z, 0.0, 0.0]], [3, 3])
        assert st[0] == OK
        pi = np.pi if c is checker.c else float(np.float32(np.pi))
        assert np.all(np.abs(ph) > 3.1) and np.all(ph > -np.pi) and np.all(ph <= pi), ph


def test_home_pose_edge_cases(checker):
    """The untilted platform along the whole stroke, including the home pose."""
    G = checker.G
    zs = np.linspace(-0.399, -0.1, 301)
    x = np.column_stack([zs, np.zeros_like(zs), np.zeros_like(zs)])
    st, (th, ph) = checker.c.run("pmleg_ik", checker.g, [x], [3, 3])
    th_r, _, ok = ref.ik(G, x)
    assert np.array_equal(st == OK, ok)
    assert np.abs(th[ok] - th_r[ok]).max() < 1e-12
    # symmetry: all three limbs equal when untilted
    assert np.abs(th[ok] - th[ok][:, :1]).max() < 1e-13
