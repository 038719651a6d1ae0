"""Figures of merit (generated/figures/summary.json) recomputed independently with
the hand-written reference."""

import json

import numpy as np
import pytest

from tests import workspace
from tests.reference import kinematics as ref


@pytest.fixture(scope="module")
def merit(generated):
    return json.loads((generated / "figures" / "summary.json").read_text())


def sin_delta(G, x):
    A, B, C, D = ref.limb_terms(G, x)
    with np.errstate(invalid="ignore"):
        return np.where(np.all(D >= 0, axis=1), np.sqrt(np.maximum(D, 0) / (A * A + B * B)).min(axis=1), np.nan)


def test_figures_exist(generated):
    for name in ("workspace.png", "type1_surface.png", "type2_locus.png"):
        data = (generated / "figures" / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
        assert b"tIME" not in data          # no timestamp chunk


def test_stroke(checker, merit):
    G = checker.G
    zs = np.linspace(-0.5, 0.0, 200_001)
    ok = ref.ik(G, np.column_stack([zs, 0 * zs, 0 * zs]))[2]
    assert merit["vertical_stroke_m"] == pytest.approx(zs[ok].max() - zs[ok].min(), abs=5e-6)


def test_foot_workspace_volume_by_monte_carlo(checker, merit):
    """Uniform foot points in a bounding box, inverted with the reference foot_ik
    (a fixed-point method): the fraction whose task point is reachable, below the
    base and within |psi| <= 1 rad, times the box volume."""
    G = checker.G
    rng = np.random.default_rng(51)
    lo, hi = np.array([-0.22, -0.22, -0.61]), np.array([0.22, 0.22, -0.05])
    F = lo + (hi - lo) * rng.uniform(size=(100_000, 3))
    x, st = ref.foot_ik(G, F)
    inside = (st == ref.OK) & (x[:, 0] < 0)
    inside[inside] &= np.abs(x[inside, 1:]).max(axis=1) <= 1.0
    p = inside.mean()
    vol, se = np.prod(hi - lo) * p, np.prod(hi - lo) * np.sqrt(p * (1 - p) / len(F))
    assert abs(merit["foot_workspace_volume_m3"] - vol) < 4 * se + 2e-4 * vol


def test_usable_tilt(checker, merit):
    """Along the worst direction the ray is clear up to the value and not 5 mrad beyond."""
    G = checker.G
    z = 0.5 * sum(merit["stroke_range_z_m"])
    t_all = merit["max_tilt_at_mid_stroke_rad"]["all_directions"]
    phi = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    worst = []
    for p in phi:
        t = np.linspace(0, t_all, 300)
        x = np.column_stack([np.full_like(t, z), t * np.cos(p), t * np.sin(p)])
        assert np.all(sin_delta(G, x) >= 0.02 * (1 - 1e-9))
        assert np.all(workspace.type2_measure(G, x) >= 1e-3 * (1 - 1e-4))
        xb = np.array([[z, (t_all + 5e-3) * np.cos(p), (t_all + 5e-3) * np.sin(p)]])
        worst.append(bool(sin_delta(G, xb)[0] < 0.02 or workspace.type2_measure(G, xb)[0] < 1e-3))
    assert any(worst)


def test_min_inverse_condition(checker, merit):
    G = checker.G
    box = merit["working_box"]
    zs = np.linspace(box["z_m"][0], box["z_m"][1], 21)
    ts = np.linspace(-0.3, 0.3, 21)
    x = np.stack(np.meshgrid(zs, ts, ts, indexing="ij"), axis=-1).reshape(-1, 3)
    from tests.checks import fd_jacobian
    J = fd_jacobian(lambda v: ref.ik(G, v)[0], x)
    J[:, :, 0] *= G.l1 + G.l2
    s = np.linalg.svd(J, compute_uv=False)
    assert box["min_inverse_condition_of_J"] == pytest.approx((s[:, -1] / s[:, 0]).min(), rel=1e-6)


def test_type3_found_at_large_tilt_only(checker, merit):
    """The report says no type-3 singularity exists. At |psi| <= 1 rad the search
    finds one (the reference confirms: limb type-1 and J_x singular together);
    at |psi| <= 0.5 rad the type-2 measure stays above 0.01 on the type-1 surface."""
    G = checker.G
    big = merit["type3_search"]["tilt_up_to_1.0_rad"]
    x = np.array([big["at_x"]])
    assert sin_delta(G, x)[0] < 1e-6
    assert workspace.type2_measure(G, x)[0] < 1e-7
    small = merit["type3_search"]["tilt_up_to_0.5_rad"]
    assert small["min_type2_on_type1"] > 0.01
    # independent spot check on the type-1 surface within |psi| <= 0.5 (reference bisection)
    rng = np.random.default_rng(52)
    for _ in range(40):
        px, py = rng.uniform(-0.5, 0.5, 2)
        for hi in (-(G.l1 + G.l2 + abs(G.b - G.p)), -1e-3):
            lo = ref.home(G)[0]
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if ref.ik(G, np.array([mid, px, py]))[2][0] else (lo, mid)
            assert workspace.type2_measure(G, np.array([[lo, px, py]]))[0] > 0.01


# --- the evaluation itself: the shortcuts of derive/analysis.py give what the plain loops give ---------
@pytest.fixture(scope="module")
def model():
    from pathlib import Path
    from derive import geometry
    from derive.model import build_model
    return build_model(geometry.load(Path(__file__).resolve().parent.parent / "geometry" / "default.toml"))


@pytest.fixture(scope="module")
def ev(model):
    from derive import analysis
    return analysis.evaluators(model)


def test_bisection_leaves_only_what_no_longer_changes(ev):
    """_bisect_z drops a point once its interval stops changing: the same bits as
    every one of the halvings."""
    from derive import analysis
    rng = np.random.default_rng(53)
    px, py = rng.uniform(-1, 1, 300), rng.uniform(-1, 1, 300)
    zh = np.full(300, ev.z_home)
    for target in (zh - 2 * ev.span, np.zeros(300)):
        for iters in (60, 50, 20):
            lo, hi = zh.copy(), target.copy()
            for _ in range(iters):
                mid = 0.5 * (lo + hi)
                ok = analysis.reachable(ev, np.stack([mid, px, py], axis=-1))
                lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
            assert np.array_equal(analysis._bisect_z(ev, zh, target, px, py, iters), lo)


def test_max_tilt_is_the_full_ray_scan(ev):
    """Walking the rays block by block and leaving the failed ones gives the scan of every sample."""
    from derive import analysis
    for z in (-0.25, -0.36, -0.13):
        phi, tilt = analysis.max_tilt(ev, z, directions=24)
        t = np.linspace(0.0, 1.55, 1551)
        T, P = np.meshgrid(t, phi, indexing="ij")
        x = np.stack([np.full_like(T, z), T * np.cos(P), T * np.sin(P)], axis=-1).reshape(-1, 3)
        with np.errstate(invalid="ignore"):
            good = ((analysis.sin_delta(ev, x) >= 0.02) & (analysis.type2_measure(ev, x) >= 1e-3)).reshape(T.shape)
        first_bad = np.where(good.all(axis=0), 1550, np.argmin(good, axis=0))
        assert np.array_equal(tilt, t[np.maximum(first_bad - 1, 0)]), z


def test_type3_searches_in_lockstep_take_the_steps_of_each_alone(ev):
    """The pattern searches, all candidates of a round in one batch, against one
    search at a time (the plain loop), on small grids."""
    from derive import analysis

    def on_surface(px, py, end):
        zh = np.full(px.shape, ev.z_home)
        inside = analysis.reachable(ev, np.stack([zh, px, py], axis=-1))
        target = zh - 2 * ev.span if end == "deep" else np.zeros_like(zh)
        z = analysis._bisect_z(ev, zh, target, px, py, 60)
        x = np.stack([z, px, py], axis=-1)
        m = analysis.type2_measure(ev, x)
        return x, np.where(inside & np.isfinite(m), m, np.inf)

    def alone(n, tilt):
        ts = np.linspace(-tilt, tilt, n)
        PX, PY = np.meshgrid(ts, ts, indexing="ij")
        best = []
        for end in ("deep", "high"):
            x, m = on_surface(PX.ravel(), PY.ravel(), end)
            best += [(m[k], x[k], end) for k in np.argsort(m)[:5]]
        refined = []
        for cm, cur, end in best:
            step = ts[1] - ts[0]
            while step > 1e-6:
                cand = np.clip([[cur[1] + dx, cur[2] + dy] for dx in (-step, 0, step) for dy in (-step, 0, step)],
                               -tilt, tilt)
                xs, ms = on_surface(cand[:, 0], cand[:, 1], end)
                k = int(np.argmin(ms))
                if ms[k] < cm:
                    cur, cm = xs[k], ms[k]
                else:
                    step /= 2
            refined.append((cm, cur))
        cm, cur = min(refined, key=lambda t: t[0])
        return {"min_type2_on_type1": float(cm), "at_x": [float(v) for v in cur],
                "sin_delta_there": float(analysis.sin_delta(ev, cur[None])[0])}

    grids = [(15, 1.0), (11, 0.5)]
    assert analysis.type3_searches(ev, grids) == [alone(*g) for g in grids]



def test_figures_share_one_evaluation(model, generated, tmp_path):
    """plots.figures (the summary and the figures from one set of evaluators) writes
    what the generator wrote and returns its figures of merit."""
    from derive import plots
    merit = plots.figures(model, tmp_path)
    assert merit == json.loads((generated / "figures" / "summary.json").read_text())
    for name in ("workspace.png", "type1_surface.png", "type2_locus.png", "mechanism.png"):
        assert (tmp_path / name).read_bytes() == (generated / "figures" / name).read_bytes(), name


def test_limbs_by_height_is_limbs(ev):
    """The two-stage limbs evaluator (the steps that do not depend on z once per tilt)
    gives the one-stage evaluator's bits."""
    from derive import analysis
    rng = np.random.default_rng(55)
    x = np.column_stack([rng.uniform(-0.8, 0, 40_000), rng.uniform(-1.5, 1.5, 40_000), rng.uniform(-1.5, 1.5, 40_000)])
    staged = analysis._call(ev.limbs_z, ev, [x[:, 0], x[:, 1], x[:, 2],
                                             *analysis._call(ev.limbs_tilt, ev, [x[:, 1], x[:, 2]])])
    assert np.array_equal(staged, analysis._run(ev.limbs, ev, x), equal_nan=True)
